"""The jump through touchdown and a landing to rest (issue 31): the impact map against a hand computation, the
rotor inertia, the jump task untouched by the landing's keys, and a coarse jump-and-land optimum whose impact,
rest, energy audit and replay hold."""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.config.schema import ConfigError
from jumpopt.jump.landing import LandingProblem
from jumpopt.jump.problem import JumpProblem
from jumpopt.robot.layout import JOINTS, Q, X, Z
from jumpopt.robot.model import Robot

from .helpers import CONFIGS, quick_config

COARSE = {"stance_intervals": 40, "flight_intervals": 20, "guesses": ["deep"]}
COARSE_LANDING = {"stance_intervals": 30, "descent_intervals": 15}


def coarse(cfg, **landing):
    return dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, **COARSE),
                               landing=dataclasses.replace(cfg.landing, **{**COARSE_LANDING, **landing}))


def _flight_state(robot, cfg, seed=3):
    """A posture off the ground with a falling, turning velocity that keeps the hip on its guide."""
    rng = np.random.default_rng(seed)
    q = robot.initial_q(cfg.initial_posture)
    dq = rng.uniform(-2, 2, len(Q))
    E = np.array(robot.f_jacobian["flight"](q))
    return q, dq - E.T @ np.linalg.solve(E @ E.T, E @ dq)


def test_the_impact_map_is_the_hand_computed_plastic_impact():
    """Robot.impact against the impact written out with numpy: [M -E^T; E 0] [v+; L] = [M v-; 0]; the toe and
    the guide at rest after it; the energy lost 1/2 dv^T M dv equals the drop of K (v+ is M-orthogonal to dv)."""
    cfg = load_config(CONFIGS / "model_a.yaml")
    r = Robot(cfg.robot)
    q, vm = _flight_state(r, cfg)
    M, E = np.array(r.f_mass_matrix(q)), np.array(r.f_jacobian["stance"](q))
    kkt = np.block([[M, -E.T], [E, np.zeros((3, 3))]])
    sol = np.linalg.solve(kkt, np.r_[M @ vm, np.zeros(3)])
    vp, lam, loss = r.impact(q, vm)
    assert np.allclose(vp, sol[:5], rtol=1e-12, atol=1e-12) and np.allclose(lam, sol[5:], rtol=1e-12, atol=1e-12)
    assert np.abs(E @ vp).max() < 1e-12
    dv = vm - vp
    K = lambda v: 0.5 * v @ M @ v      # noqa: E731
    assert loss == pytest.approx(0.5 * dv @ M @ dv, rel=1e-12)
    assert loss == pytest.approx(K(vm) - K(vp), rel=1e-9)
    assert loss > 0


def test_the_rotor_inertia_is_gamma_squared_j_on_the_joints():
    cfg = load_config(CONFIGS / "model_a.yaml")
    J = 2.3e-6
    r0 = Robot(cfg.robot)
    r1 = Robot(dataclasses.replace(cfg.robot, motor=dataclasses.replace(cfg.robot.motor, rotor_inertia=J)))
    q, dq = _flight_state(r0, cfg)
    dM = np.array(r1.f_mass_matrix(q)) - np.array(r0.f_mass_matrix(q))
    expect = np.zeros((5, 5))
    for j in JOINTS:
        expect[Q[j], Q[j]] = cfg.robot.motor.gear_ratio ** 2 * J
    assert np.allclose(dM, expect, rtol=0, atol=1e-15)
    # the kinetic energy and the inverse dynamics carry it too (one M throughout)
    dK = r1.energy(q, dq)[0] - r0.energy(q, dq)[0]
    assert dK == pytest.approx(0.5 * dq @ expect @ dq, rel=1e-9)
    ddq = np.linspace(-1, 1, 5)
    d_id = np.array(r1.f_inverse_dynamics(q, dq, ddq)).ravel() - np.array(r0.f_inverse_dynamics(q, dq, ddq)).ravel()
    assert np.allclose(d_id, expect @ ddq, rtol=1e-9, atol=1e-12)


def _nlp_values(jp):
    jp.ocp.build()
    nlp = jp.ocp._nlp
    w = np.random.default_rng(0).uniform(-1, 1, nlp["x"].shape[0])
    f, g = ca.Function("fg", [nlp["x"]], [nlp["f"], nlp["g"]])(w)
    return float(f), np.array(g).ravel(), jp.ocp.lbw, jp.ocp.ubw, jp.ocp.lbg, jp.ocp.ubg


