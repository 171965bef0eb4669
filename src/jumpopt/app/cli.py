"""The ``jumpopt`` command: a thin layer over the same API the examples use (:mod:`jumpopt.app.solve`).

Exit status, by the trust level reached (planned, verified on the model, robust): 0 the level the command
assesses (solve, design, sweep: verified; track, compare: robust); 4 verified on the model but not robust;
3 planned but not verified (summary.json says which check); 1 the solver found no optimum (IPOPT failed,
or no shooting start succeeded); 2 bad input (one line on stderr naming what was wrong); 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM): nothing of the run is kept, except the finished starts of ``baseline``
and trials of ``track``, marked interrupted, and the finished points of ``sweep``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import signal
import sys
from importlib.metadata import version as _package_version
from pathlib import Path

import matplotlib

from jumpopt.app.baseline import run_baseline
from jumpopt.app.compare import compare
from jumpopt.app.exit_status import EXIT, exit_for_level
from jumpopt.app.export import export_status, run_export
from jumpopt.app.jump_files import GRIDS, TrajectoryFileError
from jumpopt.app.mujoco import MujocoMissing, run_mujoco
from jumpopt.app.result_folder import STOP, WRITE_ERRNOS, OutputError, ResultExistsError, refuse_over_input
from jumpopt.app.solve import run_solve
from jumpopt.app.statics import run_statics
from jumpopt.app.track import run_track
from jumpopt.check.trust import level_text
from jumpopt.collocation import SolverAborted
from jumpopt.collocation.codegen import CompilerError
from jumpopt.config.schema import (
    PAPER_SIMULATIONS_PER_START,
    PAPER_STARTS,
    Baseline,
    ConfigError,
    load_config,
    short_path,
)
from jumpopt.workers import SchedulerError, require_dask

MAX_MESSAGE = 300


class UsageError(ValueError):
    """Bad command-line input (exit 2)."""


def _default_out(cfg_path: str, sub: str) -> Path:
    return Path("results") / sub / Path(cfg_path).stem


def _count(name: str, value, lo: int = 1, hi: int = 10 ** 6):
    if value is not None and not lo <= value <= hi:
        raise UsageError(f"--{name} = {value}: expected an integer in {lo} ... {hi}")


def _integer(name: str, text: str | None, lo: int = 1, hi: int = 10 ** 6) -> int | None:
    """An option read as text (so that a word is one line, not argparse's usage) as a :func:`_count`ed integer."""
    if text is None:
        return None
    try:
        value = int(text)
    except ValueError:
        raise UsageError(f"--{name} = {text!r}: expected an integer in {lo} ... {hi}") from None
    _count(name, value, lo, hi)
    return value


def cmd_statics(args, stop) -> int:
    cfg = load_config(args.config)
    out = Path(args.out) if args.out else _default_out(args.config, "statics")
    res = run_statics(cfg, out, force=args.force)
    print(f"{cfg.name}: static power analysis, knee {res.knee_deg[0]:.0f}..{res.knee_deg[-1]:.0f} deg")
    print(f"{'knee [deg]':>10} {'hip [deg]':>9} {'P_A [W]':>8} {'P_B [W]':>8} {'reduction':>9}")
    step = max(1, len(res.knee_deg) // 10)
    for i in range(0, len(res.knee_deg), step):
        print(f"{res.knee_deg[i]:10.0f} {res.hip_deg[i]:9.2f} {res.power_with_spring_W[i]:8.3f} "
              f"{res.power_without_spring_W[i]:8.3f} {100 * res.reduction[i]:8.1f}%")
    print(f"max reduction {100 * res.max_reduction:.1f} % at knee {res.max_reduction_knee_deg:.0f} deg; "
          f"min {100 * res.min_reduction:.1f} %  ->  {out}/statics.json, statics.png")
    return EXIT["ok"]


def cmd_solve(args, stop) -> int:
    cfg = load_config(args.config)
    for section, task in (("hop", "hop"), ("landing", "jump_and_land")):
        default = type(getattr(cfg, section))()
        if cfg.problem.task != task and getattr(cfg, section) != default:
            print(f"jumpopt: note: the {section}: section is read only by problem.task = {task} "
                  f"(this config's task: {cfg.problem.task})", file=sys.stderr)
    out = Path(args.out) if args.out else _default_out(args.config, "solve")
    run = run_solve(cfg, out, force=args.force, warm_start=args.warm_start, refine_mesh=args.refine,
                    check=not args.no_verify, progress=True, csv_grid=args.csv_grid)
    status = run.exit_status
    if status == EXIT["solve_failed"]:
        solver = run.summary.get("solver", "ipopt").upper()
        print(f"jumpopt: solve failed: {solver} status {run.summary['status']} (summary in {out / 'summary.json'})",
              file=sys.stderr)
    elif status == EXIT["verification_failed"]:
        print(f"jumpopt: the optimum failed its verification: {', '.join(run.verification.failed_checks)} "
              f"(summary in {out / 'summary.json'})", file=sys.stderr)
    return status


def cmd_baseline(args, stop) -> int:
    _count("starts", args.starts)
    _count("workers", args.workers, hi=256)
    _count("seed", args.seed, lo=0, hi=2 ** 32 - 1)
    budget = _integer("budget", args.budget)
    cfg = load_config(args.config)
    if args.method:
        cfg = dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, method=args.method))
    if budget is not None:
        cfg = dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, max_simulations_per_start=budget))
    out = Path(args.out) if args.out else _default_out(args.config, "baseline")
    summary = run_baseline(cfg, out, force=args.force, starts=args.starts, workers=args.workers,
                           seed=args.seed, scheduler=args.scheduler, should_stop=stop)
    if summary.get("interrupted"):
        return EXIT["interrupted"]
    if not summary["success"]:
        return EXIT["solve_failed"]
    return EXIT["verification_failed"] if summary.get("verified") is False else EXIT["ok"]


