"""What every worker does, whatever the strategy: open its engine, turn a crash into a failed run."""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from ..engines import EngineSpec
from .runs import RunMonitors, RunOutcome, Task

__all__ = ["Started", "Finished", "default_jobs", "workers_ignore_ctrl_c", "failed", "open_worker", "close_worker"]


Started = Callable[[Task], None] | None
Finished = Iterator[tuple[Task, RunOutcome, float | None]]


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextmanager
def workers_ignore_ctrl_c():
    """Processes started inside start with SIGINT ignored, and Python keeps it so.

    Ctrl-C at a terminal reaches every process of the group; a worker still starting up
    would die of it with a traceback. A Ctrl-C in this short window is lost.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def failed(task: Task, reason: str) -> RunOutcome:
    return RunOutcome(task.spec, None, f"run {task.spec.run_id!r} failed: {reason}")


def open_worker(spec: EngineSpec):
    """(engine, monitors) of one worker: the engine and a Model Exchange instance of the plant."""
    engine = spec.open()
    try:
        return engine, RunMonitors(spec.plant_fmu)
    except BaseException:
        engine.close()
        raise


def close_worker(worker) -> None:
    plant, monitors = worker
    monitors.close()
    plant.close()
