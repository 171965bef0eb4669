"""Issue 30: input beyond the config file, classes 1, 2, 4 and 5 of :data:`CLASSES`. Each case gives exit
status 2, one line under 300 characters on stderr naming what is wrong, no traceback, and leaves an earlier
result (and the folder read as input) byte-identical. The folders read are written by hand from a tiny fake
trajectory: every case is refused before anything is solved (a case that is not would solve, and fail).

Test ids are ``<class>-<case>`` so that a table can count the cases per class."""

import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jumpopt.app.atomic_files import write_csv, write_json
from jumpopt.app.jump_files import CSV_COLUMNS, read_trajectory_csv
from jumpopt.app.sweep import COLUMNS, Axis, _finished, _prepare, _spec, grid_path
from jumpopt.config.schema import dump_config, load_config
from jumpopt.robot.layout import CONTROL_NAMES, STATE_NAMES

from .helpers import CONFIGS

CLASSES = {
    "1": "a result folder is input",
    "2": "a sweep folder is input",
    "4": "values checked where they are converted, and before work starts",
    "5": "optional dependencies",
}

CLI = [sys.executable, "-m", "jumpopt"]
MODEL_A = CONFIGS / "model_a.yaml"
FAST = CONFIGS / "model_a_fast.yaml"
SWEEP_SET = "robot.spring.stiffness_N_per_mm=1:3:3"
SCHEDULER = "tcp://127.0.0.1:9"


# --------------------------------------------------------------------------------------------------
# the folders, written by hand
# --------------------------------------------------------------------------------------------------

def fake_rows(t_takeoff=0.3, t_end=0.5, n_stance=12, n_flight=8) -> list[list]:
    """trajectory.csv rows of a tiny fake jump (finite, stance from 0 to the takeoff, flight on to the
    apex, the takeoff in both phases): valid input, whatever its physics."""
    rows = []
    for ph, ts in (("stance", np.linspace(0.0, t_takeoff, n_stance)),
                   ("flight", np.linspace(t_takeoff, t_end, n_flight))):
        for t in ts:
            x = [0.01 * k + float(t) for k in range(len(STATE_NAMES))]
            u = [0.1 * (k + 1) for k in range(len(CONTROL_NAMES))]
            rows.append([float(t), ph, "sample", *x, *u, 0.0, 5.0, 0.001, 1.0])
    return rows


def _write_rows(path: Path, rows, header=CSV_COLUMNS) -> None:
    write_csv(path, header, rows)


def _snapshot(*folders: Path) -> dict:
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
            for d in folders for p in sorted(d.rglob("*"))}


def _point_row(i: int, value: float) -> dict:
    row = {c: 0.0 for c in COLUMNS}
    row.update({"point": i, "status": "Solve_Succeeded", "success": True, "verified": None, "failed_checks": "",
                "jump_height_m": 0.3, "height_bound_m": 0.5, "iterations": 10, "warm_start": "guesses",
                SWEEP_SET.split("=")[0]: value})
    return row


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """An earlier result, a result folder (resolved config, trajectory.csv) and a sweep folder with its
    first point finished: each valid input, copied per case."""
    root = tmp_path_factory.mktemp("input_faults")
    earlier = root / "earlier"
    earlier.mkdir()
    (earlier / "summary.json").write_text('{"config": "earlier"}\n')
    (earlier / "notes.txt").write_text("an earlier result\n")
    cfg = load_config(MODEL_A)
    result = root / "result"
    result.mkdir()
    (result / "resolved_config.yaml").write_text(dump_config(cfg))
    (result / "summary.json").write_text('{"config": "fake"}\n')
    _write_rows(result / "trajectory.csv", fake_rows())
    sweep = root / "sweep"
    axes = [Axis.parse(SWEEP_SET)]
    (sweep / "points").mkdir(parents=True)
    write_json(sweep / "sweep.json", {"spec": _spec(load_config(FAST), axes), "finished": False})
    (sweep / "resolved_config.yaml").write_text(dump_config(load_config(FAST)))
    write_json(sweep / "points" / "0.json", _point_row(0, axes[0].values[0]))
    _write_rows(sweep / "points" / "0.csv", fake_rows())
    shim = root / "no_dask"
    (shim / "dask").mkdir(parents=True)
    (shim / "dask" / "__init__.py").write_text('raise ModuleNotFoundError("No module named \'dask\'", name="dask")\n')
    return {"earlier": earlier, "result": result, "sweep": sweep, "shim": shim}


