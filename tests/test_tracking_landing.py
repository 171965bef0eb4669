"""``jumpopt track`` through the landing (issue 31): the controller of eq. (26) follows a whole motion (push,
flight to touchdown, landing to rest), switching to the landing's plan on contact, and a trial fails on the
landing's kinds too (bounce, landing slip, landing fall, landing stop impact, not landed).

The plan: Model A's jump and land on a coarse mesh, solved once in this process (~1 min).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.jump.landing import LandingProblem
from jumpopt.robot.layout import Q, X
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import LANDING_SETTLE, SUBSAMPLES, Reference, TrackingController
from jumpopt.sim.mismatch import RealRobot, nominal
from jumpopt.sim.simulator import SimResult
from jumpopt.sim.trials import (
    FAILURE_MEANING,
    FAILURES,
    LANDING_FAILURES,
    LANDING_ROW_KEYS,
    classify,
    failure_kinds,
    landing_start_tick,
    nominal_checks,
    run_trial,
    summarize_trials,
    trial_gains,
)

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def land():
    """(config, LandingSolution) of the coarse Model A jump and land."""
    cfg = load_config(ROOT / "configs/model_a_land.yaml")
    cfg = dataclasses.replace(
        cfg, problem=dataclasses.replace(cfg.problem, stance_intervals=40, flight_intervals=20, guesses=["deep"]),
        landing=dataclasses.replace(cfg.landing, stance_intervals=30, descent_intervals=15))
    ls = LandingProblem(cfg).solve()
    assert ls.success, ls.status
    return cfg, ls


@pytest.fixture(scope="module")
def motion(land):
    """(config, the motion, its reference)."""
    cfg, ls = land
    traj = ls.trajectory
    ref = Reference.from_trajectory(traj, cfg.tracking.controller.sample_time, robot_of(cfg.robot), impulse=ls.impulse)
    return cfg, traj, ref


@pytest.fixture(scope="module")
def nominal_trial(motion):
    cfg, _, ref = motion
    return run_trial(cfg, ref, None)


@pytest.fixture(scope="module")
def jump_reference(land):
    """The same plan's jump (to the apex) as a jump's reference."""
    cfg, ls = land
    return Reference.from_trajectory(ls.jump.trajectory, cfg.tracking.controller.sample_time, robot_of(cfg.robot))


def test_the_nominal_robot_tracked_through_the_landing_lands(motion, nominal_trial, jump_reference):
    """The model itself tracked through the whole motion lands: status landed, no landing failure, at rest at
    the end; its jump's verdict is the jump's own (tracked as a jump: no failure when that has none)."""
    cfg, traj, ref = motion
    T = cfg.tracking.controller.sample_time
    tr, res, row = nominal_trial, nominal_trial.result, nominal_trial.row
    assert ref.has_landing and ref.t_touchdown == traj.t_touchdown and ref.t_rest == traj.t_end
    assert res.status == "landed" and not set(LANDING_FAILURES) & set(row["failures"].split(";")), row
    jump_row = run_trial(cfg, jump_reference, None).row
    assert row["failures"] == jump_row["failures"] and row["success"] == jump_row["success"]
    assert row["apex_height_m"] == pytest.approx(jump_row["apex_height_m"], rel=1e-6)
    assert res.t[-1] == pytest.approx(traj.t_end + LANDING_SETTLE, abs=T)      # simulated to rest + the margin
    assert set(res.phase) == {"stance", "flight", "landing"}
    # the controller switched to the landing's plan at its own touchdown tick, and the robot came to rest
    assert tr.controller.landing_tick == landing_start_tick(res.touchdown_time, T)
    assert abs(row["touchdown_time_s"] - traj.t_touchdown) < 3 * T
    assert row["lowest_cog_m"] == pytest.approx(ref.landing["lowest_cog_m"], abs=5e-3)
    assert row["final_joint_speed_rad_per_s"] < 1.0             # from ~40 rad/s at the impact
    assert row["landing_stop_energy_J"] <= cfg.tracking.max_stop_energy
    checks = nominal_checks(row, ref, cfg.tracking)
    assert checks["landed"]["passed"]
    assert checks["landing_stop_energy_J"]["passed"]
    # the impulse against the plan's, per the touchdown momentum m |v_z| (computed here from the row and the plan);
    # measured on this coarse plan: 0.023, the tracked touchdown 2.9 ms early (reported in the closing note)
    p = ref.landing
    err = abs(row["impulse_normal_N_s"] - p["impulse_normal_N_s"]) / (tr.robot.total_mass
                                                                     * abs(p["touchdown_cog_speed_m_per_s"]))
    assert checks["impulse_error"]["value"] == pytest.approx(err, rel=1e-9)
    assert checks["impulse_error"]["passed"] == (err <= cfg.tracking.max_impulse_error_percent / 100)
    far = nominal_checks({**row, "impulse_normal_N_s": p["impulse_normal_N_s"] + 0.05 * p["touchdown_momentum_N_s"]},
                         ref, cfg.tracking)
    near = nominal_checks({**row, "impulse_normal_N_s": p["impulse_normal_N_s"]}, ref, cfg.tracking)
    assert not far["impulse_error"]["passed"] and near["impulse_error"]["passed"]


def test_the_landing_clock_starts_at_the_robots_own_touchdown_tick(motion):
    """A robot whose torques come a few % short (the first of 3, 5, 7, 10 % that lands a tick or more after the
    plan and goes on in landing past that tick) touches down later than the plan: the controller's landing rows
    start (row 0) at the first tick it sees the robot landed, not at the plan's touchdown tick, and the command
    there is eq. (26) on the landing's row 0."""
    cfg, traj, ref = motion
    T = cfg.tracking.controller.sample_time
    n = nominal(cfg)
    plan_tick = landing_start_tick(traj.t_touchdown, T)
    for gain in (0.97, 0.95, 0.93, 0.9):
        tr = run_trial(cfg, ref, None, real=RealRobot(n.params, n.guide_friction, gain, n.initial_posture, {}))
        res, ctrl = tr.result, tr.controller
        if ctrl.landing_tick is not None and ctrl.landing_tick > plan_tick and res.t[-1] > ctrl.landing_tick * T:
            break
    else:
        pytest.fail("no weaker robot landed a tick after the plan")
    assert res.touchdown_time > traj.t_touchdown
    k0 = ctrl.landing_tick
    assert k0 == landing_start_tick(res.touchdown_time, T) and k0 > plan_tick
    landing = [(t, k) for t, half, k in ctrl.log if half == "landing"]
    assert landing and landing[0] == (pytest.approx(k0 * T), 0)
    assert all(k == round(t / T) - k0 for t, k in landing)
    assert all(t < k0 * T - 1e-9 for t, half, _ in ctrl.log if half != "landing")     # flight until then
    # the command held from that tick: eq. (26) on the landing's row 0 and the robot's state at the tick
    i = int(np.flatnonzero(res.t > k0 * T + 1e-12)[0])        # the first sample of the period from that tick
    x = res.state_at(k0 * T, "landing")                         # what the controller measured (no delay)
    g = trial_gains(cfg)
    want = (ref.tau_ff["landing"][0] + np.asarray(g.kp) * (ref.theta["landing"][0] - x[X.joints])
            + np.asarray(g.kd) * (ref.dtheta["landing"][0] - x[X.joint_rates]))
    np.testing.assert_allclose(res.command[i], want, rtol=1e-6, atol=1e-9)


