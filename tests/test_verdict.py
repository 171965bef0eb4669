"""A verdict that means what it says (issue 28 §1-§2): each check of the fine resample fails on a trajectory
that breaks it, the replay takes off on its own contact event, the tracked flight gates on every failure
kind, verify cannot skip the flight, and the trust levels say which level a plan reached."""

from __future__ import annotations

import numpy as np
import pytest

from jumpopt.app.exit_status import EXIT, exit_for_level
from jumpopt.check.trust import trust
from jumpopt.check.verify import check_resampled, verify
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.layout import Q
from jumpopt.sim.simulator import Simulator
from jumpopt.sim.trials import FAILURES


def perturbed(traj: JumpTrajectory, tau=None, q=None) -> JumpTrajectory:
    """``traj`` with its torques (and joint coordinates) changed by ``tau(t, tau)`` / ``q(t, phases, q)``:
    the NLP's own forces are not touched, so only a check that recomputes them sees the change."""
    base = traj._sampler

    def sampler(ts, phases):
        s = dict(base(ts, phases))
        if tau is not None:
            s["tau"] = tau(ts, s["tau"].copy())
        if q is not None:
            s["q"] = q(ts, phases, s["q"].copy())
        return s
    return JumpTrajectory(traj.robot, traj.t_takeoff, traj.t_end, sampler, "perturbed", None)


def window(lo, hi, d):
    d = np.asarray(d, float)
    return lambda t, tau: tau + d * ((t > lo) & (t < hi))[:, None]


def test_the_default_optimum_passes_the_resample(coarse_a, cfg_a):
    _, js = coarse_a
    r = check_resampled(js.trajectory)
    th = cfg_a.verification
    assert r["max_friction_ratio"] <= th.max_friction_ratio
    assert r["min_normal_force_N"] >= th.min_normal_force_N
    assert r["max_torque_ratio"] <= th.max_torque_ratio
    assert r["min_flight_toe_height_m"] >= -th.max_toe_penetration


def test_a_hip_push_that_unloads_the_toe_fails_the_normal_force(coarse_a, cfg_a):
    """+2 Nm at the hip over the first 50 ms: the forward dynamics lift the toe (f_z < 0); the NLP's own
    (interpolated) forces would still read f_z >= the margin."""
    _, js = coarse_a
    r = check_resampled(perturbed(js.trajectory, tau=window(0.0, 0.05, [2.0, 0.0])))
    th = cfg_a.verification
    assert r["min_normal_force_N"] < -1.0 < th.min_normal_force_N
    assert r["max_friction_ratio"] <= th.max_friction_ratio and r["max_torque_ratio"] <= th.max_torque_ratio


def test_a_hip_torque_past_the_cone_fails_the_friction_ratio(coarse_a, cfg_a):
    _, js = coarse_a
    r = check_resampled(perturbed(js.trajectory, tau=window(0.1, 0.15, [2.0, 0.0])))
    th = cfg_a.verification
    assert r["max_friction_ratio"] > 1.2 * th.max_friction_ratio
    assert r["min_normal_force_N"] >= th.min_normal_force_N


def test_a_knee_torque_past_the_envelope_fails_the_torque_ratio(coarse_a, cfg_a):
    _, js = coarse_a
    r = check_resampled(perturbed(js.trajectory, tau=window(0.15, 0.2, [0.0, -2.0])))
    th = cfg_a.verification
    assert r["max_torque_ratio"] > 1.5 > th.max_torque_ratio
    assert r["max_friction_ratio"] <= th.max_friction_ratio


def test_a_toe_below_the_ground_in_flight_fails_its_check(coarse_a, cfg_a):
    _, js = coarse_a

    def sink(t, phases, q):
        q[phases == "flight", Q["z_G"]] -= 0.5
        return q
    r = check_resampled(perturbed(js.trajectory, q=sink))
    assert r["min_flight_toe_height_m"] < -0.1 < -cfg_a.verification.max_toe_penetration


def test_the_replay_switches_to_the_flight_torques_at_its_own_takeoff(coarse_a, robot_a_exact):
    """run_phased: the plan's stance torques played 5 % slower (the robot takes off after the plan's takeoff
    time), then zero from the simulated robot's own takeoff event, not from the plan's takeoff time."""
    _, js = coarse_a
    traj = js.trajectory
    sim = Simulator(robot_a_exact, rtol=1e-8, atol=1e-8, saturating=False)

    def tau_of(t, phase):
        if phase == "stance":
            return traj.sample([min(0.95 * t, traj.t_takeoff)], "stance")["tau"][0]
        return np.zeros(2)
    res = sim.run_phased(tau_of, traj.sample([0.0])["q"][0], t_max=traj.t_end + 0.2)
    assert res.takeoff_time is not None and res.takeoff_time > traj.t_takeoff + 1e-3, res.status
    st, fl = res.phase == "stance", res.phase == "flight"
    assert fl.any() and np.allclose(res.tau[fl], 0.0)
    late = st & (res.t > traj.t_takeoff)         # still in stance after the plan's takeoff: stance torques
    assert late.any() and np.abs(res.tau[late]).min() > 0.1


