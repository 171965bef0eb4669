"""Every generated file of README and docs/, and the command that writes it (issue 28 §6: numbers that are never
stale). A result number in README or docs/ comes from one of these commands; prose elsewhere that quotes one
points at the page that holds it, or sits in a dated log that names its commit and command (:data:`KEPT`).

    python benchmarks/regenerate.py --list              # the registry
    python benchmarks/regenerate.py --write-index       # docs/generators.md: the registry as a table
    python benchmarks/regenerate.py [--only PATH ...]   # run the commands, in order (each once)

The order matters: the README's comparison first (``jumpopt compare`` into results/compare, then
``jumpopt.app.report``, which writes the README's results block, docs/findings.md and the figures it copies), then
the pages that read results/compare, then the pages that solve for themselves, docs/generators.md last. Several
rows may share a command (one run writes them all): it runs once. The run stops on the first command that fails,
with its exit status. Costs are rough, on this project's 2-core machine.
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INDEX = "docs/generators.md"

COMPARE = ("jumpopt compare configs/model_a.yaml configs/model_b.yaml --paper-class --baseline-starts 6 "
           "--baseline-budget 300 --land --out results/compare --force")
REPORT = "python -m jumpopt.app.report results/compare/comparison.json README.md"
CONFIGS = "configs/model_a.yaml, configs/model_b.yaml"
CODE = "src/jumpopt"

#: (path, command, what it costs roughly, reads from): in the order they run
GENERATORS = [
    ("results/compare", COMPARE, "about 45 min (both models solved, tracked on 100 robots, MuJoCo, the body band, "
     "the B-spline class by collocation and by 6 shooting starts, each model landed)", f"{CONFIGS}, {CODE}"),
    ("README.md", REPORT, "seconds (the results block between its markers only)", "results/compare/comparison.json"),
    ("docs/findings.md", REPORT, "with README.md", "results/compare/comparison.json"),
    ("docs/figures/motion_strips.png", REPORT, "with README.md (copied)", "results/compare"),
    ("docs/figures/fig11_comparison.png", REPORT, "with README.md (copied)", "results/compare"),
    ("docs/figures/jumps.gif", REPORT, "with README.md (copied)", "results/compare"),
    ("docs/figures/model_a_tracking.png", REPORT, "with README.md (copied)", "results/compare/model_a/tracking"),
    ("docs/figures/model_a_heights.png", REPORT, "with README.md (copied)", "results/compare/model_a/tracking"),
    ("docs/figures/model_b_tracking.png", REPORT, "with README.md (copied)", "results/compare/model_b/tracking"),
    ("docs/figures/model_b_heights.png", REPORT, "with README.md (copied)", "results/compare/model_b/tracking"),
    ("docs/mujoco.md",
     "python benchmarks/mujoco_sim2sim.py results/compare/model_a results/compare/model_b --markdown docs/mujoco.md",
     "about a minute", "results/compare/model_a, results/compare/model_b (their plans and resolved configs)"),
    ("docs/landing.md", "python benchmarks/landing.py --markdown docs/landing.md --figures docs/figures",
     "about 20 min (per model the max-height landing, five soft landings, MuJoCo; Model A's rotor inertias)",
     f"configs/model_a_land.yaml, configs/model_b_land.yaml, {CODE}"),
    ("docs/hopping.md", "python benchmarks/hopping.py --markdown docs/hopping.md --figures docs/figures",
     "about 20 min (per model a periodic hop at 4 heights for each of 3 costs, each verified)",
     f"configs/model_a_hop.yaml, configs/model_b_hop.yaml, {CODE}"),
    ("docs/hop-tracking.md", "python benchmarks/hop_tracking.py --markdown docs/hop-tracking.md --figures docs/figures",
     "about 15 min (per model the periodic hop solved, 10 tracked hops on the nominal robot and 30 mismatched ones, "
     "the orbit's multipliers; each leg angle)", f"configs/model_a_hop.yaml, configs/model_b_hop.yaml, {CODE}"),
    ("docs/config-reference.md", "python -m jumpopt.config.reference > docs/config-reference.md", "seconds",
     "src/jumpopt/config/schema.py"),
    ("docs/reliability.md", "python benchmarks/reliability_doc.py --markdown docs/reliability.md", "seconds "
     "(pytest's collection of the fault tests)", "tests/test_faults.py, tests/test_input_faults.py, "
     "tests/test_process_faults.py, tests/test_script_pool.py, tests/test_baseline_progress.py"),
    ("docs/design.md", "python benchmarks/design_sweep.py --markdown docs/design.md "
     "--figure docs/figures/model_a_stiffness_sweep.png", "about 20 min (four 11-point sweeps, cold solves, "
     "two co-designs, a compile)", f"configs/model_a.yaml, configs/model_a_design.yaml, configs/model_b.yaml, {CODE}"),
    ("docs/figures/model_a_stiffness_sweep.png", "python benchmarks/design_sweep.py --markdown docs/design.md "
     "--figure docs/figures/model_a_stiffness_sweep.png", "with docs/design.md", "the sweeps of docs/design.md"),
    ("docs/gear-ratio.md", "python benchmarks/gear_design.py --markdown docs/gear-ratio.md",
     "about 8 min (500 s on its last run: the nominal, three starts, two re-solves)",
     f"configs/model_a_gear_design.yaml, {CODE}"),
    ("docs/tracking.md", "python benchmarks/tracking_margins.py --trials 100 --markdown docs/tracking.md",
     "about 30 min (each plan variant solved and tracked on 100 robots)", f"{CONFIGS}, {CODE}"),
    ("docs/flight-smoothing.md", "python benchmarks/flight_smoothing.py --markdown docs/flight-smoothing.md",
     "about 10 min", f"{CONFIGS}, {CODE}"),
    ("docs/fastest-path.md", "python benchmarks/fastest_path.py --markdown docs/fastest-path.md",
     "about 15 min (each row a cold solve in its own process, compiles included)",
     f"configs/model_*.yaml, *_compiled.yaml, *_fast.yaml, {CODE}"),
    ("docs/fastest-path.json", "python benchmarks/fastest_path.py --markdown docs/fastest-path.md",
     "with docs/fastest-path.md", "the rows of docs/fastest-path.md"),
    ("docs/linear-solvers.md", "python benchmarks/linear_solvers.py --markdown docs/linear-solvers.md",
     "about 15 min (each row a solve in its own process)", f"{CONFIGS}, configs/model_a_fatrop.yaml, {CODE}"),
    ("docs/bspline-class.md", "python benchmarks/bspline_class.py --starts 12 --workers 2 --budget 200",
     "about 30 min", f"{CONFIGS}, {CODE}"),
    ("docs/figures/bspline_time_to_height.png", "python benchmarks/bspline_class.py --starts 12 --workers 2 "
     "--budget 200", "with docs/bspline-class.md", "the shooting starts of docs/bspline-class.md"),
    ("docs/inferred-sensitivity.md", "python benchmarks/inferred_sensitivity.py",
     "about 45 min (2664 s on its last run)", f"{CONFIGS}, configs/base.yaml, {CODE}"),
    ("docs/shooting-families.md", "python benchmarks/shooting_families.py --samples 512 --budget 150 "
     "--weights 0 1000 --sqp-iterations 100", "about 75 min (4391 s on its last run)", f"configs/model_a.yaml, {CODE}"),
    ("docs/rockit-side-by-side.md",
     "python benchmarks/rockit_side_by_side.py --repeat 10 --markdown docs/rockit-side-by-side.md",
     "a few minutes; needs `pip install rockit-meco`", "jumpopt.collocation, rockit"),
    ("docs/performance.md", "python benchmarks/collocation.py --quick --markdown docs/performance.md",
     "about a minute (the block between its benchmark markers only; the rest of the page is a dated log)",
     f"{CONFIGS}, {CODE}"),
    (INDEX, "python benchmarks/regenerate.py --write-index", "instant", "benchmarks/regenerate.py"),
]

#: (page, why): pages that keep typed result numbers, on purpose
KEPT = [
    ("docs/measurements.md", "a dated measurement log: how each numerical choice of the jump NLP (and each modelling "
     "choice) was measured, on 2026-12-13/14, each section at the commit its heading names, reproduced by the "
     "commands its header names at that commit; today's defaults' numbers are the README's generated results"),
    ("docs/performance.md", "a dated measurement log (2026-12-13 to 2026-12-16, each section at the commits its "
     "heading names, the commands in its header) of where the time went and what moved it; its benchmark block is "
     "generated (above), and today's numbers are docs/fastest-path.md's and docs/linear-solvers.md's"),
    ("docs/shooting.md", "a dated log (2026-12-16, the commits and commands in its header) of the shooting "
     "baseline's gradient: the finite-difference table of `python benchmarks/fd_noise.py` and the measurements the "
     "shooting's changes rest on; today's numbers are the README's results and the generated pages it links"),
    ("README.md", "outside the results block, only the API tour's comments: 2.05 s is the minimum-time double "
     "integrator's analytic optimum (checked by tests/test_examples.py), ~1e-16 the round-off of its replay"),
    (INDEX, "the cost column above: rough planning figures for running each command, not results"),
]


def rows(only=None) -> list:
    if not only:
        return list(GENERATORS)
    known = {p for p, *_ in GENERATORS}
    unknown = [p for p in only if p not in known]
    if unknown:
        raise SystemExit(f"regenerate.py: --only {' '.join(unknown)}: not in the registry (python "
                         f"benchmarks/regenerate.py --list)")
    return [g for g in GENERATORS if g[0] in only]


def listing() -> str:
    w = max(len(p) for p, *_ in GENERATORS)
    out = []
    for p, cmd, cost, reads in GENERATORS:
        out.append(f"{p:<{w}}  {cmd}\n{'':<{w}}  cost: {cost}; reads: {reads}")
    return "\n".join(out)


def _cell(s: str) -> str:
    return s.replace("|", "\\|")


def index_markdown() -> str:
    """docs/generators.md, from the registry."""
    out = ["# Generated files and their commands", "",
           "_Generated by `python benchmarks/regenerate.py --write-index` from the registry in "
           "`benchmarks/regenerate.py`; `python benchmarks/regenerate.py` runs every command below in this order "
           "(`--only PATH` for some), and `tests/test_generated_docs.py` checks that each page names its command and "
           "that this page is current._", "",
           "Every result number in the README and in docs/ comes from one of these commands: a page below is "
           "written by its command (a README or performance.md block between its markers), and prose elsewhere that "
           "quotes a result points at the page that holds it. Rows that share a command are written by one run.", "",
           "| file | command | cost, roughly | reads |", "|---|---|---|---|"]
    for p, cmd, cost, reads in GENERATORS:
        link = f"[{p}]({Path(p).name})" if p.startswith("docs/") and p.endswith(".md") else f"`{p}`"
        out.append(f"| {link} | `{_cell(cmd)}` | {_cell(cost)} | {_cell(reads)} |")
    out += ["", "## Kept on purpose", "",
            "Pages that keep typed result numbers, and why (a dated log names its commit and the command that "
            "reproduces it; its numbers are of that commit, not of today's tree):", ""]
    out += [f"- `{p}`: {why}." for p, why in KEPT]
    return "\n".join(out) + "\n"


def run(selected: list) -> int:
    done = set()
    steps = [g for g in selected if not (g[1] in done or done.add(g[1]))]
    for i, (path, cmd, cost, _) in enumerate(steps, 1):
        also = [p for p, c, *_ in selected if c == cmd and p != path]
        print(f"[{i}/{len(steps)}] {path}{' (and ' + ', '.join(also) + ')' if also else ''}: {cmd}  ({cost})",
              flush=True)
        t = time.perf_counter()
        if cmd == "python benchmarks/regenerate.py --write-index":
            (ROOT / INDEX).write_text(index_markdown())
            status = 0
        elif ">" in shlex.split(cmd):             # stdout into the page: replaced only when the command succeeds
            argv = shlex.split(cmd)
            k = argv.index(">")
            target = ROOT / argv[k + 1]
            tmp = target.with_name(target.name + ".partial")
            with open(tmp, "w") as fh:
                status = subprocess.run(_python(argv[:k]), cwd=ROOT, stdout=fh).returncode
            if status == 0:
                tmp.replace(target)
            else:
                tmp.unlink()
        else:
            status = subprocess.run(_python(shlex.split(cmd)), cwd=ROOT).returncode
        if status != 0:
            print(f"regenerate.py: step {i} ({path}) failed with exit status {status}: {cmd}", file=sys.stderr)
            return status
        print(f"[{i}/{len(steps)}] {path}: done in {time.perf_counter() - t:.0f} s", flush=True)
    return 0


def _python(argv: list) -> list:
    """``python`` and ``jumpopt`` from this interpreter (the environment regenerate.py runs in)."""
    if argv and argv[0] == "python":
        return [sys.executable, *argv[1:]]
    if argv and argv[0] == "jumpopt":
        return [sys.executable, "-m", "jumpopt", *argv[1:]]
    return argv


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--list", action="store_true", help="print the registry")
    g.add_argument("--write-index", action="store_true", help=f"write {INDEX} from the registry")
    ap.add_argument("--only", nargs="+", metavar="PATH", help="run only the commands of these files")
    a = ap.parse_args(argv)
    if a.list:
        print(listing())
        return 0
    if a.write_index:
        (ROOT / INDEX).write_text(index_markdown())
        print(f"wrote {INDEX}")
        return 0
    return run(rows(a.only))


if __name__ == "__main__":
    sys.exit(main())
