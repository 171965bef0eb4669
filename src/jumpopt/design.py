"""The robot's design quantities, named once: what ``jumpopt design`` and ``jumpopt sweep`` may vary.

Each quantity has a name, the config key it lives at (with the key's unit), the factor from that
unit to SI, and a typical magnitude (the NLP's scale). The spring's six enter the model symbolically
(:attr:`jumpopt.model.Robot.f_inverse_dynamics_design`); the gear ratio enters the jump's motor
constraints (:mod:`jumpopt.jump`). A config is turned into another design by :func:`with_design`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .config import DEG, Config, ConfigError


@dataclass(frozen=True)
class DesignQuantity:
    name: str
    key: str          # dotted config key, its unit in its last part
    to_si: float      # config value x to_si = SI value
    scale: float      # typical SI magnitude (the NLP works with value / scale)
    field_path: tuple  # attribute path in Config


#: the spring's quantities in the order the model takes them (eqs 1-3), then the gear ratio
DESIGN = {q.name: q for q in (
    DesignQuantity("stiffness", "robot.spring.stiffness_N_per_mm", 1e3, 1e3, ("robot", "spring", "stiffness")),
    DesignQuantity("pretension", "robot.spring.pretension_N", 1.0, 1.0, ("robot", "spring", "pretension")),
    DesignQuantity("hip_pulley_radius", "robot.spring.hip_pulley_radius_mm", 1e-3, 1e-2,
                   ("robot", "spring", "hip_pulley_radius")),
    DesignQuantity("knee_pulley_radius", "robot.spring.knee_pulley_radius_mm", 1e-3, 1e-2,
                   ("robot", "spring", "knee_pulley_radius")),
    DesignQuantity("hip_natural_angle", "robot.spring.hip_natural_angle_deg", DEG, 1.0,
                   ("robot", "spring", "hip_natural_angle")),
    DesignQuantity("knee_natural_angle", "robot.spring.knee_natural_angle_deg", DEG, 1.0,
                   ("robot", "spring", "knee_natural_angle")),
    DesignQuantity("gear_ratio", "robot.motor.gear_ratio", 1.0, 5.0, ("robot", "motor", "gear_ratio")),
)}
SPRING_DESIGN = tuple(n for n in DESIGN if n != "gear_ratio")
BY_KEY = {q.key: q for q in DESIGN.values()}


def _get(obj, path):
    for a in path:
        obj = getattr(obj, a)
    return obj


def _set(obj, path, value):
    if len(path) == 1:
        return dataclasses.replace(obj, **{path[0]: value})
    return dataclasses.replace(obj, **{path[0]: _set(getattr(obj, path[0]), path[1:], value)})


def nominal(cfg: Config, names=None) -> dict:
    """The config's design values [SI] by name (``names``: a subset; default all it has)."""
    names = list(DESIGN) if names is None else list(names)
    out = {}
    for n in names:
        q = DESIGN[n]
        if q.field_path[1] == "spring" and cfg.robot.spring is None:
            raise ConfigError(f"design quantity {n!r}: the config {cfg.name!r} has no spring (robot.spring)")
        out[n] = float(_get(cfg, q.field_path))
    return out


def with_design(cfg: Config, values: dict, name: str | None = None) -> Config:
    """A copy of ``cfg`` with the design quantities ``values`` (by name, SI) set."""
    for n, v in values.items():
        if n not in DESIGN:
            raise ConfigError(f"design quantity {n!r}: expected one of {', '.join(DESIGN)}")
        cfg = _set(cfg, DESIGN[n].field_path, float(v))
    if name is not None:
        cfg = dataclasses.replace(cfg, name=name)
    return cfg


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
              and all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in value))
        if not ok or value[0] > value[1]:
            raise ConfigError(f"{where}{kp} = {value!r}: expected [lower, upper], two numbers, lower <= upper")
        nom = _get(cfg, q.field_path) / q.to_si
        if not value[0] - 1e-12 <= nom <= value[1] + 1e-12:
            raise ConfigError(f"{where}{kp} = {value!r}: expected bounds that hold the config's own {key} "
                              f"({nom:g}), so the nominal design is feasible")
        if q.name == "gear_ratio" and value[0] <= 0:
            raise ConfigError(f"{where}{kp} = {value!r}: expected a lower bound > 0")
        out[q.name] = (value[0] * q.to_si, value[1] * q.to_si)
    return out
