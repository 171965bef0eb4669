"""The planned landing in MuJoCo (issue 31): the coarse jump-and-land plan run through its landing with MuJoCo's own
contact, its numbers against the plan's, momentum on MuJoCo's own data, and the jump's path left as it was."""

import dataclasses
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.robot.layout import F, Q

mujoco = pytest.importorskip("mujoco")

from jumpopt.app.mujoco import landing_checks  # noqa: E402
from jumpopt.robot.model import robot_of  # noqa: E402
from jumpopt.sim.mujoco_runner import (  # noqa: E402
    BOUNCE_TIME,
    IMPACT_WINDOW,
    LandingPlan,
    agreement,
    land_in_mujoco,
    track_in_mujoco,
)
from jumpopt.sim.mujoco_scene import TIMESTEP, mjcf  # noqa: E402
from jumpopt.sim.trials import trial_gains  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
RUNS = ("stiff", "default")

#: MuJoCo's ground impulse over the impact window against the plan's (its plastic L plus its stance force over the
#: window): measured -6.7 % under the stiff contact (the soft contact passes the CoG's momentum to the ground over
#: ~1.4 ms while the leg already gives: 15 % behind the plan's at 2 ms, level by 20 ms, 4.5 % ahead at 50 ms)
WINDOW_IMPULSE_TOLERANCE = 0.10
#: the momentum identity on MuJoCo's data: measured -3.3 % (stiff: the contact's force switches on inside the
#: touchdown's step, which the step-end samples miss) and +0.7 % (default contact)
MOMENTUM_TOLERANCE = 0.05


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """The coarse jump-and-land plan of model A solved and written: (cfg, folder, LandingSolution)."""
    from jumpopt.app.landing import solve_landing_into
    cfg = load_config(ROOT / "configs/model_a_land.yaml")
    cfg = dataclasses.replace(
        cfg, problem=dataclasses.replace(cfg.problem, stance_intervals=40, flight_intervals=20, guesses=["deep"]),
        landing=dataclasses.replace(cfg.landing, stance_intervals=30, descent_intervals=15))
    folder = tmp_path_factory.mktemp("land") / "solved"
    folder.mkdir()
    _, ls, _, _ = solve_landing_into(folder, cfg, check=False, progress=False)
    assert ls.success, ls.status
    return cfg, folder, ls


@pytest.fixture(scope="module")
def landing(solved):
    """The plan prepared once and run through its landing with the stiff (1 ms) and MuJoCo's default contact."""
    cfg, _, ls = solved
    gains = trial_gains(cfg)
    plan = LandingPlan.of(cfg, ls.trajectory, gains)
    runs = {"stiff": land_in_mujoco(cfg, plan, gains, solref_timeconst=cfg.mujoco.stiff_contact_timeconst),
            "default": land_in_mujoco(cfg, plan, gains, solref_timeconst=cfg.mujoco.contact_timeconst)}
    return cfg, plan, gains, runs


def test_the_coarse_plan_lands_in_mujoco(landing):
    cfg, plan, _, runs = landing
    p = plan.figures
    mc = cfg.mujoco
    for name in RUNS:
        la = runs[name].summary["landing"]
        assert la["status"] == "landed" and not la["bounced"], (name, la)
        assert la["longest_contact_gap_s"] <= BOUNCE_TIME
        assert la["toe_slip_m"] < mc.max_landing_toe_slip
        assert la["final_joint_speed_max_rad_per_s"] < 1.0
        assert la["end_time_s"] == pytest.approx(la["touchdown_time_s"] + plan.command.duration
                                                 + plan.command.settle, abs=3 * cfg.tracking.controller.sample_time)
        # the landing's command starts at the first control tick after MuJoCo's touchdown
        assert 0 <= la["landing_command_time_s"] - la["touchdown_time_s"] <= cfg.tracking.controller.sample_time
    la = runs["stiff"].summary["landing"]
    assert abs(la["touchdown_time_s"] - p["touchdown_time_s"]) < 0.01
    assert abs(la["lowest_cog_m"] - p["lowest_cog_m"]) < mc.max_lowest_cog_error
    assert la["toe_slip_m"] < 5e-4                                  # the stiff contact barely creeps
    assert all(c["passed"] for c in landing_checks(la, p, mc).values())
    # the gates can fail: a slip, a bounce and a deeper landing, each past its threshold
    bad = landing_checks({**la, "toe_slip_m": 2 * mc.max_landing_toe_slip, "status": "bounced",
                          "lowest_cog_m": p["lowest_cog_m"] - 2 * mc.max_lowest_cog_error}, p, mc)
    assert not any(c["passed"] for c in bad.values())


