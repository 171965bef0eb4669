"""The jump NLP: construction for every config, and a coarse solve checked point by point."""

import copy
import dataclasses
import json
import os
import shutil
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.check.verify import check_resampled, energy_balance
from jumpopt.jump import constraints as C
from jumpopt.jump.problem import JumpProblem
from jumpopt.robot.layout import X, Z
from jumpopt.robot.motor import joint_torque_limits, motor_speeds

from .conftest import COARSE, CONFIGS
from .helpers import quick_config


@pytest.mark.parametrize("name", sorted(p.name for p in CONFIGS.glob("*.yaml")))
def test_nlp_builds_for_every_config(name):
    """Each config's NLP holds that config: two phases (stance, flight) on the config's mesh; at every
    point the joint bounds are its ranges less its margin, the torque its flat top gamma x 0.8 x peak
    (a design quantity is a constant here: only ``jumpopt design`` frees it); f_z >= its contact margin
    in stance and f_z = f_x = 0 at takeoff; the spring in the dynamics exactly where the config has one
    (base and Model A; Model B has none): the stance residual at
    rest at the start posture differs from a spring-less twin's by the spring's joint torques
    f_s (-r1, r2), f_s = k dl + f_pre, dl = r1 (theta10 - theta1) + r2 (theta2 - theta20) (eq. 1-2)."""
    from jumpopt.collocation.phase import call
    cfg = load_config(CONFIGS / name)
    jp = JumpProblem(cfg, stance_intervals=8, flight_intervals=4)
    jp.ocp.build()
    lay, ocp = jp.ocp.layout, jp.ocp
    # HS: 2N + 1 points per phase; stance z = [a (5), f (3)], flight z = [a (5), f_guide]
    expected = (1 + 17 * (10 + 2 + 8)) + (1 + 9 * (10 + 2 + 6)) + len(lay.p)
    assert lay.n_w == expected
    assert lay.phases[0].x.shape == (17, 10) and lay.phases[1].z.shape == (9, 6)
    assert [ph.name for ph in ocp.phases] == ["stance", "flight"]
    assert [ph.intervals for ph in JumpProblem(cfg, robot=jp.robot).ocp.phases] == [cfg.problem.stance_intervals,
                                                                                    cfg.problem.flight_intervals]
    pr, jn = cfg.problem, cfg.robot.joints
    assert np.degrees([jn.hip.min, jn.hip.max, jn.knee.min, jn.knee.max]) == pytest.approx([-110, 102, 39, 129])
    lo = np.array([jn.hip.min, jn.knee.min]) + pr.joint_limit_margin
    hi = np.array([jn.hip.max, jn.knee.max]) - pr.joint_limit_margin
    for ph, pl in zip(ocp.phases, lay.phases):
        th = pl.x[:, X.joints]
        np.testing.assert_allclose(ocp.lbw[th] * ph.x_scale[X.joints], np.broadcast_to(lo, th.shape), rtol=1e-12)
        np.testing.assert_allclose(ocp.ubw[th] * ph.x_scale[X.joints], np.broadcast_to(hi, th.shape), rtol=1e-12)
        top = 5 * 0.8 * 0.66                           # gamma x margin x peak of base.yaml: 2.64 N m
        np.testing.assert_allclose(ocp.ubw[pl.u] * ph.u_scale, top, rtol=1e-12)
        np.testing.assert_allclose(ocp.lbw[pl.u] * ph.u_scale, -top, rtol=1e-12)
    st, ps = lay.phases[0], ocp.phases[0]
    fz, fx = st.z[:, Z["stance"]["f_z"]], st.z[:, Z["stance"]["f_x"]]
    sz = ps.z_scale[Z["stance"]["f_z"]]
    np.testing.assert_allclose(ocp.lbw[fz[:-1]] * sz, pr.min_normal_force, rtol=1e-12)
    assert pr.min_normal_force == (10.0 if "robust" in name else 1.0)
    assert ocp.lbw[fz[-1]] == ocp.ubw[fz[-1]] == 0.0 and ocp.lbw[fx[-1]] == ocp.ubw[fx[-1]] == 0.0
    # the spring, through the NLP's own stance residual: M a + H + G - B u - E^T f at rest, a = u = f = 0
    from jumpopt.robot.model import Robot
    q0 = jp.robot.initial_q(cfg.initial_posture)
    x0, p0 = np.concatenate([q0, np.zeros(len(q0))]), np.concatenate([pa.guess for pa in ocp.parameters] or [[]])
    res = np.array(call(ps.algebraic, x0, np.zeros(2), np.zeros(len(Z["stance"])), 0.0, p0)).ravel()[:len(q0)]
    bare = Robot(dataclasses.replace(cfg.robot, spring=None))
    G = np.array(bare.f_inverse_dynamics(q0, np.zeros(len(q0)), np.zeros(len(q0)))).ravel()
    spring = np.zeros(len(q0))
    no_spring = name.startswith("model_b")
    assert (cfg.robot.spring is None) == no_spring and jp.robot.has_spring != no_spring
    if cfg.robot.spring is not None:
        sp = cfg.robot.spring
        th1, th2 = cfg.initial_posture.hip, cfg.initial_posture.knee
        dl = sp.hip_pulley_radius * (sp.hip_natural_angle - th1) + sp.knee_pulley_radius * (th2 - sp.knee_natural_angle)
        assert dl == pytest.approx(0.0119, abs=1e-4)            # taut: 60 x the smoothing width
        fs = sp.stiffness * dl + sp.pretension
        spring[X.joints] = fs * np.array([-sp.hip_pulley_radius, sp.knee_pulley_radius])
    np.testing.assert_allclose(res - G, spring, rtol=2e-4, atol=1e-12)


