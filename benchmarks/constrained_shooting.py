"""The B-spline single shooting with the joint ranges, contact and cone as constraints: the shooting
of the collocation's class (issue 14), a probe for benchmarks/shooting_families.py.

The library's shooting (:meth:`jumpopt.baseline.shooting.ShootingProblem.local_solve`) has bounds only: the
paper's problem, the stops of eq. (31) holding the joints, or the jump's ranges as a penalty. Here
one trial is an NLP in w = (z, T1, T2): z the free control points (within +-tau_max), T1 the
takeoff time, T2 the flight time to the apex. The motion is integrated by CVODES (the ODE of
:class:`jumpopt.baseline.exact_gradient.ShootingDAE`: the spline saturated at the envelope; rtol = atol =
``baseline.sensitivity_tolerance``) over the stance [0, T1] and the flight [T1, T1 + T2], each
sampled at ``stance_samples`` / ``flight_samples`` points evenly spaced in its normalised time (so
the samples move with T1, T2). Rows, in order:

- takeoff: f_z at T1 = 0;  apex: dz_G at T1 + T2 = 0;
- contact: f_z >= 0 and the cone mu f_z -+ f_x >= 0 at the inner stance samples;
- ranges: theta1, theta2 within the jump's ranges (:func:`jumpopt.jump.constraints.joint_ranges`) at
  every sample of both phases;
- clearance: the toe at least ``baseline.min_toe_clearance_mm`` high at the apex;
- rising: dz_G >= 0 at the inner flight samples.

The objective is eq. (46) at the apex; the exact first derivatives come from CVODES's forward
sensitivities. The stops of eq. (31) lie ``problem.joint_limit_margin_deg`` beyond the ranges, so
they never act on a feasible motion; they are left out of the ODE (``without_stops``), so that an
infeasible iterate meets no stiff stop. Solved by scipy's SLSQP (an active-set SQP, as fmincon's
"sqp"): IPOPT with a limited-memory Hessian on the same NLP, from the collocation's optimum, took
222 iterations and 536 s to end at a point of local infeasibility (2026-12-16).
"""

from __future__ import annotations

import dataclasses
import time

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from jumpopt.baseline.exact_gradient import ShootingDAE
from jumpopt.baseline.shooting import ShootingProblem
from jumpopt.jump.constraints import joint_ranges
from jumpopt.jump.objective import objective_function
from jumpopt.robot.layout import FORCE_NAMES, X
from jumpopt.robot.model import POINTS

FX, FZ = (FORCE_NAMES["stance"].index(n) for n in ("f_x", "f_z"))


def without_stops(cfg):
    """``cfg`` with the joint stops of eq. (31) off (stiffness and damping 0)."""
    J = cfg.robot.joints
    joints = dataclasses.replace(J, hip=dataclasses.replace(J.hip, stop_kp=0.0, stop_kd=0.0),
                                 knee=dataclasses.replace(J.knee, stop_kp=0.0, stop_kd=0.0))
    return dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, joints=joints))


