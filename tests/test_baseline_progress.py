"""Long work that looks hung (issue 30 §9): the shooting baseline shows progress inside its starts (simulations
done of starts x budget, the best height, an ETA) in a pool and in this process, its defaults end in about
ten minutes, and ``--budget`` reaches the paper's scale in one flag."""

from __future__ import annotations

import dataclasses
import json
import re
import tempfile
import time

import numpy as np
import pytest

from jumpopt.app.cli import main
from jumpopt.baseline import shooting
from jumpopt.config.schema import PAPER_SIMULATIONS_PER_START, PAPER_STARTS, Baseline, load_config
from jumpopt.workers import IN_PROCESS_MAX_TASKS, run_tasks

from .helpers import CONFIGS

MODEL_A = CONFIGS / "model_a.yaml"


def test_the_heartbeat_refreshes_the_bar_during_long_tasks_in_a_pool(capsys):
    """Tasks of 1.5 s each in a 2-process pool: the heartbeat is polled while none has finished, and its
    dict is the bar's postfix."""
    seen = []

    def heartbeat(results):
        seen.append(len(results))
        return {"beats": len(seen)}
    n = IN_PROCESS_MAX_TASKS + 1                  # more than that: a pool
    results, interrupted = run_tasks(time.sleep, [(1.5,)] * n, workers=2, progress="sleeping", heartbeat=heartbeat,
                                     heartbeat_seconds=0.2)
    assert results == [None] * n and not interrupted
    assert seen.count(0) >= 2, seen              # polled before any task finished
    err = capsys.readouterr().err
    assert re.search(r"0/5 .*beats=[1-9]", err), err[-600:]


def test_no_heartbeat_leaves_the_pool_as_it_was():
    results, interrupted = run_tasks(abs, [(-i,) for i in range(IN_PROCESS_MAX_TASKS + 1)], workers=2)
    assert sorted(results) == list(range(IN_PROCESS_MAX_TASKS + 1)) and not interrupted


class _FakeProblem:
    """A start that runs 6 "simulations" of 0.4 s each and reports them like ShootingProblem.local_solve."""

    should_stop = None

    def starts(self, n, seed):
        return np.zeros((n, 2)), ["sobol"] * n

    def local_solve(self, z0, progress=None):
        for k in range(1, 7):
            time.sleep(0.4)
            if progress is not None:
                progress(k, -0.300 - k / 1000, 0.300 + k / 1000)
        return {"z": [0.0, 0.0], "objective": -0.306, "status": "apex", "jump_height_m": 0.306,
                "simulations": 6, "stop_reason": "budget"}


def test_an_in_process_start_shows_its_progress(tmp_path, monkeypatch, capsys):
    """Two starts in this process (a fake problem): while the first runs, the bar shows its simulations of
    2 x 12, its best height and an ETA; the heartbeat folder is removed afterwards."""
    monkeypatch.setattr(shooting, "shooting_problem", lambda cfg: _FakeProblem())
    monkeypatch.setattr(shooting, "HEARTBEAT_SECONDS", 0.0)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    cfg = load_config(MODEL_A)
    cfg = dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, max_simulations_per_start=12))
    results, interrupted = shooting.multistart(cfg, 2, 1, 0, progress=True)
    assert [r["start"] for r in results] == [0, 1] and not interrupted
    err = capsys.readouterr().err
    inside = [line for line in re.split(r"[\r\n]", err) if re.search(r"\b0/2 .*sims=[1-5]/24", line)]
    assert inside, err[-800:]
    assert re.search(r"height=30[1-5] mm", inside[-1]) and re.search(r"eta=\d+:\d\d", inside[-1]), inside[-1]
    assert "sims=12/24" in err                     # both finished
    assert list(tmp_path.glob("jumpopt-starts-*")) == []


def test_a_real_start_writes_its_heartbeat(tmp_path):
    """run_start with a 2-simulation budget on model_a (the exact gradient), from its fourth start (a Sobol
    point whose trials enter no joint stop: one run per evaluation, measured 0.2 s each): its heartbeat file
    holds the simulations done and the best trial."""
    cfg = load_config(MODEL_A)
    cfg = dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, max_simulations_per_start=2))
    z0, origins = shooting.shooting_problem(cfg).starts(4, 0)
    out = shooting.run_start(cfg, 0, z0[3], origins[3], heartbeat_dir=str(tmp_path))
    beat = json.loads((tmp_path / "0.json").read_text())
    assert 1 <= beat["simulations"] <= out["simulations"] and np.isfinite(beat["objective"])
    watch = shooting.StartsProgress(1, 2, str(tmp_path))
    shown = watch.postfix([])
    assert shown["sims"] == f"{beat['simulations']}/2" and shown["eta"] != "?"
    assert watch.postfix([out])["sims"] == f"{out['simulations']}/2"


@pytest.mark.parametrize("value", ["0", "x"])
def test_a_bad_budget_is_one_line_exit_2(tmp_path, capsys, value):
    status = main(["baseline", str(MODEL_A), "--budget", value, "--out", str(tmp_path / "bl")])
    lines = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(lines) == 1 and f"--budget = {value if value == '0' else repr(value)}" in lines[0]
    assert not (tmp_path / "bl").exists()


def test_help_states_the_quick_defaults_and_the_papers_scale(capsys):
    with pytest.raises(SystemExit) as e:
        main(["baseline", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert e.value.code == 0
    assert f"baseline.starts = {Baseline.starts}" in text and f"the paper's scale: {PAPER_STARTS}" in text
    assert f"baseline.max_simulations_per_start = {Baseline.max_simulations_per_start}" in text
    assert f"the paper's scale: {PAPER_SIMULATIONS_PER_START}" in text and "--budget N" in text
    assert (Baseline.starts, Baseline.max_simulations_per_start, PAPER_STARTS, PAPER_SIMULATIONS_PER_START) == (
        8, 100, 100_000, 3000)
