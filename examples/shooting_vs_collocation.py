"""The paper's B-spline torques, by single shooting and by collocation, against free torques, on
Model A, same metrics.

Shows: (1) the shooting multistart (eqs 35-38, the saturating actuator, L-BFGS-B with the exact
gradient of jumpopt.baseline.exact_gradient); (2) the same B-spline class solved by collocation
(BSplineJumpProblem: the 16 free control points are NLP parameters), which is a subset of (3) free
torques by collocation, so (3) jumps at least as high as (2); (3)'s torques, replayed open loop,
reach its apex. Prints heights, objectives and wall times.
``python examples/shooting_vs_collocation.py [--quick]``
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from jumpopt import load_config
from jumpopt.baseline.shooting import multistart
from jumpopt.baseline.spline_collocation import BSplineJumpProblem
from jumpopt.check.metrics import jump_metrics
from jumpopt.check.verify import resimulate
from jumpopt.jump.problem import JumpProblem

ROOT = Path(__file__).resolve().parents[1]


def main(quick: bool = False) -> dict:
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    starts = 2 if quick else 16
    if quick:
        cfg = dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, max_simulations_per_start=10))
    t = time.perf_counter()
    results, _ = multistart(cfg, starts, workers=1 if quick else 2, seed=0, progress=not quick)
    t_shoot = time.perf_counter() - t
    ok = [r for r in results if r["status"] == "apex"]
    best = min(ok, key=lambda r: r["objective"]) if ok else None
    t = time.perf_counter()
    mesh = {"stance_intervals": 40, "flight_intervals": 20} if quick else {}
    js = JumpProblem(cfg, **mesh).solve("deep")
    t_coll = time.perf_counter() - t
    t = time.perf_counter()
    bs = BSplineJumpProblem(cfg, **mesh).solve("deep")
    t_bs = time.perf_counter() - t
    mb = jump_metrics(bs.trajectory, cfg)
    m = jump_metrics(js.trajectory, cfg)
    res, _, _ = resimulate(js.trajectory)
    if best is None:
        print(f"shooting:    {starts} starts, no successful start, {t_shoot:.1f} s")
    else:
        print(f"shooting:    {starts} starts, best objective {best['objective']:.4f}, height "
              f"{best['jump_height_m'] * 1e3:.1f} mm, {t_shoot:.1f} s")
    print(f"B-spline class by collocation: objective {mb['objective']:.4f}, height "
          f"{mb['jump_height_m'] * 1e3:.1f} mm, {t_bs:.1f} s")
    print(f"free torques by collocation: objective {m['objective']:.4f}, height {m['jump_height_m'] * 1e3:.1f} mm, "
          f"{t_coll:.1f} s; its torques replayed open loop: {res.apex_height * 1e3:.1f} mm ({res.status})")
    return {"shooting": best, "collocation": m, "bspline_collocation": mb,
            "collocation_replay_height_m": res.apex_height, "collocation_replay_status": res.status}


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
