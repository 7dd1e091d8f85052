"""Where the runs execute: in this process, in local worker processes, on Dask.

Every strategy takes the same list of :class:`reacharm.experiments.runs.Task` and yields
``(task, RunOutcome, seconds)`` as the runs finish:

    Serial        --jobs 1       one after the other on the caller's engine, in this process
    LocalPool     --jobs N       N worker processes, spawned (a fork would copy this process's FMU instance)
    DaskCluster   --dask ADDR    the workers of a Dask cluster; ``--dask local`` starts a LocalCluster

A worker opens its engine once (the FMU extracted and instantiated, and a Model Exchange
instance for V and the ellipsoids) and resets it between runs; the engine sets every
parameter on every run, so a run's result depends on its task only and
:func:`reacharm.experiments.sweep.run_scenarios`, which collects the results in task order,
gives the same results whatever the strategy and however many workers. A run that fails inside a worker,
even by killing the worker process, comes back as a failed outcome naming the run and the
reason; the others go on. On Ctrl-C (KeyboardInterrupt in the caller) the runs not started
are cancelled, the ones running are let finish (a second Ctrl-C kills them) and the workers
stop.

Dask is an optional dependency (``pip install 'reacharm[dask]'``). The FMU files are shipped
to the workers with the tasks, so a remote cluster needs only reacharm installed, in the
version of the client, not the FMUs.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import multiprocessing.util
import os
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..engines import EngineSpec
from .runs import RunMonitors, RunOutcome, Task, run_task

__all__ = ["Serial", "LocalPool", "DaskCluster", "DaskError", "open_executor", "open_worker", "default_jobs",
           "require_dask", "DASK_MISSING"]

DASK_MISSING = "--dask needs the optional dependency dask[distributed]: pip install 'reacharm[dask]'"

Started = Callable[[Task], None] | None
Finished = Iterator[tuple[Task, RunOutcome, float | None]]


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@contextmanager
def _workers_ignore_ctrl_c():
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


def _failed(task: Task, reason: str) -> RunOutcome:
    return RunOutcome(task.spec, None, f"run {task.spec.run_id!r} failed: {reason}")


def open_worker(spec: EngineSpec):
    """(engine, monitors) of one worker: the engine and a Model Exchange instance of the plant."""
    engine = spec.open()
    try:
        return engine, RunMonitors(spec.plant_fmu)
    except BaseException:
        engine.close()
        raise


def _close(worker) -> None:
    plant, monitors = worker
    monitors.close()
    plant.close()


# ---------------------------------------------------------------------- in this process
class Serial:
    """The runs one after the other on ``engine`` (and ``monitors``) in this process."""

    shares_files = True  # the run CSVs are written where the results go, not sent back

    def __init__(self, engine, monitors: RunMonitors | None = None, *, owns_monitors: bool = False,
                 owns_engine: bool = False):
        self.engine = engine
        self.monitors = monitors
        self._owns = owns_monitors
        self._owns_engine = owns_engine

    def run(self, tasks: Sequence[Task], started: Started = None) -> Finished:
        for task in tasks:
            if started is not None:
                started(task)
            t0 = time.perf_counter()
            o = run_task(task, self.engine, self.monitors)
            yield task, o, time.perf_counter() - t0

    def close(self) -> None:
        if self._owns and self.monitors is not None:
            self.monitors.close()
            self.monitors = None
        if self._owns_engine and self.engine is not None:
            self.engine.close()
            self.engine = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---------------------------------------------------------------------- local worker processes
_WORKER = None  # in a pool worker: (engine, monitors), or why they could not be opened


def _pool_init(engine: EngineSpec) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    global _WORKER
    try:
        _WORKER = open_worker(engine)
    except Exception as e:
        _WORKER = f"cannot open the engine in worker process {os.getpid()}: {e}"
        return
    # multiprocessing's own exit hook: runs when the pool shuts the worker down
    multiprocessing.util.Finalize(None, _close, args=(_WORKER,), exitpriority=10)


def _pool_task(task: Task) -> tuple[RunOutcome, float]:
    t0 = time.perf_counter()
    if isinstance(_WORKER, str):
        return _failed(task, _WORKER), 0.0
    o = run_task(task, *_WORKER)
    return o, time.perf_counter() - t0


class LocalPool:
    """``jobs`` worker processes on this machine, each holding one engine.

    At most ``2 jobs`` runs are in flight. When a worker process dies, every run in flight
    is suspect: those are run again one at a time, and the one that kills its worker alone
    is reported failed; the others get their normal result.
    """

    shares_files = True

    def __init__(self, engine: EngineSpec, jobs: int, *, start_method: str = "spawn"):
        if jobs < 1:
            raise ValueError(f"jobs must be >= 1, got {jobs}")
        self.engine = engine
        self.jobs = jobs
        self.context = multiprocessing.get_context(start_method)
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.jobs, mp_context=self.context, initializer=_pool_init,
                                             initargs=(self.engine,))
        return self._pool

    def run(self, tasks: Sequence[Task], started: Started = None) -> Finished:
        queue = deque(tasks)
        suspects: deque[Task] = deque()
        running: dict[Future, tuple[Task, bool]] = {}  # future -> (task, runs alone)
        try:
            while queue or suspects or running:
                alone = bool(suspects)
                source, limit = (suspects, 1) if alone else (queue, 2 * self.jobs)
                broken = False
                while source and len(running) < limit:
                    task = source.popleft()
                    try:
                        with _workers_ignore_ctrl_c():  # submit starts the worker processes
                            running[self._executor().submit(_pool_task, task)] = (task, alone)
                    except BrokenProcessPool:
                        source.appendleft(task)
                        broken = True
                        break
                if running:
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in done:
                        task, solo = running.pop(fut)
                        try:
                            o, seconds = fut.result()
                        except BrokenProcessPool:
                            broken = True
                            if solo:
                                yield task, _failed(task, "the worker process running it died (it died again "
                                                          "when the run was run alone)"), None
                            else:
                                suspects.append(task)
                            continue
                        except Exception as e:  # e.g. a result that cannot be sent back
                            o, seconds = _failed(task, f"{type(e).__name__}: {e}"), None
                        yield task, o, seconds
                if broken:
                    # every run still in flight failed with the pool; those that finished first keep their result
                    wait(running)
                    for fut, (task, _) in list(running.items()):
                        del running[fut]
                        if fut.exception() is None:
                            yield task, *fut.result()
                        else:
                            suspects.append(task)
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


# ---------------------------------------------------------------------- Dask
class DaskError(RuntimeError):
    """Dask is not installed, or the cluster cannot run reacharm's tasks."""


