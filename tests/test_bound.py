"""The physical bound on the jump height (jumpopt.jump.bound): its parts, and that solved jumps obey it."""

import dataclasses

import numpy as np
import pytest

from jumpopt.check.metrics import jump_metrics
from jumpopt.jump.bound import height_bound
from jumpopt.jump.constraints import joint_ranges
from jumpopt.robot.model import Robot


def test_the_bound_is_its_energy_budget_over_m_g(cfg_a, cfg_b):
    """height_bound = z_0 + (U_s(0) + sum tau_max range) / (m g): the spring's initial energy raises
    it for Model A only, a stronger motor raises it by its extra stroke work over m g."""
    r = Robot(cfg_a.robot)
    a, b = height_bound(cfg_a), height_bound(cfg_b)
    lo, hi = joint_ranges(r, cfg_a.problem)
    peak = cfg_a.robot.motor.gear_ratio * cfg_a.robot.motor.peak_torque      # the motor's own limit, no reserve
    assert a["bound_stroke_work_J"] == pytest.approx(peak * (hi - lo))
    assert b["bound_initial_spring_energy_J"] == 0.0 and a["bound_initial_spring_energy_J"] == pytest.approx(0.1987,
                                                                                                            abs=1e-3)
    mg = r.total_mass * r.g
    assert a["height_bound_m"] - b["height_bound_m"] == pytest.approx(a["bound_initial_spring_energy_J"] / mg)
    strong = dataclasses.replace(cfg_a, robot=dataclasses.replace(
        cfg_a.robot, motor=dataclasses.replace(cfg_a.robot.motor, peak_torque=2 * cfg_a.robot.motor.peak_torque)))
    extra = peak * np.sum(hi - lo) / mg
    assert height_bound(strong)["height_bound_m"] - a["height_bound_m"] == pytest.approx(extra)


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
