"""docs/hop-tracking.md: a periodic hop tracked hop after hop (issue 32), Model A and Model B.

    python benchmarks/hop_tracking.py --markdown docs/hop-tracking.md --figures docs/figures

Per model (configs/model_a_hop.yaml, configs/model_b_hop.yaml, full mesh, their apex height and cost) the periodic
hop is solved and verified into a result folder (``jumpopt solve``'s code), then tracked by ``jumpopt track``'s code
(:func:`jumpopt.app.hop.run_track_hops`, read back from the folder's ``hop.csv``): ``tracking.hops`` hops from the
plan's apex on the nominal robot and the orbit's stability there (the touchdown-to-touchdown map's Floquet multipliers,
:func:`jumpopt.sim.hopping.touchdown_map`), once with each value of ``tracking.controller.hop_leg_angle`` (in flight the
hip on the thigh's angle to the vertical, or on its angle to the body: eq. 26 as it stands); and with the default
(``world``) the series on ``--trials`` mismatched robots (the bands of ``tracking.mismatch``, seed
``tracking.seed``), and in MuJoCo (``jumpopt mujoco``'s code: :func:`jumpopt.app.mujoco.run_mujoco`, its default soft
contact and the stiff one). Every number below is computed by this script.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

from jumpopt import load_config  # noqa: E402
from jumpopt.app.hop import run_track_hops, solve_hop_into  # noqa: E402
from jumpopt.app.jump_files import write_config  # noqa: E402
from jumpopt.app.mujoco import mujoco_available, run_mujoco  # noqa: E402
from jumpopt.sim.hopping import HOP_FAILURES, LEG_ANGLES  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"Model A": ROOT / "configs" / "model_a_hop.yaml", "Model B": ROOT / "configs" / "model_b_hop.yaml"}
#: mismatched robots per model (a series of 10 hops costs a few seconds per robot; the rate's standard error at 30
#: robots is at most 9 points)
TRIALS = 30
LEG_TEXT = {"world": "the thigh's angle to the vertical (phi + theta1)", "body": "its angle to the body (theta1)"}


def with_leg_angle(cfg, leg):
    c = cfg.tracking
    return dataclasses.replace(cfg, tracking=dataclasses.replace(
        c, controller=dataclasses.replace(c.controller, hop_leg_angle=leg)))


def mm(v, fmt="{:.1f}"):
    return "–" if v is None else fmt.format(1e3 * v)


def drift_text(res: dict) -> str:
    """The drift's cause, in words read from the numbers: each model's multipliers under both controllers."""
    parts = []
    for (name, leg), r in res.items():
        dom = r["stability"].get("dominant")
        if not dom:
            continue
        lead = sorted(dom["vector"].items(), key=lambda kv: -abs(kv[1]))[:2]
        parts.append(f"{name}, hip on {LEG_TEXT[leg]}: multiplier {dom['eigenvalue'][0]:+.2f} along "
                     + " and ".join(f"{k} ({v:+.2f})" for k, v in lead))
    text = "; ".join(parts) + "."
    doms = {k: r["stability"]["dominant"] for k, r in res.items() if r["stability"].get("dominant")}
    if any(abs(complex(*d["eigenvalue"])) > 1 for d in doms.values()):
        text += (" A multiplier above 1 in magnitude means the orbit is unstable under that controller: an error at "
                 "one touchdown returns larger at the next (flipping sign when the multiplier is negative), and a "
                 "series lasts only as long as its errors stay small.")
    tops = {frozenset(k for k, _ in sorted(d["vector"].items(), key=lambda kv: -abs(kv[1]))[:2]) for d in doms.values()}
    if tops == {frozenset({"dphi", "dtheta1"})}:
        text += (" In every case the dominant direction is the body's rate against the hip's: the body angle phi "
                 "is not actuated and free in flight.")
    for name in {n for n, _ in doms}:
        w, b = doms.get((name, "world")), doms.get((name, "body"))
        if w and b:
            rw, rb = abs(complex(*w["eigenvalue"])), abs(complex(*b["eigenvalue"]))
            verdict = ("slows that growth" if 1 < rw < rb else "makes the orbit stable" if rw < 1 <= rb else
                       "does not slow it" if rw >= rb else "keeps it stable")
            text += f" {name}: the hip on the thigh's angle to the vertical {verdict} (|{rw:.2f}| against |{rb:.2f}|)."
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", type=Path, required=True)
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--trials", type=int, default=TRIALS, help=f"mismatched robots per model (default {TRIALS})")
    a = ap.parse_args()
    a.figures.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    work = Path(tempfile.mkdtemp(prefix="hop_tracking_"))
    res, plans, mj = {}, {}, {}
    try:
        for name, path in CONFIGS.items():
            cfg = load_config(path)
            folder = work / name[-1].lower()
            folder.mkdir()
            print(f"{name}: the periodic hop", flush=True)
            summary, sol, _, ver = solve_hop_into(folder, cfg, progress=False)
            plans[name] = {"summary": summary, "cfg": cfg}
            if sol is None or not sol.success:
                print(f"  {name}: no hop ({summary['status']})", flush=True)
                continue
            print(f"  verified: {summary['verified']}", flush=True)
            for leg in LEG_ANGLES:
                write_config(folder, with_leg_angle(cfg, leg))      # the folder's config is the one track reads
                out = work / f"{name[-1].lower()}_{leg}"
                t = time.perf_counter()
                r = run_track_hops(folder, out, progress=True, trials=a.trials if leg == "world" else 0)
                r["wall_s"] = time.perf_counter() - t
                res[(name, leg)] = r
                if leg == "world":
                    shutil.copy(out / "hops.png", a.figures / f"hop_tracking_{name[-1].lower()}.png")
            write_config(folder, cfg)
            if mujoco_available():
                mj[name] = run_mujoco(folder, work / f"{name[-1].lower()}_mujoco", progress=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    wall = time.perf_counter() - t0

    L = ["# Hopping on a robot: a periodic hop tracked hop after hop", "",
         "_Generated by `python benchmarks/hop_tracking.py --markdown docs/hop-tracking.md --figures docs/figures` "
         f"({wall / 60:.0f} min, one machine); every number is computed by the script._", "",
         "Each model's periodic hop (`configs/model_{a,b}_hop.yaml`, full mesh: the least positive work per hop at "
         "the config's apex) is solved and verified, then run by `jumpopt track RESULT_DIR` (a hop folder): the "
         "tracking controller of eq. (26) from the plan's apex, hop after hop, the plan's stance from each touchdown "
         "and its flight from each takeoff on clocks the contact starts (the contact a switch that interrupts the "
         "control loop; see `jumpopt.sim.hopping`). In flight the hip tracks either "
         f"{LEG_TEXT['world']} (`tracking.controller.hop_leg_angle: world`, the default) or {LEG_TEXT['body']} "
         "(`body`: eq. (26) as it stands). The body angle phi is not actuated: in stance it follows from the joints "
         "(the toe pinned, the hip on the guide), in flight it is free.", ""]
    for name, p in plans.items():
        s = p["summary"]
        h = s.get("hop") or {}
        cfg = p["cfg"]
        L.append(f"**{name}'s plan**: apex {mm(h.get('apex_height_m'))} mm, period "
                 f"{h.get('period_s', float('nan')):.3f} s, objective {h.get('objective')}, verified: "
                 f"{s.get('verified')}; tracked: {cfg.tracking.hops} hops (`tracking.hops`), "
                 f"{a.trials} mismatched robots with the hip on the thigh's angle to the vertical (seed "
                 f"{cfg.tracking.seed}, the bands of `tracking.mismatch`, as docs/tracking.md's).")
    L += ["", "## The nominal robot, hop after hop", "",
          "| model | hip in flight on | hops completed | apex per hop [mm] | largest apex error [mm] | "
          "nominal checks | largest Floquet multiplier | along |",
          "|---|---|---|---|---|---|---|---|"]
    for (name, leg), r in res.items():
        n = r["nominal"]
        hs = ", ".join(mm(x["apex_height_m"]) for x in n["hops"] if x["apex_height_m"] is not None) or "–"
        bad = [k for k, c in n["checks"].items() if not c["passed"]]
        st = r["stability"]
        dom = st.get("dominant") or {}
        lead = sorted((dom.get("vector") or {}).items(), key=lambda kv: -abs(kv[1]))[:2]
        ev = dom.get("eigenvalue")
        ev_text = "–" if ev is None else (f"{ev[0]:+.2f}" + (f" {ev[1]:+.2f}i" if abs(ev[1]) > 1e-9 else ""))
        L.append(f"| {name} | {leg} | {n['hops_completed']}/{r['hops']}"
                 + (f" ({n['failures']})" if n["failures"] else "") + f" | {hs} | "
                 f"{mm(n['apex_drift']['max_abs_error_m'])} | {'passed' if not bad else 'failed: ' + ', '.join(bad)} | "
                 f"{ev_text} | {', '.join(f'{k} {v:+.2f}' for k, v in lead) or '–'} |")
    L += ["", "The multiplier is the largest eigenvalue of the touchdown-to-touchdown map's Jacobian on the "
          "touchdown section (the state just before the impact: phi, the joint angles, dz_G and the three angular "
          "rates; the toe at the ground, the hip on its guide), by central differences of one tracked hop from the "
          "plan's touchdown state moved by each coordinate's step both ways. The controller's clocks restart at each "
          "touchdown, so the section holds the loop's whole state but the phase of the 2 ms tick grid, which each hop "
          "meets anew: a small forcing the map leaves out. Below 1 in magnitude an error shrinks hop by hop (the orbit "
          "is stable); above 1 it grows along the dominant eigenvector (its two largest components listed, the "
          "largest 1), alternating in sign when the multiplier is negative. The nominal checks: every hop completed, "
          "every apex within `tracking.max_height_error_percent` of the plan's, every touchdown impulse within "
          "`tracking.max_impulse_error_percent` of the plan's (per the touchdown momentum), the joint stops' energy "
          "within `tracking.max_stop_energy_mJ` per hop.", "",
          "**Why the apexes drift.** " + drift_text(res), "",
          "## Mismatched robots", "",
          "| model | hip in flight on | all hops completed | still hopping after hop 1, 2, 3, 5, 10 | "
          "median apex of hop 1 [mm] | failures (robots) | wall time |", "|---|---|---|---|---|---|---|"]
    for (name, leg), r in res.items():
        t = r["trials"]
        if not t["requested"]:
            continue
        alive = t.get("still_hopping_after_hop") or []
        pick = [alive[k - 1] for k in (1, 2, 3, 5, 10) if k <= len(alive)]
        first = (t.get("apex_per_hop") or [{}])[0].get("median_apex_m")
        fails = ", ".join(f"{k} {t['failure_counts'][k]}" for k in HOP_FAILURES if t["failure_counts"].get(k))
        rate = t.get("success_rate")
        L.append(f"| {name} | {leg} | {'–' if rate is None else f'{100 * rate:.0f} %'} of {t['finished']} | "
                 + " / ".join(f"{100 * v:.0f} %" for v in pick) + f" | {mm(first)} | {fails or 'none'} | "
                 f"{r['wall_s']:.0f} s |")
    if mj:
        L += ["", "## In MuJoCo", "",
              "The same plan and controller (hip on the thigh's angle to the vertical) on MuJoCo's physics: its soft "
              "contact, its joint limits, RK4 at 0.1 ms (`jumpopt mujoco RESULT_DIR`); the checks judge the stiff "
              "contact's series.", "",
              "| model | contact | hops completed | apex per hop [mm] | largest toe slide in a stance [mm] | "
              "checks |", "|---|---|---|---|---|---|"]
        for name, m in mj.items():
            bad = [k for k, c in m["checks"].items() if not c["passed"]]
            for key in ("mujoco_default_contact", "mujoco_stiff_contact"):
                r = m[key]
                L.append(f"| {name} | {key.split('_')[1]} | {r['hops_completed']}/{m['hops']} ({r['status']}) | "
                         + ", ".join(mm(h) for h in r["apex_heights_m"]) + f" | {mm(r['max_toe_slide_m'], '{:.2f}')} | "
                         + ("passed" if key.endswith("stiff_contact") and not bad else
                            "failed: " + ", ".join(bad) if key.endswith("stiff_contact") else "reported") + " |")
    L += ["", "What each failure kind means:", ""]
    meaning = next(iter(res.values()))["trials"]["failure_kinds"] if res else {}
    L += [f"- **{k}**: {v}" for k, v in meaning.items()]
    L += ["", "## Figures", ""]
    for name in plans:
        f = f"figures/hop_tracking_{name[-1].lower()}.png"
        if (a.figures / Path(f).name).is_file():
            L.append(f"![{name}: the tracked hops]({f})")
            L.append("")
    L += ["Left: the apex of each hop of the nominal robot and of the mismatched robots (each grey line ends where "
          "its series failed), against the plan's; right: the nominal robot's body angle at each apex (hip on the "
          "thigh's angle to the vertical).", "",
          "## Not here", "",
          "- A series from rest to rest (a standing start, k hops, a landing): not built yet (issue 32).",
          "- A controller made for the mismatched robots (an energy or a touchdown-speed feedback, a re-planned stance "
          "per touchdown): the one here runs the nominal plan by the contact's clock and nothing more.", ""]
    a.markdown.write_text("\n".join(L))
    print(f"-> {a.markdown}")


if __name__ == "__main__":
    main()
