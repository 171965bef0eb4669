"""``jumpopt mujoco``: a solved jump tracked in MuJoCo, against the plan and the project's own tracked jump.

Reads a result folder of ``jumpopt solve`` (its resolved config and trajectory.csv), writes into a fresh
folder: ``mujoco.json`` (the agreement checks of the two models, and plan / project-tracked / MuJoCo
tracked side by side: CoG apex, beta, toe clearance, takeoff, the toe's slide and sinking in stance,
the joint limits' activity; with MuJoCo's own soft contact and with a stiff one), ``model.xml`` (the
generated MJCF), ``mujoco.png`` and, with ``--video``, ``mujoco.gif`` rendered offscreen (skipped with a
message where the machine has no OpenGL). Exit status: 0 when every check passes, 3 otherwise.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import atomic_write_text, save_figure, write_json
from jumpopt.app.jump_files import write_config
from jumpopt.app.result_folder import write_result
from jumpopt.app.track import load_plan
from jumpopt.config.schema import Config
from jumpopt.robot.layout import Q
from jumpopt.robot.model import Robot
from jumpopt.sim.controller import Reference
from jumpopt.sim.mujoco_runner import MujocoLeg, MujocoMissing, _mujoco, agreement, track_in_mujoco
from jumpopt.sim.mujoco_scene import mjcf
from jumpopt.sim.trials import at_most, run_trial, trial_gains

__all__ = ["run_mujoco", "mujoco_into", "mujoco_available", "MujocoMissing"]


def mujoco_available() -> bool:
    try:
        _mujoco()
    except MujocoMissing:
        return False
    return True


def mujoco_into(folder: Path, cfg: Config, plan, video: bool = False, progress: bool = True) -> dict:
    mc = cfg.mujoco
    robot = Robot(cfg.robot)
    ref = Reference.from_trajectory(plan, cfg.tracking.controller.sample_time, robot)
    gains = trial_gains(cfg)
    q0 = robot.initial_q(cfg.initial_posture)
    postures = [q0, robot.posture_q(0.5, -0.8, 1.9), robot.posture_q(-0.3, 1.2, 0.8)]
    postures[1][Q.cog] += [0.1, 0.4]
    agree = agreement(cfg, postures)
    project = run_trial(cfg, ref, None).row
    runs = {"mujoco_default_contact": track_in_mujoco(cfg, ref, gains, solref_timeconst=mc.contact_timeconst),
            "mujoco_stiff_contact": track_in_mujoco(cfg, ref, gains, solref_timeconst=mc.stiff_contact_timeconst)}
    plan_h = ref.apex["apex_height_m"]
    hold_err = float(np.max(np.abs(np.subtract(agree["holding_torques_mujoco_Nm"],
                                               agree["holding_torques_project_Nm"]))))
    checks = {"mass_matrix": at_most(agree["mass_matrix_rel_error"], mc.max_mass_matrix_rel_error),
              "gravity": at_most(agree["gravity_rel_error"], mc.max_mass_matrix_rel_error),
              "holding_torques": at_most(hold_err, mc.max_holding_torque_error_Nm)}
    if "spring_force_error_Nm" in agree:
        checks["spring_force"] = at_most(agree["spring_force_error_Nm"], mc.max_holding_torque_error_Nm)
    d = runs["mujoco_default_contact"].summary
    h_err = abs(d["apex_height_m"] - plan_h) / plan_h if d["status"] == "apex" else None
    checks["mujoco_apex_height"] = at_most(h_err, mc.max_height_error_percent / 100)
    out = {"config": cfg.name, "agreement": agree, "checks": checks,
           "passed": all(c["passed"] for c in checks.values()),
           "plan": {**ref.apex, "takeoff_time_s": ref.t_takeoff},
           "project_tracked": {k: project[k] for k in ("failures", "status", "takeoff_time_s", "apex_height_m",
                                                       "apex_inclination_deg", "apex_toe_clearance_m",
                                                       "stop_energy_J")},
           **{k: r.summary for k, r in runs.items()},
           "contact_timeconst_s": {"mujoco_default_contact": mc.contact_timeconst or 0.02,
                                   "mujoco_stiff_contact": mc.stiff_contact_timeconst},
           "controller": {"sample_time_s": cfg.tracking.controller.sample_time, **gains.to_dict(),
                          "phase_source": cfg.tracking.controller.phase_source}}
    atomic_write_text(folder / "model.xml", mjcf(cfg.robot, solref_timeconst=mc.contact_timeconst))
    fig = _figure(plan, runs, cfg.name)
    save_figure(fig, folder / "mujoco.png")
    plt.close(fig)
    if video:
        out["video"] = _video(cfg, runs["mujoco_default_contact"], folder / "mujoco.gif")
    write_json(folder / "mujoco.json", out)
    write_config(folder, cfg)
    if progress:
        print_mujoco(out)
    return out


def _figure(plan, runs, name):
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    t = plan.grid(400, 200)
    s = plan.sample(t)
    panels = ((Q["z_G"], "CoG height [mm]", 1e3), (Q["theta1"], "hip [deg]", 180 / np.pi),
              (Q["theta2"], "knee [deg]", 180 / np.pi))
    for ax, (col, label, scale) in zip(axes, panels):
        ax.plot(t, s["q"][:, col] * scale, "k-", lw=1.3, label="plan")
        for (k, r), style in zip(runs.items(), ("C1--", "C2:")):
            ax.plot(r.t, r.q[:, col] * scale, style, lw=1.1, label=k.replace("_", " "))
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{name}: the plan tracked by eq. (26) in MuJoCo", fontsize=10)
    fig.tight_layout()
    return fig


def _video(cfg, run, path: Path) -> str:
    """Render ``run`` (the default-contact one) offscreen as a GIF; returns what happened (one line)."""
    try:
        import mujoco
        leg = MujocoLeg(cfg.robot, solref_timeconst=cfg.mujoco.contact_timeconst)
        renderer = mujoco.Renderer(leg.model, 240, 320)
    except Exception as exc:          # no OpenGL context (EGL / OSMesa / GLFW) on this machine
        msg = (f"skipped: MuJoCo's offscreen renderer is not available here ({type(exc).__name__}: "
               f"{str(exc)[:80]}; try MUJOCO_GL=egl or osmesa)")
        print(f"  video {msg}")
        return msg
    from matplotlib import animation
    frames = []
    for ti in np.arange(0.0, run.t[-1], 0.01):
        i = int(np.searchsorted(run.t, ti))
        leg.set_state(run.q[min(i, len(run.q) - 1)])
        renderer.update_scene(leg.data, camera="side")
        frames.append(renderer.render().copy())
    fig = plt.figure(figsize=(3.2, 2.4))
    im = plt.imshow(frames[0])
    plt.axis("off")
    anim = animation.FuncAnimation(fig, lambda k: im.set_data(frames[k]) or [im], frames=len(frames))
    anim.save(path, writer=animation.PillowWriter(fps=25))
    plt.close(fig)
    return f"{path.name}: {len(frames)} frames, 10 ms apart, 2.5x slower than real time"


def print_mujoco(out: dict) -> None:
    a = out["agreement"]
    hm, hp = (np.round(a[k], 4).tolist() for k in ("holding_torques_mujoco_Nm", "holding_torques_project_Nm"))
    print(f"  {out['config']}: MuJoCo against the project's model: mass matrix {a['mass_matrix_rel_error']:.1e}, "
          f"gravity {a['gravity_rel_error']:.1e} (relative), holding torques MuJoCo {hm} / ours {hp} Nm")
    p, pr = out["plan"], out["project_tracked"]

    def mm(v):
        return "-" if v is None else f"{v * 1e3:.1f}"
    print(f"  apex CoG [mm]: plan {mm(p['apex_height_m'])}, project tracked {mm(pr['apex_height_m'])}, "
          f"MuJoCo {mm(out['mujoco_default_contact']['apex_height_m'])} (its soft contact), "
          f"{mm(out['mujoco_stiff_contact']['apex_height_m'])} (stiff contact)")
    for k in ("mujoco_default_contact", "mujoco_stiff_contact"):
        s = out[k]
        print(f"  {k.replace('_', ' ')}: beta {s['apex_inclination_deg']:.1f} deg "
              f"(plan {p['apex_inclination_deg']:.1f}), "
              f"toe slides {s['stance_toe_slide_m'] * 1e3:.1f} mm and sinks {s['toe_sinking_max_m'] * 1e3:.2f} mm in "
              f"stance, joint limits absorb {s['joint_limit_energy_J'] * 1e3:.0f} mJ")
    bad = [k for k, c in out["checks"].items() if not c["passed"]]
    print("  MuJoCo checks " + ("PASSED" if not bad else "FAILED: " + ", ".join(bad)))


def run_mujoco(result_dir, out=None, force: bool = False, video: bool = False, progress: bool = True) -> dict:
    """``jumpopt mujoco``: into ``out`` (default ``result_dir/mujoco``)."""
    cfg, plan = load_plan(result_dir)
    _mujoco()                       # fail early, before any work, when mujoco is missing
    out = Path(out) if out else Path(result_dir) / "mujoco"
    res = write_result(out, force, lambda folder: mujoco_into(folder, cfg, plan, video, progress))
    if progress:
        gif = ", mujoco.gif" if video and str(res.get("video", "")).startswith("mujoco.gif") else ""
        print(f"  -> {out}/mujoco.json, model.xml, mujoco.png{gif}")
    return res
