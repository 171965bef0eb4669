"""Closed-loop tracking of a planned jump as the paper's robot runs it (eq. 26, Fig. 7).

Every ``sample_time`` the controller reads the joint encoders (``measurement_delay`` old) and commands

    tau_ref = tau_ff(t) + Kp (theta_ref(t) - theta) + Kd (dtheta_ref(t) - dtheta)       (eq. 26)

with the plan's torque as feed-forward and the plan's joint angles and rates as the reference, on the
plan's clock (the controller has no contact sensor). The command is held until the next tick (zero-order
hold) and the motor's full envelope (eqs 39-41 without the plan's 20 % reserve, §IV-C) saturates what
the joint receives. The robot is simulated by :meth:`jumpopt.sim.simulator.Simulator.run_sampled`: exact
spring and joint stops, events located by root finding, the phase switching when the physics says so.

Here: the law (:class:`TrackingController`), its gains (:func:`design_gains`) and its reference
(:class:`Reference`); a *trial* on one robot and its verdict: :mod:`jumpopt.sim.trials`.

A whole motion (issue 31, a :class:`~jumpopt.jump.trajectory.MotionTrajectory`: push, flight to touchdown,
landing to rest) gives a reference with a third half, ``"landing"``, on the landing's own clock: the
controller switches to it at the first tick it sees the robot on the ground again (a contact sensor at
touchdown, whatever ``phase_source`` says for the takeoff: a mismatched robot lands when it lands).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jumpopt.config.schema import Controller
from jumpopt.robot.layout import JOINTS, F, Q, X
from jumpopt.robot.model import Robot

PHASE_SOURCES = ("contact", "plan")    #: which half of the plan the controller follows (see TrackingController)


SUBSAMPLES = 8       #: plan samples per control period averaged into its feed-forward
#: [s] a whole motion's reference (and its trials) runs this long past the plan's rest, for the robot to settle
LANDING_SETTLE = 0.3
#: [s] *inferred* (one 2 ms control period): a whole motion's flight feed-forward takes the landing's first torque
#: this long before the plan's touchdown. The plan's torque steps at the touchdown (the impact reverses the knee;
#: the landing brakes it at once), and the command held from the last flight tick into the landing stance is
#: the flight's: with it the ground pulls (f_z < 0) right after the impact, a micro-hop of tens of um the
#: simulator ends as a bounce. The nominal robot touches down a few ms before the plan (coarse Model A land: 2.9
#: ms; the full-mesh Model A of the README's compare: 3 ms).
TOUCHDOWN_PRELOAD = 2e-3


@dataclass(frozen=True)
class Gains:
    """PD gains of eq. (26), per joint [hip, knee]: Kp [Nm/rad], Kd [Nm s/rad]."""
    kp: tuple[float, float]
    kd: tuple[float, float]

    def to_dict(self) -> dict:
        return {f"{j}_kp_Nm_per_rad": self.kp[i] for i, j in enumerate(("hip", "knee"))} | \
               {f"{j}_kd_Nm_s_per_rad": self.kd[i] for i, j in enumerate(("hip", "knee"))}


def joint_inertias(robot: Robot, q) -> dict:
    """The joint-space inertia seen by each joint, per phase [kg m^2]: the diagonal of the inverse of
    the joints' acceleration response to unit torques at rest (the other coordinates follow the phase's
    constraints)."""
    out = {}
    zero = np.zeros(len(Q))
    for ph in ("stance", "flight"):
        base = robot.forward_dynamics(q, zero, np.zeros(len(JOINTS)), ph)[0]
        resp = np.zeros((len(JOINTS), len(JOINTS)))
        for i in range(len(JOINTS)):
            e = np.zeros(len(JOINTS))
            e[i] = 1.0
            resp[:, i] = (robot.forward_dynamics(q, zero, e, ph)[0] - base)[Q.joints]
        out[ph] = np.diag(np.linalg.inv(resp))
    return out


def design_gains(robot: Robot, q, ctrl: Controller) -> Gains:
    """Kp = I w^2, Kd = 2 zeta I w per joint with w = 2 pi ``bandwidth``, I the joint's smaller inertia of
    the two phases at ``q`` (so the sampled loop is stable in both); explicit gains in ``ctrl`` win."""
    inertia = np.minimum(*joint_inertias(robot, q).values())
    w = 2 * np.pi * ctrl.bandwidth
    kp = inertia * w ** 2
    kd = 2 * ctrl.damping_ratio * inertia * w
    given_kp, given_kd = (ctrl.hip_kp, ctrl.knee_kp), (ctrl.hip_kd, ctrl.knee_kd)
    kp = tuple(float(g if g is not None else k) for g, k in zip(given_kp, kp))
    kd = tuple(float(g if g is not None else k) for g, k in zip(given_kd, kd))
    return Gains(kp, kd)


@dataclass(frozen=True)
class Reference:
    """The plan as the controller sees it: per phase, its values at the control ticks (numpy only, so it
    pickles to workers), and the plan's figures at takeoff and apex to judge a tracked jump by.

    The stance rows hold the plan's stance; past the plan's takeoff (a late takeoff) its stance side at
    takeoff goes on, the angles running on at takeoff's rates. The flight rows hold the flight, clamped
    at takeoff (an early takeoff starts from the flight side at takeoff) and held at the apex.

    Of a whole motion (:attr:`has_landing`): the flight rows run on to the plan's touchdown (past it, a late
    touchdown, the angles run on at touchdown's rates, as the stance's past takeoff), their feed-forward the
    landing's first torque from :data:`TOUCHDOWN_PRELOAD` before it; the ``"landing"`` rows are the plan's
    landing on its own clock: row k is the plan at ``t_touchdown + k sample_time`` (held at rest past
    ``t_rest``), as many rows as ``t``. ``t_end`` stays the apex's time; ``landing`` holds the plan's landing
    figures (:func:`landing_figures`).
    """
    sample_time: float
    t: np.ndarray               # tick times
    theta: dict                 # phase -> (n, 2) planned joint angles at the ticks
    dtheta: dict                # phase -> (n, 2) planned joint rates
    tau_ff: dict                # phase -> (n, 2) planned torques (feed-forward)
    t_takeoff: float
    t_end: float
    apex: dict                  # plan's apex_height_m, apex_inclination_deg, apex_toe_clearance_m
    initial_cog_height: float | None = None     # plan's CoG height at t = 0 (the datum of its CoG rise)
    t_touchdown: float | None = None            # a whole motion's: the plan's touchdown
    t_rest: float | None = None                 # and the end of its landing (at rest)
    landing: dict | None = None                 # the plan's landing figures (:func:`landing_figures`)

    @property
    def has_landing(self) -> bool:
        return "landing" in self.theta

    @classmethod
    def from_trajectory(cls, traj, sample_time: float, robot: Robot, t_max: float | None = None,
                        impulse=None, preload: float = TOUCHDOWN_PRELOAD) -> Reference:
        """Sample ``traj`` (a :class:`~jumpopt.jump.trajectory.JumpTrajectory`) at the ticks up to ``t_max``
        (default: the plan's apex + 0.3 s). A :class:`~jumpopt.jump.trajectory.MotionTrajectory` gives the
        three halves (class docstring), by default up to its rest + :data:`LANDING_SETTLE`; ``impulse``: the
        plan's touchdown impulse [L_x, L_z, L_guide] (its folder's summary), else the impact law at its
        touchdown state; ``preload``: :data:`TOUCHDOWN_PRELOAD` (0: the flight's own torque to touchdown)."""
        if hasattr(traj, "t_touchdown"):
            return cls._from_motion(traj, sample_time, robot, t_max, impulse, preload)
        t_max = traj.t_end + 0.3 if t_max is None else t_max
        t = np.arange(0.0, t_max + 1e-12, sample_time)
        theta, dtheta, tau = {}, {}, {}
        sub = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * sample_time      # midpoints within a period
        for ph, (a, b) in (("stance", (0.0, traj.t_takeoff)), ("flight", (traj.t_takeoff, traj.t_end))):
            theta[ph], dtheta[ph], tau[ph] = _half(traj, t, ph, a, b, sub)
        return cls(float(sample_time), t, theta, dtheta, tau, float(traj.t_takeoff), float(traj.t_end),
                   _apex_figures(traj, traj.t_end, robot), _initial_cog(traj))

    @classmethod
    def _from_motion(cls, traj, sample_time, robot, t_max, impulse, preload) -> Reference:
        t_max = traj.t_end + LANDING_SETTLE if t_max is None else t_max
        t = np.arange(0.0, t_max + 1e-12, sample_time)
        theta, dtheta, tau = {}, {}, {}
        sub = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * sample_time
        t_td = traj.t_touchdown
        first = (t_td - preload, traj.sample([t_td], "landing")["tau"][0])       # the landing's first torque
        halves = (("stance", t, (0.0, traj.t_takeoff), None), ("flight", t, (traj.t_takeoff, t_td), first),
                  ("landing", t_td + t, (t_td, traj.t_end), None))
        for ph, ts, (a, b), tail in halves:
            theta[ph], dtheta[ph], tau[ph] = _half(traj, ts, ph, a, b, sub, run_on=ph != "landing", tail=tail)
        return cls(float(sample_time), t, theta, dtheta, tau, float(traj.t_takeoff), float(traj.t_apex),
                   _apex_figures(traj, traj.t_apex, robot), _initial_cog(traj), float(traj.t_touchdown),
                   float(traj.t_end), landing_figures(traj, robot, impulse))


def _half(traj, t, ph, a, b, sub, run_on: bool | None = None, tail=None):
    """One half of a reference: the plan's ``ph`` side over [a, b] at the times ``t`` (angles, rates and the
    period's mean torque), continued past its ends (rules of :class:`Reference`): past ``b`` the angles run on
    at its rates (``run_on``, default the stance's) or the posture is held; ``tail`` (t_from, tau): the torque
    from ``t_from`` on."""
    run_on = ph == "stance" if run_on is None else run_on
    s = traj.sample(np.clip(t, a, b), ph)
    theta, dtheta = s["q"][:, Q.joints], s["dq"][:, Q.joints]
    # the feed-forward held over a period is the plan's mean torque over it (its impulse), not
    # the torque at its start: where the plan's torque moves within a period (the last ms of
    # stance carry ~250 W), a sample-and-hold would add or drop that period's work
    ts = (t[:, None] + sub[None, :]).ravel()
    tau = traj.sample(np.clip(ts, a, b), ph)["tau"]
    if tail is not None:
        tau[ts >= tail[0]] = tail[1]
    tau = tau.reshape(len(t), SUBSAMPLES, -1).mean(axis=1)
    if run_on:             # a late takeoff (touchdown): the motion goes on, the angles at its end's rates
        late = t > b
        theta[late] += np.outer(t[late] - b, dtheta[late][0]) if late.any() else 0.0
    else:                  # past the apex (a jump's flight) or the rest: hold the posture
        dtheta[t > b] = 0.0
    return theta, dtheta, tau


def _apex_figures(traj, t_apex, robot) -> dict:
    q_apex = traj.sample([t_apex], "flight")["q"][0]
    return {"apex_height_m": float(q_apex[Q["z_G"]]),
            "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_apex))),
            "apex_toe_clearance_m": float(robot.positions(q_apex)["toe"][1])}


def _initial_cog(traj) -> float:
    return float(traj.sample([0.0], "stance")["q"][0][Q["z_G"]])


def landing_figures(traj, robot: Robot, impulse=None, n: int = 600) -> dict:
    """A whole motion's landing as planned: touchdown and rest times, the touchdown impulse (given, or the
    impact law :meth:`Robot.impact` at the plan's touchdown state), the kinetic energy the impact takes,
    the landing's peak ground force (and per m g) and its lowest CoG, on ``n`` samples of the landing."""
    before = traj.sample([traj.t_touchdown], "flight")
    _, lam_law, lost = robot.impact(before["q"][0], before["dq"][0])
    lam = np.asarray(lam_law if impulse is None else impulse, float).ravel()
    s = traj.sample(np.linspace(traj.t_touchdown, traj.t_end, n), "landing")
    fz = s["f"][:, F["f_z"]]
    mg = robot.total_mass * robot.g
    return {"touchdown_time_s": float(traj.t_touchdown), "rest_time_s": float(traj.t_end),
            "impulse_N_s": lam.tolist(), "impulse_normal_N_s": float(lam[1]),
            "impulse_from": "impact law at the plan's touchdown state" if impulse is None else "the plan's solve",
            "impact_energy_lost_J": float(lost), "peak_ground_force_N": float(fz.max()),
            "peak_ground_force_per_mg": float(fz.max() / mg), "lowest_cog_m": float(s["q"][:, Q["z_G"]].min()),
            "touchdown_cog_speed_m_per_s": float(before["dq"][0][Q["z_G"]]),
            "touchdown_momentum_N_s": float(robot.total_mass * abs(before["dq"][0][Q["z_G"]]))}


class TrackingController:
    """Eq. (26) on the reference's ticks; ``phase_source`` picks which half of the plan it follows. The
    trials pass ``tracking.controller.phase_source``, by default "plan": the paper's time-indexed
    controller (no contact sensor) follows the plan's stance until the plan's takeoff tick, then its flight,
    whatever the toe does. "contact" (this class's own default when built directly) follows the plan of the
    phase the robot is in, so a late (or early) takeoff does not apply the flight's torques to a leg still
    on the ground. Within a phase the plan's clock runs (with "contact", ``flight_clock`` "takeoff" starts
    the flight's at the tick the takeoff is seen).

    A reference with a landing (:attr:`Reference.has_landing`): in phase ``"landing"`` the controller follows
    the landing half on a clock started at the tick it first sees the robot in landing (``landing_tick``),
    whatever ``phase_source``; its row at tick k is ``k - landing_tick``. ``log`` records per call (tick
    time, the half followed, its row)."""

    def __init__(self, reference: Reference, gains: Gains, phase_source: str = "contact",
                 flight_clock: str = "takeoff"):
        """``phase_source``: "contact" follows the plan of the phase the robot is in (a contact sensor);
        "plan" switches to the flight's plan at the plan's takeoff, whatever the toe does (the paper's
        time-indexed controller). ``flight_clock`` (contact only): "takeoff" runs the flight's plan from the
        tick at which the controller first sees the robot in flight (a late takeoff shifts it by whole
        periods); "plan" runs it on the plan's clock. One controller per run (it remembers the takeoff and
        the touchdown)."""
        if phase_source not in PHASE_SOURCES:
            raise ValueError(f"phase_source = {phase_source!r}: expected one of {', '.join(PHASE_SOURCES)}")
        self.ref = reference
        self.kp, self.kd = np.asarray(gains.kp), np.asarray(gains.kd)
        self.phase_source = phase_source
        self.flight_clock = flight_clock
        self._shift = None
        self._plan_first_flight_tick = int(np.ceil(reference.t_takeoff / reference.sample_time - 1e-9))
        self.landing_tick: int | None = None      # the tick at which the robot was first seen in landing
        self.log: list = []

    def _index(self, t: float) -> int:
        return int(min(round(t / self.ref.sample_time), len(self.ref.t) - 1))

    def __call__(self, t: float, x_measured, phase: str) -> np.ndarray:
        k = self._index(t)
        if phase == "landing" and self.ref.has_landing:
            if self.landing_tick is None:
                self.landing_tick = int(round(t / self.ref.sample_time))
            k = int(min(round(t / self.ref.sample_time) - self.landing_tick, len(self.ref.t) - 1))
        else:
            if phase == "landing":      # a jump's reference has no landing: its flight (held at the apex) goes on
                phase = "flight"
            if self.phase_source == "plan":
                phase = "stance" if k < self._plan_first_flight_tick else "flight"
            elif phase == "flight" and self.flight_clock == "takeoff":
                if self._shift is None:
                    self._shift = k - self._plan_first_flight_tick
                k = int(np.clip(k - self._shift, 0, len(self.ref.t) - 1))
        self.log.append((float(t), phase, k))
        x = np.asarray(x_measured, float)
        return (self.ref.tau_ff[phase][k] + self.kp * (self.ref.theta[phase][k] - x[X.joints])
                + self.kd * (self.ref.dtheta[phase][k] - x[X.joint_rates]))
