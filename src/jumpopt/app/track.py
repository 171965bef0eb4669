"""``jumpopt track``: a solved jump executed by the tracking controller, nominal and under mismatch.

Reads a result folder of ``jumpopt solve`` (or one model's folder of ``jumpopt compare``): its
``resolved_config.yaml`` and ``trajectory.csv``. Writes into a fresh folder:

* ``tracking.json``: the controller (gains, period, delay), the mismatch bands, the nominal tracked
  jump against the plan with its checks, the trials' success rate and the height it comes with (median
  and 5th percentile, over all trials and over the successful ones, in m and as a share of the plan's CoG
  rise; the rate at 50 / 80 / 90 % of that rise; whether the heights are bimodal), median and 5-95 %
  quantiles of the outcome, the failure kinds and their counts, and the verdict;
* ``trials.csv``: one row per trial (nominal first), its outcome and its drawn parameters;
* ``tracking.png`` (plan against tracked joint angles and torques, the nominal trial) and
  ``heights.png`` (the trials' apex heights against the plan and the paper's experiment).

A hop folder (``problem.task: hop``, its ``hop.csv``) is tracked as a series of hops from its apex
(:func:`jumpopt.app.hop.run_track_hops`: ``hops.json``, ``hops.csv``, ``hops.png``; ``--hops``).

A jump-and-land folder (``problem.task: jump_and_land``, its ``landing.csv``:
:func:`~jumpopt.app.landing.is_landing_folder`) is tracked as a whole motion, through the touchdown and the
landing (:func:`~jumpopt.app.landing.load_motion`; the plan's impulse from its ``summary.json``): tracking.json
gains the plan's and the nominal robot's landing numbers and the landing's failure kinds, trials.csv the
landing columns (:data:`LANDING_TRIAL_COLUMNS`), tracking.png the whole motion.

Exit status (:mod:`jumpopt.app.exit_status`), by the trust level reached (:mod:`jumpopt.check.trust`):
0 robust (the plan verified, the nominal tracked jump within its checks, and at least
``verification.min_robust_success`` of the mismatched robots succeed); 4 verified on the model but not robust;
3 not verified (the plan's ``summary.json`` has no passed verification, or the nominal tracked jump fails its
checks); 130 interrupted (the finished trials are kept, marked ``"interrupted": true``).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import save_figure, write_csv, write_json
from jumpopt.app.jump_files import read_trajectory_csv, write_config
from jumpopt.app.result_folder import write_result
from jumpopt.check.tracking import track_plan
from jumpopt.check.trust import level_text, trust
from jumpopt.config.schema import Config, ConfigError, load_config
from jumpopt.jump.trajectory import JumpTrajectory, MotionTrajectory
from jumpopt.plots.tracking import plot_heights, plot_tracking
from jumpopt.robot.model import robot_of
from jumpopt.sim.trials import BIMODAL_SHARE, LANDING_ROW_KEYS, LOW_FRACTION, NEAR_PLAN

#: trials.csv's leading columns (the drawn parameters follow, by name)
TRIAL_COLUMNS = ["trial", "success", "failures", "status", "takeoff_time_s", "apex_time_s", "apex_height_m",
                 "rise_fraction", "apex_inclination_deg", "apex_toe_clearance_m", "highest_cog_m", "stop_energy_J",
                 "range_excursion_deg", "stance_joint_error_max_deg", "stance_joint_error_rms_deg",
                 "flight_joint_error_max_deg", "flight_joint_error_rms_deg", "peak_command_Nm", "saturated_share"]
#: a whole motion's trials.csv: these after TRIAL_COLUMNS (then the drawn parameters)
LANDING_TRIAL_COLUMNS = list(LANDING_ROW_KEYS)


def plan_verification(result_dir) -> dict | None:
    """The verification of a result folder's plan (its ``summary.json``), None where it has none."""
    path = Path(result_dir) / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    v = summary.get("verification") if isinstance(summary, dict) else None
    return v if isinstance(v, dict) and isinstance(v.get("passed"), bool) and "failed_checks" in v else None


def load_plan(result_dir) -> tuple[Config, JumpTrajectory]:
    """The config and the planned jump of a result folder."""
    d = Path(result_dir)
    cfg_file = d / "resolved_config.yaml"
    if not cfg_file.is_file():
        raise ConfigError(f"RESULT_DIR = {str(result_dir)!r}: expected a result folder of jumpopt solve "
                          "(resolved_config.yaml and trajectory.csv)")
    cfg = load_config(cfg_file)
    data = read_trajectory_csv(d, what="RESULT_DIR", problem=cfg.problem)    # checked whole, its durations too
    return cfg, JumpTrajectory.from_table(data, robot_of(cfg.robot))


