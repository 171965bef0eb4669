"""``jumpopt solve`` of ``problem.task: jump_and_land`` (issue 31): the jump through touchdown and a landing to
rest, solved, verified and written.

The folder holds what a jump's does for the part up to the apex (``summary.json``, ``trajectory.csv``,
``jump.png``, ``resolved_config.yaml``: ``track``, ``mujoco`` and ``export`` read it as a jump), and the landing:
``landing.csv`` (the flight from takeoff to touchdown and the landing stance, one row per sample, the touchdown
instant on both sides), ``landing.png`` (the motion strip to rest, the ground force with the impulse, the energy
per phase) and a ``landing`` section in ``summary.json``: the impact, the peaks, the energy shares, the price of
the landing in height (against the apex-only optimum of the same robot, solved first), and the landing's
checks (:func:`jumpopt.check.landing.landing_checks`), which join the jump's verification.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.app.atomic_files import save_figure, write_csv
from jumpopt.app.jump_files import TrajectoryFileError
from jumpopt.check.landing import landing_checks, landing_numbers, phase_energy
from jumpopt.check.verify import Check, verify
from jumpopt.config.schema import Config
from jumpopt.jump.hop import StartSolveFailed
from jumpopt.jump.landing import LandingProblem, LandingSolution
from jumpopt.jump.trajectory import MotionTrajectory
from jumpopt.plots.landing import plot_landing
from jumpopt.robot.layout import CONTROL_NAMES, STATE_NAMES, F

LANDING_COLUMNS = ["t", "phase", *STATE_NAMES, *CONTROL_NAMES, "f_x", "f_z"]


def landing_rows(traj: MotionTrajectory, n_flight: int = 400, n_landing: int = 600) -> list:
    t, ph = traj.grid(2, n_flight, n_landing)
    keep = ph != "stance"
    s = traj.sample(t[keep], ph[keep])
    return [[float(ti), p, *np.r_[q, dq], *tau, f[F["f_x"]], f[F["f_z"]]]
            for ti, p, q, dq, tau, f in zip(s["t"], ph[keep], s["q"], s["dq"], s["tau"], s["f"])]


def read_landing_csv(path) -> dict:
    """``landing.csv`` as ``{"flight": {"t", "x", "u"}, "landing": {...}}`` (checked: its columns, finite numbers,
    rising times per phase, the landing after the flight)."""
    f = Path(path)
    f = f / "landing.csv" if f.is_dir() else f
    where = f"RESULT_DIR = {str(f.parent)!r}"
    if not f.is_file():
        raise TrajectoryFileError(f"{where}: expected a jump_and_land result folder (landing.csv)")
    with open(f, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for ph in ("flight", "landing"):
        rs = [r for r in rows if r.get("phase") == ph]
        try:
            vals = np.array([[float(r[c]) for c in LANDING_COLUMNS if c != "phase"] for r in rs])
        except (TypeError, ValueError, KeyError):
            raise TrajectoryFileError(f"{where}: landing.csv: expected numbers in columns "
                                      f"{', '.join(LANDING_COLUMNS)}") from None
        col = [c for c in LANDING_COLUMNS if c != "phase"]
        t = vals[:, col.index("t")] if len(rs) else np.zeros(0)
        if len(rs) < 2 or not np.all(np.isfinite(vals)) or np.any(np.diff(t) <= 0):
            raise TrajectoryFileError(f"{where}: landing.csv: expected >= 2 rows of phase {ph}, finite, times rising")
        out[ph] = {"t": t, "x": vals[:, [col.index(c) for c in STATE_NAMES]],
                   "u": vals[:, [col.index(c) for c in CONTROL_NAMES]]}
    if not math.isclose(out["landing"]["t"][0], out["flight"]["t"][-1], abs_tol=1e-9):
        raise TrajectoryFileError(f"{where}: landing.csv: expected the landing to start at the touchdown, the flight's "
                                  "last time")
    return out


def price_of_landing(ls: LandingSolution) -> dict:
    """The landed jump's apex against the apex-only optimum of the same robot (what the landing costs)."""
    h0 = ls.apex_only.apex_height_m if ls.apex_only is not None else None
    h = ls.apex_height_m
    return {"apex_only_height_m": h0, "landed_height_m": h,
            "price_m": None if h0 is None else h0 - h, "price_rel": None if h0 is None else (h0 - h) / h0}


def landing_summary(cfg: Config, ls: LandingSolution, check: bool = True) -> tuple[dict, list]:
    """The ``landing`` section of summary.json and the landing's checks (as :class:`Check`)."""
    traj = ls.trajectory
    loss = ls.impact_energy_lost()
    out = {"objective": cfg.landing.objective, "status": ls.status, "success": ls.success,
           **landing_numbers(traj, ls.impulse, loss), "price_of_landing": price_of_landing(ls),
           "energy_per_phase": phase_energy(traj, loss),
           "rotor_inertia_kg_m2": cfg.robot.motor.rotor_inertia, "attempts": ls.attempts}
    checks = []
    if check and ls.success:
        numbers, verdicts = landing_checks(traj, ls.impulse, loss, cfg)
        out["replay"] = numbers
        out["checks"] = verdicts
        checks = [Check(f"landing_{k}", **c) for k, c in verdicts.items()]
    return out, checks