def test_the_jump_task_ignores_the_landing_keys(tmp_path):
    """problem.task: jump (the default) builds the same NLP whatever the landing section says."""
    base = load_config(quick_config(tmp_path, name="plain"))
    other = load_config(quick_config(tmp_path, name="other", landing={"objective": "peak_force",
                                                                        "apex_height_min_mm": 400,
                                                                        "stance_intervals": 7}))
    a = _nlp_values(JumpProblem(base, stance_intervals=10, flight_intervals=5))
    b = _nlp_values(JumpProblem(other, stance_intervals=10, flight_intervals=5))
    assert a[0] == b[0] and all(np.array_equal(x, y) for x, y in zip(a[1:], b[1:]))


@pytest.mark.parametrize("landing,expect", [
    ({"objective": "soft"}, "landing.objective = 'soft'"),
    ({"objective": "peak_force"}, "landing.apex_height_min_mm"),
    ({"min_duration_s": 0.7}, "landing.min_duration_s = 0.7")])
def test_bad_landing_keys_are_one_line(tmp_path, landing, expect):
    with pytest.raises(ConfigError, match=expect.replace(".", r"\.")):
        load_config(quick_config(tmp_path, landing=landing))


@pytest.fixture(scope="module")
def landed():
    cfg = coarse(load_config(CONFIGS / "model_a_land.yaml"))
    lp = LandingProblem(cfg)
    return cfg, lp, lp.solve()


def test_a_coarse_jump_and_land_optimum_holds_its_impact_and_rest(landed):
    cfg, lp, ls = landed
    assert ls.success
    d, la = ls.phase("descent"), ls.phase("landing")
    # the event's impulse is the impact map's at the descent's last state, and the landing starts from its v+
    vp, lam, loss = lp.robot.impact(d.x[-1, X.q], d.x[-1, X.dq])
    assert np.allclose(ls.impulse, lam, rtol=1e-5, atol=1e-6)
    assert np.allclose(la.x[0, X.dq], vp, rtol=1e-5, atol=1e-6)
    assert ls.impact_energy_lost() == pytest.approx(loss, rel=1e-5)
    assert ls.impulse[1] >= 0 and abs(ls.impulse[0]) <= lp.robot.mu * lp.landing_friction_factor * ls.impulse[1] + 1e-9
    # the toe landed at the ground and stays there; at rest at the end, its weight on the toe
    toe = [lp.robot.positions(q)["toe"] for q in la.x[:, X.q]]
    assert max(abs(p[1]) for p in toe) < 1e-7 and np.ptp([p[0] for p in toe]) < 1e-7
    assert np.abs(la.x[-1, X.dq]).max() < 1e-6
    assert la.z[-1, Z["stance"]["f_z"]] == pytest.approx(lp.robot.total_mass * lp.robot.g, rel=1e-6)
    # the landing costs the jump nothing it could have had: its apex is not above the apex-only optimum
    assert ls.apex_height_m <= ls.apex_only.apex_height_m * (1 + 1e-6)


def test_the_landing_energy_audit_and_replay_pass(landed):
    from jumpopt.check.landing import landing_checks, landing_numbers
    cfg, lp, ls = landed
    loss = ls.impact_energy_lost()
    out, checks = landing_checks(ls.trajectory, ls.impulse, loss, cfg)
    assert all(c["passed"] for c in checks.values()), checks
    assert out["replay_status"] == "landed"
    n = landing_numbers(ls.trajectory, ls.impulse, loss)
    shares = n["shares_of_landing_energy"]
    # the landing's energy from the robot's own energies here: K just before the touchdown plus the height the
    # CoG then sinks to rest; the impact's share is the plan's own loss over it, the spring's its energy change
    d, la = ls.phase("descent"), ls.phase("landing")
    K_td, U_td, Us_td = (float(v) for v in lp.robot.f_energy(d.x[-1, X.q], d.x[-1, X.dq]))
    K_r, U_r, Us_r = (float(v) for v in lp.robot.f_energy(la.x[-1, X.q], la.x[-1, X.dq]))
    e_land = K_td + (U_td - Us_td) - (U_r - Us_r)
    assert n["landing_energy_J"] == pytest.approx(e_land, rel=1e-6)
    assert shares["impact"] == pytest.approx(loss / e_land, rel=1e-6)
    assert shares["spring_stored"] == pytest.approx((Us_r - Us_td) / e_land, rel=1e-6)
    assert abs(shares["residual"]) < 0.01                            # the audit of the landing closes
    z0 = ls.trajectory.sample([0.0])["q"][0][Q["z_G"]]
    assert n["peak_ground_force_per_mg"] > 1.0 and n["lowest_cog_m"] < z0 + 0.1


