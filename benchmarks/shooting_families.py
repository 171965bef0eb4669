"""Why the paper's shooting and our collocation of the same B-spline class do not meet (issue 14).
Writes docs/shooting-families.md.

1. Scatter: n scrambled-Sobol control points (seed 1) shot once each (CVODES, no optimisation),
   Model A: how the trials end, when the jumps take off, how far their joints leave the jump's
   ranges (into the stops of eq. 31); the same with the mechanical stops moved 40 deg outwards; and
   n points of the nested coarse class (the spline of index N' = 8, whose knots are among the
   paper's N = 13: an exact subset in 6 dimensions, nested_points), where late (squat) jumps appear.
2. Local solves (L-BFGS-B, exact gradient) from the config's guesses as torques
   (ShootingProblem.guess_start) and from the nested class's latest jump, with the joint-range
   penalty off (the paper's problem) and on (w = 100, 1000: the collocation's class), each fed to
   the B-spline collocation as its guess.
3. From the collocation's side: the B-spline collocation's optimum (its default guesses) shot by
   the exact evaluator, and the shooting's local solve from it (each w). And starts that follow the
   guess's motion (control points fitted by least squares to the guess's stance joint angles and
   rates through the simulation, not to its inverse-dynamics torques), each fed to the collocation.
   And the constrained shooting (benchmarks/constrained_shooting.py, SLSQP: the jump's ranges,
   contact and cone as constraints) from the collocation's optimum, from the paper problem's
   best local solve of section 2 and from the nested class's latest jump, each replayed with the
   stops and fed to the collocation. docs/shooting-families.md is rewritten as each section ends.

Run: python benchmarks/shooting_families.py [--samples 512] [--budget 300] [--workers 2] [--weights 0 100 1000]
     [--sqp-iterations 200]
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import subprocess
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from jumpopt import load_config
from jumpopt.baseline.exact_gradient import ShootingDAE
from jumpopt.baseline.shooting import ShootingProblem, sobol_starts
from jumpopt.baseline.spline_collocation import PARAMETER, BSplineJumpProblem
from jumpopt.baseline.splines import basis_matrix
from jumpopt.check.metrics import jump_metrics
from jumpopt.check.verify import verify
from jumpopt.jump.guesses import structured_guess
from jumpopt.robot.layout import X

ROOT = Path(__file__).resolve().parents[1]
WIDEN_DEG = 40.0
NESTED_INDEX = 8          #: N' of the nested coarse class (section 1)
LATE_TAKEOFF_S = 0.3      #: a jump taking off later than this squatted first (the optimum: 0.41 s)


def config(widen: bool = False, penalty: float = 0.0, budget: int | None = None):
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    b = dataclasses.replace(cfg.baseline, range_penalty=penalty,
                            max_simulations_per_start=budget or cfg.baseline.max_simulations_per_start)
    cfg = dataclasses.replace(cfg, baseline=b)
    if widen:
        J, w = cfg.robot.joints, np.deg2rad(WIDEN_DEG)
        joints = dataclasses.replace(J, hip=dataclasses.replace(J.hip, min=J.hip.min - w, max=J.hip.max + w),
                                     knee=dataclasses.replace(J.knee, min=J.knee.min - w, max=J.knee.max + w))
        # the jump's ranges stay where they were: the margin grows by the widening
        cfg = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, joints=joints),
                                  problem=dataclasses.replace(cfg.problem,
                                                              joint_limit_margin=cfg.problem.joint_limit_margin + w))
    return cfg


_PROBLEMS: dict = {}


def nested_points(prob, w) -> np.ndarray:
    """The free points z of the N = 13 spline that equal the coarser open uniform spline of index
    N' = NESTED_INDEX with the same fixed first and last points and free points w (2 x 3 = 6 at the
    defaults). Its interior knots i/5 are among N = 13's i/10 (N - n = 10 is a multiple of
    N' - n = 5), so the coarse class is an exact subset of the paper's: knot insertion, done here as
    the least-squares fit on 400 times (exact, residual at round-off), and the refined points are
    convex combinations of the coarse ones, so they keep the bounds."""
    b, pts = prob.cfg.baseline, prob.points
    n_free = nested_dimension(prob) // len(pts.hold)
    P = np.zeros((len(pts.hold), NESTED_INDEX + 1))
    P[:, :b.fixed_start] = pts.hold[:, None]
    if b.end_value == "holding":
        P[:, NESTED_INDEX + 1 - b.fixed_end:] = pts.hold[:, None]
    P[:, b.fixed_start:b.fixed_start + n_free] = np.asarray(w, float).reshape(len(pts.hold), n_free)
    t = np.linspace(0.0, b.control_time, 400)
    tau = basis_matrix(b.degree, NESTED_INDEX, t / b.control_time) @ P.T
    z = pts.fit(t, tau, b.degree, b.control_time)
    fitted = basis_matrix(b.degree, b.last_index, t / b.control_time) @ pts.matrix(z).T
    assert np.max(np.abs(fitted - tau)) < 1e-9, "the coarse spline is not nested in the paper's"
    return np.clip(z, -prob.tau_max, prob.tau_max)


def nested_dimension(prob) -> int:
    b = prob.cfg.baseline
    return len(prob.points.hold) * (NESTED_INDEX + 1 - b.fixed_start - b.fixed_end)


def shoot(args):
    """One trial, shot once: ``setting`` "built" (the stops of eq. 31 as built), "widened" (moved
    WIDEN_DEG outwards) or "nested" (w the free points of the nested coarse class, :func:`nested_points`)."""
    setting, z = args
    widen = setting == "widened"
    if widen not in _PROBLEMS:
        _PROBLEMS[widen] = ShootingProblem(config(widen))
    prob = _PROBLEMS[widen]
    if setting == "nested":
        z = nested_points(prob, z)
    e = prob.exact.evaluate(np.asarray(z), gradient=False)
    excursion = None
    if e.status == "apex":
        excursion = jump_metrics(prob.trajectory(z), prob.cfg)["max_joint_range_excursion_deg"]
    return e.status, e.height, e.takeoff_time, excursion


def spline_problem() -> BSplineJumpProblem:
    """The B-spline collocation of Model A's default config (section 1's class)."""
    return BSplineJumpProblem(load_config(ROOT / "configs" / "model_a.yaml"))


def collocation_from(jp, z, traj) -> dict:
    """The B-spline collocation from a shot trial of control points z: height, takeoff, verified."""
    try:
        guesses, params = jp.guess_from_trajectory(z, traj)
    except ValueError as e:                 # e.g. a replay whose flight lasts 0 s: no guess to start from
        return {"col_mm": None, "col_note": str(e)}
    js = jp.solve(guesses, parameters=params)
    v = verify(js.trajectory, jp.cfg)
    return {"col_mm": 1e3 * js.apex_height_m, "col_success": js.success, "col_verified": v.passed,
            "col_takeoff_s": js.takeoff_time_s}


def shot(prob, z) -> dict:
    traj, jumps = prob.replay(z)
    m = jump_metrics(traj, prob.cfg)
    return {"replay_jumps": jumps, "replay_mm": 1e3 * m["jump_height_m"], "takeoff_s": m["takeoff_time_s"],
            "apex_s": traj.t_end, "excursion_deg": m["max_joint_range_excursion_deg"]}, traj


def local(args):
    """The shooting's local solve (penalty w) from a config's guess (``start`` its kind, by
    ShootingProblem.guess_start) or from given points (``start`` = (label, z0))."""
    start, w, budget = args
    cfg = config(penalty=w, budget=budget)
    prob = ShootingProblem(cfg)
    label, z0 = (f"guess {start}", prob.guess_start(start)) if isinstance(start, str) else start
    r = prob.local_solve(np.asarray(z0, float))
    out, traj = shot(prob, r["z"])
    out.update(label=label, w=w, shot_mm=None if r["jump_height_m"] is None else 1e3 * r["jump_height_m"],
               stop=r["stop_reason"], simulations=r["simulations"], seconds=r["wall_time_s"], z=r["z"])
    out.update(collocation_from(spline_problem(), r["z"], traj))
    return out


def from_collocation(args):
    """The shooting's local solve (penalty w) from the collocation's optimum z_star."""
    z_star, w, budget = args
    prob = ShootingProblem(config(penalty=w, budget=budget))
    e = prob.exact.evaluate(np.asarray(z_star))
    r = prob.local_solve(z_star)
    out, _ = shot(prob, r["z"])
    out.update(w=w, start_mm=1e3 * e.height, start_gradient=e.gradient_kind,
               shot_mm=None if r["jump_height_m"] is None else 1e3 * r["jump_height_m"], stop=r["stop_reason"],
               simulations=r["simulations"], moved=float(np.max(np.abs(np.asarray(r["z"]) - z_star))))
    return out


def constrained(args):
    """The constrained shooting (SLSQP, benchmarks/constrained_shooting.py) from control points z0 and
    times (T1, T2); its result replayed with the stops (DOP853) and fed to the collocation."""
    label, z0, times, iterations = args
    from constrained_shooting import ConstrainedShooting
    cfg = config()
    r = ConstrainedShooting(cfg).solve(np.asarray(z0, float), times, max_iterations=iterations)
    prob = ShootingProblem(cfg)
    out, traj = shot(prob, r["z"])
    out.update(label=label, shot_mm=1e3 * r["jump_height_m"], shot_takeoff_s=r["takeoff_time_s"],
               violation=r["max_violation"], iterations=r["iterations"], seconds=r["seconds"], message=r["message"])
    out.update(collocation_from(spline_problem(), r["z"], traj))
    return out


def tracking_start(prob, kind) -> tuple[np.ndarray, float]:
    """Control points whose simulated stance follows the structured guess's joint angles (and rates,
    weighted by 0.03 s): scipy's least_squares (trf, within the points' bounds) from guess_start, the
    residual's Jacobian by CVODES's sensitivities over the guess's stance time. Returns z and the
    largest angle residual [rad]."""
    g = structured_guess(prob.cfg, prob.robot, kind)[0]
    integ = ca.integrator("track", "cvodes", ShootingDAE(prob).dae["stance"], 0.0, list(g.tau[1:]),
                          {"abstol": 1e-8, "reltol": 1e-8, "max_num_steps": 100000})
    Z = ca.MX.sym("z", prob.dimension)
    xs = integ(x0=ca.DM(np.concatenate([prob.q0, np.zeros(len(prob.q0))])), p=ca.vertcat(Z, 0, g.T))["xf"]
    ref = np.asarray(g.x)[1:].T
    res = ca.vertcat(ca.vec(xs[X.joints, :] - ref[X.joints, :]),
                     0.03 * ca.vec(xs[X.joint_rates, :] - ref[X.joint_rates, :]))
    F = ca.Function("residual", [Z], [res, ca.jacobian(res, Z)])
    sol = least_squares(lambda z: np.array(F(z)[0]).ravel(), prob.guess_start(kind),
                        jac=lambda z: np.array(F(z)[1]), bounds=(-prob.tau_max, prob.tau_max), method="trf",
                        max_nfev=200)
    n = 2 * ref.shape[1]
    return sol.x, float(np.max(np.abs(sol.fun[:n])))


def tracked(kind):
    prob = ShootingProblem(config())
    t = time.perf_counter()
    z, residual = tracking_start(prob, kind)
    e = prob.exact.evaluate(z, gradient=False)
    out, traj = shot(prob, z)
    out.update(kind=kind, shot_mm=None if e.height is None else 1e3 * e.height, residual_deg=np.rad2deg(residual),
               seconds=time.perf_counter() - t)
    out.update(collocation_from(spline_problem(), z, traj))
    return out


def col_cell(r) -> str:
    return (f"no guess: {r['col_note']}" if r["col_mm"] is None else
            f"{r['col_mm']:.1f} ({r['col_takeoff_s']:.3f}, {'yes' if r['col_verified'] else 'no'}"
            f"{'' if r['col_success'] else ', IPOPT did not converge'})")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=512)
    ap.add_argument("--budget", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--weights", type=float, nargs="+", default=[0.0, 100.0, 1000.0],
                    help="joint-range penalty weights of the local solves")
    ap.add_argument("--sqp-iterations", type=int, default=200, help="SLSQP iterations of the constrained shooting")
    a = ap.parse_args(argv)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    prob = ShootingProblem(config())
    Z = sobol_starts(prob.dimension, a.samples, 1, prob.tau_max)
    t0 = time.perf_counter()
    jp = spline_problem()
    spline = jp.solve()                   # its default guesses
    z_star = np.asarray(spline.collocation.parameters[PARAMETER], float)
    out = ROOT / "docs" / "shooting-families.md"

    def write(L, running=True):
        """Each section as soon as it is done: a long run that stops still leaves the finished ones."""
        wall = f"{time.perf_counter() - t0:.0f} s"
        head = ["# The shooting's families of jumps, and why it does not meet the collocation", "",
                f"Generated by `python benchmarks/shooting_families.py --samples {a.samples} --budget {a.budget} "
                f"--weights {' '.join(format(w, 'g') for w in a.weights)} --sqp-iterations {a.sqp_iterations}` "
                f"at commit {commit}, {datetime.date.today().isoformat()}, on this project's 2-core machine "
                f"({'running' if running else wall}). Model A, the paper's B-spline class "
                f"({prob.dimension} free control points within +-{prob.tau_max:.2f} Nm).", ""]
        note = ["", f"(still running: {wall} so far)"] if running else []
        tmp = out.with_suffix(".tmp")
        tmp.write_text("\n".join(head + L + note) + "\n")
        tmp.replace(out)
        return head + L

    with ProcessPoolExecutor(a.workers) as ex:
        W = sobol_starts(nested_dimension(prob), a.samples, 1, prob.tau_max)
        samples = {"built": Z, "widened": Z, "nested": W}
        scatter = {k: list(ex.map(shoot, [(k, list(z)) for z in V], chunksize=8)) for k, V in samples.items()}
        setting_name = {"built": "as built (eq. 31)", "widened": f"moved {WIDEN_DEG:g} deg outwards",
                        "nested": f"as built, the nested class N' = {NESTED_INDEX} "
                                  f"({nested_dimension(prob)} free points)"}
        L = [f"## 1. {a.samples} random control points, shot once each", "",
             f"Scrambled Sobol points (seed 1) within the bounds. The last row samples the nested coarse class: "
             f"the open uniform spline of index N' = {NESTED_INDEX} with the same fixed points, whose knots are "
             f"among the paper's (N = 13), so each of its trials is one of the paper's class (knot insertion, "
             f"`nested_points` in this script) in {nested_dimension(prob)} dimensions instead of {prob.dimension}. "
             f"A late jump takes off after {LATE_TAKEOFF_S:g} s (the collocation's optimum: "
             f"{spline.takeoff_time_s:.2f} s, after a squat).", "",
             "| joint stops, class | trials ending | jumps: takeoff [s] | late jumps | highest jump [mm] (any beta) | "
             "jumps beyond the jump's ranges (into the stops) |", "|---|---|---|---|---|---|"]
        for setting, rows in scatter.items():
            counts = Counter(r[0] for r in rows)
            jumps = [r for r in rows if r[0] == "apex"]
            tk = [r[2] for r in jumps]
            exc = [r[3] for r in jumps]
            L.append(f"| {setting_name[setting]} | "
                     f"{', '.join(f'{k} {v}' for k, v in counts.most_common())} | "
                     + (f"{min(tk):.3f} ... {max(tk):.3f} | {sum(t > LATE_TAKEOFF_S for t in tk)} | "
                        f"{1e3 * max(r[1] for r in jumps):.1f} | "
                        f"{sum(e > 0.5 for e in exc)} of {len(jumps)} by more than 0.5 deg "
                        f"(median {np.median(exc):.1f} deg)"
                        if jumps else "– | – | – | –") + " |")
        # the nested class's latest jump: a start from the squat side, for sections 2 and 3
        late = [(r[2], i) for i, r in enumerate(scatter["nested"]) if r[0] == "apex"]
        nested_start = None
        if late:
            t_late, i_late = max(late)
            nested_start = (f"the nested class's latest jump (takeoff {t_late:.3f} s)", nested_points(prob, W[i_late]))
        n_late = {k: sum(r[0] == "apex" and r[2] > LATE_TAKEOFF_S for r in rows) for k, rows in scatter.items()}
        energy = jump_metrics(spline.trajectory, jp.cfg)["peak_spring_energy_J"]
        squat = (f"the collocation's optimum of this class takes off at {spline.takeoff_time_s:.2f} s after a "
                 f"squat that stores {energy:.1f} J in the spring")
        if n_late["built"] == n_late["widened"] == 0 < n_late["nested"]:
            L += ["", f"Random points in the paper's {prob.dimension} dimensions give quick hops only: they take "
                  f"off within a few tenths of a second of the start, never after a squat ({squat}). Moving the "
                  "stops outwards makes the same hops higher: they lean on the stops. Late jumps appear only in "
                  "the nested class; its latest is a start of sections 2 and 3."]
        else:
            L += ["", f"Late jumps (after {LATE_TAKEOFF_S:g} s): {n_late['built']} with the stops as built, "
                  f"{n_late['widened']} with them moved, {n_late['nested']} in the nested class ({squat}). "
                  "The nested class's latest jump, if any, is a start of sections 2 and 3."]
        write(L)
        starts2 = list(prob.cfg.problem.guesses) + ([nested_start] if nested_start else [])
        runs = list(ex.map(local, [(k, w, a.budget) for w in a.weights for k in starts2]))
        L += ["", "## 2. Local solves from the config's guesses, and the collocation from each", "",
              f"L-BFGS-B with the exact gradient, at most {a.budget} simulations; w is "
              "`baseline.joint_range_penalty_per_rad2_s` (0: the paper's problem, the stops hold the joints; > 0: "
              "the collocation's class, the joints penalised beyond the jump's ranges). The shooting's optimum "
              "(replayed by DOP853 at 1e-9) is then the B-spline collocation's guess.", "",
              "| start | w | shot [mm] | replay [mm] | takeoff [s] | beyond the ranges [deg] | stop | simulations | "
              "collocation from it [mm] (takeoff [s], verified) |", "|---|---|---|---|---|---|---|---|---|"]
        def mm(v):
            return "–" if v is None else f"{v:.1f}"

        def replay(r):
            return (f"{r['replay_mm']:.1f}{'' if r['replay_jumps'] else ' (no jump)'} | {r['takeoff_s']:.3f} | "
                    f"{r['excursion_deg']:.1f}")
        for r in runs:
            L.append(f"| {r['label']} | {r['w']:g} | {mm(r['shot_mm'])} | {replay(r)} | "
                     f"{r['stop']} | {r['simulations']} | {col_cell(r)} |")
        write(L)
        back = list(ex.map(from_collocation, [(z_star, w, a.budget) for w in a.weights]))
        L += ["", "## 3. From the collocation's side", "",
              "The B-spline collocation's optimum (its default guesses, the default mesh): "
              f"{1e3 * spline.apex_height_m:.1f} mm, "
              f"takeoff {spline.takeoff_time_s:.3f} s. Its control points shot by the exact evaluator, then the "
              f"shooting's local solve from them (at most {a.budget} simulations):", "",
              "| w | shot at the collocation's points [mm] (gradient) | after the local solve [mm] | replay [mm] | "
              "takeoff [s] | beyond the ranges [deg] | stop | simulations | largest change of a point [Nm] |",
              "|---|---|---|---|---|---|---|---|---|"]
        for r in back:
            L.append(f"| {r['w']:g} | {r['start_mm']:.1f} ({r['start_gradient']}) | {mm(r['shot_mm'])} | {replay(r)} | "
                     f"{r['stop']} | {r['simulations']} | {r['moved']:.2e} |")
        write(L)
        tracks = list(ex.map(tracked, prob.cfg.problem.guesses))
        L += ["", "Starts that follow the guess's motion: the control points fitted by least squares to the "
              "structured guess's stance joint angles (and rates) through the simulation "
              "(`tracking_start` in this script), instead of `ShootingProblem.guess_start`'s fit to its "
              "inverse-dynamics torques, shot once and fed to the collocation:", "",
              "| start | largest angle residual [deg] | shot [mm] | replay [mm] | takeoff [s] | "
              "beyond the ranges [deg] | "
              "fit [s] | collocation from it [mm] (takeoff [s], verified) |", "|---|---|---|---|---|---|---|---|"]
        for r in tracks:
            L.append(f"| tracking guess {r['kind']} | {r['residual_deg']:.1f} | {mm(r['shot_mm'])} | {replay(r)} | "
                     f"{r['seconds']:.0f} | {col_cell(r)} |")
        write(L)
        paper = max((r for r in runs if r["w"] == 0 and r["replay_jumps"]), key=lambda r: r["replay_mm"], default=None)
        starts = [("the collocation's optimum", z_star, (spline.takeoff_time_s,
                                                         spline.apex_time_s - spline.takeoff_time_s))]
        if paper is not None:
            starts.append((f"the shooting's best of section 2 ({paper['label']}, w 0)", paper["z"],
                           (paper["takeoff_s"], paper["apex_s"] - paper["takeoff_s"])))
        if nested_start is not None:
            o, _ = shot(prob, nested_start[1])
            starts.append((*nested_start, (o["takeoff_s"], o["apex_s"] - o["takeoff_s"])))
        cons = list(ex.map(constrained, [(*st, a.sqp_iterations) for st in starts]))
        L += ["", "The shooting with the jump's ranges, contact and cone as constraints (SLSQP on the NLP of "
              "`benchmarks/constrained_shooting.py`: the collocation's class by simulation), from the "
              "collocation's optimum, from the paper-problem shooting's best and from the nested class's "
              "latest jump, each replayed with the stops and fed to the collocation:", "",
              "| start | constrained shooting [mm] (takeoff [s]) | largest violation | iterations | seconds | "
              "replay with the stops [mm] | beyond the ranges [deg] | "
              "collocation from it [mm] (takeoff [s], verified) |",
              "|---|---|---|---|---|---|---|---|"]
        for r in cons:
            L.append(f"| {r['label']} | {r['shot_mm']:.1f} ({r['shot_takeoff_s']:.3f}) | {r['violation']:.1e} | "
                     f"{r['iterations']} | {r['seconds']:.0f} | {r['replay_mm']:.1f}"
                     f"{'' if r['replay_jumps'] else ' (no jump)'} | {r['excursion_deg']:.1f} | {col_cell(r)} |")
    print("\n".join(write(L, running=False)))


if __name__ == "__main__":
    main()
