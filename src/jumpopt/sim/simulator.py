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

With ``land=True`` (issue 31) the run goes on through the landing: the apex is recorded but not terminal,
and the flight ends at **touchdown** (the toe's height crosses 0 descending; before the apex it is still
"fell"). There the plastic impact of :meth:`Robot.impact` (the same law as the plans') maps dq- to dq+,
and a third phase, ``"landing"``, integrates the stance dynamics with the toe pinned where it landed,
until one of

* bounce: f_z(t) = 0 crossing downward (the toe leaves the ground again), status ``"bounce"``;
* slip and fell: as in stance (a touchdown impulse outside the friction cone, |L_x| > mu L_z, is a slip at
  the touchdown: the toe could not stick);

or ``t_max``, status ``"landed"``.

With ``hops=k`` (issue 32, a hopping run; implies ``land``) the toe leaving the ground in the landing stance is a
**takeoff** (not a bounce): the run goes on in flight to the next apex and the next touchdown, and counts the hops.
Hop i is touchdown i, its stance (``"landing"``), takeoff i and apex i; the run ends at the k-th hop's apex, status
``"hopped"``, or earlier with a failure status: ``"bounce"`` (the toe pulled at the impact itself: the stance took
no load), ``"slip"``, ``"fell"`` (the hip near the ground, or a touchdown before the flight's apex), ``"stuck"`` (a
stance longer than ``max_stance``: no takeoff) or ``"timeout"`` (``t_max``, or the integrator gave up).
:attr:`SimResult.hops` holds one record per hop (its times, the impact's impulse and loss, the apex height), the hop
that failed included.

The right-hand side is one compiled CasADi Function per phase (KKT solve of eqs 32-34 inside), so
no symbolic work happens per call. Defaults mirror the paper's ode45 settings (RK45, rtol 1e-3,
atol 1e-3); the same code verifies optimal controls at tight tolerances.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from jumpopt.robot.layout import FORCE_NAMES, Q, X
from jumpopt.robot.layout import F as FORCES
from jumpopt.robot.model import POINTS, Robot, range_excursion
from jumpopt.robot.motor import saturate

FX, FZ = FORCES["f_x"], FORCES["f_z"]

FALL_HEIGHT = 0.03     #: [m] the hip this near the ground has fallen (the default of Simulator's fall_height)
STATUSES = ("apex", "slip", "timeout", "fell", "bounce", "landed", "hopped", "stuck")     #: SimResult.status values
#: the phases a run passes through; "landing" has the stance dynamics (toe pinned where it landed)
SIM_PHASES = ("stance", "flight", "landing")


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
    # power of the joint stops (eq. 31) on the joints: its integral is the energy they take out
    stop_power = ca.dot(robot.f_stop(x[X.q], x[X.dq]), x[X.joint_rates])
    return ca.Function(f"rhs_{phase}", [x, tau], [ca.vertcat(x[X.dq], ddq), f3, ca.vertcat(hip_z, toe_z),
                                                 stop_power],
                       ["x", "tau"], ["xdot", "f", "heights", "stop_power"])


@dataclass
class SimResult:
    """A simulated jump. Arrays are per sample (rows); ``f`` columns are [f_x, f_z, f_guide].

    ``stop_energy`` [J]: the energy the joint stops of eq. (31) took out of the robot, integrated
    with the state (>= 0 when they absorb). ``command`` (closed loop only): the command held over
    each sample of ``tau``'s rows, before the actuator's saturation.

    With ``land=True``: ``touchdown_velocity`` is dq just before the touchdown (the flight's last sample;
    the landing's first holds dq+), ``impact_impulse`` the impulse [L_x, L_z, L_guide] [N s] of the
    plastic impact and ``impact_energy_lost`` [J] the kinetic energy it took (all None without touchdown).

    With ``hops`` (a hopping run): ``hops`` is one dict per hop, in order, with ``touchdown_s``, ``impulse_N_s``
    ([L_x, L_z, L_guide]), ``impact_energy_lost_J``, ``takeoff_s``, ``apex_s`` and ``apex_height_m`` (None each
    where the hop ended before it); the impact fields above are the first hop's.
    """
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    f: np.ndarray
    phase: np.ndarray
    status: str
    events: dict = field(default_factory=dict)
    nfev: int = 0
    stop_energy: float = 0.0
    command: np.ndarray | None = None
    touchdown_velocity: np.ndarray | None = None
    impact_impulse: np.ndarray | None = None
    impact_energy_lost: float | None = None
    hops: list = field(default_factory=list)
    _dense: list = field(default_factory=list, repr=False)

    @property
    def takeoff_time(self) -> float | None:
        return self.events.get("takeoff")

    @property
    def apex_time(self) -> float | None:
        return self.events.get("apex")

    @property
    def touchdown_time(self) -> float | None:
        return self.events.get("touchdown")

    @property
    def apex_height(self) -> float:
        """The CoG's height above the ground at the apex (or at the end of the run)."""
        return float(self.q[-1, Q["z_G"]])

    def state_at(self, t: float, phase: str | None = None) -> np.ndarray:
        """Interpolated state [q, dq] from the integrator's dense output (of ``phase``'s segment, if
        given: at a phase switch both segments hold the instant)."""
        return _state_at(self._dense, t, phase)


def _state_at(dense: list, t: float, phase: str | None = None) -> np.ndarray:
    starts = [d[1] for d in dense]
    i = bisect.bisect_right(starts, t + 1e-12) - 1
    for j in (i, i - 1, i + 1):
        if 0 <= j < len(dense):
            ph, t0, t1, sol = dense[j]
            if t0 - 1e-12 <= t <= t1 + 1e-12 and phase in (None, ph):
                return sol(t)[: len(X)]
    for ph, t0, t1, sol in dense:      # a phase asked for away from the search's neighbours
        if t0 - 1e-12 <= t <= t1 + 1e-12 and phase in (None, ph):
            return sol(t)[: len(X)]
    raise ValueError(f"t = {t} outside the simulated interval")


class Simulator:
    """Compiled phase dynamics of one robot, reused across many runs (e.g. a multistart).

    ``torque_gain``: the torque the actuators deliver per commanded torque (a torque constant
    that differs from the one the controller assumes); ``motor``: the envelope that saturates the
    delivered torque (default: the robot's, with its config margin).
    """

    def __init__(self, robot: Robot, rtol: float = 1e-3, atol: float = 1e-3, method: str = "RK45",
                 slip_force_min: float = 5.0, fall_height: float = FALL_HEIGHT, saturating: bool = True,
                 max_rhs: int | None = None, torque_gain: float = 1.0, motor=None):
        """``max_rhs``: default budget of rhs evaluations per run (past it: status "timeout")."""
        self.robot = robot
        self.rtol, self.atol, self.method = rtol, atol, method
        self.slip_force_min = slip_force_min        # §IV-C: slip detected only while f_z >= 5 N
        self.fall_height = fall_height
        self.saturating = saturating
        self.max_rhs = max_rhs
        self.torque_gain = float(torque_gain)
        self.rhs = {ph: _phase_rhs(robot, ph) for ph in ("stance", "flight")}
        self.rhs["landing"] = self.rhs["stance"]      # the same dynamics, the toe pinned where it landed
        self.motor = robot.params.motor if motor is None else motor

    def actuator(self, tau_fn, t, x):
        """The joint torque the actuators deliver: the command (times the torque gain), saturated if
        the model says so."""
        tau = self.torque_gain * np.asarray(tau_fn(t), float).ravel()
        if self.saturating:
            tau = saturate(self.motor, tau, x[X.joint_rates])
        return tau

    def run(self, tau_fn: Callable[[float], np.ndarray], q0, dq0=None, t_max: float = 1.0,
            max_step: float = np.inf, max_rhs: int | None = -1, land: bool = False,
            start_phase: str = "stance") -> SimResult:
        """Simulate from (q0, dq0) under commanded joint torques ``tau_fn(t)`` until apex/slip/fall/t_max.

        ``max_rhs``: this run's rhs budget (None: unlimited; default: the simulator's). ``land``: go on
        through the apex and the touchdown's impact into the landing stance (module docstring), until
        bounce/slip/fall or t_max ("landed"). ``start_phase``: ``"flight"`` starts the robot in the air
        (q0, dq0 on the guide, e.g. a drop from rest).
        """
        return self._simulate(lambda t, x_meas, phase: tau_fn, q0, dq0, t_max, None, 0.0, max_step, max_rhs,
                              land=land, start_phase=start_phase)

    def run_phased(self, tau_of: Callable[[float, str], np.ndarray], q0, dq0=None, t_max: float = 1.0,
                   max_step: float = np.inf, max_rhs: int | None = -1, land: bool = False,
                   start_phase: str = "stance", hops: int | None = None) -> SimResult:
        """As :meth:`run`, open loop, under per-phase torques ``tau_of(t, phase)``: the phase is the one the
        simulated robot is in, switched at its own takeoff event (not at a plan's takeoff time), and with
        ``land`` at its touchdown event (to ``"landing"``); ``hops``: a hopping run (module docstring)."""
        def command(t, x_meas, phase):
            return lambda s: tau_of(s, phase)
        return self._simulate(command, q0, dq0, t_max, None, 0.0, max_step, max_rhs, switch_at_events=True,
                              land=land, start_phase=start_phase, hops=hops)

    def run_sampled(self, policy: Callable, q0, dq0=None, t_max: float = 1.0, sample_time: float = 2e-3,
                    delay: float = 0.0, max_step: float = np.inf, max_rhs: int | None = -1, land: bool = False,
                    start_phase: str = "stance", hops: int | None = None,
                    contact_update: bool = False, max_stance: float | None = None) -> SimResult:
        """Simulate under a sampled controller: at each tick t_k = k ``sample_time``, ``policy(t_k,
        x_measured, phase)`` returns the joint-torque command, held (zero-order hold) until the next
        tick. ``x_measured`` is the state ``delay`` seconds before the tick (the initial state before
        t = 0); ``phase`` is the phase the robot is in at the tick (``"landing"`` after a touchdown, with
        ``land``). Between ticks the phase dynamics are integrated with the same events as :meth:`run`
        (takeoff, slip, fall, apex, touchdown, bounce): the phase switches when the physics says so. ``hops``: a
        hopping run of that many hops (module docstring). ``contact_update``: the controller is also called at each
        contact change (a takeoff, a touchdown), at its instant, with the phase entered and the state measured
        ``delay`` before it (a contact switch that interrupts the control loop); the ticks go on on their grid.
        ``max_stance`` [s] (a hopping run): a stance lasting longer ends the run at a tick, status ``"stuck"``.
        """
        def command(t, x_meas, phase):
            tau = np.asarray(policy(t, x_meas, phase), float).ravel()
            return lambda _t: tau
        return self._simulate(command, q0, dq0, t_max, float(sample_time), float(delay), max_step, max_rhs,
                              switch_at_events=contact_update, land=land, start_phase=start_phase, hops=hops,
                              max_stance=max_stance)

    def _simulate(self, command, q0, dq0, t_max, sample_time, delay, max_step, max_rhs,
                  switch_at_events: bool = False, land: bool = False, start_phase: str = "stance",
                  hops: int | None = None, max_stance: float | None = None) -> SimResult:
        """The event-driven run; ``command(t_k, x_measured, phase)`` gives the torque function of each
        control period (one period over the whole run when ``sample_time`` is None); with
        ``switch_at_events`` a new one at each phase switch too, for the phase entered. ``land``: the
        apex is not terminal, a touchdown after it is an impact and the start of the ``"landing"`` phase.
        ``start_phase``: the phase at t = 0 (``"stance"`` or ``"flight"``). ``hops``: count that many hops (module
        docstring; implies ``land``)."""
        if start_phase not in ("stance", "flight"):
            raise ValueError(f"start_phase must be 'stance' or 'flight', not {start_phase!r}")
        if hops is not None:
            if int(hops) < 1:
                raise ValueError(f"hops must be a positive count, not {hops!r}")
            land = True
        hop_log: list = []             # one record per hop (a touchdown on), see SimResult.hops
        flight_apex = [False]          # the current flight has passed its apex
        budget = self.max_rhs if max_rhs == -1 else max_rhs
        q0 = np.asarray(q0, float)
        x0 = np.concatenate([q0, np.zeros_like(q0) if dq0 is None else np.asarray(dq0, float), [0.0]])
        mu = self.robot.mu
        nfev = [0]
        memo: dict = {}
        cur = [None]                         # the torque function of the current control period

        def evaluate(phase, t, x):
            key = (phase, t, x.tobytes())
            if key in memo:
                return memo[key]
            xs = x[: len(X)]
            tau = self.actuator(cur[0], t, xs)
            xdot, f, h, p_stop = self.rhs[phase](xs, tau)
            nfev[0] += 1
            if budget is not None and nfev[0] > budget:
                raise _Budget()
            out = (np.append(np.asarray(xdot).ravel(), -float(p_stop)), np.asarray(f).ravel(),
                   np.asarray(h).ravel(), tau)
            if len(memo) > 64:
                memo.clear()
            memo[key] = out
            return out

        def term(fun, direction=-1):
            fun.terminal = True
            fun.direction = direction
            return fun

        def contact_events(phase):
            """takeoff (in landing: bounce), slip and fall of a phase with the toe pinned."""
            def ev_takeoff(t, x):
                return evaluate(phase, t, x)[1][FZ]

            def ev_slip(t, x):
                f = evaluate(phase, t, x)[1]
                return max(self.slip_force_min - f[FZ], mu * f[FZ] - abs(f[FX]))

            def ev_fall(t, x):
                return evaluate(phase, t, x)[2][0] - self.fall_height
            return [term(ev_takeoff), term(ev_slip), term(ev_fall)]

        def ev_apex(t, x):
            return x[X["dz_G"]]

        # the toe's height at touchdown: 1 um under the ground when only a fall ends there (today's rule),
        # the ground itself when the landing starts there
        toe_margin = 0.0 if land else 1e-6

        def ev_touchdown(t, x):
            return evaluate("flight", t, x)[2][1] + toe_margin

        apex = term(ev_apex)
        apex.terminal = not land
        events_of = {"stance": contact_events("stance"), "flight": [apex, term(ev_touchdown)],
                     "landing": contact_events("landing")}
        outcome_of = {"stance": ("takeoff", "slip", "fell"), "flight": ("apex", "touchdown" if land else "fell"),
                      "landing": ("bounce", "slip", "fell")}

        def integrate(phase, t0, x0, t1):
            memo.clear()
            return solve_ivp(lambda t, x: evaluate(phase, t, x)[0], (t0, t1), x0, method=self.method,
                             rtol=self.rtol, atol=self.atol, events=events_of[phase], dense_output=True,
                             max_step=max_step)

        segs: list = []          # (phase, sol, torque function, (t, x) of its terminal event or None)
        dense: list = []
        events: dict = {}
        impact: dict = {}
        last_impulse: list = [None]          # the latest impact's [L_x, L_z, L_guide] (a hopping run has several)

        def measured(t):
            if t <= 0 or not dense:
                return x0[: len(X)].copy()
            return _state_at(dense, min(t, dense[-1][2]))

        def at_event(te, xe):
            """The state a command at an event reads: the event's own, just after it (open loop; a contact update
            with no measurement delay: the rates after the impact), or the measurement ``delay`` before it."""
            return xe[: len(X)] if sample_time is None or delay <= 0 else measured(te - delay)

        def touch_down(te, ye):
            """The plastic impact at the touchdown state ``ye``: the state just after it."""
            q, dq_minus = ye[X.q], ye[X.dq]
            dq_plus, impulse, lost = self.robot.impact(q, dq_minus)
            last_impulse[0] = impulse
            if not impact:               # the first impact's (a hopping run logs each in its hop's record)
                impact.update(touchdown_velocity=np.array(dq_minus), impact_impulse=impulse,
                              impact_energy_lost=lost)
            if hops is not None:
                hop_log.append({"touchdown_s": float(te), "impulse_N_s": np.asarray(impulse, float).tolist(),
                                "impact_energy_lost_J": float(lost), "takeoff_s": None, "apex_s": None,
                                "apex_height_m": None})
            return np.concatenate([q, dq_plus, ye[len(X):]])

        def landing_outcome(te, x):
            """At the touchdown: a status if the landing ends at once (impulse or force out of the cone, the
            toe pulled at once, the hip on the ground), else None."""
            impulse = last_impulse[0]
            _, f, h, _ = evaluate("landing", te, x)
            if abs(impulse[FX]) > mu * impulse[FZ]:        # no sticking impact: the toe slides
                kind = "slip"
            elif f[FZ] < 0:
                kind = "bounce"
            elif f[FZ] >= self.slip_force_min and abs(f[FX]) > mu * f[FZ]:
                kind = "slip"
            elif h[0] < self.fall_height:
                kind = "fell"
            else:
                return None
            sol = integrate("landing", te, x, te)        # the post-impact state as the landing's one sample
            segs.append(("landing", sol, cur[0], (te, x)))
            dense.append(("landing", te, te, sol.sol))
            events.setdefault(kind, te)
            return kind

        def hop_takeoff(t):
            """A hopping run's takeoff from the landing stance: the hop's record and the new flight."""
            hop_log[-1]["takeoff_s"] = float(t)
            flight_apex[0] = False

        def hop_apex(t, x):
            """A hopping run's apex (not terminal for a jump's run): True when it ends the run (the last hop's)."""
            flight_apex[0] = True
            if hop_log:
                hop_log[-1].update(apex_s=float(t), apex_height_m=float(x[X["z_G"]]))
            return len(hop_log) >= hops

        def body():
            phase, t, x = start_phase, 0.0, x0
            ticks = [0.0] if sample_time is None else list(np.arange(0.0, t_max, sample_time))
            cur[0] = command(0.0, measured(-delay), phase)
            if phase == "stance":
                f_start = evaluate("stance", 0.0, x0)[1]
                if f_start[FZ] >= self.slip_force_min and abs(f_start[FX]) > mu * f_start[FZ]:
                    sol = integrate("stance", 0.0, x0, 0.0)
                    segs.append(("stance", sol, cur[0], None))
                    events["slip"] = 0.0
                    return "slip"
            elif x0[X["dz_G"]] <= 0:          # started in the air past the apex (e.g. dropped from rest)
                events["apex"] = 0.0
                flight_apex[0] = True
                if not land:
                    segs.append(("flight", integrate("flight", 0.0, x0, 0.0), cur[0], (0.0, x0)))   # one sample
                    return "apex"
            for k, tk in enumerate(ticks):
                if k > 0:
                    if (max_stance is not None and hops is not None and phase == "landing"
                            and tk - hop_log[-1]["touchdown_s"] > max_stance):
                        events.setdefault("stuck", tk)
                        return "stuck"
                    cur[0] = command(tk, measured(tk - delay), phase)
                    memo.clear()
                    if phase in ("stance", "landing"):
                        # a new command changes the contact forces at once: a toe unloaded (or slipping)
                        # by the step itself leaves (slips) at the tick, with no crossing to locate
                        f = evaluate(phase, tk, x)[1]
                        if f[FZ] < 0:
                            if phase == "landing" and hops is None:
                                events["bounce"] = tk
                                return "bounce"
                            if phase == "landing":       # a hop's takeoff at the tick
                                hop_takeoff(tk)
                            events.setdefault("takeoff", tk)
                            if x[X["dz_G"]] <= 0:        # left the ground descending: its apex is here
                                events.setdefault("apex", tk)
                                if not land:
                                    return "apex"
                                if hops is not None and hop_apex(tk, x):
                                    return "hopped"
                                flight_apex[0] = True
                            phase = "flight"
                            if switch_at_events:         # the takeoff seen at once: the flight's command
                                cur[0] = command(tk, measured(tk - delay), phase)
                                memo.clear()
                        elif f[FZ] >= self.slip_force_min and abs(f[FX]) > mu * f[FZ]:
                            events["slip"] = tk
                            return "slip"
                t_next = ticks[k + 1] if k + 1 < len(ticks) else t_max
                while t < t_next:
                    sol = integrate(phase, t, x, t_next)
                    segs.append((phase, sol, cur[0], None))
                    dense.append((phase, float(sol.t[0]), float(sol.t[-1]), sol.sol))
                    if land and phase == "flight" and len(sol.t_events[0]) and not flight_apex[0]:
                        ta = float(sol.t_events[0][0])          # recorded, not terminal
                        events.setdefault("apex", ta)
                        if hops is not None and hop_apex(ta, sol.y_events[0][0]):
                            segs[-1] = (phase, sol, cur[0], (ta, sol.y_events[0][0]))
                            dense[-1] = (phase, float(sol.t[0]), ta, sol.sol)
                            return "hopped"
                        flight_apex[0] = True
                    if sol.status == 1:
                        i = next(i for i, (te, ev) in enumerate(zip(sol.t_events, events_of[phase]))
                                 if len(te) and ev.terminal)
                        te, ye = float(sol.t_events[i][0]), sol.y_events[i][0]
                        segs[-1] = (phase, sol, cur[0], (te, ye))
                        dense[-1] = (phase, float(sol.t[0]), te, sol.sol)
                        kind = outcome_of[phase][i]
                        if kind == "touchdown" and not flight_apex[0]:
                            kind = "fell"                  # down again before the apex
                        if hops is not None and phase == "landing" and kind == "bounce":
                            kind = "takeoff"               # a hopping run: the stance ends in the next takeoff
                            hop_takeoff(te)
                        if hops is None:
                            events[kind] = te
                        else:
                            events.setdefault(kind, te)
                        if kind == "takeoff":
                            if ye[X["dz_G"]] <= 0:     # left the ground descending: apex already passed
                                events.setdefault("apex", te)
                                if not land:
                                    return "apex"
                                if hops is not None and hop_apex(te, ye):
                                    return "hopped"
                                flight_apex[0] = True
                            phase, t, x = "flight", te, ye
                            if switch_at_events:
                                cur[0] = command(te, at_event(te, ye), phase)
                                memo.clear()
                            continue
                        if kind == "touchdown":
                            phase, t, x = "landing", te, touch_down(te, ye)
                            if switch_at_events:
                                cur[0] = command(te, at_event(te, x), phase)
                            memo.clear()
                            kind = landing_outcome(te, x)
                            if kind is not None:
                                return kind
                            continue
                        return kind
                    if sol.status < 0:             # the integrator gave up (a stiff stop): a failed run
                        events["integration_failed"] = float(sol.t[-1])
                        return "timeout"
                    t, x = t_next, sol.y[:, -1]
            return "landed" if phase == "landing" and hops is None else "timeout"

        try:
            status = body()
        except _Budget:
            return SimResult(t=np.array([0.0]), q=x0[None, X.q], dq=x0[None, X.dq],
                             tau=np.zeros((1, self.robot.B.shape[1])), f=np.zeros((1, len(FORCES))),
                             phase=np.array([start_phase]), status="timeout",
                             events={"budget": nfev[0]}, nfev=nfev[0])
        res = self._collect(segs, events, status, nfev[0], closed_loop=sample_time is not None, impact=impact)
        res.hops = hop_log
        return res

    def run_phase(self, phase: str, tau_fn, x0, t_end: float, t_eval=None):
        """Integrate one phase from t = 0 to ``t_end`` with no events (for checks and tests)."""
        def rhs(t, x):
            return np.asarray(self.rhs[phase](x, self.actuator(tau_fn, t, x))[0]).ravel()
        return solve_ivp(rhs, (0.0, t_end), np.asarray(x0, float), method=self.method, rtol=self.rtol,
                         atol=self.atol, t_eval=t_eval, dense_output=True)

    def _collect(self, segs, events, status, nfev, closed_loop=False, impact=None) -> SimResult:
        ts, xs, fs, taus, cmds, phases, dense = [], [], [], [], [], [], []
        for phase, sol, tau_fn, end in segs:
            t = sol.t
            x = sol.y.T
            if end is not None:            # the terminal event's state ends the segment exactly
                te, ye = end
                t = np.append(t[t < te], te)
                x = np.vstack([x[: len(t) - 1], ye])
            span = (phase, float(sol.t[0]), float(t[-1]), sol.sol)
            if ts and len(t) > 1 and phases[-1] == phase:     # a new control period: its first sample
                t, x = np.delete(t, 0), np.delete(x, 0, axis=0)   # is the last one of the period before
            for ti, xi in zip(t, x):
                tau = self.actuator(tau_fn, ti, xi[: len(X)])
                _, f, _, _ = self.rhs[phase](xi[: len(X)], tau)
                fs.append(np.asarray(f).ravel())
                taus.append(tau)
                cmds.append(np.asarray(tau_fn(ti), float).ravel())
            ts.append(t)
            xs.append(x)
            phases += [phase] * len(t)
            dense.append(span)
        t = np.concatenate(ts)
        x = np.vstack(xs)
        return SimResult(t=t, q=x[:, X.q], dq=x[:, X.dq], tau=np.array(taus), f=np.array(fs),
                         phase=np.array(phases), status=status, events=events, nfev=nfev,
                         stop_energy=float(x[-1, len(X)]), command=np.array(cmds) if closed_loop else None,
                         _dense=dense, **(impact or {}))


def range_excursion_deg(res: SimResult, robot: Robot) -> float:
    """The largest excursion of a simulated run past the mechanical joint ranges [deg] (0 inside)."""
    return float(np.rad2deg(range_excursion(res.q[:, Q.joints], robot.joint_min, robot.joint_max)))


def landing_energy(res: SimResult, robot: Robot) -> tuple[float, float]:
    """The energy audit of a run's touchdown (``land=True``): the mechanical energy K + U [J] just before
    the impact (the flight's last sample, dq-) and just after it (the landing's first, dq+). q is
    continuous through the impact, so only K jumps: E- - E+ = ``res.impact_energy_lost``."""
    if res.touchdown_velocity is None:
        raise ValueError("landing_energy: the run has no touchdown (simulate with land=True)")
    i = int(np.nonzero(res.phase == "landing")[0][0])
    before, after = robot.energy(res.q[i - 1], res.dq[i - 1]), robot.energy(res.q[i], res.dq[i])
    return float(sum(before)), float(sum(after))


def simulate(robot: Robot, tau_fn, q0, dq0=None, t_max: float = 1.0, **kw) -> SimResult:
    """One-off convenience wrapper around :class:`Simulator`."""
    return Simulator(robot, **kw).run(tau_fn, q0, dq0, t_max=t_max)
