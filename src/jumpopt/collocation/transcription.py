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
"""

from __future__ import annotations

import numpy as np


class Trapezoidal:
    name = "trapezoidal"
    points_per_interval = 1          # new points added by each interval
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


SCHEMES = {"trapezoidal": Trapezoidal(), "hermite-simpson": HermiteSimpson()}


def scheme(name: str):
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown scheme {name!r}: expected one of {', '.join(SCHEMES)}") from None


def mesh_fractions(intervals: int, mesh=None) -> np.ndarray:
    """Interval lengths as fractions of the phase duration: uniform, or ``mesh`` (N positive
    weights, normalised to sum 1)."""
    if mesh is None:
        return np.full(intervals, 1.0 / intervals)
    m = np.asarray(mesh, float).ravel()
    if m.shape != (intervals,) or np.any(m <= 0):
        raise ValueError(f"mesh needs {intervals} positive interval weights, got {m.shape[0]}")
    return m / m.sum()


def graded_mesh(intervals: int, ratio: float) -> np.ndarray:
    """Weights of a geometric mesh whose last interval is ``ratio`` times its first (1 = uniform).

    Stating the ratio rather than the growth per interval keeps the grading when the mesh is refined."""
    return ratio ** (np.arange(intervals) / max(intervals - 1, 1))


def node_times(fractions) -> np.ndarray:
    """Normalised times in [0, 1] of the mesh nodes."""
    t = np.concatenate([[0.0], np.cumsum(fractions)])
    t[-1] = 1.0
    return t


def point_times(sch, intervals: int, mesh=None) -> np.ndarray:
    """Normalised times in [0, 1] of all collocation points of a phase (nodes, and for
    Hermite-Simpson the interval midpoints between them)."""
    nodes = node_times(mesh_fractions(intervals, mesh))
    s = sch.points_per_interval
    out = np.empty(s * intervals + 1)
    out[::s] = nodes
    for i in range(1, s):
        out[i::s] = nodes[:-1] + (nodes[1:] - nodes[:-1]) * i / s
    return out