def test_the_hand_made_folders_are_valid_input(base):
    """The cases below break these folders one way each: as written they pass every check."""
    cfg = load_config(MODEL_A)
    data = read_trajectory_csv(base["result"], problem=cfg.problem)
    assert data["flight"]["t"][0] == data["stance"]["t"][-1] == pytest.approx(0.3)
    axes = [Axis.parse(SWEEP_SET)]
    _prepare(base["sweep"], _spec(load_config(FAST), axes), force=False)      # the same sweep: resumed as is
    assert list(_finished(base["sweep"], grid_path(axes), axes)) == [0]


def test_a_solved_jumps_files_pass_every_check(coarse_a, cfg_a, tmp_path):
    """No false refusal: a solution's trajectory.csv, on the fine grid and on the collocation points, passes
    the checks with its config's duration bounds, and makes a finite warm start."""
    from jumpopt.app.jump_files import trajectory_rows, warm_start_guess
    jp, js = coarse_a
    for grid in ("fine", "points"):
        p = tmp_path / f"{grid}.csv"
        _write_rows(p, trajectory_rows(js.trajectory, grid))
        data = read_trajectory_csv(p, problem=cfg_a.problem)
        assert data["flight"]["t"][0] == pytest.approx(js.takeoff_time_s)
        assert all(np.all(np.isfinite(g.z)) for g in warm_start_guess(jp.robot, p, cfg_a.problem))


# --------------------------------------------------------------------------------------------------
# the cases: each builds its command from copies of the folders
# --------------------------------------------------------------------------------------------------

class Case:
    """A case's folders (copies of ``base``'s) and what it sends."""

    def __init__(self, base, tmp_path):
        self.base, self.tmp = base, tmp_path
        self.watch = [base["earlier"]]
        self.env = {}
        self.absent = None

    def result(self, rows=None, header=CSV_COLUMNS, text=None) -> Path:
        d = self.tmp / "result"
        shutil.copytree(self.base["result"], d)
        if text is not None:
            (d / "trajectory.csv").write_text(text)
        elif rows is not None:
            _write_rows(d / "trajectory.csv", rows, header)
        self.watch.append(d)
        return d

    def sweep(self) -> Path:
        d = self.tmp / "sweep"
        shutil.copytree(self.base["sweep"], d)
        self.watch.append(d)
        return d

    def config(self, text: str, base=MODEL_A) -> Path:
        p = self.tmp / "bad.yaml"
        p.write_text(f"extends: {base}\n{text}")
        return p

    def no_dask(self) -> None:
        self.env["PYTHONPATH"] = os.pathsep.join(p for p in (str(self.base["shim"]), os.environ.get("PYTHONPATH"))
                                                 if p)


def _with(rows, i, column, value):
    rows = [list(r) for r in rows]
    rows[i][CSV_COLUMNS.index(column)] = value
    return rows


def _track(c, **kw):
    return ["track", c.result(**kw), "--trials", "0"]


def _warm(c, **kw):
    return ["solve", FAST, "--warm-start", c.result(**kw)]


def _mujoco(c, **kw):
    return ["mujoco", c.result(**kw)]


def _resume(c, point_csv=None, edit=None):
    """``sweep`` resumed in a copy of the sweep folder (its own --out, no --force), its files edited."""
    d = c.sweep()
    if point_csv is not None:
        _write_rows(d / "points" / "0.csv", point_csv)
    if edit is not None:
        edit(d)
    return ["sweep", FAST, "--set", SWEEP_SET, "--out", d, "--no-verify"]


def _sweep_set(c, spec, out=None):
    return ["sweep", FAST, "--set", spec, "--no-verify", "--out", out or c.base["earlier"], "--force"]


ROWS = fake_rows()
N_STANCE = 12                                       # fake_rows' stance rows: flight rows follow


