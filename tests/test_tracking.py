"""The tracking controller (eq. 26), the sampled simulator, the mismatch draws and ``jumpopt track``."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import fsolve

from jumpopt import Robot, load_config
from jumpopt.robot.layout import Q, X
from jumpopt.sim.controller import design_gains, joint_inertias
from jumpopt.sim.mismatch import draw, nominal
from jumpopt.sim.simulator import Simulator
from jumpopt.sim.trials import classify


def _held_posture_run(robot, q0, gains, ff, t_max=1.5, sample_time=2e-3, delay=0.0):
    """The robot standing in stance, its joints held by a PD on the start angles (plus a constant ff)."""
    ref = q0[Q.joints].copy()
    kp, kd = np.asarray(gains.kp), np.asarray(gains.kd)

    def policy(t, x, phase):
        return ff + kp * (ref - x[X.joints]) - kd * x[X.joint_rates]
    sim = Simulator(robot, rtol=1e-9, atol=1e-10)
    return sim.run_sampled(policy, q0, t_max=t_max, sample_time=sample_time, delay=delay)


def _steady_state(robot, q0, gains, ff):
    """The posture where the PD's torque equals the holding torque: Kp (theta_ref - theta) + ff = tau_hold."""
    d0 = robot.positions(q0)["toe"][0] - robot.positions(q0)["hip"][0]
    ref = q0[Q.joints]

    def posture(th):
        return robot.posture_with_toe_at(d0, th[1], hip=th[0])

    def residual(th):
        return np.asarray(gains.kp) * (ref - th) + ff - robot.holding_torques(posture(th))[0]
    th = fsolve(residual, ref, xtol=1e-13)
    return th


def test_pd_held_posture_settles_at_the_predicted_steady_state_error(cfg_a):
    robot = Robot(cfg_a.robot, spring_width=0.0)
    q0 = robot.initial_q(cfg_a.initial_posture)
    gains = design_gains(robot, q0, cfg_a.tracking.controller)
    res = _held_posture_run(robot, q0, gains, ff=np.zeros(2))
    assert res.status == "timeout" and res.takeoff_time is None      # stood for the whole run
    th_ss = _steady_state(robot, q0, gains, np.zeros(2))
    sag = np.rad2deg(th_ss - q0[Q.joints])
    assert np.max(np.abs(sag)) > 1.0                # the PD alone leaves a visible error: a real test
    got = np.rad2deg(res.q[-1, Q.joints] - q0[Q.joints])
    np.testing.assert_allclose(got, sag, atol=1e-3)
    assert np.max(np.abs(res.dq[-1, Q.joints])) < 1e-3


def test_holding_feedforward_removes_the_steady_state_error(cfg_a):
    robot = Robot(cfg_a.robot, spring_width=0.0)
    q0 = robot.initial_q(cfg_a.initial_posture)
    gains = design_gains(robot, q0, cfg_a.tracking.controller)
    hold, _ = robot.holding_torques(q0)
    res = _held_posture_run(robot, q0, gains, ff=hold, t_max=0.3)
    np.testing.assert_allclose(res.q[-1, Q.joints], q0[Q.joints], atol=1e-9)


def test_zero_order_hold_and_delay(cfg_a):
    """The command is constant between ticks, changes at the ticks, and a delay of one period makes the
    controller see the previous tick's state."""
    robot = Robot(cfg_a.robot, spring_width=0.0)
    q0 = robot.initial_q(cfg_a.initial_posture)
    seen = []
    hold, _ = robot.holding_torques(q0)

    def policy(t, x, phase):
        seen.append((t, x.copy()))
        return hold + 0.05 * np.sin(200 * t)
    sim = Simulator(robot, rtol=1e-9, atol=1e-10)
    res = sim.run_sampled(policy, q0, t_max=0.02, sample_time=2e-3, delay=2e-3)
    assert res.status == "timeout" and res.takeoff_time is None
    ticks = np.array([t for t, _ in seen])
    np.testing.assert_allclose(ticks, np.arange(0.0, 0.02 - 1e-12, 2e-3))
    k = np.floor(res.t / 2e-3 + 1e-9).astype(int)
    inside = np.abs(res.t / 2e-3 - np.round(res.t / 2e-3)) > 1e-6       # samples strictly between ticks
    expected = hold[None, :] + 0.05 * np.sin(200 * ticks[np.minimum(k, len(ticks) - 1)])[:, None]
    np.testing.assert_allclose(res.command[inside], expected[inside], atol=1e-12)
    for j in range(2, len(seen)):              # measured = the state one period before the tick
        np.testing.assert_allclose(seen[j][1], res.state_at(seen[j - 1][0] + 0.0), atol=1e-8)
    np.testing.assert_allclose(seen[0][1], q0.tolist() + [0.0] * 5)


