"""Will the robot do it? Model A's optimal jump executed by the paper's controller under model mismatch.

Shows: the plan tracked by eq. (26) (planned torque + joint PD, 2 ms zero-order hold, full motor
envelope) on the model itself lands within 1 % of the planned CoG apex (2 % on the quick mesh); under
the default mismatch (masses, inertias and spring +-10 %, mu down to 80 %, +-1 deg posture, guide
friction and wiring) the default plan's squat on a 1 N toe-force margin lifts the toe early in most
trials, and a plan solved with a 10 N margin has no early liftoff and succeeds far more often, for a
few per cent of height. ``python examples/tracking_under_mismatch.py [--quick]``
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import matplotlib.pyplot as plt

from jumpopt import load_config
from jumpopt.check.tracking import track_plan
from jumpopt.jump.problem import JumpProblem
from jumpopt.plots.tracking import plot_heights

ROOT = Path(__file__).resolve().parents[1]


def main(quick: bool = False, out: Path = ROOT / "results" / "examples") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    mesh = {"stance_intervals": 40, "flight_intervals": 20} if quick else {}
    trials = 12 if quick else 100
    results = {}
    for label, fz in (("1 N margin (default)", cfg.problem.min_normal_force), ("10 N margin", 10.0)):
        c = dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, min_normal_force=fz))
        js = JumpProblem(c, **mesh).solve("deep" if quick else "auto")
        res = track_plan(c, js.trajectory, trials=trials, progress=not quick)
        n, t = res["nominal"], res["trials"]
        results[label] = {"plan_height_m": js.apex_height_m, "nominal_height_m": n["apex_height_m"],
                          "nominal_outcome": n["failures"] or "success", "success_rate": t["success_rate"],
                          "failures": t["failures"]}
        print(f"{label}: plan {js.apex_height_m * 1e3:.1f} mm, tracked nominal "
              f"{(n['apex_height_m'] or 0) * 1e3:.1f} mm ({results[label]['nominal_outcome']}), "
              f"{100 * t['success_rate']:.0f} % of {t['finished']} mismatched trials succeed, failures {t['failures']}")
        fig, _ = plot_heights(res, res.pop("_rows"), f"{cfg.name}, {label}")
        fig.savefig(out / f"tracking_heights_{int(fz)}N.png", dpi=100)
        plt.close(fig)
    return results


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
