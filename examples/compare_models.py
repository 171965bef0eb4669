"""Model A (thigh spring) against Model B (no spring), written against the Python API.

Shows: Model A jumps higher than Model B, each optimum verified (open-loop replay, cone, envelope,
energy). On the way: loading the YAML configs, building the two-phase collocation NLP through the
API, solving it with IPOPT from structured guesses, and plotting the jumps side by side (the paper's
Figs 10-11). ``python examples/compare_models.py [--quick]``
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import matplotlib.pyplot as plt

from jumpopt import load_config
from jumpopt.check.verify import verify
from jumpopt.jump.problem import JumpProblem
from jumpopt.plots.jump import plot_comparison, plot_strips

ROOT = Path(__file__).resolve().parents[1]


def main(quick: bool = False, out: Path = ROOT / "results" / "examples") -> dict:
    """Returns {model name: {"apex_height_m", "verified", "replay_height_m"}}."""
    out.mkdir(parents=True, exist_ok=True)
    # quick: a coarser mesh, with the joint ranges held between the points too (the state interpolant
    # otherwise leaves them between the points, and the verification says so); at 40 + 20 Model B's
    # open-loop stance drifts 0.7 deg from its plan, past the 0.5 deg check
    mesh = {"stance_intervals": 60, "flight_intervals": 30} if quick else {}
    results, trajs, names = {}, [], []
    for name in ("model_a", "model_b"):
        cfg = load_config(ROOT / "configs" / f"{name}.yaml")
        if quick:
            cfg = dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, joint_ranges_between_points=True))
        problem = JumpProblem(cfg, **mesh)                  # the multi-phase NLP, built through the API
        sol = problem.solve("deep" if quick else "auto")    # IPOPT from the structured guess(es)
        check = verify(sol.trajectory, cfg)    # replay, resample, energy, tracked flight
        h = sol.apex_height_m
        print(f"{cfg.name}: {sol.status}, apex CoG {h * 1e3:.1f} mm, re-simulated "
              f"{check['resim_jump_height_m'] * 1e3:.1f} mm, verification "
              f"{'passed' if check.passed else 'FAILED: ' + ', '.join(check.failed_checks)}")
        results[cfg.name] = {"apex_height_m": h, "verified": check.passed,
                             "replay_height_m": check["resim_jump_height_m"]}
        trajs.append(sol.trajectory)
        names.append(cfg.name)
    ratio = results["Model A"]["apex_height_m"] / results["Model B"]["apex_height_m"]
    print(f"height ratio A/B = {ratio:.3f} (paper: 584/450 = 1.298)")
    for fn, fname in ((plot_strips, "compare_strips.png"), (plot_comparison, "compare_fig11.png")):
        fig, _ = fn(trajs, names)
        fig.savefig(out / fname, dpi=100)
        plt.close(fig)
    return results


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
