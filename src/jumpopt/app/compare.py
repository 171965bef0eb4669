"""``jumpopt compare``: several configs (Model A against Model B), solved, verified and set side by side."""

from __future__ import annotations

import dataclasses
import re
import subprocess
import time
from pathlib import Path

import matplotlib.pyplot as plt

from jumpopt.app.atomic_files import atomic_write_text, save_figure, write_json
from jumpopt.app.baseline import baseline_into
from jumpopt.app.exit_status import exit_for_level
from jumpopt.app.mujoco import mujoco_available, mujoco_into
from jumpopt.app.provenance import RESULT_MODULES, RESULT_WINGS, fingerprint
from jumpopt.app.result_folder import write_result
from jumpopt.app.solve import solve_into
from jumpopt.app.track import load_plan, track_into
from jumpopt.config.schema import DEG, Config, ConfigError, require_jump_task
from jumpopt.plots.jump import animate, plot_comparison, plot_strips
from jumpopt.robot.statics import static_power_analysis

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


def trust_cell(m: dict) -> str:
    """The trust level a model's plan reached, with the numbers of the level it missed."""
    t = m.get("trust")
    if not t:
        return "–"
    yes = {True: "yes", False: "no", None: "not assessed"}
    r = t["robust"]
    robust = yes[r["reached"]]
    if r["reached"] is not None:
        rate = r["success_rate"]
        robust += (f" ({'–' if rate is None else f'{100 * rate:.0f}'} % of {r['trials']} succeed, needs "
                   f"{100 * r['min_robust_success']:.0f} %"
                   + (f"; their apex median {_fmt(r['successful_median_height_m'], 1e3)} mm, 5th percentile "
                      f"{_fmt(r['successful_q05_height_m'], 1e3)} mm" if r.get("successful_median_height_m") else "")
                   + ")")
    return f"**{t['level']}**: {yes[t['planned']['reached']]} / {yes[t['verified']['reached']]} / {robust}"


def rig_lines(models: list) -> list[str]:
    """What a test rig must allow for the free-body optima, beside the band result (issue 28 §4)."""
    out = []
    for m in models:
        if "body_angle_range_deg" not in m or "body_band" not in m:
            continue
        lo, hi = m["body_angle_range_deg"]
        bb = m["body_band"]
        out.append(f"{m['name']}'s free-body optimum pitches the body from {lo:.0f}° to {hi:.0f}° on the guide "
                   f"({hi - lo:.0f}°): a rig must let the body turn freely through that range (no pitch stop, "
                   f"cable or cover in the way, the guide's carriage clear of the links); held within "
                   f"±{bb['band_deg']:g}° it jumps {_fmt(bb['jump_height_m'], 1e3)} mm"
                   f"{'' if bb['verified'] else ' (not verified)'}.")
    return ["", *[f"- {line}" for line in out]] if out else []


