"""How a phase is discretised: trapezoidal and Hermite-Simpson (separated form) collocation.

Each scheme fixes the collocation points of one interval (normalised time in [0, 1]), the defect
equations, the quadrature used for running costs, and the interpolant consistent with the scheme
(used by :class:`~jumpopt.collocation.solution.Solution.sample`).

* trapezoidal: points at the mesh nodes; defect x_{k+1} - x_k - h/2 (f_k + f_{k+1}) = 0; controls
  and algebraic variables piecewise linear, states piecewise quadratic (integral of the linear f).
* hermite-simpson: nodes and interval midpoints; defects (Betts' separated form)
  x_m - (x_k + x_{k+1})/2 - h/8 (f_k - f_{k+1}) = 0 and x_{k+1} - x_k - h/6 (f_k + 4 f_m + f_{k+1}) = 0;
  states the cubic Hermite interpolant of (x_k, f_k, x_{k+1}, f_{k+1}); controls and algebraic
  variables piecewise linear through (k, m, k+1). (The quadratic through the three points is the
  textbook choice, but it overshoots bounds at bang-bang switches; the linear one stays inside the
  convex hull of the point values, so bounds on controls and forces hold between the points too.)
* radau-d (d = 1..6): Legendre-Gauss-Radau collocation of degree d; each interval has its start node
  and the d Radau points (the last is the next node); defects sum_i C_ij x_i - h f_j = 0 at the d
  Radau points (C_ij the derivative of the i-th Lagrange basis polynomial there); running costs by
  the Radau quadrature; states the degree-d Lagrange interpolant; controls and algebraic variables
  piecewise linear between consecutive points (as for Hermite-Simpson, for the same reason). The
  node at the start of a phase is not collocated (its controls enter no defect).
"""

from __future__ import annotations

from math import comb

import numpy as np


class Trapezoidal:
    name = "trapezoidal"
    points_per_interval = 1          # new points added by each interval
    inner_fractions = np.zeros(0)    # where the inner points sit in an interval (normalised)
    order = 2

    def defects(self, xs, fs, h):
        """xs, fs: point values of one interval (k, k+1). Returns the defect expressions."""
        return [xs[1] - xs[0] - h / 2 * (fs[0] + fs[1])]

    def quadrature(self, h):
        return [h / 2, h / 2]

    def inner_control_points(self, xs, fs, us, zs, h):
        """The interpolant of one interval in Bernstein form, all of (x, u, z) at the same degree
        (here 2): its inner control points as (x, u, z) tuples. An affine constraint holds on the
        whole interval if it holds at the end points and at these (convex hull property)."""
        return [(xs[0] + h / 2 * fs[0], (us[0] + us[1]) / 2, (zs[0] + zs[1]) / 2)]

    def interpolate(self, s, h, x, f, u, z):
        """State, control, algebraic at s in [0, 1] of an interval with point values (lists)."""
        tau = s * h
        xs = x[0] + f[0] * tau + (f[1] - f[0]) * tau ** 2 / (2 * h)
        us = (1 - s) * u[0] + s * u[1]
        zs = (1 - s) * z[0] + s * z[1]
        return xs, us, zs