def test_each_landing_check_can_fail(landed):
    """The gated landing checks on a broken plan: the impulse 10 % of the touchdown momentum off the replay's; the
    landing's torques 10 % stronger than its states (the audit); the descent 5 mm higher (a late touchdown)."""
    from jumpopt.check.landing import landing_checks
    cfg, lp, ls = landed
    col = ls.collocation

    def broken(**kw):
        s = dataclasses.replace(ls, collocation=dataclasses.replace(col, **kw))
        return landing_checks(s.trajectory, s.impulse, s.impact_energy_lost(), cfg)
    lam = np.asarray(col.parameters["touchdown"], float).copy()
    out, _ = landing_checks(ls.trajectory, ls.impulse, ls.impact_energy_lost(), cfg)
    lam[1] += 0.1 * out["touchdown_momentum_N_s"]
    _, c1 = broken(parameters={**col.parameters, "touchdown": lam})
    assert not c1["impulse_error_per_momentum"]["passed"] and c1["touchdown_time_error_s"]["passed"]
    phases = list(col.phases)
    phases[3] = dataclasses.replace(phases[3], u=1.1 * phases[3].u)
    _, c2 = broken(phases=phases)
    assert not c2["motion_energy_residual"]["passed"]
    phases = list(col.phases)
    phases[2] = dataclasses.replace(phases[2], x=phases[2].x.copy())
    phases[2].x[:, X["z_G"]] += 5e-3
    _, c3 = broken(phases=phases)
    assert not c3["touchdown_time_error_s"]["passed"]


@pytest.mark.slow
def test_the_soft_landing_lowers_the_peak_ground_force(landed):
    """The same jump (apex at least the max-height landing's, less 1 %) landed to minimise the peak f_z: lower
    than the max-height landing's peak, the apex held."""
    from jumpopt.check.landing import landing_numbers
    cfg, _, ls = landed
    h = ls.apex_height_m
    bound = float(ls.impulse[1])
    soft_cfg = dataclasses.replace(cfg, landing=dataclasses.replace(cfg.landing, objective="peak_force",
                                                                    apex_height_min=0.99 * h, max_impulse=bound))
    soft = LandingProblem(soft_cfg).solve(ls.apex_only)
    assert soft.success and soft.apex_height_m >= 0.99 * h - 1e-6
    peak = landing_numbers(ls.trajectory, ls.impulse, ls.impact_energy_lost())["peak_ground_force_N"]
    peak_soft = landing_numbers(soft.trajectory, soft.impulse, soft.impact_energy_lost())["peak_ground_force_N"]
    assert peak_soft < 0.9 * peak
    assert soft.impulse[1] <= bound * (1 + 1e-6)          # landing.max_impulse_N_s holds: no harder impact


@pytest.mark.slow
def test_the_force_rate_objective_lowers_the_force_rate(landed):
    """landing.objective force_rate (the collocation layer's rate cost on f_z / m g over the landing): the same
    jump's landing with a lower integral of (df_z/dt)^2 and a lower peak rate than the max-height landing's."""
    from jumpopt.check.landing import landing_numbers
    cfg, _, ls = landed
    h = ls.apex_height_m
    soft_cfg = dataclasses.replace(cfg, landing=dataclasses.replace(cfg.landing, objective="force_rate",
                                                                    apex_height_min=0.99 * h,
                                                                    max_impulse=float(ls.impulse[1])))
    soft = LandingProblem(soft_cfg).solve(ls.apex_only)
    assert soft.success and soft.apex_height_m >= 0.99 * h - 1e-6

    def rate_integral(s):
        ps = s.phase("landing")
        fz, t = ps.z[:, Z["stance"]["f_z"]], ps.t
        return float(np.sum(np.diff(fz) ** 2 / np.diff(t)))
    assert rate_integral(soft) < 0.5 * rate_integral(ls)
    rate = landing_numbers(ls.trajectory, ls.impulse, ls.impact_energy_lost())["peak_force_rate_N_per_s"]
    rate_soft = landing_numbers(soft.trajectory, soft.impulse, soft.impact_energy_lost())["peak_force_rate_N_per_s"]
    assert rate_soft < rate
