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
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .collocation.transcription import SCHEME_NAMES

DEG = math.pi / 180.0


class ConfigError(ValueError):
    """A config file cannot be used; the message is one line naming file, key, value, expectation."""


# --------------------------------------------------------------------------------------------------
# field helpers
# --------------------------------------------------------------------------------------------------

def _f(key: str, scale: float = 1.0, check: str | None = None, default: Any = dataclasses.MISSING,
       factory: Any = dataclasses.MISSING, doc: str = ""):
    """A dataclass field read from YAML key ``key`` and multiplied by ``scale`` to reach SI.

    ``check``: ``positive`` (> 0), ``nonnegative`` (>= 0), ``fraction`` (0 < x <= 1) or None.
    """
    md = {"key": key, "scale": scale, "check": check, "doc": doc}
    if factory is not dataclasses.MISSING:
        return field(default_factory=factory, metadata=md)
    return field(default=default, metadata=md)


_CHECKS = {
    "positive": (lambda v: v > 0, "a number > 0"),
    "nonnegative": (lambda v: v >= 0, "a number >= 0"),
    "fraction": (lambda v: 0 < v <= 1, "a number in (0, 1]"),
    "positive_int": (lambda v: v >= 1, "an integer >= 1"),
}


# --------------------------------------------------------------------------------------------------
# robot
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Link:
    """One rigid link of Table 1. CoG offset (x_g, z_g) is relative to the proximal joint, eq. (8)-(9)."""
    mass: float = _f("mass_g", 1e-3, "positive")
    inertia: float = _f("inertia_kg_m2", 1.0, "positive")
    cog_x: float = _f("cog_x_mm", 1e-3)
    cog_z: float = _f("cog_z_mm", 1e-3)
    length: float | None = _f("length_mm", 1e-3, "positive", default=None)


@dataclass(frozen=True, kw_only=True)
class Links:
    body: Link = _f("body")
    thigh: Link = _f("thigh")
    shin: Link = _f("shin")
    rl: Link = _f("rl")
    foot: Link = _f("foot")


@dataclass(frozen=True, kw_only=True)
class Joint:
    """Range of motion (paper §II-C) and joint-stop coefficients of eq. (31), Table 2."""
    min: float = _f("min_deg", DEG)
    max: float = _f("max_deg", DEG)
    stop_kp: float = _f("stop_kp_Nm_per_rad_pow_1_2", 1.0, "nonnegative")
    stop_kd: float = _f("stop_kd_Nm_s_per_rad", 1.0, "nonnegative")


@dataclass(frozen=True, kw_only=True)
class Joints:
    hip: Joint = _f("hip")
    knee: Joint = _f("knee")


@dataclass(frozen=True, kw_only=True)
class Spring:
    """The bi-articular tension spring, eqs (1)-(3)."""
    stiffness: float = _f("stiffness_N_per_mm", 1e3, "nonnegative")
    pretension: float = _f("pretension_N", 1.0, "nonnegative")
    hip_pulley_radius: float = _f("hip_pulley_radius_mm", 1e-3, "nonnegative")
    knee_pulley_radius: float = _f("knee_pulley_radius_mm", 1e-3, "nonnegative")
    hip_natural_angle: float = _f("hip_natural_angle_deg", DEG)
    knee_natural_angle: float = _f("knee_natural_angle_deg", DEG)
    smoothing_width: float = _f("smoothing_width_mm", 1e-3, "nonnegative", default=0.2e-3,
                                doc="width of the smooth max that makes the slack/taut switch C1")


@dataclass(frozen=True, kw_only=True)
class Motor:
    """Motor + gear, eqs (19), (39)-(41). Torques at the motor shaft; the gear multiplies by ratio."""
    resistance: float = _f("resistance_ohm", 1.0, "positive")
    torque_constant: float = _f("torque_constant_Nm_per_A", 1.0, "positive")
    back_emf_constant: float = _f("back_emf_constant_V_s_per_rad", 1.0, "positive")
    peak_torque: float = _f("peak_torque_Nm", 1.0, "positive")
    supply_voltage: float = _f("supply_voltage_V", 1.0, "positive")
    gear_ratio: float = _f("gear_ratio", 1.0, "positive")
    torque_margin: float = _f("torque_margin", 1.0, "fraction")

    @property
    def max_motor_torque(self) -> float:
        """tau_M,max of eq. (40): the peak torque times the margin (paper §IV-C: 80 %)."""
        return self.torque_margin * self.peak_torque

    @property
    def max_joint_torque(self) -> float:
        return self.gear_ratio * self.max_motor_torque


