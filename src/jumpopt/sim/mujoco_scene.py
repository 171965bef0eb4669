"""The leg as a MuJoCo model (MJCF), generated from the config: an independent physics engine.

Bodies and joints (the x-z plane; every hinge turns about the y axis, its sign chosen so that the
angle is the paper's):

* ``body``: the hip on the vertical guide, a slide joint ``z`` (and, with ``guide=False``, a slide ``x``
  for the agreement checks) and the body's pitch ``phi``; the body's CoG per Table 1 and eq. (10);
* ``thigh`` at the hip (hinge ``hip`` = theta1), ``shin`` at the knee (hinge ``knee`` = theta2, flexion
  positive), ``foot`` at the ankle and ``rl`` on the thigh L5 above the knee: the parallel link's two
  links keep the thigh's and the shin's directions (eqs 13, 16, 17), by joint equalities
  ``foot = knee`` and ``rl = knee`` (the same kinematics as the project's model, not a loop closure);
* the toe: a sphere of radius :data:`TOE_RADIUS` centred on the model's toe, on a ground plane lowered
  by that radius (so the toe touches it at z = 0, whatever the foot's angle); their one contact is an
  explicit ``<pair>``: mu = 0.69 (eq. 42), ``condim`` 3, the elliptic (Coulomb) cone, and the friction's
  own time constant :data:`FRICTION_TIMECONST` (``solreffriction``) beside the contact's normal one;
* joint ranges as MuJoCo's own limits (soft constraints, not eq. 31's penalty);
* the thigh spring as a fixed tendon ``spring`` with length r1 (theta10 - theta1) + r2 (theta2 - theta20)
  (eq. 1) and stiffness k, slack below zero extension: a dead band ``springlength = [-1, 0]`` m. Eq. (3)'s
  pretension is a step at the slack/taut switch that a linear tendon cannot hold; it is applied as a
  generalised force every physics step (:func:`pretension_force`), exact within the step;
* motors: joint torque actuators (gear 1: the model's torques are joint torques); the torque-speed
  envelope is the controller's (:func:`jumpopt.robot.motor.saturate`). A config's rotor inertia
  (``robot.motor.rotor_inertia_kg_m2``, the landing configs') is the joints' ``armature``, gamma^2 J on the
  hip's and the knee's diagonal as the project's M has it (none without one: the jump's MJCF is unchanged).

The model knows nothing about NLPs or the plan; :mod:`jumpopt.sim.mujoco_runner` runs the tracking controller in it.
"""

from __future__ import annotations

import numpy as np

from jumpopt.config.schema import RobotParams
from jumpopt.robot.model import cog_polar, link_direction

#: [m] the toe sphere, a stand-in for the model's point toe (eq. 13; inferred). A sphere rolls as the foot turns in
#: stance, and its centre (the model's toe) moves r per radian: 0.4 mm at r = 2 mm, which moved beta at the apex by
#: 3.5 deg (the ground force's moment arm about the CoG sets the spin in flight: degrees per mm of toe travel); at
#: 0.2 mm the roll is 0.04 mm. A sphere's contact with a plane is exact at any radius.
TOE_RADIUS = 2e-4
TIMESTEP = 1e-4             #: [s] physics step (inferred: 20 steps per 2 ms control period; RK4)
#: [s] the time constant of the toe's friction rows (solreffriction; inferred: MuJoCo's floor, 2 physics steps).
#: MuJoCo imposes a contact on the acceleration J qacc without the velocity-product term dJ/dt qvel and corrects the
#: drift by the reference acceleration -b v, b = 2 / (dmax timeconst): a toe that the leg's motion accelerates along
#: the ground (dJ/dt qvel up to ~60 m/s^2 near takeoff) slides steadily at v = dJ/dt qvel / b inside the cone. At the
#: contact's own 1 ms that is 0.65 mm in stance (5 ms: 3 mm) and beta at the apex off by 5 deg; impratio, the cone,
#: noslip_iterations, solimp, the timestep and the integrator act on other terms and leave it (measured). At 0.2 ms:
#: 0.13 mm. The rigid, no-slip toe of the project's model (its toe pinned while |f_x| <= mu f_z) is the reference.
FRICTION_TIMECONST = 2 * TIMESTEP
#: MuJoCo's joint order in qpos (with the guide): slide z, pitch, hip, knee, rl, foot
JOINT_NAMES = ("z", "phi", "hip", "knee", "rl", "foot")


def _f(v: float) -> str:
    return f"{float(v):.17g}"