@pytest.mark.parametrize("sch,points", [("trapezoidal", 1), ("radau-3", 3)])
def test_nlp_builds_for_other_schemes(cfg_a, sch, points):
    """The jump transcribes with every scheme: s N + 1 points per phase."""
    jp = JumpProblem(cfg_a, stance_intervals=8, flight_intervals=4, scheme=sch)
    jp.ocp.build()
    lay = jp.ocp.layout
    assert lay.phases[0].x.shape == (points * 8 + 1, 10) and lay.phases[1].x.shape == (points * 4 + 1, 10)
    assert lay.phases[0].g_between.shape[0] == 8


def test_margins_and_graded_mesh_reach_the_nlp(cfg_a):
    """The joint ranges stop joint_limit_margin inside the stops; the cone uses the safety factor;
    the flight mesh is geometric with the configured last/first ratio."""
    pr = cfg_a.problem
    assert pr.joint_limit_margin > 0 and pr.friction_safety_factor < 1 and pr.flight_mesh_ratio > 1
    jp = JumpProblem(cfg_a, stance_intervals=8, flight_intervals=4)
    jp.ocp.build()
    P = jp.ocp
    for ph, lay in zip(P.phases, P.layout.phases):
        th = lay.x[1:-1, 3:5]
        assert np.allclose(P.lbw[th] * ph.x_scale[X.joints], jp.robot.joint_min + pr.joint_limit_margin)
        assert np.allclose(P.ubw[th] * ph.x_scale[X.joints], jp.robot.joint_max - pr.joint_limit_margin)
    h = P.phases[1].fractions
    assert h[-1] / h[0] == pytest.approx(pr.flight_mesh_ratio)
    # the cone rows: f_x - k mu f_z <= 0 with k the safety factor
    z = ca.DM([0, 0, 0, 0, 0, 1.0, 1.0, 0])
    cone = next(c for c in P.phases[0].path if c.name == "friction cone")
    row = np.array(cone.fn(ca.DM.zeros(10), ca.DM.zeros(2), z)).ravel()
    assert row[0] == pytest.approx(1 - pr.friction_safety_factor * jp.robot.mu)
    # the contact margin is a bound on f_z (f_z = 0 at takeoff), the midpoint weight reaches the phases
    fz = P.layout.phases[0].z[:, C.F_Z]
    assert np.allclose(P.lbw[fz[:-1]] * P.phases[0].z_scale[C.F_Z], pr.min_normal_force)
    assert P.lbw[fz[-1]] == 0 and P.ubw[fz[-1]] == 0
    assert pr.midpoint_control_weight > 0
    assert all(ph.midpoint_control_weight == pr.midpoint_control_weight for ph in P.phases)


