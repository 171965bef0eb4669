"""Reliability through the command line (subprocess): a wrong answer is never a success, Ctrl-C
stops, a result folder holds one result, YAML as people write it, the shooting baseline's successes,
and the small things (help, version, --refine, messages, the GIF)."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from .helpers import CONFIGS, quick_config
from .helpers import group_alive as _group_alive

CLI = [sys.executable, "-m", "jumpopt"]


def jumpopt(*args, timeout=600, **kw):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw)


# ------------------------------------------------------------------------------------------------
# 1. a nonsense optimum is not a success
# ------------------------------------------------------------------------------------------------

COARSE20 = {"problem": {"stance_intervals": 20, "flight_intervals": 10}}


@pytest.mark.slow
def test_a_solve_that_fails_verification_exits_3_and_says_which_check(tmp_path):
    """20 + 10 intervals: IPOPT converges (its medium guess to a 1.8 m 'jump' the scheme's error
    makes possible), the verification does not pass it."""
    cfg = quick_config(tmp_path, name="coarse", **COARSE20)
    out = tmp_path / "out"
    r = jumpopt("solve", cfg, "--out", out)
    assert r.returncode == 3, r.stdout[-1500:] + r.stderr[-500:]
    s = json.loads((out / "summary.json").read_text())
    v = s["verification"]
    assert s["success"] is True and s["verified"] is False and v["passed"] is False
    assert s["outcome"] == "verification failed"
    assert v["failed_checks"] and set(v["failed_checks"]) <= set(v["checks"])
    assert all(not v["checks"][c]["passed"] for c in v["failed_checks"])
    assert "verification FAILED" in r.stdout and "--refine" in r.stdout       # the mesh warning
    assert "failed its verification" in r.stderr and r.stderr.count("\n") == 1


@pytest.mark.slow
def test_compare_does_not_count_an_unverified_optimum(tmp_path):
    a = quick_config(tmp_path, name="Model A", problem={**COARSE20["problem"], "guesses": ["medium"]})
    out = tmp_path / "cmp"
    r = jumpopt("compare", a, "--out", out, "--track-trials", 0, "--body-band-deg", 0)
    assert r.returncode == 3, r.stdout[-1500:] + r.stderr[-800:]
    res = json.loads((out / "comparison.json").read_text())
    assert res["ok"] is False and res["models"][0]["verified"] is False
    md = (out / "comparison.md").read_text()
    assert "not verified" in md and "FAILED" in md and "Model A" in r.stderr


# ------------------------------------------------------------------------------------------------
# 2. Ctrl-C
# ------------------------------------------------------------------------------------------------

def _interrupt(args, wait_for: str, delay: float, tmp_path):
    """Start the CLI in its own process group, wait for ``wait_for`` in its output, then send SIGINT to
    the group as a terminal does. Returns (returncode, seconds to exit, output, pgid)."""
    log = tmp_path / "log.txt"
    with open(log, "w") as fh:
        proc = subprocess.Popen([*CLI, *map(str, args)], stdout=fh, stderr=subprocess.STDOUT, text=True,
                                start_new_session=True)
    t0 = time.time()
    while wait_for not in log.read_text() and time.time() - t0 < 180 and proc.poll() is None:
        time.sleep(0.1)
    assert wait_for in log.read_text(), log.read_text()[-2000:]
    time.sleep(delay)
    assert proc.poll() is None, "finished before the interrupt: " + log.read_text()[-1000:]
    t1 = time.time()
    os.killpg(proc.pid, signal.SIGINT)
    try:
        rc = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    took = time.time() - t1
    for _ in range(50):                        # workers get a moment to be reaped
        if not _group_alive(proc.pid):
            break
        time.sleep(0.1)
    return rc, took, log.read_text(), proc.pid


@pytest.mark.slow
def test_ctrl_c_stops_solve(tmp_path):
    out = tmp_path / "out"
    rc, took, text, pgid = _interrupt(["solve", CONFIGS / "model_a.yaml", "--out", out], "guesses", 3.0, tmp_path)
    assert rc == 130 and took < 10, (rc, took, text[-1500:])
    assert not _group_alive(pgid)
    assert not out.exists()                    # nothing of the run kept, no failed-solve summary
    assert "Traceback" not in text and "interrupted" in text
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == [], list(tmp_path.iterdir())


@pytest.mark.slow
def test_ctrl_c_stops_compare_and_keeps_the_earlier_result(tmp_path):
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "comparison.json").write_text('{"earlier": true}')
    rc, took, text, pgid = _interrupt(["compare", CONFIGS / "model_a.yaml", CONFIGS / "model_b.yaml", "--out", out,
                                       "--force"], "guesses", 3.0, tmp_path)
    assert rc == 130 and took < 10, (rc, took, text[-1500:])
    assert not _group_alive(pgid)
    assert sorted(p.name for p in out.iterdir()) == ["comparison.json"]
    assert json.loads((out / "comparison.json").read_text()) == {"earlier": True}
    assert "Traceback" not in text


@pytest.mark.slow
def test_ctrl_c_stops_baseline_and_its_workers(tmp_path):
    cfg = quick_config(tmp_path, baseline={"max_simulations_per_start": 60, "starts": 40, "workers": 2})
    out = tmp_path / "bl"
    rc, took, text, pgid = _interrupt(["baseline", cfg, "--out", out], "shooting starts", 4.0, tmp_path)
    assert rc == 130 and took < 10, (rc, took, text[-1500:])
    assert not _group_alive(pgid), "a worker outlived the command"
    assert "Traceback" not in text
    if out.exists():                            # the finished starts, marked interrupted
        s = json.loads((out / "summary.json").read_text())
        assert s["interrupted"] is True and s["status"] in ("interrupted",)


# ------------------------------------------------------------------------------------------------
# 3. a result folder holds one result
# ------------------------------------------------------------------------------------------------

def test_statics_refuses_a_solve_folder_and_force_replaces_it_whole(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / "resolved_config.yaml").write_text("name: Model B\n")
    r = jumpopt("statics", CONFIGS / "model_a.yaml", "--out", out)
    assert r.returncode == 2 and "--force" in r.stderr
    assert (out / "resolved_config.yaml").read_text() == "name: Model B\n"
    r = jumpopt("statics", CONFIGS / "model_a.yaml", "--out", out, "--force")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["resolved_config.yaml", "statics.json", "statics.png"]


@pytest.mark.slow
def test_a_second_writer_to_the_same_folder_is_refused(tmp_path):
    out = tmp_path / "out"
    log = tmp_path / "first.txt"
    with open(log, "w") as fh:
        first = subprocess.Popen([*CLI, "solve", str(CONFIGS / "model_a.yaml"), "--out", str(out)], stdout=fh,
                                 stderr=subprocess.STDOUT, start_new_session=True)
    try:
        t0 = time.time()
        while "guesses" not in log.read_text() and time.time() - t0 < 120:
            time.sleep(0.1)
        r = jumpopt("solve", CONFIGS / "model_a.yaml", "--out", out, "--force", timeout=120)
        assert r.returncode == 2 and "another jumpopt run" in r.stderr, r.stderr
    finally:
        os.killpg(first.pid, signal.SIGINT)
        first.wait(timeout=30)


def test_compare_refuses_two_configs_of_one_name(tmp_path):
    a = quick_config(tmp_path, name="Same")
    sub = tmp_path / "b"
    sub.mkdir()
    b = quick_config(sub, "model_b.yaml", name="Same")
    r = jumpopt("compare", a, b, "--out", tmp_path / "cmp")
    assert r.returncode == 2 and "name = 'Same'" in r.stderr and not (tmp_path / "cmp").exists()


@pytest.mark.slow
def test_baseline_force_without_a_success_leaves_no_stale_files(tmp_path):
    out = tmp_path / "bl"
    out.mkdir()
    for f in ("summary.json", "jump.png", "trajectory.csv", "starts.csv"):
        (out / f).write_text("earlier")
    cfg = quick_config(tmp_path, baseline={"max_simulations_per_start": 2, "workers": 1,
                                           "min_toe_clearance_mm": 1000})       # no trial can succeed
    r = jumpopt("baseline", cfg, "--out", out, "--force", "--starts", 1)
    assert r.returncode == 1, r.stderr[-500:]
    assert sorted(p.name for p in out.iterdir()) == ["resolved_config.yaml", "starts.csv", "summary.json"]
    assert json.loads((out / "summary.json").read_text())["success"] is False


def test_a_failed_run_leaves_no_empty_folder(tmp_path):
    bad = tmp_path / "garbage.csv"
    bad.write_text("not a trajectory\n")
    out = tmp_path / "new" / "out"
    r = jumpopt("solve", CONFIGS / "model_a.yaml", "--out", out, "--warm-start", bad)
    assert r.returncode == 2 and not out.exists()
    assert [p.name for p in (tmp_path / "new").iterdir()] == []


# ------------------------------------------------------------------------------------------------
# 5. the YAML a person writes
# ------------------------------------------------------------------------------------------------

def test_yaml_12_numbers_are_numbers(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text(f"extends: {CONFIGS / 'model_a.yaml'}\nsolver:\n  ipopt: {{tol: 1e-6, acceptable_tol: 1E-4}}\n"
                 "robot: {spring: {stiffness_N_per_mm: 21e-1}}\n")
    from jumpopt import load_config
    cfg = load_config(p)
    assert cfg.solver.ipopt["tol"] == 1e-6 and cfg.solver.ipopt["acceptable_tol"] == 1e-4
    assert cfg.robot.spring.stiffness == pytest.approx(2100.0)
    r = jumpopt("statics", p, "--out", tmp_path / "st")
    assert r.returncode == 0, r.stderr


# ------------------------------------------------------------------------------------------------
# 6. the shooting baseline's successes
# ------------------------------------------------------------------------------------------------

@pytest.mark.slow
def test_baseline_counts_only_real_jumps_and_keeps_its_budget(tmp_path):
    """Deterministic (seed 0; the two starts are the config's guesses, medium and deep): both use up the
    40-simulation budget and jump (measured: 309 and 326 mm, toe 84 and 122 mm, 66 simulations each);
    the summary counts the starts whose apex clears the toe by 10 mm, names the best of them (deep), and
    its jump is that start's control points replayed; exit 0."""
    out = tmp_path / "bl"
    budget = 40
    cfg = quick_config(tmp_path, baseline={"max_simulations_per_start": budget})
    r = jumpopt("baseline", cfg, "--starts", 2, "--out", out)
    assert r.returncode == 0, r.stderr[-800:]
    import csv
    rows = list(csv.DictReader(open(out / "starts.csv")))
    assert [(row["start"], row["origin"], row["status"], row["stop_reason"]) for row in rows] == [
        ("0", "guess medium", "apex", "budget"), ("1", "guess deep", "apex", "budget")]
    # no evaluation starts past the budget; one evaluation is at most 1 + 2 x 16 runs (the differences
    # fallback of a trial that enters a joint stop, jumpopt.baseline.exact_gradient)
    sims = [int(row["simulations"]) for row in rows]
    assert all(budget <= n <= budget + 32 for n in sims), sims
    assert all(f"budget ({budget}) used up" in row["optimizer_message"] for row in rows)
    heights, clearances = ([float(row[k]) for row in rows] for k in ("jump_height_m", "toe_clearance_m"))
    assert heights == pytest.approx([0.309, 0.326], abs=3e-3) and clearances == pytest.approx([0.084, 0.122], abs=5e-3)
    s = json.loads((out / "summary.json").read_text())
    real = [row for row in rows if row["status"] == "apex" and float(row["toe_clearance_m"]) >= 0.010]
    best = min(real, key=lambda row: float(row["objective"]))
    assert s["success"] is True and s["status"] == "ok" and s["successful_starts"] == len(real) == 2
    assert s["simulations"] == sum(sims) and s["stop_reasons"] == {"converged": 0, "budget": 2, "line search": 0,
                                                                    "abnormal": 0}
    assert s["best_start"] == int(best["start"]) == 1 and s["best_starts_whose_replay_did_not_jump"] == []
    # the summary's jump is the best start replayed by the event-driven simulator (CVODES's trial: 3e-5 m off)
    assert s["jump_height_m"] == pytest.approx(float(best["jump_height_m"]), abs=2e-4)
    assert s["toe_clearance_m"] == pytest.approx(float(best["toe_clearance_m"]), abs=2e-4)
    assert s["com_rise_m"] > 0.1 and (out / "trajectory.csv").is_file()


# ------------------------------------------------------------------------------------------------
# 7. small things
# ------------------------------------------------------------------------------------------------

def test_help_lists_defaults_and_has_no_markup():
    for cmd in ("solve", "baseline", "compare", "statics"):
        r = jumpopt(cmd, "--help")
        assert r.returncode == 0 and "``" not in r.stdout
        assert "--out DIR" in r.stdout and "default" in r.stdout and "--force" in r.stdout
    r = jumpopt("--help")
    assert "``" not in r.stdout and "Exit status" in r.stdout and "130" in r.stdout
    assert "--starts N" in jumpopt("baseline", "--help").stdout


def test_version():
    from jumpopt import __version__
    r = jumpopt("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"jumpopt {__version__}"


@pytest.mark.slow
def test_refine_prints_the_refined_result(tmp_path):
    cfg = quick_config(tmp_path, problem={"stance_intervals": 20, "flight_intervals": 10, "guesses": ["deep"]})
    r = jumpopt("solve", cfg, "--out", tmp_path / "o", "--refine")
    assert "refined mesh 40+20" in r.stdout, r.stdout[-1500:]
    v = json.loads((tmp_path / "o" / "summary.json").read_text())["verification"]
    assert "refined_height_change" in v["checks"] and v["refined_stance_intervals"] == 40


def test_extends_cycle_names_the_file_that_closes_it(tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text("extends: b.yaml\nname: a\n")
    b.write_text("extends: a.yaml\nname: b\n")
    r = jumpopt("statics", a)
    assert r.returncode == 2
    assert f"{b}: extends = '{a}'" in r.stderr and "a.yaml -> b.yaml -> a.yaml" in r.stderr


def test_animation_has_axis_labels_and_says_its_speed(cfg_a):
    import matplotlib
    matplotlib.use("Agg")
    from jumpopt import Robot
    from jumpopt.baseline.shooting import ShootingProblem
    from jumpopt.plots.jump import animation_frames
    prob = ShootingProblem(cfg_a)
    traj = prob.trajectory([0.0] * prob.dimension)
    assert isinstance(traj.robot, Robot)
    fig, ax, draw, frames = animation_frames([traj], ["A"], fps=10, slow=4.0)
    draw(0)
    assert ax.get_xlabel().startswith("x [m]") and ax.get_ylabel().startswith("height z [m]")
    assert "4x slower than real time" in ax.get_title()
