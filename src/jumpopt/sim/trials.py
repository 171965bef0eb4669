"""Tracking trials: the controller of :mod:`jumpopt.sim.controller` run on one robot, and the outcome judged.

A *trial* runs the controller on a robot drawn by :mod:`jumpopt.sim.mismatch` (or on the model itself, the
*nominal* trial), simulated by :meth:`jumpopt.sim.simulator.Simulator.run_sampled`, and classifies the
outcome: success, or one or more failure kinds (:data:`FAILURES`). :func:`summarize_trials` turns the
rows of many trials into a success rate, quantiles and failure counts, and the height the rate comes with
(issue 28 §3): the median and 5th percentile of the tracked height, over all trials and over the
successful ones, in metres and as a share of the plan's CoG rise (:func:`rise_fraction`), the success
rate had a success to reach 50 / 80 / 90 % of that rise (:data:`HEIGHT_FRACTIONS`), and whether the
heights split in two (:func:`height_modes`).

A whole motion's reference (issue 31, :attr:`Reference.has_landing`) runs on through the landing
(``run_sampled(..., land=True)``, to the plan's rest + :data:`~jumpopt.sim.controller.LANDING_SETTLE`): a trial
succeeds when its jump does (to the apex, the kinds of :data:`FAILURES`, judged as a jump's) and it lands
(:data:`LANDING_FAILURES`); its row adds the landing's numbers (:data:`LANDING_ROW_KEYS`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from jumpopt.config.schema import Config
from jumpopt.config.schema import Tracking as TrackingSettings
from jumpopt.robot.layout import JOINTS, F, Q, X
from jumpopt.robot.model import Robot, robot_of
from jumpopt.sim.controller import Gains, Reference, TrackingController, design_gains
from jumpopt.sim.mismatch import RealRobot, draw, nominal
from jumpopt.sim.simulator import SimResult, Simulator, range_excursion_deg

#: failure kinds of a trial, in the order they are reported
FAILURES = ("slip", "early_liftoff", "fall", "stop_impact", "timeout", "short")


#: what each failure kind means (tracking.json carries it)
FAILURE_MEANING = {
    "slip": "|f_x| > mu f_z while f_z >= the slip-detection force (eq. 42)",
    "early_liftoff": "the toe left the ground more than tracking.early_liftoff_ms before the plan's takeoff, "
                     "or while the CoG was descending",
    "fall": "the hip came near the ground, the toe touched down before the apex, or the toe cleared the ground "
            "by less than tracking.min_toe_clearance_mm at the apex",
    "stop_impact": "the joint stops (eq. 31) absorbed more than tracking.stop_impact_energy_mJ",
    "timeout": "no apex within the simulated time, or the integrator gave up",
    "short": "the CoG rose less than tracking.min_height_fraction of the plan's CoG rise (apex height less the "
             "plan's initial CoG height; 0 by default: never)",
}

#: a whole motion's further failure kinds (after the apex), in the order they are reported
LANDING_FAILURES = ("bounce", "landing_slip", "landing_fall", "landing_stop_impact", "not_landed")

#: what each landing failure kind means
LANDING_FAILURE_MEANING = {
    "bounce": "the toe left the ground again after the touchdown (f_z < 0 in the landing)",
    "landing_slip": "|f_x| > mu f_z in the landing while f_z >= the slip-detection force, or a touchdown impulse "
                    "outside the friction cone (|L_x| > mu L_z)",
    "landing_fall": "the hip came near the ground in the landing",
    "landing_stop_impact": "the joint stops (eq. 31) absorbed more than tracking.stop_impact_energy_mJ after the "
                           "apex (the descent and the landing)",
    "not_landed": "the jump reached its apex but no touchdown and landing to the end of the run (the plan's rest "
                  "+ the settling margin), or the integrator gave up after the apex",
}

#: a landing trial's row keys beyond a jump's (trials.csv's landing columns, in order)
LANDING_ROW_KEYS = ("touchdown_time_s", "impulse_normal_N_s", "impact_energy_lost_J", "landing_peak_ground_force_N",
                    "landing_peak_ground_force_per_mg", "lowest_cog_m", "final_joint_speed_rad_per_s",
                    "landing_stop_energy_J", "landing_joint_error_max_deg", "landing_joint_error_rms_deg")


def failure_kinds(ref: Reference | None = None) -> tuple:
    """The failure kinds of a trial on ``ref``: :data:`FAILURES`, and :data:`LANDING_FAILURES` after them
    when the reference has a landing."""
    return FAILURES + (LANDING_FAILURES if ref is not None and ref.has_landing else ())


def failure_meaning(ref: Reference | None = None) -> dict:
    """:data:`FAILURE_MEANING`, with the landing kinds' when ``ref`` has a landing."""
    return {**FAILURE_MEANING, **(LANDING_FAILURE_MEANING if ref is not None and ref.has_landing else {})}

