"""Model A (thigh spring) against Model B (no spring), written against the Python API.

Shows: loading the YAML configs, building the two-phase collocation NLP through the API, solving it
with IPOPT from structured guesses, verifying the optimum by re-simulation, and plotting the jumps
side by side (the paper's Figs 10-11). ``python examples/compare_models.py [--quick]``
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib.pyplot as plt

from jumpopt import load_config
from jumpopt.jump import JumpProblem
from jumpopt.plot_jump import plot_comparison, plot_strips
from jumpopt.verify import verify

ROOT = Path(__file__).resolve().parents[1]


def main(quick: bool = False, out: Path = ROOT / "results" / "examples") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    mesh = {"stance_intervals": 30, "flight_intervals": 15} if quick else {}
    heights, trajs, names = {}, [], []
    for name in ("model_a", "model_b"):
        cfg = load_config(ROOT / "configs" / f"{name}.yaml")
        problem = JumpProblem(cfg, **mesh)                  # the multi-phase NLP, built through the API
        sol = problem.solve("deep" if quick else "auto")    # IPOPT from the structured guess(es)
        check = verify(sol.trajectory)                      # open-loop re-simulation and checks
        h = sol.apex_height_m
        print(f"{cfg.name}: {sol.collocation.status}, apex CoG {h * 1e3:.1f} mm, re-simulated "
              f"{check['resim_jump_height_m'] * 1e3:.1f} mm")
        heights[cfg.name] = h
        trajs.append(sol.trajectory)
        names.append(cfg.name)
    print(f"height ratio A/B = {heights['Model A'] / heights['Model B']:.3f} (paper: 584/450 = 1.298)")
    for fn, fname in ((plot_strips, "compare_strips.png"), (plot_comparison, "compare_fig11.png")):
        fig, _ = fn(trajs, names)
        fig.savefig(out / fname, dpi=100)
        plt.close(fig)
    return heights


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
