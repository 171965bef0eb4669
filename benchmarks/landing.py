"""docs/landing.md: the jump through touchdown and a landing to rest (issue 31), Model A against Model B.

    python benchmarks/landing.py --markdown docs/landing.md --figures docs/figures

Solves, per model (configs/model_a_land.yaml, configs/model_b_land.yaml, full mesh):
1. the max-height jump that must land (``landing.objective: height``), against the apex-only optimum of the same
   robot (the price of the landing), its landing numbers and the landing's checks (replay through the impact,
   the energy audit);
2. a soft landing of the same jump (apex at least 99 % of that max-height landing's, its touchdown impulse L_z at
   most the max-height landing's: ``landing.max_impulse_N_s``): ``peak_force``, against the max-height landing's
   peak ground force;
3. the four soft objectives (peak_force, impulse, force_rate, negative_work) for one jump both models can make
   (apex at least 98 % of the lower of their max-height landings, L_z at most each model's max-height landing's):
   what the spring buys in landing;
4. each model's max-height landing run in MuJoCo (its soft contact an independent model of the impact), with the
   stiff and the default contact, against the plan;
and for Model A the rotor inertia's effect (motor.rotor_inertia_kg_m2 = 0, the inferred 2.3e-6, and 1.5e-5).
Every number below is computed by this script; nothing is typed in.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from jumpopt import load_config  # noqa: E402
from jumpopt.app.landing import landing_summary  # noqa: E402
from jumpopt.app.mujoco import mujoco_available  # noqa: E402
from jumpopt.jump.landing import LandingProblem  # noqa: E402
from jumpopt.plots.landing import plot_ground_force, plot_landing  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"Model A": ROOT / "configs" / "model_a_land.yaml", "Model B": ROOT / "configs" / "model_b_land.yaml"}
SOFT = ("peak_force", "impulse", "force_rate", "negative_work")
ROTORS = (0.0, 1.5e-5)


def with_landing(cfg, **kw):
    return dataclasses.replace(cfg, landing=dataclasses.replace(cfg.landing, **kw))


def with_rotor(cfg, J):
    return dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, motor=dataclasses.replace(
        cfg.robot.motor, rotor_inertia=J)))


def run(cfg, start=None, label=""):
    """One jump-and-land solve (from ``start``, an apex-only JumpSolution, or the config's guesses) and its
    summary section; prints one line of progress."""
    t = time.perf_counter()
    ls = LandingProblem(cfg).solve(start if start is not None else "auto")
    section, checks = landing_summary(cfg, ls, check=True) if ls.success else ({}, [])
    wall = time.perf_counter() - t
    print(f"  {label}: {ls.status}, apex {ls.apex_height_m * 1e3:.1f} mm, "
          + (f"peak f_z {section['peak_ground_force_N']:.1f} N, L_z {section['impulse_normal_N_s']:.3f} N s, "
             if ls.success else "") + f"{wall:.0f} s", flush=True)
    return {"ls": ls, "s": section, "checks_passed": all(c.passed for c in checks) if checks else False,
            "failed": [c.name.removeprefix("landing_") for c in checks if not c.passed], "wall_s": wall}


def in_mujoco(cfg, ls) -> dict:
    """The plan's landing run in MuJoCo with the stiff and the default contact: ``mujoco.json``'s landing section
    (:func:`jumpopt.app.mujoco.mujoco_into`'s, the same functions)."""
    from jumpopt.app.mujoco import _landing_section, landing_checks
    from jumpopt.sim.mujoco_runner import LandingPlan, land_in_mujoco
    from jumpopt.sim.trials import trial_gains
    mc, gains = cfg.mujoco, trial_gains(cfg)
    plan = LandingPlan.of(cfg, ls.trajectory, gains)
    runs = {k: land_in_mujoco(cfg, plan, gains, solref_timeconst=tc)
            for k, tc in (("mujoco_default_contact", mc.contact_timeconst),
                          ("mujoco_stiff_contact", mc.stiff_contact_timeconst))}
    sec = _landing_section(runs, plan.figures, mc)
    sec["checks"] = landing_checks(sec["mujoco_stiff_contact"], plan.figures, mc)
    return sec


def mm(v):
    return f"{1e3 * v:.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", type=Path, required=True)
    ap.add_argument("--figures", type=Path, default=ROOT / "docs" / "figures")
    a = ap.parse_args()
    a.figures.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cfgs = {n: load_config(p) for n, p in CONFIGS.items()}
    best, own_soft = {}, {}
    for name, cfg in cfgs.items():
        print(f"{name}: the max-height jump that lands", flush=True)
        best[name] = run(cfg, label="height")
        h = best[name]["ls"].apex_height_m
        bound = float(best[name]["ls"].impulse[1])
        own_soft[name] = run(with_landing(cfg, objective="peak_force", apex_height_min=0.99 * h, max_impulse=bound),
                             best[name]["ls"].apex_only, label="peak_force, 99 % of its height")
    h_common = 0.98 * min(b["ls"].apex_height_m for b in best.values())
    common = {}
    for name, cfg in cfgs.items():
        print(f"{name}: soft landings of a {mm(h_common)} mm jump", flush=True)
        bound = float(best[name]["ls"].impulse[1])
        common[name] = {k: run(with_landing(cfg, objective=k, apex_height_min=h_common, max_impulse=bound),
                               best[name]["ls"].apex_only, label=k) for k in SOFT}
    rotor = {}
    base = cfgs["Model A"]
    print("Model A: the rotor inertia", flush=True)
    for J in ROTORS:
        rotor[J] = run(with_rotor(base, J), label=f"J = {J:g}")
    rotor[base.robot.motor.rotor_inertia] = best["Model A"]
    print("MuJoCo: the max-height landings", flush=True)
    mj = {name: in_mujoco(cfgs[name], best[name]["ls"]) for name in cfgs} if mujoco_available() else {}
    wall = time.perf_counter() - t0

    # figures
    for name, b in best.items():
        ls = b["ls"]
        fig, _ = plot_landing(ls.trajectory, b["s"], b["s"]["energy_per_phase"], title=f"{name}: jump and land")
        fig.savefig(a.figures / f"landing_{name[-1].lower()}.png", dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
    for ax, name in zip(axes, best):
        plot_ground_force(best[name]["ls"].trajectory, best[name]["s"], ax=ax, label="max height", color="C3")
        plot_ground_force(own_soft[name]["ls"].trajectory, own_soft[name]["s"], ax=ax,
                          label="soft (min peak f_z), 99 % of the height", color="C0")
        ax.set_title(f"{name}: ground force, max-height against soft landing")
    fig.tight_layout()
    fig.savefig(a.figures / "landing_soft.png", dpi=110)
    plt.close(fig)

    names = list(best)
    L = ["# Landing: the jump through touchdown and a soft landing to rest", "",
         "_Generated by `python benchmarks/landing.py --markdown docs/landing.md --figures docs/figures` "
         f"({wall / 60:.0f} min, one machine); every number is computed by the script._", "",
         "The paper's jump ends at the apex; its §V names soft landing with the muscle-tendon complex as the next "
         "study. `problem.task: jump_and_land` (`configs/model_*_land.yaml`) plans the whole motion in one NLP: push, "
         "flight up to the apex, descent, **touchdown** (a plastic impact, an event of the collocation layer with "
         "the impulse as its variables: M(q)(v+ - v-) = E(q)^T L, E(q) v+ = 0, L_z >= 0, |L_x| <= mu L_z), and a "
         "landing stance that ends standing still. The motors' rotors (`motor.rotor_inertia_kg_m2`, *inferred* "
         "2.3e-6 kg m² for the Parker K044050 kit motor; 0 in the jump configs, the paper's model) enter M, so at "
         "the impact they take part of the impulse through the 5:1 gears.", "",
         "## The max-height jump that must land", "",
         "| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]

    def row(label, fn):
        L.append(f"| {label} | " + " | ".join(fn(n) for n in names) + " |")
    s = {n: best[n]["s"] for n in names}
    row("apex-only optimum, same robot [mm]", lambda n: mm(s[n]["price_of_landing"]["apex_only_height_m"]))
    row("apex of the jump that lands [mm] (price)", lambda n: f"{mm(s[n]['price_of_landing']['landed_height_m'])} "
        f"({1e3 * s[n]['price_of_landing']['price_m']:+.1f} mm)")
    row("touchdown: CoG speed [m/s]", lambda n: f"{s[n]['touchdown_cog_speed_m_per_s']:.2f}")
    row("impulse L_z [N s] (per m v_z)", lambda n: f"{s[n]['impulse_normal_N_s']:.3f} "
        f"({s[n]['impulse_per_momentum']:.2f})")
    row("kinetic energy lost in the impact [J] (share of K at touchdown)",
        lambda n: f"{s[n]['impact_energy_lost_J']:.3f} ({100 * s[n]['impact_loss_share_of_touchdown_kinetic']:.0f} %)")
    row("peak ground force in landing [N] (/ m g)", lambda n: f"{s[n]['peak_ground_force_N']:.1f} "
        f"({s[n]['peak_ground_force_per_mg']:.2f})")
    row("peak joint torque in landing, hip / knee [Nm]", lambda n: " / ".join(
        f"{v:.2f}" for v in s[n]["peak_joint_torque_Nm"].values()))
    row("peak joint speed in landing, hip / knee [rad/s]", lambda n: " / ".join(
        f"{v:.1f}" for v in s[n]["peak_joint_speed_rad_per_s"].values()))
    row("lowest CoG [mm]", lambda n: mm(s[n]["lowest_cog_m"]))
    row("spring energy at the bottom [J]", lambda n: f"{s[n]['spring_energy_at_bottom_J']:.3f}")
    row("landing energy [J]: impact / motors absorb / spring stores", lambda n: (
        f"{s[n]['landing_energy_J']:.2f}: " + " / ".join(f"{100 * s[n]['shares_of_landing_energy'][k]:.0f} %"
                                                         for k in ("impact", "motors_absorbed", "spring_stored"))))
    row("time to rest [s]", lambda n: f"{s[n]['time_to_rest_s']:.3f}")
    row("landing checks (replay through the impact, energy audit)", lambda n: "passed" if best[n]["checks_passed"]
        else "FAILED")
    row("energy audit of the whole motion, residual / positive work",
        lambda n: f"{100 * s[n]['energy_per_phase']['motion']['residual_rel']:.3f} %")
    L += ["", "With the height as the objective the landing is only a constraint: the optimiser lands however its "
          "regularisation prefers, so the impulse and the peak force above are one feasible landing, not a soft "
          "one. The price in height is what the landing's constraints take from the apex (the regularisation's "
          "share included).", "",
          "![the whole motion, Model A](figures/landing_a.png)", "",
          "![the whole motion, Model B](figures/landing_b.png)", "",
          "## A soft landing of the same jump", "",
          "`landing.objective: peak_force` minimises the peak ground force of the landing (an epigraph variable "
          "over the landing's points) for a jump whose apex is at least `landing.apex_height_min_mm`, here 99 % of "
          "the max-height landing's. A stance objective alone would move the load into the impact (an impulse, "
          "which no stance point holds): `landing.max_impulse_N_s` bounds the touchdown's L_z, here by the "
          "max-height landing's own.", "",
          "| | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
    o = {n: own_soft[n]["s"] for n in names}
    row("apex [mm]", lambda n: mm(o[n]["price_of_landing"]["landed_height_m"]))
    row("peak ground force [N]: max-height landing → soft (change)", lambda n: (
        f"{s[n]['peak_ground_force_N']:.1f} → {o[n]['peak_ground_force_N']:.1f} "
        f"({100 * (o[n]['peak_ground_force_N'] / s[n]['peak_ground_force_N'] - 1):+.0f} %)"))
    row("impulse L_z [N s]: max-height → soft (bound: the max-height's)",
        lambda n: f"{s[n]['impulse_normal_N_s']:.3f} → {o[n]['impulse_normal_N_s']:.3f}")
    row("peak force rate [N/s]: max-height → soft", lambda n: f"{s[n]['peak_force_rate_N_per_s']:.0f} → "
        f"{o[n]['peak_force_rate_N_per_s']:.0f}")
    row("time to rest [s]", lambda n: f"{o[n]['time_to_rest_s']:.3f}")
    row("landing checks", lambda n: "passed" if own_soft[n]["checks_passed"] else "FAILED")
    L += ["", "![ground force, max-height against soft landing](figures/landing_soft.png)", "",
          f"## What the spring buys in landing: one jump ({mm(h_common)} mm), landed softly", "",
          "Both models land the same jump (apex at least 98 % of the lower max-height landing), each objective "
          "solved on its own, the touchdown impulse L_z at most the model's own max-height landing's "
          "(`force_rate`: the integral of (df_z/dt / m g)² over the landing, by the collocation layer's rate "
          "cost):", "",
          "| objective | figure | " + " | ".join(names) + " | A / B |", "|---|---|" + "---|" * (len(names) + 1)]
    figs = (("peak ground force [N]", lambda x: x["peak_ground_force_N"]),
            ("impulse L_z [N s]", lambda x: x["impulse_normal_N_s"]),
            ("impact loss [J]", lambda x: x["impact_energy_lost_J"]),
            ("peak force rate [N/s]", lambda x: x["peak_force_rate_N_per_s"]),
            ("peak knee torque [Nm]", lambda x: x["peak_joint_torque_Nm"]["theta2"]),
            ("motors' negative work [J]", lambda x: -x["motor_negative_work_J"]),
            ("spring's share of the landing energy", lambda x: x["shares_of_landing_energy"]["spring_stored"]))
    for k in SOFT:
        for label, fn in figs:
            vals = [fn(common[n][k]["s"]) for n in names]
            ratio = f"{vals[0] / vals[1]:.2f}" if len(vals) == 2 and abs(vals[1]) > 1e-9 else "–"
            ok = all(common[n][k]["checks_passed"] for n in names)
            L.append(f"| {k} | {label} | " + " | ".join(f"{v:.3f}" for v in vals) + f" | {ratio}"
                     + ("" if ok else " (checks failed: " + ", ".join(
                         f"{n}: {', '.join(common[n][k]['failed'])}" for n in names if common[n][k]["failed"])
                        + ")") + " |")
    if mj:
        note = next(iter(mj.values()))["note"]
        L += ["", "## In MuJoCo: the max-height landings against the plan", "",
              "`jumpopt mujoco` on a jump-and-land folder runs the landing too: the controller of eq. (26) switches "
              "to the landing plan at MuJoCo's own touchdown. MuJoCo's soft contact is an independent model of "
              "the impact. " + note[0].upper() + note[1:].rstrip(".") + ".",
              "", "| | contact | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]

        def mrow(label, run, fn):
            cells = []
            for n in names:
                try:
                    cells.append(fn(mj[n], mj[n].get(run, {})))
                except (KeyError, TypeError):
                    cells.append("–")
            L.append(f"| {label} | {run.removeprefix('mujoco_').replace('_contact', '')} | " + " | ".join(cells)
                     + " |")
        for run_ in ("mujoco_stiff_contact", "mujoco_default_contact"):
            mrow("landed (status)", run_, lambda m, r: r["status"])
            mrow("touchdown time [s]: MuJoCo / plan", run_,
                 lambda m, r: f"{r['touchdown_time_s']:.3f} / {m['plan']['touchdown_time_s']:.3f}")
            mrow("impulse over the window [N s]: MuJoCo / plan (ratio)", run_,
                 lambda m, r: f"{r['impulse_normal_N_s']:.3f} / {m['plan']['window_impulse_normal_N_s']:.3f} "
                              f"({r['compared_with_plan']['window_impulse_normal_ratio']:.2f})")
            mrow("peak ground force [N]: MuJoCo / plan's stance", run_,
                 lambda m, r: f"{r['peak_ground_force_N']:.0f} / {m['plan']['peak_ground_force_N']:.1f}")
            mrow("lowest CoG [mm]: MuJoCo − plan", run_,
                 lambda m, r: f"{1e3 * r['compared_with_plan']['lowest_cog_difference_m']:+.1f}")
            mrow("toe slip [mm]", run_, lambda m, r: f"{1e3 * r['toe_slip_m']:.2f}")
        L.append("| judged on the stiff contact (landed, toe slip, lowest CoG) | stiff | " + " | ".join(
            "passed" if all(c["passed"] for c in mj[n]["checks"].values()) else "FAILED: " + ", ".join(
                k for k, c in mj[n]["checks"].items() if not c["passed"]) for n in names) + " |")
        L += ["", f"The impact window is {1e3 * next(iter(mj.values()))['impact_window_s']:.0f} ms from MuJoCo's "
              "own touchdown; thresholds `mujoco.max_landing_toe_slip_mm` and `mujoco.max_lowest_cog_error_mm`."]
    L += ["", "## The rotor inertia (Model A, max-height landing)", "",
          "| rotor inertia [kg m²] | γ² J [kg m²] | apex-only [mm] | landed [mm] | L_z [N s] | impact loss [J] | "
          "peak f_z [N] |", "|---|---|---|---|---|---|---|"]
    g2 = base.robot.motor.gear_ratio ** 2
    for J in sorted(rotor):
        x = rotor[J]["s"]
        L.append(f"| {J:g} | {g2 * J:.2e} | {mm(x['price_of_landing']['apex_only_height_m'])} | "
                 f"{mm(x['price_of_landing']['landed_height_m'])} | {x['impulse_normal_N_s']:.3f} | "
                 f"{x['impact_energy_lost_J']:.3f} | {x['peak_ground_force_N']:.1f} |")
    L += ["", "Solve times [s]: " + ", ".join(f"{n} {best[n]['wall_s']:.0f}" for n in names) + " (max height, "
          "each with its apex-only solve first).", ""]
    a.markdown.write_text("\n".join(L))
    print(f"-> {a.markdown}")


if __name__ == "__main__":
    main()
