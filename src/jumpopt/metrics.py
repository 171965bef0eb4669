"""Figures of merit of a jump, computed from a :class:`~jumpopt.trajectory.JumpTrajectory`.

Shared by collocation and shooting so both report the same metrics.
"""

from __future__ import annotations

import numpy as np

from .config import Config
from .jump import paper_objective
from .trajectory import JumpTrajectory

HEIGHT_DEFINITION = ("height of the model's CoG above the ground at the apex (the paper's jump height, "
                     "Table 3: an absolute height, 'more than twice the leg length')")

CSV_COLUMNS = ["t", "phase", "x_G", "z_G", "phi", "theta1", "theta2", "dx_G", "dz_G", "dphi", "dtheta1",
               "dtheta2", "tau1", "tau2", "f_x", "f_z", "spring_extension_m", "spring_force_N"]


def spring_signals(traj: JumpTrajectory, q: np.ndarray):
    r = traj.robot
    ext = np.array([r.spring_extension(qi) for qi in q])
    force = np.array([r.spring_force(qi) for qi in q])
    return ext, force


def spring_joint_torques(traj: JumpTrajectory, q: np.ndarray) -> np.ndarray:
    """The spring's generalised forces on [hip, knee], -dU_s/dtheta (knee: negative extends)."""
    r = traj.robot
    return np.array([-np.asarray(r.f_spring_gradient(qi)).ravel()[3:5] for qi in q])



def jump_metrics(traj: JumpTrajectory, cfg: Config, n_stance: int = 400, n_flight: int = 200) -> dict:
    r = traj.robot
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    q_end = traj.sample([traj.t_end])["q"][0]
    pts = r.positions(q_end)
    beta = np.rad2deg(r.inclination(q_end))
    q0 = s["q"][0]
    ext, force = spring_signals(traj, s["q"])
    knee_total = s["tau"][:, 1] + spring_joint_torques(traj, s["q"])[:, 1]
    height = float(q_end[1])
    return {
        "jump_height_m": height,
        "height_definition": HEIGHT_DEFINITION,
        "toe_clearance_m": float(pts["toe"][1]),
        "com_rise_m": float(q_end[1] - q0[1]),
        "inclination_deg": float(beta),
        "objective": float(paper_objective(height, beta, cfg)),
        "body_angle_range_deg": [float(np.rad2deg(s["q"][:, 2].min())), float(np.rad2deg(s["q"][:, 2].max()))],
        "takeoff_time_s": float(traj.t_takeoff),
        "apex_time_s": float(traj.t_end),
        "peak_knee_torque_Nm": float(np.abs(s["tau"][:, 1]).max()),
        "peak_hip_torque_Nm": float(np.abs(s["tau"][:, 0]).max()),
        "peak_knee_total_torque_Nm": float(np.abs(knee_total).max()),
        "initial_spring_energy_J": float(r.spring_energy(q0)),
        "peak_spring_energy_J": float(max(r.spring_energy(qi) for qi in s["q"])),
        "max_spring_extension_m": float(ext.max()),
        "takeoff_speed_m_per_s": float(traj.sample([traj.t_takeoff])["dq"][0, 1]),
    }


def trajectory_rows(traj: JumpTrajectory, n_stance: int = 300, n_flight: int = 150):
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    ext, force = spring_signals(traj, s["q"])
    rows = []
    for i in range(len(t)):
        rows.append([t[i], s["phase"][i], *s["q"][i], *s["dq"][i], *s["tau"][i], s["f"][i, 0], s["f"][i, 1],
                     ext[i], force[i]])
    return rows
