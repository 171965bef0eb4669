"""The paper's B-spline control class, three ways, and the gap to the paper (issue 14). Writes
docs/bspline-class.md and docs/figures/bspline_time_to_height.png.

1. The class solved by collocation (BSplineJumpProblem: every guess of the config), both models.
2. The class by single shooting with exact gradients (L-BFGS-B, fmincon-like budget), Model A:
   a multistart whose per-start improvements give best height against simulations and wall time,
   and the table of what it takes to come within 1, 5 and 10 % of (1).
3. The shooting's best start as a guess of (1): do the two methods of one class meet?
4. Free torques by collocation, and the decomposition table against the paper's Table 3.
(The A/B ratio's sensitivity to the inferred parameters: benchmarks/inferred_sensitivity.py.)

Run: python benchmarks/bspline_class.py [--starts 32] [--workers 2]
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import subprocess
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from jumpopt import load_config  # noqa: E402
from jumpopt.baseline.shooting import ShootingProblem, multistart  # noqa: E402
from jumpopt.baseline.spline_collocation import BSplineJumpProblem  # noqa: E402
from jumpopt.check.metrics import jump_metrics  # noqa: E402
from jumpopt.check.verify import verify  # noqa: E402
from jumpopt.jump.problem import JumpProblem  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAPER_MM = {"model_a": 584.0, "model_b": 450.0}          # Table 3 of the paper


def metrics_row(cfg, traj) -> dict:
    m = jump_metrics(traj, cfg)
    return {k: m[k] for k in ("jump_height_m", "inclination_deg", "peak_hip_torque_Nm", "peak_knee_torque_Nm",
                              "peak_spring_energy_J", "takeoff_time_s")}


def solve(cls, cfg):
    t = time.perf_counter()
    jp = cls(cfg)
    js = jp.solve()
    v = verify(js.trajectory, cfg)
    row = metrics_row(cfg, js.trajectory)
    row.update(verified=v.passed, failed=v.failed_checks, wall_s=time.perf_counter() - t, success=js.success)
    return jp, js, row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--starts", type=int, default=32)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--budget", type=int, help="simulations per start (default: the config's)")
    a = ap.parse_args(argv)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    rows: dict = {}
    cfgs = {m: load_config(ROOT / "configs" / f"{m}.yaml") for m in PAPER_MM}
    if a.budget:
        cfgs = {m: dataclasses.replace(c, baseline=dataclasses.replace(c.baseline, max_simulations_per_start=a.budget))
                for m, c in cfgs.items()}
    spline_sol = {}
    for m, cfg in cfgs.items():
        jp, js, rows[(m, "bspline-collocation")] = solve(BSplineJumpProblem, cfg)
        spline_sol[m] = (jp, js)
        _, _, rows[(m, "free-collocation")] = solve(JumpProblem, cfg)
        print(m, {k: v for k, v in rows[(m, "bspline-collocation")].items() if k != "failed"}, flush=True)
    # 2. shooting multistart, Model A (and B, for the table)
    shoot = {}
    for m, cfg in cfgs.items():
        t0 = time.perf_counter()
        res, _ = multistart(cfg, a.starts, a.workers, 0, progress=True)
        shoot[m] = (res, time.perf_counter() - t0)
        ok = [r for r in res if r["status"] == "apex"]
        if ok:
            best = min(ok, key=lambda r: r["objective"])
            prob = ShootingProblem(cfg)
            row = metrics_row(cfg, prob.trajectory(best["z"]))
            row.update(wall_s=shoot[m][1], starts=a.starts, best_start=best["start"],
                       stops={k: sum(r["stop_reason"] == k for r in res)
                              for k in ("converged", "budget", "line search", "abnormal")})
            rows[(m, "bspline-shooting")] = row
            # 3. the shooting's best as the collocation's guess
            jp, _ = spline_sol[m]
            guesses, params = jp.guess_from_trajectory(best["z"], prob.trajectory(best["z"]))
            js = jp.solve(guesses, parameters=params)
            v = verify(js.trajectory, cfg)
            r3 = metrics_row(cfg, js.trajectory)
            r3.update(verified=v.passed, success=js.success, wall_s=0.0)
            rows[(m, "collocation from the shooting's best")] = r3
    # the time-to-height curve, Model A: starts in order, their improvements concatenated
    res, _ = shoot["model_a"]
    h_ref = rows[("model_a", "bspline-collocation")]["jump_height_m"]
    sims, secs, heights = [0], [0.0], [np.nan]
    n_acc, t_acc, best_h = 0, 0.0, -np.inf
    for r in sorted(res, key=lambda r: r["start"]):
        for n, s, _obj, h in r["improvements"]:
            if h is not None and h > best_h:
                best_h = h
            sims.append(n_acc + n)
            secs.append(t_acc + s)
            heights.append(best_h if np.isfinite(best_h) else np.nan)
        n_acc += r["simulations"]
        t_acc += r["wall_time_s"]
    sims.append(n_acc)
    secs.append(t_acc)
    heights.append(best_h if np.isfinite(best_h) else np.nan)
    fig, axs = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, xs, lab in ((axs[0], sims, "simulations (summed over starts)"), (axs[1], secs, "CPU seconds (summed)")):
        ax.step(xs, 1e3 * np.array(heights), where="post", label="shooting, exact gradient, best so far")
        ax.axhline(1e3 * h_ref, color="C1", ls="--", label="B-spline class by collocation")
        ax.axhline(PAPER_MM["model_a"], color="k", ls=":", label="paper, Table 3")
        ax.set_xlim(left=0)
        ax.set_xlabel(lab)
    axs[0].set_ylabel("CoG apex [mm]")
    axs[0].legend(fontsize=8)
    fig.suptitle("Model A, the paper's B-spline torques: shooting multistart against collocation")
    fig.tight_layout()
    figdir = ROOT / "docs" / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    fig.savefig(figdir / "bspline_time_to_height.png", dpi=120)
    within = []
    for pct in (1, 5, 10):
        k = next((i for i, h in enumerate(heights) if np.isfinite(h) and h >= h_ref * (1 - pct / 100)), None)
        starts_needed = None
        if k is not None:
            n_needed = sims[k]
            acc = 0
            for r in sorted(res, key=lambda r: r["start"]):
                acc += r["simulations"]
                if acc >= n_needed:
                    starts_needed = r["start"] + 1
                    break
        within.append((pct, None if k is None else sims[k], None if k is None else secs[k], starts_needed))
    mean_start_s = t_acc / len(res)
    # ---------------------------------------------------------------------------------------------
    L = ["# The paper's B-spline class: collocation, shooting, and the gap to Table 3",
         "", f"Generated by `python benchmarks/bspline_class.py --starts {a.starts} --workers {a.workers}"
         f"{f' --budget {a.budget}' if a.budget else ''}` "
         f"at commit {commit}, {datetime.date.today().isoformat()}, on this project's 2-core machine.", "",
         "## The decomposition (default configs, default mesh)", "",
         "| model | method | CoG apex [mm] | beta at apex [deg] | peak hip / knee torque [Nm] | peak spring energy [J] "
         "| takeoff [s] | verified |", "|---|---|---|---|---|---|---|---|"]
    for m in PAPER_MM:
        L.append(f"| {cfgs[m].name} | paper, Table 3 (B-spline, fmincon, 100,000 starts) | {PAPER_MM[m]:.0f} "
                 "| – | – | – | – | – |")
        for meth in ("bspline-shooting", "bspline-collocation", "collocation from the shooting's best",
                     "free-collocation"):
            r = rows.get((m, meth))
            if r is None:
                L.append(f"| {cfgs[m].name} | {meth} | no successful start | | | | | |")
                continue
            L.append(f"| {cfgs[m].name} | {meth} | {1e3 * r['jump_height_m']:.1f} | {r['inclination_deg']:.2f} | "
                     f"{r['peak_hip_torque_Nm']:.2f} / {r['peak_knee_torque_Nm']:.2f} | "
                     f"{r['peak_spring_energy_J']:.3f} | {r['takeoff_time_s']:.3f} | {r.get('verified', '–')} |")
    L += ["", "A/B ratios:", ""]
    L.append(f"- paper: {PAPER_MM['model_a'] / PAPER_MM['model_b']:.3f}")
    for meth in ("bspline-shooting", "bspline-collocation", "free-collocation"):
        ra, rb = rows.get(("model_a", meth)), rows.get(("model_b", meth))
        if ra and rb:
            L.append(f"- {meth}: {ra['jump_height_m'] / rb['jump_height_m']:.3f}")
    L += ["", "## Shooting's time to height (Model A)", "",
          f"{a.starts} starts (the config's guesses as torques, then scrambled Sobol), L-BFGS-B with the exact "
          "gradient (jumpopt.baseline.exact_gradient), at most "
          f"{cfgs['model_a'].baseline.max_simulations_per_start} simulations per start. Wall time of the multistart "
          f"on {a.workers} processes: {shoot['model_a'][1]:.0f} s; mean CPU time per start {mean_start_s:.1f} s. "
          f"Stop reasons: {rows.get(('model_a', 'bspline-shooting'), {}).get('stops')}.", "",
          "| within | simulations (summed) | CPU seconds (summed) | starts |", "|---|---|---|---|"]
    for pct, n, s, st in within:
        L.append(f"| {pct} % of the collocation's {1e3 * h_ref:.1f} mm | {n if n is not None else 'not reached'} | "
                 f"{'' if s is None else f'{s:.0f}'} | {'' if st is None else st} |")
    L += ["", f"100,000 starts (the paper's count) at this mean would cost {1e5 * mean_start_s / 3600:.0f} "
          "CPU hours "
          f"({1e5 * mean_start_s / 3600 / a.workers:.0f} h on {a.workers} processes).", "",
          "![time to height](figures/bspline_time_to_height.png)", "",
          "## Sensitivity to the inferred parameters", "",
          "[inferred-sensitivity.md](inferred-sensitivity.md) (`python benchmarks/inferred_sensitivity.py`): each "
          "parameter the paper does not give, changed alone, for free torques and for this class; why the "
          "shooting and the collocation of the class do not meet: [shooting-families.md](shooting-families.md)."]
    (ROOT / "docs" / "bspline-class.md").write_text("\n".join(L) + "\n")
    (ROOT / "results").mkdir(exist_ok=True)
    (ROOT / "results" / "bspline_class.json").write_text(json.dumps({f"{m}|{k}": v for (m, k), v in rows.items()},
                                                                    indent=1, default=str))
    print("\n".join(L))


if __name__ == "__main__":
    main()