class _TwoInertiaLeg:
    """A stand-in robot whose joints see a known inertia matrix per phase (kg m^2), under a gravity bias:
    ddq_joints = M^-1 (tau - g) (the other coordinates move too, as the constraints would make them)."""
    M = {"stance": np.array([[4e-3, 1e-3], [1e-3, 1e-3]]), "flight": np.array([[2e-3, 5e-4], [5e-4, 2e-3]])}
    bias = np.array([0.3, -0.1])

    def forward_dynamics(self, q, dq, tau, phase):
        ddq = np.full(len(Q), 7.0)
        ddq[Q.joints] = np.linalg.solve(self.M[phase], np.asarray(tau) - self.bias)
        return ddq, None


def test_gains_follow_the_bandwidth_rule(cfg_a):
    """The joint inertia is the diagonal of the joint-space inertia matrix: stance (4, 1) g m^2, flight
    (2, 2) g m^2, the smaller per joint (2, 1) g m^2. At 10 Hz, zeta = 0.7: w = 20 pi = 62.832 rad/s,
    Kp = I w^2 = (7.8957, 3.9478) N m/rad, Kd = 2 zeta I w = (0.17593, 0.087965) N m s/rad. Explicit
    gains win, joint by joint."""
    leg, q = _TwoInertiaLeg(), np.zeros(len(Q))
    I = joint_inertias(leg, q)
    np.testing.assert_allclose(I["stance"], [4e-3, 1e-3], rtol=1e-12)
    np.testing.assert_allclose(I["flight"], [2e-3, 2e-3], rtol=1e-12)
    c = dataclasses.replace(cfg_a.tracking.controller, bandwidth=10.0, damping_ratio=0.7)
    g = design_gains(leg, q, c)
    np.testing.assert_allclose(g.kp, [2e-3 * 400 * np.pi ** 2, 1e-3 * 400 * np.pi ** 2], rtol=1e-12)
    np.testing.assert_allclose(g.kp, [7.895684, 3.947842], rtol=1e-6)
    np.testing.assert_allclose(g.kd, [2 * 0.7 * 2e-3 * 20 * np.pi, 2 * 0.7 * 1e-3 * 20 * np.pi], rtol=1e-12)
    np.testing.assert_allclose(g.kd, [0.1759292, 0.0879646], rtol=1e-6)
    # the real leg at its start posture: designed the same way, each joint far lighter than 10 g m^2
    robot = Robot(cfg_a.robot)
    q0 = robot.initial_q(cfg_a.initial_posture)
    c = cfg_a.tracking.controller
    g = design_gains(robot, q0, c)
    assert np.all(np.asarray(g.kp) / (2 * np.pi * c.bandwidth) ** 2 < 1e-2)
    given = dataclasses.replace(c, hip_kp=3.0, knee_kd=0.05)
    g2 = design_gains(robot, q0, given)
    assert g2.kp[0] == 3.0 and g2.kd[1] == 0.05 and g2.kp[1] == g.kp[1]


