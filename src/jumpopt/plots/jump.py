"""Figures of a jump in the paper's manner (Figs 10, 11). Each takes a trajectory (or several),
returns ``(fig, axes)``, accepts ``ax=``, and never calls ``plt.show()``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from jumpopt.check.metrics import spring_joint_torques, spring_signals
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.layout import F, Q, U
from jumpopt.robot.motor import joint_torque_limits

SEGMENTS = (("hip", "knee"), ("knee", "ankle"), ("ankle", "toe"))

#: the snapshots' colours: the leg in stance (toe on the ground) and in flight
STANCE_COLOR, FLIGHT_COLOR = "C0", "C1"


def _ax(ax, figsize=(6, 3.5)):
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize)
        return fig, ax
    return ax.figure, ax


def _legend_below(ax, ncol: int = 3):
    """The legend under the axes, below its x label (a fixed distance, whatever the panel's size): the
    curves stay uncovered."""
    from matplotlib.transforms import ScaledTranslation
    below = ax.transAxes + ScaledTranslation(0, -0.45, ax.figure.dpi_scale_trans)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, 0), bbox_transform=below, ncol=ncol, fontsize=7,
              frameon=False)


def _takeoff(ax, traj, label: str = "takeoff", color="0.5"):
    ax.axvline(traj.t_takeoff, color=color, ls=":", lw=1, label=label)


def _torque_panel(ax, traj, t, s, joint: int, curves, title: str, label: str = "", color="0.4"):
    """Torque curves (list of (values, style kwargs)) of one joint with its envelope (39)-(41) and the
    takeoff; ``label`` prefixes the envelope's and the takeoff's legend entries (several models in one
    panel: each in its ``color``)."""
    lo, hi = joint_torque_limits(traj.robot.params.motor, s["dq"][:, Q.indices(("theta1", "theta2"))[joint]])
    for values, kw in curves:
        ax.plot(t, values, **kw)
    ax.plot(t, lo, color=color, lw=0.8, ls="-.", label=f"{label}motor limit (39)-(41)")
    ax.plot(t, hi, color=color, lw=0.8, ls="-.")
    _takeoff(ax, traj, f"{label}takeoff", "0.5" if not label else color)
    ax.set(xlabel="time [s]", ylabel=f"{('hip', 'knee')[joint]} torque [Nm]", title=title)
    _legend_below(ax)


def plot_joint_angles(traj: JumpTrajectory, ax=None, label: str = ""):
    fig, ax = _ax(ax)
    t = traj.grid()
    s = traj.sample(t)
    for qn, name, c in (("phi", "φ body", "C7"), ("theta1", "θ1 hip", "C2"), ("theta2", "θ2 knee", "C1")):
        ax.plot(t, np.rad2deg(s["q"][:, Q[qn]]), color=c, label=f"{label}{name}")
    r = traj.robot
    for j, (name, c) in enumerate((("θ1", "C2"), ("θ2", "C1"))):
        for k, lim in enumerate(np.rad2deg([r.joint_min[j], r.joint_max[j]])):
            ax.axhline(lim, color=c, lw=0.7, ls="--", alpha=0.6, label=f"{label}{name} limits" if k == 0 else None)
    _takeoff(ax, traj, f"{label}takeoff")
    ax.set(xlabel="time [s]", ylabel="angle [deg]", title="joint and body angles")
    _legend_below(ax)
    return fig, ax


def plot_knee_torque(traj: JumpTrajectory, ax=None, label: str = "", color="C0"):
    """Fig. 11(a): the knee's actuator torque and total (actuator + spring) torque, with the limit."""
    fig, ax = _ax(ax)
    t = traj.grid()
    s = traj.sample(t)
    knee = U["tau2"]
    curves = [(s["tau"][:, knee], {"color": color, "label": f"{label}actuator"})]
    if traj.robot.has_spring:
        curves.append((s["tau"][:, knee] + spring_joint_torques(traj, s["q"])[:, knee],
                       {"color": color, "ls": "--", "label": f"{label}actuator + spring"}))
    _torque_panel(ax, traj, t, s, 1, curves, "knee torque (Fig. 11a)", label=label, color="0.4" if not label else color)
    return fig, ax


def plot_joint_torques(traj: JumpTrajectory, axes=None):
    """Each joint: actuator, spring and total torque, with the envelope of eqs (39)-(41)."""
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
    fig = axes[0].figure
    t = traj.grid()
    s = traj.sample(t)
    Qs = spring_joint_torques(traj, s["q"])
    for i, (ax, name) in enumerate(zip(axes, ("hip", "knee"))):
        curves = [(s["tau"][:, i], {"color": "C0", "label": "actuator"}),
                  (Qs[:, i], {"color": "C2", "label": "spring (−∂U_s/∂θ)"}),
                  (s["tau"][:, i] + Qs[:, i], {"color": "C3", "ls": "--", "label": "total"})]
        _torque_panel(ax, traj, t, s, i, curves, f"{name} torque")
    return fig, axes


def plot_forces(traj: JumpTrajectory, ax=None, label: str = "", color="C0"):
    """Fig. 11(c): f_x against ±mu f_z, and f_z, during stance."""
    fig, ax = _ax(ax)
    t = np.linspace(0, traj.t_takeoff, 400)
    s = traj.sample(t)
    mu = traj.robot.mu
    fx, fz = s["f"][:, F["f_x"]], s["f"][:, F["f_z"]]
    ax.plot(t, fz, color=color, label=f"{label}f_z")
    ax.plot(t, fx, color=color, ls="--", label=f"{label}f_x")
    ax.fill_between(t, -mu * fz, mu * fz, color=color, alpha=0.12,
                    label=f"{label}±μ f_z")
    ax.set(xlabel="time [s]", ylabel="ground force [N]", title="ground reaction (Fig. 11c)")
    _legend_below(ax)
    return fig, ax


def plot_spring(traj: JumpTrajectory, ax=None, label: str = "", color="C0"):
    """Fig. 11(b): the spring extension (eq. 1)."""
    fig, ax = _ax(ax)
    t = traj.grid()
    ext, _ = spring_signals(traj, traj.sample(t)["q"])
    ax.plot(t, 1e3 * ext, color=color, label=f"{label}: Δl" if label else "Δl (eq. 1)")
    ax.axhline(0, color="0.7", lw=0.6)
    _takeoff(ax, traj, f"{label}: takeoff" if label else "takeoff", color if label else "0.5")
    ax.set(xlabel="time [s]", ylabel="spring extension Δl [mm]", title="spring extension (Fig. 11b)")
    _legend_below(ax)
    return fig, ax


def draw_robot(ax, robot, q, color="k", alpha=1.0, dx=0.0):
    p = robot.positions(q)
    for a, b in SEGMENTS:
        ax.plot([p[a][0] + dx, p[b][0] + dx], [p[a][1], p[b][1]], color=color, alpha=alpha, lw=2)
    ax.plot(p["hip"][0] + dx, p["hip"][1], "o", color=color, alpha=alpha, ms=6)
    ang = q[Q["phi"]] + np.pi / 2
    ax.plot([p["hip"][0] + dx, p["hip"][0] + dx + 0.04 * np.cos(ang)],
            [p["hip"][1], p["hip"][1] + 0.04 * np.sin(ang)], color=color, alpha=alpha, lw=3)   # body
    ax.plot(q[Q["x_G"]] + dx, q[Q["z_G"]], "x", color="C3", alpha=alpha, ms=5)                                 # CoG


def robot_legend_handles(stance: str = STANCE_COLOR, flight: str | None = FLIGHT_COLOR) -> list:
    """Legend entries of :func:`draw_robot`'s stick figures: the leg in stance (and in flight, unless
    ``flight`` is None), the body and the CoG."""
    h = [Line2D([], [], color=stance, lw=2, label="leg in stance" if flight else "leg")]
    if flight:
        h.append(Line2D([], [], color=flight, lw=2, label="leg in flight"))
    h += [Line2D([], [], color="0.3", lw=3, marker="o", ms=5, label="hip and body"),
          Line2D([], [], color="C3", ls="none", marker="x", ms=5, label="CoG")]
    return h


def plot_snapshots(traj: JumpTrajectory, ax=None, n: int = 9, title: str = ""):
    """Fig. 10: stick-figure snapshots, spread horizontally, from start to apex, each with its time;
    coloured by phase (stance / flight, in the legend)."""
    fig, ax = _ax(ax, figsize=(10, 4))
    ts = np.linspace(0, traj.t_end, n)
    s = traj.sample(ts)
    spans = []                                   # each figure's x extent (the body's stub included)
    for q in s["q"]:
        p = traj.robot.positions(q)
        xs = [p[k][0] for a in SEGMENTS for k in a] + [p["hip"][0] + 0.04 * np.cos(q[Q["phi"]] + np.pi / 2)]
        spans.append((min(xs), max(xs), p["hip"][0]))
    gap, dx, shifts = 0.02, 0.0, []              # side by side, ``gap`` apart: no two figures overlap
    for i, (lo, _, _) in enumerate(spans):
        dx = 0.0 if i == 0 else dx + spans[i - 1][1] - lo + gap
        shifts.append(dx)
    for t, q, dx in zip(ts, s["q"], shifts):
        draw_robot(ax, traj.robot, q, color=STANCE_COLOR if t <= traj.t_takeoff else FLIGHT_COLOR, dx=dx)
    ax.axhline(0, color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_xlim(spans[0][0] - 3 * gap, shifts[-1] + spans[-1][1] + 3 * gap)
    ax.set_xticks([dx + hip for dx, (_, _, hip) in zip(shifts, spans)], [f"{t:.2f}" for t in ts], fontsize=7)
    ax.set(xlabel="time of the snapshot [s] (at its hip; the snapshots spread in x)", ylabel="height z [m]",
           title=title or "motion (Fig. 10)")
    ax.legend(handles=robot_legend_handles(), fontsize=7, loc="upper left")
    return fig, ax


def plot_summary(traj: JumpTrajectory, title: str = ""):
    fig = plt.figure(figsize=(13, 11))
    gs = fig.add_gridspec(3, 2, height_ratios=(1.3, 1, 1))
    ax_sn = fig.add_subplot(gs[0, :])
    plot_snapshots(traj, ax=ax_sn, title=title)
    plot_joint_angles(traj, ax=fig.add_subplot(gs[1, 0]))
    plot_forces(traj, ax=fig.add_subplot(gs[1, 1]))
    plot_joint_torques(traj, axes=[fig.add_subplot(gs[2, 0]), fig.add_subplot(gs[2, 1])])
    fig.tight_layout()
    return fig, fig.axes


def plot_comparison(trajs: list, labels: list):
    """Fig. 11 for several models: knee torque, spring extension, ground forces."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 5.5))
    for i, (tr, lab) in enumerate(zip(trajs, labels)):
        c = f"C{i}"
        plot_knee_torque(tr, ax=axes[0], label=f"{lab}: ", color=c)
        if tr.robot.has_spring:
            plot_spring(tr, ax=axes[1], label=lab, color=c)
        plot_forces(tr, ax=axes[2], label=f"{lab}: ", color=c)
    if not any(tr.robot.has_spring for tr in trajs):
        axes[1].text(0.5, 0.5, "no model has a spring", transform=axes[1].transAxes, ha="center", va="center")
        axes[1].set(xlabel="time [s]", ylabel="spring extension Δl [mm]", title="spring extension (Fig. 11b)")
    for ax in axes:                    # one model's entries per column
        if ax.get_legend() is not None:
            _legend_below(ax, ncol=len(trajs))
    fig.tight_layout()
    return fig, axes


def plot_strips(trajs: list, labels: list, n: int = 9):
    """Fig. 10 side by side: one strip of snapshots per model."""
    fig, axes = plt.subplots(len(trajs), 1, figsize=(11, 3.6 * len(trajs)), squeeze=False)
    for ax, tr, lab in zip(axes.ravel(), trajs, labels):
        plot_snapshots(tr, ax=ax, n=n, title=f"{lab}: apex {tr.sample([tr.t_end])['q'][0, Q['z_G']] * 1e3:.0f} mm")
    fig.tight_layout()
    return fig, axes


def animation_frames(trajs: list, labels: list, fps: int = 25, slow: float = 4.0):
    """(fig, ax, draw, frames) of the side-by-side animation: ``draw(k)`` draws frame k. Each model's
    name, phase and apex height stand under its ground (clear of the legs and of the title); a dotted
    line marks each one's planned apex height, and the legend below the axes names what is drawn."""
    T = max(tr.t_end for tr in trajs)
    frames = max(2, int(T * slow * fps))
    gap, n = 0.3, len(trajs)
    apex = [float(tr.sample([tr.t_end])["q"][0, Q["z_G"]]) for tr in trajs]
    top = max(float(np.max(tr.sample(tr.grid(50, 50))["q"][:, Q["z_G"]])) for tr in trajs) + 0.1
    bottom = -0.09                                      # room under the ground for the names
    xlim = (-gap / 2, gap * (n - 1) + gap / 2)
    ax_h = 4.2                                           # [in]; the width follows from the equal aspect
    ax_w = ax_h * (xlim[1] - xlim[0]) / (top - bottom)
    left, right, head, foot = 0.75, 0.25, 0.6, 0.85      # [in] margins: labels, title, axis label + legend
    fig_w, fig_h = max(ax_w + left + right, 4.0), ax_h + head + foot
    fig = plt.figure(figsize=(fig_w, fig_h))
    ax = fig.add_axes(((fig_w - ax_w - right + left) / 2 / fig_w, foot / fig_h, ax_w / fig_w, ax_h / fig_h))
    handles = [Line2D([], [], color="0.3", lw=3, marker="o", ms=5, label="hip and body"),
               Line2D([], [], color="C3", ls="none", marker="x", ms=5, label="CoG"),
               Line2D([], [], color="0.3", ls=":", lw=1.2, label="planned apex of the CoG")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False)

    def draw(k):
        ax.clear()
        t = T * k / (frames - 1)
        for i, (tr, lab) in enumerate(zip(trajs, labels)):
            q = tr.sample([min(t, tr.t_end)])["q"][0]
            dx = gap * i
            draw_robot(ax, tr.robot, q, color=f"C{i}", dx=dx)
            ax.plot([dx - 0.4 * gap, dx + 0.4 * gap], [apex[i]] * 2, ":", color=f"C{i}", lw=1.2)
            phase = "stance" if t <= tr.t_takeoff else ("flight" if t < tr.t_end else "at the apex")
            ax.text(dx, bottom / 2, f"{lab} ({phase})\napex {apex[i] * 1e3:.0f} mm", ha="center", va="center",
                    fontsize=8, color=f"C{i}")
        ax.axhline(0, color="0.3")
        ax.set_xlim(*xlim)
        ax.set_ylim(bottom, top)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:.3f} s\n(played {slow:g}x slower than real time)", fontsize=9)
        ax.set_xlabel("x [m] (models side by side)", fontsize=9)
        ax.set_ylabel("height z [m]", fontsize=9)
        ax.tick_params(labelsize=8)
    return fig, ax, draw, frames


def animate(trajs: list, labels: list, path, fps: int = 25, slow: float = 4.0):
    """Both jumps side by side as an animated GIF (Pillow), slowed down ``slow`` times (the title
    says so), with the axes in metres."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    fig, _, draw, frames = animation_frames(trajs, labels, fps, slow)
    anim = FuncAnimation(fig, draw, frames=frames)
    anim.save(str(path), writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path
