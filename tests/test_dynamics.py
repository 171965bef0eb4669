"""Equation of motion (eq. 28), constrained forward dynamics (eqs 32-34), stops, motor, simulator."""

import dataclasses

import numpy as np
import pytest

from jumpopt import Robot
from jumpopt.robot.layout import F, Q
from jumpopt.robot.model import LINKS
from jumpopt.robot.motor import joint_torque_limits, motor_speeds, saturate
from jumpopt.robot.statics import static_torques
from jumpopt.sim.simulator import Simulator

RNG = np.random.default_rng(7)


def _random_state(robot):
    lo, hi = robot.joint_min, robot.joint_max
    q = np.array([RNG.uniform(-0.05, 0.05), RNG.uniform(0.1, 0.4), RNG.uniform(-1.0, 1.0),
                  RNG.uniform(lo[0], hi[0]), RNG.uniform(lo[1], hi[1])])
    return q, RNG.normal(size=5)


def test_mass_matrix_spd_and_equals_jacobian_sum(robot_a):
    """M from the Lagrangian equals sum m Jv^T Jv + I Jw^T Jw built from finite differences."""
    h = 1e-6
    for _ in range(15):
        q, _ = _random_state(robot_a)
        M = robot_a.mass_matrix(q)
        assert np.allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0
        Mfd = np.zeros((5, 5))
        Jv = {n: np.zeros((2, 5)) for n in LINKS}
        Jw = np.zeros((5, 5))
        for i in range(5):
            e = np.zeros(5)
            e[i] = h
            pp, pm = robot_a.positions(q + e), robot_a.positions(q - e)
            for n in LINKS:
                Jv[n][:, i] = (pp[f"cog_{n}"] - pm[f"cog_{n}"]) / (2 * h)
            Jw[:, i] = (robot_a.link_angles(q + e) - robot_a.link_angles(q - e)) / (2 * h)
        for k, n in enumerate(LINKS):
            Mfd += robot_a.masses[k] * Jv[n].T @ Jv[n] + robot_a.inertias[k] * np.outer(Jw[k], Jw[k])
        assert np.allclose(M, Mfd, rtol=1e-7, atol=1e-10)


def test_inverse_dynamics_equals_lagrange(robot_a, robot_b):
    """The collocation's inverse dynamics (projected Newton-Euler) is M ddq + H + G of Euler-Lagrange,
    spring included, and the forward dynamics inverts it: ID(q, dq, ddq) = B tau + E^T f."""
    for robot in (robot_a, robot_b):
        for _ in range(10):
            q, dq = _random_state(robot)
            ddq = RNG.normal(size=5) * 50
            lhs = np.array(robot.f_inverse_dynamics(q, dq, ddq)).ravel()
            ref = robot.mass_matrix(q) @ ddq + np.array(robot.f_bias(q, dq)).ravel()
            assert np.allclose(lhs, ref, rtol=1e-12, atol=1e-10 * np.abs(ref).max())
            tau = RNG.uniform(-2, 2, size=2)
            a, f = robot.forward_dynamics(q, dq, tau, "stance")
            E = robot.constraint_jacobian(q, "stance")
            rhs = robot.B @ (tau + robot.stop_torque(q, dq)) + E.T @ f
            assert np.allclose(np.array(robot.f_inverse_dynamics(q, dq, a)).ravel(), rhs, atol=1e-9)


def test_holding_torques_keep_rest(robot_a, robot_b, cfg_a):
    for robot in (robot_a, robot_b):
        q = robot.initial_q(cfg_a.initial_posture)
        tau, f_hold = robot.holding_torques(q)
        ddq, f = robot.forward_dynamics(q, np.zeros(5), tau, "stance")
        assert np.abs(ddq).max() < 1e-9
        Mg = robot.total_mass * robot.g
        pts = robot.positions(q)
        # moment balance about the hip (independent of the model): f_x = M g (x_G - x_toe) / h_hip
        fx_expected = Mg * (q[0] - pts["toe"][0]) / (pts["hip"][1] - pts["toe"][1])
        assert f == pytest.approx([fx_expected, Mg, -fx_expected], abs=1e-9)
        assert abs(f[0]) < 0.05 * Mg          # f ~ [0, M g, 0]
        # the constraint forces of eq. (33) satisfy the foundation's statics (with the leg weight)
        assert tau == pytest.approx(static_torques(robot, q, f[:2], leg_weight=True), abs=1e-10)
        # ... and stay at rest under simulation
        res = Simulator(robot, rtol=1e-10, atol=1e-12).run(lambda t, tau=tau: tau, q, t_max=0.3)
        assert res.status == "timeout"
        assert np.abs(res.q[-1] - q).max() < 1e-8


