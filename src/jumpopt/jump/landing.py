"""The jump as a whole motion (issue 31, ``problem.task: jump_and_land``): push, flight up to the apex, flight
down to touchdown, a plastic impact, and a landing stance that ends standing still.

Four phases on one :class:`~jumpopt.collocation.MultiPhaseProblem`:

0. **push**: the jump's stance (:class:`~jumpopt.jump.problem.JumpProblem`'s, unchanged);
1. **flight up** to the apex (the jump's flight: dz_G = 0 at its end, where the objective reads the height);
2. **descent**: a flight from the apex down to touchdown, the toe above the ground at its points but the last;
3. **landing**: a stance with the toe pinned where it landed (x_toe a variable of the impact), the cone,
   f_z >= ``problem.min_normal_force_N``, the envelope and the ranges as in the push; it ends at rest
   (the joints' rates and accelerations zero: E v = 0 and E a + dE/dt v = 0 give the rest), so the
   holding torques lie within the envelope's bounds.

**Touchdown** is an event of the collocation layer (:meth:`~jumpopt.collocation.MultiPhaseProblem.add_event`)
with its own variables v = [L_x, L_z, L_guide, x_toe]: the plastic impact

    q+ = q-,  M(q) (v+ - v-) = E(q)^T L,  E(q) v+ = 0          (E: the stance's toe and guide Jacobian)

with the toe at the ground and descending, L_z >= 0 and |L_x| <= mu L_z (the configured cone), and
x_toe(q-) = the landing's toe position. The kinetic energy lost is 1/2 (v- - v+)^T M (v- - v+).
``motor.rotor_inertia_kg_m2`` enters M (the rotors take part of the impulse through the gears).

Objectives (``landing.objective``): ``height`` (the jump's eq. (46) at the apex; the landing a constraint),
or a soft landing of a given jump (apex at least ``landing.apex_height_min_mm``): ``peak_force`` (an epigraph
over the landing's points of f_z, per m g), ``impulse`` (L_z per m sqrt(2 g h)), ``force_rate`` (the integral
of (df_z/dt / (m g))^2 over the landing, by the points' differences: the collocation layer's rate cost),
``negative_work`` (the motors' absorbed work, the integral of a smooth max(0, -tau dtheta) per joint, per m g h).
``landing.max_impulse_N_s`` bounds L_z (the stance objectives otherwise move the load into the impact), and
``landing.friction_safety_factor`` sets the landing's own cone (stance and impulse).

The guess of the landing phases is the time reversal of the jump's optimum: rigid-body dynamics with
conservative springs are time-reversible (M, H quadratic in the rates, G), so the reversed push is a
landing with the same torques that meets the toe at rest (zero impulse), and the reversed flight a
descent onto it; the envelope is wider when braking (eqs 40-41), so it stays feasible.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import ClassVar

import casadi as ca
import numpy as np

from jumpopt.collocation import Guess, Phase, Solution
from jumpopt.collocation.transcription import graded_mesh
from jumpopt.config.schema import Config
from jumpopt.jump import constraints as C
from jumpopt.jump.problem import X_SCALE, Z_SCALE, JumpProblem, JumpSolution, _phase_functions
from jumpopt.jump.trajectory import JumpTrajectory, MotionTrajectory
from jumpopt.robot.layout import CONTROL_NAMES, DIFFERENTIAL, JOINTS, STATE_NAMES, Q, U, X, Z
from jumpopt.robot.model import POINTS, Robot

PHASE_NAMES = ("push", "flight", "descent", "landing")
#: the touchdown event's variables: the impulse [N s] and the toe's landing position [m]
EVENT_VARIABLES = ("L_x", "L_z", "L_guide", "x_toe")
#: [s] the force-rate objective is this times int (df_z/dt / (m g))^2 dt over the landing (dimensionless; ours:
#: a landing's ~4 m g over ~0.05 s gives ~1, the scale IPOPT likes)
FORCE_RATE_WEIGHT_S = 1e-3
#: [W] width of the smooth max(0, -P) (inferred: small against the joints' tens-to-hundreds-of-W peaks)
NEGATIVE_WORK_SMOOTHING_W = 0.05


def impact_rows(robot: Robot, mu: float):
    """The touchdown event's rows ``fn(ends_descent, ends_landing, v)`` and their bounds (lb, ub)."""
    q = ca.SX.sym("q", len(Q))
    M = robot.f_mass_matrix(q)
    E = robot.f_jacobian["stance"](q)
    toe = POINTS.index("toe")
    pos = robot.f_positions(q)[toe]
    J_toe = ca.jacobian(pos, q)
    f_M, f_E = ca.Function("M", [q], [M]), ca.Function("E", [q], [E])
    f_toe = ca.Function("toe", [q], [pos, J_toe])

    def fn(a, b, v):
        qm, vm = a.xf[X.q], a.xf[X.dq]
        qp, vp = b.x0[X.q], b.x0[X.dq]
        lam, x_toe = v[0:3], v[3]
        Mq, Eq = f_M(qm), f_E(qm)
        p_toe, Jt = f_toe(qm)
        return ca.vertcat(qp - qm,                                  # q continuous (5)
                          Mq @ (vp - vm) - Eq.T @ lam,              # the impulse (5)
                          Eq @ vp,                                  # toe and guide at rest after it (3)
                          p_toe[0] - x_toe,                         # where the toe lands (1)
                          p_toe[1],                                 # at the ground (1)
                          (Jt @ vm)[1],                             # descending (1, <= 0)
                          lam[0] - mu * lam[1], -lam[0] - mu * lam[1])   # |L_x| <= mu L_z (2, <= 0)
    lb = np.r_[np.zeros(15), -np.inf, -np.inf, -np.inf]
    ub = np.r_[np.zeros(15), 0.0, 0.0, 0.0]
    return fn, lb, ub


