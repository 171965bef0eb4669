"""A result folder written whole: one result per folder, never over a result without ``force``.

A command writes into a :class:`ResultFolder`: a staging folder beside the target, swapped in whole
when the command has finished (``commit``). So a result folder always holds one command's complete
output for one config: an interrupted or crashed run leaves the previous result (or nothing) as it
was, ``--force`` replaces the whole previous folder (no stale files), and a second writer to the
same folder is refused while the first holds its lock. Single files: :mod:`jumpopt.app.atomic_files`.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from jumpopt.app.atomic_files import _umask


class ResultExistsError(RuntimeError):
    """The output folder already holds a result and --force was not given."""


class OutputError(RuntimeError):
    """The output folder cannot be used (a file, not creatable, locked by another run)."""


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
        if out.exists() and not out.is_dir():
            raise OutputError(f"--out = {str(out)!r}: expected a folder (it is a file)")
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--out = {str(out)!r}: expected a folder that can be created ({exc.strerror})") from None
        lock_path = out.parent / f".{out.name}.lock"
        try:
            self._lock = open(lock_path, "w")  # noqa: SIM115 - held until __exit__
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._lock.close()
            self._lock = None
            raise OutputError(f"--out = {str(out)!r}: another jumpopt run is writing there; "
                              "expected a folder no other run uses") from None
        except OSError as exc:
            raise OutputError(f"--out = {str(out)!r}: expected a writable folder ({exc.strerror})") from None
        if out.is_dir() and any(out.iterdir()) and not self.force:
            self._release()
            raise ResultExistsError(f"{out} holds a result: pass --force to replace it")
        self.path = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
        os.chmod(self.path, 0o777 & ~_umask())
        return self

    def commit(self) -> Path:
        """Put the staged result in place of ``out`` (the old folder, if any, is removed)."""
        out = self.out
        trash = None
        if out.exists():
            trash = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
            os.replace(out, trash / "old")
        os.replace(self.path, out)
        if trash is not None:
            shutil.rmtree(trash, ignore_errors=True)
        self.committed = True
        return out

    def _release(self):
        if self._lock is not None:
            try:
                os.unlink(self._lock.name)
            except OSError:
                pass
            self._lock.close()
            self._lock = None

    def __exit__(self, *exc) -> None:
        if self.path is not None and not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)
        self._release()


def write_result(out: str | Path, force: bool, work):
    """``work(folder)`` into a staged :class:`ResultFolder` for ``out``, committed if it returns;
    returns what ``work`` returned."""
    with ResultFolder(out, force) as folder:
        result = work(folder.path)
        folder.commit()
    return result

