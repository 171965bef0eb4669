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
  the toe has left the ground. Contact, friction and joint limits are MuJoCo's own (soft constraints).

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


def track_in_mujoco(cfg: Config, ref, gains, t_max: float | None = None,
                    solref_timeconst: float | None = None) -> MujocoRun:
    """The plan (``ref``, a :class:`jumpopt.sim.controller.Reference`) tracked by eq. (26) in MuJoCo; see the
    module's docstring. ``summary``: apex height, beta and toe clearance, takeoff time, the toe's
    slide in stance, the stance friction ratio, the joint-limit activations and the energy they
    absorbed, the lowest toe sinking."""
    from jumpopt.sim.controller import TrackingController
    st = cfg.tracking
    leg = MujocoLeg(cfg.robot, guide=True, solref_timeconst=solref_timeconst)
    mj, m, d = leg.mj, leg.model, leg.data
    robot = leg.robot
    envelope = dataclasses.replace(cfg.robot.motor, torque_margin=st.controller.torque_margin)
    ctrl = TrackingController(ref, gains, st.controller.phase_source)
    q0 = robot.initial_q(cfg.initial_posture)
    leg.set_state(q0)
    dt = st.controller.sample_time
    n_sub = max(1, int(round(dt / TIMESTEP)))
    t_max = float(ref.t[-1]) if t_max is None else t_max
    limit = mj.mjtConstraint.mjCNSTR_LIMIT_JOINT
    ts, qs, taus, cons, forces = [], [], [], [], []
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
    apex = False
    last_contact = 0.0
    while d.time < t_max and not apex:
        th, dth = leg.joints()
        x = np.zeros(len(X))
        x[X.joints], x[X.joint_rates] = th, dth
        touching, _ = leg.toe_contact()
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
            com = d.subtree_com[leg.body_id].copy()
            if "takeoff" in events and com_prev is not None and com[2] < com_prev[2]:
                events["apex"] = float(d.time) - TIMESTEP
                apex = True
            com_prev = com
            ts.append(float(d.time))
            qs.append(leg.project_q())
            taus.append(tau.copy())
            cons.append(touching)
            forces.append(f)
            if apex:
                break
        k += 1
    q = np.array(qs)
    i_apex = int(np.argmax(q[:, Q["z_G"]])) if "apex" in events else len(q) - 1
    q_apex = q[i_apex]
    summary = {"status": "apex" if "apex" in events else "timeout",
               "takeoff_time_s": events.get("takeoff"), "apex_time_s": events.get("apex"),
               "apex_height_m": float(q_apex[Q["z_G"]]),
               "apex_inclination_deg": float(np.rad2deg(robot.inclination(q_apex))),
               "apex_toe_clearance_m": float(robot.positions(q_apex)["toe"][1]),
               "stance_toe_slide_m": max_slide, "stance_max_friction_ratio": max_ratio,
               "joint_limit_active_s": limit_steps * TIMESTEP, "joint_limit_energy_J": stop_energy,
               "toe_sinking_max_m": -lowest_toe, "physics_timestep_s": TIMESTEP}
    return MujocoRun(np.array(ts), q, np.array(taus), np.array(cons), np.array(forces), events, summary)
