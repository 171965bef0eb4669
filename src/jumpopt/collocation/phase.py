"""What a phase is: variables, dynamics, bounds, constraints, duration. No transcription here.

A :class:`Phase` describes a semi-explicit DAE

    x' = F(x, u, z)          (``dynamics``; collocated for the ``differential`` states only - the
                              others are fixed at every point by the invariants: coordinate
                              partitioning of a constrained mechanism)
    0  = A(x, u, z)          (``algebraic``, enforced at every collocation point)
    0  = I(x, u, z)          (``invariant``: e.g. holonomic constraints; at every point, or every
                              point but the first when continuity with an earlier phase already
                              implies it there - enforcing it twice would make the NLP degenerate)
    lb <= c(x, u, z) <= ub   (``path`` constraints; ``where`` they hold: at the collocation
                              points, all but the last point, the points and between them, or
                              between them only)

on a free or fixed duration, with simple bounds on x, u, z and boundary constraints on the phase's
end points. How it is discretised is the transcription's business (:mod:`.transcription`).

Time and static parameters. Any of these functions may also take the time ``t`` (the point's time
from the problem's start, a scalar) and the problem's static parameters ``p`` (the column of every
:meth:`~jumpopt.collocation.MultiPhaseProblem.add_parameter`, in the order declared): a
``casadi.Function`` whose inputs are *named* ``x``, ``u``, ``z``, ``t``, ``p`` (any subset, any
order) gets them by name; a Python callable whose signature names ``t`` or ``p`` gets them as
keywords. Functions without those names are autonomous and parameter-free, as before. Boundary,
linkage and objective callables see the parameters as ``Ends.p``.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .transcription import mesh_fractions


@dataclass
class Ends:
    """Symbolic end-point values of a phase, handed to boundary, linkage and objective callables."""
    x0: ca.SX
    xf: ca.SX
    u0: ca.SX
    uf: ca.SX
    z0: ca.SX
    zf: ca.SX
    t0: ca.SX
    T: ca.SX
    p: ca.SX | None = None       # the problem's static parameters (physical units)

    @property
    def tf(self):
        return self.t0 + self.T


#: where a path constraint holds: every collocation point; every point but the phase's last (where
#: end-point bounds may already decide it); the points and the interpolant between them; or only
#: between them (for a quantity whose point values are plain bounds already)
WHERE = ("points", "points-but-last", "everywhere", "between")


@dataclass
class RateCost:
    """A cost weight * int |d fn(x, u, z)/dt|^2 dt (:meth:`Phase.add_rate_cost`)."""
    fn: object                 # callable returning an SX column
    weight: float
    name: str = ""


@dataclass
class Constraint:
    """An expression with its bounds (scalar bounds broadcast)."""
    fn: object                 # callable returning an SX column
    lb: object
    ub: object
    name: str = ""
    where: str = "points"      # path constraints: one of WHERE

    @property
    def at_points(self) -> bool:
        return self.where != "between"

    @property
    def at_end(self) -> bool:
        return self.where != "points-but-last"

    @property
    def between(self) -> bool:
        return self.where in ("everywhere", "between")


def _bounds(n, lb, ub):
    lb = np.broadcast_to(np.asarray(-np.inf if lb is None else lb, float), (n,)).copy()
    ub = np.broadcast_to(np.asarray(np.inf if ub is None else ub, float), (n,)).copy()
    return lb, ub


ARGUMENTS = ("x", "u", "z", "t", "p")


def takes(fn) -> set:
    """Which of ``t`` and ``p`` a phase function takes (by input name or keyword; see the module docstring)."""
    if isinstance(fn, ca.Function):
        return {"t", "p"} & set(fn.name_in())
    try:
        return {"t", "p"} & set(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        return set()


def call(fn, x, u, z, t=None, p=None):
    """Evaluate a phase function on a point's (x, u, z) and, where it takes them, its time and parameters."""
    extra = takes(fn)
    if isinstance(fn, ca.Function):
        if not extra:
            return fn(x, u, z)
        vals = {"x": x, "u": u, "z": z, "t": t, "p": p}
        unknown = [n for n in fn.name_in() if n not in vals]
        if unknown:
            raise ValueError(f"{fn.name()}: inputs {unknown}: expected names among {', '.join(ARGUMENTS)}")
        return fn(*[vals[n] for n in fn.name_in()])
    return fn(x, u, z, **{k: v for k, v in (("t", t), ("p", p)) if k in extra})


