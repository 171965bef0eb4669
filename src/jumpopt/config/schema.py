"""YAML configuration: loading, inheritance, validation and the one place where units become SI.

A config file holds data only. ``extends: other.yaml`` (a path relative to the file) deep-merges the
file over its parent, so ``model_a.yaml`` and ``model_b.yaml`` share the robot's numbers in
``base.yaml``. Every dimensional key carries its unit in its name (``mass_g``, ``length_mm``,
``angle_deg``); each field below declares the YAML key it reads and the factor that takes it to SI,
and :func:`_build` applies that factor once. Typed objects hold SI values only.

Every error is a :class:`ConfigError` whose message is one line: file, key path, value, expectation.
"""

from __future__ import annotations

import copy
import dataclasses
import errno
import functools
import math
import re
import stat
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from jumpopt.collocation.problem import SOLVERS
from jumpopt.collocation.transcription import SCHEME_NAMES
from jumpopt.config.design_space import BY_KEY
from jumpopt.config.fatrop_options import check_fatrop_options
from jumpopt.config.ipopt_options import IpoptOptionError, check_ipopt_options

DEG = math.pi / 180.0


class ConfigError(ValueError):
    """A config file cannot be used; the message is one line naming file, key, value, expectation."""


def require_jump_task(cfg, command: str) -> None:
    """Commands that plan the jump alone (compare, design, sweep, baseline) refuse another ``problem.task`` in one
    line (``jumpopt solve`` plans jump_and_land and hop)."""
    if cfg.problem.task != "jump":
        raise ConfigError(f"{short_path(cfg.source) if cfg.source else 'config'}: problem.task = {cfg.problem.task!r}: "
                          f"expected 'jump' for jumpopt {command} (jumpopt solve plans {cfg.problem.task})")


# --------------------------------------------------------------------------------------------------
# field helpers
# --------------------------------------------------------------------------------------------------

#: keys of earlier versions (a result folder's resolved_config.yaml may hold them): what to write instead
RENAMED = {
    "tracking.min_success_rate": "verification.min_robust_success (renamed: the share of mismatched robots a "
                                 "robust plan needs; re-solve, or rename the key in the file)",
    "verification.tracked_flight_gates": "no such key (removed: the tracked flight always decides the verdict; "
                                         "delete the line, or re-solve)",
}


def _f(key: str, scale: float = 1.0, check: str | None = None, default: Any = dataclasses.MISSING,
       factory: Any = dataclasses.MISSING, doc: str = ""):
    """A dataclass field read from YAML key ``key`` and multiplied by ``scale`` to reach SI.

    ``check``: ``positive`` (> 0), ``nonnegative`` (>= 0), ``fraction`` (0 < x <= 1), ``unit_interval``
    (0 <= x <= 1), another name of :data:`CHECKS`, or None.
    """
    md = {"key": key, "scale": scale, "check": check, "doc": doc}
    if factory is not dataclasses.MISSING:
        return field(default_factory=factory, metadata=md)
    return field(default=default, metadata=md)


#: input sizes a config may ask for (a mesh of 10^9 intervals would try to allocate gigabytes)
MAX_INTERVALS = 2000
MAX_STARTS = 1_000_000
MAX_CONFIG_BYTES = 1 << 20
MAX_VALUE_CHARS = 60

CHECKS = {
    "positive": (lambda v: v > 0, "a number > 0"),
    "nonnegative": (lambda v: v >= 0, "a number >= 0"),
    "fraction": (lambda v: 0 < v <= 1, "a number in (0, 1]"),
    "unit_interval": (lambda v: 0 <= v <= 1, "a number in [0, 1]"),
    "positive_int": (lambda v: v >= 1, "an integer >= 1"),
    "intervals": (lambda v: 1 <= v <= MAX_INTERVALS, f"an integer in 1 ... {MAX_INTERVALS}"),
    "starts": (lambda v: 1 <= v <= MAX_STARTS, f"an integer in 1 ... {MAX_STARTS}"),
    "ratio": (lambda v: 1 <= v <= 1.01, "a number in [1, 1.01]"),
}


def short(value: Any) -> str:
    """repr(value), cut to a few dozen characters (a message must stay one short line)."""
    r = repr(value)
    return r if len(r) <= MAX_VALUE_CHARS else r[:MAX_VALUE_CHARS - 5] + " ...)"


# --------------------------------------------------------------------------------------------------
# robot
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Link:
    """One rigid link of Table 1. CoG offset (x_g, z_g) is relative to the proximal joint, eq. (8)-(9)."""
    mass: float = _f("mass_g", 1e-3, "positive", doc="Table 1 m")
    inertia: float = _f("inertia_kg_m2", 1.0, "positive", doc="Table 1 I about the CoG")
    cog_x: float = _f("cog_x_mm", 1e-3, doc="Table 1 x_g, from the proximal joint")
    cog_z: float = _f("cog_z_mm", 1e-3, doc="Table 1 z_g, from the proximal joint")
    length: float | None = _f("length_mm", 1e-3, "positive", default=None, doc="Table 1 L (not for the body)")


@dataclass(frozen=True, kw_only=True)
class Links:
    """The five links of Table 1."""
    body: Link = _f("body")
    thigh: Link = _f("thigh")
    shin: Link = _f("shin")
    rl: Link = _f("rl")
    foot: Link = _f("foot")


@dataclass(frozen=True, kw_only=True)
class Joint:
    """Range of motion (paper §II-C) and joint-stop coefficients of eq. (31), Table 2."""
    min: float = _f("min_deg", DEG, doc="range of motion, §II-C")
    max: float = _f("max_deg", DEG, doc="range of motion, §II-C")
    stop_kp: float = _f("stop_kp_Nm_per_rad_pow_1_2", 1.0, "nonnegative", doc="joint-stop stiffness, eq. (31)")
    stop_kd: float = _f("stop_kd_Nm_s_per_rad", 1.0, "nonnegative", doc="joint-stop damping, eq. (31)")


@dataclass(frozen=True, kw_only=True)
class Joints:
    """The hip and knee joints."""
    hip: Joint = _f("hip")
    knee: Joint = _f("knee")


@dataclass(frozen=True, kw_only=True)
class Spring:
    """The bi-articular tension spring, eqs (1)-(3)."""
    stiffness: float = _f("stiffness_N_per_mm", 1e3, "nonnegative", doc="k, eq. (2)")
    pretension: float = _f("pretension_N", 1.0, "nonnegative", doc="f_pre, eq. (2)")
    hip_pulley_radius: float = _f("hip_pulley_radius_mm", 1e-3, "nonnegative", doc="r1, eq. (1)")
    knee_pulley_radius: float = _f("knee_pulley_radius_mm", 1e-3, "nonnegative", doc="r2, eq. (1)")
    hip_natural_angle: float = _f("hip_natural_angle_deg", DEG, doc="theta10, eq. (1)")
    knee_natural_angle: float = _f("knee_natural_angle_deg", DEG, doc="theta20, eq. (1)")
    # Inferred (a numerical choice, not physics): width of the smooth max that makes the cable's
    # slack/taut switch continuously differentiable for IPOPT (docs/modelling.md)
    smoothing_width: float = _f("smoothing_width_mm", 1e-3, "nonnegative", default=0.2e-3,
                                doc="width of the smooth max that makes the slack/taut switch C1")


@dataclass(frozen=True, kw_only=True)
class Motor:
    """Motor + gear, eqs (19), (39)-(41). Torques at the motor shaft; the gear multiplies by ratio."""
    resistance: float = _f("resistance_ohm", 1.0, "positive", doc="R, eq. (19)")
    torque_constant: float = _f("torque_constant_Nm_per_A", 1.0, "positive", doc="K_T, eq. (19)")
    back_emf_constant: float = _f("back_emf_constant_V_s_per_rad", 1.0, "positive", doc="K_e, eq. (40)")
    peak_torque: float = _f("peak_torque_Nm", 1.0, "positive", doc="the motor's peak torque")
    supply_voltage: float = _f("supply_voltage_V", 1.0, "positive", doc="e, eq. (40)")
    gear_ratio: float = _f("gear_ratio", 1.0, "positive", doc="gamma: joint torque = gamma x motor torque")
    torque_margin: float = _f("torque_margin", 1.0, "fraction", doc="share of the peak torque allowed (§IV-C: 0.8)")
    # inferred: the paper gives no rotor inertia for its Parker K044050-8Y kit motor; read as a 44 mm frame with
    # a 0.50 in (12.7 mm) stack, a solid rotor 22 mm across (m ~ 38 g) has J = m r^2 / 2 ~ 2.3e-6 kg m^2, i.e.
    # gamma^2 J ~ 5.8e-5 kg m^2 at a joint. 0 (the default) is the paper's model; the landing configs set it,
    # since at an impact the rotors take part of the impulse through the gears (docs/landing.md: its effect)
    rotor_inertia: float = _f("rotor_inertia_kg_m2", 1.0, "nonnegative", default=0.0,
                              doc="the rotor's inertia, reflected to the joint as gamma^2 J (inferred; 0: none)")

    @property
    def max_motor_torque(self) -> float:
        """tau_M,max of eq. (40): the peak torque times the margin (paper §IV-C: 80 %)."""
        return self.torque_margin * self.peak_torque

    @property
    def max_joint_torque(self) -> float:
        return self.gear_ratio * self.max_motor_torque


