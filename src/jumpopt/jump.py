"""The optimal vertical jump (paper §IV-C) as a two-phase collocation problem.

Phase 1, stance; phase 2, flight. In both: states x = [q, v] (q = [x_G, z_G, phi, theta1,
theta2], v = dq/dt), controls u = [tau1, tau2] (actuator torques at the joints), algebraic variables
z = [a, f] (a = d2q/dt2, f the constraint forces) with the constrained dynamics of eqs (28), (32):

    q' = v,  v' = a,
    0 = M(q) a + H(q, v) + G(q) - B u - E(q)^T f        (eq. 28)
    0 = E(q) a + dE/dt v                                 (eq. 32: the constraints at acceleration level)
    0 = g(q) - g0,  0 = E(q) v                           (position and velocity level, every point)

Stance: g = [x_toe, z_toe, x_hip], f = [f_x, f_z, f_guide]; flight: g = [x_hip], f = [f_guide].
The position and velocity constraints are enforced at every collocation point, so the toe never
drifts. To keep the NLP square, the collocation defects apply to the independent coordinates only
(coordinate partitioning): stance theta1, theta2 and their rates; flight everything but x_G; the
dependent coordinates follow from g = g0 and E v = 0 at each point.

Path constraints (small functions in :mod:`jumpopt.constraints`): friction cone and f_z >= 0 in
stance; the motor's torque-speed envelope in both phases; joint ranges as plain bounds (hard stops:
the penalty of eq. 31 is not in the NLP). Linkage: q, v continuous; f_z = 0 (and so f_x = 0) at
takeoff. End: the CoG's apex, dz_G = 0. Objective: eq. (46) or the pure height.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from . import constraints as C
from .collocation import Guess, MultiPhaseProblem, Phase, Solution
from .collocation.transcription import graded_mesh
from .config import Config
from .model import Robot
from .motor import motor_speeds
from .trajectory import JumpTrajectory

STATE_NAMES = ["x_G", "z_G", "phi", "theta1", "theta2", "dx_G", "dz_G", "dphi", "dtheta1", "dtheta2"]
Q_NAMES = STATE_NAMES[:5]
GUESS_SQUAT_KNEE_DEG = {"shallow": 95.0, "medium": 110.0, "deep": 124.0}   # inferred: spread over the range


def paper_objective(height_m, beta_deg, cfg: Config):
    """Eq. (46): w1 (1 - h_max)/(1 m - 0) + w2 beta^2 / (90^2 - 0^2), or -h_max for kind = height."""
    ob = cfg.problem.objective
    if ob.kind == "height":
        return -height_m
    return ob.height_weight * (1.0 - height_m) / 1.0 + ob.inclination_weight * beta_deg ** 2 / 90.0 ** 2


def inclination_deg_sym(robot: Robot, q):
    """beta of eqs (43)-(45) in degrees as an expression: the hip-toe line against the vertical."""
    p = robot.sym_positions(q)
    d = p["hip"] - p["toe"]
    return ca.atan2(-d[0], d[1]) * 180.0 / np.pi


def _phase_functions(robot: Robot, phase: str):
    nc = 3 if phase == "stance" else 1
    x = ca.SX.sym("x", 10)
    u = ca.SX.sym("u", 2)
    z = ca.SX.sym("z", 5 + nc)
    q, v = x[:5], x[5:]
    a, f = z[:5], z[5:5 + nc]
    E = robot.f_jacobian[phase](q)
    g = robot.f_constraint[phase](q)
    Edv = ca.jtimes(E @ v, q, v)
    dyn = ca.Function(f"dyn_{phase}", [x, u, z], [ca.vertcat(v, a)], ["x", "u", "z"], ["xdot"])
    # M a + H + G by inverse dynamics (the same expression, ~4x cheaper to evaluate and differentiate)
    res = ca.cse(ca.vertcat(robot.f_inverse_dynamics(q, v, a) - ca.DM(robot.B) @ u - E.T @ f, E @ a + Edv))
    alg = ca.Function(f"alg_{phase}", [x, u, z], [res], ["x", "u", "z"], ["residual"])
    inv = ca.Function(f"inv_{phase}", [x, u, z], [ca.vertcat(g, E @ v)], ["x", "u", "z"], ["g"])
    return dyn, alg, inv, nc


def stance_posture(robot: Robot, th1: float, th2: float, d0: float) -> np.ndarray:
    """q with joint angles (th1, th2), toe on the ground at x = d0 and the hip on the guide (x = 0)."""
    def dx(phi):
        p = robot.positions(np.array([0.0, 0.0, phi, th1, th2]))
        return p["toe"][0] - p["hip"][0] - d0
    phi = brentq(dx, -1.2, 1.2, xtol=1e-14)
    return robot.posture_q(phi, th1, th2)


@dataclass
class JumpSolution:
    """A solved jump: the collocation solution, its trajectory view, and what produced it."""
    solution: Solution
    trajectory: JumpTrajectory
    guess: str
    attempts: list = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.solution.success


class JumpProblem:
    """Builds the two-phase NLP of the jump for a config (API: build, guesses, solve)."""

    def __init__(self, cfg: Config, robot: Robot | None = None, stance_intervals: int | None = None,
                 flight_intervals: int | None = None, scheme: str | None = None):
        self.cfg = cfg
        self.robot = robot or Robot(cfg.robot)
        pr = cfg.problem
        self.scheme = scheme or pr.scheme
        self.n_stance = stance_intervals or pr.stance_intervals
        self.n_flight = flight_intervals or pr.flight_intervals
        self.q0 = self.robot.initial_q(cfg.initial_posture)
        p0 = self.robot.positions(self.q0)
        self.g0 = np.array([p0["toe"][0], p0["toe"][1], p0["hip"][0]])
        self.problem = self._describe()

    # ------------------------------------------------------------------------------------------
    def _describe(self) -> MultiPhaseProblem:
        r, cfg = self.robot, self.cfg
        pr = cfg.problem
        motor = cfg.robot.motor
        tmax = motor.max_joint_torque
        sv = cfg.solver
        prob = MultiPhaseProblem(symbolic="SX" if sv.expand and not sv.codegen else "MX")
        prob.codegen, prob.codegen_dir = sv.codegen, sv.codegen_cache_dir
        phases = []
        for name, N, dur, mesh_ratio in (
                ("stance", self.n_stance, (pr.stance_duration_min, pr.stance_duration_max), pr.stance_mesh_ratio),
                ("flight", self.n_flight, (pr.flight_duration_min, pr.flight_duration_max), pr.flight_mesh_ratio)):
            dyn, alg, inv, nc = _phase_functions(r, name)
            g0 = self.g0 if name == "stance" else self.g0[2:]
            inv_shift = ca.Function(f"inv0_{name}", inv.sx_in(), [
                inv(*inv.sx_in()) - ca.vertcat(ca.DM(g0), ca.DM.zeros(nc))])
            # the flight's first point is the stance's last: its guide constraint already holds there
            # typical magnitudes (inferred from solutions): m, rad, m/s, rad/s, m/s^2, rad/s^2, N
            x_scale = [0.1, 0.3, 1, 1, 1, 1, 3, 10, 10, 10]
            z_scale = [10, 30, 100, 100, 100] + [10] * nc
            differential = [3, 4, 8, 9] if name == "stance" else [1, 2, 3, 4, 6, 7, 8, 9]
            u = ca.SX.sym("u", 2)
            w_reg = pr.torque_regularization if name == "stance" else pr.flight_torque_regularization
            reg = ca.Function("reg", [ca.SX.sym("x", 10), u, ca.SX.sym("z", 5 + nc)], [w_reg * ca.sumsqr(u)])
            ph = Phase(name, dyn, N, dur, scheme=self.scheme, algebraic=alg, invariant=inv_shift,
                       mesh=graded_mesh(N, mesh_ratio), linear_controls=pr.linear_controls,
                       midpoint_control_weight=pr.midpoint_control_weight,
                       differential=differential,
                       x_scale=x_scale, z_scale=z_scale, u_scale=1.0,
                       running_cost=reg if w_reg > 0 else None,
                       invariant_at_start=(name == "stance"), state_names=STATE_NAMES,
                       control_names=["tau1", "tau2"],
                       algebraic_names=[f"dd{n}" for n in Q_NAMES]
                       + (["f_x", "f_z", "f_guide"] if nc == 3 else ["f_guide"]))
            lo, hi = r.joint_min + pr.joint_limit_margin, r.joint_max - pr.joint_limit_margin
            ph.bound_states(lo, hi, index=slice(3, 5))                           # joint ranges: bounds
            if pr.joint_ranges_between_points:          # and on the interpolant between the points
                ph.add_path(lambda x, u, z: x[3:5], lo, hi, name="joint ranges", between=True, at_points=False)
            # joint speeds within the motor model's domain, |omega_M| <= omega_n (eq. 40-41)
            w_n = motor_speeds(motor)[1] / motor.gear_ratio
            ph.bound_states(-w_n, w_n, index=slice(8, 10))
            if pr.body_angle_min is not None or pr.body_angle_max is not None:
                ph.bound_states(pr.body_angle_min, pr.body_angle_max, index=2)
            ph.bound_controls(-tmax, tmax)                                       # flat top of (40)-(41)
            for expr, lb, ub in C.motor_envelope(motor):
                ph.add_path(expr, lb, ub, name="motor envelope", between=True)
            if name == "stance":
                # f_z >= the contact margin before takeoff (the end-point bound below wins at the last
                # point), a plain bound: an arc at f_z = 0 (a free-fall squat) is optimal but cannot be
                # replayed open loop, since any error lifts the toe off early
                ph.bound_algebraic(pr.min_normal_force, None, index=C.F_Z)
                # guard at takeoff: f_z = 0, as an end-point bound (a constraint row would duplicate
                # the active bound f_z >= 0); the cone then forces f_x = 0 there, so it is stated as a
                # bound too and the cone rows stop one point short
                for idx, value in C.takeoff_guard():
                    ph.bound_at("end", "z", idx, value, value)
                ph.add_path(C.friction_cone(r.mu * pr.friction_safety_factor), -np.inf, 0.0, name="friction cone",
                            at_end=False)
                ph.add_boundary(C.initial_posture(cfg.initial_posture), 0.0, 0.0, name="initial posture")
            else:
                ph.add_boundary(C.apex(), 0.0, 0.0, name="apex")
            phases.append(prob.add_phase(ph))
        prob.link_states(phases[0], phases[1])

        def objective(ends):
            xf = ends[1].xf
            return paper_objective(xf[1], inclination_deg_sym(r, xf[:5]), cfg)
        prob.set_objective(objective)
        return prob

    # ------------------------------------------------------------------------------------------
    def structured_guess(self, kind: str) -> list[Guess]:
        """Squat to a knee angle (shallow/medium/deep), then extend to takeoff; then a ballistic flight."""
        r = self.robot
        d0 = self.g0[0] - self.g0[2]
        post = self.cfg.initial_posture
        kmin = self.cfg.robot.joints.knee.min
        squat = np.deg2rad(GUESS_SQUAT_KNEE_DEG[kind])
        T_st = 0.3
        n = 41
        tau = np.linspace(0, 1, n)
        # knee: 85 deg -> squat (at 55 % of stance, at rest) -> extending at full speed at takeoff
        k_to = kmin + np.deg2rad(12.0)
        s1 = 0.55
        knee = np.where(tau < s1, post.knee + (squat - post.knee) * (1 - np.cos(np.pi * tau / s1)) / 2,
                        squat + (k_to - squat) * (1 - np.cos(0.5 * np.pi * (tau - s1) / (1 - s1))))
        # hip keeps the toe roughly under the hip: theta1 follows theta2 as in the initial posture
        hip = post.hip + 0.5 * (knee - post.knee)
        qs = np.array([stance_posture(r, h, k, d0) for h, k in zip(hip, knee)])
        vs = np.gradient(qs, tau * T_st, axis=0)
        vs[0] = 0
        acc = np.gradient(vs, tau * T_st, axis=0)
        Mg = r.total_mass * r.g
        f = np.column_stack([np.zeros(n), Mg * (1 - tau ** 4) + 1e-3, np.zeros(n)])
        tau0, _ = r.holding_torques(self.q0)
        u = np.tile(tau0, (n, 1))
        z_st = np.column_stack([acc, f])
        x_st = np.column_stack([qs, vs])
        # flight: joints frozen at the takeoff posture, CoG ballistic up to its apex
        vz = max(vs[-1, 1], 0.5)
        T_fl = vz / r.g
        tf = np.linspace(0, 1, 21) * T_fl
        x_fl = np.tile(x_st[-1], (len(tf), 1))
        x_fl[:, 1] = qs[-1, 1] + vz * tf - 0.5 * r.g * tf ** 2
        x_fl[:, 6] = vz - r.g * tf
        x_fl[:, 5:6] = 0
        x_fl[:, 7:10] = 0
        z_fl = np.zeros((len(tf), 6))
        z_fl[:, 1] = -r.g
        u_fl = np.zeros((len(tf), 2))
        return [Guess(T_st, tau, x_st, u, z_st), Guess(T_fl, tf / T_fl, x_fl, u_fl, z_fl)]

    def solve(self, guess="auto", ipopt_options: dict | None = None, progress=None) -> JumpSolution:
        """Solve from the config's structured guesses (keeping the best), or from a given guess.

        ``guess``: "auto" (every guess in ``problem.guesses``), a guess name, a list of
        :class:`Guess`, or a :class:`Solution` (warm start: ``solver.warm_start_ipopt`` is added to
        the IPOPT options).
        """
        opts = dict(self.cfg.solver.ipopt)
        if guess == "auto":
            items = [(g, self.structured_guess(g)) for g in self.cfg.problem.guesses]
        elif isinstance(guess, str):
            items = [(guess, self.structured_guess(guess))]
        else:
            items = [("warm start", guess)]
            opts.update(self.cfg.solver.warm_start_ipopt)
        opts.update(ipopt_options or {})
        attempts = []
        best = None
        for name, g in items:
            t = time.perf_counter()
            sol = self.problem.solve(g, opts)
            attempts.append({"guess": name, "status": sol.status, "success": sol.success,
                             "objective": sol.objective, "iterations": sol.iterations,
                             "solve_time_s": sol.solve_time, "wall_time_s": time.perf_counter() - t,
                             "jump_height_m": float(sol.phases[1].x[-1, 1])})
            if progress is not None:
                progress(attempts[-1])
            better = best is None or (sol.success and (not best[1].success or sol.objective < best[1].objective))
            if better:
                best = (name, sol)
        name, sol = best
        sol.info["attempts"] = attempts
        return JumpSolution(sol, JumpTrajectory.from_collocation(sol, self.robot), name, attempts)
