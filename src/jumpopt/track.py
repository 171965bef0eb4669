"""``jumpopt track``: a solved jump executed by the tracking controller, nominal and under mismatch.

Reads a result folder of ``jumpopt solve`` (or one model's folder of ``jumpopt compare``): its
``resolved_config.yaml`` and ``trajectory.csv``. Writes into a fresh folder:

* ``tracking.json``: the controller (gains, period, delay), the mismatch bands, the nominal tracked
  jump against the plan with its checks, the trials' success rate, median and 5-95 % quantiles of the
  outcome, the failure kinds and their counts, and the verdict;
* ``trials.csv``: one row per trial (nominal first), its outcome and its drawn parameters;
* ``tracking.png`` (plan against tracked joint angles and torques, the nominal trial) and
  ``heights.png`` (the trials' apex heights against the plan and the paper's experiment).

Exit status (:data:`jumpopt.commands.EXIT`): 0 when the nominal jump meets its checks and the success
rate reaches ``tracking.min_success_rate``; 3 otherwise; 130 interrupted (the finished trials are kept,
marked ``"interrupted": true``).
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt

from .config import Config, ConfigError, load_config
from .model import Robot
from .parallel import run_tasks
from .plot_tracking import plot_heights, plot_tracking
from .result_files import read_trajectory_csv, write_config
from .results import save_figure, write_csv, write_json, write_result
from .tracking import FAILURE_MEANING, Reference, nominal_checks, run_trial, summarize_trials, trial_gains, trial_row
from .trajectory import JumpTrajectory

#: trials.csv's leading columns (the drawn parameters follow, by name)
TRIAL_COLUMNS = ["trial", "success", "failures", "status", "takeoff_time_s", "apex_time_s", "apex_height_m",
                 "apex_inclination_deg", "apex_toe_clearance_m", "highest_cog_m", "stop_energy_J",
                 "range_excursion_deg", "stance_joint_error_max_deg", "stance_joint_error_rms_deg",
                 "flight_joint_error_max_deg", "flight_joint_error_rms_deg", "peak_command_Nm", "saturated_share"]


def load_plan(result_dir) -> tuple[Config, JumpTrajectory]:
    """The config and the planned jump of a result folder."""
    d = Path(result_dir)
    cfg_file = d / "resolved_config.yaml"
    if not cfg_file.is_file():
        raise ConfigError(f"RESULT_DIR = {str(result_dir)!r}: expected a result folder of jumpopt solve "
                          "(resolved_config.yaml and trajectory.csv)")
    cfg = load_config(cfg_file)
    data = read_trajectory_csv(d, what="RESULT_DIR")
    return cfg, JumpTrajectory.from_table(data, Robot(cfg.robot))


def track_plan(cfg: Config, plan: JumpTrajectory, trials: int | None = None, seed: int | None = None,
               workers: int | None = None, scheduler=None, progress: bool = True, should_stop=None) -> dict:
    """The nominal tracked jump and ``trials`` mismatched ones; returns what ``tracking.json`` holds plus
    the nominal :class:`~jumpopt.tracking.Trial` (key ``"_nominal"``) and the rows (``"_rows"``)."""
    st = cfg.tracking
    trials = st.trials if trials is None else trials
    seed = st.seed if seed is None else seed
    workers = st.workers if workers is None else workers
    robot = Robot(cfg.robot)
    ref = Reference.from_trajectory(plan, st.controller.sample_time, robot)
    t0 = time.perf_counter()
    nom = run_trial(cfg, ref, None)
    checks = nominal_checks(nom.row, ref, st)
    rows, interrupted = [], False
    if trials > 0 and not (should_stop is not None and should_stop()):
        rows, interrupted = run_tasks(
            trial_row, [(cfg, ref, i, seed) for i in range(trials)], workers=workers, scheduler=scheduler,
            progress=f"{cfg.name}: tracking trials" if progress else None, unit="trial",
            postfix=lambda rs: {"success": f"{sum(r['success'] for r in rs)}/{len(rs)}"}, should_stop=should_stop)
    rows.sort(key=lambda r: r["trial"])
    summary = summarize_trials(rows, trials)
    nominal_ok = all(c["passed"] for c in checks.values())
    rate_ok = trials == 0 or (summary["success_rate"] is not None and summary["success_rate"] >= st.min_success_rate)
    gains = trial_gains(cfg)
    c = st.controller
    out = {
        "config": cfg.name, "plan": {**ref.apex, "takeoff_time_s": ref.t_takeoff, "apex_time_s": ref.t_end},
        "controller": {"law": "eq. (26): tau = tau_ff + Kp (theta_ref - theta) + Kd (dtheta_ref - dtheta), "
                              "zero-order hold, on the plan of the phase the robot is in",
                       "sample_time_s": c.sample_time, "measurement_delay_s": c.delay, "bandwidth_Hz": c.bandwidth,
                       "damping_ratio": c.damping_ratio, "torque_margin": c.torque_margin, **gains.to_dict()},
        "nominal": {"passed": nominal_ok, "checks": checks,
                    **{k: v for k, v in nom.row.items() if k != "trial"}},
        "trials": {**summary, "seed": seed, "workers": workers, "scheduler": str(scheduler) if scheduler else None,
                   "mismatch": _mismatch_dict(cfg), "failure_kinds": FAILURE_MEANING,
                   "min_success_rate": st.min_success_rate, "passed": bool(rate_ok)},
        "passed": bool(nominal_ok and rate_ok and not interrupted), "interrupted": interrupted,
        "wall_time_s": time.perf_counter() - t0,
        "_nominal": nom, "_rows": rows, "_reference": ref,
    }
    return out


def _mismatch_dict(cfg: Config) -> dict:
    from dataclasses import fields
    mm = cfg.tracking.mismatch
    return {f.metadata["key"]: getattr(mm, f.name) / f.metadata["scale"] for f in fields(mm)}


def track_into(folder: Path, cfg: Config, plan: JumpTrajectory, trials=None, seed=None, workers=None,
               scheduler=None, progress: bool = True, should_stop=None) -> dict:
    """:func:`track_plan`, its files written into ``folder`` (which exists)."""
    res = track_plan(cfg, plan, trials, seed, workers, scheduler, progress, should_stop)
    nom, rows, ref = res.pop("_nominal"), res.pop("_rows"), res.pop("_reference")
    extra = sorted({k for r in [nom.row, *rows] for k in r} - set(TRIAL_COLUMNS))
    cols = TRIAL_COLUMNS + extra
    write_csv(folder / "trials.csv", cols, [[r.get(k) for k in cols] for r in [nom.row, *rows]])
    write_json(folder / "tracking.json", res)
    fig, _ = plot_tracking(plan, nom, ref, title=f"{cfg.name}: plan against the tracked jump (nominal robot)")
    save_figure(fig, folder / "tracking.png")
    plt.close(fig)
    fig, _ = plot_heights(res, rows, cfg.name)
    save_figure(fig, folder / "heights.png")
    plt.close(fig)
    write_config(folder, cfg)
    if progress:
        print_tracking(res)
    return res


def run_track(result_dir, out=None, force: bool = False, trials=None, seed=None, workers=None, scheduler=None,
              progress: bool = True, should_stop=None) -> dict:
    """``jumpopt track``: the plan of ``result_dir`` tracked, into ``out`` (default ``result_dir/tracking``)."""
    cfg, plan = load_plan(result_dir)
    out = Path(out) if out else Path(result_dir) / "tracking"
    res = write_result(out, force, lambda folder: track_into(folder, cfg, plan, trials, seed, workers, scheduler,
                                                             progress, should_stop))
    if progress:
        print(f"  -> {out}/tracking.json, trials.csv, tracking.png, heights.png")
    return res


def _mm(v):
    return "-" if v is None else f"{v * 1e3:.1f}"


def print_tracking(res: dict) -> None:
    n, p = res["nominal"], res["plan"]
    print(f"  {res['config']}: tracked (eq. 26, {res['controller']['sample_time_s'] * 1e3:g} ms, Kp "
          f"{res['controller']['hip_kp_Nm_per_rad']:.2f}/{res['controller']['knee_kp_Nm_per_rad']:.2f} Nm/rad)")
    beta = "-" if n["apex_inclination_deg"] is None else f"{n['apex_inclination_deg']:.1f}"
    print(f"  nominal: {n['failures'] or 'success'}; apex {_mm(n['apex_height_m'])} mm (plan "
          f"{p['apex_height_m'] * 1e3:.1f}), beta {beta} deg (plan {p['apex_inclination_deg']:.1f}), toe "
          f"{_mm(n['apex_toe_clearance_m'])} mm (plan {p['apex_toe_clearance_m'] * 1e3:.1f}), stops "
          f"{n['stop_energy_J'] * 1e3:.1f} mJ: {'PASSED' if n['passed'] else 'FAILED'}")
    t = res["trials"]
    if t["finished"]:
        h = t["apex_height_m"]
        hs = "-" if h is None else f"{h['median'] * 1e3:.1f} mm ({h['q05'] * 1e3:.1f} ... {h['q95'] * 1e3:.1f})"
        kinds = ", ".join(f"{k} {v}" for k, v in t["failures"].items() if v) or "none"
        print(f"  mismatch: {t['successes']}/{t['finished']} trials succeed ({100 * t['success_rate']:.0f} %, "
              f"needed {100 * t['min_success_rate']:.0f} %); apex height {hs}; failures: {kinds}")
