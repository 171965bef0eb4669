"""What smoothing the plan costs and buys: torque-rate weights against height, beta and torque variation.

For Model A and Model B, each setting is solved at the config's mesh: no rate cost (the max-height optimum
of the previous defaults), the rate cost in flight at several weights (one NLP), the rate cost applied in a
second stage (the flight re-solved from the max-height takeoff state, beta held within 1 deg), and the
defaults. Reported: CoG apex height, beta at the apex, each joint torque's total variation in stance and
flight, the peak torque rate and joint speed in flight.

    python benchmarks/flight_smoothing.py --markdown docs/flight-smoothing.md
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from jumpopt.check.metrics import smoothness
from jumpopt.config.schema import load_config
from jumpopt.jump.problem import JumpProblem

ROOT = Path(__file__).resolve().parents[1]
SETTINGS = [  # (label, stance weight, flight weight, lexicographic)
    ("no rate cost (max height)", 0.0, 0.0, False),
    ("flight 3e-6", 1e-7, 3e-6, False),
    ("flight 1e-5 (default)", 1e-7, 1e-5, False),
    ("flight 3e-5", 1e-7, 3e-5, False),
    ("flight 1e-4", 1e-7, 1e-4, False),
    ("flight 1e-3, second stage, beta +-1 deg", 0.0, 1e-3, True),
]


def measure(model: str, label, ws, wf, lex) -> dict:
    cfg = load_config(ROOT / "configs" / f"model_{model}.yaml")
    pr = dataclasses.replace(cfg.problem, stance_torque_rate_weight=ws, flight_torque_rate_weight=wf,
                             lexicographic_flight=lex)
    cfg = dataclasses.replace(cfg, problem=pr)
    t = time.perf_counter()
    js = JumpProblem(cfg).solve()
    sm = smoothness(js.trajectory)
    return {"model": cfg.name, "setting": label, "success": js.success, "height_mm": js.apex_height_m * 1e3,
            "beta_deg": js.inclination_deg, "tv_stance": sm["torque_total_variation_Nm"]["stance"],
            "tv_flight": sm["torque_total_variation_Nm"]["flight"],
            "rate_flight": sm["peak_torque_rate_Nm_per_s"]["flight"],
            "speed_flight": sm["peak_joint_speed_rad_per_s"]["flight"], "time_s": time.perf_counter() - t}


NARRATIVE = """The flight's controls matter to eq. (46) only through β at the apex, so the max-height optimum leaves
them nearly free and they chatter (Model B's knee torque reversed between its limits a dozen times). A
cost on the torques' rate (`problem.flight_torque_rate_weight_s_per_Nm2`, the integral of w |τ̇|²)
removes the chatter, but **it is not free in height**, against the premise that after takeoff the height
is fixed: the smooth flights land β near 0 only from a takeoff that leaves the body spinning less, so
the stance changes. Held to the same takeoff state (the second-stage rows: the flight alone re-solved
from the max-height takeoff with β within 1° of it, `problem.lexicographic_flight: true`), the height
is exactly kept but the flight cannot be smoothed much: Model B's body leaves the ground at 61 rad/s
and the leg must swing through its range to stop it before the apex. No setting measured here reaches a
5× lower flight TV on both joints, β within 2° and an unchanged height at once. The default (1e-5 in
flight, 1e-7 in stance) takes Model B's chatter out (9× / 21× lower TV) for 2.3 % of its height and
Model A's 2.4–2.7× for 0.7 %; the table is the trade-off for a user who weighs them differently.
"""


def markdown(rows: list, command: str) -> str:
    lines = [f"# Smoothing the plan: what it costs\n\nGenerated {time.strftime('%Y-%m-%d')} by `{command}` "
             "(80 + 40 Hermite-Simpson intervals, the config's guesses).\n",
             NARRATIVE,
             "Total variation (TV) is the sum of |change| of a joint torque over a fine resample of the phase "
             "(hip / knee): a chattering torque has a large one. The first row of each model is the optimum "
             "without any rate cost.\n",
             "| model | setting | height [mm] | β [deg] | TV stance [Nm] | TV flight [Nm] | flight TV ratio "
             "to no cost | peak flight torque rate [Nm/s] | peak flight joint speed [rad/s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    base = {}
    for r in rows:
        b = base.setdefault(r["model"], r)
        ratio = " / ".join(f"{x / max(y, 1e-12):.1f}×" for x, y in zip(b["tv_flight"], r["tv_flight"]))
        lines.append(f"| {r['model']} | {r['setting']} | {r['height_mm']:.1f} | {r['beta_deg']:.2f} | "
                     f"{r['tv_stance'][0]:.1f} / {r['tv_stance'][1]:.1f} | {r['tv_flight'][0]:.1f} / "
                     f"{r['tv_flight'][1]:.1f} | {ratio} | {r['rate_flight']:.0f} | {r['speed_flight']:.0f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", type=Path, help="write the table to this file")
    args = ap.parse_args()
    rows = []
    for model in ("a", "b"):
        for s in SETTINGS:
            rows.append(measure(model, *s))
            r = rows[-1]
            print(f"{r['model']:8s} {r['setting']:42s} h {r['height_mm']:6.1f} mm  beta {r['beta_deg']:6.2f}  "
                  f"TV flight {r['tv_flight'][0]:5.1f}/{r['tv_flight'][1]:5.1f}  ({r['time_s']:.0f} s)", flush=True)
    md = markdown(rows, "python benchmarks/flight_smoothing.py --markdown docs/flight-smoothing.md")
    print(md)
    if args.markdown:
        args.markdown.write_text(md)


if __name__ == "__main__":
    main()
