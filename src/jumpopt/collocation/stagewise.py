"""The same transcription in stage order, the form FATROP's Riccati recursion takes (issue 16).

:mod:`.problem` emits the NLP point by point with the phase durations and parameters as single
entries of ``w``: every defect then depends on T, which couples all intervals and leaves IPOPT's
sparse LDL^T as the only way to factorise the KKT system. FATROP (CasADi's ``fatrop`` plugin) solves
an optimal control problem stage by stage instead; it needs the NLP in the form

    min  sum_k f_k(s_k, c_k)
    s.t. s_{k+1} = F_k(s_k, c_k)                (the "dynamics": the next stage's state, explicitly)
         lb_k <= h_k(s_k, c_k) <= ub_k          (the stage's own rows)
         bounds on s_k, c_k

with the variables ordered s_0, c_0, s_1, c_1, ..., s_N and the rows stage by stage, the gap first.
This module builds exactly that from a :class:`~.problem.MultiPhaseProblem`, with the same point
and interval functions as the point-ordered build (one transcription, two orderings), and the maps
between the two, so a :class:`~.solution.Solution` reads the same whichever solver found it.

Stage layout (phases end to end, one stage per interval plus one per phase end)::

    interval stage (phase p, interval k, first point j = s k; s points per interval):
        state   s = [v_j ; G]              v_j = scaled [x; u; z] of point j, G the globals
        control c = [v_{j+1} ; ... ; v_{j+s}]    (v_{j+s}: a copy of the next stage's v)
        gap     s' = [v_{j+s} ; G]
        rows    point rows of j, the Radau control tie (k = 0), point rows of j+1 .. j+s-1,
                the interval's defects (then its linear-control rows), its between-point rows,
                phase p's boundary constraints on its start (k = 0)
    end stage of phase p (its last point P_p - 1):
        state   s = [v_{P-1} ; G]
        control c = v_0 of phase p+1 (a copy; empty for the last phase, which has no gap)
        gap     s' = [c ; G]
        rows    point rows of P-1, phase p's boundary constraints on its end, the linkages (p, p+1)

    G = the free ones of [T_0, ..., T_{n-1}, p_free (scaled), t_start]: every stage carries a copy with
    the gap G' = G, so the durations and free parameters enter each stage through its own state. A
    fixed duration is a constant of the stages (carried, with an equality row at stage 0, FATROP
    stalled at a dual infeasibility of 1e-2 on an LQ problem). Fixed parameters stay nlpsol's ``p``.
    Bounds sit on one copy of each variable (the stage state that holds the point, stage 0's G);
    the copies in the controls are free. The Mayer term sees the last stage's G.

Structure is given to FATROP explicitly (``structure_detection: manual`` with nx, nu, ng per stage),
since this module knows it; auto-detection would have to rediscover the stages from the Jacobian's
sparsity, where a row that happens to miss a variable could split or merge them (on the two-phase
minimum-time problem it finds the same 42 stages and optimum).

Not expressible stage-wise (a ValueError says which): integral constraints (a sum over all
intervals), boundary constraints over several phases, linkages (so also events, which are linkages)
between non-consecutive phases, a boundary constraint on both ends of a phase, and radau-1 with its
control tie over two stages.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .phase import Ends
from .transcription import point_times, scheme


@dataclass
class StageNLP:
    """The stage-ordered NLP and its maps to the point-ordered one (:attr:`MultiPhaseProblem.layout`)."""
    nlp: dict
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    equality: list
    structure: dict                  # nx, nu, ng (per stage), N (stages - 1): FATROP's manual structure
    w_src: np.ndarray                # per stage variable: its entry of the point-ordered w
    w_primary: np.ndarray            # per entry of w: the stage variable that holds it (and its bounds)
    g_src: np.ndarray                # per stage row: its point-ordered row; -1 a gap, -2 a fixed variable
    w_const: np.ndarray              # per entry of w: its value if no stage holds it (a fixed duration), else nan
    stages: list = field(default_factory=list)    # per stage: (phase, "interval" k | "end")

    def to_stage(self, w: np.ndarray) -> np.ndarray:
        return np.asarray(w, float)[self.w_src]

    def from_stage(self, ws: np.ndarray) -> np.ndarray:
        held = self.w_primary >= 0
        out = self.w_const.copy()
        out[held] = np.asarray(ws, float).ravel()[self.w_primary[held]]
        return out

    def lam_x_from_stage(self, lam: np.ndarray) -> np.ndarray:
        """Bound multipliers on w (zero for the entries no stage holds)."""
        held = self.w_primary >= 0
        out = np.zeros(len(self.w_primary))
        out[held] = np.asarray(lam, float).ravel()[self.w_primary[held]]
        return out

    def lam_g_to_stage(self, lam_g: np.ndarray) -> np.ndarray:
        out = np.zeros(len(self.g_src))
        m = self.g_src >= 0
        out[m] = np.asarray(lam_g, float)[self.g_src[m]]
        return out

    def lam_g_from_stage(self, lam: np.ndarray, n_g: int) -> np.ndarray:
        out = np.zeros(n_g)
        m = self.g_src >= 0
        out[self.g_src[m]] = np.asarray(lam, float).ravel()[m]
        return out


class _Stage:
    """One stage while it is assembled: state s = [v; G], control c, rows, next state, cost."""
    def __init__(self, label, v, G, state_src, primary_state):
        self.label, self.v, self.G = label, v, G
        self.s, self.s_src, self.s_primary = ca.vertcat(v, G), np.asarray(state_src, int), \
            np.asarray(primary_state, bool)
        self.c, self.c_src, self.c_primary = None, np.zeros(0, int), np.zeros(0, bool)
        self.rows, self.next, self.cost = [], None, 0


def _refuse(why: str):
    raise ValueError(f"the stage-wise (FATROP) transcription cannot hold {why}")


def _check_expressible(prob):
    """Refuse the couplings no stage can hold: boundary constraints over several phases, far linkages."""
    if prob.multiphase_boundaries:
        _refuse("a boundary constraint over several phases (add_boundary)")
    for (i, j, _fn, _lb, _ub, name) in prob.linkages:
        if j != i + 1:
            _refuse(f"a linkage between phases {i} and {j}{f' ({name})' if name else ''} (only consecutive phases)")


def build_stagewise(prob, node_rows: str = "state") -> StageNLP:
    """The stage-ordered NLP of ``prob`` (built point-ordered first, for its layout and bounds).

    ``node_rows``: where a mesh node's point rows (and a phase's boundary rows) are held. "state"
    (the default): on the stage state that holds the node; "control": in the stage before it, on the
    node's copy among that stage's controls, so that only the problem's first point has rows on a
    stage state (a Riccati recursion eliminates rows through the controls; rows on the state alone
    are said to be its costly case). Measured on the jump (docs/linear-solvers.md): the same time per
    iteration and more iterations (1153 against 644), so "state" is the default."""
    if node_rows not in ("control", "state"):
        raise ValueError(f"node_rows = {node_rows!r}: expected control or state")
    on_state = node_rows == "state"
    if prob.stale():
        prob.build()
    _check_expressible(prob)
    b = _StageBuilder(prob, on_state)
    for pi, (ph, pl) in enumerate(zip(prob.phases, prob.layout.phases)):
        b.add_phase(pi, ph, pl)
    b.add_linkages()
    return b.assemble(b.total_cost())


class _StageBuilder:
    """One stage-wise build: the problem, the layout of the carried globals G, and the stages so far."""

    def __init__(self, prob, on_state: bool):
        """The globals G (the free ones of the durations, free parameters and start time) and the
        fixed parameters' symbol (nlpsol's ``p``)."""
        self.prob, self.on_state = prob, on_state
        self.lay, self.sym = prob.layout, prob.sym
        lay = self.lay
        self.n_ph = len(prob.phases)
        self.n_free = sum(pa.size for pa in prob.parameters if not pa.fixed)
        self.n_fixed = prob.n_p - self.n_free
        self.Pf = self.sym.sym("p_fixed", self.n_fixed)
        self.G_all = np.concatenate([[pl.T[0] for pl in lay.phases], lay.p, lay.t_start]).astype(int)
        self.G_free = prob.lbw[self.G_all] != prob.ubw[self.G_all]      # fixed durations are constants, not carried
        self.G_src = self.G_all[self.G_free]
        self.nG = len(self.G_src)
        self.stages: list[_Stage] = []
        self.v_first, self.end_stages = [], []          # per phase: its first point's v, its end stage
        self.ends_fns = []                              # per phase: its Ends builder

    def globals_of(self, Gs):
        """(T per phase, t0 per phase, physical p) from a stage's copy of the free globals."""
        prob, sym, n_ph = self.prob, self.sym, self.n_ph
        G, k = [], 0
        for i, f in zip(self.G_all, self.G_free):
            if f:
                G.append(Gs[k])
                k += 1
            else:
                G.append(sym(float(prob.lbw[i])))
        nG_all = len(G)
        T = [G[i] for i in range(n_ph)]
        t = G[nG_all - 1] if self.lay.t_start.size else sym(0)
        t0 = []
        for i in range(n_ph):
            t0.append(t)
            t = t + T[i]
        n_free = self.n_free
        return T, t0, prob.parameter_column(ca.vertcat(*G[n_ph:n_ph + n_free]) if n_free else sym(0, 1), self.Pf)

    def new_stage(self, label, v, v_src):
        """A new stage with state [v; G] (G a fresh copy of the globals; stage 0's holds their bounds)."""
        nG = self.nG
        G = self.sym.sym(f"G{len(self.stages)}", nG)
        st = _Stage(label, v, G, np.concatenate([v_src, self.G_src]),
                    np.concatenate([np.ones(len(v_src), bool), np.full(nG, not self.stages)]))
        self.stages.append(st)
        return st

    def add_phase(self, pi, ph, pl):
        """Phase ``pi``'s stages: the previous end stage's control made its first point, one stage
        per interval, then its end stage."""
        f = _PhaseStages(self, pi, ph, pl)
        self.ends_fns.append(f.ends_of)
        if self.stages:                 # the previous phase's end stage: its control is our v_0
            self._link_previous_end(f)
        Vn = self.sym.sym(f"v_{ph.name}_0", f.nv)
        for k in range(f.N):
            Vn = self._interval_stage(f, k, Vn)
        end = self.new_stage((pi, "end"), Vn, f.iV[f.P - 1])
        self.end_stages.append(end)
        if self.on_state:
            f.point_rows(end, Vn, f.P - 1, end.G)
            f.add_boundary(end, Vn, "end")

    def _link_previous_end(self, f):
        """The previous phase's end stage gets phase f's first point as its control (and its rows,
        with node_rows="control")."""
        prev = self.stages[-1]
        v0 = self.sym.sym(f"v0_{f.ph.name}", f.nv)
        prev.c, prev.c_src, prev.c_primary = v0, f.iV[0], np.zeros(f.nv, bool)
        prev.next = ca.vertcat(v0, prev.G)
        if not self.on_state:                        # phase pi's first point, on its copy
            f.point_rows(prev, v0, 0, prev.G)
            f.add_boundary(prev, v0, "start")

    def _interval_stage(self, f, k, Vn):
        """Interval k's stage of phase f (state Vn): its controls and rows in order; returns the next
        stage's v."""
        ph, s, on_state = f.ph, f.s, self.on_state
        j = s * k
        st = self.new_stage((f.pi, k), Vn, f.iV[j])
        if k == 0:
            self.v_first.append(Vn)
        T, t0, p = self.globals_of(st.G)
        inner = [self.sym.sym(f"v_{ph.name}_{j + i}", f.nv) for i in range(1, s + 1)]
        st.c = ca.vertcat(*inner)
        st.c_src = np.concatenate([f.iV[j + i] for i in range(1, s + 1)])
        st.c_primary = np.concatenate([np.full(f.nv, i < s) for i in range(1, s + 1)])
        first = f.pi == 0 and k == 0
        if on_state or first:
            f.point_rows(st, Vn, j, st.G)
        if k == 0 and f.pl.g_control_tie.size:
            f.control_tie(st, Vn, inner)
        for i in range(1, s if on_state else s + 1):       # (s: the next node, on its copy)
            f.point_rows(st, inner[i - 1], j + i, st.G)
        f.interval_rows(st, k, Vn, inner, T, t0, p)
        if k == 0 and (on_state or first):
            f.add_boundary(st, Vn, "start")
        if k == f.N - 1 and not on_state:
            f.add_boundary(st, inner[-1], "end")
        st.next = ca.vertcat(inner[-1], st.G)
        return self.sym.sym(f"v_{ph.name}_{j + s}", f.nv)

    def add_linkages(self):
        """The linkages, at the end stage of the earlier phase (its state: that phase's end; its
        control: the next's start)."""
        prob = self.prob
        for (i, j, fn, _lb, _ub, name), src in zip(prob.linkages, self.lay.g_linkage):
            st = self.end_stages[i]
            ea, da = self.ends_fns[i](st.v, st.G, "end")
            eb, db = self.ends_fns[j](st.c, st.G, "start")           # its control: phase j's first point
            expr = ca.vec(fn(ea, eb))
            if ca.depends_on(expr, ca.vertcat(da, db)):
                _refuse(f"the linkage {name!r}: it reads the far end of a phase")
            src = np.asarray(src, int)
            st.rows.append((expr, prob.lbg[src], prob.ubg[src], src))

    def total_cost(self):
        """The stages' running costs plus the Mayer term, on each phase's first and last stage, with
        the last stage's globals."""
        prob = self.prob
        cost = sum((st.cost for st in self.stages), self.sym(0))
        if prob.objective_fn is not None:
            Glast = self.stages[-1].G
            ends_all = []
            for pi in range(self.n_ph):
                e, _ = self.ends_fns[pi](self.v_first[pi], Glast, "start")
                f, _ = self.ends_fns[pi](self.end_stages[pi].v, Glast, "end")
                ends_all.append(Ends(x0=e.x0, xf=f.xf, u0=e.u0, uf=f.uf, z0=e.z0, zf=f.zf, t0=e.t0, T=e.T, p=e.p))
            cost = cost + prob.objective_fn(ends_all)
        return cost

    def _hold_fixed(self, st, has_control):
        """Equality rows for st's variables fixed by their bounds (lb = ub): an interior point method
        has no interior in a zero-width bound (IPOPT takes such variables out itself)."""
        prob = self.prob
        for vec, srcs, prims in ((st.s, st.s_src, st.s_primary),) + (((st.c, st.c_src, st.c_primary),)
                                                                      if has_control else ()):
            fixed = np.flatnonzero(prims & (prob.lbw[srcs] == prob.ubw[srcs]))
            if fixed.size:
                val = prob.lbw[srcs[fixed]]
                st.rows.append((vec[fixed.tolist()] - val, np.zeros(fixed.size), np.zeros(fixed.size),
                                np.full(fixed.size, -2)))

    def _stack(self):
        """w = s_0, c_0, s_1, ...; g = gap_0, rows_0, gap_1, rows_1, ...: the pieces, their bounds and
        sources, and FATROP's structure (nx, nu, ng per stage, N)."""
        w, g, lbg, ubg, eq, g_src, w_src, prim = [], [], [], [], [], [], [], []
        nx, nu, ng = [], [], []
        stages = self.stages
        for k, st in enumerate(stages):
            w.append(st.s)
            w_src.append(st.s_src)
            prim.append(st.s_primary)
            nx.append(st.s.shape[0])
            if k < len(stages) - 1:
                w.append(st.c)
                w_src.append(st.c_src)
                prim.append(st.c_primary)
                nu.append(st.c.shape[0])
                gap = stages[k + 1].s - st.next
                g.append(gap)
                n = gap.shape[0]
                lbg.append(np.zeros(n))
                ubg.append(np.zeros(n))
                eq += [True] * n
                g_src.append(np.full(n, -1))
            else:
                nu.append(0)
            self._hold_fixed(st, k < len(stages) - 1)
            n_rows = 0
            for expr, lo, hi, src in st.rows:
                expr = ca.vec(expr)
                g.append(expr)
                lbg.append(np.asarray(lo, float))
                ubg.append(np.asarray(hi, float))
                eq += list(np.asarray(lo) == np.asarray(hi))
                g_src.append(src)
                n_rows += expr.shape[0]
            ng.append(n_rows)
        structure = {"nx": nx, "nu": nu, "ng": ng, "N": len(stages) - 1}
        return w, g, lbg, ubg, eq, g_src, w_src, prim, structure

    def assemble(self, cost) -> StageNLP:
        """The StageNLP: the stages stacked, the maps between the stage and point orderings built and
        checked, the bounds on the primary copies."""
        prob, lay = self.prob, self.lay
        w, g, lbg, ubg, eq, g_src, w_src, prim, structure = self._stack()
        w_src = np.concatenate(w_src).astype(int)
        prim = np.concatenate(prim)
        w_primary = np.full(lay.n_w, -1)
        w_primary[w_src[prim]] = np.flatnonzero(prim)
        held = w_primary >= 0
        if not np.all(held | np.isin(np.arange(lay.n_w), self.G_all[~self.G_free])):
            raise AssertionError("stage-wise transcription: an entry of w has no stage variable")
        w_const = np.where(held, np.nan, prob.lbw)            # the fixed globals, constants of the stages
        lbx, ubx = np.full(len(w_src), -np.inf), np.full(len(w_src), np.inf)
        bounded = prim & (prob.lbw[w_src] != prob.ubw[w_src])
        lbx[bounded], ubx[bounded] = prob.lbw[w_src[bounded]], prob.ubw[w_src[bounded]]
        g_src = np.concatenate(g_src).astype(int)
        mapped = g_src[g_src >= 0]
        if len(mapped) != lay.n_g or len(np.unique(mapped)) != lay.n_g:
            raise AssertionError(f"stage-wise transcription: {len(mapped)} rows map onto the {lay.n_g} of the NLP")
        nlp = {"x": ca.vertcat(*w), "f": cost, "g": ca.vertcat(*g)}
        if self.n_fixed:
            nlp["p"] = self.Pf
        return StageNLP(nlp, lbx, ubx, np.concatenate(lbg), np.concatenate(ubg), [bool(e) for e in eq], structure,
                        w_src, w_primary, g_src, w_const, [st.label for st in self.stages])


