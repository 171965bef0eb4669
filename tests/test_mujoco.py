"""The leg in MuJoCo: the generated model agrees with the project's, and the tracked jump there."""

import json
import subprocess
import sys

import numpy as np
import pytest

from jumpopt import Robot
from jumpopt.robot.layout import Q, X

mujoco = pytest.importorskip("mujoco")

from jumpopt.sim.mujoco_runner import MujocoLeg, agreement  # noqa: E402
from jumpopt.sim.mujoco_scene import TIMESTEP, pretension_force  # noqa: E402


def _postures(robot, cfg):
    q0 = robot.initial_q(cfg.initial_posture)
    other = [robot.posture_q(0.5, -0.8, 1.9), robot.posture_q(-0.3, 1.2, 0.8), robot.posture_q(2.4, -1.5, 0.7)]
    for q in other:
        q[Q.cog] += [0.1, 0.4]
    return [q0, *other]


@pytest.mark.parametrize("model, holding", [("a", [-0.394, -0.374]), ("b", [0.0, -0.768])])
def test_mass_matrix_gravity_spring_and_holding_torques_agree(model, holding, cfg_a, cfg_b):
    cfg = cfg_a if model == "a" else cfg_b
    robot = Robot(cfg.robot)
    a = agreement(cfg, _postures(robot, cfg))
    assert a["mass_matrix_rel_error"] < cfg.mujoco.max_mass_matrix_rel_error
    assert a["gravity_rel_error"] < cfg.mujoco.max_mass_matrix_rel_error
    np.testing.assert_allclose(a["holding_torques_mujoco_Nm"], a["holding_torques_project_Nm"],
                               atol=cfg.mujoco.max_holding_torque_error_Nm)
    np.testing.assert_allclose(a["holding_torques_mujoco_Nm"], holding, atol=1e-3)   # the figures
    if model == "a":
        assert a["spring_force_error_Nm"] < 1e-9


def test_the_mass_matrix_check_can_fail(cfg_a):
    """A wrong inertia in MuJoCo's model shows: the check compares two different computations."""
    import dataclasses
    robot = Robot(cfg_a.robot)
    q = _postures(robot, cfg_a)[1]
    links = dataclasses.replace(cfg_a.robot.links, shin=dataclasses.replace(cfg_a.robot.links.shin, inertia=2e-4))
    leg = MujocoLeg(dataclasses.replace(cfg_a.robot, links=links, spring=None), guide=False)
    M = leg.mass_matrix(q)
    assert np.abs(M - Robot(dataclasses.replace(cfg_a.robot, spring=None)).mass_matrix(q)).max() > 1e-5


def test_free_flight_of_the_leg_agrees(cfg_a):
    """The leg on its guide, high above the ground, with zero motor torque: 50 ms of MuJoCo against the
    project's flight dynamics (spring and pretension included), inside the joint ranges."""
    from jumpopt.sim.simulator import Simulator
    robot = Robot(cfg_a.robot, spring_width=0.0)
    q = robot.posture_q(0.3, 0.2, 1.2)
    q[Q["z_G"]] += 0.5
    dq = np.zeros(len(Q))
    dq[Q["theta1"]], dq[Q["theta2"]] = -1.0, 4.0        # flexing against the spring, away from the stops
    E = robot.constraint_jacobian(q, "flight")           # start on the guide: x_hip' = 0
    dq[Q["x_G"]] = -(E[0, 1:] @ dq[1:]) / E[0, 0]
    sim = Simulator(robot, rtol=1e-10, atol=1e-12)
    T = 0.03
    ours = sim.run_phase("flight", lambda t: np.zeros(2), np.concatenate([q, dq]), T).y[:, -1]
    leg = MujocoLeg(cfg_a.robot, guide=True)
    leg.set_state(q, dq)
    for _ in range(int(round(T / TIMESTEP))):
        th, _ = leg.joints()
        leg.data.qfrc_applied[:] = 0
        leg.data.qfrc_applied[[leg.vadr["hip"], leg.vadr["knee"]]] = pretension_force(cfg_a.robot, *th)
        mujoco.mj_step(leg.model, leg.data)
    th, dth = leg.joints()
    assert np.all(ours[X.joints] > robot.joint_min) and np.all(ours[X.joints] < robot.joint_max)
    assert abs(th[1] - q[Q["theta2"]]) > 0.05                 # it moved
    np.testing.assert_allclose(th, ours[X.joints], atol=2e-4)
    np.testing.assert_allclose(dth, ours[X.joint_rates], atol=2e-2)
    assert leg.project_q()[Q["z_G"]] == pytest.approx(ours[X["z_G"]], abs=1e-5)


