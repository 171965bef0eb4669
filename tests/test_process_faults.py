"""Issue 30, classes 3, 6 and 7, through the command line (subprocesses): a second writer to a folder is
refused (every writing command takes the folder's lock, ``sweep`` too), file-system errors are one line
saying read or write, and SIGTERM is handled as Ctrl-C (exit 143) while a ``kill -9`` leaves what the
next run on the same folder cleans up.

Each case asserts the exit status, one stderr line under 300 characters where a message is expected, no
traceback, the parent folder's listing (no staging folder, no lock left) and, where there is one, an
earlier result byte-identical. The timed cases wait for a marker (the staging folder, a line of output),
never a fixed sleep, with generous timeouts (a loaded 2-core machine)."""

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from jumpopt.config.schema import short_path

from .helpers import CONFIGS, quick_config
from .helpers import group_alive as _group_alive

#: the classes of issue 30 this file covers (a generated table counts the cases per class from the ids)
CLASSES = {"3": "a second writer", "6": "file-system errors", "7": "SIGTERM and kill -9"}

CLI = [sys.executable, "-m", "jumpopt"]
MODEL_A = CONFIGS / "model_a.yaml"
FAST = CONFIGS / "model_a_fast.yaml"
WAIT = 300                    # seconds a marker may take to appear (a loaded machine)
COARSE = {"problem": {"stance_intervals": 40, "flight_intervals": 20}}
SWEEP_SET = ["--set", "robot.spring.stiffness_N_per_mm=1:3:20"]


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------

