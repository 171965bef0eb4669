"""The tracking check: a planned jump executed by the controller of eq. (26) on the nominal robot and on
``trials`` mismatched ones (in this process, a pool or a Dask cluster), summarised into what
``tracking.json`` holds (:func:`track_plan`). The command around it: :mod:`jumpopt.app.track`.
"""

from __future__ import annotations

import time

from jumpopt.config.schema import Config
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Reference
from jumpopt.sim.trials import FAILURE_MEANING, nominal_checks, run_trial, summarize_trials, trial_gains, trial_row
from jumpopt.workers import run_tasks


def track_plan(cfg: Config, plan: JumpTrajectory, trials: int | None = None, seed: int | None = None,
               workers: int | None = None, scheduler=None, progress: bool = True, should_stop=None) -> dict:
    """The nominal tracked jump and ``trials`` mismatched ones; returns what ``tracking.json`` holds plus
    the nominal :class:`~jumpopt.sim.trials.Trial` (key ``"_nominal"``) and the rows (``"_rows"``)."""
    st = cfg.tracking
    trials = st.trials if trials is None else trials
    seed = st.seed if seed is None else seed
    workers = st.workers if workers is None else workers
    robot = robot_of(cfg.robot)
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
    summary = summarize_trials(rows, trials, ref.apex["apex_height_m"], ref.initial_cog_height)
    nominal_ok = all(c["passed"] for c in checks.values())
    need = cfg.verification.min_robust_success
    rate_ok = trials == 0 or (summary["success_rate"] is not None and summary["success_rate"] >= need)
    gains = trial_gains(cfg)
    c = st.controller
    out = {
        "config": cfg.name, "plan": {**ref.apex, "initial_cog_height_m": ref.initial_cog_height,
                                     "cog_rise_m": ref.apex["apex_height_m"] - ref.initial_cog_height,
                                     "takeoff_time_s": ref.t_takeoff, "apex_time_s": ref.t_end},
        "controller": {"law": "eq. (26): tau = tau_ff + Kp (theta_ref - theta) + Kd (dtheta_ref - dtheta), "
                              f"theta measured {c.delay * 1e3:g} ms old, held {c.sample_time * 1e3:g} ms "
                              f"(zero-order hold), saturated at {100 * c.torque_margin:g} % of the motor envelope; "
                              + ("the plan's stance until the plan's takeoff, then its flight (time-indexed, no "
                                 "contact sensor)" if c.phase_source == "plan" else
                                 "on the plan of the phase the robot is in (a contact sensor)"),
                       "sample_time_s": c.sample_time, "measurement_delay_s": c.delay, "bandwidth_Hz": c.bandwidth,
                       "damping_ratio": c.damping_ratio, "torque_margin": c.torque_margin, **gains.to_dict()},
        "nominal": {"passed": nominal_ok, "checks": checks,
                    **{k: v for k, v in nom.row.items() if k != "trial"}},
        "trials": {**summary, "seed": seed, "workers": workers, "scheduler": str(scheduler) if scheduler else None,
                   "mismatch": _mismatch_dict(cfg), "failure_kinds": FAILURE_MEANING,
                   "min_robust_success": need, "min_height_fraction": st.min_height_fraction,
                   "passed": bool(rate_ok)},
        "passed": bool(nominal_ok and rate_ok and not interrupted), "interrupted": interrupted,
        "wall_time_s": time.perf_counter() - t0,
        "_nominal": nom, "_rows": rows, "_reference": ref,
    }
    return out


def _mismatch_dict(cfg: Config) -> dict:
    from dataclasses import fields
    mm = cfg.tracking.mismatch
    return {f.metadata["key"]: getattr(mm, f.name) / f.metadata["scale"] for f in fields(mm)}

