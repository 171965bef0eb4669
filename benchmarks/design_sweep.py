"""What a sweep point costs against a cold solve, and whether the sweep, cold solves and the co-design agree
(issue 15). One run, one machine:

1. A stiffness sweep of Model A (``robot.spring.stiffness_N_per_mm=0:5:11``, the config's mesh, verified)
   through :func:`jumpopt.app.sweep.run_sweep`: one build, each point warm-started from its neighbour.
2. Cold independent solves (a fresh config, build and the config's guesses, as ``jumpopt solve``) at
   three of its points: heights against the sweep's.
3. ``jumpopt design`` with the stiffness alone free in [0, 5] N/mm: its height against the sweep's best.
4. The cost: a sweep point's wall time (solve and nothing else: no rebuild) against a cold solve's
   (build, solver creation, guesses), for the SX path and for the compiled one (``solver.codegen``;
   the cold compiled solve loads the cached library, so its first compile is reported apart).

Run: python benchmarks/design_sweep.py [--markdown docs/design.md --figure docs/figures/model_a_stiffness_sweep.png]
(``--replot DIR`` redraws the figure from an earlier run's folder, which the run prints.)
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

from jumpopt import load_config
from jumpopt.app.design import design_into
from jumpopt.app.sweep import run_sweep
from jumpopt.jump.problem import JumpProblem
from jumpopt.robot.design import with_design

ROOT = Path(__file__).resolve().parents[1]
KEY = "robot.spring.stiffness_N_per_mm"
SWEEP = (0.0, 5.0, 11)                  #: the sweep's k from, to [N/mm] and its number of points
COLD_POINTS = (0.0, 2.5, 5.0)
WORDS = ("no", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


def count(n: int) -> str:
    """A small count in words (``problem.guesses`` has at most three)."""
    return WORDS[n] if 0 <= n < len(WORDS) else str(n)


def spec() -> str:
    """The sweep's ``--set`` value."""
    return f"{KEY}={SWEEP[0]:g}:{SWEEP[1]:g}:{SWEEP[2]}"


def cold(cfg, stiffness_N_per_mm: float) -> tuple[float, float, bool]:
    """(height, wall time, success) of a cold solve: build + solver + the config's guesses."""
    t = time.perf_counter()
    js = JumpProblem(with_design(cfg, {"stiffness": stiffness_N_per_mm * 1e3})).solve("auto")
    return js.apex_height_m, time.perf_counter() - t, js.success


def sweep_timing(cfg, out: Path, check: bool, reference=None) -> tuple[dict, list]:
    summary = run_sweep(cfg, [spec()], out, force=True, check=check, progress=True, reference=reference)
    import csv
    with open(out / "sweep.csv") as fh:
        rows = list(csv.DictReader(fh))
    return summary, rows


