"""``jumpopt baseline``: the paper's B-spline class (shooting multistart, or exactly by collocation) into a
result folder.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt

from jumpopt.app.atomic_files import save_figure, write_csv, write_json
from jumpopt.app.jump_files import (
    CSV_COLUMNS,
    trajectory_rows,
    write_config,
)
from jumpopt.app.result_folder import write_result
from jumpopt.app.solve import solve_into
from jumpopt.baseline.shooting import cluster_optima, multistart, shooting_problem
from jumpopt.check.metrics import jump_metrics
from jumpopt.config.schema import Config, require_jump_task
from jumpopt.plots.jump import plot_summary

STARTS_COLUMNS = ["start", "origin", "status", "objective", "jump_height_m", "inclination_deg", "toe_clearance_m",
                  "iterations", "simulations", "wall_time_s", "stop_reason", "cluster", "optimizer_message"]


def baseline_into(folder: Path, cfg: Config, starts=None, workers=None, seed=None, scheduler=None,
                  progress: bool = True, should_stop=None) -> dict:
    """The paper's B-spline class into ``folder``: by ``baseline.method`` "shooting", the multistart
    (summary.json, starts.csv, and the best jump's files); by "collocation",
    :class:`~jumpopt.baseline.spline_collocation.BSplineJumpProblem` solved and verified like a jump
    (:func:`solve_into`)."""
    b = cfg.baseline
    if b.method == "collocation":
        from jumpopt.baseline.spline_collocation import BSplineJumpProblem
        run = solve_into(folder, cfg, progress=progress, problem=BSplineJumpProblem(cfg),
                         method="bspline-collocation")
        return run.summary
    starts = starts or b.starts
    workers = workers or b.workers
    seed = b.seed if seed is None else seed
    t0 = time.perf_counter()
    results, interrupted = multistart(cfg, starts, workers, seed, scheduler=scheduler, progress=progress,
                                      should_stop=should_stop)
    wall = time.perf_counter() - t0
    prob = shooting_problem(cfg)
    clusters = cluster_optima(results, prob.tau_max)
    ok = [r for r in results if r["status"] == "apex"]
    stops = {k: sum(r.get("stop_reason") == k for r in results) for k in ("converged", "budget", "line search",
                                                                           "abnormal")}
    summary = {"config": cfg.name, "method": "shooting", "gradient": b.gradient, "starts": starts,
               "finished_starts": len(results), "stop_reasons": stops,
               "successful_starts": len(ok), "distinct_optima": len(clusters), "optima": clusters[:20],
               "simulations": int(sum(r["simulations"] for r in results)), "wall_time_s": wall,
               "workers": workers, "seed": seed, "scheduler": scheduler, "interrupted": interrupted,
               "success_rule": f"reaches an apex with the toe >= {b.min_toe_clearance * 1e3:g} mm above the "
                               f"ground, no slip while f_z >= {b.slip_force_min:g} N"}
    # the best start whose replay is a jump too (the optimiser's own trial may sit on an edge the replay
    # falls off); the starts whose replay did not jump are named
    best, traj, not_replayed = None, None, []
    for r in sorted(ok, key=lambda r: r["objective"]):
        traj, jump = prob.replay(r["z"])
        if jump:
            best = r
            break
        not_replayed.append(r["start"])
    summary["best_starts_whose_replay_did_not_jump"] = not_replayed
    if best is not None:
        summary.update({"status": "interrupted" if interrupted else "ok", "success": True, "best_start": best["start"]})
        summary.update(jump_metrics(traj, cfg))
        summary["control_points_Nm"] = prob.control_points(best["z"]).tolist()
        write_csv(folder / "trajectory.csv", CSV_COLUMNS, trajectory_rows(traj))
        fig, _ = plot_summary(traj, title=f"{cfg.name}: B-spline shooting (best of {len(results)} starts)")
        save_figure(fig, folder / "jump.png")
        plt.close(fig)
    else:
        status = "no successful start" if not ok else "no start's replay jumped"
        summary.update({"status": "interrupted" if interrupted else status, "success": False})
    write_csv(folder / "starts.csv", STARTS_COLUMNS, [[r.get(k) for k in STARTS_COLUMNS] for r in results])
    write_json(folder / "summary.json", summary)
    write_config(folder, cfg)
    if progress:
        h = summary.get("jump_height_m")
        print(f"  {cfg.name}: {len(ok)}/{len(results)} successful starts, {len(clusters)} distinct optima, best "
              f"{'-' if h is None else f'{h * 1e3:.1f} mm'}, {summary['simulations']} simulations, {wall:.1f} s"
              f"{' (interrupted)' if interrupted else ''}")
    return summary


def run_baseline(cfg: Config, out, force: bool = False, starts=None, workers=None, seed=None, scheduler=None,
                 progress: bool = True, should_stop=None) -> dict:
    """``jumpopt baseline``: :func:`baseline_into` a fresh result folder (an interrupted run keeps its
    finished starts, marked ``"interrupted": true``)."""
    require_jump_task(cfg, "baseline")
    summary = write_result(out, force, lambda folder: baseline_into(folder, cfg, starts, workers, seed, scheduler,
                                                                    progress, should_stop))
    if progress:
        print(f"  -> {out}")
    return summary

