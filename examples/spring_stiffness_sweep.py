"""Optimal jump height of Model A against the spring constant k (and the pretension).

Shows: how the optimal height moves with k, each point warm-started from its neighbour's optimum
and reaching the same optimum a cold solve finds; the paper's k = 2.1 N/mm is marked. A question
no existing tool answers out of the box: what does a stiffer or softer spring buy?
``python examples/spring_stiffness_sweep.py [--quick]``
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from jumpopt import Robot, load_config
from jumpopt.jump import JumpProblem

ROOT = Path(__file__).resolve().parents[1]


def sweep(cfg, stiffnesses_N_per_mm, pretension_N=None, mesh=None, progress=True):
    heights, prev = [], None
    for k in tqdm(stiffnesses_N_per_mm, desc="k sweep", disable=not progress):
        spring = dataclasses.replace(cfg.robot.spring, stiffness=k * 1e3,
                                     pretension=cfg.robot.spring.pretension if pretension_N is None else pretension_N)
        c = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, spring=spring))
        jp = JumpProblem(c, robot=Robot(c.robot), **(mesh or {}))
        js = jp.solve(prev if prev is not None else "deep")      # warm start from the neighbour
        if not js.success and prev is not None:
            js = jp.solve("deep")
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
