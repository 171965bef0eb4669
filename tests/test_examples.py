"""Every example runs in its quick mode and shows what its docstring says it shows."""

import re
from pathlib import Path

import numpy as np
import pytest

from .helpers import EXAMPLES
from .helpers import load_example as _load


def test_every_example_is_run_by_a_test_here():
    """Each example's own test below runs it in its quick mode and checks what it prints and writes."""
    here = Path(__file__).read_text()
    names = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    assert len(names) >= 6 and [n for n in names if f'_load("{n}")' not in here] == []


def test_static_power_example(tmp_path, capsys):
    """Prints the spring's largest power reduction and where (paper: 48 %, eq. (25)'s bound 50 %), and
    the leg-weight case past that bound; writes static_power.png."""
    r = _load("static_power").main(quick=True, out=tmp_path)
    out = capsys.readouterr().out
    m = re.fullmatch(r"max reduction (\d+\.\d) % at knee (\d+) deg \(paper: 48 %\); with the leg links' own weight: "
                     r"(\d+\.\d) %\n", out)
    assert m, out
    assert 45.0 <= float(m[1]) <= 50.0 < float(m[3])       # the bound holds; with the leg's weight it breaks
    assert float(m[1]) == pytest.approx(100 * r["max_reduction"], abs=0.05)
    assert float(m[3]) == pytest.approx(100 * r["leg_weight_max_reduction"], abs=0.05)
    assert int(m[2]) == round(r["max_reduction_knee_deg"]) and 39 <= int(m[2]) <= 129
    assert r["min_reduction"] > 0                         # lower power at every posture
    assert 0.45 <= r["max_reduction"] < 0.5               # within eq. (25)'s bound; paper 48 %
    assert r["leg_weight_max_reduction"] > 0.5            # the bound needs the paper's statics
    assert (tmp_path / "static_power.png").stat().st_size > 10_000


@pytest.mark.slow
def test_compare_models_example(tmp_path):
    r = _load("compare_models").main(quick=True, out=tmp_path)
    a, b = r["Model A"], r["Model B"]
    assert a["apex_height_m"] > b["apex_height_m"] > 0.3
    assert a["verified"] and b["verified"]
    assert (tmp_path / "compare_strips.png").exists()


@pytest.mark.slow
def test_shooting_vs_collocation_example(capsys):
    """The quick mode is deterministic (seed 0, the config's guesses as the two starts, 10 simulations
    each): the shooting's best start jumps (guess deep, 326 mm, objective 0.552, measured); the same
    B-spline class solved exactly by collocation does at least as well (0.544), free torques far better
    (0.332, 586 mm), and each objective is what it prints."""
    r = _load("shooting_vs_collocation").main(quick=True)
    out = capsys.readouterr().out
    coll, shoot, bs = r["collocation"], r["shooting"], r["bspline_collocation"]
    assert shoot is not None and shoot["status"] == "apex" and shoot["origin"] == "guess deep"
    assert shoot["toe_clearance_m"] >= 0.010 and shoot["simulations"] <= 10 + 2 * 16
    assert shoot["objective"] == pytest.approx(0.552, abs=0.005) and shoot["jump_height_m"] == pytest.approx(0.326,
                                                                                                            abs=0.005)
    assert coll["objective"] <= bs["objective"] <= shoot["objective"]      # free torques > the class > 10 steps of it
    assert f"best objective {shoot['objective']:.4f}, height {shoot['jump_height_m'] * 1e3:.1f} mm" in out
    assert f"B-spline class by collocation: objective {bs['objective']:.4f}" in out
    assert f"free torques by collocation: objective {coll['objective']:.4f}" in out
    assert r["bspline_collocation"]["jump_height_m"] <= coll["jump_height_m"] * (1 + 1e-6)
    assert r["collocation_replay_status"] == "apex"
    assert r["collocation_replay_height_m"] == pytest.approx(coll["jump_height_m"], rel=0.02)


