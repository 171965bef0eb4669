"""Kinematics (eqs 6-17) and the spring (eqs 1-3), checked against independent computations."""

import math

import numpy as np
import pytest

from jumpopt.robot.model import LINKS
from jumpopt.robot.statics import toe_under_hip_posture

RNG = np.random.default_rng(1)


def _random_q(robot, n=20):
    lo, hi = robot.joint_min, robot.joint_max
    for _ in range(n):
        yield np.array([RNG.uniform(-0.1, 0.1), RNG.uniform(0, 0.5), RNG.uniform(-1, 1),
                        RNG.uniform(lo[0], hi[0]), RNG.uniform(lo[1], hi[1])])


def test_link_lengths_preserved(robot_a, cfg_a):
    L = cfg_a.robot.links
    L5 = cfg_a.robot.parallel_link_offset
    for q in _random_q(robot_a):
        p = robot_a.positions(q)
        assert np.linalg.norm(p["knee"] - p["hip"]) == pytest.approx(L.thigh.length, abs=1e-12)
        assert np.linalg.norm(p["ankle"] - p["knee"]) == pytest.approx(L.shin.length, abs=1e-12)
        assert np.linalg.norm(p["toe"] - p["ankle"]) == pytest.approx(L.foot.length - L5, abs=1e-12)
        # the foot is parallel to the thigh (parallel link)
        u_th = (p["knee"] - p["hip"]) / L.thigh.length
        u_ft = (p["toe"] - p["ankle"]) / (L.foot.length - L5)
        assert np.allclose(u_th, u_ft)
        # CoG distances from the proximal joints, eq. (8)
        assert np.linalg.norm(p["cog_thigh"] - p["hip"]) == pytest.approx(math.hypot(L.thigh.cog_x, L.thigh.cog_z))
        assert np.linalg.norm(p["cog_shin"] - p["knee"]) == pytest.approx(math.hypot(L.shin.cog_x, L.shin.cog_z))


def test_cog_of_positions_is_q(robot_a):
    m = robot_a.masses
    for q in _random_q(robot_a):
        p = robot_a.positions(q)
        c = sum(mi * p[f"cog_{n}"] for mi, n in zip(m, LINKS)) / m.sum()
        assert np.allclose(c, q[:2], atol=1e-14)
        assert np.allclose(p["cog"], q[:2])


def test_cog_on_distal_side(robot_a, cfg_a):
    """arctan (not atan2) in eq. (9): with x_g < 0 the CoG still lies down the link from its proximal
    joint: the shin's 17.3 mm below the knee, the RL's 39.9 mm from its start on the thigh."""
    q = robot_a.posture_q(0.0, 0.3, 1.2)
    p = robot_a.positions(q)
    shin_dir = (p["ankle"] - p["knee"]) / np.linalg.norm(p["ankle"] - p["knee"])
    assert np.dot(p["cog_shin"] - p["knee"], shin_dir) == pytest.approx(0.0173, abs=2e-4)
    thigh_dir = (p["knee"] - p["hip"]) / np.linalg.norm(p["knee"] - p["hip"])
    L = cfg_a.robot.links
    rl_start = p["hip"] + (L.thigh.length - cfg_a.robot.parallel_link_offset) * thigh_dir   # eq. (16)
    assert np.dot(p["cog_rl"] - rl_start, shin_dir) == pytest.approx(0.0399, abs=1e-9)


def test_toe_under_hip_and_leg_length(robot_a, cfg_a):
    for knee in np.deg2rad([39, 60, 85, 129]):
        q = toe_under_hip_posture(robot_a, knee)
        p = robot_a.positions(q)
        assert p["toe"][0] == pytest.approx(p["hip"][0], abs=1e-12)
        assert p["toe"][1] == pytest.approx(0, abs=1e-12)
    # §II-C: 235 mm at full knee extension (L5 inferred from it)
    q = toe_under_hip_posture(robot_a, cfg_a.robot.joints.knee.min)
    p = robot_a.positions(q)
    assert np.linalg.norm(p["hip"] - p["toe"]) == pytest.approx(0.235, abs=0.5e-3)
    # the toe is (nearly) under the hip at the paper's initial posture (L5 inferred from it)
    p0 = robot_a.positions(robot_a.initial_q(cfg_a.initial_posture))
    assert abs(p0["toe"][0] - p0["hip"][0]) < 2e-3


