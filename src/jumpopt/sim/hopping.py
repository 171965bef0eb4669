"""Tracked hopping (issue 32): the controller of eq. (26) run hop after hop on one period of a periodic hop's plan,
on the nominal robot and on mismatched ones, and the series judged.

The plan (a :class:`~jumpopt.jump.hop.HopPlan`, duck-typed here: ``sample(t, phase)``, ``t_touchdown``,
``t_takeoff``, ``period``, ``start_state()``) is one period on its own clock, apex to apex. The controller
(:class:`HopController`) follows it by contact, as the landing's controller follows its landing: a hopping robot
cannot run ten periods on one clock, since each hop's errors shift its next touchdown. Its reference
(:class:`HopReference`) has three halves, each sampled at the control ticks from the instant it starts:

* ``"first"``: the descent from the apex the series starts at, on the run's clock;
* ``"stance"``: the plan's stance from its touchdown, on a clock started at the robot's touchdown;
  past the plan's takeoff (a late takeoff) the angles run on at its rates and its last torque is held;
* ``"flight"``: the plan's flight up and then its descent (the orbit's next period), on a clock started at the
  robot's takeoff; past the plan's touchdown (a late touchdown) the angles run on at its rates.

In flight the hip's PD tracks, by default (``tracking.controller.hop_leg_angle: world``), the thigh's angle to the
vertical (phi + theta1), not its angle to the body: the body angle phi is not actuated and in flight it is free (in
stance it follows from the joints, the toe pinned and the hip on the guide), so eq. (26) as it stands (``body``)
leaves the leg's placement for the next touchdown to the body's rotation. What each does to the orbit (its Floquet
multipliers, :func:`touchdown_map`) and to ten hops: docs/hop-tracking.md.

The contact is a switch that interrupts the control loop (``run_sampled(..., contact_update=True)``): at the
touchdown and at the takeoff the controller is called at once, with the phase entered, and the half's clock starts
there; the 2 ms ticks go on on their grid, each reading its half at its own time since that start (linear between
the half's rows). Why not the next tick, or the landing's preload (:data:`~jumpopt.sim.controller.TOUCHDOWN_PRELOAD`):
a controller that learns of the touchdown only at its next tick holds the flight's torque into the stance for up
to a period and starts the flight's clock up to a period late, so the next touchdown meets the descent's torque
(measured on the coarse Model A hop: the second touchdown bounces); the preload's stance torque applied in the air
spins the joints up before the touchdown (there the first touchdown slips).

A series (:func:`run_series`) starts at the plan's apex state (on a mismatched robot: the plan's joint angles plus
the draw's posture offsets, the hip put on the guide at the plan's hip height and speed, :func:`start_on_guide`) and
runs
:meth:`~jumpopt.sim.simulator.Simulator.run_sampled` with ``hops``: each hop's touchdown, impact, stance, takeoff
and apex are the physics', located by root finding. The series succeeds when all its hops are completed
(status ``"hopped"``) with none of the failure kinds :data:`HOP_FAILURES`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from jumpopt.config.schema import Config
from jumpopt.robot.layout import Q, U, X
from jumpopt.robot.model import Robot, robot_of
from jumpopt.sim.controller import SUBSAMPLES, Gains
from jumpopt.sim.mismatch import RealRobot, draw, nominal
from jumpopt.sim.simulator import SimResult, Simulator, range_excursion_deg

#: what the hip's PD tracks in a hop's flight (:class:`HopController`)
LEG_ANGLES = ("world", "body")

#: [s] each half of a hop's reference runs this long past the plan's end of it (a late touchdown or takeoff), and a
#: series is simulated this much longer per hop than the plan's period (inferred: a third of a period, far beyond a
#: late event's few ms)
HOP_MARGIN = 0.2

#: failure kinds of a tracked hop series, in the order they are reported
HOP_FAILURES = ("bounce", "slip", "fall", "stuck", "no_rise", "stop_impact", "timeout", "short")

#: what each means (hops.json carries it)
HOP_FAILURE_MEANING = {
    "bounce": "the toe pulled at a touchdown's impact itself: the stance took no load",
    "slip": "|f_x| > mu f_z in a stance while f_z >= the slip-detection force, or a touchdown impulse outside the "
            "friction cone (|L_x| > mu L_z)",
    "fall": "the hip came near the ground in a stance, the toe touched down before the flight's apex, or the toe "
            "cleared the ground by less than tracking.min_toe_clearance_mm at an apex",
    "stuck": "a stance lasted more than tracking.hop_max_stance_factor times the plan's: the robot did not take off",
    "no_rise": "the toe left the ground with the CoG descending: the hop did not rise",
    "stop_impact": "the joint stops (eq. 31) absorbed more than tracking.stop_impact_energy_mJ per hop, on average "
                   "over the series",
    "timeout": "the hops were not all completed within the simulated time, or the integrator gave up",
    "short": "a hop's apex rose less than tracking.min_height_fraction of the plan's rise from its touchdown CoG "
             "height (0 by default: never)",
}

#: the columns of one hop's record in a series' rows (hops.csv), in order
SERIES_RECORD_COLUMNS = ("hop", "touchdown_s", "takeoff_s", "apex_s", "apex_height_m", "apex_error_m", "stance_s",
               "impulse_normal_N_s", "impact_energy_lost_J", "apex_toe_clearance_m")


@dataclass(frozen=True)
class HopReference:
    """The hop's plan at the control ticks, per half (module docstring): ``theta``, ``dtheta`` and ``tau_ff`` map a
    half's name to (n, 2) arrays (numpy only, so it pickles to workers); ``plan`` the plan's figures (apex height,
    touchdown and takeoff times on its clock, period, the CoG height at touchdown)."""
    sample_time: float
    theta: dict
    dtheta: dict
    tau_ff: dict
    plan: dict
    start: np.ndarray            # the plan's apex state [q, dq]
    body: dict                   # half -> (n, 2): the plan's body angle phi and its rate at the ticks
    touchdown: np.ndarray        # the plan's state [q, dq] just before its touchdown

    @property
    def rows(self) -> int:
        return len(self.theta["first"])

    @classmethod
    def from_plan(cls, plan, sample_time: float, robot: Robot, impulse=None,
                  margin: float = HOP_MARGIN) -> HopReference:
        """Sample ``plan`` (a :class:`~jumpopt.jump.hop.HopPlan`) at the ticks of each half; ``impulse``: the plan's
        touchdown impulse [L_x, L_z, L_guide] (its folder's summary), else the impact law of ``robot`` at its
        touchdown state."""
        t_td, t_to, T = plan.t_touchdown, plan.t_takeoff, plan.period
        n = int(np.ceil((T + margin) / sample_time)) + 1
        s = np.arange(n) * sample_time
        up = T - t_to                                     # the flight up's duration
        halves = {"first": [("descent", 0.0, t_td)], "stance": [("stance", t_td, t_to - t_td)],
                  "flight": [("flight", t_to, up), ("descent", 0.0, t_td)]}
        theta, dtheta, tau, body = {}, {}, {}, {}
        # the feed-forward held over a period is the plan's mean torque over it (as the jump's Reference)
        sub = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * sample_time
        for name, pieces in halves.items():
            q, dq, _ = _along(plan, pieces, s)
            theta[name], dtheta[name] = q[:, Q.joints], dq[:, Q.joints]
            body[name] = np.column_stack([q[:, Q["phi"]], dq[:, Q["phi"]]])
            ts = (s[:, None] + sub[None, :]).ravel()
            tau[name] = _along(plan, pieces, ts)[2].reshape(n, SUBSAMPLES, -1).mean(axis=1)
        before = plan.sample([t_td], "descent")
        z_td = float(before["q"][0][Q["z_G"]])
        lam = robot.impact(before["q"][0], before["dq"][0])[1] if impulse is None else impulse
        figures = {"impulse_normal_N_s": float(np.asarray(lam, float).ravel()[1]),
                   "touchdown_momentum_N_s": float(robot.total_mass * abs(before["dq"][0][Q["z_G"]])),
                   "apex_height_m": float(plan.apex_height_m), "touchdown_time_s": float(t_td),
                   "takeoff_time_s": float(t_to), "period_s": float(T), "stance_s": float(t_to - t_td),
                   "touchdown_cog_height_m": z_td}
        return cls(float(sample_time), theta, dtheta, tau, figures, np.asarray(plan.start_state(), float), body,
                   np.r_[before["q"][0], before["dq"][0]])


def _along(plan, pieces, s):
    """q, dq, tau of the plan along consecutive ``pieces`` (phase, its start on the plan's clock, duration) at the
    times ``s`` from the first piece's start; past the last piece the angles run on at its end's rates and its last
    torque is held."""
    s = np.asarray(s, float)
    q = np.zeros((len(s), len(Q)))
    dq = np.zeros_like(q)
    tau = np.zeros((len(s), 2))
    offset = 0.0
    for i, (ph, t0, dur) in enumerate(pieces):
        last = i == len(pieces) - 1
        m = (s >= offset) & ((s < offset + dur) | last)
        if m.any():
            v = plan.sample(t0 + np.minimum(s[m] - offset, dur), ph)
            q[m], dq[m], tau[m] = v["q"], v["dq"], v["tau"]
            late = m & (s > offset + dur)
            if late.any():
                q[late] += (s[late] - offset - dur)[:, None] * dq[late]
        offset += dur
    return q, dq, tau


class HopController:
    """Eq. (26) on a :class:`HopReference`: the half the robot's contact says (module docstring), each on a clock
    started at the instant its phase began (the contact update's call). One controller per series; ``log`` records
    per call (time, the half followed, its time since the half began) and ``switches`` the instants a half began."""

    def __init__(self, reference: HopReference, gains: Gains, leg_angle: str = "world"):
        """``leg_angle``: in flight the hip's PD on the thigh's angle to the vertical, phi + theta1 (``"world"``),
        or on its angle to the body, theta1 (``"body"``: eq. 26 as it stands); in stance phi follows from the
        joints (the toe pinned, the hip on the guide), and eq. (26) as it stands holds either way. A run that starts
        in the air follows the ``"first"`` half from t = 0; one that starts on the ground, the stance's."""
        if leg_angle not in LEG_ANGLES:
            raise ValueError(f"leg_angle = {leg_angle!r}: expected one of {', '.join(LEG_ANGLES)}")
        self.ref = reference
        self.kp, self.kd = np.asarray(gains.kp), np.asarray(gains.kd)
        self.leg_angle = leg_angle
        self.half, self.t0, self._seen = "first", 0.0, "flight"
        self.log: list = []
        self.switches: list = []

    def __call__(self, t: float, x_measured, phase: str) -> np.ndarray:
        if phase in ("landing", "stance") and self._seen == "flight":
            self.half, self.t0 = "stance", float(t)
            self.switches.append((float(t), "stance"))
        elif phase == "flight" and self._seen != "flight":
            self.half, self.t0 = "flight", float(t)
            self.switches.append((float(t), "flight"))
        self._seen = "flight" if phase == "flight" else "ground"
        s = max(float(t) - self.t0, 0.0)
        self.log.append((float(t), self.half, s))
        r = min(s / self.ref.sample_time, self.ref.rows - 1.0)
        i = min(int(r), self.ref.rows - 2)
        w = r - i
        h = self.half

        def at(rows):
            return (1.0 - w) * rows[h][i] + w * rows[h][i + 1]
        x = np.asarray(x_measured, float)
        tau = (at(self.ref.tau_ff) + self.kp * (at(self.ref.theta) - x[X.joints])
               + self.kd * (at(self.ref.dtheta) - x[X.joint_rates]))
        if self.leg_angle == "world" and h != "stance":       # the body angle's error joins the hip's
            phi, dphi = at(self.ref.body)
            hip = U["tau1"]
            tau[hip] += self.kp[hip] * (phi - x[X["phi"]]) + self.kd[hip] * (dphi - x[X["dphi"]])
        return tau


def start_on_guide(robot: Robot, q, dq, hip_offsets=(0.0, 0.0), plan_robot: Robot | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """A flight state of ``robot`` from a plan's state (q, dq) of ``plan_robot`` (the model the plan was solved on):
    the plan's body and joint angles (the joints shifted by ``hip_offsets`` = (hip, knee) [rad]) and rates, the CoG
    placed so that the hip is on the guide (x = 0, at rest along it) at the plan's hip height and vertical speed (the
    plan's hip by ``plan_robot``'s geometry). Without ``plan_robot``: at the given CoG height and vertical speed
    (the hip only put back on the guide)."""
    q, dq = np.asarray(q, float).copy(), np.asarray(dq, float).copy()
    keep_hip_height = plan_robot is not None
    plan_hip, plan_hip_v = _hip(plan_robot, q, dq) if keep_hip_height else (None, None)
    q2 = q.copy()
    q2[Q.joints] += np.asarray(hip_offsets, float)
    hip, hip_v = _hip(robot, q2, dq)
    q2[Q["x_G"]] -= hip[0]
    dq2 = dq.copy()
    dq2[Q["x_G"]] -= hip_v[0]
    if keep_hip_height:
        q2[Q["z_G"]] += plan_hip[1] - hip[1]
        dq2[Q["z_G"]] += plan_hip_v[1] - hip_v[1]
    return q2, dq2


def _hip(robot: Robot, q, dq, eps: float = 1e-6):
    """The hip's position and velocity (central difference along dq)."""
    p = np.asarray(robot.positions(q)["hip"], float)
    a = np.asarray(robot.positions(q + eps * dq)["hip"], float)
    b = np.asarray(robot.positions(q - eps * dq)["hip"], float)
    return p, (a - b) / (2 * eps)


@dataclass
class HopSeries:
    """One tracked series: the robot it ran on, the simulation, the controller and its outcome (``row``, with the
    per-hop records ``row["hops"]``)."""
    index: int | None
    real: RealRobot
    result: SimResult
    controller: HopController
    row: dict

    @property
    def success(self) -> bool:
        return self.row["success"]


def run_series(cfg: Config, ref: HopReference, hops: int, index: int | None = None, seed: int = 0,
               real: RealRobot | None = None, gains: Gains | None = None,
               leg_angle: str | None = None, start=None) -> HopSeries:
    """``hops`` hops tracked from the plan's apex on the nominal robot (``index`` None), on trial ``index``'s draw
    for ``seed``, or on ``real``; the simulator's and the controller's settings those of ``cfg.tracking`` (as a
    jump's trial: :func:`jumpopt.sim.trials.run_trial`); ``leg_angle``: the controller's (default
    ``tracking.controller.hop_leg_angle``). ``start``: a state [q, dq] just after a touchdown's impact to start from
    instead, in stance (the controller on the stance's half from t = 0; the hops counted from the next touchdown)."""
    from jumpopt.sim.trials import trial_gains
    st = cfg.tracking
    if real is None:
        real = nominal(cfg) if index is None else draw(cfg, st.mismatch, seed, index)
    robot = robot_of(real.params, spring_width=0.0, guide_friction=real.guide_friction)
    gains = trial_gains(cfg) if gains is None else gains
    envelope = dataclasses.replace(real.params.motor, torque_margin=st.controller.torque_margin)
    sim = Simulator(robot, rtol=st.rtol, atol=st.atol, saturating=True, torque_gain=real.torque_gain,
                    motor=envelope, slip_force_min=cfg.baseline.slip_force_min)
    offsets = (real.initial_posture.hip - cfg.initial_posture.hip, real.initial_posture.knee - cfg.initial_posture.knee)
    if start is None:
        x0 = ref.start
        q0, dq0 = start_on_guide(robot, x0[: len(Q)], x0[len(Q):], offsets, plan_robot=robot_of(cfg.robot))
    else:
        q0, dq0 = np.asarray(start, float)[: len(Q)], np.asarray(start, float)[len(Q):]
    ctrl = HopController(ref, gains, st.controller.hop_leg_angle if leg_angle is None else leg_angle)
    t_max = (hops + (start is not None)) * (ref.plan["period_s"] + HOP_MARGIN) + HOP_MARGIN
    res = sim.run_sampled(ctrl, q0, dq0, t_max=t_max, sample_time=st.controller.sample_time,
                          delay=st.controller.delay, start_phase="flight" if start is None else "stance", hops=hops,
                          contact_update=True,
                          max_stance=st.hop_max_stance_factor * ref.plan["stance_s"])
    row = {"trial": "nominal" if index is None else index, **classify_series(res, robot, ref, st, hops)}
    row.update({k: real.factors[k] for k in sorted(real.factors)})
    return HopSeries(index, real, res, ctrl, row)


def classify_series(res: SimResult, robot: Robot, ref: HopReference, st, hops: int) -> dict:
    """A tracked series' outcome: its failure kinds (:data:`HOP_FAILURES`), the hops completed, and one record per
    hop (:data:`SERIES_RECORD_COLUMNS`)."""
    p = ref.plan
    kinds = []
    status_kind = {"bounce": "bounce", "slip": "slip", "fell": "fall", "stuck": "stuck", "timeout": "timeout"}
    if res.status != "hopped":
        kinds.append(status_kind.get(res.status, "timeout"))
    if res.stop_energy > st.stop_impact_energy * hops:
        kinds.append("stop_impact")
    records = []
    rise = p["apex_height_m"] - p["touchdown_cog_height_m"]
    for i, h in enumerate(res.hops):
        xa = apex_state(res, h["apex_s"])
        toe = None if xa is None else float(robot.positions(xa[X.q])["toe"][1])
        rec = {"hop": i + 1, "touchdown_s": h["touchdown_s"], "takeoff_s": h["takeoff_s"], "apex_s": h["apex_s"],
               "apex_height_m": h["apex_height_m"],
               "apex_error_m": None if h["apex_height_m"] is None else h["apex_height_m"] - p["apex_height_m"],
               "stance_s": None if h["takeoff_s"] is None else h["takeoff_s"] - h["touchdown_s"],
               "impulse_normal_N_s": h["impulse_N_s"][1], "impact_energy_lost_J": h["impact_energy_lost_J"],
               "apex_toe_clearance_m": toe}
        records.append(rec)
        if h["apex_s"] is not None and h["apex_s"] == h["takeoff_s"]:       # it left the ground descending
            kinds.append("no_rise")
        if toe is not None and toe < st.min_toe_clearance:
            kinds.append("fall")
        if (st.min_height_fraction > 0 and rec["apex_height_m"] is not None and rise > 0
                and (rec["apex_height_m"] - p["touchdown_cog_height_m"]) / rise < st.min_height_fraction):
            kinds.append("short")
    kinds = sorted(set(kinds), key=HOP_FAILURES.index)
    done = sum(r["apex_height_m"] is not None for r in records)
    apexes = [r["apex_height_m"] for r in records if r["apex_height_m"] is not None]
    return {"success": not kinds and done == hops, "failures": ";".join(kinds), "status": res.status,
            "hops_requested": hops, "hops_completed": done,
            "last_apex_height_m": apexes[-1] if apexes else None,
            "lowest_apex_height_m": min(apexes) if apexes else None,
            "stop_energy_J": float(res.stop_energy), "range_excursion_deg": range_excursion_deg(res, robot),
            "hops": records}


def apex_state(res: SimResult, t_apex: float | None):
    """The state [q, dq] at an apex of a run: from its dense output (the flight's side), else its last sample up to
    it (an apex taken at a takeoff has no flight segment yet); None without an apex."""
    if t_apex is None:
        return None
    try:
        return res.state_at(t_apex, "flight")
    except ValueError:
        i = max(int(np.searchsorted(res.t, t_apex, side="right")) - 1, 0)
        return np.r_[res.q[i], res.dq[i]]


def apex_drift(records: list) -> dict:
    """How the apexes of a series move: the mean change per hop [m] (the last apex less the first, over the hops
    between), the slope of a straight line through them [m per hop], the largest |apex - plan| [m] and at which hop,
    over the completed hops."""
    done = [r for r in records if r["apex_height_m"] is not None]
    if not done:
        return {"hops": 0, "mean_change_per_hop_m": None, "fitted_slope_m_per_hop": None, "max_abs_error_m": None,
                "max_abs_error_hop": None}
    h = np.array([r["apex_height_m"] for r in done])
    err = np.array([r["apex_error_m"] for r in done])
    k = int(np.argmax(np.abs(err)))
    return {"hops": len(done), "mean_change_per_hop_m": float((h[-1] - h[0]) / (len(h) - 1)) if len(h) > 1 else None,
            "fitted_slope_m_per_hop": float(np.polyfit(np.arange(len(h)), h, 1)[0]) if len(h) > 1 else None,
            "max_abs_error_m": float(abs(err[k])), "max_abs_error_hop": int(done[k]["hop"])}


def series_checks(row: dict, ref: HopReference, st) -> dict:
    """The nominal series against the plan, each number with its threshold and verdict: every hop completed with no
    failure kind; every hop's apex within ``tracking.max_height_error_percent`` of the plan's; every touchdown's
    normal impulse within ``tracking.max_impulse_error_percent`` of the plan's, per the touchdown momentum; the stops
    quiet (``tracking.max_stop_energy_mJ`` per hop, on average over the series)."""
    from jumpopt.sim.trials import at_most
    p = ref.plan
    recs = row["hops"]
    done = [r for r in recs if r["apex_height_m"] is not None]
    h_err = max((abs(r["apex_error_m"]) / p["apex_height_m"] for r in done), default=None)
    imp = [abs(r["impulse_normal_N_s"] - p["impulse_normal_N_s"]) / max(p["touchdown_momentum_N_s"], 1e-9)
           for r in recs]
    return {"completed": {"value": f"{row['hops_completed']}/{row['hops_requested']} hops"
                                   + (f" ({row['failures']})" if row["failures"] else ""),
                          "threshold": f"{row['hops_requested']}/{row['hops_requested']} hops, no failure",
                          "passed": bool(row["success"])},
            "apex_height_error": at_most(h_err if len(done) == row["hops_requested"] else None,
                                         st.max_height_error_percent / 100),
            "impulse_error": at_most(max(imp) if imp and len(done) == row["hops_requested"] else None,
                                     st.max_impulse_error_percent / 100),
            "stop_energy_per_hop_J": at_most(row["stop_energy_J"] / row["hops_requested"], st.max_stop_energy)}


def summarize_series(rows: list, hops: int) -> dict:
    """The mismatched series: the success rate (every hop, no failure kind), the share of robots still hopping after
    each hop, the median and 5th percentile of each hop's apex over the robots that completed it, the failure
    counts."""
    n = len(rows)
    if not n:
        return {"trials": 0, "success_rate": None}
    alive = [sum(r["hops_completed"] >= k for r in rows) / n for k in range(1, hops + 1)]
    per_hop = []
    for k in range(hops):
        hs = [r["hops"][k]["apex_height_m"] for r in rows if len(r["hops"]) > k and r["hops"][k]["apex_height_m"]
              is not None]
        per_hop.append({"hop": k + 1, "robots": len(hs), "median_apex_m": float(np.median(hs)) if hs else None,
                        "q05_apex_m": float(np.quantile(hs, 0.05)) if hs else None})
    counts = {kind: sum(kind in r["failures"].split(";") for r in rows) for kind in HOP_FAILURES}
    return {"trials": n, "success_rate": sum(r["success"] for r in rows) / n, "still_hopping_after_hop": alive,
            "apex_per_hop": per_hop, "failure_counts": counts,
            "median_hops_completed": float(np.median([r["hops_completed"] for r in rows]))}


def series_row(cfg: Config, ref: HopReference, hops: int, index: int, seed: int) -> dict:
    """Trial ``index``'s series row alone (the picklable task of a pool or a cluster)."""
    return run_series(cfg, ref, hops, index, seed).row


#: the touchdown section's coordinates of :func:`touchdown_map` and the perturbation of each (inferred: well above the
#: integrator's tolerance, small against the orbit's scale). Just before a touchdown the toe is at the ground and the
#: hip on its guide: the rest of the state (the CoG's position, its rate along the guide) follows from these by
#: :func:`before_touchdown`.
SECTION = (("phi", 5e-3), ("theta1", 5e-3), ("theta2", 5e-3), ("dz_G", 2e-2), ("dphi", 5e-2), ("dtheta1", 5e-2),
           ("dtheta2", 5e-2))


def before_touchdown(robot: Robot, coords) -> np.ndarray:
    """The state [q, dq] just before a touchdown with the section's coordinates ``coords`` (:data:`SECTION`'s order):
    the body and the joints at their angles and rates, the CoG at its vertical rate, placed so that the toe is at the
    ground (height 0) and the hip on the guide (x = 0, at rest along it: dx_G from the hip's Jacobian by central
    differences)."""
    c = dict(zip((n for n, _ in SECTION), coords))
    q, dq = np.zeros(len(Q)), np.zeros(len(Q))
    for n in ("phi", "theta1", "theta2"):
        q[Q[n]], dq[Q[n]] = c[n], c["d" + n]
    dq[Q["z_G"]] = c["dz_G"]
    pos = robot.positions(q)
    q[Q["x_G"]] -= float(pos["hip"][0])
    q[Q["z_G"]] -= float(pos["toe"][1])
    dq[Q["x_G"]] -= float(_hip(robot, q, dq)[1][0])
    return np.r_[q, dq]


def touchdown_map(cfg: Config, ref: HopReference, gains: Gains | None = None, scale: float = 1.0,
                  leg_angle: str | None = None) -> dict:
    """The stability of the tracked orbit on the nominal robot: the Jacobian of the touchdown-to-touchdown (Poincare)
    map on the touchdown section (:data:`SECTION`; the state just before the impact), by central differences of one
    tracked hop from the plan's touchdown state moved by +- each coordinate's step (times ``scale``): the impact, the
    controller on its stance half from the touchdown and on its flight half from the takeoff (as in every hop of a
    series: the controller's clocks restart at the section, so its coordinates are the loop's whole state but the
    tick grid's phase), to the next touchdown. Its eigenvalues are the orbit's Floquet multipliers under this
    controller: the spectral radius < 1, an error shrinks hop by hop (the orbit is stable); > 1, it grows along the
    dominant eigenvector (alternating in sign when that eigenvalue is negative). A takeoff a control tick causes (the
    command's step unloads the toe) makes the map piecewise smooth: :attr:`scale` shows how far the slopes hold."""
    robot = robot_of(cfg.robot)
    names = [n for n, _ in SECTION]
    base = np.array([ref.touchdown[X[n]] for n in names])
    J = np.full((len(names), len(names)), np.nan)
    for j, (_, step) in enumerate(SECTION):
        ends = []
        for sign in (1, -1):
            c = base.copy()
            c[j] += sign * step * scale
            x = before_touchdown(robot, c)
            dq_plus = robot.impact(x[X.q], x[X.dq])[0]
            ser = run_series(cfg, ref, 1, gains=gains, leg_angle=leg_angle, start=np.r_[x[X.q], dq_plus])
            h = ser.row["hops"][0] if ser.row["hops"] else None
            if h is None:
                ends.append(None)
                continue
            xt = ser.result.state_at(h["touchdown_s"], "flight")
            ends.append(np.array([xt[X[n]] for n in names]))
        if ends[0] is not None and ends[1] is not None:
            J[:, j] = (ends[0] - ends[1]) / (2 * step * scale)
    out = {"section": names, "steps": {n: st * scale for n, st in SECTION}}
    if np.isnan(J).any():
        return {**out, "jacobian": None, "eigenvalues": None, "spectral_radius": None, "stable": None,
                "dominant": None, "note": "a perturbed hop did not touch down again"}
    w, v = np.linalg.eig(J)
    k = int(np.argmax(np.abs(w)))
    vec = np.real_if_close(v[:, k] / v[np.argmax(np.abs(v[:, k])), k])
    return {**out, "jacobian": J.tolist(), "eigenvalues": [[float(np.real(e)), float(np.imag(e))] for e in w],
            "spectral_radius": float(np.abs(w[k])), "stable": bool(np.abs(w[k]) < 1),
            "dominant": {"eigenvalue": [float(np.real(w[k])), float(np.imag(w[k]))],
                         "vector": {n: float(np.real(c)) for n, c in zip(names, vec)}}}
