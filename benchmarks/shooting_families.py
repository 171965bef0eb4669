"""Why the paper's shooting and our collocation of the same B-spline class do not meet (issue 14).
Writes docs/shooting-families.md.

1. Scatter: n scrambled-Sobol control points (seed 1) shot once each (CVODES, no optimisation),
   Model A: how the trials end, when the jumps take off, how far their joints leave the jump's
   ranges (into the stops of eq. 31); the same with the mechanical stops moved 40 deg outwards.
2. Local solves (L-BFGS-B, exact gradient) from the config's guesses as torques
   (ShootingProblem.guess_start), with the joint-range penalty off (the paper's problem) and on
   (w = 100, 1000: the collocation's class), each fed to the B-spline collocation as its guess.

Run: python benchmarks/shooting_families.py [--samples 512] [--budget 300] [--workers 2] [--weights 0 100 1000]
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

import numpy as np

from jumpopt import load_config
from jumpopt.bspline_jump import BSplineJumpProblem
from jumpopt.metrics import jump_metrics
from jumpopt.shooting import ShootingProblem, sobol_starts
from jumpopt.verify import verify

ROOT = Path(__file__).resolve().parents[1]
WIDEN_DEG = 40.0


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


def shoot(args):
    widen, z = args
    if widen not in _PROBLEMS:
        _PROBLEMS[widen] = ShootingProblem(config(widen))
    prob = _PROBLEMS[widen]
    e = prob.exact.evaluate(np.asarray(z), gradient=False)
    excursion = None
    if e.status == "apex":
        excursion = jump_metrics(prob.trajectory(z), prob.cfg)["max_joint_range_excursion_deg"]
    return e.status, e.height, e.takeoff_time, excursion


def local(args):
    kind, w, budget = args
    cfg = config(penalty=w, budget=budget)
    prob = ShootingProblem(cfg)
    r = prob.local_solve(prob.guess_start(kind))
    traj, jumps = prob.replay(r["z"])
    m = jump_metrics(traj, cfg)
    out = {"kind": kind, "w": w, "shot_mm": None if r["jump_height_m"] is None else 1e3 * r["jump_height_m"],
           "replay_jumps": jumps, "replay_mm": 1e3 * m["jump_height_m"], "takeoff_s": m["takeoff_time_s"],
           "excursion_deg": m["max_joint_range_excursion_deg"], "stop": r["stop_reason"],
           "simulations": r["simulations"], "seconds": r["wall_time_s"]}
    jp = BSplineJumpProblem(load_config(ROOT / "configs" / "model_a.yaml"))
    try:
        guesses, params = jp.guess_from_trajectory(r["z"], traj)
    except ValueError as e:                 # e.g. a replay whose flight lasts 0 s: no guess to start from
        out.update(col_mm=None, col_note=str(e))
        return out
    js = jp.solve(guesses, parameters=params)
    v = verify(js.trajectory, jp.cfg.verification, config=jp.cfg)
    out.update(col_mm=1e3 * js.apex_height_m, col_success=js.success, col_verified=v.passed,
               col_takeoff_s=js.takeoff_time_s)
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=512)
    ap.add_argument("--budget", type=int, default=300)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--weights", type=float, nargs="+", default=[0.0, 100.0, 1000.0],
                    help="joint-range penalty weights of the local solves")
    a = ap.parse_args(argv)
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    prob = ShootingProblem(config())
    Z = sobol_starts(prob.dimension, a.samples, 1, prob.tau_max)
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.workers) as ex:
        scatter = {w: list(ex.map(shoot, [(w, list(z)) for z in Z], chunksize=8)) for w in (False, True)}
        runs = list(ex.map(local, [(k, w, a.budget) for w in a.weights for k in prob.cfg.problem.guesses]))
    wall = time.perf_counter() - t0
    L = ["# The shooting's families of jumps, and why it does not meet the collocation", "",
         f"Generated by `python benchmarks/shooting_families.py --samples {a.samples} --budget {a.budget} --weights "
         f"{' '.join(format(w, 'g') for w in a.weights)}` at commit "
         f"{commit}, {datetime.date.today().isoformat()}, on this project's 2-core machine ({wall:.0f} s). "
         "Model A, the paper's B-spline class (16 free control points within +-3.22 Nm).", "",
         f"## 1. {a.samples} random control points, shot once each", "",
         "| joint stops | trials ending | jumps: takeoff [s] | best jump [mm] | jumps beyond the jump's ranges "
         "(into the stops) |", "|---|---|---|---|---|"]
    for widen, rows in scatter.items():
        counts = Counter(r[0] for r in rows)
        jumps = [r for r in rows if r[0] == "apex"]
        tk = [r[2] for r in jumps]
        exc = [r[3] for r in jumps]
        L.append(f"| {'moved ' + format(WIDEN_DEG, 'g') + ' deg outwards' if widen else 'as built (eq. 31)'} | "
                 f"{', '.join(f'{k} {v}' for k, v in counts.most_common())} | "
                 + (f"{min(tk):.3f} ... {max(tk):.3f} | {1e3 * max(r[1] for r in jumps):.1f} | "
                    f"{sum(e > 0.5 for e in exc)} of {len(jumps)} by more than 0.5 deg "
                    f"(median {np.median(exc):.1f} deg)"
                    if jumps else "– | – | –") + " |")
    L += ["", "Every random jump is a quick hop: it takes off within a few tenths of a second of the start, "
          "never after a squat (the collocation's optimum of this class takes off at 0.41 s after a squat "
          "that stores 3.2 J in the spring). Moving the stops outwards makes the same hops higher: they "
          "lean on the stops.", "",
          "## 2. Local solves from the config's guesses, and the collocation from each", "",
          f"L-BFGS-B with the exact gradient, at most {a.budget} simulations; w is "
          "`baseline.joint_range_penalty_per_rad2_s` (0: the paper's problem, the stops hold the joints; > 0: "
          "the collocation's class, the joints penalised beyond the jump's ranges). The shooting's optimum "
          "(replayed by DOP853 at 1e-9) is then the B-spline collocation's guess.", "",
          "| start | w | shot [mm] | replay [mm] | takeoff [s] | beyond the ranges [deg] | stop | simulations | "
          "collocation from it [mm] (takeoff [s], verified) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in runs:
        shot = "–" if r["shot_mm"] is None else f"{r['shot_mm']:.1f}"
        col = (f"no guess: {r['col_note']}" if r["col_mm"] is None else
               f"{r['col_mm']:.1f} ({r['col_takeoff_s']:.3f}, {'yes' if r['col_verified'] else 'no'}"
               f"{'' if r['col_success'] else ', IPOPT did not converge'})")
        L.append(f"| guess {r['kind']} | {r['w']:g} | {shot} | {r['replay_mm']:.1f}"
                 f"{'' if r['replay_jumps'] else ' (no jump)'} | {r['takeoff_s']:.3f} | {r['excursion_deg']:.1f} | "
                 f"{r['stop']} | {r['simulations']} | {col} |")
    (ROOT / "docs" / "shooting-families.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))


if __name__ == "__main__":
    main()
