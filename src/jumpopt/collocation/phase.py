"""What a phase is: variables, dynamics, bounds, constraints, duration. No transcription here.

A :class:`Phase` describes a semi-explicit DAE

    x' = F(x, u, z)          (``dynamics``)
    0  = A(x, u, z)          (``algebraic``, enforced at every collocation point)
    lb <= c(x, u, z) <= ub   (``path`` constraints, at every collocation point)

on a free or fixed duration, with simple bounds on x, u, z and boundary constraints on the phase's
end points. How it is discretised is the transcription's business (:mod:`.transcription`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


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

    @property
    def tf(self):
        return self.t0 + self.T


@dataclass
class Constraint:
    """An expression with its bounds (scalar bounds broadcast)."""
    fn: object                 # callable returning an SX column
    lb: object
    ub: object
    name: str = ""


def _bounds(n, lb, ub):
    lb = np.broadcast_to(np.asarray(-np.inf if lb is None else lb, float), (n,)).copy()
    ub = np.broadcast_to(np.asarray(np.inf if ub is None else ub, float), (n,)).copy()
    return lb, ub


@dataclass
class Phase:
    """One phase of a multi-phase optimal control problem.

    ``dynamics``: ``casadi.Function`` (x, u, z) -> x'. ``algebraic``: optional Function
    (x, u, z) -> residual. ``running_cost``: optional Function (x, u, z) -> scalar, integrated over
    the phase by the scheme's own quadrature. ``duration``: a number (fixed) or (lb, ub) (free).
    """
    name: str
    dynamics: ca.Function
    intervals: int
    duration: float | tuple
    scheme: str = "hermite-simpson"
    algebraic: ca.Function | None = None
    running_cost: ca.Function | None = None
    state_names: list = field(default_factory=list)
    control_names: list = field(default_factory=list)
    algebraic_names: list = field(default_factory=list)
    path: list = field(default_factory=list)
    boundary: list = field(default_factory=list)

    def __post_init__(self):
        self.nx = self.dynamics.size1_in(0)
        self.nu = self.dynamics.size1_in(1)
        self.nz = self.dynamics.size1_in(2)
        if self.dynamics.size1_out(0) != self.nx:
            raise ValueError(f"phase {self.name}: dynamics returns {self.dynamics.size1_out(0)} rows, "
                             f"expected nx = {self.nx}")
        if self.intervals < 1:
            raise ValueError(f"phase {self.name}: intervals must be >= 1")
        self.x_lb, self.x_ub = _bounds(self.nx, None, None)
        self.u_lb, self.u_ub = _bounds(self.nu, None, None)
        self.z_lb, self.z_ub = _bounds(self.nz, None, None)
        self.state_names = self.state_names or [f"x{i}" for i in range(self.nx)]
        self.control_names = self.control_names or [f"u{i}" for i in range(self.nu)]
        self.algebraic_names = self.algebraic_names or [f"z{i}" for i in range(self.nz)]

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

    def bound_controls(self, lb=None, ub=None, index=None):
        self._bound(self.u_lb, self.u_ub, lb, ub, index)

    def bound_algebraic(self, lb=None, ub=None, index=None):
        self._bound(self.z_lb, self.z_ub, lb, ub, index)

    @staticmethod
    def _bound(lo, hi, lb, ub, index):
        idx = slice(None) if index is None else index
        if lb is not None:
            lo[idx] = lb
        if ub is not None:
            hi[idx] = ub

    # constraints ---------------------------------------------------------------------------------
    def add_path(self, fn, lb, ub, name: str = ""):
        """``fn(x, u, z)`` -> SX column, held within [lb, ub] at every collocation point."""
        self.path.append(Constraint(fn, lb, ub, name))

    def add_boundary(self, fn, lb, ub, name: str = ""):
        """``fn(ends: Ends)`` -> SX column on the phase's end points."""
        self.boundary.append(Constraint(fn, lb, ub, name))