@dataclass(frozen=True, kw_only=True)
class RobotParams:
    """The leg: links, joints, spring, motors, contact."""
    links: Links = _f("links")
    parallel_link_offset: float = _f("parallel_link_offset_mm", 1e-3, "nonnegative", doc="L5, eqs (13), (16)")
    joints: Joints = _f("joints")
    spring: Spring | None = _f("spring", default=None)
    motor: Motor = _f("motor")
    friction_coefficient: float = _f("friction_coefficient", 1.0, "positive", doc="mu, eq. (42)")
    gravity: float = _f("gravity_m_per_s2", 1.0, "positive", doc="g")


@dataclass(frozen=True, kw_only=True)
class Posture:
    """A posture in stance with the toe on the ground (z = 0) and the hip on the guide (x = 0)."""
    body_angle: float = _f("body_angle_deg", DEG, doc="phi (§IV-C: 0)")
    hip: float = _f("hip_deg", DEG, doc="theta1 (§IV-C: 28)")
    knee: float = _f("knee_deg", DEG, doc="theta2 (§IV-C: 85)")


# --------------------------------------------------------------------------------------------------
# problem, solver, baseline, statics
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Objective:
    """Eq. (46): F = w_height * (1 - h_max)/1 m + w_inclination * beta^2 / 90deg^2."""
    kind: str = _f("kind", default="paper", doc="paper (eq. 46) or height (maximise h_max alone)")
    height_weight: float = _f("height_weight", 1.0, "nonnegative", default=0.8, doc="w1 of eq. (46)")
    inclination_weight: float = _f("inclination_weight", 1.0, "nonnegative", default=0.2, doc="w2 of eq. (46)")


@dataclass(frozen=True, kw_only=True)
class Problem:
    """The jump NLP. Every default is a numerical or design choice of ours (*inferred*: the paper
    solved by shooting), measured in docs/measurements.md."""
    stance_intervals: int = _f("stance_intervals", check="intervals", default=80,
                               doc="collocation intervals of the stance phase")
    flight_intervals: int = _f("flight_intervals", check="intervals", default=40,
                               doc="collocation intervals of the flight phase")
    scheme: str = _f("scheme", default="hermite-simpson",
                     doc="trapezoidal, hermite-simpson or radau-1 ... radau-6")
    linear_controls: bool = _f("linear_controls", default=False,
                               doc="hold inner (midpoint) controls on the line between the node controls")
    # Hermite-Simpson midpoints rang where f_z rides its margin; this weight removes it (height -0.2 %)
    midpoint_control_weight: float = _f("midpoint_control_weight_per_Nm2_s", 1.0, "nonnegative", default=0.1,
                                        doc="cost w h |u_mid - (u_k + u_k+1)/2|^2 per interval (damps ringing)")
    stance_mesh_ratio: float = _f("stance_mesh_ratio", 1.0, "positive", default=1.0,
                                  doc="geometric mesh: last interval / first (1 = uniform)")
    # a geometric flight mesh resolves the shank's reversal right after takeoff (first interval ~4 ms)
    flight_mesh_ratio: float = _f("flight_mesh_ratio", 1.0, "positive", default=3.0,
                                  doc="geometric mesh: last interval / first (kept when refined)")
    # wide enough not to bind (the paper's control time was 0.6 s, §IV-C)
    stance_duration_min: float = _f("stance_duration_min_s", 1.0, "positive", default=0.05,
                                    doc="bounds of the free stance duration")
    stance_duration_max: float = _f("stance_duration_max_s", 1.0, "positive", default=0.6)
    flight_duration_min: float = _f("flight_duration_min_s", 1.0, "positive", default=0.02,
                                    doc="bounds of the free flight duration")
    flight_duration_max: float = _f("flight_duration_max_s", 1.0, "positive", default=0.6)
    body_angle_min: float | None = _f("body_angle_min_deg", DEG, default=None, doc="optional bound on phi")
    body_angle_max: float | None = _f("body_angle_max_deg", DEG, default=None, doc="optional bound on phi")
    # removes chattering on directions the objective does not see
    torque_regularization: float = _f("torque_regularization_per_Nm2_s", 1.0, "nonnegative", default=1e-4,
                                      doc="weight of the integral of tau1^2 + tau2^2 in stance")
    # flight: the leg's motion only matters through beta at the apex, so it is damped harder
    flight_torque_regularization: float = _f("flight_torque_regularization_per_Nm2_s", 1.0, "nonnegative",
                                             default=1e-3, doc="the same in flight")
    # flight: a cost on the torques' rate removes the chatter a free flight leaves (a controller could
    # not follow it); it costs height (A -0.7 %, B -2.3 % at 1e-5), as the stance must leave the body
    # spinning less for a smooth flight to land beta near 0 (docs/flight-smoothing.md)
    flight_torque_rate_weight: float = _f("flight_torque_rate_weight_s_per_Nm2", 1.0, "nonnegative", default=1e-5,
                                          doc="weight w of the integral of w |dtau/dt|^2 in flight")
    # stance: a light one (height -0.05 %) removes the hip torque's 4 ms swings that a 2 ms zero-order
    # hold turns into force steps out of the friction cone (the tracked nominal jump slips without it)
    stance_torque_rate_weight: float = _f("stance_torque_rate_weight_s_per_Nm2", 1.0, "nonnegative", default=1e-7,
                                          doc="the same in stance")
    # the optimum's leg may still swing fast at the apex (nothing after it is in the NLP): into a stop
    # right after, on a robot. A bound leaves it ready to land (docs/tracking.md)
    apex_joint_speed_max: float | None = _f("apex_joint_speed_max_rad_per_s", 1.0, "nonnegative", default=None,
                                            doc="optional bound on |dtheta| of both joints at the apex")
    lexicographic_flight: bool = _f("lexicographic_flight", default=False,
                                    doc="the rate cost in a second stage, the flight re-solved from takeoff")
    flight_stage_inclination_band_deg: float = _f("flight_stage_inclination_band_deg", 1.0, "nonnegative", default=1.0,
                                                  doc="the second stage keeps the apex beta this close to stage one's")
    # an arc at f_z = 0 (a free-fall squat) cannot be replayed open loop
    min_normal_force: float = _f("min_normal_force_N", 1.0, "nonnegative", default=1.0,
                                 doc="the toe stays loaded by at least this before takeoff")
    # design margin: an open-loop replay that meets the eq. (31) stops slips
    joint_limit_margin: float = _f("joint_limit_margin_deg", DEG, "nonnegative", default=3.0 * DEG,
                                   doc="the optimiser's joint ranges stop this far inside the mechanical stops")
    joint_ranges_between_points: bool = _f("joint_ranges_between_points", default=False,
                                           doc="also hold the joint ranges on the interpolant between the points")
    # design margin: without it the optimum rides the cone's edge and the replay slips
    friction_safety_factor: float = _f("friction_safety_factor", 1.0, "fraction", default=0.9,
                                       doc="the optimiser's cone is |f_x| <= factor mu f_z")
    guesses: list = _f("guesses", factory=lambda: ["medium", "deep"],
                       doc="structured initial guesses to try (shallow, medium, deep); the best wins")
    objective: Objective = _f("objective", factory=Objective)
    task: str = _f("task", default="jump", doc="jump (push and flight to the apex), jump_and_land (on through "
                                                 "touchdown and a landing stance to rest: landing) or hop (a "
                                                 "periodic hop, apex to apex: hop)")


@dataclass(frozen=True, kw_only=True)
class Landing:
    """The landing of ``problem.task: jump_and_land`` (issue 31): after the apex the flight goes on down to
    touchdown (a plastic impact), then a landing stance ends standing still. Every default is ours
    (*inferred*: the paper's jump ends at the apex; §V names soft landing as its next study)."""
    descent_intervals: int = _f("descent_intervals", check="intervals", default=20,
                                doc="collocation intervals of the flight from the apex down to touchdown")
    stance_intervals: int = _f("stance_intervals", check="intervals", default=40,
                               doc="collocation intervals of the landing stance")
    descent_duration_max: float = _f("descent_duration_max_s", 1.0, "positive", default=0.6,
                                     doc="bound of the free descent duration (its lower bound: 0.02 s)")
    min_duration: float = _f("min_duration_s", 1.0, "positive", default=0.05,
                             doc="bounds of the free landing-stance duration")
    # the paper's whole control time was 0.6 s (§IV-C): a landing as long as the push is ample
    max_duration: float = _f("max_duration_s", 1.0, "positive", default=0.6)
    objective: str = _f("objective", default="height",
                        doc="height (the jump's objective, the landing a constraint), peak_force, impulse, "
                            "force_rate or negative_work (a soft landing of a given jump: "
                            "landing.apex_height_min_mm)")
    apex_height_min: float | None = _f("apex_height_min_mm", 1e-3, "positive", default=None,
                                       doc="the jump to land softly: its CoG apex at least this (soft objectives)")
    # a soft objective over the landing stance alone moves the load into the impact, a force no stance point
    # holds (peak_force took L_z from 0.49 to 1.21 N s): bound it, e.g. by the max-height landing's impulse
    max_impulse: float | None = _f("max_impulse_N_s", 1.0, "positive", default=None,
                                   doc="a bound on the touchdown's normal impulse L_z (none: unbounded)")
    # the landing's own cone as a share of mu (none: problem.friction_safety_factor, the push's). Measured (coarse
    # Model A plan, 10 mismatched robots): 0.6 leaves all 10 slipping in the landing, as 0.9 does
    friction_safety_factor: float | None = _f("friction_safety_factor", 1.0, "fraction", default=None,
                                              doc="the landing's friction cone (stance and touchdown impulse) as "
                                                  "a share of mu (none: problem.friction_safety_factor)")


