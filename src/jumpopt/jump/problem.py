"""The optimal vertical jump (paper §IV-C) as a two-phase collocation problem.

Phase 1, stance; phase 2, flight. In both: states x = [q, v] (q = [x_G, z_G, phi, theta1,
theta2], v = dq/dt), controls u = [tau1, tau2] (actuator torques at the joints), algebraic variables
z = [a, f] (a = d2q/dt2, f the constraint forces) with the constrained dynamics of eqs (28), (32):

    q' = v,  v' = a,
    0 = M(q) a + H(q, v) + G(q) - B u - E(q)^T f        (eq. 28)
    0 = E(q) a + dE/dt v                                 (eq. 32: the constraints at acceleration level)
    0 = g(q) - g0,  0 = E(q) v                           (position and velocity level, every point)

Stance: g = [x_toe, z_toe, x_hip], f = [f_x, f_z, f_guide]; flight: g = [x_hip], f = [f_guide].
The position and velocity constraints are enforced at every collocation point, so the toe never
drifts. To keep the NLP square, the collocation defects apply to the independent coordinates only
(coordinate partitioning): stance theta1, theta2 and their rates; flight everything but x_G; the
dependent coordinates follow from g = g0 and E v = 0 at each point.

Path constraints (small functions in :mod:`jumpopt.jump.constraints`): friction cone and f_z >= 0 in
stance; the motor's torque-speed envelope in both phases; joint ranges as plain bounds (hard stops:
the penalty of eq. 31 is not in the NLP). Linkage: q, v continuous; f_z = 0 (and so f_x = 0) at
takeoff. End: the CoG's apex, dz_G = 0. Objective: eq. (46) or the pure height.

Design parameters (``JumpProblem(cfg, design=...)``): any of :data:`jumpopt.config.design_space.DESIGN` as static
parameters of the NLP, free (the co-design) or fixed (NLP parameters: a sweep without rebuilds); the
spring's enter the inverse dynamics, the gear ratio the motor rows (:func:`jumpopt.jump.constraints.
geared_motor_limits`), and the builder's limits of ``design:`` (spring force, extension, cable slack)
are path rows at every point.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase, Solution
from jumpopt.collocation.transcription import graded_mesh
from jumpopt.config.design_space import DESIGN, SPRING_DESIGN
from jumpopt.config.schema import Config
from jumpopt.jump import constraints as C
from jumpopt.jump.guesses import structured_guess
from jumpopt.jump.objective import inclination_deg_sym, objective_function
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.design import nominal, with_design
from jumpopt.robot.layout import CONTROL_NAMES, DIFFERENTIAL, PHASES, STATE_NAMES, U, X, Z
from jumpopt.robot.model import Robot, robot_of
from jumpopt.robot.motor import motor_speeds

#: typical magnitudes of each variable (inferred from solutions; the NLP works with value / scale)
X_SCALE = {"x_G": 0.1, "z_G": 0.3, "phi": 1, "theta1": 1, "theta2": 1,                 # m, rad
           "dx_G": 1, "dz_G": 3, "dphi": 10, "dtheta1": 10, "dtheta2": 10}             # m/s, rad/s
Z_SCALE = {"ddx_G": 10, "ddz_G": 30, "ddphi": 100, "ddtheta1": 100, "ddtheta2": 100,   # m/s^2, rad/s^2
           "f_x": 10, "f_z": 10, "f_guide": 10}                                          # N


def _phase_functions(robot: Robot, phase: str, spring_column=None, n_p: int = 0):
    """Dynamics, algebraic residual (eqs 28, 32), invariants of one phase. ``spring_column(p)``: the
    spring's design column (model order) from the NLP's parameter column ``p`` (size ``n_p``), when
    any spring quantity is a parameter; None keeps the robot's own spring."""
    zn = Z[phase]
    x = ca.SX.sym("x", len(X))
    u = ca.SX.sym("u", len(U))
    z = ca.SX.sym("z", len(zn))
    q, v = x[X.q], x[X.dq]
    a, f = z[zn.ddq], z[zn.forces]
    E = robot.f_jacobian[phase](q)
    g = robot.f_constraint[phase](q)
    Edv = ca.jtimes(E @ v, q, v)
    dyn = ca.Function(f"dyn_{phase}", [x, u, z], [ca.vertcat(v, a)], ["x", "u", "z"], ["xdot"])
    nc = f.shape[0]
    # M a + H + G by inverse dynamics (the same expression, ~4x cheaper to evaluate and differentiate)
    if spring_column is not None:
        p = ca.SX.sym("p", n_p)
        lhs = robot.f_inverse_dynamics_design(q, v, a, spring_column(p))
    else:
        lhs = robot.f_inverse_dynamics(q, v, a)
    res = ca.cse(ca.vertcat(lhs - ca.DM(robot.B) @ u - E.T @ f, E @ a + Edv))
    if spring_column is not None:
        alg = ca.Function(f"alg_{phase}", [x, u, z, p], [res], ["x", "u", "z", "p"], ["residual"])
    else:
        alg = ca.Function(f"alg_{phase}", [x, u, z], [res], ["x", "u", "z"], ["residual"])
    inv = ca.Function(f"inv_{phase}", [x, u, z], [ca.vertcat(g, E @ v)], ["x", "u", "z"], ["g"])
    return dyn, alg, inv, nc


