"""Independent tasks (multistart starts, tracking trials) in this process, in a process pool or on a
Dask cluster, with a progress bar; Ctrl-C keeps what finished.

Library code: no signal handler is installed here (the CLI owns SIGINT); pool workers ignore SIGINT so
the parent alone decides, and terminates them.
"""

from __future__ import annotations

import ast
import contextlib
import multiprocessing as mp
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from tqdm import tqdm


class SchedulerError(ValueError):
    """The Dask scheduler given cannot be reached (bad input: one line, exit status 2)."""


def _ignore_sigint() -> None:
    """Pool worker initializer: the parent alone handles Ctrl-C (and ends the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _call(args):
    fn, a = args
    return fn(*a)


def require_dask(address) -> None:
    """Dask importable, before any work starts: else a one-line :class:`SchedulerError` saying what to install."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise SchedulerError(f"--scheduler = {str(address)!r}: expected Dask installed to reach a scheduler "
                             "(pip install -e '.[dask]')") from None


def connect(address: str):
    require_dask(address)
    from dask.distributed import Client
    try:
        return Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(f"--scheduler = {address!r}: expected a reachable Dask scheduler "
                             f"({type(exc).__name__}: {str(exc)[:100]})") from None


#: this many tasks or fewer run in this process: a spawned worker costs more to start (imports, CasADi)
#: than a few tasks take
IN_PROCESS_MAX_TASKS = 4


def main_script_needs_guard(path: str | None) -> bool:
    """True when ``path``, the main script, runs work at its top level with no ``if __name__ == "__main__":``
    guard: a spawned pool worker re-imports it and would run that work again (and again, as the pool
    replaces the workers that fail), so a pool must not be started from it."""
    if not path or not path.endswith(".py"):
        return False
    try:
        tree = ast.parse(Path(path).read_text())
    except (OSError, SyntaxError, ValueError):
        return False
    for node in tree.body:
        if (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
                and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__"):
            return False
    return any(isinstance(n, ast.Call) for stmt in tree.body
               if not isinstance(stmt, (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.AsyncFunctionDef,
                                        ast.ClassDef))
               for n in ast.walk(stmt))


def _unguarded_main(workers: int, n: int) -> bool:
    """Run in this process instead of a pool when the main script has no __main__ guard, and say so once."""
    main = sys.modules.get("__main__")
    if not main_script_needs_guard(getattr(main, "__file__", None)):
        return False
    print(f"jumpopt: running {n} tasks in this process, not in {workers} workers: the script has no "
          "'if __name__ == \"__main__\":' guard, which a process pool needs (add one to use the workers)",
          file=sys.stderr)
    return True


def _polled(it, seconds: float, beat: Callable):
    """The results of a pool's ``imap_unordered`` iterator, calling ``beat()`` each ``seconds`` without one."""
    while True:
        try:
            yield it.next(timeout=seconds)
        except StopIteration:
            return
        except mp.TimeoutError:
            beat()


@contextlib.contextmanager
def _ticking(seconds: float, beat: Callable | None):
    """``beat()`` every ``seconds`` from a daemon thread while the block runs (None: nothing)."""
    if beat is None:
        yield
        return
    stop = threading.Event()

    def loop():
        while not stop.wait(seconds):
            beat()
    thread = threading.Thread(target=loop, name="jumpopt-heartbeat", daemon=True)
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def run_tasks(fn: Callable, tasks: list, workers: int = 1, scheduler=None, progress: str | None = None,
              unit: str = "task", on_result: Callable | None = None, postfix: Callable | None = None,
              should_stop: Callable | None = None, heartbeat: Callable | None = None,
              heartbeat_seconds: float = 1.0) -> tuple[list, bool]:
    """``fn(*args)`` for each ``args`` in ``tasks``; returns (results in completion order, interrupted).

    ``fn`` must be importable (a module-level function) for a pool or a cluster. ``scheduler``: a Dask
    address or Client (then ``workers`` is ignored). ``progress``: the bar's label (None: no bar);
    ``postfix(results)`` -> dict shown beside it. ``heartbeat(results)``: polled while tasks run, every
    ``heartbeat_seconds`` (in a pool: when no result came within that time; in this process: from a
    thread, while a task computes); a dict it returns becomes the bar's postfix (progress inside a long
    task, which the task reports by its own means). Not polled on a Dask cluster. ``should_stop``: checked
    between in-process tasks (a signal that arrives while CasADi computes cannot raise there; the caller's
    handler can set what it returns). A KeyboardInterrupt ends the run: pool workers are terminated,
    futures cancelled.
    """
    results: list = []
    interrupted = False
    client, own_client = scheduler, False
    if isinstance(scheduler, str):          # connect first: an unreachable scheduler is bad input
        client, own_client = connect(scheduler), True
    bar = tqdm(total=len(tasks), desc=progress, unit=unit) if progress is not None else None

    def done(r):
        results.append(r)
        if on_result is not None:
            on_result(r)
        if bar is not None:
            if postfix is not None:
                bar.set_postfix(postfix(results))
            bar.update(1)

    def beat():
        try:
            shown = heartbeat(list(results))
        except Exception:          # a progress display must not end the run
            return
        if bar is not None and shown:
            bar.set_postfix(shown)
    try:
        if client is not None:
            _run_dask(client, fn, tasks, done)
        elif workers <= 1 or len(tasks) <= IN_PROCESS_MAX_TASKS or _unguarded_main(workers, len(tasks)):
            with _ticking(heartbeat_seconds, beat if heartbeat is not None else None):
                for a in tasks:
                    done(fn(*a))
                    if should_stop is not None and should_stop():
                        raise KeyboardInterrupt
        else:
            pool = mp.get_context("spawn").Pool(min(workers, len(tasks)), initializer=_ignore_sigint)
            try:
                it = pool.imap_unordered(_call, [(fn, a) for a in tasks])
                for r in (_polled(it, heartbeat_seconds, beat) if heartbeat is not None else it):
                    done(r)
                pool.close()
            except BaseException:
                pool.terminate()
                raise
            finally:
                pool.join()
    except KeyboardInterrupt:
        interrupted = True
    except Exception:
        # an interrupt raised while CasADi computes comes out of the call as another exception
        if should_stop is None or not should_stop():
            raise
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
        if own_client:
            client.close()
    return results, interrupted


def _run_dask(client, fn, tasks, done) -> None:
    from dask.distributed import as_completed
    futs = [client.submit(fn, *a, pure=False) for a in tasks]
    try:
        for fut in as_completed(futs):
            done(fut.result())
    except KeyboardInterrupt:
        for f in futs:
            f.cancel()
        raise
