"""Always-on verification of an optimal jump, with a verdict.

* Re-simulation: the optimal torques replayed open loop by the event-driven simulator at tight
  tolerance, with the paper's exact (unsmoothed) spring, joint stops and saturating actuator; the
  apex height is compared with the optimiser's.
* Fine resampling between the collocation points: friction cone (where f_z >= 5 N, the paper's
  slip-detection threshold), f_z >= 0, joint ranges, the motor envelope, the toe's drift in stance.
* Work-energy balance: actuator work against the change of kinetic + potential (gravity and
  spring) energy; the constraint forces do no work (toe fixed, guide force normal to the hip's path).

Each number is compared with its threshold in the config's ``verification`` section; a
:class:`Verification` holds the numbers, one :class:`Check` per threshold and the verdict
(``passed``, ``failed_checks``). A non-finite number (e.g. an infinite torque ratio where the
envelope vanishes) fails its check.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import trapezoid

from jumpopt.collocation.transcription import scheme
from jumpopt.config.schema import DEG, Config
from jumpopt.config.schema import Verification as Thresholds
from jumpopt.jump.trajectory import JumpTrajectory
from jumpopt.robot.layout import F, Q, U, X
from jumpopt.robot.model import Robot, range_excursion, robot_of
from jumpopt.robot.motor import torque_ratio
from jumpopt.sim.controller import Reference
from jumpopt.sim.simulator import Simulator, range_excursion_deg
from jumpopt.sim.trials import at_most, nominal_checks, run_trial


@dataclass
class Check:
    name: str
    value: float | str | None
    threshold: float | str
    passed: bool

    def to_dict(self) -> dict:
        return {"value": self.value, "threshold": self.threshold, "passed": self.passed}


@dataclass
class Verification:
    """The numbers of the checks (``values``), the checks themselves and the verdict; ``reported``
    holds checks judged and shown but not deciding the verdict (the open-loop flight, by default)."""
    values: dict
    checks: list = field(default_factory=list)
    reported: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failed_checks(self) -> list[str]:
        return [c.name for c in self.checks if not c.passed]

    def __getitem__(self, key):
        return self.values[key]

    def get(self, key, default=None):
        return self.values.get(key, default)

    def add(self, values: dict, checks: list) -> None:
        self.values.update(values)
        self.checks += checks

    def to_dict(self) -> dict:
        out = {**self.values, "passed": self.passed, "failed_checks": self.failed_checks,
               "checks": {c.name: c.to_dict() for c in self.checks}}
        if self.reported:
            out["open_loop_flight"] = {
                "passed": all(c.passed for c in self.reported),
                "failed_checks": [c.name for c in self.reported if not c.passed],
                "checks": {c.name: c.to_dict() for c in self.reported},
                "note": "the flight replayed open loop: unstable by nature (the leg's motion is free of the "
                        "CoG's ballistic arc), so small errors at takeoff grow; judged and shown, not part of "
                        "the verdict unless verification.open_loop_flight_gates is true"}
        return out


def _at_most(name: str, value, threshold: float) -> Check:
    return Check(name, **at_most(value, threshold))


def resimulate(traj: JumpTrajectory, rtol: float = 1e-10, atol: float = 1e-10):
    """The plan's torques replayed open loop with the exact spring, stops and saturating motors:
    (the run, its torques ``tau_of(t, phase)``, the simulator). The replay switches from the stance's
    torques to the flight's at its **own** takeoff event: a replay that lifts off early flies on the
    flight's torques from then (clamped to the flight's start), one that stays down holds the stance's
    last torque, so the takeoff time it reports is the physics', not the plan's."""
    params = traj.robot.params
    robot = robot_of(params, spring_width=0.0)
    sim = Simulator(robot, rtol=rtol, atol=atol, saturating=True)

    def tau_of(t, phase):
        if phase == "stance":
            return traj.sample([min(max(t, 0.0), traj.t_takeoff)], "stance")["tau"][0]
        return traj.sample([min(max(t, traj.t_takeoff), traj.t_end)], "flight")["tau"][0]
    res = sim.run_phased(tau_of, traj.sample([0.0])["q"][0], t_max=traj.t_end + 0.3)
    return res, tau_of, sim


def check_resampled(traj: JumpTrajectory, n_stance: int = 2000, n_flight: int = 1000,
                    slip_force_min: float = 5.0) -> dict:
    """The plan between its points: the contact forces from the **forward dynamics** at the resampled
    (q, dq, tau) (not the scheme's interpolant of the NLP's forces, which holds the cone and f_z >= the
    margin between the points by construction), the motor envelope at the resampled joint rates, the
    joint ranges, the toe's drift in stance and its height in flight."""
    r = traj.robot
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    motor = r.params.motor
    st = s["phase"] == "stance"
    f = stance_forces(r, s["q"][st], s["dq"][st], s["tau"][st])
    fx, fz = f[:, F["f_x"]], f[:, F["f_z"]]
    loaded = fz >= slip_force_min
    fric = float(np.max(np.abs(fx[loaded]) / (r.mu * fz[loaded]))) if loaded.any() else 0.0
    ratios = torque_ratio(motor, s["tau"], s["dq"][:, Q.joints])
    th = s["q"][:, Q.joints]
    range_violation = range_excursion(th, r.joint_min, r.joint_max)
    # toe drift in stance (position-level constraint between points)
    toe0 = r.positions(s["q"][0])["toe"]
    drift = max(float(np.linalg.norm(r.positions(q)["toe"] - toe0)) for q in s["q"][st][:: max(1, st.sum() // 200)])
    # the toe's height in flight (the NLP holds it at the collocation points only)
    toe_z = [float(r.positions(q)["toe"][1]) for q in s["q"][~st]]
    return {"max_friction_ratio": fric, "min_normal_force_N": float(fz.min()),
            "max_torque_ratio": float(np.max(ratios)), "joint_range_violation_rad": range_violation,
            "max_toe_drift_m": drift, "min_flight_toe_height_m": min(toe_z) if toe_z else 0.0}


def stance_forces(robot: Robot, q, dq, tau) -> np.ndarray:
    """The ground and guide forces [f_x, f_z, f_guide] (rows) the stance dynamics give at each (q, dq, tau)."""
    n = len(q)
    if n == 0:
        return np.zeros((0, 3))
    _, f = robot.f_forward["stance"].map(n)(np.asarray(q, float).T, np.asarray(dq, float).T,
                                            np.asarray(tau, float).T)
    return np.array(f).T


def _power_quadrature(traj: JumpTrajectory, n_stance: int, n_flight: int):
    """(work, positive work) of the actuators. For a collocation result: the scheme's own quadrature
    over its collocation points (what the NLP integrates); otherwise trapezoidal on a fine grid."""
    sol = traj.solution
    if sol is not None:
        W = Wp = 0.0
        for ph in sol.phases:
            sch = scheme(ph.scheme)
            s = sch.points_per_interval
            P = np.sum(ph.u[:, [U["tau1"], U["tau2"]]] * ph.x[:, X.joint_rates], axis=1)
            for k in range(ph.intervals):
                for w, j in zip(sch.quadrature(ph.h[k]), range(s * k, s * k + s + 1)):
                    W += w * P[j]
                    Wp += w * max(P[j], 0.0)
        return W, Wp
    t = traj.grid(n_stance, n_flight)
    s = traj.sample(t)
    power = np.sum(s["tau"] * s["dq"][:, Q.joints], axis=1)
    st = s["phase"] == "stance"       # split at takeoff: no quadrature across the switch
    W = trapezoid(power[st], t[st]) + trapezoid(power[~st], t[~st])
    Wp = trapezoid(np.maximum(power[st], 0), t[st]) + trapezoid(np.maximum(power[~st], 0), t[~st])
    return W, Wp


def energy_balance(traj: JumpTrajectory, n_stance: int = 4000, n_flight: int = 2000) -> dict:
    r = traj.robot
    W, W_pos = _power_quadrature(traj, n_stance, n_flight)
    s = traj.sample([0.0, traj.t_end])
    E0 = sum(r.energy(s["q"][0], s["dq"][0]))
    E1 = sum(r.energy(s["q"][-1], s["dq"][-1]))
    return {"actuator_work_J": float(W), "actuator_positive_work_J": float(W_pos),
            "energy_change_J": float(E1 - E0), "energy_residual_J": float(W - (E1 - E0)),
            "energy_residual_rel": float(abs(W - (E1 - E0)) / max(W_pos, 1e-12))}


def tracked_flight(traj: JumpTrajectory, cfg) -> tuple[dict, list]:
    """The plan executed by the tracking controller of eq. (26) on the nominal robot
    (:mod:`jumpopt.sim.controller`, ``cfg.tracking.controller``): the numbers, plan against tracked, and the
    checks of the nominal tracked jump (no failure of any kind; the apex height, beta and toe clearance at
    the apex, energy into the stops, at ``tracking``'s thresholds, the ones ``jumpopt track`` applies):
    what the open-loop flight cannot show."""
    ref = Reference.from_trajectory(traj, cfg.tracking.controller.sample_time, traj.robot)
    row = run_trial(cfg, ref, None).row
    plan = ref.apex
    apex = row["status"] == "apex"
    values = {"outcome": row["failures"] or "success", "status": row["status"],
              **{f"plan_{k}": v for k, v in plan.items()},
              **{f"tracked_{k}": row[k] for k in ("apex_height_m", "apex_inclination_deg", "apex_toe_clearance_m",
                                                   "takeoff_time_s", "stop_energy_J", "range_excursion_deg",
                                                   "stance_joint_error_max_deg", "flight_joint_error_max_deg")}}
    # the nominal tracked jump's checks are jumpopt track's own (tracking's thresholds, named once): a plan
    # solve verifies is one whose nominal tracked jump track accepts
    nominal = nominal_checks(row, ref, cfg.tracking)
    checks = [Check("tracked_reaches_apex", row["status"], "apex", apex),
              Check("tracked_failures", row["failures"] or "none", "none", not row["failures"]),
              *[Check(f"tracked_{k}", **c) for k, c in nominal.items() if k != "succeeded"]]
    return values, checks


def verify(traj: JumpTrajectory, config, thresholds: Thresholds | None = None) -> Verification:
    """Re-simulate, resample and balance the energy of a jump, and track its flight by eq. (26) on the
    nominal robot; judge each number by its threshold.

    ``config``: the jump's :class:`~jumpopt.config.schema.Config` (required: the tracked flight, what a
    robot's flight does, always decides the verdict, and it needs the controller and the failure rules);
    ``thresholds``: other thresholds than ``config.verification`` (e.g. stricter ones)."""
    if not isinstance(config, Config):
        raise TypeError(f"verify(traj, config): config must be the jump's Config (got {type(config).__name__}); "
                        "thresholds alone cannot judge the tracked flight")
    th = thresholds or config.verification
    res, _, sim = resimulate(traj)
    h = float(traj.sample([traj.t_end])["q"][0, Q["z_G"]])
    values = {"resim_status": res.status, "resim_jump_height_m": res.apex_height,
              "resim_height_error_rel": abs(res.apex_height - h) / h if h > 0 else float("inf"),
              "resim_takeoff_time_s": res.takeoff_time}
    values.update(check_resampled(traj))
    values.update(energy_balance(traj))
    rep = replay_report(traj, res, sim.robot)
    values["replay"] = rep
    v = Verification(values)
    takeoff_err = (abs(rep["replay_takeoff_time_s"] - rep["plan_takeoff_time_s"])
                   if rep["replay_takeoff_time_s"] is not None else float("inf"))
    beta_err = abs(rep["replay_apex_inclination_deg"] - rep["plan_apex_inclination_deg"])
    toe_err = abs(rep["replay_apex_toe_clearance_m"] - rep["plan_apex_toe_clearance_m"]) / \
        max(abs(rep["plan_apex_toe_clearance_m"]), 1e-9)
    stance_err = rep["stance_joint_error_max_deg"]
    flight = [
        _at_most("apex_inclination_error", beta_err, th.max_apex_inclination_error_deg),
        _at_most("apex_toe_clearance_error", toe_err, th.max_apex_toe_clearance_error_percent / 100),
        _at_most("stop_energy", rep["replay_stop_energy_J"], th.max_stop_energy),
    ]
    v.checks = [
        Check("replay_reaches_apex", res.status, "apex", res.status == "apex"),
        _at_most("replay_height_error", values["resim_height_error_rel"], th.max_replay_height_error_percent / 100),
        _at_most("friction_ratio", values["max_friction_ratio"], th.max_friction_ratio),
        _at_most("torque_ratio", values["max_torque_ratio"], th.max_torque_ratio),
        _at_most("energy_residual", values["energy_residual_rel"], th.max_energy_residual_percent / 100),
        _at_most("joint_range_violation", values["joint_range_violation_rad"],
                 th.max_joint_range_violation_deg * DEG),
        _at_most("toe_drift", values["max_toe_drift_m"], th.max_toe_drift),
        Check("flight_toe_height", values["min_flight_toe_height_m"], -th.max_toe_penetration,
              bool(values["min_flight_toe_height_m"] >= -th.max_toe_penetration)),
        Check("normal_force", values["min_normal_force_N"], th.min_normal_force_N,
              bool(values["min_normal_force_N"] >= th.min_normal_force_N)),
        _at_most("stance_joint_error", float("inf") if stance_err is None else stance_err,
                 th.max_stance_joint_error_deg),
        _at_most("takeoff_time_error", takeoff_err, th.max_takeoff_time_error),
    ]
    if th.open_loop_flight_gates:
        v.checks += flight
    else:
        v.reported = flight
    values, checks = tracked_flight(traj, config)
    values["checks"] = {c.name: c.to_dict() for c in checks}
    values["passed"] = all(c.passed for c in checks)
    v.values["tracked"] = values
    v.checks += checks
    return v


def refined_check(change_rel: float, success: bool, thresholds: Thresholds) -> list[Check]:
    """The doubled-mesh checks (``--refine``): the refined solve succeeded, and moved the height little."""
    return [Check("refined_solve_succeeded", success, True, bool(success)),
            _at_most("refined_height_change", change_rel, thresholds.max_refined_height_change_percent / 100)]


def replay_report(traj: JumpTrajectory, res, robot: Robot, n: int = 800) -> dict:
    """Plan against its open-loop replay (``res``, from :func:`resimulate`), side by side: apex height,
    beta and toe clearance at the apex, takeoff time, the joint-angle error (RMS and max) in stance
    and in flight, the largest excursion past the mechanical joint ranges, and the energy the joint
    stops of eq. (31) absorb. Times are compared as they are (the replay takes off when its physics
    says so); flight errors are over the overlap of the two flights."""
    out = {}
    q_plan_apex = traj.sample([traj.t_end], "flight")["q"][0]
    q_rep_apex = res.q[-1]
    for who, q in (("plan", q_plan_apex), ("replay", q_rep_apex)):
        out[f"{who}_apex_height_m"] = float(q[Q["z_G"]])
        out[f"{who}_apex_inclination_deg"] = float(np.rad2deg(robot.inclination(q)))
        out[f"{who}_apex_toe_clearance_m"] = float(robot.positions(q)["toe"][1])
    out["plan_takeoff_time_s"] = float(traj.t_takeoff)
    out["replay_takeoff_time_s"] = res.takeoff_time
    t_to_rep = res.takeoff_time if res.takeoff_time is not None else float(res.t[-1])
    spans = {"stance": (0.0, min(traj.t_takeoff, t_to_rep)),
             "flight": (max(traj.t_takeoff, t_to_rep), min(traj.t_end, float(res.t[-1])))}
    for ph, (a, b) in spans.items():
        if b <= a or (ph == "flight" and res.takeoff_time is None):
            out[f"{ph}_joint_error_rms_deg"] = out[f"{ph}_joint_error_max_deg"] = None
            continue
        t = np.linspace(a, b, n)
        plan = traj.sample(t, ph)["q"][:, Q.joints]
        rep = np.array([res.state_at(ti, ph) for ti in t])
        err = np.rad2deg(rep[:, X.joints] - plan)
        out[f"{ph}_joint_error_rms_deg"] = float(np.sqrt(np.mean(err ** 2)))
        out[f"{ph}_joint_error_max_deg"] = float(np.max(np.abs(err)))
    out["replay_range_excursion_deg"] = range_excursion_deg(res, robot)
    # the stops act on the replay alone; their power is integrated with the state (SimResult.stop_energy)
    out["replay_stop_energy_J"] = float(res.stop_energy)
    return out

