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

NOTES = """The MJCF model is generated from the config (`jumpopt.sim.mujoco_scene`): the hip on a vertical slide with
the body's pitch as a hinge, Table 1's links, the parallel link by joint equalities (the project's kinematics),
MuJoCo's own joint limits, a toe sphere on a ground plane with μ = 0.69, the spring as a fixed tendon with
a dead band and the pretension as a generalised force each step. The controller is the project's
(eq. 26, 2 ms, zero-order hold, full envelope), the physics MuJoCo's (0.1 ms RK4, soft constraints).

Where the two models must agree they do to round-off: the mass matrix and gravity forces (mapped to the
project's coordinates by the Jacobian of MuJoCo's), the spring's generalised force, the holding torques.
Where they differ is contact: MuJoCo's default contact is soft (solref time constant 20 ms): under the
~60 N push the toe sinks about 2 mm and creeps about 8 mm along the ground, and the contact's stored energy
comes back at takeoff: the CoG rises 1–3 % above the plan's apex, the leg leaves with a different spin
(β at the apex moves by up to 38°) and its joints meet their limits. With a stiff contact (1 ms) the toe
sinks 0.03 mm and slides 1 mm, and MuJoCo's apex lands within 0.2 % of the project's tracked one; β still
differs by 3–6°: the body's spin in flight is free (the controller holds the joints, not the body angle),
so small differences at takeoff show there first (the project's own tracked jump keeps it within 2° of
the plan). Nothing in the plan is tuned to MuJoCo. The plans are read from each folder's trajectory.csv.
"""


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
    lines = [f"# The tracked jump in MuJoCo\n\nGenerated {time.strftime('%Y-%m-%d')} by `python benchmarks/"
             f"mujoco_sim2sim.py {' '.join(args.results)} --markdown docs/mujoco.md`.\n", NOTES,
             "| model | run | CoG apex [mm] (against the plan) | β at apex [deg] | toe clearance [mm] | toe slide / "
             "sinking in stance [mm] | energy into the joint limits [mJ] |", "|---|---|---|---|---|---|---|"]
    agree = []
    for d in args.results:
        cfg, plan = load_plan(d)
        with tempfile.TemporaryDirectory() as tmp:
            r = mujoco_into(Path(tmp), cfg, plan, progress=True)
        h = r["plan"]["apex_height_m"]
        lines.append(f"| {cfg.name} | plan | {h * 1e3:.1f} | {r['plan']['apex_inclination_deg']:.1f} | "
                     f"{r['plan']['apex_toe_clearance_m'] * 1e3:.1f} | – | – |")
        pt = r["project_tracked"]
        lines.append(row("project's simulator, tracked", {**pt, "joint_limit_energy_J": pt["stop_energy_J"]}, h))
        lines.append(row("MuJoCo, its default contact (20 ms)", r["mujoco_default_contact"], h))
        lines.append(row("MuJoCo, stiff contact (1 ms)", r["mujoco_stiff_contact"], h))
        a = r["agreement"]
        hm = [round(x, 4) for x in a["holding_torques_mujoco_Nm"]]
        hp = [round(x, 4) for x in a["holding_torques_project_Nm"]]
        agree.append(f"| {cfg.name} | {a['mass_matrix_rel_error']:.1e} | {a['gravity_rel_error']:.1e} | "
                     f"{a.get('spring_force_error_Nm', 0.0):.1e} | {hm} / {hp} |")
    lines += ["", "Agreement (largest differences over four postures):", "",
              "| model | mass matrix (relative) | gravity (relative) | spring force [Nm] | holding torques, MuJoCo / "
              "ours [Nm] |", "|---|---|---|---|---|", *agree]
    md = "\n".join(lines) + "\n"
    print(md)
    if args.markdown:
        args.markdown.write_text(md)


if __name__ == "__main__":
    main()
