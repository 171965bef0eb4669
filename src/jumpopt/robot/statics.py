"""Static posture holding and motor power, paper §III-B, eqs (18)-(25).

For each knee angle in the range (1 deg steps, §III-B), the body is level (phi = 0) and the toe stands
directly under the hip; theta1 follows. The ground pushes up with the robot's weight,
f = [0, M g] (§III-B). Joint torques: tau_B = -J^T f (eq. 21, no spring) and
tau_A = -J^T f + dU_s/dtheta (eq. 20). The spring term is derived from the energy: the spring's
generalised force is -dU_s/dtheta, so the motors must supply +dU_s/dtheta less; with eq. (1) this is
(-f_s r1, +f_s r2), the paper's (4)-(5). J is the toe's Jacobian with respect to the joint angles,
relative to the hip as the paper writes it; the variant with the leg links' own weight is reported
beside it. Power: eq. (22)-(23).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from jumpopt.config.schema import Config
from jumpopt.robot.layout import Q
from jumpopt.robot.model import Robot, robot_of


def toe_under_hip_posture(robot: Robot, knee: float, body_angle: float = 0.0) -> np.ndarray:
    """q with the given knee angle, body angle and the toe directly under the hip (hip at x = 0)."""
    return robot.posture_with_toe_at(0.0, knee, body_angle=body_angle)


def static_torques(robot: Robot, q, f_toe, with_spring: bool = True,
                   leg_weight: bool = False) -> np.ndarray:
    """Joint torques [tau1, tau2] holding posture q against the toe force f_toe = [f_x, f_z].

    Virtual work on the leg as a serial chain from a fixed hip (the guide force acts at the hip
    and does no work there): ``-J^T f`` (eq. 21) plus ``dU_s/dtheta`` when the spring is fitted
    (eq. 20). ``leg_weight=False`` is the paper's statics, the whole weight carried through the toe;
    ``leg_weight=True`` adds the gravity torque of the leg links, ``M g dz_c/dtheta`` with z_c the
    model CoG's height above the hip: the exact statics of the full model.
    """
    J_toe, J_c = (np.array(v) for v in robot.f_toe_jacobian(np.asarray(q, float)))
    tau = -J_toe.T @ np.asarray(f_toe, float)
    if leg_weight:
        tau = tau + robot.total_mass * robot.g * J_c[1]
    if with_spring and robot.has_spring:
        tau = tau + np.array(robot.f_spring_gradient(np.asarray(q, float))).ravel()[Q.joints]
    return tau


def motor_power(robot: Robot, tau_joint) -> float:
    """Eq. (22)/(23): P = R / (gamma^2 K_T^2) * tau^T tau, summed over the joints."""
    m = robot.params.motor
    tau_m = np.asarray(tau_joint, float) / m.gear_ratio
    return float(m.resistance / m.torque_constant ** 2 * np.sum(tau_m ** 2, axis=-1))


@dataclass
class StaticsResult:
    knee_deg: list
    hip_deg: list
    motor_torque_with_spring_Nm: list
    motor_torque_without_spring_Nm: list
    power_with_spring_W: list
    power_without_spring_W: list
    spring_force_N: list
    reduction: list
    max_reduction: float
    min_reduction: float
    max_reduction_knee_deg: float

    def to_dict(self) -> dict:
        return asdict(self)


def static_power_analysis(cfg: Config, robot: Robot | None = None,
                          leg_weight: bool = False) -> StaticsResult:
    """Sweep the knee over its range (paper Figs 5-6); ``leg_weight`` as in :func:`static_torques`."""
    robot = robot or robot_of(cfg.robot, spring_width=0.0)
    j = cfg.robot.joints.knee
    step = cfg.statics.knee_step
    n = int(np.floor((j.max - j.min) / step + 1e-9)) + 1
    knees = j.min + step * np.arange(n)
    f = np.array([0.0, robot.total_mass * robot.g])          # §III-B: f_x = 0, f_z = sum(m) g
    gamma = cfg.robot.motor.gear_ratio
    rows = []
    for kn in knees:
        q = toe_under_hip_posture(robot, kn)
        tA = static_torques(robot, q, f, with_spring=True, leg_weight=leg_weight)
        tB = static_torques(robot, q, f, with_spring=False, leg_weight=leg_weight)
        rows.append((q[Q["theta1"]], tA / gamma, tB / gamma, motor_power(robot, tA), motor_power(robot, tB),
                     robot.spring_force(q)))
    hip = np.array([r[0] for r in rows])
    tmA = np.array([r[1] for r in rows])
    tmB = np.array([r[2] for r in rows])
    pA = np.array([r[3] for r in rows])
    pB = np.array([r[4] for r in rows])
    red = 1.0 - pA / pB
    i = int(np.argmax(red))
    return StaticsResult(
        knee_deg=np.rad2deg(knees).round(9).tolist(), hip_deg=np.rad2deg(hip).tolist(),
        motor_torque_with_spring_Nm=tmA.tolist(), motor_torque_without_spring_Nm=tmB.tolist(),
        power_with_spring_W=pA.tolist(), power_without_spring_W=pB.tolist(),
        spring_force_N=[r[5] for r in rows], reduction=red.tolist(),
        max_reduction=float(red.max()), min_reduction=float(red.min()),
        max_reduction_knee_deg=float(np.rad2deg(knees[i])))