PLAN_APEX = {"apex_height_m": 0.59, "apex_inclination_deg": 0.4, "apex_toe_clearance_m": 0.43}


def _run(**changes):
    """A hand-made MuJoCo run summary that lands exactly on :data:`PLAN_APEX`, with ``changes``."""
    return {"status": "apex", **PLAN_APEX, "joint_limit_energy_J": 0.0, **changes}


def test_the_flight_checks_fail_a_beta_error_past_its_threshold(cfg_a):
    from jumpopt.app.mujoco import flight_checks
    mc = cfg_a.mujoco
    assert (mc.max_apex_inclination_error_deg, mc.max_joint_limit_energy) == (2.0, 1e-3)   # 2 deg, 1 mJ (in J)
    c = flight_checks(_run(apex_inclination_deg=0.4 + 2.5), PLAN_APEX, mc)
    assert c["apex_inclination_deg"] == {"value": pytest.approx(2.5), "threshold": 2.0, "passed": False}
    assert c["apex_height"]["passed"] and c["joint_limit_energy_J"]["passed"]
    assert all(flight_checks(_run(apex_inclination_deg=0.4 - 1.9), PLAN_APEX, mc)[k]["passed"] for k in c)
    c = flight_checks(_run(joint_limit_energy_J=2e-3, apex_height_m=0.59 * 1.06), PLAN_APEX, mc)
    assert [k for k in c if not c[k]["passed"]] == ["apex_height", "joint_limit_energy_J"]
    c = flight_checks(_run(status="timeout"), PLAN_APEX, mc)       # no apex: no apex errors, both fail
    assert c["apex_height"]["value"] is None and not c["apex_height"]["passed"]
    assert not c["apex_inclination_deg"]["passed"]


def test_the_mujoco_thresholds_are_config_keys_in_their_units(tmp_path):
    from jumpopt import load_config
    from jumpopt.config.schema import ConfigError

    from .helpers import quick_config
    m = load_config(quick_config(tmp_path, mujoco={"max_apex_inclination_error_deg": 0.5,
                                                   "max_joint_limit_energy_mJ": 5})).mujoco
    assert (m.max_apex_inclination_error_deg, m.max_joint_limit_energy) == (0.5, pytest.approx(5e-3))
    for key, bad in (("max_apex_inclination_error_deg", 0), ("max_joint_limit_energy_mJ", -1)):
        with pytest.raises(ConfigError, match=f"mujoco.{key}"):
            load_config(quick_config(tmp_path, name="bad", mujoco={key: bad}))


def _mujoco_cli(solved, out, mujoco=None):
    """``jumpopt mujoco`` on ``solved`` (its resolved config's ``mujoco`` section updated by ``mujoco``):
    (exit status, stderr, mujoco.json)."""
    if mujoco:
        import shutil

        import yaml
        shutil.copytree(solved, out.with_name(out.name + "_plan"))
        solved = out.with_name(out.name + "_plan")
        data = yaml.safe_load((solved / "resolved_config.yaml").read_text())
        data["mujoco"].update(mujoco)
        (solved / "resolved_config.yaml").write_text(yaml.safe_dump(data))
    r = subprocess.run([sys.executable, "-m", "jumpopt", "mujoco", str(solved), "--out", str(out)],
                       capture_output=True, text=True)
    return r.returncode, r.stderr, json.loads((out / "mujoco.json").read_text())


