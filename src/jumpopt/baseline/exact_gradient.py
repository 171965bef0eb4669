"""B-spline single shooting with exact gradients: CasADi's CVODES with its sensitivities, the events
located on a grid and refined by Newton, the switching times differentiated implicitly.

The paper's shooting (and :meth:`~jumpopt.baseline.shooting.ShootingProblem.local_solve` with
``baseline.gradient: finite-differences``) differentiates an RK45 simulation at rtol 1e-3 by forward
differences: at that tolerance the differences are noise (docs/shooting.md measures it). Here one
evaluation of the free control points z gives the objective and its exact gradient:

1. **Events.** Stance is integrated by CVODES (rtol = atol = ``tolerance``) in chunks of
   ``chunk`` seconds with the state on a grid of ``grid_step``; on the grid the first of takeoff
   (f_z < 0), slip (f_z >= the slip threshold and |f_x| > mu f_z, §IV-C) and fall (hip below 3 cm)
   is found, then flight from the takeoff state until the apex (dz_G < 0) or a touchdown (toe
   below the ground). The same rules as the event-driven simulator of :mod:`jumpopt.sim.simulator`.
2. **Switching times.** Takeoff T1 and apex T1 + T2, c(z, T1, T2) = (f_z(x(T1)), dz_G(x(T1 + T2))) = 0,
   are refined by Newton with the event function's rate along the motion (safeguarded in the grid's
   bracket), to |c| < 1e-11.
3. **Gradient.** h and beta at the apex are functions of (z, T1, T2), their Jacobians from CVODES's
   sensitivities; with dT/dz = -c_T^-1 c_z (implicit function theorem),
   dF/dz = F_z + F_T dT/dz for F of eq. (46).

**Joint ranges.** With ``baseline.joint_range_penalty_per_rad2_s`` w > 0 the objective is
F + w P, P the integral over both phases of the squared excursion of the joints beyond the jump's
ranges (:func:`jumpopt.jump.constraints.joint_ranges`), integrated by CVODES as a quadrature so that its
sensitivities come with the states': the shooting then solves the collocation's class, where the
joints stay in their ranges (w = 0, the default, leaves them to the stops, as the paper does).

**Joint stops.** Where a joint enters a stop of eq. (31) before the trial's event (between grid
points too: the path between two is the cubic Hermite of the joints' angles and rates; a chunk's
samples past the takeoff or the apex are not the trial's), the stop's damping
switches on at once: the right-hand side jumps, and the sensitivities miss the flow's kink there
(an apex-beta derivative off by a factor of 5 was measured). Such a trial's gradient is taken by
central differences (step ``fd_step``) of the same evaluator instead: 32 more integrations, value
only (CVODES at 1e-8 makes them accurate; the RK45 at 1e-3 of the paper does not).

A failed trial (slip, fall, timeout) scores :func:`~jumpopt.jump.objective.failed_trial_objective` of its
highest CoG point on the grid (an apex without the toe clearance: of its apex height, as the
event-driven baseline scores it), with the gradient of the CoG height at that time (held fixed:
exact where the highest point is interior, as
it is when the CoG turns down before the failure). The actuator saturates the spline at the
envelope (eqs 39-41), exactly as the simulator does (min/max: the gradient is the one-sided one
where a joint sits on a kink). CVODES needing more than ``max_steps`` steps for one 1 ms grid step (the
stiff joint stops of eq. 31) ends the trial as a timeout, like the simulator's rhs budget.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from jumpopt.baseline.splines import symbolic_basis
from jumpopt.jump.constraints import joint_ranges
from jumpopt.jump.objective import failed_trial_objective, objective_function
from jumpopt.robot.layout import FORCE_NAMES, X
from jumpopt.robot.motor import back_emf_lines

FX, FZ = (FORCE_NAMES["stance"].index(n) for n in ("f_x", "f_z"))    #: in the stance forces of f_forward
FALL_HEIGHT_M = 0.03      #: as the event-driven simulator's default (jumpopt.sim.simulator.Simulator)


class ShootingDAE:
    """The shooting's ODE per phase on a normalised time s in [0, 1] of a phase that starts at t0 and
    lasts T: x' = T (v, a(x, tau)), tau the spline of the free points z (eq. 35) saturated at the
    envelope exactly as :func:`jumpopt.robot.motor.saturate` (min/max): the ODE of the exact-gradient
    evaluator's integrators, whole phases and chunks alike."""

    def __init__(self, prob):
        b, m, robot = prob.cfg.baseline, prob.cfg.robot.motor, prob.robot
        self.x, self.z = ca.SX.sym("x", len(X)), ca.SX.sym("z", prob.dimension)
        self.t0, self.T, self.s = ca.SX.sym("t0"), ca.SX.sym("T"), ca.SX.sym("s")
        x = self.x
        t = self.t0 + self.s * self.T
        cmd = prob.points.matrix(self.z) @ symbolic_basis(b.degree, b.last_index, t / b.control_time)
        lo_line, hi_line = back_emf_lines(m, x[X.joint_rates])
        hi = ca.fmin(m.max_joint_torque, hi_line)
        lo = ca.fmax(-m.max_joint_torque, lo_line)
        self.tau = ca.fmin(ca.fmax(cmd, lo), ca.fmax(hi, lo))           # jumpopt.robot.motor.saturate
        # baseline.joint_range_penalty_per_rad2_s > 0: the squared excursion beyond the jump's joint
        # ranges, integrated as a quadrature (its sensitivities come with the states')
        self.range_penalty = b.range_penalty
        lo_r, hi_r = joint_ranges(robot, prob.cfg.problem)
        th = x[X.joints]
        excursion = ca.sumsqr(ca.fmax(th - ca.DM(hi_r), 0)) + ca.sumsqr(ca.fmax(ca.DM(lo_r) - th, 0))
        self.dae, self.ddq, self.f = {}, {}, {}
        for ph in ("stance", "flight"):
            ddq, f = robot.f_forward[ph](x[X.q], x[X.dq], self.tau)
            self.ddq[ph], self.f[ph] = ddq, f
            self.dae[ph] = {"x": x, "p": ca.vertcat(self.z, self.t0, self.T), "t": self.s,
                            "ode": self.T * ca.vertcat(x[X.dq], ddq)}
            if self.range_penalty > 0:
                self.dae[ph]["quad"] = self.T * excursion


