"""A periodic hop (issue 32, problem.task: hop): the energy bookkeeping on a known case, the config's checks, and
a coarse Model A hop whose period, impact, audit and replay hold, each check failing where it should."""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.check.hop import hop_checks
from jumpopt.collocation import Solution
from jumpopt.collocation.solution import PhaseSolution
from jumpopt.config.schema import ConfigError
from jumpopt.jump.hop import HopProblem, HopSolution, hop_energy
from jumpopt.robot.layout import JOINTS, U, X, Z
from jumpopt.robot.model import Robot

from .helpers import CONFIGS, quick_config

COARSE_PROBLEM = {"stance_intervals": 40, "flight_intervals": 20, "guesses": ["deep"]}
COARSE_HOP = {"descent_intervals": 15, "stance_intervals": 40}


def _phase(name, t0, T, n, x, u, nz):
    t = t0 + np.linspace(0, T, 2 * n + 1)
    return PhaseSolution(name, "hermite-simpson", n, t0, T, t, np.tile(x, (len(t), 1)), np.tile(u, (len(t), 1)),
                         np.zeros((len(t), nz)), np.zeros((len(t), len(x))))


def test_the_energy_per_hop_on_a_known_case():
    """Constant joint torques c1, c2 and rates w1, w2 over a period of T = 0.6 s (three phases): the hip's power
    c1 w1 > 0, the knee's c2 w2 < 0; each motor's heat (c / (gamma K_T))^2 R. Positive work c1 w1 T, negative
    c2 w2 T, heat the sum of both T, electrical (regeneration off) max(0, P + heat) per motor times T, the
    impact's loss zero (no change of rate), each cost of transport per m g h with h the fall height (0.2 m)."""
    cfg = load_config(CONFIGS / "model_a.yaml")
    r = Robot(cfg.robot)
    m = cfg.robot.motor
    c, w = np.array([0.6, -0.9]), np.array([5.0, 2.0])
    x = np.zeros(len(X))
    x[X["z_G"]] = 0.3
    for j, wj in zip(JOINTS, w):
        x[X[f"d{j}"]] = wj
    u = np.zeros(len(U))
    u[U["tau1"]], u[U["tau2"]] = c
    phases = [_phase("descent", 0.0, 0.2, 4, x, u, len(Z["flight"])),
              _phase("stance", 0.2, 0.25, 5, x, u, len(Z["stance"])),
              _phase("flight", 0.45, 0.15, 3, x, u, len(Z["flight"]))]
    phases[0].x[0, X["z_G"]] = 0.5                      # the apex: the fall height 0.5 - 0.3
    sol = HopSolution(Solution(phases=phases, objective=0.0, status="x", success=True, iterations=0,
                               solve_time=0.0, build_time=0.0, n_variables=0, n_constraints=0,
                               parameters={"touchdown": np.zeros(4)}), r, "test")
    e = hop_energy(sol)
    T = 0.6
    P = c * w
    heat = (c / (m.gear_ratio * m.torque_constant)) ** 2 * m.resistance
    assert e["motor_positive_work_J"] == pytest.approx(P[0] * T, rel=1e-12)
    assert e["motor_negative_work_J"] == pytest.approx(P[1] * T, rel=1e-12)
    assert e["heat_J"] == pytest.approx(heat.sum() * T, rel=1e-12)
    assert e["electrical_no_regeneration_J"] == pytest.approx(np.maximum(P + heat, 0).sum() * T, rel=1e-12)
    assert e["impact_energy_lost_J"] == 0.0 and e["fall_height_m"] == pytest.approx(0.2)
    mgh = r.total_mass * r.g * 0.2
    assert e["cost_of_transport"]["heat"] == pytest.approx(heat.sum() * T / mgh, rel=1e-12)
    assert e["audit_residual_J"] == pytest.approx(P.sum() * T, rel=1e-12)   # the net work, no loss to balance it


@pytest.mark.parametrize("keys,expect", [
    ({"problem": {"task": "hop", "linear_controls": True}}, "hop.apex_height_mm"),
    ({"problem": {"task": "hop"}, "hop": {"apex_height_mm": 400}}, "problem.linear_controls = False"),
    ({"hop": {"objective": "speed"}}, "hop.objective = 'speed'"),
    ({"hop": {"stance_duration_min_s": 0.7}}, "hop.stance_duration_min_s = 0.7")])