@dataclass(frozen=True, kw_only=True)
class Hop:
    """A periodic hop (``problem.task: hop``, issue 32): from an apex, down to touchdown (a plastic impact), one
    stance that lands and pushes again, a flight up to the same apex, every state periodic. Every default is
    ours (*inferred*: the paper's §V names continuous jumping as its goal and gives no numbers for it)."""
    apex_height: float | None = _f("apex_height_mm", 1e-3, "positive", default=None,
                                   doc="the CoG's apex height the hop repeats (required for task hop)")
    objective: str = _f("objective", default="positive_work",
                        doc="per hop: positive_work (the motors' positive mechanical work), heat (the motors' "
                            "I^2 R, eq. 19) or electrical (mechanical power plus heat, regeneration off)")
    descent_intervals: int = _f("descent_intervals", check="intervals", default=20,
                                doc="collocation intervals of the flight from the apex down to touchdown")
    stance_intervals: int = _f("stance_intervals", check="intervals", default=60,
                               doc="collocation intervals of the stance (landing and push again)")
    stance_duration_min: float = _f("stance_duration_min_s", 1.0, "positive", default=0.05,
                                    doc="bounds of the free stance duration")
    stance_duration_max: float = _f("stance_duration_max_s", 1.0, "positive", default=0.6)
    descent_duration_max: float = _f("descent_duration_max_s", 1.0, "positive", default=0.6,
                                     doc="bound of the free descent duration (its lower bound: "
                                         "problem.flight_duration_min_s)")
    # a smooth max(0, P) for the costs that count only one sign of a power (inferred: small against the joints'
    # powers, tens to hundreds of W at their peaks; its bias is w/2 per joint, ~0.03 J over a 0.6 s period)
    power_smoothing: float = _f("power_smoothing_W", 1.0, "positive", default=0.05,
                                doc="width of the smooth max(0, P) in the positive-work and electrical costs")


@dataclass(frozen=True, kw_only=True)
class Solver:
    """IPOPT and the transcription's evaluation."""
    # tol 1e-8: tight enough that the verification, not IPOPT, limits the accuracy; the monotone
    # barrier and MUMPS's AMF ordering (mumps_pivot_order 2) take fewer iterations and less time per
    # iteration on this NLP, to the same optima (docs/performance.md)
    ipopt: dict = _f("ipopt", factory=lambda: {"tol": 1e-8, "max_iter": 3000, "print_level": 0,
                                               "mu_strategy": "monotone", "mumps_pivot_order": 2},
                     doc="options passed to IPOPT (checked against IPOPT's own list)")
    # a small barrier and bound push keep IPOPT at the given optimum (with IPOPT's defaults the
    # iterate is pushed off its active bounds and wanders)
    warm_start_ipopt: dict = _f("warm_start_ipopt",
                                factory=lambda: {"mu_init": 1e-6, "bound_push": 1e-8, "bound_frac": 1e-8},
                                doc="added to ipopt when a solve starts from an earlier optimum")
    # FATROP (CasADi's plugin) solves the same transcription emitted stage by stage with a Riccati
    # recursion (jumpopt.collocation.stagewise); measured against IPOPT in docs/linear-solvers.md and
    # docs/fastest-path.md (slower on the jump, faster on small-state problems)
    name: str = _f("name", default="ipopt", doc="NLP solver: ipopt, or fatrop (the stage-ordered NLP)")
    fatrop: dict = _f("fatrop", factory=lambda: {"tol": 1e-8, "max_iter": 3000},
                      doc="options passed to FATROP when solver.name is fatrop (checked against FATROP)")
    warm_start_fatrop: dict = _f("warm_start_fatrop",
                                 factory=lambda: {"mu_init": 1e-6, "bound_push": 1e-8, "bound_frac": 1e-8},
                                 doc="added to fatrop when a solve starts from an earlier optimum")
    expand: bool = _f("expand", default=True, doc="SX transcription (true) or MX map nodes (false)")
    codegen: bool = _f("codegen", default=False,
                       doc="compile the NLP's functions with a C compiler, cached by NLP (implies MX)")
    codegen_cache_dir: str | None = _f("codegen_cache_dir", default=None,
                                       doc="cache of compiled NLPs (default ~/.cache/jumpopt/codegen)")

    @property
    def options(self) -> dict:
        """The chosen solver's options (``ipopt`` or ``fatrop``)."""
        return dict(self.fatrop if self.name == "fatrop" else self.ipopt)

    @property
    def warm_start_options(self) -> dict:
        """What the chosen solver adds when it starts from an earlier optimum."""
        return dict(self.warm_start_fatrop if self.name == "fatrop" else self.warm_start_ipopt)


@dataclass(frozen=True, kw_only=True)
class Verification:
    """Thresholds of the checks that decide whether an optimum is trusted (all *inferred*: ours)."""
    # the open-loop replay's apex against the plan's; measured 0.7 % at the defaults
    max_replay_height_error_percent: float = _f("max_replay_height_error_percent", 1.0, "positive", default=2.0,
                                                doc="replayed apex against the optimiser's")
    # |f_x| / (mu f_z) on a fine resample with the measured mu (the optimiser used 0.9 mu)
    max_friction_ratio: float = _f("max_friction_ratio", 1.0, "positive", default=1.0,
                                   doc="largest |f_x| / (mu f_z) where f_z >= 5 N")
    # the envelope of eqs (39)-(41) on a fine resample: 1 + 1e-6 covers IPOPT's constraint tolerance
    # (1e-8) on the envelope rows plus the interpolation's round-off; the default optima measure 1 - 6e-8
    max_torque_ratio: float = _f("max_torque_ratio", 1.0, "ratio", default=1 + 1e-6,
                                 doc="largest share of the motor envelope used")
    # work-energy balance, share of the actuators' positive work; measured 0.05 %
    max_energy_residual_percent: float = _f("max_energy_residual_percent", 1.0, "positive", default=1.0,
                                            doc="work-energy residual, share of the positive actuator work")
    max_joint_range_violation_deg: float = _f("max_joint_range_violation_deg", 1.0, "nonnegative", default=0.1,
                                              doc="excursion past the mechanical ranges on a fine resample")
    max_toe_drift: float = _f("max_toe_drift_mm", 1e-3, "nonnegative", default=0.1e-3,
                                 doc="toe motion in stance on a fine resample")
    # the NLP holds the toe above the ground at the flight's collocation points; between them the fine
    # resample must not go below by more than this (0.1 mm, as the stance's drift)
    max_toe_penetration: float = _f("max_toe_penetration_mm", 1e-3, "nonnegative", default=0.1e-3,
                                       doc="flight: the toe below the ground on a fine resample")
    # the replay's stance against the plan's (measured 0.04-0.07 deg, 0 ms at the defaults)
    max_stance_joint_error_deg: float = _f("max_stance_joint_error_deg", 1.0, "positive", default=0.5,
                                           doc="largest joint-angle error of the open-loop replay in stance")
    max_takeoff_time_error: float = _f("max_takeoff_time_error_ms", 1e-3, "positive", default=1e-3,
                                          doc="the replay's takeoff time against the plan's")
    # the open-loop flight (the targets for a robot: beta within 2 deg, toe clearance within
    # 3 %, under 1 mJ into the stops); the flight is open-loop unstable, so by default these are
    # reported with their verdict but do not gate the jump's (open_loop_flight_gates)
    max_apex_inclination_error_deg: float = _f("max_apex_inclination_error_deg", 1.0, "positive", default=2.0,
                                               doc="open-loop flight: beta at the apex against the plan's")
    max_apex_toe_clearance_error_percent: float = _f("max_apex_toe_clearance_error_percent", 1.0, "positive",
                                                     default=3.0, doc="open-loop flight: toe clearance at the apex")
    # the landing's and the hop's replay: the impulse against the plan's, per the touchdown momentum m |v_z| (a
    # soft landing's L_z may be ~0), as the replayed apex's 2 %; the touchdown's time as the takeoff's 1 ms
    max_impulse_error_percent: float = _f("max_impulse_error_percent", 1.0, "positive", default=2.0,
                                          doc="landing, hop: the replayed touchdown impulse against the plan's, per "
                                              "the touchdown momentum")
    max_touchdown_time_error: float = _f("max_touchdown_time_error_ms", 1e-3, "positive", default=1e-3,
                                         doc="landing, hop: the replay's own touchdown against the plan's")
    # the hop's period (problem.task: hop): equality rows of the NLP, met to IPOPT's tolerance (~1e-9)
    max_periodicity_residual: float = _f("max_periodicity_residual", 1.0, "positive", default=1e-6,
                                         doc="hop: max |x(end) - x(start)| over the states of a period (SI)")
    max_stop_energy: float = _f("max_stop_energy_mJ", 1e-3, "nonnegative", default=1e-3,
                                   doc="open-loop replay: energy the joint stops absorb")
    open_loop_flight_gates: bool = _f("open_loop_flight_gates", default=False,
                                      doc="let the open-loop flight checks decide the verdict too")
    # robust: the share of the mismatched robots (tracking.trials of them, drawn with tracking.seed) whose
    # tracked jump succeeds, for a plan to count as robust (issue 28 §2; inferred: a plan nine robots in
    # ten built within the mismatch bands execute)
    min_robust_success: float = _f("min_robust_success", 1.0, "fraction", default=0.9,
                                   doc="robust: share of the mismatched robots whose tracked jump succeeds")
    # a negative f_z between the points would lift the toe off; -1 mN allows IPOPT's tolerance
    min_normal_force_N: float = _f("min_normal_force_N", 1.0, default=-1e-3,
                                   doc="smallest f_z in stance on a fine resample")
    # the doubled mesh (--refine); measured 0.3-0.7 % at the defaults
    max_refined_height_change_percent: float = _f("max_refined_height_change_percent", 1.0, "positive",
                                                  default=1.0, doc="height change on the doubled mesh (--refine)")
    # jumpopt design: optimal_config.yaml solved again with its design fixed, warm-started from the
    # co-design's optimum, against the co-design's height (issue 15 asks 0.2 %; the solve from its own
    # guesses is reported beside it)
    max_design_resolve_change_percent: float = _f("max_design_resolve_change_percent", 1.0, "positive",
                                                  default=0.2,
                                                  doc="jumpopt design: optimal_config.yaml re-solved, height change")