def test_an_extension_torque_in_the_landing_is_a_bounce(motion):
    """The landing's feed-forward replaced by the envelope's full push (the stance's direction at its strongest):
    the toe leaves the ground again after the touchdown, a ``bounce``, and the trial fails."""
    cfg, _, ref = motion
    push = ref.tau_ff["stance"][ref.t < ref.t_takeoff]
    peak = push[np.argmax(np.abs(push).sum(axis=1))]
    limit = cfg.robot.motor.peak_torque * cfg.robot.motor.gear_ratio
    kick = dataclasses.replace(ref, tau_ff={**ref.tau_ff, "landing": np.tile(np.sign(peak) * limit,
                                                                             (len(ref.t), 1))})
    tr = run_trial(cfg, kick, None)
    res, row = tr.result, tr.row
    assert res.status == "bounce" and res.touchdown_time is not None and res.events["bounce"] > res.touchdown_time
    assert "bounce" in row["failures"].split(";") and not row["success"]
    assert not {"slip", "fall", "timeout", "early_liftoff"} & set(row["failures"].split(";"))      # the jump was fine


def _motion_result(robot, q_apex, status, events, stop_energy=0.0):
    """A hand-made run over the landing (no dense output): stance, flight with its apex, then landing, its last
    sample with the knee driven into its stop (so stop energy, if any, is the landing's)."""
    q_end, dq = q_apex.copy(), np.zeros((3, 5))
    q_end[Q["theta2"]] = robot.joint_min[1] - 0.05
    dq[2, Q["theta2"]] = -1.0
    q = np.array([q_apex, q_apex, q_end])
    return SimResult(t=np.array([0.0, events["apex"], 0.9]), q=q, dq=dq, tau=np.zeros((3, 2)),
                     f=np.array([[0.0, 10.0, 0.0]] * 3), phase=np.array(["stance", "flight", "landing"]),
                     status=status, events=events, stop_energy=stop_energy, impact_impulse=np.array([0.1, 0.8, 0.0]),
                     impact_energy_lost=1.0)


