"""A periodic hop (issue 32, problem.task: hop): the energy bookkeeping on a known case, the config's checks, and
a coarse Model A hop whose period, impact, audit and replay hold, each check failing where it should."""

import dataclasses
import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from jumpopt import load_config
from jumpopt.check.hop import hop_checks
from jumpopt.collocation import Solution
from jumpopt.collocation.solution import PhaseSolution
from jumpopt.config.schema import ConfigError
from jumpopt.jump.hop import HopProblem, HopSolution, hop_energy
from jumpopt.robot.layout import U, X, Z
from jumpopt.robot.model import Robot

from .helpers import CONFIGS, quick_config

COARSE_PROBLEM = {"stance_intervals": 40, "flight_intervals": 20, "guesses": ["deep"]}
COARSE_HOP = {"descent_intervals": 15, "stance_intervals": 40}


def _phase(name, t0, T, n, x, u, nz):
    t = t0 + np.linspace(0, T, 2 * n + 1)
    return PhaseSolution(name, "hermite-simpson", n, t0, T, t, np.tile(x, (len(t), 1)), np.tile(u, (len(t), 1)),
                         np.zeros((len(t), nz)), np.zeros((len(t), len(x))))


def test_the_energy_per_hop_on_a_known_case():
    """Constant joint torques c1, c2 over a period of T = 0.6 s (three phases); the hip's rate grows linearly,
    w1(t) = a t (power c1 a t > 0, exact under the schemes' quadrature), the knee's is constant with c2 w2 < 0;
    each motor's heat (c / (gamma K_T))^2 R. Positive work c1 a T^2 / 2, negative c2 w2 T, heat the sum of both
    times T, electrical (regeneration off) int max(0, P + heat) per motor (the knee's P + heat < 0 here: none),
    the impact's loss zero (no change of rate at touchdown, the stance's first rate the descent's last), each cost
    of transport per m g h (h the fall, 0.2 m), and the audit: net work - loss - the change of K + U."""
    cfg = load_config(CONFIGS / "model_a.yaml")
    r = Robot(cfg.robot)
    m = cfg.robot.motor
    c, a, w2 = np.array([0.6, -0.1]), 20.0, 100.0
    u = np.zeros(len(U))
    u[U["tau1"]], u[U["tau2"]] = c
    x = np.zeros(len(X))
    x[X["z_G"]], x[X["dtheta2"]] = 0.3, w2
    phases = [_phase("descent", 0.0, 0.2, 4, x, u, len(Z["flight"])),
              _phase("stance", 0.2, 0.25, 5, x, u, len(Z["stance"])),
              _phase("flight", 0.45, 0.15, 3, x, u, len(Z["flight"]))]
    for ps in phases:
        ps.x[:, X["dtheta1"]] = a * ps.t
    phases[0].x[0, X["z_G"]] = 0.5                      # the apex: the fall height 0.5 - 0.3
    sol = HopSolution(Solution(phases=phases, objective=0.0, status="x", success=True, iterations=0,
                               solve_time=0.0, build_time=0.0, n_variables=0, n_constraints=0,
                               parameters={"touchdown": np.zeros(4)}), r, "test")
    e = hop_energy(sol)
    T = 0.6
    heat = (c / (m.gear_ratio * m.torque_constant)) ** 2 * m.resistance
    pos, neg = c[0] * a * T ** 2 / 2, c[1] * w2 * T
    assert c[1] * w2 + heat[1] < 0                       # the knee brakes harder than it heats: no electrical
    assert e["motor_positive_work_J"] == pytest.approx(pos, rel=1e-12)
    assert e["motor_negative_work_J"] == pytest.approx(neg, rel=1e-12)
    assert e["heat_J"] == pytest.approx(heat.sum() * T, rel=1e-12)
    assert e["electrical_no_regeneration_J"] == pytest.approx(pos + heat[0] * T, rel=1e-12)
    assert e["impact_energy_lost_J"] == 0.0 and e["fall_height_m"] == pytest.approx(0.2)
    mgh = r.total_mass * r.g * 0.2
    assert e["cost_of_transport"]["positive_work"] == pytest.approx(pos / mgh, rel=1e-12)
    assert e["cost_of_transport"]["heat"] == pytest.approx(heat.sum() * T / mgh, rel=1e-12)
    assert e["cost_of_transport"]["electrical"] == pytest.approx((pos + heat[0] * T) / mgh, rel=1e-12)
    E = [float(sum(r.f_energy(xx[X.q], xx[X.dq])[:2])) for xx in (phases[0].x[0], phases[2].x[-1])]
    assert e["audit_residual_J"] == pytest.approx(pos + neg - (E[1] - E[0]), rel=1e-9)