def jumpopt(*args, timeout=600):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def _snapshot(folder: Path) -> dict:
    """Every file under ``folder`` by its relative path, as a hash of its bytes."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _listing(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir())


def _staging(parent: Path) -> list[str]:
    return [n for n in _listing(parent) if n.startswith(".jumpopt-") and ".partial-" in n]


def _one_line(stderr: str) -> str:
    """The one line of a message on stderr, under 300 characters, no traceback."""
    lines = stderr.strip().splitlines()
    assert "Traceback" not in stderr, stderr[-2000:]
    assert len(lines) == 1, stderr[-2000:]
    assert len(lines[0]) < 300, lines[0]
    return lines[0]


class Run:
    """A command started in its own process group, its stdout and stderr into files."""

    def __init__(self, args, logs: Path, name: str = "run", stdin=None, argv=None):
        logs.mkdir(parents=True, exist_ok=True)
        self.out_file, self.err_file = logs / f"{name}.out", logs / f"{name}.err"
        with open(self.out_file, "w") as out, open(self.err_file, "w") as err:
            self.proc = subprocess.Popen(argv or [*CLI, *map(str, args)], stdout=out, stderr=err, stdin=stdin,
                                         text=True, start_new_session=True)
        self.pid = self.proc.pid

    @property
    def stdout(self) -> str:
        return self.out_file.read_text()

    @property
    def stderr(self) -> str:
        return self.err_file.read_text()

    def wait_for(self, ready, what: str, timeout: float = WAIT) -> None:
        """Until ``ready()`` holds; fails if the command ends first or it takes longer than ``timeout``."""
        t0 = time.monotonic()
        while not ready():
            if self.proc.poll() is not None:
                pytest.fail(f"exit {self.proc.returncode} before {what}: {self.stdout[-800:]} {self.stderr[-800:]}")
            if time.monotonic() - t0 > timeout:
                pytest.fail(f"no {what} after {timeout} s: {self.stdout[-800:]} {self.stderr[-800:]}")
            time.sleep(0.1)

    def wait(self, timeout: float = 120) -> int:
        return self.proc.wait(timeout=timeout)

    def gone(self, timeout: float = 30) -> bool:
        """Whether the whole process group (the pool's workers too) is gone within ``timeout``."""
        t0 = time.monotonic()
        while _group_alive(self.pid) and time.monotonic() - t0 < timeout:
            time.sleep(0.1)
        return not _group_alive(self.pid)

    def kill(self) -> None:
        if _group_alive(self.pid):
            os.killpg(self.pid, signal.SIGKILL)
        self.proc.wait(timeout=30)


@pytest.fixture
def runs():
    """Started commands, their process groups killed at the end whatever happened."""
    started: list[Run] = []
    yield started
    for r in started:
        try:
            r.kill()
        except (ProcessLookupError, PermissionError, subprocess.TimeoutExpired):
            pass


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    """An earlier result (``jumpopt statics``); each case works on a copy."""
    out = tmp_path_factory.mktemp("earlier") / "result"
    r = jumpopt("statics", MODEL_A, "--out", out)
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture
def result(tmp_path, earlier):
    """A copy of the earlier result, alone in its parent folder ``w``: (folder, its snapshot)."""
    out = tmp_path / "w" / "out"
    shutil.copytree(earlier, out)
    return out, _snapshot(out)


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    """A solve result folder to track (the one real solve run to its end here)."""
    out = tmp_path_factory.mktemp("solved") / "solve"
    r = jumpopt("solve", FAST, "--out", out, "--no-verify")
    assert r.returncode == 0, r.stdout[-1500:] + r.stderr[-1500:]
    return out


LOCK_HOLDER = """
import sys
from jumpopt.app.result_folder import FolderLock
with FolderLock(sys.argv[1]):
    print("locked", flush=True)
    sys.stdin.read()
"""


# ------------------------------------------------------------------------------------------------
# 3. a second writer
# ------------------------------------------------------------------------------------------------

#: (id, the second writer's arguments given its --out, a config for the sweep, the solved folder)
SECOND_WRITER = [
    ("3-sweep-force", lambda out, q, s: ["sweep", q, *SWEEP_SET, "--no-verify", "--out", out, "--force"]),
    ("3-sweep-resume", lambda out, q, s: ["sweep", q, *SWEEP_SET, "--no-verify", "--out", out]),
    ("3-statics-force", lambda out, q, s: ["statics", MODEL_A, "--out", out, "--force"]),
    ("3-solve-force", lambda out, q, s: ["solve", FAST, "--out", out, "--force"]),
    ("3-baseline-force", lambda out, q, s: ["baseline", MODEL_A, "--starts", "1", "--out", out, "--force"]),
    ("3-design-force", lambda out, q, s: ["design", CONFIGS / "model_a_design.yaml", "--out", out, "--force"]),
    ("3-compare-force", lambda out, q, s: ["compare", MODEL_A, CONFIGS / "model_b.yaml", "--out", out, "--force"]),
    pytest.param("3-track-force", lambda out, q, s: ["track", s, "--trials", "1", "--out", out, "--force"],
                 marks=pytest.mark.slow, id="3-track-force"),      # a full solve first (the folder to track)
]


@pytest.mark.parametrize("case,build", SECOND_WRITER, ids=[c[0] if isinstance(c, tuple) else c.id
                                                           for c in SECOND_WRITER])
def test_a_second_writer_is_refused(tmp_path, result, runs, request, case, build):
    """While another process holds the folder's lock (ResultFolder's, which sweep takes too), a writer is
    refused before it writes or removes anything: exit 2, one line naming the folder and the holder's pid."""
    out, before = result
    solved = request.getfixturevalue("solved") if case == "3-track-force" else None
    holder = Run([], tmp_path / "logs", "holder", stdin=subprocess.PIPE,
                 argv=[sys.executable, "-c", LOCK_HOLDER, str(out)])
    runs.append(holder)
    holder.wait_for(lambda: "locked" in holder.stdout, "the lock taken")
    r = jumpopt(*build(out, quick_config(tmp_path, name="sweep", **COARSE), solved), timeout=WAIT)
    assert r.returncode == 2, (r.returncode, r.stdout[-800:], r.stderr[-800:])
    line = _one_line(r.stderr)
    assert f"pid {holder.pid}" in line and short_path(out) in line and "another jumpopt run" in line, line
    assert _snapshot(out) == before
    holder.proc.stdin.close()
    assert holder.wait() == 0
    assert _listing(out.parent) == ["out"]              # the holder's lock went with it


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory):
    """A real sweep writing its folder (in place) while a second sweep with --force is started into it,
    then SIGTERM to the first: what each did."""
    root = tmp_path_factory.mktemp("sweep")
    cfg = quick_config(root, name="sweep", **COARSE)
    out = root / "w" / "sweep"
    first = Run(["sweep", cfg, *SWEEP_SET, "--no-verify", "--out", out], root / "logs", "first")
    try:
        first.wait_for(lambda: "sweep of" in first.stdout, "the sweep's first line")
        second = jumpopt("sweep", cfg, *SWEEP_SET, "--no-verify", "--out", out, "--force", timeout=WAIT)
        alive = first.proc.poll() is None
        manifest = (out / "sweep.json").read_text()
        os.kill(first.pid, signal.SIGTERM)
        rc = first.wait(timeout=WAIT)
        gone = first.gone()
    finally:
        first.kill()
    return {"first": first, "out": out, "second": second, "alive": alive, "manifest": manifest, "rc": rc,
            "gone": gone}


