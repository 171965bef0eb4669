"""The result of a multi-phase solve: per-phase grids and values, and a scheme-consistent interpolant."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .transcription import node_times, scheme


@dataclass
class PhaseSolution:
    name: str
    scheme: str
    intervals: int
    t0: float
    T: float
    t: np.ndarray          # global times of the collocation points
    x: np.ndarray          # (P, nx)
    u: np.ndarray          # (P, nu)
    z: np.ndarray          # (P, nz)
    xdot: np.ndarray       # (P, nx): the dynamics evaluated at the points
    state_names: list = field(default_factory=list)
    control_names: list = field(default_factory=list)
    algebraic_names: list = field(default_factory=list)
    fractions: np.ndarray | None = None    # interval lengths / T (None: uniform)

    def __post_init__(self):
        if self.fractions is None:
            self.fractions = np.full(self.intervals, 1.0 / self.intervals)
        self.nodes = self.t0 + node_times(self.fractions) * self.T

    @property
    def tf(self) -> float:
        return self.t0 + self.T

    @property
    def h(self) -> np.ndarray:
        """Interval lengths [s]."""
        return self.fractions * self.T

    def sample(self, t: float):
        """(x, u, z) at global time t by the scheme's own interpolant."""
        sch = scheme(self.scheme)
        s_per = sch.points_per_interval
        k = int(np.clip(np.searchsorted(self.nodes, t, side="right") - 1, 0, self.intervals - 1))
        h = self.fractions[k] * self.T
        s = float(np.clip((t - self.nodes[k]) / h, 0.0, 1.0)) if h > 0 else 0.0
        sl = slice(s_per * k, s_per * k + s_per + 1)
        return sch.interpolate(s, h, list(self.x[sl]), list(self.xdot[sl]), list(self.u[sl]), list(self.z[sl]))


@dataclass
class Solution:
    """A solved (or failed) multi-phase problem. ``sample(t)`` is what plots and the CLI use."""
    phases: list
    objective: float
    status: str
    success: bool
    iterations: int
    solve_time: float
    build_time: float
    n_variables: int
    n_constraints: int
    w: np.ndarray | None = None
    info: dict = field(default_factory=dict)
    #: IPOPT's Lagrange multipliers of the constraints g (in the layout's row order: defects, path,
    #: boundary ... see MultiPhaseProblem) and of the bounds on w, of the scaled NLP (w = value / scale);
    #: None for a solution not from one NLP
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    #: the static parameters by name (physical units), and all of them as one column in declaration order
    parameters: dict = field(default_factory=dict)
    p: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def t_end(self) -> float:
        return self.phases[-1].tf

    def phase_index(self, t: float) -> int:
        for i, p in enumerate(self.phases):
            if t <= p.tf + 1e-12:
                return i
        return len(self.phases) - 1

    def sample(self, t):
        """Interpolated values at time(s) t: dict with ``phase`` (index), ``x``, ``u``, ``z``.

        A time on a phase switch belongs to the earlier phase.
        """
        ts = np.atleast_1d(np.asarray(t, float))
        out = {"t": ts, "phase": np.zeros(len(ts), int), "x": [], "u": [], "z": []}
        for n, ti in enumerate(ts):
            i = self.phase_index(ti)
            x, u, z = self.phases[i].sample(ti)
            out["phase"][n] = i
            out["x"].append(x)
            out["u"].append(u)
            out["z"].append(z)
        for k in ("x", "u", "z"):
            out[k] = np.array(out[k], dtype=object) if len({np.size(v) for v in out[k]}) > 1 else np.array(out[k])
        return out
