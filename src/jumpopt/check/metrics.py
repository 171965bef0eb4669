"""Figures of merit of a jump, computed from a :class:`~jumpopt.jump.trajectory.JumpTrajectory`.

Shared by collocation and shooting so both report the same metrics.
"""

from __future__ import annotations

import numpy as np

from jumpopt.config.schema import Config
from jumpopt.jump.bound import height_bound, stroke_work
from jumpopt.jump.constraints import joint_ranges
from jumpopt.jump.objective import objective_value
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.layout import Q, U
from jumpopt.robot.model import range_excursion

HEIGHT_DEFINITION = ("height of the model's CoG above the ground at the apex (the paper's jump height, "
                     "Table 3: an absolute height, 'more than twice the leg length')")

def spring_signals(traj: JumpTrajectory, q: np.ndarray):
    r = traj.robot
    ext = np.array([r.spring_extension(qi) for qi in q])
    force = np.array([r.spring_force(qi) for qi in q])
    return ext, force


def spring_joint_torques(traj: JumpTrajectory, q: np.ndarray) -> np.ndarray:
    """The spring's generalised forces on [hip, knee], -dU_s/dtheta (knee: negative extends)."""
    r = traj.robot
    return np.array([-np.asarray(r.f_spring_gradient(qi)).ravel()[Q.joints] for qi in q])

def _bound(traj: JumpTrajectory, cfg: Config, height: float) -> dict:
    """The physical bound (:mod:`jumpopt.jump.bound`), this jump's share of it, and its assumption checked."""
    b = height_bound(cfg, traj.robot)
    return {"height_bound_m": b["height_bound_m"], "height_to_bound_ratio": height / b["height_bound_m"],
            **stroke_work(traj, cfg, ceiling=b["bound_stroke_work_J"])}


def jump_metrics(traj: JumpTrajectory, cfg: Config, n_stance: int = 400, n_flight: int = 200) -> dict:
    r = traj.robot
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    q_end = traj.sample([traj.t_end])["q"][0]
    pts = r.positions(q_end)
    beta = np.rad2deg(r.inclination(q_end))
    q0 = s["q"][0]
    ext, force = spring_signals(traj, s["q"])
    knee, hip = U["tau2"], U["tau1"]
    knee_total = s["tau"][:, knee] + spring_joint_torques(traj, s["q"])[:, knee]
    height = float(q_end[Q["z_G"]])
    lo, hi = joint_ranges(r, cfg.problem)      # the jump's ranges: how far a trial left them (shooting)
    return {
        "jump_height_m": height,
        "height_definition": HEIGHT_DEFINITION,
        "toe_clearance_m": float(pts["toe"][1]),
        "com_rise_m": float(q_end[Q["z_G"]] - q0[Q["z_G"]]),
        "inclination_deg": float(beta),
        "objective": objective_value(cfg.problem.objective, height, beta),
        "body_angle_range_deg": [float(np.rad2deg(s["q"][:, Q["phi"]].min())),
                                 float(np.rad2deg(s["q"][:, Q["phi"]].max()))],
        "takeoff_time_s": float(traj.t_takeoff),
        "apex_time_s": float(traj.t_end),
        "peak_knee_torque_Nm": float(np.abs(s["tau"][:, knee]).max()),
        "peak_hip_torque_Nm": float(np.abs(s["tau"][:, hip]).max()),
        "peak_knee_total_torque_Nm": float(np.abs(knee_total).max()),
        "initial_spring_energy_J": float(r.spring_energy(q0)),
        "peak_spring_energy_J": float(max(r.spring_energy(qi) for qi in s["q"])),
        **_bound(traj, cfg, height),
        "max_joint_range_excursion_deg": float(np.rad2deg(range_excursion(s["q"][:, Q.joints], lo, hi))),
        "max_spring_extension_m": float(ext.max()),
        "takeoff_speed_m_per_s": float(traj.sample([traj.t_takeoff])["dq"][0, Q["z_G"]]),
        **smoothness(traj),
    }


def smoothness(traj: JumpTrajectory, n: int = 2000) -> dict:
    """What a controller would have to follow, per phase (never across the takeoff, where the torques
    may jump): the peak joint speed [rad/s], the peak torque rate [Nm/s] and the total variation of each
    joint torque [Nm] (sum of |change| on a fine resample of the phase: a chattering plan has a large
    one)."""
    out = {"peak_joint_speed_rad_per_s": {}, "peak_torque_rate_Nm_per_s": {}, "torque_total_variation_Nm": {}}
    spans = {"stance": (0.0, traj.t_takeoff), "flight": (traj.t_takeoff, traj.t_end)}
    for ph, (a, b) in spans.items():
        if b <= a:
            continue
        t = np.linspace(a, b, n)
        s = traj.sample(t, ph)
        dtau = np.diff(s["tau"], axis=0)
        out["peak_joint_speed_rad_per_s"][ph] = float(np.abs(s["dq"][:, Q.joints]).max())
        out["peak_torque_rate_Nm_per_s"][ph] = float(np.abs(dtau / np.diff(t)[:, None]).max())
        out["torque_total_variation_Nm"][ph] = np.abs(dtau).sum(axis=0).tolist()     # [tau1, tau2]
    return out
