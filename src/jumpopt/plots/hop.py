"""Figures of a periodic hop (issue 32): the motion strip of one period, the phase portrait of the joints (closed
loops: the orbit), the CoG height and the ground force with the touchdown impulse marked, and the energy per hop.
Each returns ``(fig, axes)``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from jumpopt.jump.hop import HopSolution
from jumpopt.plots.jump import STANCE_COLOR, draw_robot
from jumpopt.robot.layout import JOINTS, X

FLIGHT_COLOR = "C1"
COLORS = {"descent": FLIGHT_COLOR, "stance": STANCE_COLOR, "flight": FLIGHT_COLOR}


def plot_hop_strip(sol: HopSolution, ax=None, n: int = 11, title: str = ""):
    """Stick figures over one period, apex to apex, side by side, coloured by phase."""
    fig, ax = (plt.subplots(figsize=(12, 3.5)) if ax is None else (ax.figure, ax))
    s = sol.sample(60)
    idx = np.unique(np.r_[np.linspace(0, len(s["t"]) - 1, n).astype(int)])
    step = 0.0
    for i in idx:
        q = s["x"][i, X.q]
        draw_robot(ax, sol.robot, q, color=COLORS[s["phase"][i]], dx=step)
        step += 0.16
    ax.axhline(0, color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_xticks(0.16 * np.arange(len(idx)), [f"{s['t'][i]:.2f}" for i in idx], fontsize=7)
    ax.set(xlabel="time of the snapshot [s] (the snapshots spread in x)", ylabel="height z [m]",
           title=title or "one period of the hop, apex to apex")
    ax.legend(handles=[Line2D([], [], color=FLIGHT_COLOR, lw=2, label="flight"),
                       Line2D([], [], color=STANCE_COLOR, lw=2, label="stance"),
                       Line2D([], [], color="C3", ls="none", marker="x", label="CoG")], fontsize=7, loc="upper left")
    return fig, ax


def plot_phase_portrait(sol: HopSolution, ax=None):
    """Each joint's angle against its rate over the period: a closed loop (the orbit), touchdown's jump in rate
    (the impact) a straight segment."""
    fig, ax = (plt.subplots(figsize=(5, 4)) if ax is None else (ax.figure, ax))
    s = sol.sample(150)
    for j, c in zip(JOINTS, ("C0", "C3")):
        th, w = np.rad2deg(s["x"][:, X[j]]), s["x"][:, X[f"d{j}"]]
        ax.plot(th, w, color=c, lw=1.5, label={"theta1": "hip", "theta2": "knee"}[j])
        ax.plot(th[0], w[0], "o", color=c, ms=5)
    ax.set(xlabel="joint angle [deg]", ylabel="joint rate [rad/s]", title="phase portrait (o: the apex)")
    ax.legend(fontsize=7)
    return fig, ax


def plot_height_and_force(sol: HopSolution, ax=None):
    """The CoG height and f_z over the period, the touchdown impulse marked."""
    fig, ax = (plt.subplots(figsize=(6, 3.5)) if ax is None else (ax.figure, ax))
    s = sol.sample(150)
    ax.plot(s["t"], 1e3 * s["x"][:, X["z_G"]], color="k", lw=1.5, label="CoG height [mm]")
    ax.set(xlabel="time [s]", ylabel="CoG height [mm]")
    ax2 = ax.twinx()
    ax2.plot(s["t"], s["f_z"], color=STANCE_COLOR, lw=1.2, label="f_z [N]")
    t_td = sol.phase("stance").t0
    ax2.axvline(t_td, color="0.4", ls=":", lw=1)
    ax2.annotate(f"touchdown: impulse L_z = {sol.impulse[1]:.3f} N s", (t_td, 1.0), xycoords=("data", "axes fraction"),
                 xytext=(4, -12), textcoords="offset points", fontsize=7)
    ax2.set_ylabel("ground force f_z [N]")
    ax.set_title("CoG height and ground force")
    return fig, (ax, ax2)


def plot_energy_per_hop(energy: dict, ax=None):
    """Per hop: the motors' positive and negative work, their heat, the electrical energy with regeneration off,
    the impact's loss [J]."""
    fig, ax = (plt.subplots(figsize=(5, 3.5)) if ax is None else (ax.figure, ax))
    terms = (("motor_positive_work_J", "positive work", "C3"), ("motor_negative_work_J", "negative work", "C9"),
             ("impact_energy_lost_J", "impact loss", "k"), ("heat_J", "heat I²R", "C1"),
             ("electrical_no_regeneration_J", "electrical", "C4"))
    vals = [energy[k] for k, _, _ in terms]
    bars = ax.bar(range(len(terms)), vals, color=[c for _, _, c in terms])
    ax.bar_label(bars, [f"{v:.2f}" for v in vals], fontsize=7, padding=2)
    ax.set_xticks(range(len(terms)), [lab for _, lab, _ in terms], fontsize=7, rotation=25, ha="right")
    ax.axhline(0, color="0.3", lw=0.8)
    lo, hi = min(vals + [0.0]), max(vals + [0.0])
    ax.set_ylim(lo - 0.12 * (hi - lo), hi + 0.12 * (hi - lo))
    ax.set(ylabel="energy per hop [J]", title="energy per hop (electrical: per motor max(0, P + I²R))")
    return fig, ax


