"""Figures of ``jumpopt track``: plan against the tracked jump, and the trials' apex heights."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.robot.layout import Q, U

#: the paper's experimental heights (Table 4), by model name
PAPER_EXPERIMENT_M = {"Model A": 0.550, "Model B": 0.419}


def plot_tracking(plan, trial, ref, title: str = ""):
    """Joint angles and torques of the plan (lines) and of the tracked nominal jump (the robot's delivered
    torque, and the command before saturation), with the plan's and the robot's takeoff marked."""
    res = trial.result
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), sharex=True)
    t = plan.grid(400, 200)
    s = plan.sample(t)
    for col, (joint, name) in enumerate((("theta1", "hip"), ("theta2", "knee"))):
        ax = axes[0, col]
        ax.plot(t, np.rad2deg(s["q"][:, Q[joint]]), "k-", lw=1.2, label="plan")
        ax.plot(res.t, np.rad2deg(res.q[:, Q[joint]]), "C1--", lw=1.2, label="tracked")
        ax.set_ylabel(f"{name} angle [deg]")
        ax = axes[1, col]
        tau = "tau1" if col == 0 else "tau2"
        ax.plot(t, s["tau"][:, U[tau]], "k-", lw=1.0, label="plan (feed-forward)")
        ax.step(res.t, res.tau[:, U[tau]], "C1-", lw=0.9, where="post", label="tracked (delivered)")
        if res.command is not None:
            ax.step(res.t, res.command[:, U[tau]], "C0:", lw=0.8, where="post", label="command")
        ax.set_ylabel(f"{name} torque [Nm]")
        ax.set_xlabel("time [s]")
    for ax in axes.flat:
        ax.axvline(ref.t_takeoff, color="0.6", lw=0.8)
        if res.takeoff_time is not None:
            ax.axvline(res.takeoff_time, color="C1", lw=0.6, ls=":")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    fig.suptitle(title + f"  (grey: planned takeoff; outcome: {trial.row['failures'] or 'success'})", fontsize=10)
    fig.tight_layout()
    return fig, axes


def plot_heights(res: dict, rows: list, name: str):
    """Histogram of the mismatched trials' apex heights (successes and failures that reached an apex),
    against the plan, the nominal tracked jump and the paper's experiment (Table 4)."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ok = [r["apex_height_m"] * 1e3 for r in rows if r["success"] and r["apex_height_m"] is not None]
    bad = [r["apex_height_m"] * 1e3 for r in rows if not r["success"] and r["apex_height_m"] is not None]
    allh = ok + bad
    bins = np.linspace(min(allh), max(allh), 25) if len(allh) > 1 and max(allh) > min(allh) else 10
    if ok or bad:
        ax.hist([ok, bad], bins=bins, stacked=True, color=["C0", "C3"], label=["success", "failed (reached an apex)"])
    ax.axvline(res["plan"]["apex_height_m"] * 1e3, color="k", lw=1.5, label="plan")
    if res["nominal"]["apex_height_m"] is not None:
        ax.axvline(res["nominal"]["apex_height_m"] * 1e3, color="C1", ls="--", label="tracked, nominal robot")
    if name in PAPER_EXPERIMENT_M:
        ax.axvline(PAPER_EXPERIMENT_M[name] * 1e3, color="C2", ls=":", label="paper, experiment (Table 4)")
    t = res["trials"]
    rate = "-" if t["success_rate"] is None else f"{100 * t['success_rate']:.0f} %"
    ax.set_title(f"{name}: CoG apex height of {t['finished']} mismatched trials (success {rate})", fontsize=10)
    ax.set_xlabel("CoG height at apex [mm]")
    ax.set_ylabel("trials")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig, ax