def test_passive_flight_conserves_energy_and_is_ballistic(cfg_a):
    robot = Robot(_without_stops(cfg_a.robot))     # joint stops inactive
    q0 = robot.posture_q(0.1, 0.2, 1.2)
    q0[1] += 0.5
    dq0 = np.array([0.0, 1.0, 0.5, 0.8, 0.3])
    # enforce the guide (E dq = 0) by moving x_G with the hip
    E = robot.constraint_jacobian(q0, "flight")
    dq0[0] = -(E[0, 1:] @ dq0[1:]) / E[0, 0]
    sim = Simulator(robot, rtol=1e-11, atol=1e-12)
    ts = np.linspace(0, 0.5, 201)
    sol = sim.run_phase("flight", lambda t: np.zeros(2), np.concatenate([q0, dq0]), 0.5, t_eval=ts)
    X = sol.y.T
    assert np.ptp(X[:, Q["theta2"]]) > 0.3 and np.ptp(X[:, Q["theta1"]]) > 0.3       # the leg really moves
    energies = np.array([sum(robot.energy(x[:5], x[5:])) for x in X])
    assert np.abs(energies - energies[0]).max() / abs(energies[0]) < 1e-6
    z_ballistic = q0[1] + dq0[1] * ts - 0.5 * robot.g * ts ** 2
    assert np.allclose(X[:, Q["z_G"]], z_ballistic, atol=1e-8)
    # the hip stays on the guide
    assert max(abs(robot.positions(x[:5])["hip"][0] - robot.positions(q0)["hip"][0]) for x in X) < 1e-8


def test_zero_torque_drop_spring_extends_knee(robot_a, robot_b, cfg_a):
    q = robot_a.initial_q(cfg_a.initial_posture)
    ddq_a, _ = robot_a.forward_dynamics(q, np.zeros(5), np.zeros(2), "stance")
    ddq_b, _ = robot_b.forward_dynamics(q, np.zeros(5), np.zeros(2), "stance")
    assert ddq_a[4] < ddq_b[4]          # knee (theta2) accelerates toward extension harder in A
    # the difference is the spring's generalised force through the constrained inverse inertia
    E = robot_a.constraint_jacobian(q, "stance")
    M = robot_a.mass_matrix(q)
    Mi = np.linalg.inv(M)
    P = Mi - Mi @ E.T @ np.linalg.solve(E @ Mi @ E.T, E @ Mi)
    Qs = -np.array(robot_a.f_spring_gradient(q)).ravel()
    assert ddq_a - ddq_b == pytest.approx(P @ Qs, abs=1e-9)


def test_joint_stop_torque_eq31(robot_a, cfg_a):
    j = cfg_a.robot.joints.knee
    q = robot_a.posture_q(0, 0.3, j.min - 0.05)
    eps = 0.05
    t_in = robot_a.stop_torque(q, np.array([0, 0, 0, 0, -2.0]))
    t_out = robot_a.stop_torque(q, np.array([0, 0, 0, 0, 2.0]))
    assert t_in[1] == pytest.approx(j.stop_kp * eps ** 1.2 + j.stop_kd * 2.0)
    assert t_out[1] == pytest.approx(j.stop_kp * eps ** 1.2)
    q2 = robot_a.posture_q(0, 0.3, 1.0)
    assert np.all(robot_a.stop_torque(q2, np.ones(5)) == 0)
    h = cfg_a.robot.joints.hip
    q3 = robot_a.posture_q(0, h.max + 0.1, 1.0)
    assert robot_a.stop_torque(q3, np.array([0, 0, 0, 1.0, 0]))[0] == pytest.approx(
        -h.stop_kp * 0.1 ** 1.2 - h.stop_kd * 1.0)


