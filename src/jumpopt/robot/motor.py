"""The motor's torque-speed envelope, eqs (39)-(41), seen at the joint through the gear.

At the motor shaft omega_M = gamma * dtheta and tau_joint = gamma * tau_M. The upper limit is
tau_ul = tau_M,max while omega_M <= omega_s and the back-EMF line K_T (e - K_e omega_M) / R above it
(eq. 40); the lower limit mirrors it (eq. 41). Since tau_M,max < K_T e / R the envelope is the
minimum (maximum) of two straight lines, so the NLP needs no smoothing: per joint a control bound
and one two-sided linear inequality (the two back-EMF lines are parallel).
The torque margin of the config applies to tau_M,max (paper §IV-C: 80 %).
"""

from __future__ import annotations

import numpy as np

from jumpopt.config.schema import Motor


def motor_speeds(m: Motor) -> tuple[float, float]:
    """(omega_s, omega_n) at the motor shaft [rad/s]: end of the flat top, no-load speed."""
    omega_n = m.supply_voltage / m.back_emf_constant
    omega_s = (m.torque_constant * m.supply_voltage / m.resistance - m.max_motor_torque) * m.resistance / (
        m.torque_constant * m.back_emf_constant)
    return omega_s, omega_n


def back_emf_lines(m: Motor, dtheta):
    """The back-EMF lines of eqs (41) and (40) at the joint [Nm] (lower, upper) for joint speed(s)
    dtheta [rad/s]: plain arithmetic, for numbers or CasADi expressions."""
    g = m.gear_ratio
    w = g * dtheta
    return (-g * m.torque_constant * (m.supply_voltage + m.back_emf_constant * w) / m.resistance,
            g * m.torque_constant * (m.supply_voltage - m.back_emf_constant * w) / m.resistance)


def joint_torque_limits(m: Motor, dtheta):
    """(tau_ll, tau_ul) at the joint [Nm] for joint speed(s) dtheta [rad/s], eqs (39)-(41)."""
    line_neg, line = (v / m.gear_ratio for v in back_emf_lines(m, np.asarray(dtheta, float)))
    tau_ul = np.minimum(m.max_motor_torque, line)
    tau_ll = np.maximum(-m.max_motor_torque, line_neg)
    return m.gear_ratio * tau_ll, m.gear_ratio * tau_ul


def saturate(m: Motor, tau_cmd, dtheta):
    """The actuator of the simulator: the commanded joint torque clipped to the envelope."""
    lo, hi = joint_torque_limits(m, dtheta)
    return np.clip(tau_cmd, lo, np.maximum(hi, lo))


def torque_ratio(m: Motor, tau, dtheta):
    """How much of the envelope a torque uses: tau/tau_ul for tau >= 0, tau/tau_ll otherwise (<= 1 ok)."""
    lo, hi = joint_torque_limits(m, dtheta)
    tau = np.asarray(tau, float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(tau >= 0, tau / np.where(hi > 0, hi, np.nan), tau / np.where(lo < 0, lo, np.nan))
    return np.where(np.isnan(r), np.inf, r)


def envelope_line(m: Motor, tau, dtheta):
    """The back-EMF lines of eqs (40)-(41) as one two-sided inequality (CasADi or numpy).

    Both lines have the same slope: eq. (40) is tau <= k (e - K_e gamma dtheta) and eq. (41)
    tau >= -k (e + K_e gamma dtheta), k = gamma K_T / R, so together they read
    -k e <= tau + k K_e gamma dtheta <= k e: one row with two bounds (one slack in IPOPT, not two).
    The flat parts (|tau| <= gamma tau_M,max) are plain bounds on the control. Returns
    (expression, lower bound, upper bound).
    """
    g = m.gear_ratio
    k = g * m.torque_constant / m.resistance
    return tau + k * m.back_emf_constant * g * dtheta, -k * m.supply_voltage, k * m.supply_voltage


def smooth_saturate(m: Motor, tau, dtheta, width: float):
    """:func:`saturate` for CasADi: clip(tau, tau_ll, tau_ul) with the min and max of eqs (40)-(41)'s
    lines smoothed by log-sum-exp of ``width`` [Nm] (within width * ln 3 of the exact clip)."""
    import casadi as ca
    lo, hi = back_emf_lines(m, dtheta)
    top = m.max_joint_torque
    up = width * ca.logsumexp(ca.vertcat(tau, -top, lo) / width)              # smooth max(tau, tau_ll)
    return -width * ca.logsumexp(ca.vertcat(-up, -top, -hi) / width)         # smooth min(., tau_ul)


def stall_joint_torque(m: Motor) -> float:
    """The motor's stalling torque K_T e / R seen at the joint (gamma times it) [Nm]."""
    return m.gear_ratio * m.torque_constant * m.supply_voltage / m.resistance


def control_point_bound(cfg) -> float:
    """|p| <= this for the B-spline's control points [Nm at the joint]: ``baseline.control_point_bound_Nm``,
    or the paper's rule (§IV-C): 80 % (the config's torque margin) of the stalling torque."""
    b = cfg.baseline.point_bound
    m = cfg.robot.motor
    return float(b) if b is not None else m.torque_margin * stall_joint_torque(m)
