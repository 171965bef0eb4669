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
Run: python benchmarks/rockit_side_by_side.py [--repeat 3] [--markdown FILE]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase

IPOPT = {"tol": 1e-8, "print_level": 0, "max_iter": 3000}
GODDARD = {"h0": 1.0, "m0": 1.0, "g0": 1.0, "hc": 500.0, "vc": 620.0, "mc": 0.6, "tc": 3.5}   # COPS


def goddard_constants():
    g = GODDARD
    return (0.5 * np.sqrt(g["g0"] * g["h0"]), 0.5 * g["vc"] * g["m0"] / g["g0"], g["tc"] * g["g0"] * g["m0"])


# ---------------------------------------------------------------------------------------------
# jumpopt
# ---------------------------------------------------------------------------------------------
def jumpopt_problem(name: str, N: int, sch: str):
    x2, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    di = ca.Function("f", [x2, u], [ca.vertcat(x2[1], u)])
    prob = MultiPhaseProblem(solver_options={"record_time": True})     # IPOPT's own wall time in the stats
    if name == "bryson-denham":
        ph = Phase("p", di, N, 1.0, scheme=sch, running_cost=ca.Function("L", [x2, u], [0.5 * u ** 2]))
        ph.add_path(lambda x, u, z: x[0], -np.inf, 1 / 9)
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
    else:
        g = GODDARD
        c, dc, tmax = goddard_constants()
        x = ca.SX.sym("x", 3)
        drag = dc * x[1] ** 2 * ca.exp(-g["hc"] * (x[0] - g["h0"]) / g["h0"])
        f = ca.Function("f", [x, u], [ca.vertcat(x[1], (u - drag) / x[2] - g["g0"] * (g["h0"] / x[0]) ** 2, -u / c)])
        ph = Phase("p", f, N, (0.01, 1.0), scheme=sch, linear_controls=True)
        ph.bound_controls(0.0, tmax)
        ph.bound_states([g["h0"], 0.0, g["mc"] * g["m0"]], [np.inf, np.inf, g["m0"]])
        ph.add_boundary(lambda e: ca.vertcat(e.x0 - ca.DM([g["h0"], 0.0, g["m0"]]), e.xf[2] - g["mc"] * g["m0"]),
                        0.0, 0.0)
        prob.add_phase(ph)
        prob.set_objective(lambda ends: -ends[0].xf[0])
        tau = np.linspace(0, 1, 3)
        guess = [Guess(0.2, tau, np.column_stack([1 + 0.01 * tau, tau * (1 - tau), 1 - 0.4 * tau]),
                       np.full((3, 1), tmax / 2))]
    return prob, guess


def run_jumpopt(name, N, sch):
    t = time.perf_counter()
    prob, guess = jumpopt_problem(name, N, sch)
    made = time.perf_counter() - t
    sol = prob.solve(guess, IPOPT)
    st = sol.info["ipopt_stats"]
    value = sol.phases[0].T if name == "minimum-time" else sol.objective
    return {"build_s": made + sol.build_time, "solve_s": sol.solve_time, "iterations": sol.iterations,
            "ipopt_s": st.get("t_wall_total", np.nan), "value": float(value), "status": sol.status,
            "n_w": sol.n_variables}


# ---------------------------------------------------------------------------------------------
# rockit
# ---------------------------------------------------------------------------------------------
def run_rockit(name, N):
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
                         "record_time": True})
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
            "value": float(value), "status": st.get("return_status"), "n_w": None}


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
    for name, N in (("bryson-denham", 40), ("minimum-time", 40), ("goddard", 50)):
        runs = [("jumpopt radau-3", run_jumpopt, (name, N, "radau-3")),
                ("jumpopt hermite-simpson", run_jumpopt, (name, N, "hermite-simpson"))]
        if have_rockit:
            runs.append(("rockit radau-3", run_rockit, (name, N)))
        for tool, fn, args in runs:
            rs = [fn(*args) for _ in range(a.repeat)]
            best = min(rs, key=lambda r: r["ipopt_s"])
            rows.append((name, N, tool, best))
            print(name, N, tool, {k: v for k, v in best.items()}, flush=True)
    L = ["| problem | N | tool | build [s] | solve call [s] | nlpsol's own [s] | IPOPT iterations | ms per iteration "
         "| objective | status |", "|---|---|---|---|---|---|---|---|---|---|"]
    for name, N, tool, r in rows:
        per = 1e3 * r["ipopt_s"] / max(r["iterations"] or 1, 1)
        L.append(f"| {name} | {N} | {tool} | {r['build_s']:.3f} | {r['solve_s']:.3f} | {r['ipopt_s']:.4f} | "
                 f"{r['iterations']} | {per:.2f} | {r['value']:.6f} | {r['status']} |")
    print("\n".join(L))
    if a.markdown:
        with open(a.markdown, "w") as fh:
            fh.write("\n".join(L) + "\n")


if __name__ == "__main__":
    main()
