"""The tracking check: a planned jump executed by the controller of eq. (26) on the nominal robot and on
``trials`` mismatched ones (in this process, a pool or a Dask cluster), summarised into what
``tracking.json`` holds (:func:`track_plan`). The command around it: :mod:`jumpopt.app.track`.

A whole motion (issue 31, a :class:`~jumpopt.jump.trajectory.MotionTrajectory`) is tracked through its landing:
the nominal robot must land too, its landing is reported against the plan's (``nominal.landing``), the plan's
landing figures join ``plan.landing``, and the failure counts include the landing's kinds.
"""

from __future__ import annotations

import time

from jumpopt.config.schema import Config
from jumpopt.jump.trajectory import JumpTrajectory, MotionTrajectory
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import TOUCHDOWN_PRELOAD, Reference
from jumpopt.sim.trials import (
    failure_kinds,
    failure_meaning,
    landing_against_plan,
    nominal_checks,
    run_trial,
    summarize_trials,
    trial_gains,
    trial_row,
)
from jumpopt.workers import run_tasks


def track_plan(cfg: Config, plan: JumpTrajectory | MotionTrajectory, trials: int | None = None,
               seed: int | None = None, workers: int | None = None, scheduler=None, progress: bool = True,
               should_stop=None, impulse=None) -> dict:
    """The nominal tracked jump and ``trials`` mismatched ones; returns what ``tracking.json`` holds plus
    the nominal :class:`~jumpopt.sim.trials.Trial` (key ``"_nominal"``) and the rows (``"_rows"``). A
    :class:`MotionTrajectory` is tracked through its landing (``impulse``: the plan's touchdown impulse, from
    its summary; default the impact law at its touchdown state)."""
    st = cfg.tracking
    trials = st.trials if trials is None else trials
    seed = st.seed if seed is None else seed
    workers = st.workers if workers is None else workers
    robot = robot_of(cfg.robot)
    ref = Reference.from_trajectory(plan, st.controller.sample_time, robot, impulse=impulse)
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
    summary = summarize_trials(rows, trials, ref.apex["apex_height_m"], ref.initial_cog_height,
                               kinds=failure_kinds(ref))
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
                   "mismatch": _mismatch_dict(cfg), "failure_kinds": failure_meaning(ref),
                   "min_robust_success": need, "min_height_fraction": st.min_height_fraction,
                   "passed": bool(rate_ok)},
        "passed": bool(nominal_ok and rate_ok and not interrupted), "interrupted": interrupted,
        "wall_time_s": time.perf_counter() - t0,
        "_nominal": nom, "_rows": rows, "_reference": ref,
    }
    if ref.has_landing:
        out["plan"].update({"touchdown_time_s": ref.t_touchdown, "rest_time_s": ref.t_rest, "landing": ref.landing})
        out["nominal"]["landing"] = {**landing_against_plan(nom.row, ref), "landing_tick": nom.controller.landing_tick,
                                     "note": "tracked - plan (impulse: per the touchdown momentum); judged: landed, "
                                             "impulse_error (tracking.max_impulse_error_percent), "
                                             "landing_stop_energy_J"}
        out["controller"]["landing"] = (
            "on contact: the plan's landing on its own clock from the first tick the robot is seen in landing "
            f"(a contact sensor); the flight's feed-forward takes the landing's first torque "
            f"{1e3 * TOUCHDOWN_PRELOAD:g} ms before the plan's touchdown (inferred)")
    return out


def _mismatch_dict(cfg: Config) -> dict:
    from dataclasses import fields
    mm = cfg.tracking.mismatch
    return {f.metadata["key"]: getattr(mm, f.name) / f.metadata["scale"] for f in fields(mm)}

