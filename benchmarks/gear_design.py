"""The gear ratio freed alone: ``jumpopt design configs/model_a_gear_design.yaml``, written up as docs/gear-ratio.md.

One co-design (:func:`jumpopt.app.design.run_design`, what ``jumpopt design`` runs) into a temporary folder;
the page formats that folder's ``summary.json`` (and ``nominal/summary.json``): the ratio and the height
against the nominal design, what holds the optimum, the physical bound, the starts, the verdict and the
checks that fail. Nothing on the page is typed: every number is read from the result.

Run: python benchmarks/gear_design.py --markdown docs/gear-ratio.md
(``--from DIR`` formats an earlier run's folder, which the run prints, without solving again.)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
import time
from pathlib import Path

from jumpopt import load_config
from jumpopt.app.design import run_design

ROOT = Path(__file__).resolve().parents[1]
CONFIG = "configs/model_a_gear_design.yaml"
KEY = "robot.motor.gear_ratio"
COMMAND = "python benchmarks/gear_design.py --markdown docs/gear-ratio.md"
RUN = "gear_design_run.json"          #: beside the result folder: the run's date, commit and wall time

#: how a check's value (and threshold) reads: (unit, scale); checks not named here are shown as they are
CHECK_UNITS = {"tracked_apex_inclination_error_deg": ("°", 1.0), "apex_inclination_error": ("°", 1.0),
               "tracked_height_error": ("%", 100.0),
               "tracked_stop_energy_J": ("mJ", 1e3), "stop_energy": ("mJ", 1e3),
               "tracked_toe_clearance_error": ("%", 100.0), "apex_toe_clearance_error": ("%", 100.0),
               "replay_height_error": ("%", 100.0), "energy_residual": ("%", 100.0),
               "refined_height_change": ("%", 100.0), "optimal_config_resolves": ("%", 100.0),
               "takeoff_time_error": ("ms", 1e3), "toe_drift": ("mm", 1e3), "flight_toe_height": ("mm", 1e3),
               "normal_force": ("N", 1.0), "stance_joint_error": ("°", 1.0)}


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def _commit() -> str:
    """The commit, and whether the code or configs the run used differ from it."""
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", "src", "configs")
    return (_git("rev-parse", "--short", "HEAD") or "unknown") + (" with uncommitted changes to src/configs"
                                                                  if dirty else "")


def _number(x, unit: str, scale: float) -> str:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return f"{x}"
    return f"{x * scale:.3g}{'' if unit in ('%', '°') else ' '}{unit}".rstrip()


def failed_check(name: str, check: dict) -> str:
    """``name: value (threshold t)`` in the check's unit."""
    unit, scale = CHECK_UNITS.get(name, ("", 1.0))
    return f"`{name}` {_number(check['value'], unit, scale)} (threshold {_number(check['threshold'], unit, scale)})"


