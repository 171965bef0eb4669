"""The physical bound on the jump height (jumpopt.jump.bound): its parts, and that solved jumps obey it."""

import dataclasses

import numpy as np
import pytest

from jumpopt.check.metrics import jump_metrics
from jumpopt.config.schema import Posture, Spring
from jumpopt.jump.bound import height_bound


def test_the_bound_is_its_energy_budget_over_m_g(cfg_b):
    """A leg made hand-computable: masses 0.6 (body), 0.2, 0.1, 0.05, 0.05 kg (M = 1 kg), each CoG on its
    proximal joint, g = 10, standing straight (phi = theta1 = theta2 = 0): the toe hangs
    L1 + L2 + L4 - L5 = 0.1 + 0.09 + 0.088 - 0.03 = 0.248 m below the hip, the shin's CoG 0.1 m (the
    knee), the RL's 0.07 m, the foot's 0.19 m (the ankle), so z_0 = 0.248 - (0.01 + 0.0035 + 0.0095) =
    0.225 m. The motors' peak 10 x 0.5 = 5 N m (the plan's 0.8 reserve not taken), the ranges
    [-30, 60] and [0, 120] deg less 5 deg each side: 80 + 110 = 190 deg of stroke, 5 x 190 pi / 180 =
    16.5806 J over M g = 10 N: the bound is 0.225 + 1.65806 = 1.88306 m. A spring (k = 1 N/mm,
    f_pre = 10 N, r1 = r2 = 10 mm, theta10 = 30 deg, theta20 = 0, no smoothing) stretched by
    dl = r1 theta10 = 5.236 mm holds 500 dl^2 + 10 dl = 0.066068 J: 6.6068 mm more."""
    deg = np.pi / 180
    r = cfg_b.robot
    links = dataclasses.replace(r.links, **{n: dataclasses.replace(getattr(r.links, n), mass=m, cog_x=0.0, cog_z=0.0)
                                            for n, m in zip(("body", "thigh", "shin", "rl", "foot"),
                                                            (0.6, 0.2, 0.1, 0.05, 0.05))})
    joints = dataclasses.replace(r.joints, hip=dataclasses.replace(r.joints.hip, min=-30 * deg, max=60 * deg),
                                 knee=dataclasses.replace(r.joints.knee, min=0.0, max=120 * deg))
    motor = dataclasses.replace(r.motor, gear_ratio=10.0, peak_torque=0.5, torque_margin=0.8)
    robot = dataclasses.replace(r, links=links, joints=joints, motor=motor, gravity=10.0, spring=None)
    cfg = dataclasses.replace(cfg_b, robot=robot, initial_posture=Posture(body_angle=0.0, hip=0.0, knee=0.0),
                              problem=dataclasses.replace(cfg_b.problem, joint_limit_margin=5 * deg))
    b = height_bound(cfg)
    assert b["bound_initial_cog_m"] == pytest.approx(0.225, abs=1e-12)
    assert b["bound_initial_spring_energy_J"] == 0.0
    assert b["bound_stroke_work_J"] == pytest.approx([5 * 80 * deg, 5 * 110 * deg], abs=1e-12)
    assert b["height_bound_m"] == pytest.approx(0.225 + 5 * 190 * deg / 10, abs=1e-12)
    assert b["height_bound_m"] == pytest.approx(1.883062789, abs=1e-9)
    spring = Spring(stiffness=1000.0, pretension=10.0, hip_pulley_radius=0.01, knee_pulley_radius=0.01,
                    hip_natural_angle=30 * deg, knee_natural_angle=0.0, smoothing_width=0.0)
    sprung = height_bound(dataclasses.replace(cfg, robot=dataclasses.replace(robot, spring=spring)))
    dl = 0.01 * 30 * deg
    assert sprung["bound_initial_spring_energy_J"] == pytest.approx(500 * dl ** 2 + 10 * dl, abs=1e-12)
    assert sprung["bound_initial_spring_energy_J"] == pytest.approx(0.066068, abs=1e-6)
    assert sprung["height_bound_m"] - b["height_bound_m"] == pytest.approx((500 * dl ** 2 + 10 * dl) / 10, abs=1e-12)


def test_a_solved_jump_stays_below_the_bound_and_meets_its_assumption(coarse_a, cfg_a):
    """Model A's optimum (coarse mesh): below the bound, each actuator's positive stance work within
    its single-stroke ceiling (the assumption that makes the bound a bound for this motion)."""
    _, js = coarse_a
    m = jump_metrics(js.trajectory, cfg_a)
    assert 0 < m["jump_height_m"] < m["height_bound_m"] and m["height_to_bound_ratio"] == pytest.approx(
        m["jump_height_m"] / m["height_bound_m"])
    assert m["bound_assumption_holds"] and all(w > 0.1 for w in m["actuator_positive_work_J"])
    # the energy actually delivered, with the start's, bounds the rise too (a sharper, after-the-fact check)
    mg = js.trajectory.robot.total_mass * js.trajectory.robot.g
    z0 = js.trajectory.sample([0.0])["q"][0, 1]
    assert m["jump_height_m"] <= z0 + (m["initial_spring_energy_J"] + sum(m["actuator_positive_work_J"])) / mg + 1e-3