def comparison_markdown(result: dict) -> str:
    models = result["models"]
    lines = ["| | " + " | ".join(m["name"] for m in models) + " |", "|---|" + "---|" * len(models)]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(m) for m in models) + " |")

    row("jump height, CoG at apex [mm] (ours)", lambda m: _fmt(m["jump_height_m"], 1e3))
    if any("height_bound_m" in m for m in models):
        row("upper bound, any controller [mm] (the optimum's share)", lambda m: "–" if "height_bound_m" not in m
            else f"{_fmt(m['height_bound_m'], 1e3)} ({100 * m['height_to_bound_ratio']:.0f} %)")
    row("jump height [mm] (paper Table 3, simulation)",
        lambda m: _fmt(PAPER.get(m["name"], {}).get("jump_height_m"), 1e3, 0))
    row("jump height [mm] (paper Table 4, experiment)",
        lambda m: _fmt(PAPER.get(m["name"], {}).get("experiment_jump_height_m"), 1e3, 0))
    row(f"height ratio to {models[0]['name']} (ours)", lambda m: f"{m['height_ratio_to_first']:.3f}"
        + ("" if m.get("verified") and models[0].get("verified") else " (not verified)"))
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

    def flight(m):
        r = (m.get("verification") or {}).get("replay")
        if not r:
            return "–"
        stops = round(r["replay_stop_energy_J"], 3) + 0.0         # + 0.0: no "-0.000" for round-off
        return f"{r['replay_apex_inclination_deg']:.1f} / {stops:.3f}"
    row("open-loop replay: β at apex [deg] / energy into the stops [J]", flight)
    if any("tracking" in m for m in models):
        def tracked(m):
            t = m.get("tracking")
            if not t:
                return "–"
            h = t["nominal_apex_height_m"]
            return f"{_fmt(h, 1e3)} ({t['nominal_outcome'].replace(';', ', ')})"
        row("tracked by eq. (26), nominal robot: height [mm] (outcome)", tracked)

        def success(m):
            t = m.get("tracking")
            if not t or not t["trials"]:
                return "–"
            kinds = ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in t["failures"].items() if v)
            cell = f"{100 * t['success_rate']:.0f} % of {t['trials']}" + (f" ({kinds})" if kinds else "")
            h = t.get("successful_height")
            if h and h["n"]:
                cell += (f"; {_fmt(h['median_m'], 1e3)} / {_fmt(h['q05_m'], 1e3)} mm "
                         f"({_fmt(h['median_fraction'], 100, 0)} / {_fmt(h['q05_fraction'], 100, 0)} %)")
            return cell
        row("tracked under mismatch: success (failures); the successful trials' apex, median / 5th percentile "
            "[mm] (of the planned CoG rise)", success)
    if any("mujoco" in m for m in models):
        row("tracked in MuJoCo: height [mm], its soft / a stiff contact", lambda m: "–" if "mujoco" not in m else
            f"{_fmt(m['mujoco']['default_contact_apex_height_m'], 1e3)} / "
            f"{_fmt(m['mujoco']['stiff_contact_apex_height_m'], 1e3)}")
    if any("body_band" in m for m in models):
        band = next(m["body_band"]["band_deg"] for m in models if "body_band" in m)
        row(f"height with the body held within ±{band:g}° [mm]", lambda m: "–" if "body_band" not in m else
            _fmt(m["body_band"]["jump_height_m"], 1e3) + ("" if m["body_band"]["verified"] else " (not verified)"))
        b0 = models[0].get("body_band", {}).get("jump_height_m")
        b0_ok = models[0].get("body_band", {}).get("verified")
        row(f"height ratio to {models[0]['name']}, body within ±{band:g}°", lambda m: "–" if not b0 or
            "body_band" not in m else f"{m['body_band']['jump_height_m'] / b0:.3f}"
            + ("" if b0_ok and m["body_band"]["verified"] else " (not verified)"))
    if any("landing" in m for m in models):
        _landing_rows(models, row)
    row("verification", lambda m: "passed" if m.get("verified") else
        ("FAILED: " + ", ".join(m.get("verification", {}).get("failed_checks", [])) if m.get("verification")
         else ("solve failed" if not m.get("success") else "not run")))
    row("trust level: planned / verified on the model / robust (mismatched robots)", trust_cell)
    row("IPOPT time, all guesses [s] (winner's iterations)",
        lambda m: f"{m['solve_time_s']:.1f} ({m['iterations']})")
    lines += rig_lines(models)
    lines += decomposition_lines(result)
    prov = result.get("provenance")
    if prov:
        lines.append("")
        lines.append(f"Configs {', '.join(prov['configs'])}; mesh {prov['mesh']}; commit {prov['commit']}; "
                     f"{prov['date']}. A model whose optimum fails its verification is marked, and its "
                     "height ratio is not a result.")
        if prov.get("fingerprint"):
            lines.append("")
            lines.append(f"Fingerprint `{prov['fingerprint']}` of the resolved configs and of the code of the "
                         f"{', '.join(RESULT_WINGS)} wings and of {', '.join(RESULT_MODULES)} "
                         "(`jumpopt.app.provenance`); a fast test fails when it no longer matches the tree.")
    st = result.get("statics")
    if st:
        lines.append("")
        lines.append(f"Static power reduction by the thigh spring ({st['config']}, §III): max "
                     f"{100 * st['max_reduction']:.1f} % at knee {st['max_reduction_knee_deg']:.0f}° (paper: "
                     f"{100 * PAPER_STATIC_REDUCTION:.0f} %), min {100 * st['min_reduction']:.1f} %.")
    return "\n".join(lines) + "\n"