#: shares of the plan's CoG rise at which tracking.json also gives the success rate (from the rows)
HEIGHT_FRACTIONS = (0.5, 0.8, 0.9)

#: the bimodality rule of :func:`height_modes`: a trial is *near the plan* when its CoG rise is within
#: NEAR_PLAN of the plan's (|fraction - 1| <= 0.1), *low* when below LOW_FRACTION of it; the heights are
#: *bimodal* when at least BIMODAL_SHARE of the trials are near the plan and at least as many are low
NEAR_PLAN, LOW_FRACTION, BIMODAL_SHARE = 0.1, 0.5, 0.1


def rise_fraction(height, plan_apex_height, initial_cog_height) -> float | None:
    """A CoG height as a share of the plan's CoG rise: (height - z0) / (plan's apex - z0), z0 the plan's
    initial CoG height (the datum of both); None when a number is missing or the plan does not rise."""
    if height is None or plan_apex_height is None or initial_cog_height is None:
        return None
    rise = plan_apex_height - initial_cog_height
    return float((height - initial_cog_height) / rise) if rise > 0 else None


@dataclass
class Trial:
    """One tracked jump: the robot it ran on, the simulation, and its outcome (``row``)."""
    index: int | None                # None: the nominal trial
    real: RealRobot
    result: SimResult
    robot: Robot
    row: dict
    controller: TrackingController | None = None     # the controller that ran it (its landing tick, its log)

    @property
    def success(self) -> bool:
        return self.row["success"]


def _joint_errors(res: SimResult, ref: Reference, t_flight_end: float | None = None) -> dict:
    """Max and RMS joint-angle error against the plan at the control ticks, in stance and flight (by the
    robot's phase at each tick) [deg]; the flight up to ``t_flight_end`` (default: the run's end)."""
    out = {}
    t_end = float(res.t[-1]) if t_flight_end is None else float(t_flight_end)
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


def classify(res: SimResult, robot: Robot, ref: Reference, st: TrackingSettings,
             landing_tick: int | None = None) -> dict:
    """A tracked jump's numbers (apex height and its share of the plan's CoG rise, beta and toe clearance,
    takeoff, stop energy, joint errors, range excursion) and its failure kinds; ``success`` when there are
    none. A reference with a landing: the jump's part judged to its apex as a jump's, then the landing
    (:func:`_classify_motion`; ``landing_tick``: the controller's, default the first tick at the touchdown)."""
    if ref.has_landing:
        return _classify_motion(res, robot, ref, st, landing_tick)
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
    height = float(q_end[Q["z_G"]]) if res.status == "apex" else None
    frac = rise_fraction(height, ref.apex.get("apex_height_m"), ref.initial_cog_height)
    if st.min_height_fraction > 0 and frac is not None and frac < st.min_height_fraction:
        kinds.append("short")
    row = {"success": not kinds, "failures": ";".join(kinds), "status": res.status,
           "takeoff_time_s": t_to, "apex_time_s": res.apex_time,
           "apex_height_m": height, "rise_fraction": frac,
           "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_end))) if res.status == "apex" else None,
           "apex_toe_clearance_m": toe if res.status == "apex" else None,
           "highest_cog_m": float(res.q[:, Q["z_G"]].max()),
           "stop_energy_J": float(res.stop_energy), "range_excursion_deg": range_excursion_deg(res, robot),
           "peak_command_Nm": float(np.abs(res.command).max()) if res.command is not None else None,
           "saturated_share": _saturated_share(res)}
    row.update(_joint_errors(res, ref))
    return row


