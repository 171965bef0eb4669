"""``jumpopt solve`` of ``problem.task: hop`` (issue 32): one period of a vertical hop, solved, verified and written.

The folder holds ``summary.json`` (its ``hop`` section: the period, the impact, each energy per hop and cost of
transport, the replay and the checks, the verdict as a solve's), ``hop.csv`` (the period, one row per sample of
each phase: t, phase, the states, the torques, f_z), ``hop.png`` (:func:`jumpopt.plots.hop.plot_hop`) and
``resolved_config.yaml``. ``track``, ``mujoco`` and ``export`` do not read a hop folder yet (they expect a jump's
``trajectory.csv``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import save_figure, write_csv, write_json
from jumpopt.app.jump_files import write_config
from jumpopt.check.hop import hop_checks
from jumpopt.check.trust import trust
from jumpopt.check.verify import Check, Verification
from jumpopt.config.schema import Config
from jumpopt.jump.hop import HopProblem, HopSolution, StartSolveFailed
from jumpopt.plots.hop import plot_hop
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
