"""An independent work-energy audit of result files: trapezoidal actuator work on trajectory.csv's rows
against the change of kinetic + potential energy, per phase (never across the takeoff, which the file
holds on both sides), as a share of the actuators' positive work.

    python benchmarks/trajectory_audit.py results/compare/model_a results/compare/model_b
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.integrate import trapezoid

from jumpopt import Robot, load_config
from jumpopt.app.jump_files import read_trajectory_csv
from jumpopt.robot.layout import X


def audit(folder) -> dict:
    cfg = load_config(Path(folder) / "resolved_config.yaml")
    robot = Robot(cfg.robot)
    data = read_trajectory_csv(folder, what="RESULT_DIR")
    W = Wp = 0.0
    for ph in ("stance", "flight"):
        t, x, u = data[ph]["t"], data[ph]["x"], data[ph]["u"]
        p = np.sum(u * x[:, X.joint_rates], axis=1)
        W += trapezoid(p, t)
        Wp += trapezoid(np.maximum(p, 0.0), t)
    x0, x1 = data["stance"]["x"][0], data["flight"]["x"][-1]
    dE = sum(robot.energy(x1[X.q], x1[X.dq])) - sum(robot.energy(x0[X.q], x0[X.dq]))
    return {"config": cfg.name, "work_J": W, "positive_work_J": Wp, "energy_change_J": dE,
            "residual_share": abs(W - dE) / Wp}


if __name__ == "__main__":
    for f in sys.argv[1:]:
        a = audit(f)
        print(f"{a['config']}: actuator work {a['work_J']:.4f} J, energy change {a['energy_change_J']:.4f} J, "
              f"residual {100 * a['residual_share']:.2f} % of the positive work {a['positive_work_J']:.3f} J")
