"""jumpopt.collocation against rockit on classic problems, same CasADi and IPOPT (issue 18 §2).

Bryson-Denham (a state constraint), the minimum-time rest-to-rest double integrator (bang-bang,
free final time) and the Goddard rocket (COPS; a singular arc, free final time), each at the same
number of intervals: jumpopt with Radau-3 and Hermite-Simpson, rockit with its Radau-3 direct
collocation. One run prints build (problem construction, transcription and solver creation;
rockit does the last two inside its solve call, so its build is that call less the nlpsol's own
time), the solve call's wall time, and the nlpsol's own wall time (``t_wall_total``: IPOPT and the
NLP's function evaluations) with IPOPT's iterations and the time per iteration: the comparison of
the solves themselves.

rockit is an optional benchmark dependency: ``pip install rockit-meco``.
Run: python benchmarks/rockit_side_by_side.py --repeat 5 --markdown docs/rockit-side-by-side.md
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase

ROOT = Path(__file__).resolve().parents[1]
IPOPT = {"tol": 1e-8, "print_level": 0, "max_iter": 3000}
GODDARD = {"h0": 1.0, "m0": 1.0, "g0": 1.0, "hc": 500.0, "vc": 620.0, "mc": 0.6, "tc": 3.5}   # COPS


@functools.cache
def _example(name):
    """An example script as a module (examples/ is not a package; loaded once, before any timing)."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, ROOT / "examples" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def goddard_constants():
    g = GODDARD
    return (0.5 * np.sqrt(g["g0"] * g["h0"]), 0.5 * g["vc"] * g["m0"] / g["g0"], g["tc"] * g["g0"] * g["m0"])


# ---------------------------------------------------------------------------------------------
# jumpopt
# ---------------------------------------------------------------------------------------------
def jumpopt_problem(name: str, N: int, sch: str, symbolic: str = "SX"):
    x2, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    di = ca.Function("f", [x2, u], [ca.vertcat(x2[1], u)])
    # record_time: IPOPT's own wall time in the stats
    prob = MultiPhaseProblem(symbolic=symbolic, solver_options={"record_time": True})
    if name == "bryson-denham":
        ph = Phase("p", di, N, 1.0, scheme=sch, running_cost=ca.Function("L", [x2, u], [0.5 * u ** 2]))
        ph.bound_states(None, 1 / 9, index=0)         # a state bound is a variable bound, not a row
        ph.add_boundary(lambda e: ca.vertcat(e.x0 - ca.DM([0, 1]), e.xf - ca.DM([0, -1])), 0.0, 0.0)
        prob.add_phase(ph)
        prob.set_objective(lambda ends: 0)
        guess = [Guess(1.0, np.array([0.0, 1.0]), np.zeros((2, 2)))]
    elif name == "minimum-time":
        ph = Phase("p", di, N, (0.1, 10.0), scheme=sch)
        ph.bound_controls(-1.0, 1.0)
        ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.DM([1, 0])), 0.0, 0.0)
        prob.add_phase(ph)
        prob.set_objective(lambda ends: ends[0].T)
        guess = [Guess(3.0, np.array([0.0, 1.0]), np.array([[0.0, 0.0], [1.0, 0.0]]))]
    else:                                   # the classic-problems example's Goddard rocket
        prob, guess = _example("classic_problems").goddard_problem(N, sch, problem=prob)
    return prob, guess


def evaluations(stats: dict) -> float:
    """Wall time of the NLP's function evaluations (objective, constraints, their derivatives) in a solve."""
    return sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))


def run_jumpopt(name, N, sch, symbolic="SX"):
    t = time.perf_counter()
    prob, guess = jumpopt_problem(name, N, sch, symbolic)
    made = time.perf_counter() - t
    sol = prob.solve(guess, IPOPT)
    st = sol.info["ipopt_stats"]
    value = sol.phases[0].T if name == "minimum-time" else sol.objective
    return {"build_s": made + sol.build_time, "solve_s": sol.solve_time, "iterations": sol.iterations,
            "ipopt_s": st.get("t_wall_total", np.nan), "value": float(value), "status": sol.status,
            "n_w": sol.n_variables, "n_g": prob.layout.n_g, "eval_s": evaluations(st)}


