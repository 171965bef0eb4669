"""A periodic hop (issue 32, ``problem.task: hop``): one period of a vertical hopping orbit, apex to apex.

Three phases on one :class:`~jumpopt.collocation.MultiPhaseProblem`:

0. **descent**: a flight from the apex (its start: the CoG at ``hop.apex_height_mm``) down to touchdown, the toe
   above the ground at its points but the last (the landing task's descent);
1. **stance**: the toe pinned where it landed (x_toe a variable of the impact), the push's rows (the cone, f_z >=
   ``problem.min_normal_force_N``, the envelope, the ranges), landing and pushing again in one stance, which ends
   at takeoff (f_z = 0 and f_x = 0, the jump's guard);
2. **flight up** to the apex (the jump's flight: the toe above the ground, dz_G = 0 at its end).

**Touchdown** is the landing task's event (:func:`jumpopt.jump.landing.impact_rows`): a plastic impact with the
impulse [L_x, L_z, L_guide] and the toe's position as its variables. **Periodicity** is the collocation layer's
:meth:`~jumpopt.collocation.MultiPhaseProblem.add_periodic`: every state at the end of the flight up equals the
state at the start of the descent (height, body angle, joint angles and every rate), so the hop repeats.

Objectives (``hop.objective``), per hop over the whole period (scaled by m g h, h the rise from the config's squat
to the apex; :func:`hop_energy` reports each energy and its dimensionless cost of transport per m g h with h the
fall from the apex to touchdown):
``positive_work`` (sum over the joints of a smooth max(0, tau dtheta)), ``heat`` (the motors' I^2 R with
I = tau / (gamma K_T), eq. 19), ``electrical`` (a smooth max(0, tau dtheta + I^2 R) per motor: regeneration off).
The exact figures (no smoothing) are reported by :func:`hop_energy`.

The guess is a jump's optimum (solved first, the config's guesses): its flight reversed as the descent, its push
reversed (a landing to the squat) then its push as the stance, its flight as the flight up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from jumpopt.collocation import Guess, Phase, Solution
from jumpopt.jump import constraints as C
from jumpopt.jump.landing import LandingProblem, impact_rows
from jumpopt.jump.problem import JumpProblem, JumpSolution, _phase_functions
from jumpopt.robot.layout import JOINTS, U, X, Z
from jumpopt.robot.model import Robot

PHASE_NAMES = ("descent", "stance", "flight")


class StartSolveFailed(RuntimeError):
    """The jump's optimum a hop (or a landing) starts from could not be solved: no periodic hop was attempted."""

    def __init__(self, message: str, start):
        super().__init__(message)
        self.start = start          # the failed JumpSolution
HOP_COSTS = ("positive_work", "heat", "electrical")


def joint_powers(robot_params, x, u):
    """Per joint (hip, knee): the mechanical power tau dtheta [W] and the motor's heat I^2 R [W] (eq. 19, the
    joint torque tau = gamma K_T I)."""
    m = robot_params.motor
    out = []
    for j, tq in zip(JOINTS, ("tau1", "tau2")):
        tau, w = u[U[tq]], x[X[f"d{j}"]]
        current = tau / (m.gear_ratio * m.torque_constant)
        out.append((tau * w, current ** 2 * m.resistance))
    return out


def hop_cost_rate(kind: str, robot_params, x, u, width: float):
    """The integrand of ``hop.objective`` ``kind`` [W] (smooth where it takes one sign of a power)."""
    def pos(p):
        return 0.5 * (ca.sqrt(p ** 2 + width ** 2) + p)
    total = 0
    for mech, heat in joint_powers(robot_params, x, u):
        total = total + (pos(mech) if kind == "positive_work" else heat if kind == "heat" else pos(mech + heat))
    return total


@dataclass
class HopSolution:
    """A solved periodic hop: the collocation solution of its three phases and the impact's variables."""
    collocation: Solution
    robot: Robot
    guess: str
    attempts: list = field(default_factory=list)
    start: JumpSolution | None = None          # the jump's optimum it started from

    @property
    def success(self) -> bool:
        return self.collocation.success

    @property
    def status(self) -> str:
        return self.collocation.status

    def phase(self, name: str):
        return self.collocation.phases[PHASE_NAMES.index(name)]

    @property
    def impulse(self) -> np.ndarray:
        """[L_x, L_z, L_guide] [N s] of the touchdown."""
        return np.asarray(self.collocation.parameters["touchdown"], float).ravel()[:3]

    @property
    def apex_height_m(self) -> float:
        return float(self.phase("descent").x[0, X["z_G"]])

    @property
    def period_s(self) -> float:
        return float(sum(ps.T for ps in self.collocation.phases))

    def periodicity_residual(self) -> float:
        """max |x(end of the flight up) - x(start of the descent)| over the states (SI)."""
        return float(np.abs(self.phase("flight").x[-1, :] - self.phase("descent").x[0, :]).max())

    def impact_energy_lost(self) -> float:
        d, st = self.phase("descent"), self.phase("stance")
        q, vm, vp = d.x[-1, X.q], d.x[-1, X.dq], st.x[0, X.dq]
        dv = vm - vp
        return float(0.5 * dv @ np.array(self.robot.f_mass_matrix(q)) @ dv)

    def sample(self, n: int = 120) -> dict:
        """The period on a grid of ``n`` points per phase: t [s], the phase's name, x, u, and f_z [N] (0 in
        flight); touchdown and takeoff on both sides."""
        t, ph, xs, us, fz = [], [], [], [], []
        for name, ps in zip(PHASE_NAMES, self.collocation.phases):
            for ti in np.linspace(ps.t0, ps.tf, n):
                x, u, z = ps.sample(float(ti))
                t.append(ti), ph.append(name), xs.append(x), us.append(u)
                fz.append(float(z[Z["stance"]["f_z"]]) if name == "stance" else 0.0)
        return {"t": np.array(t), "phase": np.array(ph), "x": np.array(xs), "u": np.array(us), "f_z": np.array(fz)}

    def fall_height_m(self) -> float:
        """The apex height above the CoG at touchdown."""
        return self.apex_height_m - float(self.phase("descent").x[-1, X["z_G"]])


