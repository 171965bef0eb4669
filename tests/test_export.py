"""``jumpopt export`` (issue 33): the table a robot's controller runs is exactly what ``track`` executes.

The round trip: a solved jump exported (csv, json), read back and fed through the simulator by the same
trial code ``track`` runs gives the same tracked jump, every number of the trial's row equal (not close:
the table's floats are written to the last digit), nominal and mismatched, at the config's rate and at
another. The C header is compiled and its arrays printed back equal the csv's."""

import dataclasses
import hashlib
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from jumpopt.app.export import HALVES, QUANTITIES, build_table, read_table, run_export
from jumpopt.app.jump_files import write_config, write_jump_files
from jumpopt.app.track import load_plan
from jumpopt.check.tracking import track_plan
from jumpopt.robot.layout import X
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Reference
from jumpopt.sim.mismatch import draw, nominal
from jumpopt.sim.simulator import Simulator
from jumpopt.sim.trials import classify, trial_gains

SEED, TRIALS = 5, 2


@pytest.fixture(scope="module")
def solved(tmp_path_factory, coarse_a, cfg_a):
    """A result folder of the coarse Model A optimum (the files ``jumpopt solve`` writes that export reads)."""
    _, js = coarse_a
    folder = tmp_path_factory.mktemp("export") / "solved"
    folder.mkdir()
    write_jump_files(folder, cfg_a, js.trajectory, {"config": cfg_a.name}, title="coarse A")
    return folder


class TablePolicy:
    """Eq. (26) written from the exported table alone (its columns and header), as a robot's controller would
    run it: independent of :class:`jumpopt.sim.controller.TrackingController`."""

    def __init__(self, table):
        h, d = table.header, table.data
        self.T, self.n, self.switch = h["sample_time_s"], table.n_ticks, h["plan_flight_tick"]
        self.contact, self.plan_phase = h["phase_source"] == "contact", d["plan_phase"]
        self.kp, self.kd = (np.array(h["gains"][k]) for k in ("kp_Nm_per_rad", "kd_Nm_s_per_rad"))
        self.col = {half: {q: np.column_stack([d[f"{half}_{j}_{q}_{u}"] for j in h["joints"]]) for q, u in QUANTITIES}
                    for half in HALVES}
        self.shift = None

    def __call__(self, t, x, phase):
        k = min(round(t / self.T), self.n - 1)
        if not self.contact:
            half = "flight" if self.plan_phase[k] else "stance"
        else:                              # a contact sensor, and the flight's clock from the first tick seen in flight
            half = "flight" if phase == "flight" else "stance"
            if half == "flight":
                if self.shift is None:
                    self.shift = k - self.switch
                k = int(np.clip(k - self.shift, 0, self.n - 1))
        c = self.col[half]
        return (c["tau_ff"][k] + self.kp * (c["theta_ref"][k] - x[X.joints])
                + self.kd * (c["dtheta_ref"][k] - x[X.joint_rates]))


def run_from_table(cfg, table, index=None, seed=0) -> dict:
    """A trial run by :class:`TablePolicy` on track's robot (the nominal one or trial ``index``'s draw), at the
    table's period and delay, judged as track judges."""
    st, h = cfg.tracking, table.header
    real = nominal(cfg) if index is None else draw(cfg, st.mismatch, seed, index)
    robot = robot_of(real.params, spring_width=0.0, guide_friction=real.guide_friction)
    motor = dataclasses.replace(real.params.motor, torque_margin=h["envelope"]["torque_margin"])
    sim = Simulator(robot, rtol=st.rtol, atol=st.atol, saturating=True, torque_gain=real.torque_gain, motor=motor,
                    slip_force_min=cfg.baseline.slip_force_min)
    res = sim.run_sampled(TablePolicy(table), robot.initial_q(real.initial_posture), t_max=float(table.data["t_s"][-1]),
                          sample_time=h["sample_time_s"], delay=h["measurement_delay_s"])
    return classify(res, robot, table.reference(), st)


