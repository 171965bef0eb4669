"""Figures of ``jumpopt track``: plan against the tracked jump, and the trials' apex heights."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from jumpopt.robot.layout import Q, U

#: the paper's experimental heights (Table 4), by model name
PAPER_EXPERIMENT_M = {"Model A": 0.550, "Model B": 0.419}

#: up to this many trials with an apex, :func:`plot_heights` draws each trial (a strip); more: a histogram
FEW_TRIALS = 15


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
        ax.axvline(ref.t_takeoff, color="0.6", lw=0.8, label="planned takeoff")
        if res.takeoff_time is not None:
            ax.axvline(res.takeoff_time, color="C1", lw=0.8, ls=":", label="tracked takeoff")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[1, 0].legend(fontsize=8)
    fig.suptitle(title + f"  (outcome of the tracked jump: {trial.row['failures'] or 'success'})", fontsize=10)
    fig.tight_layout()
    return fig, axes


def plot_heights(res: dict, rows: list, name: str):
    """The mismatched trials' apex heights (successes and failures that reached an apex) against the
    plan, the nominal tracked jump and the paper's experiment (Table 4): a histogram of the trial
    counts, or with at most :data:`FEW_TRIALS` of them each trial as a marker at its height (a strip,
    the trial's number up). Only what is drawn is in the legend."""
    fig, ax = plt.subplots(figsize=(7, 4))
    trials = [(r.get("trial", i), r["apex_height_m"] * 1e3, bool(r["success"]))
              for i, r in enumerate(rows) if r["apex_height_m"] is not None]
    groups = [([t for t in trials if t[2]], "C0", "o", "success"),
              ([t for t in trials if not t[2]], "C3", "X", "failed (reached an apex)")]
    groups = [g for g in groups if g[0]]
    if len(trials) > FEW_TRIALS:
        allh = [h for _, h, _ in trials]
        bins = np.linspace(min(allh), max(allh), 25) if max(allh) > min(allh) else 10
        ax.hist([[h for _, h, _ in g] for g, _, _, _ in groups], bins=bins, stacked=True,
                color=[c for _, c, _, _ in groups], label=[lab for _, _, _, lab in groups])
        ax.set_ylim(0, 1.3 * ax.get_ylim()[1])          # headroom for the legend
        ax.set_ylabel("trials (count per bin)")
    elif trials:
        for g, c, m, lab in groups:
            ax.plot([h for _, h, _ in g], [k for k, _, _ in g], m, color=c, ms=8, ls="none", label=lab)
        ax.set_ylabel("trial number")
        ks = [k for k, _, _ in trials]
        if all(isinstance(k, (int, np.integer)) for k in ks):
            ax.set_ylim(min(ks) - 0.7, max(ks) + 0.7)
    else:
        ax.text(0.5, 0.5, "no mismatched trial reached an apex", transform=ax.transAxes, ha="center", va="center")
        ax.set_ylabel("trials")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.axvline(res["plan"]["apex_height_m"] * 1e3, color="k", lw=1.5, label="plan")
    if res["nominal"]["apex_height_m"] is not None:
        ax.axvline(res["nominal"]["apex_height_m"] * 1e3, color="C1", ls="--", label="tracked, nominal robot")
    if name in PAPER_EXPERIMENT_M:
        ax.axvline(PAPER_EXPERIMENT_M[name] * 1e3, color="C2", ls=":", label="paper, experiment (Table 4)")
    t = res["trials"]
    rate = "-" if t["success_rate"] is None else f"{100 * t['success_rate']:.0f} %"
    good = (t.get("tracked_height") or {}).get("successful")
    if good and good["n"] and good["median_fraction"] is not None:       # a rate always comes with its height
        rate += f", their median {good['median_m'] * 1e3:.0f} mm = {100 * good['median_fraction']:.0f} % of the rise"
    no_apex = len(rows) - len(trials)
    ax.set_title(f"{name}: CoG apex height of {t['finished']} mismatched trials (success {rate})"
                 + (f"; {no_apex} without an apex, not shown" if no_apex else ""), fontsize=10)
    ax.set_xlabel("CoG height at apex [mm]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig, ax
