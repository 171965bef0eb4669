"""What CasADi's FATROP plugin needs from a collocation NLP (issue 16): a probe on a Radau-3 toy.

The problem: x'' = u, rest at 0 to rest at 1 in T = 1, min int u^2 (u* = 6 - 12 t, J* = 12), by
Radau-3 collocation in stage order. Stage k's state is the node state x_k; its "control" block
holds the interval's collocated controls and states (X_k1 .. X_k3, the last a copy of the interval's
end); the next stage's state follows explicitly, x_{k+1} = X_k3. Per stage the constraints are
that gap first, then the stage's path rows (here the collocation equations). It is solved by
IPOPT, by FATROP with its structure given (``structure_detection: manual``: nx, nu, ng per
stage) and by FATROP left to detect it (``auto``); both FATROP runs reach J* = 12. Measured while
writing it (CasADi 3.8.2): with each stage's gap after its collocation rows instead, ``manual``
is refused ("specified structure of A does not correspond") and ``auto`` detects 3 N stages and
is refused too: the order is the whole point. jumpopt's own transcription is point-ordered with
the phase durations first and the parameters last (:mod:`jumpopt.collocation.problem`), so it is
not yet in a form FATROP takes.

Run: python benchmarks/fatrop_probe.py [--intervals 40]
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np


def radau_matrices(d: int):
    tau = np.append(0, ca.collocation_points(d, "radau"))
    C, B = np.zeros((d + 1, d + 1)), np.zeros(d + 1)
    for j in range(d + 1):
        p = np.poly1d([1.0])
        for r in range(d + 1):
            if r != j:
                p *= np.poly1d([1, -tau[r]]) / (tau[j] - tau[r])
        C[j] = np.polyder(p)(tau)
        B[j] = np.polyint(p)(1.0)
    return C, B


def stagewise_nlp(N: int, d: int = 3):
    C, B = radau_matrices(d)
    h = 1.0 / N
    w, lbw, ubw, g, eq, J = [], [], [], [], [], 0
    xk = ca.MX.sym("x0", 2)
    w.append(xk)
    lbw += [0, 0]
    ubw += [0, 0]
    for k in range(N):
        U = [ca.MX.sym(f"u{k}_{j}") for j in range(d)]
        X = [ca.MX.sym(f"X{k}_{j}", 2) for j in range(d)]
        for j in range(d):
            w += [U[j], X[j]]
            lbw += [-np.inf] * 3
            ubw += [np.inf] * 3
        xn = ca.MX.sym(f"x{k + 1}", 2)
        g.append(xn - X[-1])                               # the gap: the next state, explicitly
        eq += [True, True]
        for j in range(1, d + 1):                          # the stage's path rows: collocation
            xp = C[0, j] * xk + sum(C[r + 1, j] * X[r] for r in range(d))
            g.append(h * ca.vertcat(X[j - 1][1], U[j - 1]) - xp)
            eq += [True, True]
            J += B[j] * h * U[j - 1] ** 2
        w.append(xn)
        end = k == N - 1
        lbw += [1, 0] if end else [-np.inf, -np.inf]
        ubw += [1, 0] if end else [np.inf, np.inf]
        xk = xn
    nlp = {"x": ca.vertcat(*w), "f": J, "g": ca.vertcat(*g)}
    structure = {"nx": [2] * (N + 1), "nu": [3 * d] * N + [0], "ng": [2 * d] * N + [0], "N": N}
    return nlp, np.array(lbw, float), np.array(ubw, float), eq, structure


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--intervals", type=int, default=40)
    a = ap.parse_args(argv)
    nlp, lbw, ubw, eq, structure = stagewise_nlp(a.intervals)
    ng = nlp["g"].shape[0]
    solvers = [("ipopt", {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}),
               ("fatrop (manual structure)", {"structure_detection": "manual", **structure, "equality": eq,
                                              "fatrop.print_level": 0, "print_time": False}),
               ("fatrop (auto detection)", {"structure_detection": "auto", "equality": eq,
                                            "fatrop.print_level": 0, "print_time": False})]
    print(f"Radau-3, {a.intervals} intervals, {nlp['x'].shape[0]} variables, {ng} equality rows")
    for name, opts in solvers:
        plugin = name.split()[0]
        try:
            S = ca.nlpsol("s", plugin, nlp, opts)
        except RuntimeError as e:
            print(f"{name}: refused: {' '.join(str(e).split())[:300]}")
            continue
        t = time.perf_counter()
        r = S(x0=np.zeros(len(lbw)), lbx=lbw, ubx=ubw, lbg=np.zeros(ng), ubg=np.zeros(ng))
        st = S.stats()
        print(f"{name}: J = {float(r['f']):.9f} (exact 12), success {st.get('success')}, "
              f"{st.get('iter_count')} iterations, {time.perf_counter() - t:.4f} s")


if __name__ == "__main__":
    main()