# ---------------------------------------------------------------------------------------------
# rockit
# ---------------------------------------------------------------------------------------------
def run_rockit(name, N, expand=False):
    from rockit import DirectCollocation, FreeTime, Ocp
    t = time.perf_counter()
    if name == "bryson-denham":
        ocp = Ocp(T=1.0)
        p, v, u = ocp.state(), ocp.state(), ocp.control()
        ocp.set_der(p, v)
        ocp.set_der(v, u)
        ocp.subject_to(ocp.at_t0(p) == 0)
        ocp.subject_to(ocp.at_t0(v) == 1)
        ocp.subject_to(ocp.at_tf(p) == 0)
        ocp.subject_to(ocp.at_tf(v) == -1)
        ocp.subject_to(p <= 1 / 9)
        ocp.add_objective(ocp.integral(0.5 * u ** 2))
    elif name == "minimum-time":
        ocp = Ocp(T=FreeTime(3.0))
        p, v, u = ocp.state(), ocp.state(), ocp.control()
        ocp.set_der(p, v)
        ocp.set_der(v, u)
        ocp.subject_to(-1 <= (u <= 1))
        ocp.subject_to(ocp.at_t0(p) == 0)
        ocp.subject_to(ocp.at_t0(v) == 0)
        ocp.subject_to(ocp.at_tf(p) == 1)
        ocp.subject_to(ocp.at_tf(v) == 0)
        ocp.set_initial(p, ocp.t / 3.0)
        ocp.add_objective(ocp.T)
    else:
        g = GODDARD
        c, dc, tmax = goddard_constants()
        ocp = Ocp(T=FreeTime(0.2))
        h, v, m, u = ocp.state(), ocp.state(), ocp.state(), ocp.control()
        drag = dc * v ** 2 * ca.exp(-g["hc"] * (h - g["h0"]) / g["h0"])
        ocp.set_der(h, v)
        ocp.set_der(v, (u - drag) / m - g["g0"] * (g["h0"] / h) ** 2)
        ocp.set_der(m, -u / c)
        ocp.subject_to(0 <= (u <= tmax))
        ocp.subject_to(h >= g["h0"])
        ocp.subject_to(v >= 0)
        ocp.subject_to(g["mc"] * g["m0"] <= (m <= g["m0"]))
        ocp.subject_to(ocp.at_t0(h) == g["h0"])
        ocp.subject_to(ocp.at_t0(v) == 0)
        ocp.subject_to(ocp.at_t0(m) == g["m0"])
        ocp.subject_to(ocp.at_tf(m) == g["mc"] * g["m0"])
        ocp.subject_to(0.01 <= (ocp.T <= 1.0))
        ocp.set_initial(h, 1 + 0.01 * ocp.t / 0.2)
        ocp.set_initial(m, 1 - 0.4 * ocp.t / 0.2)
        ocp.set_initial(u, tmax / 2)
        ocp.add_objective(-ocp.at_tf(h))
    ocp.solver("ipopt", {**{"ipopt." + k: v for k, v in IPOPT.items()}, "print_time": False, "ipopt.sb": "yes",
                         "record_time": True, "expand": expand})
    ocp.method(DirectCollocation(N=N, M=1, degree=3, scheme="radau"))
    made = time.perf_counter() - t
    t = time.perf_counter()
    sol = ocp.solve()                        # transcribes, creates the solver and solves
    call = time.perf_counter() - t
    st = sol.stats
    value = sol.value(ocp.T) if name == "minimum-time" else sol.value(ocp.objective)
    own = st.get("t_wall_total")
    # build: construction, transcription and solver creation (the solve call less the nlpsol's own time)
    return {"build_s": made + call - own, "solve_s": call, "iterations": st.get("iter_count"), "ipopt_s": own,
            "value": float(value), "status": st.get("return_status"),
            "n_w": getattr(sol.sol.opti_wrapper, "nx", None), "n_g": getattr(sol.sol.opti_wrapper, "ng", None),
            "eval_s": evaluations(st)}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3, help="solves per row; the fastest is reported")
    ap.add_argument("--markdown", help="also write the table to this file")
    a = ap.parse_args(argv)
    try:
        import rockit  # noqa: F401
        have_rockit = True
    except ImportError:
        have_rockit = False
        print("rockit is not installed (pip install rockit-meco): jumpopt rows only")
    rows = []
    _example("classic_problems")                 # its import is not the problem's build
    for name, N in (("bryson-denham", 40), ("minimum-time", 40), ("goddard", 50)):
        runs = [("jumpopt radau-3", run_jumpopt, (name, N, "radau-3")),
                ("jumpopt radau-3, MX", run_jumpopt, (name, N, "radau-3", "MX")),
                ("jumpopt hermite-simpson", run_jumpopt, (name, N, "hermite-simpson"))]
        if have_rockit:
            runs.append(("rockit radau-3", run_rockit, (name, N)))
            runs.append(("rockit radau-3, expand", run_rockit, (name, N, True)))
        for tool, fn, args in runs:
            rs = [fn(*args) for _ in range(a.repeat)]
            best = min(rs, key=lambda r: r["ipopt_s"])
            rows.append((name, N, tool, best))
            print(name, N, tool, {k: v for k, v in best.items()}, flush=True)
    L = ["| problem | N | tool | variables | constraints | build [s] | solve call [s] | nlpsol's own [s] "
         "| of which evaluations [s] | IPOPT iterations | ms per iteration | objective | status |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, N, tool, r in rows:
        per = 1e3 * r["ipopt_s"] / max(r["iterations"] or 1, 1)
        L.append(f"| {name} | {N} | {tool} | {r['n_w']} | {r['n_g']} | {r['build_s']:.3f} | {r['solve_s']:.3f} | "
                 f"{r['ipopt_s']:.4f} | {r['eval_s']:.4f} | {r['iterations']} | {per:.2f} | {r['value']:.6f} | "
                 f"{r['status']} |")
    L += ["", "Ratios of the nlpsol's own time (IPOPT and the NLP's evaluations), jumpopt radau-3 over rockit:", "",
          "| problem | over rockit's default (MX) | over rockit with expand (SX) |", "|---|---|---|"]
    own = {(name, tool): r["ipopt_s"] for name, _, tool, r in rows}
    for name in dict.fromkeys(n for n, *_ in rows):
        if (name, "rockit radau-3") in own:
            j = own[(name, "jumpopt radau-3")]
            default, expanded = own[(name, "rockit radau-3")], own[(name, "rockit radau-3, expand")]
            L.append(f"| {name} | {j / default:.2f} | {j / expanded:.2f} |")
    table = "\n".join(L)
    print(table)
    if a.markdown:
        command = "python benchmarks/rockit_side_by_side.py" + "".join(f" {x}" for x in (argv or sys.argv[1:]))
        text = (f"# jumpopt.collocation and rockit, side by side\n\nGenerated {time.strftime('%Y-%m-%d')} by "
                f"`{command}` (CasADi {ca.__version__}, the same IPOPT options for both; the fastest of "
                f"{a.repeat} solves per row).\n\n{NARRATIVE}\n{table}\n")
        tmp = a.markdown + ".tmp"
        with open(tmp, "w") as fh:
            fh.write(text)
        os.replace(tmp, a.markdown)


NARRATIVE = """Both tools transcribe the same problems at the same number of intervals into NLPs of about the
same size (columns 4-5): rockit's Radau-3 collocation holds one control per interval and adds
continuity rows; jumpopt's holds a control at every point (linear over the interval by default) and
shares the node between intervals. *build* is problem construction, transcription and solver creation;
*nlpsol's own* is IPOPT with the NLP's function evaluations (CasADi's `t_wall_total`), the solve
itself. rockit builds its NLP with CasADi's Opti in MX; its default evaluates the MX graph, and
`expand: true` turns it into SX as jumpopt's `symbolic="SX"` (the default) does. The `MX` rows are
jumpopt with `symbolic="MX"`: the difference between those rows and the default ones is the price
of evaluating MX graphs, the main reason rockit's default solve is slower. With SX on both sides
the evaluations are a small part of the solve (the column *of which evaluations*): the rest is
IPOPT's own work (MUMPS and its algorithm), about the same per iteration for both tools at these
sizes, so what remains between them is the number of iterations IPOPT takes on two slightly
different NLPs. The times are milliseconds: single runs vary by tens of per cent, and the ratios
below are of one run.
"""


if __name__ == "__main__":
    main()
