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
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import atomic_write_text, save_figure, write_csv, write_json
from jumpopt.check.metrics import spring_signals
from jumpopt.collocation import Guess
from jumpopt.config.schema import Config, dump_config, short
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


#: trajectory.csv's columns that hold numbers (every cell of them is checked)
NUMERIC_COLUMNS = [c for c in CSV_COLUMNS if c not in ("phase", "point")]
#: how far the first stance row may be from t = 0 and the first flight row from the takeoff [s]
TIME_TOLERANCE = 1e-9
#: relative slack on the config's duration bounds (the solver meets its bounds to its tolerance)
DURATION_SLACK = 1e-6


def read_trajectory_csv(path: str | Path, what: str = "--warm-start", problem=None) -> dict:
    """A ``trajectory.csv`` (or the result folder holding one) as arrays per phase:
    ``{phase: {"t", "x", "u", "rows"}}`` (``rows``: each row's number in the file, 1 the first after the header).

    The whole file is checked here, once, as input: the columns :data:`CSV_COLUMNS` (``point`` optional),
    every cell of :data:`NUMERIC_COLUMNS` a finite number, ``phase`` stance or flight with every stance row
    before the flight rows, at least 2 rows per phase with strictly increasing times, the stance from
    t = 0 and the flight from the takeoff (the last stance row's time); with ``problem`` (a config's
    ``problem``: :class:`~jumpopt.config.schema.Problem`) each phase lasting within its
    ``stance_duration_min/max_s`` or ``flight_duration_min/max_s``. Anything else is a one-line
    :class:`TrajectoryFileError` naming the row and the column."""
    p = Path(path)
    f = p / "trajectory.csv" if p.is_dir() else p
    where = f"{what} = {str(path)!r}"
    if not f.is_file():
        if p.is_dir() and (p / "hop.csv").is_file():
            raise TrajectoryFileError(f"{where}: a hop folder (problem.task: hop): expected a jump's or a landing's "
                                      "result folder (hop folders are not read by this command yet)")
        raise TrajectoryFileError(f"{where}: expected a result folder with trajectory.csv")
    try:
        with open(f, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in CSV_COLUMNS if c not in (reader.fieldnames or []) and c != "point"]
            if missing:
                raise TrajectoryFileError(f"{where}: expected a jumpopt trajectory.csv "
                                          f"(columns {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''} "
                                          "missing)")
            rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryFileError(f"{where}: expected a CSV text file ({exc})"[:250]) from None

    def bad(i: int, column: str, value, expected: str):
        raise TrajectoryFileError(f"{where}: row {i + 1} (line {i + 2}), column {column} = {short(value)}: "
                                  f"expected {expected}")
    values = np.empty((len(rows), len(NUMERIC_COLUMNS)))
    phase = []
    for i, r in enumerate(rows):
        if None in r:
            bad(i, "<beyond the header>", ",".join(r[None]), f"{len(reader.fieldnames)} cells, as the header")
        ph = r["phase"]
        if ph not in PHASES:
            bad(i, "phase", ph, " or ".join(PHASES))
        if phase and phase[-1] == "flight" and ph == "stance":
            bad(i, "phase", ph, "every stance row before the flight rows")
        phase.append(ph)
        for j, c in enumerate(NUMERIC_COLUMNS):
            try:
                v = float(r[c])
            except (TypeError, ValueError):
                bad(i, c, r[c], "a number")
            if not math.isfinite(v):
                bad(i, c, r[c], "a finite number")
            values[i, j] = v
    phase = np.array(phase)
    col = {c: j for j, c in enumerate(NUMERIC_COLUMNS)}

    def bad_time(i: int, expected: str):
        bad(i, "t", rows[i]["t"], expected)
    out, first, last = {}, {}, {}
    for ph in PHASES:
        idx = np.flatnonzero(phase == ph)
        if len(idx) < 2:
            raise TrajectoryFileError(f"{where}: column phase: expected at least 2 rows of phase {ph} "
                                      f"(found {len(idx)})")
        t = values[idx, col["t"]]
        step = np.flatnonzero(np.diff(t) <= 0)
        if len(step):
            k = step[0] + 1
            bad_time(idx[k], f"a time after the row before's ({float(t[k - 1])!r}): times rise within a phase")
        out[ph] = {"t": t, "x": values[np.ix_(idx, [col[k] for k in STATE_NAMES])],
                   "u": values[np.ix_(idx, [col[k] for k in CONTROL_NAMES])], "rows": idx + 1}
        first[ph], last[ph] = int(idx[0]), int(idx[-1])
    st, fl = out["stance"], out["flight"]
    if abs(st["t"][0]) > TIME_TOLERANCE:
        bad_time(first["stance"], "0 (the stance starts the jump at t = 0)")
    t_to = float(st["t"][-1])
    if abs(fl["t"][0] - t_to) > TIME_TOLERANCE:
        bad_time(first["flight"], f"the takeoff, the last stance row's time ({t_to!r}): the flight starts there")
    if problem is not None:
        for ph, d in out.items():
            lo, hi = getattr(problem, f"{ph}_duration_min"), getattr(problem, f"{ph}_duration_max")
            T = float(d["t"][-1] - d["t"][0])
            if not lo * (1 - DURATION_SLACK) <= T <= hi * (1 + DURATION_SLACK):
                bad_time(last[ph], f"a {ph} lasting problem.{ph}_duration_min_s ... {ph}_duration_max_s "
                                   f"({lo:g} ... {hi:g} s), not {T:g} s")
    return out


def warm_start_guess(robot, path: str | Path, problem=None, what: str = "--warm-start", table: dict | None = None
                     ) -> list[Guess]:
    """A trajectory file (:func:`read_trajectory_csv`, its durations within ``problem``'s bounds when given; or
    the ``table`` it read) as the initial guess of a jump NLP, one :class:`Guess` per phase, with the algebraic
    variables (accelerations, constraint forces) consistent with the dynamics; a row whose dynamics are not
    finite is a :class:`TrajectoryFileError` (a solve from it would stop at its first evaluation)."""
    data = read_trajectory_csv(path, what, problem) if table is None else table
    guesses = table_guess(robot, data)
    for ph, g in zip(PHASES, guesses):
        nonfinite = np.flatnonzero(~np.all(np.isfinite(g.z), axis=1))
        if len(nonfinite):
            i = int(data[ph]["rows"][nonfinite[0]]) if "rows" in data[ph] else int(nonfinite[0]) + 1
            raise TrajectoryFileError(f"{what} = {str(path)!r}: row {i} (line {i + 1}): expected states and "
                                      f"torques whose {ph} dynamics are finite")
    return guesses
