"""Replay a collocation solution: its controls, sampled by the scheme's own interpolant, integrated
through each phase's own ODE/DAE at tight tolerance, and what the replay lands on against what the
solution reports.

A solution is only as good as its controls: where the transcription admits controls that no
continuous system follows (free inner controls ringing on a singular arc, a bang-bang switch inside an
interval), the reported objective and end states are not what the controls produce. :func:`replay`
measures that, for any problem:

* each phase is integrated from its own solved start over its solved duration, piece by piece between
  consecutive collocation points (where the control interpolant has its kinks), by scipy's DOP853;
* algebraic variables (a semi-explicit DAE, ``0 = A(x, u, z)``) are solved at every right-hand-side
  evaluation by CasADi's Newton rootfinder, started from the solution's own z;
* the phase's running cost is integrated with the state; the Mayer term is the problem's objective
  callable evaluated on the replayed end states.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from .phase import Ends, call


@dataclass
class PhaseReplay:
    name: str
    x_end_replayed: np.ndarray
    x_end_reported: np.ndarray
    lagrange_replayed: float
    lagrange_reported: float

    @property
    def end_state_error(self) -> float:
        """Largest |replayed - reported| over the end state's entries."""
        return float(np.max(np.abs(self.x_end_replayed - self.x_end_reported)))


@dataclass
class Replay:
    phases: list
    objective_reported: float
    objective_replayed: float

    @property
    def objective_error(self) -> float:
        return abs(self.objective_replayed - self.objective_reported)

    @property
    def end_state_error(self) -> float:
        return max(p.end_state_error for p in self.phases)

    def to_dict(self) -> dict:
        return {"objective_reported": self.objective_reported, "objective_replayed": self.objective_replayed,
                "objective_error": self.objective_error, "end_state_error": self.end_state_error,
                "phases": [{"name": p.name, "end_state_error": p.end_state_error,
                            "lagrange_replayed": p.lagrange_replayed, "lagrange_reported": p.lagrange_reported}
                           for p in self.phases]}


def _z_solver(ph, n_p):
    if not ph.nz:
        return None
    x, u, z = ca.SX.sym("x", ph.nx), ca.SX.sym("u", ph.nu), ca.SX.sym("z", ph.nz)
    t, p = ca.SX.sym("t"), ca.SX.sym("p", n_p)
    G = ca.Function("G", [z, ca.vertcat(x, u, t, p)], [call(ph.algebraic, x, u, z, t, p)])
    return ca.rootfinder("z_of_xu", "newton", G, {"abstol": 1e-13, "max_iter": 50})


def replay(problem, sol, rtol: float = 1e-11, atol: float = 1e-12) -> Replay:
    """Integrate ``sol``'s controls through ``problem``'s phases (see the module docstring)."""
    from .transcription import scheme
    phases, ends = [], []
    pv = np.asarray(sol.p, float)
    for ph, ps in zip(problem.phases, sol.phases):
        zsolve = _z_solver(ph, len(pv))
        L = ph.running_cost

        def rhs(t, y, ph=ph, ps=ps, zsolve=zsolve, L=L):
            x = y[:ph.nx]
            _, u, z_guess = ps.sample(t)
            z = np.zeros(0) if zsolve is None else np.array(
                zsolve(z_guess, np.concatenate([x, u, [t], pv]))).ravel()
            xdot = np.array(call(ph.dynamics, x, u, z, t, pv)).ravel()
            cost = float(call(L, x, u, z, t, pv)) if L is not None else 0.0
            return np.append(xdot, cost)
        y = np.append(ps.x[0], 0.0)
        t = ps.t
        for a, b in zip(t[:-1], t[1:]):
            if b > a:
                y = solve_ivp(rhs, (a, b), y, method="DOP853", rtol=rtol, atol=atol).y[:, -1]
        sch = scheme(ph.scheme)
        s = sch.points_per_interval
        lag = 0.0
        if L is not None:
            for k in range(ph.intervals):
                for w, j in zip(sch.quadrature(ps.h[k]), range(s * k, s * k + s + 1)):
                    lag += w * float(call(L, ps.x[j], ps.u[j], ps.z[j], ps.t[j], pv))
        phases.append(PhaseReplay(ph.name, y[:ph.nx], ps.x[-1].copy(), float(y[-1]), lag))
        ends.append((ps, y[:ph.nx]))

    def mayer(replayed: bool) -> float:
        if problem.objective_fn is None:
            return 0.0
        es = [Ends(x0=ca.DM(ps.x[0]), xf=ca.DM(xr if replayed else ps.x[-1]), u0=ca.DM(ps.u[0]), uf=ca.DM(ps.u[-1]),
                   z0=ca.DM(ps.z[0]), zf=ca.DM(ps.z[-1]), t0=ca.DM(ps.t0), T=ca.DM(ps.T), p=ca.DM(pv))
              for ps, xr in ends]
        return float(problem.objective_fn(es))
    # terms of the reported objective that are not of the continuous problem (midpoint and rate
    # penalties of the transcription) are kept as reported
    m_rep, m_col = mayer(True), mayer(False)
    extra = sol.objective - m_col - sum(p.lagrange_reported for p in phases)
    return Replay(phases, float(sol.objective), float(m_rep + sum(p.lagrange_replayed for p in phases) + extra))