def test_the_impulse_over_the_window_is_the_plans_and_the_peak_is_the_contacts(landing):
    """Under the stiff contact MuJoCo's integral of f_z over the window is the plan's (its plastic L_z plus its
    stance force over the window) within :data:`WINDOW_IMPULSE_TOLERANCE`; the plan's impulse is most of it. The
    peak is the contact's: a spike far above the plan's landing peak for about a millisecond, then the stance's
    force near the plan's."""
    _, plan, _, runs = landing
    p, la = plan.figures, runs["stiff"].summary["landing"]
    assert la["impact_window_s"] == pytest.approx(IMPACT_WINDOW)
    assert p["impulse_normal_N_s"] > 0.4 * p["window_impulse_normal_N_s"]          # the impact dominates
    assert la["impulse_normal_N_s"] == pytest.approx(p["window_impulse_normal_N_s"], rel=WINDOW_IMPULSE_TOLERANCE)
    assert abs(la["impulse_tangential_N_s"]) < 0.1 * la["impulse_normal_N_s"]        # the ground's push is vertical
    assert la["peak_ground_force_N"] > 5 * p["peak_ground_force_N"]
    assert 0 < la["impact_duration_s"] < 5e-3
    assert la["peak_ground_force_after_impact_N"] == pytest.approx(p["peak_ground_force_N"], rel=0.15)
    # the default 20 ms contact spreads it wider: no spike, a lower peak, less of the impulse inside the window
    d = runs["default"].summary["landing"]
    assert d["peak_ground_force_N"] < 0.2 * la["peak_ground_force_N"]
    assert d["impulse_normal_N_s"] < la["impulse_normal_N_s"]


def test_momentum_holds_on_mujocos_own_data(landing):
    """Over the window the integral of (f_z - m g) dt equals m times the change of the CoG's vertical velocity, both
    from MuJoCo's run (recomputed here from its samples), to :data:`MOMENTUM_TOLERANCE`; leaving out gravity fails."""
    cfg, _, _, runs = landing
    robot = robot_of(cfg.robot)
    m, g = robot.total_mass, robot.g
    for name in RUNS:
        r = runs[name]
        la = r.summary["landing"]
        i0 = int(np.flatnonzero(r.t >= la["touchdown_time_s"] - 0.5 * TIMESTEP)[0])
        assert not r.contact[i0 - 1] and r.contact[i0]                    # the first contact after the flight
        n = int(round(IMPACT_WINDOW / TIMESTEP))
        jz = float(np.sum(r.force[i0:i0 + n, F["f_z"]]) * TIMESTEP)
        dp = m * (r.cog_vz[i0 + n - 1] - r.cog_vz[i0 - 1])
        assert jz == pytest.approx(la["impulse_normal_N_s"], rel=1e-12)
        assert dp == pytest.approx(la["momentum_change_N_s"], rel=1e-12)
        assert jz - m * g * n * TIMESTEP == pytest.approx(dp, rel=MOMENTUM_TOLERANCE), name
        assert abs(la["momentum_residual"]) < MOMENTUM_TOLERANCE
        assert abs(jz - dp) > MOMENTUM_TOLERANCE * dp                    # without gravity the identity fails
        # the CoG's velocity is MuJoCo's own: its CoG's height differences agree with it
        dz = np.diff(r.q[i0 - 1:i0 + n, Q["z_G"]]) / TIMESTEP
        np.testing.assert_allclose(dz, 0.5 * (r.cog_vz[i0 - 1:i0 + n - 1] + r.cog_vz[i0:i0 + n]), atol=0.02)