@pytest.mark.slow
def test_spring_sweep_example(tmp_path):
    """The chained warm starts of one parametric NLP reach the optimum a cold solve of the config
    (built afresh, no parameters) finds at the paper's k."""
    mod = _load("spring_stiffness_sweep")
    h = mod.main(quick=True, out=tmp_path)
    assert len(h) == 2 and np.all(np.isfinite(h)) and (tmp_path / "spring_sweep.png").exists()
    from jumpopt import load_config
    from jumpopt.jump.problem import JumpProblem
    cfg = load_config(mod.ROOT / "configs" / "model_a.yaml")
    cold = JumpProblem(cfg, stance_intervals=30, flight_intervals=15).solve("deep")
    assert h[1] == pytest.approx(cold.apex_height_m, rel=5e-3)


@pytest.mark.slow
def test_readme_api_tour_runs(capsys):
    """The README's Python blocks run as written, and say what they claim."""
    import re
    readme = (EXAMPLES.parent / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(blocks) == 2
    ns = {}
    exec(compile(blocks[0], "README block 1", "exec"), ns)
    assert ns["sol"].success and ns["check"].passed and ns["theta1"].shape == ns["sol"].times().shape
    assert ns["tracked"]["nominal"]["passed"] and ns["tracked"]["trials"]["finished"] == 4
    ns = {}
    exec(compile(blocks[1], "README block 2", "exec"), ns)
    assert ns["sol"].phases[0].T == pytest.approx(2.05, rel=2e-3)


@pytest.mark.slow
def test_tracking_under_mismatch_example(tmp_path):
    r = _load("tracking_under_mismatch").main(quick=True, out=tmp_path)
    d, m = r["1 N margin (default)"], r["10 N margin"]
    assert d["nominal_height_m"] == pytest.approx(d["plan_height_m"], rel=0.02)
    assert d["failures"]["early_liftoff"] > 0 and m["failures"]["early_liftoff"] == 0
    assert m["success_rate"] > d["success_rate"]
    assert m["plan_height_m"] < d["plan_height_m"]
    assert (tmp_path / "tracking_heights_10N.png").exists()


def test_classic_problems_example(tmp_path, capsys):
    """Bryson-Denham and the minimum-time double integrator against their closed forms; the state
    constraint holds, the control is bang-bang with its switch near t = 1 (with Hermite-Simpson's
    linear controls the switch is a ramp over one interval, T within 5e-3 at N = 20), and each
    solution's controls replay onto the end state it reports; the Goddard rocket reaches the COPS
    altitude and its default controls, replayed, give the objective it reports within 1e-6."""
    r = _load("classic_problems").main(quick=True, out=tmp_path)
    printed = re.findall(r"^(\w+): (\w+) = ([\d.]+) \(reference ([\d.]+), error [\d.e+-]+\), replayed end state off by "
                         r"([\d.e+-]+), objective by ([\d.e+-]+), \d+ iterations$", capsys.readouterr().out, re.M)
    assert [(n, sym, float(ref)) for n, sym, _, ref, *_ in printed] == [
        ("bryson_denham", "J", 4.0), ("minimum_time", "T", 2.0), ("goddard", "h_f", 1.01283)]
    for (_, _, v, ref, end, obj), tol in zip(printed, (1e-3, 5e-3, 2e-5)):
        assert abs(float(v) - float(ref)) < tol and float(end) < 1e-6 and float(obj) < 1e-6
    bd, mt, gd = r["bryson_denham"], r["minimum_time"], r["goddard"]
    assert bd["success"] and mt["success"] and gd["success"]
    assert gd["error"] < 2e-5 and gd["replay_objective_error"] < 1e-6 and gd["replay_end_state_error"] < 1e-6
    assert bd["error"] < 1e-3 and bd["x_max"] <= 1 / 9 + 1e-8 and bd["replay_end_state_error"] < 1e-8
    assert mt["error"] < 5e-3 and mt["replay_end_state_error"] < 1e-8
    t, u = mt["t"], mt["u"]
    assert np.all(u[t < 0.9] > 1 - 1e-6) and np.all(u[t > 1.15] < -1 + 1e-6)
    assert (tmp_path / "classic_problems.png").stat().st_size > 10_000