@dataclass(frozen=True, kw_only=True)
class RobotParams:
    links: Links = _f("links")
    parallel_link_offset: float = _f("parallel_link_offset_mm", 1e-3, "nonnegative")
    joints: Joints = _f("joints")
    spring: Spring | None = _f("spring", default=None)
    motor: Motor = _f("motor")
    friction_coefficient: float = _f("friction_coefficient", 1.0, "positive")
    gravity: float = _f("gravity_m_per_s2", 1.0, "positive")


@dataclass(frozen=True, kw_only=True)
class Posture:
    """A posture in stance with the toe on the ground (z = 0) and the hip on the guide (x = 0)."""
    body_angle: float = _f("body_angle_deg", DEG)
    hip: float = _f("hip_deg", DEG)
    knee: float = _f("knee_deg", DEG)


# --------------------------------------------------------------------------------------------------
# problem, solver, baseline, statics
# --------------------------------------------------------------------------------------------------

@dataclass(frozen=True, kw_only=True)
class Objective:
    """Eq. (46): F = w_height * (1 - h_max)/1 m + w_inclination * beta^2 / 90deg^2."""
    kind: str = _f("kind", default="paper")           # "paper" (eq. 46) or "height"
    height_weight: float = _f("height_weight", 1.0, "nonnegative", default=0.8)            # eq. (46) w1
    inclination_weight: float = _f("inclination_weight", 1.0, "nonnegative", default=0.2)  # eq. (46) w2


@dataclass(frozen=True, kw_only=True)
class Problem:
    stance_intervals: int = _f("stance_intervals", check="positive_int", default=60)
    flight_intervals: int = _f("flight_intervals", check="positive_int", default=30)
    scheme: str = _f("scheme", default="hermite-simpson")
    # Hermite-Simpson midpoint controls on the line between the node controls (piecewise-linear)
    linear_controls: bool = _f("linear_controls", default=False)
    # weight of the cost w * h * |u_mid - (u_k + u_k+1)/2|^2 per interval (damps midpoint ringing)
    midpoint_control_weight: float = _f("midpoint_control_weight_per_Nm2_s", 1.0, "nonnegative", default=0.0)
    # geometric meshes: the last interval this many times as long as the first (1 = uniform); the
    # ratio, not the per-interval growth, so a finer mesh keeps the same grading
    stance_mesh_ratio: float = _f("stance_mesh_ratio", 1.0, "positive", default=1.0)
    flight_mesh_ratio: float = _f("flight_mesh_ratio", 1.0, "positive", default=1.0)
    stance_duration_min: float = _f("stance_duration_min_s", 1.0, "positive", default=0.05)
    stance_duration_max: float = _f("stance_duration_max_s", 1.0, "positive", default=0.6)
    flight_duration_min: float = _f("flight_duration_min_s", 1.0, "positive", default=0.02)
    flight_duration_max: float = _f("flight_duration_max_s", 1.0, "positive", default=0.6)
    body_angle_min: float | None = _f("body_angle_min_deg", DEG, default=None)
    body_angle_max: float | None = _f("body_angle_max_deg", DEG, default=None)
    torque_regularization: float = _f("torque_regularization_per_Nm2_s", 1.0, "nonnegative", default=1e-4)
    flight_torque_regularization: float = _f("flight_torque_regularization_per_Nm2_s", 1.0, "nonnegative",
                                             default=1e-3)
    min_normal_force: float = _f("min_normal_force_N", 1.0, "nonnegative", default=1.0)
    # the optimiser's joint ranges stop this far inside the mechanical stops (eq. 31 acts at the stops)
    joint_limit_margin: float = _f("joint_limit_margin_deg", DEG, "nonnegative", default=0.0)
    # the joint ranges also on the state interpolant between the points (Bernstein control points)
    joint_ranges_between_points: bool = _f("joint_ranges_between_points", default=False)
    # the optimiser's cone is |f_x| <= friction_safety_factor * mu * f_z (1 = the measured mu)
    friction_safety_factor: float = _f("friction_safety_factor", 1.0, "fraction", default=1.0)
    guesses: list = _f("guesses", factory=lambda: ["shallow", "medium", "deep"])
    objective: Objective = _f("objective", factory=Objective)


