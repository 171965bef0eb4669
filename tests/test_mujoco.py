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


@pytest.mark.slow
def test_jumpopt_mujoco_on_a_solved_jump(tmp_path):
    from .helpers import quick_config
    cfg = quick_config(tmp_path, name="coarse A", problem={"stance_intervals": 60, "flight_intervals": 30,
                                                           "guesses": ["deep"], "joint_ranges_between_points": True})
    solved = tmp_path / "solved"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(solved), "--no-verify"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "mj"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "mujoco", str(solved), "--out", str(out)],
                       capture_output=True, text=True)
    res = json.loads((out / "mujoco.json").read_text())
    assert (r.returncode == 0) == res["passed"]
    plan = res["plan"]["apex_height_m"]
    for k in ("mujoco_default_contact", "mujoco_stiff_contact"):
        assert res[k]["status"] == "apex"
        assert res[k]["apex_height_m"] == pytest.approx(plan, rel=0.05)
    # the stiff contact does not sink and barely slides; MuJoCo's default soft contact does both
    assert res["mujoco_stiff_contact"]["toe_sinking_max_m"] < res["mujoco_default_contact"]["toe_sinking_max_m"]
    assert (out / "model.xml").read_text().startswith("<mujoco") and (out / "mujoco.png").stat().st_size > 10_000