#: the paper's scale of the shooting baseline (§IV-C): 100,000 initial values, each optimised by fmincon
#: with its default budget (MaxFunctionEvaluations 3000); ``jumpopt baseline --starts 100000 --budget 3000``
PAPER_STARTS = 100_000
PAPER_SIMULATIONS_PER_START = 3000


@dataclass(frozen=True, kw_only=True)
class Baseline:
    """The paper's B-spline single shooting, eqs (35)-(38)."""
    degree: int = _f("degree", check="positive_int", default=3, doc="B-spline degree n")   # §IV-C: n = 3
    last_index: int = _f("last_index", check="positive_int", default=13,
                         doc="last control-point index N")                                   # §IV-C: N = 13
    control_time: float = _f("control_time_s", 1.0, "positive", default=0.6,
                             doc="T_control of the spline")                                  # §IV-C
    # Inferred (the paper fixes 2n = 6 points without saying which): the first 3 at the holding
    # torque (p_0 is, §IV-C; p_1 = p_2 = p_0 start from rest), the last 3 at zero
    fixed_start: int = _f("fixed_start_points", check="nonnegative", default=3,
                          doc="first control points held at the holding torque")
    fixed_end: int = _f("fixed_end_points", check="nonnegative", default=3,
                        doc="last control points held at fixed_end_value")
    end_value: str = _f("fixed_end_value", default="zero", doc="zero or holding")
    # Inferred (a quick default, not the paper's 100,000: PAPER_STARTS): the default multistart ends in about
    # ten minutes on 2 cores: starts x max_simulations_per_start x s/simulation / 2 cores = 8 x 100 x 1.3 s
    # / 2 = 520 s (1.3 s per simulation: the CPU time of 15 model_a starts of 40 simulations with the exact
    # gradient, 415 simulations in 521 s, measured on a loaded machine where one took 2.1 s wall); a start
    # that converges or fails early ends sooner (9 of those 15 did, within 13 simulations)
    starts: int = _f("starts", check="starts", default=8, doc="multistart: number of starts")
    workers: int = _f("workers", check="positive_int", default=2, doc="parallel processes")
    seed: int = _f("seed", check="nonnegative", default=0, doc="seed of the scrambled Sobol starts")
    # Inferred (ours; the paper draws its starts at random): random control points all hop at once
    # (takeoff 0.12-0.16 s in 512 samples, docs/shooting.md), never squat; true makes the first starts
    # the config's structured guesses (problem.guesses) as torques: the inverse dynamics of each
    # guess's stance, fitted to the spline
    guess_starts: bool = _f("guess_starts", default=True,
                            doc="the first starts are problem.guesses' motions as torques (inverse dynamics)")
    # fmincon's defaults (MaxIterations 1000, MaxFunctionEvaluations 3000 for its interior point)
    max_iterations: int = _f("max_iterations", check="positive_int", default=1000,
                             doc="L-BFGS-B iterations per start")
    # the local optimiser's gradient: exact (CVODES sensitivities, jumpopt.baseline.exact_gradient) or
    # finite-differences (forward differences of fd_step_Nm on the RK45 simulation at rtol/atol;
    # at the paper's rtol 1e-3 they are noise: docs/shooting.md)
    gradient: str = _f("gradient", default="exact", doc="exact or finite-differences")
    sensitivity_tolerance: float = _f("sensitivity_tolerance", 1.0, "positive", default=1e-8,
                                      doc="exact gradient: CVODES rtol = atol")
    fd_step: float = _f("fd_step_Nm", 1.0, "positive", default=0.01,
                        doc="finite-differences: step on the control points")
    # Inferred (ours): L-BFGS-B's projected-gradient and relative-reduction tolerances
    gradient_tolerance: float = _f("gradient_tolerance", 1.0, "positive", default=1e-6,
                                   doc="exact gradient: L-BFGS-B gtol")
    objective_tolerance: float = _f("objective_tolerance", 1.0, "positive", default=1e-10,
                                    doc="exact gradient: L-BFGS-B ftol")
    rtol: float = _f("rtol", 1.0, "positive", default=1e-3, doc="RK45 relative tolerance")   # §IV-C: 0.001
    atol: float = _f("atol", 1.0, "positive", default=1e-3, doc="RK45 absolute tolerance")   # §IV-C: 0.001
    max_time: float = _f("max_time_s", 1.0, "positive", default=1.0, doc="simulated time per trial")
    # Inferred budgets (ours): simulations per local optimisation, and RK45 rhs evaluations per
    # simulation (past it the trial fails: the eq. (31) stop makes RK45 crawl). Simulations: a quick
    # default, not fmincon's 3000 (PAPER_SIMULATIONS_PER_START, which at 1.3 s each is 65 min per start):
    # 8 starts x 100 x 1.3 s / 2 cores = 520 s, about ten minutes (see starts); the last evaluation may
    # overrun it by up to 32 runs (an exact gradient's central differences: 8 x 132 x 1.3 / 2 = 690 s)
    max_simulations_per_start: int = _f("max_simulations_per_start", check="positive_int", default=100,
                                        doc="simulations per local optimisation")
    max_rhs_per_simulation: int = _f("max_rhs_per_simulation", check="positive_int", default=4000,
                                     doc="RK45 rhs evaluations per simulation")
    # Inferred: a trial counts as a jump only if the toe clears the ground by this at the apex
    min_toe_clearance: float = _f("min_toe_clearance_mm", 1e-3, "nonnegative", default=10.0e-3,
                                  doc="a trial is a jump only if the toe clears the ground by this")
    # §IV-C: slip is detected while f_z >= 5 N
    slip_force_min: float = _f("slip_force_min_N", 1.0, "nonnegative", default=5.0,
                               doc="slip (|f_x| > mu f_z) is detected while f_z >= this")
    # §IV-C: "the maximum and minimum values of the control points were set as 80 % of the stalling
    # torque of the motor": null takes that rule, torque_margin x gamma x K_T e / R (with the inferred
    # supply voltage e); the spline may exceed the flat top tau_M,max and is saturated there
    point_bound: float | None = _f("control_point_bound_Nm", 1.0, "positive", default=None,
                                   doc="|p| bound of the control points at the joint (null: 80 % of stall, §IV-C)")
    # Inferred (ours; the paper's shooting lets the stops of eq. (31) act): 0 leaves the joint ranges to
    # the stops, as the paper; > 0 adds this x integral of the squared excursion beyond the jump's
    # ranges (the joint range less problem.joint_limit_margin_deg) to eq. (46), so the shooting solves
    # the collocation's class
    range_penalty: float = _f("joint_range_penalty_per_rad2_s", 1.0, "nonnegative", default=0.0,
                              doc="weight of the squared excursions beyond the jump's ranges, integrated (0: stops)")
    # how `jumpopt baseline` solves the class: the paper's single shooting, or collocation (ours)
    method: str = _f("method", default="shooting", doc="shooting or collocation")
    # B-spline collocation: the spline saturated at the motor's envelope like the shooting's actuator
    # (true), or the spline itself held within it (false: a smaller class). Inferred (ours): the
    # saturation is smoothed (log-sum-exp) by this width, so IPOPT sees a smooth row
    saturate: bool = _f("collocation_saturation", default=True,
                        doc="collocation: the spline saturated at the envelope, as the shooting's actuator")
    saturation_width: float = _f("saturation_smoothing_Nm", 1.0, "positive", default=0.005,
                                 doc="collocation: width of the smoothed saturation")