@pytest.mark.slow
@pytest.mark.parametrize("case", ["3-sweep-during-sweep"])
def test_a_second_sweep_into_a_running_sweep_is_refused(sweep_run, case):
    """A sweep writing in place holds its folder's lock; a second sweep with
    --force (which would remove the folder) is refused, naming the first one's pid."""
    s = sweep_run
    assert s["alive"], "the first sweep ended before the second one ran: " + s["first"].stdout[-800:]
    r = s["second"]
    assert r.returncode == 2, (r.returncode, r.stdout[-800:], r.stderr[-800:])
    line = _one_line(r.stderr)
    assert f"pid {s['first'].pid}" in line and short_path(s["out"]) in line, line
    assert '"spec"' in s["manifest"] and (s["out"] / "sweep.json").exists()    # the first one's folder stands


# ------------------------------------------------------------------------------------------------
# 6. file-system errors
# ------------------------------------------------------------------------------------------------

def _long_path(root: Path, leaf: str = "f.yaml") -> Path:
    """A path of about 5000 characters (each part a legal name, the whole beyond PATH_MAX)."""
    return root / ("d" * 200) / Path(*["e" * 250] * 19) / leaf


def _symlink_loop(t: Path) -> Path:
    (t / "loop1.yaml").symlink_to(t / "loop2.yaml")
    (t / "loop2.yaml").symlink_to(t / "loop1.yaml")
    return t / "loop1.yaml"


def _extends(t: Path, target: str, name="extends.yaml") -> Path:
    p = t / name
    p.write_text(f"extends: {target}\nname: x\n")
    return p


#: (id, args given tmp_path, an --out of its own (not the earlier result), "read" or "write", text expected)
FILE_SYSTEM = [
    ("6-extends-nul", lambda t: ["statics", _extends(t, '"a\\0b.yaml"')], False, "read", "NUL byte"),
    ("6-config-symlink-loop", lambda t: ["statics", _symlink_loop(t)], False, "read", "symlink loop"),
    ("6-extends-symlink-loop", lambda t: ["statics", _extends(t, str(_symlink_loop(t)))], False, "read",
     "symlink loop"),
    ("6-config-5000-chars", lambda t: ["statics", _long_path(t)], False, "read", "File name too long"),
    ("6-extends-5000-chars", lambda t: ["statics", _extends(t, str(_long_path(t)))], False, "read",
     "File name too long"),
    ("6-result-dir-5000-chars", lambda t: ["track", _long_path(t, "solve")], False, "read", "File name too long"),
    ("6-out-5000-chars", lambda t: ["statics", MODEL_A, "--out", _long_path(t, "out")], True, "write",
     "File name too long"),
]


@pytest.mark.parametrize("case,build,own_out,verb,expect", FILE_SYSTEM, ids=[c[0] for c in FILE_SYSTEM])
def test_a_file_system_error_is_one_short_line(tmp_path, result, case, build, own_out, verb, expect):
    out, before = result
    args = [str(a) for a in build(tmp_path)]
    if not own_out:
        args += ["--out", str(out), "--force"]
    r = jumpopt(*args, timeout=WAIT)
    assert r.returncode == 2, (r.returncode, r.stdout[-800:], r.stderr[-800:])
    line = _one_line(r.stderr)
    other = {"read": "write", "write": "read"}[verb]
    assert f"cannot {verb}" in line and f"cannot {other}" not in line and expect in line, line
    assert _snapshot(out) == before and _listing(out.parent) == ["out"]
    assert not (tmp_path / ("d" * 200)).exists()        # nothing of the long --out was made


