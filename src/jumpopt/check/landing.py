"""What a landing tells a user (issue 31), from a :class:`~jumpopt.jump.trajectory.MotionTrajectory` and its impulse.

:func:`landing_numbers`: the impact (impulse, the kinetic energy lost), the landing stance's peaks (ground force
and its ratio to m g, joint torques and speeds), the lowest CoG, the spring's energy at the bottom, the time to
rest, and where the landing's energy goes. :func:`phase_energy`: per phase (push, flight, landing) the motors'
positive and negative work, the spring's and gravity's energy change and the impact's loss, from the
collocation's own quadrature of the motors' power (as the jump's audit, :mod:`jumpopt.check.verify`), and the
audit of the whole motion: the motors' net work equals the change of K + U plus the impact's loss.

The landing's energy, E_land = K(touchdown, before) + m g (z_G(touchdown) - z_G(rest)), is the kinetic energy the
robot arrives with and the height it then sinks: the impact takes ``impact_loss_J``, the motors absorb
``-W_motors``, the spring keeps ``dU_s`` (from touchdown to rest); the shares add to one (to the audit's
residual). ``spring_stored_at_bottom_share`` is what the spring holds at the lowest CoG beyond its touchdown energy
(it gives part of it back before the rest).
"""

from __future__ import annotations

import numpy as np

from jumpopt.collocation.transcription import scheme
from jumpopt.jump.trajectory import MotionTrajectory
from jumpopt.robot.layout import JOINTS, Q, U, X, Z
from jumpopt.robot.layout import F as FORCES

FZ = Z["stance"]["f_z"]

#: the motion's phases for the energy bars, each with the collocation phases that make it
ENERGY_PHASES = {"push": ("stance",), "flight": ("flight", "descent"), "landing": ("landing",)}


def _work(ps) -> tuple[float, float]:
    """(positive, negative) work of the motors over a collocation phase, by its scheme's quadrature, each motor's
    own (a joint's braking does not pay for the other's push: the landing's ``negative_work`` objective is per
    joint too)."""
    sch = scheme(ps.scheme)
    s = sch.points_per_interval
    P = ps.u[:, [U["tau1"], U["tau2"]]] * ps.x[:, X.joint_rates]        # per joint [W]
    pos = neg = 0.0
    for k in range(ps.intervals):
        for w, j in zip(sch.quadrature(ps.h[k]), range(s * k, s * k + s + 1)):
            pos += w * np.maximum(P[j], 0.0).sum()
            neg += w * np.minimum(P[j], 0.0).sum()
    return float(pos), float(neg)


def _energies(robot, x) -> dict:
    K, U_all, Us = (float(v) for v in robot.f_energy(x[X.q], x[X.dq]))
    return {"K": K, "U_gravity": U_all - Us, "U_spring": Us}


def phase_energy(traj: MotionTrajectory, impact_loss: float) -> dict:
    """Per phase of the motion: motors' positive and negative work, the change of K, of gravity's and of the
    spring's energy, the impact's loss (landing), and the audit residual W - dE - loss; and over the whole
    motion the same with its residual relative to the motors' positive work."""
    sol, r = traj.solution, traj.robot
    by_name = {ps.name: ps for ps in sol.phases}
    push, up, down, land = (ps.x for ps in sol.phases)              # each phase's states, row by point
    ends = {"stance": (push[0, :], push[-1, :]),
            "flight": (up[0, :], down[-1, :]),                      # takeoff to touchdown (before it)
            "landing": (down[-1, :], land[-1, :])}                  # before the impact to rest
    out = {}
    for key, parts in ENERGY_PHASES.items():
        pos = neg = 0.0
        for n in parts:
            p, m = _work(by_name[n])
            pos, neg = pos + p, neg + m
        a, b = (_energies(r, x) for x in ends["stance" if key == "push" else key])
        loss = impact_loss if key == "landing" else 0.0
        dE = {k: b[k] - a[k] for k in a}
        out[key] = {"motor_positive_work_J": pos, "motor_negative_work_J": neg,
                    "kinetic_change_J": dE["K"], "gravity_change_J": dE["U_gravity"],
                    "spring_change_J": dE["U_spring"], "impact_loss_J": loss,
                    "residual_J": pos + neg - sum(dE.values()) - loss}
    pos = sum(v["motor_positive_work_J"] for v in out.values())
    res = sum(v["residual_J"] for v in out.values())
    out["motion"] = {"motor_positive_work_J": pos,
                     "motor_negative_work_J": sum(v["motor_negative_work_J"] for v in out.values()),
                     "impact_loss_J": impact_loss, "residual_J": res, "residual_rel": abs(res) / max(pos, 1e-12)}
    return out


