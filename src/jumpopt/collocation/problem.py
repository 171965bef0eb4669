"""A multi-phase optimal control problem transcribed into one sparse NLP and solved by IPOPT.

NLP layout
----------
Phases are numbered in the order they were added; phase p has N_p intervals and, with a scheme of
``s`` points per interval (trapezoidal 1, Hermite-Simpson 2), P_p = s N_p + 1 collocation points
(for Hermite-Simpson the midpoints interleave the nodes: point 2k is node k, 2k+1 the midpoint of
interval k).

Decision vector ``w`` (in this order)::

    for p in phases:
        T_p                                  (duration; fixed durations have lb = ub)
        for j in 0..P_p-1:  x_j (nx), u_j (nu), z_j (nz)

Each entry of ``w`` is the variable divided by its phase's scale (``x_scale``, ``u_scale``,
``z_scale``); bounds, guesses and solutions are in physical units and converted here.

Constraint vector ``g`` (in this order)::

    for p in phases:
        for j in 0..P_p-1:  algebraic(x_j, u_j, z_j) (na), invariant (ni; not at j = 0 when
                            invariant_at_start is False), then each path constraint (rows;
                            those with at_end=False are absent at j = P_p-1)
        for k in 0..N_p-1:  defects of interval k for the differential states (s * nd; HS:
                            interpolation then Simpson)
        boundary constraints of p, in the order added
    linkage constraints, in the order added

:attr:`MultiPhaseProblem.layout` holds the explicit index maps: ``layout.phases[p]`` has integer
arrays ``T`` (1), ``x`` (P, nx), ``u`` (P, nu), ``z`` (P, nz), ``g_algebraic`` (P, na), ``g_path``
(P, rows), ``g_invariant`` (list per point), ``g_defect`` (N, s nd), ``g_boundary``;
``layout.g_linkage`` lists one array per linkage.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .phase import Ends, Phase
from .solution import PhaseSolution, Solution
from .transcription import point_times, scheme


@dataclass
class PhaseLayout:
    T: np.ndarray
    x: np.ndarray
    u: np.ndarray
    z: np.ndarray
    g_algebraic: np.ndarray
    g_invariant: list
    g_path: list
    g_defect: np.ndarray
    g_boundary: np.ndarray


@dataclass
class Layout:
    n_w: int
    n_g: int
    phases: list = field(default_factory=list)
    g_linkage: list = field(default_factory=list)


@dataclass
class Guess:
    """Initial guess of one phase on normalised times ``tau`` in [0, 1] (linearly interpolated)."""
    T: float
    tau: np.ndarray
    x: np.ndarray
    u: np.ndarray
    z: np.ndarray


class _Counter:
    def __init__(self):
        self.n = 0

    def take(self, k):
        idx = np.arange(self.n, self.n + k)
        self.n += k
        return idx


class MultiPhaseProblem:
    """Consecutive phases, linkage constraints between them, and a Mayer + Lagrange objective."""

    def __init__(self, symbolic: str = "SX"):
        """``symbolic``: "SX" inlines every expression (fast evaluation, slow solver creation on big
        meshes); "MX" keeps each phase function as a call node (derivatives built once per function)."""
        if symbolic not in ("SX", "MX"):
            raise ValueError("symbolic must be 'SX' or 'MX'")
        self.sym = getattr(ca, symbolic)
        self.phases: list[Phase] = []
        self.linkages: list = []
        self.objective_fn = None
        self._nlp = None
        self._solver = None
        self._solver_opts = None

    def add_phase(self, phase: Phase) -> int:
        self.phases.append(phase)
        self._nlp = None
        return len(self.phases) - 1

    def link(self, i: int, j: int, fn, lb, ub, name: str = ""):
        """``fn(ends_i, ends_j)`` -> SX column within [lb, ub] (e.g. a guard at the switch)."""
        self.linkages.append((i, j, fn, lb, ub, name))
        self._nlp = None

    def link_states(self, i: int, j: int, index=None):
        """Continuity of (some of) the state between the end of phase i and the start of phase j."""
        idx = slice(None) if index is None else index
        self.link(i, j, lambda a, b: a.xf[idx] - b.x0[idx], 0.0, 0.0, name="state continuity")

    def set_objective(self, fn):
        """``fn(ends: list[Ends])`` -> SX scalar (Mayer term); running costs of phases are added."""
        self.objective_fn = fn
        self._nlp = None

    # ------------------------------------------------------------------------------------------
    # transcription
    # ------------------------------------------------------------------------------------------
    def build(self):
        """Transcribe into an SX NLP; sets :attr:`layout` and bounds. Returns the build time [s]."""
        t_start = time.perf_counter()
        wc, gc = _Counter(), _Counter()
        w_parts, g_parts, lbw, ubw, lbg, ubg = [], [], [], [], [], []
        layout = Layout(0, 0)
        ends_all = []
        cost = 0
        t0 = self.sym(0)
        self._phase_syms = []

        def add_g(expr, lb, ub):
            expr = ca.vec(expr)
            n = expr.shape[0]
            g_parts.append(expr)
            lbg.append(np.broadcast_to(np.asarray(lb, float), (n,)).ravel())
            ubg.append(np.broadcast_to(np.asarray(ub, float), (n,)).ravel())
            return gc.take(n)

        for ph in self.phases:
            sch = scheme(ph.scheme)
            P = sch.points_per_interval * ph.intervals + 1
            T = self.sym.sym(f"T_{ph.name}")
            iT = wc.take(1)
            w_parts.append(T)
            tlb, tub = ph.duration_bounds
            lbw.append([tlb])
            ubw.append([tub])
            X, U, Z = [], [], []
            ix, iu, iz = [], [], []
            for j in range(P):
                xj = self.sym.sym(f"x_{ph.name}_{j}", ph.nx)
                uj = self.sym.sym(f"u_{ph.name}_{j}", ph.nu)
                zj = self.sym.sym(f"z_{ph.name}_{j}", ph.nz)
                X.append(ca.DM(ph.x_scale) * xj)
                U.append(ca.DM(ph.u_scale) * uj)
                Z.append(ca.DM(ph.z_scale) * zj)
                ix.append(wc.take(ph.nx))
                iu.append(wc.take(ph.nu))
                iz.append(wc.take(ph.nz))
                w_parts += [xj, uj, zj]
                lo = {"x": ph.x_lb.copy(), "u": ph.u_lb.copy(), "z": ph.z_lb.copy()}
                hi = {"x": ph.x_ub.copy(), "u": ph.u_ub.copy(), "z": ph.z_ub.copy()}
                where = "start" if j == 0 else "end" if j == P - 1 else None
                for kind, index, lb_, ub_ in ph.point_bounds.get(where, []):
                    lo[kind][index] = lb_
                    hi[kind][index] = ub_
                lbw += [lo["x"] / ph.x_scale, lo["u"] / ph.u_scale, lo["z"] / ph.z_scale]
                ubw += [hi["x"] / ph.x_scale, hi["u"] / ph.u_scale, hi["z"] / ph.z_scale]
            h = T / ph.intervals
            F = [ph.dynamics(X[j], U[j], Z[j]) for j in range(P)]
            g_alg, g_inv, g_path = [], [], []
            none = np.zeros(0, int)
            for j in range(P):
                rows_a = add_g(ph.algebraic(X[j], U[j], Z[j]), 0.0, 0.0) if ph.algebraic is not None else none
                inv = ph.invariant is not None and (j > 0 or ph.invariant_at_start)
                rows_i = add_g(ph.invariant(X[j], U[j], Z[j]), 0.0, 0.0) if inv else none
                rows_p = [add_g(c.fn(X[j], U[j], Z[j]), c.lb, c.ub) for c in ph.path if c.at_end or j < P - 1]
                g_alg.append(rows_a)
                g_inv.append(rows_i)
                g_path.append(np.concatenate(rows_p) if rows_p else none)
            g_def = []
            s = sch.points_per_interval
            for k in range(ph.intervals):
                sl = slice(s * k, s * k + s + 1)
                rows = [add_g(d[ph.differential.tolist()], 0.0, 0.0) for d in sch.defects(X[sl], F[sl], h)]
                g_def.append(np.concatenate(rows))
                if ph.running_cost is not None:
                    for wi, j in zip(sch.quadrature(h), range(s * k, s * k + s + 1)):
                        cost += wi * ph.running_cost(X[j], U[j], Z[j])
            ends = Ends(x0=X[0], xf=X[-1], u0=U[0], uf=U[-1], z0=Z[0], zf=Z[-1], t0=t0, T=T)
            ends_all.append(ends)
            g_bnd = [add_g(c.fn(ends), c.lb, c.ub) for c in ph.boundary]
            layout.phases.append(PhaseLayout(
                T=iT, x=np.array(ix), u=np.array(iu), z=np.array(iz),
                g_algebraic=np.array(g_alg), g_invariant=g_inv, g_path=g_path, g_defect=np.array(g_def),
                g_boundary=np.concatenate(g_bnd) if g_bnd else np.zeros(0, int)))
            self._phase_syms.append((X, U, Z, T))
            t0 = t0 + T
        for (i, j, fn, lb, ub, _name) in self.linkages:
            layout.g_linkage.append(add_g(fn(ends_all[i], ends_all[j]), lb, ub))
        if self.objective_fn is not None:
            cost = cost + self.objective_fn(ends_all)
        w = ca.vertcat(*w_parts)
        g = ca.vertcat(*g_parts)
        layout.n_w, layout.n_g = w.shape[0], g.shape[0]
        self.layout = layout
        self._nlp = {"x": w, "f": cost, "g": g}
        self.lbw = np.concatenate([np.ravel(a) for a in lbw])
        self.ubw = np.concatenate([np.ravel(a) for a in ubw])
        self.lbg = np.concatenate(lbg) if lbg else np.zeros(0)
        self.ubg = np.concatenate(ubg) if ubg else np.zeros(0)
        self._solver = None
        self.build_time = time.perf_counter() - t_start
        return self.build_time

    def _get_solver(self, ipopt_options: dict):
        key = tuple(sorted((k, repr(v)) for k, v in ipopt_options.items()))
        if self._solver is None or self._solver_opts != key:
            t = time.perf_counter()
            opts = {"ipopt." + k: v for k, v in ipopt_options.items()}
            opts.setdefault("ipopt.print_level", 0)
            opts["print_time"] = False
            opts.setdefault("ipopt.sb", "yes")
            self._solver = ca.nlpsol("nlp", "ipopt", self._nlp, opts)
            self._solver_opts = key
            self.build_time += time.perf_counter() - t
        return self._solver

    # ------------------------------------------------------------------------------------------
    # guesses
    # ------------------------------------------------------------------------------------------
    def guess_vector(self, guesses) -> np.ndarray:
        """Assemble ``w0`` from a list of :class:`Guess` (one per phase) or a :class:`Solution`."""
        if self._nlp is None:
            self.build()
        w0 = np.zeros(self.layout.n_w)
        if isinstance(guesses, Solution):
            sol = guesses
            for p, (ph, lay) in enumerate(zip(self.phases, self.layout.phases)):
                ps = sol.phases[p]
                tau = point_times(scheme(ph.scheme), ph.intervals)
                ts = ps.t0 + tau * ps.T
                smp = [ps.sample(t) for t in ts]
                w0[lay.T] = ps.T
                w0[lay.x] = np.array([s[0] for s in smp]) / ph.x_scale
                w0[lay.u] = np.array([s[1] for s in smp]) / ph.u_scale
                w0[lay.z] = np.array([s[2] for s in smp]) / ph.z_scale
            return w0
        for ph, lay, gs in zip(self.phases, self.layout.phases, guesses):
            tau = point_times(scheme(ph.scheme), ph.intervals)

            def interp(a, tau=tau, gs=gs):
                a = np.asarray(a, float).reshape(len(gs.tau), -1)
                return np.column_stack([np.interp(tau, gs.tau, a[:, i]) for i in range(a.shape[1])])
            w0[lay.T] = gs.T
            w0[lay.x] = interp(gs.x) / ph.x_scale
            if lay.u.size:
                w0[lay.u] = interp(gs.u) / ph.u_scale
            if lay.z.size:
                w0[lay.z] = interp(gs.z) / ph.z_scale
        return w0

    # ------------------------------------------------------------------------------------------
    # solving
    # ------------------------------------------------------------------------------------------
    def solve(self, guess, ipopt_options: dict | None = None) -> Solution:
        """Solve from ``guess`` (list of :class:`Guess`, a :class:`Solution`, or a w0 vector)."""
        if self._nlp is None:
            self.build()
        solver = self._get_solver(dict(ipopt_options or {}))
        w0 = guess if isinstance(guess, np.ndarray) else self.guess_vector(guess)
        w0 = np.clip(w0, self.lbw, self.ubw)
        t = time.perf_counter()
        res = solver(x0=w0, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg)
        wall = time.perf_counter() - t
        stats = solver.stats()
        return self.solution_from_vector(np.array(res["x"]).ravel(), float(res["f"]), stats, wall)

    def solution_from_vector(self, w, objective, stats, wall) -> Solution:
        phases = []
        t0 = 0.0
        for ph, lay in zip(self.phases, self.layout.phases):
            T = float(w[lay.T][0])
            x, u, z = w[lay.x] * ph.x_scale, w[lay.u] * ph.u_scale, w[lay.z] * ph.z_scale
            f = np.array([np.asarray(ph.dynamics(x[j], u[j], z[j])).ravel() for j in range(len(x))])
            tau = point_times(scheme(ph.scheme), ph.intervals)
            phases.append(PhaseSolution(name=ph.name, scheme=ph.scheme, intervals=ph.intervals, t0=t0, T=T,
                                        t=t0 + tau * T, x=x, u=u, z=z, xdot=f,
                                        state_names=list(ph.state_names), control_names=list(ph.control_names),
                                        algebraic_names=list(ph.algebraic_names)))
            t0 += T
        return Solution(phases=phases, objective=objective, status=stats.get("return_status", "?"),
                        success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", -1)),
                        solve_time=wall, build_time=getattr(self, "build_time", 0.0),
                        n_variables=self.layout.n_w, n_constraints=self.layout.n_g, w=w)
