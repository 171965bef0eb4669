"""Event-driven forward simulation of the jump (paper §IV-B, IV-C, Fig. 9).

Stance (toe pinned, hip on the guide) is integrated until the vertical ground force turns negative
(takeoff, f_z < 0), then flight (guide only) until the CoG's apex (dz_G = 0). The paper's slip rule
applies during stance: while f_z >= 5 N, |f_x| > mu f_z ends the run with status ``"slip"``. Every
event is located by scipy's root finding on a continuous event function, not by sampling:

* takeoff: f_z(t) = 0 crossing downward;
* slip: max(f_min - f_z, mu f_z - |f_x|) = 0 crossing downward (positive while no slip);
* fell: the hip comes within ``fall_height`` of the ground in stance, or the toe touches down in
  flight before the apex;
* apex: dz_G = 0 crossing downward in flight.

The right-hand side is one compiled CasADi Function per phase (KKT solve of eqs 32-34 inside), so
no symbolic work happens per call. Defaults mirror the paper's ode45 settings (RK45, rtol 1e-3,
atol 1e-3); the same code verifies optimal controls at tight tolerances.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from .layout import FORCE_NAMES, Q, X
from .layout import F as FORCES
from .model import POINTS, Robot
from .motor import saturate

FX, FZ = FORCES["f_x"], FORCES["f_z"]

STATUSES = ("apex", "slip", "timeout", "fell")     #: SimResult.status values


class _Budget(Exception):
    """The run used up its rhs-evaluation budget."""


def _phase_rhs(robot: Robot, phase: str) -> ca.Function:
    x = ca.SX.sym("x", len(X))
    tau = ca.SX.sym("tau", robot.B.shape[1])
    ddq, f = robot.f_forward[phase](x[X.q], x[X.dq], tau)
    f3 = ca.SX.zeros(len(FORCES))           # [f_x, f_z, f_guide] in both phases
    for i, name in enumerate(FORCE_NAMES[phase]):
        f3[FORCES[name]] = f[i]
    pts = robot.f_positions(x[X.q])
    hip_z, toe_z = pts[POINTS.index("hip")][1], pts[POINTS.index("toe")][1]
    return ca.Function(f"rhs_{phase}", [x, tau], [ca.vertcat(x[X.dq], ddq), f3, ca.vertcat(hip_z, toe_z)],
                       ["x", "tau"], ["xdot", "f", "heights"])


@dataclass
class SimResult:
    """A simulated jump. Arrays are per sample (rows); ``f`` columns are [f_x, f_z, f_guide]."""
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    phase: np.ndarray
    status: str
    events: dict = field(default_factory=dict)
    nfev: int = 0
    _dense: list = field(default_factory=list, repr=False)

    @property
    def takeoff_time(self) -> float | None:
        return self.events.get("takeoff")

    @property
    def apex_time(self) -> float | None:
        return self.events.get("apex")

    @property
    def apex_height(self) -> float:
        """The CoG's height above the ground at the apex (or at the end of the run)."""
        return float(self.q[-1, Q["z_G"]])

    def state_at(self, t: float, phase: str | None = None) -> np.ndarray:
        """Interpolated state [q, dq] from the integrator's dense output (of ``phase``'s segment, if
        given: at a phase switch both segments hold the instant)."""
        for ph, t0, t1, sol in self._dense:
            if t0 - 1e-12 <= t <= t1 + 1e-12 and phase in (None, ph):
                return sol(t)
        raise ValueError(f"t = {t} outside the simulated interval")