class HermiteSimpson:
    name = "hermite-simpson"
    points_per_interval = 2
    inner_fractions = np.array([0.5])
    order = 4

    def defects(self, xs, fs, h):
        x0, xm, x1 = xs
        f0, fm, f1 = fs
        return [xm - (x0 + x1) / 2 - h / 8 * (f0 - f1),
                x1 - x0 - h / 6 * (f0 + 4 * fm + f1)]

    def quadrature(self, h):
        return [h / 6, 4 * h / 6, h / 6]

    def inner_control_points(self, xs, fs, us, zs, h):
        """Bernstein form of the interpolant on each half interval, degree 3: the cubic Hermite
        state split at s = 1/2 (de Casteljau), the piecewise-linear u, z degree-elevated. Returns the
        inner control points (two per half) as (x, u, z) tuples."""
        b0, b3 = xs[0], xs[2]
        b1, b2 = xs[0] + h / 3 * fs[0], xs[2] - h / 3 * fs[2]
        left = [(b0 + b1) / 2, (b0 + 2 * b1 + b2) / 4]
        right = [(b1 + 2 * b2 + b3) / 4, (b2 + b3) / 2]
        def elevated(v):                      # (v_k, v_m, v_k+1) -> inner points of both halves
            return [(2 * v[0] + v[1]) / 3, (v[0] + 2 * v[1]) / 3, (2 * v[1] + v[2]) / 3, (v[1] + 2 * v[2]) / 3]
        return list(zip(left + right, elevated(us), elevated(zs)))

    def interpolate(self, s, h, x, f, u, z):
        h00 = 2 * s ** 3 - 3 * s ** 2 + 1
        h10 = s ** 3 - 2 * s ** 2 + s
        h01 = -2 * s ** 3 + 3 * s ** 2
        h11 = s ** 3 - s ** 2
        xs = h00 * x[0] + h10 * h * f[0] + h01 * x[2] + h11 * h * f[2]
        if s <= 0.5:
            a = 2 * s
            us, zs = (1 - a) * u[0] + a * u[1], (1 - a) * z[0] + a * z[1]
        else:
            a = 2 * s - 1
            us, zs = (1 - a) * u[1] + a * u[2], (1 - a) * z[1] + a * z[2]
        return xs, us, zs


class Radau:
    """Legendre-Gauss-Radau collocation of degree d (see the module docstring)."""
    def __init__(self, d: int):
        self.d = d
        self.name = f"radau-{d}"
        self.points_per_interval = d
        self.order = 2 * d - 1                    # at the mesh nodes, for smooth problems
        # Radau IIA points on (0, 1]: the roots of P_d(2t-1) - P_{d-1}(2t-1), d-1 inside and t = 1
        if d == 1:
            inner = np.zeros(0)
        else:
            c = np.polynomial.legendre.Legendre.basis(d) - np.polynomial.legendre.Legendre.basis(d - 1)
            inner = np.sort((np.real(c.roots()) + 1) / 2)
            inner = inner[(inner > 1e-12) & (inner < 1 - 1e-12)]
        self.tau = np.concatenate([[0.0], inner, [1.0]])          # the interval's points
        self.inner_fractions = self.tau[1:-1]
        n = d + 1
        V = np.vander(self.tau, n, increasing=True)                 # V[i, k] = tau_i^k
        self._coef = np.linalg.inv(V)                               # Lagrange basis: coef[k, i]
        dV = np.zeros((n, n))
        for k in range(1, n):
            dV[:, k] = k * self.tau ** (k - 1)
        self.C = dV @ self._coef                                    # C[j, i] = l_i'(tau_j)
        # quadrature weights of the points 1..d (exact for degree 2d - 2)
        Vq = np.vander(self.tau[1:], d, increasing=True).T          # Vq[k, j] = tau_j^k
        self.B = np.linalg.solve(Vq, 1.0 / np.arange(1, d + 1))
        # Bernstein control points of the state polynomial on each sub-segment [tau_j, tau_j+1]:
        # values at d + 1 equispaced local points, then the inverse Bernstein-Vandermonde
        grid = np.linspace(0, 1, n)
        Bv = np.array([[comb(d, k) * g ** k * (1 - g) ** (d - k) for k in range(n)] for g in grid])
        Binv = np.linalg.inv(Bv)
        self._segments = []
        for j in range(d):
            a, b = self.tau[j], self.tau[j + 1]
            Vs = np.vander(a + (b - a) * grid, n, increasing=True) @ self._coef   # values from x_i
            self._segments.append(Binv @ Vs)                        # control points from x_i

    def defects(self, xs, fs, h):
        return [sum(self.C[j, i] * xs[i] for i in range(self.d + 1)) - h * fs[j] for j in range(1, self.d + 1)]

    def quadrature(self, h):
        return [0.0] + [h * b for b in self.B]

    def inner_control_points(self, xs, fs, us, zs, h):
        """On each sub-segment between consecutive points: the state polynomial's Bernstein control
        points (degree d) with the linear u, z degree-elevated; the inner ones of every segment."""
        d = self.d
        out = []
        for j, S in enumerate(self._segments):
            for k in range(1, d):
                xc = sum(S[k, i] * xs[i] for i in range(d + 1))
                a = k / d
                out.append((xc, (1 - a) * us[j] + a * us[j + 1], (1 - a) * zs[j] + a * zs[j + 1]))
        return out

    def interpolate(self, s, h, x, f, u, z):
        basis = np.polynomial.polynomial.polyval(s, self._coef)       # l_i(s)
        xs = sum(basis[i] * x[i] for i in range(self.d + 1))
        j = int(min(np.searchsorted(self.tau, s, side="right") - 1, self.d - 1))
        a = (s - self.tau[j]) / (self.tau[j + 1] - self.tau[j])
        return xs, (1 - a) * u[j] + a * u[j + 1], (1 - a) * z[j] + a * z[j + 1]


