"""trajectory.csv keeps what the solution holds: both sides of the takeoff, the collocation points on
request, and rows an independent audit can trust."""

import csv
import io

import numpy as np
import pytest

from jumpopt.app.atomic_files import write_csv
from jumpopt.app.jump_files import CSV_COLUMNS, read_trajectory_csv, trajectory_rows
from jumpopt.robot.layout import CONTROL_NAMES, STATE_NAMES, X


def _rows_as_csv(tmp_path, rows):
    p = tmp_path / "trajectory.csv"
    write_csv(p, CSV_COLUMNS, rows)
    return p


def _read(p):
    with open(p, newline="") as fh:
        return list(csv.DictReader(fh))


def work_energy_audit(rows, robot) -> tuple[float, float, float]:
    """An independent trapezoidal audit on the rows of a trajectory.csv: (actuator work, positive
    work, energy change), each phase integrated on its own rows (never across the takeoff pair)."""
    W = Wp = 0.0
    for ph in ("stance", "flight"):
        rr = [r for r in rows if r["phase"] == ph]
        t = np.array([float(r["t"]) for r in rr])
        P = np.array([float(r["tau1"]) * float(r["dtheta1"]) + float(r["tau2"]) * float(r["dtheta2"]) for r in rr])
        W += float(np.sum(0.5 * (P[1:] + P[:-1]) * np.diff(t)))
        Pp = np.maximum(P, 0)
        Wp += float(np.sum(0.5 * (Pp[1:] + Pp[:-1]) * np.diff(t)))

    def energy(r):
        x = np.array([float(r[k]) for k in STATE_NAMES])
        return sum(robot.energy(x[X.q], x[X.dq]))
    return W, Wp, energy(rows[-1]) - energy(rows[0])


def test_takeoff_appears_on_both_sides_with_its_own_torques(coarse_a, tmp_path):
    _, js = coarse_a
    rows = _read(_rows_as_csv(tmp_path, trajectory_rows(js.trajectory)))
    t_to = js.takeoff_time_s
    at = [r for r in rows if abs(float(r["t"]) - t_to) < 1e-12]
    assert [r["phase"] for r in at] == ["stance", "flight"]
    for r, ps in zip(at, (js.stance, js.flight)):
        side = -1 if r["phase"] == "stance" else 0
        assert [float(r[c]) for c in CONTROL_NAMES] == pytest.approx(ps.u[side], abs=1e-9)
    assert float(at[0]["f_z"]) == pytest.approx(0.0, abs=1e-6)


def test_an_independent_audit_of_the_rows_closes(coarse_a, tmp_path):
    jp, js = coarse_a
    rows = _read(_rows_as_csv(tmp_path, trajectory_rows(js.trajectory)))
    W, Wp, dE = work_energy_audit(rows, jp.robot)
    assert abs(W - dE) / Wp < 0.015, (W, dE, Wp)


def test_points_grid_is_the_solution_itself(coarse_a, tmp_path):
    _, js = coarse_a
    p = _rows_as_csv(tmp_path, trajectory_rows(js.trajectory, grid="points"))
    rows = _read(p)
    for ps in (js.stance, js.flight):
        rr = [r for r in rows if r["phase"] == ps.name]
        assert len(rr) == len(ps.t) and [r["point"] for r in rr[:3]] == ["node", "inner", "node"]
        x = np.array([[float(r[k]) for k in STATE_NAMES] for r in rr])
        assert np.allclose(x, ps.x, rtol=1e-9, atol=1e-12)         # the values, not an interpolation
    back = read_trajectory_csv(p)
    assert back["flight"]["t"][0] == pytest.approx(js.takeoff_time_s)


def test_old_files_without_the_point_column_still_read(coarse_a, tmp_path):
    _, js = coarse_a
    rows = trajectory_rows(js.trajectory)
    buf = io.StringIO()
    w = csv.writer(buf)
    cols = [c for c in CSV_COLUMNS if c != "point"]
    w.writerow(cols)
    for r in rows:
        w.writerow([v for c, v in zip(CSV_COLUMNS, r) if c != "point"])
    p = tmp_path / "old.csv"
    p.write_text(buf.getvalue())
    assert set(read_trajectory_csv(p)) == {"stance", "flight"}