#: the methods of the decomposition table, in its column order: (key in a model's entry, heading);
#: "" is the model's own (free-torque) optimum
DECOMPOSITION = (("baseline", "B-spline class, shooting"), ("bspline_collocation", "B-spline class, collocation"),
                 ("", "free torques, collocation"))

#: the figures of merit the decomposition shows per model, from each method's summary
METHOD_FIGURES = ("success", "verified", "jump_height_m", "inclination_deg", "peak_hip_torque_Nm",
                  "peak_knee_torque_Nm", "peak_spring_energy_J", "takeoff_time_s", "max_joint_range_excursion_deg")


def _landing_rows(models: list, row) -> None:
    """The landing rows (``--land``) through ``row(label, cell)``: the jump through touchdown and a landing to
    rest, per model."""
    def land(fn, digits=1, scale=1.0):
        def cell(m):
            la = m.get("landing")
            if not la or not la["success"]:
                return "–" if not la else "solve failed"
            v = fn(la)
            return (_fmt(v, scale, digits) if isinstance(v, float) else str(v)) + ("" if la["verified"] else
                                                                                   " (not verified)")
        return cell
    row("landing: apex of the jump that lands [mm] (price against the apex-only optimum); motor.rotor_inertia_kg_m2 "
        "(0: the paper's model; its effect: docs/landing.md)", land(
            lambda la: f"{la['price_of_landing']['landed_height_m'] * 1e3:.1f} "
                       f"({la['price_of_landing']['price_m'] * 1e3:+.1f}); {la['rotor_inertia_kg_m2']:g}"))
    row("landing: touchdown impulse L_z [N s] / impact loss [J] (share of K); peak ground force [N] (/ m g)", land(
        lambda la: f"{la['impulse_normal_N_s']:.3f} / {la['impact_energy_lost_J']:.3f} "
                   f"({100 * la['impact_loss_share_of_touchdown_kinetic']:.0f} %); {la['peak_ground_force_N']:.1f} "
                   f"({la['peak_ground_force_per_mg']:.2f})"))
    row("landing: peak hip / knee torque [Nm]; lowest CoG [mm]; time to rest [s]", land(
        lambda la: " / ".join(f"{v:.2f}" for v in la["peak_joint_torque_Nm"].values())
        + f"; {la['lowest_cog_m'] * 1e3:.1f}; {la['time_to_rest_s']:.3f}"))
    row("landing energy [J]: impact / motors absorb / spring stores", land(
        lambda la: f"{la['landing_energy_J']:.2f}: " + " / ".join(
            f"{100 * la['shares_of_landing_energy'][k]:.0f} %" for k in ("impact", "motors_absorbed",
                                                                        "spring_stored"))))


