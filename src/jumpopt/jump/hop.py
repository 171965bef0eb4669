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
from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from jumpopt.collocation import Guess, Phase
from jumpopt.config.schema import ConfigError
from jumpopt.jump import constraints as C
from jumpopt.jump.landing import LandingProblem, TouchdownSolution, impact_rows, phase_guess
from jumpopt.jump.problem import JumpProblem, JumpSolution
from jumpopt.robot.layout import JOINTS, U, X, Z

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
class HopSolution(TouchdownSolution):
    """A solved periodic hop: the collocation solution of its three phases and the impact's variables."""
    start: JumpSolution | None = None          # the jump's optimum it started from

    PHASE_NAMES: ClassVar[tuple] = PHASE_NAMES
    AFTER_IMPACT: ClassVar[str] = "stance"

    @property
    def apex_height_m(self) -> float:
        return float(self.phase("descent").x[0, X["z_G"]])

    @property
    def period_s(self) -> float:
        return float(sum(ps.T for ps in self.collocation.phases))

    def periodicity_residual(self) -> float:
        """max |x(end of the flight up) - x(start of the descent)| over the states (SI)."""
        return float(np.abs(self.phase("flight").x[-1, :] - self.phase("descent").x[0, :]).max())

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


@dataclass(frozen=True)
class HopPlan:
    """One period of a hop as a controller reads it, on the period's clock (0 at the apex): ``sample(t, phase)`` of
    the joint-space signals within one of the phases ``"descent"`` [0, t_touchdown], ``"stance"`` [t_touchdown,
    t_takeoff] and ``"flight"`` [t_takeoff, period] (a time outside its phase is clamped to it). Made from a
    :class:`HopSolution` (the collocation interpolant) or from a hop folder's table (``hop.csv``, linear between its
    rows): the two agree to the table's resolution."""
    t_touchdown: float
    t_takeoff: float
    period: float
    apex_height_m: float
    _phases: dict           # name -> (t (n,), x (n, nx), u (n, nu)) on a grid, or a sampler
    _sampler: object = None

    def sample(self, t, phase: str) -> dict:
        """q (n, 5), dq (n, 5), tau (n, 2) at the times ``t`` of ``phase``."""
        ts = np.atleast_1d(np.asarray(t, float))
        lo, hi = {"descent": (0.0, self.t_touchdown), "stance": (self.t_touchdown, self.t_takeoff),
                  "flight": (self.t_takeoff, self.period)}[phase]
        ts = np.clip(ts, lo, hi)
        if self._sampler is not None:
            x, u = self._sampler(ts, phase)
        else:
            tp, xp, up = self._phases[phase]
            x = np.column_stack([np.interp(ts, tp, xp[:, i]) for i in range(xp.shape[1])])
            u = np.column_stack([np.interp(ts, tp, up[:, i]) for i in range(up.shape[1])])
        return {"q": x[:, X.q], "dq": x[:, X.dq], "tau": u}

    def start_state(self) -> np.ndarray:
        """The state [q, dq] at the apex (the period's start)."""
        s = self.sample([0.0], "descent")
        return np.r_[s["q"][0], s["dq"][0]]

    @classmethod
    def from_solution(cls, sol: HopSolution) -> HopPlan:
        phases = {n: sol.phase(n) for n in PHASE_NAMES}

        def sampler(ts, phase):
            ps = phases[phase]
            xu = [ps.sample(float(t))[:2] for t in ts]
            return np.array([a for a, _ in xu]), np.array([b for _, b in xu])
        return cls(float(phases["descent"].tf), float(phases["stance"].tf), float(phases["flight"].tf),
                   sol.apex_height_m, {}, sampler)

    @classmethod
    def from_table(cls, t, phase, x, u) -> HopPlan:
        """From a table's columns: t [s] on the period's clock, the phase's name per row, the states (rows, nx) and
        the torques (rows, nu), each phase's rows in time order (both sides of a switch present)."""
        t, phase, x, u = np.asarray(t, float), np.asarray(phase, str), np.asarray(x, float), np.asarray(u, float)
        parts = {}
        for n in PHASE_NAMES:
            m = phase == n
            if m.sum() < 2:
                raise ValueError(f"hop table: phase {n!r} has {int(m.sum())} rows (expected at least 2)")
            parts[n] = (t[m], x[m], u[m])
        return cls(float(parts["descent"][0][-1]), float(parts["stance"][0][-1]), float(parts["flight"][0][-1]),
                   float(parts["descent"][1][0, X["z_G"]]), parts)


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
        """The stance (:meth:`~jumpopt.jump.landing.LandingProblem.pinned_stance`, the push's cone) to takeoff."""
        pr, hp = self.cfg.problem, self.cfg.hop
        ph = self.pinned_stance("stance", hp.stance_intervals, (hp.stance_duration_min, hp.stance_duration_max),
                                 pr.friction_safety_factor, "points-but-last")
        for idx, value in C.takeoff_guard():
            ph.bound_at("end", "z", idx, value, value)
        return ph

    def _cost(self, ph: Phase) -> Phase:
        """The phase's running cost plus the hop's objective integrand / (m g h), h the rise from the config's squat
        to the apex (a scale of the objective only; the figures reported are :func:`hop_energy`'s)."""
        hp, r = self.cfg.hop, self.robot
        x, u, z = ca.SX.sym("x", ph.nx), ca.SX.sym("u", ph.nu), ca.SX.sym("z", ph.nz)
        z0 = float(r.initial_q(self.cfg.initial_posture)[X["z_G"]])
        if hp.apex_height <= z0:       # no hop repeats an apex below the squat (and the scale would flip the cost)
            raise ConfigError(f"hop.apex_height_mm = {hp.apex_height * 1e3:g}: expected a height above the "
                              f"initial posture's CoG ({z0 * 1e3:.1f} mm)")
        mgh = r.total_mass * r.g * (hp.apex_height - z0)
        ph.add_running_cost(ca.Function(f"hop_cost_{ph.name}", [x, u, z],
                                        [hop_cost_rate(hp.objective, r.params, x, u, hp.power_smoothing) / mgh]))
        return ph

    # ------------------------------------------------------------------------------------------
    DESCENT = 0

    def jump_guess(self, js: JumpSolution) -> list[Guess]:
        """Guesses of the three phases from a jump's optimum: its flight reversed (the descent), its push reversed
        then its push (the stance: down into the squat and up again), its flight (the flight up)."""
        st, fl = js.collocation.phases[:2]
        a, b = phase_guess(st, True), phase_guess(st)
        on = slice(1, None)           # the push's points after its first (the reversed push's last)
        stance = Guess(2 * st.T, np.r_[0.5 * a.tau, 0.5 + 0.5 * b.tau[on]], np.r_[a.x, b.x[on]],
                       np.r_[a.u, b.u[on]], np.r_[a.z, b.z[on]])
        return [phase_guess(fl, True), self._stance_guess(stance), phase_guess(fl)]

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
