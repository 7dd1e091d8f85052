"""Where the runs execute: in this process, in local worker processes, on Dask.

Every strategy takes the same list of :class:`reacharm.experiments.runs.Task` and yields
``(task, RunOutcome, seconds)`` as the runs finish:

    Serial        --jobs 1       one after the other on the caller's engine, in this process
    LocalPool     --jobs N       N worker processes (forked on Linux, spawned elsewhere)
    DaskCluster   --dask ADDR    the workers of a Dask cluster; ``--dask local`` starts a LocalCluster

A worker opens its engine once (the FMU extracted and instantiated; V and the ellipsoids are
computed from the FMU outputs each run logs) and resets it between runs; each run sets its
own overrides after the reset, so a run's result depends on its task only and
:func:`reacharm.experiments.sweep.run_scenarios`, which collects the results in task order,
gives the same results whatever the strategy and however many workers. A run that fails inside a worker,
even by killing the worker process, comes back as a failed outcome naming the run and the
reason; the others go on. On Ctrl-C (KeyboardInterrupt in the caller) the runs not started
are cancelled, the ones running are let finish (a second Ctrl-C kills them) and the workers
stop.

The Dask strategy is in :mod:`.dask_cluster` (an optional dependency), what every worker
does in :mod:`.workers`.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.util
import os
from collections import deque
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

from ..engines import EngineSpec
from .dask_cluster import DASK_MISSING, DaskCluster, DaskError, require_dask
from .runs import BATCH_MAX, RunOutcome, Task, batch_size, batchable, take_batch, timed_tasks
from .workers import (Finished, Started, close_worker, default_jobs, default_start_method, failed, open_worker,
                      unblock_ctrl_c_ignored, workers_ignore_ctrl_c)

__all__ = ["Serial", "LocalPool", "DaskCluster", "DaskError", "open_executor", "open_worker", "default_jobs",
           "require_dask", "DASK_MISSING"]


# ---------------------------------------------------------------------- in this process
class Serial:
    """The runs one after the other on ``engine`` in this process."""

    shares_files = True  # the run files are written where the results go, not sent back

    def __init__(self, engine, *, owns_engine: bool = False):
        self.engine = engine
        self._owns_engine = owns_engine

    def run(self, tasks: Sequence[Task], started: Started = None) -> Finished:
        """The runs in order; on an engine that runs batches (:func:`~.runs.batchable`), up to
        :data:`~.runs.BATCH_MAX` at a time and never two scenario files in one batch (each the run made
        alone, bit for bit)."""
        queue = deque(tasks)
        while queue:
            chunk = take_batch(queue, BATCH_MAX if batchable(self.engine) else 1)
            if started is not None:
                for task in chunk:
                    started(task)
            for task, (o, seconds) in zip(chunk, timed_tasks(chunk, self.engine)):
                yield task, o, seconds

    def close(self) -> None:
        if self._owns_engine and self.engine is not None:
            self.engine.close()
            self.engine = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---------------------------------------------------------------------- local worker processes
_WORKER = None  # in a pool worker: its engine, or why it could not be opened


def _pool_init(engine: EngineSpec) -> None:
    unblock_ctrl_c_ignored()  # Ctrl-C is the parent's to handle
    global _WORKER
    try:
        _WORKER = open_worker(engine)
    except Exception as e:
        _WORKER = f"cannot open the engine in worker process {os.getpid()}: {e}"
        return
    # multiprocessing's own exit hook: runs when the pool shuts the worker down
    multiprocessing.util.Finalize(None, close_worker, args=(_WORKER,), exitpriority=10)


def _pool_tasks(tasks: list[Task]) -> list[tuple[RunOutcome, float]]:
    """A batch of runs in a worker process (:func:`~.runs.run_tasks`), each with its share of the time."""
    if isinstance(_WORKER, str):
        return [(failed(task, _WORKER), 0.0) for task in tasks]
    return timed_tasks(tasks, _WORKER)


class LocalPool:
    """``jobs`` workers on this machine, each holding one engine.

    With ``local`` (an engine open in this process) this process is one of the workers and
    ``jobs - 1`` worker processes are started: it starts running while they start up (a
    spawned Python with numpy, fmpy and matplotlib takes over half a second to be ready, a
    forked one 0.04 s; see :func:`~reacharm.experiments.workers.default_start_method`). At most two
    runs per worker process are in flight. When a worker process dies, every run in flight
    is suspect: those are run again one at a time, and the one that kills its worker alone
    is reported failed; the others get their normal result.
    """

    shares_files = True

    def __init__(self, engine: EngineSpec, jobs: int, *, local=None, start_method: str | None = None):
        if jobs < 1 or (local is not None and jobs < 2):
            raise ValueError(f"jobs must be >= {2 if local is not None else 1}, got {jobs}")
        self.engine = engine
        self.jobs = jobs
        self.local = local
        self.processes = jobs - 1 if local is not None else jobs
        self.start_method = start_method or default_start_method()
        self.context = multiprocessing.get_context(self.start_method)
        self._pool: ProcessPoolExecutor | None = None
        self._in_flight: dict = {}  # the runs the worker processes hold now

    def idle_workers(self) -> int:
        """Worker processes holding no run now (between runs, e.g. after a sweep's last run)."""
        return max(0, self.processes - len(self._in_flight)) if self._pool is not None else 0

    def submit(self, fn, *args) -> Future:
        """Other work for the worker processes (a scenario's figures): ``fn(*args)`` in one of them."""
        with workers_ignore_ctrl_c(self.start_method):
            return self._executor().submit(fn, *args)

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.processes, mp_context=self.context, initializer=_pool_init,
                                             initargs=(self.engine,))
        return self._pool

    def run(self, tasks: Sequence[Task], started: Started = None) -> Finished:
        # the python engine's workers get batches of runs (runs.batch_size: a quarter of a
        # worker's share of what is left, at most BATCH_MAX), the fmu engine's one run at a time
        batches = batchable(self.local) if self.local is not None else self.engine.kind == "python"
        queue = deque(tasks)
        suspects: deque[Task] = deque()
        running: dict[Future, tuple[list[Task], bool]] = {}  # future -> (its runs, run alone)
        self._in_flight = running

        def take(source, workers):
            return take_batch(source, batch_size(len(source), workers) if batches and source is queue else 1)

        try:
            while queue or suspects or running:
                alone = bool(suspects)
                source, limit = (suspects, 1) if alone else (queue, 2 * self.processes)
                broken = False
                while source and len(running) < limit:
                    chunk = take(source, self.jobs)
                    try:
                        with workers_ignore_ctrl_c(self.start_method):  # submit starts the worker processes
                            running[self._executor().submit(_pool_tasks, chunk)] = (chunk, alone)
                    except BrokenProcessPool:
                        source.extendleft(reversed(chunk))
                        broken = True
                        break
                here = self.local is not None and not alone and queue  # this process can take runs
                if running:
                    done, _ = wait(running, timeout=0 if here else None, return_when=FIRST_COMPLETED)
                    for fut in done:
                        chunk, solo = running.pop(fut)
                        try:
                            results = fut.result()
                        except BrokenProcessPool:
                            broken = True
                            if solo:
                                for task in chunk:
                                    yield task, failed(task, "the worker process running it died (it died again "
                                                             "when the run was run alone)"), None
                            else:
                                suspects.extend(chunk)
                            continue
                        except Exception as e:  # e.g. a result that cannot be sent back
                            results = [(failed(task, f"{type(e).__name__}: {e}"), None) for task in chunk]
                        for task, (o, seconds) in zip(chunk, results):
                            yield task, o, seconds
                    if done:
                        continue  # hand the processes new runs before taking some here
                if here and not broken:
                    chunk = take(queue, self.jobs)
                    if started is not None:
                        for task in chunk:
                            started(task)
                    for task, (o, seconds) in zip(chunk, timed_tasks(chunk, self.local)):
                        yield task, o, seconds
                if broken:
                    # every run still in flight failed with the pool; those that finished first keep their result
                    wait(running)
                    for fut, (chunk, _) in list(running.items()):
                        del running[fut]
                        if fut.exception() is None:
                            for task, result in zip(chunk, fut.result()):
                                yield task, *result
                        else:
                            suspects.extend(chunk)
                    suspects = deque(sorted(suspects, key=lambda t: t.index))
                    self._pool.shutdown(wait=True)
                    self._pool = None
        except BaseException:  # Ctrl-C, or the caller stopped reading
            for fut in running:
                fut.cancel()
            self.close()
            raise

    def close(self) -> None:
        """Stop the workers: the runs not started are cancelled, the running ones finish."""
        pool, self._pool = self._pool, None
        if pool is None:
            return
        try:
            pool.shutdown(wait=True, cancel_futures=True)
        except KeyboardInterrupt:  # a second Ctrl-C: do not wait for the running runs
            _terminate(pool)
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _terminate(pool: ProcessPoolExecutor) -> None:
    kill = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if kill is not None:
        kill()
        return
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


# ---------------------------------------------------------------------- the choice
def open_executor(spec: EngineSpec, engine=None, *, runs: int, jobs: int | None = None, dask: str | None = None):
    """The strategy for ``runs`` runs: ``dask`` set: a Dask cluster; else up to ``jobs``
    (default: all cores) local worker processes; one worker runs in this process, on
    ``engine`` if given (else one is opened from ``spec`` and closed with the executor)."""
    jobs = min(jobs or default_jobs(), max(runs, 1))
    if dask is not None:
        return DaskCluster(spec, dask, jobs if dask == "local" else None)
    if jobs <= 1:
        if engine is None:
            return Serial(open_worker(spec), owns_engine=True)
        return Serial(engine)
    return LocalPool(spec, jobs, local=engine)
