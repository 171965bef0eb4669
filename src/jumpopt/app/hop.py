"""``jumpopt solve`` of ``problem.task: hop`` (issue 32): one period of a vertical hop, solved, verified and written.

The folder holds ``summary.json`` (its ``hop`` section: the period, the impact, each energy per hop and cost of
transport, the replay and the checks, the verdict as a solve's), ``hop.csv`` (the period, one row per sample of
each phase: t, phase, the states, the torques, f_z), ``hop.png`` (:func:`jumpopt.plots.hop.plot_hop`) and
``resolved_config.yaml``.

``jumpopt track`` of a hop folder (:func:`run_track_hops`) runs the tracked hop series of
:mod:`jumpopt.sim.hopping` from the plan's apex, ``tracking.hops`` hops (``--hops``), on the nominal robot and on
``tracking.trials`` mismatched ones, and writes ``hops.json`` (the plan, the controller, the nominal series hop by
hop with its apex drift and checks, the orbit's stability on the nominal robot
(:func:`~jumpopt.sim.hopping.touchdown_map`), the mismatched series' success rate and apexes per hop, the trust
level), ``hops.csv`` (one row per robot and hop) and ``hops.png`` (:func:`jumpopt.plots.hop.plot_hop_series`).
``jumpopt mujoco`` of a hop folder: :func:`jumpopt.app.mujoco.mujoco_hops_into`; ``export`` does not read a hop
folder yet.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import save_figure, write_csv, write_json
from jumpopt.app.jump_files import write_config
from jumpopt.check.hop import hop_checks
from jumpopt.check.trust import level_text, trust
from jumpopt.check.verify import Check, Verification
from jumpopt.config.schema import Config
from jumpopt.jump.hop import HopProblem, HopSolution, StartSolveFailed
from jumpopt.plots.hop import plot_hop, plot_hop_series
from jumpopt.robot.layout import CONTROL_NAMES, JOINTS, STATE_NAMES, U, X

HOP_COLUMNS = ["t", "phase", *STATE_NAMES, *CONTROL_NAMES, "f_z"]


def hop_rows(sol: HopSolution, n: int = 300) -> list:
    s = sol.sample(n)
    return [[float(t), p, *x, *u, float(f)] for t, p, x, u, f in zip(s["t"], s["phase"], s["x"], s["u"], s["f_z"])]


def hop_summary(cfg: Config, sol: HopSolution, check: bool = True) -> tuple[dict, Verification | None]:
    """The ``hop`` section of summary.json and the hop's verification (None when not checked or not solved)."""
    r = sol.robot
    s = sol.sample(200)
    stance = s["phase"] == "stance"
    out = {"objective": cfg.hop.objective, "status": sol.status, "success": sol.success,
           "apex_height_m": sol.apex_height_m, "period_s": sol.period_s,
           "durations_s": {n: float(sol.phase(n).T) for n in ("descent", "stance", "flight")},
           "periodicity_residual": sol.periodicity_residual(),
           "impulse_N_s": sol.impulse.tolist(), "impulse_components": ["L_x", "L_z", "L_guide"],
           "impact_energy_lost_J": sol.impact_energy_lost(),
           "peak_ground_force_N": float(s["f_z"][stance].max()),
           "peak_ground_force_per_mg": float(s["f_z"][stance].max() / (r.total_mass * r.g)),
           "lowest_cog_m": float(s["x"][:, X["z_G"]].min()),
           "peak_joint_torque_Nm": {j: float(np.abs(s["u"][:, U[t]]).max()) for j, t in zip(JOINTS, CONTROL_NAMES)},
           "spring_energy_peak_J": max(float(r.f_energy(x[X.q], 0 * x[X.dq])[2]) for x in s["x"]),
           "state_names": list(STATE_NAMES), "mesh": {"scheme": cfg.problem.scheme,
                                                      "intervals": {"descent": cfg.hop.descent_intervals,
                                                                    "stance": cfg.hop.stance_intervals,
                                                                    "flight": cfg.problem.flight_intervals}},
           "rotor_inertia_kg_m2": cfg.robot.motor.rotor_inertia, "attempts": sol.attempts,
           "attempts_note": "jump_height_m of an attempt: the apex the hop repeats (the jump solved first to start "
                            "from is not listed)"}
    if not (check and sol.success):
        from jumpopt.jump.hop import hop_energy
        if sol.success:
            out["energy"] = hop_energy(sol)
        return out, None
    numbers, checks = hop_checks(sol, cfg)
    out.update({"energy": numbers["energy"], "replay": numbers["replay"], "period_replay": numbers["period_replay"],
                "period_replay_note": numbers["period_replay_note"], "checks": checks})
    ver = Verification({"hop": True}, [Check(f"hop_{k}", **c) for k, c in checks.items()])
    return out, ver


