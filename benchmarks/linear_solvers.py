"""Where the solver's time goes on the jump: IPOPT's linear solvers and FATROP side by side (issue 16).

Each row is one solve in a fresh process (so SPRAL's OpenMP settings, which must be in the
environment before the library loads, apply to it alone, and IPOPT's own timing statistics,
printed from C, can be read): Model A and Model B (Hermite-Simpson 80 + 40, the deep guess) and two
known-optimum problems of the collocation layer (the Goddard rocket, the minimum-time double
integrator at 400 intervals). Per row: iterations, wall time, time per iteration, and IPOPT's own
breakdown (``print_timing_statistics``): the KKT factorisation, its back-solves, the function
evaluations, and the rest of IPOPT's algorithm. SPRAL runs with ``OMP_CANCELLATION=TRUE`` and
``OMP_PROC_BIND=TRUE`` (its documented requirement), with its default scaling and without
(``spral_scaling: none``: on the minimum-time problem its default matching-based scaling took 3 of
the solve's 3.2 s), on one and on two threads. FATROP (CasADi's plugin) solves the same transcription
in stage order (``solver.name: fatrop``, :mod:`jumpopt.collocation.stagewise`), its KKT solve the
Riccati recursion (FATROP's ``compute_sd_time``), with each node's rows on its stage state (the
default) and on the previous stage's copy (``node_rows: control``).

Run: python benchmarks/linear_solvers.py [--markdown docs/linear-solvers.md]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ("model_a", "model_b", "goddard", "minimum-time")
OMP = {"OMP_CANCELLATION": "TRUE", "OMP_PROC_BIND": "TRUE"}
#: FATROP: no linear solver of IPOPT's but CasADi's FATROP plugin on the stage-ordered NLP (its Riccati
#: recursion is the KKT solve; jumpopt.collocation.stagewise); its own options, not IPOPT's
FATROP = "FATROP (stage-ordered NLP, Riccati)"
SOLVERS = {"MUMPS": ({"linear_solver": "mumps"}, {}),
           "SPRAL (its default scaling), 1 thread": ({"linear_solver": "spral"}, {**OMP, "OMP_NUM_THREADS": "1"}),
           "SPRAL, no scaling, 1 thread": ({"linear_solver": "spral", "spral_scaling": "none"},
                                           {**OMP, "OMP_NUM_THREADS": "1"}),
           "SPRAL, no scaling, 2 threads": ({"linear_solver": "spral", "spral_scaling": "none"},
                                            {**OMP, "OMP_NUM_THREADS": "2"}),
           FATROP: ({"solver": "fatrop"}, {}),
           "FATROP, node rows on the controls": ({"solver": "fatrop", "node_rows": "control"}, {})}
#: a row that runs longer than this is stopped by IPOPT (max_wall_time) and reported as such
MAX_WALL_S = 300.0
TIMERS = {"overall": "OverallAlgorithm", "factorisation": "LinearSystemFactorization",
          "back-solves": "LinearSystemBackSolve", "symbolic": "LinearSystemSymbolicFactorization",
          "evaluations": "Function Evaluations"}


def one(problem: str, options: dict) -> dict:
    """Solve one problem (in this process) and return its numbers."""
    import casadi as ca
    import numpy as np
    fatrop = options.get("solver") == "fatrop"
    stage_options = {k: options[k] for k in ("node_rows",) if k in options}     # build_stagewise's keywords
    opts = {"print_level": 3, "print_timing_statistics": "yes", "max_wall_time": MAX_WALL_S, **options}
    if fatrop:
        opts = {"print_level": 0}
    t_build = time.perf_counter()
    if problem.startswith("model"):
        from jumpopt import load_config
        from jumpopt.config.schema import load_config_dict, to_yaml_dict
        from jumpopt.jump.problem import JumpProblem
        cfg = load_config(ROOT / "configs" / f"{problem}.yaml")
        if fatrop:
            d = to_yaml_dict(cfg)
            d["solver"]["name"] = "fatrop"
            cfg = load_config_dict(d, cfg.source)
        jp = JumpProblem(cfg)
        prob = jp.ocp
        prob.stage_options = stage_options
        js = jp.solve("deep", ipopt_options=opts)
        sol, value = js.collocation, js.apex_height_m
    else:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from rockit_side_by_side import jumpopt_problem
        prob, guess = jumpopt_problem(problem, 400 if problem == "minimum-time" else 200, "hermite-simpson")
        prob.solver = "fatrop" if fatrop else "ipopt"
        prob.stage_options = stage_options
        sol = prob.solve(guess, dict(opts, tol=1e-8, max_iter=3000))
        value = sol.phases[0].T if problem == "minimum-time" else -sol.objective
    out = {"iterations": sol.iterations, "solve_s": sol.solve_time, "status": sol.status, "value": float(value),
           "n_w": sol.n_variables, "n_g": sol.n_constraints, "build_s": sol.build_time,
           "wall_s": time.perf_counter() - t_build}
    if fatrop:      # FATROP's own timers: its search direction (the Riccati recursion) and the evaluations
        ft = sol.info["ipopt_stats"]["fatrop"]      # the solver's stats (FATROP's own timers among them)
        ev = sum(ft[k] for k in ("eval_hess_time", "eval_jac_time", "eval_cv_time", "eval_grad_time",
                                 "eval_obj_time"))
        out.update(fatrop={"overall": ft["time_total"], "kkt": ft["compute_sd_time"], "evaluations": ev})
    del ca, np
    return out


def run_row(problem: str, solver: str) -> dict:
    options, env = SOLVERS[solver]
    proc = subprocess.run([sys.executable, __file__, "--one", problem, json.dumps(options)],
                          capture_output=True, text=True, env={**os.environ, **env}, cwd=ROOT)
    out = proc.stdout
    if proc.returncode != 0:
        return {"problem": problem, "solver": solver, "status": f"failed: {proc.stderr.strip()[-200:]}"}
    row = json.loads(out.strip().splitlines()[-1])
    if "fatrop" in row:
        ft = row.pop("fatrop")
        row.update(problem=problem, solver=solver, t_overall=ft["overall"], t_factorisation=ft["kkt"],
                   **{"t_back-solves": 0.0}, t_evaluations=ft["evaluations"], t_symbolic=0.0)
        return row
    times = {}
    for name, label in TIMERS.items():     # the last solve's statistics block (the winning one here)
        hits = re.findall(rf"{label}\.*:\s+([0-9.]+) \(sys:\s+[0-9.]+ wall:\s+([0-9.]+)\)", out)
        times[name] = float(hits[-1][1]) if hits else float("nan")
    row.update(problem=problem, solver=solver, **{f"t_{k}": v for k, v in times.items()})
    return row


def table(rows: list[dict]) -> str:
    L = ["| problem | solver | variables | build [s] | iterations | solve [s] | per iteration [ms] | KKT: "
         "factorise + solve [ms/it] | evaluations [ms/it] | rest of the solver [ms/it] | result | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "iterations" not in r:
            L.append(f"| {r['problem']} | {r['solver']} | | | | | | | | | | {r['status']} |")
            continue
        n = max(r["iterations"], 1)
        rest = r["t_overall"] - r["t_factorisation"] - r["t_back-solves"] - r["t_evaluations"] - r["t_symbolic"]
        L.append(f"| {r['problem']} | {r['solver']} | {r['n_w']} | {r.get('build_s', float('nan')):.2f} | "
                 f"{r['iterations']} | {r['solve_s']:.2f} | "
                 f"{1e3 * r['solve_s'] / n:.1f} | {1e3 * (r['t_factorisation'] + r['t_back-solves']) / n:.1f} | "
                 f"{1e3 * r['t_evaluations'] / n:.1f} | {1e3 * rest / n:.1f} | "
                 f"{r['value']:.6g} | {r['status']} |")
    return "\n".join(L)


def header(markdown) -> str:
    import casadi as ca
    return ("# IPOPT's linear solvers, FATROP, and where the time goes\n\n"
            f"Generated {time.strftime('%Y-%m-%d')} by `python benchmarks/linear_solvers.py --markdown {markdown}` "
            f"(CasADi {ca.__version__}; one solve per row, each in its own process; the jump: Hermite-Simpson "
            "80 + 40 from the deep guess, the "
            "config's IPOPT options). The breakdown is IPOPT's own `print_timing_statistics` (wall "
            "clock): *linear solver* its LinearSystemFactorization and LinearSystemBackSolve timers "
            "together, *evaluations* the NLP's functions and derivatives, *rest* everything else "
            "IPOPT does (the symbolic factorisation, done once, is left out of all columns). With SPRAL "
            "the rest is IPOPT's own algebra, 1-3 ms per iteration here; with MUMPS it is 10 ms more: "
            "MUMPS's numerical factorisation is counted by neither linear-solver timer in this build "
            "(its two timers stay at 2.5 ms on the jump), so read MUMPS's linear solver as its column plus "
            "the rest less about 3 ms. FATROP rows: the same transcription in stage order "
            "(`solver.name: fatrop`), its own timers: *KKT* its search direction (the Riccati recursion, "
            "`compute_sd_time`), *evaluations* its function, gradient, Jacobian and Hessian calls; "
            "*variables* counts the point-ordered NLP (the stage-ordered one adds the copies).\n\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--one", nargs=2, metavar=("PROBLEM", "OPTIONS"), help=argparse.SUPPRESS)
    ap.add_argument("--markdown", type=Path)
    a = ap.parse_args()
    if a.one:
        print(json.dumps(one(a.one[0], json.loads(a.one[1]))))
        return
    rows = []
    for problem in PROBLEMS:
        for solver in SOLVERS:
            rows.append(run_row(problem, solver))
            r = rows[-1]
            print(problem, solver, r.get("iterations"), r.get("solve_s"), r.get("status"), flush=True)
    text = table(rows)
    print(text)
    if a.markdown:
        a.markdown.write_text(header(a.markdown) + text + "\n")


if __name__ == "__main__":
    main()