def decomposition_lines(result: dict) -> list[str]:
    """The gap to the paper decomposed (issue 14): per model the paper's Table 3, the paper's B-spline
    class by shooting (``--baseline-starts``) and by collocation (``--paper-class``), and free torques
    by collocation; heights, the height ratio to the first model, beta at the apex, peak torques, peak
    spring energy, takeoff time and how far the joints left the jump's ranges. Empty when neither
    B-spline run was made."""
    models = result["models"]
    cols = [k for k, _ in DECOMPOSITION if not k or any(k in m for m in models)]
    if len(cols) == 1:
        return []
    heads = ["paper, Table 3"]
    for k, h in DECOMPOSITION:
        if k in cols:
            b = models[0].get("baseline") if k == "baseline" else None
            heads.append(h + (f" ({b['starts']} starts, {b['budget']} simulations each)" if b else ""))
    lines = ["", "The gap to the paper, decomposed: the paper's control class (16 B-spline coefficients) solved "
             "two ways, against free torques.", "", "| | " + " | ".join(heads) + " |", "|---|" + "---|" * len(heads)]

    def run(m, k):
        d = m if not k else m.get(k)
        return d if d and d.get("success", True) and d.get("jump_height_m") is not None else None

    def row(label, m, paper, fmt):
        cells = [paper] + ["–" if run(m, k) is None else fmt(run(m, k)) for k in cols]
        lines.append(f"| {m['name']}: {label} | " + " | ".join(cells) + " |")

    def height(d):
        return _fmt(d["jump_height_m"], 1e3) + ("" if d.get("verified") in (True, None) else " (not verified)")
    for m in models:
        row("CoG apex [mm]", m, _fmt(PAPER.get(m["name"], {}).get("jump_height_m"), 1e3, 0), height)
    first = models[0]
    for m in models[1:]:
        pa, pb = (PAPER.get(x["name"], {}).get("jump_height_m") for x in (first, m))
        cells = ["–" if not pa or not pb else f"{pa / pb:.2f}"]
        for k in cols:
            a, b = run(first, k), run(m, k)
            cells.append("–" if a is None or b is None else f"{a['jump_height_m'] / b['jump_height_m']:.3f}")
        lines.append(f"| height ratio {first['name']} / {m['name']} | " + " | ".join(cells) + " |")
    for m in models:
        row("β at apex [deg]", m, _fmt(PAPER.get(m["name"], {}).get("inclination_deg"), 1, 2),
            lambda d: _fmt(d["inclination_deg"], 1, 2))
    for m in models:
        row("peak hip / knee torque [Nm]", m, "–",
            lambda d: f"{d['peak_hip_torque_Nm']:.2f} / {d['peak_knee_torque_Nm']:.2f}")
    for m in models:
        if m.get("peak_spring_energy_J"):
            row("peak spring energy [J]", m, "–", lambda d: f"{d['peak_spring_energy_J']:.3f}")
    for m in models:
        row("takeoff [s] / joints beyond the jump's ranges [deg]", m, "–",
            lambda d: f"{d['takeoff_time_s']:.3f} / {d.get('max_joint_range_excursion_deg', 0.0):.1f}")
    return lines


def _commit_id() -> str:
    here = Path(__file__).resolve().parent
    try:
        r = subprocess.run(["git", "-C", str(here), "rev-parse", "--short", "HEAD"], capture_output=True,
                           text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (r.stdout.strip() + ("+changes" if dirty else "")) if r.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def with_method(cfg: Config, method: str) -> Config:
    """``cfg`` with ``baseline.method`` set (how the paper's class is solved)."""
    return dataclasses.replace(cfg, baseline=dataclasses.replace(cfg.baseline, method=method))


#: the landing figures a model's entry carries (from the landing section of its jump-and-land summary)
LANDING_FIGURES = ("impulse_normal_N_s", "impact_energy_lost_J", "impact_loss_share_of_touchdown_kinetic",
                   "touchdown_cog_speed_m_per_s", "peak_ground_force_N", "peak_ground_force_per_mg",
                   "peak_joint_torque_Nm", "lowest_cog_m", "spring_energy_at_bottom_J", "landing_energy_J",
                   "shares_of_landing_energy", "motor_negative_work_J", "time_to_rest_s", "price_of_landing")


def _landing_entry(folder: Path, cfg: Config, progress: bool) -> dict:
    """The jump-and-land variant of ``cfg`` (the same robot) solved and verified into ``folder``."""
    from jumpopt.app.landing import solve_landing_into
    folder.mkdir()
    land_cfg = dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, task="jump_and_land"))
    summary, ls, _, verification = solve_landing_into(folder, land_cfg, progress=progress)
    sec = summary["landing"]
    if ls is None:                             # the jump it starts from failed
        return {"success": False, "verified": False, "failed_checks": [], "status": sec["status"]}
    return {"success": bool(ls.success), "verified": bool(verification is not None and verification.passed),
            "failed_checks": [] if verification is None else verification.failed_checks,
            "objective": sec["objective"], "rotor_inertia_kg_m2": sec["rotor_inertia_kg_m2"],
            **{k: sec.get(k) for k in LANDING_FIGURES}}