def check_affine(phase: str, name: str, expr, xuz) -> None:
    """A path constraint held between the points must be affine in (x, u, z) (parameters are constants)."""
    if not ca.is_linear(ca.vec(expr), xuz):
        raise ValueError(f"phase {phase}: path constraint {name!r} held between the points must be "
                         "affine in (x, u, z)")


def _size_in(fn: ca.Function, name: str, position: int) -> int:
    names = fn.name_in()
    if takes(fn):
        return fn.size1_in(names.index(name)) if name in names else 0
    return fn.size1_in(position) if position < fn.n_in() else 0


def _with_z(fn: ca.Function, what: str) -> ca.Function:
    """A Function of (x, u) (a problem without algebraic variables) as one of (x, u, z) with z empty."""
    if fn.n_in() == 3 or takes(fn):
        return fn
    if fn.n_in() != 2:
        raise ValueError(f"{what}: expected a casadi.Function of (x, u) or (x, u, z), got {fn.n_in()} inputs")
    x, u = ca.SX.sym("x", fn.size1_in(0)), ca.SX.sym("u", fn.size1_in(1))
    z = ca.SX.sym("z", 0)
    return ca.Function(fn.name(), [x, u, z], fn(x, u) if fn.n_out() > 1 else [fn(x, u)], ["x", "u", "z"],
                       fn.name_out())


