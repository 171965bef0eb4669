"""The collocation layer on three classic optimal-control problems with known optima.

Shows: ``jumpopt.collocation`` (no leg in sight) finds (1) the Bryson-Denham problem's optimum,
J* = 4 / (9 l) = 4 with the state constraint x <= l = 1/9 active on the middle third of the
horizon, and (2) the minimum-time rest-to-rest double integrator with |u| <= 1, T* = 2 with a
bang-bang control switching at t = 1 (Hermite-Simpson's default linear controls ramp the switch
over one interval: T = 2.0033 at 20 intervals, 2.0004 at 60), and (3) the Goddard rocket of the
COPS set (maximum altitude with a singular thrust arc; reference h_f = 1.01283 from COPS, Dolan, More
& Munson 2004, no closed form), where the default controls do not ring; and that each solution's
controls, replayed through the ODE (``MultiPhaseProblem.replay``), land on the end state and the
objective it reports.
``python examples/classic_problems.py [--quick]`` prints errors against the closed forms and writes
``classic_problems.png``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import casadi as ca
import matplotlib.pyplot as plt
import numpy as np

from jumpopt.collocation import Guess, MultiPhaseProblem, Phase

ROOT = Path(__file__).resolve().parents[1]
X, U = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
DOUBLE_INTEGRATOR = ca.Function("f", [X, U], [ca.vertcat(X[1], U)])


def bryson_denham(intervals: int, limit: float = 1.0 / 9.0):
    """x'' = u on [0, 1], x(0) = x(1) = 0, v(0) = 1, v(1) = -1, x <= l, min int u^2 / 2;
    for l <= 1/6: J* = 4 / (9 l)."""
    ph = Phase("arc", DOUBLE_INTEGRATOR, intervals, 1.0, scheme="hermite-simpson",
               running_cost=ca.Function("L", [X, U], [0.5 * U ** 2]))
    ph.add_path(lambda x, u, z: x[0], -np.inf, limit, where="everywhere")
    ph.add_boundary(lambda e: ca.vertcat(e.x0 - ca.DM([0, 1]), e.xf - ca.DM([0, -1])), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: 0)
    sol = prob.solve([Guess(1.0, np.array([0.0, 1.0]), np.zeros((2, 2)))], {"tol": 1e-10})
    return prob, sol, 4.0 / (9.0 * limit)


def minimum_time(intervals: int):
    """x'' = u, |u| <= 1, from rest at 0 to rest at 1 in minimum time: T* = 2, u = +1 then -1."""
    ph = Phase("move", DOUBLE_INTEGRATOR, intervals, (0.1, 10.0), scheme="hermite-simpson")
    ph.bound_controls(-1.0, 1.0)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.DM([1, 0])), 0.0, 0.0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: ends[0].T)
    sol = prob.solve([Guess(3.0, np.array([0.0, 1.0]), np.array([[0.0, 0.0], [1.0, 0.0]]))], {"tol": 1e-10})
    return prob, sol, 2.0


#: the COPS reference for the Goddard rocket's final altitude (Dolan, More & Munson 2004)
GODDARD_H_F = 1.01283


def goddard_problem(intervals: int, scheme: str = "hermite-simpson", linear_controls=None, problem=None):
    """The Goddard rocket of the COPS set, maximum final altitude with a singular thrust arc:
    h' = v, v' = (T - D) / m - g (h0 / h)^2, m' = -T / c with D = dc v^2 exp(-hc (h - h0) / h0),
    T in [0, 3.5], from rest at h = 1 with m = 1 to m = 0.6, tf free (COPS units). ``problem``: an
    empty :class:`MultiPhaseProblem` to fill (its own options), else a new one. Returns (problem, guess)."""
    h0, m0, g0, hc, vc, mc = 1.0, 1.0, 1.0, 500.0, 620.0, 0.6
    c, dc, tmax = 0.5 * np.sqrt(g0 * h0), 0.5 * vc * m0 / g0, 3.5 * g0 * m0
    x, u = ca.SX.sym("x", 3), ca.SX.sym("u", 1)
    drag = dc * x[1] ** 2 * ca.exp(-hc * (x[0] - h0) / h0)
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], (u - drag) / x[2] - g0 * (h0 / x[0]) ** 2, -u / c)])
    ph = Phase("burn", f, intervals, (0.01, 1.0), scheme=scheme, linear_controls=linear_controls)
    ph.bound_controls(0.0, tmax)
    ph.bound_states([h0, 0.0, mc * m0], [np.inf, np.inf, m0])
    ph.add_boundary(lambda e: ca.vertcat(e.x0 - ca.DM([h0, 0.0, m0]), e.xf[2] - mc * m0), 0.0, 0.0)
    prob = problem if problem is not None else MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: -ends[0].xf[0])
    tau = np.linspace(0, 1, 3)
    guess = [Guess(0.2, tau, np.column_stack([1 + 0.01 * tau, tau * (1 - tau), 1 - 0.4 * tau]),
                   np.full((3, 1), tmax / 2))]
    return prob, guess


def goddard(intervals: int, scheme: str = "hermite-simpson", linear_controls=None):
    """:func:`goddard_problem` solved: (problem, solution, the COPS altitude)."""
    prob, guess = goddard_problem(intervals, scheme, linear_controls)
    return prob, prob.solve(guess, {"tol": 1e-10, "max_iter": 3000}), GODDARD_H_F


PROBLEMS = {"bryson_denham": (bryson_denham, "J"), "minimum_time": (minimum_time, "T"), "goddard": (goddard, "h_f")}
TITLES = {"bryson_denham": "Bryson-Denham", "minimum_time": "minimum-time double integrator",
          "goddard": "Goddard rocket"}


def value_of(name: str, sol) -> float:
    """The problem's reported optimum: J, the minimum time, or the final altitude."""
    return {"bryson_denham": sol.objective, "minimum_time": sol.phases[0].T, "goddard": -sol.objective}[name]