@pytest.mark.parametrize("keys,expect", [
    ({"problem": {"task": "hop", "linear_controls": True}}, "hop.apex_height_mm"),
    ({"problem": {"task": "hop"}, "hop": {"apex_height_mm": 400}}, "problem.linear_controls = False"),
    ({"hop": {"objective": "speed"}}, "hop.objective = 'speed'"),
    ({"hop": {"stance_duration_min_s": 0.7}}, "hop.stance_duration_min_s = 0.7"),
    ({"problem": {"task": "hop", "linear_controls": True}, "hop": {"apex_height_mm": 400},
      "solver": {"name": "fatrop"}}, "solver.name = 'fatrop'"),
    ({"tracking": {"controller": {"hop_leg_angle": "thigh"}}}, "tracking.controller.hop_leg_angle = 'thigh'"),
    ({"tracking": {"controller": {"phase_source": "sensor"}}}, "tracking.controller.phase_source = 'sensor'"),
    ({"tracking": {"hops": 0}}, "tracking.hops = 0")])
def test_bad_hop_keys_are_one_line(tmp_path, keys, expect):
    with pytest.raises(ConfigError, match=expect.replace(".", r"\.")):
        load_config(quick_config(tmp_path, **keys))


def test_a_hop_apex_below_the_squat_is_one_line(tmp_path):
    cfg = quick_config(tmp_path, problem={"task": "hop", "linear_controls": True}, hop={"apex_height_mm": 150})
    p = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 2 and "hop.apex_height_mm = 150" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("command", ["compare", "design", "sweep", "baseline"])
