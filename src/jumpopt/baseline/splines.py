"""Open uniform B-splines of the paper's torque parameterisation, eqs (35)-(38)."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline


def open_uniform_knots(degree: int, last_index: int) -> np.ndarray:
    """Eq. (37)-(38): N + n + 2 knots on [0, 1], the first and last n + 1 repeated."""
    n, N = degree, last_index
    k = np.arange(N + n + 2)
    return np.where(k <= n, 0.0, np.where(k >= N + 1, 1.0, (k - n) / (N - n)))


def basis_matrix(degree: int, last_index: int, s) -> np.ndarray:
    """B_{j,n+1}(s) for all N + 1 basis functions at normalised times s (rows), eq. (36)."""
    knots = open_uniform_knots(degree, last_index)
    s = np.clip(np.atleast_1d(np.asarray(s, float)), 0.0, 1.0)
    out = np.zeros((len(s), last_index + 1))
    for j in range(last_index + 1):
        c = np.zeros(last_index + 1)
        c[j] = 1.0
        out[:, j] = BSpline(knots, c, degree, extrapolate=False)(s)
    out[s >= 1.0] = 0.0
    out[s >= 1.0, -1] = 1.0          # the curve ends at p_N
    return np.nan_to_num(out)


class TorqueSpline:
    """tau_i(t) = sum_j p_ij B_j(t / T_control) for each joint (eq. 35); held at p_N after T_control."""

    def __init__(self, control_points: np.ndarray, degree: int, control_time: float):
        P = np.asarray(control_points, float)          # (joints, N + 1)
        self.P = P
        self.T = control_time
        knots = open_uniform_knots(degree, P.shape[1] - 1)
        self._splines = [BSpline(knots, p, degree, extrapolate=False) for p in P]

    def __call__(self, t: float) -> np.ndarray:
        s = t / self.T
        if s >= 1.0:
            return self.P[:, -1].copy()
        s = max(s, 0.0)
        return np.array([float(sp(s)) for sp in self._splines])


def symbolic_basis(degree: int, last_index: int, s):
    """B_{j,n+1}(s) of eq. (36) for all N + 1 basis functions as a CasADi column, at a symbolic
    normalised time ``s``: clipped to [0, 1] (the curve is held at p_N past T_control), then the
    recursion of eq. (36) from the degree-0 indicators of the knot spans (0/0 taken as 0); the same
    values as :func:`basis_matrix`."""
    import casadi as ca
    knots = open_uniform_knots(degree, last_index)
    s = ca.fmin(ca.fmax(s, 0.0), 1.0)
    B = [ca.if_else((s >= a) * (s < b), 1.0, 0.0) if b > a else ca.SX(0) if isinstance(s, ca.SX) else 0.0
         for a, b in zip(knots[:-1], knots[1:])]
    for p in range(1, degree + 1):
        nxt = []
        for i in range(len(knots) - p - 1):
            term = 0
            d1 = knots[i + p] - knots[i]
            if d1 > 0:
                term = term + (s - knots[i]) / d1 * B[i]
            d2 = knots[i + p + 1] - knots[i + 1]
            if d2 > 0:
                term = term + (knots[i + p + 1] - s) / d2 * B[i + 1]
            nxt.append(term)
        B = nxt
    # at s = 1 (and held past T_control) the curve is p_N, as in basis_matrix: eq. (38) puts
    # n + 2 knots at 1, so B_N is zero on [0, 1) and the curve's end point is p_N only there
    return ca.vertcat(*[ca.if_else(s >= 1.0, float(j == last_index), B[j]) for j in range(last_index + 1)])


class ControlPoints:
    """Which of the N + 1 control points of each joint are free and what the fixed ones hold
    (``baseline.fixed_start_points`` at the holding torque ``hold``, ``fixed_end_points`` at zero or
    the holding torque): the one place the shooting baseline and the B-spline collocation read it.

    The free points are a vector z (joint 1's free points, then joint 2's); :meth:`matrix` gives the
    (joints, N + 1) control points for a numeric z or a CasADi column.
    """

    def __init__(self, baseline, hold):
        b = baseline
        self.hold = np.asarray(hold, float)
        self.n_points = b.last_index + 1
        self.free = np.arange(b.fixed_start, self.n_points - b.fixed_end)
        self.n_free = len(self.free)
        self.fixed = np.zeros((len(self.hold), self.n_points))
        self.fixed[:, : b.fixed_start] = self.hold[:, None]
        if b.end_value == "holding":
            self.fixed[:, self.n_points - b.fixed_end:] = self.hold[:, None]

    @property
    def dimension(self) -> int:
        return len(self.hold) * self.n_free

    def matrix(self, z):
        """The control points (joints, N + 1) for free points z (numbers, or a CasADi column)."""
        import casadi as ca
        if not isinstance(z, (ca.SX, ca.MX)):
            P = self.fixed.copy()
            P[:, self.free] = np.asarray(z, float).reshape(len(self.hold), self.n_free)
            return P
        E = np.zeros((self.n_free, self.n_points))
        E[np.arange(self.n_free), self.free] = 1.0
        rows = [ca.reshape(z[i * self.n_free:(i + 1) * self.n_free], 1, self.n_free) @ ca.DM(E)
                for i in range(len(self.hold))]
        return ca.DM(self.fixed) + ca.vertcat(*rows)

    def fit(self, t, tau, degree: int, control_time: float) -> np.ndarray:
        """Least-squares free points z whose spline is closest to torques ``tau`` (rows at times t)."""
        B = basis_matrix(degree, self.n_points - 1, np.asarray(t, float) / control_time)
        rhs = np.asarray(tau, float) - B @ self.fixed.T
        z, *_ = np.linalg.lstsq(B[:, self.free], rhs, rcond=None)
        return z.T.ravel()
