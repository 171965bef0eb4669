"""Static power analysis, eqs (18)-(25)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from jumpopt.robot.statics import static_power_analysis, static_torques, toe_under_hip_posture

from .conftest import CONFIGS


@pytest.fixture(scope="module")
def res(cfg_a):
    return static_power_analysis(cfg_a)


def test_spring_lowers_power_everywhere(res):
    assert np.all(np.asarray(res.power_with_spring_W) < np.asarray(res.power_without_spring_W))
    assert res.min_reduction > 0


def test_max_reduction_in_paper_range(res):
    """Paper §III-C: up to 48 %. With r1 = r2 and the toe under the hip the reduction is
    1 - ((x)^2 + (1 - x)^2) with x the spring's share of the knee's static torque (tau_b1 = 0), so
    it peaks where the spring carries half the knee torque: the sweep's maximum must sit at the
    knee angle where the knee motor's torque with the spring is closest to half of it without."""
    assert 0.45 <= res.max_reduction < 0.50
    assert len(res.knee_deg) == 91 and res.knee_deg[0] == 39 and res.knee_deg[-1] == 129
    tA = np.asarray(res.motor_torque_with_spring_Nm)[:, 1]
    tB = np.asarray(res.motor_torque_without_spring_Nm)[:, 1]
    i_half = int(np.argmin(np.abs(tA / tB - 0.5)))
    assert res.max_reduction_knee_deg == pytest.approx(res.knee_deg[i_half], abs=1e-9)
    assert 1 - res.max_reduction == pytest.approx((1 - tA[i_half] / tB[i_half]) ** 2 + (tA[i_half] / tB[i_half]) ** 2,
                                                  rel=1e-6)


def test_power_formula_eq19(res, cfg_a):
    m = cfg_a.robot.motor
    t = np.asarray(res.motor_torque_without_spring_Nm)
    P = m.resistance / m.torque_constant ** 2 * (t ** 2).sum(axis=1)
    assert np.allclose(P, res.power_without_spring_W)


def test_eq25_identity_and_50_percent_bound(robot_a_exact, cfg_a):
    """Eq. (25): tau_A^T tau_A - tau_B^T tau_B = 2 f_s (-r1 tau_b1 + r2 tau_b2) + f_s^2 (r1^2 + r2^2).

    With the toe directly under the hip the ground force's line of action passes through the hip,
    so tau_b1 = 0. Then with r1 = r2 = r the power ratio is
    P_A / P_B = (tau_b2 + f_s r)^2 / tau_b2^2 + (f_s r)^2 / tau_b2^2 = 1 - 2x + 2x^2 with
    x = -f_s r / tau_b2, whose minimum over every spring force is 1/2 at x = 1/2: the reduction can
    never exceed 50 %.
    """
    robot = robot_a_exact
    s = cfg_a.robot.spring
    assert s.hip_pulley_radius == s.knee_pulley_radius
    r = s.hip_pulley_radius
    f = np.array([0.0, robot.total_mass * robot.g])
    for knee in np.deg2rad(np.arange(39, 130, 5)):
        q = toe_under_hip_posture(robot, knee)
        tB = static_torques(robot, q, f, with_spring=False)
        tA = static_torques(robot, q, f, with_spring=True)
        fs = robot.spring_force(q)
        lhs = tA @ tA - tB @ tB
        rhs = 2 * fs * (-r * tB[0] + r * tB[1]) + fs ** 2 * 2 * r ** 2
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-15)
        assert abs(tB[0]) < 1e-12 * abs(tB[1]) + 1e-15          # tau_b1 = 0
        fs_grid = np.linspace(0, 4 * abs(tB[1]) / r, 4001)
        ratio = ((tB[1] + fs_grid * r) ** 2 + (fs_grid * r) ** 2) / tB[1] ** 2
        assert ratio.min() >= 0.5 - 1e-9
        assert 1 - (tA @ tA) / (tB @ tB) <= 0.5 + 1e-12


def test_leg_weight_variant_reported(cfg_a):
    """Including the leg links' weight (J relative to the CoG) the hip carries load in Model B."""
    leg = static_power_analysis(cfg_a, leg_weight=True)
    t = np.asarray(leg.motor_torque_without_spring_Nm)
    assert np.all(np.abs(t[:, 0]) > 1e-4)
    assert leg.min_reduction > 0


def test_cli_statics_writes_json_and_png(tmp_path):
    out = tmp_path / "st"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "statics", str(CONFIGS / "model_a.yaml"), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads((out / "statics.json").read_text())
    for k in ("knee_deg", "hip_deg", "motor_torque_with_spring_Nm", "motor_torque_without_spring_Nm",
              "power_with_spring_W", "power_without_spring_W", "reduction", "max_reduction",
              "min_reduction", "max_reduction_knee_deg"):
        assert k in d
    assert len(d["motor_torque_with_spring_Nm"][0]) == 2
    assert (out / "statics.png").stat().st_size > 10_000
    r2 = subprocess.run([sys.executable, "-m", "jumpopt", "statics", str(CONFIGS / "model_a.yaml"), "--out", str(out)],
                        capture_output=True, text=True)
    assert r2.returncode == 2 and "--force" in r2.stderr