def cmd_track(args, stop) -> int:
    _count("trials", args.trials, lo=0)
    _count("workers", args.workers, hi=256)
    _count("seed", args.seed, lo=0, hi=2 ** 32 - 1)
    refuse_over_input(args.out, args.result_dir)
    hops = _integer("hops", args.hops, lo=1, hi=1000)
    res = run_track(args.result_dir, out=args.out, force=args.force, trials=args.trials, seed=args.seed,
                    workers=args.workers, scheduler=args.scheduler, should_stop=stop, hops=hops)
    if res["interrupted"]:
        return EXIT["interrupted"]
    t = res["trust"]
    status = exit_for_level(t["level"], "robust" if res["trials"]["requested"] else "verified")
    if status != EXIT["ok"]:
        print(f"jumpopt: trust level: {level_text(t)}", file=sys.stderr)
    return status


def cmd_export(args, stop) -> int:
    rate = None
    if args.rate_hz is not None:
        try:
            rate = float(args.rate_hz)
        except ValueError:
            raise UsageError(f"--rate-hz = {args.rate_hz!r}: expected a rate in Hz (a number)") from None
    info = run_export(args.result_dir, out=args.out, force=args.force, rate_hz=rate, fmt=args.format)
    ok, why = export_status(info)
    if not ok:
        print(f"jumpopt: {why}", file=sys.stderr)
        return EXIT["verification_failed"]
    return EXIT["ok"]


def cmd_mujoco(args, stop) -> int:
    if args.video and "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"          # offscreen rendering without a display (the CLI owns the process)
    hops = _integer("hops", args.hops, lo=1, hi=1000)
    refuse_over_input(args.out, args.result_dir)
    res = run_mujoco(args.result_dir, out=args.out, force=args.force, video=args.video, hops=hops)
    if not res["passed"]:
        bad = [k for k, c in res["checks"].items() if not c["passed"]]
        print(f"jumpopt: the MuJoCo checks failed: {', '.join(bad)}", file=sys.stderr)
        return EXIT["verification_failed"]
    return EXIT["ok"]