def test_the_landing_run_is_the_jumps_run_until_the_apex(landing):
    """Through the push and the flight up to the apex the landing run is the jump's loop, bit for bit
    (:func:`track_in_mujoco` on the same reference); the jump's MJCF has no armature (the landing config's rotor
    inertia is the hip's and the knee's), and with it the mass matrices agree."""
    cfg, plan, gains, runs = landing
    tc = cfg.mujoco.stiff_contact_timeconst
    jump = track_in_mujoco(cfg, plan.reference, gains, solref_timeconst=tc)
    r = runs["stiff"]
    n = len(jump.t)
    assert jump.events["apex"] == r.events["apex"] and jump.events["takeoff"] == r.events["takeoff"]
    for k in ("t", "q", "tau", "contact", "force"):
        assert np.array_equal(getattr(jump, k), getattr(r, k)[:n]), k
    for k in ("apex_height_m", "apex_inclination_deg", "takeoff_time_s", "stance_toe_slide_m"):
        assert r.summary[k] == jump.summary[k], k
    assert jump.toe_x is None and "landing" not in jump.summary
    jump_cfg = load_config(ROOT / "configs/model_a.yaml")
    assert jump_cfg.robot.motor.rotor_inertia == 0 and "armature" not in mjcf(jump_cfg.robot)
    xml = mjcf(cfg.robot)
    assert xml.count("armature=") == 2
    robot = robot_of(cfg.robot)
    q0 = robot.initial_q(cfg.initial_posture)
    assert agreement(cfg, [q0, robot.posture_q(0.5, -0.8, 1.9)])["mass_matrix_rel_error"] < 1e-9


def _cli(folder, out):
    r = subprocess.run([sys.executable, "-m", "jumpopt", "mujoco", str(folder), "--out", str(out)],
                       capture_output=True, text=True)
    return r, json.loads((out / "mujoco.json").read_text())


@pytest.mark.slow
def test_jumpopt_mujoco_on_a_landing_folder_and_on_its_jump(solved, tmp_path):
    """``jumpopt mujoco`` on the jump-and-land folder adds the landing (its gates, its numbers beside the plan's,
    the figure); on the same folder without landing.csv (a jump's) it writes what it did before, and every jump
    number is the same in both."""
    cfg, folder, _ = solved
    r, res = _cli(folder, tmp_path / "mj_land")
    assert r.returncode in (0, 3), r.stderr
    gates = {"landing_stiff_contact_landed", "landing_stiff_contact_toe_slip_m",
             "landing_stiff_contact_lowest_cog_error_m"}
    assert gates <= set(res["checks"])
    assert all(res["checks"][k]["passed"] for k in gates), {k: res["checks"][k] for k in gates}
    assert res["passed"] == all(c["passed"] for c in res["checks"].values()) and (r.returncode == 0) == res["passed"]
    la = res["landing"]
    assert la["gated_run"] == "mujoco_stiff_contact" and "plastic" in la["note"]
    assert la["plan"]["impulse_normal_N_s"] > 0 and set(la["default_contact_not_gating"]) == {
        k.removeprefix("landing_stiff_contact_") for k in gates}
    for run in ("mujoco_stiff_contact", "mujoco_default_contact"):
        assert la[run]["status"] == "landed" and "compared_with_plan" in la[run]
    assert "landing in MuJoCo" in r.stdout and "not judged" in r.stdout
    assert (tmp_path / "mj_land" / "mujoco_landing.png").stat().st_size > 10_000

    jump = tmp_path / "jump"
    shutil.copytree(folder, jump)
    (jump / "landing.csv").unlink()
    rj, resj = _cli(jump, tmp_path / "mj_jump")
    assert rj.returncode in (0, 3), rj.stderr
    assert "landing" not in resj and not any(k.startswith("landing") for k in resj["checks"])
    assert not (tmp_path / "mj_jump" / "mujoco_landing.png").exists()
    for k in ("agreement", "plan", "project_tracked", "mujoco_default_contact", "mujoco_stiff_contact"):
        assert resj[k] == res[k], k
    assert resj["checks"] == {k: c for k, c in res["checks"].items() if not k.startswith("landing")}
