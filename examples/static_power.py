"""The paper's §III: static motor power with and without the thigh spring (Figs 5 and 6).

Shows: the spring lowers the power the two motors dissipate at every posture (knee 39-129 deg, toe
under the hip), by at most the 50 % that eq. (25) allows with r1 = r2 (the paper: 48 %); loading the
joints with the leg links' own weight breaks that bound. ``python examples/static_power.py``
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib.pyplot as plt

from jumpopt import load_config
from jumpopt.plots.statics import plot_statics
from jumpopt.robot.statics import static_power_analysis

ROOT = Path(__file__).resolve().parents[1]


def main(quick: bool = False, out: Path = ROOT / "results" / "examples") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    res = static_power_analysis(cfg)
    leg = static_power_analysis(cfg, leg_weight=True)
    print(f"max reduction {100 * res.max_reduction:.1f} % at knee {res.max_reduction_knee_deg:.0f} deg "
          f"(paper: 48 %); with the leg links' own weight: {100 * leg.max_reduction:.1f} %")
    fig, _ = plot_statics(res)
    fig.savefig(out / "static_power.png", dpi=100)
    plt.close(fig)
    return {"min_reduction": res.min_reduction, "max_reduction": res.max_reduction,
            "max_reduction_knee_deg": res.max_reduction_knee_deg, "leg_weight_max_reduction": leg.max_reduction}


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
