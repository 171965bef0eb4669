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

A jump-and-land folder (``problem.task: jump_and_land``, its ``landing.csv``) is also run through its landing
(:func:`jumpopt.sim.mujoco_runner.land_in_mujoco`, with each contact): ``mujoco.json``'s ``landing`` holds MuJoCo's
touchdown, impulse over :data:`~jumpopt.sim.mujoco_runner.IMPACT_WINDOW`, peak ground force, lowest CoG, bounce,
slip and final joint rates beside the plan's, and ``mujoco_landing.png`` the landing. The stiff contact's landing
is judged on what MuJoCo can be trusted for (it lands: no bounce, the toe slips at most
``mujoco.max_landing_toe_slip_mm``, the lowest CoG within ``mujoco.max_lowest_cog_error_mm`` of the plan's); the
impulse and the peak force are reported, not judged (:data:`LANDING_NOTE`: a soft contact spreads the plan's
plastic impulse over milliseconds, so its peak is the contact model's).

A hop folder (``problem.task: hop``, its ``hop.csv``) is run as a series of ``tracking.hops`` hops from its apex
(:func:`jumpopt.sim.mujoco_runner.hop_in_mujoco`, with each contact; :func:`mujoco_hops_into`): ``mujoco.json`` holds
each run's hops (touchdown, takeoff, apex, the toe's slide), the project's own tracked series beside them
(:func:`jumpopt.sim.hopping.run_series`), the models' agreement, and the checks on the stiff contact's series (every
hop completed, every apex within ``mujoco.max_height_error_percent`` of the plan's, the toe's slide in each stance
within ``mujoco.max_landing_toe_slip_mm``); ``mujoco_hops.png`` the apexes per hop.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import atomic_write_text, save_figure, write_json
from jumpopt.app.jump_files import write_config
from jumpopt.app.landing import is_landing_folder, load_motion
from jumpopt.app.result_folder import write_result
from jumpopt.app.track import load_plan
from jumpopt.config.schema import Config
from jumpopt.robot.layout import F, Q
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Reference
from jumpopt.sim.mujoco_runner import (
    LandingPlan,
    MujocoLeg,
    MujocoMissing,
    _mujoco,
    agreement,
    land_in_mujoco,
    track_in_mujoco,
)
from jumpopt.sim.mujoco_scene import TIMESTEP, mjcf
from jumpopt.sim.trials import apex_errors, at_most, run_trial, trial_gains

__all__ = ["run_mujoco", "mujoco_into", "mujoco_available", "flight_checks", "landing_checks", "MujocoMissing"]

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

#: why the impulse and the peak force are reported, not judged
LANDING_NOTE = (
    "the plan's touchdown is a plastic impact: an impulse L in zero time (no peak force; its peak_ground_force_N "
    "is the landing stance's, after the impact). MuJoCo's soft contact is an independent model of it: the toe "
    "is stopped over about a contact time constant, the force rising to L / (that time) (~L / 1 ms under the stiff "
    "contact, hundreds of N; a spread, lower bump under the default 20 ms contact), so the peak is the contact "
    "model's, not the plan's. The impulse is compared over a window from MuJoCo's own touchdown: MuJoCo's "
    "integral of f dt over the window against the plan's L plus its stance force's integral over the same "
    "window; it holds momentum (the integral of f_z - m g over the window equals m times the CoG's change of "
    "dz_G) to the step's resolution of the contact's onset. Judged: it lands (no bounce), the toe does not slip, "
    "the lowest CoG is the plan's.")


def flight_checks(summary: dict, plan_apex: dict, mc) -> dict:
    """A MuJoCo run's ``summary`` (:func:`track_in_mujoco`) against the plan's apex (``Reference.apex``) with
    the thresholds of ``mc`` (the config's ``mujoco``): the CoG apex's relative error, beta's error at the
    apex [deg], the energy into the joint limits [J], each {"value", "threshold", "passed"} (a run that
    reached no apex fails the first two)."""
    h_err, b_err, _ = apex_errors(summary, plan_apex)
    return {"apex_height": at_most(h_err, mc.max_height_error_percent / 100),
            "apex_inclination_deg": at_most(b_err, mc.max_apex_inclination_error_deg),
            "joint_limit_energy_J": at_most(summary["joint_limit_energy_J"], mc.max_joint_limit_energy)}


def landing_checks(landing: dict, plan: dict, mc) -> dict:
    """A landing run's figures (``summary["landing"]`` of :func:`land_in_mujoco`) against the plan's
    (``summary["plan_landing"]``): it landed (touched down, no bounce), the toe's slip [m] and the lowest CoG's
    error [m] within ``mc`` (the config's ``mujoco``) ``max_landing_toe_slip`` and ``max_lowest_cog_error``, each
    {"value", "threshold", "passed"}."""
    landed = landing.get("touchdown_time_s") is not None
    low = abs(landing["lowest_cog_m"] - plan["lowest_cog_m"]) if landed else None
    return {"landed": {"value": landing["status"], "threshold": "landed", "passed": landing["status"] == "landed"},
            "toe_slip_m": at_most(landing.get("toe_slip_m"), mc.max_landing_toe_slip),
            "lowest_cog_error_m": at_most(low, mc.max_lowest_cog_error)}


def mujoco_available() -> bool:
    try:
        _mujoco()
    except MujocoMissing:
        return False
    return True


def mujoco_into(folder: Path, cfg: Config, plan, video: bool = False, progress: bool = True, motion=None) -> dict:
    """``jumpopt mujoco``'s work into ``folder``; ``motion`` (a jump-and-land folder's
    :class:`~jumpopt.jump.trajectory.MotionTrajectory`): also run through its landing (module docstring)."""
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
    landing, landing_runs = None, {}
    if motion is not None:
        prepared = LandingPlan.of(cfg, motion, gains)
        landing_runs = {k: land_in_mujoco(cfg, prepared, gains, solref_timeconst=tc)
                        for k, tc in (("mujoco_default_contact", mc.contact_timeconst),
                                      ("mujoco_stiff_contact", mc.stiff_contact_timeconst))}
        landing = _landing_section(landing_runs, prepared.figures, mc)
        checks.update({f"landing_stiff_contact_{k}": c for k, c in
                       landing_checks(landing[GATED_RUN], prepared.figures, mc).items()})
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
    if landing is not None:
        out["landing"] = landing
    atomic_write_text(folder / "model.xml", mjcf(cfg.robot, solref_timeconst=mc.contact_timeconst))
    fig = _figure(plan, runs, cfg.name)
    save_figure(fig, folder / "mujoco.png")
    plt.close(fig)
    if landing_runs:
        fig = _landing_figure(motion, landing_runs, cfg.name)
        save_figure(fig, folder / "mujoco_landing.png")
        plt.close(fig)
    if video:
        shown = landing_runs.get("mujoco_default_contact") or runs["mujoco_default_contact"]
        out["video"] = _video(cfg, shown, folder / "mujoco.gif")
    write_json(folder / "mujoco.json", out)
    write_config(folder, cfg)
    if progress:
        print_mujoco(out)
    return out


def _compared(lf: dict, plan: dict) -> dict:
    """A landing run's figures against the plan's: differences and ratios (MuJoCo - plan, MuJoCo / plan)."""
    if lf.get("touchdown_time_s") is None:
        return {}
    after = lf["peak_ground_force_after_impact_N"]
    return {"touchdown_time_difference_s": lf["touchdown_time_s"] - plan["touchdown_time_s"],
            "window_impulse_normal_ratio": lf["impulse_normal_N_s"] / plan["window_impulse_normal_N_s"],
            "impact_impulse_normal_N_s": lf["impulse_normal_N_s"] - (plan["window_impulse_normal_N_s"]
                                                                      - plan["impulse_normal_N_s"]),
            "peak_ground_force_ratio": lf["peak_ground_force_N"] / plan["peak_ground_force_N"],
            "peak_ground_force_after_impact_ratio": None if after is None else after / plan["peak_ground_force_N"],
            "lowest_cog_difference_m": lf["lowest_cog_m"] - plan["lowest_cog_m"]}


def _landing_section(runs: dict, plan: dict, mc) -> dict:
    """``mujoco.json``'s ``landing``: the plan's landing figures, each run's beside them, the default contact's
    checks (not judged) and why the impulse and the peak are not judged."""
    out = {"gated_run": GATED_RUN, "impact_window_s": plan["impact_window_s"], "note": LANDING_NOTE,
           "thresholds": {"max_toe_slip_m": mc.max_landing_toe_slip, "max_lowest_cog_error_m": mc.max_lowest_cog_error},
           "plan": plan}
    for k, r in runs.items():
        lf = r.summary["landing"]
        out[k] = {**lf, "compared_with_plan": _compared(lf, plan),
                  "jump": {n: r.summary[n] for n in ("takeoff_time_s", "apex_height_m", "apex_inclination_deg")}}
    out["default_contact_not_gating"] = landing_checks(out[REPORTED_RUN], plan, mc)
    return out


def _landing_figure(motion, runs, name):
    """The landing, plan and MuJoCo runs, each on the time from its own touchdown: CoG height, the ground's normal
    force (symlog: the soft contact's spike beside the stance) and the knee angle."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    lead = 0.02
    tp = np.linspace(motion.t_touchdown - lead, motion.t_touchdown, 30)
    tl = np.linspace(motion.t_touchdown, motion.t_end, 300)
    before, land = motion.sample(tp, "flight"), motion.sample(tl, "landing")
    styles = {"mujoco_default_contact": "C1--", "mujoco_stiff_contact": "C2-"}
    for ax, (key, label, scale) in zip(axes, (("z", "CoG height z_G [mm]", 1e3), ("f", "ground force f_z [N]", 1.0),
                                              ("knee", "knee angle θ2 [deg]", 180 / np.pi))):
        def col(q, f, key=key, scale=scale):
            return {"z": q[:, Q["z_G"]], "f": f[:, F["f_z"]], "knee": q[:, Q["theta2"]]}[key] * scale
        ax.plot((tp - motion.t_touchdown) * 1e3, col(before["q"], before["f"]), "k-", lw=1.3)
        ax.plot((tl - motion.t_touchdown) * 1e3, col(land["q"], land["f"]), "k-", lw=1.3,
                label="plan (its impulse at 0 not drawn)" if key == "f" else "plan")
        for k, r in runs.items():
            td = r.events.get("touchdown")
            if td is None:
                continue
            keep = r.t >= td - lead
            ax.plot((r.t[keep] - td) * 1e3, col(r.q[keep], r.force[keep]), styles.get(k, "C3:"), lw=1.0,
                    label=k.replace("_", " "))
        ax.axvline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel("time from touchdown [ms]")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1].set_yscale("symlog", linthresh=20.0)
    axes[1].set_ylim(bottom=-1.0)
    axes[1].legend(fontsize=7)
    fig.suptitle(f"{name}: the landing in MuJoCo (eq. 26 on the plan's landing from MuJoCo's touchdown)", fontsize=10)
    fig.tight_layout()
    return fig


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
        phase = "landing" if times[k] >= run.events.get("touchdown", np.inf) else phase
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
    if "landing" in out:
        print_landing(out["landing"], out["checks"])
    bad = [k for k, c in out["checks"].items() if not c["passed"]]
    print("  MuJoCo checks " + ("PASSED" if not bad else "FAILED: " + ", ".join(bad)))


def print_landing(la: dict, checks: dict) -> None:
    """The landing's lines of :func:`print_mujoco`: plan / stiff contact / default contact."""
    p, runs = la["plan"], [la["mujoco_stiff_contact"], la["mujoco_default_contact"]]

    def each(key, fmt, scale=1.0):
        return " / ".join("-" if r.get(key) is None else format(r[key] * scale, fmt) for r in runs)
    print(f"  landing in MuJoCo (plan / stiff contact / default contact; the impact window "
          f"{la['impact_window_s'] * 1e3:g} ms from each touchdown):")
    print(f"    touchdown [s]: {p['touchdown_time_s']:.4f} / {each('touchdown_time_s', '.4f')}")
    print(f"    ground impulse over the window, normal [N s]: {p['window_impulse_normal_N_s']:.3f} (the plastic "
          f"L_z {p['impulse_normal_N_s']:.3f} + its stance force) / {each('impulse_normal_N_s', '.3f')}; "
          f"tangential: {p['window_impulse_tangential_N_s']:.3f} (L_x {p['impulse_tangential_N_s']:.3f}) / "
          f"{each('impulse_tangential_N_s', '.3f')}")
    print(f"    momentum over the window, MuJoCo's own (integral of f_z - m g against m d(dz_G), relative): "
          f"{each('momentum_residual', '+.1%')}")
    print(f"    peak ground force [N]: {p['peak_ground_force_N']:.1f} (the landing stance's; the impact an impulse) / "
          f"{each('peak_ground_force_N', '.1f')} (the contact's spike, above the plan's post-impact force for "
          f"{each('impact_duration_s', '.1f', 1e3)} ms); past the window "
          f"{each('peak_ground_force_after_impact_N', '.1f')}")
    print(f"    lowest CoG [mm]: {p['lowest_cog_m'] * 1e3:.1f} / {each('lowest_cog_m', '.1f', 1e3)}; "
          f"toe slip [mm] {each('toe_slip_m', '.2f', 1e3)}; longest contact gap [ms] "
          f"{each('longest_contact_gap_s', '.1f', 1e3)}; final joint speed [rad/s] "
          f"{each('final_joint_speed_max_rad_per_s', '.2f')}")
    gated = {k.removeprefix("landing_stiff_contact_"): c for k, c in checks.items()
             if k.startswith("landing_stiff_contact_")}
    rep = la["default_contact_not_gating"]

    def val(c, scale):
        v = c["value"]
        return v if isinstance(v, str) or v is None else f"{v * scale:.2f}"
    print("    judged on the stiff contact (default contact beside, not judged): "
          f"landed {val(gated['landed'], 1)} ({val(rep['landed'], 1)}), toe slip {val(gated['toe_slip_m'], 1e3)} mm "
          f"(at most {la['thresholds']['max_toe_slip_m'] * 1e3:g}; {val(rep['toe_slip_m'], 1e3)}), lowest CoG error "
          f"{val(gated['lowest_cog_error_m'], 1e3)} mm (at most {la['thresholds']['max_lowest_cog_error_m'] * 1e3:g}; "
          f"{val(rep['lowest_cog_error_m'], 1e3)})")
    print("    the impulse and the peak force are reported, not judged: the plan's impact is plastic (an impulse in "
          "zero time), MuJoCo's contact spreads it over ~its time constant, so the peak is the contact model's")


def hop_series_checks(run: dict, plan_apex_height: float, mc) -> dict:
    """A MuJoCo hop series (:func:`~jumpopt.sim.mujoco_runner.hop_in_mujoco`) against the plan: every hop completed;
    every apex within ``mc.max_height_error_percent`` of the plan's; the toe's slide in each stance within
    ``mc.max_landing_toe_slip_mm`` (each stance begins as a landing), each {"value", "threshold", "passed"}."""
    n = run["hops_requested"]
    errs = [abs(h - plan_apex_height) / plan_apex_height for h in run["apex_heights_m"]]
    return {"hops_completed": {"value": f"{run['hops_completed']}/{n} ({run['status']})", "threshold": f"{n}/{n}",
                               "passed": run["status"] == "hopped" and run["hops_completed"] == n},
            "apex_height": at_most(max(errs) if len(errs) == n else None, mc.max_height_error_percent / 100),
            "toe_slide_m": at_most(run["max_toe_slide_m"], mc.max_landing_toe_slip)}


def mujoco_hops_into(folder: Path, cfg: Config, plan, impulse=None, progress: bool = True, hops=None) -> dict:
    """``jumpopt mujoco`` of a hop folder (module docstring), into ``folder``; ``hops`` (default ``tracking.hops``)."""
    from jumpopt.sim.hopping import HopReference, run_series
    from jumpopt.sim.mujoco_runner import hop_in_mujoco
    mc = cfg.mujoco
    hops = cfg.tracking.hops if hops is None else hops
    robot = robot_of(cfg.robot)
    ref = HopReference.from_plan(plan, cfg.tracking.controller.sample_time, robot, impulse=impulse)
    gains = trial_gains(cfg)
    x0 = ref.start
    agree = agreement(cfg, [robot.initial_q(cfg.initial_posture), x0[: len(Q)]])
    if progress:
        print(f"{cfg.name}: {hops} hops from the plan's {ref.plan['apex_height_m'] * 1e3:.1f} mm apex in MuJoCo "
              "(its default soft contact and the stiff one) and in the project's simulator", flush=True)
    runs = {k: hop_in_mujoco(cfg, ref, gains, hops, solref_timeconst=tc)
            for k, tc in (("mujoco_default_contact", mc.contact_timeconst),
                          ("mujoco_stiff_contact", mc.stiff_contact_timeconst))}
    project = run_series(cfg, ref, hops).row
    h_plan = ref.plan["apex_height_m"]
    checks = {"mass_matrix": at_most(agree["mass_matrix_rel_error"], mc.max_mass_matrix_rel_error),
              "gravity": at_most(agree["gravity_rel_error"], mc.max_mass_matrix_rel_error),
              **{f"stiff_contact_{k}": c for k, c in hop_series_checks(runs[GATED_RUN], h_plan, mc).items()}}
    out = {"config": cfg.name, "task": "hop", "hops": hops, "agreement": agree, "checks": checks,
           "passed": all(c["passed"] for c in checks.values()), "gated_run": GATED_RUN,
           "plan": ref.plan, **{k: {kk: v for kk, v in r.items() if kk != "trace"} for k, r in runs.items()},
           "project_tracked": {"status": project["status"], "failures": project["failures"],
                               "hops_completed": project["hops_completed"],
                               "apex_heights_m": [h["apex_height_m"] for h in project["hops"]
                                                  if h["apex_height_m"] is not None]},
           "contact_timeconst_s": {"mujoco_default_contact": mc.contact_timeconst or 0.02,
                                   "mujoco_stiff_contact": mc.stiff_contact_timeconst},
           "controller": {"sample_time_s": cfg.tracking.controller.sample_time, **gains.to_dict(),
                          "hop_leg_angle": cfg.tracking.controller.hop_leg_angle},
           "shared_by_construction": list(SHARED_BY_CONSTRUCTION), "independent": list(INDEPENDENT)}
    atomic_write_text(folder / "model.xml", mjcf(cfg.robot, solref_timeconst=mc.contact_timeconst))
    fig, ax = plt.subplots(figsize=(7, 4))
    for (k, r), c in zip(runs.items(), ("C0", "C2")):
        hs = r["apex_heights_m"]
        ax.plot(np.arange(1, len(hs) + 1), np.array(hs) * 1e3, "o-", color=c,
                label=f"MuJoCo, {k.split('_')[1]} contact ({r['hops_completed']}/{hops}, {r['status']})")
    hs = out["project_tracked"]["apex_heights_m"]
    ax.plot(np.arange(1, len(hs) + 1), np.array(hs) * 1e3, "s--", color="C3",
            label=f"project's simulator ({project['hops_completed']}/{hops})")
    ax.axhline(h_plan * 1e3, color="k", ls=":", lw=1, label=f"plan {h_plan * 1e3:.1f} mm")
    ax.set(xlabel="hop", ylabel="CoG apex height [mm]", title=f"{cfg.name}: tracked hops, MuJoCo against ours",
           xlim=(0.5, hops + 0.5))
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, folder / "mujoco_hops.png")
    plt.close(fig)
    write_json(folder / "mujoco.json", out)
    write_config(folder, cfg)
    if progress:
        for k, r in runs.items():
            print(f"  {k}: {r['hops_completed']}/{hops} hops ({r['status']}); apexes "
                  + ", ".join(f"{h * 1e3:.1f}" for h in r["apex_heights_m"]) + " mm")
        print(f"  project's simulator: {project['hops_completed']}/{hops} hops; apexes "
              + ", ".join(f"{h * 1e3:.1f}" for h in hs) + " mm")
        bad = [k for k, c in checks.items() if not c["passed"]]
        print("  mujoco hop checks: " + ("PASSED" if not bad else "FAILED: " + ", ".join(bad)))
    return out


