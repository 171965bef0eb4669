"""Model mismatch: a real robot drawn around the model, one seeded draw per tracking trial.

Every factor of the config's ``tracking.mismatch`` section is drawn uniformly in its band: each link's
mass, inertia and CoG offsets; the spring's stiffness and pretension; the toe's friction coefficient
(down to a fraction of the model's); the torque constant (the torque delivered per torque commanded)
and the supply voltage (the envelope of eq. 40); the initial hip and knee angles; and the two effects
§IV-D names for the paper's lower experimental heights, friction in the linear guide and the wiring's
weight (carried by the body).

Trial ``i`` of seed ``s`` draws from ``numpy.random.default_rng([s, i])``: the same trial gets the same
robot whichever worker runs it and however many there are.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from jumpopt.config.schema import Config, Mismatch, Posture, RobotParams
from jumpopt.robot.model import LINKS


@dataclass(frozen=True)
class RealRobot:
    """One draw: the robot's parameters, the guide's friction, the torque gain and the start posture."""
    params: RobotParams
    guide_friction: tuple[float, float]
    torque_gain: float
    initial_posture: Posture
    factors: dict                     # the drawn numbers, by name (a row of trials.csv)


def nominal(cfg: Config) -> RealRobot:
    """The model itself: no mismatch."""
    return RealRobot(cfg.robot, (0.0, 0.0), 1.0, cfg.initial_posture, {})


def draw(cfg: Config, mm: Mismatch, seed: int, trial: int) -> RealRobot:
    """Trial ``trial``'s robot for ``seed`` (see the module's docstring)."""
    rng = np.random.default_rng([seed, trial])
    p = cfg.robot
    fac: dict = {}

    def spread(name, percent):
        v = 1.0 + rng.uniform(-1.0, 1.0) * percent / 100.0
        fac[name] = v
        return v

    links = {}
    for n in LINKS:
        link = getattr(p.links, n)
        m = link.mass * spread(f"{n}_mass_factor", mm.mass_percent)
        inertia = link.inertia * spread(f"{n}_inertia_factor", mm.inertia_percent)
        dx, dz = rng.uniform(-1.0, 1.0, 2) * mm.cog_offset
        fac[f"{n}_cog_x_offset_m"], fac[f"{n}_cog_z_offset_m"] = float(dx), float(dz)
        links[n] = dataclasses.replace(link, mass=m, inertia=inertia, cog_x=link.cog_x + dx, cog_z=link.cog_z + dz)
    wiring = rng.uniform(0.0, mm.wiring_mass_max)
    fac["wiring_mass_kg"] = float(wiring)
    body = links["body"]            # the wiring hangs on the body: its mass joins the body's at its CoG
    links["body"] = dataclasses.replace(body, mass=body.mass + wiring)
    spring = p.spring
    if spring is not None:
        spring = dataclasses.replace(spring, stiffness=spring.stiffness * spread("spring_stiffness_factor",
                                                                                 mm.spring_stiffness_percent),
                                     pretension=spring.pretension * spread("spring_pretension_factor",
                                                                           mm.spring_pretension_percent))
    else:                           # keep the draw sequence the same with and without a spring
        rng.uniform(-1.0, 1.0, 2)
    mu = p.friction_coefficient * rng.uniform(mm.friction_min_fraction, 1.0)
    fac["friction_coefficient"] = float(mu)
    kt = spread("torque_constant_factor", mm.torque_constant_percent)
    # a current-limited drive: the peak torque scales with the torque constant too
    motor = dataclasses.replace(p.motor, torque_constant=p.motor.torque_constant * kt,
                                peak_torque=p.motor.peak_torque * kt,
                                supply_voltage=p.motor.supply_voltage * spread("supply_voltage_factor",
                                                                               mm.supply_voltage_percent))
    d_hip, d_knee = rng.uniform(-1.0, 1.0, 2) * mm.posture
    fac["hip_offset_rad"], fac["knee_offset_rad"] = float(d_hip), float(d_knee)
    post = dataclasses.replace(cfg.initial_posture, hip=cfg.initial_posture.hip + d_hip,
                               knee=cfg.initial_posture.knee + d_knee)
    guide = (float(rng.uniform(0.0, mm.guide_friction_max)), float(rng.uniform(0.0, mm.guide_viscous_max)))
    fac["guide_friction_N"], fac["guide_viscous_N_s_per_m"] = guide
    params = dataclasses.replace(p, links=dataclasses.replace(p.links, **links), spring=spring, motor=motor,
                                 friction_coefficient=mu)
    return RealRobot(params, guide, kt, post, {k: float(v) for k, v in fac.items()})
