"""The files of a result folder: what each command writes, and reading a trajectory back.

A solve's folder: ``summary.json`` (status, metrics, timings, guesses, verification with its verdict),
``trajectory.csv`` (SI, radians; columns :data:`CSV_COLUMNS`), ``jump.png`` and
``resolved_config.yaml``. Nothing here solves anything: see :mod:`jumpopt.app.solve`.

``trajectory.csv`` holds one row per sample with its phase; the takeoff instant appears twice, as the
last stance row and the first flight row, because the controls may jump there. ``point`` says what a
row is: ``sample`` (the fine resample, :data:`GRIDS` ``"fine"``) or, with the ``"points"`` grid, the
collocation solution itself: ``node`` (an interval's end) or ``inner`` (a Hermite-Simpson midpoint,
a Radau point). To interpolate the points as the scheme does: states by the scheme's polynomial
(Hermite-Simpson: cubic Hermite on each interval from the node values and rates), controls linearly
between consecutive points of one phase (Hermite-Simpson: on each half interval), never across the
two takeoff rows.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import atomic_write_text, save_figure, write_csv, write_json
from jumpopt.check.metrics import spring_signals
from jumpopt.collocation import Guess
from jumpopt.config.schema import Config, dump_config
from jumpopt.jump.guesses import table_guess
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.plots.jump import plot_summary
from jumpopt.plots.statics import plot_statics
from jumpopt.robot.layout import CONTROL_NAMES, PHASES, STATE_NAMES, F
from jumpopt.robot.statics import StaticsResult

CSV_COLUMNS = ["t", "phase", "point", *STATE_NAMES, *CONTROL_NAMES, "f_x", "f_z", "spring_extension_m",
               "spring_force_N"]


#: what trajectory.csv's rows are: a fine resample, or the collocation points themselves
GRIDS = ("fine", "points")


class TrajectoryFileError(ValueError):
    """A file given as a trajectory is not one (one line: the file and what is wrong)."""


def trajectory_rows(traj: JumpTrajectory, grid: str = "fine", n_stance: int = 600, n_flight: int = 300):
    """The rows of trajectory.csv: ``grid="fine"`` a resample (``n_stance`` + ``n_flight`` rows, takeoff
    in both phases), ``"points"`` the collocation points of each phase (a collocation result only)."""
    if grid not in GRIDS:
        raise ValueError(f"grid = {grid!r}: expected one of {', '.join(GRIDS)}")
    if grid == "points":
        s = traj.at_points()
        t, kind = s["t"], s["point"]
    else:
        t, phases = traj.grid_both_sides(n_stance, n_flight)
        kind = ["sample"] * len(t)
        s = traj.sample(t, phases)
    ext, force = spring_signals(traj, s["q"])
    rows = []
    for i in range(len(t)):
        rows.append([t[i], s["phase"][i], kind[i], *s["q"][i], *s["dq"][i], *s["tau"][i], s["f"][i, F["f_x"]],
                     s["f"][i, F["f_z"]], ext[i], force[i]])
    return rows


def write_config(folder: Path, cfg: Config) -> None:
    atomic_write_text(folder / "resolved_config.yaml", dump_config(cfg))


def write_jump_files(folder: Path, cfg: Config, traj: JumpTrajectory, summary: dict, title: str,
                     grid: str = "fine") -> None:
    write_json(folder / "summary.json", summary)
    write_csv(folder / "trajectory.csv", CSV_COLUMNS, trajectory_rows(traj, grid))
    write_config(folder, cfg)
    fig, _ = plot_summary(traj, title=title)
    save_figure(fig, folder / "jump.png")
    plt.close(fig)


def write_statics_files(folder: Path, cfg: Config, res: StaticsResult, leg: StaticsResult) -> None:
    data = res.to_dict()
    data["config"] = cfg.name
    data["jacobian"] = "toe relative to the hip (paper eq. 20-21)"
    data["with_leg_weight"] = {"max_reduction": leg.max_reduction, "min_reduction": leg.min_reduction,
                               "max_reduction_knee_deg": leg.max_reduction_knee_deg,
                               "reduction": leg.reduction}
    write_json(folder / "statics.json", data)
    fig, _ = plot_statics(res)
    save_figure(fig, folder / "statics.png")
    plt.close(fig)
    write_config(folder, cfg)


def read_trajectory_csv(path: str | Path, what: str = "--warm-start") -> dict:
    """A ``trajectory.csv`` (or the result folder holding one) as arrays per phase:
    ``{phase: {"t", "x", "u"}}``. Raises :class:`TrajectoryFileError` for anything else."""
    p = Path(path)
    f = p / "trajectory.csv" if p.is_dir() else p
    if not f.is_file():
        raise TrajectoryFileError(f"{what} = {str(path)!r}: expected a result folder with trajectory.csv")
    try:
        with open(f, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or []) and c != "point"]
            if missing:
                raise TrajectoryFileError(f"{what} = {str(path)!r}: expected a jumpopt trajectory.csv "
                                          f"(columns {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''} "
                                          "missing)")
            rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryFileError(f"{what} = {str(path)!r}: expected a CSV text file ({exc})"[:250]) from None
    out = {}
    for ph in PHASES:
        rr = [r for r in rows if r["phase"] == ph]
        if len(rr) < 2:
            raise TrajectoryFileError(f"{what} = {str(path)!r}: expected at least 2 rows of phase {ph} "
                                      f"(found {len(rr)})")
        try:
            t = np.array([float(r["t"]) for r in rr])
            x = np.array([[float(r[k]) for k in STATE_NAMES] for r in rr])
            u = np.array([[float(r[k]) for k in CONTROL_NAMES] for r in rr])
        except (TypeError, ValueError):
            raise TrajectoryFileError(f"{what} = {str(path)!r}: expected numbers in every row") from None
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u)) and np.all(np.diff(t) >= 0)):
            raise TrajectoryFileError(f"{what} = {str(path)!r}: expected finite values and rising times")
        out[ph] = {"t": t, "x": x, "u": u}
    if out["flight"]["t"][-1] <= out["stance"]["t"][-1] or out["stance"]["t"][-1] <= 0:
        raise TrajectoryFileError(f"{what} = {str(path)!r}: expected a stance phase followed by a flight phase")
    return out


def warm_start_guess(robot, path: str | Path) -> list[Guess]:
    """A trajectory file as the initial guess of a jump NLP, one :class:`Guess` per phase, with the
    algebraic variables (accelerations, constraint forces) consistent with the dynamics."""
    return table_guess(robot, read_trajectory_csv(path))