def compare(cfgs: list[Config], paths: list, out, force: bool = False, baseline_starts=None,
            progress: bool = True, gif: bool = True, track_trials: int | None = None,
            body_band_deg: float = 30.0, should_stop=None, paper_class: bool = False, land: bool = False) -> dict:
    """``jumpopt compare``: each config solved and verified into ``out/<name>``, its optimum tracked by
    the controller of eq. (26) (nominal and ``track_trials`` mismatched trials, default the config's
    ``tracking.trials``; 0: no tracking) into ``out/<name>/tracking``, and re-solved with the body
    angle held within +-``body_band_deg`` (0: not) into ``out/<name>/body_band``, and tracked in MuJoCo
    where the ``mujoco`` package is installed (``out/<name>/mujoco``); with ``paper_class`` the paper's
    B-spline class solved by collocation (``out/<name>/bspline_collocation``) and with
    ``baseline_starts`` by the shooting multistart (``out/<name>/baseline``), for the decomposition
    table (:func:`decomposition_lines`); with ``land`` the jump through touchdown and a landing to rest
    (``problem.task: jump_and_land``, the same robot) into ``out/<name>/landing`` (:mod:`jumpopt.app.landing`),
    for the landing rows; then the tables, the figures and the GIF. The whole folder
    is written at once (nothing on Ctrl-C).

    ``result["ok"]`` is True only when every model solved and passed its verification."""
    for c in cfgs:
        require_jump_task(c, "compare")
    slugs = [slug(c.name) for c in cfgs]
    dup = next((s for s in slugs if slugs.count(s) > 1), None)
    if dup is not None:
        names = [c.name for c in cfgs if slug(c.name) == dup]
        raise ConfigError(f"{paths[slugs.index(dup)]}: name = {names[-1]!r}: expected a name distinct from the "
                          f"other configs' (two would share the folder {dup}/)")
    result = write_result(out, force, lambda folder: _compare_into(folder, cfgs, paths, baseline_starts, progress, gif,
                                                                   track_trials, body_band_deg, should_stop,
                                                                   paper_class, land))
    if progress:
        print(f"-> {out}/comparison.json, comparison.md, motion_strips.png, fig11_comparison.png, jumps.gif")
    return result