@dataclass(frozen=True, kw_only=True)
class Solver:
    ipopt: dict = _f("ipopt", factory=dict)
    # IPOPT options added when the solve starts from an earlier solution (warm start, --refine)
    warm_start_ipopt: dict = _f("warm_start_ipopt", factory=dict)
    expand: bool = _f("expand", default=True)
    # compile the NLP's functions with a C compiler, cached by NLP (implies the MX transcription)
    codegen: bool = _f("codegen", default=False)
    codegen_cache_dir: str | None = _f("codegen_cache_dir", default=None)


@dataclass(frozen=True, kw_only=True)
class Baseline:
    """The paper's B-spline single shooting, eqs (35)-(38)."""
    degree: int = _f("degree", check="positive_int", default=3)                 # §IV-C: n = 3
    last_index: int = _f("last_index", check="positive_int", default=13)        # §IV-C: N = 13
    control_time: float = _f("control_time_s", 1.0, "positive", default=0.6)    # §IV-C: T_control
    fixed_start: int = _f("fixed_start_points", check="nonnegative", default=3)
    fixed_end: int = _f("fixed_end_points", check="nonnegative", default=3)
    end_value: str = _f("fixed_end_value", default="zero")      # "zero" or "holding"
    starts: int = _f("starts", check="positive_int", default=64)
    workers: int = _f("workers", check="positive_int", default=2)
    seed: int = _f("seed", default=0)
    max_iterations: int = _f("max_iterations", check="positive_int", default=30)
    rtol: float = _f("rtol", 1.0, "positive", default=1e-3)     # §IV-C: ode45 relative error 0.001
    atol: float = _f("atol", 1.0, "positive", default=1e-3)     # §IV-C: absolute error bound 0.001
    max_time: float = _f("max_time_s", 1.0, "positive", default=1.0)
    max_simulations_per_start: int = _f("max_simulations_per_start", check="positive_int", default=150)
    max_rhs_per_simulation: int = _f("max_rhs_per_simulation", check="positive_int", default=4000)


@dataclass(frozen=True, kw_only=True)
class Statics:
    knee_step: float = _f("knee_step_deg", DEG, "positive", default=1.0 * DEG)  # §III-B: 1 deg steps


@dataclass(frozen=True, kw_only=True)
class Config:
    name: str = _f("name")
    robot: RobotParams = _f("robot")
    initial_posture: Posture = _f("initial_posture")
    problem: Problem = _f("problem", factory=Problem)
    solver: Solver = _f("solver", factory=Solver)
    baseline: Baseline = _f("baseline", factory=Baseline)
    statics: Statics = _f("statics", factory=Statics)
    source: str = field(default="", metadata={"internal": True})


OBJECTIVES = ("paper", "height")
GUESSES = ("shallow", "medium", "deep")


# --------------------------------------------------------------------------------------------------
# building typed objects
# --------------------------------------------------------------------------------------------------

def _type_name(tp) -> str:
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false",
            dict: "a mapping", list: "a list"}.get(tp, str(tp))


def _unwrap_optional(tp):
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0], True
    return tp, False


