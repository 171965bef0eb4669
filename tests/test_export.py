"""``jumpopt export`` (issue 33): the table a robot's controller runs is exactly what ``track`` executes.

The round trip: a solved jump exported (csv, json), read back and fed through the simulator by the same
trial code ``track`` runs gives the same tracked jump, every number of the trial's row equal (not close:
the table's floats are written to the last digit), nominal and mismatched, at the config's rate and at
another. The C header is compiled and its arrays printed back equal the csv's."""

import json
import shutil
import subprocess

import numpy as np
import pytest

from jumpopt.app.export import HALVES, build_table, read_table, run_export
from jumpopt.app.jump_files import write_jump_files
from jumpopt.app.track import load_plan
from jumpopt.check.tracking import track_plan
from jumpopt.robot.model import robot_of
from jumpopt.sim.controller import Reference
from jumpopt.sim.trials import run_trial, trial_gains

SEED, TRIALS = 5, 2


@pytest.fixture(scope="module")
def solved(tmp_path_factory, coarse_a, cfg_a):
    """A result folder of the coarse Model A optimum (the files ``jumpopt solve`` writes that export reads)."""
    _, js = coarse_a
    folder = tmp_path_factory.mktemp("export") / "solved"
    folder.mkdir()
    write_jump_files(folder, cfg_a, js.trajectory, {"config": cfg_a.name}, title="coarse A")
    return folder


def _rows_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k] == b[k] or (a[k] != a[k] and b[k] != b[k]), (k, a[k], b[k])     # NaN == NaN


@pytest.mark.parametrize("fmt", ["csv", "json"])
def test_the_exported_table_replays_the_tracked_jump_exactly(solved, tmp_path, fmt):
    info = run_export(solved, out=tmp_path / "ex", fmt=fmt, progress=False)
    table = read_table(tmp_path / "ex" / info["file"])
    cfg, plan = load_plan(solved)
    # the table holds what track's controller reads, to the last bit
    ref = Reference.from_trajectory(plan, cfg.tracking.controller.sample_time, robot_of(cfg.robot))
    back = table.reference()
    assert np.array_equal(back.t, ref.t) and back.t_takeoff == ref.t_takeoff and back.apex == ref.apex
    for half in HALVES:
        for name in ("theta", "dtheta", "tau_ff"):
            assert np.array_equal(getattr(back, name)[half], getattr(ref, name)[half]), (half, name)
    assert table.gains() == trial_gains(cfg)
    switch = int(np.argmax(table.data["plan_phase"]))
    assert switch == table.header["plan_flight_tick"] and table.data["plan_phase"][switch - 1] == 0
    assert np.allclose(table.data["stance_theta1_tau_ff_motor_Nm"] * cfg.robot.motor.gear_ratio,
                       table.data["stance_theta1_tau_ff_Nm"], rtol=1e-15, atol=0)
    # fed through the simulator: the tracked jumps of track, row for row
    tracked = track_plan(cfg, plan, trials=TRIALS, seed=SEED, workers=1, progress=False)
    _rows_equal(run_trial(cfg, back, None).row, tracked["_nominal"].row)
    for i in range(TRIALS):
        _rows_equal(run_trial(cfg, back, i, SEED).row, tracked["_rows"][i])


def test_another_rate_is_the_plan_sampled_at_it(solved, tmp_path):
    """At 1 kHz: twice the ticks of the config's 500 Hz, and what the trials run at that period."""
    cfg500, t500 = build_table(solved)
    cfg1k, t1k = build_table(solved, rate_hz=1000.0)
    assert cfg500.tracking.controller.sample_time == pytest.approx(2e-3)
    assert t1k.header["sample_time_s"] == 1e-3 and cfg1k.tracking.controller.sample_time == 1e-3
    assert abs(t1k.n_ticks - (2 * t500.n_ticks - 1)) <= 1
    run_export(solved, out=tmp_path / "k", rate_hz=1000.0, progress=False)
    back = read_table(tmp_path / "k" / "controller.csv").reference()
    _, plan = load_plan(solved)
    tracked = track_plan(cfg1k, plan, trials=0, progress=False)
    _rows_equal(run_trial(cfg1k, back, None).row, tracked["_nominal"].row)


def test_the_envelope_in_the_header_is_the_trials_envelope(solved):
    """The closed form in the header clips as the simulator's actuator does (eqs 39-41, the controller's margin)."""
    import dataclasses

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
    (["--format", "xml"], "--format = 'xml'")])
def test_bad_input_is_one_line_exit_2(solved, tmp_path, capsys, args, expect):
    from jumpopt.app.cli import main
    assert main(["export", str(solved), "--out", str(tmp_path / "x"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expect in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "x").exists()


def test_a_written_table_is_replaced_only_with_force(solved, tmp_path, capsys):
    from jumpopt.app.cli import main
    out = tmp_path / "x"
    assert main(["export", str(solved), "--out", str(out)]) == 0
    first = (out / "export.json").read_bytes()
    assert json.loads(first)["provenance"]["config"] == "Model A"
    assert main(["export", str(solved), "--out", str(out), "--format", "json"]) == 2
    assert "--force" in capsys.readouterr().err and sorted(p.name for p in out.iterdir()) == ["controller.csv",
                                                                                              "export.json"]
    assert main(["export", str(solved), "--out", str(out), "--format", "json", "--force"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["controller.json", "export.json"]