def _compare_into(root: Path, cfgs, paths, baseline_starts, progress, gif, track_trials=None, body_band_deg=30.0,
                  should_stop=None, paper_class=False, land=False) -> dict:
    models, trajs = [], []
    for cfg, path in zip(cfgs, paths):
        sub = root / slug(cfg.name)
        sub.mkdir()
        run = solve_into(sub, cfg, progress=progress)
        entry = {"name": cfg.name, "config": str(path), **run.summary, "exit_status": run.exit_status}
        trials = cfg.tracking.trials if track_trials is None else track_trials
        tr = None
        if run.solution.success:
            # the plan as its result folder holds it (what jumpopt track and jumpopt mujoco read): one plan,
            # one answer, whichever command executes it
            _, plan = load_plan(sub)
            (sub / "tracking").mkdir()
            tr = track_into(sub / "tracking", cfg, plan, trials=trials, progress=progress,
                            should_stop=should_stop, verification=run.summary.get("verification"))
            entry["tracking"] = {"passed": tr["passed"], "nominal_passed": tr["nominal"]["passed"],
                                 "nominal_outcome": tr["nominal"]["failures"] or "success",
                                 "nominal_apex_height_m": tr["nominal"]["apex_height_m"],
                                 "nominal_apex_inclination_deg": tr["nominal"]["apex_inclination_deg"],
                                 "nominal_stop_energy_J": tr["nominal"]["stop_energy_J"],
                                 "trials": tr["trials"]["finished"], "success_rate": tr["trials"]["success_rate"],
                                 "failures": tr["trials"]["failures"], "interrupted": tr["interrupted"],
                                 "successful_height": (tr["trials"].get("tracked_height") or {}).get("successful"),
                                 "success_rate_at_height_fraction":
                                     tr["trials"].get("success_rate_at_height_fraction"),
                                 "min_height_fraction": tr["trials"]["min_height_fraction"]}
        entry["trust"] = tr["trust"] if tr is not None else run.summary["trust"]
        entry["exit_status"] = exit_for_level(entry["trust"]["level"], "robust" if tr is not None and trials
                                              else "verified")
        if run.solution.success and mujoco_available():
            (sub / "mujoco").mkdir()
            mj = mujoco_into(sub / "mujoco", cfg, plan, progress=progress)
            entry["mujoco"] = {"passed": mj["passed"], "plan_apex_height_m": mj["plan"]["apex_height_m"],
                               "default_contact_apex_height_m": mj["mujoco_default_contact"]["apex_height_m"],
                               "stiff_contact_apex_height_m": mj["mujoco_stiff_contact"]["apex_height_m"],
                               "default_contact_inclination_deg": mj["mujoco_default_contact"]["apex_inclination_deg"],
                               "stiff_contact_inclination_deg": mj["mujoco_stiff_contact"]["apex_inclination_deg"]}
        if body_band_deg and body_band_deg > 0:
            band = body_band_deg * DEG
            held = dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, body_angle_min=-band,
                                                                        body_angle_max=band))
            (sub / "body_band").mkdir()
            bb = solve_into(sub / "body_band", held, progress=progress)
            entry["body_band"] = {"band_deg": body_band_deg, "success": bb.solution.success,
                                  "verified": bb.summary.get("verified"),
                                  "jump_height_m": bb.summary["jump_height_m"],
                                  "inclination_deg": bb.summary["inclination_deg"]}
        if land:
            entry["landing"] = _landing_entry(sub / "landing", cfg, progress)
        if paper_class:
            (sub / "bspline_collocation").mkdir()
            t0 = time.perf_counter()
            bc = baseline_into(sub / "bspline_collocation", with_method(cfg, "collocation"), progress=progress)
            entry["bspline_collocation"] = {**{k: bc.get(k) for k in METHOD_FIGURES},
                                            "wall_time_s": time.perf_counter() - t0}
        if baseline_starts:
            (sub / "baseline").mkdir()
            b = baseline_into(sub / "baseline", with_method(cfg, "shooting"), starts=baseline_starts,
                              progress=progress, should_stop=should_stop)
            entry["baseline"] = {**{k: b.get(k) for k in METHOD_FIGURES + (
                "starts", "successful_starts", "distinct_optima", "stop_reasons", "simulations", "wall_time_s",
                "gradient")}, "budget": cfg.baseline.max_simulations_per_start}
        models.append(entry)
        trajs.append(run.trajectory)
    h0 = models[0]["jump_height_m"]
    for m in models:
        m["height_ratio_to_first"] = m["jump_height_m"] / h0
    meshes = sorted({f"{m['scheme']} {m['stance_intervals']}+{m['flight_intervals']}" for m in models})
    result = {"models": models, "ok": all(m["exit_status"] == 0 for m in models),
              "exit_status": max(m["exit_status"] for m in models),
              "provenance": {"configs": [str(p) for p in paths], "mesh": ", ".join(meshes), "commit": _commit_id(),
                             "fingerprint": fingerprint(paths),
                             "date": time.strftime("%Y-%m-%d")}}
    spring_cfg = next((c for c in cfgs if c.robot.spring is not None), None)
    if spring_cfg is not None:
        st = static_power_analysis(spring_cfg)
        result["statics"] = {"config": spring_cfg.name, "max_reduction": st.max_reduction,
                             "min_reduction": st.min_reduction, "max_reduction_knee_deg": st.max_reduction_knee_deg}
    write_json(root / "comparison.json", result)
    atomic_write_text(root / "comparison.md", "# Model comparison\n\n" + comparison_markdown(result))
    labels = [c.name for c in cfgs]
    fig, _ = plot_strips(trajs, labels)
    save_figure(fig, root / "motion_strips.png")
    plt.close(fig)
    fig, _ = plot_comparison(trajs, labels)
    save_figure(fig, root / "fig11_comparison.png")
    plt.close(fig)
    if gif:
        animate(trajs, labels, root / "jumps.gif")
    if progress:
        print(comparison_markdown(result))
    return result