def test_envelope_row_is_both_back_emf_lines(cfg_a):
    """The NLP's one two-sided envelope row per joint is eqs (40)-(41): inside exactly where
    joint_torque_limits says so, on a grid over the (speed, torque) plane."""
    m = cfg_a.robot.motor
    w_n = motor_speeds(m)[1] / m.gear_ratio
    expr_lb_ub = C.motor_envelope(m)
    for w in np.linspace(-w_n, w_n, 23):
        lo, hi = joint_torque_limits(m, w)
        for tau in np.linspace(-6, 6, 49):
            x = ca.DM.zeros(10)
            x[8] = w
            fn, lb, ub = expr_lb_ub[0]
            r = float(fn(x, ca.DM([tau, 0]), ca.DM.zeros(8)))
            flat = abs(tau) <= m.gear_ratio * m.max_motor_torque
            assert (lb <= r <= ub and flat) == (lo - 1e-12 <= tau <= hi + 1e-12), (w, tau)


def test_guess_is_kinematically_consistent(cfg_a):
    jp = JumpProblem(cfg_a, stance_intervals=8, flight_intervals=4)
    for kind in ("shallow", "medium", "deep"):
        g = jp.structured_guess(kind)
        for q in g[0].x[:, X.q]:
            p = jp.robot.positions(q)
            assert np.allclose([p["toe"][0], p["toe"][1], p["hip"][0]], jp.g0, atol=1e-10)


def test_coarse_solve_satisfies_constraints_at_points(coarse_a, cfg_a):
    jp, js = coarse_a
    assert js.success, js.collocation.status
    st, fl = js.collocation.phases
    r = jp.robot
    for q in st.x[:, X.q]:                                  # toe held at position level: no drift
        p = r.positions(q)
        assert np.allclose([p["toe"][0], p["toe"][1], p["hip"][0]], jp.g0, atol=1e-8)
    fx, fz = st.z[:, Z["stance"]["f_x"]], st.z[:, Z["stance"]["f_z"]]
    assert fz.min() >= -1e-8 and np.all(np.abs(fx) <= r.mu * fz + 1e-8)
    assert abs(fz[-1]) < 1e-9                              # f_z = 0 at takeoff
    assert abs(fl.x[-1, X["dz_G"]]) < 1e-8                         # apex: dz_G = 0
    # IPOPT relaxes bounds by bound_relax_factor (1e-8) x max(1, |bound|): allow that much
    tol = 1e-8 * 2 * max(1.0, cfg_a.robot.motor.max_joint_torque)
    for ph in (st, fl):
        assert np.all(np.abs(ph.u) <= cfg_a.robot.motor.max_joint_torque + tol)
        assert np.all(ph.x[:, X.joints] >= r.joint_min - tol) and np.all(ph.x[:, X.joints] <= r.joint_max + tol)
    # continuity at takeoff and a real jump
    assert np.allclose(st.x[-1], fl.x[0])
    assert fl.x[-1, X["z_G"]] > st.x[0, X["z_G"]] + 0.2