def _stop_energy_at(res: SimResult, robot: Robot, t: float) -> float:
    """The energy the stops took out up to ``t``: the run's exact total (``res.stop_energy``) split at ``t`` in
    the ratio of the stops' power (eq. 31) integrated over the run's own samples (trapezoid; exact when one side
    has none, as when the stops are not touched there)."""
    total = float(res.stop_energy)
    if total == 0.0 or t >= res.t[-1]:
        return total
    power = np.array([-float(np.dot(robot.stop_torque(q, dq), dq[Q.joints])) for q, dq in zip(res.q, res.dq)])
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    before, whole = float(np.interp(t, res.t, work)), float(work[-1])
    return total * before / whole if whole != 0.0 else total


def landing_start_tick(touchdown_time: float, sample_time: float) -> int:
    """The first control tick at or after a touchdown: the one at which a controller sees the robot landed."""
    return int(np.ceil(touchdown_time / sample_time - 1e-9))


def _classify_motion(res: SimResult, robot: Robot, ref: Reference, st: TrackingSettings,
                     landing_tick: int | None) -> dict:
    """A tracked whole motion: the jump to its apex with :data:`FAILURES` (as a jump's, on the apex state of
    the run's dense output), then the landing with :data:`LANDING_FAILURES`, judged when the apex came."""
    t_td = res.touchdown_time
    t_apex = res.apex_time
    landed_phase = t_td is not None            # the run got to the ground again after its apex
    kinds = []
    if res.status == "slip" and not landed_phase:
        kinds.append("slip")
    t_to = res.takeoff_time
    if t_to is not None and (t_to < ref.t_takeoff - st.early_liftoff or (t_apex is not None and t_apex == t_to)):
        kinds.append("early_liftoff")
    q_apex = _apex_state(res, t_apex)
    toe = float(robot.positions(q_apex)["toe"][1]) if q_apex is not None else None
    if (res.status == "fell" and not landed_phase) or (toe is not None and toe < st.min_toe_clearance):
        kinds.append("fall")
    e_apex = _stop_energy_at(res, robot, t_apex) if t_apex is not None else float(res.stop_energy)
    if e_apex > st.stop_impact_energy:
        kinds.append("stop_impact")
    if t_apex is None and res.status in ("timeout", "landed"):
        kinds.append("timeout")
    height = float(q_apex[Q["z_G"]]) if q_apex is not None else None
    frac = rise_fraction(height, ref.apex.get("apex_height_m"), ref.initial_cog_height)
    if st.min_height_fraction > 0 and frac is not None and frac < st.min_height_fraction:
        kinds.append("short")
    e_land = float(res.stop_energy) - e_apex
    if t_apex is not None:                       # the landing's verdict
        if res.status == "bounce":
            kinds.append("bounce")
        elif res.status == "slip":
            kinds.append("landing_slip")
        elif res.status == "fell":
            kinds.append("landing_fall")
        elif res.status != "landed":
            kinds.append("not_landed")
        if e_land > st.stop_impact_energy:
            kinds.append("landing_stop_impact")
    order = failure_kinds(ref)
    kinds = sorted(set(kinds), key=order.index)
    row = {"success": not kinds, "failures": ";".join(kinds), "status": res.status,
           "takeoff_time_s": t_to, "apex_time_s": t_apex,
           "apex_height_m": height, "rise_fraction": frac,
           "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_apex))) if q_apex is not None else None,
           "apex_toe_clearance_m": toe,
           "highest_cog_m": float(res.q[:, Q["z_G"]].max()),
           "stop_energy_J": e_apex, "range_excursion_deg": range_excursion_deg(res, robot),
           "peak_command_Nm": float(np.abs(res.command).max()) if res.command is not None else None,
           "saturated_share": _saturated_share(res)}
    row.update(_joint_errors(res, ref, t_flight_end=t_td))
    row.update(_landing_numbers(res, robot, ref, e_land, landing_tick))
    return row


