"""The design as parameters of the model (issue 15): the symbolic spring, the jump with design
parameters, ``jumpopt design`` and ``jumpopt sweep``."""

import json

import numpy as np
import pytest

from jumpopt.app.cli import main
from jumpopt.app.design import design_into
from jumpopt.config.design_space import SPRING_DESIGN
from jumpopt.config.schema import free_bounds, load_config
from jumpopt.jump.problem import JumpProblem
from jumpopt.robot.design import nominal, with_design

from .conftest import COARSE
from .helpers import quick_config

QUICK = {"problem": {**COARSE, "guesses": ["deep"]}}


def test_the_spring_design_inputs_are_the_models_and_their_force_is_minus_the_energy_gradient(robot_a, cfg_a):
    """At the config's design the parametric inverse dynamics is the plain one; at another design the
    change of M a + H + G is the gradient of the change of U_s (the spring's generalised force is
    -dU_s/dq, from the energy, here checked by central differences)."""
    r = robot_a
    q = r.initial_q(cfg_a.initial_posture) + np.array([0, 0, 0.05, -0.2, 0.3])
    dq, a = np.linspace(-1, 1, 5), np.linspace(2, -2, 5)
    d0 = r.spring_design_nominal
    np.testing.assert_allclose(np.array(r.f_inverse_dynamics_design(q, dq, a, d0)).ravel(),
                               np.array(r.f_inverse_dynamics(q, dq, a)).ravel(), atol=1e-12)
    d1 = d0 * np.array([2.0, 3.0, 1.2, 0.8, 1.0, 1.0]) + np.array([0, 0, 0, 0, 0.1, -0.1])
    change = np.array(r.f_inverse_dynamics_design(q, dq, a, d1) - r.f_inverse_dynamics_design(q, dq, a, d0)).ravel()

    def dU(qq):
        return float(r.f_spring_design(qq, d1)[2] - r.f_spring_design(qq, d0)[2])
    eps = 1e-6
    grad = np.array([(dU(q + eps * e) - dU(q - eps * e)) / (2 * eps) for e in np.eye(5)])
    np.testing.assert_allclose(change, grad, atol=1e-6)
    assert np.abs(change).max() > 0.1              # the design moved the spring's force


@pytest.mark.slow
def test_a_design_parameter_is_the_config_it_stands_for(cfg_a, coarse_a):
    """The jump with the stiffness a fixed NLP parameter: at the config's value it is the plain jump
    (same optimum, same iterations); set to 3 N/mm without a rebuild it is the jump of a config with
    3 N/mm built afresh."""
    _, plain = coarse_a
    jp = JumpProblem(cfg_a, **COARSE, design={"stiffness": None})
    same = jp.solve("deep")
    assert same.apex_height_m == pytest.approx(plain.apex_height_m, abs=1e-9)
    assert same.iterations == plain.iterations
    stiff = jp.solve("deep", parameters={"stiffness": 3000.0})
    cold = JumpProblem(with_design(cfg_a, {"stiffness": 3000.0}), **COARSE).solve("deep")
    assert stiff.success and cold.success
    assert stiff.apex_height_m == pytest.approx(cold.apex_height_m, rel=1e-7)
    assert stiff.design["stiffness"] == 3000.0 and stiff.trajectory.robot.params.spring.stiffness == 3000.0