def solve_hop_into(folder: Path, cfg: Config, check: bool = True, progress: bool = True, problem=None):
    """Solve the periodic hop (from the jump's optimum made into a hop), verify it and write the folder's files.
    Returns (summary, HopSolution, the problem, verification)."""
    from jumpopt.app.solve import _progress_printer
    hp = problem or HopProblem(cfg)
    if progress:
        print(f"{cfg.name}: periodic hop at a {cfg.hop.apex_height * 1e3:.0f} mm apex ({cfg.problem.scheme}, descent "
              f"{cfg.hop.descent_intervals} + stance {cfg.hop.stance_intervals} + flight {hp.n_flight} intervals), "
              f"objective {cfg.hop.objective}; first the jump it starts from (this config's mesh and controls):",
              flush=True)
    try:
        sol = hp.solve(progress=_progress_printer("  ") if progress else None)
    except StartSolveFailed as e:              # no optimum: a summary that says so (exit 1)
        summary = {"config": cfg.name, "task": "hop", "status": f"start_failed: {e.start.status}", "success": False,
                   "hop": {"status": str(e), "success": False}, "verification": None, "verified": False,
                   "trust": trust(False, None, None)}
        write_json(folder / "summary.json", summary)
        write_config(folder, cfg)
        if progress:
            print(f"  SOLVE FAILED: {e}")
        return summary, None, hp, None
    section, verification = hop_summary(cfg, sol, check)
    summary = {"config": cfg.name, "task": "hop", "status": sol.status, "success": bool(sol.success),
               "hop": section, "verification": None if verification is None else verification.to_dict(),
               "verified": bool(verification is not None and verification.passed),
               "trust": trust(sol.success, verification, None)}
    write_json(folder / "summary.json", summary)
    write_csv(folder / "hop.csv", HOP_COLUMNS, hop_rows(sol))
    write_config(folder, cfg)
    if sol.success and "energy" in section:
        fig, _ = plot_hop(sol, section["energy"], title=f"{cfg.name}: one period, apex to apex")
        save_figure(fig, folder / "hop.png")
        plt.close(fig)
    if progress:
        print_hop(section, verification)
    return summary, sol, hp, verification


def print_hop(s: dict, verification) -> None:
    a = s["attempts"][-1] if s["attempts"] else {}
    print(f"  hop ({s['objective']}): {s['status']}; apex {s['apex_height_m'] * 1e3:.1f} mm, period "
          f"{s['period_s']:.3f} s (descent {s['durations_s']['descent']:.3f}, stance {s['durations_s']['stance']:.3f}, "
          f"flight {s['durations_s']['flight']:.3f}), {a.get('iterations', 0)} it, {a.get('wall_time_s', 0):.1f} s")
    if not s["success"]:
        print("  SOLVE FAILED: no periodic hop")
        return
    e = s.get("energy")
    if e:
        cot = e["cost_of_transport"]
        print(f"  per hop: positive work {e['motor_positive_work_J']:.3f} J, negative {e['motor_negative_work_J']:.3f} "
              f"J, heat I²R {e['heat_J']:.2f} J, electrical (per motor max(0, P + I²R): no regeneration) "
              f"{e['electrical_no_regeneration_J']:.2f} J, impact {e['impact_energy_lost_J']:.3f} J")
        print(f"  cost of transport, energy / (m g h), h = the fall from the apex to touchdown "
              f"{e['fall_height_m'] * 1e3:.0f} mm: positive work {cot['positive_work']:.3f}, heat {cot['heat']:.2f}, "
              f"electrical {cot['electrical']:.2f}")
    print(f"  touchdown impulse L_z {s['impulse_N_s'][1]:.3f} N s; peak ground force {s['peak_ground_force_N']:.1f} N "
          f"({s['peak_ground_force_per_mg']:.2f} m g); periodicity residual {s['periodicity_residual']:.1e}")
    if verification is None:
        print("  verification skipped (--no-verify): this hop is not checked")
        return
    d = (s.get("period_replay") or {}).get("apex_drift")
    if d:
        print(f"  one period open loop from the apex (reported): apex {d['height_m'] * 1e3:+.1f} mm, joints "
              + ", ".join(f"{v:+.2f} deg" for v in d["joint_angles_deg"].values()))
    bad = verification.failed_checks
    print("  hop checks: " + ("PASSED" if not bad else "FAILED: " + ", ".join(bad)))