def test_coarse_solve_between_points_and_energy(coarse_a):
    """check_resampled's forces are the forward dynamics at the resampled (q, dq, tau). At the NLP's
    nodes (where the interpolant is the point values) it must report the known answers of the NLP's own
    forces and controls: the cone's ratio max |f_x| / (mu f_z) over f_z >= 5 N (0.663), f_z = 0 at
    the takeoff row, the flat top |tau| = 0.8 x peak the optimum rides (ratio 1 - 2e-7), the toe where the
    NLP holds it. Between the points (the 2000 + 1000 resample) it measures what the points miss:
    the cone's ratio reaches 0.848 (the inner points' largest is 0.760), still inside the NLP's 0.9
    safety factor; the toe drifts by 1e-5 m; the torque stays on the flat top (ratio 1 - 1e-7)."""
    jp, js = coarse_a
    tr, st = js.trajectory, js.stance
    nodes = st.t[::2]                                  # Hermite-Simpson: node, midpoint, node, ...
    f, u = st.z[::2][:, Z["stance"].forces], st.u[::2]
    fx, fz = f[:, 0], f[:, 1]
    mu, top = tr.robot.mu, jp.cfg.robot.motor.max_joint_torque        # gamma x 0.8 x peak
    loaded = fz >= 5.0
    at_nodes = copy.copy(tr)
    at_nodes.grid = lambda n_stance, n_flight: nodes
    chk = check_resampled(at_nodes)
    assert chk["max_friction_ratio"] == pytest.approx(np.max(np.abs(fx[loaded]) / (mu * fz[loaded])), abs=1e-9)
    assert chk["max_friction_ratio"] == pytest.approx(0.6634, abs=1e-4)
    assert fz[-1] == 0.0 and chk["min_normal_force_N"] == pytest.approx(0.0, abs=1e-8)
    assert chk["max_torque_ratio"] == pytest.approx(np.max(np.abs(u)) / top, abs=1e-9)
    assert 1 - 1e-6 < chk["max_torque_ratio"] <= 1.0
    assert chk["max_toe_drift_m"] < 1e-12 and chk["joint_range_violation_rad"] == 0.0

    chk = check_resampled(tr)
    f_all = st.z[:, Z["stance"].forces]
    inner = f_all[f_all[:, 1] >= 5.0]
    assert np.max(np.abs(inner[:, 0]) / (mu * inner[:, 1])) == pytest.approx(0.7604, abs=1e-4)
    assert chk["max_friction_ratio"] == pytest.approx(0.8483, abs=2e-4)        # the interpolant: 0.8490
    assert chk["max_friction_ratio"] < jp.cfg.problem.friction_safety_factor == 0.9
    assert 1 - 1e-6 < chk["max_torque_ratio"] <= 1.0
    assert 1e-6 < chk["max_toe_drift_m"] < 1e-4
    assert chk["min_normal_force_N"] == pytest.approx(0.0, abs=1e-8)
    assert 0.0 < chk["min_flight_toe_height_m"] < 1e-3 and chk["joint_range_violation_rad"] == 0.0
    eb = energy_balance(js.trajectory)
    # the scheme's quadrature of the actuator power against the change of K + U (issue: under 1 %)
    assert eb["energy_residual_rel"] < 0.01, eb["energy_residual_rel"]


def test_warm_start_stays_at_the_optimum(coarse_a):
    """Restarted from its own solution, IPOPT (with solver.warm_start_ipopt) stays at that optimum
    in a fraction of the iterations (with IPOPT's defaults it wandered for 163-227 iterations)."""
    jp, js = coarse_a
    again = jp.solve(js.collocation)
    assert again.success and again.guess == "warm start"
    assert again.collocation.objective == pytest.approx(js.collocation.objective, rel=1e-6)
    assert again.collocation.iterations < 0.5 * js.collocation.iterations, (again.collocation.iterations,
                                                                      js.collocation.iterations)