class _PhaseStages:
    """One phase's pieces for its stages: scheme, index map, point and interval functions, the rows
    each stage takes from it."""

    def __init__(self, b: _StageBuilder, pi, ph, pl):
        """The phase's scheme, point entries of w, functions, scales and boundary rows (refusing
        integral constraints)."""
        self.b, self.pi, self.ph, self.pl = b, pi, ph, pl
        sch = self.sch = scheme(ph.scheme)
        self.s, self.N = sch.points_per_interval, ph.intervals
        self.P, self.nv = self.s * self.N + 1, ph.nx + ph.nu + ph.nz
        if ph.integrals:
            _refuse(f"phase {ph.name}'s integral constraints (a sum over every interval)")
        self.iV = np.column_stack([pl.x, pl.u, pl.z]).astype(int)          # (P, nv): point j's entries of w
        self.fns = b.prob.point_functions(ph)
        self.ivf, _ = b.prob.interval_function(ph, sch)          # (its bounds are the rows' own, via src)
        self.tau = point_times(sch, self.N, ph.fractions)
        self.sc = {k: ca.DM(getattr(ph, k + "_scale")) for k in ("x", "u", "z")}
        nv = self.nv
        self.sl = {"x": slice(0, ph.nx), "u": slice(ph.nx, ph.nx + ph.nu), "z": slice(ph.nx + ph.nu, nv)}
        self.bnd = self._boundary_rows()

    def point_rows(self, st, v, j, G):
        """Point j's rows (algebraic, invariant, path) on v, appended to st."""
        prob, pl, tau, pi = self.b.prob, self.pl, self.tau, self.pi
        variant = "first" if j == 0 else "last" if j == self.P - 1 else "mid"
        T, t0, p = self.b.globals_of(G)
        e = self.fns[variant][0](v, t0[pi] + tau[j] * T[pi], p)
        src = np.sort(np.concatenate([np.ravel(pl.g_algebraic[j]) if pl.g_algebraic.size else [],
                                      pl.g_invariant[j], pl.g_path[j]]).astype(int))
        st.rows.append((e, prob.lbg[src], prob.ubg[src], src))

    def ends_of(self, v, G, at):
        """Ends with ``at`` ("start" or "end") from v and the other end as fresh symbols."""
        sc, sl, pi = self.sc, self.sl, self.pi
        T, t0, p = self.b.globals_of(G)
        dummy = self.b.sym.sym("other_end", self.nv)
        a, b = (v, dummy) if at == "start" else (dummy, v)
        return Ends(x0=sc["x"] * a[sl["x"]], xf=sc["x"] * b[sl["x"]], u0=sc["u"] * a[sl["u"]],
                    uf=sc["u"] * b[sl["u"]], z0=sc["z"] * a[sl["z"]], zf=sc["z"] * b[sl["z"]],
                    t0=t0[pi], T=T[pi], p=p), dummy

    def _boundary_rows(self):
        """The boundary constraints with their rows of g, constraint by constraint."""
        sym, nv, nG = self.b.sym, self.nv, self.b.nG
        bnd_rows = np.asarray(self.pl.g_boundary, int)
        bnd, k0 = [], 0
        for c_ in self.ph.boundary:
            n = ca.vec(c_.fn(self.ends_of(sym.sym("v", nv), sym.sym("G", nG), "start")[0])).shape[0]
            bnd.append((c_, bnd_rows[k0:k0 + n]))
            k0 += n
        return bnd

    def add_boundary(self, st, v, at):
        """Rows of the boundary constraints that read only the ``at`` end (checked per row at both ends)."""
        prob, sym, nv, nG, ph = self.b.prob, self.b.sym, self.nv, self.b.nG, self.ph
        for c_, src in self.bnd:
            e, dummy = self.ends_of(v, st.G, at)
            expr = ca.vec(c_.fn(e))
            other, odummy = self.ends_of(sym.sym("v", nv), sym.sym("G", nG), "end" if at == "start" else "start")
            oexpr = ca.vec(c_.fn(other))
            keep = []
            for r in range(expr.shape[0]):
                here = not ca.depends_on(expr[r], dummy)
                there = not ca.depends_on(oexpr[r], odummy)
                if not here and not there:
                    _refuse(f"phase {ph.name}'s boundary constraint {c_.name!r}: row {r} reads both ends")
                if here and (at == "start" or not there):     # a row reading neither end goes at the start
                    keep.append(r)
            if keep:
                st.rows.append((expr[keep], prob.lbg[src[keep]], prob.ubg[src[keep]], src[keep]))

    def control_tie(self, st, Vn, inner):
        """The Radau control tie of the phase's first interval (its first control on the line through
        the next two), appended to st."""
        prob, ph, tau, sl, P = self.b.prob, self.ph, self.tau, self.sl, self.P
        if self.s < 2 and P > 2:
            _refuse(f"phase {ph.name}'s control tie of radau-1 (it spans two intervals)")
        u0, u1 = Vn[sl["u"]], inner[0][sl["u"]]
        if P > 2:
            r = (tau[1] - tau[0]) / (tau[2] - tau[1])
            tie = u0 - (1 + r) * u1 + r * inner[1][sl["u"]]
        else:
            tie = u0 - u1
        src = np.asarray(self.pl.g_control_tie, int)
        st.rows.append((tie, prob.lbg[src], prob.ubg[src], src))

    def interval_rows(self, st, k, Vn, inner, T, t0, p):
        """Interval k's defects (and linear-control rows), its between-point rows and its cost, on st."""
        prob, ph, pl, pi = self.b.prob, self.ph, self.pl, self.pi
        h = T[pi] * float(ph.fractions[k])
        d, c, b, _q = self.ivf(Vn, *inner, h, t0[pi] + self.tau[self.s * k] * T[pi], p)
        src = np.asarray(pl.g_defect[k], int)
        st.rows.append((d, prob.lbg[src], prob.ubg[src], src))
        if b.shape[0]:
            src = np.asarray(pl.g_between[k], int)
            st.rows.append((b, prob.lbg[src], prob.ubg[src], src))
        if ph.has_cost:
            st.cost = c