def _apex_state(res: SimResult, t_apex: float | None):
    """q at the run's apex: from its dense output (the flight's side), else its last sample up to the apex."""
    if t_apex is None:
        return None
    try:
        return res.state_at(t_apex, "flight")[X.q]
    except ValueError:              # no flight segment there (a result without dense output)
        return res.q[max(int(np.searchsorted(res.t, t_apex, side="right")) - 1, 0)]


def _landing_numbers(res: SimResult, robot: Robot, ref: Reference, e_land: float, landing_tick: int | None) -> dict:
    """The landing's row keys (:data:`LANDING_ROW_KEYS`); None each where the run did not land."""
    out = dict.fromkeys(LANDING_ROW_KEYS)
    out["landing_stop_energy_J"] = e_land
    t_td = res.touchdown_time
    if t_td is None:
        return out
    land = res.phase == "landing"
    fz = res.f[land, F["f_z"]]
    mg = robot.total_mass * robot.g
    out.update({"touchdown_time_s": t_td,
                "impulse_normal_N_s": float(res.impact_impulse[1]) if res.impact_impulse is not None else None,
                "impact_energy_lost_J": res.impact_energy_lost,
                "landing_peak_ground_force_N": float(fz.max()),
                "landing_peak_ground_force_per_mg": float(fz.max() / mg),
                "lowest_cog_m": float(res.q[land, Q["z_G"]].min()),
                "final_joint_speed_rad_per_s": float(np.abs(res.dq[-1, Q.joints]).max())})
    k0 = landing_start_tick(t_td, ref.sample_time) if landing_tick is None else landing_tick
    k = np.arange(k0, len(ref.t))
    tk = k * ref.sample_time
    k, tk = k[tk <= res.t[-1] + 1e-12], tk[tk <= res.t[-1] + 1e-12]
    if len(k) and land.sum() > 1:
        th = np.column_stack([np.interp(tk, res.t[land], res.q[land, j]) for j in Q.indices(JOINTS)])
        err = np.rad2deg(th - ref.theta["landing"][np.minimum(k - k0, len(ref.t) - 1)])
        out["landing_joint_error_max_deg"] = float(np.abs(err).max())
        out["landing_joint_error_rms_deg"] = float(np.sqrt(np.mean(err ** 2)))
    return out


def _saturated_share(res: SimResult) -> float | None:
    """Share of the samples at which the envelope cut the command (on either joint)."""
    if res.command is None or not len(res.tau):
        return None
    cut = np.any(np.abs(res.command - res.tau) > 1e-9 * (1 + np.abs(res.command)), axis=1)
    return float(np.mean(cut))


def run_trial(cfg: Config, ref: Reference, index: int | None, seed: int = 0, real: RealRobot | None = None) -> Trial:
    """Track the plan on the nominal robot (``index`` None) or on trial ``index``'s draw for ``seed`` (or on
    ``real``, a robot given). A reference with a landing: on through the touchdown to ``ref.t``'s end (the
    plan's rest + the settling margin)."""
    st = cfg.tracking
    if real is None:
        real = nominal(cfg) if index is None else draw(cfg, st.mismatch, seed, index)
    robot = robot_of(real.params, spring_width=0.0, guide_friction=real.guide_friction)
    # gains designed on the model the controller knows (never on the drawn robot)
    gains = trial_gains(cfg)
    envelope = dataclasses.replace(real.params.motor, torque_margin=st.controller.torque_margin)
    sim = Simulator(robot, rtol=st.rtol, atol=st.atol, saturating=True, torque_gain=real.torque_gain,
                    motor=envelope, slip_force_min=cfg.baseline.slip_force_min)
    q0 = robot.initial_q(real.initial_posture)
    ctrl = TrackingController(ref, gains, st.controller.phase_source)
    # a whole motion: on through the touchdown to the plan's rest + the settling margin (ref.t's end)
    res = sim.run_sampled(ctrl, q0, t_max=float(ref.t[-1]), sample_time=st.controller.sample_time,
                          delay=st.controller.delay, **({"land": True} if ref.has_landing else {}))
    row = {"trial": "nominal" if index is None else index,
           **classify(res, robot, ref, st, **({"landing_tick": ctrl.landing_tick} if ref.has_landing else {}))}
    row.update({k: real.factors[k] for k in sorted(real.factors)})
    return Trial(index, real, res, robot, row, ctrl)


