"""docs/hopping.md: periodic hops (issue 32), Model A against Model B, the energy per hop at several apex heights.

    python benchmarks/hopping.py --markdown docs/hopping.md --figures docs/figures

Solves, per model (configs/model_a_hop.yaml, configs/model_b_hop.yaml, full mesh), a periodic hop at each apex
height of HEIGHTS for each objective of ``hop.objective`` (the motors' positive work, their I^2 R heat, the
electrical energy with regeneration off), the first from the jump's optimum made into a hop, each next one
warm-started from the nearest solved hop; each hop verified (:func:`jumpopt.check.hop.hop_checks`: its period,
its audit, its replay through touchdown and takeoff). Every number below is computed by this script.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from jumpopt import load_config  # noqa: E402
from jumpopt.check.hop import hop_checks  # noqa: E402
from jumpopt.config.schema import HOP_OBJECTIVES  # noqa: E402
from jumpopt.jump.hop import HopProblem, StartSolveFailed  # noqa: E402
from jumpopt.plots.hop import plot_hop  # noqa: E402
from jumpopt.robot.layout import Q, U, X  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"Model A": ROOT / "configs" / "model_a_hop.yaml", "Model B": ROOT / "configs" / "model_b_hop.yaml"}
HEIGHTS = (0.30, 0.35, 0.40, 0.45)          #: [m] CoG apex heights (the standing CoG is ~0.23 m)
FIGURE = {"positive_work": ("motor_positive_work_J", "positive work"), "heat": ("heat_J", "heat I²R"),
          "electrical": ("electrical_no_regeneration_J", "electrical (no regeneration)")}


def with_hop(cfg, **kw):
    return dataclasses.replace(cfg, hop=dataclasses.replace(cfg.hop, **kw))


def solve(cfg, start, label):
    t = time.perf_counter()
    try:
        sol = HopProblem(cfg).solve(start if start is not None else "auto")
    except StartSolveFailed as e:            # the jump's own solve failed
        print(f"  {label}: {e}", flush=True)
        return None
    wall = time.perf_counter() - t
    row = {"sol": sol, "wall_s": wall, "success": sol.success}
    if sol.success:
        numbers, checks = hop_checks(sol, cfg)
        row.update(numbers=numbers, checks=checks, passed=all(c["passed"] for c in checks.values()))
        e = numbers["energy"]
        print(f"  {label}: {sol.status}, period {sol.period_s:.3f} s, positive work "
              f"{e['motor_positive_work_J']:.3f} J, heat {e['heat_J']:.2f} J, checks "
              f"{'passed' if row['passed'] else 'FAILED'}, {wall:.0f} s", flush=True)
    else:
        print(f"  {label}: {sol.status}, {wall:.0f} s", flush=True)
    return row


def spring_share(sol) -> float:
    """The share of the landing's energy the spring gives back in the push: what it releases from its peak to the
    takeoff, over the energy the leg takes up in landing (the kinetic energy just after the impact plus the CoG's
    fall from the touchdown to its lowest point in the stance, m g dz)."""
    r = sol.robot
    st = sol.phase("stance")
    us = np.array([float(r.f_energy(x[X.q], np.zeros(len(Q)))[2]) for x in st.x])
    k_plus = float(r.f_energy(st.x[0, X.q], st.x[0, X.dq])[0])
    drop = float(st.x[0, X["z_G"]] - st.x[:, X["z_G"]].min())
    landing = k_plus + r.total_mass * r.g * drop
    return float((us.max() - us[-1]) / landing) if landing > 0 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", type=Path, required=True)
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    a = ap.parse_args()
    a.figures.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    res = {}
    for name, path in CONFIGS.items():
        base = load_config(path)
        res[name] = {}
        print(f"{name}: periodic hops", flush=True)
        prev = None
        for h in sorted(HEIGHTS, reverse=True):
            for obj in HOP_OBJECTIVES:
                row = solve(with_hop(base, apex_height=h, objective=obj),
                            prev["sol"] if prev and prev["success"] else None, f"{1e3 * h:.0f} mm, {obj}")
                res[name][(h, obj)] = row
                if row and row["success"] and obj == "positive_work":
                    prev = row
    wall = time.perf_counter() - t0

    names = list(res)
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, obj in zip(axes, HOP_OBJECTIVES):
        key, label = FIGURE[obj]
        for name, c in zip(names, ("C0", "C3")):
            pts = [(h, res[name][(h, obj)]["numbers"]["energy"][key]) for h in HEIGHTS
                   if res[name].get((h, obj)) and res[name][(h, obj)]["success"]]
            if pts:
                ax.plot([1e3 * p[0] for p in pts], [p[1] for p in pts], "o-", color=c, label=name)
        ax.set(xlabel="CoG apex height [mm]", ylabel=f"{label} per hop [J]", title=f"min {obj}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(a.figures / "hopping_energy.png", dpi=110)
    plt.close(fig)
    for name in names:
        row = res[name].get((0.45, "positive_work"))
        if row and row["success"]:
            fig, _ = plot_hop(row["sol"], row["numbers"]["energy"], title=f"{name}: one period at 450 mm, "
                                                                          "min positive work")
            fig.savefig(a.figures / f"hop_{name[-1].lower()}.png", dpi=110)
            plt.close(fig)

    L = ["# Hopping: periodic hops, A against B", "",
         "_Generated by `python benchmarks/hopping.py --markdown docs/hopping.md --figures docs/figures` "
         f"({wall / 60:.0f} min, one machine); every number is computed by the script._", "",
         "The paper's §V names continuous jumping as its next goal. `problem.task: hop` (`configs/model_*_hop.yaml`) "
         "plans one period of a vertical hop in one NLP: from an apex down to touchdown (a plastic impact, the "
         "landing task's event), one stance that lands and pushes again to takeoff, a flight up to the same apex; "
         "every state at the end equals its value at the start (the collocation layer's `add_periodic`). The "
         "objective is one energy per hop (`hop.objective`). Each hop below is verified: its period closes "
         "(`verification.max_periodicity_residual`), its energy audit closes (the motors' net work equals the "
         "impact's loss), and the hop replayed open loop from 20 ms before touchdown, through the impact and the "
         "stance, to its next apex, meets the plan (touchdown and takeoff time, impulse, apex height).", "",
         "Cost of transport of a vertical hop: the energy per hop over m g h, h the fall from the apex to the "
         "touchdown. `motor.rotor_inertia_kg_m2`: " + ", ".join(
             f"{n} {load_config(p).robot.motor.rotor_inertia:g}" for n, p in CONFIGS.items()) + ".", ""]
    for obj in HOP_OBJECTIVES:
        key, label = FIGURE[obj]
        L += [f"## min {label} per hop", "",
              "| apex [mm] | " + " | ".join(f"{n}: {label} [J] (cost of transport)" for n in names)
              + " | A / B | " + " | ".join(f"{n}: period [s], peak knee torque [Nm], spring's share" for n in names)
              + " |", "|---|" + "---|" * (2 * len(names) + 1)]
        for h in HEIGHTS:
            cells, vals, more = [], [], []
            for n in names:
                row = res[n].get((h, obj))
                if not row or not row["success"]:
                    cells.append("no hop" if row else "–")
                    vals.append(None)
                    more.append("–")
                    continue
                e = row["numbers"]["energy"]
                cells.append(f"{e[key]:.3f} ({e['cost_of_transport'][obj]:.2f})"
                             + ("" if row["passed"] else " (checks FAILED)"))
                vals.append(e[key])
                sol = row["sol"]
                knee = float(np.abs(np.concatenate([ps.u[:, U["tau2"]] for ps in sol.collocation.phases])).max())
                more.append(f"{sol.period_s:.3f}, {knee:.2f}, {100 * spring_share(sol):.0f} %")
            ratio = f"{vals[0] / vals[1]:.2f}" if len(vals) == 2 and all(vals) else "–"
            L.append(f"| {1e3 * h:.0f} | " + " | ".join(cells) + f" | {ratio} | " + " | ".join(more) + " |")
        L.append("")
    L += ["The spring's share: what the spring gives back in the push (its energy's peak in the stance less its "
          "value at takeoff) against the landing's energy (the kinetic energy just after the impact plus m g times "
          "the CoG's fall from the touchdown to its lowest point); Model B has no spring. Over 100 % the motors "
          "stretched the spring further than the landing alone would.", "",
          "![energy per hop against the apex height](figures/hopping_energy.png)", ""]
    for n in names:
        L += [f"![{n}: one period](figures/hop_{n[-1].lower()}.png)", ""]
    L += ["Open-loop drift of one period, replayed from the plan's apex (reported, not gated: a flight's open-loop "
          "errors grow from the apex):", "", "| | apex height [mm] | hip / knee angle [deg] at the next apex |",
          "|---|---|---|"]
    for n in names:
        row = res[n].get((0.45, "positive_work"))
        d = row and row["success"] and row["numbers"]["period_replay"].get("apex_drift")
        if d:
            L.append(f"| {n}, 450 mm, min positive work | {1e3 * d['height_m']:+.1f} | "
                     + " / ".join(f"{v:+.2f}" for v in d["joint_angles_deg"].values()) + " |")
    L += ["", "The hops run hop after hop by the tracking controller (10 tracked hops, the orbit's Floquet "
          "multipliers, mismatched robots, MuJoCo): [hop tracking](hop-tracking.md). Not yet here (issue 32): a hop "
          "series from rest to rest, hop designs (`jumpopt design`/`sweep` on the hop task), and the highest "
          "sustained hop.", ""]
    a.markdown.write_text("\n".join(L))
    print(f"-> {a.markdown}")


if __name__ == "__main__":
    main()