def test_spring_energy_at_initial_posture(robot_a_exact, cfg_a):
    s = cfg_a.robot.spring
    th1, th2 = math.radians(28), math.radians(85)
    dl = s.hip_pulley_radius * (s.hip_natural_angle - th1) + s.knee_pulley_radius * (th2 - s.knee_natural_angle)
    U = 0.5 * s.stiffness * dl ** 2 + s.pretension * dl
    q = robot_a_exact.initial_q(cfg_a.initial_posture)
    assert robot_a_exact.spring_extension(q) == pytest.approx(dl, rel=1e-12)
    assert robot_a_exact.spring_energy(q) == pytest.approx(U, rel=1e-12)
    assert U == pytest.approx(0.199, abs=0.003)          # §IV-D


def test_spring_signs_from_energy(robot_a, cfg_a):
    """-dU_s/dq: a stretched spring pushes the hip toward flexion and the knee toward extension."""
    q = robot_a.initial_q(cfg_a.initial_posture)
    h = 1e-7
    Q = np.zeros(5)
    for i in range(5):
        e = np.zeros(5)
        e[i] = h
        Q[i] = -(robot_a.spring_energy(q + e) - robot_a.spring_energy(q - e)) / (2 * h)
    fs = robot_a.spring_force(q)
    s = cfg_a.robot.spring
    assert Q[3] > 0 and Q[4] < 0 and np.allclose(Q[:3], 0)
    assert Q[3] == pytest.approx(fs * s.hip_pulley_radius, rel=1e-6)
    assert Q[4] == pytest.approx(-fs * s.knee_pulley_radius, rel=1e-6)
    # the paper's (4)-(5) are the torques the spring takes off the motors: +dU_s/dtheta
    grad = np.array(robot_a.f_spring_gradient(q)).ravel()
    assert grad[3] == pytest.approx(-fs * s.hip_pulley_radius) and grad[4] == pytest.approx(fs * s.knee_pulley_radius)


def test_spring_slack_and_smooth(robot_a, robot_a_exact, cfg_a):
    s = cfg_a.robot.spring
    slack = robot_a_exact.posture_q(0, s.hip_natural_angle + 0.2, s.knee_natural_angle + 0.05)
    assert robot_a_exact.spring_extension(slack) < 0
    assert robot_a_exact.spring_energy(slack) == 0 and robot_a_exact.spring_force(slack) == 0
    w = cfg_a.robot.spring.smoothing_width
    # the smooth model's energy is within f_pre * w of the exact one and C1 through dl = 0
    assert 0 < robot_a.spring_energy(slack) < s.pretension * w
    th1 = s.hip_natural_angle
    ks = np.linspace(s.knee_natural_angle - 0.01, s.knee_natural_angle + 0.01, 201)
    f = np.array([robot_a.spring_force(robot_a.posture_q(0, th1, k)) for k in ks])
    assert np.all(np.diff(f) >= -1e-12) and np.max(np.abs(np.diff(f))) < 0.2 * s.pretension


def test_model_b_has_no_spring(robot_b, cfg_a):
    q = robot_b.initial_q(cfg_a.initial_posture)
    assert robot_b.spring_energy(q) == 0 and robot_b.spring_force(q) == 0


def test_total_mass(robot_a):
    assert robot_a.total_mass == pytest.approx(1.0992)   # Table 1: 616 + 404 + 36.4 + 11.9 + 30.9 g
