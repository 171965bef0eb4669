"""Write docs/reliability.md: the promise, the classes of bad input and faults covered, and a table of the
fault tests generated from the tests themselves (class, case count, what is asserted).

    python benchmarks/reliability_doc.py --markdown docs/reliability.md

The cases are collected by pytest (``--collect-only``, the marked suite included); a test id
``name[<class>-<case>]`` counts towards ``<class>``, named by its module's ``CLASSES``; the first round's
fault tests (``tests/test_faults.py``), the script-pool tests (class 8) and the baseline-progress tests
(class 9) count by module. What each class's cases assert is :data:`ASSERTED`.
"""

from __future__ import annotations

import argparse
import ast
import os
import re
import subprocess
import sys
import tempfile
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: module -> (class, title) for modules whose cases all belong to one class
BY_MODULE = {"tests/test_faults.py": ("0", "bad config and command-line input (the first round)"),
             "tests/test_script_pool.py": ("8", "a library call never hangs a plain script"),
             "tests/test_baseline_progress.py": ("9", "long work shows progress")}
#: modules whose test ids carry their class ("<class>-<case>") and whose CLASSES names them
BY_ID = ("tests/test_input_faults.py", "tests/test_process_faults.py")
_BAD = ("exit 2; one stderr line under 300 characters naming what is wrong; no traceback; the earlier result "
        "byte-identical")
#: what the cases of each class assert (each test's own assertions say it in code)
ASSERTED = {"0": _BAD, "1": _BAD + "; the folder read as input unchanged", "2": _BAD + "; the sweep folder unchanged",
            "3": "exit 2 and one line naming the folder and the other writer's pid; the earlier result "
                 "byte-identical; the holder's lock released when it exits",
            "4": _BAD + "; refused before the first solve", "5": _BAD + "; what to install named; no folder left",
            "6": "exit 2; one line under 300 characters saying read or write, the path cut in the middle; "
                 "a legal 250-character folder name works",
            "7": "exit 143 (130 for Ctrl-C); no staging folder or lock left; pool workers gone, no BrokenPipeError; "
                 "the earlier result byte-identical; what a kill -9 left is cleaned by the next run",
            "8": "the README's API snippet finishes as a plain script; no pool from an unguarded main script, a "
                 "one-line note instead; few tasks run in this process",
            "9": "the bar moves inside a start (simulations, best height, ETA) in a pool and in this process; a bad "
                 "--budget is one line, exit 2; --help states the defaults and the paper's scale"}

PROMISE = """Every bad input gets exit status 2 and one line under 300 characters on stderr naming the key,
the file, the row or the column, the value and what was expected; no traceback; nothing earlier lost (an
earlier result byte-identical). A signal leaves no half-written folder and no live child: Ctrl-C exits 130,
SIGTERM 143; a later run cleans what a `kill -9` left. Results are written whole (a staging folder swapped
in under the folder's lock) and replaced only with `--force`; a second writer is refused."""


def collect(modules) -> list[str]:
    r = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-m", "", "-p", "no:xdist",
                        "-o", "addopts=", *modules], cwd=ROOT, capture_output=True, text=True)
    if r.returncode not in (0, 5):
        raise SystemExit(f"pytest --collect-only failed ({r.returncode}):\n{r.stdout[-2000:]}{r.stderr[-2000:]}")
    return [line.strip() for line in r.stdout.splitlines() if "::" in line]


def module_info(path: str) -> tuple[str, dict]:
    """(the module docstring's first paragraph, its CLASSES)."""
    tree = ast.parse((ROOT / path).read_text())
    doc = (ast.get_docstring(tree) or "").split("\n\n")[0].replace("\n", " ")
    classes = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "CLASSES" for t in node.targets):
            classes = ast.literal_eval(node.value)
    return doc, classes


def table(ids: list[str]) -> list[str]:
    counts, titles = Counter(), {}
    for path in BY_ID:
        titles.update(module_info(path)[1])
    for k, title in BY_MODULE.values():
        titles[k] = title
    for nodeid in ids:
        path = nodeid.split("::")[0]
        if path in BY_MODULE:
            counts[BY_MODULE[path][0]] += 1
            continue
        m = re.search(r"\[(\d+)-[^\]]*\]$", nodeid)
        if path in BY_ID and m:
            counts[m.group(1)] += 1
    lines = ["| class | what | cases | what is asserted |", "|---|---|---|---|"]
    for k in sorted(titles, key=int):
        lines.append(f"| {k} | {titles[k]} | {counts[k]} | {ASSERTED[k]} |")
    lines.append(f"| | all | {sum(counts.values())} | |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", default="docs/reliability.md")
    args = ap.parse_args(argv)
    modules = [*BY_MODULE, *BY_ID]
    ids = collect(modules)
    text = "\n".join([
        "# Reliability", "",
        "_Generated by `python benchmarks/reliability_doc.py --markdown docs/reliability.md` from the fault tests "
        "themselves (pytest's collection, the marked suite included)._", "",
        "## The promise", "", PROMISE, "",
        "## The classes covered, and how each is tested", "",
        "Class 0 is the first round's (the config loader, the command line); classes 1-9 are issue 30's. "
        "A case is one parametrised test (its id names the class and the case: "
        "`pytest --collect-only -q -m '' tests/test_input_faults.py tests/test_process_faults.py` lists them).", "",
        *table(ids), "",
        "Cases that must be mid-work when signalled wait for a marker (the staging folder, a line of output), "
        "not a fixed time; those that start a full-size solve are in the marked suite (`pytest -m slow`).", ""])
    out = ROOT / args.markdown
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=".reliability-")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, out)
    print(f"-> {out} ({len(ids)} cases)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
