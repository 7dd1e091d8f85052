"""What every worker does, whatever the strategy: open its engine, turn a crash into a failed run."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from ..engines import EngineSpec
from .runs import RunOutcome, Task

__all__ = ["Started", "Finished", "default_jobs", "default_start_method", "workers_ignore_ctrl_c", "failed",
           "open_worker", "close_worker"]


Started = Callable[[Task], None] | None
Finished = Iterator[tuple[Task, RunOutcome, float | None]]


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def default_start_method() -> str:
    """How local workers start: forked on Linux, where a worker is ready in 0.04 s instead of
    the 0.6 s a spawned Python takes to import numpy, fmpy and matplotlib again (a sweep of a
    few runs is over in a few seconds); spawned elsewhere, where fork is unsafe.

    A forked worker inherits this process's memory, its open FMU instance included; it never
    uses it: it opens an engine of its own (the FMU extracted again, its own copy of the
    binary loaded) and ends with ``os._exit``, so nothing of the parent's is closed or
    deleted by the child.
    """
    import sys

    return "fork" if sys.platform.startswith("linux") else "spawn"


@contextmanager
def workers_ignore_ctrl_c(start_method: str = "spawn"):
    """Worker processes started inside ignore SIGINT from their first instruction on.

    Ctrl-C at a terminal reaches every process of the group, and only the parent decides
    what it means. A spawned Python would install its own SIGINT handler at start-up and die
    of a Ctrl-C with a traceback before its pool initialiser ran; a process that starts with
    SIGINT ignored keeps it ignored. The parent must not ignore SIGINT itself meanwhile (its
    threads would then drop a Ctrl-C that arrives in that moment), so the children are
    started through a two-line shell wrapper that ignores SIGINT and execs Python (the
    spawn start method's executable, set while inside; it is the same for Dask's workers).

    A forked child inherits the signal mask instead: SIGINT is blocked in this thread while
    inside (a Ctrl-C meanwhile stays pending and is delivered on the way out, never lost), and
    the pool initialiser ignores it before unblocking it (:func:`unblock_ctrl_c_ignored`).
    """
    if start_method == "fork":
        import signal

        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            yield
        finally:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
        return
    import multiprocessing.spawn as spawn

    previous = spawn.get_executable()
    spawn.set_executable(_wrapper(previous))
    try:
        yield
    finally:
        spawn.set_executable(previous)


def unblock_ctrl_c_ignored() -> None:
    """In a worker: ignore SIGINT, then let it through (a forked worker starts with it blocked)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


_WRAPPERS: dict[str, str] = {}


def _wrapper(python: str) -> str:
    """A shell script that execs ``python`` with SIGINT ignored (made once per process)."""
    if python not in _WRAPPERS:
        import atexit
        import shlex
        import tempfile

        fd, path = tempfile.mkstemp(prefix="reacharm-worker-", suffix=".sh")
        with os.fdopen(fd, "w") as f:
            f.write(f"#!/bin/sh\ntrap '' INT\nexec {shlex.quote(os.fsdecode(python))} \"$@\"\n")
        os.chmod(path, 0o700)
        atexit.register(lambda: os.path.exists(path) and os.unlink(path))
        _WRAPPERS[python] = path
    return _WRAPPERS[python]


def failed(task: Task, reason: str) -> RunOutcome:
    return RunOutcome(task.spec, None, f"run {task.spec.run_id!r} failed: {reason}")


def open_worker(spec: EngineSpec):
    """The engine of one worker (its monitors read the FMU outputs each run logs)."""
    return spec.open()


def close_worker(worker) -> None:
    worker.close()