@dataclass(frozen=True, kw_only=True)
class Statics:
    """The static posture analysis of §III."""
    knee_step: float = _f("knee_step_deg", DEG, "positive", default=1.0 * DEG,
                          doc="knee step of the posture sweep")                  # §III-B: 1 deg steps


@dataclass(frozen=True, kw_only=True)
class Controller:
    """The tracking controller of eq. (26), Fig. 7: planned torque + joint PD, sampled with a zero-order hold."""
    sample_time: float = _f("sample_time_ms", 1e-3, "positive", default=2e-3,
                            doc="control period (§IV-D: 2 ms)")
    # inferred: the paper states no delay, and none is the default (the joint state read at the tick);
    # an encoder read and a bus write would cost up to one period (2 ms): set it here to see what it does
    delay: float = _f("measurement_delay_ms", 1e-3, "nonnegative", default=0.0,
                      doc="the measured joint state is this old")
    # inferred (the paper gives no gains): Kp = I w^2, Kd = 2 zeta I w per joint, I the joint's
    # smallest inertia of the two phases at the initial posture (stable in both); 25 Hz keeps
    # w T = 0.31 at the 2 ms period, well inside the sampled loop's stability
    bandwidth: float = _f("bandwidth_Hz", 1.0, "positive", default=25.0,
                          doc="closed-loop bandwidth the default gains are designed for")
    damping_ratio: float = _f("damping_ratio", 1.0, "positive", default=1.0, doc="zeta of the default gains")
    hip_kp: float | None = _f("hip_kp_Nm_per_rad", 1.0, "nonnegative", default=None,
                              doc="hip Kp (null: designed from the bandwidth)")
    hip_kd: float | None = _f("hip_kd_Nm_s_per_rad", 1.0, "nonnegative", default=None, doc="hip Kd (null: designed)")
    knee_kp: float | None = _f("knee_kp_Nm_per_rad", 1.0, "nonnegative", default=None,
                               doc="knee Kp (null: designed from the bandwidth)")
    knee_kd: float | None = _f("knee_kd_Nm_s_per_rad", 1.0, "nonnegative", default=None, doc="knee Kd (null: designed)")
    # the paper's controller is time-indexed (no contact sensor); switching at the plan's takeoff also
    # reverses the knee in time: a contact switch comes up to a period late, into the knee's stop
    phase_source: str = _f("phase_source", default="plan",
                           doc="contact (the plan of the phase the robot is in) or plan (switch at the plan's takeoff)")
    # a hop series (problem.task: hop) in flight: the hip's PD on the thigh's angle to the vertical (phi + theta1,
    # the leg's placement for the next touchdown, as Raibert's hoppers place the foot) or on its angle to the body
    # (theta1, eq. 26 as it stands, which leaves the body's free rotation in flight to place the leg); what each
    # does to the orbit and to a series: docs/hop-tracking.md
    hop_leg_angle: str = _f("hop_leg_angle", default="world",
                            doc="world (in a hop's flight the hip tracks the thigh's angle to the vertical) or body "
                                "(its angle to the body, eq. 26)")
    # §IV-C: the plan keeps 20 % of the torque for the feedback; the command saturates at the full envelope
    torque_margin: float = _f("torque_margin", 1.0, "fraction", default=1.0,
                              doc="share of the peak torque the command may use")


@dataclass(frozen=True, kw_only=True)
class Mismatch:
    """How the real robot differs from the model: each trial draws every factor uniformly in its band
    (all *inferred*: the paper measured none of them; roughly CAD-against-scale and datasheet spreads)."""
    mass_percent: float = _f("mass_percent", 1.0, "nonnegative", default=10.0, doc="each link's mass, +-")
    inertia_percent: float = _f("inertia_percent", 1.0, "nonnegative", default=10.0, doc="each link's inertia, +-")
    cog_offset: float = _f("cog_offset_mm", 1e-3, "nonnegative", default=2e-3, doc="each link's CoG x_g, z_g, +-")
    spring_stiffness_percent: float = _f("spring_stiffness_percent", 1.0, "nonnegative", default=10.0,
                                         doc="spring constant, +-")
    spring_pretension_percent: float = _f("spring_pretension_percent", 1.0, "nonnegative", default=10.0,
                                          doc="pretension, +-")
    friction_min_fraction: float = _f("friction_min_fraction", 1.0, "fraction", default=0.8,
                                      doc="mu drawn in [this, 1] x the model's")
    torque_constant_percent: float = _f("torque_constant_percent", 1.0, "nonnegative", default=5.0,
                                        doc="K_T (torque per commanded torque), +-")
    supply_voltage_percent: float = _f("supply_voltage_percent", 1.0, "nonnegative", default=5.0,
                                       doc="e of eq. (40), +-")
    posture: float = _f("posture_deg", DEG, "nonnegative", default=1.0 * DEG, doc="initial hip and knee angle, +-")
    # §IV-D names both for its lower experimental heights; neither is measured there
    guide_friction_max: float = _f("guide_friction_max_N", 1.0, "nonnegative", default=2.0,
                                   doc="Coulomb friction of the linear guide, drawn in [0, this]")
    guide_viscous_max: float = _f("guide_viscous_max_N_s_per_m", 1.0, "nonnegative", default=1.0,
                                  doc="viscous friction of the guide, drawn in [0, this]")
    wiring_mass_max: float = _f("wiring_mass_max_g", 1e-3, "nonnegative", default=50e-3,
                                doc="the wiring's weight, carried by the body, drawn in [0, this]")


@dataclass(frozen=True, kw_only=True)
class Tracking:
    """``jumpopt track``: the plan executed by the controller of eq. (26) on a simulated robot."""
    controller: Controller = _f("controller", factory=Controller)
    mismatch: Mismatch = _f("mismatch", factory=Mismatch)
    trials: int = _f("trials", check="starts", default=100, doc="mismatched trials")
    hops: int = _f("hops", check="positive_int", default=10,
                   doc="hops of a tracked series of a periodic hop (problem.task: hop), from its apex")
    # inferred: far beyond a late takeoff's few ms, short beside the simulated time a robot resting on the ground
    # would take to end its series
    hop_max_stance_factor: float = _f("hop_max_stance_factor", 1.0, "positive", default=2.0,
                                      doc="a tracked hop's stance longer than this times the plan's fails the series "
                                          "(stuck: no takeoff)")
    seed: int = _f("seed", check="nonnegative", default=0, doc="seed of the mismatch draws")
    workers: int = _f("workers", check="positive_int", default=2, doc="parallel processes")
    rtol: float = _f("rtol", 1.0, "positive", default=1e-7, doc="integrator tolerance (relative)")
    atol: float = _f("atol", 1.0, "positive", default=1e-9, doc="integrator tolerance (absolute)")
    # the nominal tracked jump against the plan (the targets for a robot)
    max_height_error_percent: float = _f("max_height_error_percent", 1.0, "positive", default=1.0,
                                         doc="nominal: CoG apex against the plan's")
    max_apex_inclination_error_deg: float = _f("max_apex_inclination_error_deg", 1.0, "positive", default=2.0,
                                               doc="nominal: beta at the apex against the plan's")
    max_toe_clearance_error_percent: float = _f("max_toe_clearance_error_percent", 1.0, "positive", default=3.0,
                                                doc="nominal: toe clearance at the apex against the plan's")
    # the tracked landing (jump_and_land): its impulse against the plan's, per the touchdown momentum, as
    # verification's
    max_impulse_error_percent: float = _f("max_impulse_error_percent", 1.0, "positive", default=2.0,
                                          doc="landing: the tracked touchdown impulse against the plan's, per the "
                                              "touchdown momentum")
    max_stop_energy: float = _f("max_stop_energy_mJ", 1e-3, "nonnegative", default=1e-3,
                                   doc="nominal: energy the joint stops absorb")
    # a trial fails on: slip, a fall, an early liftoff, a stop impact (inferred thresholds)
    early_liftoff: float = _f("early_liftoff_ms", 1e-3, "positive", default=10e-3,
                              doc="a takeoff this much before the plan's is an early liftoff")
    # inferred: ~1 % of the actuators' positive work (~7 J), a hit the stops' rubber absorbs for real
    stop_impact_energy: float = _f("stop_impact_energy_mJ", 1e-3, "nonnegative", default=50e-3,
                                   doc="a trial whose stops absorb more has a stop impact")
    min_toe_clearance: float = _f("min_toe_clearance_mm", 1e-3, "nonnegative", default=10e-3,
                                  doc="a trial whose toe clears less at the apex has fallen")
    # 0: a trial succeeds whatever its height (issue 28 §3: a success rate always comes with its height)
    min_height_fraction: float = _f("min_height_fraction", 1.0, "unit_interval", default=0.0,
                                    doc="a trial whose CoG rise (apex less the plan's initial CoG height) is "
                                        "below this share of the plan's is short (a failure)")