def test_motor_envelope_four_quadrants(cfg_a):
    m = cfg_a.robot.motor
    g = m.gear_ratio
    tmax = m.torque_margin * m.peak_torque
    ws, wn = motor_speeds(m)
    assert ws == pytest.approx((m.torque_constant * m.supply_voltage / m.resistance - tmax)
                               * m.resistance / (m.torque_constant * m.back_emf_constant))

    def ul(w):        # eq. (40) as written, piecewise
        return tmax if w <= ws else -m.torque_constant * m.back_emf_constant / m.resistance * w + \
            m.torque_constant * m.supply_voltage / m.resistance

    def ll(w):        # eq. (41)
        return -tmax if -ws <= w else -(-m.torque_constant * m.back_emf_constant / m.resistance * (-w)
                                         + m.torque_constant * m.supply_voltage / m.resistance)

    for w in np.concatenate([np.linspace(-wn, wn, 41), [ws, -ws, 0.5 * ws, -1.5 * ws]]):
        lo, hi = joint_torque_limits(m, w / g)
        assert hi == pytest.approx(g * ul(w)) and lo == pytest.approx(g * ll(w))
    # saturation clips in every quadrant
    for w, cmd in ((400, 5.0), (400, -5.0), (-400, 5.0), (-400, -5.0)):
        lo, hi = joint_torque_limits(m, w / g)
        assert saturate(m, cmd, w / g) == pytest.approx(hi if cmd > 0 else lo)


def _without_stops(params, mu=None):
    """The paper's stop (31) switches its damping on discontinuously at the range limit; events that
    coincide with a stop impact are then located at the discontinuity. Checks of the event location
    itself use a robot whose stops are off (the motions below stay in range in stance anyway)."""
    j = params.joints
    joints = dataclasses.replace(j, hip=dataclasses.replace(j.hip, stop_kp=0.0, stop_kd=0.0),
                                 knee=dataclasses.replace(j.knee, stop_kp=0.0, stop_kd=0.0))
    return dataclasses.replace(params, joints=joints, friction_coefficient=mu or params.friction_coefficient)


def test_slip_rule_fires(cfg_a):
    robot = Robot(_without_stops(cfg_a.robot, mu=0.05))
    q = robot.initial_q(cfg_a.initial_posture)
    tau0, _ = robot.holding_torques(q)

    def tau(t):   # ramps that extend the leg and push the toe sideways
        return tau0 + np.array([-3.0 * t, -2.0 * t])

    res = Simulator(robot, saturating=False, rtol=1e-9, atol=1e-9).run(tau, q, t_max=0.5)
    assert res.status == "slip"
    fx, fz = res.f[-1, F["f_x"]], res.f[-1, F["f_z"]]
    assert fz >= 5.0 and abs(fx) == pytest.approx(robot.mu * fz, rel=1e-6)
    # before the event the cone held
    s = res.f[:-1]
    assert np.all(np.abs(s[:, F["f_x"]]) <= robot.mu * s[:, F["f_z"]] + 1e-9)


def test_slip_at_start_with_low_friction(cfg_a):
    params = dataclasses.replace(cfg_a.robot, friction_coefficient=0.001)
    robot = Robot(params)
    q = robot.initial_q(cfg_a.initial_posture)
    tau, f = robot.holding_torques(q)
    assert abs(f[0]) > 0.001 * f[1]
    res = Simulator(robot).run(lambda t: tau, q, t_max=0.2)
    assert res.status == "slip" and res.events["slip"] == 0.0


def test_jump_events(cfg_a):
    """A crude push: takeoff at f_z = 0 then apex at dz_G = 0, both located by root finding."""
    robot_a = Robot(_without_stops(cfg_a.robot))
    q = robot_a.initial_q(cfg_a.initial_posture)
    tau0, _ = robot_a.holding_torques(q)
    sim = Simulator(robot_a, saturating=False, rtol=1e-9, atol=1e-9)
    res = sim.run(lambda t: tau0 + np.array([0.0, -3.0 * t]), q, t_max=0.8)
    assert res.status == "apex"
    i_to = np.nonzero(res.phase == "stance")[0][-1]
    assert abs(res.f[i_to, 1]) < 1e-6 and res.t[i_to] == pytest.approx(res.takeoff_time)
    assert abs(res.dq[-1, Q["z_G"]]) < 1e-7 and res.apex_height == pytest.approx(res.q[:, Q["z_G"]].max(), abs=1e-9)
    # ballistic flight of the CoG: apex height from the takeoff state
    zt, vt = res.q[i_to, Q["z_G"]], res.dq[i_to, Q["z_G"]]
    assert res.apex_height == pytest.approx(zt + vt ** 2 / (2 * robot_a.g), abs=1e-7)
