"""What costs height under mismatch: the trials' apex heights regressed on their drawn factors.

Reads a ``trials.csv`` of ``jumpopt track``; fits apex height = c + sum_i b_i (factor_i - mean_i) over
the trials that reached an apex (least squares), and lists each factor's effect across its drawn range
(b_i times its 5-95 % span), largest first, with the share of the height variance the fit explains.

    python benchmarks/tracking_sensitivity.py results/compare/model_a/tracking/trials.csv
"""

from __future__ import annotations

import csv
import sys

import numpy as np

FACTOR_SKIP = {"peak_command_Nm", "saturated_share"}


def sensitivity_rows(rows: list, outcome_columns) -> tuple[list, float, float]:
    """(effects, R², median apex) from trial rows (dicts; a trials.csv's or track_plan's ``_rows``)."""
    rows = [r for r in rows if r["trial"] != "nominal" and r["apex_height_m"] not in (None, "")]
    names = [k for k in rows[0] if k not in outcome_columns and k not in FACTOR_SKIP and k != "trial"]
    names = [n for n in names if len({float(r[n]) for r in rows}) > 1]
    X = np.array([[float(r[n]) for n in names] for r in rows])
    h = np.array([float(r["apex_height_m"]) for r in rows])
    A = np.column_stack([np.ones(len(h)), X - X.mean(axis=0)])
    coef, *_ = np.linalg.lstsq(A, h, rcond=None)
    r2 = 1 - np.sum((h - A @ coef) ** 2) / np.sum((h - h.mean()) ** 2)
    span = np.quantile(X, 0.95, axis=0) - np.quantile(X, 0.05, axis=0)
    effects = sorted(zip(names, coef[1:] * span), key=lambda e: -abs(e[1]))
    return effects, float(r2), float(np.median(h))


def markdown(effects, r2, median, title: str, top: int = 8) -> str:
    lines = [f"{title}: median apex {median * 1e3:.1f} mm; a linear fit on the drawn factors explains "
             f"R² = {r2:.2f} of the variance.\n",
             "| factor | effect on the apex height across its 5–95 % range [mm] |", "|---|---|"]
    lines += [f"| {n} | {e * 1e3:+.1f} |" for n, e in effects[:top]]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    from jumpopt.app.track import TRIAL_COLUMNS
    for p in sys.argv[1:]:
        with open(p, newline="") as fh:
            rows = list(csv.DictReader(fh))
        print(markdown(*sensitivity_rows(rows, TRIAL_COLUMNS), title=p))