@dataclass(frozen=True, kw_only=True)
class Mujoco:
    """``jumpopt mujoco``: the tracked jump in an independent engine, and where the two models must agree."""
    # the flight checks gate the stiff-contact run (stiff_contact_timeconst_ms: near the rigid ground the plan
    # assumes); the default soft contact's numbers are reported beside them, not judged
    # the target: MuJoCo's tracked apex within 5 % of the plan's
    max_height_error_percent: float = _f("max_height_error_percent", 1.0, "positive", default=5.0,
                                         doc="stiff contact: MuJoCo's tracked CoG apex against the plan's (the "
                                             "issue's target)")
    # the robot's flight target of verification / tracking.max_apex_inclination_error_deg (2 deg): a stiff ground
    # is the plan's rigid one, so the jump in MuJoCo is held to what a robot's jump must meet
    max_apex_inclination_error_deg: float = _f("max_apex_inclination_error_deg", 1.0, "positive", default=2.0,
                                               doc="stiff contact: beta at the apex against the plan's (the robot's "
                                                   "flight target, as verification's and tracking's 2 deg)")
    # the robot's flight target of verification / tracking.max_stop_energy_mJ (1 mJ): the plan keeps the joints
    # inside their ranges less problem.joint_limit_margin_deg, and MuJoCo's limits act only past a range, so a
    # tracked jump puts nothing there; more than 1 mJ means it left the ranges the plan was solved for
    max_joint_limit_energy: float = _f("max_joint_limit_energy_mJ", 1e-3, "nonnegative", default=1e-3,
                                       doc="stiff contact: energy into MuJoCo's joint limits (they act only past "
                                           "the ranges the plan keeps clear; 1 mJ: the robot's flight target for "
                                           "the stops, as verification's and tracking's)")
    # two exact rigid-body computations of the same geometry: round-off only
    max_mass_matrix_rel_error: float = _f("max_mass_matrix_rel_error", 1.0, "positive", default=1e-6,
                                          doc="mass matrix and gravity forces, MuJoCo against ours")
    max_holding_torque_error_Nm: float = _f("max_holding_torque_error_Nm", 1.0, "positive", default=1e-4,
                                            doc="holding torques of the initial posture, MuJoCo against ours")
    # None: MuJoCo's own default (0.02 s), a soft contact, reported beside the stiff variant the checks gate on
    contact_timeconst: float | None = _f("contact_timeconst_ms", 1e-3, "positive", default=None,
                                         doc="solref time constant of contact and joint limits (null: MuJoCo's); "
                                             "reported, not judged")
    stiff_contact_timeconst: float = _f("stiff_contact_timeconst_ms", 1e-3, "positive", default=1e-3,
                                        doc="the stiff-contact variant (contact and joint limits) the checks gate on")
    # the landing's gates on the stiff contact (inferred, ours): the toe's travel along the ground after the
    # touchdown (the plan's toe is pinned; MuJoCo's stiff contact creeps ~0.1 mm, a slip is millimetres and more)
    max_landing_toe_slip: float = _f("max_landing_toe_slip_mm", 1e-3, "positive", default=5e-3,
                                     doc="stiff contact: the toe's travel along the ground after touchdown")
    # the plan's landing sinks the CoG ~0.1 m; the stiff contact sinks the toe ~1 mm, the tracking error is a few mm
    max_lowest_cog_error: float = _f("max_lowest_cog_error_mm", 1e-3, "positive", default=5e-3,
                                     doc="stiff contact: the landing's lowest CoG against the plan's")


@dataclass(frozen=True, kw_only=True)
class Design:
    """What ``jumpopt design`` frees, and the limits a builder's spring and cable set (issue 15).

    The limits hold in every jump of this config (solve, design, sweep) once set; none by default."""
    free: dict = _f("free", factory=dict,
                    doc="quantities the co-design frees: config key (e.g. robot.spring.stiffness_N_per_mm) -> "
                        "[lower, upper] in the key's unit")
    max_spring_extension: float | None = _f("max_spring_extension_mm", 1e-3, "positive", default=None,
                                            doc="the spring's stroke: extension dl of eq. (1) at most this")
    max_spring_force: float | None = _f("max_spring_force_N", 1.0, "positive", default=None,
                                        doc="the spring's (and cable's) load: f_s of eq. (2) at most this")
    max_cable_slack: float | None = _f("max_cable_slack_mm", 1e-3, "positive", default=None,
                                       doc="how far the cable may go slack (-dl) before it leaves its pulleys")

    @property
    def has_limits(self) -> bool:
        return any(v is not None for v in (self.max_spring_extension, self.max_spring_force, self.max_cable_slack))


@dataclass(frozen=True, kw_only=True)
class Config:
    name: str = _f("name", doc="the model's name (compare matches the paper's figures by Model A / Model B)")
    robot: RobotParams = _f("robot")
    initial_posture: Posture = _f("initial_posture")
    problem: Problem = _f("problem", factory=Problem)
    solver: Solver = _f("solver", factory=Solver)
    verification: Verification = _f("verification", factory=Verification)
    baseline: Baseline = _f("baseline", factory=Baseline)
    statics: Statics = _f("statics", factory=Statics)
    tracking: Tracking = _f("tracking", factory=Tracking)
    mujoco: Mujoco = _f("mujoco", factory=Mujoco)
    design: Design = _f("design", factory=Design)
    landing: Landing = _f("landing", factory=Landing)
    hop: Hop = _f("hop", factory=Hop)
    source: str = field(default="", metadata={"internal": True})


OBJECTIVES = ("paper", "height")
TASKS = ("jump", "jump_and_land", "hop")
HOP_OBJECTIVES = ("positive_work", "heat", "electrical")
LANDING_OBJECTIVES = ("height", "peak_force", "impulse", "force_rate", "negative_work")
GUESSES = ("shallow", "medium", "deep")


# --------------------------------------------------------------------------------------------------
# building typed objects
# --------------------------------------------------------------------------------------------------

def _type_name(tp) -> str:
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false",
            dict: "a mapping", list: "a list"}.get(tp, str(tp))


def unwrap_optional(tp):
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0], True
    return tp, False


def _build(cls, data: Any, path: str, src: str):
    def fail(key_path: str, value: Any, expected: str):
        raise ConfigError(f"{src}: {key_path or '<top level>'} = {short(value)}: expected {expected}")

    if not isinstance(data, dict):
        fail(path, data, "a mapping")
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if not f.metadata.get("internal")]
    known = {f.metadata["key"]: f for f in fields}
    for key in data:
        if key not in known:
            kp = f"{path}.{short(key) if not isinstance(key, str) else key[:MAX_VALUE_CHARS]}".lstrip(".")
            if kp in RENAMED:
                fail(kp, data[key], RENAMED[kp])
            fail(kp, data[key], f"one of the known keys ({', '.join(sorted(known))}); unknown key")
    kwargs = {}
    for f in fields:
        key = f.metadata["key"]
        kp = f"{path}.{key}".lstrip(".")
        tp, optional = unwrap_optional(hints[f.name])
        if key not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                fail(kp, "<missing>", f"{_type_name(tp)} (required key)")
            continue
        value = data[key]
        if value is None:
            if optional:
                kwargs[f.name] = None
                continue
            fail(kp, value, _type_name(tp))
        if dataclasses.is_dataclass(tp):
            kwargs[f.name] = _build(tp, value, kp, src)
            continue
        kwargs[f.name] = _scalar(tp, f, value, kp, fail)
    return cls(**kwargs)


def _scalar(tp, f, value: Any, kp: str, fail) -> Any:
    """A YAML value of the field ``f`` (type ``tp``) checked, in SI: its type, a finite number, the field's
    check, then finite (and within the check) again after the unit scale: 1e307 N/mm is finite, but
    1e310 N/m, its SI value, is not. ``fail(key_path, value, expected)`` raises."""
    check = f.metadata.get("check")
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(kp, value, "a finite number")
        try:
            value = float(value)
        except OverflowError:                 # an integer beyond a float's range
            fail(kp, value, "a finite number")
        if not math.isfinite(value):
            fail(kp, value, "a finite number")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail(kp, value, "an integer")
    elif tp in (bool, str, dict, list) and not isinstance(value, tp):
        fail(kp, value, _type_name(tp))
    ok, expected = CHECKS[check] if check is not None else (lambda v: True, "")
    if not ok(value):
        fail(kp, value, expected)
    if tp is not float:
        return value
    scale = f.metadata.get("scale", 1.0)
    si = value * scale
    if not math.isfinite(si):
        fail(kp, value, f"a number finite in SI (x {scale:g} overflows)")
    if not ok(si):
        fail(kp, value, f"{expected} in SI too (x {scale:g} gives {si:g})")
    return si


