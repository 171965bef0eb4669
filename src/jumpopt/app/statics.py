"""``jumpopt statics``: the static holding power with and without the spring (§III, Figs 5-6) into a
result folder.
"""

from __future__ import annotations

from jumpopt.app.jump_files import (
    write_statics_files,
)
from jumpopt.app.result_folder import write_result
from jumpopt.config.schema import Config
from jumpopt.robot.statics import StaticsResult, static_power_analysis


def run_statics(cfg: Config, out, force: bool = False) -> StaticsResult:
    res = static_power_analysis(cfg)
    write_result(out, force, lambda folder: write_statics_files(folder, cfg, res,
                                                                static_power_analysis(cfg, leg_weight=True)))
    return res

