"""Figures of the static analysis: the paper's Fig. 5 (power) and Fig. 6 (motor torque per joint)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from jumpopt.robot.layout import U
from jumpopt.robot.statics import StaticsResult


def plot_statics(res: StaticsResult, axes=None):
    """Power against knee angle for both models (Fig. 5) and each joint's motor torque (Fig. 6)."""
    if axes is None:
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    else:
        fig = np.ravel(axes)[0].figure
    ax0, ax1, ax2 = np.ravel(axes)
    k = np.asarray(res.knee_deg)
    ax0.plot(k, res.power_with_spring_W, "C0-", label="with thigh mechanism (A)")
    ax0.plot(k, res.power_without_spring_W, "C3--", label="without (B)")
    ax0.set(xlabel="knee angle θ2 [deg]", ylabel="power consumption [W]",
            title=f"Fig. 5: power (max reduction {100 * res.max_reduction:.1f} %)")
    ax0.legend(fontsize=8)
    for ax, key, title in ((ax1, "motor_torque_with_spring_Nm", "Fig. 6(a): with thigh mechanism"),
                           (ax2, "motor_torque_without_spring_Nm", "Fig. 6(b): without")):
        t = np.asarray(getattr(res, key))
        ax.plot(k, t[:, U["tau1"]], "C2-", label="hip motor")
        ax.plot(k, t[:, U["tau2"]], "C1-", label="knee motor")
        ax.axhline(0, color="0.6", lw=0.6, zorder=0)
        ax.set(xlabel="knee angle θ2 [deg]", ylabel="motor torque [Nm]", title=title)
        ax.legend(fontsize=8)
    lo, hi = zip(ax1.get_ylim(), ax2.get_ylim())       # one torque scale: the two mechanisms side by side
    for ax in (ax1, ax2):
        ax.set_ylim(min(lo), max(hi))
    fig.tight_layout()
    return fig, axes
