"""The paper's baseline (§IV-C, Fig. 9): B-spline torque single shooting with multistart.

Each joint's actuator torque is an open uniform B-spline (eqs 35-38; n = 3, N = 13) on
[0, T_control], saturated at the motor's envelope (eqs 39-41). p_0 is the holding torque of the
initial posture (§IV-C). Which other control points are fixed the paper does not say: the config's
``baseline.fixed_start_points`` first points are held at the holding torque (a smooth start from
rest) and the ``fixed_end_points`` last ones at zero (or the holding torque); the N - 2n + 1 = 8 in
between are design variables per joint, bounded by ``baseline.control_point_bound_Nm`` (default the
paper's 80 % of the stalling torque, :func:`jumpopt.robot.motor.control_point_bound`). A trial runs the
event-driven simulation (takeoff at f_z < 0, slip while f_z >= 5 N, fall) up to the apex and
scores eq. (46) (plus, with ``baseline.joint_range_penalty_per_rad2_s`` > 0, that weight times the
integral of the squared excursion beyond the jump's joint ranges: :func:`range_excursion`; by
default the stops of eq. (31) alone hold the joints, as in the paper). A trial is a jump only if
it reaches an apex with the toe at least ``baseline.min_toe_clearance_mm`` above the ground (a
slip or a toe that barely lifts is not a jump). Any other trial (slip, fall, timeout, no
clearance) is a failed trial, scored by
:func:`~jumpopt.jump.objective.failed_trial_objective` of its highest CoG (of its apex, for no
clearance): above every possible jump whatever the objective kind, and falling as its CoG got
higher, so the optimiser still sees a slope.

Local optimiser: scipy's L-BFGS-B within the bounds (a bounded quasi-Newton method, the counterpart
of fmincon's interior point for simple bounds), with ``baseline.gradient``:

* ``exact`` (default): each trial by CVODES with its forward sensitivities and the switching
  times differentiated implicitly (:mod:`jumpopt.baseline.exact_gradient`), one simulation per evaluation;
* ``finite-differences``: forward differences of ``baseline.fd_step_Nm`` on the event-driven RK45
  simulation at ``baseline.rtol``/``atol`` (the paper's 1e-3: its differences are noise,
  docs/shooting.md), 1 + 16 simulations per gradient, at most ``max_rhs_per_simulation``
  right-hand sides per simulation (past it: "timeout").

Budgets (stated in the config): ``max_simulations_per_start`` (a quick 100 by default; fmincon's default,
the paper's, is 3000: ``jumpopt baseline --budget 3000``) and ``max_iterations`` (1000, fmincon's) per
local optimisation; each start's stopping reason is recorded (:func:`stop_reason`). Multistart: scrambled
Sobol starts (scipy.stats.qmc) in parallel processes, or on a Dask cluster; the progress bar shows the
simulations inside the starts (:class:`StartsProgress`).
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from jumpopt.baseline.splines import ControlPoints, TorqueSpline
from jumpopt.config.schema import Config, dump_config
from jumpopt.jump.constraints import joint_ranges
from jumpopt.jump.guesses import structured_guess
from jumpopt.jump.objective import failed_trial_objective, objective_value
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.layout import Q, X, Z
from jumpopt.robot.model import Robot
from jumpopt.robot.motor import control_point_bound
from jumpopt.sim.simulator import Simulator
from jumpopt.workers import SchedulerError, run_tasks  # noqa: F401  (SchedulerError: part of this API)


class _OutOfBudget(Exception):
    pass


@dataclass
class Trial:
    objective: float
    status: str
    height: float | None
    beta_deg: float | None
    toe_clearance: float | None = None


class ShootingProblem:
    """The shooting transcription of the jump for one config (simulator built once)."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        b = cfg.baseline
        self.robot = Robot(cfg.robot, spring_width=0.0)       # the paper's exact spring
        self.sim = Simulator(self.robot, rtol=b.rtol, atol=b.atol, method="RK45", saturating=True,
                             max_rhs=b.max_rhs_per_simulation, slip_force_min=b.slip_force_min)
        self.q0 = self.robot.initial_q(cfg.initial_posture)
        self.hold, _ = self.robot.holding_torques(self.q0)
        self.points = ControlPoints(b, self.hold)
        self.tau_max = control_point_bound(cfg)
        self.nsim = 0
        self._exact = None
        self.should_stop = None       # a callable: True stops the run between simulations (Ctrl-C)

    @property
    def dimension(self) -> int:
        return self.points.dimension

    def control_points(self, z) -> np.ndarray:
        return self.points.matrix(z)

    def spline(self, z) -> TorqueSpline:
        return TorqueSpline(self.control_points(z), self.cfg.baseline.degree, self.cfg.baseline.control_time)

    def simulate(self, z, budgeted: bool = True):
        tau = self.spline(z)
        self.nsim += 1
        res = self.sim.run(tau, self.q0, t_max=self.cfg.baseline.max_time, max_rhs=-1 if budgeted else None)
        return res, tau

    def trial(self, z) -> Trial:
        if self.should_stop is not None and self.should_stop():
            raise KeyboardInterrupt
        res, _ = self.simulate(z)
        ob = self.cfg.problem.objective
        highest = float(res.q[:, Q["z_G"]].max())
        if res.status != "apex":
            return Trial(failed_trial_objective(ob, highest), res.status, None, None)
        clearance = float(self.robot.positions(res.q[-1])["toe"][1])
        if clearance < self.cfg.baseline.min_toe_clearance:        # scored by its apex: a slope to climb
            return Trial(failed_trial_objective(ob, res.apex_height), "no clearance", None, None, clearance)
        h = res.apex_height
        beta = float(np.rad2deg(self.robot.inclination(res.q[-1])))
        F = objective_value(ob, h, beta)
        if self.cfg.baseline.range_penalty > 0:
            F += self.cfg.baseline.range_penalty * range_excursion(res, self.robot, self.cfg)
        return Trial(F, res.status, h, beta, clearance)

    def replay(self, z) -> tuple[JumpTrajectory, bool]:
        """The trial replayed without the rhs budget, as a trajectory view, and whether the replay is a
        jump (an apex with the toe clearance). For the exact gradient the replay is the event-driven
        simulator at rtol = atol = 1e-9, an independent check of CVODES's trial: a trial on the edge
        of slipping or riding a joint stop may not jump there."""
        if self.cfg.baseline.gradient == "exact":
            sim = Simulator(self.robot, rtol=1e-9, atol=1e-9, method="DOP853", saturating=True,
                            slip_force_min=self.cfg.baseline.slip_force_min)
            tau = self.spline(z)
            res = sim.run(tau, self.q0, t_max=self.cfg.baseline.max_time, max_rhs=None)
        else:
            (res, tau), sim = self.simulate(z, budgeted=False), self.sim
        jump = res.status == "apex" and \
            float(self.robot.positions(res.q[-1])["toe"][1]) >= self.cfg.baseline.min_toe_clearance
        return JumpTrajectory.from_simulation(res, tau, sim), jump

    def trajectory(self, z) -> JumpTrajectory:
        """:meth:`replay`'s trajectory."""
        return self.replay(z)[0]

    def guess_start(self, kind: str) -> np.ndarray:
        """Free control points of a structured guess (``"medium"``, ``"deep"``, ...,
        :func:`jumpopt.jump.guesses.structured_guess`) of the collocation: the actuator torques of its
        stance motion by inverse dynamics (:meth:`~jumpopt.robot.model.Robot.inverse_dynamics`), fitted to
        the spline by least squares and clipped to the points' bounds. A start from the same motion
        the collocation starts from."""
        g = structured_guess(self.cfg, self.robot, kind)[0]
        ddq = Z["stance"].ddq
        tau = np.array([self.robot.inverse_dynamics(x[X.q], x[X.dq], z[ddq]) for x, z in zip(g.x, g.z)])
        b = self.cfg.baseline
        z = self.points.fit(g.tau * g.T, tau, b.degree, b.control_time)
        return np.clip(z, -self.tau_max, self.tau_max)

    def starts(self, n: int, seed: int) -> tuple[np.ndarray, list[str]]:
        """The multistart's n starts and their origins: with ``baseline.guess_starts`` first the
        config's guesses (:meth:`guess_start`, "guess <kind>"), then scrambled Sobol points ("sobol")."""
        kinds = [k for k in self.cfg.problem.guesses if k != "auto"] if self.cfg.baseline.guess_starts else []
        kinds = kinds[:n]
        Z = [self.guess_start(k) for k in kinds]
        rest = n - len(Z)
        if rest:
            Z.extend(sobol_starts(self.dimension, rest, seed, self.tau_max))
        return np.array(Z), [f"guess {k}" for k in kinds] + ["sobol"] * rest

    @property
    def exact(self):
        """The :class:`~jumpopt.baseline.exact_gradient.ExactShooting` evaluator of this problem (built once)."""
        if self._exact is None:
            from jumpopt.baseline.exact_gradient import ExactShooting
            self._exact = ExactShooting(self, tolerance=self.cfg.baseline.sensitivity_tolerance)
        return self._exact

    def local_solve(self, z0, max_iterations: int | None = None, trace=None, progress=None) -> dict:
        """One local optimisation from z0 by L-BFGS-B within the points' bounds, with
        ``baseline.gradient``: "exact" (CVODES sensitivities, :mod:`jumpopt.baseline.exact_gradient`; one
        simulation per evaluation) or "finite-differences" (forward differences of
        ``baseline.fd_step_Nm`` on the RK45 simulation: 1 + 16 simulations per gradient).

        At most ``baseline.max_simulations_per_start`` simulations. ``stop_reason``: converged (L-BFGS-B's
        tolerances met), budget (simulations or iterations used up), line search (no descent found
        along its direction: in practice a gradient that is noise), or abnormal. ``trace(simulations,
        objective)`` is called after every simulation with the best objective so far;
        ``progress(simulations, objective, height)`` too, with the best trial's height (None before a
        jump), and also within an exact evaluation's central differences (up to 32 runs). ``improvements``
        in the result: [simulations, seconds, objective, height] at each new best (the start's
        time-to-height curve).
        """
        t = time.perf_counter()
        n0 = self.nsim
        b = self.cfg.baseline
        budget = b.max_simulations_per_start
        cache: dict = {}
        best = [np.inf, np.asarray(z0, float), None]
        exact = b.gradient == "exact"

        improvements = []

        def record(z, tr):
            if tr.objective < best[0]:
                best[0], best[1], best[2] = tr.objective, np.array(z, float), tr
                improvements.append([self.nsim - n0, time.perf_counter() - t, tr.objective, tr.height])
            if trace is not None:
                trace(self.nsim - n0, best[0])
            if progress is not None:
                progress(self.nsim - n0, best[0], None if best[2] is None else best[2].height)

        def f(z):
            key = np.asarray(z).tobytes()
            if key not in cache:
                if self.nsim - n0 >= budget:       # finite-difference calls count too
                    raise _OutOfBudget
                if exact:
                    if self.should_stop is not None and self.should_stop():
                        raise KeyboardInterrupt
                    before = self.exact.evaluations
                    e = self.exact.evaluate(z)
                    self.nsim += self.exact.evaluations - before     # a differences fallback counts its runs
                    cache[key] = (Trial(e.objective, e.status, e.height, e.beta_deg, e.toe_clearance), e.gradient)
                else:
                    cache[key] = (self.trial(z), None)
                record(z, cache[key][0])
            tr, g = cache[key]
            return (tr.objective, g) if exact else tr.objective
        bounds = [(-self.tau_max, self.tau_max)] * self.dimension
        opts = {"maxiter": max_iterations or b.max_iterations, "maxfun": budget + 1}
        if exact:
            opts.update(gtol=b.gradient_tolerance, ftol=b.objective_tolerance)
        else:
            opts["eps"] = b.fd_step
        if exact and progress is not None:
            self.exact.on_run = lambda k: progress(self.nsim - n0 + k, best[0],
                                                   None if best[2] is None else best[2].height)
        try:
            r = minimize(f, np.asarray(z0, float), method="L-BFGS-B", jac=exact, bounds=bounds, options=opts)
            nit, msg = int(r.nit), str(r.message)
            stop = stop_reason(r)
        except _OutOfBudget:
            nit, msg, stop = -1, f"simulation budget ({budget}) used up", "budget"
        finally:
            if self._exact is not None:
                self._exact.on_run = None
        # the best trial simulated (L-BFGS-B's own x was evaluated too): no simulation past the budget
        z_best, final = best[1], best[2]
        if final is None:
            final = Trial(np.inf, "no trial", None, None)
        return {"z": np.asarray(z_best).tolist(), "objective": final.objective, "status": final.status,
                "jump_height_m": final.height, "inclination_deg": final.beta_deg,
                "toe_clearance_m": final.toe_clearance, "iterations": nit,
                "simulations": self.nsim - n0, "wall_time_s": time.perf_counter() - t, "stop_reason": stop,
                "optimizer_message": msg, "improvements": improvements}


