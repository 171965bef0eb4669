"""The simulator through the touchdown (issue 31): the flight goes on past the apex to the toe's touchdown,
the plastic impact of ``Robot.impact`` maps dq- to dq+, and the landing stance runs until bounce, slip,
fall or t_max ("landed").

Set-up: the robot dropped from rest, its standing posture raised by ``DROP`` (start_phase="flight"). In
flight the joints get the spring's own torque dU_s/dtheta: in free fall that holds the posture exactly
rigid (the gravity field is uniform, the guide force is zero for a vertical translation), so the toe
falls as the CoG does and its touchdown time is sqrt(2 h_toe / g).
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from jumpopt import Robot, load_config
from jumpopt.robot.layout import F, Q, X
from jumpopt.sim.simulator import Simulator, landing_energy

ROOT = Path(__file__).resolve().parents[1]
DROP = 0.05                 #: [m] the drop's height (toe above the ground at the start)
TOL = {"rtol": 1e-10, "atol": 1e-12}


@pytest.fixture(scope="module")
def cfg():
    return load_config(ROOT / "configs/model_a.yaml")


def _robot(cfg, mu=None):
    return Robot(cfg.robot if mu is None else dataclasses.replace(cfg.robot, friction_coefficient=mu))


@pytest.fixture(scope="module")
def robot(cfg):
    return _robot(cfg)


@pytest.fixture(scope="module")
def stand(cfg, robot):
    """(standing q, dropped q0, the flight's rigid-holding torque, the stance holding torque)."""
    q = robot.initial_q(cfg.initial_posture)
    q0 = q.copy()
    q0[Q["z_G"]] += DROP
    rigid = np.array(robot.f_spring_gradient(q0)).ravel()[Q.joints]
    hold, _ = robot.holding_torques(q)
    return q, q0, rigid, hold


def _pd(q, hold, kp=10.0, kd=0.3):
    th = q[Q.joints]

    def torque(x):
        return hold + kp * (th - x[X.joints]) - kd * x[X.joint_rates]
    return torque


def _drop_phased(robot, stand, tau_land, t_max=0.4, tau_flight=None, **kw):
    _, q0, rigid, _ = stand
    tau_flight = rigid if tau_flight is None else tau_flight
    sim = Simulator(robot, **TOL, **kw)
    return sim.run_phased(lambda t, ph: tau_flight if ph == "flight" else tau_land(t), q0, t_max=t_max,
                          land=True, start_phase="flight")


def _toe_height_at_start(robot, stand):
    return robot.positions(stand[1])["toe"][1]


@pytest.fixture(scope="module")
def soft(robot, stand):
    """A soft landing: a sampled joint PD on the standing posture (plus its holding torque) after the
    touchdown; the phases the policy was given are recorded."""
    q, q0, rigid, hold = stand
    pd = _pd(q, hold)
    seen = []

    def policy(t, x, phase):
        seen.append((t, phase))
        return rigid if phase == "flight" else pd(x)
    res = Simulator(robot, **TOL).run_sampled(policy, q0, t_max=0.5, sample_time=2e-3, land=True,
                                              start_phase="flight")
    return res, seen


def test_drop_touchdown_time_is_ballistic_and_apex_not_terminal(robot, stand, soft):
    res, _ = soft
    _, q0, _, _ = stand
    g = robot.g
    h_toe = _toe_height_at_start(robot, stand)
    assert h_toe == pytest.approx(DROP, abs=1e-12)            # the standing toe is on the ground
    t_td = np.sqrt(2 * h_toe / g)
    assert res.events["apex"] == 0.0                          # dropped from rest: the apex is the start ...
    assert res.touchdown_time == pytest.approx(t_td, abs=1e-9)     # ... and the run went on to the touchdown
    fl = res.phase == "flight"
    assert res.t[fl][-1] == res.touchdown_time
    # the flight: the CoG falls freely, the posture held rigid by the spring's own torque
    assert np.abs(res.q[fl, Q["z_G"]] - (q0[Q["z_G"]] - 0.5 * g * res.t[fl] ** 2)).max() < 1e-9
    assert np.abs(res.q[fl][:, Q.joints] - q0[Q.joints]).max() < 1e-9
    toe = np.array([robot.positions(qq)["toe"][1] for qq in res.q[fl]])
    assert toe[-1] == pytest.approx(0.0, abs=1e-12)           # located on the ground itself


def test_flight_cog_is_ballistic_under_any_joint_torque(robot, stand):
    """Internal torques move the leg, not the CoG's height: z_G = z0 - g t^2 / 2 in flight to 1e-6 with
    zero torque (the spring then swings the joints) and with a torque chirp."""
    _, q0, _, _ = stand
    for tau in (lambda t: np.zeros(2), lambda t: np.array([0.3 * np.sin(60 * t), -0.4 * np.cos(45 * t)])):
        res = Simulator(robot, **TOL, saturating=False).run(tau, q0, t_max=0.3, land=True, start_phase="flight")
        fl = res.phase == "flight"
        assert "touchdown" in res.events and fl.sum() > 20
        assert np.ptp(res.q[fl][:, Q.joints], axis=0).max() > 0.01             # the leg really moves
        z = q0[Q["z_G"]] - 0.5 * robot.g * res.t[fl] ** 2
        assert np.abs(res.q[fl, Q["z_G"]] - z).max() < 1e-6


def test_impact_matches_robot_impact_and_the_impact_laws(robot, soft):
    res, _ = soft
    i = int(np.nonzero(res.phase == "landing")[0][0])
    assert res.phase[i - 1] == "flight" and res.t[i - 1] == res.t[i] == res.touchdown_time
    q, dq_minus, dq_plus = res.q[i], res.dq[i - 1], res.dq[i]
    assert np.array_equal(res.q[i - 1], q)                       # q is continuous through the impact
    assert np.array_equal(res.touchdown_velocity, dq_minus)
    v, impulse, lost = robot.impact(q, dq_minus)
    np.testing.assert_allclose(dq_plus, v, rtol=0, atol=1e-13)
    np.testing.assert_allclose(res.impact_impulse, impulse, rtol=0, atol=1e-14)
    assert res.impact_energy_lost == pytest.approx(lost, rel=1e-13)
    # M (dq+ - dq-) = E^T L and E dq+ = 0: the toe stops dead, the hip stays on its guide
    M, E = robot.mass_matrix(q), robot.constraint_jacobian(q, "stance")
    dv = dq_plus - dq_minus
    np.testing.assert_allclose(M @ dv, E.T @ res.impact_impulse, rtol=0, atol=1e-12)
    assert np.abs(E @ dq_plus).max() < 1e-13
    v_toe = (E @ dq_minus)[F["f_z"]]                          # the toe's vertical velocity at the touchdown
    assert v_toe == pytest.approx(-np.sqrt(2 * robot.g * DROP), rel=1e-9)
    assert res.impact_impulse[F["f_z"]] > 0
    # the kinetic energy lost: 1/2 dv^T M dv is the drop of K (dq+ is M-orthogonal to dv)
    K_minus, K_plus = 0.5 * dq_minus @ M @ dq_minus, 0.5 * dq_plus @ M @ dq_plus
    assert 0.5 * dv @ M @ dv == pytest.approx(K_minus - K_plus, rel=1e-9)
    assert res.impact_energy_lost == pytest.approx(K_minus - K_plus, rel=1e-9)
    # the audit of the mechanical energy K + U through the impact
    e_minus, e_plus = landing_energy(res, robot)
    assert e_minus - e_plus == pytest.approx(res.impact_energy_lost, rel=1e-9)
    assert 0 < res.impact_energy_lost < K_minus


def test_soft_landing_lands_with_the_toe_pinned(robot, soft):
    res, seen = soft
    assert res.status == "landed" and res.t[-1] == 0.5
    ld = res.phase == "landing"
    assert ld.sum() > 100
    toe = np.array([robot.positions(qq)["toe"] for qq in res.q[ld]])
    assert np.abs(toe[:, 0] - toe[0, 0]).max() < 1e-6 and np.abs(toe[:, 1]).max() < 1e-6
    assert np.all(res.f[ld, F["f_z"]] > 0)
    # the landing's forces are the stance dynamics' at the samples
    for k in np.nonzero(ld)[0][::40]:
        _, f = robot.forward_dynamics(res.q[k], res.dq[k], res.tau[k], "stance")
        np.testing.assert_allclose(res.f[k], f, rtol=1e-12, atol=1e-9)
    # the policy was told the phase: flight before the touchdown, landing after it
    assert {ph for t, ph in seen if t < res.touchdown_time} == {"flight"}
    assert {ph for t, ph in seen if t > res.touchdown_time} == {"landing"}
    # state_at reads the landing's dense output (and each side of the touchdown)
    t_mid = 0.5 * (res.touchdown_time + 0.5)
    k = int(np.argmin(np.abs(res.t - t_mid)))
    np.testing.assert_allclose(res.state_at(res.t[k]), np.concatenate([res.q[k], res.dq[k]]), atol=1e-12)
    t_td = res.touchdown_time
    np.testing.assert_allclose(res.state_at(t_td, "flight")[X.dq], res.touchdown_velocity, atol=1e-12)
    np.testing.assert_allclose(res.state_at(t_td, "landing")[X.dq], res.dq[ld][0], atol=1e-12)


def test_energy_audit_through_the_landing_and_its_stops(cfg, stand):
    """Constant torques (no saturation): the knee flexed into its stop in flight, then a landing that
    collapses it into the stop again. The actuators' work balances the mechanical energy, the impact's loss
    and the stops' energy, which integrates through the flight, the impact and the landing."""
    robot = _robot(cfg, mu=5.0)
    _, q0, rigid, _ = stand
    tau_flight, tau_land = rigid + np.array([0.0, 0.2]), np.array([-0.5, 0.0])
    res = _drop_phased(robot, stand, lambda t: tau_land, t_max=0.3, tau_flight=tau_flight, saturating=False)
    assert res.status == "landed"
    i = int(np.nonzero(res.phase == "landing")[0][0])
    assert res.q[:i, Q["theta2"]].max() > robot.joint_max[1] and res.q[i:, Q["theta2"]].max() > robot.joint_max[1]
    e0, e1 = sum(robot.energy(q0, np.zeros(5))), sum(robot.energy(res.q[-1], res.dq[-1]))
    e_minus, _ = landing_energy(res, robot)
    work_flight = tau_flight @ (res.q[i, Q.joints] - q0[Q.joints])
    stop_flight = e0 + work_flight - e_minus          # what the stop took in flight
    assert stop_flight > 0.05 and res.stop_energy > stop_flight + 0.3
    work = work_flight + tau_land @ (res.q[-1, Q.joints] - res.q[i, Q.joints])
    assert e0 + work - e1 - res.stop_energy - res.impact_energy_lost == pytest.approx(0.0, abs=1e-8)


def test_knee_kick_to_full_extension_bounces(robot, stand):
    """The hip held by a PD, the knee kicked at full extension torque from the touchdown: the leg extends
    to its stop and the toe leaves the ground again."""
    q, q0, rigid, hold = stand
    pd = _pd(q, hold)
    kick = -robot.params.motor.gear_ratio * robot.params.motor.max_motor_torque

    def policy(t, x, phase):
        return rigid if phase == "flight" else np.array([pd(x)[0], kick])
    res = Simulator(robot, **TOL).run_sampled(policy, q0, t_max=0.4, sample_time=1e-3, land=True,
                                              start_phase="flight")
    assert res.status == "bounce"
    assert res.events["bounce"] > res.touchdown_time + 0.05
    assert res.q[-1, Q["theta2"]] == pytest.approx(robot.joint_min[1], abs=1e-3)   # fully extended
    assert res.dq[-1, Q["z_G"]] > 0.5                                                # the body going up


def test_bounce_located_at_the_unloading(robot, stand):
    """A hip torque that unloads the toe smoothly: the bounce is the located f_z = 0 crossing."""
    res = _drop_phased(robot, stand, lambda t: np.array([1.0, 0.0]))
    assert res.status == "bounce" and res.events["bounce"] > res.touchdown_time
    ld = res.phase == "landing"
    assert abs(res.f[-1, F["f_z"]]) < 1e-8 and np.all(res.f[ld][:-1, F["f_z"]] > 0)


def test_bounce_at_touchdown_and_at_a_tick(robot, stand):
    q, q0, rigid, hold = stand
    flex = robot.params.motor.gear_ratio * robot.params.motor.max_motor_torque
    # run_phased: the landing's command switches at the touchdown event; a knee pulled in lifts the toe at once
    res = _drop_phased(robot, stand, lambda t: np.array([0.0, flex]))
    assert res.status == "bounce" and res.events["bounce"] == res.touchdown_time
    assert list(res.phase[-2:]) == ["flight", "landing"] and res.f[-1, F["f_z"]] < 0     # dq+ its one sample
    # sampled: the PD, then a step to the knee's pull 20 ms after the touchdown: a bounce at that tick
    pd = _pd(q, hold)
    t_step = 0.12

    def policy(t, x, phase):
        if phase == "flight":
            return rigid
        return np.array([0.0, flex]) if t >= t_step - 1e-9 else pd(x)
    res = Simulator(robot, **TOL).run_sampled(policy, q0, t_max=0.4, sample_time=2e-3, land=True,
                                              start_phase="flight")
    assert res.touchdown_time < t_step - 0.01
    assert res.status == "bounce" and res.events["bounce"] == pytest.approx(t_step, abs=1e-12)


def test_slip_in_landing_is_located(cfg, stand, robot):
    """Low friction (mu = 0.1, the impulse inside the cone) and a hip torque ramp from the touchdown that
    pushes the toe sideways: a slip located on the cone, after the touchdown."""
    slippery = _robot(cfg, mu=0.1)
    t_td = np.sqrt(2 * _toe_height_at_start(robot, stand) / robot.g)
    hold = stand[3]
    res = _drop_phased(slippery, stand, lambda t: hold + np.array([20.0 * (t - t_td), 0.0]))
    assert abs(res.impact_impulse[F["f_x"]]) < 0.1 * res.impact_impulse[F["f_z"]]
    assert res.status == "slip" and res.events["slip"] > res.touchdown_time + 1e-3
    fx, fz = res.f[-1, F["f_x"]], res.f[-1, F["f_z"]]
    assert fz >= 5.0 and abs(fx) == pytest.approx(0.1 * fz, rel=1e-6)
    ld = res.phase == "landing"
    s = res.f[ld][:-1]
    assert np.all(np.abs(s[:, F["f_x"]]) <= 0.1 * s[:, F["f_z"]] + 1e-9)


def test_slip_at_touchdown_when_the_impulse_leaves_the_cone(cfg, stand):
    """mu = 0.05: the toe's impulse (|L_x| / L_z ~ 0.08) cannot stick, the force after it is under the
    slip rule's 5 N: only the impulse's cone ends the run, at the touchdown."""
    slippery = _robot(cfg, mu=0.05)
    res = _drop_phased(slippery, stand, lambda t: np.zeros(2))
    L = res.impact_impulse
    assert abs(L[F["f_x"]]) > 0.05 * L[F["f_z"]]
    assert res.status == "slip" and res.events["slip"] == res.touchdown_time
    assert list(res.phase[-2:]) == ["flight", "landing"] and res.f[-1, F["f_z"]] < 5.0


def test_slip_at_a_tick_in_landing(cfg, stand):
    q, q0, rigid, hold = stand
    slippery = _robot(cfg, mu=0.2)
    pd = _pd(q, hold)
    t_step = 0.12

    def policy(t, x, phase):
        if phase == "flight":
            return rigid
        return pd(x) + (np.array([-2.0, 0.0]) if t >= t_step - 1e-9 else 0.0)
    res = Simulator(slippery, **TOL).run_sampled(policy, q0, t_max=0.4, sample_time=2e-3, land=True,
                                                 start_phase="flight")
    assert res.status == "slip" and res.events["slip"] == pytest.approx(t_step, abs=1e-12)


def test_default_run_unchanged_and_land_goes_past_the_apex(cfg):
    """A crude jump from stance (as test_dynamics' events test): without ``land`` (absent or False) the run
    ends at the apex, as it always did; with it the same stance and takeoff, then the flight past the apex
    to a touchdown."""
    robot = _robot(cfg, mu=5.0)
    q = robot.initial_q(cfg.initial_posture)
    tau0, _ = robot.holding_torques(q)
    sim = Simulator(robot, saturating=False, rtol=1e-9, atol=1e-9)

    def tau(t):
        return tau0 + np.array([0.0, -3.0 * t]) if t < 0.25 else tau0

    base = sim.run(tau, q, t_max=0.8)
    off = sim.run(tau, q, t_max=0.8, land=False)
    assert base.status == off.status == "apex" and base.events == off.events and base.nfev == off.nfev
    for a in ("t", "q", "dq", "tau", "f", "phase"):
        assert np.array_equal(getattr(base, a), getattr(off, a))
    assert base.touchdown_velocity is None and base.impact_impulse is None and base.impact_energy_lost is None
    assert set(base.phase) == {"stance", "flight"} and abs(base.dq[-1, Q["z_G"]]) < 1e-7
    landed = sim.run(tau, q, t_max=0.8, land=True)
    st = base.phase == "stance"
    assert np.array_equal(landed.q[landed.phase == "stance"], base.q[st])
    assert landed.takeoff_time == base.takeoff_time
    assert landed.apex_time == pytest.approx(base.apex_time, abs=1e-9)
    assert landed.touchdown_time > landed.apex_time and "landing" in set(landed.phase)
    assert landed.status in ("landed", "bounce", "slip", "fell")
    assert np.max(landed.q[:, Q["z_G"]]) == pytest.approx(base.apex_height, abs=1e-7)


def test_start_in_flight_past_the_apex(robot, stand):
    """A start in the air already descending (as a replay from a plan's flight): the apex is the start, the
    toe's touchdown is a landing, not a fall; without ``land`` the run is over at once, at its apex."""
    _, q0, rigid, hold = stand
    v0 = -0.4
    dq0 = np.zeros(5)
    dq0[Q["z_G"]] = v0                                  # a vertical translation: on the guide
    sim = Simulator(robot, **TOL)
    res = sim.run_phased(lambda t, ph: rigid if ph == "flight" else hold, q0, dq0, t_max=0.2, land=True,
                         start_phase="flight")
    h = _toe_height_at_start(robot, stand)
    g = robot.g
    assert res.events["apex"] == 0.0 and "fell" not in res.events
    assert res.touchdown_time == pytest.approx((v0 + np.sqrt(v0 ** 2 + 2 * g * h)) / g, abs=1e-9)
    assert "landing" in set(res.phase)
    once = sim.run_phased(lambda t, ph: rigid, q0, dq0, t_max=0.2, start_phase="flight")
    assert once.status == "apex" and once.apex_time == 0.0 and len(once.t) == 1
    assert np.array_equal(once.q[0], q0) and once.phase[0] == "flight"