def main(quick: bool = False, out: Path = ROOT / "results" / "examples") -> dict:
    out.mkdir(parents=True, exist_ok=True)
    n = 20 if quick else 60
    result = {}
    fig, axs = plt.subplots(1, 3, figsize=(14, 3.6))
    for ax, (name, (fn, symbol)) in zip(axs, PROBLEMS.items()):
        prob, sol, exact = fn(n if name != "goddard" else 50)
        value = value_of(name, sol)
        rep = prob.replay(sol)
        ph = sol.phases[0]
        result[name] = {"success": sol.success, "value": float(value), "exact": exact,
                        "error": float(abs(value - exact)), "replay_end_state_error": float(rep.end_state_error),
                        "replay_objective_error": float(rep.objective_error),
                        "x_max": float(ph.x[:, 0].max()), "u": ph.u[:, 0].copy(), "t": ph.t.copy()}
        print(f"{name}: {symbol} = {value:.6f} (reference {exact:g}, error {abs(value - exact):.1e}), replayed end "
              f"state off by {rep.end_state_error:.1e}, objective by {rep.objective_error:.1e}, {sol.iterations} "
              "iterations")
        if name == "goddard":                      # altitude gain scaled to the thrust's range
            ax.plot(ph.t, (ph.x[:, 0] - 1) * 100, label="altitude gain 100 (h - 1)")
            ax.plot(ph.t, ph.u[:, 0], ".-", label="thrust T (0 ... 3.5)")
            ax.set_ylabel("h, T [COPS units, nondimensional]")
        else:
            ax.plot(ph.t, ph.x[:, 0], label="position x")
            ax.plot(ph.t, ph.u[:, 0], ".-", label="control u = x''")
            ax.set_ylabel("x, u [nondimensional]")
        if name == "bryson_denham":
            ax.axhline(1 / 9, color="k", ls=":", lw=0.8, label="state limit x ≤ l = 1/9")
        ax.set_title(f"{TITLES[name]} (N = {len(ph.nodes) - 1}): {symbol} = {value:.4f}, reference {exact:g}",
                     fontsize=10)
        ax.set_xlabel("time t [nondimensional]")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "classic_problems.png", dpi=100)
    plt.close(fig)
    return result


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