def test_mismatch_draws_are_seeded_per_trial_and_within_their_bands(cfg_a, cfg_b):
    mm = cfg_a.tracking.mismatch
    a, b = draw(cfg_a, mm, 7, 3), draw(cfg_a, mm, 7, 3)
    assert a.factors == b.factors and a.params == b.params
    assert draw(cfg_a, mm, 7, 4).factors != a.factors
    for i in range(20):
        r = draw(cfg_a, mm, 0, i)
        f = r.factors
        for n in ("body", "thigh", "shin", "rl", "foot"):
            assert abs(f[f"{n}_mass_factor"] - 1) <= mm.mass_percent / 100
            assert abs(f[f"{n}_cog_x_offset_m"]) <= mm.cog_offset
        assert mm.friction_min_fraction * cfg_a.robot.friction_coefficient <= r.params.friction_coefficient \
            <= cfg_a.robot.friction_coefficient
        assert 0 <= f["wiring_mass_kg"] <= mm.wiring_mass_max
        assert abs(r.initial_posture.hip - cfg_a.initial_posture.hip) <= mm.posture
        assert r.params.links.body.mass == pytest.approx(cfg_a.robot.links.body.mass * f["body_mass_factor"]
                                                         + f["wiring_mass_kg"])
    # Model B (no spring) draws the same numbers for what the two share
    fa, fb = draw(cfg_a, mm, 0, 5).factors, draw(cfg_b, mm, 0, 5).factors
    assert fa["friction_coefficient"] == fb["friction_coefficient"] and fa["hip_offset_rad"] == fb["hip_offset_rad"]
    n = nominal(cfg_a)
    assert n.params == cfg_a.robot and n.torque_gain == 1.0 and n.guide_friction == (0.0, 0.0)


def test_guide_friction_takes_energy_out(cfg_a):
    """A robot dropped on its extended leg with the joints free: guide friction makes it slower."""
    q0 = Robot(cfg_a.robot).initial_q(cfg_a.initial_posture)
    out = {}
    for fc in (0.0, 5.0):
        robot = Robot(cfg_a.robot, spring_width=0.0, guide_friction=(fc, 0.0))
        sim = Simulator(robot, rtol=1e-9, atol=1e-10)
        r = sim.run_phase("flight", lambda t: np.zeros(2), np.concatenate([q0, np.zeros(5)]), 0.1)
        out[fc] = r.y[X["dz_G"], -1]
    assert out[0.0] == pytest.approx(-9.81 * 0.1, rel=1e-6)        # free fall of the CoG
    assert out[5.0] > out[0.0] + 0.1                                # braked


def test_classify_names_the_failures(cfg_a):
    from jumpopt.sim.controller import Reference
    from jumpopt.sim.simulator import SimResult
    robot = Robot(cfg_a.robot)
    q = robot.initial_q(cfg_a.initial_posture)
    tk = np.arange(0.0, 0.1, 2e-3)
    table = {ph: np.tile(q[Q.joints], (len(tk), 1)) for ph in ("stance", "flight")}
    ref = Reference(2e-3, tk, table, table, table, 0.2, 0.45, {})
    base = dict(t=np.array([0.0, 0.1]), q=np.array([q, q]), dq=np.zeros((2, 5)), tau=np.zeros((2, 2)),
                f=np.zeros((2, 3)), phase=np.array(["stance", "stance"]))
    st = cfg_a.tracking
    slip = classify(SimResult(**base, status="slip", events={"slip": 0.1}), robot, ref, st)
    assert slip["failures"] == "slip" and not slip["success"]
    early = classify(SimResult(**base, status="apex", events={"takeoff": 0.05, "apex": 0.05}), robot, ref, st)
    assert "early_liftoff" in early["failures"]
    stops = classify(SimResult(**base, status="timeout", stop_energy=1.0), robot, ref, st)
    assert stops["failures"] == "stop_impact;timeout"


# ------------------------------------------------------------------------------------------------
# jumpopt track through the command line
# ------------------------------------------------------------------------------------------------

