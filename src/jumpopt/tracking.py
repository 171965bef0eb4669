"""Closed-loop tracking of a planned jump as the paper's robot runs it (eq. 26, Fig. 7).

Every ``sample_time`` the controller reads the joint encoders (``measurement_delay`` old) and commands

    tau_ref = tau_ff(t) + Kp (theta_ref(t) - theta) + Kd (dtheta_ref(t) - dtheta)       (eq. 26)

with the plan's torque as feed-forward and the plan's joint angles and rates as the reference, on the
plan's clock (the controller has no contact sensor). The command is held until the next tick (zero-order
hold) and the motor's full envelope (eqs 39-41 without the plan's 20 % reserve, §IV-C) saturates what
the joint receives. The robot is simulated by :meth:`jumpopt.simulate.Simulator.run_sampled`: exact
spring and joint stops, events located by root finding, the phase switching when the physics says so.

A *trial* runs the controller on a robot drawn by :mod:`jumpopt.mismatch` (or on the model itself, the
*nominal* trial) and classifies the outcome: success, or one or more failure kinds (:data:`FAILURES`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .config import Config, Controller
from .config import Tracking as TrackingSettings
from .layout import JOINTS, Q, X
from .mismatch import RealRobot, draw, nominal
from .model import Robot
from .simulate import SimResult, Simulator, range_excursion_deg

PHASE_SOURCES = ("contact", "plan")    #: which half of the plan the controller follows (see TrackingController)
SUBSAMPLES = 8       #: plan samples per control period averaged into its feed-forward
#: failure kinds of a trial, in the order they are reported
FAILURES = ("slip", "early_liftoff", "fall", "stop_impact", "timeout")
#: what each failure kind means (tracking.json carries it)
FAILURE_MEANING = {
    "slip": "|f_x| > mu f_z while f_z >= the slip-detection force (eq. 42)",
    "early_liftoff": "the toe left the ground more than tracking.early_liftoff_ms before the plan's takeoff, "
                     "or while the CoG was descending",
    "fall": "the hip came near the ground, the toe touched down before the apex, or the toe cleared the ground "
            "by less than tracking.min_toe_clearance_mm at the apex",
    "stop_impact": "the joint stops (eq. 31) absorbed more than tracking.stop_impact_energy_mJ",
    "timeout": "no apex within the simulated time, or the integrator gave up",
}


@dataclass(frozen=True)
class Gains:
    """PD gains of eq. (26), per joint [hip, knee]: Kp [Nm/rad], Kd [Nm s/rad]."""
    kp: tuple[float, float]
    kd: tuple[float, float]

    def to_dict(self) -> dict:
        return {f"{j}_kp_Nm_per_rad": self.kp[i] for i, j in enumerate(("hip", "knee"))} | \
               {f"{j}_kd_Nm_s_per_rad": self.kd[i] for i, j in enumerate(("hip", "knee"))}


def joint_inertias(robot: Robot, q) -> dict:
    """The joint-space inertia seen by each joint, per phase [kg m^2]: the diagonal of the inverse of
    the joints' acceleration response to unit torques at rest (the other coordinates follow the phase's
    constraints)."""
    out = {}
    zero = np.zeros(len(Q))
    for ph in ("stance", "flight"):
        base = robot.forward_dynamics(q, zero, np.zeros(len(JOINTS)), ph)[0]
        resp = np.zeros((len(JOINTS), len(JOINTS)))
        for i in range(len(JOINTS)):
            e = np.zeros(len(JOINTS))
            e[i] = 1.0
            resp[:, i] = (robot.forward_dynamics(q, zero, e, ph)[0] - base)[Q.joints]
        out[ph] = np.diag(np.linalg.inv(resp))
    return out


def design_gains(robot: Robot, q, ctrl: Controller) -> Gains:
    """Kp = I w^2, Kd = 2 zeta I w per joint with w = 2 pi ``bandwidth``, I the joint's smaller inertia of
    the two phases at ``q`` (so the sampled loop is stable in both); explicit gains in ``ctrl`` win."""
    inertia = np.minimum(*joint_inertias(robot, q).values())
    w = 2 * np.pi * ctrl.bandwidth
    kp = inertia * w ** 2
    kd = 2 * ctrl.damping_ratio * inertia * w
    given_kp, given_kd = (ctrl.hip_kp, ctrl.knee_kp), (ctrl.hip_kd, ctrl.knee_kd)
    kp = tuple(float(g if g is not None else k) for g, k in zip(given_kp, kp))
    kd = tuple(float(g if g is not None else k) for g, k in zip(given_kd, kd))
    return Gains(kp, kd)


@dataclass(frozen=True)
class Reference:
    """The plan as the controller sees it: per phase, its values at the control ticks (numpy only, so it
    pickles to workers), and the plan's figures at takeoff and apex to judge a tracked jump by.

    The stance rows hold the plan's stance; past the plan's takeoff (a late takeoff) its stance side at
    takeoff goes on, the angles running on at takeoff's rates. The flight rows hold the flight, clamped
    at takeoff (an early takeoff starts from the flight side at takeoff) and held at the apex.
    """
    sample_time: float
    t: np.ndarray               # tick times
    theta: dict                 # phase -> (n, 2) planned joint angles at the ticks
    dtheta: dict                # phase -> (n, 2) planned joint rates
    tau_ff: dict                # phase -> (n, 2) planned torques (feed-forward)
    t_takeoff: float
    t_end: float
    apex: dict                  # plan's apex_height_m, apex_inclination_deg, apex_toe_clearance_m

    @classmethod
    def from_trajectory(cls, traj, sample_time: float, robot: Robot, t_max: float | None = None) -> Reference:
        """Sample ``traj`` (a :class:`~jumpopt.trajectory.JumpTrajectory`) at the ticks up to ``t_max``
        (default: the plan's apex + 0.3 s)."""
        t_max = traj.t_end + 0.3 if t_max is None else t_max
        t = np.arange(0.0, t_max + 1e-12, sample_time)
        theta, dtheta, tau = {}, {}, {}
        sub = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * sample_time      # midpoints within a period
        for ph, (a, b) in (("stance", (0.0, traj.t_takeoff)), ("flight", (traj.t_takeoff, traj.t_end))):
            s = traj.sample(np.clip(t, a, b), ph)
            theta[ph], dtheta[ph] = s["q"][:, Q.joints], s["dq"][:, Q.joints]
            # the feed-forward held over a period is the plan's mean torque over it (its impulse), not
            # the torque at its start: where the plan's torque moves within a period (the last ms of
            # stance carry ~250 W), a sample-and-hold would add or drop that period's work
            ts = np.clip((t[:, None] + sub[None, :]).ravel(), a, b)
            tau[ph] = traj.sample(ts, ph)["tau"].reshape(len(t), SUBSAMPLES, -1).mean(axis=1)
            if ph == "stance":     # a late takeoff: the push goes on, the angles run on at takeoff's rates
                late = t > b
                theta[ph][late] += np.outer(t[late] - b, dtheta[ph][late][0]) if late.any() else 0.0
            else:                  # past the apex: hold its posture
                dtheta[ph][t > b] = 0.0
        q_apex = traj.sample([traj.t_end], "flight")["q"][0]
        apex = {"apex_height_m": float(q_apex[Q["z_G"]]),
                "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_apex))),
                "apex_toe_clearance_m": float(robot.positions(q_apex)["toe"][1])}
        return cls(float(sample_time), t, theta, dtheta, tau, float(traj.t_takeoff), float(traj.t_end), apex)


class TrackingController:
    """Eq. (26) on the reference's ticks, on the plan of the phase the robot is in: contact tells the
    controller which half of the plan to follow, so a takeoff that comes a little late (or early) does
    not apply the flight's torques to a leg still on the ground. Within a phase the plan's clock runs."""

    def __init__(self, reference: Reference, gains: Gains, phase_source: str = "contact",
                 flight_clock: str = "takeoff"):
        """``phase_source``: "contact" follows the plan of the phase the robot is in (a contact sensor);
        "plan" switches to the flight's plan at the plan's takeoff, whatever the toe does (the paper's
        time-indexed controller). ``flight_clock`` (contact only): "takeoff" runs the flight's plan from the
        tick at which the controller first sees the robot in flight (a late takeoff shifts it by whole
        periods); "plan" runs it on the plan's clock. One controller per run (it remembers the takeoff)."""
        if phase_source not in PHASE_SOURCES:
            raise ValueError(f"phase_source = {phase_source!r}: expected one of {', '.join(PHASE_SOURCES)}")
        self.ref = reference
        self.kp, self.kd = np.asarray(gains.kp), np.asarray(gains.kd)
        self.phase_source = phase_source
        self.flight_clock = flight_clock
        self._shift = None
        self._plan_first_flight_tick = int(np.ceil(reference.t_takeoff / reference.sample_time - 1e-9))

    def _index(self, t: float) -> int:
        return int(min(round(t / self.ref.sample_time), len(self.ref.t) - 1))

    def __call__(self, t: float, x_measured, phase: str) -> np.ndarray:
        k = self._index(t)
        if self.phase_source == "plan":
            phase = "stance" if k < self._plan_first_flight_tick else "flight"
        elif phase == "flight" and self.flight_clock == "takeoff":
            if self._shift is None:
                self._shift = k - self._plan_first_flight_tick
            k = int(np.clip(k - self._shift, 0, len(self.ref.t) - 1))
        x = np.asarray(x_measured, float)
        return (self.ref.tau_ff[phase][k] + self.kp * (self.ref.theta[phase][k] - x[X.joints])
                + self.kd * (self.ref.dtheta[phase][k] - x[X.joint_rates]))


@dataclass
class Trial:
    """One tracked jump: the robot it ran on, the simulation, and its outcome (``row``)."""
    index: int | None                # None: the nominal trial
    real: RealRobot
    result: SimResult
    robot: Robot
    row: dict

    @property
    def success(self) -> bool:
        return self.row["success"]


def _joint_errors(res: SimResult, ref: Reference) -> dict:
    """Max and RMS joint-angle error against the plan at the control ticks, in stance and flight (by the
    robot's phase at each tick) [deg]."""
    out = {}
    t_end = float(res.t[-1])
    t_to = res.takeoff_time if res.takeoff_time is not None else t_end
    for ph, (a, b) in (("stance", (0.0, t_to)), ("flight", (t_to, t_end))):
        m = (ref.t >= a) & (ref.t <= b) & (ref.t <= t_end)
        if ph == "flight":
            m &= ref.t > a
        if not m.any() or (ph == "flight" and res.takeoff_time is None):
            out[f"{ph}_joint_error_max_deg"] = out[f"{ph}_joint_error_rms_deg"] = None
            continue
        own = res.phase == ph              # the run's samples of this phase (every tick is one)
        if not own.any():
            out[f"{ph}_joint_error_max_deg"] = out[f"{ph}_joint_error_rms_deg"] = None
            continue
        th = np.column_stack([np.interp(ref.t[m], res.t[own], res.q[own, j]) for j in Q.indices(JOINTS)])
        err = np.rad2deg(th - ref.theta[ph][m])
        out[f"{ph}_joint_error_max_deg"] = float(np.abs(err).max())
        out[f"{ph}_joint_error_rms_deg"] = float(np.sqrt(np.mean(err ** 2)))
    return out


def classify(res: SimResult, robot: Robot, ref: Reference, st: TrackingSettings) -> dict:
    """A tracked jump's numbers (apex height, beta and toe clearance, takeoff, stop energy, joint errors,
    range excursion) and its failure kinds; ``success`` when there are none."""
    kinds = []
    if res.status == "slip":
        kinds.append("slip")
    t_to = res.takeoff_time
    if t_to is not None and (t_to < ref.t_takeoff - st.early_liftoff or
                             ("apex" in res.events and res.events["apex"] == t_to)):
        kinds.append("early_liftoff")
    q_end = res.q[-1]
    toe = float(robot.positions(q_end)["toe"][1])
    if res.status == "fell" or (res.status == "apex" and toe < st.min_toe_clearance):
        kinds.append("fall")
    if res.stop_energy > st.stop_impact_energy:
        kinds.append("stop_impact")
    if res.status == "timeout":
        kinds.append("timeout")
    row = {"success": not kinds, "failures": ";".join(kinds), "status": res.status,
           "takeoff_time_s": t_to, "apex_time_s": res.apex_time,
           "apex_height_m": float(q_end[Q["z_G"]]) if res.status == "apex" else None,
           "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_end))) if res.status == "apex" else None,
           "apex_toe_clearance_m": toe if res.status == "apex" else None,
           "highest_cog_m": float(res.q[:, Q["z_G"]].max()),
           "stop_energy_J": float(res.stop_energy), "range_excursion_deg": range_excursion_deg(res, robot),
           "peak_command_Nm": float(np.abs(res.command).max()) if res.command is not None else None,
           "saturated_share": _saturated_share(res)}
    row.update(_joint_errors(res, ref))
    return row


def _saturated_share(res: SimResult) -> float | None:
    """Share of the samples at which the envelope cut the command (on either joint)."""
    if res.command is None or not len(res.tau):
        return None
    cut = np.any(np.abs(res.command - res.tau) > 1e-9 * (1 + np.abs(res.command)), axis=1)
    return float(np.mean(cut))


def run_trial(cfg: Config, ref: Reference, index: int | None, seed: int = 0) -> Trial:
    """Track the plan on the nominal robot (``index`` None) or on trial ``index``'s draw for ``seed``."""
    st = cfg.tracking
    real = nominal(cfg) if index is None else draw(cfg, st.mismatch, seed, index)
    robot = Robot(real.params, spring_width=0.0, guide_friction=real.guide_friction)
    # gains designed on the model the controller knows (never on the drawn robot)
    gains = trial_gains(cfg)
    envelope = dataclasses.replace(real.params.motor, torque_margin=st.controller.torque_margin)
    sim = Simulator(robot, rtol=st.rtol, atol=st.atol, saturating=True, torque_gain=real.torque_gain,
                    motor=envelope, slip_force_min=cfg.baseline.slip_force_min)
    q0 = robot.initial_q(real.initial_posture)
    res = sim.run_sampled(TrackingController(ref, gains, st.controller.phase_source), q0, t_max=float(ref.t[-1]),
                          sample_time=st.controller.sample_time, delay=st.controller.delay)
    row = {"trial": "nominal" if index is None else index, **classify(res, robot, ref, st)}
    row.update({k: real.factors[k] for k in sorted(real.factors)})
    return Trial(index, real, res, robot, row)


_GAINS: dict = {}


def trial_gains(cfg: Config) -> Gains:
    """The gains of eq. (26) for ``cfg`` (designed once per process and config)."""
    key = (cfg.robot, cfg.initial_posture, cfg.tracking.controller)
    if key not in _GAINS:
        robot = Robot(cfg.robot)
        _GAINS.clear()
        _GAINS[key] = design_gains(robot, robot.initial_q(cfg.initial_posture), cfg.tracking.controller)
    return _GAINS[key]


def trial_row(cfg: Config, ref: Reference, index: int, seed: int) -> dict:
    """Trial ``index``'s row alone (the picklable task of a pool or a cluster)."""
    return run_trial(cfg, ref, index, seed).row


def at_most(value, threshold) -> dict:
    """A number against its threshold: {"value", "threshold", "passed"} (None and non-finite fail)."""
    ok = value is not None and np.isfinite(value) and value <= threshold
    return {"value": value, "threshold": threshold, "passed": bool(ok)}


def apex_errors(row: dict, plan: dict) -> tuple:
    """(relative CoG apex error, beta error [deg], relative toe-clearance error) of a tracked jump's row
    against the plan's apex (:attr:`Reference.apex`); None each when the run reached no apex."""
    if row["status"] != "apex":
        return None, None, None
    return (abs(row["apex_height_m"] - plan["apex_height_m"]) / plan["apex_height_m"],
            abs(row["apex_inclination_deg"] - plan["apex_inclination_deg"]),
            abs(row["apex_toe_clearance_m"] - plan["apex_toe_clearance_m"]) / max(abs(plan["apex_toe_clearance_m"]),
                                                                                  1e-9))


def nominal_checks(row: dict, ref: Reference, st: TrackingSettings) -> dict:
    """The nominal tracked jump against the plan, each number with its threshold and verdict."""
    h_err, b_err, c_err = apex_errors(row, ref.apex)
    return {"succeeded": {"value": row["failures"] or "success", "threshold": "success", "passed": row["success"]},
            "height_error": at_most(h_err, st.max_height_error_percent / 100),
            "apex_inclination_error_deg": at_most(b_err, st.max_apex_inclination_error_deg),
            "toe_clearance_error": at_most(c_err, st.max_toe_clearance_error_percent / 100),
            "stop_energy_J": at_most(row["stop_energy_J"], st.max_stop_energy_mJ * 1e-3)}


def summarize_trials(rows: list, requested: int) -> dict:
    """Success rate, the median and 5-95 % quantiles of the outcome, and the failure kinds' counts."""
    n = len(rows)
    ok = [r for r in rows if r["success"]]
    out = {"requested": requested, "finished": n, "successes": len(ok),
           "success_rate": len(ok) / n if n else None,
           "failures": {k: sum(k in r["failures"].split(";") for r in rows) for k in FAILURES}}
    for key in ("apex_height_m", "apex_inclination_deg", "apex_toe_clearance_m", "stop_energy_J",
                "takeoff_time_s", "stance_joint_error_max_deg", "flight_joint_error_max_deg"):
        vals = np.array([r[key] for r in rows if r.get(key) is not None], float)
        out[key] = ({"median": float(np.median(vals)), "q05": float(np.quantile(vals, 0.05)),
                     "q95": float(np.quantile(vals, 0.95)), "n": int(len(vals))} if len(vals) else None)
    return out