def _build(cls, data: Any, path: str, src: str):
    def fail(key_path: str, value: Any, expected: str):
        raise ConfigError(f"{src}: {key_path or '<top level>'} = {value!r}: expected {expected}")

    if not isinstance(data, dict):
        fail(path, data, "a mapping")
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if not f.metadata.get("internal")]
    known = {f.metadata["key"]: f for f in fields}
    for key in data:
        if key not in known:
            fail(f"{path}.{key}".lstrip("."), data[key],
                 f"one of the known keys ({', '.join(sorted(known))}); unknown key")
    kwargs = {}
    for f in fields:
        key = f.metadata["key"]
        kp = f"{path}.{key}".lstrip(".")
        tp, optional = _unwrap_optional(hints[f.name])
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
        if tp is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                fail(kp, value, "a finite number")
            value = float(value)
        elif tp is int:
            if isinstance(value, bool) or not isinstance(value, int):
                fail(kp, value, "an integer")
        elif tp in (bool, str, dict, list) and not isinstance(value, tp):
            fail(kp, value, _type_name(tp))
        check = f.metadata.get("check")
        if check is not None:
            ok, expected = _CHECKS[check]
            if not ok(value):
                fail(kp, value, expected)
        scale = f.metadata.get("scale", 1.0)
        kwargs[f.name] = value * scale if tp is float else value
    return cls(**kwargs)


def _validate(cfg: Config, src: str) -> None:
    def fail(kp, value, expected):
        raise ConfigError(f"{src}: {kp} = {value!r}: expected {expected}")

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
    if p.scheme not in SCHEME_NAMES:
        fail("problem.scheme", p.scheme, "one of trapezoidal, hermite-simpson, radau-1 ... radau-6")
    if p.objective.kind not in OBJECTIVES:
        fail("problem.objective.kind", p.objective.kind, f"one of {', '.join(OBJECTIVES)}")
    for g in p.guesses:
        if g not in GUESSES:
            fail("problem.guesses", g, f"a list drawn from {', '.join(GUESSES)}")
    if not p.guesses:
        fail("problem.guesses", [], "at least one guess")
    if p.stance_duration_min >= p.stance_duration_max:
        fail("problem.stance_duration_min_s", p.stance_duration_min, "a value below stance_duration_max_s")
    if p.flight_duration_min >= p.flight_duration_max:
        fail("problem.flight_duration_min_s", p.flight_duration_min, "a value below flight_duration_max_s")
    b = cfg.baseline
    if b.last_index < b.degree:
        fail("baseline.last_index", b.last_index, f"N >= n (degree {b.degree})")
    if b.fixed_start < 1:
        fail("baseline.fixed_start_points", b.fixed_start, "at least 1 (p_0 is the holding torque)")
    if b.fixed_start + b.fixed_end > b.last_index:
        fail("baseline.fixed_end_points", b.fixed_end,
             f"fixed_start_points + fixed_end_points < N + 1 = {b.last_index + 1}")
    if b.end_value not in ("zero", "holding"):
        fail("baseline.fixed_end_value", b.end_value, "zero or holding")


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


def _read_yaml(path: Path, chain: tuple = ()) -> dict:
    if path in chain:
        raise ConfigError(f"{chain[0]}: extends = {str(path)!r}: expected no cycle of extends")
    if not path.is_file():
        where = f"{chain[-1]}: extends = {str(path)!r}" if chain else f"{path}: <file>"
        raise ConfigError(f"{where}: expected an existing YAML file (not found)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}: <yaml syntax> at {where}: expected valid YAML ({problem})") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: <top level> = {type(data).__name__}: expected a mapping")
    parent = data.pop("extends", None)
    if parent is not None:
        if not isinstance(parent, str):
            raise ConfigError(f"{path}: extends = {parent!r}: expected a path string")
        base = _read_yaml((path.parent / parent).resolve(), chain + (path,))
        data = _deep_merge(base, data)
    return data


def load_config_dict(data: dict, source: str = "<dict>") -> Config:
    """Validate an already-merged mapping (same keys as a YAML file) into a :class:`Config`."""
    cfg = _build(Config, data, "", source)
    _validate(cfg, source)
    return dataclasses.replace(cfg, source=source)


def load_config(path: str | Path) -> Config:
    """Read, merge (``extends``) and validate a YAML config into SI-valued typed objects."""
    p = Path(path).resolve()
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