def range_excursion(res, robot, cfg) -> float:
    """The integral [rad^2 s] of the squared excursion of the joints beyond the jump's ranges
    (:func:`jumpopt.jump.constraints.joint_ranges`) over a simulated trial (trapezoid on its samples): the
    term that ``baseline.joint_range_penalty_per_rad2_s`` weighs."""
    lo, hi = joint_ranges(robot, cfg.problem)
    th = res.q[:, Q.joints]
    e = (np.maximum(th - hi, 0.0) ** 2 + np.maximum(lo - th, 0.0) ** 2).sum(axis=1)
    return float(np.sum(0.5 * (e[1:] + e[:-1]) * np.diff(res.t)))


def stop_reason(r) -> str:
    """Why L-BFGS-B stopped, in the words of ``starts.csv``: converged, budget, line search, abnormal."""
    msg = str(r.message).upper()
    if "CONVERGENCE" in msg:
        return "converged"
    if "LIMIT" in msg or "EXCEED" in msg or r.status == 1:
        return "budget"
    if "LNSRCH" in msg or "LINE SEARCH" in msg:
        return "line search"
    return "abnormal"


def sobol_starts(dim: int, n: int, seed: int, bound: float) -> np.ndarray:
    with warnings.catch_warnings():      # n need not be a power of 2 for a multistart
        warnings.simplefilter("ignore", UserWarning)
        s = qmc.Sobol(d=dim, scramble=True, seed=seed).random(n)
    return (2 * s - 1) * bound