def _cli(*args, timeout=600):
    import subprocess
    import sys
    return subprocess.run([sys.executable, "-m", "jumpopt", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_track_bad_result_dir_is_one_line_exit_2(tmp_path):
    r = _cli("track", tmp_path / "nothing")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "RESULT_DIR" in r.stderr and "Traceback" not in r.stderr
    r = _cli("track", tmp_path, "--trials", "-1")
    assert r.returncode == 2 and "--trials = -1" in r.stderr


@pytest.fixture(scope="module")
def coarse_result(tmp_path_factory):
    """A coarse Model A optimum solved through the command line."""
    from .helpers import quick_config
    tmp = tmp_path_factory.mktemp("track")
    cfg = quick_config(tmp, name="coarse A", problem={"stance_intervals": 40, "flight_intervals": 20,
                                                       "guesses": ["deep"]})
    out = tmp / "solved"
    r = _cli("solve", cfg, "--out", out)
    assert r.returncode in (0, 3), r.stderr
    return out


@pytest.mark.slow
def test_track_same_seed_same_trials_whatever_the_workers(coarse_result, tmp_path):
    """Two runs, one and two workers, the same seed: byte-identical trials.csv, and the one exit status
    the trust levels give, from the plan's summary.json, the nominal tracked jump's checks and the
    trials.csv success column against verification.min_robust_success: 3 not verified (the plan's
    verification failed, or the nominal tracked jump fails a check), 4 verified but not robust, 0 robust."""
    import csv
    import json
    outs, codes = [], []
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        r = _cli("track", coarse_result, "--trials", 4, "--seed", 11, "--workers", w, "--out", out)
        outs.append(out)
        codes.append(r.returncode)
    a, b = ((o / "trials.csv").read_bytes() for o in outs)
    assert a == b and len(a.splitlines()) == 1 + 1 + 4          # header, nominal, 4 trials
    t = json.loads((outs[0] / "tracking.json").read_text())
    assert t["trials"]["finished"] == 4 and set(t["nominal"]["checks"]) >= {"height_error", "stop_energy_J"}
    rows = list(csv.DictReader((outs[0] / "trials.csv").read_text().splitlines()))
    assert [row["trial"] for row in rows] == ["nominal", "0", "1", "2", "3"]
    rate = sum(row["success"] == "True" for row in rows[1:]) / 4
    need = load_config(outs[0] / "resolved_config.yaml").verification.min_robust_success
    plan_verified = json.loads((coarse_result / "summary.json").read_text())["verification"]["passed"]
    nominal_ok = all(c["passed"] for c in t["nominal"]["checks"].values())
    expected = 3 if not (plan_verified and nominal_ok) else 0 if rate >= need else 4
    assert codes == [expected, expected], (codes, expected, r.stderr[-2000:])
    assert t["trust"]["level"] == {3: "planned", 4: "verified", 0: "robust"}[expected]
    for f in ("tracking.png", "heights.png", "resolved_config.yaml"):
        assert (outs[0] / f).is_file()
    # the result is not overwritten without --force
    r = _cli("track", coarse_result, "--trials", 0, "--out", outs[0])
    assert r.returncode == 2 and "--force" in r.stderr


@pytest.mark.slow
def test_tracked_nominal_jump_follows_its_plan(coarse_result):
    """The plan tracked on the model itself: the stance follows the plan to a fraction of a degree and
    the takeoff comes within a control period of the plan's."""
    from jumpopt.app.track import load_plan
    from jumpopt.check.tracking import track_plan
    cfg, plan = load_plan(coarse_result)
    res = track_plan(cfg, plan, trials=0, progress=False)
    n = res["nominal"]
    assert n["stance_joint_error_max_deg"] < 1.0
    assert abs(n["takeoff_time_s"] - plan.t_takeoff) <= cfg.tracking.controller.sample_time + 1e-9
    assert n["apex_height_m"] == pytest.approx(plan.sample([plan.t_end])["q"][0, Q["z_G"]], rel=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_keeps_the_finished_trials(coarse_result, tmp_path, workers):
    import json

    from .test_reliability import _group_alive, _interrupt
    out = tmp_path / "tr"
    rc, took, text, pgid = _interrupt(["track", coarse_result, "--trials", 400, "--workers", workers, "--out", out],
                                      "success=", 2.0, tmp_path)
    assert rc == 130 and took < 15, (rc, took, text[-1500:])
    assert not _group_alive(pgid) and "Traceback" not in text
    t = json.loads((out / "tracking.json").read_text())
    assert t["interrupted"] is True and t["passed"] is False
    assert 0 < t["trials"]["finished"] < 400 and t["trials"]["requested"] == 400
    rows = (out / "trials.csv").read_text().splitlines()
    assert len(rows) == 1 + 1 + t["trials"]["finished"]