def cmd_compare(args, stop) -> int:
    _count("baseline-starts", args.baseline_starts)
    _count("baseline-budget", args.baseline_budget)
    cfgs = [load_config(p) for p in args.configs]
    if args.baseline_budget:
        cfgs = [dataclasses.replace(c, baseline=dataclasses.replace(
            c.baseline, max_simulations_per_start=args.baseline_budget)) for c in cfgs]
    out = Path(args.out) if args.out else Path("results") / "compare"
    _count("track-trials", args.track_trials, lo=0)
    if args.body_band_deg is not None and not 0 <= args.body_band_deg <= 180:
        raise UsageError(f"--body-band-deg = {args.body_band_deg}: expected a number in 0 ... 180")
    result = compare(cfgs, args.configs, out, force=args.force, baseline_starts=args.baseline_starts,
                     track_trials=args.track_trials, body_band_deg=args.body_band_deg, should_stop=stop,
                     paper_class=args.paper_class, land=args.land)
    if result["ok"]:
        return EXIT["ok"]
    bad = [f"{m['name']}: {level_text(m['trust'])}" for m in result["models"] if m["exit_status"]]
    print(f"jumpopt: trust levels: {'; '.join(bad)}", file=sys.stderr)
    return result["exit_status"]


def cmd_design(args, stop) -> int:
    from jumpopt.app.design import run_design
    cfg = load_config(args.config)
    out = Path(args.out) if args.out else _default_out(args.config, "design")
    summary = run_design(cfg, out, force=args.force)
    if not summary["success"]:
        print(f"jumpopt: the co-design failed: IPOPT status {summary['status']} (summary in {out / 'summary.json'})",
              file=sys.stderr)
        return EXIT["solve_failed"]
    if summary.get("verified") is False:
        print(f"jumpopt: the co-designed jump failed its verification: "
              f"{', '.join(summary['verification']['failed_checks'])}", file=sys.stderr)
        return EXIT["verification_failed"]
    return EXIT["ok"]