def _same_trial(from_table: dict, tracked: dict) -> None:
    tracked = {k: v for k, v in tracked.items() if k in from_table}
    assert from_table.keys() == tracked.keys()
    for k in from_table:
        a, b = from_table[k], tracked[k]
        assert a == b or (a != a and b != b), (k, a, b)           # NaN == NaN


@pytest.mark.parametrize("source", ["plan", "contact"])
def test_a_controller_written_from_the_table_alone_runs_the_tracked_jump(solved, tmp_path, cfg_a, source):
    """The csv read back and run by TablePolicy (nothing of jumpopt's controller): the nominal robot and two
    mismatched ones, every number of each trial's row as track's, with the time-indexed switch and with a contact
    sensor (the flight's clock shift)."""
    folder = solved
    if source == "contact":
        c = cfg_a.tracking.controller
        cfg = dataclasses.replace(cfg_a, tracking=dataclasses.replace(
            cfg_a.tracking, controller=dataclasses.replace(c, phase_source="contact")))
        folder = tmp_path / "contact"
        shutil.copytree(solved, folder)
        write_config(folder, cfg)
    info = run_export(folder, out=tmp_path / "ex", progress=False)
    table = read_table(tmp_path / "ex" / info["file"])
    cfg, plan = load_plan(folder)
    assert table.header["phase_source"] == source
    tracked = track_plan(cfg, plan, trials=TRIALS, seed=SEED, workers=1, progress=False)
    _same_trial(run_from_table(cfg, table), tracked["_nominal"].row)
    for i in range(TRIALS):
        _same_trial(run_from_table(cfg, table, i, SEED), tracked["_rows"][i])
    # the export's own verdict: the nominal robot tracked from the table
    assert info["tracked_from_this_table"]["outcome"] == (tracked["_nominal"].row["failures"] or "success")


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_the_table_reads_back_to_the_reference_track_runs(solved, tmp_path, fmt):
    info = run_export(solved, out=tmp_path / "ex", fmt=fmt, progress=False)
    table = read_table(tmp_path / "ex" / info["file"])
    cfg, plan = load_plan(solved)
    ref = Reference.from_trajectory(plan, cfg.tracking.controller.sample_time, robot_of(cfg.robot))
    back = table.reference()
    assert np.array_equal(back.t, ref.t) and back.t_takeoff == ref.t_takeoff and back.apex == ref.apex
    for half in HALVES:
        for name in ("theta", "dtheta", "tau_ff"):
            assert np.array_equal(getattr(back, name)[half], getattr(ref, name)[half]), (half, name)
    assert table.gains() == trial_gains(cfg)
    # the switch tick is the first tick at or after the plan's takeoff
    k = table.header["plan_flight_tick"]
    T = table.header["sample_time_s"]
    assert (k - 1) * T < plan.t_takeoff <= k * T + 1e-12
    assert table.data["plan_phase"][k] == 1 and table.data["plan_phase"][k - 1] == 0
    g = cfg.robot.motor.gear_ratio
    assert np.array_equal(table.data["stance_theta2_tau_ff_motor_Nm"], table.data["stance_theta2_tau_ff_Nm"] / g)
    # provenance: what the table was made from
    rd = Path(solved)
    assert table.header["provenance"]["trajectory_sha256"] == hashlib.sha256(
        (rd / "trajectory.csv").read_bytes()).hexdigest()


def test_another_rate_is_the_plan_sampled_at_it(solved, tmp_path):
    """At 1 kHz: twice the ticks of the config's 500 Hz, and what the trials run at that period."""
    cfg500, t500 = build_table(solved)
    cfg1k, t1k = build_table(solved, rate_hz=1000.0)
    assert cfg500.tracking.controller.sample_time == pytest.approx(2e-3)
    assert t1k.header["sample_time_s"] == 1e-3 and cfg1k.tracking.controller.sample_time == 1e-3
    assert abs(t1k.n_ticks - (2 * t500.n_ticks - 1)) <= 1
    info = run_export(solved, out=tmp_path / "k", rate_hz=1000.0, progress=False)
    table = read_table(tmp_path / "k" / "controller.csv")
    _, plan = load_plan(solved)
    tracked = track_plan(cfg1k, plan, trials=0, progress=False)
    _same_trial(run_from_table(cfg1k, table), tracked["_nominal"].row)
    assert info["tracked_from_this_table"]["apex_height_m"] == tracked["_nominal"].row["apex_height_m"]


