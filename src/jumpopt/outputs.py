"""What each command writes into its result folder (shared by the CLI and the examples)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from .config import Config, dump_config
from .results import atomic_write_text, prepare_out_dir, save_figure, write_json
from .statics import StaticsResult, static_power_analysis


def write_statics(cfg: Config, out: str | Path, force: bool = False) -> StaticsResult:
    from .plot_statics import plot_statics
    out = prepare_out_dir(out, "statics.json", force)
    res = static_power_analysis(cfg)
    leg = static_power_analysis(cfg, leg_weight=True)
    data = res.to_dict()
    data["config"] = cfg.name
    data["jacobian"] = "toe relative to the hip (paper eq. 20-21)"
    data["with_leg_weight"] = {"max_reduction": leg.max_reduction, "min_reduction": leg.min_reduction,
                               "max_reduction_knee_deg": leg.max_reduction_knee_deg,
                               "reduction": leg.reduction}
    write_json(out / "statics.json", data)
    fig, _ = plot_statics(res)
    save_figure(fig, out / "statics.png")
    plt.close(fig)
    atomic_write_text(out / "resolved_config.yaml", dump_config(cfg))
    return res


# --------------------------------------------------------------------------------------------------
# jumpopt solve
# --------------------------------------------------------------------------------------------------

def _progress_printer(prefix: str = ""):
    def show(a):
        mark = "ok " if a["success"] else "FAIL"
        print(f"{prefix}guess {a['guess']:<10} {mark} {a['status']:<28} h = {a['jump_height_m'] * 1e3:7.1f} mm  "
              f"F = {a['objective']:.5f}  {a['iterations']:4d} it  {a['wall_time_s']:6.2f} s", flush=True)
    return show


def jump_summary(cfg: Config, js, verification: dict | None, method: str = "collocation") -> dict:
    from .metrics import jump_metrics
    sol = js.solution
    out = {"config": cfg.name, "status": sol.status, "success": bool(sol.success), "method": method,
           "scheme": cfg.problem.scheme, "stance_intervals": cfg.problem.stance_intervals,
           "flight_intervals": cfg.problem.flight_intervals}
    out.update(jump_metrics(js.trajectory, cfg))
    out.update({"solve_time_s": sum(a["wall_time_s"] for a in js.attempts), "build_time_s": sol.build_time,
                "iterations": sol.iterations, "n_variables": sol.n_variables, "n_constraints": sol.n_constraints,
                "winning_guess": js.guess, "attempts": js.attempts})
    if verification is not None:
        out["verification"] = verification
    return out


def solve_jump(cfg: Config, warm_start=None, progress: bool = False, problem=None):
    """Build and solve the jump NLP (the API the CLI and examples share)."""
    from .jump import JumpProblem
    jp = problem or JumpProblem(cfg)
    guess = "auto"
    if warm_start is not None:
        guess = load_warm_start(jp, warm_start)
    return jp, jp.solve(guess, progress=_progress_printer("  ") if progress else None)


def load_warm_start(jp, path):
    """A previous result folder (its trajectory.csv) as the initial guess of ``jp``."""
    import csv

    import numpy as np

    from .collocation import Guess
    from .config import ConfigError
    p = Path(path)
    f = p / "trajectory.csv" if p.is_dir() else p
    if not f.is_file():
        raise ConfigError(f"{path}: --warm-start = {str(path)!r}: expected a result folder with trajectory.csv")
    with open(f, newline="") as fh:
        rows = list(csv.DictReader(fh))
    guesses = []
    for ph in ("stance", "flight"):
        rr = [r for r in rows if r["phase"] == ph]
        t = np.array([float(r["t"]) for r in rr])
        x = np.array([[float(r[k]) for k in ("x_G", "z_G", "phi", "theta1", "theta2", "dx_G", "dz_G", "dphi",
                                                 "dtheta1", "dtheta2")] for r in rr])
        u = np.array([[float(r["tau1"]), float(r["tau2"])] for r in rr])
        # algebraic variables (accelerations, constraint forces) consistent with the dynamics
        z = np.array([np.concatenate(jp.robot.forward_dynamics(xi[:5], xi[5:], ui, ph)) for xi, ui in zip(x, u)])
        T = float(t[-1] - t[0]) if ph == "flight" else float(t[-1])
        t0 = t[0] if ph == "flight" else 0.0
        guesses.append(Guess(T, (t - t0) / T, x, u, z))
    return guesses


def write_jump_outputs(out: Path, cfg: Config, traj, summary: dict, title: str) -> None:
    from .metrics import CSV_COLUMNS, trajectory_rows
    from .plot_jump import plot_summary
    from .results import write_csv
    write_json(out / "summary.json", summary)
    write_csv(out / "trajectory.csv", CSV_COLUMNS, trajectory_rows(traj))
    atomic_write_text(out / "resolved_config.yaml", dump_config(cfg))
    fig, _ = plot_summary(traj, title=title)
    save_figure(fig, out / "jump.png")
    plt.close(fig)


def solve_and_write(cfg: Config, out, force: bool = False, warm_start=None, refine: bool = False,
                    verify: bool = True, progress: bool = True) -> dict:
    """``jumpopt solve``: solve, verify, write summary.json, trajectory.csv, figures. Returns the summary."""
    return solve_write_trajectory(cfg, out, force, warm_start, refine, verify, progress)[0]


def solve_write_trajectory(cfg: Config, out, force: bool = False, warm_start=None, refine: bool = False,
                           verify: bool = True, progress: bool = True):
    """As :func:`solve_and_write`, returning (summary, trajectory)."""
    from .verify import verify as run_verify
    out = prepare_out_dir(out, "summary.json", force)
    if progress:
        start = f"warm start from {warm_start}" if warm_start else f"guesses {', '.join(cfg.problem.guesses)}"
        print(f"{cfg.name}: collocation ({cfg.problem.scheme}, {cfg.problem.stance_intervals}+"
              f"{cfg.problem.flight_intervals} intervals), {start}", flush=True)
    jp, js = solve_jump(cfg, warm_start=warm_start, progress=progress)
    verification = None
    if js.success and verify:
        verification = run_verify(js.trajectory)
        if refine:
            verification.update(refine_check(cfg, jp, js))
    summary = jump_summary(cfg, js, verification)
    write_jump_outputs(out, cfg, js.trajectory, summary, title=f"{cfg.name}: collocation")
    if progress:
        print_summary(summary, out)
    if not js.success:
        print(f"jumpopt: solve failed: IPOPT status {summary['status']} (summary in {out / 'summary.json'})")
    return summary, js.trajectory


def refine_check(cfg: Config, jp, js) -> dict:
    """Solve again on a mesh twice as fine, warm-started from the solution; report the height change."""
    from .jump import JumpProblem
    fine = JumpProblem(cfg, robot=jp.robot, stance_intervals=2 * jp.n_stance, flight_intervals=2 * jp.n_flight)
    sol2 = fine.solve(js.solution)
    h1 = float(js.solution.phases[1].x[-1, 1])
    h2 = float(sol2.solution.phases[1].x[-1, 1])
    return {"refined_success": sol2.success, "refined_jump_height_m": h2,
            "refined_height_change_rel": abs(h2 - h1) / h1}


def print_summary(s: dict, out) -> None:
    print(f"  {s['config']}: {s['status']}  jump height {s['jump_height_m'] * 1e3:.1f} mm (CoG at apex), "
          f"rise {s['com_rise_m'] * 1e3:.1f} mm, toe clearance {s['toe_clearance_m'] * 1e3:.1f} mm, "
          f"beta {s['inclination_deg']:.2f} deg")
    print(f"  takeoff {s['takeoff_time_s']:.3f} s, apex {s['apex_time_s']:.3f} s, peak knee torque "
          f"{s['peak_knee_torque_Nm']:.2f} Nm (total {s['peak_knee_total_torque_Nm']:.2f} Nm), winning guess "
          f"{s['winning_guess']}, {s['solve_time_s']:.1f} s")
    v = s.get("verification")
    if v:
        print(f"  verification: resim {v['resim_status']} {v['resim_jump_height_m'] * 1e3:.1f} mm "
              f"(err {100 * v['resim_height_error_rel']:.2f} %), friction ratio {v['max_friction_ratio']:.6f}, "
              f"torque ratio {v['max_torque_ratio']:.6f}, energy residual {v['energy_residual_J']:.2e} J "
              f"({100 * v['energy_residual_rel']:.3f} %)")
    print(f"  -> {out}")


# --------------------------------------------------------------------------------------------------
# jumpopt baseline
# --------------------------------------------------------------------------------------------------

STARTS_COLUMNS = ["start", "status", "objective", "jump_height_m", "inclination_deg", "iterations", "simulations",
                  "wall_time_s", "cluster"]


def baseline_and_write(cfg: Config, out, force: bool = False, starts=None, workers=None, seed=None,
                       scheduler=None, progress: bool = True) -> dict:
    import time

    from .metrics import CSV_COLUMNS, jump_metrics, trajectory_rows
    from .plot_jump import plot_summary
    from .results import write_csv
    from .shooting import _problem_for, cluster_optima, multistart
    b = cfg.baseline
    starts = starts or b.starts
    workers = workers or b.workers
    seed = b.seed if seed is None else seed
    out = prepare_out_dir(out, "summary.json", force)
    t0 = time.perf_counter()
    results, interrupted = multistart(cfg, starts, workers, seed, scheduler=scheduler, progress=progress)
    wall = time.perf_counter() - t0
    prob = _problem_for(cfg)
    clusters = cluster_optima(results, prob.tau_max)
    ok = [r for r in results if r["status"] == "apex"]
    summary = {"config": cfg.name, "method": "shooting", "starts": starts, "finished_starts": len(results),
               "successful_starts": len(ok), "distinct_optima": len(clusters), "optima": clusters[:20],
               "simulations": int(sum(r["simulations"] for r in results)), "wall_time_s": wall,
               "workers": workers, "seed": seed, "scheduler": scheduler, "interrupted": interrupted}
    if ok:
        best = min(ok, key=lambda r: r["objective"])
        traj = prob.trajectory(best["z"])
        summary.update({"status": "interrupted" if interrupted else "ok", "success": True, "best_start": best["start"]})
        summary.update(jump_metrics(traj, cfg))
        summary["control_points_Nm"] = prob.control_points(best["z"]).tolist()
        write_csv(out / "trajectory.csv", CSV_COLUMNS, trajectory_rows(traj))
        fig, _ = plot_summary(traj, title=f"{cfg.name}: B-spline shooting (best of {len(results)} starts)")
        save_figure(fig, out / "jump.png")
        plt.close(fig)
    else:
        summary.update({"status": "interrupted" if interrupted else "no successful start", "success": False})
    write_csv(out / "starts.csv", STARTS_COLUMNS, [[r.get(k) for k in STARTS_COLUMNS] for r in results])
    write_json(out / "summary.json", summary)
    atomic_write_text(out / "resolved_config.yaml", dump_config(cfg))
    if progress:
        h = summary.get("jump_height_m")
        print(f"  {cfg.name}: {len(ok)}/{len(results)} successful starts, {len(clusters)} distinct optima, best "
              f"{'-' if h is None else f'{h * 1e3:.1f} mm'}, {summary['simulations']} simulations, {wall:.1f} s"
              f"{' (interrupted)' if interrupted else ''} -> {out}")
    return summary