def _finite(v) -> bool:
    """math.isfinite, False for an integer beyond a float's range (where it raises)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


@functools.cache
def key_field(key: str):
    """(field, type) of the scalar at the dotted YAML key ``key`` (e.g. ``robot.spring.stiffness_N_per_mm``),
    None where the schema has no such scalar key."""
    cls, parts = Config, key.split(".")
    for i, part in enumerate(parts):
        hints = typing.get_type_hints(cls)
        f = next((f for f in dataclasses.fields(cls) if f.metadata.get("key") == part), None)
        if f is None or f.metadata.get("internal"):
            return None
        tp, _ = unwrap_optional(hints[f.name])
        if i == len(parts) - 1:
            return None if dataclasses.is_dataclass(tp) else (f, tp)
        if not dataclasses.is_dataclass(tp):
            return None
        cls = tp
    return None


def check_value(key: str, value: Any, where: str = "") -> Any:
    """``value`` (in the key's unit) checked as a loaded file's value at the dotted YAML key ``key`` is (its
    type, finite, the key's check, finite in SI; a float with an integer value passes for an integer key);
    returns it in SI. One-line :class:`ConfigError` otherwise, prefixed by ``where``."""
    found = key_field(key)
    if found is None:
        raise ConfigError(f"{where}{key} = {short(value)}: expected a config key that holds a number")
    f, tp = found

    def fail(kp, v, expected):
        raise ConfigError(f"{where}{kp} = {short(v)}: expected {expected}")
    if tp is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    return _scalar(tp, f, value, key, fail)


def _validate(cfg: Config, src: str) -> None:
    def fail(kp, value, expected):
        raise ConfigError(f"{src}: {kp} = {short(value)}: expected {expected}")

    for name in ("hip", "knee"):
        j = getattr(cfg.robot.joints, name)
        if j.min >= j.max:
            fail(f"robot.joints.{name}.min_deg", round(j.min / DEG, 6),
                 f"a value below robot.joints.{name}.max_deg ({round(j.max / DEG, 6)})")
    for name in ("thigh", "shin", "rl", "foot"):
        if getattr(cfg.robot.links, name).length is None:
            fail(f"robot.links.{name}.length_mm", None, "a number > 0 (required for this link)")
    foot = cfg.robot.links.foot
    if cfg.robot.parallel_link_offset >= min(cfg.robot.links.thigh.length, foot.length):
        fail("robot.parallel_link_offset_mm", cfg.robot.parallel_link_offset * 1e3,
             "a value below the thigh and foot lengths")
    p = cfg.problem
    joints = cfg.robot.joints
    post = cfg.initial_posture
    for key, name, value in (("hip_deg", "hip", post.hip), ("knee_deg", "knee", post.knee)):
        j = getattr(joints, name)
        lo, hi = j.min + p.joint_limit_margin, j.max - p.joint_limit_margin
        if not lo <= value <= hi:
            fail(f"initial_posture.{key}", round(value / DEG, 6),
                 f"an angle within the {name}'s range less problem.joint_limit_margin_deg "
                 f"({round(lo / DEG, 3)} ... {round(hi / DEG, 3)} deg)")
    for j in ("hip", "knee"):
        jj = getattr(joints, j)
        if 2 * p.joint_limit_margin >= jj.max - jj.min:
            fail("problem.joint_limit_margin_deg", round(p.joint_limit_margin / DEG, 6),
                 f"a margin below half the {j}'s range ({round((jj.max - jj.min) / DEG / 2, 3)} deg)")
    if abs(cfg.initial_posture.body_angle) >= math.pi / 2:
        fail("initial_posture.body_angle_deg", round(cfg.initial_posture.body_angle / DEG, 6),
             "an angle strictly between -90 and 90 deg")
    if p.body_angle_min is not None and p.body_angle_max is not None and p.body_angle_min >= p.body_angle_max:
        fail("problem.body_angle_min_deg", round(p.body_angle_min / DEG, 6),
             f"a value below problem.body_angle_max_deg ({round(p.body_angle_max / DEG, 6)})")
    for key, bound, ok in (("body_angle_min_deg", p.body_angle_min, lambda b: b <= cfg.initial_posture.body_angle),
                           ("body_angle_max_deg", p.body_angle_max, lambda b: b >= cfg.initial_posture.body_angle)):
        if bound is not None and not ok(bound):
            fail(f"problem.{key}", round(bound / DEG, 6), "a bound that admits initial_posture.body_angle_deg")
    if p.scheme not in SCHEME_NAMES:
        fail("problem.scheme", p.scheme, "one of trapezoidal, hermite-simpson, radau-1 ... radau-6")
    if p.objective.kind not in OBJECTIVES:
        fail("problem.objective.kind", p.objective.kind, f"one of {', '.join(OBJECTIVES)}")
    if p.task not in TASKS:
        fail("problem.task", p.task, f"one of {', '.join(TASKS)}")
    ctl = cfg.tracking.controller
    if ctl.phase_source not in ("contact", "plan"):
        fail("tracking.controller.phase_source", ctl.phase_source, "contact or plan")
    if ctl.hop_leg_angle not in ("world", "body"):
        fail("tracking.controller.hop_leg_angle", ctl.hop_leg_angle, "world or body")
    hp = cfg.hop
    if hp.objective not in HOP_OBJECTIVES:
        fail("hop.objective", hp.objective, f"one of {', '.join(HOP_OBJECTIVES)}")
    if p.task == "hop" and not p.linear_controls:
        # measured: free inner controls let the energy objectives feed on the discretisation (node/midpoint
        # alternation), the period's energy audit then off by 4 % (0.06 % with linear controls)
        fail("problem.linear_controls", False, "true for problem.task = hop (an energy objective exploits free "
                                               "inner controls)")
    if p.task == "hop" and hp.apex_height is None:
        fail("hop.apex_height_mm", None, "a height in mm (problem.task = hop repeats an apex)")
    if hp.stance_duration_min >= hp.stance_duration_max:
        fail("hop.stance_duration_min_s", hp.stance_duration_min, "a value below hop.stance_duration_max_s")
    la = cfg.landing
    if la.objective not in LANDING_OBJECTIVES:
        fail("landing.objective", la.objective, f"one of {', '.join(LANDING_OBJECTIVES)}")
    if la.objective != "height" and la.apex_height_min is None:
        fail("landing.apex_height_min_mm", None, f"a height in mm (landing.objective = {la.objective} lands a "
                                                 "given jump)")
    if la.min_duration >= la.max_duration:
        fail("landing.min_duration_s", la.min_duration, "a value below landing.max_duration_s")
    for g in p.guesses:
        if g not in GUESSES:
            fail("problem.guesses", g, f"a list drawn from {', '.join(GUESSES)}")
    if not p.guesses or len(set(p.guesses)) != len(p.guesses):
        fail("problem.guesses", p.guesses, f"at least one guess, each of {', '.join(GUESSES)} at most once")
    if p.stance_duration_min >= p.stance_duration_max:
        fail("problem.stance_duration_min_s", p.stance_duration_min, "a value below stance_duration_max_s")
    if p.flight_duration_min >= p.flight_duration_max:
        fail("problem.flight_duration_min_s", p.flight_duration_min, "a value below flight_duration_max_s")
    b = cfg.baseline
    if b.last_index <= b.degree:
        fail("baseline.last_index", b.last_index, f"N > n (degree {b.degree}): the knots of eq. (38) divide by N - n")
    if b.fixed_start < 1:
        fail("baseline.fixed_start_points", b.fixed_start, "at least 1 (p_0 is the holding torque)")
    if b.fixed_start + b.fixed_end > b.last_index:
        fail("baseline.fixed_end_points", b.fixed_end,
             f"fixed_start_points + fixed_end_points < N + 1 = {b.last_index + 1}")
    if b.gradient not in ("exact", "finite-differences"):
        fail("baseline.gradient", b.gradient, "exact or finite-differences")
    if b.method not in ("shooting", "collocation"):
        fail("baseline.method", b.method, "shooting or collocation")
    if b.end_value not in ("zero", "holding"):
        fail("baseline.fixed_end_value", b.end_value, "zero or holding")
    free_bounds(cfg, src)
    if cfg.solver.name not in SOLVERS:
        fail("solver.name", cfg.solver.name, " or ".join(SOLVERS))
    if cfg.solver.name != "ipopt" and cfg.problem.task != "jump":
        # the touchdown event links phases through a parameter of an invariant; the hop's period couples the last
        # stage to the first: neither has the stage-wise form FATROP needs
        fail("solver.name", cfg.solver.name, f"ipopt for problem.task = {cfg.problem.task}")
    for key in ("ipopt", "warm_start_ipopt"):
        try:
            check_ipopt_options(getattr(cfg.solver, key))
        except IpoptOptionError as exc:
            raise ConfigError(f"{src}: solver.{key}.{exc.key} = {short(exc.value)}: expected {exc.expected}") from None
    if cfg.solver.name == "fatrop":
        for key in ("fatrop", "warm_start_fatrop"):
            try:
                check_fatrop_options(getattr(cfg.solver, key))
            except IpoptOptionError as exc:
                raise ConfigError(f"{src}: solver.{key}.{exc.key} = {short(exc.value)}: "
                                  f"expected {exc.expected}") from None


# --------------------------------------------------------------------------------------------------
# reading files
# --------------------------------------------------------------------------------------------------

def _deep_merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with what a person writing a config expects: YAML 1.2 floats (``1e-6``
    is a number, not a string), an error on a duplicate key, and no anchors or aliases (a config is
    plain data; aliases are how hostile YAML explodes in size)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+][0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def _mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            dup = key in seen
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, f"unhashable key {short(key)}",
                                                    key_node.start_mark) from None
        if dup:
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {short(key)}", key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


def _no_alias(self):
    raise yaml.composer.ComposerError(None, None, "anchors and aliases are not supported in a config",
                                      self.peek_event().start_mark)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def _compose_node(self, parent, index):
    if self.check_event(yaml.events.AliasEvent):
        _no_alias(self)
    event = self.peek_event()
    if getattr(event, "anchor", None) is not None:
        raise yaml.composer.ComposerError(None, None, "anchors and aliases are not supported in a config",
                                          event.start_mark)
    return yaml.SafeLoader.compose_node(self, parent, index)


_Loader.compose_node = _compose_node


def parse_yaml(text: str, where: str) -> Any:
    """YAML text as data with :class:`_Loader`; a :class:`ConfigError` naming line and column."""
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - _Loader is a SafeLoader
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{where}: <yaml syntax> at {at}: expected valid YAML ({problem[:120]})") from None
    except ValueError as exc:            # an integer of more digits than Python converts (sys.int_info)
        why = str(exc).split(";")[0][:90]
        raise ConfigError(f"{where}: <yaml value>: expected numbers Python can read ({why})") from None


def short_path(path: str | Path, limit: int = 80) -> str:
    """``path`` as text, a long one cut in the middle (its start and its file name stay readable), so
    that a message naming it stays one short line."""
    s = str(path)
    if len(s) <= limit:
        return s
    head = (limit - 3) // 2
    return f"{s[:head]}...{s[len(s) - (limit - 3 - head):]}"


def _resolve(path: Path, where: str) -> Path:
    """``path`` absolute, its links followed; a one-line :class:`ConfigError` saying why it cannot be read."""
    if "\x00" in str(path):
        raise ConfigError(f"{where}: expected a path without a NUL byte (cannot read it)")
    try:
        return path.resolve()
    except RuntimeError:                      # a symlink loop (Python < 3.13)
        raise ConfigError(f"{where}: expected a readable YAML file (cannot read it: a symlink loop)") from None
    except OSError as exc:
        raise ConfigError(f"{where}: expected a readable YAML file (cannot read it: {exc.strerror or exc})") from None


def _read_yaml(path: Path, chain: tuple = ()) -> dict:
    if path in chain:
        raise ConfigError(f"{short_path(chain[-1])}: extends = {short_path(path)!r}: expected no cycle of extends "
                          f"({' -> '.join(p.name for p in chain + (path,))})")
    where = f"{short_path(chain[-1])}: extends = {short_path(path)!r}" if chain else f"{short_path(path)}: <file>"
    try:                                      # not found, or not readable at all (a loop, a name too long)
        st = path.stat()
    except OSError as exc:
        if exc.errno in (errno.ENOENT, errno.ENOTDIR):
            raise ConfigError(f"{where}: expected an existing YAML file (not found)") from None
        raise ConfigError(f"{where}: expected a readable YAML file (cannot read it: {exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{where}: expected an existing YAML file (not a regular file)")
    try:
        if path.stat().st_size > MAX_CONFIG_BYTES:
            raise ConfigError(f"{where}: expected a config of at most {MAX_CONFIG_BYTES} bytes "
                              f"(this one has {path.stat().st_size})")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{where}: expected a UTF-8 text file (byte {exc.start} is not UTF-8)") from None
    except OSError as exc:
        raise ConfigError(f"{where}: expected a readable file ({exc.strerror})") from None
    data = parse_yaml(text, short_path(path))
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{short_path(path)}: <top level> = {type(data).__name__}: expected a mapping")
    parent = data.pop("extends", None)
    if parent is not None:
        if not isinstance(parent, str):
            raise ConfigError(f"{short_path(path)}: extends = {short(parent)}: expected a path string")
        base = _read_yaml(_resolve(path.parent / parent, f"{short_path(path)}: extends = {short_path(parent)!r}"),
                          chain + (path,))
        data = _deep_merge(base, data)
    return data


def load_config_dict(data: dict, source: str = "<dict>") -> Config:
    """Validate an already-merged mapping (same keys as a YAML file) into a :class:`Config`."""
    cfg = _build(Config, data, "", source)
    _validate(cfg, source)
    return dataclasses.replace(cfg, source=source)


def load_config(path: str | Path) -> Config:
    """Read, merge (``extends``) and validate a YAML config into SI-valued typed objects."""
    p = _resolve(Path(path), f"{short_path(path)}: <file>")
    raw = _read_yaml(p)
    return load_config_dict(raw, str(path))


def to_yaml_dict(obj: Any) -> Any:
    """The resolved config in the YAML's own keys and units (inverse of :func:`_build`)."""
    if dataclasses.is_dataclass(obj):
        out = {}
        for f in dataclasses.fields(obj):
            if f.metadata.get("internal"):
                continue
            v = getattr(obj, f.name)
            scale = f.metadata.get("scale", 1.0)
            if isinstance(v, float):
                v = float(round(v / scale, 12))
            out[f.metadata["key"]] = to_yaml_dict(v)
        return out
    if isinstance(obj, (list, tuple)):
        return [to_yaml_dict(v) for v in obj]
    if isinstance(obj, dict):
        return {k: to_yaml_dict(v) for k, v in obj.items()}
    return obj


def dump_config(cfg: Config) -> str:
    return yaml.safe_dump(to_yaml_dict(cfg), sort_keys=False)


def with_key(cfg: Config, key: str, value: float, name: str | None = None) -> Config:
    """``cfg`` with the number at the dotted YAML key ``key`` (in that key's unit, e.g.
    ``robot.spring.stiffness_N_per_mm``) set to ``value``, validated as a loaded file is."""
    data = to_yaml_dict(cfg)
    node, parts = data, key.split(".")
    for i, part in enumerate(parts):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError(f"{key} = {short(value)}: expected a config key ({'.'.join(parts[:i + 1])} "
                              "does not exist)")
        if i < len(parts) - 1:
            node = node[part]
    old = node[parts[-1]]
    if isinstance(old, bool) or not isinstance(old, (int, float)):
        raise ConfigError(f"{key} = {short(value)}: expected a key that holds a number (it holds {short(old)})")
    node[parts[-1]] = int(value) if isinstance(old, int) and float(value).is_integer() else float(value)
    if name is not None:
        data["name"] = name
    return load_config_dict(data, cfg.source or "<sweep>")


def free_bounds(cfg: Config, src: str = "") -> dict:
    """``design.free`` checked and converted: name -> (lb, ub) [SI]. Each key a design quantity's
    config key, each value [lower, upper] in the key's unit, lower <= upper, the config's own value
    inside (the nominal design is a feasible point of the co-design)."""
    where = f"{src}: " if src else ""
    out = {}
    for key, value in cfg.design.free.items():
        kp = f"design.free.{key}"
        q = BY_KEY.get(key)
        if q is None:
            raise ConfigError(f"{where}{kp}: expected a design quantity's key, one of {', '.join(BY_KEY)}")
        if q.field_path[1] == "spring" and cfg.robot.spring is None:
            raise ConfigError(f"{where}{kp}: expected a config with a spring (robot.spring is absent)")
        ok = (isinstance(value, list) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and _finite(v) for v in value))
        if not ok or value[0] > value[1]:
            raise ConfigError(f"{where}{kp} = {short(value)}: expected [lower, upper], two numbers, lower <= upper")
        field_, _ = key_field(key)

        def own(kp_, v, expected, key=key):
            raise ConfigError(f"{where}{kp_} = {short(v)}: expected {expected} (as {key} itself)")
        for j, v in enumerate(value):             # each bound within the key's own range, finite in SI
            _scalar(float, field_, v, f"{kp}[{j}]", own)
        nom = functools.reduce(getattr, q.field_path, cfg) / q.to_si
        if not value[0] - 1e-12 <= nom <= value[1] + 1e-12:
            raise ConfigError(f"{where}{kp} = {short(value)}: expected bounds that hold the config's own {key} "
                              f"({nom:g}), so the nominal design is feasible")
        if q.name == "gear_ratio" and value[0] <= 0:
            raise ConfigError(f"{where}{kp} = {short(value)}: expected a lower bound > 0")
        out[q.name] = (value[0] * q.to_si, value[1] * q.to_si)
    return out

