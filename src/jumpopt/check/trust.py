"""The levels of trust in a plan, named once, each with its numbers (issue 28 §2).

* **planned**: the solver found an optimum;
* **verified on the model**: its open-loop replay, fine resample, energy audit and its flight tracked by
  eq. (26) on the nominal robot pass every threshold of ``verification``
  (:func:`~jumpopt.check.verify.verify`);
* **robust**: tracked by eq. (26) on ``tracking.trials`` mismatched robots (seed ``tracking.seed``), at
  least ``verification.min_robust_success`` of them succeed (:func:`~jumpopt.check.tracking.track_plan`).

A level counts only when every level below it is reached. :func:`trust` gives what ``summary.json``,
``tracking.json`` and ``comparison.json`` hold under ``"trust"``; the exit status of each command for the
level it reached is :mod:`jumpopt.app.exit_status`'s.
"""

from __future__ import annotations

#: the levels, lowest first ("none": not even planned)
LEVELS = ("none", "planned", "verified", "robust")
#: what each level means, in the words a printout and a table use
MEANING = {"none": "no optimum", "planned": "planned (solved), not verified",
           "verified": "verified on the model", "robust": "robust (verified, and tracked on mismatched robots)"}


def trust(solved: bool, verification=None, tracking: dict | None = None) -> dict:
    """The level reached and the numbers of each level.

    ``verification``: a :class:`~jumpopt.check.verify.Verification` (or its ``to_dict()``), None when not
    run; ``tracking``: what :func:`~jumpopt.check.tracking.track_plan` returns (or ``tracking.json``), None
    when not run. A level not assessed is ``"reached": None``."""
    if verification is not None and not isinstance(verification, dict):
        verification = verification.to_dict()
    planned = {"reached": bool(solved)}
    verified = {"reached": None if verification is None else bool(verification["passed"]),
                "failed_checks": [] if verification is None else list(verification["failed_checks"])}
    if tracking is not None and verification is not None and not tracking["nominal"]["passed"]:
        # the nominal robot tracked again by the tracking command, at tracking's thresholds
        verified["reached"] = False
        verified["failed_checks"] += [f"tracked_nominal_{k}" for k, c in tracking["nominal"]["checks"].items()
                                      if not c["passed"]]
    robust = {"reached": None}
    if tracking is not None and tracking.get("trials", {}).get("requested"):
        t = tracking["trials"]
        h = (t.get("tracked_height") or {}).get("successful") or {}
        robust = {"reached": bool(t["passed"]) and not tracking.get("interrupted", False),
                  "success_rate": t["success_rate"], "min_robust_success": t["min_robust_success"],
                  "trials": t["finished"], "seed": t["seed"],
                  "successful_median_height_m": h.get("median_m"), "successful_q05_height_m": h.get("q05_m"),
                  "successful_median_rise_fraction": h.get("median_fraction"),
                  "successful_q05_rise_fraction": h.get("q05_fraction")}
    level = "none"
    if planned["reached"]:
        level = "planned"
        if verified["reached"]:
            level = "verified"
            if robust["reached"]:
                level = "robust"
    return {"level": level, "meaning": MEANING[level], "planned": planned, "verified": verified,
            "robust": robust}


def level_text(t: dict) -> str:
    """One line: the level reached and the numbers that decide it."""
    parts = [MEANING[t["level"]]]
    v = t["verified"]
    if v["reached"] is False:
        parts.append("failed: " + ", ".join(v["failed_checks"]))
    r = t["robust"]
    if r["reached"] is None:
        if t["level"] == "verified":
            parts.append("robustness not assessed")
    else:
        rate = r["success_rate"]
        h, q = r.get("successful_median_height_m"), r.get("successful_q05_height_m")
        parts.append(f"{'-' if rate is None else f'{100 * rate:.0f}'} % of {r['trials']} mismatched robots succeed "
                     f"(robust needs {100 * r['min_robust_success']:.0f} %)"
                     + (f", their apex median {h * 1e3:.1f} mm, 5th percentile {q * 1e3:.1f} mm" if h and q else ""))
    return "; ".join(parts)
