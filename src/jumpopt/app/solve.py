"""``jumpopt solve``: a jump solved, verified and written, as functions the CLI, ``compare``, ``sweep`` and
the examples share.

:func:`run_solve` writes one result folder through a :class:`~jumpopt.app.result_folder.ResultFolder`
(all or nothing); :func:`solve_into` does the work into a folder that already exists (``jumpopt compare``
puts one per model into its own). Exit statuses: :mod:`jumpopt.app.exit_status`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from jumpopt.app.exit_status import exit_for_level
from jumpopt.app.jump_files import (
    read_trajectory_csv,
    warm_start_guess,
    write_jump_files,
)
from jumpopt.app.result_folder import write_result
from jumpopt.check.metrics import jump_metrics
from jumpopt.check.trust import level_text, trust
from jumpopt.check.verify import Verification, refined_check, verify
from jumpopt.config.schema import Config, ConfigError
from jumpopt.jump.problem import JumpProblem, JumpSolution


@dataclass
class SolveRun:
    """A solve with its verification and summary (what ``jumpopt solve`` writes)."""
    summary: dict
    solution: JumpSolution | None       # a hop's: its HopSolution; None when a landing's or hop's start failed
    problem: JumpProblem
    verification: Verification | None

    @property
    def exit_status(self) -> int:
        """By the trust level reached: solve assesses up to "verified" ("planned" when not verified)."""
        return exit_for_level(self.summary["trust"]["level"], "planned" if self.verification is None else "verified")

    @property
    def trajectory(self):
        return self.solution.trajectory


def _progress_printer(prefix: str = ""):
    def show(a):
        mark = "ok " if a["success"] else "FAIL"
        print(f"{prefix}guess {a['guess']:<10} {mark} {a['status']:<28} h = {a['jump_height_m'] * 1e3:7.1f} mm  "
              f"F = {a['objective']:.5f}  {a['iterations']:4d} it  {a['wall_time_s']:6.2f} s", flush=True)
    return show


def solve_jump(cfg: Config, warm_start=None, progress: bool = False, problem: JumpProblem | None = None):
    """Build (or reuse) the jump NLP and solve it from the config's guesses or a result folder.
    Returns (problem, solution)."""
    # the file is input: read and checked whole (its durations within the config's bounds) before any build
    table = None if warm_start is None else read_trajectory_csv(warm_start, "--warm-start", cfg.problem)
    jp = problem or JumpProblem(cfg)
    guess = "auto" if warm_start is None else warm_start_guess(jp.robot, warm_start, table=table)
    return jp, jp.solve(guess, progress=_progress_printer("  ") if progress else None,
                        from_optimum=warm_start is not None)


def refine(cfg: Config, jp: JumpProblem, js: JumpSolution) -> tuple[JumpSolution, dict]:
    """Solve again on a mesh twice as fine (the same kind of problem as ``jp``), warm-started from
    ``js``; (refined solution, numbers)."""
    fine = type(jp)(cfg, robot=jp.robot, stance_intervals=2 * jp.n_stance, flight_intervals=2 * jp.n_flight)
    js2 = fine.solve(js)
    h1, h2 = js.apex_height_m, js2.apex_height_m
    return js2, {"refined_success": js2.success, "refined_jump_height_m": h2,
                 "refined_stance_intervals": fine.n_stance, "refined_flight_intervals": fine.n_flight,
                 "refined_iterations": js2.iterations, "refined_height_change_rel": abs(h2 - h1) / h1}


def jump_summary(cfg: Config, js: JumpSolution, verification: Verification | None, jp: JumpProblem,
                 method: str = "collocation") -> dict:
    sol = js.collocation
    out = {"config": cfg.name, "status": sol.status, "success": bool(sol.success), "method": method,
           "solver": cfg.solver.name, "scheme": jp.scheme, "stance_intervals": jp.n_stance,
           "flight_intervals": jp.n_flight}
    out.update(jump_metrics(js.trajectory, cfg))
    # "objective": what the solver minimised (eq. (46) plus the config's regularisation), as the printout
    # and attempts[] say; eq. (46) alone at the apex beside it
    out["eq46_objective"] = out.pop("objective")
    out["objective"] = float(sol.objective)
    winner = next((a for a in js.attempts if a["guess"] == js.guess), {})
    out.update({"solve_time_s": sum(a["solve_time_s"] for a in js.attempts),
                "wall_time_s": sum(a["wall_time_s"] for a in js.attempts),
                "solve_time_note": f"solve_time_s: {cfg.solver.name.upper()}'s own time summed over every guess "
                                   "tried; wall_time_s: the same with each guess's set-up and flight smoothing",
                "winning_guess_solve_time_s": winner.get("solve_time_s"),
                "build_time_s": sol.build_time, "iterations": sol.iterations,
                "n_variables": sol.n_variables, "n_constraints": sol.n_constraints,
                "winning_guess": js.guess, "attempts": js.attempts})
    if verification is not None:
        out["verification"] = verification.to_dict()
        out["verified"] = verification.passed
    else:
        out["verified"] = None
    # the one word a consumer should read first: only "verified" is a result to trust
    out["outcome"] = ("solve failed" if not sol.success else "not verified" if verification is None
                      else "verified" if verification.passed else "verification failed")
    # the levels of trust (planned, verified on the model, robust: jumpopt track), each with its numbers
    out["trust"] = trust(sol.success, verification, None)
    return out


def solve_into(folder: Path, cfg: Config, warm_start=None, refine_mesh: bool = False, check: bool = True,
               progress: bool = True, csv_grid: str = "fine", problem: JumpProblem | None = None,
               method: str = "collocation") -> SolveRun:
    """Solve, verify (and refine), write summary.json, trajectory.csv (on ``csv_grid``), jump.png
    into ``folder``. ``problem``: the jump NLP to solve (default: free torques,
    :class:`~jumpopt.jump.problem.JumpProblem`; e.g. :class:`~jumpopt.baseline.spline_collocation.BSplineJumpProblem`),
    ``method`` its name in the summary."""
    if progress:
        start = f"warm start from {warm_start}" if warm_start else f"guesses {', '.join(cfg.problem.guesses)}"
        print(f"{cfg.name}: {method} ({cfg.problem.scheme}, {cfg.problem.stance_intervals}+"
              f"{cfg.problem.flight_intervals} intervals), {start}", flush=True)
    jp, js = solve_jump(cfg, warm_start=warm_start, progress=progress, problem=problem)
    verification = None
    rejected = []
    if js.success and check:
        # the best objective whose verification fails is no result: take the best guess that passes
        tried = []
        for cand in [js, *js.runners_up]:
            v = verify(cand.trajectory, cfg)
            tried.append((cand, v))
            if v.passed:
                break
            if progress:
                print(f"  guess {cand.guess}: verification FAILED ({', '.join(v.failed_checks)})", flush=True)
        js, verification = next(((c, v) for c, v in tried if v.passed), tried[0])
        rejected = [{"guess": c.guess, "jump_height_m": c.apex_height_m, "failed_checks": v.failed_checks}
                    for c, v in tried if not v.passed]
        if refine_mesh:
            js2, numbers = refine(jp.cfg, jp, js)
            verification.add(numbers, refined_check(numbers["refined_height_change_rel"], js2.success,
                                                    cfg.verification))
    summary = jump_summary(cfg, js, verification, jp, method=method)
    summary["guesses_failing_verification"] = rejected
    if hasattr(jp, "spline_points") and js.success:
        summary["control_points_Nm"] = jp.spline_points(js).tolist()
    write_jump_files(folder, cfg, js.trajectory, summary, title=f"{cfg.name}: {method}", grid=csv_grid)
    run = SolveRun(summary, js, jp, verification)
    if progress:
        print_summary(summary)
    return run


def run_solve(cfg: Config, out, force: bool = False, warm_start=None, refine_mesh: bool = False,
              check: bool = True, progress: bool = True, csv_grid: str = "fine") -> SolveRun:
    """``jumpopt solve``: :func:`solve_into` a fresh result folder ``out`` (``problem.task: jump_and_land``:
    :func:`jumpopt.app.landing.solve_landing_into`; ``hop``: :func:`jumpopt.app.hop.solve_hop_into`)."""
    if cfg.problem.task == "hop":
        if warm_start is not None or refine_mesh:
            raise ConfigError("problem.task = hop: --warm-start and --refine are for the jump task (expected neither)")
        from jumpopt.app.hop import solve_hop_into

        def hop(folder):
            summary, sol, hp, verification = solve_hop_into(folder, cfg, check, progress)
            return SolveRun(summary, sol, hp, verification)
        run = write_result(out, force, hop)
        if progress:
            print(f"  -> {out}")
        return run
    if cfg.problem.task == "jump_and_land":
        if warm_start is not None or refine_mesh:
            raise ConfigError("problem.task = jump_and_land: --warm-start and --refine are for the jump task "
                              "(expected neither)")
        from jumpopt.app.landing import solve_landing_into

        def land(folder):
            summary, ls, lp, verification = solve_landing_into(folder, cfg, check, progress)
            return SolveRun(summary, ls.jump if ls is not None else None, lp, verification)
        run = write_result(out, force, land)
        if progress:
            print(f"  -> {out}")
        return run
    run = write_result(out, force, lambda folder: solve_into(folder, cfg, warm_start, refine_mesh, check, progress,
                                                             csv_grid))
    if progress:
        print(f"  -> {out}")
    return run


def print_summary(s: dict) -> None:
    print(f"  {s['config']}: {s['status']}  jump height {s['jump_height_m'] * 1e3:.1f} mm (CoG at apex), "
          f"rise {s['com_rise_m'] * 1e3:.1f} mm, toe clearance {s['toe_clearance_m'] * 1e3:.1f} mm, "
          f"beta {s['inclination_deg']:.2f} deg")
    solver = s.get("solver", "ipopt").upper()
    print(f"  takeoff {s['takeoff_time_s']:.3f} s, apex {s['apex_time_s']:.3f} s, peak knee torque "
          f"{s['peak_knee_torque_Nm']:.2f} Nm (total {s['peak_knee_total_torque_Nm']:.2f} Nm), winning guess "
          f"{s['winning_guess']}, {solver} {s['solve_time_s']:.1f} s over {len(s['attempts'])} guess(es)")
    v = s.get("verification")
    if not s["success"]:
        print(f"  SOLVE FAILED: {solver} status {s['status']}: no optimum (the figures above are the last iterate)")
        return
    if not v:
        print("  verification skipped (--no-verify): this optimum is not checked")
        return
    print(f"  verification: replay {v['resim_status']} {v['resim_jump_height_m'] * 1e3:.1f} mm "
          f"(err {100 * v['resim_height_error_rel']:.2f} %), friction ratio {v['max_friction_ratio']:.6f}, "
          f"torque ratio {v['max_torque_ratio']:.6f}, energy residual {v['energy_residual_J']:.2e} J "
          f"({100 * v['energy_residual_rel']:.3f} %)")
    r = v.get("replay")
    if r:
        fe = r["flight_joint_error_max_deg"]
        print(f"  plan / open-loop replay at the apex: height {r['plan_apex_height_m'] * 1e3:.1f} / "
              f"{r['replay_apex_height_m'] * 1e3:.1f} mm, beta {r['plan_apex_inclination_deg']:.2f} / "
              f"{r['replay_apex_inclination_deg']:.2f} deg, toe clearance {r['plan_apex_toe_clearance_m'] * 1e3:.1f} / "
              f"{r['replay_apex_toe_clearance_m'] * 1e3:.1f} mm; joint error max stance "
              f"{r['stance_joint_error_max_deg']:.3f} deg, flight {'-' if fe is None else f'{fe:.2f}'} deg; "
              f"stops absorb {r['replay_stop_energy_J'] * 1e3:.3f} mJ")
        fl = v.get("open_loop_flight")
        if fl:
            print("  open-loop flight: " + ("within the robot targets" if fl["passed"] else
                  "outside the robot targets (" + ", ".join(fl["failed_checks"]) + "): the flight is open-loop "
                  "unstable; a tracking controller must hold it (not part of the verdict)"))
    tr = v.get("tracked")
    if tr:
        def mm(x):
            return "-" if x is None else f"{x * 1e3:.1f}"
        b = tr["tracked_apex_inclination_deg"]
        print(f"  plan / tracked by eq. (26) on the nominal robot: height {mm(tr['plan_apex_height_m'])} / "
              f"{mm(tr['tracked_apex_height_m'])} mm, beta {tr['plan_apex_inclination_deg']:.2f} / "
              f"{'-' if b is None else f'{b:.2f}'} deg, toe clearance {mm(tr['plan_apex_toe_clearance_m'])} / "
              f"{mm(tr['tracked_apex_toe_clearance_m'])} mm, stops {tr['tracked_stop_energy_J'] * 1e3:.3f} mJ: "
              f"{tr['outcome']}, {'within' if tr['passed'] else 'OUTSIDE'} the flight targets"
              )
    print(f"  trust: {level_text(s['trust'])}" + (" (jumpopt track: the mismatched robots)"
                                                  if s["trust"]["level"] == "verified" else ""))
    if "refined_jump_height_m" in v:
        print(f"  refined mesh {v['refined_stance_intervals']}+{v['refined_flight_intervals']}: "
              f"{v['refined_jump_height_m'] * 1e3:.1f} mm ({100 * v['refined_height_change_rel']:+.2f} % change, "
              f"{v['refined_iterations']} it, {'ok' if v['refined_success'] else 'FAILED'})")
    if v["passed"]:
        print("  verification PASSED")
    else:
        failed = ", ".join(f"{n} ({v['checks'][n]['value']!s:.8} > {v['checks'][n]['threshold']})"
                           for n in v["failed_checks"])
        print(f"  verification FAILED: {failed}")
        mesh_checks = {"replay_height_error", "energy_residual", "joint_range_violation", "replay_reaches_apex"}
        if mesh_checks & set(v["failed_checks"]) and "refined_jump_height_m" not in v:
            print("  warning: the mesh may be too coarse for this scheme: check with --refine (doubled mesh) "
                  "or raise problem.stance_intervals / flight_intervals; do not trust this optimum")