_GAINS: dict = {}


def trial_gains(cfg: Config) -> Gains:
    """The gains of eq. (26) for ``cfg`` (designed once per process and config)."""
    key = (cfg.robot, cfg.initial_posture, cfg.tracking.controller)
    if key not in _GAINS:
        robot = robot_of(cfg.robot)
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
    against the plan's apex (:attr:`Reference.apex`); None each when the run reached no apex (a whole
    motion's row: its apex on the way to the landing)."""
    motion = "touchdown_time_s" in row
    if (row.get("apex_height_m") is None) if motion else row["status"] != "apex":
        return None, None, None
    return (abs(row["apex_height_m"] - plan["apex_height_m"]) / plan["apex_height_m"],
            abs(row["apex_inclination_deg"] - plan["apex_inclination_deg"]),
            abs(row["apex_toe_clearance_m"] - plan["apex_toe_clearance_m"]) / max(abs(plan["apex_toe_clearance_m"]),
                                                                                  1e-9))


def nominal_checks(row: dict, ref: Reference, st: TrackingSettings) -> dict:
    """The nominal tracked jump against the plan, each number with its threshold and verdict. A whole
    motion's: ``succeeded`` needs the landing too (no failure of any kind, so the robot landed), and the
    touchdown impulse within ``tracking.max_impulse_error_percent`` of the plan's, the stops quiet in the
    landing (``tracking.max_stop_energy_mJ``); the other landing numbers: :func:`landing_against_plan`."""
    h_err, b_err, c_err = apex_errors(row, ref.apex)
    out = {"succeeded": {"value": row["failures"] or "success", "threshold": "success", "passed": row["success"]},
           "height_error": at_most(h_err, st.max_height_error_percent / 100),
           "apex_inclination_error_deg": at_most(b_err, st.max_apex_inclination_error_deg),
           "toe_clearance_error": at_most(c_err, st.max_toe_clearance_error_percent / 100),
           "stop_energy_J": at_most(row["stop_energy_J"], st.max_stop_energy)}
    if ref.has_landing:
        d = landing_against_plan(row, ref)
        out["landed"] = {"value": row["status"], "threshold": "landed", "passed": row["status"] == "landed"}
        out["impulse_error"] = at_most(d["impulse_error_per_momentum"], st.max_impulse_error_percent / 100)
        out["landing_stop_energy_J"] = at_most(row.get("landing_stop_energy_J"), st.max_stop_energy)
    return out