def cmd_sweep(args, stop) -> int:
    from jumpopt.app.sweep import run_sweep
    _count("workers", args.workers, hi=256)
    cfg = load_config(args.config)
    out = Path(args.out) if args.out else _default_out(args.config, "sweep")
    reference = {}
    for path in args.mark or []:
        from jumpopt.jump.problem import JumpProblem
        other = load_config(path)
        js = JumpProblem(other).solve("auto")
        if js.success:
            reference[f"{other.name} ({js.apex_height_m * 1e3:.0f} mm)"] = js.apex_height_m
    summary = run_sweep(cfg, args.set, out, force=args.force, workers=args.workers or 1, scheduler=args.scheduler,
                        check=not args.no_verify, reference=reference)
    if summary["interrupted"]:
        return EXIT["interrupted"]
    if summary["successful"] < summary["points"]:
        print(f"jumpopt: {summary['points'] - summary['successful']} of {summary['points']} sweep points have no "
              f"optimum (sweep.csv)", file=sys.stderr)
        return EXIT["solve_failed"]
    if not args.no_verify and summary["verified"] < summary["points"]:
        print(f"jumpopt: {summary['points'] - summary['verified']} of {summary['points']} sweep points failed their "
              f"verification (sweep.csv)", file=sys.stderr)
        return EXIT["verification_failed"]
    return EXIT["ok"]


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Each option's default once: its own "(default: ...)" where the help names one (a config key), else the
    parser's value; none for flags and for options whose default is the config's."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "(default" in text or action.default in (None, False, argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


#: where the top-level help sends a reader for defaults
DEFAULTS_NOTE = ("Defaults: each command's own --help lists its options' defaults; a config key's default, unit\n"
                 "and provenance are in docs/config-reference.md (python -m jumpopt.config.reference).")


#: the commands that keep what finished when stopped (marked interrupted; they poll their stop between
#: trials or starts): for the others a stop refuses the commit, and sweep records no point after it
#: (app.result_folder.STOP)
KEEPS_WHAT_FINISHED = frozenset({"track", "baseline"})


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jumpopt", description=__doc__.split("\n\n")[0].replace("``", ""),
                                epilog=__doc__.split("\n\n")[1].replace("``", "") + "\n\n" + DEFAULTS_NOTE,
                                formatter_class=_Formatter)
    p.add_argument("--version", action="version", version=f"jumpopt {_package_version('jumpopt')}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name, help_, func):
        s = sub.add_parser(name, help=help_, description=help_, formatter_class=_Formatter)
        s.set_defaults(func=func)
        return s

    def out_force(s, default):
        s.add_argument("--out", metavar="DIR", default=None,
                       help=f"result folder (default: {default})")
        s.add_argument("--force", action="store_true", help="replace an existing result folder whole")

    s = command("statics", "static posture power analysis (paper §III)", cmd_statics)
    s.add_argument("config", help="YAML config")
    out_force(s, "results/statics/<config name>")

    s = command("solve", "the optimum of the config's problem.task (jump, jump_and_land or hop) by multi-phase "
                "direct collocation (IPOPT; FATROP for the jump), verified", cmd_solve)
    s.add_argument("config", help="YAML config")
    out_force(s, "results/solve/<config name>")
    s.add_argument("--warm-start", metavar="DIR", help="a result folder (its trajectory.csv) as the initial guess")
    s.add_argument("--refine", action="store_true",
                   help="also solve on a mesh twice as fine and check how much the height moves")
    s.add_argument("--no-verify", action="store_true", help="skip the verification (re-simulation and checks)")
    s.add_argument("--csv-grid", choices=GRIDS, default="fine",
                   help="trajectory.csv rows: a fine resample, or the collocation points themselves")

    s = command("baseline", "the paper's B-spline torques: single shooting with multistart, or solved by "
                            "collocation", cmd_baseline)
    s.add_argument("config", help="YAML config")
    s.add_argument("--method", choices=("shooting", "collocation"),
                   help="how the B-spline class is solved (default: baseline.method)")
    s.add_argument("--starts", type=int, metavar="N",
                   help=f"number of starts (default: baseline.starts = {Baseline.starts}, about ten minutes on 2 "
                        f"cores with the default budget; the paper's scale: {PAPER_STARTS})")
    s.add_argument("--budget", metavar="N",
                   help=f"simulations per start (default: baseline.max_simulations_per_start = "
                        f"{Baseline.max_simulations_per_start}; the paper's scale: {PAPER_SIMULATIONS_PER_START}, "
                        "fmincon's MaxFunctionEvaluations)")
    s.add_argument("--workers", type=int, metavar="W", help="parallel processes (default: baseline.workers)")
    s.add_argument("--seed", type=int, metavar="S", help="seed of the Sobol starts (default: baseline.seed)")
    s.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address (pip install -e '.[dask]')")
    out_force(s, "results/baseline/<config name>")

    s = command("track", "a solved jump executed by the tracking controller of eq. (26), nominal and under "
                         "model mismatch (a hop folder: a series of hops)", cmd_track)
    s.add_argument("result_dir", metavar="RESULT_DIR",
                   help="a result folder of jumpopt solve (or of one compared model)")
    s.add_argument("--trials", type=int, metavar="N", help="mismatched trials (default: tracking.trials)")
    s.add_argument("--seed", type=int, metavar="S", help="seed of the mismatch draws (default: tracking.seed)")
    s.add_argument("--workers", type=int, metavar="W", help="parallel processes (default: tracking.workers)")
    s.add_argument("--hops", metavar="N",
                   help="a hop folder's series: hops from its apex (default: tracking.hops)")
    s.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address (pip install -e '.[dask]')")
    out_force(s, "RESULT_DIR/tracking")

    s = command("mujoco", "a solved jump tracked in MuJoCo (an independent engine), against the plan (a hop folder: "
                          "a series of hops)", cmd_mujoco)
    s.add_argument("result_dir", metavar="RESULT_DIR", help="a result folder of jumpopt solve (a jump, a landing or "
                                                            "a hop)")
    s.add_argument("--video", action="store_true", help="also render mujoco.gif offscreen (needs OpenGL)")
    s.add_argument("--hops", metavar="N",
                   help="a hop folder's series: hops from its apex (default: tracking.hops)")
    out_force(s, "RESULT_DIR/mujoco")

    s = command("export", "the table a robot's controller runs: per tick the reference angles and rates and the "
                          "feed-forward torques of eq. (26), the gains, the phase switch and the envelope", cmd_export)
    s.add_argument("result_dir", metavar="RESULT_DIR", help="a result folder of jumpopt solve (or of one compared "
                                                            "model)")
    s.add_argument("--rate-hz", metavar="HZ",
                   help="control rate (default: the config's tracking.controller.sample_time_ms)")
    s.add_argument("--format", default="csv", metavar="FORMAT",
                   help="csv, json or c-header (default: csv)")
    out_force(s, "RESULT_DIR/export")

    s = command("design", "the jump and the free design quantities (design.free) optimised together, "
                          "against the nominal design", cmd_design)
    s.add_argument("config", help="YAML config with a design section")
    out_force(s, "results/design/<config name>")

    s = command("sweep", "the optimal jump over a 1-D or 2-D grid of config values (resumable)", cmd_sweep)
    s.add_argument("config", help="YAML config")
    s.add_argument("--set", action="append", required=True, metavar="KEY=START:STOP:N",
                   help="a dotted config key with a number, e.g. robot.spring.stiffness_N_per_mm=0:5:11 "
                        "(twice for a 2-D grid)")
    s.add_argument("--workers", type=int, metavar="W", help="parallel processes, each a piece of the grid")
    s.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address (pip install -e '.[dask]')")
    s.add_argument("--mark", action="append", metavar="CONFIG",
                   help="also solve this config and mark its height on the figure (e.g. configs/model_b.yaml)")
    s.add_argument("--no-verify", action="store_true", help="skip each point's verification")
    s.add_argument("--out", metavar="DIR", default=None,
                   help="result folder (default: results/sweep/<config name>); a rerun resumes it")
    s.add_argument("--force", action="store_true", help="start the sweep afresh in a folder that holds another")

    s = command("compare", "Model A against Model B (or any configs), solved, verified, side by side", cmd_compare)
    s.add_argument("configs", nargs="+", metavar="CONFIG", help="YAML configs (distinct names)")
    out_force(s, "results/compare")
    s.add_argument("--baseline-starts", type=int, metavar="N",
                   help="also run the shooting baseline (the paper's class) with N starts")
    s.add_argument("--baseline-budget", type=int, metavar="N",
                   help="simulations per shooting start (default: baseline.max_simulations_per_start)")
    s.add_argument("--paper-class", action="store_true",
                   help="also solve the paper's B-spline class by collocation (the decomposition table)")
    s.add_argument("--track-trials", type=int, metavar="N",
                   help="mismatched tracking trials per model (default: tracking.trials; 0: nominal only)")
    s.add_argument("--land", action="store_true",
                   help="also solve each config's jump through touchdown and a landing to rest (problem.task: "
                        "jump_and_land, the same robot): the landing rows")
    s.add_argument("--body-band-deg", type=float, default=30.0, metavar="DEG",
                   help="also solve with the body angle within +-DEG (0: skip)")
    return p


def _one_line(exc) -> str:
    # a long word (a path) cut in the middle, so its start and its file name stay readable
    text = " ".join(w if len(w) <= 100 else short_path(w, 100) for w in str(exc).split())
    # "jumpopt: error: " (16) + the text stays under MAX_MESSAGE characters
    return text if len(text) < MAX_MESSAGE - 16 else text[:MAX_MESSAGE - 21] + " ..."


class _Stderr:
    """sys.stderr while a command runs: CasADi's warning that an interrupt stopped IPOPT (written in pieces)
    is left out once the run was signalled, since the command says so in its own one line."""

    def __init__(self, stream, stopped):
        self._stream, self._stopped, self._line = stream, stopped, None

    def write(self, text: str) -> int:
        if self._line is None and not text.startswith("CasADi - "):
            return self._stream.write(text)
        self._line = (self._line or "") + text
        if "\n" in self._line:
            line, self._line = self._line, None
            if not (self._stopped() and "KeyboardInterruptException" in line):
                self._stream.write(line)
        return len(text)

    def close_line(self) -> None:
        if self._line is not None:
            self._stream.write(self._line)
            self._line = None

    def __getattr__(self, name):
        return getattr(self._stream, name)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    hit = {"n": 0, "signal": None}

    def on_signal(signum, frame):
        # the first Ctrl-C or SIGTERM stops the run (CasADi turns it into an aborted solve, the pool's
        # workers are terminated, the staging folder removed); a second one while the run cleans up ends
        # the process at once (the next run on its folder removes what it left)
        hit["n"] += 1
        hit["signal"] = hit["signal"] or signum
        if args.command not in KEEPS_WHAT_FINISHED:
            STOP.requested = True      # no result is committed after this, whatever C code did with the raise
        if hit["n"] > 1:
            os._exit(status_of_signal())
        raise KeyboardInterrupt

    def stop() -> bool:
        return hit["n"] > 0

    def status_of_signal() -> int:
        return EXIT["terminated"] if hit["signal"] == signal.SIGTERM else EXIT["interrupted"]

    def interrupted() -> int:
        what = "terminated by SIGTERM" if hit["signal"] == signal.SIGTERM else "interrupted"
        print(f"jumpopt: {what} (nothing of this run was kept)", file=sys.stderr)
        return status_of_signal()

    matplotlib.use("Agg")            # the CLI draws into files only
    STOP.requested = False
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    stderr = sys.stderr
    sys.stderr = _Stderr(stderr, stop)
    try:
        if getattr(args, "scheduler", None):     # an optional dependency missing: before anything is written
            require_dask(args.scheduler)
        status = args.func(args, stop)
        # a command that keeps what finished (baseline, track, sweep) says "interrupted": by which signal
        return status_of_signal() if status == EXIT["interrupted"] else status
    except (ConfigError, UsageError, ResultExistsError, OutputError, TrajectoryFileError, SchedulerError,
            MujocoMissing) as exc:
        print(f"jumpopt: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT["bad_input"]
    except CompilerError as exc:
        print(f"jumpopt: error: solver.codegen = true: {_one_line(exc)}", file=sys.stderr)
        return EXIT["bad_input"]
    except KeyboardInterrupt:
        return interrupted()
    except SolverAborted as exc:
        if stop():
            return interrupted()
        print(f"jumpopt: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT["solve_failed"]
    except OSError as exc:
        if stop():
            return interrupted()
        # a failed write of a result is an OutputError (app.result_folder.write_error): what is left is a read
        verb = "write" if exc.errno in WRITE_ERRNOS else "read"
        where = f" {short_path(os.fsdecode(exc.filename))!r}" if exc.filename else ""
        print(f"jumpopt: error: cannot {verb}{where}: {_one_line(exc.strerror or exc)}", file=sys.stderr)
        return EXIT["bad_input"]
    except Exception:
        if stop():            # an interrupt surfaced through a CasADi call as another exception
            return interrupted()
        raise
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        STOP.requested = False         # after the handlers are restored: no signal of this run can set it again
        sys.stderr.close_line()
        sys.stderr = stderr


if __name__ == "__main__":
    raise SystemExit(main())
