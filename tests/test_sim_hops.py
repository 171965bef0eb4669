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
    # the first impact is the run's impact fields
    assert np.allclose(res.impact_impulse, res.hops[0]["impulse_N_s"])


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