@pytest.mark.parametrize("status, extra, stops, kinds", [
    ("landed", {"touchdown": 0.7}, 0.0, ""),
    ("bounce", {"touchdown": 0.7, "bounce": 0.72}, 0.0, "bounce"),
    ("slip", {"touchdown": 0.7, "slip": 0.75}, 0.0, "landing_slip"),
    ("fell", {"touchdown": 0.7, "fell": 0.8}, 0.0, "landing_fall"),
    ("landed", {"touchdown": 0.7}, 1.0, "landing_stop_impact"),
    ("timeout", {}, 0.0, "not_landed"),
])
def test_classify_names_the_landing_failures(motion, status, extra, stops, kinds):
    cfg, _, ref = motion
    robot = robot_of(cfg.robot)
    q = robot.initial_q(cfg.initial_posture)
    q[Q["z_G"]] += 0.3                        # the whole leg lifted: the toe clears the ground at the apex
    res = _motion_result(robot, q, status, {"takeoff": ref.t_takeoff, "apex": 0.45, **extra}, stops)
    row = classify(res, robot, ref, cfg.tracking)
    assert row["failures"] == kinds and row["success"] == (kinds == "")
    assert row["apex_height_m"] == pytest.approx(q[Q["z_G"]]) and set(LANDING_ROW_KEYS) <= set(row)
    s = summarize_trials([row], 1)
    assert list(s["failures"]) == list(FAILURES + LANDING_FAILURES)
    assert s["failures"].get(kinds, 0) == (1 if kinds else 0)


# ------------------------------------------------------------------------------------------------
# a jump's reference, rows and controller as before issue 31
# ------------------------------------------------------------------------------------------------

def _reference_before(traj, sample_time, robot):
    """Reference.from_trajectory of a JumpTrajectory as it was before issue 31 (verbatim)."""
    t_max = traj.t_end + 0.3
    t = np.arange(0.0, t_max + 1e-12, sample_time)
    theta, dtheta, tau = {}, {}, {}
    sub = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * sample_time
    for ph, (a, b) in (("stance", (0.0, traj.t_takeoff)), ("flight", (traj.t_takeoff, traj.t_end))):
        s = traj.sample(np.clip(t, a, b), ph)
        theta[ph], dtheta[ph] = s["q"][:, Q.joints], s["dq"][:, Q.joints]
        ts = np.clip((t[:, None] + sub[None, :]).ravel(), a, b)
        tau[ph] = traj.sample(ts, ph)["tau"].reshape(len(t), SUBSAMPLES, -1).mean(axis=1)
        if ph == "stance":
            late = t > b
            theta[ph][late] += np.outer(t[late] - b, dtheta[ph][late][0]) if late.any() else 0.0
        else:
            dtheta[ph][t > b] = 0.0
    q_apex = traj.sample([traj.t_end], "flight")["q"][0]
    apex = {"apex_height_m": float(q_apex[Q["z_G"]]),
            "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_apex))),
            "apex_toe_clearance_m": float(robot.positions(q_apex)["toe"][1])}
    return t, theta, dtheta, tau, apex, float(traj.sample([0.0], "stance")["q"][0][Q["z_G"]])


