"""The fastest path to a verified optimal jump, per model (issue 16): IPOPT and FATROP on the default
configs (Hermite-Simpson 80 + 40, SX), IPOPT on them with the NLP's functions compiled and cached
(``configs/model_*_compiled.yaml``), and both on the fast configs (60 + 30 with the joint ranges held
between the points, compiled). 80 + 40 meets the doubled-mesh criterion (tests/test_jump.py); 60 + 30
sits at its 1 % threshold (docs/performance.md).

Each row is one cold solve in its own process, as ``jumpopt solve`` does it: the NLP built, then
solved from every guess of the config (``problem.guesses``), the best kept, then verified (replay,
friction cone, envelope, energy, tracked flight; ``jumpopt.check.verify``). For the compiled configs a
first process compiles the library into this run's cache, so the timed one loads it ("library
cached"). Per row: build time, the solver's time over all guesses, iterations and time per
iteration of each guess, the apex and the verdict. One run, this machine, one core per solve.

Run: python benchmarks/fastest_path.py [--markdown docs/fastest-path.md] [--configs model_a ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: config -> the solvers run on it (FATROP's compiled path is measured on 60 + 30)
CONFIGS = {"model_a": ("ipopt", "fatrop"), "model_a_compiled": ("ipopt",), "model_a_fast": ("ipopt", "fatrop"),
           "model_b": ("ipopt", "fatrop"), "model_b_compiled": ("ipopt",), "model_b_fast": ("ipopt", "fatrop")}


def _config(name: str, solver: str, cache: str):
    from jumpopt import load_config
    from jumpopt.config.schema import load_config_dict, to_yaml_dict
    cfg = load_config(ROOT / "configs" / f"{name}.yaml")
    d = to_yaml_dict(cfg)
    d["solver"]["name"] = solver
    d["solver"]["codegen_cache_dir"] = cache
    return load_config_dict(d, cfg.source)


def one(name: str, solver: str, cache: str, compile_only: bool) -> dict:
    from jumpopt.check.verify import verify
    from jumpopt.jump.problem import JumpProblem
    cfg = _config(name, solver, cache)
    t0 = time.perf_counter()
    jp = JumpProblem(cfg)
    if compile_only:
        jp.ocp.create_solver(cfg.solver.options)
        return {"compile_s": time.perf_counter() - t0}
    js = jp.solve()
    wall = time.perf_counter() - t0
    v = verify(js.trajectory, cfg)
    att = js.collocation.info["attempts"]
    return {"wall_s": wall, "build_s": js.collocation.build_time,
            "solve_s": sum(a["solve_time_s"] for a in att),
            "guesses": [{"guess": a["guess"], "iterations": a["iterations"], "solve_s": a["solve_time_s"],
                         "success": a["success"], "apex_mm": 1e3 * a["jump_height_m"]} for a in att],
            "apex_mm": 1e3 * js.apex_height_m, "success": js.success, "verified": v.passed,
            "failed": list(v.failed_checks), "mesh": f"{cfg.problem.stance_intervals} + {cfg.problem.flight_intervals}",
            "codegen": cfg.solver.codegen}


def run(name: str, solver: str, cache: str) -> dict:
    from jumpopt import load_config
    if load_config(ROOT / "configs" / f"{name}.yaml").solver.codegen:
        subprocess.run([sys.executable, __file__, "--one", name, solver, cache, "--compile-only"],
                       capture_output=True, text=True, cwd=ROOT)
    p = subprocess.run([sys.executable, __file__, "--one", name, solver, cache], capture_output=True, text=True,
                       cwd=ROOT)
    if p.returncode != 0:
        return {"config": name, "solver": solver, "error": p.stderr.strip()[-300:]}
    return {"config": name, "solver": solver, **json.loads(p.stdout.strip().splitlines()[-1])}


def table(rows: list[dict]) -> str:
    L = ["| config | solver | mesh | functions | build [s] | solver, all guesses [s] | per guess: iterations, "
         "ms/iteration | apex [mm] | verified |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            L.append(f"| {r['config']} | {r['solver']} | | | | | | | failed: {r['error'][-120:]} |")
            continue
        per = "; ".join(f"{g['guess']} {g['iterations']}, {1e3 * g['solve_s'] / max(g['iterations'], 1):.1f}"
                        + ("" if g["success"] else " (not converged)") for g in r["guesses"])
        verdict = "yes" if r["verified"] else "no: " + ", ".join(r["failed"]) if r["success"] else "no optimum"
        L.append(f"| {r['config']} | {r['solver'].upper()} | {r['mesh']} | "
                 f"{'compiled (cached)' if r['codegen'] else 'SX'} | {r['build_s']:.2f} | {r['solve_s']:.2f} | "
                 f"{per} | {r['apex_mm']:.1f} | {verdict} |")
    return "\n".join(L)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--one", nargs=3, metavar=("CONFIG", "SOLVER", "CACHE"), help=argparse.SUPPRESS)
    ap.add_argument("--compile-only", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS))
    ap.add_argument("--markdown", type=Path)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(*a.one, a.compile_only)))
        return
    rows = []
    with tempfile.TemporaryDirectory(prefix="jumpopt-codegen-") as cache:
        for name in a.configs:
            for solver in CONFIGS.get(name, ("ipopt", "fatrop")):
                rows.append(run(name, solver, cache))
                r = rows[-1]
                print(name, solver, r.get("solve_s"), r.get("apex_mm"), r.get("verified"), r.get("error", ""),
                      flush=True)
    text = table(rows)
    print(text)
    if a.markdown:
        import casadi as ca
        head = (f"# The fastest verified jump, per model and solver\n\nGenerated {time.strftime('%Y-%m-%d')} by "
                f"`python benchmarks/fastest_path.py --markdown {a.markdown}` (CasADi {ca.__version__}; one cold "
                "solve per row in its own process, every guess of the config, then `jumpopt.check.verify`; compiled "
                "rows load a library compiled by an earlier process of the same run). *build*: the NLP and "
                "the solver object (for FATROP also the stage-ordered NLP); *solver*: the sum over the "
                "guesses of the solver's own time.\n\n")
        a.markdown.write_text(head + text + "\n")
        (a.markdown.with_suffix(".json")).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