def landing_against_plan(row: dict, ref: Reference) -> dict:
    """A tracked landing's numbers against the plan's (:attr:`Reference.landing`), reported without a
    threshold but the impulse's (:func:`nominal_checks`): touchdown time error [s] (tracked - plan), normal
    impulse error per the touchdown's momentum, impact loss, peak ground force and lowest CoG differences
    (tracked - plan)."""
    p = ref.landing or {}

    def diff(key, plan_key, rel=False):
        v, w = row.get(key), p.get(plan_key)
        if v is None or w is None:
            return None
        return abs(v - w) / max(abs(w), 1e-12) if rel else v - w
    return {"touchdown_time_error_s": diff("touchdown_time_s", "touchdown_time_s"),
            # per the touchdown's momentum m |v_z|, as verification's (a soft landing's L_z may be ~0)
            "impulse_error_per_momentum": (None if row.get("impulse_normal_N_s") is None or "impulse_normal_N_s"
                                           not in p else abs(row["impulse_normal_N_s"] - p["impulse_normal_N_s"])
                                           / max(p.get("touchdown_momentum_N_s") or 0.0, 1e-9)),
            "impact_energy_lost_difference_J": diff("impact_energy_lost_J", "impact_energy_lost_J"),
            "peak_ground_force_difference_N": diff("landing_peak_ground_force_N", "peak_ground_force_N"),
            "peak_ground_force_per_mg_difference": diff("landing_peak_ground_force_per_mg", "peak_ground_force_per_mg"),
            "lowest_cog_difference_m": diff("lowest_cog_m", "lowest_cog_m")}


def summarize_trials(rows: list, requested: int, plan_apex_height: float | None = None,
                     initial_cog_height: float | None = None, kinds: tuple | None = None) -> dict:
    """Success rate, the median and 5-95 % quantiles of the outcome, and the failure kinds' counts; given
    the plan's apex and initial CoG heights, also the tracked height the rate comes with
    (``tracked_height``: :func:`tracked_heights`), the success rate at each of :data:`HEIGHT_FRACTIONS`
    (``success_rate_at_height_fraction``: :func:`success_rate_at`) and the bimodality
    (``height_modes``: :func:`height_modes`), all from the rows. ``kinds``: the failure kinds counted (default
    :data:`FAILURES`, with :data:`LANDING_FAILURES` when the rows are a whole motion's); with the landing kinds the
    landing's numbers get their quantiles too."""
    landing = any("touchdown_time_s" in r for r in rows)
    kinds = (FAILURES + (LANDING_FAILURES if landing else ())) if kinds is None else tuple(kinds)
    n = len(rows)
    ok = [r for r in rows if r["success"]]
    out = {"requested": requested, "finished": n, "successes": len(ok),
           "success_rate": len(ok) / n if n else None,
           "failures": {k: sum(k in r["failures"].split(";") for r in rows) for k in kinds}}
    keys = ("apex_height_m", "apex_inclination_deg", "apex_toe_clearance_m", "stop_energy_J",
            "takeoff_time_s", "stance_joint_error_max_deg", "flight_joint_error_max_deg")
    if landing:
        # a robot whose jump failed (an early liftoff, a slip in the push) often comes down at once and is counted
        # in the landing's kinds too: the landing's own rate is over the robots whose jump succeeded
        jumped = [r for r in rows if not set(r["failures"].split(";")) & set(FAILURES)]
        landed = [r for r in jumped if not set(r["failures"].split(";")) & set(LANDING_FAILURES)]
        out["landing_after_a_successful_jump"] = {
            "jumps_succeeded": len(jumped), "landed": len(landed),
            "rate": len(landed) / len(jumped) if jumped else None,
            "failures": {k: sum(k in r["failures"].split(";") for r in jumped) for k in LANDING_FAILURES}}
    if set(LANDING_FAILURES) & set(kinds):
        keys += ("touchdown_time_s", "impulse_normal_N_s", "impact_energy_lost_J", "landing_peak_ground_force_per_mg",
                 "lowest_cog_m", "landing_stop_energy_J", "final_joint_speed_rad_per_s", "landing_joint_error_max_deg")
    for key in keys:
        vals = np.array([r[key] for r in rows if r.get(key) is not None], float)
        out[key] = ({"median": float(np.median(vals)), "q05": float(np.quantile(vals, 0.05)),
                     "q95": float(np.quantile(vals, 0.95)), "n": int(len(vals))} if len(vals) else None)
    if plan_apex_height is not None and initial_cog_height is not None and plan_apex_height > initial_cog_height:
        plan = (plan_apex_height, initial_cog_height)
        out["tracked_height"] = tracked_heights(rows, *plan)
        out["success_rate_at_height_fraction"] = {f"{f:g}": success_rate_at(rows, f, *plan) for f in HEIGHT_FRACTIONS}
        out["height_modes"] = height_modes(rows, *plan)
    return out


