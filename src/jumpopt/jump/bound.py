"""An upper bound on the jump height that no controller can beat (issue 15 §5).

From rest at the initial posture to the apex, the work-energy balance of the robot is

    m g z_apex + U_s(apex) + K(apex) + E_losses = m g z_0 + U_s(0) + W_1 + W_2,

with m the total mass, z the CoG height, U_s the spring's energy, K the kinetic energy, E_losses
>= 0 what the joint stops absorb, and W_i = integral of tau_i dtheta_i the work actuator i does. The
terms U_s(apex), K(apex) and E_losses are never negative, so

    z_apex <= z_0 + (U_s(0) + W_1 + W_2) / (m g).

What remains is a bound on the actuator work. **Assumption (single stroke):** each joint delivers
its positive work in one pass across its range, as a squat-and-extend does (a controller that pumps
a joint back and forth, each time doing positive work, could do more; the jumps here do not, and
:func:`stroke_work` checks it on a solved motion). Within the motor's torque-speed envelope (eqs 39-41)
|tau_i| <= tau_max = gamma tau_peak, the motor's peak torque at the joint, reached at low speed (the
plan's 20 % reserve of §IV-C is the plan's choice, not the motor's limit: the tracking controller
may use the whole envelope), so over the stroke

    W_i <= tau_max,i (theta_i,max - theta_i,min),

the range being the jump's (the mechanical range less ``problem.joint_limit_margin_deg``,
:func:`jumpopt.jump.constraints.joint_ranges`). The bound then is

    height_bound = z_0 + (U_s(0) + sum_i tau_max,i range_i) / (m g).

It ignores that work is also spent on the legs' own kinetic energy and lost to gravity while the
body pitches, and that the envelope cuts the torque at speed, so it is loose; it is a ceiling, not
an estimate.
"""

from __future__ import annotations

import numpy as np

from jumpopt.config.schema import Config
from jumpopt.jump.constraints import joint_ranges
from jumpopt.robot.layout import Q, U
from jumpopt.robot.model import Robot, robot_of


def height_bound(cfg: Config, robot: Robot | None = None) -> dict:
    """The bound of the module docstring for ``cfg``: ``height_bound_m`` and its parts."""
    r = robot or robot_of(cfg.robot)
    q0 = r.initial_q(cfg.initial_posture)
    lo, hi = joint_ranges(r, cfg.problem)
    m = cfg.robot.motor
    tau_max = m.gear_ratio * m.peak_torque          # the whole envelope's top, without the plan's reserve
    work = tau_max * (hi - lo)
    mg = r.total_mass * r.g
    u0 = float(r.spring_energy(q0))
    z0 = float(q0[Q["z_G"]])
    return {"height_bound_m": z0 + (u0 + float(work.sum())) / mg, "bound_initial_cog_m": z0,
            "bound_initial_spring_energy_J": u0, "bound_stroke_work_J": work.tolist()}


def stroke_work(traj, cfg: Config, n: int = 2000, ceiling=None) -> dict:
    """The positive work [J] each actuator did over the stance of a solved motion (trapezoid on a
    fine resample; flight work cannot raise the CoG, which is ballistic), against the single-stroke
    ceiling tau_max x range (``ceiling``: :func:`height_bound`'s ``bound_stroke_work_J`` if already
    computed): whether the bound's assumption holds for this motion."""
    t = np.linspace(0.0, traj.t_takeoff, n)
    s = traj.sample(t, phase="stance")
    power = s["tau"][:, [U["tau1"], U["tau2"]]] * s["dq"][:, Q.joints]
    pos = np.maximum(power, 0.0)
    w = np.sum(0.5 * (pos[1:] + pos[:-1]) * np.diff(t)[:, None], axis=0)
    if ceiling is None:
        ceiling = height_bound(cfg, traj.robot)["bound_stroke_work_J"]
    ceiling = np.asarray(ceiling, float)
    return {"actuator_positive_work_J": w.tolist(), "bound_assumption_holds": bool(np.all(w <= ceiling))}