class Simulator:
    """Compiled phase dynamics of one robot, reused across many runs (e.g. a multistart)."""

    def __init__(self, robot: Robot, rtol: float = 1e-3, atol: float = 1e-3, method: str = "RK45",
                 slip_force_min: float = 5.0, fall_height: float = 0.03, saturating: bool = True,
                 max_rhs: int | None = None):
        """``max_rhs``: default budget of rhs evaluations per run (past it: status "timeout")."""
        self.robot = robot
        self.rtol, self.atol, self.method = rtol, atol, method
        self.slip_force_min = slip_force_min        # §IV-C: slip detected only while f_z >= 5 N
        self.fall_height = fall_height
        self.saturating = saturating
        self.max_rhs = max_rhs
        self.rhs = {ph: _phase_rhs(robot, ph) for ph in ("stance", "flight")}
        self.motor = robot.params.motor

    def actuator(self, tau_fn, t, x):
        """The joint torque the actuators deliver: the command, saturated if the model says so."""
        tau = np.asarray(tau_fn(t), float).ravel()
        if self.saturating:
            tau = saturate(self.motor, tau, x[X.joint_rates])
        return tau

    def run(self, tau_fn: Callable[[float], np.ndarray], q0, dq0=None, t_max: float = 1.0,
            max_step: float = np.inf, max_rhs: int | None = -1) -> SimResult:
        """Simulate from (q0, dq0) under commanded joint torques ``tau_fn(t)`` until apex/slip/fall/t_max.

        ``max_rhs``: this run's rhs budget (None: unlimited; default: the simulator's).
        """
        budget = self.max_rhs if max_rhs == -1 else max_rhs
        q0 = np.asarray(q0, float)
        x0 = np.concatenate([q0, np.zeros_like(q0) if dq0 is None else np.asarray(dq0, float)])
        mu = self.robot.mu
        nfev = [0]
        memo: dict = {}

        def evaluate(phase, t, x):
            key = (phase, t, x.tobytes())
            if key in memo:
                return memo[key]
            tau = self.actuator(tau_fn, t, x)
            xdot, f, h = self.rhs[phase](x, tau)
            nfev[0] += 1
            if budget is not None and nfev[0] > budget:
                raise _Budget()
            out = (np.asarray(xdot).ravel(), np.asarray(f).ravel(), np.asarray(h).ravel(), tau)
            if len(memo) > 64:
                memo.clear()
            memo[key] = out
            return out

        def term(fun, direction=-1):
            fun.terminal = True
            fun.direction = direction
            return fun

        def ev_takeoff(t, x):
            return evaluate("stance", t, x)[1][FZ]

        def ev_slip(t, x):
            f = evaluate("stance", t, x)[1]
            return max(self.slip_force_min - f[FZ], mu * f[FZ] - abs(f[FX]))

        def ev_fall(t, x):
            return evaluate("stance", t, x)[2][0] - self.fall_height

        def ev_apex(t, x):
            return x[X["dz_G"]]

        def ev_touchdown(t, x):
            return evaluate("flight", t, x)[2][1] + 1e-6

        stance_events = [term(ev_takeoff), term(ev_slip), term(ev_fall)]
        flight_events = [term(ev_apex), term(ev_touchdown)]
        def integrate(phase, t0, x0, evs, t_end=None):
            t1 = t_max if t_end is None else t_end
            return solve_ivp(lambda t, x: evaluate(phase, t, x)[0], (t0, t1), x0, method=self.method,
                             rtol=self.rtol, atol=self.atol, events=evs, dense_output=True,
                             max_step=max_step)

        def body():
            segs = []
            events: dict = {}
            status = "timeout"
            f_start = evaluate("stance", 0.0, x0)[1]
            if f_start[FZ] >= self.slip_force_min and abs(f_start[FX]) > mu * f_start[FZ]:
                sol = integrate("stance", 0.0, x0, stance_events, t_end=0.0)
                segs.append(("stance", sol))
                events["slip"] = 0.0
                return self._collect(segs, tau_fn, events, "slip", nfev[0])
            sol = integrate("stance", 0.0, x0, stance_events)
            segs.append(("stance", sol))
            flight_from = None
            if sol.status == 1:
                which = [i for i, te in enumerate(sol.t_events) if len(te)]
                i = which[0]
                if i == 0:
                    events["takeoff"] = float(sol.t_events[0][0])
                    flight_from = (events["takeoff"], sol.y_events[0][0])
                elif i == 1:
                    events["slip"] = float(sol.t_events[1][0])
                    status = "slip"
                else:
                    events["fell"] = float(sol.t_events[2][0])
                    status = "fell"
            if flight_from is not None:
                t0, xf = flight_from
                if xf[X["dz_G"]] <= 0:          # left the ground descending: apex already passed
                    events["apex"] = t0
                    status = "apex"
                else:
                    sol2 = integrate("flight", t0, xf, flight_events)
                    segs.append(("flight", sol2))
                    if sol2.status == 1:
                        if len(sol2.t_events[0]):
                            events["apex"] = float(sol2.t_events[0][0])
                            status = "apex"
                        else:
                            events["fell"] = float(sol2.t_events[1][0])
                            status = "fell"
            return self._collect(segs, tau_fn, events, status, nfev[0])

        try:
            return body()
        except _Budget:
            return SimResult(t=np.array([0.0]), q=x0[None, X.q], dq=x0[None, X.dq],
                             tau=np.zeros((1, self.robot.B.shape[1])), f=np.zeros((1, len(FORCES))),
                             phase=np.array(["stance"]), status="timeout",
                             events={"budget": nfev[0]}, nfev=nfev[0])

    def run_phase(self, phase: str, tau_fn, x0, t_end: float, t_eval=None):
        """Integrate one phase from t = 0 to ``t_end`` with no events (for checks and tests)."""
        def rhs(t, x):
            return np.asarray(self.rhs[phase](x, self.actuator(tau_fn, t, x))[0]).ravel()
        return solve_ivp(rhs, (0.0, t_end), np.asarray(x0, float), method=self.method, rtol=self.rtol,
                         atol=self.atol, t_eval=t_eval, dense_output=True)

    def _collect(self, segs, tau_fn, events, status, nfev) -> SimResult:
        ts, xs, fs, taus, phases, dense = [], [], [], [], [], []
        for phase, sol in segs:
            t = sol.t
            x = sol.y.T
            # the event state ends the segment exactly
            for te, ye in zip(sol.t_events, sol.y_events):
                if len(te):
                    t = np.append(t[t < te[0]], te[0])
                    x = np.vstack([x[: len(t) - 1], ye[0]])
                    break
            for ti, xi in zip(t, x):
                tau = self.actuator(tau_fn, ti, xi)
                _, f, _ = self.rhs[phase](xi, tau)
                fs.append(np.asarray(f).ravel())
                taus.append(tau)
            ts.append(t)
            xs.append(x)
            phases += [phase] * len(t)
            dense.append((phase, float(t[0]), float(t[-1]), sol.sol))
        t = np.concatenate(ts)
        x = np.vstack(xs)
        return SimResult(t=t, q=x[:, X.q], dq=x[:, X.dq], tau=np.array(taus), f=np.array(fs),
                         phase=np.array(phases), status=status, events=events, nfev=nfev, _dense=dense)


def simulate(robot: Robot, tau_fn, q0, dq0=None, t_max: float = 1.0, **kw) -> SimResult:
    """One-off convenience wrapper around :class:`Simulator`."""
    return Simulator(robot, **kw).run(tau_fn, q0, dq0, t_max=t_max)