# -- jumpopt track of a hop folder: the tracked series -------------------------------------------------------------
def is_hop_folder(result_dir) -> bool:
    """Whether a result folder holds a periodic hop (its ``hop.csv``)."""
    return (Path(result_dir) / "hop.csv").is_file()


def load_hop_plan(result_dir):
    """(config, :class:`~jumpopt.jump.hop.HopPlan`, the plan's touchdown impulse or None) of a hop folder: the
    period from its ``hop.csv`` (checked whole: one line naming the row and the column otherwise)."""
    import csv
    import json

    from jumpopt.config.schema import ConfigError, load_config
    from jumpopt.jump.hop import PHASE_NAMES, HopPlan
    d = Path(result_dir)
    if not (d / "resolved_config.yaml").is_file():
        raise ConfigError(f"RESULT_DIR = {str(result_dir)!r}: expected a result folder of jumpopt solve "
                          "(resolved_config.yaml and hop.csv)")
    cfg = load_config(d / "resolved_config.yaml")
    where = f"RESULT_DIR = {str(result_dir)!r}: hop.csv"
    with open(d / "hop.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if not rows or rows[0] != HOP_COLUMNS:
        raise ConfigError(f"{where}: expected the header {','.join(HOP_COLUMNS)}")
    t, ph, x, u = [], [], [], []
    nx, nu = len(STATE_NAMES), len(CONTROL_NAMES)
    for i, r in enumerate(rows[1:], start=2):
        if len(r) != len(HOP_COLUMNS):
            raise ConfigError(f"{where} row {i}: {len(r)} cells, expected {len(HOP_COLUMNS)}")
        if r[1] not in PHASE_NAMES:
            raise ConfigError(f"{where} row {i}, column phase: {r[1]!r}, expected one of {', '.join(PHASE_NAMES)}")
        try:
            vals = [float(v) for v in (r[0], *r[2:])]
        except ValueError:
            raise ConfigError(f"{where} row {i}: a cell that is not a number") from None
        if not np.all(np.isfinite(vals)):
            raise ConfigError(f"{where} row {i}: a cell that is not finite")
        t.append(vals[0]), ph.append(r[1]), x.append(vals[1:1 + nx]), u.append(vals[1 + nx:1 + nx + nu])
    try:
        plan = HopPlan.from_table(t, ph, x, u)
    except ValueError as e:
        raise ConfigError(f"{where}: {e}") from None
    impulse = None
    try:
        lam = json.loads((d / "summary.json").read_text())["hop"]["impulse_N_s"]
        impulse = [float(v) for v in lam] if len(lam) == 3 else None
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return cfg, plan, impulse


def track_hops(cfg: Config, plan, hops=None, trials=None, seed=None, workers=None, scheduler=None,
               progress: bool = True, should_stop=None, impulse=None) -> dict:
    """The tracked series (module docstring) as ``hops.json`` holds it, plus the nominal
    :class:`~jumpopt.sim.hopping.HopSeries` (``"_nominal"``) and the trials' rows (``"_rows"``)."""
    import time

    from jumpopt.robot.model import robot_of
    from jumpopt.sim.hopping import (
        HOP_FAILURE_MEANING,
        SECTION,
        HopReference,
        apex_drift,
        apex_state,
        run_series,
        series_checks,
        series_row,
        summarize_series,
        touchdown_map,
    )
    from jumpopt.sim.trials import trial_gains
    from jumpopt.workers import run_tasks
    st = cfg.tracking
    hops = st.hops if hops is None else hops
    trials = st.trials if trials is None else trials
    seed = st.seed if seed is None else seed
    workers = st.workers if workers is None else workers
    robot = robot_of(cfg.robot)
    ref = HopReference.from_plan(plan, st.controller.sample_time, robot, impulse=impulse)
    t0 = time.perf_counter()
    if progress:
        print(f"{cfg.name}: {hops} tracked hops from the plan's {ref.plan['apex_height_m'] * 1e3:.1f} mm apex "
              f"(eq. 26 at {st.controller.sample_time * 1e3:g} ms, the contact switching the halves)", flush=True)
    nom = run_series(cfg, ref, hops)
    checks = series_checks(nom.row, ref, st)
    body = [float(np.rad2deg(apex_state(nom.result, h["apex_s"])[X["phi"]])) for h in nom.row["hops"]
            if h["apex_s"] is not None]
    if progress:
        print(f"  the orbit's multipliers: {2 * len(SECTION)} one-hop runs from the plan's touchdown state, each "
              "coordinate moved both ways", flush=True)
    stability = touchdown_map(cfg, ref)
    rows, interrupted = [], False
    if trials > 0 and not (should_stop is not None and should_stop()):
        rows, interrupted = run_tasks(
            series_row, [(cfg, ref, hops, i, seed) for i in range(trials)], workers=workers, scheduler=scheduler,
            progress=f"{cfg.name}: tracked hop series" if progress else None, unit="robot",
            postfix=lambda rs: {"all hops": f"{sum(r['success'] for r in rs)}/{len(rs)}"}, should_stop=should_stop)
    rows.sort(key=lambda r: r["trial"])
    summary = summarize_series(rows, hops)
    need = cfg.verification.min_robust_success
    rate_ok = trials == 0 or (summary["success_rate"] is not None and summary["success_rate"] >= need)
    nominal_ok = all(c["passed"] for c in checks.values())
    g = trial_gains(cfg)
    c = st.controller
    x0 = ref.start
    out = {"config": cfg.name, "hops": hops,
           "plan": {**ref.plan, "apex_body_angle_deg": float(np.rad2deg(x0[X["phi"]]))},
           "controller": {"law": "eq. (26): tau = tau_ff + Kp (theta_ref - theta) + Kd (dtheta_ref - dtheta), held "
                                 f"{c.sample_time * 1e3:g} ms, saturated at {100 * c.torque_margin:g} % of the motor "
                                 "envelope; the plan's stance from each touchdown, its flight up and descent from "
                                 "each takeoff, each on a clock started by the contact switch at its instant; in "
                                 "flight the hip on " + ("the thigh's angle to the vertical (phi + theta1)"
                                                         if c.hop_leg_angle == "world" else "its angle to the body"),
                          "hop_leg_angle": c.hop_leg_angle,
                          "sample_time_s": c.sample_time, "measurement_delay_s": c.delay, **g.to_dict()},
           "nominal": {"passed": nominal_ok, "checks": checks, **{k: v for k, v in nom.row.items() if k != "trial"},
                       "apex_drift": apex_drift(nom.row["hops"]), "apex_body_angle_deg": body},
           "stability": {**stability, "note": "the touchdown-to-touchdown map's Jacobian on the nominal robot under "
                                              "this controller, by central differences of one tracked hop; its "
                                              "eigenvalues are the orbit's Floquet multipliers (reported)"},
           "trials": {**summary, "requested": trials, "finished": len(rows), "seed": seed, "workers": workers,
                      "failure_kinds": HOP_FAILURE_MEANING, "min_robust_success": need, "passed": bool(rate_ok),
                      "success_means": f"all {hops} hops completed with no failure kind"},
           "passed": bool(nominal_ok and rate_ok and not interrupted), "interrupted": interrupted,
           "wall_time_s": time.perf_counter() - t0, "_nominal": nom, "_rows": rows}
    return out


def _series_columns():
    """hops.csv's columns: the robot, its series' verdict, then one hop's record
    (:data:`jumpopt.sim.hopping.SERIES_RECORD_COLUMNS`)."""
    from jumpopt.sim.hopping import SERIES_RECORD_COLUMNS as HC
    return ["trial", "series_success", "series_failures", *HC]


def track_hops_into(folder: Path, cfg: Config, plan, hops=None, trials=None, seed=None, workers=None, scheduler=None,
                    progress: bool = True, should_stop=None, impulse=None, verification=None) -> dict:
    """:func:`track_hops`, its files written into ``folder`` (which exists)."""
    res = track_hops(cfg, plan, hops, trials, seed, workers, scheduler, progress, should_stop, impulse)
    res["trust"] = trust(True, verification, res)
    nom, rows = res.pop("_nominal"), res.pop("_rows")
    cols = _series_columns()
    table = [[r["trial"], r["success"], r["failures"], *[h[k] for k in cols[3:]]]
             for r in [nom.row, *rows] for h in r["hops"]]
    write_csv(folder / "hops.csv", cols, table)
    write_json(folder / "hops.json", res)
    fig, _ = plot_hop_series(res, rows, title=f"{cfg.name}: tracked hops from the plan's apex")
    save_figure(fig, folder / "hops.png")
    plt.close(fig)
    write_config(folder, cfg)
    if progress:
        print_hop_series(res)
    return res


def run_track_hops(result_dir, out=None, force: bool = False, hops=None, trials=None, seed=None, workers=None,
                   scheduler=None, progress: bool = True, should_stop=None) -> dict:
    """``jumpopt track`` of a hop folder: its series tracked, into ``out`` (default ``result_dir/tracking``)."""
    from jumpopt.app.result_folder import write_result
    from jumpopt.app.track import plan_verification
    cfg, plan, impulse = load_hop_plan(result_dir)
    out = Path(out) if out else Path(result_dir) / "tracking"
    verification = plan_verification(result_dir)
    res = write_result(out, force, lambda folder: track_hops_into(folder, cfg, plan, hops, trials, seed, workers,
                                                                  scheduler, progress, should_stop, impulse,
                                                                  verification))
    if progress:
        print(f"  -> {out}/hops.json, hops.csv, hops.png")
    return res


def print_hop_series(res: dict) -> None:
    n, p = res["nominal"], res["plan"]
    hs = [h["apex_height_m"] for h in n["hops"] if h["apex_height_m"] is not None]
    print(f"  nominal robot: {n['hops_completed']}/{res['hops']} hops" + (f", ended by {n['failures']}"
                                                                          if n["failures"] else "")
          + ("; apexes " + ", ".join(f"{h * 1e3:.1f}" for h in hs) + f" mm (plan {p['apex_height_m'] * 1e3:.1f})"
             if hs else ""))
    d = n["apex_drift"]
    if d["max_abs_error_m"] is not None:
        print(f"  apex drift: largest |apex - plan| {d['max_abs_error_m'] * 1e3:.1f} mm at hop {d['max_abs_error_hop']}"
              + (f", mean change {d['mean_change_per_hop_m'] * 1e3:+.2f} mm per hop"
                 if d["mean_change_per_hop_m"] is not None else ""))
    s = res["stability"]
    if s.get("spectral_radius") is not None:
        dom = s["dominant"]
        lead = sorted(dom["vector"].items(), key=lambda kv: -abs(kv[1]))[:2]
        print(f"  the orbit under this controller: largest Floquet multiplier {dom['eigenvalue'][0]:+.2f}"
              + (f"{dom['eigenvalue'][1]:+.2f}i" if abs(dom["eigenvalue"][1]) > 1e-9 else "")
              + f" ({'stable' if s['stable'] else 'UNSTABLE'}), along " + ", ".join(k for k, _ in lead))
    t = res["trials"]
    if t["finished"]:
        print(f"  mismatched robots: {100 * t['success_rate']:.0f} % of {t['finished']} complete all {res['hops']} "
              "hops; still hopping after each hop: "
              + " ".join(f"{100 * a:.0f}" for a in t["still_hopping_after_hop"]) + " %")
    bad = [k for k, c in n["checks"].items() if not c["passed"]]
    print("  nominal series checks: " + ("PASSED" if not bad else "FAILED: " + ", ".join(
        f"{k} ({_fmt(n['checks'][k]['value'])} against {_fmt(n['checks'][k]['threshold'])})" for k in bad)))
    if "trust" in res:
        print(f"  trust: {level_text(res['trust'])}")


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