def test_cli_failed_solve_writes_summary(tmp_path):
    cfg = quick_config(tmp_path, problem={**COARSE, "guesses": ["deep"]}, solver={"ipopt": {"max_iter": 3}})
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["success"] is False and "Maximum" in s["status"] and s["method"] == "collocation"
    assert "solve failed" in r.stderr and "SOLVE FAILED" in r.stdout
    r2 = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(out)],
                        capture_output=True, text=True)
    assert r2.returncode == 2 and "--force" in r2.stderr and len(r2.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_cli_solve_outputs(tmp_path):
    # at 40 + 20 the state interpolant leaves the joint ranges between the points unless held there
    cfg = quick_config(tmp_path, problem={**COARSE, "guesses": ["deep"], "joint_ranges_between_points": True})
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    s = json.loads((out / "summary.json").read_text())
    for k in ("status", "success", "method", "jump_height_m", "height_definition", "toe_clearance_m", "com_rise_m",
              "inclination_deg", "body_angle_range_deg", "takeoff_time_s", "apex_time_s", "peak_knee_torque_Nm",
              "peak_knee_total_torque_Nm", "initial_spring_energy_J", "max_spring_extension_m", "solve_time_s",
              "build_time_s", "iterations", "n_variables", "n_constraints", "verification"):
        assert k in s, k
    for k in ("resim_jump_height_m", "resim_height_error_rel", "max_friction_ratio", "max_torque_ratio",
              "energy_residual_J"):
        assert k in s["verification"], k
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header == ["t", "phase", "point", "x_G", "z_G", "phi", "theta1", "theta2", "dx_G", "dz_G", "dphi", "dtheta1",
                      "dtheta2", "tau1", "tau2", "f_x", "f_z", "spring_extension_m", "spring_force_N"]
    assert (out / "resolved_config.yaml").exists() and (out / "jump.png").stat().st_size > 20_000
    # the resolved config reloads to the same problem
    assert load_config(out / "resolved_config.yaml").problem == load_config(cfg).problem
    # an earlier result warm-starts the solve and lands on the same optimum
    out2 = tmp_path / "warm"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(out2), "--warm-start",
                        str(out), "--no-verify", "--csv-grid", "points"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    s2 = json.loads((out2 / "summary.json").read_text())
    assert s2["winning_guess"] == "warm start" and s2["outcome"] == "not verified" and s["outcome"] == "verified"
    assert s2["jump_height_m"] == pytest.approx(s["jump_height_m"], rel=1e-3)
    # and the collocation points written by --csv-grid points warm-start it too
    kinds = {row.split(",")[2] for row in (out2 / "trajectory.csv").read_text().splitlines()[1:]}
    assert kinds == {"node", "inner"}
    out3 = tmp_path / "warm2"
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(out3), "--warm-start",
                        str(out2), "--no-verify"], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    s3 = json.loads((out3 / "summary.json").read_text())
    assert s3["jump_height_m"] == pytest.approx(s["jump_height_m"], rel=1e-3)


@pytest.mark.slow
def test_model_a_jumps_higher_than_b(coarse_a, cfg_b):
    _, js_a = coarse_a
    js_b = JumpProblem(cfg_b, **COARSE).solve("deep")
    assert js_a.success and js_b.success
    assert js_a.apex_height_m > js_b.apex_height_m