@dataclass
class Phase:
    """One phase of a multi-phase optimal control problem.

    ``dynamics``: ``casadi.Function`` (x, u, z) -> x' (or (x, u) -> x' without algebraic variables).
    ``mesh``: optional interval weights (the interval lengths are T times the normalised weights;
    default uniform). ``algebraic``: optional Function
    (x, u, z) -> residual. ``running_cost``: optional Function (x, u, z) -> scalar, integrated over
    the phase by the scheme's own quadrature. ``duration``: a number (fixed) or (lb, ub) (free).
    ``linear_controls``: for schemes with inner points (Hermite-Simpson, Radau), hold each inner
    control on the straight line between the interval's end controls, so the controls are linear
    over each interval, the interpolant the replay and ``Solution.sample`` use. This is the default
    (None is True) for both, because a default must never report an objective its controls cannot
    produce. ``linear_controls=False`` frees the inner values (the controls then linear between
    consecutive points): Radau then keeps its full order on smooth problems (radau-3 on an LQ
    problem: objective error order 5 free, 4 linear; Hermite-Simpson 4 either way), at the risk
    below. Free inner controls ring on arcs where the objective barely depends on them
    (node/midpoint alternation on a singular arc), and the solution then reports an objective its
    sampled controls do not produce: on the Goddard rocket (COPS, singular thrust arc) at 50
    intervals, Hermite-Simpson with free inner controls reports h_f 1.01284, above the true maximum,
    and its controls replayed through the ODE miss it by 1.4e-3; with linear controls it replays
    within 2e-8 (Radau-3: 3e-3 against 1e-9; ``tests/test_collocation.py``). The price: a
    bang-bang switch inside an interval becomes a ramp (minimum time 2.0033 instead of 2 at 20
    intervals, replayed exactly). Check with :meth:`MultiPhaseProblem.replay`.
    ``midpoint_control_weight`` w: a softer remedy for free inner
    controls (the jump's choice), adding w h |u_inner - line|^2 per interval to the cost.
    ``control_rate_weight`` w: adds w sum |u_i+1 - u_i|^2 / (t_i+1 - t_i) over consecutive
    collocation points (the integral of
    w |du/dt|^2 for controls linear between the points): a cost on the control's rate, which leaves
    a constant control free. :meth:`add_rate_cost` does the same for any function of (x, u, z) (e.g. a
    contact force's rate).
    """
    name: str
    dynamics: ca.Function
    intervals: int
    duration: float | tuple
    scheme: str = "hermite-simpson"
    algebraic: ca.Function | None = None
    invariant: ca.Function | None = None
    invariant_at_start: bool = True
    differential: object = None      # indices of the states with defect equations (default: all)
    running_cost: ca.Function | None = None
    mesh: object = None          # interval weights (N, normalised): None is a uniform mesh
    linear_controls: bool | None = None      # None: True for schemes with inner points
    midpoint_control_weight: float = 0.0
    control_rate_weight: float = 0.0
    x_scale: object = None       # typical magnitudes: the NLP works with x / x_scale (etc.)
    u_scale: object = None
    z_scale: object = None
    state_names: list = field(default_factory=list)
    control_names: list = field(default_factory=list)
    algebraic_names: list = field(default_factory=list)
    path: list = field(default_factory=list)
    boundary: list = field(default_factory=list)
    integrals: list = field(default_factory=list)
    rate_costs: list = field(default_factory=list)

    def __post_init__(self):
        if self.linear_controls is None:
            self.linear_controls = self.scheme != "trapezoidal"
        self.dynamics = _with_z(self.dynamics, "dynamics")
        if self.running_cost is not None:
            self.running_cost = _with_z(self.running_cost, "running_cost")
        self.nx = _size_in(self.dynamics, "x", 0)
        self.nu = _size_in(self.dynamics, "u", 1)
        self.nz = _size_in(self.dynamics, "z", 2)
        if self.algebraic is not None and not self.nz:
            self.nz = _size_in(self.algebraic, "z", 2)
        if self.dynamics.size1_out(0) != self.nx:
            raise ValueError(f"phase {self.name}: dynamics returns {self.dynamics.size1_out(0)} rows, "
                             f"expected nx = {self.nx}")
        if self.intervals < 1:
            raise ValueError(f"phase {self.name}: intervals must be >= 1")
        self.fractions = mesh_fractions(self.intervals, self.mesh)
        self.x_lb, self.x_ub = _bounds(self.nx, None, None)
        self.u_lb, self.u_ub = _bounds(self.nu, None, None)
        self.z_lb, self.z_ub = _bounds(self.nz, None, None)
        self.x_scale = np.broadcast_to(np.asarray(1.0 if self.x_scale is None else self.x_scale, float),
                                       (self.nx,)).copy()
        self.u_scale = np.broadcast_to(np.asarray(1.0 if self.u_scale is None else self.u_scale, float),
                                       (self.nu,)).copy()
        self.z_scale = np.broadcast_to(np.asarray(1.0 if self.z_scale is None else self.z_scale, float),
                                       (self.nz,)).copy()
        self.differential = np.arange(self.nx) if self.differential is None else np.asarray(self.differential)
        # per-end-point bounds (override the phase-wide ones at the first / last point)
        self.point_bounds = {"start": [], "end": []}
        self.state_names = self.state_names or [f"x{i}" for i in range(self.nx)]
        self.control_names = self.control_names or [f"u{i}" for i in range(self.nu)]
        self.algebraic_names = self.algebraic_names or [f"z{i}" for i in range(self.nz)]
        self.version = 0          # counts changes, so a problem built from this phase knows it is stale

    def _changed(self) -> None:
        self.version += 1

    @property
    def free_duration(self) -> bool:
        return not np.isscalar(self.duration)

    @property
    def duration_bounds(self) -> tuple[float, float]:
        if self.free_duration:
            return float(self.duration[0]), float(self.duration[1])
        return float(self.duration), float(self.duration)

    # bounds --------------------------------------------------------------------------------------
    def bound_states(self, lb=None, ub=None, index=None):
        self._bound(self.x_lb, self.x_ub, lb, ub, index)
        self._changed()

    def bound_controls(self, lb=None, ub=None, index=None):
        self._bound(self.u_lb, self.u_ub, lb, ub, index)
        self._changed()

    def bound_algebraic(self, lb=None, ub=None, index=None):
        self._bound(self.z_lb, self.z_ub, lb, ub, index)
        self._changed()

    def bound_at(self, where: str, kind: str, index, lb, ub):
        """Bounds on variable ``kind`` ("x", "u" or "z") at the phase's "start" or "end" point only.

        A point bound is the way to state a guard such as f_z = 0 at takeoff when the same variable
        also has a phase-wide bound (f_z >= 0): a constraint row would duplicate the active bound.
        """
        if where not in self.point_bounds or kind not in ("x", "u", "z"):
            raise ValueError("bound_at(where in {start, end}, kind in {x, u, z}, ...)")
        self.point_bounds[where].append((kind, index, lb, ub))
        self._changed()

    @staticmethod
    def _bound(lo, hi, lb, ub, index):
        idx = slice(None) if index is None else index
        if lb is not None:
            lo[idx] = lb
        if ub is not None:
            hi[idx] = ub

    # constraints ---------------------------------------------------------------------------------
    def add_path(self, fn, lb, ub, name: str = "", where: str = "points"):
        """``fn(x, u, z)`` -> SX column, held within [lb, ub] ``where`` (one of :data:`WHERE`):

        * ``"points"``: at every collocation point;
        * ``"points-but-last"``: not at the phase's last point, where end-point bounds may decide it;
        * ``"everywhere"`` (a constraint affine in x, u, z): also on the scheme's interpolant between
          the points, imposed on the interpolant's Bernstein control points, whose convex hull
          contains the curve (sufficient, slightly conservative);
        * ``"between"``: between the points only (for a quantity whose point values are plain
          bounds already, e.g. a state range: a row at the points would duplicate the bound).
        """
        if where not in WHERE:
            raise ValueError(f"phase {self.name}: path constraint {name!r}: where = {where!r}, expected one of "
                             f"{', '.join(WHERE)}")
        if where in ("everywhere", "between"):
            if "t" in takes(fn):
                raise ValueError(f"phase {self.name}: path constraint {name!r} held between the points cannot take "
                                 "t (its control points have no time of their own)")
            if "p" not in takes(fn):          # one taking p is checked when built (p's size is the problem's)
                x, u, z = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("z", self.nz)
                check_affine(self.name, name, fn(x, u, z), ca.vertcat(x, u, z))
        self.path.append(Constraint(fn, lb, ub, name, where))
        self._changed()

    def add_integral(self, fn, lb, ub, name: str = ""):
        """An integral constraint lb <= int_0^T fn(x, u, z) dt <= ub over the phase, by the scheme's own
        quadrature (the one of the running cost). ``fn`` -> SX column."""
        self.integrals.append(Constraint(fn, lb, ub, name))
        self._changed()

    def add_running_cost(self, fn) -> None:
        """Adds ``fn(x, u, z)`` (a Function, scalar) to the phase's running cost (integrated by the scheme's
        quadrature, as ``running_cost``)."""
        fn = _with_z(fn, "running cost")
        if self.running_cost is None:
            self.running_cost = fn
        else:
            x, u, z = (ca.SX.sym(n, k) for n, k in (("x", self.nx), ("u", self.nu), ("z", self.nz)))
            old = self.running_cost
            self.running_cost = ca.Function("running_cost", [x, u, z], [old(x, u, z) + fn(x, u, z)],
                                            ["x", "u", "z"], ["cost"])
        self._changed()

    def add_rate_cost(self, fn, weight: float, name: str = ""):
        """Adds ``weight`` sum |e_i+1 - e_i|^2 / (t_i+1 - t_i) over consecutive collocation points to the cost,
        e = ``fn(x, u, z)`` (an SX column): the integral of weight |de/dt|^2 for e linear between the points, as
        ``control_rate_weight`` does for the controls. A constant e costs nothing."""
        if not weight > 0:
            raise ValueError(f"phase {self.name}: rate cost {name!r}: weight = {weight!r}, expected > 0")
        self.rate_costs.append(RateCost(fn, float(weight), name))
        self._changed()

    @property
    def has_cost(self) -> bool:
        """Whether the phase adds to the objective (a running cost, a control tie's or a rate's weight)."""
        return (self.running_cost is not None or self.midpoint_control_weight > 0 or self.control_rate_weight > 0
                or bool(self.rate_costs))

    def add_boundary(self, fn, lb, ub, name: str = ""):
        """``fn(ends: Ends)`` -> SX column on the phase's end points."""
        self.boundary.append(Constraint(fn, lb, ub, name))
        self._changed()