def _controller_before(ref, gains, phase_source):
    """TrackingController.__call__ as it was before issue 31 (verbatim, flight_clock "takeoff")."""
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)
    first = int(np.ceil(ref.t_takeoff / ref.sample_time - 1e-9))
    state = {"shift": None}

    def policy(t, x, phase):
        k = int(min(round(t / ref.sample_time), len(ref.t) - 1))
        if phase_source == "plan":
            phase = "stance" if k < first else "flight"
        elif phase == "flight":
            if state["shift"] is None:
                state["shift"] = k - first
            k = int(np.clip(k - state["shift"], 0, len(ref.t) - 1))
        x = np.asarray(x, float)
        return (ref.tau_ff[phase][k] + kp * (ref.theta[phase][k] - x[X.joints])
                + kd * (ref.dtheta[phase][k] - x[X.joint_rates]))
    return policy


def test_a_jump_reference_its_controller_and_its_rows_are_unchanged(land, motion, jump_reference):
    from jumpopt.app.track import TRIAL_COLUMNS
    from jumpopt.sim.simulator import Simulator
    cfg, ls = land
    jump = ls.jump.trajectory
    robot = robot_of(cfg.robot)
    T = cfg.tracking.controller.sample_time
    ref = jump_reference
    t, theta, dtheta, tau, apex, z0 = _reference_before(jump, T, robot)
    assert not ref.has_landing and set(ref.theta) == {"stance", "flight"} and ref.landing is None
    assert np.array_equal(ref.t, t) and ref.apex == apex and ref.initial_cog_height == z0
    for new, old in ((ref.theta, theta), (ref.dtheta, dtheta), (ref.tau_ff, tau)):
        for ph in ("stance", "flight"):
            assert np.array_equal(new[ph], old[ph]), ph                        # bit-identical
    # the motion's push is the jump's, and its flight the same up to the apex
    m, n = motion[2], len(ref.t)              # the motion's ticks run on to its rest: compare the jump's
    assert np.array_equal(m.t[:n], ref.t)
    assert np.array_equal(m.theta["stance"][:n], ref.theta["stance"]) and np.array_equal(m.tau_ff["stance"][:n],
                                                                                        ref.tau_ff["stance"])
    up = ref.t <= jump.t_end
    np.testing.assert_allclose(m.theta["flight"][:n][up], ref.theta["flight"][up], rtol=0, atol=1e-12)
    # the trial: to the apex, the row's columns as before, the same run as the controller before issue 31
    tr = run_trial(cfg, ref, None)
    assert tr.result.status == "apex" and "touchdown" not in tr.result.events
    assert set(tr.row) == set(TRIAL_COLUMNS)                 # the nominal trial: no drawn factors
    assert failure_kinds(ref) == FAILURES and set(FAILURE_MEANING) == set(FAILURES)
    assert list(summarize_trials([tr.row], 1)["failures"]) == list(FAILURES)
    st = cfg.tracking
    real = nominal(cfg)
    sim_robot = robot_of(real.params, spring_width=0.0, guide_friction=real.guide_friction)
    sim = Simulator(sim_robot, rtol=st.rtol, atol=st.atol, saturating=True, torque_gain=real.torque_gain,
                    motor=dataclasses.replace(real.params.motor, torque_margin=st.controller.torque_margin),
                    slip_force_min=cfg.baseline.slip_force_min)
    q0 = sim_robot.initial_q(real.initial_posture)
    for source in ("plan", "contact"):
        runs = [sim.run_sampled(policy, q0, t_max=float(ref.t[-1]), sample_time=T, delay=st.controller.delay)
                for policy in (TrackingController(ref, trial_gains(cfg), source),
                               _controller_before(ref, trial_gains(cfg), source))]
        assert runs[0].status == runs[1].status == "apex"
        assert np.array_equal(runs[0].t, runs[1].t) and np.array_equal(runs[0].q, runs[1].q)
        assert np.array_equal(runs[0].command, runs[1].command)


