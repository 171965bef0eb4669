"""The code-health fixes: one layout, one objective, one source of defaults, and each correctness fix
found by reading (each test fails on the code before the fix)."""

import json
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from jumpopt import Robot, load_config
from jumpopt.config.schema import Config, ConfigError, load_config_dict
from jumpopt.jump.objective import failed_trial_objective, objective_function, objective_value, worst_jump_objective
from jumpopt.robot.layout import DIFFERENTIAL, STATE_NAMES, X, Z
from jumpopt.robot.model import cog_polar

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "jumpopt"
CONFIGS = ROOT / "configs"


# ------------------------------------------------------------------------------------------------
# 1. the layout, once
# ------------------------------------------------------------------------------------------------

#: integer indices or slices into a variable vector (x[8], x0[3], z[5:8], q[1]) or a column block of
#: samples ([:, 1], [:, 3:5]); a row index (a time sample, s["q"][0], x_st[-1]) is not a layout index
INDEX = re.compile(r"\b(x|xf|x0|q|dq|z|u|f|tau|e\.x0|e\.xf)\[\d+(:\d*)?\]|\[:, \d+(:\d*)?\]")


def test_no_integer_index_into_the_jump_variables_outside_the_layout():
    hits = []
    for p in SRC.rglob("*.py"):
        if p.name == "layout.py" or p.parent.name == "collocation":     # the generic layer has no jump layout
            continue
        for n, line in enumerate(p.read_text().splitlines(), 1):
            if INDEX.search(line.split("#")[0]):
                hits.append(f"{p.name}:{n}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_state_names_are_written_once():
    listed = [p.name for p in SRC.rglob("*.py") if p.name != "layout.py"
              and re.search(r'"x_G",\s*"z_G",\s*"phi"|"dtheta1",\s*"dtheta2"', p.read_text())]
    assert listed == [], listed
    assert STATE_NAMES[X["dz_G"]] == "dz_G" and len(X) == 10
    assert Z["stance"]["f_z"] == 6 and Z["flight"]["f_guide"] == 5
    assert [STATE_NAMES[i] for i in DIFFERENTIAL["stance"]] == ["theta1", "theta2", "dtheta1", "dtheta2"]


def _hand_inclination(cfg, phi, th1, th2) -> float:
    """beta [rad] of eqs (11)-(13), (43)-(45) by hand: the toe hangs from the hip by the thigh plus the
    foot past the parallel link's offset (length A, angle phi + theta1) and the shin (length B, angle
    phi + theta1 - theta2), each link along (sin a, -cos a); beta = atan2(x_toe - x_hip, z_hip - z_toe)."""
    L = cfg.robot.links
    A, B = L.thigh.length + L.foot.length - cfg.robot.parallel_link_offset, L.shin.length
    a1, a2 = phi + th1, phi + th1 - th2
    return float(np.arctan2(A * np.sin(a1) + B * np.sin(a2), A * np.cos(a1) + B * np.cos(a2)))


def test_jump_solution_named_accessors(coarse_a):
    """Each accessor against the raw decision vector w, read by the NLP's own layout and the paper's
    variable order written out here (q = [x_G, z_G, phi, theta1, theta2], eq. 28; u = [tau1, tau2];
    stance z = [ddq (5), f_x, f_z, f_guide]), and the apex inclination by hand."""
    jp, js = coarse_a
    w = np.asarray(js.collocation.w, float).ravel()
    (ls, lf), (ps, pf) = jp.ocp.layout.phases, jp.ocp.phases
    xs, xf = w[ls.x] * ps.x_scale, w[lf.x] * pf.x_scale
    us, zs = w[ls.u] * ps.u_scale, w[ls.z] * ps.z_scale
    T1, T2 = float(w[ls.T][0]), float(w[lf.T][0])
    assert js.apex_height_m == xf[-1, 1]
    assert js.takeoff_time_s == pytest.approx(T1, abs=1e-15) and js.apex_time_s == pytest.approx(T1 + T2, abs=1e-15)
    np.testing.assert_array_equal(js.state("theta1"), np.concatenate([xs[:, 3], xf[:, 3]]))
    np.testing.assert_array_equal(js.state("dz_G"), np.concatenate([xs[:, 6], xf[:, 6]]))
    np.testing.assert_array_equal(js.control("tau2"), np.concatenate([us[:, 1], w[lf.u][:, 1] * pf.u_scale[1]]))
    np.testing.assert_array_equal(js.algebraic("stance", "f_z"), zs[:, 6])
    assert js.times()[0] == 0.0 and js.times()[-1] == pytest.approx(T1 + T2, abs=1e-15)
    assert xs[0, 3] == pytest.approx(jp.cfg.initial_posture.hip, abs=1e-9)          # the start posture
    assert zs[-1, 6] == pytest.approx(0.0, abs=1e-9)                                # f_z = 0 at takeoff
    assert js.inclination_deg == pytest.approx(np.degrees(_hand_inclination(jp.cfg, *xf[-1, 2:5])), abs=1e-10)
    assert js.collocation is js.trajectory.solution and jp.ocp.phases[0].name == "stance"


def test_objective_is_one_casadi_function_used_numerically_and_symbolically(cfg_a):
    import casadi as ca
    F = objective_function(cfg_a.problem.objective)
    h, b = ca.SX.sym("h"), ca.SX.sym("b")
    expr = F(h, b)
    num = ca.Function("e", [h, b], [expr])(0.6, 3.0)
    assert float(num) == pytest.approx(objective_value(cfg_a.problem.objective, 0.6, 3.0))
    assert objective_value(cfg_a.problem.objective, 0.6, 3.0) == pytest.approx(0.8 * 0.4 + 0.2 * 9 / 8100)
    for mod in ("baseline/shooting.py", "check/metrics.py"):
        assert "jumpopt.jump.problem" not in (SRC / mod).read_text(), mod


def test_inclination_numeric_equals_the_function(cfg_a, robot_a):
    """beta at postures with known answers: a straight knee puts the toe on the thigh's line (beta =
    phi + theta1); the thigh horizontal forward with the shin vertical puts the toe A ahead of and B
    below the hip (beta = atan(A / B) = 60.3 deg for A = 0.158 m, B = 0.09 m), mirrored when bent back; a
    generic posture against the hand geometry."""
    L = cfg_a.robot.links
    A, B = L.thigh.length + L.foot.length - cfg_a.robot.parallel_link_offset, L.shin.length
    assert (A, B) == pytest.approx((0.158, 0.09), abs=1e-12)

    def beta(phi, th1, th2):
        return robot_a.inclination(robot_a.posture_q(phi, th1, th2))
    assert beta(0.2, 0.4, 0.0) == pytest.approx(0.6, abs=1e-14)
    assert beta(0.0, np.pi / 2, np.pi / 2) == pytest.approx(np.arctan(A / B), abs=1e-14)
    assert beta(0.3, np.pi / 2 - 0.3, np.pi / 2) == pytest.approx(np.arctan(A / B), abs=1e-14)
    assert beta(0.0, -np.pi / 2, -np.pi / 2) == pytest.approx(-np.arctan(A / B), abs=1e-14)
    assert beta(0.2, 0.4, 1.3) == pytest.approx(_hand_inclination(cfg_a, 0.2, 0.4, 1.3), abs=1e-14)


def test_one_posture_solver(robot_a):
    text = "".join(p.read_text() for p in SRC.rglob("*.py"))
    assert text.count("brentq(") == 1
    q = robot_a.posture_with_toe_at(0.01, 1.4, hip=0.5, bracket=(-1.2, 1.2))
    p = robot_a.positions(q)
    assert p["toe"][0] - p["hip"][0] == pytest.approx(0.01, abs=1e-12) and p["toe"][1] == pytest.approx(0, abs=1e-12)
    with pytest.raises(ValueError, match="exactly one"):
        robot_a.posture_with_toe_at(0.0, 1.4)


def test_no_private_names_across_modules():
    private_use = re.compile(r"\b\w+\._(?!_)\w+")
    hits = []
    files = list(SRC.rglob("*.py")) + list((ROOT / "benchmarks").glob("*.py")) + list((ROOT / "examples").glob("*.py"))
    for p in files:
        for n, line in enumerate(p.read_text().splitlines(), 1):
            code = line.split("#")[0]
            for m in private_use.finditer(code):
                owner = m.group(0).split(".")[0]
                if owner not in ("self", "cls", "ca", "np", "os", "sys", "yaml", "exc", "loader", "ph", "sim"):
                    hits.append(f"{p.name}:{n}: {m.group(0)}")
    assert not hits, hits


# ------------------------------------------------------------------------------------------------
# 3. one source of defaults
# ------------------------------------------------------------------------------------------------

def _defaults_of(cls, prefix=""):
    import dataclasses
    out = {}
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        key = f"{prefix}{f.metadata['key']}"
        if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING:
            out[key] = f
    return out


def test_base_yaml_sets_no_key_that_has_a_default():
    """Defaults live in the dataclasses; base.yaml holds only what the paper or an inference gives
    the robot. A key in base.yaml that also has a default could drift from it."""
    import dataclasses

    from jumpopt.config import schema as C
    raw = yaml.safe_load((CONFIGS / "base.yaml").read_text())

    def walk(cls, data, path):
        hits = []
        fields = {f.metadata["key"]: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
        for k, v in data.items():
            f = fields[k]
            has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            tp = C.typing.get_type_hints(cls)[f.name]
            tp, _ = C.unwrap_optional(tp)
            if dataclasses.is_dataclass(tp) and isinstance(v, dict) and (not has_default or f.default is None):
                hits += walk(tp, v, f"{path}{k}.")
            elif has_default and f.default is not None and k != "name":
                hits.append(f"{path}{k}")
        return hits
    assert walk(Config, raw, "") == []


def test_a_partial_mapping_gives_the_yaml_problem():
    raw = yaml.safe_load((CONFIGS / "base.yaml").read_text())
    partial = {k: raw[k] for k in ("name", "robot", "initial_posture")}
    a, b = load_config(CONFIGS / "base.yaml"), load_config_dict(partial)
    for section in ("problem", "solver", "verification", "baseline", "statics"):
        assert getattr(a, section) == getattr(b, section), section
    assert a.problem.stance_intervals == 80 and a.problem.midpoint_control_weight == 0.1
    assert a.problem.friction_safety_factor == 0.9 and a.solver.ipopt["mu_strategy"] == "monotone"


def test_config_reference_is_generated_and_current():
    from jumpopt.config.reference import reference_markdown
    doc = (ROOT / "docs" / "config-reference.md").read_text()
    assert doc == reference_markdown()
    assert "flight_torque_regularization_per_Nm2_s" in doc and "max_replay_height_error_percent" in doc


# ------------------------------------------------------------------------------------------------
# 4. correctness fixes
# ------------------------------------------------------------------------------------------------

def test_failed_trial_never_beats_a_jump_for_either_objective(cfg_a):
    import dataclasses
    for kind in ("paper", "height"):
        ob = dataclasses.replace(cfg_a.problem.objective, kind=kind)
        best_failure = failed_trial_objective(ob, 5.0)             # a failure that flew high
        worst_jump = objective_value(ob, 0.05, 89.0)                # a poor but real jump
        assert best_failure > worst_jump >= -np.inf, kind
        assert best_failure > worst_jump_objective(ob)
        assert failed_trial_objective(ob, 0.2) > failed_trial_objective(ob, 0.3)   # a slope towards jumping


def test_energy_balance_trapezoidal_branch(robot_a):
    """The branch for a trajectory without a collocation solution (shooting) integrates the actuator
    power by the trapezoidal rule (scipy's, on NumPy 1 and 2): on a known power history it gives the
    known work, split at takeoff. tau = (1, 2) Nm, joint rates (t, 3t): W = int (t + 6 t) dt = 3.5 T^2."""
    from jumpopt.check.verify import _power_quadrature
    from jumpopt.jump.trajectory import JumpTrajectory
    from jumpopt.robot.layout import Q, U

    def sampler(ts, phases):
        n = len(ts)
        q, dq, tau = np.zeros((n, len(Q))), np.zeros((n, len(Q))), np.zeros((n, len(U)))
        dq[:, Q["theta1"]], dq[:, Q["theta2"]] = ts, 3 * ts
        tau[:, U["tau1"]], tau[:, U["tau2"]] = 1.0, 2.0
        return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": np.zeros((n, 3)),
                "phase": phases}
    traj = JumpTrajectory(robot_a, 0.2, 0.5, sampler, "test")
    W, Wp = _power_quadrature(traj, 2000, 2000)
    assert W == pytest.approx(3.5 * 0.5 ** 2, rel=1e-3) and Wp == pytest.approx(W)
    assert "np.trapezoid" not in (SRC / "check" / "verify.py").read_text()


def test_last_index_equal_to_degree_is_refused(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text(f"extends: {CONFIGS / 'model_a.yaml'}\nbaseline: {{degree: 3, last_index: 3, fixed_start_points: 1,"
                 " fixed_end_points: 1}\n")
    with pytest.raises(ConfigError, match="baseline.last_index = 3: expected N > n"):
        load_config(p)


def test_cog_angle_at_zero_x_follows_the_sign_of_z():
    for z in (-5e-3, 5e-3):
        lg, psi = cog_polar(0.0, z)
        lg_e, psi_e = cog_polar(1e-15, z)
        assert lg == pytest.approx(lg_e) and psi == pytest.approx(psi_e)
    assert cog_polar(0.0, 0.0) == (0.0, 0.0)


def test_library_leaves_the_matplotlib_backend_alone():
    code = ("import matplotlib; matplotlib.use('svg'); import jumpopt.plots.jump, jumpopt.plots.statics, "
            "jumpopt.app.solve, jumpopt.app.compare; print(matplotlib.get_backend())")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.strip() == "svg", r.stderr[-500:]


@pytest.mark.slow
def test_multistart_leaves_sigint_alone_and_stops_on_request(cfg_a):
    import dataclasses

    from jumpopt.baseline.shooting import multistart
    cfg = dataclasses.replace(cfg_a, baseline=dataclasses.replace(cfg_a.baseline, max_simulations_per_start=3))
    seen = []
    before = signal.getsignal(signal.SIGINT)
    res, interrupted = multistart(cfg, 5, 1, 0, progress=False,
                                  on_result=lambda r: seen.append(signal.getsignal(signal.SIGINT)),
                                  should_stop=lambda: len(seen) >= 2)
    assert interrupted and len(res) == 2 and all(h is before for h in seen)
    assert signal.getsignal(signal.SIGINT) is before
    import jumpopt.baseline.shooting as S
    assert not hasattr(S, "_STOP")


def test_codegen_leaves_the_cwd_alone(tmp_path, monkeypatch):
    import os

    import casadi as ca

    from jumpopt.collocation.codegen import compiled_nlpsol
    x = ca.MX.sym("x", 2)
    monkeypatch.setattr(os, "chdir", lambda *_: (_ for _ in ()).throw(AssertionError("chdir called")))
    solver, info = compiled_nlpsol({"x": x, "f": ca.sumsqr(x - 1), "g": x[0] + x[1]},
                                   {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}, tmp_path, log=None)
    assert info["compiled"] and np.allclose(np.array(solver(x0=[0, 0], lbg=-10, ubg=10)["x"]).ravel(), 1, atol=1e-6)


@pytest.mark.parametrize("opts,expect", [({"tolx": 1e-6}, "unknown (did you mean tol"),
                                         ({"max_iter": 2.5}, "an integer"),
                                         ({"tol": -1}, "a number > 0"),
                                         ({"mu_strategy": "fast"}, "one of monotone, adaptive")])
def test_ipopt_options_checked_against_ipopt(tmp_path, opts, expect):
    p = tmp_path / "c.yaml"
    p.write_text(f"extends: {CONFIGS / 'model_a.yaml'}\nsolver: {{ipopt: {json.dumps(opts)}}}\n")
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    msg = str(ei.value)
    assert f"solver.ipopt.{next(iter(opts))}" in msg and expect in msg and "\n" not in msg


def _min_time_phase(N=20):
    import casadi as ca

    from jumpopt.collocation import Ends, MultiPhaseProblem, Phase  # noqa: F401
    x, u, z = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("z", 0)
    dyn = ca.Function("di", [x, u, z], [ca.vertcat(x[1], u)])
    ph = Phase("p", dyn, N, (0.1, 10.0), linear_controls=False)     # free midpoints: the switch exact
    ph.bound_controls(-1, 1)
    ph.add_boundary(lambda e: ca.vertcat(e.x0, e.xf - ca.DM([1, 0])), 0, 0)
    prob = MultiPhaseProblem()
    prob.add_phase(ph)
    prob.set_objective(lambda ends: ends[0].T)
    return prob, ph


def test_changing_a_phase_after_the_build_rebuilds_the_nlp():
    from jumpopt.collocation import Guess
    prob, ph = _min_time_phase()
    g = [Guess(2.0, np.linspace(0, 1, 3), np.zeros((3, 2)), np.zeros((3, 1)), np.zeros((3, 0)))]
    s1 = prob.solve(g)
    assert s1.phases[0].T == pytest.approx(2.0, rel=1e-6)              # bang-bang, |u| <= 1
    ph.bound_controls(-0.25, 0.25)                                      # changed after the build
    s2 = prob.solve(g)
    assert s2.phases[0].T == pytest.approx(4.0, rel=1e-6)
    ph.add_path(lambda x, u, z: x[1], -np.inf, 0.4, where="everywhere")
    assert prob.solve(g).phases[0].T > 4.0


def test_a_guess_outside_the_bounds_is_reported():
    from jumpopt.collocation import Guess
    prob, ph = _min_time_phase()
    g = [Guess(2.0, np.linspace(0, 1, 3), np.zeros((3, 2)), np.full((3, 1), 5.0))]   # u = 5, bound 1
    with pytest.warns(UserWarning, match="outside their bounds"):
        sol = prob.solve(g)
    assert sol.info["guess_clipped"] > 0


def test_warm_start_options_only_for_a_solution(coarse_a):
    jp, js = coarse_a
    again = jp.solve(js)
    assert again.collocation.info["ipopt_options"].get("mu_init") == jp.cfg.solver.warm_start_ipopt["mu_init"]
    given = jp.solve(jp.structured_guess("deep"))
    assert "mu_init" not in given.collocation.info["ipopt_options"]


def test_path_constraint_where_is_one_choice():
    prob, ph = _min_time_phase()
    with pytest.raises(ValueError, match="where = 'somewhere'"):
        ph.add_path(lambda x, u, z: x[1], -1, 1, where="somewhere")
    import inspect
    assert list(inspect.signature(ph.add_path).parameters) == ["fn", "lb", "ub", "name", "where"]


def test_non_finite_values_are_written_explicitly(tmp_path):
    from jumpopt.app.atomic_files import write_json
    write_json(tmp_path / "a.json", {"ratio": float("inf"), "n": float("nan"), "ok": 1.0, "m": -np.inf})
    d = json.loads((tmp_path / "a.json").read_text())
    assert d == {"ratio": "inf", "n": "nan", "ok": 1.0, "m": "-inf"}


def test_an_infinite_torque_ratio_fails_its_check():
    from jumpopt.check.verify import _at_most
    assert not _at_most("torque_ratio", float("inf"), 1.001).passed
    assert _at_most("torque_ratio", 1.0, 1.001).passed


def test_robot_model_knows_nothing_about_nlps():
    text = (SRC / "robot" / "model.py").read_text()
    assert "jumpopt.collocation" not in text and "nlpsol" not in text and "jumpopt.jump" not in text
    assert "Robot" in dir(__import__("jumpopt")) and Robot


def test_a_guess_that_fails_verification_yields_to_one_that_passes(coarse_a, tmp_path, monkeypatch):
    """The best objective whose verification fails is no result: solve_into takes the best guess
    that passes, and the summary names the one it rejected (the verdict forced here)."""
    import jumpopt.app.solve as cmd
    from jumpopt.check.verify import Check, Verification
    jp, js = coarse_a
    other = jp.solve("medium")
    js.runners_up = [other]

    def fake_verify(traj, config, thresholds=None):
        ok = traj is other.trajectory
        return Verification({"resim_status": "apex"}, [Check("replay_height_error", 0.0 if ok else 0.5, 0.02, ok)])
    monkeypatch.setattr(cmd, "verify", fake_verify)
    monkeypatch.setattr(cmd, "solve_jump", lambda *a, **k: (jp, js))
    monkeypatch.setattr(cmd, "print_summary", lambda s: None)
    run = cmd.solve_into(tmp_path, jp.cfg, progress=False)
    assert run.solution is other and run.verification.passed and run.exit_status == 0
    assert run.summary["winning_guess"] == "medium"
    assert [g["guess"] for g in run.summary["guesses_failing_verification"]] == ["deep"]
    js.runners_up = []
