"""One view of a jump, whichever method produced it: ``sample(t)`` of named signals.

Plots, metrics, CSV files and the CLI use only :class:`JumpTrajectory`. It wraps either a
collocation :class:`~jumpopt.collocation.Solution` (stance phase then flight phase) or a simulation
(:class:`~jumpopt.sim.simulator.SimResult` with the torque function that drove it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jumpopt.collocation import Solution
from jumpopt.collocation.transcription import scheme
from jumpopt.robot.layout import FORCE_NAMES, Q, U, X, Z
from jumpopt.robot.layout import F as FORCES
from jumpopt.robot.model import Robot
from jumpopt.sim.simulator import SimResult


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

    def sample(self, t, phase=None) -> dict:
        """Arrays over t: q (n, 5), dq (n, 5), tau (n, 2), f (n, 3) = [f_x, f_z, f_guide], phase (n,);
        columns as in :mod:`jumpopt.robot.layout` (``Q``, ``U``, ``F``).

        ``phase`` (one label or one per time) picks the phase whose values are wanted; by default a
        time belongs to stance up to and including takeoff. At takeoff the two sides differ where the
        controls jump (the flight's first torques are free of the stance's last).
        """
        ts = np.atleast_1d(np.asarray(t, float))
        if phase is None:
            phases = np.where(ts <= self.t_takeoff, "stance", "flight")
        else:
            phases = np.broadcast_to(np.asarray(phase, dtype=str), ts.shape)
        return self._sampler(ts, phases)

    def grid(self, n_stance: int = 200, n_flight: int = 100) -> np.ndarray:
        """Fine time grid: stance samples end exactly at takeoff, flight starts just after it."""
        ts = np.linspace(0.0, self.t_takeoff, n_stance)
        tf = np.linspace(self.t_takeoff, self.t_end, n_flight + 1)[1:]
        return np.concatenate([ts, tf])

    def grid_both_sides(self, n_stance: int = 200, n_flight: int = 100) -> tuple[np.ndarray, np.ndarray]:
        """(times, phases) of a fine grid on which takeoff appears twice: the last stance sample and
        the first flight sample, so a torque step at takeoff survives in a table of rows."""
        ts = np.linspace(0.0, self.t_takeoff, n_stance)
        tf = np.linspace(self.t_takeoff, self.t_end, n_flight)
        return np.concatenate([ts, tf]), np.array(["stance"] * n_stance + ["flight"] * n_flight)

    def at_points(self) -> dict:
        """The collocation solution's own values at its points, phase by phase (takeoff in both):
        the arrays of :meth:`sample` plus ``point`` ("node" or "inner"). Not an interpolation: the
        dependent coordinates, fixed by the constraints at each point, are not collocated and their
        interpolant differs from the point values between the nodes."""
        if self.solution is None:
            raise ValueError("at_points needs a collocation result")
        parts = []
        for ps in self.solution.phases:
            s_per = scheme(ps.scheme).points_per_interval
            n = len(ps.t)
            q, dq, tau, f, _ = _empty(n)
            q[:], dq[:], tau[:] = ps.x[:, X.q], ps.x[:, X.dq], ps.u
            f[:, [FORCES[k] for k in FORCE_NAMES[ps.name]]] = ps.z[:, Z[ps.name].forces]
            parts.append({"t": ps.t, "q": q, "dq": dq, "tau": tau, "f": f, "phase": np.array([ps.name] * n),
                          "point": np.array(["node" if j % s_per == 0 else "inner" for j in range(n)])})
        return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}

    # --------------------------------------------------------------------------------------------
    @classmethod
    def from_collocation(cls, sol: Solution, robot: Robot) -> JumpTrajectory:
        st, fl = sol.phases

        cols = {ph: [FORCES[n] for n in FORCE_NAMES[ph]] for ph in FORCE_NAMES}

        def sampler(ts, phases):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, (t, ph) in enumerate(zip(ts, phases)):
                ps = st if ph == "stance" else fl
                x, u, z = ps.sample(t)
                f[i, cols[ph]] = z[Z[ph].forces]
                phase[i] = ph
                q[i], dq[i], tau[i] = x[X.q], x[X.dq], u
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(robot, st.tf, fl.tf, sampler, "collocation", sol)

    @classmethod
    def from_table(cls, data: dict, robot: Robot) -> JumpTrajectory:
        """A trajectory read back from a file (:func:`jumpopt.app.jump_files.read_trajectory_csv`: per phase
        ``t``, ``x``, ``u``): values linear between the rows of each phase, forces from the dynamics.
        On the file's fine grid (0.3-0.5 ms apart) that is within round-off of the solution for the
        controls and within 1e-4 rad for the states."""
        st, fl = data["stance"], data["flight"]

        def sampler(ts, phases):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, (t, ph) in enumerate(zip(ts, phases)):
                d = st if ph == "stance" else fl
                x = np.array([np.interp(t, d["t"], d["x"][:, j]) for j in range(d["x"].shape[1])])
                u = np.array([np.interp(t, d["t"], d["u"][:, j]) for j in range(d["u"].shape[1])])
                _, fi = robot.forward_dynamics(x[X.q], x[X.dq], u, ph)
                f[i, [FORCES[n] for n in FORCE_NAMES[ph]]] = fi
                q[i], dq[i], tau[i], phase[i] = x[X.q], x[X.dq], u, ph
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(robot, float(st["t"][-1]), float(fl["t"][-1]), sampler, "table")

    @classmethod
    def from_simulation(cls, res: SimResult, tau_fn, sim) -> JumpTrajectory:
        t_to = res.takeoff_time if res.takeoff_time is not None else float(res.t[-1])

        def sampler(ts, phases):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, (t, ph) in enumerate(zip(ts, phases)):
                t = min(max(t, 0.0), float(res.t[-1]))
                if res.takeoff_time is None:
                    ph = "stance"
                x = res.state_at(t, ph)
                u = sim.actuator(tau_fn, t, x)
                fi = sim.rhs[ph](x, u)[1]
                q[i], dq[i], tau[i], f[i] = x[X.q], x[X.dq], u, np.asarray(fi).ravel()
                phase[i] = ph
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(sim.robot, t_to, float(res.t[-1]), sampler, "shooting")


#: a whole motion's phases (:class:`MotionTrajectory`) and the dynamics each is in
MOTION_PHASES = {"stance": "stance", "flight": "flight", "landing": "stance"}


@dataclass
class MotionTrajectory:
    """A jump through its landing (``problem.task: jump_and_land``): the push (``"stance"``), the flight from
    takeoff through the apex down to touchdown (``"flight"``), and the landing stance to rest (``"landing"``,
    the stance's dynamics with the toe where it landed). ``jump`` is the part up to the apex, a
    :class:`JumpTrajectory` (what the jump's checks, plots and files take)."""
    robot: Robot
    t_takeoff: float
    t_apex: float
    t_touchdown: float
    t_end: float                 # the landing's end, at rest
    _sampler: object
    jump: JumpTrajectory
    method: str = ""
    solution: Solution | None = None

    def phase_of(self, ts) -> np.ndarray:
        ts = np.atleast_1d(np.asarray(ts, float))
        return np.where(ts <= self.t_takeoff, "stance", np.where(ts <= self.t_touchdown, "flight", "landing"))

    def sample(self, t, phase=None) -> dict:
        """As :meth:`JumpTrajectory.sample`, over the whole motion; ``phase`` picks the side at takeoff and at
        touchdown (where the rates jump: the impact)."""
        ts = np.atleast_1d(np.asarray(t, float))
        phases = self.phase_of(ts) if phase is None else np.broadcast_to(np.asarray(phase, dtype=str), ts.shape)
        return self._sampler(ts, phases)

    def grid(self, n_stance: int = 200, n_flight: int = 150, n_landing: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """(times, phases) of a fine grid with takeoff and touchdown on both sides."""
        a = np.linspace(0.0, self.t_takeoff, n_stance)
        b = np.linspace(self.t_takeoff, self.t_touchdown, n_flight)
        c = np.linspace(self.t_touchdown, self.t_end, n_landing)
        return np.concatenate([a, b, c]), np.array(["stance"] * n_stance + ["flight"] * n_flight +
                                                   ["landing"] * n_landing)

    @classmethod
    def from_collocation(cls, sol: Solution, robot: Robot) -> MotionTrajectory:
        """The four phases of a jump-and-land solution (push, flight up, descent, landing)."""
        push, up, down, land = sol.phases
        jump = JumpTrajectory.from_collocation(Solution(
            phases=[push, up], objective=sol.objective, status=sol.status, success=sol.success,
            iterations=sol.iterations, solve_time=sol.solve_time, build_time=sol.build_time,
            n_variables=sol.n_variables, n_constraints=sol.n_constraints, parameters=dict(sol.parameters),
            p=sol.p), robot)

        def sampler(ts, phases):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, (t, ph) in enumerate(zip(ts, phases)):
                ps = push if ph == "stance" else land if ph == "landing" else (up if t <= up.tf else down)
                kind = MOTION_PHASES[ph]
                x, u, z = ps.sample(t)
                f[i, [FORCES[n] for n in FORCE_NAMES[kind]]] = z[Z[kind].forces]
                q[i], dq[i], tau[i], phase[i] = x[X.q], x[X.dq], u, ph
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(robot, push.tf, up.tf, down.tf, land.tf, sampler, jump, "collocation", sol)

    @classmethod
    def from_table(cls, data: dict, robot: Robot, t_apex: float) -> MotionTrajectory:
        """Per phase ``{"t", "x", "u"}`` of "stance", "flight" (takeoff to touchdown) and "landing": values
        linear between rows, forces from the dynamics (as :meth:`JumpTrajectory.from_table`)."""
        def part(d, t_hi):
            m = d["t"] <= t_hi + 1e-12
            return {"t": d["t"][m], "x": d["x"][m], "u": d["u"][m]}
        jump = JumpTrajectory.from_table({"stance": data["stance"], "flight": part(data["flight"], t_apex)}, robot)

        def sampler(ts, phases):
            q, dq, tau, f, phase = _empty(len(ts))
            for i, (t, ph) in enumerate(zip(ts, phases)):
                d, kind = data[ph], MOTION_PHASES[ph]
                x = np.array([np.interp(t, d["t"], d["x"][:, j]) for j in range(d["x"].shape[1])])
                u = np.array([np.interp(t, d["t"], d["u"][:, j]) for j in range(d["u"].shape[1])])
                _, fi = robot.forward_dynamics(x[X.q], x[X.dq], u, kind)
                f[i, [FORCES[n] for n in FORCE_NAMES[kind]]] = fi
                q[i], dq[i], tau[i], phase[i] = x[X.q], x[X.dq], u, ph
            return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": f, "phase": phase.astype(str)}
        return cls(robot, float(data["stance"]["t"][-1]), float(t_apex), float(data["flight"]["t"][-1]),
                   float(data["landing"]["t"][-1]), sampler, jump, "table")