def test_the_envelope_in_the_header_is_the_trials_envelope(solved):
    """The closed form in the header clips as the simulator's actuator does (eqs 39-41, the controller's margin)."""
    from jumpopt.robot.motor import joint_torque_limits
    cfg, table = build_table(solved)
    env = table.header["envelope"]
    m = dataclasses.replace(cfg.robot.motor, torque_margin=cfg.tracking.controller.torque_margin)
    speeds = np.linspace(-60, 60, 41)
    lo, hi = joint_torque_limits(m, speeds)
    a, b, top = env["line_intercept_Nm"], env["line_slope_Nm_s_per_rad"], env["tau_max_Nm"]
    assert np.allclose(hi, np.minimum(top, a - b * speeds), rtol=1e-12, atol=1e-12)
    assert np.allclose(lo, np.maximum(-top, -a - b * speeds), rtol=1e-12, atol=1e-12)
    assert (np.minimum(top, a - b * speeds) < top).any()      # the back-EMF line binds within the range tested


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no C compiler")
def test_the_c_header_compiles_and_holds_the_csv_numbers(solved, tmp_path):
    run_export(solved, out=tmp_path / "h", fmt="c-header", progress=False)
    run_export(solved, out=tmp_path / "c", fmt="csv", progress=False)
    csv = read_table(tmp_path / "c" / "controller.csv")
    prog = tmp_path / "dump.c"
    names = [f"jumpopt_{h}_{q}_{u}" for h in HALVES for q, u in (("theta_ref", "rad"), ("dtheta_ref", "rad_per_s"),
                                                                 ("tau_ff", "Nm"), ("tau_ff_motor", "Nm"))]
    body = "\n".join(f'  for (int k = 0; k < JUMPOPT_N_TICKS; k++) printf("%.17g %.17g\\n", {n}[k][0], {n}[k][1]);'
                     for n in names)
    prog.write_text(f'#include <stdio.h>\n#include "{tmp_path / "h" / "controller.h"}"\nint main(void) {{\n'
                    f'  printf("%d %d %.17g %.17g %.17g\\n", JUMPOPT_N_TICKS, JUMPOPT_PLAN_FLIGHT_TICK, '
                    f'JUMPOPT_SAMPLE_TIME_S, JUMPOPT_KP_NM_PER_RAD[0], JUMPOPT_KD_NM_S_PER_RAD[1]);\n{body}\n'
                    f'  for (int k = 0; k < JUMPOPT_N_TICKS; k++) printf("%.17g %d\\n", jumpopt_t_s[k], '
                    f'jumpopt_plan_phase[k]);\n  return 0;\n}}\n')
    exe = tmp_path / "dump"
    r = subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-variable", str(prog), "-o", str(exe)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")
    n, switch, dt, kp0, kd1 = out[0].split()
    h = csv.header
    assert (int(n), int(switch)) == (csv.n_ticks, h["plan_flight_tick"])
    assert (float(dt), float(kp0), float(kd1)) == (h["sample_time_s"], h["gains"]["kp_Nm_per_rad"][0],
                                                   h["gains"]["kd_Nm_s_per_rad"][1])
    lines = out[1:]
    for i, name in enumerate(names):
        block = np.array([[float(v) for v in line.split()] for line in lines[i * csv.n_ticks:(i + 1) * csv.n_ticks]])
        half, rest = name[len("jumpopt_"):].split("_", 1)
        expect = np.column_stack([csv.data[f"{half}_{j}_{rest}"] for j in ("theta1", "theta2")])
        assert np.array_equal(block, expect), name
    tail = lines[len(names) * csv.n_ticks:len(names) * csv.n_ticks + csv.n_ticks]
    assert np.array_equal([float(s.split()[0]) for s in tail], csv.data["t_s"])
    assert np.array_equal([int(s.split()[1]) for s in tail], csv.data["plan_phase"])


