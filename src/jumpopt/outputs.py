"""What each command writes into its result folder (shared by the CLI and the examples)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from .config import Config, dump_config
from .results import atomic_write_text, prepare_out_dir, save_figure, write_json
from .statics import StaticsResult, static_power_analysis


def write_statics(cfg: Config, out: str | Path, force: bool = False) -> StaticsResult:
    from .plot_statics import plot_statics
    out = prepare_out_dir(out, "statics.json", force)
    res = static_power_analysis(cfg)
    leg = static_power_analysis(cfg, leg_weight=True)
    data = res.to_dict()
    data["config"] = cfg.name
    data["jacobian"] = "toe relative to the hip (paper eq. 20-21)"
    data["with_leg_weight"] = {"max_reduction": leg.max_reduction, "min_reduction": leg.min_reduction,
                               "max_reduction_knee_deg": leg.max_reduction_knee_deg,
                               "reduction": leg.reduction}
    write_json(out / "statics.json", data)
    fig, _ = plot_statics(res)
    save_figure(fig, out / "statics.png")
    plt.close(fig)
    atomic_write_text(out / "resolved_config.yaml", dump_config(cfg))
    return res