def _stance_after_flight():
    rows = [list(r) for r in ROWS]
    return rows[:1] + rows[2:] + rows[1:2]           # the second stance row moved to the end


def _drop_column(name):
    k = CSV_COLUMNS.index(name)
    return [c for c in CSV_COLUMNS if c != name], [r[:k] + r[k + 1:] for r in ROWS]


def _text(path: Path, text: str | bytes):
    def edit(d):
        p = d / path
        p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return edit


def _point(change):
    def edit(d):
        p = d / "points" / "0.json"
        row = json.loads(p.read_text())
        p.write_text(json.dumps(change(row)))
    return edit


def _drop(row, *keys):
    return {k: v for k, v in row.items() if k not in keys}


def _copy_point(name):
    def edit(d):
        shutil.copy(d / "points" / "0.json", d / "points" / name)
    return edit


def _points_beyond(d):
    for ext in ("json", "csv"):
        shutil.copy(d / "points" / f"0.{ext}", d / "points" / f"7.{ext}")


def _points_a_file(d):
    shutil.rmtree(d / "points")
    (d / "points").write_text("not a folder\n")


def _no_dask_fresh(c):
    c.no_dask()
    c.absent = c.tmp / "fresh"
    return ["sweep", FAST, "--set", SWEEP_SET, "--scheduler", SCHEDULER, "--out", c.absent]


def _no_dask(c, args):
    c.no_dask()
    return args