def hop_energy(sol: HopSolution) -> dict:
    """Per hop, exact (no smoothing) by each phase's own quadrature: the motors' positive and negative mechanical
    work, their heat, the electrical energy with regeneration off, the impact's loss; each cost of transport
    (energy / (m g h), h the fall height); and the energy audit of the period: the motors' net work = the impact's
    loss + the change of K + U from the start to the end (zero to the periodicity residual)."""
    from jumpopt.collocation.transcription import scheme
    r = sol.robot
    params = r.params
    pos = neg = heat = elec = 0.0
    for ps in sol.collocation.phases:
        sch = scheme(ps.scheme)
        s = sch.points_per_interval
        P = np.zeros((len(ps.t), 2))
        Hh = np.zeros((len(ps.t), 2))
        for i in range(len(ps.t)):
            for k, (mech, h) in enumerate(joint_powers(params, ps.x[i], ps.u[i])):
                P[i, k], Hh[i, k] = float(mech), float(h)
        for k in range(ps.intervals):
            for w, j in zip(sch.quadrature(ps.h[k]), range(s * k, s * k + s + 1)):
                pos += w * np.maximum(P[j], 0).sum()
                neg += w * np.minimum(P[j], 0).sum()
                heat += w * Hh[j].sum()
                elec += w * np.maximum(P[j] + Hh[j], 0).sum()
    loss = sol.impact_energy_lost()
    first, last = sol.phase("descent").x[0, :], sol.phase("flight").x[-1, :]
    dE = float(sum(r.f_energy(last[X.q], last[X.dq])[:2])) - float(sum(r.f_energy(first[X.q], first[X.dq])[:2]))
    mgh = r.total_mass * r.g * sol.fall_height_m()
    return {"motor_positive_work_J": pos, "motor_negative_work_J": neg, "heat_J": heat,
            "electrical_no_regeneration_J": elec, "impact_energy_lost_J": loss,
            "fall_height_m": sol.fall_height_m(),
            "cost_of_transport": {"positive_work": pos / mgh, "heat": heat / mgh, "electrical": elec / mgh},
            "energy_change_J": dE, "audit_residual_J": pos + neg - loss - dE,
            "audit_residual_rel": abs(pos + neg - loss - dE) / max(pos, 1e-12)}