@pytest.mark.slow
def test_replay_report_plan_against_replay(coarse_a, cfg_a):
    """The open-loop replay reported in full; the stance checks gate the verdict, the open-loop flight
    is judged and shown, and gates it only when the config says so."""
    import dataclasses

    from jumpopt.check.verify import verify
    _, js = coarse_a
    v = verify(js.trajectory, cfg_a)
    r = v["replay"]
    for k in ("plan_apex_height_m", "replay_apex_height_m", "plan_apex_inclination_deg", "replay_apex_inclination_deg",
              "plan_apex_toe_clearance_m", "replay_apex_toe_clearance_m", "plan_takeoff_time_s",
              "replay_takeoff_time_s", "stance_joint_error_rms_deg", "stance_joint_error_max_deg",
              "flight_joint_error_rms_deg", "flight_joint_error_max_deg", "replay_range_excursion_deg",
              "replay_stop_energy_J"):
        assert k in r, k
    assert r["plan_apex_height_m"] == pytest.approx(js.apex_height_m)
    assert r["replay_takeoff_time_s"] == pytest.approx(js.takeoff_time_s, abs=1e-3)
    assert r["stance_joint_error_max_deg"] < 0.5 and "stance_joint_error" in [c.name for c in v.checks]
    d = v.to_dict()
    assert set(d["open_loop_flight"]["checks"]) == {"apex_inclination_error", "apex_toe_clearance_error",
                                                    "stop_energy"}
    strict = dataclasses.replace(cfg_a.verification, open_loop_flight_gates=True, max_stop_energy=0.0,
                                 max_apex_inclination_error_deg=1e-9)
    v2 = verify(js.trajectory, cfg_a, strict)
    assert not v2.passed and "apex_inclination_error" in v2.failed_checks


@pytest.mark.slow
def test_stop_energy_matches_the_replays_own_energy_balance(cfg_b):
    """Model B's open-loop flight runs into its stops: the energy the report says they absorb is what
    the replay's work-energy balance misses (actuator work minus the change of K + U)."""
    from scipy.integrate import trapezoid

    from jumpopt.check.verify import replay_report, resimulate
    from jumpopt.jump.problem import JumpProblem
    from jumpopt.robot.layout import Q

    from .conftest import COARSE
    js = JumpProblem(cfg_b, **COARSE).solve("deep")
    res, _, sim = resimulate(js.trajectory)
    r = replay_report(js.trajectory, res, sim.robot)
    P = np.sum(res.tau * res.dq[:, Q.joints], axis=1)
    W = sum(trapezoid(P[res.phase == ph], res.t[res.phase == ph]) for ph in ("stance", "flight"))
    dE = sum(sim.robot.energy(res.q[-1], res.dq[-1])) - sum(sim.robot.energy(res.q[0], res.dq[0]))
    assert r["replay_stop_energy_J"] > 0.1
    assert r["replay_stop_energy_J"] == pytest.approx(W - dE, rel=0.02, abs=1e-3)


def test_smoothness_metrics_on_a_known_history(robot_a):
    """Per phase: tau1 = 1 + 2t (rate 2 Nm/s), tau2 steps from 0 to 1 at takeoff (not counted: the
    phases are measured apart), joint rates (t, 3t): peak speed 3 x 0.5 s, total variation 2 x span."""
    from jumpopt.check.metrics import smoothness
    from jumpopt.jump.trajectory import JumpTrajectory
    from jumpopt.robot.layout import Q, U

    def sampler(ts, phases):
        n = len(ts)
        q, dq, tau = np.zeros((n, len(Q))), np.zeros((n, len(Q))), np.zeros((n, len(U)))
        dq[:, Q["theta1"]], dq[:, Q["theta2"]] = ts, 3 * ts
        tau[:, U["tau1"]] = 1 + 2 * ts
        tau[:, U["tau2"]] = np.where(phases == "flight", 1.0, 0.0)
        return {"t": ts, "q": q, "dq": dq, "tau": tau, "f": np.zeros((n, 3)), "phase": phases}
    m = smoothness(JumpTrajectory(robot_a, 0.2, 0.5, sampler, "test"), n=500)
    assert m["peak_joint_speed_rad_per_s"]["flight"] == pytest.approx(1.5)
    assert m["peak_torque_rate_Nm_per_s"]["stance"] == pytest.approx(2.0)
    assert m["torque_total_variation_Nm"]["stance"] == pytest.approx([0.4, 0.0])
    assert m["torque_total_variation_Nm"]["flight"] == pytest.approx([0.6, 0.0])