@dataclass
class Evaluation:
    objective: float
    gradient: np.ndarray
    status: str             # apex, no clearance, slip, fell, timeout
    height: float | None
    beta_deg: float | None
    toe_clearance: float | None = None
    takeoff_time: float | None = None
    apex_time: float | None = None
    gradient_kind: str = "exact"         # or "differences" (a joint entered a stop)
    range_excursion: float = 0.0         # integral of the squared excursion beyond the jump's ranges [rad^2 s]


class ExactShooting:
    """Exact-gradient evaluation of a :class:`~jumpopt.baseline.shooting.ShootingProblem`'s trials."""

    def __init__(self, prob, tolerance: float = 1e-8, grid_step: float = 1e-3, chunk: float = 0.05,
                 max_steps: int = 1000, fd_step: float = 1e-4):
        self.prob = prob
        self.fd_step = fd_step
        self._touched = False
        cfg, robot = prob.cfg, prob.robot
        b = cfg.baseline
        self.cfg, self.robot = cfg, robot
        self.tol, self.grid_step, self.chunk = tolerance, grid_step, chunk
        nz = prob.dimension
        self.nz = nz
        sd = ShootingDAE(prob)
        x, z, t0, T, s = sd.x, sd.z, sd.t0, sd.T, sd.s
        opts = {"abstol": tolerance, "reltol": tolerance, "max_num_steps": max_steps}
        n_grid = int(round(chunk / grid_step))
        grid = list(np.linspace(0.0, 1.0, n_grid + 1)[1:])
        pos = robot.f_positions(x[X.q])
        from jumpopt.robot.model import POINTS
        hip_z, toe_z = pos[POINTS.index("hip")][1], pos[POINTS.index("toe")][1]
        self._int, self._chunk, self._watch = {}, {}, {}
        for ph in ("stance", "flight"):
            dae, ddq, f = sd.dae[ph], sd.ddq[ph], sd.f[ph]
            # one grid step (1 ms) may take max_steps steps; a whole phase at once, that per millisecond
            whole = {**opts, "max_num_steps": int(max_steps * 1e-3 / grid_step * 1000)}
            self._int[ph] = ca.integrator(f"shoot_{ph}", "cvodes", dae, 0.0, 1.0, whole)
            self._chunk[ph] = ca.integrator(f"chunk_{ph}", "cvodes", dae, 0.0, grid, opts)
            xdot = ca.vertcat(x[X.dq], ddq)
            if ph == "stance":
                self._fz = ca.Function("fz", [x, z, t0, T, s], [f[FZ]])
                # f_z and its rate along the motion (the takeoff's Newton step): d/dt = d/dx xdot + d/dt
                self._fz_rate = ca.Function("fz_rate", [x, z, t0], [
                    ca.substitute(ca.vertcat(f[FZ], ca.jtimes(f[FZ], x, xdot) + ca.jacobian(f[FZ], s) / T),
                                  ca.vertcat(s, T), ca.vertcat(0, 1))])
                self._watch[ph] = ca.Function("watch_stance", [x, z, t0, T, s],
                                              [ca.vertcat(f[FZ], f[FX], hip_z, x[X["z_G"]])]).map(n_grid)
            else:
                self._dz_rate = ca.Function("dz_rate", [x, z, t0], [
                    ca.substitute(ca.vertcat(x[X["dz_G"]], xdot[X["dz_G"]]), ca.vertcat(s, T), ca.vertcat(0, 1))])
                self._watch[ph] = ca.Function("watch_flight", [x, z, t0, T, s],
                                              [ca.vertcat(x[X["dz_G"]], toe_z, x[X["z_G"]])]).map(n_grid)
        self._grid = np.array(grid)
        self._hermite_points = np.linspace(0.0, 1.0, 10)     # both ends and 8 inner points per interval
        self._toe_z = ca.Function("toe_z", [x], [toe_z])
        # (z, T1, T2) -> c = (f_z at takeoff, dz_G at the apex), h, beta [deg]; and the Jacobian
        Z, T1, T2 = ca.MX.sym("z", nz), ca.MX.sym("T1"), ca.MX.sym("T2")
        x0 = ca.DM(np.concatenate([prob.q0, np.zeros(len(prob.q0))]))
        self.x0 = np.array(x0).ravel()
        st = self._int["stance"](x0=x0, p=ca.vertcat(Z, 0, T1))
        x_to = st["xf"]
        fl = self._int["flight"](x0=x_to, p=ca.vertcat(Z, T1, T2))
        x_ap = fl["xf"]
        # the range penalty's integral over both phases (0 when off)
        penalty = st["qf"] + fl["qf"] if sd.range_penalty > 0 else ca.MX(0)
        out = ca.vertcat(self._fz(x_to, Z, 0, T1, 1), x_ap[X["dz_G"]], x_ap[X["z_G"]],
                         robot.f_inclination(x_ap[X.q]) * 180 / np.pi, penalty)
        W = ca.vertcat(Z, T1, T2)
        self.range_penalty = sd.range_penalty
        self._dG = ca.Function("dG", [Z, T1, T2], [out, ca.jacobian(out, W), x_ap])
        self._G = ca.Function("G", [Z, T1, T2], [out])
        # the CoG height at a fixed time (failed trials): in stance, or in flight after T1
        Tf = ca.MX.sym("Tf")
        h_st = self._int["stance"](x0=x0, p=ca.vertcat(Z, 0, Tf))["xf"][X["z_G"]]
        self._dh_st = ca.Function("dh_st", [Z, Tf], [h_st, ca.jacobian(h_st, Z)])
        h_fl = x_ap[X["z_G"]]
        self._dh_fl = ca.Function("dh_fl", [Z, T1, T2], [h_fl, ca.jacobian(h_fl, W),
                                                          ca.jacobian(out[0], W)])
        self.objective = objective_function(cfg.problem.objective)
        hs, bs = ca.SX.sym("h"), ca.SX.sym("b")
        self._objective_gradient = ca.Function("dF", [hs, bs], [ca.gradient(self.objective(hs, bs),
                                                                             ca.vertcat(hs, bs))])
        self.mu = robot.mu
        self.slip_min = b.slip_force_min
        self.t_max = b.max_time
        self.min_clearance = b.min_toe_clearance
        self.evaluations = 0
        #: None, or a callable: ``on_run(k)`` during the central differences of an evaluation, with the k
        #: simulations this evaluation has run so far (progress within a long evaluation)
        self.on_run = None

    # ------------------------------------------------------------------------------------------
    def _scan(self, phase: str, z, x_start, t_start):
        """Integrate ``phase`` from (t_start, x_start) chunk by chunk; returns (event, time, grid index
        info): the first grid point where an event holds, with the bracketing times and the state
        there, and the highest CoG seen (time, height)."""
        x, t = np.asarray(x_start, float), float(t_start)
        best = (t, float(x[X["z_G"]]))
        while t < self.t_max - 1e-12:
            T = min(self.chunk, self.t_max - t)
            try:
                xs = np.array(self._chunk[phase](x0=x, p=np.concatenate([z, [t, T]]))["xf"])
            except RuntimeError:                    # CVODES gave up (a stiff stop)
                return "timeout", t, None, best
            ts = t + self._grid * T
            wv = np.array(self._watch[phase](xs, z, t, T, self._grid))
            if phase == "stance":
                fz, fx, hip, zg = wv
                ev = {"takeoff": fz < 0, "slip": (fz >= self.slip_min) & (np.abs(fx) > self.mu * fz),
                      "fell": hip < FALL_HEIGHT_M}
            else:
                dz, toe, zg = wv
                ev = {"apex": dz < 0, "fell": toe < -1e-6}
            k_max = int(np.argmax(zg))
            first = {k: int(np.argmax(v)) for k, v in ev.items() if v.any()}
            entered = self._entered_a_stop(x, xs, T / len(ts))      # per grid interval of this chunk
            if first:
                kind = min(first, key=first.get)
                k = first[kind]
                # a stop entered up to the event (the chunk's samples past it are not the trial's)
                self._touched |= bool(entered[:k + 1].any())
                if zg[:k + 1].max() > best[1]:
                    j = int(np.argmax(zg[:k + 1]))
                    best = (float(ts[j]), float(zg[j]))
                t_prev = t if k == 0 else float(ts[k - 1])
                x_prev = x if k == 0 else xs[:, k - 1]
                return kind, (t_prev, float(ts[k])), x_prev, best
            if zg[k_max] > best[1]:
                best = (float(ts[k_max]), float(zg[k_max]))
            self._touched |= bool(entered.any())
            x, t = xs[:, -1], float(ts[-1])
        return "timeout", t, None, best

    def _entered_a_stop(self, x, xs, h) -> np.ndarray:
        """Per grid interval (from the chunk's start x through its samples xs, h apart): whether a
        joint's path left its mechanical range, the path between two samples the cubic Hermite of the
        joint's angles and rates there (sampled at 8 inner points): a brief entry into a stop, between
        two samples, counts (the 1 ms samples alone miss one of 0.03 deg)."""
        X_ = np.column_stack([x, xs])
        th, dth = X_[X.joints], X_[X.joint_rates]
        p0, p1, m0, m1 = th[:, :-1, None], th[:, 1:, None], h * dth[:, :-1, None], h * dth[:, 1:, None]
        u = self._hermite_points
        path = ((2 * u**3 - 3 * u**2 + 1) * p0 + (u**3 - 2 * u**2 + u) * m0 + (-2 * u**3 + 3 * u**2) * p1
                + (u**3 - u**2) * m1)
        lo, hi = self.robot.joint_min[:, None, None], self.robot.joint_max[:, None, None]
        out = (path > hi) | (path < lo)
        return out.any(axis=(0, 2))

    def _x_at_takeoff(self, z, T1) -> np.ndarray:
        return np.array(self._int["stance"](x0=self.x0, p=np.concatenate([z, [0.0, T1]]))["xf"]).ravel()

    def _newton(self, phase, z, x_start, t_start, bracket):
        """The event time in ``bracket`` where f_z (stance) or dz_G (flight) is zero: Newton with the
        rate along the motion, each step one integration from (t_start, x_start); kept in the bracket."""
        rate = self._fz_rate if phase == "stance" else self._dz_rate
        lo, hi = bracket
        t = 0.5 * (lo + hi)
        for _ in range(30):
            xt = np.array(self._int[phase](x0=x_start, p=np.concatenate([z, [t_start, t - t_start]]))["xf"]).ravel()
            c, dc = np.array(rate(xt, z, t)).ravel()
            if abs(c) < 1e-11:
                break
            t_new = t - c / dc if dc != 0 else 0.5 * (lo + hi)
            if not lo <= t_new <= hi:
                t_new = 0.5 * (lo + hi)
            (lo, hi) = (t, hi) if c > 0 else (lo, t)        # f_z and dz_G both fall through zero
            t = t_new
        return t, xt

    def evaluate(self, z, gradient: bool = True) -> Evaluation:
        """The trial of free control points z: objective of eq. (46) (or the failed-trial score) and its
        gradient (see the module docstring). CVODES giving up (``max_steps``: the stiff joint stops of
        eq. 31) is a failed trial ("timeout") with no slope. ``gradient=False``: the value alone (its
        ``gradient`` is zeros)."""
        z = np.asarray(z, float)
        self.evaluations += 1
        e = self._safe(z, gradient)
        if gradient and self._touched and e.status in ("apex", "no clearance"):
            # a joint entered a stop: eq. (31)'s damping switches on there, the right-hand side jumps and
            # the flow has a kink the sensitivities miss; central differences of the same evaluator instead
            h = self.fd_step
            g = np.zeros(self.nz)
            for i in range(self.nz):
                d = np.zeros(self.nz)
                d[i] = h
                g[i] = (self._safe(z + d, False).objective - self._safe(z - d, False).objective) / (2 * h)
                if self.on_run is not None:
                    self.on_run(1 + 2 * (i + 1))
            e.gradient, e.gradient_kind = g, "differences"
            self.evaluations += 2 * self.nz
        return e

    def _safe(self, z, gradient: bool) -> Evaluation:
        self._touched = False
        try:
            return self._evaluate(z, gradient)
        except RuntimeError:
            return Evaluation(failed_trial_objective(self.cfg.problem.objective, 0.0), np.zeros(self.nz),
                              "timeout", None, None)

    def _evaluate(self, z, gradient: bool = True) -> Evaluation:
        ob = self.cfg.problem.objective
        kind, bracket, _, best = self._scan("stance", z, self.x0, 0.0)
        if kind != "takeoff":
            return self._failed(z, kind, best, None)
        T1, x_to = self._newton("stance", z, self.x0, 0.0, bracket)
        if x_to[X["dz_G"]] <= 0:          # left the ground descending: the apex is the takeoff (as simulate)
            T2 = 0.0
        else:
            kind2, bracket2, _, best2 = self._scan("flight", z, x_to, T1)
            if kind2 != "apex":
                return self._failed(z, kind2, max(best, best2, key=lambda b: b[1]), T1)
            t_apex, x_end = self._newton("flight", z, x_to, T1, bracket2)
            T2 = t_apex - T1
        if not gradient:                  # the value alone: the apex state of the Newton steps
            x_ap = x_to if T2 == 0 else x_end
            h, beta = float(x_ap[X["z_G"]]), float(self.robot.inclination(x_ap[X.q])) * 180 / np.pi
            clearance = float(self._toe_z(x_ap))
            if clearance < self.min_clearance:
                return Evaluation(failed_trial_objective(ob, h), np.zeros(self.nz), "no clearance", None, None,
                                  clearance, T1, T1 + T2)
            P = float(np.array(self._G(z, T1, T2)).ravel()[4]) if self.range_penalty > 0 else 0.0
            return Evaluation(float(self.objective(h, beta)) + self.range_penalty * P, np.zeros(self.nz), "apex",
                              h, beta, clearance, T1, T1 + T2, range_excursion=P)
        out, J, x_ap = self._dG(z, T1, T2)
        out, J, x_ap = np.array(out).ravel(), np.array(J), np.array(x_ap).ravel()
        # implicit function theorem: dT/dz = -c_T^-1 c_z (T2 = 0 held when the apex is the takeoff)
        if T2 > 0:
            dT = -np.linalg.solve(J[:2, self.nz:], J[:2, :self.nz])
        else:
            dT = np.vstack([-J[0, :self.nz] / J[0, self.nz], np.zeros(self.nz)])
        dh = J[2, :self.nz] + J[2, self.nz:] @ dT
        dbeta = J[3, :self.nz] + J[3, self.nz:] @ dT
        h, beta = float(out[2]), float(out[3])
        clearance = float(self._toe_z(x_ap))
        if clearance < self.min_clearance:
            f = failed_trial_objective(ob, h)
            return Evaluation(f, self._failed_slope(ob, h) * dh, "no clearance", None, None, clearance, T1, T1 + T2)
        F = float(self.objective(h, beta))
        gF = np.array(self._objective_gradient(h, beta)).ravel()
        g = gF[0] * dh + gF[1] * dbeta
        P = float(out[4])
        if self.range_penalty > 0:
            F += self.range_penalty * P
            g = g + self.range_penalty * (J[4, :self.nz] + J[4, self.nz:] @ dT)
        return Evaluation(F, g, "apex", h, beta, clearance, T1, T1 + T2, range_excursion=P)

    @staticmethod
    def _failed_slope(ob, h):
        """d failed_trial_objective / d h (it is worst + 1 / (1 + h) for h >= 0)."""
        return -1.0 / (1.0 + max(h, 0.0)) ** 2 if h > 0 else 0.0

    def _failed(self, z, kind, best, T1) -> Evaluation:
        ob = self.cfg.problem.objective
        t_best, h_best = best
        if T1 is None or t_best <= T1:
            if t_best <= 0:
                grad = np.zeros(self.nz)
            else:
                _, dh = self._dh_st(z, t_best)
                grad = np.array(dh).ravel()
        else:
            # at the fixed time t_best in flight: T2 = t_best - T1, and T1 moves with z (c1 = 0)
            _, dh, dc = self._dh_fl(z, T1, t_best - T1)
            dh, dc = np.array(dh).ravel(), np.array(dc).ravel()
            dT1 = -dc[:self.nz] / dc[self.nz] if abs(dc[self.nz]) > 1e-12 else np.zeros(self.nz)
            grad = dh[:self.nz] + (dh[self.nz] - dh[self.nz + 1]) * dT1
        f = failed_trial_objective(ob, h_best)
        return Evaluation(f, self._failed_slope(ob, h_best) * grad, kind, None, None)