def impact_loss(robot: Robot, q, v_before, v_after) -> float:
    """The kinetic energy a plastic impact takes, 1/2 (v- - v+)^T M(q) (v- - v+) [J]."""
    dv = np.asarray(v_before, float) - np.asarray(v_after, float)
    return float(0.5 * dv @ np.array(robot.f_mass_matrix(q)) @ dv)


def phase_guess(ps, reverse: bool = False) -> Guess:
    """A :class:`Guess` of a solved phase ``ps``, or of it run backwards in time (``reverse``: the rows reversed,
    the rates negated). Rigid-body dynamics with conservative springs are time-reversible, so a reversed push is
    a landing and a reversed flight a descent."""
    tau = (ps.t - ps.t0) / ps.T
    x, u, z = ps.x.copy(), ps.u.copy(), ps.z.copy()
    if reverse:
        tau, x, u, z = 1.0 - tau[::-1], x[::-1], u[::-1], z[::-1]
        x[:, X.dq] *= -1.0
    return Guess(ps.T, tau, x, u, z)


@dataclass
class TouchdownSolution:
    """What a solved motion with a touchdown event holds and says: the collocation solution of its phases
    (named by ``PHASE_NAMES``, the impact between ``BEFORE_IMPACT`` and ``AFTER_IMPACT``), the robot, the guess."""
    collocation: Solution
    robot: Robot
    guess: str
    attempts: list = field(default_factory=list)

    PHASE_NAMES: ClassVar[tuple] = ()
    BEFORE_IMPACT: ClassVar[str] = "descent"
    AFTER_IMPACT: ClassVar[str] = "landing"

    @property
    def success(self) -> bool:
        return self.collocation.success

    @property
    def status(self) -> str:
        return self.collocation.status

    def phase(self, name: str):
        return self.collocation.phases[self.PHASE_NAMES.index(name)]

    @property
    def impulse(self) -> np.ndarray:
        """[L_x, L_z, L_guide] [N s] of the touchdown."""
        return np.asarray(self.collocation.parameters["touchdown"], float).ravel()[:3]

    def impact_energy_lost(self) -> float:
        d, a = self.phase(self.BEFORE_IMPACT), self.phase(self.AFTER_IMPACT)
        return impact_loss(self.robot, d.x[-1, X.q], d.x[-1, X.dq], a.x[0, X.dq])


