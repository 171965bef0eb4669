"""Are finite differences of the shooting objective a gradient? The spread of forward differences
along a random direction, at RK45/DOP853 tolerances and steps, on two starts of Model A that jump
(issue 14; docs/shooting.md).

Each row: the objective of eq. (46) at 11 points 0, h, ..., 10 h along a unit direction; "slope" the
difference quotient over 10 h, "spread" the standard deviation of the 10 one-step quotients relative
to it (a gradient worth the name has a spread of a few per cent at most).

Run: python benchmarks/fd_noise.py
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from jumpopt import load_config
from jumpopt.baseline.shooting import ShootingProblem, sobol_starts
from jumpopt.sim.simulator import Simulator

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    prob = ShootingProblem(cfg)
    apex = []
    for z in sobol_starts(prob.dimension, 1024, 0, prob.tau_max):      # the first two starts that jump
        if prob.trial(z).status == "apex":
            apex.append(z)
            if len(apex) == 2:
                break
    if not apex:
        raise SystemExit("no start of 1024 jumps")
    rng = np.random.default_rng(1)
    print("| rtol = atol | method | step h [Nm] | ms per simulation | slope | spread |")
    print("|---|---|---|---|---|---|")
    for rtol, method in [(1e-3, "RK45"), (1e-5, "RK45"), (1e-6, "RK45"), (1e-7, "DOP853"), (1e-8, "DOP853")]:
        prob.sim = Simulator(prob.robot, rtol=rtol, atol=rtol, method=method, saturating=True, max_rhs=10 ** 6,
                             slip_force_min=cfg.baseline.slip_force_min)
        for z0 in apex:
            d = rng.standard_normal(len(z0))
            d /= np.linalg.norm(d)
            for h in (1e-2, 1e-3, 1e-4):
                t = time.perf_counter()
                vals = np.array([prob.trial(z0 + e * d).objective for e in np.linspace(0, 10 * h, 11)])
                dt = (time.perf_counter() - t) / 11
                slope = (vals[-1] - vals[0]) / (10 * h)
                spread = np.std(np.diff(vals) / h) / abs(slope)
                print(f"| {rtol:g} | {method} | {h:g} | {dt * 1e3:.0f} | {slope:.4g} | {100 * spread:.2f} % |",
                      flush=True)


if __name__ == "__main__":
    main()
