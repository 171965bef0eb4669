"""The leg in MuJoCo (:mod:`jumpopt.sim.mujoco_scene`): agreement with the project's model, and the planned
jump executed there by the tracking controller of eq. (26).

* :class:`MujocoLeg` compiles the generated MJCF and maps states between the project's coordinates
  ``q = [x_G, z_G, phi, theta1, theta2]`` and MuJoCo's ``[x_hip?, z_hip, phi, hip, knee, foot, rl]``;
* :func:`agreement` compares the mass matrix and gravity forces at given postures (mapped by the
  Jacobian of MuJoCo's coordinates with respect to the project's), the spring's generalised force and
  the static holding torques;
* :func:`track_in_mujoco` runs :class:`jumpopt.sim.controller.TrackingController` on MuJoCo's physics: every
  2 ms the controller reads the joints, its command is held and saturated by the motor's full envelope
  at each physics step (0.1 ms, RK4), the pretension is applied, and the run ends at the CoG's apex after
  the toe has left the ground. Contact, friction and joint limits are MuJoCo's own (soft constraints);
* :func:`land_in_mujoco` runs a whole planned motion (``problem.task: jump_and_land``) on through the flight's
  descent to MuJoCo's own touchdown (the first toe contact after the flight), then eq. (26) on the plan's landing
  from the next tick (:class:`LandingCommand`) to the plan's rest and :data:`SETTLE_TIME` on: the touchdown, the
  ground impulse over :data:`IMPACT_WINDOW` (normal and tangential) with the momentum identity on MuJoCo's data, the
  peak ground force, the lowest CoG, bounce, slip and the final joint rates, beside the plan's
  (:func:`landing_figures`, :func:`plan_landing_figures`). The jump's path (:func:`track_in_mujoco`) is unchanged:
  the two share one loop, which runs the same steps until the apex.

``mujoco`` is an optional dependency (``pip install -e '.[mujoco]'``); importing this module without it
raises :class:`MujocoMissing` with the install line.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from jumpopt.config.schema import Config
from jumpopt.robot.layout import JOINTS, F, Q, X
from jumpopt.robot.model import Robot, robot_of
from jumpopt.robot.motor import saturate
from jumpopt.sim.mujoco_scene import TIMESTEP, mjcf, pretension_force

LIFTOFF_HEIGHT = 1e-3     #: [m] the toe this far above the ground has taken off (inferred: >> contact sinking)


class MujocoMissing(ImportError):
    """The ``mujoco`` package is not installed."""


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise MujocoMissing("the mujoco package is not installed: python -m pip install -e '.[mujoco]'") from None
    return mujoco


class MujocoLeg:
    """One compiled MuJoCo model of the leg and its coordinate maps."""

    def __init__(self, params, guide: bool = True, solref_timeconst: float | None = None):
        mj = _mujoco()
        self.mj = mj
        self.params = params
        self.guide = guide
        self.xml = mjcf(params, guide=guide, solref_timeconst=solref_timeconst)
        self.model = mj.MjModel.from_xml_string(self.xml)
        self.data = mj.MjData(self.model)
        self.robot = robot_of(params, spring_width=0.0)
        names = ([] if guide else ["x"]) + ["z", "phi", "hip", "knee", "foot", "rl"]
        self.qadr = {n: int(self.model.joint(n).qposadr[0]) for n in names}
        self.vadr = {n: int(self.model.joint(n).dofadr[0]) for n in names}
        self.names = names
        self.body_id = self.model.body("body").id
        self.toe_geom = self.model.geom("toe").id
        self.ground_geom = self.model.geom("ground").id
        # d(MuJoCo coordinates)/d(q): the hip's position is the CoG's minus the CoG's offset from the hip
        q = ca.SX.sym("q", len(Q))
        hip = self.robot.f_positions(q)[0]
        rows = {"x": hip[0], "z": hip[1], "phi": q[Q["phi"]], "hip": q[Q["theta1"]], "knee": q[Q["theta2"]],
                "foot": q[Q["theta2"]], "rl": q[Q["theta2"]]}
        mq = ca.vertcat(*[rows[n] for n in names])
        self._map = ca.Function("to_mujoco", [q], [mq, ca.jacobian(mq, q)])

    # -- states ---------------------------------------------------------------------------------
    def set_state(self, q, dq=None) -> None:
        """Put the project's state (q, dq) into MuJoCo's qpos/qvel (and compute the derived quantities)."""
        mq, T = self._map(np.asarray(q, float))
        mq, T = np.array(mq).ravel(), np.array(T)
        v = T @ (np.zeros(len(Q)) if dq is None else np.asarray(dq, float))
        self.data.qpos[:] = 0
        self.data.qvel[:] = 0
        for i, n in enumerate(self.names):
            self.data.qpos[self.qadr[n]] = mq[i]
            self.data.qvel[self.vadr[n]] = v[i]
        self.mj.mj_forward(self.model, self.data)

    def jacobian(self, q) -> np.ndarray:
        """d(MuJoCo's qpos, in ``names`` order)/d(q)."""
        return np.array(self._map(np.asarray(q, float))[1])

    def joints(self) -> tuple[np.ndarray, np.ndarray]:
        """(hip, knee) angles and rates now."""
        d = self.data
        return (np.array([d.qpos[self.qadr["hip"]], d.qpos[self.qadr["knee"]]]),
                np.array([d.qvel[self.vadr["hip"]], d.qvel[self.vadr["knee"]]]))

    def project_q(self) -> np.ndarray:
        """The project's q of MuJoCo's state now (the CoG from MuJoCo's subtree centre of mass)."""
        d = self.data
        com = d.subtree_com[self.body_id]
        q = np.zeros(len(Q))
        q[Q["x_G"]], q[Q["z_G"]] = com[0], com[2]
        q[Q["phi"]] = d.qpos[self.qadr["phi"]]
        q[Q["theta1"]], q[Q["theta2"]] = self.joints()[0]
        return q

    def toe_contact(self) -> tuple[bool, np.ndarray]:
        """(in contact, the ground's force on the toe as [f_x, f_z, f_guide] (:data:`jumpopt.robot.layout.F`;
        f_guide is not measured here: 0))."""
        mj, d = self.mj, self.data
        f6 = np.zeros(6)
        total = np.zeros(3)
        touching = False
        for i in range(d.ncon):
            c = d.contact[i]
            if {c.geom1, c.geom2} == {self.toe_geom, self.ground_geom}:
                mj.mj_contactForce(self.model, d, i, f6)
                frame = np.array(c.frame).reshape(3, 3)        # rows: normal, tangent 1, tangent 2
                world = frame.T @ f6[:3]
                sign = 1.0 if c.geom2 == self.toe_geom else -1.0     # force on geom2 by convention
                total += sign * world
                touching = True
        out = np.zeros(len(F))
        out[F["f_x"]], out[F["f_z"]] = total[0], total[2]
        return touching, out

    # -- dynamics for the agreement checks --------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """MuJoCo's mass matrix mapped to the project's coordinates, T^T M T."""
        self.set_state(q)
        M = np.zeros((self.model.nv, self.model.nv))
        self.mj.mj_fullM(self.model, self.data, M)
        idx = [self.vadr[n] for n in self.names]
        T = self.jacobian(q)
        return T.T @ M[np.ix_(idx, idx)] @ T

    def gravity(self, q) -> np.ndarray:
        """MuJoCo's gravity forces (qfrc_bias at rest) mapped to the project's coordinates, T^T g."""
        self.set_state(q)
        idx = [self.vadr[n] for n in self.names]
        return self.jacobian(q).T @ self.data.qfrc_bias[idx]

    def spring_force(self, q) -> np.ndarray:
        """The spring's generalised force on (hip, knee): MuJoCo's tendon (passive) plus the pretension."""
        self.set_state(q)
        p = self.data.qfrc_passive
        pre = pretension_force(self.params, q[Q["theta1"]], q[Q["theta2"]])
        return np.array([p[self.vadr["hip"]] + pre[0], p[self.vadr["knee"]] + pre[1]])


def agreement(cfg: Config, postures) -> dict:
    """The project's model against MuJoCo's (x free, for the full mass matrix) at ``postures`` (list of
    q): largest relative differences of the mass matrix and of the gravity forces, the largest spring
    force difference [Nm], and the holding torques of the initial posture from each."""
    springless = dataclasses.replace(cfg.robot, spring=None)
    leg = MujocoLeg(springless, guide=False)
    ours = Robot(springless, spring_width=0.0)
    dM = dG = 0.0
    for q in postures:
        M_ours, M_mj = ours.mass_matrix(q), leg.mass_matrix(q)
        dM = max(dM, float(np.abs(M_mj - M_ours).max() / np.abs(M_ours).max()))
        G_ours, G_mj = np.array(ours.f_gravity(q)).ravel(), leg.gravity(q)
        dG = max(dG, float(np.abs(G_mj - G_ours).max() / np.abs(G_ours).max()))
    out = {"mass_matrix_rel_error": dM, "gravity_rel_error": dG, "postures": len(postures)}
    robot = robot_of(cfg.robot, spring_width=0.0)
    q0 = robot.initial_q(cfg.initial_posture)
    if cfg.robot.spring is not None:
        full = MujocoLeg(cfg.robot, guide=False)
        dS = 0.0
        for q in postures:
            ours_s = -np.array(robot.f_spring_gradient(q)).ravel()[Q.joints]
            dS = max(dS, float(np.abs(full.spring_force(q) - ours_s).max()))
        out["spring_force_error_Nm"] = dS
        spring_q0 = full.spring_force(q0)
    else:
        spring_q0 = np.zeros(len(JOINTS))
    # holding torques from MuJoCo's forces: G - Q_spring = B tau + E^T f at rest (E: the stance constraints)
    G = leg.gravity(q0)
    G[Q.joints] -= spring_q0
    E = robot.constraint_jacobian(q0, "stance")
    sol = np.linalg.solve(np.column_stack([robot.B, E.T]), G)
    out["holding_torques_mujoco_Nm"] = sol[: len(JOINTS)].tolist()
    out["holding_torques_project_Nm"] = robot.holding_torques(q0)[0].tolist()
    return out


@dataclasses.dataclass
class MujocoRun:
    t: np.ndarray
    q: np.ndarray              # (n, 5) the project's coordinates (CoG from MuJoCo's subtree CoM)
    tau: np.ndarray            # (n, 2) the delivered joint torques
    contact: np.ndarray        # (n,) toe on the ground
    force: np.ndarray          # (n, 3) ground force on the toe, columns of jumpopt.robot.layout.F
    events: dict
    summary: dict
    toe_x: np.ndarray | None = None        # (n,) the toe's x (a landing run only)
    toe_z: np.ndarray | None = None        # (n,) the toe's height (a landing run only)
    cog_vz: np.ndarray | None = None       # (n,) the CoG's dz_G, MuJoCo's subtree velocity (a landing run only)


def track_in_mujoco(cfg: Config, ref, gains, t_max: float | None = None,
                    solref_timeconst: float | None = None) -> MujocoRun:
    """The plan (``ref``, a :class:`jumpopt.sim.controller.Reference`) tracked by eq. (26) in MuJoCo; see the
    module's docstring. ``summary``: apex height, beta and toe clearance, takeoff time, the toe's
    slide in stance, the stance friction ratio, the joint-limit activations and the energy they
    absorbed, the lowest toe sinking."""
    from jumpopt.sim.controller import TrackingController
    ctrl = TrackingController(ref, gains, cfg.tracking.controller.phase_source)
    return _run(cfg, ctrl, float(ref.t[-1]) if t_max is None else t_max, solref_timeconst)


def _run(cfg: Config, ctrl, t_max: float, solref_timeconst: float | None, landing=None) -> MujocoRun:
    """The loop of :func:`track_in_mujoco` (``landing`` None: it ends at the apex) and of :func:`land_in_mujoco`
    (``landing`` a :class:`LandingCommand`: on past the apex to the toe's first contact after the flight, eq. (26)
    on the plan's landing from the next tick, until the plan's landing duration and ``landing.settle`` later)."""
    st = cfg.tracking
    leg = MujocoLeg(cfg.robot, guide=True, solref_timeconst=solref_timeconst)
    mj, m, d = leg.mj, leg.model, leg.data
    robot = leg.robot
    envelope = dataclasses.replace(cfg.robot.motor, torque_margin=st.controller.torque_margin)
    q0 = robot.initial_q(cfg.initial_posture)
    leg.set_state(q0)
    dt = st.controller.sample_time
    n_sub = max(1, int(round(dt / TIMESTEP)))
    limit = mj.mjtConstraint.mjCNSTR_LIMIT_JOINT
    ts, qs, taus, cons, forces = [], [], [], [], []
    toe_x, toe_z, cog_vz = [], [], []
    events: dict = {}
    stop_energy = 0.0
    limit_steps = 0
    toe_x0 = None
    max_slide = 0.0
    max_ratio = 0.0
    lowest_toe = 0.0
    com_prev = None
    hip, knee = leg.vadr["hip"], leg.vadr["knee"]
    mu = cfg.robot.friction_coefficient
    k = 0
    k_land = None
    apex = False
    last_contact = 0.0
    while d.time < t_max and not apex:
        th, dth = leg.joints()
        x = np.zeros(len(X))
        x[X.joints], x[X.joint_rates] = th, dth
        touching, _ = leg.toe_contact()
        if landing is not None and "touchdown" in events:
            if k_land is None:                  # the first tick that sees the touchdown starts the landing's clock
                k_land = k
                events["landing_command"] = k * dt
            cmd = landing(k - k_land, x)
        else:
            cmd = ctrl(k * dt, x, "stance" if touching and "takeoff" not in events else "flight")
        for _ in range(n_sub):
            th, dth = leg.joints()
            tau = saturate(envelope, cmd, dth)
            d.ctrl[:] = tau
            d.qfrc_applied[:] = 0
            pre = pretension_force(cfg.robot, th[0], th[1])
            d.qfrc_applied[hip], d.qfrc_applied[knee] = pre
            mj.mj_step(m, d)
            # energy into the joint limits: constraint force times constraint velocity on the limit rows
            rows = np.where(d.efc_type[: d.nefc] == limit)[0]
            if len(rows):
                limit_steps += 1
                stop_energy -= float(np.sum(d.efc_force[rows] * d.efc_vel[rows])) * TIMESTEP
            touching, f = leg.toe_contact()
            toe = d.site("toe").xpos
            lowest_toe = min(lowest_toe, float(toe[2]))
            if touching and "takeoff" not in events:
                toe_x0 = float(toe[0]) if toe_x0 is None else toe_x0
                max_slide = max(max_slide, abs(float(toe[0]) - toe_x0))
                if f[F["f_z"]] >= cfg.baseline.slip_force_min:
                    max_ratio = max(max_ratio, abs(f[F["f_x"]]) / (mu * f[F["f_z"]]))
                last_contact = float(d.time)
            elif "takeoff" not in events and toe[2] > LIFTOFF_HEIGHT:
                # off the ground for real (MuJoCo's soft contact may open and close within microns while
                # the toe force rides a small margin): the takeoff is the last instant of contact
                events["takeoff"] = last_contact
            elif landing is not None and touching and "touchdown" not in events and "takeoff" in events:
                # the first contact after the flight (the step in which MuJoCo's toe contact appears)
                events["touchdown"] = float(d.time)
                events["stop_energy_at_touchdown_J"] = stop_energy
                t_max = float(d.time) + landing.duration + landing.settle
            com = d.subtree_com[leg.body_id].copy()
            if "takeoff" in events and "apex" not in events and com_prev is not None and com[2] < com_prev[2]:
                events["apex"] = float(d.time) - TIMESTEP
                apex = landing is None
            com_prev = com
            ts.append(float(d.time))
            qs.append(leg.project_q())
            taus.append(tau.copy())
            cons.append(touching)
            forces.append(f)
            if landing is not None:
                mj.mj_subtreeVel(m, d)
                toe_x.append(float(toe[0]))
                toe_z.append(float(toe[2]))
                cog_vz.append(float(d.subtree_linvel[leg.body_id][2]))
            if apex:
                break
        k += 1
    q = np.array(qs)
    if landing is None:
        i_apex = int(np.argmax(q[:, Q["z_G"]])) if "apex" in events else len(q) - 1
    else:                              # the apex of the flight, before the touchdown
        before = np.array(ts) <= events.get("touchdown", np.inf)
        i_apex = int(np.argmax(np.where(before, q[:, Q["z_G"]], -np.inf)))
    q_apex = q[i_apex]
    summary = {"status": "apex" if "apex" in events else "timeout",
               "takeoff_time_s": events.get("takeoff"), "apex_time_s": events.get("apex"),
               "apex_height_m": float(q_apex[Q["z_G"]]),
               "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_apex))),
               "apex_toe_clearance_m": float(robot.positions(q_apex)["toe"][1]),
               "stance_toe_slide_m": max_slide, "stance_max_friction_ratio": max_ratio,
               "joint_limit_active_s": limit_steps * TIMESTEP, "joint_limit_energy_J": stop_energy,
               "toe_sinking_max_m": -lowest_toe, "physics_timestep_s": TIMESTEP}
    run = MujocoRun(np.array(ts), q, np.array(taus), np.array(cons), np.array(forces), events, summary)
    if landing is not None:
        run.toe_x, run.toe_z, run.cog_vz = np.array(toe_x), np.array(toe_z), np.array(cog_vz)
        events["final_joint_rates"] = leg.joints()[1].tolist()
    return run


# -- the landing (problem.task: jump_and_land) -------------------------------------------------------------------
#: [s] how long the landing run goes on past the plan's rest (its landing's duration after MuJoCo's own touchdown;
#: inferred: a third of the plan's whole control time, enough for the joints to settle)
SETTLE_TIME = 0.2
#: [s] the impact's window: the contact force is integrated from MuJoCo's touchdown over this long (inferred: ten
#: time constants of the stiff contact, 1 ms, in which its force spike is over; short beside the landing stance,
#: ~0.19 s). The plan's impulse over the same window is its plastic impulse plus its stance force over the window.
IMPACT_WINDOW = 0.01
#: [s] contact lost after the touchdown for longer than this is a bounce (inferred: a few ms; MuJoCo's soft contact
#: opens and closes within microns for a step or two as the force rides near zero)
BOUNCE_TIME = 3e-3
#: [s] a landing run whose toe has not touched down this long after the plan's touchdown stops (inferred)
LATE_TOUCHDOWN = 0.2


class _ToTouchdown:
    """A whole motion seen as a jump whose flight ends at the touchdown (push and flight of a
    :class:`~jumpopt.sim.controller.Reference`: the flight's rows follow the plan's descent, not its apex)."""

    def __init__(self, motion):
        self.t_takeoff, self.t_end = motion.t_takeoff, motion.t_touchdown
        self.sample = motion.sample


@dataclasses.dataclass(frozen=True)
class LandingCommand:
    """Eq. (26) on the plan's landing half: its ticks on a clock started at the tick the controller first sees
    MuJoCo's touchdown (tick ``j`` follows the plan's t_touchdown + j dt), the feed-forward the plan's mean torque
    over each period (as :class:`~jumpopt.sim.controller.Reference`), past the plan's rest its rest posture held
    (rates zero); the controller's gains."""
    theta: np.ndarray          # (n, 2) the plan's landing angles at the ticks
    dtheta: np.ndarray         # (n, 2) its rates
    tau_ff: np.ndarray         # (n, 2) its period-mean torques
    kp: np.ndarray
    kd: np.ndarray
    duration: float            # the plan's landing: touchdown to rest [s]
    settle: float              # how long the run goes on past it [s]

    @classmethod
    def from_motion(cls, motion, sample_time: float, gains, settle: float = SETTLE_TIME) -> LandingCommand:
        from jumpopt.sim.controller import SUBSAMPLES
        a, b = motion.t_touchdown, motion.t_end
        t = a + np.arange(int(np.ceil((b - a + settle) / sample_time)) + 2) * sample_time
        s = motion.sample(np.clip(t, a, b), "landing")
        theta, dtheta = s["q"][:, Q.joints], s["dq"][:, Q.joints]
        dtheta[t > b] = 0.0
        sub = (np.arange(SUBSAMPLES) + 0.5) / SUBSAMPLES * sample_time
        ts = np.clip((t[:, None] + sub[None, :]).ravel(), a, b)
        tau = motion.sample(ts, "landing")["tau"].reshape(len(t), SUBSAMPLES, -1).mean(axis=1)
        return cls(theta, dtheta, tau, np.asarray(gains.kp, float), np.asarray(gains.kd, float), float(b - a),
                   float(settle))

    def __call__(self, j: int, x) -> np.ndarray:
        j = min(j, len(self.theta) - 1)
        x = np.asarray(x, float)
        return (self.tau_ff[j] + self.kp * (self.theta[j] - x[X.joints])
                + self.kd * (self.dtheta[j] - x[X.joint_rates]))


@dataclasses.dataclass(frozen=True)
class LandingPlan:
    """What a landing run takes from the plan, sampled once (the same for every contact): the push and the flight
    down to the touchdown as a :class:`~jumpopt.sim.controller.Reference`, the landing's :class:`LandingCommand`
    and the plan's landing figures (:func:`plan_landing_figures`)."""
    reference: object
    command: LandingCommand
    figures: dict
    window: float

    @classmethod
    def of(cls, cfg: Config, motion, gains, settle: float = SETTLE_TIME, window: float = IMPACT_WINDOW) -> LandingPlan:
        from jumpopt.sim.controller import Reference
        robot = robot_of(cfg.robot)
        dt = cfg.tracking.controller.sample_time
        ref = Reference.from_trajectory(_ToTouchdown(motion), dt, robot, t_max=motion.t_touchdown + LATE_TOUCHDOWN)
        return cls(ref, LandingCommand.from_motion(motion, dt, gains, settle),
                   plan_landing_figures(motion, robot, window), float(window))


def land_in_mujoco(cfg: Config, motion, gains, solref_timeconst: float | None = None,
                   settle: float = SETTLE_TIME, window: float = IMPACT_WINDOW) -> MujocoRun:
    """A whole planned motion (``motion``, a :class:`~jumpopt.jump.trajectory.MotionTrajectory`, or its
    :class:`LandingPlan`, which then sets ``settle`` and ``window``) run in MuJoCo through its landing: the push
    and the flight (down to the plan's touchdown) tracked by eq. (26) as :func:`track_in_mujoco` does, then from
    the first control tick after MuJoCo's toe touches down, eq. (26) on the plan's landing
    (:class:`LandingCommand`), until the plan's landing duration and ``settle`` after that touchdown.
    ``summary`` holds the jump's figures (its apex before the touchdown), ``summary["landing"]`` MuJoCo's
    landing (:func:`landing_figures`) and ``summary["plan_landing"]`` the plan's (:func:`plan_landing_figures`)."""
    from jumpopt.sim.controller import TrackingController
    plan = motion if isinstance(motion, LandingPlan) else LandingPlan.of(cfg, motion, gains, settle, window)
    ctrl = TrackingController(plan.reference, gains, cfg.tracking.controller.phase_source)
    run = _run(cfg, ctrl, plan.figures["touchdown_time_s"] + LATE_TOUCHDOWN, solref_timeconst, plan.command)
    run.summary["landing"] = landing_figures(run, robot_of(cfg.robot), plan.figures, plan.window)
    run.summary["plan_landing"] = plan.figures
    return run


def plan_landing_figures(motion, robot: Robot, window: float = IMPACT_WINDOW, n: int = 1200) -> dict:
    """The plan's landing in the terms :func:`landing_figures` measures MuJoCo's: its touchdown, the plastic
    impulse [L_x, L_z, L_guide] (the impact law at its touchdown state, :meth:`~jumpopt.robot.model.Robot.impact`),
    its ground impulse over ``window`` from the touchdown (that impulse plus its stance force's integral over the
    window), its stance force just after the impact, the landing's peak ground force (the impulse aside: a
    plastic impact has no peak), its lowest CoG and its rest."""
    a, b = motion.t_touchdown, motion.t_end
    before = motion.sample([a], "flight")
    _, lam, loss = robot.impact(before["q"][0], before["dq"][0])
    tw = np.linspace(a, min(a + window, b), 200)
    fw = motion.sample(tw, "landing")["f"]
    t = np.linspace(a, b, n)
    s = motion.sample(t, "landing")
    fz, z = s["f"][:, F["f_z"]], s["q"][:, Q["z_G"]]
    i_low, i_peak = int(np.argmin(z)), int(np.argmax(fz))
    return {"touchdown_time_s": float(a), "rest_time_s": float(b),
            "touchdown_cog_velocity_m_per_s": float(before["dq"][0][Q["z_G"]]),
            "impulse_N_s": lam.tolist(), "impulse_normal_N_s": float(lam[F["f_z"]]),
            "impulse_tangential_N_s": float(lam[F["f_x"]]), "impact_energy_lost_J": float(loss),
            "impact_window_s": float(window),
            "window_impulse_normal_N_s": float(lam[F["f_z"]] + np.trapezoid(fw[:, F["f_z"]], tw)),
            "window_impulse_tangential_N_s": float(lam[F["f_x"]] + np.trapezoid(fw[:, F["f_x"]], tw)),
            "post_impact_ground_force_N": float(fw[0][F["f_z"]]),
            "peak_ground_force_N": float(fz[i_peak]), "peak_ground_force_time_s": float(t[i_peak]),
            "lowest_cog_m": float(z[i_low]), "lowest_cog_time_s": float(t[i_low]),
            "rest_cog_m": float(z[-1]), "rest_joint_angles_rad": s["q"][-1][Q.joints].tolist()}


def landing_figures(run: MujocoRun, robot: Robot, plan: dict, window: float = IMPACT_WINDOW) -> dict:
    """MuJoCo's landing from a :func:`land_in_mujoco` run (SI; times on MuJoCo's clock):

    * ``touchdown_time_s``: the end of the physics step in which the toe's contact first appears after the flight;
    * over the impact window [touchdown, touchdown + ``window``] (the steps from the touchdown's on, each step's
      force times the step): ``impulse_normal_N_s`` = the integral of f_z, ``impulse_tangential_N_s`` of f_x; the
      momentum identity on MuJoCo's own data, ``momentum_change_N_s`` = m (dz_G(end) - dz_G(before the touchdown))
      against the net impulse ``impulse_normal_N_s - m g window`` (``momentum_residual``: their difference over
      the momentum change); ``impact_duration_s``: how long from the touchdown f_z stays above the plan's stance
      force just after its impact (the soft contact's spike);
    * ``peak_ground_force_N`` over the whole landing (the spike included), ``peak_ground_force_after_impact_N``
      past the window (the landing stance's, what the plan's peak compares with); ``lowest_cog_m``;
    * ``bounced``: the contact lost after the touchdown for longer than :data:`BOUNCE_TIME` in one go
      (``longest_contact_gap_s``, ``toe_rise_max_m``); ``toe_slip_m``: the toe's largest x travel from where it
      touched down (``toe_slip_final_m`` at the end); the joints' final rates and the final posture's errors
      against the plan's rest; the energy into the joint limits after the touchdown."""
    ev = run.events
    if "touchdown" not in ev:
        return {"status": "no_touchdown", "touchdown_time_s": None, "impact_window_s": window}
    h = TIMESTEP
    mg = robot.total_mass * robot.g
    i0 = int(np.searchsorted(run.t, ev["touchdown"] - 0.5 * h))          # the touchdown's step
    n_w = int(round(window / h))
    w = slice(i0, min(i0 + n_w, len(run.t)))
    fz, fx = run.force[:, F["f_z"]], run.force[:, F["f_x"]]
    jz = float(np.sum(fz[w]) * h)
    jx = float(np.sum(fx[w]) * h)
    dv = float(run.cog_vz[w.stop - 1] - run.cog_vz[i0 - 1])
    dp = robot.total_mass * dv
    net = jz - mg * (w.stop - i0) * h
    above = fz[i0:] > plan["post_impact_ground_force_N"]
    spike = int(np.argmin(above)) if not above.all() else len(above)
    after = slice(i0, None)
    gaps = _longest_run(~run.contact[after]) * h
    slip = np.abs(run.toe_x[after] - run.toe_x[i0])
    z = run.q[after, Q["z_G"]]
    i_low = int(np.argmin(z))
    i_peak = int(np.argmax(fz[after]))
    tail = fz[w.stop:]
    bounced = bool(gaps > BOUNCE_TIME)
    status = "bounced" if bounced else "landed"
    rates = np.asarray(ev["final_joint_rates"])
    return {"status": status, "touchdown_time_s": float(ev["touchdown"]),
            "touchdown_cog_velocity_m_per_s": float(run.cog_vz[i0 - 1]),
            "landing_command_time_s": ev.get("landing_command"),
            "impact_window_s": float(len(fz[w]) * h),
            "impulse_normal_N_s": jz, "impulse_tangential_N_s": jx,
            "gravity_impulse_N_s": float(mg * (w.stop - i0) * h), "net_impulse_normal_N_s": net,
            "momentum_change_N_s": dp, "momentum_residual": float((net - dp) / max(abs(dp), 1e-12)),
            "impact_duration_s": spike * h,
            "peak_ground_force_N": float(fz[after][i_peak]), "peak_ground_force_time_s": float(run.t[after][i_peak]),
            "peak_ground_force_after_impact_N": float(tail.max()) if len(tail) else None,
            "lowest_cog_m": float(z[i_low]), "lowest_cog_time_s": float(run.t[after][i_low]),
            "bounced": bounced, "longest_contact_gap_s": float(gaps),
            "toe_rise_max_m": float(max(run.toe_z[after].max(), 0.0)),
            "toe_slip_m": float(slip.max()), "toe_slip_final_m": float(slip[-1]),
            "final_joint_rates_rad_per_s": {j: float(v) for j, v in zip(JOINTS, rates)},
            "final_joint_speed_max_rad_per_s": float(np.abs(rates).max()),
            "final_cog_m": float(run.q[-1][Q["z_G"]]),
            "final_cog_error_m": float(run.q[-1][Q["z_G"]] - plan["rest_cog_m"]),
            "final_joint_error_deg": float(np.rad2deg(np.abs(run.q[-1][Q.joints]
                                                             - np.asarray(plan["rest_joint_angles_rad"])).max())),
            "joint_limit_energy_J": float(run.summary["joint_limit_energy_J"] - ev["stop_energy_at_touchdown_J"]),
            "end_time_s": float(run.t[-1])}


def _longest_run(flags) -> int:
    """The longest run of True in ``flags``."""
    best = cur = 0
    for v in np.asarray(flags, bool):
        cur = cur + 1 if v else 0
        best = max(best, cur)
    return best


# -- the hop series (problem.task: hop) ----------------------------------------------------------------------------
#: a contact change counts only after this share of the plan's stance (a takeoff) or of its flight (a touchdown) has
#: passed since the last one (inferred: MuJoCo's soft contact opens and closes within microns for a step or two as
#: the force rides near zero; half the plan's phase is far beyond that and far below a real phase)
HOP_DEBOUNCE = 0.5


def hop_in_mujoco(cfg: Config, ref, gains, hops: int, solref_timeconst: float | None = None,
                  leg_angle: str | None = None) -> dict:
    """A periodic hop's series in MuJoCo (``ref``: a :class:`jumpopt.sim.hopping.HopReference`): the robot put at the
    plan's apex state, the hop controller of :mod:`jumpopt.sim.hopping` (eq. 26 by the contact's clock, the hip in
    flight on ``leg_angle``, default ``tracking.controller.hop_leg_angle``) on MuJoCo's physics, each control period
    held over its physics steps (as :func:`track_in_mujoco`), and called at once at each contact change MuJoCo shows
    (a touchdown: the toe's first contact after :data:`HOP_DEBOUNCE` of the plan's flight; a takeoff: the toe's
    contact gone after that share of the plan's stance). Each hop's touchdown, takeoff and apex (the CoG's highest
    after the takeoff) are recorded, with the toe's slide in its stance; the run ends at the ``hops``-th apex
    (``"hopped"``), when the hip comes within the simulator's :data:`~jumpopt.sim.simulator.FALL_HEIGHT` of the ground
    (``"fell"``), when a stance outlasts
    ``tracking.hop_max_stance_factor`` times the plan's (``"stuck"``) or at the plan's ``hops`` periods and
    margins (``"timeout"``)."""
    from jumpopt.sim.hopping import HOP_MARGIN, HopController
    from jumpopt.sim.simulator import FALL_HEIGHT
    st = cfg.tracking
    leg = MujocoLeg(cfg.robot, guide=True, solref_timeconst=solref_timeconst)
    mj, m, d = leg.mj, leg.model, leg.data
    x0 = np.asarray(ref.start, float)
    leg.set_state(x0[: len(Q)], x0[len(Q):])
    ctrl = HopController(ref, gains, st.controller.hop_leg_angle if leg_angle is None else leg_angle)
    envelope = dataclasses.replace(cfg.robot.motor, torque_margin=st.controller.torque_margin)
    dt = st.controller.sample_time
    n_sub = max(1, int(round(dt / TIMESTEP)))
    p = ref.plan
    t_max = hops * (p["period_s"] + HOP_MARGIN) + HOP_MARGIN
    hip, knee, phi = leg.vadr["hip"], leg.vadr["knee"], leg.vadr["phi"]
    flight_s = p["period_s"] - p["stance_s"]

    def measured() -> np.ndarray:
        x = np.zeros(len(X))
        x[X.joints], x[X.joint_rates] = leg.joints()
        x[X["phi"]], x[X["dphi"]] = d.qpos[leg.qadr["phi"]], d.qvel[phi]
        return x

    records: list = []
    # the run starts at the apex: the flight began the plan's flight up before it (the first touchdown's debounce)
    airborne, since, last_contact, toe_x0, com_prev = True, -(p["period_s"] - p["takeoff_time_s"]), 0.0, 0.0, None
    status, step = "timeout", 0
    ts, zs, contact = [], [], []
    cmd = ctrl(0.0, measured(), "flight")
    while d.time < t_max:
        if step and step % n_sub == 0:
            cmd = ctrl(float(d.time), measured(), "flight" if airborne else "landing")
        tau = saturate(envelope, cmd, leg.joints()[1])
        d.ctrl[:] = tau
        d.qfrc_applied[:] = 0
        th = leg.joints()[0]
        d.qfrc_applied[hip], d.qfrc_applied[knee] = pretension_force(cfg.robot, th[0], th[1])
        mj.mj_step(m, d)
        step += 1
        t = float(d.time)
        touching, _ = leg.toe_contact()
        toe = d.site("toe").xpos
        if airborne and touching and t - since > HOP_DEBOUNCE * flight_s:
            airborne, since, toe_x0 = False, t, float(toe[0])
            records.append({"touchdown_s": t, "takeoff_s": None, "apex_s": None, "apex_height_m": None,
                            "toe_slide_m": 0.0})
            cmd = ctrl(t, measured(), "landing")
        elif not airborne:
            if touching:
                last_contact = t
                records[-1]["toe_slide_m"] = max(records[-1]["toe_slide_m"], abs(float(toe[0]) - toe_x0))
            elif t - since > HOP_DEBOUNCE * p["stance_s"]:
                airborne, since = True, t
                records[-1]["takeoff_s"] = last_contact
                cmd = ctrl(t, measured(), "flight")
        com = d.subtree_com[leg.body_id].copy()
        if (airborne and records and records[-1]["takeoff_s"] is not None and records[-1]["apex_s"] is None
                and com_prev is not None and com[2] < com_prev[2]):
            records[-1].update(apex_s=t - TIMESTEP, apex_height_m=float(com_prev[2]))
            if len(records) >= hops:
                status = "hopped"
                break
        com_prev = com
        if d.qpos[leg.qadr["z"]] < FALL_HEIGHT:          # MuJoCo's z: the hip's height
            status = "fell"
            break
        if not airborne and t - records[-1]["touchdown_s"] > st.hop_max_stance_factor * p["stance_s"]:
            status = "stuck"
            break
        if step % 10 == 0:
            ts.append(t), zs.append(float(com[2])), contact.append(not airborne)
    done = [r for r in records if r["apex_height_m"] is not None]
    return {"status": status, "hops_requested": hops, "hops_completed": len(done), "hops": records,
            "apex_heights_m": [r["apex_height_m"] for r in done],
            "max_toe_slide_m": max((r["toe_slide_m"] for r in records), default=None),
            "trace": {"t": ts, "cog_z": zs, "stance": contact}, "physics_timestep_s": TIMESTEP,
            "debounce": HOP_DEBOUNCE}