@dataclass
class LandingSolution(TouchdownSolution):
    """A solved jump-and-land: the collocation solution of the four phases, the jump's part (push and
    flight up) as a :class:`JumpSolution`, the impact's variables and numbers."""
    jump: JumpSolution | None = None
    #: the apex-only optimum the landing started from (the same robot): the price of the landing is against it
    apex_only: JumpSolution | None = None

    PHASE_NAMES: ClassVar[tuple] = PHASE_NAMES

    @property
    def trajectory(self) -> MotionTrajectory:
        return MotionTrajectory.from_collocation(self.collocation, self.robot)

    @property
    def apex_height_m(self) -> float:
        return float(self.phase("flight").x[-1, X["z_G"]])


class LandingProblem(JumpProblem):
    """The four-phase NLP of ``problem.task: jump_and_land`` (API as :class:`JumpProblem`: ``solve``)."""

    def __init__(self, cfg: Config, robot: Robot | None = None, **kw):
        if kw.get("design"):
            raise ValueError("jump_and_land: design quantities as NLP parameters are not supported yet")
        super().__init__(cfg, robot, **kw)

    def _describe(self):
        prob = self._new_problem()
        if prob.solver != "ipopt":
            raise ValueError("jump_and_land: solver.name must be ipopt (the touchdown event links phases 2 and 3 "
                             "through the toe's position, a parameter of the landing's invariant)")
        self._declare_design(prob)
        pr = self.cfg.problem
        push = prob.add_phase(self._phase("stance", pr.stance_torque_rate_weight))
        up = prob.add_phase(self._phase("flight", pr.flight_torque_rate_weight))
        prob.link_states(push, up)
        down = prob.add_phase(self._descent_phase())
        prob.link_states(up, down)
        self._toe_row = {}
        land = prob.add_phase(self._landing_phase())
        la = self.cfg.landing
        fn, lb, ub = impact_rows(self.robot, self.robot.mu * self.landing_friction_factor)
        m, g = self.robot.total_mass, self.robot.g
        index = prob.add_event(down, land, "touchdown", 4, fn, lb, ub,
                               var_lb=[-np.inf, 0.0, -np.inf, -np.inf],
                               var_ub=[np.inf, np.inf if la.max_impulse is None else la.max_impulse, np.inf, np.inf],
                               scale=[m, m, m, 0.1])
        self._toe_row["k"] = index.start + 3
        self._event_rows = index
        if la.objective != "height":
            prob.add_boundary([up], lambda ends: ends[0].xf[X["z_G"]], la.apex_height_min, np.inf,
                              name="the jump to land")
        if la.objective == "peak_force":
            self._peak = prob.add_epigraph("peak_force", land, lambda x, u, z: z[Z["stance"]["f_z"]],
                                           where="points", scale=m * g)
        prob.set_objective(self._objective_of(la.objective, index, m, g))
        return prob

    @property
    def landing_friction_factor(self) -> float:
        """The landing's cone as a share of mu: ``landing.friction_safety_factor``, else the push's."""
        f = self.cfg.landing.friction_safety_factor
        return self.cfg.problem.friction_safety_factor if f is None else f

    def _objective_of(self, kind: str, index: slice, m: float, g: float):
        if kind == "height":
            return lambda ends: self._objective(ends[:2])
        if kind == "peak_force":
            k = self._peak
            return lambda ends: ends[0].p[k] / (m * g)
        if kind == "impulse":          # the schema requires landing.apex_height_min_mm for this objective
            h = self.cfg.landing.apex_height_min
            return lambda ends: ends[0].p[index.start + 1] / (m * np.sqrt(2 * g * h))
        return lambda ends: 0.0          # force rate, negative work: the landing phase's own cost

    def _descent_phase(self, intervals: int | None = None, duration_max: float | None = None) -> Phase:
        """A flight from the apex to touchdown (its end is the event's), the toe above the ground before it;
        ``intervals`` and ``duration_max``: its mesh and longest duration (default the landing's keys)."""
        r, pr, la = self.robot, self.cfg.problem, self.cfg.landing
        N = la.descent_intervals if intervals is None else intervals
        T_max = la.descent_duration_max if duration_max is None else duration_max
        dyn, alg, inv, nc = _phase_functions(r, "flight")
        g0 = self.g0[-nc:]
        inv_shift = ca.Function("inv0_descent", inv.sx_in(), [inv(*inv.sx_in()) - ca.vertcat(ca.DM(g0), 0)])
        ph = self._make_phase("descent", dyn, alg, inv_shift, N,
                              (pr.flight_duration_min, T_max), "flight",
                              mesh=graded_mesh(N, 1.0 / pr.flight_mesh_ratio),
                              w_reg=pr.flight_torque_regularization, rate=pr.flight_torque_rate_weight)
        self._robot_limits(ph)
        ph.add_path(C.toe_above_ground(r.f_positions), 0.0, np.inf, name="toe above ground",
                    where="points-but-last")
        return ph

    def pinned_stance(self, name: str, intervals: int, duration, mu_factor: float, cone_where: str,
                       negative_work_weight: float = 0.0) -> Phase:
        """A stance after the touchdown: the toe pinned at the event's x_toe (the invariant's parameter), the
        push's envelope, ranges, contact margin and a cone of ``mu_factor`` mu held ``cone_where``."""
        r, pr = self.robot, self.cfg.problem
        dyn, alg, inv, nc = _phase_functions(r, "stance")
        rows = self._toe_row

        def inv_pinned(x, u, z, p):
            return inv(x, u, z) - ca.vertcat(p[rows["k"]], self.g0[1], self.g0[2], ca.DM.zeros(nc))
        ph = self._make_phase(name, dyn, alg, inv_pinned, intervals, duration, "stance", mesh=None,
                              w_reg=pr.torque_regularization, rate=pr.stance_torque_rate_weight,
                              negative_work_weight=negative_work_weight)
        self._robot_limits(ph)
        ph.bound_algebraic(pr.min_normal_force, None, index=Z["stance"]["f_z"])
        ph.add_path(C.friction_cone(r.mu * mu_factor), -np.inf, 0.0, name="friction cone", where=cone_where)
        return ph

    def _landing_phase(self) -> Phase:
        """The landing stance (:meth:`pinned_stance`), at rest at its end."""
        r, la = self.robot, self.cfg.landing
        ph = self.pinned_stance("landing", la.stance_intervals, (la.min_duration, la.max_duration),
                                 self.landing_friction_factor, "points",
                                 negative_work_weight=1.0 if la.objective == "negative_work" else 0.0)
        if la.objective == "force_rate":
            mg = r.total_mass * r.g
            ph.add_rate_cost(lambda x, u, z: z[Z["stance"]["f_z"]] / mg, FORCE_RATE_WEIGHT_S, name="df_z/dt")
        rates = list(range(len(X)))[X.joint_rates]
        ph.bound_at("end", "x", rates, 0.0, 0.0)                         # at rest
        zs = Z["stance"]
        ph.bound_at("end", "z", [zs[f"dd{j}"] for j in JOINTS], 0.0, 0.0)  # and staying there
        return ph

    def _make_phase(self, name, dyn, alg, inv, N, dur, kind, mesh, w_reg, rate, negative_work_weight=0.0):
        pr = self.cfg.problem
        u = ca.SX.sym("u", len(U))
        x = ca.SX.sym("x", len(X))
        zs = ca.SX.sym("z", len(Z[kind]))
        cost = w_reg * ca.sumsqr(u)
        if negative_work_weight > 0:
            m, g = self.robot.total_mass, self.robot.g
            h = self.cfg.landing.apex_height_min      # required by the schema for landing.objective negative_work
            w = NEGATIVE_WORK_SMOOTHING_W
            for j, tq in zip(JOINTS, CONTROL_NAMES):
                power = u[U[tq]] * x[X[f"d{j}"]]
                cost = cost + negative_work_weight * 0.5 * (ca.sqrt(power ** 2 + w ** 2) - power) / (m * g * h)
        reg = ca.Function("reg", [x, u, zs], [cost])
        return Phase(name, dyn, N, dur, scheme=self.scheme, algebraic=alg, invariant=inv, mesh=mesh,
                     linear_controls=pr.linear_controls, midpoint_control_weight=pr.midpoint_control_weight,
                     control_rate_weight=rate, differential=DIFFERENTIAL[kind],
                     x_scale=[X_SCALE[n] for n in X], z_scale=[Z_SCALE[n] for n in Z[kind]], u_scale=1.0,
                     running_cost=reg if (w_reg > 0 or negative_work_weight > 0) else None,
                     invariant_at_start=False, state_names=list(STATE_NAMES), control_names=list(CONTROL_NAMES),
                     algebraic_names=list(Z[kind]))

    # ------------------------------------------------------------------------------------------
    #: the index of the descent among the guesses (its last state is the touchdown's)
    DESCENT = 2

    def reversed_guess(self, js: JumpSolution) -> list[Guess]:
        """Guesses of the four phases from a jump's optimum ``js``: its push and flight, then the flight and the
        push reversed in time (:func:`phase_guess`) as the descent and the landing."""
        st, fl = js.collocation.phases[:2]
        landing = self._stance_guess(phase_guess(st, True))
        zs = Z["stance"]
        landing.z[-1, [zs[f"dd{j}"] for j in JOINTS]] = 0.0      # the landing ends at rest (its bound)
        return [phase_guess(st), phase_guess(fl), phase_guess(fl, True), landing]

    def _stance_guess(self, g: Guess) -> Guess:
        """``g`` with f_z at least the stance's contact margin (its bound)."""
        fz = Z["stance"]["f_z"]
        g.z[:, fz] = np.maximum(g.z[:, fz], self.cfg.problem.min_normal_force)
        return g

    def event_guess(self, guesses: list[Guess]) -> np.ndarray:
        """The touchdown's variables for ``guesses``: the impulse of the impact at the descent's last state, and
        the toe's x there."""
        xe = guesses[self.DESCENT].x[-1]
        _, lam, _ = self.robot.impact(xe[X.q], xe[X.dq])
        toe = self.robot.positions(xe[X.q])["toe"]
        return np.r_[lam, toe[0]]

    def solve(self, guess="auto", ipopt_options: dict | None = None, progress=None, from_optimum=None,
              parameters: dict | None = None) -> LandingSolution:
        """From the jump's optimum (solved first by :class:`JumpProblem`, the config's guesses) reversed into a
        landing; or from a given :class:`JumpSolution` (its optimum reversed) or an earlier LandingSolution."""
        opts = self.cfg.solver.options
        opts.update(ipopt_options or {})
        if isinstance(guess, LandingSolution):
            g, name = guess.collocation, "warm start"
            opts.update(self.cfg.solver.warm_start_options)
            params = None
        else:
            js = guess if isinstance(guess, JumpSolution) else JumpProblem(self.cfg, robot=self.robot).solve(
                guess, progress=progress)
            if not js.success:
                from jumpopt.jump.hop import StartSolveFailed
                raise StartSolveFailed(f"the jump's own solve failed ({js.status}): no landing to start from", js)
            g, name = self.reversed_guess(js), f"{js.guess} reversed"
            params = {"touchdown": self.event_guess(g)}
        if self.cfg.landing.objective == "peak_force" and not isinstance(guess, LandingSolution):
            fz = g[3].z[:, Z["stance"]["f_z"]]
            params["peak_force"] = float(fz.max())
        t = time.perf_counter()
        sol = self.ocp.solve(g, opts, parameters=params)
        attempt = {"guess": name, "status": sol.status, "success": sol.success, "objective": sol.objective,
                   "iterations": sol.iterations, "solve_time_s": sol.solve_time,
                   "wall_time_s": time.perf_counter() - t,
                   "jump_height_m": float(sol.phases[1].x[-1, X["z_G"]])}
        if progress is not None:
            progress(attempt)
        jump_part = Solution(phases=list(sol.phases[:2]), objective=sol.objective, status=sol.status,
                             success=sol.success, iterations=sol.iterations, solve_time=sol.solve_time,
                             build_time=sol.build_time, n_variables=sol.n_variables,
                             n_constraints=sol.n_constraints, info=dict(sol.info), parameters=dict(sol.parameters),
                             p=sol.p)
        js2 = JumpSolution(jump_part, JumpTrajectory.from_collocation(jump_part, self.robot), name, [attempt])
        return LandingSolution(sol, self.robot, name, [attempt], jump=js2,
                               apex_only=None if isinstance(guess, LandingSolution) else js)
