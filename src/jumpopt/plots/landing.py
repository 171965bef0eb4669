"""Figures of a jump through its landing (issue 31): the motion strip from the squat through the apex to rest,
the ground force with the touchdown impulse marked, and the energy per phase. Each returns ``(fig, axes)``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from jumpopt.jump.trajectory import MotionTrajectory
from jumpopt.plots.jump import SEGMENTS, STANCE_COLOR, draw_robot
from jumpopt.robot.layout import F, Q

LANDING_COLOR, FLIGHT_COLOR = "C2", "C1"
ENERGY_TERMS = (("motor_positive_work_J", "motors, positive work", "C3"),
                ("motor_negative_work_J", "motors, negative work", "C9"),
                ("spring_change_J", "spring energy change", "C0"),
                ("gravity_change_J", "gravity energy change", "0.5"),
                ("kinetic_change_J", "kinetic energy change", "C1"),
                ("impact_loss_J", "lost in the impact", "k"))


def _color(traj: MotionTrajectory, t: float) -> str:
    return STANCE_COLOR if t <= traj.t_takeoff else FLIGHT_COLOR if t <= traj.t_touchdown else LANDING_COLOR


def plot_motion_strip(traj: MotionTrajectory, ax=None, n: int = 13, title: str = ""):
    """Stick figures from the start to rest, side by side, coloured by phase (push, flight, landing)."""
    fig, ax = (plt.subplots(figsize=(13, 4)) if ax is None else (ax.figure, ax))
    ts = np.unique(np.r_[np.linspace(0, traj.t_end, n - 3), traj.t_takeoff, traj.t_apex, traj.t_touchdown])
    s = traj.sample(ts)
    spans = []
    for q in s["q"]:
        p = traj.robot.positions(q)
        xs = [p[k][0] for a in SEGMENTS for k in a] + [p["hip"][0] + 0.04 * np.cos(q[Q["phi"]] + np.pi / 2)]
        spans.append((min(xs), max(xs), p["hip"][0]))
    gap, dx, shifts = 0.02, 0.0, []
    for i, (lo, _, _) in enumerate(spans):
        dx = 0.0 if i == 0 else dx + spans[i - 1][1] - lo + gap
        shifts.append(dx)
    for t, q, d in zip(ts, s["q"], shifts):
        draw_robot(ax, traj.robot, q, color=_color(traj, t), dx=d)
    ax.axhline(0, color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_xlim(spans[0][0] - 3 * gap, shifts[-1] + spans[-1][1] + 3 * gap)
    ax.set_xticks([d + hip for d, (_, _, hip) in zip(shifts, spans)], [f"{t:.2f}" for t in ts], fontsize=7)
    ax.set(xlabel="time of the snapshot [s] (the snapshots spread in x)", ylabel="height z [m]",
           title=title or "the whole motion: push, flight, touchdown, landing to rest")
    ax.legend(handles=[Line2D([], [], color=STANCE_COLOR, lw=2, label="push"),
                       Line2D([], [], color=FLIGHT_COLOR, lw=2, label="flight"),
                       Line2D([], [], color=LANDING_COLOR, lw=2, label="landing"),
                       Line2D([], [], color="C3", ls="none", marker="x", label="CoG")], fontsize=7, loc="upper left")
    return fig, ax


def plot_ground_force(traj: MotionTrajectory, numbers: dict, ax=None, label: str = "", color="C0"):
    """f_z over the push and the landing (zero in flight), the touchdown impulse marked (N s)."""
    fig, ax = (plt.subplots(figsize=(7, 3.5)) if ax is None else (ax.figure, ax))
    t, ph = traj.grid(300, 60, 300)
    s = traj.sample(t, ph)
    fz = np.where(ph == "flight", 0.0, s["f"][:, F["f_z"]])
    mg = traj.robot.total_mass * traj.robot.g
    ax.plot(t, fz / mg, color=color, label=label or "f_z / m g (plan)")
    lam = numbers["impulse_normal_N_s"]
    ax.axvline(traj.t_touchdown, color="k", ls=":", lw=1)
    ax.annotate(f"impulse L_z = {lam:.3f} N s\n({100 * numbers['impact_loss_share_of_touchdown_kinetic']:.0f} % of "
                f"the kinetic energy lost)", xy=(traj.t_touchdown, 0), xytext=(traj.t_touchdown, 0.75 * fz.max() / mg),
                arrowprops={"arrowstyle": "->"}, fontsize=7, ha="center")
    ax.axvline(traj.t_takeoff, color="0.5", ls=":", lw=1)
    ax.set(xlabel="time [s]", ylabel="ground force f_z / m g", title="ground force, touchdown impulse")
    ax.legend(fontsize=7)
    return fig, ax


def plot_energy_bars(energy: dict, ax=None, title: str = ""):
    """Per phase (push, flight, landing) the motors' positive and negative work, the spring's, gravity's and the
    kinetic energy's change and the impact's loss [J]: each bar one term (the balance: work = changes + loss)."""
    fig, ax = (plt.subplots(figsize=(7, 3.5)) if ax is None else (ax.figure, ax))
    phases = ["push", "flight", "landing"]
    w = 0.8 / len(ENERGY_TERMS)
    for i, (key, label, color) in enumerate(ENERGY_TERMS):
        vals = [energy[p][key] for p in phases]
        ax.bar(np.arange(len(phases)) + (i - len(ENERGY_TERMS) / 2 + 0.5) * w, vals, w, label=label, color=color)
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_xticks(range(len(phases)), phases)
    ax.set(ylabel="energy [J]", title=title or "energy per phase")
    ax.legend(fontsize=6, ncol=2)
    return fig, ax


def plot_landing(traj: MotionTrajectory, numbers: dict, energy: dict, title: str = ""):
    """The three figures on one page."""
    fig = plt.figure(figsize=(13, 8))
    gs = fig.add_gridspec(2, 2, height_ratios=(1.1, 1))
    plot_motion_strip(traj, ax=fig.add_subplot(gs[0, :]), title=title)
    plot_ground_force(traj, numbers, ax=fig.add_subplot(gs[1, 0]))
    plot_energy_bars(energy, ax=fig.add_subplot(gs[1, 1]))
    fig.tight_layout()
    return fig, fig.axes
