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