# ------------------------------------------------------------------------------------------------
# workers: one ShootingProblem per process (built on first use)
# ------------------------------------------------------------------------------------------------
_CACHE: dict = {}


def shooting_problem(cfg: Config) -> ShootingProblem:
    """The process's :class:`ShootingProblem` for ``cfg`` (built once per process and config)."""
    key = dump_config(cfg)
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = ShootingProblem(cfg)
    return _CACHE[key]


#: a start writes its progress into its heartbeat file at most this often [s]
HEARTBEAT_SECONDS = 2.0


class Heartbeat:
    """A start's progress, ``progress(simulations, objective, height)`` of
    :meth:`ShootingProblem.local_solve`, written into ``folder/<index>.json`` (replaced whole, so a reader
    never sees half of it) at most every ``every`` seconds (None: :data:`HEARTBEAT_SECONDS`); a folder gone
    (the run ended) is ignored."""

    def __init__(self, folder, index: int, every: float | None = None):
        self.path = Path(folder) / f"{index}.json"
        self.every, self.last = HEARTBEAT_SECONDS if every is None else every, -float("inf")

    def __call__(self, simulations: int, objective: float, height: float | None) -> None:
        now = time.monotonic()
        if now - self.last < self.every:
            return
        self.last = now
        part = self.path.with_suffix(".part")
        try:
            part.write_text(json.dumps({"simulations": int(simulations), "objective": float(objective),
                                        "height": None if height is None else float(height)}))
            os.replace(part, self.path)
        except OSError:
            pass