def reached_height(row: dict) -> float | None:
    """The CoG height a trial reached: its apex height, or, for a run that ended before its apex (a slip,
    a fall, a timeout), the highest CoG height of the run."""
    return row["apex_height_m"] if row.get("apex_height_m") is not None else row.get("highest_cog_m")


def _height_stats(heights: list, plan_apex_height: float, initial_cog_height: float) -> dict:
    h = np.array([v for v in heights if v is not None], float)
    if not len(h):
        return {"n": 0, "median_m": None, "q05_m": None, "median_fraction": None, "q05_fraction": None}
    med, q05 = float(np.median(h)), float(np.quantile(h, 0.05))
    return {"n": int(len(h)), "median_m": med, "q05_m": q05,
            "median_fraction": rise_fraction(med, plan_apex_height, initial_cog_height),
            "q05_fraction": rise_fraction(q05, plan_apex_height, initial_cog_height)}


def tracked_heights(rows: list, plan_apex_height: float, initial_cog_height: float) -> dict:
    """The median and 5th percentile (numpy's linear interpolation) of the trials' tracked height, in
    metres and as a share of the plan's CoG rise: ``all`` over every trial (at :func:`reached_height`),
    ``successful`` over the successful ones (all at an apex)."""
    plan = (plan_apex_height, initial_cog_height)
    return {"plan_apex_height_m": plan_apex_height, "plan_initial_cog_height_m": initial_cog_height,
            "plan_cog_rise_m": plan_apex_height - initial_cog_height,
            "fraction_of": "the plan's CoG rise: (height - plan's initial CoG height) / (plan's apex - the same)",
            "all": {**_height_stats([reached_height(r) for r in rows], *plan),
                    "over": "all trials; one that ended before its apex at the highest CoG height it reached"},
            "successful": {**_height_stats([r["apex_height_m"] for r in rows if r["success"]], *plan),
                           "over": "the successful trials (their apex)"}}


def success_rate_at(rows: list, fraction: float, plan_apex_height: float, initial_cog_height: float) -> float | None:
    """The share of the trials that would succeed had tracking.min_height_fraction been ``fraction``: no
    failure but "short", and an apex whose CoG rise is at least ``fraction`` of the plan's."""
    if not rows:
        return None

    def ok(r):
        other = [k for k in r["failures"].split(";") if k and k != "short"]
        frac = rise_fraction(r.get("apex_height_m"), plan_apex_height, initial_cog_height)
        return not other and frac is not None and frac >= fraction
    return sum(ok(r) for r in rows) / len(rows)


def height_modes(rows: list, plan_apex_height: float, initial_cog_height: float) -> dict:
    """Whether the trials' heights (:func:`reached_height`, all trials) split in two: the share near the
    plan (CoG rise within NEAR_PLAN of the plan's), the share low (below LOW_FRACTION of it), and
    ``bimodal`` when both reach BIMODAL_SHARE (the rule of :data:`NEAR_PLAN`)."""
    fr = [rise_fraction(reached_height(r), plan_apex_height, initial_cog_height) for r in rows]
    n = len(rows)
    near = sum(f is not None and abs(f - 1) <= NEAR_PLAN for f in fr) / n if n else None
    low = sum(f is not None and f < LOW_FRACTION for f in fr) / n if n else None
    return {"near_plan_share": near, "low_share": low,
            "bimodal": bool(n and near >= BIMODAL_SHARE and low >= BIMODAL_SHARE),
            "rule": f"over all trials: near the plan = CoG rise within {100 * NEAR_PLAN:g} % of the plan's, low = "
                    f"below {100 * LOW_FRACTION:g} % of it; bimodal when each share is at least "
                    f"{100 * BIMODAL_SHARE:g} %"}