def require_dask():
    """The ``distributed`` module, or :class:`DaskError` saying how to install it."""
    try:
        import distributed
    except ImportError:
        raise DaskError(DASK_MISSING) from None
    return distributed


@dataclass(frozen=True)
class Shipment:
    """An engine with its FMU files' contents: what a Dask worker needs to open it anywhere."""

    kind: str
    files: dict  # file name -> bytes
    fmu: str  # names in ``files``
    plant_fmu: str
    digest: str

    @classmethod
    def of(cls, engine: EngineSpec) -> "Shipment":
        files, names = {}, []
        for path in (engine.fmu, engine.plant_fmu):
            data = Path(path).read_bytes()
            name = f"{hashlib.sha256(data).hexdigest()[:16]}-{Path(path).name}"
            files[name] = data
            names.append(name)
        digest = hashlib.sha256(("\0".join([engine.kind] + names)).encode()).hexdigest()
        return cls(engine.kind, files, names[0], names[1], digest)

    def unpack(self, directory: Path) -> EngineSpec:
        """Write the files into ``directory`` (once; safe against other threads and processes)."""
        directory.mkdir(parents=True, exist_ok=True)
        for name, data in self.files.items():
            path = directory / name
            if not path.is_file():
                tmp = directory / f".{name}.{os.getpid()}.{threading.get_ident()}"
                tmp.write_bytes(data)
                os.replace(tmp, path)
        return EngineSpec(self.kind, directory / self.fmu, directory / self.plant_fmu)


_THREAD = threading.local()  # on a Dask worker: one engine per worker thread, by shipment digest