def run_start(cfg: Config, index: int, z0, origin: str = "sobol", heartbeat_dir: str | None = None) -> dict:
    """Run start ``index`` from ``z0`` (picklable entry point for process pools and Dask); with
    ``heartbeat_dir``, its progress goes into a :class:`Heartbeat` file there."""
    prob = shooting_problem(cfg)
    out = prob.local_solve(z0, progress=None if heartbeat_dir is None else Heartbeat(heartbeat_dir, index))
    out["start"] = index
    out["origin"] = origin
    out["z0"] = list(map(float, z0))
    return out


def cluster_optima(results: list, tau_max: float, tol_objective: float = 2e-3, tol_points: float = 0.1) -> list:
    """Group successful starts whose objective and control points agree: the distinct local optima."""
    ok = sorted((r for r in results if r["status"] == "apex"), key=lambda r: r["objective"])
    clusters: list = []
    for r in ok:
        z = np.asarray(r["z"]) / tau_max
        for c in clusters:
            if abs(c["objective"] - r["objective"]) < tol_objective and \
                    np.linalg.norm(z - c["_z"]) / np.sqrt(len(z)) < tol_points:
                c["members"].append(r["start"])
                r["cluster"] = c["id"]
                break
        else:
            clusters.append({"id": len(clusters), "objective": r["objective"], "jump_height_m": r["jump_height_m"],
                             "members": [r["start"]], "_z": z})
            r["cluster"] = clusters[-1]["id"]
    for r in results:
        r.setdefault("cluster", None)
    return [{k: v for k, v in c.items() if k != "_z"} for c in clusters]


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    return f"{m // 60}:{m % 60:02d}:{s:02d}" if m >= 60 else f"{m}:{s:02d}"