def test_the_jump_only_commands_refuse_another_task(tmp_path, command):
    """compare, design, sweep and baseline plan the jump alone: a hop or a landing config is one line, exit 2."""
    cfg = quick_config(tmp_path, problem={"task": "jump_and_land"})
    args = {"compare": ["compare", str(cfg)], "design": ["design", str(cfg)],
            "sweep": ["sweep", str(cfg), "--set", "robot.spring.stiffness_N_per_mm=0.1:0.2:2"],
            "baseline": ["baseline", str(cfg)]}[command]
    p = subprocess.run([sys.executable, "-m", "jumpopt", *args, "--out", str(tmp_path / "out")], capture_output=True,
                       text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 2 and "problem.task = 'jump_and_land'" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def coarse(cfg, **hop):
    return dataclasses.replace(cfg, problem=dataclasses.replace(cfg.problem, **COARSE_PROBLEM),
                               hop=dataclasses.replace(cfg.hop, **{**COARSE_HOP, **hop}))


@pytest.fixture(scope="module")
def hopped():
    cfg = coarse(load_config(CONFIGS / "model_a_hop.yaml"))
    hp = HopProblem(cfg)
    return cfg, hp, hp.solve()


@pytest.mark.slow
def test_a_coarse_periodic_hop_repeats_its_state_and_its_impact_is_the_impact_map(hopped):
    cfg, hp, sol = hopped
    assert sol.success, sol.status
    assert sol.apex_height_m == pytest.approx(cfg.hop.apex_height, abs=1e-9)
    assert sol.periodicity_residual() < 1e-9
    down, st = sol.phase("descent"), sol.phase("stance")
    vp, lam, loss = hp.robot.impact(down.x[-1, X.q], down.x[-1, X.dq])
    assert np.allclose(sol.impulse, lam, rtol=1e-5, atol=1e-6) and np.allclose(st.x[0, X.dq], vp, atol=1e-6)
    assert sol.impact_energy_lost() == pytest.approx(loss, rel=1e-5) and loss > 0
    # the stance ends at takeoff (f_z = 0) and the toe stayed where it landed
    assert st.z[-1, Z["stance"]["f_z"]] == pytest.approx(0.0, abs=1e-9)
    toe = [hp.robot.positions(q)["toe"] for q in st.x[:, X.q]]
    assert max(abs(p[1]) for p in toe) < 1e-7 and np.ptp([p[0] for p in toe]) < 1e-7


@pytest.mark.slow
def test_the_hops_checks_pass_and_each_can_fail(hopped):
    cfg, _, sol = hopped
    numbers, checks = hop_checks(sol, cfg)
    assert all(c["passed"] for c in checks.values()), checks
    e = numbers["energy"]
    # over a period the state repeats: the motors' net work is the impact's loss (to the audit's residual)
    net = e["motor_positive_work_J"] + e["motor_negative_work_J"]
    assert net == pytest.approx(e["impact_energy_lost_J"], abs=0.01 * e["motor_positive_work_J"])
    # a period that does not close, and a stance pushing 10 % harder: the periodicity and the replay's apex fail
    col = sol.collocation
    bad = [dataclasses.replace(ps) for ps in col.phases]
    bad[2] = dataclasses.replace(bad[2], x=bad[2].x.copy())
    bad[2].x[-1, X["theta2"]] += 1e-3
    open_sol = HopSolution(dataclasses.replace(col, phases=bad), sol.robot, sol.guess)
    _, c2 = hop_checks(open_sol, cfg)
    assert not c2["periodicity_residual"]["passed"]
    strong = [dataclasses.replace(ps) for ps in col.phases]
    strong[1] = dataclasses.replace(strong[1], u=1.1 * strong[1].u)
    _, c3 = hop_checks(HopSolution(dataclasses.replace(col, phases=strong), sol.robot, sol.guess), cfg)
    assert not c3["replay_apex_height_error"]["passed"] and not c3["energy_residual"]["passed"]
    assert not c3["takeoff_time_error_s"]["passed"]
    # the descent 5 mm higher than planned: the replay touches down ~2 ms late; an impulse 10 % of the touchdown
    # momentum off the replay's
    high = [dataclasses.replace(ps) for ps in col.phases]
    high[0] = dataclasses.replace(high[0], x=high[0].x.copy())
    high[0].x[:, X["z_G"]] += 5e-3
    _, c4 = hop_checks(HopSolution(dataclasses.replace(col, phases=high), sol.robot, sol.guess), cfg)
    assert not c4["touchdown_time_error_s"]["passed"]
    lam = np.asarray(col.parameters["touchdown"], float).copy()
    lam[1] += 0.1 * numbers["touchdown_momentum_N_s"]
    _, c5 = hop_checks(HopSolution(dataclasses.replace(col, parameters={**col.parameters, "touchdown": lam}),
                                   sol.robot, sol.guess), cfg)
    assert not c5["impulse_error_per_momentum"]["passed"] and c5["touchdown_time_error_s"]["passed"]


@pytest.mark.slow
def test_jumpopt_solve_writes_a_hop_folder(tmp_path):
    cfg_path = tmp_path / "hop.yaml"
    cfg_path.write_text(f"extends: {CONFIGS / 'model_a_hop.yaml'}\nname: coarse hop\nproblem:\n  stance_intervals: 40\n"
                        "  flight_intervals: 20\n  guesses: [deep]\nhop:\n  descent_intervals: 15\n"
                        "  stance_intervals: 40\n")
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "jumpopt", "solve", str(cfg_path), "--out", str(out)],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    assert s["task"] == "hop" and s["verified"] and s["trust"]["level"] == "verified"
    assert set(s["hop"]["checks"]) >= {"periodicity_residual", "energy_residual", "replay_apex_height_error"}
    assert (out / "hop.csv").is_file() and (out / "hop.png").is_file()
    assert "hop checks: PASSED" in p.stdout
    # jumpopt track of the hop folder: a series of hops from its apex, its verdict in hops.json and the exit status
    p = subprocess.run([sys.executable, "-m", "jumpopt", "track", str(out), "--hops", "3", "--trials", "2"],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    h = json.loads((out / "tracking" / "hops.json").read_text())
    assert h["hops"] == 3 and h["trials"]["requested"] == 2 and len(h["nominal"]["hops"]) >= 1
    assert h["stability"]["section"] == ["phi", "theta1", "theta2", "dz_G", "dphi", "dtheta1", "dtheta2"]
    level = h["trust"]["level"]
    assert p.returncode == {"robust": 0, "verified": 4, "planned": 3}[level], (p.returncode, level, p.stderr[-500:])
    rows = (out / "tracking" / "hops.csv").read_text().splitlines()
    assert rows[0].startswith("trial,series_success,series_failures,hop,") and rows[1].startswith("nominal,")
    assert (out / "tracking" / "hops.png").is_file()
    # jumpopt mujoco of the hop folder: the series in MuJoCo, each contact, beside the project's
    if importlib.util.find_spec("mujoco") is not None:
        p = subprocess.run([sys.executable, "-m", "jumpopt", "mujoco", str(out), "--hops", "2"], capture_output=True,
                           text=True, env={**os.environ, "MPLBACKEND": "Agg"})
        m = json.loads((out / "mujoco" / "mujoco.json").read_text())
        assert p.returncode == (0 if m["passed"] else 3), p.stderr[-500:]
        stiff = m["mujoco_stiff_contact"]
        assert m["hops"] == 2 and len(stiff["hops"]) >= 1
        for r in stiff["hops"]:
            assert r["touchdown_s"] < (r["takeoff_s"] or np.inf)
            assert r["apex_s"] is None or r["takeoff_s"] < r["apex_s"]
        # MuJoCo's first touchdown is the plan's, to a few physics steps (the contact's onset)
        assert abs(stiff["hops"][0]["touchdown_s"] - m["plan"]["touchdown_time_s"]) < 5e-3
        assert (out / "mujoco" / "mujoco_hops.png").is_file()
    # --hops on a jump's folder is one line, exit 2
    p = subprocess.run([sys.executable, "-m", "jumpopt", "track", str(tmp_path), "--hops", "3"], capture_output=True,
                       text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "Traceback" not in p.stderr
    assert "--hops = 3" in p.stderr, p.stderr
    p = subprocess.run([sys.executable, "-m", "jumpopt", "track", str(out), "--hops", "ten"], capture_output=True,
                       text=True)
    assert p.returncode == 2 and "--hops = 'ten': expected an integer in 1 ... 1000" in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_the_tracked_series_and_its_orbit_on_the_coarse_hop(hopped):
    cfg, hp, sol = hopped
    from jumpopt.jump.hop import HopPlan
    from jumpopt.sim.hopping import HopReference, run_series, series_checks
    plan = HopPlan.from_solution(sol)
    s = sol.sample(300)
    table = HopPlan.from_table(s["t"], s["phase"], s["x"], s["u"])
    # the table's plan (a folder's hop.csv) and the solution's agree to the table's resolution
    for ph, t in (("descent", 0.1), ("stance", plan.t_touchdown + 0.05), ("flight", plan.t_takeoff + 0.1)):
        a, b = plan.sample([t], ph), table.sample([t], ph)
        assert np.allclose(a["q"], b["q"], atol=1e-4) and np.allclose(a["tau"], b["tau"], atol=2e-2 * np.abs(
            a["tau"]).max() + 1e-3)
    ref = HopReference.from_plan(plan, cfg.tracking.controller.sample_time, hp.robot, impulse=sol.impulse)
    assert ref.plan["touchdown_time_s"] == pytest.approx(sol.phase("descent").tf)
    ser = run_series(cfg, ref, 3)
    first = ser.row["hops"][0]
    # the first hop starts on the orbit: its touchdown and impact are the plan's, its apex within 1 % of the plan's
    assert first["touchdown_s"] == pytest.approx(ref.plan["touchdown_time_s"], abs=1e-3)
    assert abs(first["impulse_normal_N_s"] - ref.plan["impulse_normal_N_s"]) < 0.02 * ref.plan["touchdown_momentum_N_s"]
    assert first["apex_height_m"] == pytest.approx(ref.plan["apex_height_m"], rel=0.01)
    # the controller switched its halves at the contacts, at their instants
    sw = ser.controller.switches
    assert sw[0] == (pytest.approx(first["touchdown_s"], abs=1e-12), "stance")
    assert sw[1] == (pytest.approx(first["takeoff_s"], abs=1e-12), "flight")
    # the series' verdict: every hop completed (the default controller, the hip on the thigh's angle to the vertical
    # in flight), each apex within tracking.max_height_error_percent of the plan's
    checks = series_checks(ser.row, ref, cfg.tracking)
    assert cfg.tracking.controller.hop_leg_angle == "world"
    assert ser.row["success"] and checks["completed"]["passed"], ser.row["failures"]
    assert checks["apex_height_error"]["passed"], checks["apex_height_error"]
    # the orbit's multipliers on the touchdown section (the state just before the impact): a start on the plan's own
    # touchdown state touches down again a period later (to two control ticks); and eq.
    # (26) as it stands in flight (the hip on its angle to the body) leaves the body's free rotation to place the leg:
    # its largest multiplier is larger than the default's, along the body's rate against the hip's
    from jumpopt.sim.hopping import SECTION, before_touchdown, touchdown_map
    x = before_touchdown(hp.robot, [ref.touchdown[X[n]] for n, _ in SECTION])
    assert np.abs(x - ref.touchdown).max() < 1e-9
    again = run_series(cfg, ref, 1, start=np.r_[x[X.q], hp.robot.impact(x[X.q], x[X.dq])[0]])
    assert again.row["hops"][0]["touchdown_s"] == pytest.approx(ref.plan["period_s"], abs=2 * ref.sample_time)
    m, m_body = touchdown_map(cfg, ref), touchdown_map(cfg, ref, leg_angle="body")
    assert len(m["eigenvalues"]) == len(SECTION) and m["spectral_radius"] < m_body["spectral_radius"]
    vec = m_body["dominant"]["vector"]
    assert {k for k in vec if abs(vec[k]) > 0.5} == {"dphi", "dtheta1"}, vec


def _row(n=2, **kw):
    recs = [{"hop": k + 1, "apex_height_m": 0.45, "apex_error_m": 0.0, "impulse_normal_N_s": 0.2} for k in range(n)]
    return {"hops_requested": n, "hops_completed": n, "success": True, "failures": "", "stop_energy_J": 0.0,
            "hops": recs, **kw}


def test_each_series_check_passes_on_the_plan_and_fails_where_it_should():
    from types import SimpleNamespace

    from jumpopt.sim.hopping import series_checks
    st = load_config(CONFIGS / "model_a_hop.yaml").tracking
    ref = SimpleNamespace(plan={"apex_height_m": 0.45, "impulse_normal_N_s": 0.2, "touchdown_momentum_N_s": 2.0})
    assert all(c["passed"] for c in series_checks(_row(), ref, st).values())
    assert not series_checks(_row(success=False, failures="slip"), ref, st)["completed"]["passed"]
    off = _row()
    off["hops"][1].update(apex_height_m=0.45 * 1.02, apex_error_m=0.45 * 0.02)          # 2 % against 1 %
    c = series_checks(off, ref, st)
    assert not c["apex_height_error"]["passed"] and c["impulse_error"]["passed"]
    hard = _row()
    hard["hops"][0]["impulse_normal_N_s"] = 0.2 + 0.05 * 2.0                             # 5 % of the momentum
    assert not series_checks(hard, ref, st)["impulse_error"]["passed"]
    loud = _row(stop_energy_J=2 * 2 * st.max_stop_energy)                              # twice the budget per hop
    assert not series_checks(loud, ref, st)["stop_energy_per_hop_J"]["passed"]
    short = _row(hops_completed=1)
    short["hops"][1].update(apex_height_m=None, apex_error_m=None)
    assert not series_checks(short, ref, st)["apex_height_error"]["passed"]


def test_each_mujoco_hop_check_fails_where_it_should():
    from jumpopt.app.mujoco import hop_series_checks
    mc = load_config(CONFIGS / "model_a_hop.yaml").mujoco
    run = {"hops_requested": 2, "hops_completed": 2, "status": "hopped", "apex_heights_m": [0.45, 0.451],
           "max_toe_slide_m": 1e-4}
    assert all(c["passed"] for c in hop_series_checks(run, 0.45, mc).values())
    assert not hop_series_checks({**run, "status": "fell", "hops_completed": 1, "apex_heights_m": [0.45]}, 0.45,
                                 mc)["hops_completed"]["passed"]
    assert not hop_series_checks({**run, "apex_heights_m": [0.45, 0.45 * 1.1]}, 0.45, mc)["apex_height"]["passed"]
    assert not hop_series_checks({**run, "max_toe_slide_m": 2 * mc.max_landing_toe_slip}, 0.45, mc)["toe_slide_m"][
        "passed"]
