"""The paper's control class solved by collocation: each joint's torque is the B-spline of eqs (35)-(38).

The same two-phase NLP as :class:`~jumpopt.jump.problem.JumpProblem` (states, contact, friction cone,
motor envelope, joint ranges, takeoff guard, apex), with the torques no longer free per point: the
free control points of the spline (``baseline.fixed_*`` as in the shooting baseline; 2 x 8 = 16 at
the defaults) are static parameters of the NLP (:meth:`~jumpopt.collocation.MultiPhaseProblem.add_parameter`,
bounded by the shooting baseline's +-tau_max), and at every collocation point of both phases

    u(t_j) = P B(t_j / T_control)                  (eq. 35; a path constraint of u, t and p)

with B evaluated symbolically (:func:`~jumpopt.baseline.splines.symbolic_basis`). So this is the best motion
of the paper's class in this model, found to IPOPT's tolerance, where the shooting baseline samples
it by simulation.

The shooting baseline's actuator saturates the spline at the motor's envelope (a commanded torque
beyond it is clipped, eqs 39-41), so the class is "the spline, clipped": with
``baseline.collocation_saturation`` (the default) the row is u = clip(P B, tau_ll(w), tau_ul(w)), the
clip smoothed by log-sum-exp of ``baseline.saturation_smoothing_Nm`` (so the class is the shooting's
within that width; the verification replays the solved u, so it checks the jump, not the
smoothing). Without it, u = P B must itself lie within the envelope: a smaller class (the smooth
spline cannot follow the envelope's speed-dependent limit, so it must stay below it). The
objective is the jump's (eq. 46 plus the same small effort regularisation), without
the midpoint-control and torque-rate costs of free torques, which mean nothing for a spline.

The scheme must collocate every point's control (trapezoidal or Hermite-Simpson): Radau ties a
phase's first control to its neighbours (:mod:`jumpopt.collocation.problem`), which the spline row
at that point would contradict.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from jumpopt.baseline.splines import ControlPoints, symbolic_basis
from jumpopt.collocation import Guess, MultiPhaseProblem
from jumpopt.config.schema import Config, ConfigError
from jumpopt.jump.problem import JumpProblem
from jumpopt.robot.layout import CONTROL_NAMES, JOINTS, PHASES, U, X
from jumpopt.robot.motor import control_point_bound, smooth_saturate

PARAMETER = "control_points"      #: the static parameter holding the free control points


def spline_config(cfg: Config) -> Config:
    """``cfg`` with the costs of free torques (midpoint, torque rate, the lexicographic flight) off."""
    pr = dataclasses.replace(cfg.problem, midpoint_control_weight=0.0, stance_torque_rate_weight=0.0,
                             flight_torque_rate_weight=0.0, lexicographic_flight=False)
    return dataclasses.replace(cfg, problem=pr)


class BSplineJumpProblem(JumpProblem):
    """The jump with the paper's B-spline torques (see the module docstring); API as JumpProblem's.

    ``points``: the :class:`~jumpopt.baseline.splines.ControlPoints` layout; ``spline_points(sol)`` the
    solved (joints, N + 1) control points.
    """

    def __init__(self, cfg: Config, robot=None, stance_intervals: int | None = None,
                 flight_intervals: int | None = None, scheme: str | None = None):
        scheme = scheme or cfg.problem.scheme
        if scheme.startswith("radau"):
            raise ConfigError(f"{cfg.source}: problem.scheme = {scheme!r}: expected trapezoidal or hermite-simpson "
                              "for B-spline torques (Radau does not collocate a phase's first control)")
        super().__init__(spline_config(cfg), robot, stance_intervals, flight_intervals, scheme)

    def _describe(self) -> MultiPhaseProblem:
        if self.design:
            raise ValueError("the B-spline class takes no design parameters (design=...): solve a config of the "
                             "design instead")
        prob = self._new_problem()
        b = self.cfg.baseline
        hold, _ = self.robot.holding_torques(self.q0)
        self.points = ControlPoints(b, hold)
        tmax = control_point_bound(self.cfg)
        phases = [prob.add_phase(self._phase(name, 0.0)) for name in PHASES]
        prob.link_states(phases[0], phases[1])
        prob.set_objective(self._objective)
        z0 = self.points.matrix(np.tile(hold[:, None], (1, self.points.n_free)).ravel())[:, self.points.free].ravel()
        k = prob.add_parameter(PARAMETER, self.points.dimension, lb=-tmax, ub=tmax, guess=z0)
        degree, T_control, N = b.degree, b.control_time, b.last_index
        points = self.points

        motor, width = self.cfg.robot.motor, b.saturation_width

        def spline_row(x, u, z, t, p):
            tau = points.matrix(p[k]) @ symbolic_basis(degree, N, t / T_control)
            if b.saturate:          # the actuator of the shooting baseline: the spline clipped to the envelope
                tau = ca.vertcat(*[smooth_saturate(motor, tau[U[c]], x[X[f"d{j}"]], width)
                                   for j, c in zip(JOINTS, CONTROL_NAMES)])
            return u - tau
        for ph in prob.phases:
            ph.add_path(spline_row, 0.0, 0.0, name="B-spline torque (eq. 35)" + (", saturated" if b.saturate else ""))
        return prob

    def spline_points(self, sol) -> np.ndarray:
        """The solved control points (joints, N + 1) of a solution (a JumpSolution or collocation Solution)."""
        col = getattr(sol, "collocation", sol)
        return self.points.matrix(np.asarray(col.parameters[PARAMETER], float))

    def guess_from_trajectory(self, z, trajectory) -> tuple[list[Guess], dict]:
        """A guess from a simulated jump of free control points ``z`` (e.g. the shooting baseline's
        best start): its states, torques and forces on each phase, and ``z``. Returns the guesses and
        the parameter values for :meth:`solve`'s ``parameters``."""
        from jumpopt.jump.guesses import trajectory_guess
        return trajectory_guess(trajectory), {PARAMETER: np.asarray(z, float)}