class StartsProgress:
    """The multistart's progress for its bar, from the starts' :class:`Heartbeat` files in a temporary
    ``folder`` (None: the finished starts alone) and the finished starts' results: :meth:`postfix`."""

    def __init__(self, starts: int, budget: int, folder: str | None = None):
        self.starts, self.budget, self.folder = starts, budget, folder
        self.t0 = time.perf_counter()

    def reports(self, results: list) -> dict:
        """{start: (simulations, best objective, its height or None, finished)}."""
        out = {}
        for p in Path(self.folder).glob("*.json") if self.folder is not None else ():
            try:
                d = json.loads(p.read_text())
                out[int(p.stem)] = (int(d["simulations"]), float(d["objective"]), d["height"], False)
            except (OSError, ValueError, KeyError, TypeError):
                continue
        for r in results:
            out[r["start"]] = (int(r["simulations"]), float(r["objective"]), r["jump_height_m"], True)
        return out

    def postfix(self, results: list) -> dict:
        """best: the best objective so far; height: its jump's height; sims: simulations done of starts x
        budget; eta: the time left if every unfinished start uses its whole budget at the speed so far (a
        start that converges ends sooner)."""
        rep = self.reports(results)
        done = sum(v[0] for v in rep.values())
        left = sum(max(self.budget - v[0], 0) for v in rep.values() if not v[3]) \
            + self.budget * (self.starts - len(rep))
        best = min(rep.values(), key=lambda v: v[1], default=None)
        jumps = [v for v in rep.values() if v[2] is not None]
        height = min(jumps, key=lambda v: v[1])[2] if jumps else None
        elapsed = time.perf_counter() - self.t0
        return {"best": "-" if best is None or not np.isfinite(best[1]) else f"{best[1]:.4f}",
                "height": "-" if height is None else f"{height * 1e3:.0f} mm",
                "sims": f"{done}/{self.starts * self.budget}",
                "eta": _clock(left * elapsed / done) if done else "?"}


def multistart(cfg: Config, starts: int, workers: int, seed: int, scheduler: str | None = None,
               progress: bool = True, on_result=None, should_stop=None) -> tuple[list, bool]:
    """Run the starts (:func:`jumpopt.workers.run_tasks`); returns (results by start, interrupted).

    A KeyboardInterrupt (Ctrl-C) ends the run: pool workers are terminated, Dask futures cancelled,
    and the finished starts are returned with ``interrupted = True``. ``should_stop``: a callable
    checked between simulations of in-process starts (a signal that arrives while CasADi computes
    cannot raise there; the caller's handler can set what it returns).

    With ``progress``, the bar shows progress inside the starts too (:class:`StartsProgress`: the
    simulations done of starts x budget, the best height so far, an ETA), refreshed every second from the
    starts' heartbeat files (written at most every :data:`HEARTBEAT_SECONDS`) in a temporary folder made
    and removed here; in this process and in a process pool. On a Dask cluster (``scheduler``) the
    workers may be other machines: the bar moves per finished start only.
    """
    prob = shooting_problem(cfg)
    Z0, origins = prob.starts(starts, seed)
    prob.should_stop = should_stop
    folder = tempfile.mkdtemp(prefix="jumpopt-starts-") if progress and scheduler is None else None
    watch = StartsProgress(starts, cfg.baseline.max_simulations_per_start, folder)
    try:
        results, interrupted = run_tasks(
            run_start, [(cfg, i, Z0[i], origins[i], folder) for i in range(starts)], workers=workers,
            scheduler=scheduler, progress=f"{cfg.name}: shooting starts" if progress else None, unit="start",
            on_result=on_result, postfix=watch.postfix, should_stop=should_stop,
            heartbeat=watch.postfix if folder is not None else None)
    finally:
        prob.should_stop = None
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
    results.sort(key=lambda r: r["start"])
    return results, interrupted