def markdown(s: dict, nominal: dict, cfg, header: str) -> str:
    """The page, from the co-design's summary ``s`` and its nominal design's summary ``nominal``."""
    lo, hi = s["free"][KEY]
    g, g0 = s["optimal_design"][KEY], s["nominal_design"][KEY]
    h, h0 = s["jump_height_m"], s["nominal_jump_height_m"]
    limits = s["active_limits"]
    v = s.get("verification") or {}
    failed = v.get("failed_checks", [])
    checks = v.get("checks", {})
    rejected = s.get("codesign_optima_failing_verification", [])
    n_starts = 1 + len(cfg.problem.guesses)
    out = ["# The gear ratio freed alone", "", header, ""]
    out.append(f"`jumpopt design {CONFIG}` frees the gear ratio γ alone, within [{lo:g}, {hi:g}] (the nominal "
               f"{g0:g}). The co-design ends at **γ = {g:.2f}** and **{h * 1e3:.1f} mm** against the nominal "
               f"design's {h0 * 1e3:.1f} mm ({100 * s['height_gain_rel']:+.1f} %); held by: "
               + ("; ".join(limits) if limits else "nothing at a bound, an interior optimum") + ".")
    if s.get("resolved_jump_height_m") is not None:
        out[-1] += (f" `optimal_config.yaml` solved again with γ fixed reaches {s['resolved_jump_height_m'] * 1e3:.1f}"
                    f" mm warm-started from the co-design's optimum and "
                    f"{s['resolved_from_guesses_jump_height_m'] * 1e3:.1f} mm from its own guesses.")
    out.append("")
    if s.get("height_bound_m") and nominal.get("height_bound_m"):
        out.append(f"The physical bound grows with γ (the stroke work is γ τ_peak times the joint range): "
                   f"{s['height_bound_m']:.2f} m at γ = {g:.2f} against {nominal['height_bound_m']:.2f} m at the "
                   f"nominal {g0:g}; the co-designed jump reaches {100 * s['height_to_bound_ratio']:.0f} % of its "
                   f"bound, the nominal {100 * nominal['height_to_bound_ratio']:.0f} % of its own.")
        out.append("")
    if not limits:
        out.append("The optimum is interior: a higher ratio gives more torque at the joint (γ τ_M) but reaches "
                   "the back-EMF line at a lower joint speed (ω_n / γ), eqs (39)-(41).")
        out.append("")
    starts = (f"The co-design starts from the nominal optimum and from each of the config's "
              f"{len(cfg.problem.guesses)} guesses ({n_starts} starts)")
    if rejected:
        starts += (f"; {len(rejected)} of them end at an optimum that fails its verification: "
                   + "; ".join(f"from the {r['start']}, γ = {r['design'][KEY]:.2f} and {r['jump_height_m'] * 1e3:.1f} "
                               f"mm (failing {', '.join(r['failed_checks'])})" for r in rejected))
    if s.get("codesign_start"):
        starts += (f". The result is the verified optimum from the {s['codesign_start']}" if s.get("verified") else
                   f". None passes, so the result is the best of them, from the {s['codesign_start']}, with its "
                   "failed checks")
    out += [starts + ".", ""]
    if s.get("verified"):
        out.append(f"**Verified** (outcome: {s.get('outcome')}).")
    else:
        out.append(f"**Not verified** (outcome: {s.get('outcome')}): "
                   + ("; ".join(failed_check(n, checks[n]) for n in failed if n in checks) or "no check ran") + ".")
        t = v.get("tracked") or {}
        if any(n.startswith("tracked_") for n in failed) and t.get("tracked_apex_inclination_deg") is not None:
            out[-1] += (f" Tracked by eq. (26) on the nominal robot the flight ends at β = "
                        f"{t['tracked_apex_inclination_deg']:.1f}° against the plan's "
                        f"{t['plan_apex_inclination_deg']:.1f}°, with {t['tracked_stop_energy_J'] * 1e3:.1f} mJ "
                        "into the stops.")
    out += ["", "Why to read it as an upper estimate, not a design: the model has no rotor inertia (nor has the "
            "paper's eq. 28), so the reflected γ² J_rotor that penalises high ratios is missing; "
            + ("and the plan fails its tracked flight." if not s.get("verified") else
               "the plan passing its verification does not put that inertia back."), ""]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--markdown", type=Path, help="write the page to this file")
    ap.add_argument("--from", dest="source", type=Path, metavar="DIR",
                    help="format an earlier `jumpopt design` folder instead of solving")
    a = ap.parse_args()
    cfg = load_config(ROOT / CONFIG)
    t = time.perf_counter()
    if a.source is None:
        folder = Path(tempfile.mkdtemp(prefix="jumpopt-gear-design-")) / "design"
        print(f"results in {folder}", flush=True)
        run_design(cfg, folder, progress=True)
        run = {"date": time.strftime("%Y-%m-%d"), "commit": _commit(), "wall_s": time.perf_counter() - t}
        (folder.parent / RUN).write_text(json.dumps(run))
    else:
        folder = a.source
        known = folder.parent / RUN           # what the run that made the folder recorded
        run = json.loads(known.read_text()) if known.is_file() else {"date": time.strftime("%Y-%m-%d")}
    when = f"at commit {run['commit']}" if "commit" in run else f"from the earlier run in {folder}"
    wall = f", {run['wall_s']:.0f} s" if "wall_s" in run else ""
    s = json.loads((folder / "summary.json").read_text())
    nominal = json.loads((folder / "nominal" / "summary.json").read_text())
    header = (f"Generated {run['date']} by `{COMMAND}` {when} (`jumpopt design "
              f"{CONFIG}` through `jumpopt.app.design.run_design`; {s['scheme']} {s['stance_intervals']} + "
              f"{s['flight_intervals']} intervals; one machine, one run{wall}). Every number below is read from "
              "that run's summary.json.")
    text = markdown(s, nominal, cfg, header)
    print(text)
    if a.markdown:
        a.markdown.write_text(text)


if __name__ == "__main__":
    main()
