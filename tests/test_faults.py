"""Fault injection: every class of bad input gives exit status 2, one line under 300 characters on
stderr, no traceback, and leaves an earlier result untouched (each command is pointed at it with
--force, so only the check at the boundary protects it)."""

import hashlib
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .helpers import CONFIGS

CLI = [sys.executable, "-m", "jumpopt"]
MODEL_A = CONFIGS / "model_a.yaml"


def _snapshot(folder: Path) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    out = tmp_path_factory.mktemp("earlier") / "result"
    r = subprocess.run([*CLI, "statics", str(MODEL_A), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def _config(tmp_path, text: str, name="bad.yaml") -> Path:
    p = tmp_path / name
    p.write_text(f"extends: {MODEL_A}\n{text}")
    return p


def _file(tmp_path, name, data: str | bytes) -> Path:
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p


def _laughs(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return _file(tmp_path, "laughs.yaml", "\n".join(lines) + "\nname: laughs\n")


#: (id, command args built from tmp_path, text the message must contain)
CASES = [
    ("unknown ipopt option", lambda t: ["solve", _config(t, "solver: {ipopt: {tolx: 1.0e-6}}\n")],
     "solver.ipopt.tolx"),
    ("ipopt option type", lambda t: ["solve", _config(t, "solver: {ipopt: {max_iter: many}}\n")],
     "solver.ipopt.max_iter"),
    ("ipopt option value", lambda t: ["solve", _config(t, "solver: {ipopt: {mu_strategy: quick}}\n")],
     "one of monotone, adaptive"),
    ("warm-start ipopt option", lambda t: ["solve", _config(t, "solver: {warm_start_ipopt: {mu_init: -1}}\n")],
     "solver.warm_start_ipopt.mu_init"),
    ("unknown fatrop option", lambda t: ["solve", _config(t, "solver: {name: fatrop, fatrop: {mu_strategy: "
                                                             "adaptive}}\n")], "solver.fatrop.mu_strategy"),
    ("fatrop option type", lambda t: ["solve", _config(t, "solver: {name: fatrop, fatrop: {tol: small}}\n")],
     "solver.fatrop.tol"),
    ("hip outside its range", lambda t: ["solve", _config(t, "initial_posture: {hip_deg: 150}\n")],
     "initial_posture.hip_deg"),
    ("knee outside its range", lambda t: ["solve", _config(t, "initial_posture: {knee_deg: 10}\n")],
     "initial_posture.knee_deg"),
    ("body angle bounds crossed", lambda t: ["solve", _config(
        t, "problem: {body_angle_min_deg: 30, body_angle_max_deg: -30}\n")], "problem.body_angle_min_deg"),
    ("negative seed in the config", lambda t: ["baseline", _config(t, "baseline: {seed: -1}\n")], "baseline.seed"),
    ("negative seed on the command line", lambda t: ["baseline", MODEL_A, "--seed", "-3"], "--seed = -3"),
    ("zero starts", lambda t: ["baseline", MODEL_A, "--starts", "0"], "--starts = 0"),
    ("config not UTF-8", lambda t: ["solve", _file(t, "raw.yaml", b"name: \xff\xfe Model\n")], "UTF-8"),
    ("YAML syntax", lambda t: ["solve", _file(t, "raw.yaml", b"name: [a, b\n")], "yaml syntax"),
    ("duplicate key", lambda t: ["solve", _file(t, "raw.yaml", f"extends: {MODEL_A}\nname: a\nname: b\n".encode())],
     "duplicate key"),
    ("hostile YAML (aliases)", lambda t: ["solve", _laughs(t)], "anchors and aliases"),
    ("a huge unknown value", lambda t: ["solve", _config(t, "colour: [" + ", ".join(["1"] * 200000) + "]\n")],
     "colour"),
    ("mesh too large", lambda t: ["solve", _config(t, "problem: {stance_intervals: 1000000000}\n")],
     "problem.stance_intervals"),
    ("last index equal to the degree", lambda t: ["baseline", _config(
        t, "baseline: {last_index: 3, fixed_start_points: 1, fixed_end_points: 1}\n")], "baseline.last_index"),
    ("--out is a file", lambda t: ["statics", MODEL_A, "--out", _file(t, "afile", "x")], "it is a file"),
    ("--out under a file", lambda t: ["statics", MODEL_A, "--out", _file(t, "bfile", "x") / "sub"], "--out"),
    ("--out not creatable", lambda t: ["statics", MODEL_A, "--out", "/proc/no-such-dir/out"], "--out"),
    ("codegen cache under a file", lambda t: ["solve", _config(
        t, f"problem: {{stance_intervals: 8, flight_intervals: 4}}\nsolver: {{codegen: true, "
           f"codegen_cache_dir: {_file(t, 'cfile', 'x') / 'cache'}}}\n")], "codegen"),
    ("warm start: garbage", lambda t: ["solve", MODEL_A, "--warm-start", _file(t, "g.csv", "\x00garbage\n")],
     "--warm-start"),
    ("warm start: header only", lambda t: ["solve", MODEL_A, "--warm-start", _file(
        t, "h.csv", "t,phase,x_G,z_G,phi,theta1,theta2,dx_G,dz_G,dphi,dtheta1,dtheta2,tau1,tau2,f_x,f_z,"
                    "spring_extension_m,spring_force_N\n")], "--warm-start"),
    ("warm start: a JSON file", lambda t: ["solve", MODEL_A, "--warm-start", _file(t, "s.json", '{"a": 1}\n')],
     "--warm-start"),
    ("warm start: missing", lambda t: ["solve", MODEL_A, "--warm-start", t / "nowhere"], "--warm-start"),
    ("unreachable scheduler", lambda t: ["baseline", MODEL_A, "--starts", "1", "--scheduler", "tcp://127.0.0.1:9"],
     "--scheduler"),
    ("compare: names collide", lambda t: ["compare", MODEL_A, _config(t, "name: Model A\n")], "name = 'Model A'"),
]


@pytest.mark.parametrize("label,build,expect", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2(tmp_path, earlier, label, build, expect):
    before = _snapshot(earlier)
    args = [str(a) for a in build(tmp_path)]
    if "--out" not in args:
        args += ["--out", str(earlier), "--force"]
    t0 = time.time()
    r = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)
    took = time.time() - t0
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr[-800:], r.stdout[-400:])
    assert "Traceback" not in r.stderr and len(lines) == 1, r.stderr[-800:]
    assert len(lines[0]) < 300 and expect in lines[0], lines[0]
    assert took < 60
    assert _snapshot(earlier) == before


def test_a_full_output_device(tmp_path):
    """A result folder on a 16 KiB file system: writing fails, one line, exit 2, nothing half-written."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        r = subprocess.run([*CLI, "statics", str(MODEL_A), "--out", str(mnt / "out")], capture_output=True, text=True,
                           timeout=120)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-800:]
        assert "No space left" in lines[0] and len(lines[0]) < 300
        assert not (mnt / "out").exists() and os.listdir(mnt) == []
    finally:
        subprocess.run(["umount", str(mnt)])