@pytest.mark.slow
@pytest.mark.parametrize("model", ["model_a", "model_b", "model_a_fast", "model_b_fast"])
def test_default_config_meets_the_issue_checks(model, tmp_path):
    """The issue's "done when" at the default mesh (and the fast configs' 60 + 30 with compiled
    functions), from one structured guess: the verification passes (replay within 2 %, friction and
    torque ratios <= 1 + 1e-6 on a fine resample, energy residual under 1 %, no joint-range
    excursion), and for the default configs the doubled mesh (warm-started, as ``--refine``) moves
    the height by under 1 % (the fast configs' doubled mesh is in docs/performance.md)."""
    import dataclasses

    from jumpopt.app.solve import refine
    from jumpopt.check.verify import verify
    cfg = load_config(CONFIGS / f"{model}.yaml")
    if cfg.solver.codegen:
        if shutil.which(os.environ.get("CC", "gcc")) is None:
            pytest.skip("no C compiler")
        cfg = dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, codegen_cache_dir=str(tmp_path)))
    jp = JumpProblem(cfg)
    js = jp.solve("deep")
    assert js.success, js.collocation.status
    v = verify(js.trajectory, cfg)
    assert v.passed, v.failed_checks
    assert v["resim_status"] == "apex" and v["resim_height_error_rel"] < 0.02, v
    assert v["max_friction_ratio"] <= 1 + 1e-6 and v["max_torque_ratio"] <= 1 + 1e-6, v
    assert v["energy_residual_rel"] < 0.01, v
    assert v["joint_range_violation_rad"] == 0.0, v
    # an independent trapezoidal work-energy audit on trajectory.csv's rows closes within 1.5 %
    from jumpopt.app.atomic_files import write_csv
    from jumpopt.app.jump_files import CSV_COLUMNS, trajectory_rows

    from .test_trajectory_file import _read, work_energy_audit
    write_csv(tmp_path / "trajectory.csv", CSV_COLUMNS, trajectory_rows(js.trajectory))
    W, Wp, dE = work_energy_audit(_read(tmp_path / "trajectory.csv"), jp.robot)
    assert abs(W - dE) / Wp < 0.015, (W, dE, Wp)
    if cfg.solver.codegen:        # the doubled mesh would compile a second library (~25 s): measured in docs/
        return
    _, r = refine(cfg, jp, js)
    assert r["refined_success"] and r["refined_height_change_rel"] < 0.01, r


def test_cli_codegen_without_compiler_is_one_line(tmp_path):
    cfg = quick_config(tmp_path, problem={"stance_intervals": 4, "flight_intervals": 2, "guesses": ["deep"]},
                       solver={"codegen": True, "codegen_cache_dir": str(tmp_path / "cache")})
    env = {**os.environ, "CC": "no-such-compiler"}
    r = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, env=env)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == ["jumpopt: error: solver.codegen = true: no C compiler "
                                             "'no-such-compiler' found (set CC)"]


def _with_solver(cfg, name):
    import dataclasses
    return dataclasses.replace(cfg, solver=dataclasses.replace(cfg.solver, name=name))


@pytest.mark.slow
def test_the_jump_under_fatrop_reaches_ipopt_optimum_and_verifies(cfg_b):
    """``solver.name: fatrop`` (the same transcription in stage order, :mod:`jumpopt.collocation.stagewise`)
    on the fast configs' mesh (60 + 30 with the joint ranges held between the points, which meets the
    doubled-mesh criterion), Model B from the deep guess: FATROP converges to IPOPT's optimum (apex
    within 0.1 %; measured 1e-10) and both optima pass the same verification (replay, cone, envelope,
    energy, tracked flight). Model A on the default mesh does too (docs/fastest-path.md, a 100 s solve)."""
    import dataclasses

    from jumpopt.check.verify import verify
    out = {}
    for name in ("ipopt", "fatrop"):
        cfg = dataclasses.replace(_with_solver(cfg_b, name),
                                  problem=dataclasses.replace(cfg_b.problem, joint_ranges_between_points=True))
        jp = JumpProblem(cfg, stance_intervals=60, flight_intervals=30)
        js = jp.solve("deep")
        assert js.success, js.collocation.status
        out[name] = (jp, js)
    (_, ji), (jp, jf) = out["ipopt"], out["fatrop"]
    assert jf.collocation.status.startswith("FATROP 0")
    assert jf.apex_height_m == pytest.approx(ji.apex_height_m, rel=1e-3)
    # IPOPT's optimum on this mesh passes (test_default_config_meets_the_issue_checks[model_b_fast]); FATROP's:
    v = verify(jf.trajectory, cfg)
    assert v.passed, v.failed_checks
    # the stage-ordered NLP holds every row of the point-ordered one once, and maps w there and back
    st = jp.ocp.stage_nlp()
    assert np.array_equal(np.sort(st.g_src[st.g_src >= 0]), np.arange(jp.ocp.layout.n_g))
    w = np.random.default_rng(0).random(jp.ocp.layout.n_w)
    assert np.array_equal(st.from_stage(st.to_stage(w)), w)
