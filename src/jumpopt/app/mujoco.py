"""``jumpopt mujoco``: a solved jump tracked in MuJoCo, against the plan and the project's own tracked jump.

Reads a result folder of ``jumpopt solve`` (its resolved config and trajectory.csv), writes into a fresh
folder: ``mujoco.json`` (the agreement checks of the two models, and plan / project-tracked / MuJoCo
tracked side by side: CoG apex, beta, toe clearance, takeoff, the toe's slide and sinking in stance,
the joint limits' activity; with MuJoCo's own soft contact and with a stiff one), ``model.xml`` (the
generated MJCF), ``mujoco.png`` and, with ``--video``, ``mujoco.gif`` rendered offscreen (skipped with a
message where the machine has no OpenGL). Exit status: 0 when every check passes, 3 otherwise.

The checks: the models' agreement (mass matrix, gravity, spring, holding torques) and the stiff-contact run's
flight against the plan (CoG apex, beta at the apex, energy into the joint limits; thresholds in
``mujoco``), the default soft contact's numbers reported beside them, not judged. ``mujoco.json`` lists
what MuJoCo shares with the project's model by construction (:data:`SHARED_BY_CONSTRUCTION`: an agreement
there is no evidence) and what it computes on its own (:data:`INDEPENDENT`: what "MuJoCo agrees" claims).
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
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Reference
from jumpopt.sim.mujoco_runner import MujocoLeg, MujocoMissing, _mujoco, agreement, track_in_mujoco
from jumpopt.sim.mujoco_scene import TIMESTEP, mjcf
from jumpopt.sim.trials import apex_errors, at_most, run_trial, trial_gains

__all__ = ["run_mujoco", "mujoco_into", "mujoco_available", "flight_checks", "MujocoMissing"]

GATED_RUN = "mujoco_stiff_contact"          #: the run whose flight the checks judge (near the plan's rigid ground)
REPORTED_RUN = "mujoco_default_contact"     #: MuJoCo's own soft contact: its numbers beside, not judged

#: what the MuJoCo run takes from the project's own model: an agreement there holds by construction
SHARED_BY_CONSTRUCTION = (
    "the parameters (masses, inertias, lengths, CoG offsets, ranges, spring): the same config",
    "the parallel link's kinematics: joint equalities foot = knee and rl = knee, not a loop closure",
    "the spring's pretension (eq. 3): a generalised force from the project's pretension_force, each step",
    "the controller: eq. (26), its gains, reference, phase source and the motor envelope (saturate)",
)
#: what MuJoCo computes on its own: all that "MuJoCo agrees" can claim
INDEPENDENT = (
    "the contact: MuJoCo's soft contact and elliptic friction cone on a 0.2 mm toe sphere (ours: a pinned toe)",
    f"the integration: MuJoCo's RK4 at {TIMESTEP * 1e3:g} ms (ours: the event-driven simulator)",
    "the joint limits: MuJoCo's soft constraints (ours: the exact stops)",
    "the mass matrix and gravity forces: MuJoCo's from its bodies, mapped to the project's coordinates",
    "the spring's elastic force: MuJoCo's fixed tendon with its dead band (its length, eq. 1, is ours)",
)


def flight_checks(summary: dict, plan_apex: dict, mc) -> dict:
    """A MuJoCo run's ``summary`` (:func:`track_in_mujoco`) against the plan's apex (``Reference.apex``) with
    the thresholds of ``mc`` (the config's ``mujoco``): the CoG apex's relative error, beta's error at the
    apex [deg], the energy into the joint limits [J], each {"value", "threshold", "passed"} (a run that
    reached no apex fails the first two)."""
    h_err, b_err, _ = apex_errors(summary, plan_apex)
    return {"apex_height": at_most(h_err, mc.max_height_error_percent / 100),
            "apex_inclination_deg": at_most(b_err, mc.max_apex_inclination_error_deg),
            "joint_limit_energy_J": at_most(summary["joint_limit_energy_J"], mc.max_joint_limit_energy)}


def mujoco_available() -> bool:
    try:
        _mujoco()
    except MujocoMissing:
        return False
    return True


def mujoco_into(folder: Path, cfg: Config, plan, video: bool = False, progress: bool = True) -> dict:
    mc = cfg.mujoco
    robot = robot_of(cfg.robot)
    ref = Reference.from_trajectory(plan, cfg.tracking.controller.sample_time, robot)
    gains = trial_gains(cfg)
    q0 = robot.initial_q(cfg.initial_posture)
    postures = [q0, robot.posture_q(0.5, -0.8, 1.9), robot.posture_q(-0.3, 1.2, 0.8)]
    postures[1][Q.cog] += [0.1, 0.4]
    agree = agreement(cfg, postures)
    project = run_trial(cfg, ref, None).row
    runs = {"mujoco_default_contact": track_in_mujoco(cfg, ref, gains, solref_timeconst=mc.contact_timeconst),
            "mujoco_stiff_contact": track_in_mujoco(cfg, ref, gains, solref_timeconst=mc.stiff_contact_timeconst)}
    hold_err = float(np.max(np.abs(np.subtract(agree["holding_torques_mujoco_Nm"],
                                               agree["holding_torques_project_Nm"]))))
    checks = {"mass_matrix": at_most(agree["mass_matrix_rel_error"], mc.max_mass_matrix_rel_error),
              "gravity": at_most(agree["gravity_rel_error"], mc.max_mass_matrix_rel_error),
              "holding_torques": at_most(hold_err, mc.max_holding_torque_error_Nm)}
    if "spring_force_error_Nm" in agree:
        checks["spring_force"] = at_most(agree["spring_force_error_Nm"], mc.max_holding_torque_error_Nm)
    checks.update({f"stiff_contact_{k}": c for k, c in flight_checks(runs[GATED_RUN].summary, ref.apex, mc).items()})
    out = {"config": cfg.name, "agreement": agree, "checks": checks,
           "passed": all(c["passed"] for c in checks.values()), "gated_run": GATED_RUN,
           "default_contact_not_gating": flight_checks(runs[REPORTED_RUN].summary, ref.apex, mc),
           "shared_by_construction": list(SHARED_BY_CONSTRUCTION), "independent": list(INDEPENDENT),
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
    panels = ((Q["z_G"], "CoG height z_G [mm]", 1e3), (Q["theta1"], "hip angle θ1 [deg]", 180 / np.pi),
              (Q["theta2"], "knee angle θ2 [deg]", 180 / np.pi))
    styles = ("C1--", "C2:")
    for ax, (col, label, scale) in zip(axes, panels):
        ax.plot(t, s["q"][:, col] * scale, "k-", lw=1.3, label="plan")
        for (k, r), style in zip(runs.items(), styles):
            ax.plot(r.t, r.q[:, col] * scale, style, lw=1.1, label=k.replace("_", " "))
        ax.axvline(plan.t_takeoff, color="0.6", lw=0.8, label="planned takeoff")
        for (k, r), style in zip(runs.items(), styles):
            if r.events.get("takeoff") is not None:
                ax.axvline(r.events["takeoff"], color=style[:2], lw=0.8, ls=(0, (1, 3)),
                           label=f"takeoff, {k.replace('mujoco_', '').replace('_', ' ')}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{name}: the plan tracked by eq. (26) in MuJoCo", fontsize=10)
    fig.tight_layout()
    return fig


#: the GIF's render size [px] (portrait: the leg jumps vertically) and its frame spacing [s] of the run
VIDEO_WIDTH, VIDEO_HEIGHT, VIDEO_STEP = 480, 640, 0.01
VIDEO_FPS = 25


def _camera(mujoco, model, geom_points: np.ndarray, aspect: float):
    """A free camera from the side (-y, looking along +y, slightly down) whose view holds every point of
    ``geom_points`` (n, 3) with a margin: the whole jump, ground to apex, fills the frame."""
    lo, hi = geom_points.min(axis=0), geom_points.max(axis=0)
    half_z = 0.5 * (hi[2] - lo[2]) + 0.04            # margin: the geoms' radii and some air
    half_x = 0.5 * (hi[0] - lo[0]) + 0.04
    tan = np.tan(np.deg2rad(model.vis.global_.fovy) / 2)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = 0.5 * (lo + hi)
    cam.distance = 1.1 * max(half_z / tan, half_x / (tan * aspect))
    cam.azimuth, cam.elevation = 90.0, -8.0
    return cam


def _video(cfg, run, path: Path) -> str:
    """Render ``run`` (the default-contact one) offscreen as a GIF, framed on the leg's whole jump;
    returns what happened (one line)."""
    try:
        import mujoco
        leg = MujocoLeg(cfg.robot, solref_timeconst=cfg.mujoco.contact_timeconst)
        g = leg.model.vis.global_                      # the offscreen buffer must hold the frame
        g.offwidth, g.offheight = max(g.offwidth, VIDEO_WIDTH), max(g.offheight, VIDEO_HEIGHT)
        renderer = mujoco.Renderer(leg.model, VIDEO_HEIGHT, VIDEO_WIDTH)
    except Exception as exc:          # no OpenGL context (EGL / OSMesa / GLFW) on this machine
        msg = (f"skipped: MuJoCo's offscreen renderer is not available here ({type(exc).__name__}: "
               f"{str(exc)[:80]}; try MUJOCO_GL=egl or osmesa)")
        print(f"  video {msg}")
        return msg
    from matplotlib import animation
    times = np.arange(0.0, run.t[-1], VIDEO_STEP)
    idx = [min(int(np.searchsorted(run.t, ti)), len(run.q) - 1) for ti in times]
    shown = np.array([i for i in range(leg.model.ngeom) if i != leg.ground_geom])
    points = []
    for i in idx:                                     # the geoms' extent over the run frames the camera
        leg.set_state(run.q[i])
        points.append(leg.data.geom_xpos[shown].copy())
    cam = _camera(mujoco, leg.model, np.concatenate(points), VIDEO_WIDTH / VIDEO_HEIGHT)
    frames = []
    try:
        for i in idx:
            leg.set_state(run.q[i])
            renderer.update_scene(leg.data, camera=cam)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    slow = 1.0 / (VIDEO_STEP * VIDEO_FPS)
    head = 36                                          # [px] above the image: the caption
    dpi = 100
    fig = plt.figure(figsize=(VIDEO_WIDTH / dpi, (VIDEO_HEIGHT + head) / dpi), dpi=dpi)
    ax = fig.add_axes((0, 0, 1, VIDEO_HEIGHT / (VIDEO_HEIGHT + head)))
    ax.set_axis_off()
    im = ax.imshow(frames[0])
    caption = fig.text(0.5, 1 - 0.5 * head / (VIDEO_HEIGHT + head), "", ha="center", va="center", fontsize=9)

    def draw(k):
        im.set_data(frames[k])
        phase = "stance" if run.contact[idx[k]] and times[k] <= run.events.get("takeoff", np.inf) else "flight"
        caption.set_text(f"{cfg.name} in MuJoCo (its default contact): t = {times[k]:.2f} s, {phase}\n"
                         f"(played {slow:g}x slower than real time)")
        return [im, caption]
    anim = animation.FuncAnimation(fig, draw, frames=len(frames))
    anim.save(path, writer=animation.PillowWriter(fps=VIDEO_FPS), dpi=dpi)
    plt.close(fig)
    return (f"{path.name}: {len(frames)} frames of {VIDEO_WIDTH}x{VIDEO_HEIGHT} px, {VIDEO_STEP * 1e3:g} ms apart, "
            f"{slow:g}x slower than real time")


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
    gated = {k.removeprefix("stiff_contact_"): c for k, c in out["checks"].items() if k.startswith("stiff_contact_")}
    reported = out["default_contact_not_gating"]

    def num(c, scale, fmt):
        return "-" if c["value"] is None else format(c["value"] * scale, fmt)
    print("  judged on the stiff contact (the default contact beside, not judged): " + ", ".join(
        f"{label} {num(gated[k], sc, fmt)} {unit} (at most {gated[k]['threshold'] * sc:g}; default contact "
        f"{num(reported[k], sc, fmt)} {unit})"
        for k, label, sc, fmt, unit in (("apex_height", "apex error", 100, ".2f", "%"),
                                        ("apex_inclination_deg", "beta error", 1, ".1f", "deg"),
                                        ("joint_limit_energy_J", "joint-limit energy", 1e3, ".1f", "mJ"))))
    print("  shared with the project's model by construction (no evidence): "
          + "; ".join(x.split(":")[0] for x in out["shared_by_construction"]))
    print("  independent (what 'MuJoCo agrees' claims): " + "; ".join(x.split(":")[0] for x in out["independent"]))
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
