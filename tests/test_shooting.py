"""The B-spline single-shooting baseline (eqs 35-38) and its multistart."""

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.baseline.shooting import ShootingProblem, multistart, run_start, sobol_starts
from jumpopt.baseline.splines import TorqueSpline, basis_matrix, open_uniform_knots

from .helpers import quick_config


def test_knot_vector_eq38():
    k = open_uniform_knots(3, 13)
    assert len(k) == 13 + 3 + 2
    assert np.all(k[:4] == 0) and np.all(k[-4:] == 1)
    assert np.allclose(np.diff(k[3:14]), 1 / 10)


def test_partition_of_unity_and_end_points():
    s = np.linspace(0, 1, 501)
    B = basis_matrix(3, 13, s)
    assert np.allclose(B.sum(axis=1), 1.0)
    assert np.all(B >= -1e-15)
    rng = np.random.default_rng(0)
    P = rng.uniform(-2.64, 2.64, size=(2, 14))
    sp = TorqueSpline(P, 3, 0.6)
    assert np.allclose(sp(0.0), P[:, 0]) and np.allclose(sp(0.6), P[:, -1])      # p_0 and p_N
    vals = np.array([sp(t) for t in np.linspace(0, 0.6, 301)])
    assert np.all(vals <= P.max(axis=1) + 1e-12) and np.all(vals >= P.min(axis=1) - 1e-12)   # convex hull


def test_spline_equals_basis_sum():
    rng = np.random.default_rng(1)
    P = rng.normal(size=(2, 14))
    sp = TorqueSpline(P, 3, 0.6)
    s = np.linspace(0, 0.999, 50)
    B = basis_matrix(3, 13, s)
    assert np.allclose(np.array([sp(0.6 * x) for x in s]), B @ P.T)


@pytest.fixture(scope="module")
def small_cfg(tmp_path_factory):
    p = quick_config(tmp_path_factory.mktemp("cfg"), baseline={"max_simulations_per_start": 12, "starts": 4,
                                                               "workers": 1})
    return load_config(p), p


def test_fixed_points_and_holding_start(small_cfg):
    cfg, _ = small_cfg
    prob = ShootingProblem(cfg)
    assert prob.dimension == 2 * (14 - 6)
    P = prob.control_points(np.zeros(prob.dimension))
    assert np.allclose(P[:, 0], prob.hold) and np.allclose(P[:, :3], prob.hold[:, None])
    assert np.allclose(P[:, -3:], 0.0)
    # holding torques keep the robot at rest at t = 0
    ddq, _ = prob.robot.forward_dynamics(prob.q0, np.zeros(5), prob.spline(np.zeros(prob.dimension))(0.0), "stance")
    assert np.abs(ddq).max() < 1e-8


def test_determinism_under_seed(small_cfg):
    cfg, _ = small_cfg
    a = sobol_starts(16, 8, 3, 2.64)
    b = sobol_starts(16, 8, 3, 2.64)
    assert np.array_equal(a, b) and not np.array_equal(a, sobol_starts(16, 8, 4, 2.64))
    r1 = run_start(cfg, 0, a[0])
    r2 = run_start(cfg, 0, a[0])
    assert r1["objective"] == r2["objective"] and r1["z"] == r2["z"]


def test_slip_is_a_failed_trial(small_cfg):
    cfg, _ = small_cfg
    prob = ShootingProblem(cfg)
    z = np.concatenate([np.full(prob.points.n_free, prob.tau_max), np.full(prob.points.n_free, -prob.tau_max)])
    res, _ = prob.simulate(z)          # full hip flexion with full knee extension: the toe slides
    assert res.status == "slip"       # (where the event is located is tested in test_dynamics)
    tr = prob.trial(z)
    assert tr.status == "slip" and tr.height is None
    # a failed trial scores worse than the worst possible jump (h = 0, beta = 90 deg scores w1 + w2 = 1)
    assert tr.objective > 1.0


@pytest.mark.slow
def test_dask_local_cluster(small_cfg):
    distributed = pytest.importorskip("dask.distributed")
    cfg, _ = small_cfg
    # one start, a budget of 4 simulations (its first evaluation may take 33, the differences fallback
    # of a trial in a joint stop): the same start on the cluster and here, not an optimum
    cfg = dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, max_simulations_per_start=4))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as lc, \
            distributed.Client(lc) as client:
        res, interrupted = multistart(cfg, 1, 1, 0, scheduler=client, progress=False)
    local, _ = multistart(cfg, 1, 1, 0, progress=False)
    assert not interrupted and len(res) == 1
    assert [r["objective"] for r in res] == [r["objective"] for r in local]


@pytest.mark.slow
def test_interrupt_keeps_finished_starts(tmp_path):
    cfg = quick_config(tmp_path, baseline={"max_simulations_per_start": 8, "starts": 200, "workers": 1})
    out = tmp_path / "bl"
    proc = subprocess.Popen([sys.executable, "-m", "jumpopt", "baseline", str(cfg), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen, log = [], []

    def read():                       # the progress bar (stderr) tells when starts have finished
        buf = ""
        while True:
            ch = proc.stderr.read(1)
            if not ch:
                return
            buf += ch
            log[:] = [buf[-1000:]]
            if re.search(r"\b([3-9]|\d\d+)/200", buf[-200:]):
                seen.append(True)
    th = threading.Thread(target=read, daemon=True)
    th.start()
    t0 = time.time()
    while not seen and time.time() - t0 < 120 and proc.poll() is None:
        time.sleep(0.1)
    assert seen, "no start finished within 120 s"
    os.kill(proc.pid, signal.SIGINT)
    proc.wait(timeout=120)
    assert proc.returncode == 130, (log[0] if log else "") + proc.stdout.read()[-1000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["interrupted"] is True and 0 < s["finished_starts"] < 200
    rows = (out / "starts.csv").read_text().strip().splitlines()
    assert len(rows) == s["finished_starts"] + 1