def solve_landing_into(folder: Path, cfg: Config, check: bool = True, progress: bool = True, problem=None):
    """Solve the jump-and-land NLP (from the jump's optimum reversed), verify the jump's part (as a jump's) and
    the landing, and write the folder's files. Returns (summary, LandingSolution, the problem, verification)."""
    from jumpopt.app.jump_files import write_jump_files
    from jumpopt.app.solve import _progress_printer, jump_summary, print_summary
    lp = problem or LandingProblem(cfg)
    if progress:
        print(f"{cfg.name}: jump and land ({cfg.problem.scheme}, push {lp.n_stance} + flight {lp.n_flight} + "
              f"descent {cfg.landing.descent_intervals} + landing {cfg.landing.stance_intervals} intervals), "
              f"landing objective {cfg.landing.objective}", flush=True)
    try:
        ls = lp.solve(progress=_progress_printer("  ") if progress else None)
    except StartSolveFailed as e:              # no optimum: a summary that says so (exit 1)
        from jumpopt.app.atomic_files import write_json
        from jumpopt.app.jump_files import write_config
        from jumpopt.check.trust import trust
        summary = {"config": cfg.name, "task": "jump_and_land", "status": f"start_failed: {e.start.status}",
                   "success": False, "landing": {"status": str(e), "success": False}, "verification": None,
                   "verified": False, "trust": trust(False, None, None)}
        write_json(folder / "summary.json", summary)
        write_config(folder, cfg)
        if progress:
            print(f"  SOLVE FAILED: {e}")
        return summary, None, lp, None
    verification = verify(ls.jump.trajectory, cfg) if (check and ls.success) else None
    section, checks = landing_summary(cfg, ls, check)
    if verification is not None:
        verification.add({}, checks)
    summary = jump_summary(cfg, ls.jump, verification, lp, method="collocation")
    summary.update({"task": "jump_and_land", "landing": section, "success": bool(ls.success),
                    "status": ls.status})
    write_jump_files(folder, cfg, ls.jump.trajectory, summary, title=f"{cfg.name}: jump (to the apex)")
    write_csv(folder / "landing.csv", LANDING_COLUMNS, landing_rows(ls.trajectory))
    if ls.success:
        fig, _ = plot_landing(ls.trajectory, section, section["energy_per_phase"], title=f"{cfg.name}: jump and land")
        save_figure(fig, folder / "landing.png")
        plt.close(fig)
    if progress:
        print_summary(summary)
        print_landing(section)
    return summary, ls, lp, verification


def print_landing(s: dict) -> None:
    p = s["price_of_landing"]
    h0 = p["apex_only_height_m"]
    print(f"  landing ({s['objective']}): {s['status']}; apex {p['landed_height_m'] * 1e3:.1f} mm"
          + ("" if h0 is None else f" against {h0 * 1e3:.1f} mm apex-only (price {p['price_m'] * 1e3:+.1f} mm)"))
    if not s["success"]:
        return
    sh = s["shares_of_landing_energy"]
    print(f"  touchdown {s['touchdown_time_s']:.3f} s at {s['touchdown_cog_speed_m_per_s']:.2f} m/s: impulse "
          f"{s['impulse_normal_N_s']:.3f} N s, {s['impact_energy_lost_J']:.3f} J lost; peak ground force "
          f"{s['peak_ground_force_N']:.1f} N ({s['peak_ground_force_per_mg']:.2f} m g); lowest CoG "
          f"{s['lowest_cog_m'] * 1e3:.1f} mm; at rest after {s['time_to_rest_s']:.3f} s")
    print(f"  the landing's {s['landing_energy_J']:.2f} J: impact {100 * sh['impact']:.0f} %, motors absorb "
          f"{100 * sh['motors_absorbed']:.0f} %, spring stores {100 * sh['spring_stored']:.0f} %")
    c = s.get("checks")
    if c:
        bad = [k for k, v in c.items() if not v["passed"]]
        print("  landing checks: " + ("PASSED" if not bad else "FAILED: " + ", ".join(bad)))


def is_landing_folder(result_dir) -> bool:
    """Whether a result folder holds a jump-and-land solve (its ``landing.csv``)."""
    return (Path(result_dir) / "landing.csv").is_file()


def load_motion(result_dir) -> tuple[Config, MotionTrajectory]:
    """The config and the whole planned motion (push, flight to touchdown, landing) of a jump-and-land folder:
    the push from ``trajectory.csv``, the flight and the landing from ``landing.csv``, the apex time from the jump
    part's own flight."""
    from jumpopt.app.jump_files import read_trajectory_csv
    from jumpopt.app.track import load_plan
    from jumpopt.robot.model import robot_of
    cfg, jump = load_plan(result_dir)
    data = read_trajectory_csv(Path(result_dir), what="RESULT_DIR", problem=cfg.problem)
    land = read_landing_csv(result_dir)
    table = {"stance": data["stance"], "flight": land["flight"], "landing": land["landing"]}
    return cfg, MotionTrajectory.from_table(table, robot_of(cfg.robot), jump.t_end)