def plan_impulse(result_dir) -> list | None:
    """A jump-and-land folder's planned touchdown impulse [L_x, L_z, L_guide] (its ``summary.json``), or None."""
    try:
        lam = json.loads((Path(result_dir) / "summary.json").read_text())["landing"]["impulse_N_s"]
        return [float(v) for v in lam] if len(lam) == 3 else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


class _WholeMotion:
    """A :class:`MotionTrajectory` as :func:`plot_tracking` reads a plan: one grid over the whole motion."""

    def __init__(self, motion: MotionTrajectory):
        self.motion = motion

    def grid(self, n_stance: int, n_flight: int) -> np.ndarray:
        return self.motion.grid(n_stance, n_flight, n_stance)[0]

    def sample(self, t) -> dict:
        return self.motion.sample(t)


def track_into(folder: Path, cfg: Config, plan: JumpTrajectory | MotionTrajectory, trials=None, seed=None,
               workers=None, scheduler=None, progress: bool = True, should_stop=None, verification=None,
               impulse=None) -> dict:
    """:func:`track_plan`, its files written into ``folder`` (which exists). ``verification``: the plan's
    (its ``summary.json``'s), for the trust level (:mod:`jumpopt.check.trust`); None: not verified. A
    :class:`MotionTrajectory`: the whole motion (``impulse``: the plan's touchdown impulse)."""
    res = track_plan(cfg, plan, trials, seed, workers, scheduler, progress, should_stop, impulse=impulse)
    res["trust"] = trust(True, verification, res)
    nom, rows, ref = res.pop("_nominal"), res.pop("_rows"), res.pop("_reference")
    lead = TRIAL_COLUMNS + (LANDING_TRIAL_COLUMNS if ref.has_landing else [])
    extra = sorted({k for r in [nom.row, *rows] for k in r} - set(lead))
    cols = lead + extra
    write_csv(folder / "trials.csv", cols, [[r.get(k) for k in cols] for r in [nom.row, *rows]])
    write_json(folder / "tracking.json", res)
    motion = isinstance(plan, MotionTrajectory)
    fig, _ = plot_tracking(_WholeMotion(plan) if motion else plan, nom, ref,
                           title=f"{cfg.name}: plan against the tracked {'motion' if motion else 'jump'} "
                                 "(nominal robot)")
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
              progress: bool = True, should_stop=None, hops=None) -> dict:
    """``jumpopt track``: the plan of ``result_dir`` tracked, into ``out`` (default ``result_dir/tracking``); a
    jump-and-land folder's whole motion, through its landing; a hop folder's series of ``hops`` hops
    (:func:`jumpopt.app.hop.run_track_hops`)."""
    from jumpopt.app.hop import is_hop_folder, run_track_hops
    from jumpopt.app.landing import is_landing_folder, load_motion
    if is_hop_folder(result_dir):
        return run_track_hops(result_dir, out, force, hops, trials, seed, workers, scheduler, progress, should_stop)
    if hops is not None:
        raise ConfigError(f"--hops = {hops}: a hop series needs a hop folder (problem.task: hop); "
                          f"{str(result_dir)!r} holds no hop.csv")
    impulse = None
    if is_landing_folder(result_dir):
        cfg, plan = load_motion(result_dir)
        impulse = plan_impulse(result_dir)
    else:
        cfg, plan = load_plan(result_dir)
    out = Path(out) if out else Path(result_dir) / "tracking"
    verification = plan_verification(result_dir)
    res = write_result(out, force, lambda folder: track_into(folder, cfg, plan, trials, seed, workers, scheduler,
                                                             progress, should_stop, verification, impulse))
    if progress:
        print(f"  -> {out}/tracking.json, trials.csv, tracking.png, heights.png")
    return res


def _mm(v):
    return "-" if v is None else f"{v * 1e3:.1f}"


def _num(v, fmt="{:.3f}"):
    return "-" if v is None else fmt.format(v)


