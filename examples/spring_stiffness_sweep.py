"""Optimal jump height of Model A against the spring constant k (and the pretension).

Shows: how the optimal height moves with k, from one NLP whose stiffness is a parameter, each point
warm-started from its neighbour's optimum and reaching the same optimum a cold solve (a config with
that k, built afresh) finds; the paper's k = 2.1 N/mm is marked. A question
no existing tool answers out of the box: what does a stiffer or softer spring buy?
``python examples/spring_stiffness_sweep.py [--quick]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from jumpopt import load_config
from jumpopt.jump.problem import JumpProblem

ROOT = Path(__file__).resolve().parents[1]


def sweep(cfg, stiffnesses_N_per_mm, pretension_N=None, mesh=None, progress=True):
    """One NLP with the spring's stiffness (and pretension) as fixed parameters (CasADi's NLP
    parameter: no rebuild per point), each point warm-started from its neighbour's optimum. The
    command ``jumpopt sweep`` does the same from a config, resumable and in parallel."""
    jp = JumpProblem(cfg, design={"stiffness": None, "pretension": None}, **(mesh or {}))
    pre = cfg.robot.spring.pretension if pretension_N is None else pretension_N
    heights, prev = [], None
    for k in tqdm(stiffnesses_N_per_mm, desc="k sweep", disable=not progress):
        values = {"stiffness": k * 1e3, "pretension": pre}
        js = jp.solve(prev if prev is not None else "deep", parameters=values)   # warm start from the neighbour
        if not js.success and prev is not None:
            js = jp.solve("deep", parameters=values)
        heights.append(js.apex_height_m if js.success else np.nan)
        prev = js if js.success else prev
    return np.array(heights)


def main(quick: bool = False, out: Path = ROOT / "results" / "examples") -> np.ndarray:
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    ks = np.array([1.6, 2.1]) if quick else np.linspace(0.5, 4.0, 8)
    mesh = {"stance_intervals": 30, "flight_intervals": 15} if quick else {"stance_intervals": 60,
                                                                           "flight_intervals": 30}
    h = sweep(cfg, ks, mesh=mesh, progress=not quick)
    for k, hi in zip(ks, h):
        print(f"k = {k:.2f} N/mm: apex CoG {hi * 1e3:.1f} mm")
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(ks, 1e3 * h, "o-")
    ax.axvline(2.1, color="C3", ls="--", label="paper: k = 2.1 N/mm")
    ax.set(xlabel="spring constant k [N/mm]", ylabel="optimal jump height [mm]", title="Model A: height against k")
    ax.legend()
    fig.savefig(out / "spring_sweep.png", dpi=100)
    plt.close(fig)
    return h


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