#: (id "<class>-<case>", command built from a Case, text the one line must contain)
CASES = [
    # 1: a result folder is input (track, mujoco, solve --warm-start, sweep resume all read trajectory.csv)
    ("1-time-inf", lambda c: _track(c, rows=_with(ROWS, 3, "t", "inf")), "row 4 (line 5), column t = 'inf'"),
    ("1-time-nan", lambda c: _warm(c, rows=_with(ROWS, 5, "t", "nan")), "row 6 (line 7), column t = 'nan'"),
    ("1-time-1e9", lambda c: _track(c, rows=_with(ROWS, len(ROWS) - 1, "t", 1e9)),
     "column t = '1000000000.0': expected a flight lasting problem.flight_duration_min_s"),
    ("1-warm-start-time-1e9", lambda c: _warm(c, rows=_with(ROWS, len(ROWS) - 1, "t", 1e9)),
     "expected a flight lasting problem.flight_duration_min_s"),
    ("1-flight-zero-length", lambda c: _track(c, rows=fake_rows(t_end=0.3)),
     f"row {N_STANCE + 2} (line {N_STANCE + 3}), column t"),
    ("1-flight-one-row", lambda c: _mujoco(c, rows=ROWS[:N_STANCE + 1]), "expected at least 2 rows of phase flight"),
    ("1-flight-before-takeoff", lambda c: _mujoco(c, rows=_with(ROWS, N_STANCE, "t", 0.25)),
     f"row {N_STANCE + 1} (line {N_STANCE + 2}), column t = '0.25': expected the takeoff"),
    ("1-time-falls-in-stance", lambda c: _track(c, rows=_with(ROWS, 4, "t", 0.01)),
     "row 5 (line 6), column t = '0.01': expected a time after the row before's"),
    ("1-stance-after-flight", lambda c: _warm(c, rows=_stance_after_flight()),
     f"row {len(ROWS)} (line {len(ROWS) + 1}), column phase = 'stance'"),
    ("1-stance-empty", lambda c: _track(c, rows=ROWS[N_STANCE:]), "expected at least 2 rows of phase stance"),
    ("1-phase-unknown", lambda c: _track(c, rows=_with(ROWS, 2, "phase", "landing")),
     "row 3 (line 4), column phase = 'landing'"),
    ("1-stance-not-from-zero", lambda c: _track(c, rows=_with(ROWS, 0, "t", -0.1)), "row 1 (line 2), column t"),
    ("1-stance-too-short", lambda c: _warm(c, rows=fake_rows(t_takeoff=0.01, t_end=0.2)),
     "expected a stance lasting problem.stance_duration_min_s"),
    ("1-column-missing", lambda c: _warm(c, header=_drop_column("tau2")[0], rows=_drop_column("tau2")[1]),
     "columns tau2 missing"),
    ("1-cell-non-numeric", lambda c: _track(c, rows=_with(ROWS, 7, "theta1", "abc")),
     "row 8 (line 9), column theta1 = 'abc': expected a number"),
    ("1-cell-empty", lambda c: _mujoco(c, rows=_with(ROWS, 9, "dx_G", "")), "row 10 (line 11), column dx_G = ''"),
    ("1-cell-beyond-header", lambda c: _track(c, rows=[*ROWS[:6], [*ROWS[6], 1.0], *ROWS[7:]]),
     "row 7 (line 8), column <beyond the header>"),
    ("1-sweep-start-time-inf", lambda c: _resume(c, point_csv=_with(ROWS, 3, "t", "inf")),
     "row 4 (line 5), column t = 'inf'"),
    ("1-sweep-start-flight-too-long", lambda c: _resume(c, point_csv=fake_rows(t_end=1.5)),
     "expected a flight lasting"),
    # 2: a sweep folder is input (resumed: refused with the file's name, the folder as it was)
    ("2-manifest-not-json", lambda c: _resume(c, edit=_text("sweep.json", "{spec: [1, 2")),
     "sweep.json: expected a JSON file"),
    ("2-manifest-not-utf8", lambda c: _resume(c, edit=_text("sweep.json", b'{"spec": "\xff"}')),
     "sweep.json: expected a JSON file"),
    ("2-manifest-a-list", lambda c: _resume(c, edit=_text("sweep.json", "[1, 2]\n")),
     "sweep.json: expected a JSON mapping (it holds a list)"),
    ("2-point-not-json", lambda c: _resume(c, edit=_text("points/0.json", '{"point": 0,')),
     "points/0.json: expected a JSON file"),
    ("2-point-a-list", lambda c: _resume(c, edit=_text("points/0.json", "[0, 1]")),
     "points/0.json: expected a point's JSON mapping (it holds a list)"),
    ("2-point-misses-keys", lambda c: _resume(c, edit=_point(lambda r: _drop(r, "success", "jump_height_m"))),
     "points/0.json: expected a point's keys (success, jump_height_m missing)"),
    ("2-point-other-index", lambda c: _resume(c, edit=_point(lambda r: {**r, "point": 2})),
     "points/0.json: expected point = 0"),
    ("2-point-other-value", lambda c: _resume(c, edit=_point(lambda r: {**r, SWEEP_SET.split("=")[0]: 1.5})),
     "points/0.json: expected robot.spring.stiffness_N_per_mm = 1.0"),
    ("2-point-success-a-string", lambda c: _resume(c, edit=_point(lambda r: {**r, "success": "yes"})),
     "points/0.json: expected success true or false"),
    ("2-point-height-a-string", lambda c: _resume(c, edit=_point(lambda r: {**r, "jump_height_m": "high"})),
     "points/0.json: expected jump_height_m a finite number"),
    ("2-stray-copy", lambda c: _resume(c, edit=_copy_point("0 (copy).json")),
     "points/0 (copy).json: expected only the points' files"),
    ("2-point-beyond-the-grid", lambda c: _resume(c, edit=_points_beyond),
     "points/7.csv: expected a point of this sweep's grid"),
    ("2-points-a-file", lambda c: _resume(c, edit=_points_a_file), "points: expected a folder"),
    # 4: values checked where they are converted (in SI, each free bound, every grid value), before work
    ("4-si-overflow", lambda c: ["solve", c.config("robot: {spring: {stiffness_N_per_mm: 1.0e+307}}\n")],
     "robot.spring.stiffness_N_per_mm = 1e+307: expected a number finite in SI"),
    ("4-si-underflow", lambda c: ["solve", c.config("robot: {links: {body: {mass_g: 5.0e-324}}}\n")],
     "robot.links.body.mass_g = 5e-324: expected a number > 0 in SI too"),
    ("4-integer-beyond-a-float", lambda c: ["solve", c.config(f"robot: {{spring: {{pretension_N: {10 ** 400}}}}}\n")],
     "robot.spring.pretension_N = 1000"),
    ("4-integer-of-5000-digits", lambda c: ["solve", c.config(f"robot: {{spring: {{pretension_N: {'7' * 5000}}}}}\n")],
     "expected numbers Python can read"),
    ("4-free-stiffness-negative", lambda c: ["design", c.config(
        "design: {free: {robot.spring.stiffness_N_per_mm: [-5, 5]}}\n")],
     "design.free.robot.spring.stiffness_N_per_mm[0] = -5.0: expected a number >= 0"),
    ("4-free-pulley-negative", lambda c: ["design", c.config(
        "design: {free: {robot.spring.hip_pulley_radius_mm: [-1, 50]}}\n")],
     "design.free.robot.spring.hip_pulley_radius_mm[0] = -1.0: expected a number >= 0"),
    ("4-free-pretension-negative", lambda c: ["design", c.config(
        "design: {free: {robot.spring.pretension_N: [-2, 500]}}\n")],
     "design.free.robot.spring.pretension_N[0] = -2.0: expected a number >= 0"),
    ("4-free-si-overflow", lambda c: ["design", c.config(
        "design: {free: {robot.spring.stiffness_N_per_mm: [0, 1.0e+307]}}\n")],
     "design.free.robot.spring.stiffness_N_per_mm[1] = 1e+307: expected a number finite in SI"),
    ("4-sweep-integer-key-midpoint", lambda c: _sweep_set(c, "baseline.starts=1:2:3"),
     "--set (value 2 of 3): baseline.starts = 1.5: expected an integer"),
    ("4-sweep-intervals-midpoint", lambda c: _sweep_set(c, "problem.flight_intervals=10:11:3"),
     "problem.flight_intervals = 10.5: expected an integer"),
    ("4-sweep-si-overflow", lambda c: _sweep_set(c, "robot.spring.stiffness_N_per_mm=1e306:1e307:2"),
     "robot.spring.stiffness_N_per_mm = 1e+306: expected a number finite in SI"),
    # 5: an optional dependency missing (Dask hidden from the process)
    ("5-baseline-scheduler-without-dask", lambda c: _no_dask(c, ["baseline", MODEL_A, "--starts", "1", "--scheduler",
                                                                 SCHEDULER]), "pip install -e '.[dask]'"),
    ("5-track-scheduler-without-dask", lambda c: _no_dask(c, ["track", c.result(), "--scheduler", SCHEDULER]),
     "pip install -e '.[dask]'"),
    ("5-sweep-scheduler-without-dask-leaves-no-folder", _no_dask_fresh, "pip install -e '.[dask]'"),
    ("5-sweep-scheduler-without-dask-over-a-result", lambda c: _no_dask(c, [*_sweep_set(c, SWEEP_SET), "--scheduler",
                                                                            SCHEDULER]), "--scheduler"),
]


