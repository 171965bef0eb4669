"""A result folder written whole: one result per folder, never over a result without ``force``.

A command writes into a :class:`ResultFolder`: a staging folder beside the target, swapped in whole
when the command has finished (``commit``). So a result folder always holds one command's complete
output for one config: an interrupted or crashed run leaves the previous result (or nothing) as it
was, ``--force`` replaces the whole previous folder (no stale files), and a second writer to the
same folder is refused while the first holds its lock. Single files: :mod:`jumpopt.app.atomic_files`.

The lock, the staging folder and the trash of a commit sit beside the target under a short name made from
a hash of the target's name (``.jumpopt-<hash>.lock``, ``.jumpopt-<hash>.partial-<pid>-…``,
``.jumpopt-<hash>.old-<pid>-…``), so that any legal folder name (up to 255 bytes) can be a target. The
lock (:class:`FolderLock`, also taken by ``sweep``, which writes in place) holds its writer's pid; a run
killed outright (``kill -9``) leaves its staging folder and lock file, and the next run that takes the
target's lock removes them when their pid is no longer alive (and puts back a previous result a kill
during a commit left in the trash).
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import os
import re
import shutil
import tempfile
from pathlib import Path

from jumpopt.app.atomic_files import _umask
from jumpopt.config.schema import short_path

#: errors that can only come from writing (whatever the file)
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EROFS, errno.EDQUOT, errno.EFBIG})


class StopFlag:
    """Whether Ctrl-C or SIGTERM arrived during a command: set by the command line's signal handler
    (:func:`jumpopt.app.cli.main`), a plain attribute (a handler must not take a lock, as
    ``threading.Event.set`` does). A signal that lands while C code runs (CasADi, IPOPT, scipy) can be caught
    there and never reach Python as an interrupt, and the run then goes on to a result it was asked not to
    keep, whose checks the lost interrupt may have cut short: so :func:`write_result` refuses to commit after
    it, and ``sweep`` records no point after it. (Not set for ``track`` and ``baseline``, which poll their
    stop and keep what finished, marked interrupted.)"""
    __slots__ = ("requested",)

    def __init__(self):
        self.requested = False


STOP = StopFlag()


class ResultExistsError(RuntimeError):
    """The output folder already holds a result and --force was not given."""


class OutputError(RuntimeError):
    """The output folder cannot be used (a file, not creatable, locked by another run)."""


def _stem(out: Path) -> str:
    """The name, beside ``out``, that its lock, staging folders and trash begin with: short whatever the length
    of ``out``'s own name (a 255-byte name leaves no room for a suffix)."""
    return ".jumpopt-" + hashlib.sha256(os.fsencode(out.name)).hexdigest()[:16]


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (another user's counts)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def write_error(exc: OSError, out: Path, staging: Path | None = None) -> OSError | OutputError:
    """``exc`` as a one-line :class:`OutputError` saying the write failed, when it comes from writing the
    result folder ``out`` (a file under ``out`` or under its staging folder, or an error only a write
    raises); else ``exc`` itself."""
    name = os.fsdecode(exc.filename) if exc.filename is not None else ""
    inside = None
    for base in [b for b in (staging, out) if b is not None]:
        if name == str(base) or name.startswith(str(base) + os.sep):
            inside = name[len(str(base)):].lstrip(os.sep)
            break
    if inside is None and exc.errno not in WRITE_ERRNOS:
        return exc
    what = f" {short_path(inside, 60)}" if inside else ("" if not name else f" {short_path(name)!r}")
    return OutputError(f"--out = {short_path(out)!r}: cannot write{what} ({exc.strerror or exc}): "
                       "expected a writable folder with room for the result")


class FolderLock:
    """The lock of the folder ``out`` (every command that writes ``out`` holds it): a file beside ``out``,
    ``flock``-ed while held, that holds the writer's pid. ``with FolderLock(out):`` or ``acquire()`` /
    ``release()``. A second writer gets a one-line :class:`OutputError` naming the first one's pid. Taking
    the lock removes the staging folders and trash of earlier runs on ``out`` whose process is gone."""

    def __init__(self, out: str | Path):
        self.out = Path(out)
        self.path = self.out.parent / f"{_stem(self.out)}.lock"
        self._fd: int | None = None

    def acquire(self) -> FolderLock:
        out = self.out
        where = f"--out = {short_path(out)!r}"
        try:
            if out.exists() and not out.is_dir():
                raise OutputError(f"{where}: expected a folder (it is a file)")
            try:
                out.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"{where}: cannot write there ({exc.strerror}): expected a folder that can be "
                                  "created") from None
            self._fd = self._lock(where)
            self.clean_stale()
        except OSError as exc:
            self.release()
            raise OutputError(f"{where}: cannot write there ({exc.strerror or exc}): expected a writable "
                              "folder") from None
        except BaseException:
            self.release()
            raise
        return self

    def _lock(self, where: str) -> int:
        while True:
            # opened without truncating: the holder's pid stays readable to a second writer
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o666 & ~_umask())
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = os.pread(fd, 32, 0).decode("ascii", "replace").split()
                os.close(fd)
                holder = f"pid {pid[0]}" if pid else "pid unknown"
                raise OutputError(f"{where}: another jumpopt run ({holder}) is writing there; expected a folder "
                                  "no other run uses") from None
            except BaseException:
                os.close(fd)
                raise
            try:                  # a holder may have released (unlinked) the file between our open and flock
                st, now = os.fstat(fd), os.stat(self.path)
                same = (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino)
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                return fd
            os.close(fd)

    def clean_stale(self) -> None:
        """Remove what runs on ``out`` killed outright left beside it (their staging folders and trash),
        when their process is gone; a previous result a kill during a commit left in the trash goes back
        in place first. Call with the lock held."""
        out, stem = self.out, _stem(self.out)
        pattern = re.compile(re.escape(stem) + r"\.(partial|old)-(\d+)-")
        found = sorted(self.out.parent.glob(f"{stem}.*"), key=lambda p: not p.name.startswith(f"{stem}.old-"))
        for p in found:                       # the trash first: it may hold the previous result
            m = pattern.match(p.name)
            if m is None or not p.is_dir() or (pid_alive(int(m.group(2))) and int(m.group(2)) != os.getpid()):
                continue
            if m.group(1) == "old" and (p / "old").is_dir() and not os.path.lexists(out):
                os.replace(p / "old", out)
            shutil.rmtree(p, ignore_errors=True)

    def release(self) -> None:
        if self._fd is not None:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