def landing_line(n: dict, plan: dict) -> str:
    """The nominal robot's landing against the plan's (tracking.json's ``nominal`` and ``plan.landing``)."""
    return (f"landing: {n['status']}; touchdown {_num(n.get('touchdown_time_s'))} s (plan "
            f"{plan['touchdown_time_s']:.3f}), impulse {_num(n.get('impulse_normal_N_s'))} N s (plan "
            f"{plan['impulse_normal_N_s']:.3f}), peak ground force "
            f"{_num(n.get('landing_peak_ground_force_per_mg'), '{:.2f}')} m g (plan "
            f"{plan['peak_ground_force_per_mg']:.2f}), lowest CoG {_mm(n.get('lowest_cog_m'))} mm (plan "
            f"{plan['lowest_cog_m'] * 1e3:.1f}), stops {_mm(n.get('landing_stop_energy_J'))} mJ")


def print_tracking(res: dict) -> None:
    n, p = res["nominal"], res["plan"]
    print(f"  {res['config']}: tracked (eq. 26, {res['controller']['sample_time_s'] * 1e3:g} ms, Kp "
          f"{res['controller']['hip_kp_Nm_per_rad']:.2f}/{res['controller']['knee_kp_Nm_per_rad']:.2f} Nm/rad)")
    beta = "-" if n["apex_inclination_deg"] is None else f"{n['apex_inclination_deg']:.1f}"
    print(f"  nominal: {n['failures'] or 'success'}; apex {_mm(n['apex_height_m'])} mm (plan "
          f"{p['apex_height_m'] * 1e3:.1f}), beta {beta} deg (plan {p['apex_inclination_deg']:.1f}), toe "
          f"{_mm(n['apex_toe_clearance_m'])} mm (plan {p['apex_toe_clearance_m'] * 1e3:.1f}), stops "
          f"{n['stop_energy_J'] * 1e3:.1f} mJ: {'PASSED' if n['passed'] else 'FAILED'}")
    if "landing" in p:
        print("  " + landing_line(n, p["landing"]))
    t = res["trials"]
    if t["finished"]:
        kinds = ", ".join(f"{k} {v}" for k, v in t["failures"].items() if v) or "none"
        short = f", at least {100 * t['min_height_fraction']:.0f} % of the planned rise" \
            if t.get("min_height_fraction") else ""
        print(f"  mismatch: {t['successes']}/{t['finished']} trials succeed{short} "
              f"({100 * t['success_rate']:.0f} %, needed {100 * t['min_robust_success']:.0f} %); failures: {kinds}")
        for line in height_lines(t):
            print("    " + line)
        la = t.get("landing_after_a_successful_jump")
        if la:
            lk = ", ".join(f"{k} {v}" for k, v in la["failures"].items() if v) or "none"
            print(f"    landing: {la['landed']} of the {la['jumps_succeeded']} robots whose jump succeeded land "
                  f"({_pc(la['rate'])}); their landing failures: {lk}")
    if "trust" in res:
        print(f"  trust: {level_text(res['trust'])}")


def _pc(v):
    return "-" if v is None else f"{100 * v:.0f} %"


def _median_q05(s: dict) -> str:
    """'median X mm (F of the planned rise), 5th percentile Y mm (G)' of a tracked_height block."""
    if not s["n"]:
        return "none"
    return (f"median {_mm(s['median_m'])} mm ({_pc(s['median_fraction'])} of the planned rise), 5th percentile "
            f"{_mm(s['q05_m'])} mm ({_pc(s['q05_fraction'])})")


def height_lines(t: dict) -> list[str]:
    """The height a success rate comes with (tracking.json's ``trials``), as printed under it."""
    out = []
    th = t.get("tracked_height")
    if th:
        out.append(f"successful trials' apex: {_median_q05(th['successful'])}")
        out.append(f"all trials' height (one that ended before its apex at its highest CoG): {_median_q05(th['all'])}")
        at = t["success_rate_at_height_fraction"]
        out.append("success rate were a success to reach " + " / ".join(f"{float(f) * 100:.0f}" for f in at)
                   + " % of the planned rise (" + f"{th['plan_cog_rise_m'] * 1e3:.1f} mm): "
                   + " / ".join(_pc(v) for v in at.values()))
    h = t["apex_height_m"]
    if h is not None:
        line = (f"apex height of the {h['n']} trials reaching an apex: median {h['median'] * 1e3:.1f} mm, "
                f"5-95 % range {h['q05'] * 1e3:.1f} ... {h['q95'] * 1e3:.1f} mm")
        m = t.get("height_modes")
        if m:
            line += (f"; of all trials {_pc(m['near_plan_share'])} within {100 * NEAR_PLAN:g} % of the planned rise, "
                     f"{_pc(m['low_share'])} below {100 * LOW_FRACTION:g} % of it"
                     + (f": bimodal (both at least {100 * BIMODAL_SHARE:g} %)" if m["bimodal"] else ""))
        out.append(line)
    return out