def test_track_into_writes_the_landing(motion, tmp_path):
    """tracking.json gains the plan's and the nominal robot's landing and the landing's failure kinds;
    trials.csv the landing columns right after a jump's."""
    import csv
    import json

    from jumpopt.app.track import LANDING_TRIAL_COLUMNS, TRIAL_COLUMNS, track_into
    cfg, traj, ref = motion
    res = track_into(tmp_path, cfg, traj, trials=1, workers=1, progress=False, impulse=ref.landing["impulse_N_s"])
    t = json.loads((tmp_path / "tracking.json").read_text())
    assert t["plan"]["landing"]["lowest_cog_m"] == pytest.approx(ref.landing["lowest_cog_m"])
    assert t["plan"]["touchdown_time_s"] == pytest.approx(traj.t_touchdown)
    assert t["nominal"]["status"] == "landed" and t["nominal"]["checks"]["landed"]["passed"]
    assert {"touchdown_time_error_s", "impulse_error_per_momentum"} <= set(t["nominal"]["landing"])
    assert set(LANDING_FAILURES) <= set(t["trials"]["failures"]) and set(LANDING_FAILURES) <= set(
        t["trials"]["failure_kinds"])
    header = next(csv.reader((tmp_path / "trials.csv").read_text().splitlines()))
    assert header[:len(TRIAL_COLUMNS) + len(LANDING_TRIAL_COLUMNS)] == TRIAL_COLUMNS + LANDING_TRIAL_COLUMNS
    assert (tmp_path / "tracking.png").is_file() and res["trials"]["finished"] == 1


def test_the_landing_rate_is_over_the_robots_whose_jump_succeeded():
    """A robot that lifts off early comes down at once and is counted in a landing kind too: the landing's own
    rate is over the robots whose jump had no failure (here 3 jumped, 2 of them landed)."""
    def row(failures):
        return {"success": not failures, "failures": failures, "touchdown_time_s": 0.7}
    rows = [row(""), row(""), row("bounce"), row("early_liftoff;fall;landing_slip"), row("slip;landing_fall")]
    la = summarize_trials(rows, requested=5)["landing_after_a_successful_jump"]
    assert la["jumps_succeeded"] == 3 and la["landed"] == 2 and la["rate"] == pytest.approx(2 / 3)
    assert la["failures"]["bounce"] == 1 and la["failures"]["landing_slip"] == 0 and la["failures"]["landing_fall"] == 0
    assert "landing_after_a_successful_jump" not in summarize_trials(
        [{"success": True, "failures": ""}], requested=1)


def test_compares_landing_rows_carry_each_models_landing():
    """`jumpopt compare --land`'s rows: a verified landing's figures, '(not verified)' when its checks failed,
    'solve failed' and '–' (no landing run) as they are."""
    from jumpopt.app.compare import _landing_rows
    la = {"success": True, "verified": True, "rotor_inertia_kg_m2": 0.0,
          "price_of_landing": {"landed_height_m": 0.5919, "price_m": 0.0001},
          "impulse_normal_N_s": 0.358, "impact_energy_lost_J": 0.681, "impact_loss_share_of_touchdown_kinetic": 0.2,
          "peak_ground_force_N": 68.1, "peak_ground_force_per_mg": 6.3,
          "peak_joint_torque_Nm": {"theta1": 1.0, "theta2": 2.5}, "lowest_cog_m": 0.12, "time_to_rest_s": 0.19,
          "landing_energy_J": 5.0, "shares_of_landing_energy": {"impact": 0.2, "motors_absorbed": 0.5,
                                                                "spring_stored": 0.3}}
    models = [{"landing": la}, {"landing": {**la, "verified": False}}, {"landing": {"success": False}}, {}]
    rows = {}
    _landing_rows(models, lambda label, cell: rows.setdefault(label, [cell(m) for m in models]))
    assert len(rows) == 4
    first = next(v for k, v in rows.items() if k.startswith("landing: apex"))
    assert first == ["591.9 (+0.1); 0", "591.9 (+0.1); 0 (not verified)", "solve failed", "–"]
    energy = next(v for k, v in rows.items() if k.startswith("landing energy"))
    assert energy[0] == "5.00: 20 % / 50 % / 30 %"