def _dask_worker_engine(shipment: Shipment):
    cached = getattr(_THREAD, "engine", None)
    if cached is not None and cached[0] == shipment.digest:
        return cached[1]
    if cached is not None:  # another client's FMUs: close the old engine now
        _THREAD.engine = None
        cached[2]()
    from distributed import get_worker

    # the worker's own directory, which Dask removes with the worker
    directory = Path(get_worker().local_directory) / f"reacharm-fmu-{shipment.digest[:16]}"
    worker = open_worker(shipment.unpack(directory))
    close = multiprocessing.util.Finalize(None, _close, args=(worker,), exitpriority=10)
    _THREAD.engine = (shipment.digest, worker, close)
    return worker


def _dask_task(task: Task, shipment: Shipment) -> tuple[RunOutcome, float]:
    t0 = time.perf_counter()
    try:
        worker = _dask_worker_engine(shipment)
    except Exception as e:
        return _failed(task, f"cannot open the engine on the Dask worker: {e}"), 0.0
    o = run_task(task, *worker)
    return o, time.perf_counter() - t0


def _worker_version() -> str:
    return __version__


def dask_setup(worker) -> None:
    """Dask preload hook of the ``--dask local`` workers (``preload=["reacharm.experiments.parallel"]``).

    Ctrl-C at a terminal reaches every process of the group; the client alone decides.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class DaskCluster:
    """The workers of the Dask cluster at ``address``, or of a LocalCluster (``"local"``).

    A LocalCluster has ``jobs`` single-threaded worker processes (default: all cores). The
    results come back to this process; the run CSVs too, except from a LocalCluster, whose
    workers write them into the results' staging directories themselves.
    """

    def __init__(self, engine: EngineSpec, address: str, jobs: int | None = None):
        distributed = require_dask()
        self._cluster = None
        self.shares_files = address == "local"
        if address == "local":
            import logging

            import dask

            # No sampling profiler in the workers (a few % of throughput), no dashboard and its
            # HTTP server (/health) on a free port, not on 8787. A worker the nanny restarts
            # later ignores Ctrl-C from its preload (dask_setup) on.
            config = {"distributed.worker.profile.enabled": False}
            with dask.config.set(config), _workers_ignore_ctrl_c():
                self._cluster = distributed.LocalCluster(n_workers=jobs or default_jobs(), threads_per_worker=1,
                                                         processes=True, dashboard_address=None,
                                                         scheduler_kwargs={"dashboard_address": ":0"},
                                                         silence_logs=logging.ERROR, preload=[__name__])
            self.client = distributed.Client(self._cluster)
        else:
            try:
                self.client = distributed.Client(address, timeout="20s")
            except (OSError, TimeoutError) as e:
                raise DaskError(f"--dask {address}: cannot reach the scheduler: {e}") from None
        try:
            self._check_workers()
            self._shipment = self.client.scatter(Shipment.of(engine), broadcast=True, hash=False)
        except BaseException:
            self.close()
            raise

    def _check_workers(self) -> None:
        try:
            versions = self.client.run(_worker_version)
        except Exception as e:
            raise DaskError(f"the Dask workers cannot run reacharm's tasks (is reacharm {__version__} installed "
                            f"on every worker?): {type(e).__name__}: {e}") from None
        wrong = {w: v for w, v in versions.items() if v != __version__}
        if wrong:
            raise DaskError(f"the Dask workers must run reacharm {__version__}: " +
                            ", ".join(f"{w} has {v}" for w, v in wrong.items()))

    def run(self, tasks: Sequence[Task], started: Started = None) -> Finished:
        from distributed import as_completed

        futures = {self.client.submit(_dask_task, task, self._shipment, pure=False): task for task in tasks}
        try:
            for fut in as_completed(list(futures)):
                task = futures.pop(fut)
                try:
                    o, seconds = fut.result()
                except Exception as e:  # the worker died too often (KilledWorker), lost connection, ...
                    o, seconds = _failed(task, f"on the Dask cluster: {type(e).__name__}: {e}"), None
                fut.release()
                yield task, o, seconds
        except BaseException:
            self.client.cancel(list(futures))
            raise

    def close(self) -> None:
        client, self.client = getattr(self, "client", None), None
        if client is not None:
            client.close()
        cluster, self._cluster = self._cluster, None
        if cluster is not None:
            cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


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
            return Serial(*open_worker(spec), owns_monitors=True, owns_engine=True)
        return Serial(engine, RunMonitors(spec.plant_fmu), owns_monitors=True)
    return LocalPool(spec, jobs)