def test_the_case_ids_name_their_class():
    assert {c[0].split("-")[0] for c in CASES} == set(CLASSES)
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("label,build,expect", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2(base, tmp_path, label, build, expect):
    case = Case(base, tmp_path)
    args = [str(a) for a in build(case)]
    if "--out" not in args:
        args += ["--out", str(base["earlier"]), "--force"]
    before = _snapshot(*case.watch)
    r = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120, env={**os.environ, **case.env})
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr[-800:], r.stdout[-400:])
    assert "Traceback" not in r.stderr and len(lines) == 1, r.stderr[-800:]
    assert len(lines[0]) < 300 and expect in lines[0], lines[0]
    assert _snapshot(*case.watch) == before
    if case.absent is not None:
        assert not case.absent.exists()


def test_run_sweep_without_dask_makes_no_folder(tmp_path, monkeypatch):
    """The library's own check (not the CLI's): run_sweep with a scheduler and no Dask refuses before its folder."""
    from jumpopt.app.sweep import run_sweep
    from jumpopt.workers import SchedulerError
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(SchedulerError, match=r"pip install -e '\.\[dask\]'"):
        run_sweep(load_config(FAST), [SWEEP_SET], tmp_path / "s", scheduler=SCHEDULER, progress=False)
    assert not (tmp_path / "s").exists()
