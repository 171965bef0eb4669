"""Cost of one forward-dynamics evaluation and of one 0.6 s simulation (issue: dynamics).

Run: python benchmarks/dynamics.py   (prints a table; ratios are within one run on one machine)
"""

from __future__ import annotations

import time
from pathlib import Path

import casadi as ca
import numpy as np

from jumpopt import Robot, load_config
from jumpopt.sim.simulator import Simulator

ROOT = Path(__file__).resolve().parents[1]


def _time(fn, n):
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def main() -> None:
    cfg = load_config(ROOT / "configs" / "model_a.yaml")
    t = time.perf_counter()
    robot = Robot(cfg.robot, spring_width=0.0)
    build = time.perf_counter() - t
    q = robot.initial_q(cfg.initial_posture)
    tau0, _ = robot.holding_torques(q)
    dq = np.zeros(5)
    sim = Simulator(robot)
    fd = robot.f_forward["stance"]
    x = np.concatenate([q, dq])
    rows = [("model build (SX, all Functions)", build)]
    rows.append(("forward_dynamics() numpy API", _time(lambda: robot.forward_dynamics(q, dq, tau0, "stance"), 5000)))
    rows.append(("fd_stance casadi.Function call", _time(lambda: fd(q, dq, tau0), 5000)))
    rows.append(("simulator rhs (one Function: xdot, f)", _time(lambda: sim.rhs["stance"](x, tau0), 5000)))
    mi = sim.rhs["stance"].mx_in()
    jit = ca.Function("rhs_jit", mi, sim.rhs["stance"].call(mi),
                      {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O2"]}})
    rows.append(("simulator rhs, code-generated (jit, -O2)", _time(lambda: jit(x, tau0), 5000)))

    def push(t):     # a smooth push that fades by 0.3 s
        return tau0 + np.array([-0.3, -2.64]) * np.sin(np.pi * min(t, 0.3) / 0.3)

    for label, kw in (("0.6 s simulation, RK45 rtol=atol=1e-3 (paper)", {}),
                      ("0.6 s simulation, RK45 rtol=1e-9 atol=1e-10", {"rtol": 1e-9, "atol": 1e-10}),
                      ("0.6 s simulation, LSODA rtol=atol=1e-3", {"method": "LSODA"})):
        s = Simulator(robot, **kw)
        res = s.run(push, q, t_max=0.6)
        rows.append((f"{label} [{res.status}, {res.nfev} rhs]", _time(lambda s=s: s.run(push, q, t_max=0.6), 5)))
    w = max(len(r[0]) for r in rows)
    print(f"{'what':<{w}}  time")
    for name, sec in rows:
        print(f"{name:<{w}}  {sec * 1e6:10.1f} us" if sec < 1e-2 else f"{name:<{w}}  {sec * 1e3:10.1f} ms")


if __name__ == "__main__":
    main()
