"""The planar leg on its vertical guide, built once as CasADi SX expressions and Functions.

Generalised coordinates (paper eq. 28): ``q = [x_G, z_G, phi, theta1, theta2]`` with (x_G, z_G) the
centre of gravity of the whole model, phi the body angle, theta1 the hip and theta2 the knee angle
(knee flexion positive; the shin points along phi + theta1 - theta2). The hip rides on a vertical
guide at x = 0; the ground is z = 0.

Kinematics follow eqs (6)-(17); the kinetic and potential energies of eq. (27) are differentiated
symbolically (Euler-Lagrange) into ``M(q) ddq + H(q, dq) + G(q) = tau + E^T f`` (eq. 28). The spring's
potential U_s (eq. 3) is part of U, so its generalised force is ``-dU_s/dq``. Joint-stop torques
(eq. 31) enter as generalised forces on the joint rows.

The robot model knows nothing about NLPs: it offers named ``casadi.Function`` objects and numpy-in,
numpy-out methods.
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from jumpopt.config.design_space import SPRING_DESIGN
from jumpopt.config.schema import Posture, RobotParams
from jumpopt.robot.layout import JOINTS, PHASES, Q

GUIDE_FRICTION_SPEED = 0.01     #: [m/s] smoothing speed of the guide's Coulomb friction (inferred)
LINKS = ("body", "thigh", "shin", "rl", "foot")
POINTS = ("hip", "knee", "ankle", "toe") + tuple(f"cog_{n}" for n in LINKS) + ("cog",)


def link_direction(angle):
    """Unit vector of a link that hangs down at ``angle`` (eqs 11-17: (sin a, -cos a)); symbolic for a
    CasADi angle, a 2-vector of floats for a number."""
    if isinstance(angle, (ca.SX, ca.MX)):
        return ca.vertcat(ca.sin(angle), -ca.cos(angle))
    return np.array([np.sin(angle), -np.cos(angle)])


def range_excursion(theta, lower, upper) -> float:
    """The largest excursion [rad] of joint angles ``theta`` (samples x joints) past the ranges [``lower``,
    ``upper``] (0 inside)."""
    theta = np.atleast_2d(theta)
    return float(max(np.max(np.asarray(lower) - theta), np.max(theta - np.asarray(upper)), 0.0))


def cog_polar(cog_x: float, cog_z: float) -> tuple[float, float]:
    """(l_g, psi) of eqs (8)-(9) for a CoG offset (x_g, z_g) from the proximal joint.

    Eq. (9) takes psi = arctan(z_g / x_g), not atan2: the CoG lies on the distal side of the joint
    whatever the sign of x_g. At x_g = 0 that arctan is +-pi/2 with the sign of z_g (its limit as x_g
    -> +0), and psi = 0 when both offsets vanish.
    """
    lg = float(np.hypot(cog_x, cog_z))
    if cog_x != 0:
        return lg, float(np.arctan(cog_z / cog_x))
    return lg, float(np.sign(cog_z) * np.pi / 2)


def smooth_positive_part(x, width: float):
    """max(x, 0), exact for ``width == 0``, else the C-infinity 0.5 (x + sqrt(x^2 + width^2))."""
    if width <= 0:
        return ca.fmax(x, 0)
    return 0.5 * (x + ca.sqrt(x * x + width * width))


class Robot:
    """Symbolic model of the leg (one instance builds its functions once).

    ``spring_width``: smoothing width [m] of the cable's slack/taut switch; ``None`` takes the
    config's ``smoothing_width_mm``; ``0`` gives the paper's exact, piecewise eqs (2)-(3).
    """

    nq = 5

    def __init__(self, params: RobotParams, spring_width: float | None = None,
                 guide_friction: tuple[float, float] = (0.0, 0.0)):
        """``guide_friction``: (Coulomb [N], viscous [N s/m]) friction of the linear guide on the hip's
        vertical motion, which the paper names as one cause of its lower experimental heights (§IV-D)
        and does not model (default none). The Coulomb part is smoothed as tanh(v / 1 cm/s)."""
        self.params = params
        self.guide_friction = (float(guide_friction[0]), float(guide_friction[1]))
        p = params
        self.masses = np.array([getattr(p.links, n).mass for n in LINKS])
        self.inertias = np.array([getattr(p.links, n).inertia for n in LINKS])
        self.total_mass = float(self.masses.sum())
        self.g = p.gravity
        self.mu = p.friction_coefficient
        self.has_spring = p.spring is not None
        if spring_width is None:
            spring_width = p.spring.smoothing_width if p.spring is not None else 0.0
        self.spring_width = float(spring_width)
        self.joint_min = np.array([p.joints.hip.min, p.joints.knee.min])
        self.joint_max = np.array([p.joints.hip.max, p.joints.knee.max])
        self._build()

    # ------------------------------------------------------------------------------------------
    # symbolic construction
    # ------------------------------------------------------------------------------------------
    def _build(self) -> None:
        """The model's expressions and named Functions, step by step (each step's docstring says what)."""
        q = ca.SX.sym("q", len(Q))
        dq = ca.SX.sym("dq", len(Q))
        tau = ca.SX.sym("tau", len(JOINTS))
        self.q_sym, self.dq_sym, self.tau_sym = q, dq, tau
        rel, c_rel = self._build_kinematics(q)
        Us_design = self._build_spring(q)
        Ug = self._build_energies(q, dq)
        self._build_euler_lagrange(q, dq)
        ddq = self._build_inverse_dynamics(q, dq, Ug + Us_design)
        self._build_joint_stops(q, dq)
        self._build_constraints(q, dq)
        self._build_forward_dynamics(q, dq, tau)
        # inclination beta of eqs (43)-(45): the hip-toe line against the vertical, positive if the
        # toe is ahead of (x greater than) the hip
        d = self._pos["hip"] - self._pos["toe"]
        self._beta = ca.atan2(-d[0], d[1])
        self._build_functions(q, dq, tau, ddq, rel["toe"], c_rel)

    def _build_kinematics(self, q):
        """Positions of the points and link angles, eqs (6)-(17) (sets ``_pos``, ``_angles``); returns
        (the positions relative to the hip, the model's CoG relative to the hip)."""
        p = self.params
        L = p.links
        xG, zG, phi, th1, th2 = (q[Q[n]] for n in Q)

        def lg_psi(link):
            return cog_polar(link.cog_x, link.cog_z)

        lg0, psi0 = lg_psi(L.body)
        lg1, psi1 = lg_psi(L.thigh)
        lg2, psi2 = lg_psi(L.shin)
        lg3, psi3 = lg_psi(L.rl)
        lg4, psi4 = lg_psi(L.foot)
        L5 = p.parallel_link_offset
        a_th = phi + th1              # thigh and foot direction
        a_sh = phi + th1 - th2        # shin and RL direction
        # positions relative to the hip, eqs (10)-(17)
        rel = {"hip": ca.vertcat(0, 0)}
        rel["cog_body"] = lg0 * ca.vertcat(ca.cos(phi + psi0), ca.sin(phi + psi0))       # from (10)
        rel["knee"] = L.thigh.length * link_direction(a_th)                                           # (11)
        rel["ankle"] = rel["knee"] + L.shin.length * link_direction(a_sh)                            # (12)
        rel["toe"] = rel["ankle"] + (L.foot.length - L5) * link_direction(a_th)                      # (13)
        rel["cog_thigh"] = lg1 * link_direction(a_th + psi1)                                         # (14)
        rel["cog_shin"] = rel["knee"] + lg2 * link_direction(a_sh + psi2)                            # (15)
        rel["cog_rl"] = (L.thigh.length - L5) * link_direction(a_th) + lg3 * link_direction(a_sh + psi3)         # (16)
        rel["cog_foot"] = rel["ankle"] + lg4 * link_direction(a_th + psi4)                           # (17)
        cogs_rel = [rel[f"cog_{n}"] for n in LINKS]
        c_rel = sum(m * r for m, r in zip(self.masses, cogs_rel)) / self.total_mass      # (6)
        hip = ca.vertcat(xG, zG) - c_rel                                                 # (6)-(7)
        pos = {k: hip + v for k, v in rel.items()}
        pos["cog"] = ca.vertcat(xG, zG)
        self._pos = pos
        omega = [phi, a_th, a_sh, a_sh, a_th]      # link angles: body, thigh, shin, RL, foot
        self._angles = ca.vertcat(*omega)
        return rel, c_rel

    def _build_spring(self, q):
        """The spring, eqs (1)-(3), in its design quantities as symbols (sets ``spring_design_sym``,
        ``spring_design_nominal``, ``f_spring_design``, ``_nominal`` and the nominal ``_dl``, ``_Us``,
        ``_fs``); returns U_s at any design."""
        p = self.params
        th1, th2 = q[Q["theta1"]], q[Q["theta2"]]
        # spring, eqs (1)-(3), in its design quantities (jumpopt.config.design_space.SPRING_DESIGN) as symbols:
        # the numeric functions below take the config's values, f_*_design take them as an input
        sd = ca.SX.sym("spring_design", len(SPRING_DESIGN))
        self.spring_design_sym = sd
        if self.has_spring:
            k_s, f_pre, r1, r2, th10, th20 = (sd[i] for i in range(len(SPRING_DESIGN)))
            dl = r1 * (th10 - th1) + r2 * (th2 - th20)                                    # (1)
            dlp = smooth_positive_part(dl, self.spring_width)
            Us = 0.5 * k_s * dlp * dlp + f_pre * dlp                                      # (3)
            # f_s = dU_s/d(dl): eq. (2), with the smooth max's slope where smoothed
            w = self.spring_width
            slope = 0.5 * (1 + dl / ca.sqrt(dl * dl + w * w)) if w > 0 else ca.if_else(dl >= 0, 1, 0)
            fs = (k_s * dlp + f_pre) * slope                                              # (2)
            self.spring_design_nominal = np.array([getattr(p.spring, n) for n in SPRING_DESIGN], float)
        else:
            dl = ca.SX(0)
            Us = ca.SX(0)
            fs = ca.SX(0)
            self.spring_design_nominal = np.zeros(len(SPRING_DESIGN))
        self.f_spring_design = ca.Function("spring_design", [q, sd], [dl, fs, Us], ["q", "design"],
                                           ["extension", "force", "energy"])
        Us_design = Us
        dl, Us, fs = self._nominal(dl), self._nominal(Us), self._nominal(fs)
        self._dl, self._Us, self._fs = dl, Us, fs
        return Us_design

    def _nominal(self, e):
        """An expression of the spring's design symbols at the config's design."""
        return ca.substitute(e, self.spring_design_sym, ca.DM(self.spring_design_nominal))

    def _rotor_matrix(self):
        """The motors' rotors seen at the joints: gamma^2 J on the joints' diagonal of M (their spin relative to
        the link they sit on; the rotors' mass is part of the links'). None when the config gives no inertia,
        so that the expressions of the paper's model are unchanged."""
        m = self.params.motor
        if m.rotor_inertia <= 0:
            return None
        Mr = ca.DM.zeros(len(Q), len(Q))
        for qn in JOINTS:
            Mr[Q[qn], Q[qn]] = m.gear_ratio ** 2 * m.rotor_inertia
        return Mr

    def _build_energies(self, q, dq):
        """The kinetic and potential energies, eq. (27) (sets ``_K``, ``_U``); returns the gravity part of U."""
        pos = self._pos
        # energies, eq. (27)
        angles_dot = ca.jtimes(self._angles, q, dq)
        K = 0
        Ug = 0
        for i, n in enumerate(LINKS):
            pc = pos[f"cog_{n}"]
            v = ca.jtimes(pc, q, dq)
            K += 0.5 * self.masses[i] * ca.dot(v, v) + 0.5 * self.inertias[i] * angles_dot[i] ** 2
            Ug += self.masses[i] * self.g * pc[1]
        if self._rotor_matrix() is not None:
            K = K + 0.5 * ca.dot(dq, self._rotor_matrix() @ dq)
        U = Ug + self._Us
        self._K, self._U = K, U
        return Ug

    def _build_euler_lagrange(self, q, dq):
        """M, H and G of ``M ddq + H + G = Q`` by Euler-Lagrange (sets ``_M``, ``_H``, ``_G``)."""
        # Euler-Lagrange: d/dt dK/d(dq) - dK/dq + dU/dq = Q  =>  M ddq + H + G = Q, with
        # M = d2K/d(dq)2. K is quadratic in dq, so K = 1/2 dq^T M dq exactly; building M from the
        # same symbolic Jacobians (sum m Jv^T Jv + I Jw^T Jw = d2K/d(dq)2) and eliminating common
        # subexpressions keeps the expressions ~4x smaller than differentiating K twice.
        M = 0
        for i, n in enumerate(LINKS):
            Jv = ca.jacobian(self._pos[f"cog_{n}"], q)
            Jw = ca.jacobian(self._angles[i], q)
            M += self.masses[i] * Jv.T @ Jv + self.inertias[i] * Jw.T @ Jw
        Mr = self._rotor_matrix()
        if Mr is not None:
            M = M + Mr
        M = ca.cse(ca.simplify(M))
        K_q = 0.5 * ca.dot(dq, M @ dq)
        H = ca.cse(ca.jtimes(M @ dq, q, dq) - ca.gradient(K_q, q))
        G = ca.gradient(self._U, q)
        self._M, self._H, self._G = M, H, G

    def _build_inverse_dynamics(self, q, dq, U_design):
        """M ddq + H + G in projected Newton-Euler form, at the config's design and at any (sets
        ``_ddq_sym``, ``_inverse_dynamics``, ``f_inverse_dynamics_design``); returns the ddq symbol.
        ``U_design``: the potential energy at any spring design."""
        sd = self.spring_design_sym
        # the same left-hand side M ddq + H + G as inverse dynamics in projected Newton-Euler
        # (d'Alembert) form, sum_i J_i^T m_i (J_i ddq + dJ_i/dt dq) + J_w,i^T I_i J_w,i ddq + G:
        # identical to Euler-Lagrange for these planar rigid links (tested), and ~4x fewer operations
        # than multiplying out M and H, which is what the collocation NLP evaluates at every point
        ddq = ca.SX.sym("ddq", len(Q))
        lhs = ca.gradient(U_design, q)          # G at any spring design
        for i, n in enumerate(LINKS):
            Jv = ca.jacobian(self._pos[f"cog_{n}"], q)
            Jw = ca.jacobian(self._angles[i], q)
            acc = Jv @ ddq + ca.jtimes(Jv @ dq, q, dq)
            lhs = lhs + self.masses[i] * Jv.T @ acc + self.inertias[i] * Jw.T @ (Jw @ ddq)
        if self._rotor_matrix() is not None:
            lhs = lhs + self._rotor_matrix() @ ddq
        lhs = ca.cse(lhs)
        self._ddq_sym, self._inverse_dynamics = ddq, ca.cse(self._nominal(lhs))
        #: M ddq + H + G with the spring's design quantities as an input (the co-design's dynamics)
        self.f_inverse_dynamics_design = ca.Function("inverse_dynamics_design", [q, dq, ddq, sd], [lhs],
                                                     ["q", "dq", "ddq", "design"], ["M_ddq_H_G"])
        return ddq

    def _build_joint_stops(self, q, dq):
        """The joint-stop reaction torques, eq. (31) (sets ``_tau_stop``)."""
        p = self.params
        # joint-stop reaction torque, eq. (31) (Table 2 coefficients); exact, non-smooth
        tr = []
        for jn, qn in zip(("hip", "knee"), JOINTS):
            j = getattr(p.joints, jn)
            th, dth = q[Q[qn]], dq[Q[qn]]
            em = j.min - th
            eM = th - j.max
            below = j.stop_kp * ca.fmax(em, 0) ** 1.2 - ca.if_else(dth < 0, j.stop_kd * dth, 0)
            above = -j.stop_kp * ca.fmax(eM, 0) ** 1.2 - ca.if_else(dth >= 0, j.stop_kd * dth, 0)
            tr.append(ca.if_else(th < j.min, below, ca.if_else(th > j.max, above, 0)))
        self._tau_stop = ca.vertcat(*tr)

    def _build_constraints(self, q, dq):
        """The holonomic constraints of each phase, eq. (29), their Jacobians E and dE/dt dq (sets
        ``_g``, ``_E``, ``_Edq``)."""
        pos = self._pos
        # holonomic constraints, eq. (29): stance [x_toe, z_toe, x_hip]; flight [x_hip]
        self._g = {"stance": ca.vertcat(pos["toe"][0], pos["toe"][1], pos["hip"][0]),
                   "flight": pos["hip"][0]}
        self._E = {ph: ca.jacobian(self._g[ph], q) for ph in PHASES}
        self._Edq = {ph: ca.jtimes(self._E[ph] @ dq, q, dq) for ph in PHASES}

    def _build_forward_dynamics(self, q, dq, tau):
        """The actuation matrix B and the constrained forward dynamics of each phase, eqs (32)-(34)
        (sets ``B``, ``_fd``)."""
        B = ca.DM.zeros(len(Q), len(JOINTS))
        for i, qn in enumerate(JOINTS):
            B[Q[qn], i] = 1
        self.B = np.array(B)
        # constrained forward dynamics, eqs (32)-(34), solved as one KKT system
        Q_gen = B @ (tau + self._tau_stop)
        fc, fv = self.guide_friction
        if fc > 0 or fv > 0:            # a force along the guide on the hip, against its velocity
            J_hip_z = ca.jacobian(self._pos["hip"][1], q)
            v_hip = (J_hip_z @ dq)[0]
            Q_gen = Q_gen - J_hip_z.T * (fc * ca.tanh(v_hip / GUIDE_FRICTION_SPEED) + fv * v_hip)
        M, H, G = self._M, self._H, self._G
        self._fd = {}
        for ph in PHASES:
            E = self._E[ph]
            nc = E.shape[0]
            kkt = ca.blockcat([[M, -E.T], [E, ca.SX.zeros(nc, nc)]])
            rhs = ca.vertcat(Q_gen - H - G, -self._Edq[ph])
            sol = ca.solve(kkt, rhs)
            self._fd[ph] = (sol[:len(Q)], sol[len(Q):])

    def _build_functions(self, q, dq, tau, ddq, rel_toe, c_rel):
        """The named ``casadi.Function`` objects (``f_*``) of the expressions built before; ``rel_toe``,
        ``c_rel``: the toe and the model's CoG relative to the hip."""
        pos, H, G = self._pos, self._H, self._G
        K, U, Us, dl, fs = self._K, self._U, self._Us, self._dl, self._fs
        F = ca.Function
        self.f_positions = F("positions", [q], [pos[k] for k in POINTS], ["q"], list(POINTS))
        self.f_link_angles = F("link_angles", [q], [self._angles], ["q"], ["angles"])
        self.f_mass_matrix = F("M", [q], [self._M], ["q"], ["M"])
        self.f_bias = F("bias", [q, dq], [H + G], ["q", "dq"], ["HG"])
        self.f_coriolis = F("H", [q, dq], [H], ["q", "dq"], ["H"])
        self.f_inverse_dynamics = F("inverse_dynamics", [q, dq, ddq], [self._inverse_dynamics],
                                    ["q", "dq", "ddq"], ["M_ddq_H_G"])
        self.f_gravity = F("G", [q], [G], ["q"], ["G"])
        self.f_energy = F("energy", [q, dq], [K, U, Us], ["q", "dq"], ["K", "U", "U_s"])
        self.f_spring = F("spring", [q], [dl, fs, Us], ["q"], ["extension", "force", "energy"])
        # Jacobians w.r.t. the joint angles in the hip-fixed frame: of the toe (a serial chain from a
        # fixed hip, the paper's J of eqs 20-21) and of the model's CoG (its weight's lever)
        self.f_inclination = F("inclination", [q], [self._beta], ["q"], ["beta"])
        self.f_toe_jacobian = F("J_toe", [q], [ca.jacobian(rel_toe, q)[:, Q.joints],
                                               ca.jacobian(c_rel, q)[:, Q.joints]],
                                ["q"], ["J_toe", "J_cog"])
        self.f_spring_gradient = F("dUs_dq", [q], [ca.densify(ca.jacobian(Us, q).T)], ["q"], ["dUs_dq"])
        self.f_stop = F("tau_stop", [q, dq], [self._tau_stop], ["q", "dq"], ["tau_stop"])
        self.f_constraint = {ph: F(f"g_{ph}", [q], [self._g[ph]], ["q"], ["g"]) for ph in PHASES}
        self.f_jacobian = {ph: F(f"E_{ph}", [q], [self._E[ph]], ["q"], ["E"]) for ph in PHASES}
        self.f_forward = {
            ph: F(f"fd_{ph}", [q, dq, tau], list(self._fd[ph]), ["q", "dq", "tau"], ["ddq", "f"])
            for ph in PHASES}
        # the plastic impact of touchdown: M (dq+ - dq-) = E^T L, E dq+ = 0 (E of the stance, the toe and the guide)
        E = self._E["stance"]
        nc = E.shape[0]
        kkt = ca.blockcat([[self._M, -E.T], [E, ca.SX.zeros(nc, nc)]])
        sol = ca.solve(kkt, ca.vertcat(self._M @ dq, ca.SX.zeros(nc)))
        dv = dq - sol[:len(Q)]
        self.f_impact = F("impact", [q, dq], [sol[:len(Q)], sol[len(Q):], 0.5 * ca.dot(dv, self._M @ dv)],
                          ["q", "dq_minus"], ["dq_plus", "impulse", "energy_lost"])

    # ------------------------------------------------------------------------------------------
    # numpy API
    # ------------------------------------------------------------------------------------------
    def positions(self, q) -> dict[str, np.ndarray]:
        """Named 2-D points: hip, knee, ankle, toe, cog_<link> for each link, and cog (the model's)."""
        out = self.f_positions(np.asarray(q, float))
        return {k: np.array(v).ravel() for k, v in zip(POINTS, out)}

    def link_angles(self, q) -> np.ndarray:
        return np.array(self.f_link_angles(np.asarray(q, float))).ravel()

    def mass_matrix(self, q) -> np.ndarray:
        return np.array(self.f_mass_matrix(np.asarray(q, float)))

    def spring_extension(self, q) -> float:
        """Delta l of eq. (1) [m] (negative: the cable is slack)."""
        return float(self.f_spring(np.asarray(q, float))[0])

    def spring_force(self, q) -> float:
        return float(self.f_spring(np.asarray(q, float))[1])

    def spring_energy(self, q) -> float:
        """U_s of eq. (3) [J]."""
        return float(self.f_spring(np.asarray(q, float))[2])

    def energy(self, q, dq) -> tuple[float, float]:
        """(kinetic, potential incl. spring) energy [J]."""
        K, U, _ = self.f_energy(np.asarray(q, float), np.asarray(dq, float))
        return float(K), float(U)

    def stop_torque(self, q, dq) -> np.ndarray:
        return np.array(self.f_stop(np.asarray(q, float), np.asarray(dq, float))).ravel()

    def constraint_jacobian(self, q, phase: str) -> np.ndarray:
        return np.array(self.f_jacobian[phase](np.asarray(q, float)))

    def forward_dynamics(self, q, dq, tau, phase: str) -> tuple[np.ndarray, np.ndarray]:
        """(ddq, f) of eqs (33)-(34); tau = [tau1, tau2] actuator torques at the joints.

        The spring and the joint stops are included; no actuator saturation is applied. f is the
        force the ground and guide exert on the robot: stance [f_x, f_z, f_guide], flight [f_guide].
        """
        if phase not in PHASES:
            raise ValueError(f"phase must be 'stance' or 'flight', not {phase!r}")
        ddq, f = self.f_forward[phase](np.asarray(q, float), np.asarray(dq, float),
                                       np.asarray(tau, float))
        return np.array(ddq).ravel(), np.array(f).ravel()

    def impact(self, q, dq_minus) -> tuple[np.ndarray, np.ndarray, float]:
        """The plastic impact of touchdown at ``q``: (dq+, the impulse [L_x, L_z, L_guide] [N s], the kinetic
        energy lost [J]) from M (dq+ - dq-) = E^T L and E dq+ = 0, E the stance's constraint Jacobian (the toe
        stops dead, the hip stays on its guide). Energy lost: 1/2 (dq- - dq+)^T M (dq- - dq+)."""
        v, lam, loss = self.f_impact(np.asarray(q, float), np.asarray(dq_minus, float))
        return np.array(v).ravel(), np.array(lam).ravel(), float(loss)

    def inverse_dynamics(self, q, dq, ddq, phase: str = "stance") -> np.ndarray:
        """The actuator torques [tau1, tau2] whose :meth:`forward_dynamics` come closest (least squares)
        to the accelerations ``ddq``: exact when ``ddq`` is a motion the phase's constraints allow. ddq
        is affine in tau, so two evaluations of the forward dynamics give the map."""
        a0 = self.forward_dynamics(q, dq, np.zeros(len(JOINTS)), phase)[0]
        B = np.column_stack([self.forward_dynamics(q, dq, e, phase)[0] - a0 for e in np.eye(len(JOINTS))])
        tau, *_ = np.linalg.lstsq(B, np.asarray(ddq, float) - a0, rcond=None)
        return tau

    # ------------------------------------------------------------------------------------------
    # postures
    # ------------------------------------------------------------------------------------------
    def posture_q(self, body_angle: float, hip: float, knee: float) -> np.ndarray:
        """q of a posture with the hip on the guide (x = 0) and the toe on the ground (z = 0)."""
        q = np.zeros(len(Q))
        q[Q["phi"]], q[Q["theta1"]], q[Q["theta2"]] = body_angle, hip, knee
        pts = self.positions(q)        # with x_G = z_G = 0
        q[Q["x_G"]] = -pts["hip"][0]
        q[Q["z_G"]] = -pts["toe"][1]
        return q

    def posture_with_toe_at(self, toe_offset: float, knee: float, body_angle: float | None = None,
                            hip: float | None = None, bracket=(-np.pi / 2 + 1e-6, np.pi / 2 - 1e-6)) -> np.ndarray:
        """q of a stance posture whose toe stands ``toe_offset`` ahead of the hip (x_toe - x_hip).

        Exactly one of ``body_angle`` and ``hip`` is None: that angle is found (within ``bracket``)
        by root finding; the other and the knee are given. The hip is on the guide, the toe on the
        ground (:meth:`posture_q`).
        """
        if (body_angle is None) == (hip is None):
            raise ValueError("posture_with_toe_at: give exactly one of body_angle and hip")

        def angles(a):
            return (a, hip) if body_angle is None else (body_angle, a)

        def dx(a):
            pts = self.positions(self.posture_q(*angles(a), knee))
            return pts["toe"][0] - pts["hip"][0] - toe_offset
        a = brentq(dx, *bracket, xtol=1e-14)
        return self.posture_q(*angles(a), knee)

    def initial_q(self, posture: Posture) -> np.ndarray:
        return self.posture_q(posture.body_angle, posture.hip, posture.knee)

    @cached_property
    def _holding_fn(self):
        q = self.q_sym
        E = self._E["stance"]
        A = ca.horzcat(ca.DM(self.B), E.T)
        sol = ca.solve(A, self._G)     # G = B tau + E^T f at rest
        nt = len(JOINTS)              # sol = [tau (joints); f (stance forces)]
        return ca.Function("holding", [q], [sol[:nt], sol[nt:]], ["q"], ["tau", "f"])

    def holding_torques(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Actuator torques [tau1, tau2] and stance forces f that hold ``q`` at rest (q_dot = 0)."""
        tau, f = self._holding_fn(np.asarray(q, float))
        return np.array(tau).ravel(), np.array(f).ravel()

    def inclination(self, q) -> float:
        """beta of eqs (43)-(45) [rad]: the hip-toe line against the vertical, positive if the toe is
        ahead of (x greater than) the hip."""
        return float(self.f_inclination(np.asarray(q, float)))


def robot_of(params: RobotParams, spring_width: float | None = None,
             guide_friction: tuple[float, float] = (0.0, 0.0)) -> Robot:
    """The :class:`Robot` of a config's parameters, built once per process (its symbolic build costs about
    0.15 s): one robot per config and design on a solve's path, whichever step asks for it. A robot is not
    changed after it is built, so sharing it is safe."""
    return _robot_of(params, None if spring_width is None else float(spring_width),
                     (float(guide_friction[0]), float(guide_friction[1])))


@lru_cache(maxsize=16)
def _robot_of(params, spring_width, guide_friction) -> Robot:
    return Robot(params, spring_width=spring_width, guide_friction=guide_friction)


robot_of.cache_clear = _robot_of.cache_clear
