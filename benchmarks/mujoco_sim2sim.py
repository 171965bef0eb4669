"""Sim-to-sim: each solved jump tracked in MuJoCo against the plan and the project's own tracked jump.

    python benchmarks/mujoco_sim2sim.py results/compare/model_a results/compare/model_b --markdown docs/mujoco.md
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from jumpopt.app.mujoco import mujoco_into
from jumpopt.app.track import load_plan
from jumpopt.sim.mujoco_scene import FRICTION_TIMECONST, TIMESTEP, TOE_RADIUS

RUNS = ("mujoco_default_contact", "mujoco_stiff_contact")


def notes(cfg, r: dict) -> str:
    """What the two models are: the config's and the scene's inputs only (the results follow the table)."""
    tc = r["contact_timeconst_s"]
    model = ("The MJCF model is generated from the config (`jumpopt.sim.mujoco_scene`): the hip on a vertical slide "
             "with the body's pitch as a hinge, Table 1's links, the parallel link by joint equalities (the "
             "project's kinematics), MuJoCo's own joint limits, a toe sphere of radius "
             f"{TOE_RADIUS * 1e3:g} mm on a ground plane with μ = {cfg.robot.friction_coefficient:g} (an elliptic "
             f"cone; the friction rows' own time constant {FRICTION_TIMECONST * 1e3:g} ms), the spring as a fixed "
             "tendon with a dead band and the pretension as a generalised force each step. The controller is the "
             f"project's (eq. 26, {cfg.tracking.controller.sample_time * 1e3:g} ms, zero-order hold, full envelope), "
             f"the physics MuJoCo's ({TIMESTEP * 1e3:g} ms RK4, soft constraints).")
    contact = ("Where the two models must agree (the mass matrix and gravity forces, mapped to the project's "
               "coordinates by the Jacobian of MuJoCo's, the spring's generalised force, the holding torques) the last "
               "table gives their largest differences. Where they differ is contact: MuJoCo's is soft, and a soft "
               "contact stores energy under the push and returns it at takeoff. MuJoCo's default contact (solref "
               f"time constant {tc['mujoco_default_contact'] * 1e3:g} ms) runs beside a stiff one "
               f"({tc['mujoco_stiff_contact'] * 1e3:g} ms, `mujoco.stiff_contact_timeconst_ms`); the stiff run's "
               "apex, β and joint-limit energy are judged against the plan (the `mujoco.*` thresholds), the "
               "default's are reported. The body's spin in flight is free (the controller holds the joints, not the "
               "body angle), so small differences at takeoff show in β first. Nothing in the plan is tuned to "
               "MuJoCo. The plans are read from each folder's trajectory.csv.")
    return model + "\n\n" + contact + "\n"


def _pct(a, b) -> str:
    return "–" if a is None or b is None else f"{100 * (a / b - 1):+.1f} %"


def _deg(a, b) -> str:
    return "–" if a is None or b is None else f"{abs(a - b):.1f}°"


def reading(results: list) -> str:
    """The table in words, every number read from the runs (``results``: (config, mujoco_into's result))."""
    out = []
    for k, label in zip(RUNS, ("With its default contact", "With the stiff contact")):
        parts = []
        for cfg, r in results:
            s, p, pt = r[k], r["plan"], r["project_tracked"]
            parts.append(f"{cfg.name}: apex {_pct(s['apex_height_m'], p['apex_height_m'])} against the plan "
                         f"({_pct(s['apex_height_m'], pt['apex_height_m'])} against the project's tracked jump), "
                         f"β {_deg(s['apex_inclination_deg'], p['apex_inclination_deg'])} off the plan's, the toe "
                         f"sliding {s['stance_toe_slide_m'] * 1e3:.2f} mm and sinking "
                         f"{s['toe_sinking_max_m'] * 1e3:.2f} mm in stance, "
                         f"{s['joint_limit_energy_J'] * 1e3:.0f} mJ into the joint limits")
        out.append(f"{label}: " + "; ".join(parts) + ".")
    out.append("The project's own tracked jump: " + "; ".join(
        f"{cfg.name} apex {_pct(r['project_tracked']['apex_height_m'], r['plan']['apex_height_m'])}, β "
        f"{_deg(r['project_tracked']['apex_inclination_deg'], r['plan']['apex_inclination_deg'])} off the plan's"
        for cfg, r in results) + ".")
    out.append("`jumpopt mujoco`'s checks: " + "; ".join(
        f"{cfg.name} " + ("passed" if r["passed"] else "failed (" + ", ".join(
            n for n, c in r["checks"].items() if not c["passed"]) + ")") for cfg, r in results) + ".")
    return "\n\n".join(out)


def row(label, s, plan_h):
    def mm(v):
        return "–" if v is None else f"{v * 1e3:.1f}"
    err = "–" if s.get("apex_height_m") is None else f"{100 * (s['apex_height_m'] / plan_h - 1):+.1f} %"
    beta = "–" if s.get("apex_inclination_deg") is None else f"{s['apex_inclination_deg']:.1f}"
    slide = ("–" if "stance_toe_slide_m" not in s
             else f"{mm(s['stance_toe_slide_m'])} / {s['toe_sinking_max_m'] * 1e3:.2f}")
    lim = "–" if "joint_limit_energy_J" not in s else f"{s['joint_limit_energy_J'] * 1e3:.0f}"
    return (f"| | {label} | {mm(s['apex_height_m'])} ({err}) | {beta} | {mm(s['apex_toe_clearance_m'])} | "
            f"{slide} | {lim} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="+")
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args()
    results = []
    for d in args.results:
        cfg, plan = load_plan(d)
        with tempfile.TemporaryDirectory() as tmp:
            results.append((cfg, mujoco_into(Path(tmp), cfg, plan, progress=True)))
    tc = results[0][1]["contact_timeconst_s"]
    lines = [f"# The tracked jump in MuJoCo\n\nGenerated {time.strftime('%Y-%m-%d')} by `python benchmarks/"
             f"mujoco_sim2sim.py {' '.join(args.results)} --markdown docs/mujoco.md`. Every number below is read "
             "from that run.\n", notes(*results[0]),
             "| model | run | CoG apex [mm] (against the plan) | β at apex [deg] | toe clearance [mm] | toe slide / "
             "sinking in stance [mm] | energy into the joint limits [mJ] |", "|---|---|---|---|---|---|---|"]
    agree = []
    for cfg, r in results:
        h = r["plan"]["apex_height_m"]
        lines.append(f"| {cfg.name} | plan | {h * 1e3:.1f} | {r['plan']['apex_inclination_deg']:.1f} | "
                     f"{r['plan']['apex_toe_clearance_m'] * 1e3:.1f} | – | – |")
        pt = r["project_tracked"]
        lines.append(row("project's simulator, tracked", {**pt, "joint_limit_energy_J": pt["stop_energy_J"]}, h))
        lines.append(row(f"MuJoCo, its default contact ({tc['mujoco_default_contact'] * 1e3:g} ms)",
                         r["mujoco_default_contact"], h))
        lines.append(row(f"MuJoCo, stiff contact ({tc['mujoco_stiff_contact'] * 1e3:g} ms)",
                         r["mujoco_stiff_contact"], h))
        a = r["agreement"]
        hm = [round(x, 4) for x in a["holding_torques_mujoco_Nm"]]
        hp = [round(x, 4) for x in a["holding_torques_project_Nm"]]
        agree.append(f"| {cfg.name} | {a['mass_matrix_rel_error']:.1e} | {a['gravity_rel_error']:.1e} | "
                     f"{a.get('spring_force_error_Nm', 0.0):.1e} | {hm} / {hp} |")
    postures = results[0][1]["agreement"].get("postures")
    lines += ["", reading(results), "",
              f"Agreement (largest differences over {postures if postures else 'the checked'} postures):", "",
              "| model | mass matrix (relative) | gravity (relative) | spring force [Nm] | holding torques, MuJoCo / "
              "ours [Nm] |", "|---|---|---|---|---|", *agree,
              "", "The landing in MuJoCo (a jump-and-land folder: `jumpopt mujoco` runs the whole motion through its "
              "touchdown, with both contacts, against the plan's impulse, peak force and lowest CoG) is in "
              "[landing.md](landing.md), generated by `benchmarks/landing.py`."]
    md = "\n".join(lines) + "\n"
    print(md)
    if args.markdown:
        args.markdown.write_text(md)


if __name__ == "__main__":
    main()