@dataclass
class JumpSolution:
    """A solved jump: named values of the optimum, its collocation solution, its trajectory view.

    ``collocation`` is the :class:`~jumpopt.collocation.Solution` (phase 0 stance, phase 1 flight);
    ``trajectory`` the :class:`~jumpopt.jump.trajectory.JumpTrajectory` view of it; ``guess`` the guess
    that won and ``attempts`` one record per guess tried.
    """
    collocation: Solution
    trajectory: JumpTrajectory
    guess: str
    attempts: list = field(default_factory=list)
    #: the other guesses' successful optima, best objective first (for a caller that rejects this one)
    runners_up: list = field(default_factory=list, repr=False)
    #: the robot's design quantities of this jump [SI] by name (:data:`jumpopt.config.design_space.DESIGN`)
    design: dict = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.collocation.success

    @property
    def status(self) -> str:
        return self.collocation.status

    @property
    def objective(self) -> float:
        return self.collocation.objective

    @property
    def iterations(self) -> int:
        return self.collocation.iterations

    @property
    def stance(self):
        return self.collocation.phases[0]

    @property
    def flight(self):
        return self.collocation.phases[1]

    @property
    def apex_height_m(self) -> float:
        """The CoG's height above the ground at the apex (the paper's jump height)."""
        return float(self.flight.x[-1, X["z_G"]])

    @property
    def takeoff_time_s(self) -> float:
        return float(self.stance.tf)

    @property
    def apex_time_s(self) -> float:
        return float(self.flight.tf)

    @property
    def inclination_deg(self) -> float:
        """beta at the apex, eqs (43)-(45)."""
        return float(np.rad2deg(self.trajectory.robot.inclination(self.flight.x[-1, X.q])))

    def times(self) -> np.ndarray:
        """Times of the collocation points, stance then flight (the takeoff point appears in both)."""
        return np.concatenate([self.stance.t, self.flight.t])

    def state(self, name: str) -> np.ndarray:
        """A state (``"theta1"``, ``"dz_G"``, ...) at the collocation points of :meth:`times`."""
        return np.concatenate([self.stance.x[:, X[name]], self.flight.x[:, X[name]]])

    def control(self, name: str) -> np.ndarray:
        """A control (``"tau1"``, ``"tau2"``) at the collocation points of :meth:`times`."""
        return np.concatenate([self.stance.u[:, U[name]], self.flight.u[:, U[name]]])

    def algebraic(self, phase: str, name: str) -> np.ndarray:
        """An algebraic variable of one phase (``"f_z"`` in stance, ``"ddphi"``, ...) at its points."""
        ps = self.stance if phase == "stance" else self.flight
        return ps.z[:, Z[phase][name]]