def figure(rows: list, limited: list, limit_N: float, model_b_m: float, nominal: float, path: Path) -> None:
    """Height against k, unrated and under the spring-force limit, Model B and the nominal k marked."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for rs, label, c in ((rows, "no spring rating", "C0"), (limited, f"spring force <= {limit_N:g} N", "C2")):
        k = [float(r[KEY]) for r in rs]
        h = [1e3 * float(r["jump_height_m"]) for r in rs]
        ax.plot(k, h, "o-", color=c, label=label, ms=4)
        bad = [(ki, hi) for ki, hi, r in zip(k, h, rs) if r["verified"] != "True"]
        if bad:
            ax.plot(*zip(*bad), "x", color="C3", ms=8)
    ax.plot([], [], "x", color="C3", label="not verified")
    ax.axhline(1e3 * model_b_m, color="C1", ls="-.", lw=1, label=f"Model B, no spring ({1e3 * model_b_m:.0f} mm)")
    ax.axvline(nominal, color="k", ls=":", lw=1, label=f"the paper's k = {nominal:g} N/mm")
    bound = [1e3 * float(r["height_bound_m"]) for r in rows]
    ax.set(xlabel="spring stiffness k [N/mm]", ylabel="optimal CoG apex height [mm]",
           title=f"Model A: height against k (physical bound {min(bound):.0f}-{max(bound):.0f} mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _csv(path: Path) -> list:
    import csv
    with open(path) as fh:
        return list(csv.DictReader(fh))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--markdown", type=Path)
    ap.add_argument("--figure", type=Path, help="draw both sweeps' heights into this file")
    ap.add_argument("--replot", type=Path, metavar="DIR",
                    help="only redraw --figure from an earlier run's folder (its sx/ and limited/ sweeps)")
    a = ap.parse_args()
    if a.replot is not None:
        lim = load_config(ROOT / "configs" / "model_a_design.yaml").design.max_spring_force
        ref = json.loads((a.replot / "model_b.json").read_text())["jump_height_m"]
        figure(_csv(a.replot / "sx" / "sweep.csv"), _csv(a.replot / "limited" / "sweep.csv"), lim, ref,
               load_config(ROOT / "configs" / "model_a.yaml").robot.spring.stiffness / 1e3, a.figure)
        return
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    tmp = Path(tempfile.mkdtemp(prefix="jumpopt-design-sweep-"))
    print(f"results in {tmp}", flush=True)
    lines = []
    # 1-2: the verified SX sweep and cold solves
    summary, rows = sweep_timing(cfg, tmp / "sx", check=True)
    by_k = {float(r[KEY]): r for r in rows}
    colds = {}
    for k in COLD_POINTS:
        colds[k] = cold(cfg, k)
        print(f"cold k = {k}: {colds[k][0] * 1e3:.2f} mm in {colds[k][1]:.1f} s", flush=True)
    # 3: the co-design with the stiffness free
    dcfg = dataclasses.replace(cfg, design=dataclasses.replace(cfg.design, free={KEY: [SWEEP[0], SWEEP[1]]}))
    (tmp / "design").mkdir()
    t = time.perf_counter()
    ds = design_into(tmp / "design", dcfg, progress=True)
    design_wall = time.perf_counter() - t
    # 3b: the same under the spring-force limit of configs/model_a_design.yaml (an interior optimum)
    lcfg = load_config(ROOT / "configs" / "model_a_design.yaml")
    hb_model_b = JumpProblem(load_config(ROOT / "configs" / "model_b.yaml")).solve("auto").apex_height_m
    lsum, lrows = sweep_timing(lcfg, tmp / "limited", check=True,
                               reference={f"Model B, no spring ({hb_model_b * 1e3:.0f} mm)": hb_model_b})
    (tmp / "ldesign").mkdir()
    lds = design_into(tmp / "ldesign", lcfg, progress=True)
    (tmp / "model_b.json").write_text(json.dumps({"jump_height_m": hb_model_b}))
    if a.figure is not None:
        figure(rows, lrows, lcfg.design.max_spring_force, hb_model_b, cfg.robot.spring.stiffness / 1e3, a.figure)
    # 4: the compiled path (a warm cache for the cold solve: compiled once first)
    ccfg = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, codegen=True,
                                                               codegen_cache_dir=str(tmp / "cache")))
    t = time.perf_counter()
    for design in (None, {"stiffness": None}):          # compiles and caches each library (no iteration)
        JumpProblem(ccfg, design=design).solve("deep", ipopt_options={"max_iter": 0})
    first_compile = time.perf_counter() - t
    csum, crows = sweep_timing(ccfg, tmp / "compiled", check=False)
    t = time.perf_counter()
    ccold = JumpProblem(ccfg).solve("auto")
    assert ccold.success, ccold.status
    ccold_wall = time.perf_counter() - t
    def mean(rs, col):
        v = [float(r[col]) for r in rs if r["warm_start"].startswith("point")]
        return sum(v) / len(v)
    cold_sx = sum(c[1] for c in colds.values()) / len(colds)

    lines += ["# Designing the spring: sweep, cold solves and the co-design\n",
              f"Generated {time.strftime('%Y-%m-%d')} by `python benchmarks/design_sweep.py --markdown docs/design.md "
              "--figure docs/figures/model_a_stiffness_sweep.png` "
              f"(Model A, {cfg.problem.scheme} {cfg.problem.stance_intervals} + {cfg.problem.flight_intervals} "
              "intervals, one machine, one run).\n",
              f"## The stiffness sweep (`jumpopt sweep configs/model_a.yaml --set {spec()}`)\n",
              "| k [N/mm] | height [mm] | bound [mm] | β [deg] | verified | iterations | wall [s] | warm start |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {float(r[KEY]):g} | {1e3 * float(r['jump_height_m']):.2f} | "
                     f"{1e3 * float(r['height_bound_m']):.0f} | {float(r['inclination_deg']):.2f} | {r['verified']} | "
                     f"{r['iterations']} | {float(r['wall_time_s']):.1f} | {r['warm_start']} |")
    lines += ["", f"Every solved point below its physical bound: {summary['bound_holds']}.\n",
              "## Against cold independent solves\n",
              "| k [N/mm] | sweep [mm] | cold [mm] | difference |", "|---|---|---|---|"]
    for k, (h, _, ok) in colds.items():
        hs = float(by_k[k]["jump_height_m"])
        lines.append(f"| {k:g} | {hs * 1e3:.2f} | {h * 1e3:.2f}{'' if ok else ' (failed)'} | "
                     f"{100 * (hs - h) / h:+.3f} % |")
    best = max(rows, key=lambda r: float(r["jump_height_m"]))
    hb = float(best["jump_height_m"])
    lines += ["", f"## Against the co-design (stiffness free in [{SWEEP[0]:g}, {SWEEP[1]:g}] N/mm)\n",
              f"`jumpopt design` finds k = {ds['optimal_design'][KEY]:.3f} N/mm and {ds['jump_height_m'] * 1e3:.2f} mm "
              f"(nominal {ds['nominal_jump_height_m'] * 1e3:.2f} mm; held by: "
              f"{'; '.join(ds['active_limits']) or 'nothing at a bound'}; verified {ds['verified']}; "
              f"{design_wall:.0f} s with the nominal solve and the re-solve of optimal_config.yaml); the sweep's best "
              f"point k = {float(best[KEY]):g} N/mm, {hb * 1e3:.2f} mm: "
              f"{100 * (hb - ds['jump_height_m']) / ds['jump_height_m']:+.3f} %.\n",
              "## Under a spring-force limit (`configs/model_a_design.yaml`: f_s <= "
              f"{lcfg.design.max_spring_force:g} N, *inferred*)\n",
              "| k [N/mm] | height [mm] | peak spring force [N] | verified | warm start |", "|---|---|---|---|---|"]
    for r in lrows:
        lines.append(f"| {float(r[KEY]):g} | {1e3 * float(r['jump_height_m']):.2f} | "
                     f"{float(r['peak_spring_force_N']):.1f} | "
                     f"{r['verified']} | {r['warm_start']} |")
    lbest = max(lrows, key=lambda r: float(r["jump_height_m"]))
    lh = float(lbest["jump_height_m"])
    llo, lhi = lcfg.design.free[KEY]
    lines += ["", f"`jumpopt design configs/model_a_design.yaml` (k free in [{llo:g}, {lhi:g}] N/mm) finds k = "
              f"{lds['optimal_design'][KEY]:.3f} N/mm and {lds['jump_height_m'] * 1e3:.2f} mm (nominal "
              f"{lds['nominal_jump_height_m'] * 1e3:.2f} mm, {100 * lds['height_gain_rel']:+.2f} %; held by: "
              f"{'; '.join(lds['active_limits']) or 'nothing at a bound'}; verified {lds['verified']}; "
              f"optimal_config.yaml from its own guesses {lds['resolved_from_guesses_jump_height_m'] * 1e3:.2f} mm); "
              "the sweep's best point "
              f"k = {float(lbest[KEY]):g} N/mm, {lh * 1e3:.2f} mm: "
              f"{100 * (lh - lds['jump_height_m']) / lds['jump_height_m']:+.3f} % (the config frees k up to "
              f"{lhi:g} N/mm, beyond the sweep's {SWEEP[1]:g}: not the same set, so not the agreement check; that "
              f"is the section above). Model B (no spring): {hb_model_b * 1e3:.2f} mm.\n",
              "![Model A: height against the spring's stiffness](figures/model_a_stiffness_sweep.png)\n",
              "## What a sweep point costs\n",
              "| path | cold solve [s] | sweep point's solve, mean [s] | ratio "
              "| sweep point with its verification [s] |",
              "|---|---|---|---|---|",
              f"| SX | {cold_sx:.1f} (mean of {len(colds)}) | {mean(rows, 'solve_time_s'):.1f} | "
              f"{mean(rows, 'solve_time_s') / cold_sx:.2f} | {mean(rows, 'wall_time_s'):.1f} |",
              f"| compiled (cached library) | {ccold_wall:.1f} | {mean(crows, 'solve_time_s'):.1f} | "
              f"{mean(crows, 'solve_time_s') / ccold_wall:.2f} | - |",
              "", f"The compiled path's first compile of both libraries (plain and with the stiffness as the "
              f"NLP's parameter) took {first_compile:.0f} s; a sweep compiles once, whatever its number of points. "
              f"A cold solve tries the config's {count(len(cfg.problem.guesses))} guesses; a sweep point one warm "
              "start from its neighbour (the guesses only if that fails).\n",
              "The gear ratio freed alone (`jumpopt design configs/model_a_gear_design.yaml`): "
              "[gear-ratio](gear-ratio.md), generated by `python benchmarks/gear_design.py --markdown "
              "docs/gear-ratio.md`.\n"]
    text = "\n".join(lines)
    print(text)
    if a.markdown:
        a.markdown.write_text(text)


if __name__ == "__main__":
    main()
