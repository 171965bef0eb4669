"""The paper's B-spline single shooting against multi-phase collocation, on Model A, same metrics.

Shows: one collocation solve reaches a better objective of eq. (46) than the shooting multistart
(eqs 35-38, RK45 at rtol 1e-3, L-BFGS-B; at this budget), and its torques, replayed open loop,
reach the same apex. Prints heights, objectives and wall times.
``python examples/shooting_vs_collocation.py [--quick]``
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from jumpopt import load_config
from jumpopt.jump import JumpProblem
from jumpopt.metrics import jump_metrics
from jumpopt.shooting import multistart
from jumpopt.verify import resimulate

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
    m = jump_metrics(js.trajectory, cfg)
    res, _, _ = resimulate(js.trajectory)
    if best is None:
        print(f"shooting:    {starts} starts, no successful start, {t_shoot:.1f} s")
    else:
        print(f"shooting:    {starts} starts, best objective {best['objective']:.4f}, height "
              f"{best['jump_height_m'] * 1e3:.1f} mm, {t_shoot:.1f} s")
    print(f"collocation: objective {m['objective']:.4f}, height {m['jump_height_m'] * 1e3:.1f} mm, {t_coll:.1f} s; "
          f"its torques replayed open loop: {res.apex_height * 1e3:.1f} mm ({res.status})")
    return {"shooting": best, "collocation": m, "collocation_replay_height_m": res.apex_height,
            "collocation_replay_status": res.status}


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
