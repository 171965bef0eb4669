"""Always-on verification of an optimal jump.

* Re-simulation: the optimal torques replayed open loop by the event-driven simulator at tight
  tolerance, with the paper's exact (unsmoothed) spring, joint stops and saturating actuator; the
  apex height is compared with the optimiser's.
* Fine resampling between the collocation points: friction cone (where f_z >= 5 N, the paper's
  slip-detection threshold), f_z >= 0, joint ranges, the motor envelope.
* Work-energy balance: actuator work against the change of kinetic + potential (gravity and
  spring) energy; the constraint forces do no work (toe fixed, guide force normal to the hip's path).
"""

from __future__ import annotations

import numpy as np

from .model import Robot
from .motor import torque_ratio
from .simulate import Simulator
from .trajectory import JumpTrajectory


def resimulate(traj: JumpTrajectory, rtol: float = 1e-10, atol: float = 1e-10):
    params = traj.robot.params
    robot = Robot(params, spring_width=0.0)
    sim = Simulator(robot, rtol=rtol, atol=atol, saturating=True)

    def tau_fn(t):
        return traj.sample([min(t, traj.t_end)])["tau"][0]
    res = sim.run(tau_fn, traj.sample([0.0])["q"][0], t_max=traj.t_end + 0.3)
    return res, tau_fn, sim


def check_resampled(traj: JumpTrajectory, n_stance: int = 2000, n_flight: int = 1000,
                    slip_force_min: float = 5.0) -> dict:
    r = traj.robot
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    motor = r.params.motor
    st = s["phase"] == "stance"
    fx, fz = s["f"][st, 0], s["f"][st, 1]
    loaded = fz >= slip_force_min
    fric = float(np.max(np.abs(fx[loaded]) / (r.mu * fz[loaded]))) if loaded.any() else 0.0
    ratios = torque_ratio(motor, s["tau"], s["dq"][:, 3:5])
    th = s["q"][:, 3:5]
    range_violation = float(max(np.max(r.joint_min - th), np.max(th - r.joint_max), 0.0))
    # toe drift in stance (position-level constraint between points)
    toe0 = r.positions(s["q"][0])["toe"]
    drift = max(float(np.linalg.norm(r.positions(q)["toe"] - toe0)) for q in s["q"][st][:: max(1, st.sum() // 200)])
    return {"max_friction_ratio": fric, "min_normal_force_N": float(fz.min()),
            "max_torque_ratio": float(np.max(ratios)), "joint_range_violation_rad": range_violation,
            "max_toe_drift_m": drift}


def _power_quadrature(traj: JumpTrajectory, n_stance: int, n_flight: int):
    """(work, positive work) of the actuators. For a collocation result: the scheme's own quadrature
    over its collocation points (what the NLP integrates); otherwise trapezoidal on a fine grid."""
    sol = traj.solution
    if sol is not None:
        from .collocation.transcription import scheme
        W = Wp = 0.0
        for ph in sol.phases:
            sch = scheme(ph.scheme)
            s = sch.points_per_interval
            P = np.sum(ph.u * ph.x[:, 8:10], axis=1)
            for k in range(ph.intervals):
                for w, j in zip(sch.quadrature(ph.h[k]), range(s * k, s * k + s + 1)):
                    W += w * P[j]
                    Wp += w * max(P[j], 0.0)
        return W, Wp
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    power = np.sum(s["tau"] * s["dq"][:, 3:5], axis=1)
    st = s["phase"] == "stance"       # split at takeoff: no quadrature across the switch
    W = np.trapezoid(power[st], t[st]) + np.trapezoid(power[~st], t[~st])
    Wp = np.trapezoid(np.maximum(power[st], 0), t[st]) + np.trapezoid(np.maximum(power[~st], 0), t[~st])
    return W, Wp


def energy_balance(traj: JumpTrajectory, n_stance: int = 4000, n_flight: int = 2000) -> dict:
    r = traj.robot
    W, W_pos = _power_quadrature(traj, n_stance, n_flight)
    s = traj.sample([0.0, traj.t_end])
    E0 = sum(r.energy(s["q"][0], s["dq"][0]))
    E1 = sum(r.energy(s["q"][-1], s["dq"][-1]))
    return {"actuator_work_J": float(W), "actuator_positive_work_J": float(W_pos),
            "energy_change_J": float(E1 - E0), "energy_residual_J": float(W - (E1 - E0)),
            "energy_residual_rel": float(abs(W - (E1 - E0)) / max(W_pos, 1e-12))}


def verify(traj: JumpTrajectory) -> dict:
    res, _, _ = resimulate(traj)
    h = float(traj.sample([traj.t_end])["q"][0, 1])
    out = {"resim_status": res.status, "resim_jump_height_m": res.apex_height,
           "resim_height_error_rel": abs(res.apex_height - h) / h,
           "resim_takeoff_time_s": res.takeoff_time}
    out.update(check_resampled(traj))
    out.update(energy_balance(traj))
    return out