@pytest.mark.parametrize("case", ["6-out-250-chars"])
def test_a_250_character_folder_name_is_written_and_replaced(tmp_path, case):
    """A legal 250-character folder name (the staging folder and the lock beside it
    have short names of their own): written, refused without --force, replaced with it."""
    out = tmp_path / "w" / ("g" * 250)
    r = jumpopt("statics", MODEL_A, "--out", out, timeout=WAIT)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr[-1500:]
    assert _listing(out.parent) == [out.name]
    assert _listing(out) == ["resolved_config.yaml", "statics.json", "statics.png"]
    before = _snapshot(out)
    r = jumpopt("statics", MODEL_A, "--out", out, timeout=WAIT)
    assert r.returncode == 2 and "--force" in _one_line(r.stderr)
    assert _snapshot(out) == before
    r = jumpopt("statics", MODEL_A, "--out", out, "--force", timeout=WAIT)
    assert r.returncode == 0, r.stderr[-1500:]
    assert _listing(out.parent) == [out.name]


# ------------------------------------------------------------------------------------------------
# 7. SIGTERM and kill -9
# ------------------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("case", ["7-sigterm-solve"])
def test_sigterm_stops_a_solve(tmp_path, result, runs, case):
    """SIGTERM (to the process alone) while IPOPT works: exit 143, one line, the
    earlier result it was replacing (--force) byte-identical, no staging folder or lock left."""
    out, before = result
    run = Run(["solve", FAST, "--out", out, "--force"], tmp_path / "logs")
    runs.append(run)
    run.wait_for(lambda: _staging(out.parent) and "guesses" in run.stdout, "the staging folder and the solve")
    os.kill(run.pid, signal.SIGTERM)
    assert run.wait(timeout=WAIT) == 143, run.stderr[-1500:]
    assert "terminated by SIGTERM" in _one_line(run.stderr)
    assert run.gone()
    assert _snapshot(out) == before and _listing(out.parent) == ["out"]


@pytest.mark.parametrize("case", ["7-sigterm-swallowed"])
def test_a_signal_that_c_code_swallowed_still_stops_the_commit(result, monkeypatch, capsys, case):
    """SIGTERM arriving while C code runs can be caught there (CasADi turns it into a failed evaluation, which
    IPOPT or a caller may step over) and never reach Python as an interrupt: seen on CI, where ``solve`` then
    went on to exit 0 and replace the earlier result. The run must still end as terminated, that result
    byte-identical, no staging folder or lock left."""
    import jumpopt.app.statics as statics
    from jumpopt.app.cli import main
    from jumpopt.app.result_folder import STOP

    out, before = result
    write = statics.write_statics_files
    handler = signal.getsignal(signal.SIGTERM)

    def write_after_a_swallowed_signal(*args, **kw):
        try:
            os.kill(os.getpid(), signal.SIGTERM)       # the handler raises here; C code would catch it
            time.sleep(0.5)
        except KeyboardInterrupt:
            pass
        return write(*args, **kw)

    monkeypatch.setattr(statics, "write_statics_files", write_after_a_swallowed_signal)
    assert main(["statics", str(MODEL_A), "--out", str(out), "--force"]) == 143
    assert "terminated by SIGTERM" in _one_line(capsys.readouterr().err)
    assert _snapshot(out) == before and _listing(out.parent) == ["out"]
    assert not STOP.requested                    # cleared as the run ends, not only when the next one starts
    # the stop belonged to that run: the next one in this process commits (and restored the handler)
    monkeypatch.setattr(statics, "write_statics_files", write)
    (out / "statics.json").unlink()
    assert main(["statics", str(MODEL_A), "--out", str(out), "--force"]) == 0
    assert (out / "statics.json").is_file() and signal.getsignal(signal.SIGTERM) is handler