@pytest.mark.slow
def test_a_replay_that_takes_off_late_fails_the_takeoff_time(coarse_a, cfg_a):
    """The stance torques played 3 % slower: the replay (on its own contact event) leaves the ground later
    than the plan says, and verify's takeoff_time_error fails."""
    _, js = coarse_a
    traj = js.trajectory
    base = traj._sampler

    def sampler(ts, phases):
        s = dict(base(ts, phases))
        st = np.asarray(phases) == "stance"
        if st.any():
            s["tau"] = s["tau"].copy()
            s["tau"][st] = base(np.minimum(0.97 * ts[st], traj.t_takeoff), phases[st])["tau"]
        return s
    slow = JumpTrajectory(traj.robot, traj.t_takeoff, traj.t_end, sampler, "perturbed", None)
    v = verify(slow, cfg_a)
    rep = v["replay"]
    assert rep["replay_takeoff_time_s"] - rep["plan_takeoff_time_s"] > cfg_a.verification.max_takeoff_time_error
    assert "takeoff_time_error" in v.failed_checks


def test_the_flight_holds_the_toe_above_the_ground_at_its_points(coarse_a):
    jp, js = coarse_a
    flight = jp.ocp.phases[1]
    assert "toe above ground" in [c.name for c in flight.path]
    toe = [float(jp.robot.positions(x[:5])["toe"][1]) for x in js.collocation.phases[1].x]
    assert min(toe) >= -1e-8


@pytest.mark.parametrize("kind", FAILURES)
def test_the_tracked_flight_gates_on_every_failure_kind(coarse_a, cfg_a, monkeypatch, kind):
    """A nominal tracked jump with a failure of any kind, whose apex lands on the plan, fails the verdict."""
    import jumpopt.check.verify as ver
    from jumpopt.sim.controller import Reference
    _, js = coarse_a
    ref = Reference.from_trajectory(js.trajectory, cfg_a.tracking.controller.sample_time, js.trajectory.robot)
    real = ver.run_trial(cfg_a, ref, None)
    row = dict(real.row, failures=kind, success=False)
    for k in ("apex_height_m", "apex_inclination_deg", "apex_toe_clearance_m"):
        row[k] = ref.apex[k]
    row["stop_energy_J"] = 0.0
    monkeypatch.setattr(ver, "run_trial", lambda *a, **k: type(real)(**{**real.__dict__, "row": row}))
    _, checks = ver.tracked_flight(js.trajectory, cfg_a)          # the checks verify adds to its verdict
    failed = [c.name for c in checks if not c.passed]
    assert failed == ["tracked_failures"], failed


def test_verify_cannot_skip_the_flight(coarse_a, cfg_a):
    _, js = coarse_a
    with pytest.raises(TypeError, match="config"):
        verify(js.trajectory, cfg_a.verification)
    v = verify(js.trajectory, cfg_a)
    names = {c.name for c in v.checks}
    assert {"tracked_reaches_apex", "tracked_failures", "tracked_height_error", "tracked_apex_inclination_error_deg",
            "tracked_toe_clearance_error", "tracked_stop_energy_J"} <= names


def _tracking(rate, requested=10, nominal=True, threshold=0.9):
    return {"nominal": {"passed": nominal, "checks": {"height_error": {"passed": nominal}}},
            "interrupted": False,
            "trials": {"requested": requested, "finished": requested, "success_rate": rate, "seed": 3,
                       "min_robust_success": threshold, "passed": rate >= threshold}}


@pytest.mark.parametrize("solved, passed, tracking, level, solve_exit, track_exit", [
    (False, None, None, "none", 1, 1),
    (True, False, None, "planned", 3, 3),
    (True, True, None, "verified", 0, 4),
    (True, True, _tracking(0.3), "verified", 0, 4),
    (True, True, _tracking(0.95), "robust", 0, 0),
    (True, True, _tracking(0.95, nominal=False), "planned", 3, 3),
    (True, False, _tracking(0.95), "planned", 3, 3),
])
def test_trust_levels_and_their_exit_statuses(solved, passed, tracking, level, solve_exit, track_exit):
    v = None if passed is None else {"passed": passed, "failed_checks": [] if passed else ["friction_ratio"]}
    t = trust(solved, v, tracking)
    assert t["level"] == level
    assert exit_for_level(t["level"], "verified") == solve_exit
    assert exit_for_level(t["level"], "robust") == track_exit
    if tracking is not None:
        assert t["robust"]["success_rate"] == tracking["trials"]["success_rate"]
        assert t["robust"]["trials"] == 10 and t["robust"]["seed"] == 3
    assert EXIT["not_robust"] == 4
