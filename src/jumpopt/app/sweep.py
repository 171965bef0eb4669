"""``jumpopt sweep``: the optimal jump over a 1-D or 2-D grid of config values.

``--set KEY=START:STOP:N`` names a dotted YAML key with a number (its unit in its name, e.g.
``robot.spring.stiffness_N_per_mm=0:5:11``). The grid's points are visited in one path (a snake over
2-D grids), so each point is warm-started from the solved neighbour before it. When every key is a
design quantity (:data:`jumpopt.config.design_space.DESIGN`), the NLP is built once with them as fixed
parameters (CasADi's NLP parameter ``p``): a point changes ``p``, with neither a rebuild nor a new
solver (nor a recompiled library with ``solver.codegen``). Any other key rebuilds the NLP per point.

Parallel: ``--workers W`` (or a Dask ``--scheduler``) splits the path into W contiguous pieces, one
per worker, each with its own build and warm-start chain. Resumable: each finished point is kept in
``points/`` as it finishes (its row and its trajectory on the collocation points), and a rerun with
the same ``--out`` and the same sweep skips those; a different sweep into a folder that holds one
needs ``--force``. Writes ``sweep.csv`` (one row per point), ``sweep.json`` (the sweep and its
summary), ``resolved_config.yaml`` and ``sweep.png``.

Every grid value is checked against its key's own check (an integer key takes integers only) before
the first point is solved. A folder resumed is input, checked before anything is solved or written:
``sweep.json`` a JSON mapping (its ``spec`` this sweep's); in ``points/`` only ``<index>.json`` and
``<index>.csv`` files of this grid's points (names starting with a dot, an interrupted write's
temporaries, are passed over); each finished point's JSON a mapping with its row's keys, its own index
and grid values; the trajectory file a piece starts from checked as any trajectory
(:func:`~jumpopt.app.jump_files.read_trajectory_csv`, within its point's duration bounds). A file that
is not so is refused, not repaired or skipped: one line naming it, exit status 2, the folder left as it
was; remove the file to solve its point again, or start afresh with ``--force``. (A point with only one
of its two files did not finish: it is solved again.)
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from jumpopt.app.atomic_files import save_figure, write_csv, write_json
from jumpopt.app.jump_files import CSV_COLUMNS, read_trajectory_csv, trajectory_rows, warm_start_guess, write_config
from jumpopt.app.result_folder import STOP, FolderLock, ResultExistsError, write_error
from jumpopt.check.metrics import spring_signals
from jumpopt.check.verify import verify
from jumpopt.config.design_space import BY_KEY
from jumpopt.config.schema import Config, ConfigError, check_value, dump_config, require_jump_task, short, with_key
from jumpopt.jump.bound import height_bound
from jumpopt.jump.problem import JumpProblem, JumpSolution

MAX_POINTS = 10_000
COLUMNS = ["point", "status", "success", "verified", "failed_checks", "jump_height_m", "inclination_deg",
           "peak_spring_force_N", "peak_spring_extension_m", "height_bound_m", "height_to_bound_ratio", "iterations",
           "solve_time_s", "wall_time_s", "warm_start"]


@dataclass(frozen=True)
class Axis:
    key: str
    values: tuple

    @classmethod
    def parse(cls, text: str) -> Axis:
        """``KEY=START:STOP:N`` (N points from START to STOP, both included; N = 1 is START alone)."""
        key, sep, rng = text.partition("=")
        parts = rng.split(":")
        bad = ConfigError(f"--set {text!r}: expected KEY=START:STOP:N (a dotted config key, two numbers and a "
                          f"point count in 1 ... {MAX_POINTS})")
        if not sep or not key or len(parts) != 3:
            raise bad
        try:
            start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
        except ValueError:
            raise bad from None
        if not (np.isfinite(start) and np.isfinite(stop)) or not 1 <= n <= MAX_POINTS:
            raise bad
        return cls(key.strip(), tuple(float(v) for v in np.linspace(start, stop, n)))


def grid_path(axes: list[Axis]) -> list[tuple]:
    """The grid's points (one value per axis) in visiting order: a snake over a 2-D grid, so that
    consecutive points are neighbours."""
    if len(axes) == 1:
        return [(v,) for v in axes[0].values]
    out = []
    for i, a in enumerate(axes[0].values):
        row = axes[1].values if i % 2 == 0 else axes[1].values[::-1]
        out += [(a, b) for b in row]
    return out


def point_config(cfg: Config, axes: list[Axis], values: tuple) -> Config:
    for ax, v in zip(axes, values):
        cfg = with_key(cfg, ax.key, v)
    return cfg


def design_values(axes: list[Axis], values: tuple) -> dict | None:
    """The point as design quantities [SI] by name, if every key is one (else None: a rebuild per point)."""
    if not all(ax.key in BY_KEY for ax in axes):
        return None
    return {BY_KEY[ax.key].name: v * BY_KEY[ax.key].to_si for ax, v in zip(axes, values)}


def _spec(cfg: Config, axes: list[Axis]) -> dict:
    text = dump_config(cfg)
    return {"config": cfg.name, "config_sha256": hashlib.sha256(text.encode()).hexdigest(),
            "axes": [{"key": a.key, "values": list(a.values)} for a in axes]}


# --------------------------------------------------------------------------------------------------
# one piece of the path (run in this process, a pool worker or on a Dask worker)
# --------------------------------------------------------------------------------------------------

def solve_piece(cfg: Config, axes: list[Axis], points: list[int], out: str | None, check: bool = True,
                start_from: str | None = None, bar=None) -> list[dict]:
    """Solve the points ``points`` (indices into :func:`grid_path`) in order, each warm-started from the
    one before (the first from ``start_from``, a finished point's trajectory file, else from the
    config's guesses). Each finished point is written to ``out/points`` when ``out`` is given."""
    path = grid_path(axes)
    rows = []
    shared = None
    prev: JumpSolution | None = None
    prev_name = None
    for i in points:
        values = path[i]
        t0 = time.perf_counter()
        pcfg = point_config(cfg, axes, values)
        dv = design_values(axes, values)
        if dv is not None:                   # one build for the piece: the point is the NLP's parameter
            if shared is None:
                shared = JumpProblem(cfg, design={n: None for n in dv})
            jp, params = shared, dv
        else:
            jp, params = JumpProblem(pcfg), None
        if prev is not None:                  # the neighbour solved before, or its file, or the guesses
            guess, warm = prev, f"point {prev_name}"
        elif start_from is not None:
            guess, warm = warm_start_guess(jp.robot, start_from), f"point {Path(start_from).stem} (file)"
        else:
            guess, warm = "auto", "guesses"
        js = jp.solve(guess, parameters=params, from_optimum=guess != "auto")
        solve_s = sum(a["wall_time_s"] for a in js.attempts)
        if not js.success and guess != "auto":      # a failed warm start: the config's guesses
            js = jp.solve("auto", parameters=params)
            solve_s += sum(a["wall_time_s"] for a in js.attempts)
            warm += " (failed; guesses)"
        v = verify(js.trajectory, pcfg) if (js.success and check) else None
        bound = height_bound(pcfg, js.trajectory.robot)["height_bound_m"]
        ext, force = spring_signals(js.trajectory, js.trajectory.at_points()["q"])
        row = {"point": i, **{ax.key: val for ax, val in zip(axes, values)}, "status": js.status,
               "success": bool(js.success), "verified": None if v is None else bool(v.passed),
               "failed_checks": "" if v is None else " ".join(v.failed_checks),
               "jump_height_m": js.apex_height_m, "inclination_deg": js.inclination_deg,
               "peak_spring_force_N": float(np.max(force)), "peak_spring_extension_m": float(np.max(ext)),
               "height_bound_m": bound, "height_to_bound_ratio": js.apex_height_m / bound,
               "iterations": js.iterations, "solve_time_s": solve_s, "wall_time_s": time.perf_counter() - t0,
               "warm_start": warm}
        if STOP.requested:           # a stop C code swallowed during this point: not recorded, the sweep ends
            raise KeyboardInterrupt
        rows.append(row)
        if out is not None:
            d = Path(out) / "points"
            d.mkdir(parents=True, exist_ok=True)
            write_csv(d / f"{i}.csv", CSV_COLUMNS, trajectory_rows(js.trajectory, "points"))
            write_json(d / f"{i}.json", row)
        if bar is not None:
            bar.set_postfix(h=f"{js.apex_height_m * 1e3:.1f} mm", it=js.iterations)
            bar.update(1)
        if js.success:
            prev, prev_name = js, i
    return rows


# --------------------------------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------------------------------

class SweepFolderError(ResultExistsError):
    """A sweep folder to resume holds a file that is not what the sweep writes (one line: the file, what is
    wrong, how to go on; exit status 2, as any folder not to be written over without --force)."""


#: a point's two files in ``points/``
POINT_FILE = re.compile(r"(0|[1-9][0-9]*)\.(json|csv)")
AGAIN, STRAY, FRESH = "remove it to solve the point again, or --force", "remove it, or --force", "--force starts afresh"


def _refuse(out: Path, name: str, expected: str, hint: str):
    raise SweepFolderError(f"--out {out}: {name}: expected {expected} ({hint})")


def _read_json(out: Path, name: str, hint: str):
    try:
        return json.loads((out / name).read_bytes().decode("utf-8"))
    except json.JSONDecodeError as exc:
        _refuse(out, name, f"a JSON file ({exc.msg[:40]} at line {exc.lineno}, column {exc.colno})", hint)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        _refuse(out, name, f"a JSON file ({type(exc).__name__}: {str(exc)[:50]})", hint)
    except OSError as exc:
        _refuse(out, name, f"a readable file ({exc.strerror})", hint)


def _number(v, finite: bool) -> bool:
    """A JSON number (finite), or else (``finite`` False) one of the strings write_json writes for inf and nan."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return math.isfinite(v) or not finite
    return not finite and v in ("nan", "inf", "-inf")


def _point_row(out: Path, name: str, i: int, values: tuple, axes: list[Axis]) -> dict:
    """A finished point's JSON (``points/<i>.json``) checked as input: its row."""
    row = _read_json(out, name, AGAIN)
    if not isinstance(row, dict):
        _refuse(out, name, f"a point's JSON mapping (it holds a {type(row).__name__})", AGAIN)
    keys = [a.key for a in axes]
    missing = [k for k in COLUMNS + keys if k not in row]
    if missing:
        _refuse(out, name, f"a point's keys ({', '.join(missing[:3])}{' ...' if len(missing) > 3 else ''} "
                           "missing)", AGAIN)
    if isinstance(row["point"], bool) or row["point"] != i:
        _refuse(out, name, f"point = {i}, as its name (not {short(row['point'])})", AGAIN)
    for k, v in zip(keys, values):
        if isinstance(row[k], bool) or row[k] != v:
            _refuse(out, name, f"{k} = {v!r}, the grid's value at point {i} (not {short(row[k])})", AGAIN)
    if not isinstance(row["success"], bool) or not (row["verified"] is None or isinstance(row["verified"], bool)):
        _refuse(out, name, f"success true or false, verified true, false or null (not {short(row['success'])}, "
                           f"{short(row['verified'])})", AGAIN)
    for k in ("jump_height_m", "height_bound_m"):
        if not _number(row[k], finite=row["success"]):
            _refuse(out, name, f"{k} a {'finite ' if row['success'] else ''}number (not {short(row[k])})", AGAIN)
    return row


def _finished(out: Path, path: list[tuple], axes: list[Axis]) -> dict:
    """The finished points of a folder to resume (both files there), index -> row, each file checked."""
    d = out / "points"
    if not d.exists():
        return {}
    if not d.is_dir():
        _refuse(out, "points", "a folder of the points' files", FRESH)
    done = {}
    for f in sorted(d.iterdir()):
        if f.name.startswith("."):            # an atomic write's temporary, left by an interrupted write
            continue
        m = POINT_FILE.fullmatch(f.name)
        if m is None or not f.is_file():
            _refuse(out, f"points/{short(f.name)[1:-1]}", "only the points' files, <index>.json and <index>.csv",
                    STRAY)
        i = int(m.group(1))
        if i >= len(path):
            _refuse(out, f"points/{f.name}", f"a point of this sweep's grid (index 0 ... {len(path) - 1})", STRAY)
        if m.group(2) == "json" and (d / f"{i}.csv").is_file():
            done[i] = _point_row(out, f"points/{f.name}", i, path[i], axes)
    return done


def _prepare(out: Path, spec: dict, force: bool) -> None:
    manifest = out / "sweep.json"
    if out.exists() and any(out.iterdir()):
        if force:
            shutil.rmtree(out)
        else:
            data = _read_json(out, "sweep.json", FRESH) if manifest.exists() else None
            if data is not None and not isinstance(data, dict):
                _refuse(out, "sweep.json", f"a JSON mapping (it holds a {type(data).__name__})", FRESH)
            if data is None or data.get("spec") != spec:
                raise ResultExistsError(f"--out {out}: holds another sweep or other results: expected an empty "
                                        "folder, the same sweep (to resume it) or --force")
    out.mkdir(parents=True, exist_ok=True)
    if not manifest.exists():
        write_json(manifest, {"spec": spec, "finished": False})


def run_sweep(cfg: Config, sets: list[str], out, force: bool = False, workers: int = 1, scheduler=None,
              check: bool = True, progress: bool = True, figure: bool = True, reference: dict | None = None) -> dict:
    """``jumpopt sweep``: the grid of ``sets`` (``KEY=START:STOP:N``, one or two) into ``out``.
    ``reference``: optional heights to mark on the figure (label -> height [m], e.g. Model B's)."""
    require_jump_task(cfg, "sweep")
    from jumpopt.workers import require_dask
    if not 1 <= len(sets) <= 2:
        raise ConfigError(f"--set: {len(sets)} given: expected one (a 1-D sweep) or two (2-D)")
    axes = [Axis.parse(s) for s in sets]
    if len({a.key for a in axes}) != len(axes):
        raise ConfigError(f"--set: the key {axes[0].key} is given twice: expected two different keys")
    path = grid_path(axes)
    if len(path) > MAX_POINTS:
        raise ConfigError(f"--set: {len(path)} points: expected at most {MAX_POINTS}")
    for ax in axes:                            # every value must make a valid config (one line if not)
        for v in (ax.values[0], ax.values[-1]):
            with_key(cfg, ax.key, v)
        for j, v in enumerate(ax.values):      # and pass its key's own check, before the first solve
            check_value(ax.key, v, f"--set (value {j + 1} of {len(ax.values)}): ")
    if isinstance(scheduler, str):
        require_dask(scheduler)                # an optional dependency missing: before the folder is made
    out = Path(out)
    with FolderLock(out):                      # a second writer is refused (before --force removes anything)
        try:
            return _sweep_locked(cfg, axes, path, out, force, workers, scheduler, check, progress, figure, reference)
        except OSError as exc:                 # writing into the folder failed: one line naming the file
            err = write_error(exc, out)
            if err is exc:
                raise
            raise err from None


def _sweep_locked(cfg: Config, axes: list[Axis], path: list[tuple], out: Path, force: bool, workers: int, scheduler,
                  check: bool, progress: bool, figure: bool, reference: dict | None) -> dict:
    """:func:`run_sweep` once it holds the folder's lock."""
    from jumpopt.workers import run_tasks
    spec = _spec(cfg, axes)
    _prepare(out, spec, force)
    done = _finished(out, path, axes)          # a folder resumed is input: checked before anything is written
    todo = [i for i in range(len(path)) if i not in done]
    pieces = _pieces(todo, 1 if scheduler is None and (workers or 1) <= 1 else max(1, workers or 1), done, out)
    for _, start in pieces:                    # the files the pieces start from, checked whole before any solve
        if start is not None:
            before = path[int(Path(start).stem)]
            read_trajectory_csv(start, "--out point", point_config(cfg, axes, before).problem)
    write_config(out, cfg)
    t0 = time.perf_counter()
    if progress:
        mode = "one build, the points as NLP parameters" if design_values(axes, path[0]) else "a build per point"
        print(f"{cfg.name}: sweep of {' x '.join(f'{a.key} ({len(a.values)})' for a in axes)} = {len(path)} points "
              f"({mode}); {len(done)} finished before, {len(todo)} to solve", flush=True)
    interrupted = False
    if todo:
        if scheduler is None and (workers or 1) <= 1:
            bar = tqdm(total=len(todo), desc="sweep", unit="point") if progress else None
            try:
                for pts, start in pieces:
                    for r in solve_piece(cfg, axes, pts, str(out), check, start, bar):
                        done[r["point"]] = r
            except KeyboardInterrupt:
                interrupted = True
            finally:
                if bar is not None:
                    bar.close()
        else:
            tasks = [(cfg, axes, pts, str(out), check, start) for pts, start in pieces]
            results, interrupted = run_tasks(solve_piece, tasks, workers=workers, scheduler=scheduler,
                                             progress="sweep" if progress else None, unit="piece")
            for rows in results:
                for r in rows:
                    done[r["point"]] = r
                    p = out / "points" / f"{r['point']}.json"
                    if not p.exists():           # a remote worker could not write here
                        write_json(p, r)
    rows = [done[i] for i in sorted(done)]
    keys = [a.key for a in axes]
    write_csv(out / "sweep.csv", COLUMNS[:1] + keys + COLUMNS[1:], [[r[k] for k in COLUMNS[:1] + keys + COLUMNS[1:]]
                                                                     for r in rows])
    ok = [r for r in rows if r["success"]]
    best = max(ok, key=lambda r: r["jump_height_m"]) if ok else None
    summary = {"spec": spec, "finished": len(rows) == len(path) and not interrupted, "points": len(path),
               "solved": len(rows), "successful": len(ok), "verified": sum(bool(r["verified"]) for r in rows),
               "wall_time_s": time.perf_counter() - t0, "interrupted": interrupted,
               "rebuild_per_point": design_values(axes, path[0]) is None,
               "best": best, "bound_holds": all(r["jump_height_m"] <= r["height_bound_m"] for r in ok)}
    write_json(out / "sweep.json", summary)
    if figure and rows:
        fig = plot_sweep(axes, rows, cfg, reference)
        save_figure(fig, out / "sweep.png")
        import matplotlib.pyplot as plt
        plt.close(fig)
    if progress:
        if best is not None:
            print(f"  best: {', '.join(f'{k} = {best[k]:g}' for k in keys)}: {best['jump_height_m'] * 1e3:.1f} mm; "
                  f"{summary['successful']}/{len(rows)} solved, {summary['verified']} verified  -> {out}")
        else:
            print(f"  no point solved  -> {out}")
    return summary


def _pieces(todo: list[int], n: int, done: dict, out: Path) -> list[tuple[list[int], str | None]]:
    """``todo`` cut into at most ``n`` runs of consecutive points; each run starts from the finished
    point just before it on the path, if any (its trajectory file)."""
    runs, cur = [], []
    for i in todo:                     # runs of consecutive indices first (a resumed sweep has gaps)
        if cur and i != cur[-1] + 1:
            runs.append(cur)
            cur = []
        cur.append(i)
    if cur:
        runs.append(cur)
    while len(runs) < n and any(len(r) > 1 for r in runs):     # split the longest until n pieces
        k = max(range(len(runs)), key=lambda j: len(runs[j]))
        r = runs.pop(k)
        runs[k:k] = [r[:len(r) // 2], r[len(r) // 2:]]
    out_pieces = []
    for r in runs:
        before = r[0] - 1
        start = str(out / "points" / f"{before}.csv") if before in done and done[before]["success"] else None
        out_pieces.append((r, start))
    return out_pieces


#: unit tokens of a config key's last part (``stiffness_N_per_mm``: N/mm), as the figures print them
UNITS = {"mm": "mm", "m": "m", "deg": "deg", "rad": "rad", "N": "N", "Nm": "Nm", "g": "g", "kg": "kg", "m2": "m²",
         "s": "s", "ms": "ms", "W": "W", "J": "J", "percent": "%"}


def key_label(key: str) -> str:
    """An axis label for a dotted config key: its unit (the tail of its last part) in brackets,
    ``robot.spring.stiffness_N_per_mm`` -> ``robot.spring.stiffness [N/mm]``; ``[-]`` without a unit."""
    head, _, last = key.rpartition(".")
    parts = last.split("_")
    i = len(parts)
    while i > 1 and (parts[i - 1] in UNITS or (parts[i - 1] == "per" and i < len(parts))):
        i -= 1
    if i == len(parts):
        return f"{key} [-]"
    unit = " ".join(UNITS.get(u, "/") for u in parts[i:]).replace(" / ", "/")
    return f"{head + '.' if head else ''}{'_'.join(parts[:i])} [{unit}]"


def plot_sweep(axes: list[Axis], rows: list[dict], cfg: Config, reference: dict | None = None):
    """Height against the parameter (1-D: with the bound, the nominal design and any reference heights
    marked, the points that failed to solve on the axis) or a heat map of the height (2-D). Only
    what is drawn is in the legend."""
    import matplotlib.pyplot as plt
    from matplotlib.transforms import blended_transform_factory

    from jumpopt.config.schema import to_yaml_dict
    data = to_yaml_dict(cfg)

    def nominal_of(key):
        node = data
        for part in key.split("."):
            node = node[part]
        return node
    if len(axes) == 1:
        k = axes[0].key
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        order = np.argsort([r[k] for r in rows], kind="stable")
        rows = [rows[i] for i in order]
        x = np.array([r[k] for r in rows])
        solved = np.array([bool(r["success"]) for r in rows])
        h = np.array([r["jump_height_m"] if r["success"] else np.nan for r in rows]) * 1e3
        ver = np.array([bool(r["verified"]) for r in rows]) & solved
        if solved.sum() > 1:                   # through the solved points (a failed one is marked below)
            ax.plot(x[solved], h[solved], "-", color="C0", label="optimal jump (CoG apex)")
        if ver.any():
            ax.plot(x[ver], h[ver], "o", color="C0", label="verified")
        if (solved & ~ver).any():
            ax.plot(x[solved & ~ver], h[solved & ~ver], "x", color="C3", ms=8, mew=1.5,
                    label="solved, not verified")
        if (~solved).any():                   # no height: marked on the x axis
            ax.plot(x[~solved], np.zeros((~solved).sum()), "v", color="C3", ms=7, clip_on=False,
                    transform=blended_transform_factory(ax.transData, ax.transAxes), label="no solution")
        bound = np.array([r["height_bound_m"] for r in rows]) * 1e3
        note = None
        if solved.any() and np.nanmax(bound) <= 1.6 * np.nanmax(h):
            ax.plot(x, bound, "--", color="0.4", label="physical bound")
        else:                                  # far above: named, not drawn (it would flatten the curve)
            note = f"physical bound {bound.min():.0f}-{bound.max():.0f} mm: above the scale"
        nom = nominal_of(k)
        ax.axvline(nom, color="k", ls=":", lw=1, label=f"nominal ({nom:g})")
        for i, (label, height) in enumerate((reference or {}).items()):
            ax.axhline(height * 1e3, color=f"C{i + 1}", ls="-.", lw=1, label=label)
        ax.set_xlabel(key_label(k))
        ax.set_ylabel("CoG apex height [mm]")
        ax.set_title(f"{cfg.name}: optimal jump over {k}", fontsize=10)
        ax.legend(fontsize=8, title=note, title_fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        return fig
    k1, k2 = axes[0].key, axes[1].key
    H = np.full((len(axes[0].values), len(axes[1].values)), np.nan)
    failed = []
    for r in rows:
        if r["success"]:
            H[axes[0].values.index(r[k1]), axes[1].values.index(r[k2])] = r["jump_height_m"] * 1e3
        else:
            failed.append((r[k2], r[k1]))
    fig, ax = plt.subplots(figsize=(6.8, 5.0))
    if np.isfinite(H).any():
        im = ax.pcolormesh(axes[1].values, axes[0].values, H, shading="nearest", cmap="viridis")
        fig.colorbar(im, ax=ax, label="CoG apex height [mm]")
    else:
        ax.text(0.5, 0.5, "no point solved", transform=ax.transAxes, ha="center", va="center")
    if failed:
        ax.plot(*np.transpose(failed), "x", color="C3", ms=8, mew=1.5, ls="none", label="no solution")
    n2, n1 = nominal_of(k2), nominal_of(k1)
    inside = (min(axes[1].values) <= n2 <= max(axes[1].values)) and (min(axes[0].values) <= n1 <= max(axes[0].values))
    if inside:
        ax.plot(n2, n1, "*", color="w", mec="k", ms=13, ls="none", label=f"nominal ({n2:g}, {n1:g})")
    ax.set_xlabel(key_label(k2))
    ax.set_ylabel(key_label(k1))
    ax.set_title(f"{cfg.name}: optimal jump height" + ("" if inside else f" (nominal ({n2:g}, {n1:g}) off the grid)"),
                 fontsize=10)
    if failed or inside:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
