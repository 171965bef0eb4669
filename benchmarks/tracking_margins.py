"""Will the robot do it? The plan tracked by eq. (26) under model mismatch, against the plan's margins.

For Model A and Model B, each variant of the plan is solved (80 + 40 Hermite-Simpson), tracked on the
nominal robot and on N mismatched robots (``tracking.mismatch`` defaults, seed 0), and tabulated: plan
height, tracked nominal height and outcome, success rate and the failure kinds. The variants vary the
margins the failures point at: the joint-range margin (a takeoff that rides the knee's range at
full speed hits the stop when the takeoff comes a fraction of a control period late), the toe-force
margin (the free-fall squat at 1 N lifts off under mismatch) and a bound on the joint speeds at the apex
(the leg may swing into a stop right after it), and the friction cone's margin (the robot's mu may be
20 % lower than the model's).

    python benchmarks/tracking_margins.py --trials 100 --markdown docs/tracking.md
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from jumpopt.app.track import TRIAL_COLUMNS
from jumpopt.check.tracking import track_plan
from jumpopt.config.schema import DEG, load_config
from jumpopt.jump.problem import JumpProblem
from tracking_sensitivity import markdown as sensitivity_markdown
from tracking_sensitivity import sensitivity_rows

ROOT = Path(__file__).resolve().parents[1]
#: (label, joint_limit_margin_deg, min_normal_force_N, apex_joint_speed_max_rad_per_s, friction_safety_factor)
VARIANTS = [
    ("defaults: 3°, 1 N, apex free, 0.9 μ", 3.0, 1.0, None, 0.9),
    ("toe force 10 N", 3.0, 10.0, None, 0.9),
    ("10 N, joint margin 6°", 6.0, 10.0, None, 0.9),
    ("10 N, 6°, apex speed 2 rad/s", 6.0, 10.0, 2.0, 0.9),
    ("10 N, 6°, 2 rad/s, cone 0.75 μ", 6.0, 10.0, 2.0, 0.75),
    ("configs/model_*_robust.yaml", "robust", None, None, None),
]


def run(model: str, label, margin_deg, fz, apex_speed, cone, trials: int, workers: int) -> dict:
    if margin_deg == "robust":
        cfg = load_config(ROOT / "configs" / f"model_{model}_robust.yaml")
    else:
        cfg = load_config(ROOT / "configs" / f"model_{model}.yaml")
        pr = dataclasses.replace(cfg.problem, joint_limit_margin=margin_deg * DEG, min_normal_force=fz,
                                 apex_joint_speed_max=apex_speed, friction_safety_factor=cone)
        cfg = dataclasses.replace(cfg, problem=pr)
    js = JumpProblem(cfg).solve()
    res = track_plan(cfg, js.trajectory, trials=trials, workers=workers, progress=False)
    n, t = res["nominal"], res["trials"]
    return {"model": cfg.name, "variant": label, "plan_mm": js.apex_height_m * 1e3,
            "nominal_mm": None if n["apex_height_m"] is None else n["apex_height_m"] * 1e3,
            "nominal": n["failures"] or "success", "nominal_passed": n["passed"],
            "nominal_stop_mJ": n["stop_energy_J"] * 1e3, "rate": t["success_rate"], "trials": t["finished"],
            "failures": t["failures"], "heights": t["apex_height_m"], "rows": res["_rows"]}


NARRATIVE = """A trial succeeds when the robot reaches an apex with none of the failure kinds of `jumpopt.sim.trials`:
*slip* (|f_x| > μ f_z while f_z ≥ 5 N), *early liftoff* (the toe leaves more than 10 ms before the plan's
takeoff, or while the CoG descends), *fall* (the toe touches down before the apex or clears the ground by
less than 10 mm; an early liftoff is always followed by one), *stop impact* (the joint stops of eq. (31)
absorb more than 50 mJ). The mismatch draws each link's mass, inertia (±10 %) and CoG offsets (±2 mm), the
spring's stiffness and pretension (±10 %), μ in [0.8, 1] × 0.69, the torque constant and the supply
voltage (±5 %), the initial hip and knee angles (±1°), guide friction (0–2 N Coulomb, 0–1 N s/m viscous)
and the wiring's mass on the body (0–50 g).

What the table says:

- **On the nominal robot the default plans are executable**: the tracked apex comes within 0.6 % of the
  plan (the open-loop replay's own gap, the mesh's discretisation error), β within 2° and the toe
  clearance within 3 %, with no energy into the stops. That needed three things in the controller and the
  plan, each measured while building it: the feed-forward held over a period is the plan's mean torque
  over it (a sample-and-hold of the last millisecond of stance, ~250 W, put the apex 4 % above the plan);
  the controller switches to the flight's plan at the plan's takeoff (switching on contact reverses the
  knee up to a period late, 3–7° past the plan, into its stop); and a light stance torque-rate cost (the
  hip torque's 4 ms swings became force steps out of the friction cone under the hold: the nominal robot
  slipped).
- **The default plans are fragile on a real robot** (25–30 % success). Their free-fall squat rides the
  1 N toe-force margin: under mismatch (heavier links, guide friction, ±1° posture) the toe lifts off in
  the first 70 ms in 56–59 % of the trials. A 10 N margin removes every early liftoff (74–76 %).
- **What remains** is the takeoff at the knee's range: the plan extends the knee at ~60 rad/s to 3° inside
  its stop and reverses it at takeoff; a takeoff a fraction of the 2 ms period off runs into the stop
  (stop impacts; a 6° margin removes most, Model A needs 8°), and Model B's push rides the friction cone
  at 0.9 μ while the robot's μ may be 20 % lower (slips, 16–19 %; a 0.75 μ cone removes them). The bound
  on the apex joint speeds changes little here.
- **The price**: the robust configs cost 6–10 % of height (see the last rows); the mismatched robots'
  apex heights fall a further 10–15 % (median); `benchmarks/tracking_sensitivity.py` attributes that
  to the drawn factors (below). The paper's experiment fell 6–7 % short of its simulation (Table 4: 550
  and 419 mm against 584 and 450).

`configs/model_a_robust.yaml` and `configs/model_b_robust.yaml` are the last variant.
"""


def markdown(rows: list, command: str, trials: int) -> str:
    lines = [f"# Tracking the plan under model mismatch\n\nGenerated {time.strftime('%Y-%m-%d')} by `{command}`: "
             f"each plan tracked by eq. (26) (2 ms, zero-order hold, full motor envelope, gains from a 25 Hz "
             f"bandwidth) on the nominal robot and on {trials} mismatched robots (the `tracking.mismatch` "
             "defaults, seed 0).\n",
             NARRATIVE,
             "| model | plan variant | plan height [mm] | tracked, nominal robot [mm] (outcome, stops mJ) | "
             "success under mismatch | failures | apex height under mismatch, median (5–95 %) [mm] |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        nom = "–" if r["nominal_mm"] is None else f"{r['nominal_mm']:.1f}"
        kinds = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in r["failures"].items() if v) or "none"
        h = r["heights"]
        hs = "–" if not h else f"{h['median'] * 1e3:.0f} ({h['q05'] * 1e3:.0f}–{h['q95'] * 1e3:.0f})"
        lines.append(f"| {r['model']} | {r['variant']} | {r['plan_mm']:.1f} | {nom} ({r['nominal']}, "
                     f"{r['nominal_stop_mJ']:.1f}) | {100 * r['rate']:.0f} % of {r['trials']} | {kinds} | {hs} |")
    for r in rows:
        if r["variant"].startswith("configs/") and r["trials"]:
            lines.append("\n" + sensitivity_markdown(*sensitivity_rows(r["rows"], TRIAL_COLUMNS),
                                                     title=f"What costs height under mismatch, {r['model']}"))
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--markdown", type=Path, help="write the table to this file")
    args = ap.parse_args()
    rows = []
    for model in ("a", "b"):
        for v in VARIANTS:
            rows.append(run(model, *v, trials=args.trials, workers=args.workers))
            r = rows[-1]
            print(f"{r['model']} | {r['variant']}: plan {r['plan_mm']:.1f} mm, nominal {r['nominal']}, "
                  f"success {100 * r['rate']:.0f} %", flush=True)
    md = markdown(rows, f"python benchmarks/tracking_margins.py --trials {args.trials} --markdown docs/tracking.md",
                  args.trials)
    print(md)
    if args.markdown:
        args.markdown.write_text(md)


if __name__ == "__main__":
    main()