class ResultFolder:
    """``with ResultFolder(out, force) as folder:`` write into ``folder.path``, then ``folder.commit()``.

    Without ``commit`` (an exception, Ctrl-C) the staging folder is removed and ``out`` is untouched.
    """

    def __init__(self, out: str | Path, force: bool = False):
        self.out = Path(out)
        self.force = force
        self.path: Path | None = None
        self._lock = None
        self.committed = False

    def __enter__(self) -> ResultFolder:
        out = self.out
        self._lock = FolderLock(out).acquire()
        try:
            if out.is_dir() and any(out.iterdir()) and not self.force:
                raise ResultExistsError(f"{short_path(out)} holds a result: pass --force to replace it")
            self.path = Path(tempfile.mkdtemp(prefix=f"{_stem(out)}.partial-{os.getpid()}-", dir=out.parent))
            os.chmod(self.path, 0o777 & ~_umask())
        except OSError as exc:
            self._release()
            raise OutputError(f"--out = {short_path(out)!r}: cannot write there ({exc.strerror or exc}): "
                              "expected a writable folder") from None
        except BaseException:
            self._release()
            raise
        return self

    def commit(self) -> Path:
        """Put the staged result in place of ``out`` (the old folder, if any, is removed). Interrupted
        between its two renames, the old folder goes back in place (a kill: the next run puts it back)."""
        out = self.out
        trash = None
        try:
            if out.exists():
                trash = Path(tempfile.mkdtemp(prefix=f"{_stem(out)}.old-{os.getpid()}-", dir=out.parent))
                os.replace(out, trash / "old")
            os.replace(self.path, out)
            self.committed = True
        except BaseException as exc:
            if trash is not None and (trash / "old").is_dir() and not os.path.lexists(out):
                os.replace(trash / "old", out)
            self.committed = not os.path.lexists(self.path)     # an interrupt just after the second rename
            if isinstance(exc, OSError):
                raise OutputError(f"--out = {short_path(out)!r}: cannot write there ({exc.strerror or exc}): "
                                  "expected a writable folder") from None
            raise
        finally:
            if trash is not None:
                shutil.rmtree(trash, ignore_errors=True)
        return out

    def _release(self):
        if self._lock is not None:
            self._lock.release()
            self._lock = None

    def __exit__(self, *exc) -> None:
        if self.path is not None and not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)
        self._release()


def refuse_over_input(out: str | Path | None, source: str | Path, what: str = "RESULT_DIR") -> None:
    """An ``--out`` that is the input folder ``source`` or holds it is refused (``--force`` would replace it whole,
    the input with it)."""
    if out is None:
        return
    o, src = Path(out).resolve(), Path(source).resolve()
    if o == src or o in src.parents:
        raise OutputError(f"--out = {short_path(out)!r}: expected a folder that neither is nor holds {what} "
                          f"({short_path(source)!r}): --force replaces the whole folder")


def write_result(out: str | Path, force: bool, work):
    """``work(folder)`` into a staged :class:`ResultFolder` for ``out``, committed if it returns;
    returns what ``work`` returned. Once :data:`STOP` is requested the commit is refused with a
    KeyboardInterrupt (``out`` stays as it was)."""
    with ResultFolder(out, force) as folder:
        try:
            result = work(folder.path)
        except OSError as exc:             # writing the result failed: one line naming the file
            err = write_error(exc, folder.out, folder.path)
            if err is exc:
                raise
            raise err from None
        if STOP.requested:
            raise KeyboardInterrupt
        folder.commit()
    return result

