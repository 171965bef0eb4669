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
    p                                        (the free static parameters, in the order declared by
                                              add_parameter: one block for all phases; the fixed
                                              ones are nlpsol's parameter p, not in w)
    t_start                                  (only with set_start_time: the first phase's start)

Each entry of ``w`` is the variable divided by its phase's scale (``x_scale``, ``u_scale``,
``z_scale``); bounds, guesses and solutions are in physical units and converted here.

Constraint vector ``g`` (in this order)::

    for p in phases:
        for j in 0..P_p-1:  algebraic(x_j, u_j, z_j) (na), invariant (ni; not at j = 0 when
                            invariant_at_start is False), then each path constraint held at
                            the points (rows; those with where="points-but-last" are absent
                            at j = P_p-1)
        for k in 0..N_p-1:  defects of interval k for the differential states (s * nd; HS:
                            interpolation then Simpson), then with linear_controls the
                            (s - 1) * nu rows holding the inner controls on the line
        for k in 0..N_p-1:  path constraints with where="everywhere" or "between" on interval
                            k's inner control points (per constraint, per control point in time
                            order)
        Radau with free inner controls (or radau-1) only: u_0 - (1 + r) u_1 + r u_2 (nu rows,
                    r = (t_1 - t_0) / (t_2 - t_1); the first point's control is tied to the line
                    through the first two collocated ones, since Radau collocates at the points 1..d
                    of an interval; with linear controls the first interval's rows already do this)
        integral constraints of p (rows of each, in the order added: the intervals' quadratures summed)
        boundary constraints of p, in the order added
    linkage constraints, in the order added (an event's rows are the linkage add_event made)
    boundary constraints over several phases (add_boundary), in the order added

:attr:`MultiPhaseProblem.layout` holds the explicit index maps: ``layout.phases[p]`` has integer
arrays ``T`` (1), ``x`` (P, nx), ``u`` (P, nu), ``z`` (P, nz), ``g_algebraic`` (P, na), ``g_path``
(P, rows), ``g_invariant`` (list per point), ``g_defect`` (N, s nd [+ (s - 1) nu]), ``g_between`` (N, rows),
``g_control_tie`` (Radau), ``g_integral``, ``g_boundary``;
``layout.g_linkage`` lists one array per linkage, ``layout.g_event[name]`` an event's rows (the array
of its linkage in ``g_linkage``), ``layout.g_multiphase`` one per boundary constraint over several
phases; ``layout.p`` the free static parameters' entries, ``layout.parameters[name]`` each one's (an
event's variables and an epigraph's s among them), ``layout.fixed_parameters[name]`` a fixed
parameter's rows of the NLP parameter ``p`` (nlpsol's input, not in w), and ``layout.t_start`` the
free start time's (empty when the problem starts at t = 0).

Under ``solver="fatrop"`` the same variables and rows are emitted once more in stage order, the form
FATROP's Riccati recursion takes; that layout, and its maps to this one, are documented in
:mod:`.stagewise` (a :class:`Solution` and :attr:`layout` are the same whichever solver ran).

Time and static parameters: phase p starts at t0_p = t_start + T_0 + ... + T_{p-1} (t_start = 0
unless :meth:`MultiPhaseProblem.set_start_time` frees it); a point's time is
t0_p + tau_j T_p, passed to the phase functions that take ``t`` (see :mod:`.phase`), and the
parameters (w's last block times their scale) to those that take ``p``.

Events and epigraphs add nothing of their own to this layout: they are made of the pieces above.
:meth:`MultiPhaseProblem.add_event` (e.g. a plastic impact between a flight and a stance) is a free
parameter block (the event's variables, e.g. an impulse: ``layout.parameters[name]``,
``Solution.parameters[name]``, ``Ends.p``) and one linkage between the end of phase i and the start
of phase j (its rows: ``layout.g_event[name]``). :meth:`MultiPhaseProblem.add_epigraph` is a free
scalar parameter s and a path constraint fn - s <= 0 of its phase (rows in that phase's
``g_path``, and with where="everywhere" in its ``g_between``).
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .phase import Ends, Phase, call, check_affine, takes
from .solution import PhaseSolution, Solution
from .stagewise import build_stagewise
from .transcription import Radau, point_times, scheme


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
    g_between: np.ndarray
    g_boundary: np.ndarray
    g_control_tie: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    g_integral: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


@dataclass
class Layout:
    n_w: int
    n_g: int
    phases: list = field(default_factory=list)
    g_linkage: list = field(default_factory=list)
    g_event: dict = field(default_factory=dict)
    g_multiphase: list = field(default_factory=list)
    p: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    t_start: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    parameters: dict = field(default_factory=dict)
    fixed_parameters: dict = field(default_factory=dict)


@dataclass
class Parameter:
    """A static parameter: a decision variable (or, with lb = ub, a value) shared by all phases; or,
    ``fixed``, a value of CasADi's NLP parameter that changes between solves without a rebuild."""
    name: str
    size: int
    lb: np.ndarray
    ub: np.ndarray
    guess: np.ndarray
    scale: np.ndarray
    index: slice            # its rows in the parameter column p
    fixed: bool = False


#: the NLP solvers a problem can use: IPOPT on the point-ordered NLP, FATROP on the stage-ordered one
SOLVERS = ("ipopt", "fatrop")


class SolverAborted(RuntimeError):
    """IPOPT stopped on an exception outside its own algorithm (``NonIpopt_Exception_Thrown``):
    in practice an interrupt (Ctrl-C), which CasADi catches inside the solve."""


@dataclass
class Guess:
    """Initial guess of one phase on normalised times ``tau`` in [0, 1] (linearly interpolated).

    ``u`` and ``z`` may be omitted (None) for phases without controls or algebraic variables, or to
    start them at zero.
    """
    T: float
    tau: np.ndarray
    x: np.ndarray
    u: np.ndarray | None = None
    z: np.ndarray | None = None


class _Counter:
    def __init__(self):
        self.n = 0

    def take(self, k):
        idx = np.arange(self.n, self.n + k)
        self.n += k
        return idx


class _Emitter:
    """The point-ordered NLP while :meth:`MultiPhaseProblem.build` emits it: the pieces of w and g, their
    bounds, index counters, the layout, the phases' ends and the running cost so far."""

    def __init__(self):
        self.wc, self.gc = _Counter(), _Counter()
        self.w_parts, self.g_parts, self.lbw, self.ubw, self.lbg, self.ubg = [], [], [], [], [], []
        self.layout = Layout(0, 0)
        self.ends_all = []
        self.cost = 0

    def add_g(self, expr, rows_meta, count):
        """Append mapped point rows: expr has the rows of one point stacked ``count`` times."""
        self.g_parts.append(ca.vec(expr))
        per_point = []
        for _ in range(count):
            pieces = {"algebraic": [], "invariant": [], "path": []}
            for kind, n, lb, ub in rows_meta:
                pieces[kind].append(self.gc.take(n))
                self.lbg.append(np.broadcast_to(np.asarray(lb, float), (n,)).ravel())
                self.ubg.append(np.broadcast_to(np.asarray(ub, float), (n,)).ravel())
            per_point.append({k: np.concatenate(v) if v else np.zeros(0, int) for k, v in pieces.items()})
        return per_point

    def add_rows(self, expr, lb, ub):
        """Append the rows of ``expr`` within [lb, ub]; returns their indices in g."""
        expr = ca.vec(expr)
        n = expr.shape[0]
        self.g_parts.append(expr)
        self.lbg.append(np.broadcast_to(np.asarray(lb, float), (n,)).ravel())
        self.ubg.append(np.broadcast_to(np.asarray(ub, float), (n,)).ravel())
        return self.gc.take(n)


class MultiPhaseProblem:
    """Consecutive phases, linkage constraints between them, and a Mayer + Lagrange objective."""

    def __init__(self, symbolic: str = "SX", solver_options: dict | None = None, solver: str = "ipopt"):
        """``symbolic``: "SX" inlines the mapped point and interval functions into one expression graph
        (fast evaluation, slower solver creation); "MX" keeps them as map nodes (derivatives built once
        per function: fast creation, slower evaluation). ``solver_options``: options of CasADi's
        ``nlpsol`` itself (e.g. ``{"expand": True}``, ``{"ipopt.linear_solver": "spral"}``), passed
        through as given; the options of :meth:`solve` are the solver's own (added with its prefix).

        ``solver``: "ipopt" solves the point-ordered NLP below; "fatrop" solves the same transcription
        emitted in stage order (:mod:`.stagewise`, its layout documented there) with CasADi's FATROP
        plugin, and maps the result back, so a :class:`Solution` and :attr:`layout` read the same."""
        self.solver_options = dict(solver_options or {})
        if symbolic not in ("SX", "MX"):
            raise ValueError("symbolic must be 'SX' or 'MX'")
        if solver not in SOLVERS:
            raise ValueError(f"solver {solver!r}: expected one of {', '.join(SOLVERS)}")
        self.solver = solver
        self.stage_options = {}       # options of the stage-wise emission (build_stagewise's keywords)
        self._stage = None
        self.sym = getattr(ca, symbolic)
        self.phases: list[Phase] = []
        self.linkages: list = []
        self.events: dict = {}         # event name -> its linkage's index in linkages
        self.epigraphs: dict = {}      # epigraph name -> (phase index, its path constraint)
        self.multiphase_boundaries: list = []
        self.parameters: list[Parameter] = []
        self.start_time = None        # (lb, ub, guess) of a free start time, or None (t0 = 0)
        self.objective_fn = None
        self._nlp = None
        self._solver = None
        self._solver_opts = None
        self._built_versions = None
        self.codegen = False          # compile the NLP's functions (see :mod:`.codegen`); use with MX
        self.codegen_dir = None       # cache of compiled NLPs (None: ~/.cache/jumpopt/codegen)
        self.codegen_info = None

    def stale(self) -> bool:
        """True when the NLP must be (re)built: never built, or a phase changed since."""
        return self._nlp is None or self._built_versions != [ph.version for ph in self.phases]

    def add_phase(self, phase: Phase) -> int:
        self.phases.append(phase)
        self._nlp = None
        return len(self.phases) - 1

    @property
    def n_p(self) -> int:
        return sum(pa.size for pa in self.parameters)

    def add_parameter(self, name: str, size: int = 1, lb=None, ub=None, guess=0.0, scale=1.0,
                      fixed: bool = False) -> slice:
        """A static parameter of ``size`` entries, constant over all phases, free within [lb, ub]
        (lb = ub fixes it). Returns its rows in the parameter column ``p`` that phase functions and
        ``Ends.p`` receive. ``guess``: the starting value (a :class:`Solution` guess carries its own);
        ``scale``: its typical magnitude (the NLP works with value / scale).

        ``fixed``: not a decision variable but an entry of CasADi's NLP parameter (``nlpsol``'s
        ``p``), ``guess`` its default value: :meth:`solve`'s ``parameters`` changes it between solves
        with neither a rebuild of the NLP nor a new solver (nor a recompiled library)."""
        if any(pa.name == name for pa in self.parameters):
            raise ValueError(f"parameter {name!r} is declared twice")
        n = int(size)
        lo = np.broadcast_to(np.asarray(-np.inf if lb is None else lb, float), (n,)).copy()
        hi = np.broadcast_to(np.asarray(np.inf if ub is None else ub, float), (n,)).copy()
        g = np.clip(np.broadcast_to(np.asarray(guess, float), (n,)).copy(), lo, hi)
        sc = np.broadcast_to(np.asarray(scale, float), (n,)).copy()
        index = slice(self.n_p, self.n_p + n)
        self.parameters.append(Parameter(name, n, lo, hi, g, sc, index, bool(fixed)))
        self._nlp = None
        return index

    def link(self, i: int, j: int, fn, lb, ub, name: str = ""):
        """``fn(ends_i, ends_j)`` -> SX column within [lb, ub] (e.g. a guard at the switch)."""
        self.linkages.append((i, j, fn, lb, ub, name))
        self._nlp = None

    def add_event(self, i: int, j: int, name: str, size: int, fn, lb, ub, var_lb=None, var_ub=None,
                  guess=0.0, scale=1.0) -> slice:
        """An event between the end of phase i and the start of phase j with its own ``size``
        decision variables ``v`` (e.g. the impulse of a plastic impact) and rows
        ``fn(ends_i, ends_j, v)`` -> SX column within [lb, ub] (e.g. m (v+ - v-) - v = 0).

        The variables are a free static parameter block named ``name`` (within [var_lb, var_ub],
        ``guess`` and ``scale`` as in :meth:`add_parameter`): they are in ``Solution.parameters[name]``,
        in guesses and warm starts by that name, and in ``Ends.p`` at the returned rows (for the
        objective and other constraints). The rows are one linkage (i, j), ``layout.g_event[name]``;
        under ``solver="fatrop"`` j must be i + 1, as for any linkage."""
        if name in self.events:
            raise ValueError(f"event {name!r} is declared twice")
        if not (0 <= i < len(self.phases) and 0 <= j < len(self.phases)):
            raise ValueError(f"event {name!r}: phases {i} and {j}, expected indices of the "
                             f"{len(self.phases)} phases added")
        index = self.add_parameter(name, size, var_lb, var_ub, guess, scale)
        self.link(i, j, lambda a, b: fn(a, b, a.p[index]), lb, ub, name=f"event {name}")
        self.events[name] = len(self.linkages) - 1
        return index

    def add_epigraph(self, name: str, phase, fn, where: str = "points", lb=0.0, ub=np.inf, scale=1.0,
                     guess=None) -> slice:
        """A free scalar s (a static parameter named ``name`` within [lb, ub]) bounding ``fn`` over a
        phase: rows fn(x, u, z[, t, p]) - s <= 0 held ``where`` a path constraint of the phase is
        (:meth:`Phase.add_path`: "points", "points-but-last", "everywhere", "between"; between the
        points fn must be affine in (x, u, z) and cannot take t). A column fn has one row per entry,
        each bounded by the same s: fn = [u; -u] makes s the peak |u|. Minimising s (returned: its
        row in ``Ends.p``, e.g. ``set_objective(lambda ends: ends[0].p[k])``) minimises the peak.

        ``phase``: its index in this problem (or the :class:`Phase`). ``guess``: s's starting value
        (default: lb if finite, else 0). The constraint is added to the phase (its name: ``name``)."""
        if name in self.epigraphs:
            raise ValueError(f"epigraph {name!r} is declared twice")
        pi = phase if isinstance(phase, int) else next((k for k, ph in enumerate(self.phases) if ph is phase), None)
        if pi is None or not 0 <= pi < len(self.phases):
            raise ValueError(f"epigraph {name!r}: phase {phase!r} is not a phase of this problem")
        if any(pa.name == name for pa in self.parameters):
            raise ValueError(f"parameter {name!r} is declared twice")
        if guess is None:
            guess = lb if np.isfinite(lb) else 0.0
        k = slice(self.n_p, self.n_p + 1)             # its row of p, once declared (after add_path's checks)
        if "t" in takes(fn):
            def row(x, u, z, t, p):
                return ca.vec(call(fn, x, u, z, t, p)) - p[k]
        else:
            def row(x, u, z, p):
                return ca.vec(call(fn, x, u, z, None, p)) - p[k]
        ph = self.phases[pi]
        ph.add_path(row, -np.inf, 0.0, name=name, where=where)
        self.add_parameter(name, 1, lb, ub, guess, scale)
        self.epigraphs[name] = (pi, ph.path[-1])
        return k

    def add_boundary(self, phases, fn, lb, ub, name: str = ""):
        """A boundary constraint over the ends of any number of phases: ``fn(ends)`` -> SX column
        within [lb, ub], ``ends`` the :class:`Ends` of ``phases`` (indices) in the order given."""
        self.multiphase_boundaries.append((list(phases), fn, lb, ub, name))
        self._nlp = None

    def add_periodic(self, first: int, last: int, index=None, offset=None, name: str = "periodic"):
        """Periodicity over the phase sequence: the state at the end of phase ``last`` equals the state at the
        start of phase ``first`` (``index``: some of the states; ``offset``: x_last(end) = x_first(start) +
        offset, e.g. a stride), as one boundary constraint over both phases (:meth:`add_boundary`), rows
        ``layout.g_multiphase``. A cycle of free durations (a hop, a gait) is then one period of an orbit.
        The stage-wise transcription (FATROP) cannot hold it (it couples the first stage to the last)."""
        if not (0 <= first < len(self.phases) and 0 <= last < len(self.phases)):
            raise ValueError(f"periodic {name!r}: phases {first} and {last}, expected indices of the "
                             f"{len(self.phases)} phases added")
        idx = slice(None) if index is None else index
        if offset is None:
            n = self.phases[first].nx if index is None else len(np.arange(self.phases[first].nx)[idx])
            off = np.zeros(n)
        else:
            off = np.asarray(offset, float)
        self.add_boundary([first, last], lambda ends: ends[1].xf[idx] - ends[0].x0[idx] - ca.DM(off), 0.0, 0.0,
                          name=name)

    def set_start_time(self, lb: float, ub: float, guess: float | None = None):
        """Make the first phase's start time a decision variable within [lb, ub] (by default the
        problem starts at t = 0); ``guess`` defaults to the middle of a finite range, else to the
        finite bound, else 0."""
        if not lb <= ub:
            raise ValueError(f"start time bounds [{lb}, {ub}]: expected lb <= ub")
        if guess is None:
            fin = [b for b in (lb, ub) if np.isfinite(b)]
            guess = 0.5 * (lb + ub) if len(fin) == 2 else (fin[0] if fin else 0.0)
        self.start_time = (float(lb), float(ub), float(np.clip(guess, lb, ub)))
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
    def point_functions(self, ph: Phase):
        """Per-point constraint functions of a phase on its scaled point vector v = [x; u; z]/scale.

        Three variants (first point, interior points, last point) differ only in which rows are
        present (invariant at the start, path constraints with at_end=False). Returns
        {variant: (Function, rows)} with rows a list of (kind, n, lb, ub), kind in
        {"algebraic", "invariant", "path"}.
        """
        nx, nu, nz = ph.nx, ph.nu, ph.nz
        v = ca.SX.sym("v", nx + nu + nz)
        t, p = ca.SX.sym("t"), ca.SX.sym("p", self.n_p)
        x = ca.DM(ph.x_scale) * v[:nx]
        u = ca.DM(ph.u_scale) * v[nx:nx + nu]
        z = ca.DM(ph.z_scale) * v[nx + nu:]
        # every row once, with where it applies: (expression, (kind, n, lb, ub), variants)
        pieces = []
        if ph.algebraic is not None:
            pieces.append((ca.vec(call(ph.algebraic, x, u, z, t, p)), "algebraic", 0.0, 0.0, {"first", "mid", "last"}))
        if ph.invariant is not None:
            at = {"first", "mid", "last"} if ph.invariant_at_start else {"mid", "last"}
            pieces.append((ca.vec(call(ph.invariant, x, u, z, t, p)), "invariant", 0.0, 0.0, at))
        for c in (c for c in ph.path if c.at_points):
            pieces.append((ca.vec(call(c.fn, x, u, z, t, p)), "path", c.lb, c.ub,
                           {"first", "mid", "last"} if c.at_end else {"first", "mid"}))
        out = {}
        for variant in ("first", "mid", "last"):
            used = [p for p in pieces if variant in p[4]]
            g = ca.vertcat(*[p[0] for p in used]) if used else ca.SX(0, 1)
            rows = [(kind, e.shape[0], lb, ub) for e, kind, lb, ub, _ in used]
            out[variant] = (ca.Function(f"points_{ph.name}_{variant}", [v, t, p], [g], ["v", "t", "p"], ["g"]),
                            rows)
        return out

    def _syms(self, ph: Phase):
        return ca.SX.sym("x", ph.nx), ca.SX.sym("u", ph.nu), ca.SX.sym("z", ph.nz), ca.SX.sym("t"), \
            ca.SX.sym("p", self.n_p)

    def interval_function(self, ph: Phase, sch):
        """Defects (differential states only) and running-cost quadrature of one interval, on the
        scaled vectors of its s + 1 points and the interval length h."""
        nx, nu = ph.nx, ph.nu
        s = sch.points_per_interval
        vs = [ca.SX.sym(f"v{i}", nx + nu + ph.nz) for i in range(s + 1)]
        h, tk, p = ca.SX.sym("h"), ca.SX.sym("t_k"), ca.SX.sym("p", self.n_p)
        tp = [tk + c * h for c in (0.0, *sch.inner_fractions, 1.0)]       # the points' times
        X = [ca.DM(ph.x_scale) * v[:nx] for v in vs]
        U = [ca.DM(ph.u_scale) * v[nx:nx + nu] for v in vs]
        Z = [ca.DM(ph.z_scale) * v[nx + nu:] for v in vs]
        F = [call(ph.dynamics, X[i], U[i], Z[i], tp[i], p) for i in range(s + 1)]
        d = ca.vertcat(*[e[ph.differential.tolist()] for e in sch.defects(X, F, h)])
        cost = ca.SX(0)
        if ph.running_cost is not None:
            for wi, i in zip(sch.quadrature(h), range(s + 1)):
                cost += wi * call(ph.running_cost, X[i], U[i], Z[i], tp[i], p)
        # path constraints held between the points: on the interpolant's inner control points
        between, lb, ub = [], [], []
        for c in ph.path:
            if c.between:
                if "p" in takes(c.fn):
                    xs, us, zs = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("z", ph.nz)
                    check_affine(ph.name, c.name, call(c.fn, xs, us, zs, None, p), ca.vertcat(xs, us, zs))
                for xc, uc, zc in sch.inner_control_points(X, F, U, Z, h):
                    e = ca.vec(call(c.fn, xc, uc, zc, None, p))
                    between.append(e)
                    lb.append(np.broadcast_to(np.asarray(c.lb, float), e.shape[:1]))
                    ub.append(np.broadcast_to(np.asarray(c.ub, float), e.shape[:1]))
        b = ca.vertcat(*between) if between else ca.SX(0, 1)
        bounds = (np.concatenate(lb), np.concatenate(ub)) if between else (np.zeros(0), np.zeros(0))
        # piecewise-linear controls: inner controls on the line between the end controls
        off = [U[i] - ((1 - c) * U[0] + c * U[s]) for i, c in enumerate(sch.inner_fractions, start=1)]
        lin = off if ph.linear_controls else []
        if ph.midpoint_control_weight > 0 and off:
            cost += ph.midpoint_control_weight * h * sum(ca.sumsqr(e) for e in off)
        if ph.control_rate_weight > 0:
            fr = [0.0, *sch.inner_fractions, 1.0]
            cost += ph.control_rate_weight * sum(ca.sumsqr(U[i + 1] - U[i]) / ((fr[i + 1] - fr[i]) * h)
                                                 for i in range(s))
        if ph.rate_costs:
            fr = [0.0, *sch.inner_fractions, 1.0]
            for c in ph.rate_costs:
                E = [ca.vec(call(c.fn, X[i], U[i], Z[i], tp[i], p)) for i in range(s + 1)]
                cost += c.weight * sum(ca.sumsqr(E[i + 1] - E[i]) / ((fr[i + 1] - fr[i]) * h) for i in range(s))
        d = ca.vertcat(d, *lin)
        integ = [sum(wi * ca.vec(call(c.fn, X[i], U[i], Z[i], tp[i], p)) for wi, i in zip(sch.quadrature(h),
                                                                                        range(s + 1)))
                 for c in ph.integrals]
        q = ca.vertcat(*integ) if integ else ca.SX(0, 1)
        return ca.Function(f"interval_{ph.name}", vs + [h, tk, p], [d, cost, b, q]), bounds

    def parameter_column(self, Pw, Pf):
        """The column ``p`` (physical units, declaration order) from the scaled free parameters ``Pw``
        (w's last block) and the fixed ones ``Pf`` (the NLP's parameter)."""
        pieces, kw, kf = [], 0, 0
        for pa in self.parameters:
            if pa.fixed:
                pieces.append(Pf[kf:kf + pa.size])
                kf += pa.size
            else:
                pieces.append(ca.DM(pa.scale) * Pw[kw:kw + pa.size])
                kw += pa.size
        return ca.vertcat(*pieces) if pieces else self.sym(0, 1)

    def build(self):
        """Transcribe into one NLP; sets :attr:`layout` and bounds. Returns the build time [s].

        Per phase, the point constraints are one function mapped over the collocation points and
        the defects one function mapped over the intervals: with ``symbolic="SX"`` the maps are
        inlined into one expression graph; with "MX" they stay map nodes, so derivatives are built
        once per function.
        """
        t_start = time.perf_counter()
        em = _Emitter()
        t_begin = self.sym.sym("t_start") if self.start_time is not None else None
        t0 = t_begin if t_begin is not None else self.sym(0)
        free = [pa for pa in self.parameters if not pa.fixed]
        fixed = [pa for pa in self.parameters if pa.fixed]
        n_free, n_fixed = sum(pa.size for pa in free), sum(pa.size for pa in fixed)
        Pw = self.sym.sym("p", n_free)                   # scaled free parameters (w's last block)
        Pf = self.sym.sym("p_fixed", n_fixed)            # the fixed ones: the NLP's parameter
        p_phys = self.parameter_column(Pw, Pf)
        for ph in self.phases:
            T = self._build_phase(em, ph, t0, p_phys)
            t0 = t0 + T
        self._build_couplings(em)
        self._build_globals(em, Pw, n_free, t_begin)
        self._finish_build(em, Pf if n_fixed else None)
        self.build_time = time.perf_counter() - t_start
        return self.build_time

    def _build_phase(self, em, ph: Phase, t0, p_phys):
        """One phase's variables (T, then its points) and rows (points, defects, between, control
        tie, integrals, boundary), and its layout; returns its duration T."""
        sch = scheme(ph.scheme)
        T, V, (iT, ix, iu, iz) = self._phase_variables(em, ph, sch)
        pts, tpts = self._phase_point_rows(em, ph, sch, V, T, t0, p_phys)
        g_def, g_btw, qi = self._phase_interval_rows(em, ph, sch, V, T, tpts, p_phys)
        P = V.shape[1]
        nv = ph.nx + ph.nu + ph.nz
        sc = {k: ca.DM(getattr(ph, k + "_scale")) for k in ("x", "u", "z")}
        sl = {"x": slice(0, ph.nx), "u": slice(ph.nx, ph.nx + ph.nu), "z": slice(ph.nx + ph.nu, nv)}
        first, last = V[:, 0], V[:, P - 1]
        ends = Ends(x0=sc["x"] * first[sl["x"]], xf=sc["x"] * last[sl["x"]],
                    u0=sc["u"] * first[sl["u"]], uf=sc["u"] * last[sl["u"]],
                    z0=sc["z"] * first[sl["z"]], zf=sc["z"] * last[sl["z"]], t0=t0, T=T, p=p_phys)
        em.ends_all.append(ends)
        g_tie = self._phase_control_tie(em, ph, sch, V, sl["u"])
        g_int = self._phase_integral_rows(em, ph, qi)
        g_bnd = [em.add_rows(c_.fn(ends), c_.lb, c_.ub) for c_ in ph.boundary]
        em.layout.phases.append(PhaseLayout(
            T=iT, x=ix, u=iu, z=iz,
            g_algebraic=np.array([p["algebraic"] for p in pts]),
            g_invariant=[p["invariant"] for p in pts], g_path=[p["path"] for p in pts],
            g_defect=g_def, g_between=g_btw, g_boundary=np.concatenate(g_bnd) if g_bnd else np.zeros(0, int),
            g_control_tie=g_tie, g_integral=g_int))
        return T

    def _phase_variables(self, em, ph: Phase, sch):
        """The phase's entries of w (T, then the scaled [x; u; z] of each point) with their bounds;
        returns (T, V, (its indices of T, x, u, z))."""
        s = sch.points_per_interval
        P = s * ph.intervals + 1
        nv = ph.nx + ph.nu + ph.nz
        T = self.sym.sym(f"T_{ph.name}")
        V = self.sym.sym(f"v_{ph.name}", nv, P)      # column j: scaled [x; u; z] of point j
        em.w_parts += [T, ca.vec(V)]
        iT = em.wc.take(1)
        iV = em.wc.take(nv * P).reshape(P, nv)
        ix, iu, iz = iV[:, :ph.nx], iV[:, ph.nx:ph.nx + ph.nu], iV[:, ph.nx + ph.nu:]
        tlb, tub = ph.duration_bounds
        em.lbw.append([tlb])
        em.ubw.append([tub])
        for j in range(P):
            lo = {"x": ph.x_lb.copy(), "u": ph.u_lb.copy(), "z": ph.z_lb.copy()}
            hi = {"x": ph.x_ub.copy(), "u": ph.u_ub.copy(), "z": ph.z_ub.copy()}
            where = "start" if j == 0 else "end" if j == P - 1 else None
            for kind, index, lb_, ub_ in ph.point_bounds.get(where, []):
                lo[kind][index] = lb_
                hi[kind][index] = ub_
            em.lbw += [lo["x"] / ph.x_scale, lo["u"] / ph.u_scale, lo["z"] / ph.z_scale]
            em.ubw += [hi["x"] / ph.x_scale, hi["u"] / ph.u_scale, hi["z"] / ph.z_scale]
        return T, V, (iT, ix, iu, iz)

    def _phase_point_rows(self, em, ph: Phase, sch, V, T, t0, p_phys):
        """The point rows (first, mapped inner, last point); returns their rows per point and the
        points' times (1 x P)."""
        P = V.shape[1]
        fns = self.point_functions(ph)
        tau = point_times(sch, ph.intervals, ph.fractions)
        tpts = t0 + T * ca.DM(tau).T                   # 1 x P times of the points
        pts = em.add_g(fns["first"][0](V[:, 0], tpts[0], p_phys), fns["first"][1], 1)
        if P > 2:
            pts += em.add_g(fns["mid"][0].map(P - 2)(V[:, 1:P - 1], tpts[1:P - 1], p_phys), fns["mid"][1], P - 2)
        pts += em.add_g(fns["last"][0](V[:, P - 1], tpts[P - 1], p_phys), fns["last"][1], 1)
        return pts, tpts

    def _phase_interval_rows(self, em, ph: Phase, sch, V, T, tpts, p_phys):
        """The interval function mapped over the intervals: the defect and between rows, the running
        costs; returns (defect rows, between rows, the intervals' quadratures of the integrals)."""
        s = sch.points_per_interval
        P = V.shape[1]
        h = T * ca.DM(ph.fractions).T          # 1 x N interval lengths
        ivf, (blb, bub) = self.interval_function(ph, sch)
        cols = [V[:, i:P - 1:s] if i < s else V[:, s::s] for i in range(s + 1)]
        d, c, b, qi = ivf.map(ph.intervals)(*cols, h, tpts[0:P - 1:s], p_phys)
        nd, nb = d.shape[0], b.shape[0]
        em.g_parts.append(ca.vec(d))
        em.lbg.append(np.zeros(nd * ph.intervals))
        em.ubg.append(np.zeros(nd * ph.intervals))
        g_def = em.gc.take(nd * ph.intervals).reshape(ph.intervals, nd)
        em.g_parts.append(ca.vec(b))
        em.lbg.append(np.tile(blb, ph.intervals))
        em.ubg.append(np.tile(bub, ph.intervals))
        g_btw = em.gc.take(nb * ph.intervals).reshape(ph.intervals, nb)
        # the running cost, the midpoint-control and the control-rate costs (zero when none is set)
        if ph.has_cost:
            em.cost = em.cost + ca.sum2(c)
        return g_def, g_btw, qi

    def _phase_control_tie(self, em, ph: Phase, sch, V, su):
        """Radau's tie of the phase's first control (rows ``su`` of v) to the line through the next two;
        returns its rows (none for other schemes)."""
        # Radau collocates at the points 1..d of each interval: the phase's first control would enter
        # no equation (arbitrary, and a bound on u(0) would mean nothing), so it is tied to the line
        # through the first two collocated controls (the interpolant is linear from t0 to the second
        # collocated point, and u(0) is its value there). With linear controls and inner points the
        # interval's own rows already put u(0) on that line: the tie would repeat them (a rank-deficient
        # Jacobian that IPOPT pays for) and is left out.
        P = V.shape[1]
        g_tie = np.zeros(0, int)
        if isinstance(sch, Radau) and ph.nu and not (ph.linear_controls and sch.d > 1):
            if P > 2:
                tp = point_times(sch, ph.intervals, ph.fractions)
                r = (tp[1] - tp[0]) / (tp[2] - tp[1])
                g_tie = em.add_rows(V[su, 0] - (1 + r) * V[su, 1] + r * V[su, 2], 0.0, 0.0)
            else:
                g_tie = em.add_rows(V[su, 0] - V[su, 1], 0.0, 0.0)
        return g_tie

    def _phase_integral_rows(self, em, ph: Phase, qi):
        """The integral constraints: each one's intervals' quadratures ``qi`` summed; returns their rows."""
        g_int = np.zeros(0, int)
        if ph.integrals:          # each integral: its intervals' quadratures summed
            rows = [ca.vec(call(c_.fn, *self._syms(ph))).shape[0] for c_ in ph.integrals]
            g_int = em.add_rows(ca.sum2(qi), np.concatenate([np.broadcast_to(np.asarray(c_.lb, float), (n,))
                                                             for c_, n in zip(ph.integrals, rows)]),
                                np.concatenate([np.broadcast_to(np.asarray(c_.ub, float), (n,))
                                                for c_, n in zip(ph.integrals, rows)]))
        return g_int

    def _build_couplings(self, em):
        """The rows between phases: the linkages, then the boundary constraints over several phases."""
        ends_all = em.ends_all
        for (i, j, fn, lb, ub, _name) in self.linkages:
            em.layout.g_linkage.append(em.add_rows(fn(ends_all[i], ends_all[j]), lb, ub))
        em.layout.g_event = {name: em.layout.g_linkage[k] for name, k in self.events.items()}
        for (idx, fn, lb, ub, _name) in self.multiphase_boundaries:
            em.layout.g_multiphase.append(em.add_rows(fn([ends_all[i] for i in idx]), lb, ub))

    def _build_globals(self, em, Pw, n_free, t_begin):
        """w's last blocks: the free parameters (and the fixed ones' rows of p), then the free start time."""
        layout = em.layout
        em.w_parts.append(Pw)
        layout.p = em.wc.take(n_free)
        kw, kf = 0, 0
        for pa in self.parameters:
            if pa.fixed:
                layout.fixed_parameters[pa.name] = np.arange(kf, kf + pa.size)
                kf += pa.size
                continue
            layout.parameters[pa.name] = layout.p[kw:kw + pa.size]
            kw += pa.size
            em.lbw.append(pa.lb / pa.scale)
            em.ubw.append(pa.ub / pa.scale)
        if t_begin is not None:
            em.w_parts.append(t_begin)
            layout.t_start = em.wc.take(1)
            em.lbw.append([self.start_time[0]])
            em.ubw.append([self.start_time[1]])

    def _finish_build(self, em, Pf):
        """The objective (Mayer term added), the NLP dict (with ``p`` = ``Pf`` unless None), the
        layout and the bounds set on the problem; the solvers and the stage form reset."""
        cost = em.cost
        if self.objective_fn is not None:
            cost = cost + self.objective_fn(em.ends_all)
        w = ca.vertcat(*em.w_parts)
        g = ca.vertcat(*em.g_parts)
        layout = em.layout
        layout.n_w, layout.n_g = w.shape[0], g.shape[0]
        self.layout = layout
        self._nlp = {"x": w, "f": cost, "g": g}
        if Pf is not None:
            self._nlp["p"] = Pf
        self.lbw = np.concatenate([np.ravel(a) for a in em.lbw])
        self.ubw = np.concatenate([np.ravel(a) for a in em.ubw])
        self.lbg = np.concatenate(em.lbg) if em.lbg else np.zeros(0)
        self.ubg = np.concatenate(em.ubg) if em.ubg else np.zeros(0)
        self._solver = None
        self._stage = None
        self._built_versions = [ph.version for ph in self.phases]

    def _get_solver(self, ipopt_options: dict):
        key = tuple(sorted((k, repr(v)) for k, v in {**ipopt_options, **{"nlpsol." + k: v for k, v in
                                                                         self.solver_options.items()}}.items()))
        key += (("solver", self.solver), ("stage_options", repr(sorted(self.stage_options.items()))))
        if self._solver is None or self._solver_opts != key:
            t = time.perf_counter()
            nlp = self._nlp
            if self.solver == "fatrop":
                st = self.stage_nlp()
                nlp = st.nlp
                opts = {**self.solver_options, "structure_detection": "manual", **st.structure,
                        "equality": st.equality, "fatrop": {"print_level": 0, **ipopt_options}}
            else:
                opts = {**self.solver_options, **{"ipopt." + k: v for k, v in ipopt_options.items()}}
                opts.setdefault("ipopt.print_level", 0)
                opts.setdefault("ipopt.sb", "yes")
            opts["print_time"] = False
            if self.codegen:
                from .codegen import compiled_nlpsol
                self._solver, self.codegen_info = compiled_nlpsol(nlp, opts, self.codegen_dir, plugin=self.solver)
            else:
                self._solver = ca.nlpsol("nlp", self.solver, nlp, opts)
            self._solver_opts = key
            self.build_time += time.perf_counter() - t
        return self._solver

    def create_solver(self, options: dict | None = None):
        """The ``nlpsol`` object for the solver's ``options`` (building the NLP first if needed; with
        ``codegen`` this compiles or loads the library): what :meth:`solve` would call."""
        if self.stale():
            self.build()
        return self._get_solver(dict(options or {}))

    def stage_nlp(self):
        """The stage-ordered form of this NLP (:func:`.stagewise.build_stagewise`), built once per build."""
        if self.stale():
            self.build()
        if self._stage is None or self._stage_key != repr(sorted(self.stage_options.items())):
            t = time.perf_counter()
            self._stage_key = repr(sorted(self.stage_options.items()))
            self._stage = build_stagewise(self, **self.stage_options)
            self.build_time += time.perf_counter() - t
        return self._stage

    # ------------------------------------------------------------------------------------------
    # guesses
    # ------------------------------------------------------------------------------------------
    def guess_vector(self, guesses, parameters: dict | None = None) -> np.ndarray:
        """Assemble ``w0`` from a list of :class:`Guess` (one per phase) or a :class:`Solution`.

        Static parameters start at ``parameters[name]`` if given, else at a :class:`Solution` guess's
        own values (where it has the same parameter), else at their declared guess."""
        if self.stale():
            self.build()
        w0 = np.zeros(self.layout.n_w)
        known = dict(guesses.parameters) if isinstance(guesses, Solution) else {}
        known.update(parameters or {})
        for pa in (pa for pa in self.parameters if not pa.fixed):
            val = np.asarray(known.get(pa.name, pa.guess), float).ravel()
            if val.size != pa.size:
                raise ValueError(f"parameter {pa.name!r}: a guess of {val.size} entries, expected {pa.size}")
            w0[self.layout.parameters[pa.name]] = val / pa.scale
        if self.start_time is not None:
            w0[self.layout.t_start] = guesses.phases[0].t0 if isinstance(guesses, Solution) else self.start_time[2]
        if isinstance(guesses, Solution):
            sol = guesses
            for p, (ph, lay) in enumerate(zip(self.phases, self.layout.phases)):
                ps = sol.phases[p]
                tau = point_times(scheme(ph.scheme), ph.intervals, ph.fractions)
                ts = ps.t0 + tau * ps.T
                smp = [ps.sample(t) for t in ts]
                w0[lay.T] = ps.T
                w0[lay.x] = np.array([s[0] for s in smp]) / ph.x_scale
                w0[lay.u] = np.array([s[1] for s in smp]) / ph.u_scale
                w0[lay.z] = np.array([s[2] for s in smp]) / ph.z_scale
            return w0
        for ph, lay, gs in zip(self.phases, self.layout.phases, guesses):
            tau = point_times(scheme(ph.scheme), ph.intervals, ph.fractions)

            def interp(a, tau=tau, gs=gs):
                a = np.asarray(a, float).reshape(len(gs.tau), -1)
                return np.column_stack([np.interp(tau, gs.tau, a[:, i]) for i in range(a.shape[1])])
            w0[lay.T] = gs.T
            w0[lay.x] = interp(gs.x) / ph.x_scale
            if lay.u.size and gs.u is not None:
                w0[lay.u] = interp(gs.u) / ph.u_scale
            if lay.z.size and gs.z is not None:
                w0[lay.z] = interp(gs.z) / ph.z_scale
        return w0

    # ------------------------------------------------------------------------------------------
    # solving
    # ------------------------------------------------------------------------------------------
    def solve(self, guess, ipopt_options: dict | None = None, multipliers: Solution | None = None,
              parameters: dict | None = None) -> Solution:
        """Solve from ``guess`` (list of :class:`Guess`, a :class:`Solution`, or a w0 vector);
        ``parameters``: starting values of static parameters by name (see :meth:`guess_vector`).

        A guess outside the bounds is moved onto them; ``Solution.info["guess_clipped"]`` counts the
        entries, and a warning says how many moved further than round-off (not for a warm start
        from a :class:`Solution`, whose interpolant may graze the bounds between its points).
        Raises :class:`SolverAborted` when IPOPT was stopped by an exception outside its algorithm
        (an interrupt). ``multipliers``: an earlier :class:`Solution` of this same NLP layout whose
        Lagrange multipliers (``lam_g``, ``lam_x``) start IPOPT's (with ``warm_start_init_point``).
        """
        if self.stale():
            self.build()
        solver = self._get_solver(dict(ipopt_options or {}))
        w0 = guess if isinstance(guess, np.ndarray) else self.guess_vector(guess, parameters)
        clipped = np.clip(w0, self.lbw, self.ubw)
        n_clipped = int(np.count_nonzero(clipped != w0))
        # round-off (a warm start resampled onto its own bounds) is not worth a warning
        n_far = int(np.count_nonzero(np.abs(clipped - w0) > 1e-6 * (1 + np.abs(clipped))))
        if n_far and not isinstance(guess, Solution):   # a resampled optimum may graze its bounds
            warnings.warn(f"{n_far} of {len(w0)} guess entries lay outside their bounds and were moved onto them",
                          stacklevel=2)
        self._fixed_values = self._fixed_vector(parameters)
        t = time.perf_counter()
        st = self.stage_nlp() if self.solver == "fatrop" else None
        args = {"x0": clipped, "lbx": self.lbw, "ubx": self.ubw, "lbg": self.lbg, "ubg": self.ubg}
        if st is not None:
            args = {"x0": st.to_stage(clipped), "lbx": st.lbx, "ubx": st.ubx, "lbg": st.lbg, "ubg": st.ubg}
        if self._fixed_values.size:
            args["p"] = self._fixed_values
        if multipliers is not None:
            if multipliers.lam_g is None or len(multipliers.lam_g) != len(self.lbg):
                raise ValueError("multipliers: expected a Solution of this problem's NLP layout (lam_g of "
                                 f"{len(self.lbg)} rows)")
            if st is None:
                args.update(lam_g0=multipliers.lam_g, lam_x0=multipliers.lam_x)
            else:
                held = (st.lbx > -np.inf) | (st.ubx < np.inf)       # bounds sit on one copy of each entry
                lam_x0 = np.where(held, np.asarray(multipliers.lam_x)[st.w_src], 0.0)
                args.update(lam_g0=st.lam_g_to_stage(multipliers.lam_g), lam_x0=lam_x0)
        res = solver(**args)
        wall = time.perf_counter() - t
        stats = solver.stats()
        if st is not None:          # FATROP returns a flag: say which solver and what it means
            stats = dict(stats, return_status=f"FATROP {stats.get('return_status')} "
                                              f"({stats.get('unified_return_status', '?')})")
        if stats.get("return_status") == "NonIpopt_Exception_Thrown":
            raise SolverAborted("IPOPT was stopped by an exception outside its algorithm (an interrupt?)")
        x_opt, lam_g, lam_x = (np.array(res[k]).ravel() for k in ("x", "lam_g", "lam_x"))
        if st is not None:
            x_opt, lam_g, lam_x = st.from_stage(x_opt), st.lam_g_from_stage(lam_g, len(self.lbg)), \
                st.lam_x_from_stage(lam_x)
        sol = self.solution_from_vector(x_opt, float(res["f"]), stats, wall)
        sol.lam_g, sol.lam_x = lam_g, lam_x
        sol.info["guess_clipped"] = n_clipped
        sol.info["ipopt_stats"] = {k: v for k, v in stats.items() if k != "iterations"}   # timings, counts
        sol.info["ipopt_options"] = dict(ipopt_options or {})
        return sol

    def replay(self, sol: Solution, rtol: float = 1e-11, atol: float = 1e-12):
        """``sol``'s controls integrated through the phases' own ODE/DAE: end-state and objective
        mismatch (:func:`jumpopt.collocation.replay.replay`)."""
        from .replay import replay
        return replay(self, sol, rtol, atol)

    def solution_from_vector(self, w, objective, stats, wall) -> Solution:
        phases = []
        t0 = float(w[self.layout.t_start][0]) if self.layout.t_start.size else 0.0
        pv = self.parameter_vector(w)
        for ph, lay in zip(self.phases, self.layout.phases):
            T = float(w[lay.T][0])
            x, u, z = w[lay.x] * ph.x_scale, w[lay.u] * ph.u_scale, w[lay.z] * ph.z_scale
            tau = point_times(scheme(ph.scheme), ph.intervals, ph.fractions)
            f = np.array([np.asarray(call(ph.dynamics, x[j], u[j], z[j], t0 + tau[j] * T, pv)).ravel()
                          for j in range(len(x))])
            phases.append(PhaseSolution(name=ph.name, scheme=ph.scheme, intervals=ph.intervals, t0=t0, T=T,
                                        fractions=ph.fractions,
                                        t=t0 + tau * T, x=x, u=u, z=z, xdot=f,
                                        state_names=list(ph.state_names), control_names=list(ph.control_names),
                                        algebraic_names=list(ph.algebraic_names)))
            t0 += T
        return Solution(phases=phases, objective=objective, status=stats.get("return_status", "?"),
                        success=bool(stats.get("success", False)), iterations=int(stats.get("iter_count", -1)),
                        solve_time=wall, build_time=getattr(self, "build_time", 0.0),
                        n_variables=self.layout.n_w, n_constraints=self.layout.n_g, w=w,
                        parameters={pa.name: pv[pa.index].copy() for pa in self.parameters}, p=pv)

    def _fixed_vector(self, parameters: dict | None = None) -> np.ndarray:
        """The fixed parameters' values (declaration order): ``parameters[name]`` or the declared value."""
        vals = []
        for pa in (pa for pa in self.parameters if pa.fixed):
            v = np.asarray((parameters or {}).get(pa.name, pa.guess), float).ravel()
            if v.size != pa.size:
                raise ValueError(f"parameter {pa.name!r}: a value of {v.size} entries, expected {pa.size}")
            vals.append(v)
        return np.concatenate(vals) if vals else np.zeros(0)

    def parameter_vector(self, w, fixed_values=None) -> np.ndarray:
        """The static parameters (physical units, declaration order) of a decision vector ``w``: the free
        ones from ``w``, the fixed ones from ``fixed_values`` (default: those of the last solve, else
        the declared values)."""
        if not self.parameters:
            return np.zeros(0)
        if fixed_values is None:
            fixed_values = getattr(self, "_fixed_values", None)
            if fixed_values is None:
                fixed_values = self._fixed_vector()
        out, kw, kf = [], 0, 0
        wp = np.asarray(w)[self.layout.p]
        for pa in self.parameters:
            if pa.fixed:
                out.append(np.asarray(fixed_values[kf:kf + pa.size], float))
                kf += pa.size
            else:
                out.append(wp[kw:kw + pa.size] * pa.scale)
                kw += pa.size
        return np.concatenate(out)
