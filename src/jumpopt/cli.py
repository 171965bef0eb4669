"""The ``jumpopt`` command: a thin layer over the same API the examples use.

    jumpopt statics CONFIG [--out DIR] [--force]
    jumpopt solve CONFIG [--out DIR] [--force] [--warm-start DIR] [--refine] [--no-verify]
    jumpopt baseline CONFIG [--starts N] [--workers W] [--seed S] [--scheduler ADDR] [--out DIR] [--force]
    jumpopt compare CONFIG [CONFIG ...] [--out DIR] [--baseline-starts N] [--force]

Bad input exits with status 2 and one line; a failed solve writes its summary and exits 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .collocation.codegen import CompilerError
from .config import ConfigError, load_config
from .results import ResultExistsError


class UsageError(ValueError):
    """Bad command-line input (exit 2)."""


def _default_out(cfg_path: str, sub: str) -> Path:
    return Path("results") / sub / Path(cfg_path).stem


def cmd_statics(args) -> int:
    from .outputs import write_statics
    cfg = load_config(args.config)
    out = Path(args.out) if args.out else _default_out(args.config, "statics")
    res = write_statics(cfg, out, force=args.force)
    print(f"{cfg.name}: static power analysis, knee {res.knee_deg[0]:.0f}..{res.knee_deg[-1]:.0f} deg")
    print(f"{'knee [deg]':>10} {'hip [deg]':>9} {'P_A [W]':>8} {'P_B [W]':>8} {'reduction':>9}")
    step = max(1, len(res.knee_deg) // 10)
    for i in range(0, len(res.knee_deg), step):
        print(f"{res.knee_deg[i]:10.0f} {res.hip_deg[i]:9.2f} {res.power_with_spring_W[i]:8.3f} "
              f"{res.power_without_spring_W[i]:8.3f} {100 * res.reduction[i]:8.1f}%")
    print(f"max reduction {100 * res.max_reduction:.1f} % at knee {res.max_reduction_knee_deg:.0f} deg; "
          f"min {100 * res.min_reduction:.1f} %  ->  {out}/statics.json, statics.png")
    return 0


def cmd_solve(args) -> int:
    from .outputs import solve_and_write
    cfg = load_config(args.config)
    out = Path(args.out) if args.out else _default_out(args.config, "solve")
    summary = solve_and_write(cfg, out, force=args.force, warm_start=args.warm_start,
                              refine=args.refine, verify=not args.no_verify, progress=True)
    return 0 if summary["success"] else 1


def cmd_baseline(args) -> int:
    from .outputs import baseline_and_write
    cfg = load_config(args.config)
    out = Path(args.out) if args.out else _default_out(args.config, "baseline")
    for name in ("starts", "workers"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise UsageError(f"--{name} = {v}: expected an integer >= 1")
    summary = baseline_and_write(cfg, out, force=args.force, starts=args.starts, workers=args.workers,
                                 seed=args.seed, scheduler=args.scheduler)
    if summary["interrupted"]:
        return 130
    return 0 if summary["success"] else 1


def cmd_compare(args) -> int:
    from .compare import compare_and_write
    cfgs = [load_config(p) for p in args.configs]
    out = Path(args.out) if args.out else Path("results") / "compare"
    if args.baseline_starts is not None and args.baseline_starts < 1:
        raise UsageError(f"--baseline-starts = {args.baseline_starts}: expected an integer >= 1")
    result = compare_and_write(cfgs, args.configs, out, force=args.force,
                               baseline_starts=args.baseline_starts)
    return 0 if all(e["success"] for e in result["models"]) else 1


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="jumpopt", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("statics", help="static posture power analysis (paper §III)")
    s.add_argument("config")
    s.add_argument("--out")
    s.add_argument("--force", action="store_true", help="overwrite an existing result")
    s.set_defaults(func=cmd_statics)

    s = sub.add_parser("solve", help="optimal jump by multi-phase direct collocation (IPOPT)")
    s.add_argument("config")
    s.add_argument("--out")
    s.add_argument("--force", action="store_true")
    s.add_argument("--warm-start", metavar="DIR", help="a result folder (trajectory.csv) as initial guess")
    s.add_argument("--refine", action="store_true", help="also solve on a mesh twice as fine")
    s.add_argument("--no-verify", action="store_true", help="skip the re-simulation check")
    s.set_defaults(func=cmd_solve)

    s = sub.add_parser("baseline", help="the paper's B-spline single shooting with multistart")
    s.add_argument("config")
    s.add_argument("--starts", type=int)
    s.add_argument("--workers", type=int)
    s.add_argument("--seed", type=int)
    s.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler address (jumpopt[dask])")
    s.add_argument("--out")
    s.add_argument("--force", action="store_true")
    s.set_defaults(func=cmd_baseline)

    s = sub.add_parser("compare", help="Model A against Model B (or any configs)")
    s.add_argument("configs", nargs="+")
    s.add_argument("--out")
    s.add_argument("--baseline-starts", type=int)
    s.add_argument("--force", action="store_true")
    s.set_defaults(func=cmd_compare)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, UsageError, ResultExistsError) as exc:
        print(f"jumpopt: error: {exc}", file=sys.stderr)
        return 2
    except CompilerError as exc:
        print(f"jumpopt: error: solver.codegen = true: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("jumpopt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
