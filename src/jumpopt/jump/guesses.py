"""The structured initial guess of the jump (a squat, an extension, a ballistic flight), shared by the
collocation (:class:`~jumpopt.jump.problem.JumpProblem`) and the shooting's starts."""

from __future__ import annotations

import numpy as np

from jumpopt.collocation import Guess
from jumpopt.config.schema import Config, ConfigError
from jumpopt.robot.layout import PHASES, U, X, Z
from jumpopt.robot.model import Robot

GUESS_SQUAT_KNEE_DEG = {"shallow": 95.0, "medium": 110.0, "deep": 124.0}   # inferred: spread over the range


def structured_guess(cfg: Config, robot: Robot, kind: str) -> list[Guess]:
    """The jump's guess for both phases: squat to a knee angle (``kind``: shallow, medium or deep),
    then extend to takeoff, the toe in place; then a ballistic flight with the joints frozen. States,
    accelerations and a ground force that unloads towards takeoff; the torques hold the initial
    posture. The collocation starts from it; the shooting starts from its stance motion as torques
    (:meth:`jumpopt.baseline.shooting.ShootingProblem.guess_start`)."""
    r = robot
    q0 = r.initial_q(cfg.initial_posture)
    p0 = r.positions(q0)
    d0 = p0["toe"][0] - p0["hip"][0]
    post = cfg.initial_posture
    kmin = cfg.robot.joints.knee.min
    squat = np.deg2rad(GUESS_SQUAT_KNEE_DEG[kind])
    T_st = 0.3
    n = 41
    tau = np.linspace(0, 1, n)
    # knee: 85 deg -> squat (at 55 % of stance, at rest) -> extending at full speed at takeoff
    k_to = kmin + np.deg2rad(12.0)
    s1 = 0.55
    knee = np.where(tau < s1, post.knee + (squat - post.knee) * (1 - np.cos(np.pi * tau / s1)) / 2,
                    squat + (k_to - squat) * (1 - np.cos(0.5 * np.pi * (tau - s1) / (1 - s1))))
    # hip keeps the toe roughly under the hip: theta1 follows theta2 as in the initial posture
    hip = post.hip + 0.5 * (knee - post.knee)
    try:
        qs = np.array([r.posture_with_toe_at(d0, k, hip=h, bracket=(-1.2, 1.2)) for h, k in zip(hip, knee)])
    except ValueError:        # no body angle puts the toe back under the start: not a posture to squat from
        angles = np.rad2deg([post.body_angle, post.hip, post.knee]).round(3).tolist()
        raise ConfigError(f"{cfg.source}: initial_posture = {angles} deg: expected a posture from which "
                          f"the structured guess can squat to {GUESS_SQUAT_KNEE_DEG[kind]} deg with the toe "
                          "in place") from None
    vs = np.gradient(qs, tau * T_st, axis=0)
    vs[0] = 0
    acc = np.gradient(vs, tau * T_st, axis=0)
    Mg = r.total_mass * r.g
    zs = Z["stance"]
    z_st = np.zeros((n, len(zs)))
    z_st[:, zs.ddq] = acc
    # unloading towards takeoff, within the NLP's bounds: >= the contact margin until just before
    # takeoff (a guess point at 1 - 1e-9), 0 at takeoff
    z_st[:, zs["f_z"]] = np.maximum(Mg * (1 - tau ** 4), cfg.problem.min_normal_force)
    z_st = np.vstack([z_st, z_st[-1]])
    z_st[-1, zs["f_z"]] = 0.0
    tau0, _ = r.holding_torques(q0)
    u = np.tile(tau0, (n, 1))
    x_st = np.column_stack([qs, vs])
    # flight: joints frozen at the takeoff posture, CoG ballistic up to its apex
    vz = max(x_st[-1, X["dz_G"]], 0.5)
    T_fl = vz / r.g
    tf = np.linspace(0, 1, 21) * T_fl
    x_fl = np.tile(x_st[-1], (len(tf), 1))
    x_fl[:, X["z_G"]] = x_st[-1, X["z_G"]] + vz * tf - 0.5 * r.g * tf ** 2
    x_fl[:, X.dq] = 0
    x_fl[:, X["dz_G"]] = vz - r.g * tf
    z_fl = np.zeros((len(tf), len(Z["flight"])))
    z_fl[:, Z["flight"]["ddz_G"]] = -r.g
    u_fl = np.zeros((len(tf), len(U)))
    tau_st = np.append(tau[:-1], [1 - 1e-9, 1.0])
    x_st, u = np.vstack([x_st, x_st[-1]]), np.vstack([u, u[-1]])
    return [Guess(T_st, tau_st, x_st, u, z_st), Guess(T_fl, tf / T_fl, x_fl, u_fl, z_fl)]


def trajectory_guess(traj, n_stance: int = 200, n_flight: int = 100) -> list[Guess]:
    """A :class:`~jumpopt.jump.trajectory.JumpTrajectory` (e.g. a simulated shooting trial) as the initial
    guess of a jump NLP, sampled on both sides of takeoff."""
    ts, phases = traj.grid_both_sides(n_stance, n_flight)
    smp = traj.sample(ts, phases)
    data = {}
    for ph in PHASES:
        m = phases == ph
        data[ph] = {"t": ts[m], "x": np.column_stack([smp["q"][m], smp["dq"][m]]), "u": smp["tau"][m]}
    return table_guess(traj.robot, data)


def table_guess(robot, data: dict) -> list[Guess]:
    """Per-phase arrays ``{phase: {"t", "x", "u"}}`` as one :class:`Guess` per phase."""
    guesses = []
    for ph in PHASES:
        t, x, u = data[ph]["t"], data[ph]["x"], data[ph]["u"]
        z = np.array([np.concatenate(robot.forward_dynamics(xi[X.q], xi[X.dq], ui, ph))
                      for xi, ui in zip(x, u)])
        t0 = t[0] if ph == "flight" else 0.0
        T = float(t[-1] - t0)
        if not T > 0:
            raise ValueError(f"the {ph} phase of this trajectory lasts {T:g} s: not a jump to start a solve from")
        guesses.append(Guess(T, (t - t0) / T, x, u, z))
    return guesses