def _peak_force_rate(traj: MotionTrajectory) -> float:
    """The largest |df_z/dt| [N/s] of the landing stance, between consecutive collocation points (after the impact,
    whose impulse is a force in zero time and not a rate)."""
    ps = next(p for p in traj.solution.phases if p.name == "landing")
    fz = ps.z[:, FZ]
    return float(np.max(np.abs(np.diff(fz)) / np.maximum(np.diff(ps.t), 1e-12)))


def landing_numbers(traj: MotionTrajectory, impulse, impact_loss: float, n: int = 600) -> dict:
    """The landing's figures (SI) from the plan: see the module docstring."""
    r = traj.robot
    mg = r.total_mass * r.g
    ts = np.linspace(traj.t_touchdown, traj.t_end, n)
    s = traj.sample(ts, "landing")
    fz = s["f"][:, FORCES["f_z"]]
    z = s["q"][:, Q["z_G"]]
    i_low = int(np.argmin(z))
    before = traj.sample([traj.t_touchdown], "flight")
    x_td = np.r_[before["q"][0], before["dq"][0]]
    e_td, e_rest = _energies(r, x_td), _energies(r, np.r_[s["q"][-1], s["dq"][-1]])
    us = np.array([float(r.f_energy(qi, np.zeros(len(Q)))[2]) for qi in s["q"]])
    pe = phase_energy(traj, impact_loss)["landing"]
    e_land = e_td["K"] + (e_td["U_gravity"] - e_rest["U_gravity"])
    lam = np.asarray(impulse, float).ravel()
    tau = s["tau"]
    return {
        "touchdown_time_s": traj.t_touchdown, "rest_time_s": traj.t_end,
        "time_to_rest_s": traj.t_end - traj.t_touchdown,
        "impulse_N_s": lam.tolist(), "impulse_normal_N_s": float(lam[1]),
        "impulse_per_momentum": float(lam[1] / max(r.total_mass * abs(before["dq"][0][Q["z_G"]]), 1e-12)),
        "touchdown_cog_speed_m_per_s": float(before["dq"][0][Q["z_G"]]),
        "impact_energy_lost_J": impact_loss,
        "impact_loss_share_of_touchdown_kinetic": impact_loss / max(e_td["K"], 1e-12),
        "peak_ground_force_N": float(fz.max()), "peak_ground_force_per_mg": float(fz.max() / mg),
        "peak_force_rate_N_per_s": _peak_force_rate(traj),
        "peak_joint_torque_Nm": {j: float(np.abs(tau[:, i]).max()) for i, j in enumerate(JOINTS)},
        "peak_joint_speed_rad_per_s": {j: float(np.abs(s["dq"][:, Q[j]]).max()) for j in JOINTS},
        "lowest_cog_m": float(z[i_low]), "lowest_cog_time_s": float(ts[i_low]),
        "spring_energy_at_bottom_J": float(us[i_low]), "spring_energy_peak_J": float(us.max()),
        "spring_stored_at_bottom_share": float((us[i_low] - e_td["U_spring"]) / e_land),
        "landing_energy_J": e_land,
        "landing_energy_note": "K at touchdown (before the impact) + m g (z_G at touchdown - z_G at rest)",
        "shares_of_landing_energy": {
            "impact": impact_loss / e_land, "motors_absorbed": -(pe["motor_positive_work_J"] +
                                                                 pe["motor_negative_work_J"]) / e_land,
            "spring_stored": pe["spring_change_J"] / e_land,
            "residual": pe["residual_J"] / e_land,
        },
        "motor_negative_work_J": pe["motor_negative_work_J"], "motor_positive_work_J": pe["motor_positive_work_J"],
    }