def test_bad_hop_keys_are_one_line(tmp_path, keys, expect):
    with pytest.raises(ConfigError, match=expect.replace(".", r"\.")):
        load_config(quick_config(tmp_path, **keys))


def coarse(cfg, **hop):
    return dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, **COARSE_PROBLEM),
                               hop=dataclasses.replace(cfg.hop, **{**COARSE_HOP, **hop}))


@pytest.fixture(scope="module")
def hopped():
    cfg = coarse(load_config(CONFIGS / "model_a_hop.yaml"))
    hp = HopProblem(cfg)
    return cfg, hp, hp.solve()


@pytest.mark.slow
def test_a_coarse_periodic_hop_repeats_its_state_and_its_impact_is_the_impact_map(hopped):
    cfg, hp, sol = hopped
    assert sol.success, sol.status
    assert sol.apex_height_m == pytest.approx(cfg.hop.apex_height, abs=1e-9)
    assert sol.periodicity_residual() < 1e-9
    down, st = sol.phase("descent"), sol.phase("stance")
    vp, lam, loss = hp.robot.impact(down.x[-1, X.q], down.x[-1, X.dq])
    assert np.allclose(sol.impulse, lam, rtol=1e-5, atol=1e-6) and np.allclose(st.x[0, X.dq], vp, atol=1e-6)
    assert sol.impact_energy_lost() == pytest.approx(loss, rel=1e-5) and loss > 0
    # the stance ends at takeoff (f_z = 0) and the toe stayed where it landed
    assert st.z[-1, Z["stance"]["f_z"]] == pytest.approx(0.0, abs=1e-9)
    toe = [hp.robot.positions(q)["toe"] for q in st.x[:, X.q]]
    assert max(abs(p[1]) for p in toe) < 1e-7 and np.ptp([p[0] for p in toe]) < 1e-7


@pytest.mark.slow
def test_the_hops_checks_pass_and_each_can_fail(hopped):
    cfg, _, sol = hopped
    numbers, checks = hop_checks(sol, cfg)
    assert all(c["passed"] for c in checks.values()), checks
    e = numbers["energy"]
    # over a period the state repeats: the motors' net work is the impact's loss (to the audit's residual)
    net = e["motor_positive_work_J"] + e["motor_negative_work_J"]
    assert net == pytest.approx(e["impact_energy_lost_J"], abs=0.01 * e["motor_positive_work_J"])
    # a period that does not close, and a stance pushing 10 % harder: the periodicity and the replay's apex fail
    col = sol.collocation
    bad = [dataclasses.replace(ps) for ps in col.phases]
    bad[2] = dataclasses.replace(bad[2], x=bad[2].x.copy())
    bad[2].x[-1, X["theta2"]] += 1e-3
    open_sol = HopSolution(dataclasses.replace(col, phases=bad), sol.robot, sol.guess)
    _, c2 = hop_checks(open_sol, cfg)
    assert not c2["periodicity_residual"]["passed"]
    strong = [dataclasses.replace(ps) for ps in col.phases]
    strong[1] = dataclasses.replace(strong[1], u=1.1 * strong[1].u)
    _, c3 = hop_checks(HopSolution(dataclasses.replace(col, phases=strong), sol.robot, sol.guess), cfg)
    assert not c3["replay_apex_height_error"]["passed"]


@pytest.mark.slow
def test_jumpopt_solve_writes_a_hop_folder(tmp_path):
    cfg_path = tmp_path / "hop.yaml"
    cfg_path.write_text(f"extends: {CONFIGS / 'model_a_hop.yaml'}\nname: coarse hop\nproblem:\n  stance_intervals: 40\n"
                        "  flight_intervals: 20\n  guesses: [deep]\nhop:\n  descent_intervals: 15\n"
                        "  stance_intervals: 40\n")
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg_path), "--out", str(out)],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["task"] == "hop" and s["verified"] and s["trust"]["level"] == "verified"
    assert set(s["hop"]["checks"]) >= {"periodicity_residual", "energy_residual", "replay_apex_height_error"}
    assert (out / "hop.csv").is_file() and (out / "hop.png").is_file()
    assert "hop checks: PASSED" in p.stdout
