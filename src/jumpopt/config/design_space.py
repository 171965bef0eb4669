"""The robot's design quantities, named once: what ``jumpopt design`` and ``jumpopt sweep`` may vary.

Each quantity has a name, the config key it lives at (with the key's unit), the factor from that
unit to SI, and a typical magnitude (the NLP's scale). The spring's six enter the model symbolically
(:attr:`jumpopt.robot.model.Robot.f_inverse_dynamics_design`); the gear ratio enters the jump's motor
constraints (:mod:`jumpopt.jump.problem`). :mod:`jumpopt.robot.design` applies them to a config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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
    DesignQuantity("hip_natural_angle", "robot.spring.hip_natural_angle_deg", math.radians(1.0), 1.0,
                   ("robot", "spring", "hip_natural_angle")),
    DesignQuantity("knee_natural_angle", "robot.spring.knee_natural_angle_deg", math.radians(1.0), 1.0,
                   ("robot", "spring", "knee_natural_angle")),
    DesignQuantity("gear_ratio", "robot.motor.gear_ratio", 1.0, 5.0, ("robot", "motor", "gear_ratio")),
)}


SPRING_DESIGN = tuple(n for n in DESIGN if n != "gear_ratio")


BY_KEY = {q.key: q for q in DESIGN.values()}