def test_the_design_section_is_checked(tmp_path, capsys):
    for free, expected in (({"robot.spring.stiffnes_N_per_mm": [0, 5]}, "expected a design quantity's key"),
                           ({"robot.spring.stiffness_N_per_mm": [5, 0]}, "lower <= upper"),
                           ({"robot.spring.stiffness_N_per_mm": [3, 5]}, "the nominal design is feasible")):
        p = quick_config(tmp_path, name="bad", design={"free": free})
        assert main(["design", str(p), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert expected in err and "design.free.robot.spring" in err and len(err.strip().splitlines()) == 1
    p = quick_config(tmp_path, base="model_b.yaml", name="no spring",
                     design={"free": {"robot.spring.stiffness_N_per_mm": [0, 5]}})
    assert main(["design", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "robot.spring is absent" in capsys.readouterr().err


@pytest.mark.slow
def test_the_codesign_jumps_at_least_as_high_and_its_config_solves_to_it(tmp_path):
    """The stiffness free under a spring-force limit: the nominal is a feasible point (so
    the co-design is at least as high), the limit holds the optimum, optimal_config.yaml re-solves
    to the co-design's height within verification.max_design_resolve_change_percent, and the jump
    passes its verification on the robot of the optimal design. (Not every co-designed plan does: at
    130 N on this coarse mesh its tracked flight touches a joint stop, 0.18 J, and the verification
    says so; measured.) The mesh is 60 + 30: at 40 + 20 the nominal plan's tracked apex misses the plan by
    just over tracking's 1 %, and the verdict (which now applies that check) says it is not verified; at
    60 + 30 the nominal and the co-design verify (measured at stop 27)."""
    p = quick_config(tmp_path, name="design", problem={"stance_intervals": 60, "flight_intervals": 30,
                                                       "guesses": ["deep"]},
                     design={"free": {"robot.spring.stiffness_N_per_mm": [0.0, 6.0]}, "max_spring_force_N": 140.0})
    cfg = load_config(p)
    assert set(free_bounds(cfg)) == {"stiffness"}
    out = tmp_path / "d"
    out.mkdir()
    s = design_into(out, cfg, progress=False)
    assert s["success"] and s["nominal_success"] and s["nominal_verified"]
    assert s["jump_height_m"] >= s["nominal_jump_height_m"] - 1e-9
    assert s["height_gain_m"] > 0.0
    assert "design.max_spring_force_N reached" in s["active_limits"]
    assert s["resolved_height_change_rel"] <= 0.002
    assert s["verified"], s["verification"]["failed_checks"]
    opt = load_config(out / "optimal_config.yaml")
    assert opt.robot.spring.stiffness == pytest.approx(s["optimal_design"]["robot.spring.stiffness_N_per_mm"] * 1e3)
    assert opt.design.free == {}
    assert s["jump_height_m"] <= s["height_bound_m"]
    assert (out / "nominal" / "summary.json").exists() and (out / "jump.png").exists()


@pytest.mark.slow
def test_sweep_writes_resumes_and_refuses_another_sweep(tmp_path, capsys):
    """A 3-point stiffness sweep (one build): sweep.csv, sweep.json and the figure; every point under the
    physical bound; a rerun solves nothing; another sweep into the folder needs --force."""
    p = quick_config(tmp_path, name="sweep", **QUICK)
    out = tmp_path / "s"
    args = ["sweep", str(p), "--set", "robot.spring.stiffness_N_per_mm=1:3:3", "--out", str(out), "--no-verify"]
    assert main(args) == 0
    rows = list(csv_rows(out / "sweep.csv"))
    assert [float(r["robot.spring.stiffness_N_per_mm"]) for r in rows] == [1.0, 2.0, 3.0]
    h = [float(r["jump_height_m"]) for r in rows]
    assert h[0] < h[1] < h[2]                      # a stiffer spring of the paper's kind lifts the jump
    assert all(float(r["jump_height_m"]) <= float(r["height_bound_m"]) for r in rows)
    assert [r["warm_start"] for r in rows] == ["guesses", "point 0", "point 1"]
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["finished"] and summary["bound_holds"] and not summary["rebuild_per_point"]
    assert (out / "sweep.png").exists() and (out / "resolved_config.yaml").exists()
    capsys.readouterr()
    assert main(args) == 0
    assert "3 finished before, 0 to solve" in capsys.readouterr().out
    (out / "points" / "2.json").unlink()                 # as if interrupted before the last point
    assert main(args) == 0
    assert "2 finished before, 1 to solve" in capsys.readouterr().out
    again = list(csv_rows(out / "sweep.csv"))
    assert again[2]["warm_start"] == "point 1 (file)"   # the finished neighbour's trajectory file
    # started from the file (the points' trajectory, not the optimum in memory): the same optimum to
    # within 0.1 % (measured 1.4e-4 on this coarse mesh: IPOPT ends a little elsewhere on a flat ridge)
    assert float(again[2]["jump_height_m"]) == pytest.approx(h[2], rel=1e-3)
    other = ["sweep", str(p), "--set", "robot.spring.stiffness_N_per_mm=1:2:2", "--out", str(out), "--no-verify"]
    assert main(other) == 2
    assert "--force" in capsys.readouterr().err


def test_sweep_input_errors_are_one_line(tmp_path, capsys):
    p = quick_config(tmp_path, name="sweep", **QUICK)
    for bad, expected in (("robot.spring.stiffness_N_per_mm=0:5", "KEY=START:STOP:N"),
                          ("robot.spring.stiffnes_N_per_mm=0:5:3", "does not exist"),
                          ("robot.spring.stiffness_N_per_mm=-1:5:3", "expected a number >= 0"),
                          ("name=0:1:2", "holds a number")):
        assert main(["sweep", str(p), "--set", bad, "--out", str(tmp_path / "x")]) == 2
        err = capsys.readouterr().err
        assert expected in err and len(err.strip().splitlines()) == 1


def csv_rows(path):
    import csv
    with open(path) as fh:
        yield from csv.DictReader(fh)


def test_design_quantities_round_trip_through_the_config(cfg_a):
    vals = nominal(cfg_a)
    assert set(vals) == set(SPRING_DESIGN) | {"gear_ratio"}
    other = with_design(cfg_a, {"stiffness": 1234.0, "gear_ratio": 7.0})
    assert other.robot.spring.stiffness == 1234.0 and other.robot.motor.gear_ratio == 7.0
    with pytest.raises(Exception, match="expected one of"):
        with_design(cfg_a, {"stifness": 1.0})


@pytest.mark.slow
def test_a_2d_sweep_of_a_non_design_key_in_two_processes(tmp_path):
    """A 2 x 2 grid over the stiffness and the friction coefficient (not a design quantity: a build per
    point) in two worker processes: every point solved once, a snake path (each piece warm-started
    within itself), the heat map written."""
    p = quick_config(tmp_path, name="sweep2", **QUICK)
    out = tmp_path / "s2"
    assert main(["sweep", str(p), "--set", "robot.spring.stiffness_N_per_mm=2:3:2", "--set",
                 "robot.friction_coefficient=0.8:1.0:2", "--workers", "2", "--out", str(out), "--no-verify"]) == 0
    rows = list(csv_rows(out / "sweep.csv"))
    assert [int(r["point"]) for r in rows] == [0, 1, 2, 3]
    got = [(float(r["robot.spring.stiffness_N_per_mm"]), float(r["robot.friction_coefficient"])) for r in rows]
    assert got == [(2.0, 0.8), (2.0, 1.0), (3.0, 1.0), (3.0, 0.8)]          # the snake
    assert all(r["success"] == "True" for r in rows)
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["rebuild_per_point"] and summary["finished"] and (out / "sweep.png").exists()
    by = {g: float(r["jump_height_m"]) for g, r in zip(got, rows)}
    assert by[(3.0, 1.0)] > by[(2.0, 1.0)]
