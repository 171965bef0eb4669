"""The simulator's hop counter (issue 32, ``hops=k``): a sampled policy that hops (a PD to a crouch in the air, to an
extended leg on the ground) run for k hops; each hop's record is checked against the run itself (its events, its
apex, its impact), and a policy that does not push hops no more."""

import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.robot.layout import Q, X
from jumpopt.robot.model import robot_of
from jumpopt.sim.simulator import Simulator

from .helpers import CONFIGS

KP, KD = np.array([3.0, 3.0]), np.array([0.05, 0.05])       # [Nm/rad], [Nm s/rad]


@pytest.fixture(scope="module")
def leg():
    cfg = load_config(CONFIGS / "model_a.yaml")
    robot = robot_of(cfg.robot, spring_width=0.0)
    return robot, Simulator(robot, rtol=1e-8, atol=1e-9), robot.initial_q(cfg.initial_posture)


def _run(leg, push, hops, t_max=3.0):
    robot, sim, q_c = leg
    crouch = q_c[Q.joints]
    extended = crouch + np.asarray(push if push is not None else (0.0, 0.0))

    def policy(t, x, phase):
        if push is None and phase != "flight":
            return np.zeros(2)           # a limp leg on the ground
        target = crouch if phase == "flight" else extended
        return KP * (target - x[X.joints]) - KD * x[X.joint_rates]
    q0 = q_c.copy()
    q0[Q["z_G"]] += 0.05                 # dropped from 50 mm above the standing posture, at rest
    return sim.run_sampled(policy, q0, np.zeros(len(Q)), t_max=t_max, sample_time=2e-3, start_phase="flight",
                           hops=hops)


PUSH = (0.3, -0.6)        # [rad] the hip and knee extended on the ground (measured: three clean hops)


def test_the_counter_counts_each_hop_and_its_records_are_the_runs(leg):
    robot = leg[0]
    res = _run(leg, PUSH, 3)
    assert res.status == "hopped" and len(res.hops) == 3
    ends = [res.t[-1] + 1]
    for i, h in enumerate(res.hops):
        nxt = res.hops[i + 1]["touchdown_s"] if i + 1 < len(res.hops) else ends[0]
        assert h["touchdown_s"] < h["takeoff_s"] < h["apex_s"] < nxt
        # the apex: the CoG at rest vertically, the highest of its flight
        xa = res.state_at(h["apex_s"], "flight")
        assert abs(xa[X["dz_G"]]) < 1e-6 and xa[X["z_G"]] == pytest.approx(h["apex_height_m"], abs=1e-12)
        fly = (res.t > h["takeoff_s"]) & (res.t < min(nxt, res.t[-1] + 1)) & (res.phase == "flight")
        assert res.q[fly, Q["z_G"]].max() <= h["apex_height_m"] + 1e-9
        # the impact: the robot's impact law at the touchdown state
        xt = res.state_at(h["touchdown_s"], "flight")
        _, lam, lost = robot.impact(xt[X.q], xt[X.dq])
        assert np.allclose(h["impulse_N_s"], lam, rtol=1e-6, atol=1e-9)
        assert h["impact_energy_lost_J"] == pytest.approx(lost, rel=1e-6)
    # the run ends at the last hop's apex; stance (landing) and flight alternate, one stance per hop
    assert res.t[-1] == pytest.approx(res.hops[-1]["apex_s"], abs=1e-12)
    switches = [p for i, p in enumerate(res.phase) if i == 0 or p != res.phase[i - 1]]
    assert switches == ["flight", "landing"] * 3 + ["flight"]


def test_fewer_hops_end_earlier_on_the_same_path(leg):
    three, one = _run(leg, PUSH, 3), _run(leg, PUSH, 1)
    assert one.status == "hopped" and len(one.hops) == 1
    assert one.hops[0] == three.hops[0]
    assert one.t[-1] == pytest.approx(three.hops[0]["apex_s"], abs=1e-12)