RADAU_DEGREES = range(1, 7)
SCHEME_NAMES = ("trapezoidal", "hermite-simpson") + tuple(f"radau-{d}" for d in RADAU_DEGREES)
_SCHEMES = {"trapezoidal": Trapezoidal(), "hermite-simpson": HermiteSimpson()}


def scheme(name: str):
    """The scheme object of a name in :data:`SCHEME_NAMES` (Radau tables built once per degree)."""
    sch = _SCHEMES.get(name)
    if sch is None:
        if name not in SCHEME_NAMES:
            raise ValueError(f"unknown scheme {name!r}: expected trapezoidal, hermite-simpson or radau-d "
                             f"(d = 1..6)")
        sch = _SCHEMES[name] = Radau(int(name[len("radau-"):]))
    return sch


def mesh_fractions(intervals: int, mesh=None) -> np.ndarray:
    """Interval lengths as fractions of the phase duration: uniform, or ``mesh`` (N positive
    weights, normalised to sum 1)."""
    if mesh is None:
        return np.full(intervals, 1.0 / intervals)
    m = np.asarray(mesh, float).ravel()
    if m.shape != (intervals,) or np.any(m <= 0):
        raise ValueError(f"mesh needs {intervals} positive interval weights, got {m.shape[0]}")
    return m / m.sum()


def graded_mesh(intervals: int, ratio: float, two_sided: bool = False) -> np.ndarray:
    """Weights of a geometric mesh whose last interval is ``ratio`` times its first (1 = uniform).
    ``two_sided``: graded from both ends towards the middle (the middle intervals ``ratio`` times the
    end ones: fine at both ends of a phase).

    Stating the ratio rather than the growth per interval keeps the grading when the mesh is refined."""
    if not two_sided:
        return ratio ** (np.arange(intervals) / max(intervals - 1, 1))
    k = np.arange(intervals)
    d = np.minimum(k, intervals - 1 - k) / max((intervals - 1) / 2, 1)
    return ratio ** d


def node_times(fractions) -> np.ndarray:
    """Normalised times in [0, 1] of the mesh nodes."""
    t = np.concatenate([[0.0], np.cumsum(fractions)])
    t[-1] = 1.0
    return t


def point_times(sch, intervals: int, mesh=None) -> np.ndarray:
    """Normalised times in [0, 1] of all collocation points of a phase (nodes, and the scheme's
    inner points between them: Hermite-Simpson's midpoints, Radau's interior points)."""
    nodes = node_times(mesh_fractions(intervals, mesh))
    s = sch.points_per_interval
    out = np.empty(s * intervals + 1)
    out[::s] = nodes
    for i, c in enumerate(sch.inner_fractions, start=1):
        out[i::s] = nodes[:-1] + (nodes[1:] - nodes[:-1]) * c
    return out