@pytest.mark.slow
@pytest.mark.parametrize("case", ["7-sigterm-track"])
def test_sigterm_stops_track_and_its_workers(tmp_path, solved, runs, case):
    """SIGTERM to the command alone while two pool workers run trials: exit 143, the
    workers stopped at once and quietly (no BrokenPipeError), no staging folder or lock left; what is
    kept is whole (the finished trials, marked interrupted), as with Ctrl-C."""
    out = tmp_path / "w" / "tracking"
    run = Run(["track", solved, "--trials", 400, "--workers", 2, "--out", out], tmp_path / "logs")
    runs.append(run)
    run.wait_for(lambda: "success=" in run.stderr, "a finished trial")
    workers = [int(p) for p in subprocess.run(["pgrep", "-g", str(run.pid), "-f", "spawn_main"],
                                              capture_output=True, text=True).stdout.split()]
    assert workers, "no pool worker running"
    os.kill(run.pid, signal.SIGTERM)
    t0 = time.monotonic()
    while any(_pid_alive(w) for w in workers) and time.monotonic() - t0 < 30:
        time.sleep(0.05)
    took = time.monotonic() - t0
    assert run.wait(timeout=WAIT) == 143, run.stderr[-1500:]
    assert took < 5, f"the workers took {took:.1f} s to stop"
    assert run.gone()
    assert "Traceback" not in run.stderr and "BrokenPipeError" not in run.stderr, run.stderr[-2000:]
    assert _listing(out.parent) in ([], ["tracking"])
    if out.exists():
        assert json.loads((out / "tracking.json").read_text())["interrupted"] is True
        assert _listing(out) == ["heights.png", "resolved_config.yaml", "tracking.json", "tracking.png",
                                 "trials.csv"]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:                        # a zombie (not yet reaped by its parent) has stopped too
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


@pytest.mark.slow
@pytest.mark.parametrize("case", ["7-sigterm-sweep"])
def test_sigterm_stops_a_sweep_and_releases_its_lock(sweep_run, case):
    """A sweep (which writes in place, resumably) stopped by SIGTERM: exit 143, its
    lock released, no staging folder, the sweep not marked finished (a rerun resumes it)."""
    s = sweep_run
    assert s["rc"] == 143, s["first"].stderr[-1500:]
    assert s["gone"]
    assert "Traceback" not in s["first"].stderr
    assert s["first"].stderr.strip().splitlines()[-1].startswith("jumpopt: terminated by SIGTERM") or \
        '"interrupted": true' in (s["out"] / "sweep.json").read_text()
    assert _listing(s["out"].parent) == ["sweep"]
    assert '"finished": false' in (s["out"] / "sweep.json").read_text()


COMMIT_KILLED = """
import os, signal, sys
from jumpopt.app.result_folder import ResultFolder
with ResultFolder(sys.argv[1], force=True) as folder:
    (folder.path / "new.txt").write_text("a result never put in place")
    rename = os.replace
    def once(src, dst):
        rename(src, dst)
        os.kill(os.getpid(), signal.SIGKILL)
    os.replace = once
    folder.commit()
"""


@pytest.mark.parametrize("case", [pytest.param("7-kill9-solve", marks=pytest.mark.slow), "7-kill9-commit"])
def test_a_later_run_cleans_what_kill_9_left(tmp_path, result, runs, case):
    """A writer killed outright leaves its staging folder and lock file (here, while solving; or between
    the two renames of its commit, the earlier result moved aside): the next run on the same folder finds
    their pid gone, removes them (putting the earlier result back first) and goes on: here it refuses
    the earlier result without --force (exit 2, one line), which stands byte-identical."""
    out, before = result
    if case == "7-kill9-solve":
        run = Run(["solve", FAST, "--out", out, "--force"], tmp_path / "logs")
        runs.append(run)
        run.wait_for(lambda: _staging(out.parent), "the staging folder")
        os.killpg(run.pid, signal.SIGKILL)
        assert run.wait() == -signal.SIGKILL
        assert _snapshot(out) == before
    else:
        r = subprocess.run([sys.executable, "-c", COMMIT_KILLED, str(out)], capture_output=True, text=True,
                           timeout=WAIT)
        assert r.returncode == -signal.SIGKILL, r.stderr[-1500:]
        assert not out.exists()                         # the earlier result in the trash, the new one staged
    left = _listing(out.parent)
    assert any(n.endswith(".lock") for n in left) and _staging(out.parent), left    # what a kill leaves
    r = jumpopt("statics", MODEL_A, "--out", out, timeout=WAIT)
    assert r.returncode == 2, (r.returncode, r.stderr[-800:])
    assert "--force" in _one_line(r.stderr)
    assert _snapshot(out) == before and _listing(out.parent) == ["out"]