@pytest.mark.parametrize("args,expect", [
    (["--rate-hz", "0"], "--rate-hz = 0.0"), (["--rate-hz", "-500"], "--rate-hz = -500.0"),
    (["--rate-hz", "fast"], "--rate-hz = 'fast'"), (["--rate-hz", "nan"], "--rate-hz = nan"),
    (["--rate-hz", "5"], "--rate-hz = 5.0: expected a rate of at least 10 ticks"),
    (["--format", "xml"], "--format = 'xml'")])
def test_bad_input_is_one_line_exit_2(solved, tmp_path, capsys, args, expect):
    from jumpopt.app.cli import main
    assert main(["export", str(solved), "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expect in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("command", ["export", "track", "mujoco"])
def test_an_out_over_the_result_folder_is_refused(solved, tmp_path, capsys, command):
    """--force replaces --out whole: an --out that is RESULT_DIR or holds it would delete the input (found by a
    new user: export results/a --out results --force removed results/)."""
    from jumpopt.app.cli import main
    parent = tmp_path / "results"
    rd = parent / "a"
    shutil.copytree(solved, rd)
    before = sorted(p.name for p in rd.iterdir())
    for out in (rd, parent):
        assert main([command, str(rd), "--out", str(out), "--force"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "neither is nor holds RESULT_DIR" in err[0], err
        assert sorted(p.name for p in rd.iterdir()) == before


def test_an_unverified_plan_is_written_and_exits_3(solved, tmp_path, capsys):
    """The fixture's summary.json holds no verification: the table is written, the exit status says it is not one
    to trust. With a passed verification in summary.json the verdict is the table's own run: the coarse plan's
    nominal robot, tracked from the table, misses tracking's height threshold, and the line names that check."""
    from jumpopt.app.cli import main
    out = tmp_path / "x"
    assert main(["export", str(solved), "--out", str(out)]) == 3
    assert "not verified" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["controller.csv", "export.json"]
    info = json.loads((out / "export.json").read_text())
    failing = [k for k, c in info["tracked_from_this_table"]["checks"].items() if not c["passed"]]
    verified = tmp_path / "verified"
    shutil.copytree(solved, verified)
    (verified / "summary.json").write_text(json.dumps({"verification": {"passed": True, "failed_checks": []}}))
    assert main(["export", str(verified), "--out", str(tmp_path / "y")]) == (3 if failing else 0)
    err = capsys.readouterr().err
    assert all(k in err for k in failing)


def test_the_export_verdict_needs_both_the_plan_and_the_table_run():
    """export_status: 0 only with the folder's verification passed and the table's own nominal run within its
    checks (the three other combinations name their reason)."""
    from jumpopt.app.export import export_status

    def info(verified, passed):
        return {"provenance": {"verified": verified},
                "tracked_from_this_table": {"passed": passed, "checks": {
                    "height_error": {"passed": passed}, "stop_energy_J": {"passed": True}}}}
    assert export_status(info(True, True)) == (True, "")
    for verified, passed, reason in ((True, False, "height_error"), (False, True, "not verified"),
                                     (None, True, "not verified"), (False, False, "not verified")):
        ok, why = export_status(info(verified, passed))
        assert not ok and reason in why and "stop_energy_J" not in why


def test_a_written_table_is_replaced_only_with_force(solved, tmp_path, capsys):
    from jumpopt.app.cli import main
    out = tmp_path / "x"
    assert main(["export", str(solved), "--out", str(out)]) == 3          # written (the plan is not verified)
    first = (out / "export.json").read_bytes()
    assert json.loads(first)["provenance"]["config"] == "Model A"
    assert main(["export", str(solved), "--out", str(out), "--format", "json"]) == 2
    assert "--force" in capsys.readouterr().err and sorted(p.name for p in out.iterdir()) == ["controller.csv",
                                                                                              "export.json"]
    assert main(["export", str(solved), "--out", str(out), "--format", "json", "--force"]) == 3
    assert sorted(p.name for p in out.iterdir()) == ["controller.json", "export.json"]
