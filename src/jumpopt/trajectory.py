"""One view of a jump, whichever method produced it: ``sample(t)`` of named signals.

Plots, metrics, CSV files and the CLI use only :class:`JumpTrajectory`. It wraps either a
collocation :class:`~jumpopt.collocation.Solution` (stance phase then flight phase) or a simulation
(:class:`~jumpopt.simulate.SimResult` with the torque function that drove it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .collocation import Solution
from .layout import FORCE_NAMES, Q, U, X, Z
from .layout import F as FORCES
from .model import Robot
from .simulate import SimResult


def _empty(n: int):
    return (np.zeros((n, len(Q))), np.zeros((n, len(Q))), np.zeros((n, len(U))), np.zeros((n, len(FORCES))),
            np.empty(n, dtype=object))


@dataclass
class JumpTrajectory:
    robot: Robot
    t_takeoff: float
    t_end: float
    _sampler: object
    method: str = ""
    solution: Solution | None = None      # the collocation solution behind it, if any

    def sample(self, t) -> dict:
        """Arrays over t: q (n, 5), dq (n, 5), tau (n, 2), f (n, 3) = [f_x, f_z, f_guide], phase (n,);
        columns as in :mod:`jumpopt.layout` (``Q``, ``U``, ``F``)."""
        return self._sampler(np.atleast_1d(np.asarray(t, float)))

    def grid(self, n_stance: int = 200, n_flight: int = 100) -> np.ndarray:
        """Fine time grid: stance samples end exactly at takeoff, flight starts just after it."""
        ts = np.linspace(0.0, self.t_takeoff, n_stance)
        tf = np.linspace(self.t_takeoff, self.t_end, n_flight + 1)[1:]
        return np.concatenate([ts, tf])

    # --------------------------------------------------------------------------------------------
    @classmethod
    def from_collocation(cls, sol: Solution, robot: Robot) -> JumpTrajectory:
        st, fl = sol.phases

        cols = {ph: [FORCES[n] for n in FORCE_NAMES[ph]] for ph in FORCE_NAMES}

        def sampler(ts):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, t in enumerate(ts):
                ph, ps = ("stance", st) if t <= st.tf else ("flight", fl)
                x, u, z = ps.sample(t)
                f[i, cols[ph]] = z[Z[ph].forces]
                phase[i] = ph
                q[i], dq[i], tau[i] = x[X.q], x[X.dq], u
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(robot, st.tf, fl.tf, sampler, "collocation", sol)

    @classmethod
    def from_simulation(cls, res: SimResult, tau_fn, sim) -> JumpTrajectory:
        t_to = res.takeoff_time if res.takeoff_time is not None else float(res.t[-1])

        def sampler(ts):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, t in enumerate(ts):
                t = min(max(t, 0.0), float(res.t[-1]))
                x = res.state_at(t)
                ph = "stance" if t <= t_to else "flight"
                u = sim.actuator(tau_fn, t, x)
                _, fi, _ = sim.rhs[ph](x, u)
                q[i], dq[i], tau[i], f[i] = x[X.q], x[X.dq], u, np.asarray(fi).ravel()
                phase[i] = ph
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(sim.robot, t_to, float(res.t[-1]), sampler, "shooting")