def test_a_leg_that_does_not_push_stops_hopping(leg):
    res = _run(leg, None, 3, t_max=1.0)      # limp on the ground: it collapses (measured: the toe slips)
    assert res.status in ("slip", "fell") and len(res.hops) == 1
    assert res.hops[0]["takeoff_s"] is None and res.hops[0]["apex_height_m"] is None


def test_a_hop_count_below_one_is_refused(leg):
    with pytest.raises(ValueError, match="hops must be a positive count"):
        _run(leg, PUSH, 0)


def test_each_touchdown_is_judged_by_its_own_impulse(leg, monkeypatch):
    """The friction cone at a touchdown uses that impact's impulse: a second impact outside the cone (its L_x made
    larger than mu L_z) is a slip at the second touchdown, the first still sticking."""
    robot, sim, _ = leg
    law, calls = robot.impact, []

    def impact(q, dq):
        dq_plus, lam, lost = law(q, dq)
        calls.append(1)
        if len(calls) == 2:
            lam = np.array([2 * robot.mu * lam[1] + 1e-3, lam[1], lam[2]])
        return dq_plus, lam, lost
    monkeypatch.setattr(robot, "impact", impact)
    res = _run(leg, PUSH, 3)
    assert res.status == "slip" and len(res.hops) == 2
    assert res.hops[0]["takeoff_s"] is not None and res.events["slip"] == pytest.approx(res.hops[1]["touchdown_s"])


def test_a_stance_that_lasts_ends_the_run_as_stuck(leg):
    robot, sim, q_c = leg
    hold = q_c[Q.joints] + np.array([0.05, -0.1])

    def policy(t, x, phase):           # in the air the crouch, on the ground a firm stand: it never takes off
        target = q_c[Q.joints] if phase == "flight" else hold
        return 3 * KP * (target - x[X.joints]) - 3 * KD * x[X.joint_rates]
    q0 = q_c.copy()
    q0[Q["z_G"]] += 0.02
    res = sim.run_sampled(policy, q0, np.zeros(len(Q)), t_max=2.0, start_phase="flight", hops=2, max_stance=0.3)
    assert res.status == "stuck" and len(res.hops) == 1 and res.hops[0]["takeoff_s"] is None
    assert res.events["stuck"] - res.hops[0]["touchdown_s"] == pytest.approx(0.3, abs=2.1e-3)


def test_the_contact_update_calls_the_controller_at_the_contacts(leg):
    """With contact_update the policy is called at the touchdown and the takeoff themselves (with the phase entered
    and, with no delay, the state just after the impact); without it only on the tick grid."""
    robot, sim, q_c = leg
    crouch = q_c[Q.joints]
    extended = crouch + np.asarray(PUSH)

    def runs(update, delay=0.0):
        calls = []

        def policy(t, x, phase):
            calls.append((t, phase, np.array(x)))
            target = crouch if phase == "flight" else extended
            return KP * (target - x[X.joints]) - KD * x[X.joint_rates]
        q0 = q_c.copy()
        q0[Q["z_G"]] += 0.05
        res = sim.run_sampled(policy, q0, np.zeros(len(Q)), t_max=3.0, start_phase="flight", hops=1,
                              contact_update=update, delay=delay)
        return res, calls
    res, calls = runs(True)
    td = res.hops[0]["touchdown_s"]
    at_td = [c for c in calls if c[0] == td]
    assert len(at_td) == 1 and at_td[0][1] == "landing"
    dq_plus = robot.impact(*np.split(res.state_at(td, "flight"), 2))[0]
    assert np.allclose(at_td[0][2][X.dq], dq_plus, atol=1e-9)
    assert any(c[0] == res.hops[0]["takeoff_s"] and c[1] == "flight" for c in calls)
    plain, calls0 = runs(False)
    assert all(abs(c[0] / 2e-3 - round(c[0] / 2e-3)) < 1e-6 for c in calls0)
    # with a measurement delay the contact's call reads the state that long before it
    late, calls_d = runs(True, delay=1e-3)
    td = late.hops[0]["touchdown_s"]
    x = next(c[2] for c in calls_d if c[0] == td)
    assert np.allclose(x, late.state_at(td - 1e-3), atol=1e-9)