def mjcf(params: RobotParams, guide: bool = True, name: str = "jumpopt_leg",
         solref_timeconst: float | None = None, friction_timeconst: float | None = FRICTION_TIMECONST) -> str:
    """The MJCF text of the leg for ``params`` (SI). ``guide=False`` frees the hip's x (checks only).
    ``solref_timeconst`` [s]: the time constant of MuJoCo's soft contact (its normal) and joint limits
    (default: MuJoCo's own, 0.02 s); ``friction_timeconst`` [s]: the contact's friction rows
    (:data:`FRICTION_TIMECONST`; None: the contact's own, MuJoCo's default); the equalities of the parallel
    link are always stiff (0.5 ms)."""
    L = params.links
    L5 = params.parallel_link_offset
    mu = params.friction_coefficient

    def inertial(link, pos):
        x, z = pos
        i = max(link.inertia, 1e-12)
        return (f'<inertial pos="{_f(x)} 0 {_f(z)}" mass="{_f(link.mass)}" '
                f'diaginertia="{_f(i)} {_f(i)} {_f(i)}"/>')

    lg0, psi0 = cog_polar(L.body.cog_x, L.body.cog_z)
    body_cog = (lg0 * np.cos(psi0), lg0 * np.sin(psi0))                    # eq. (10) at phi = 0
    cog = {n: tuple(lg * link_direction(psi)) for n, (lg, psi) in
           ((n, cog_polar(getattr(L, n).cog_x, getattr(L, n).cog_z)) for n in ("thigh", "shin", "rl", "foot"))}
    j = params.joints
    ccw, cw = "0 -1 0", "0 1 0"     # a hinge about -y turns x towards z (the paper's positive angles)
    solref = "" if solref_timeconst is None else f' solref="{_f(solref_timeconst)} 1"'
    solref_limit = "" if solref_timeconst is None else f' solreflimit="{_f(solref_timeconst)} 1"'
    solref_friction = "" if friction_timeconst is None else f' solreffriction="{_f(friction_timeconst)} 1"'
    x_slide = '' if guide else '<joint name="x" type="slide" axis="1 0 0" damping="0"/>'
    toe = L.foot.length - L5
    rotor = params.motor.gear_ratio ** 2 * params.motor.rotor_inertia
    armature = f' armature="{_f(rotor)}"' if rotor > 0 else ""
    spring = ""
    if params.spring is not None:
        s = params.spring
        # eq. (1): dl = r1 (theta10 - theta1) + r2 (theta2 - theta20) = -r1 hip + r2 knee + const; the
        # tendon's length is the joint part, so the dead band's upper end is where dl = 0
        zero = s.hip_pulley_radius * s.hip_natural_angle - s.knee_pulley_radius * s.knee_natural_angle
        spring = f"""
  <tendon>
    <fixed name="spring" stiffness="{_f(s.stiffness)}" springlength="{_f(-1.0 - zero)} {_f(-zero)}">
      <joint joint="hip" coef="{_f(-s.hip_pulley_radius)}"/>
      <joint joint="knee" coef="{_f(s.knee_pulley_radius)}"/>
    </fixed>
  </tendon>"""
    return f"""<mujoco model="{name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(TIMESTEP)}" gravity="0 0 {_f(-params.gravity)}" integrator="RK4" cone="elliptic"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.3 0.4 0.8 1"{solref}/>
    <joint{solref_limit}/>
  </default>
  <worldbody>
    <geom name="ground" type="plane" pos="0 0 {_f(-TOE_RADIUS)}" size="2 2 0.1" rgba="0.8 0.8 0.8 1"/>
    <light pos="0 -1 2" dir="0 1 -1"/>
    <camera name="side" pos="0 -1.3 0.35" xyaxes="1 0 0 0 0 1"/>
    <body name="body" pos="0 0 0">
      {x_slide}
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="phi" type="hinge" axis="{ccw}"/>
      {inertial(L.body, body_cog)}
      <geom type="sphere" size="0.02"/>
      <body name="thigh">
        <joint name="hip" type="hinge" axis="{ccw}" range="{_f(j.hip.min)} {_f(j.hip.max)}"{armature}/>
        {inertial(L.thigh, cog["thigh"])}
        <geom type="capsule" fromto="0 0 0 0 0 {_f(-L.thigh.length)}" size="0.006"/>
        <body name="shin" pos="0 0 {_f(-L.thigh.length)}">
          <joint name="knee" type="hinge" axis="{cw}" range="{_f(j.knee.min)} {_f(j.knee.max)}"{armature}/>
          {inertial(L.shin, cog["shin"])}
          <geom type="capsule" fromto="0 0 0 0 0 {_f(-L.shin.length)}" size="0.005"/>
          <body name="foot" pos="0 0 {_f(-L.shin.length)}">
            <joint name="foot" type="hinge" axis="{ccw}"/>
            {inertial(L.foot, cog["foot"])}
            <geom type="capsule" fromto="0 0 0 0 0 {_f(-toe)}" size="0.004"/>
            <geom name="toe" type="sphere" pos="0 0 {_f(-toe)}" size="{_f(TOE_RADIUS)}"/>
            <site name="toe" pos="0 0 {_f(-toe)}"/>
          </body>
        </body>
        <body name="rl" pos="0 0 {_f(-(L.thigh.length - L5))}">
          <joint name="rl" type="hinge" axis="{cw}"/>
          {inertial(L.rl, cog["rl"])}
          <geom type="capsule" fromto="0 0 0 0 0 {_f(-L.rl.length)}" size="0.003"/>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <pair geom1="ground" geom2="toe" condim="3" friction="{_f(mu)} {_f(mu)} 0.005 0.0001 0.0001"
          {solref}{solref_friction}/>
  </contact>
  <equality>
    <joint joint1="foot" joint2="knee" polycoef="0 1 0 0 0" solref="0.0002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
    <joint joint1="rl" joint2="knee" polycoef="0 1 0 0 0" solref="0.0002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
  </equality>{spring}
  <actuator>
    <motor name="hip" joint="hip" gear="1"/>
    <motor name="knee" joint="knee" gear="1"/>
  </actuator>
</mujoco>
"""


def pretension_force(params: RobotParams, hip: float, knee: float) -> tuple[float, float]:
    """Eq. (3)'s pretension as generalised forces on (hip, knee) [Nm]: -f_pre d(dl)/d(theta) while the
    cable is taut (dl > 0), zero while it is slack."""
    s = params.spring
    if s is None:
        return 0.0, 0.0
    dl = s.hip_pulley_radius * (s.hip_natural_angle - hip) + s.knee_pulley_radius * (knee - s.knee_natural_angle)
    if dl <= 0:
        return 0.0, 0.0
    return s.pretension * s.hip_pulley_radius, -s.pretension * s.knee_pulley_radius
