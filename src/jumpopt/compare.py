"""``jumpopt compare``: several configs (Model A against Model B), solved, verified and set side by side."""

from __future__ import annotations

import re

import matplotlib.pyplot as plt

from .config import Config
from .outputs import baseline_and_write, solve_write_trajectory
from .results import atomic_write_text, prepare_out_dir, save_figure, write_json
from .statics import static_power_analysis

#: the paper's figures, by model name: Table 3 (simulation), Table 4 (experiment), §III-C (statics)
PAPER = {
    "Model A": {"jump_height_m": 0.584, "inclination_deg": -0.516, "experiment_jump_height_m": 0.550},
    "Model B": {"jump_height_m": 0.450, "inclination_deg": 1.71, "experiment_jump_height_m": 0.419},
}
PAPER_STATIC_REDUCTION = 0.48       # §III-C: maximum reduction of the static power, 48 %

def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower() or "model"


def _fmt(v, scale=1.0, digits=1):
    return "–" if v is None else f"{v * scale:.{digits}f}"


def comparison_markdown(result: dict) -> str:
    models = result["models"]
    lines = ["| | " + " | ".join(m["name"] for m in models) + " |", "|---|" + "---|" * len(models)]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(m) for m in models) + " |")

    row("jump height, CoG at apex [mm] (ours)", lambda m: _fmt(m["jump_height_m"], 1e3))
    row("jump height [mm] (paper Table 3, simulation)",
        lambda m: _fmt(PAPER.get(m["name"], {}).get("jump_height_m"), 1e3, 0))
    row("jump height [mm] (paper Table 4, experiment)",
        lambda m: _fmt(PAPER.get(m["name"], {}).get("experiment_jump_height_m"), 1e3, 0))
    row(f"height ratio to {models[0]['name']} (ours)", lambda m: f"{m['height_ratio_to_first']:.3f}")
    pa = PAPER.get(models[0]["name"], {}).get("jump_height_m")
    row(f"height ratio to {models[0]['name']} (paper)",
        lambda m: "–" if pa is None or m["name"] not in PAPER else f"{PAPER[m['name']]['jump_height_m'] / pa:.3f}")
    row("inclination β at apex [deg] (ours)", lambda m: _fmt(m["inclination_deg"], 1, 2))
    row("inclination β [deg] (paper Table 3)", lambda m: _fmt(PAPER.get(m["name"], {}).get("inclination_deg"), 1, 3))
    row("CoG rise [mm]", lambda m: _fmt(m["com_rise_m"], 1e3))
    row("toe clearance at apex [mm]", lambda m: _fmt(m["toe_clearance_m"], 1e3))
    row("body angle range [deg]", lambda m: f"{m['body_angle_range_deg'][0]:.0f} … {m['body_angle_range_deg'][1]:.0f}")
    row("peak knee torque, actuator [Nm]", lambda m: _fmt(m["peak_knee_torque_Nm"], 1, 2))
    row("peak knee torque, actuator + spring [Nm]", lambda m: _fmt(m["peak_knee_total_torque_Nm"], 1, 2))
    row("spring energy at start / peak [J]",
        lambda m: f"{m['initial_spring_energy_J']:.3f} / {m['peak_spring_energy_J']:.3f}")
    row("takeoff / apex time [s]", lambda m: f"{m['takeoff_time_s']:.3f} / {m['apex_time_s']:.3f}")
    def resim(m):
        v = m.get("verification")
        return "–" if not v else f"{v['resim_jump_height_m'] * 1e3:.1f} ({100 * v['resim_height_error_rel']:.1f} %)"
    row("re-simulated height [mm] (error)", resim)
    row("solve time [s] (iterations)", lambda m: f"{m['solve_time_s']:.1f} ({m['iterations']})")
    if any("baseline" in m for m in models):
        row("shooting baseline height [mm] (starts)", lambda m: "–" if "baseline" not in m else
            f"{_fmt(m['baseline'].get('jump_height_m'), 1e3)} ({m['baseline']['starts']})")
    st = result.get("statics")
    if st:
        lines.append("")
        lines.append(f"Static power reduction by the thigh spring ({st['config']}, §III): max "
                     f"{100 * st['max_reduction']:.1f} % at knee {st['max_reduction_knee_deg']:.0f}° (paper: "
                     f"{100 * PAPER_STATIC_REDUCTION:.0f} %), min {100 * st['min_reduction']:.1f} %.")
    return "\n".join(lines) + "\n"


def compare_and_write(cfgs: list[Config], paths: list, out, force: bool = False, baseline_starts=None,
                      progress: bool = True, gif: bool = True) -> dict:
    from .plot_jump import animate, plot_comparison, plot_strips
    out = prepare_out_dir(out, "comparison.json", force)
    models, trajs = [], []
    for cfg, path in zip(cfgs, paths):
        summary, traj = solve_write_trajectory(cfg, out / slug(cfg.name), force=True, progress=progress)
        entry = {"name": cfg.name, "config": str(path), **summary}
        if baseline_starts:
            b = baseline_and_write(cfg, out / slug(cfg.name) / "baseline", force=True, starts=baseline_starts,
                                   progress=progress)
            entry["baseline"] = {k: b.get(k) for k in ("success", "jump_height_m", "inclination_deg", "starts",
                                                      "successful_starts", "distinct_optima", "wall_time_s")}
        models.append(entry)
        trajs.append(traj)
    h0 = models[0]["jump_height_m"]
    for m in models:
        m["height_ratio_to_first"] = m["jump_height_m"] / h0
    result = {"models": models}
    spring_cfg = next((c for c in cfgs if c.robot.spring is not None), None)
    if spring_cfg is not None:
        st = static_power_analysis(spring_cfg)
        result["statics"] = {"config": spring_cfg.name, "max_reduction": st.max_reduction,
                             "min_reduction": st.min_reduction, "max_reduction_knee_deg": st.max_reduction_knee_deg}
    write_json(out / "comparison.json", result)
    atomic_write_text(out / "comparison.md", "# Model comparison\n\n" + comparison_markdown(result))
    labels = [c.name for c in cfgs]
    fig, _ = plot_strips(trajs, labels)
    save_figure(fig, out / "motion_strips.png")
    plt.close(fig)
    fig, _ = plot_comparison(trajs, labels)
    save_figure(fig, out / "fig11_comparison.png")
    plt.close(fig)
    if gif:
        tmp = out / ".jumps.gif.tmp.gif"
        animate(trajs, labels, tmp)
        tmp.replace(out / "jumps.gif")
    if progress:
        print(comparison_markdown(result))
        print(f"-> {out}/comparison.json, comparison.md, motion_strips.png, fig11_comparison.png, jumps.gif")
    return result
