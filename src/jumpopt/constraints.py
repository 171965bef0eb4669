"""Constraints of the jump as small functions that return an expression builder with its bounds.

Path constraints take (x, u, z) of one collocation point; boundary constraints take the phase's
:class:`~jumpopt.collocation.Ends`; linkage guards take the ends of two phases. Index conventions
are those of :mod:`jumpopt.jump`: x = [q (5), v (5)], u = [tau1, tau2], stance z = [a (5),
f_x, f_z, f_guide, mu (3)].
"""

from __future__ import annotations

import casadi as ca

from .config import Motor, Posture
from .motor import envelope_line

F_X, F_Z = 5, 6      # indices of f_x, f_z in the stance algebraic vector


def friction_cone(mu: float):
    """Eq. (42), |f_x| <= mu f_z, as two rows <= 0."""
    def fn(x, u, z):
        return ca.vertcat(z[F_X] - mu * z[F_Z], -z[F_X] - mu * z[F_Z])
    return fn


def motor_envelope(motor: Motor):
    """Eqs (39)-(41) on (tau_i, dtheta_i) of both joints: per joint the two parallel back-EMF lines
    as one two-sided row (:func:`jumpopt.motor.envelope_line`).

    The flat top |tau| <= gamma tau_M,max is a plain control bound (set by the caller).
    """
    out = []
    for i in range(2):
        _, lb, ub = envelope_line(motor, 0.0, 0.0)

        def fn(x, u, z, i=i):
            return envelope_line(motor, u[i], x[8 + i])[0]
        out.append((fn, lb, ub))
    return out


def initial_posture(post: Posture):
    """Start at rest in the initial posture: theta1, theta2 and their rates (the holonomic
    constraints pin x_G, z_G and phi; E v = 0 pins the other rates)."""
    def fn(e):
        return ca.vertcat(e.x0[3] - post.hip, e.x0[4] - post.knee, e.x0[8], e.x0[9])
    return fn


def apex():
    """The CoG's apex: dz_G = 0 at the end of the flight."""
    def fn(e):
        return e.xf[6]
    return fn


def takeoff_guard():
    """f_z = 0 at takeoff, and with it f_x = 0 (the cone |f_x| <= mu f_z at f_z = 0), as
    (index into the stance z, value) pairs for the stance phase's end-point bounds."""
    return [(F_Z, 0.0), (F_X, 0.0)]