def run_mujoco(result_dir, out=None, force: bool = False, video: bool = False, progress: bool = True,
               hops=None) -> dict:
    """``jumpopt mujoco``: into ``out`` (default ``result_dir/mujoco``); a hop folder's series of ``hops`` hops (module
    docstring)."""
    from jumpopt.app.hop import is_hop_folder, load_hop_plan
    from jumpopt.config.schema import ConfigError
    if is_hop_folder(result_dir):
        if video:
            raise ConfigError("--video: a hop folder's series is not rendered yet (run it without --video)")
        cfg, plan, impulse = load_hop_plan(result_dir)
        _mujoco()
        out = Path(out) if out else Path(result_dir) / "mujoco"
        res = write_result(out, force, lambda folder: mujoco_hops_into(folder, cfg, plan, impulse, progress, hops))
        if progress:
            print(f"  -> {out}/mujoco.json, model.xml, mujoco_hops.png")
        return res
    if hops is not None:
        raise ConfigError(f"--hops = {hops}: a hop series needs a hop folder (problem.task: hop); "
                          f"{str(result_dir)!r} holds no hop.csv")
    cfg, plan = load_plan(result_dir)
    motion = load_motion(result_dir)[1] if is_landing_folder(result_dir) else None
    _mujoco()                       # fail early, before any work, when mujoco is missing
    out = Path(out) if out else Path(result_dir) / "mujoco"
    res = write_result(out, force, lambda folder: mujoco_into(folder, cfg, plan, video, progress, motion))
    if progress:
        gif = ", mujoco.gif" if video and str(res.get("video", "")).startswith("mujoco.gif") else ""
        land = ", mujoco_landing.png" if motion is not None else ""
        print(f"  -> {out}/mujoco.json, model.xml, mujoco.png{land}{gif}")
    return res