class ConstrainedShooting:
    """The constrained single-shooting NLP of a config (the module docstring); ``solve(z0, times)``."""

    def __init__(self, cfg, stance_samples: int = 100, flight_samples: int = 40, tolerance: float | None = None):
        # the stops of eq. (31) left out (see the module docstring): a problem of the same config without them
        prob = ShootingProblem(without_stops(cfg))
        cfg, robot = prob.cfg, prob.robot
        b = cfg.baseline
        self.prob = prob
        self.samples = (stance_samples, flight_samples)
        self.tol = tolerance or b.sensitivity_tolerance
        sd = ShootingDAE(prob)
        x, z, t0, T, s = sd.x, sd.z, sd.t0, sd.T, sd.s
        nz = prob.dimension
        self.nz = nz
        opts = {"abstol": self.tol, "reltol": self.tol, "max_num_steps": 100000}
        ints = {}
        for ph, K in (("stance", stance_samples), ("flight", flight_samples)):
            grid = list(np.linspace(0.0, 1.0, K + 1)[1:])
            ints[ph] = ca.integrator(f"shoot_nlp_{ph}", "cvodes", sd.dae[ph], 0.0, grid, opts)
        pos = robot.f_positions(x[X.q])
        toe_z = pos[POINTS.index("toe")][1]
        f_st = ca.Function("f_st", [x, z, t0, T, s], [sd.f["stance"]])
        lo, hi = joint_ranges(robot, cfg.problem)
        mu = robot.mu

        Z, T1, T2 = ca.MX.sym("z", nz), ca.MX.sym("T1"), ca.MX.sym("T2")
        x0 = ca.DM(np.concatenate([prob.q0, np.zeros(len(prob.q0))]))
        xs = ints["stance"](x0=x0, p=ca.vertcat(Z, 0, T1))["xf"]                 # (10, K1): s = 1/K1 ... 1
        x_to = xs[:, -1]
        xf = ints["flight"](x0=x_to, p=ca.vertcat(Z, T1, T2))["xf"]              # (10, K2)
        x_ap = xf[:, -1]
        s_st = np.linspace(0.0, 1.0, stance_samples + 1)[1:]
        inner = stance_samples - 1
        f_in = f_st.map(inner)(xs[:, :inner], Z, 0, T1, ca.DM(s_st[:inner]).T)     # (3, K1 - 1)
        f_to = f_st(x_to, Z, 0, T1, 1)
        th = ca.horzcat(x0[X.joints], xs[X.joints, :], xf[X.joints, :])          # (2, 1 + K1 + K2)
        n_th = th.shape[1]
        beta = robot.f_inclination(x_ap[X.q]) * 180 / np.pi
        rows = [("takeoff", f_to[FZ], 0.0, 0.0), ("apex", x_ap[X["dz_G"]], 0.0, 0.0),
                ("contact", f_in[FZ, :].T, 0.0, np.inf),
                ("cone", ca.vertcat((mu * f_in[FZ, :] - f_in[FX, :]).T, (mu * f_in[FZ, :] + f_in[FX, :]).T),
                 0.0, np.inf),
                ("ranges", ca.vec(th), np.tile(lo, n_th), np.tile(hi, n_th)),
                ("clearance", ca.Function("toe_z", [x], [toe_z])(x_ap), b.min_toe_clearance, np.inf),
                ("rising", xf[X["dz_G"], :-1].T, 0.0, np.inf)]
        g = ca.vertcat(*[r[1] for r in rows])
        lbg, ubg, self.row_slices, k = [], [], {}, 0
        for name, e, lb, ub in rows:
            n = e.numel()
            lbg.append(np.broadcast_to(np.asarray(lb, float), (n,)) if np.ndim(lb) == 0 else np.asarray(lb, float))
            ubg.append(np.broadcast_to(np.asarray(ub, float), (n,)) if np.ndim(ub) == 0 else np.asarray(ub, float))
            self.row_slices[name] = slice(k, k + n)
            k += n
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        W = ca.vertcat(Z, T1, T2)
        F = objective_function(cfg.problem.objective)(x_ap[X["z_G"]], beta)
        self.outputs = ca.Function("outputs", [W], [x_ap[X["z_G"]], beta, T1, T2])
        self.lbx = np.concatenate([-np.full(nz, prob.tau_max), [1e-3, 0.0]])
        self.ubx = np.concatenate([np.full(nz, prob.tau_max), [b.max_time, b.max_time]])
        self.lbx = np.concatenate([-np.full(nz, prob.tau_max), [1e-3, 0.0]])
        self.ubx = np.concatenate([np.full(nz, prob.tau_max), [b.max_time, b.max_time]])
        grad, jac = ca.gradient(F, W), ca.jacobian(g, W)
        self._eval = ca.Function("fg", [W], [F, g, grad, jac])
        self.equality = self.lbg == self.ubg
        self.lower = ~self.equality & np.isfinite(self.lbg)
        self.upper = ~self.equality & np.isfinite(self.ubg)

    def violation(self, w) -> float:
        g = np.array(self._eval(w)[1]).ravel()
        return float(max(np.max(self.lbg - g, initial=0.0), np.max(g - self.ubg, initial=0.0)))

    def solve(self, z0, times: tuple[float, float], max_iterations: int = 200) -> dict:
        """SLSQP from control points z0 and (T1, T2) = ``times``. Returns z, jump_height_m,
        inclination_deg, takeoff_time_s, apex_time_s, objective, max_violation, iterations,
        evaluations, seconds, message, success."""
        t = time.perf_counter()
        cache: dict = {}

        def ev(w):
            k = w.tobytes()
            if k not in cache:
                cache.clear()
                F, g, gr, J = self._eval(w)
                cache[k] = (float(F), np.array(g).ravel(), np.array(gr).ravel(), np.array(J))
            return cache[k]
        E, L, U = self.equality, self.lower, self.upper
        cons = [{"type": "eq", "fun": lambda w: ev(w)[1][E] - self.lbg[E], "jac": lambda w: ev(w)[3][E]},
                {"type": "ineq", "jac": lambda w: np.vstack([ev(w)[3][L], -ev(w)[3][U]]),
                 "fun": lambda w: np.concatenate([ev(w)[1][L] - self.lbg[L], self.ubg[U] - ev(w)[1][U]])}]
        w0 = np.concatenate([np.clip(np.asarray(z0, float), self.lbx[:self.nz], self.ubx[:self.nz]), times])
        r = minimize(lambda w: ev(w)[0], w0, jac=lambda w: ev(w)[2], method="SLSQP", constraints=cons,
                     bounds=list(zip(self.lbx, self.ubx)), options={"maxiter": max_iterations, "ftol": 1e-9})
        h, beta, T1, T2 = (float(v) for v in self.outputs(r.x))
        return {"z": r.x[:self.nz], "jump_height_m": h, "inclination_deg": beta, "takeoff_time_s": T1,
                "apex_time_s": T1 + T2, "objective": float(r.fun), "max_violation": self.violation(r.x),
                "iterations": int(r.nit), "evaluations": int(r.nfev), "seconds": time.perf_counter() - t,
                "message": str(r.message), "success": bool(r.success)}
