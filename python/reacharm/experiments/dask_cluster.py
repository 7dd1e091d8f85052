"""The Dask strategy of :mod:`.parallel`: runs on the workers of a Dask cluster (``--dask``).

Dask is an optional dependency (``pip install 'reacharm[dask]'``), imported only when a
cluster is opened. The FMU files are shipped to the workers with the tasks, so a remote
cluster needs only reacharm installed, in the version of the client, not the FMUs.
"""

from __future__ import annotations

import hashlib
import multiprocessing.util
import os
import signal
import threading
import time
from collections import deque
from concurrent.futures import CancelledError
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from .._version import __version__
from ..engines import EngineSpec
from .runs import RunOutcome, Task, batch_size, take_batch, timed_tasks
from .workers import Finished, Started, close_worker, default_jobs, failed, open_worker, workers_ignore_ctrl_c

__all__ = ["DaskCluster", "DaskError", "require_dask", "DASK_MISSING", "dask_setup"]

DASK_MISSING = "--dask needs the optional dependency dask[distributed]: pip install 'reacharm[dask]'"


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
    close = multiprocessing.util.Finalize(None, close_worker, args=(worker,), exitpriority=10)
    _THREAD.engine = (shipment.digest, worker, close)
    return worker


RESENDS = 3
"""How often a run is sent again after the FMUs it was sent with were lost with their workers."""


def _dask_tasks(tasks: list[Task], shipment: Shipment) -> list[tuple[RunOutcome, float]]:
    """A batch of runs on a Dask worker (:func:`~.runs.run_tasks`), each with its share of the time."""
    t0 = time.perf_counter()
    try:
        worker = _dask_worker_engine(shipment)
    except Exception as e:
        return [(failed(task, f"cannot open the engine on the Dask worker: {e}"), 0.0) for task in tasks]
    return timed_tasks(tasks, worker, t0)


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
    results come back to this process; the run files too, except from a LocalCluster, whose
    workers write them into the results' staging directories themselves.
    """

    def __init__(self, engine: EngineSpec, address: str, jobs: int | None = None):
        distributed = require_dask()
        self._cluster = None
        self._batches = engine.kind == "python"  # the python engine's runs go in batches (runs.run_tasks)
        self.shares_files = address == "local"
        if address == "local":
            import logging

            import dask

            # No sampling profiler in the workers (a few % of throughput), no dashboard and its
            # HTTP server (/health) on a free port, not on 8787. A worker the nanny restarts
            # later ignores Ctrl-C from its preload (dask_setup) on.
            config = {"distributed.worker.profile.enabled": False}
            with dask.config.set(config), workers_ignore_ctrl_c():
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
            self._shipping = Shipment.of(engine)
            self._shipment = self.client.scatter(self._shipping, broadcast=True, hash=False)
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

        # The python engine's runs go in batches (as LocalPool: a quarter of a worker's share of
        # what is left, at most BATCH_MAX, never across scenario files). A batch that fails on the
        # cluster (its worker died more often than Dask retries) is sent again one run at a time,
        # so that only a run that fails alone is reported failed. A task cancelled because every
        # worker holding the scattered FMUs died is sent again (up to RESENDS times), with the FMUs
        # scattered anew.
        workers = max(1, len(self.client.scheduler_info().get("workers", {})))
        queue = deque(tasks)
        futures = {}  # future -> (its runs, the scattered FMUs it uses)

        def send(chunk):
            fut = self.client.submit(_dask_tasks, chunk, self._shipment, pure=False)
            futures[fut] = (chunk, self._shipment)
            return fut

        while queue:
            send(take_batch(queue, batch_size(len(queue), workers) if self._batches else 1))
        resent: dict[int, int] = {}  # run -> times sent again after the FMUs were lost
        try:
            pending = as_completed(list(futures))
            for fut in pending:
                chunk, shipment = futures.pop(fut)
                try:
                    results = fut.result()
                except Exception as e:  # the worker died too often (KilledWorker), lost connection, ...
                    fut.release()
                    lost = isinstance(e, CancelledError) and all(resent.get(t.index, 0) < RESENDS for t in chunk)
                    if lost and shipment is self._shipment:  # not scattered again since it was sent
                        self._shipment = self.client.scatter(self._shipping, broadcast=True, hash=False)
                    if len(chunk) > 1 or lost:
                        for task in chunk:
                            if lost:
                                resent[task.index] = resent.get(task.index, 0) + 1
                            pending.add(send([task]))
                        continue
                    results = [(failed(chunk[0], f"on the Dask cluster: {type(e).__name__}: {e}"), None)]
                fut.release()
                for task, (o, seconds) in zip(chunk, results):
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