def plot_hop(sol: HopSolution, energy: dict, title: str = ""):
    """The four figures on one page."""
    fig = plt.figure(figsize=(13, 8))
    gs = fig.add_gridspec(2, 3, height_ratios=(1, 1))
    plot_hop_strip(sol, ax=fig.add_subplot(gs[0, :]), title=title)
    plot_phase_portrait(sol, ax=fig.add_subplot(gs[1, 0]))
    plot_height_and_force(sol, ax=fig.add_subplot(gs[1, 1]))
    plot_energy_per_hop(energy, ax=fig.add_subplot(gs[1, 2]))
    fig.tight_layout()
    return fig, fig.axes


def plot_hop_series(res: dict, rows: list, title: str = ""):
    """A tracked hop series (``jumpopt track`` of a hop folder): the apex height per hop of the nominal robot, the
    mismatched robots' (each a thin line, ending where its series failed) and their median, against the plan's apex;
    right, the nominal robot's body angle at each apex against the plan's (the orbit's unstable direction, when it
    is)."""
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [2, 1]})
    plan = res["plan"]["apex_height_m"] * 1e3
    for r in rows:
        hs = [h["apex_height_m"] for h in r["hops"] if h["apex_height_m"] is not None]
        if hs:
            ax.plot(np.arange(1, len(hs) + 1), np.array(hs) * 1e3, color="0.75", lw=0.7)
    med = [(p["hop"], p["median_apex_m"]) for p in (res["trials"].get("apex_per_hop") or []) if p["median_apex_m"]]
    if med:
        ax.plot(*np.array(med).T * [[1], [1e3]], color="C0", lw=1.5, marker=".",
                label=f"mismatched robots' median ({res['trials']['finished']} robots; grey: each)")
    nom = [h for h in res["nominal"]["hops"] if h["apex_height_m"] is not None]
    if nom:
        ax.plot([h["hop"] for h in nom], [h["apex_height_m"] * 1e3 for h in nom], color="C3", lw=2, marker="o",
                label=f"nominal robot ({res['nominal']['hops_completed']}/{res['hops']} hops"
                      + (f", {res['nominal']['failures']}" if res["nominal"]["failures"] else "") + ")")
    ax.axhline(plan, color="k", ls="--", lw=1, label=f"plan's apex {plan:.1f} mm")
    ax.set(xlabel="hop", ylabel="CoG apex height [mm]", xlim=(0.5, res["hops"] + 0.5),
           title=title or "tracked hops, apex after apex")
    ax.legend(fontsize=7)
    body = res["nominal"].get("apex_body_angle_deg") or []
    if body:
        bx.plot(np.arange(1, len(body) + 1), body, color="C3", marker="o", label="nominal robot")
        bx.axhline(res["plan"]["apex_body_angle_deg"], color="k", ls="--", lw=1, label="plan")
        bx.legend(fontsize=7)
    bx.set(xlabel="hop", ylabel="body angle phi at the apex [deg]", title="the body angle (not actuated)")
    fig.tight_layout()
    return fig, (ax, bx)
