"""Constraints of the jump as small functions that return an expression builder with its bounds.

Path constraints take (x, u, z) of one collocation point; boundary constraints take the phase's
:class:`~jumpopt.collocation.Ends`; linkage guards take the ends of two phases. Variables are read
by name from :mod:`jumpopt.robot.layout`.
"""

from __future__ import annotations

import casadi as ca

from jumpopt.config.schema import Motor, Posture
from jumpopt.robot.layout import CONTROL_NAMES, JOINTS, U, X, Z
from jumpopt.robot.model import POINTS
from jumpopt.robot.motor import envelope_line

F_X, F_Z = Z["stance"]["f_x"], Z["stance"]["f_z"]


def friction_cone(mu: float):
    """Eq. (42), |f_x| <= mu f_z, as two rows <= 0."""
    def fn(x, u, z):
        return ca.vertcat(z[F_X] - mu * z[F_Z], -z[F_X] - mu * z[F_Z])
    return fn


def joint_ranges(robot, problem) -> tuple:
    """The jump's joint ranges (lo, hi) [rad] of (theta1, theta2): the mechanical range of §II-C less
    ``problem.joint_limit_margin_deg`` on each side (the collocation's bounds, the shooting's penalty)."""
    m = problem.joint_limit_margin
    return robot.joint_min + m, robot.joint_max - m


def motor_envelope(motor: Motor):
    """Eqs (39)-(41) on (tau_i, dtheta_i) of both joints: per joint the two parallel back-EMF lines
    as one two-sided row (:func:`jumpopt.robot.motor.envelope_line`).

    The flat top |tau| <= gamma tau_M,max is a plain control bound (set by the caller).
    """
    out = []
    for joint, torque in zip(JOINTS, CONTROL_NAMES):      # tau1 drives theta1, tau2 theta2
        _, lb, ub = envelope_line(motor, 0.0, 0.0)

        def fn(x, u, z, joint=joint, torque=torque):
            return envelope_line(motor, u[U[torque]], x[X[f"d{joint}"]])[0]
        out.append((fn, lb, ub))
    return out


def initial_posture(post: Posture):
    """Start at rest in the initial posture: theta1, theta2 and their rates (the holonomic
    constraints pin x_G, z_G and phi; E v = 0 pins the other rates)."""
    def fn(e):
        return ca.vertcat(e.x0[X["theta1"]] - post.hip, e.x0[X["theta2"]] - post.knee,
                          e.x0[X["dtheta1"]], e.x0[X["dtheta2"]])
    return fn


def toe_above_ground(f_positions):
    """The toe's height above the ground (>= 0 in flight); ``f_positions``: :attr:`Robot.f_positions`."""
    toe = POINTS.index("toe")

    def fn(x, u, z):
        return f_positions(x[X.q])[toe][1]
    return fn


def apex():
    """The CoG's apex: dz_G = 0 at the end of the flight."""
    def fn(e):
        return e.xf[X["dz_G"]]
    return fn


def takeoff_guard():
    """f_z = 0 at takeoff, and with it f_x = 0 (the cone |f_x| <= mu f_z at f_z = 0), as
    (index into the stance z, value) pairs for the stance phase's end-point bounds."""
    return [(F_Z, 0.0), (F_X, 0.0)]


def apex_inclination(f_inclination):
    """beta at the apex [deg] (eqs 43-45), for a band around a given value (the smooth-flight stage)."""
    def fn(e):
        return f_inclination(e.xf[X.q]) * 180.0 / ca.pi
    return fn


def geared_motor_limits(motor: Motor, gear_row: int):
    """The motor's limits (eqs 39-41) with the gear ratio gamma a parameter (row ``gear_row`` of the
    NLP's parameter column p), each in motor-shaft units so that its bounds do not depend on gamma:
    per joint |tau / gamma| <= tau_M,max (the flat top), -K_T e / R <= tau / gamma + (K_T K_e / R)
    gamma dtheta <= K_T e / R (the back-EMF lines of :func:`jumpopt.robot.motor.envelope_line` divided by
    gamma) and |gamma dtheta| <= omega_n (the motor model's domain). (expression, lb, ub, name) each."""
    k = motor.torque_constant / motor.resistance
    top, edge = motor.max_motor_torque, k * motor.supply_voltage
    omega_n = motor.supply_voltage / motor.back_emf_constant
    out = []
    for joint, torque in zip(JOINTS, CONTROL_NAMES):
        def shaft_torque(x, u, z, p, torque=torque):
            return u[U[torque]] / p[gear_row]

        def line(x, u, z, p, joint=joint, torque=torque):
            g = p[gear_row]
            return u[U[torque]] / g + k * motor.back_emf_constant * g * x[X[f"d{joint}"]]

        def shaft_speed(x, u, z, p, joint=joint):
            return p[gear_row] * x[X[f"d{joint}"]]
        out += [(shaft_torque, -top, top, "motor torque"), (line, -edge, edge, "motor envelope"),
                (shaft_speed, -omega_n, omega_n, "motor speed")]
    return out


def spring_limits(design, f_spring_design, spring_column):
    """The builder's limits on the spring and cable (``design.max_*``, those set): extension dl of
    eq. (1) <= max_spring_extension, force f_s of eq. (2) <= max_spring_force, slack -dl <=
    max_cable_slack, at the spring design ``spring_column(p)`` (a function of the parameter column).
    (expression, lb, ub, name) each; the functions take p."""
    out = []
    if design.max_spring_extension is not None:
        out.append((lambda x, u, z, p: f_spring_design(x[X.q], spring_column(p))[0], -ca.inf,
                    design.max_spring_extension, "spring extension"))
    if design.max_spring_force is not None:
        out.append((lambda x, u, z, p: f_spring_design(x[X.q], spring_column(p))[1], -ca.inf,
                    design.max_spring_force, "spring force"))
    if design.max_cable_slack is not None:
        out.append((lambda x, u, z, p: -f_spring_design(x[X.q], spring_column(p))[0], -ca.inf,
                    design.max_cable_slack, "cable slack"))
    return out