class HopProblem(LandingProblem):
    """The three-phase periodic NLP of ``problem.task: hop`` (API as :class:`JumpProblem`: ``solve``)."""

    def _describe(self):
        prob = self._new_problem()
        if prob.solver != "ipopt":
            raise ValueError("hop: solver.name must be ipopt (the period couples the last phase to the first)")
        self._declare_design(prob)
        pr, hp = self.cfg.problem, self.cfg.hop
        self._toe_row = {}
        down = prob.add_phase(self._cost(self._descent_phase(hp.descent_intervals, hp.descent_duration_max)))
        stance = prob.add_phase(self._cost(self._hop_stance()))
        up = prob.add_phase(self._cost(self._phase("flight", pr.flight_torque_rate_weight)))
        fn, lb, ub = impact_rows(self.robot, self.robot.mu * pr.friction_safety_factor)     # the push's cone
        m = self.robot.total_mass
        index = prob.add_event(down, stance, "touchdown", 4, fn, lb, ub,
                               var_lb=[-np.inf, 0.0, -np.inf, -np.inf], scale=[m, m, m, 0.1])
        self._toe_row["k"] = index.start + 3
        prob.link_states(stance, up)
        prob.add_periodic(down, up)
        prob.add_boundary([down], lambda ends: ends[0].x0[X["z_G"]], hp.apex_height, hp.apex_height,
                          name="the apex the hop repeats")
        prob.set_objective(lambda ends: 0.0)             # the hop's cost is the phases' running cost
        return prob

    def _hop_stance(self) -> Phase:
        """The stance: the toe pinned at the event's x_toe (the landing's invariant), the push's rows, to
        takeoff."""
        r, pr, hp = self.robot, self.cfg.problem, self.cfg.hop
        dyn, alg, inv, nc = _phase_functions(r, "stance")
        rows = self._toe_row

        def inv_pinned(x, u, z, p):
            return inv(x, u, z) - ca.vertcat(p[rows["k"]], self.g0[1], self.g0[2], ca.DM.zeros(nc))
        ph = self._make_phase("stance", dyn, alg, inv_pinned, hp.stance_intervals,
                              (hp.stance_duration_min, hp.stance_duration_max), "stance", mesh=None,
                              w_reg=pr.torque_regularization, rate=pr.stance_torque_rate_weight)
        self._robot_limits(ph)
        ph.bound_algebraic(pr.min_normal_force, None, index=Z["stance"]["f_z"])
        for idx, value in C.takeoff_guard():
            ph.bound_at("end", "z", idx, value, value)
        ph.add_path(C.friction_cone(r.mu * pr.friction_safety_factor), -np.inf, 0.0, name="friction cone",
                    where="points-but-last")
        return ph

    def _cost(self, ph: Phase) -> Phase:
        """The phase's running cost plus the hop's objective integrand / (m g h), h the rise from the config's squat
        to the apex (a scale of the objective only; the figures reported are :func:`hop_energy`'s)."""
        hp, r = self.cfg.hop, self.robot
        x, u, z = ca.SX.sym("x", ph.nx), ca.SX.sym("u", ph.nu), ca.SX.sym("z", ph.nz)
        z0 = float(r.initial_q(self.cfg.initial_posture)[X["z_G"]])
        mgh = r.total_mass * r.g * (hp.apex_height - z0)
        ph.add_running_cost(ca.Function(f"hop_cost_{ph.name}", [x, u, z],
                                        [hop_cost_rate(hp.objective, r.params, x, u, hp.power_smoothing) / mgh]))
        return ph

    # ------------------------------------------------------------------------------------------
    def jump_guess(self, js: JumpSolution) -> list[Guess]:
        """Guesses of the three phases from a jump's optimum: its flight reversed (the descent), its push reversed
        then its push (the stance: down into the squat and up again), its flight (the flight up)."""
        st, fl = js.collocation.phases[:2]

        def parts(ps, reverse):
            tau = (ps.t - ps.t0) / ps.T
            x, u, z = ps.x.copy(), ps.u.copy(), ps.z.copy()
            if reverse:
                tau, x, u, z = 1.0 - tau[::-1], x[::-1], u[::-1], z[::-1]
                x[:, X.dq] *= -1.0
            return tau, x, u, z
        down = Guess(fl.T, *parts(fl, True))
        up = Guess(fl.T, *parts(fl, False))
        ta, xa, ua, za = parts(st, True)
        tb, xb, ub, zb = parts(st, False)
        stance = Guess(2 * st.T, np.r_[0.5 * ta, 0.5 + 0.5 * tb[1:]], np.r_[xa, xb[1:]], np.r_[ua, ub[1:]],
                       np.r_[za, zb[1:]])
        fz = Z["stance"]["f_z"]
        stance.z[:, fz] = np.maximum(stance.z[:, fz], self.cfg.problem.min_normal_force)
        return [down, stance, up]

    def event_guess(self, guesses: list[Guess]) -> np.ndarray:
        xe = guesses[0].x[-1]
        _, lam, _ = self.robot.impact(xe[X.q], xe[X.dq])
        toe = self.robot.positions(xe[X.q])["toe"]
        return np.r_[lam, toe[0]]

    def solve(self, guess="auto", ipopt_options: dict | None = None, progress=None, from_optimum=None,
              parameters: dict | None = None) -> HopSolution:
        """From a jump's optimum (solved first by :class:`JumpProblem`, the config's guesses) made into a hop; or
        from a given :class:`JumpSolution` or an earlier :class:`HopSolution` (a warm start)."""
        opts = self.cfg.solver.options
        opts.update(ipopt_options or {})
        js = None
        if isinstance(guess, HopSolution):
            g, name, params = guess.collocation, "warm start", None
            opts.update(self.cfg.solver.warm_start_options)
        else:
            js = guess if isinstance(guess, JumpSolution) else JumpProblem(self.cfg, robot=self.robot).solve(
                guess, progress=progress)
            if not js.success:
                raise StartSolveFailed(f"the jump's own solve failed ({js.status}): no hop to start from", js)
            g, name = self.jump_guess(js), f"{js.guess} as a hop"
            params = {"touchdown": self.event_guess(g)}
        t = time.perf_counter()
        sol = self.ocp.solve(g, opts, parameters=params)
        attempt = {"guess": name, "status": sol.status, "success": sol.success, "objective": sol.objective,
                   "iterations": sol.iterations, "solve_time_s": sol.solve_time,
                   "wall_time_s": time.perf_counter() - t,
                   "jump_height_m": float(sol.phases[0].x[0, X["z_G"]])}      # the apex the hop repeats
        if progress is not None:
            progress(attempt)
        return HopSolution(sol, self.robot, name, [attempt], start=js)