class JumpProblem:
    """Builds the two-phase NLP of the jump for a config (API: build, guesses, solve)."""

    def __init__(self, cfg: Config, robot: Robot | None = None, stance_intervals: int | None = None,
                 flight_intervals: int | None = None, scheme: str | None = None, design: dict | None = None):
        """``design``: design quantities (:data:`jumpopt.config.design_space.DESIGN`) as static parameters of the NLP,
        by name: ``(lb, ub)`` [SI] frees one (the co-design), ``None`` makes it a fixed parameter
        (CasADi's NLP parameter: :meth:`solve`'s ``parameters`` changes it without a rebuild, as
        ``jumpopt sweep`` does). Quantities not named keep the config's values, as constants."""
        self.cfg = cfg
        self.robot = robot or robot_of(cfg.robot)
        self.design = dict(design or {})
        for n in self.design:
            if n not in DESIGN:
                raise ValueError(f"design quantity {n!r}: expected one of {', '.join(DESIGN)}")
        self.design_nominal = nominal(cfg, self.design)
        self.design_rows, self._n_p = {}, 0          # set by _declare_design when the NLP is described
        pr = cfg.problem
        self.scheme = scheme or pr.scheme
        self.n_stance = stance_intervals or pr.stance_intervals
        self.n_flight = flight_intervals or pr.flight_intervals
        self.q0 = self.robot.initial_q(cfg.initial_posture)
        p0 = self.robot.positions(self.q0)
        self.g0 = np.array([p0["toe"][0], p0["toe"][1], p0["hip"][0]])   # stance g = [x_toe, z_toe, x_hip]
        self.ocp = self._describe()

    # ------------------------------------------------------------------------------------------
    def _new_problem(self) -> MultiPhaseProblem:
        sv = self.cfg.solver
        prob = MultiPhaseProblem(symbolic="SX" if sv.expand and not sv.codegen else "MX", solver=sv.name)
        prob.codegen, prob.codegen_dir = sv.codegen, sv.codegen_cache_dir
        return prob

    def _phase(self, name: str, control_rate_weight: float = 0.0) -> Phase:
        """One phase of the jump: its dynamics, mesh, costs, bounds and path constraints."""
        r, cfg = self.robot, self.cfg
        pr = cfg.problem
        if name == "stance":
            N, dur, mesh_ratio = self.n_stance, (pr.stance_duration_min, pr.stance_duration_max), pr.stance_mesh_ratio
        else:
            N, dur, mesh_ratio = self.n_flight, (pr.flight_duration_min, pr.flight_duration_max), pr.flight_mesh_ratio
        rows = self.design_rows
        spring_free = any(n in rows for n in SPRING_DESIGN)
        dyn, alg, inv, nc = _phase_functions(r, name, self._spring_design if spring_free else None, self._n_p)
        g0 = self.g0[-nc:]                    # flight: the guide constraint alone
        inv_shift = ca.Function(f"inv0_{name}", inv.sx_in(), [
            inv(*inv.sx_in()) - ca.vertcat(ca.DM(g0), ca.DM.zeros(nc))])
        # the flight's first point is the stance's last: its guide constraint already holds there
        x_scale = [X_SCALE[n] for n in X]
        z_scale = [Z_SCALE[n] for n in Z[name]]
        u = ca.SX.sym("u", len(U))
        w_reg = pr.torque_regularization if name == "stance" else pr.flight_torque_regularization
        reg = ca.Function("reg", [ca.SX.sym("x", len(X)), u, ca.SX.sym("z", len(Z[name]))],
                          [w_reg * ca.sumsqr(u)])
        ph = Phase(name, dyn, N, dur, scheme=self.scheme, algebraic=alg, invariant=inv_shift,
                   mesh=graded_mesh(N, mesh_ratio), linear_controls=pr.linear_controls,
                   midpoint_control_weight=pr.midpoint_control_weight,
                   control_rate_weight=control_rate_weight,
                   differential=DIFFERENTIAL[name],
                   x_scale=x_scale, z_scale=z_scale, u_scale=1.0,
                   running_cost=reg if w_reg > 0 else None,
                   invariant_at_start=(name == "stance"), state_names=list(STATE_NAMES),
                   control_names=list(CONTROL_NAMES), algebraic_names=list(Z[name]))
        self._robot_limits(ph)
        if name == "stance":
            # f_z >= the contact margin before takeoff (the end-point bound below wins at the last
            # point), a plain bound: an arc at f_z = 0 (a free-fall squat) is optimal but cannot be
            # replayed open loop, since any error lifts the toe off early
            ph.bound_algebraic(pr.min_normal_force, None, index=Z["stance"]["f_z"])
            # guard at takeoff: f_z = 0, as an end-point bound (a constraint row would duplicate
            # the active bound f_z >= 0); the cone then forces f_x = 0 there, so it is stated as a
            # bound too and the cone rows stop one point short
            for idx, value in C.takeoff_guard():
                ph.bound_at("end", "z", idx, value, value)
            ph.add_path(C.friction_cone(r.mu * pr.friction_safety_factor), -np.inf, 0.0, name="friction cone",
                        where="points-but-last")
            ph.add_boundary(C.initial_posture(cfg.initial_posture), 0.0, 0.0, name="initial posture")
        else:
            # the toe stays above the ground in flight (at the points; the verification's fine resample
            # checks between them)
            ph.add_path(C.toe_above_ground(r.f_positions), 0.0, np.inf, name="toe above ground", where="points")
            ph.add_boundary(C.apex(), 0.0, 0.0, name="apex")
            if pr.apex_joint_speed_max is not None:
                v = pr.apex_joint_speed_max
                ph.bound_at("end", "x", list(range(len(X)))[X.joint_rates], -v, v)
        return ph

    def _robot_limits(self, ph: Phase) -> None:
        """What holds in every phase of the robot: the joint ranges, the body-angle band, the motor's
        envelope (eqs 39-41), the builder's spring limits."""
        r, cfg = self.robot, self.cfg
        pr = cfg.problem
        motor = cfg.robot.motor
        rows = self.design_rows
        lo, hi = C.joint_ranges(r, pr)
        ph.bound_states(lo, hi, index=X.joints)                              # joint ranges: bounds
        if pr.joint_ranges_between_points:          # and on the interpolant between the points
            ph.add_path(lambda x, u, z: x[X.joints], lo, hi, name="joint ranges", where="between")
        if pr.body_angle_min is not None or pr.body_angle_max is not None:
            ph.bound_states(pr.body_angle_min, pr.body_angle_max, index=X["phi"])
        if "gear_ratio" in rows:         # the gear a parameter: the envelope as rows in (tau / gamma, gamma dtheta)
            for expr, lb, ub, what in C.geared_motor_limits(motor, rows["gear_ratio"]):
                ph.add_path(expr, lb, ub, name=what, where="points" if what == "motor speed" else "everywhere")
        else:
            # joint speeds within the motor model's domain, |omega_M| <= omega_n (eq. 40-41)
            w_n = motor_speeds(motor)[1] / motor.gear_ratio
            ph.bound_states(-w_n, w_n, index=X.joint_rates)
            ph.bound_controls(-motor.max_joint_torque, motor.max_joint_torque)    # flat top of (40)-(41)
            for expr, lb, ub in C.motor_envelope(motor):
                ph.add_path(expr, lb, ub, name="motor envelope", where="everywhere")
        if cfg.design.has_limits and r.has_spring:
            for expr, lb, ub, what in C.spring_limits(cfg.design, r.f_spring_design, self._spring_design):
                ph.add_path(expr, lb, ub, name=what, where="points")

    def _objective(self, ends):
        """Eq. (46) (or the height) at the last phase's end, the apex."""
        xf = ends[-1].xf
        return objective_function(self.cfg.problem.objective)(
            xf[X["z_G"]], inclination_deg_sym(self.robot.f_inclination, xf[X.q]))

    def _declare_design(self, prob: MultiPhaseProblem, fixed_all: bool = False) -> None:
        """The design quantities as static parameters of ``prob`` (``design_rows``: their rows of p)."""
        self.design_rows = {}
        for n, bounds in self.design.items():
            q = DESIGN[n]
            fixed = bounds is None or fixed_all
            lb, ub = (None, None) if fixed else bounds
            index = prob.add_parameter(n, 1, lb, ub, guess=self.design_nominal[n], scale=q.scale, fixed=fixed)
            self.design_rows[n] = index.start
        self._n_p = prob.n_p

    def _spring_design(self, p):
        """The spring's design column (model order) from the parameter column ``p`` (None: no parameters)."""
        d = self.robot.spring_design_nominal
        return ca.vertcat(*[p[self.design_rows[n]] if n in self.design_rows else d[i]
                            for i, n in enumerate(SPRING_DESIGN)])

    def design_values(self, sol: Solution) -> dict:
        """The design of a solution [SI] by name: every quantity of :data:`~jumpopt.config.design_space.DESIGN` the
        config has, the NLP's parameters where it has them."""
        vals = nominal(self.cfg, [n for n in DESIGN if self.robot.has_spring or n not in SPRING_DESIGN])
        vals.update({n: float(np.asarray(sol.parameters[n]).ravel()[0]) for n in self.design if n in sol.parameters})
        return vals

    def robot_for(self, values: dict) -> Robot:
        """The robot of a design (the problem's own when it is the config's)."""
        if all(abs(values[n] - self.design_nominal[n]) <= 1e-12 * max(1.0, abs(self.design_nominal[n]))
               for n in self.design):
            return self.robot
        return Robot(with_design(self.cfg, {n: values[n] for n in self.design}).robot,
                     spring_width=self.robot.spring_width, guide_friction=self.robot.guide_friction)

    def _describe(self) -> MultiPhaseProblem:
        prob = self._new_problem()
        self._declare_design(prob)
        pr = self.cfg.problem
        rate = {"stance": pr.stance_torque_rate_weight,
                "flight": 0.0 if pr.lexicographic_flight else pr.flight_torque_rate_weight}
        phases = [prob.add_phase(self._phase(name, rate[name])) for name in PHASES]
        prob.link_states(phases[0], phases[1])
        prob.set_objective(self._objective)
        return prob

    def flight_problem(self, x_takeoff, apex_inclination_deg: float | None = None) -> MultiPhaseProblem:
        """The flight alone from a fixed takeoff state, with the flight torque-rate cost: the second
        stage of a solve (``problem.flight_torque_rate_weight_s_per_Nm2`` > 0).

        After takeoff the CoG is ballistic (the guide's force is horizontal), so the takeoff state
        fixes the apex height and the flight's duration; only beta and the toe clearance at the
        apex depend on the flight controls. Re-solving the flight from the optimum's takeoff state
        with a cost on the torques' rate therefore smooths the flight at no cost in height (a
        lexicographic optimum: the height first, then eq. (46)'s beta term plus the flight's
        effort and torque-rate costs). ``apex_inclination_deg``: stage one's beta at the apex; stage
        two keeps beta within ``problem.flight_stage_inclination_band_deg`` of it (eq. 46 weighs beta
        too lightly to hold it against the rate cost).
        """
        prob = self._new_problem()
        rows = self.design_rows
        self._declare_design(prob, fixed_all=True)           # the design of stage one, held
        assert rows == self.design_rows
        ph = self._phase("flight", control_rate_weight=self.cfg.problem.flight_torque_rate_weight)
        x_to = np.asarray(x_takeoff, float)
        ph.bound_at("start", "x", list(range(len(X))), x_to, x_to)
        if apex_inclination_deg is not None:
            band = self.cfg.problem.flight_stage_inclination_band_deg
            ph.add_boundary(C.apex_inclination(self.robot.f_inclination), apex_inclination_deg - band,
                            apex_inclination_deg + band, name="apex inclination band")
        prob.add_phase(ph)
        prob.set_objective(self._objective)
        return prob

    # ------------------------------------------------------------------------------------------
    def structured_guess(self, kind: str) -> list[Guess]:
        """Squat to a knee angle (shallow/medium/deep), then extend to takeoff; then a ballistic flight
        (:func:`jumpopt.jump.guesses.structured_guess`)."""
        return structured_guess(self.cfg, self.robot, kind)

    def smooth_flight(self, sol: Solution, ipopt_options: dict | None = None) -> Solution:
        """Stage two of a solve: the flight of ``sol`` re-solved by :meth:`flight_problem` from its
        takeoff state; returns the stance of ``sol`` joined to the new flight.

        The joined solution keeps stage one's objective (by which guesses are ranked) and adds both
        stages' iterations and times; ``info["flight_stage"]`` records stage two (status, iterations,
        objective) and stage one's apex beta. If stage two fails, ``sol`` is returned unchanged with
        that record (its ``success`` false) and a warning.
        """
        st, fl = sol.phases
        beta1 = float(np.rad2deg(self.robot.inclination(fl.x[-1, X.q])))
        prob = self.flight_problem(st.x[-1], beta1)
        start = Solution(phases=[dataclasses.replace(fl, t0=0.0, t=fl.t - fl.t0)], objective=sol.objective,
                         status=sol.status, success=True, iterations=0, solve_time=0.0, build_time=0.0,
                         n_variables=0, n_constraints=0)
        s2 = prob.solve(start, ipopt_options, parameters={n: sol.parameters[n] for n in self.design})
        record = {"status": s2.status, "success": s2.success, "iterations": s2.iterations,
                  "objective": s2.objective, "solve_time_s": s2.solve_time, "build_time_s": s2.build_time,
                  "weight_s_per_Nm2": self.cfg.problem.flight_torque_rate_weight,
                  "stage_one_apex_inclination_deg": beta1}
        if not s2.success:
            warnings.warn(f"the smooth-flight stage failed ({s2.status}); the flight of stage one is kept",
                          stacklevel=2)
            sol.info["flight_stage"] = record
            return sol
        f2 = s2.phases[0]
        f2 = dataclasses.replace(f2, t0=st.tf, t=f2.t + st.tf)
        joined = Solution(phases=[st, f2], objective=sol.objective, status=sol.status, success=True,
                          iterations=sol.iterations + s2.iterations, solve_time=sol.solve_time + s2.solve_time,
                          build_time=sol.build_time + s2.build_time, n_variables=sol.n_variables,
                          n_constraints=sol.n_constraints, w=None, info=dict(sol.info),
                          parameters=dict(sol.parameters), p=sol.p)
        joined.info["flight_stage"] = record
        return joined

    def solve(self, guess="auto", ipopt_options: dict | None = None, progress=None,
              from_optimum: bool | None = None, parameters: dict | None = None) -> JumpSolution:
        """Solve from the config's structured guesses (keeping the best), or from a given guess.

        ``guess``: "auto" (every guess in ``problem.guesses``), a guess name, a list of
        :class:`Guess` (one per phase), or a :class:`Solution` / :class:`JumpSolution` (a warm start
        from an optimum: only then is ``solver.warm_start_ipopt`` (or ``warm_start_fatrop``) added to the options).
        ``from_optimum=True`` says a list of :class:`Guess` is an earlier optimum too (a result
        file read back), so it gets the warm-start options as well.
        ``parameters``: starting values of the NLP's static parameters by name, if it has any.
        Raises :class:`~jumpopt.collocation.SolverAborted` when IPOPT was stopped (e.g. Ctrl-C).
        """
        opts = self.cfg.solver.options              # IPOPT's or FATROP's (solver.name)
        if isinstance(guess, JumpSolution):
            guess = guess.collocation
        if isinstance(guess, str) and guess == "auto":
            items = [(g, self.structured_guess(g)) for g in self.cfg.problem.guesses]
        elif isinstance(guess, str):
            items = [(guess, self.structured_guess(guess))]
        elif isinstance(guess, Solution) or from_optimum:
            items = [("warm start", guess)]
            opts.update(self.cfg.solver.warm_start_options)
        else:
            items = [("given", guess)]
        opts.update(ipopt_options or {})
        attempts = []
        found = []
        for name, g in items:
            t = time.perf_counter()
            sol = self.ocp.solve(g, opts, parameters=parameters)
            pr = self.cfg.problem
            if sol.success and pr.lexicographic_flight and pr.flight_torque_rate_weight > 0:
                sol = self.smooth_flight(sol, dict(self.cfg.solver.options, **(ipopt_options or {})))
            attempts.append({"guess": name, "status": sol.status, "success": sol.success,
                             "objective": sol.objective, "iterations": sol.iterations,
                             "solve_time_s": sol.solve_time, "wall_time_s": time.perf_counter() - t,
                             "jump_height_m": float(sol.phases[-1].x[-1, X["z_G"]])})
            if "flight_stage" in sol.info:
                attempts[-1]["flight_stage"] = sol.info["flight_stage"]
            if progress is not None:
                progress(attempts[-1])
            found.append((name, sol))
        # successes by objective, then failures (the last iterate of the first failed guess)
        found.sort(key=lambda ns: (not ns[1].success, ns[1].objective if ns[1].success else 0.0))
        ranked = []
        for name, sol in found:
            design = self.design_values(sol)
            ranked.append(JumpSolution(sol, JumpTrajectory.from_collocation(sol, self.robot_for(design)), name,
                                       attempts, design=design))
        for js in ranked:
            js.collocation.info["attempts"] = attempts
        best = ranked[0]
        best.runners_up = [js for js in ranked[1:] if js.success]
        return best
