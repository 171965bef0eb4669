"""The jump's objective, eq. (46), as one CasADi Function used symbolically (the NLP) and numerically
(the shooting baseline, the metrics), so the two can never disagree.

    F = w1 (1 - h_max) / (1 m - 0) + w2 beta^2 / (90^2 - 0^2)      (kind "paper", w1 = 0.8, w2 = 0.2)
    F = -h_max                                                      (kind "height")

h_max is the CoG's height at the apex [m], beta the inclination of eqs (43)-(45) in degrees.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from jumpopt.config.schema import Objective


@functools.lru_cache(maxsize=16)
def objective_function(ob: Objective) -> ca.Function:
    """(h_max [m], beta [deg]) -> F of eq. (46) (or -h_max); built once per objective setting (the
    shooting baseline scores every trial with it)."""
    h, beta = ca.SX.sym("h_max"), ca.SX.sym("beta_deg")
    if ob.kind == "height":
        F = -h
    else:
        F = ob.height_weight * (1.0 - h) / 1.0 + ob.inclination_weight * beta ** 2 / 90.0 ** 2
    return ca.Function("objective", [h, beta], [F], ["h_max", "beta_deg"], ["F"])


def objective_value(ob: Objective, height_m: float, beta_deg: float) -> float:
    """Eq. (46) for numbers."""
    return float(objective_function(ob)(height_m, beta_deg))


def worst_jump_objective(ob: Objective) -> float:
    """An upper bound on F over every jump that reaches an apex at a height >= 0 with |beta| <= 180 deg.

    Every successful trial scores at most this, so a failed trial scored above it can never beat one.
    """
    return max(objective_value(ob, 0.0, 180.0), objective_value(ob, 0.0, 0.0))


def failed_trial_objective(ob: Objective, highest_cog_m: float) -> float:
    """A failed trial's score (shooting): above every jump, and falling as its CoG got higher, so a
    gradient method still sees a slope towards a jump: worst jump + 1 / (1 + h / 1 m)."""
    return worst_jump_objective(ob) + 1.0 / (1.0 + max(float(highest_cog_m), 0.0))


def inclination_deg_sym(f_inclination: ca.Function, q) -> ca.SX:
    """beta [deg] as an expression of q, from the robot's ``f_inclination`` Function."""
    return f_inclination(q) * 180.0 / np.pi