@pytest.fixture(scope="module")
def solved_jump(tmp_path_factory):
    """The fast config's jump (model A, 60 + 30 intervals, the joint ranges between the points; one guess)
    solved, and ``jumpopt mujoco`` on it with the defaults: (folder, exit status, mujoco.json)."""
    from .helpers import quick_config
    tmp_path = tmp_path_factory.mktemp("mujoco")
    cfg = quick_config(tmp_path, name="coarse A", problem={"stance_intervals": 60, "flight_intervals": 30,
                                                           "guesses": ["deep"], "joint_ranges_between_points": True})
    solved = tmp_path / "solved"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(solved), "--no-verify"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rc, _, res = _mujoco_cli(solved, tmp_path / "mj")
    return solved, rc, res, tmp_path / "mj"


GATED = ("stiff_contact_apex_height", "stiff_contact_apex_inclination_deg", "stiff_contact_joint_limit_energy_J")


@pytest.mark.slow
def test_jumpopt_mujoco_on_a_solved_jump(solved_jump, cfg_a):
    _, rc, res, out = solved_jump
    assert rc in (0, 3) and (rc == 0) == res["passed"]
    checks = res["checks"]
    assert set(checks) == {"mass_matrix", "gravity", "holding_torques", "spring_force", *GATED}
    for c in checks.values():
        assert set(c) == {"value", "threshold", "passed"}
        assert c["passed"] == (c["value"] is not None and c["value"] <= c["threshold"])
    assert res["passed"] == all(c["passed"] for c in checks.values())
    mc = cfg_a.mujoco
    assert [checks[k]["threshold"] for k in GATED] == [pytest.approx(mc.max_height_error_percent / 100),
                                                       mc.max_apex_inclination_error_deg, mc.max_joint_limit_energy]
    # the gates judge the stiff contact; the default contact's same numbers are beside them, not in the verdict
    plan = res["plan"]
    assert res["gated_run"] == "mujoco_stiff_contact"
    for run, got in (("mujoco_stiff_contact", {k.removeprefix("stiff_contact_"): checks[k] for k in GATED}),
                     ("mujoco_default_contact", res["default_contact_not_gating"])):
        s = res[run]
        assert s["status"] == "apex"
        assert got["apex_height"]["value"] == pytest.approx(abs(s["apex_height_m"] / plan["apex_height_m"] - 1))
        assert got["apex_inclination_deg"]["value"] == pytest.approx(abs(s["apex_inclination_deg"]
                                                                         - plan["apex_inclination_deg"]))
        assert got["joint_limit_energy_J"]["value"] == s["joint_limit_energy_J"]
        assert s["apex_height_m"] == pytest.approx(plan["apex_height_m"], rel=0.05)
    assert {"shared_by_construction", "independent"} <= set(res) and all(res["shared_by_construction"])
    assert any("contact" in x for x in res["independent"]) and any("controller" in x
                                                                   for x in res["shared_by_construction"])
    # the stiff contact does not sink and barely slides; MuJoCo's default soft contact does both
    assert res["mujoco_stiff_contact"]["toe_sinking_max_m"] < res["mujoco_default_contact"]["toe_sinking_max_m"]
    assert (out / "model.xml").read_text().startswith("<mujoco") and (out / "mujoco.png").stat().st_size > 10_000


@pytest.mark.slow
def test_the_default_mujoco_checks_pass_on_the_fast_config(solved_jump):
    _, rc, res, _ = solved_jump
    bad = {k: c for k, c in res["checks"].items() if not c["passed"]}
    assert rc == 0 and not bad, bad


@pytest.mark.slow
@pytest.mark.parametrize("beta_deg, status", [(1e-6, 3), (90.0, 0)])
def test_a_beta_error_past_its_threshold_fails_jumpopt_mujoco(solved_jump, tmp_path, beta_deg, status):
    """The other flight gates opened wide (this tests the wiring, not the defaults): beta's threshold alone
    decides the exit status."""
    solved = solved_jump[0]
    rc, err, res = _mujoco_cli(solved, tmp_path / "mj", {"max_apex_inclination_error_deg": beta_deg,
                                                         "max_height_error_percent": 100.0,
                                                         "max_joint_limit_energy_mJ": 1e6})
    assert rc == status, err
    bad = [k for k, c in res["checks"].items() if not c["passed"]]
    assert bad == (["stiff_contact_apex_inclination_deg"] if status else [])
    assert ("stiff_contact_apex_inclination_deg" in err) == bool(status)