def replay_landing(traj: MotionTrajectory, lead: float = 0.02, rtol: float = 1e-10, atol: float = 1e-10):
    """The plan's landing replayed open loop through the impact: from the plan's state ``lead`` seconds before
    its touchdown, the flight's torques until the replay's **own** touchdown (located by the toe's height,
    the impact by :meth:`~jumpopt.robot.model.Robot.impact`), then the landing's torques on the landing's clock
    from that touchdown, until the plan's rest; the exact spring, the stops and saturating motors (as the
    jump's replay, :func:`jumpopt.check.verify.resimulate`). Returns (the run, the time it started)."""
    from jumpopt.robot.model import robot_of
    from jumpopt.sim.simulator import Simulator
    robot = robot_of(traj.robot.params, spring_width=0.0)
    sim = Simulator(robot, rtol=rtol, atol=atol, saturating=True)
    t0 = max(traj.t_apex, traj.t_touchdown - lead)
    td = {}

    def tau_of(t, phase):
        if phase == "landing":
            shift = td.setdefault("t", t) - traj.t_touchdown
            return traj.sample([min(max(t - shift, traj.t_touchdown), traj.t_end)], "landing")["tau"][0]
        return traj.sample([min(t0 + t, traj.t_touchdown)], "flight")["tau"][0]
    s = traj.sample([t0], "flight")
    res = sim.run_phased(tau_of, s["q"][0], s["dq"][0], t_max=traj.t_end - t0, land=True, start_phase="flight")
    return res, t0


def landing_checks(traj: MotionTrajectory, impulse, impact_loss: float, cfg) -> tuple[dict, list]:
    """The landing's numbers and checks (each with its threshold of ``verification``).

    Gated: the replay's own touchdown within ``max_touchdown_time_error_ms`` of the plan's, its impulse within
    ``max_impulse_error_percent`` of the touchdown's momentum m |v_z| (a share of the momentum, so that a landing
    planned with no impulse is judged on the same scale), and the energy audit of the whole motion, the impact's
    loss a term, within ``max_energy_residual_percent`` of the motors' positive work. Reported with their verdict,
    not gated (as the jump's open-loop flight): whether the open-loop landing stance stays down to the plan's rest
    (balancing on the toe is open-loop unstable, so its errors grow with the landing's length), its joint error and
    the stops' energy; the tracked landing (``jumpopt track``) is the closed-loop check."""
    from jumpopt.sim.trials import at_most
    v = cfg.verification
    res, t0 = replay_landing(traj)
    lam = np.asarray(impulse, float).ravel()
    before = traj.sample([traj.t_touchdown], "flight")
    momentum = traj.robot.total_mass * abs(float(before["dq"][0][Q["z_G"]]))
    out = {"replay_status": res.status, "replay_started_s": t0, "touchdown_momentum_N_s": momentum}
    checks, reported = {}, {"open_loop_landed": {"value": res.status, "threshold": "landed",
                                                 "passed": res.status == "landed"}}
    if res.touchdown_time is not None:
        t_td = t0 + res.touchdown_time
        lam_r = np.asarray(res.impact_impulse, float)
        land = res.phase == "landing"
        tt = res.t[land] + t0 - (t_td - traj.t_touchdown)         # on the plan's landing clock
        keep = tt <= traj.t_end
        plan = traj.sample(tt[keep], "landing")["q"][:, Q.joints] if keep.any() else np.zeros((0, 2))
        err = float(np.rad2deg(np.abs(res.q[land][keep][:, Q.joints] - plan).max())) if keep.any() else None
        out.update({"replay_touchdown_time_s": t_td, "plan_touchdown_time_s": traj.t_touchdown,
                    "replay_impulse_N_s": lam_r.tolist(), "plan_impulse_N_s": lam.tolist(),
                    "replay_impact_energy_lost_J": res.impact_energy_lost, "plan_impact_energy_lost_J": impact_loss,
                    "replay_landing_joint_error_max_deg": err, "replay_stop_energy_J": res.stop_energy})
        checks["touchdown_time_error_s"] = at_most(abs(t_td - traj.t_touchdown), v.max_touchdown_time_error)
        checks["impulse_error_per_momentum"] = at_most(float(np.linalg.norm(lam_r - lam) / max(momentum, 1e-9)),
                                                       v.max_impulse_error_percent / 100)
        reported["open_loop_landing_joint_error_deg"] = at_most(err, v.max_stance_joint_error_deg)
        reported["open_loop_landing_stop_energy_J"] = at_most(res.stop_energy, v.max_stop_energy)
    else:
        checks["touchdown_time_error_s"] = at_most(None, v.max_touchdown_time_error)
    audit = phase_energy(traj, impact_loss)["motion"]
    out["energy"] = audit
    checks["motion_energy_residual"] = at_most(audit["residual_rel"], v.max_energy_residual_percent / 100)
    out["open_loop_landing"] = {"passed": all(c["passed"] for c in reported.values()), "checks": reported,
                                "note": "the landing stance replayed open loop to the plan's rest: unstable by nature "
                                        "(a leg balancing on its toe), judged and shown, not part of the verdict"}
    return out, checks
