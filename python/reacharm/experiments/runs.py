"""One run of a scenario: simulate it, score it, check it, monitor it.

A run is a pure function of its :class:`Task` and a worker's engine (:func:`run_task`), so
the runs can go to any worker: in this process, to local worker processes or to a Dask
cluster (:mod:`.parallel`). The result is a :class:`RunOutcome`: the engine's
:class:`~reacharm.engines.RunResult` (the samples, in memory), the typed metrics
(:class:`~.records.Metrics`), the check outcomes (:class:`~.checks.CheckOutcome`) and the
monitors (E and V of Eq. 19 and 29, summarised as :class:`~.records.LyapunovSummary`; the
damping ellipsoid of Eq. 41).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from ..analysis import ellipsoid, lyapunov
from ..engines import RunResult, SimulationError
from .checks import Check, CheckOutcome, counts_toward_pass
from .records import LyapunovSummary, Metrics
from .scenario import RunSpec, Scenario

__all__ = ["RunOutcome", "Task", "execute", "run_task", "run_tasks", "timed_tasks", "take_batch", "same_group",
           "batch_size", "batchable", "tasks_of",
           "needed_outputs", "score", "ELLIPSOID_STRIDE", "GEOMETRY_OUTPUTS", "BATCH_MIN", "BATCH_MAX"]

ELLIPSOID_STRIDE = 10  # ellipsoid every 10th sample: 10 ms at the default 1 ms step
GEOMETRY_OUTPUTS = ("joints", "origin", "insertion")
"""FMU outputs the stick figures draw: joint positions and muscle attachment points."""


def needed_outputs(outputs: Sequence[str] = (), *, lyapunov_V: bool = False, ellipsoids: bool = False,
                   geometry: bool = False) -> tuple[str, ...]:
    """The FMU outputs a run logs: the user's, then what its monitors and figures read."""
    names = list(outputs)
    names += list(lyapunov.OUTPUTS) if lyapunov_V else []
    names += list(ellipsoid.OUTPUTS) if ellipsoids else []
    names += list(GEOMETRY_OUTPUTS) if geometry else []
    return tuple(dict.fromkeys(names))


@dataclass
class RunOutcome:
    """A run's spec with its result (``None`` when it failed), metrics and check outcomes.

    ``metrics`` (:class:`~.records.Metrics`, None for a failed run) and ``checks``
    (:class:`~.checks.CheckOutcome`) are typed, as is :attr:`lyapunov`; each has ``to_dict()``,
    its entry in ``summary.json``.

    ``files`` holds what the worker rendered for the result files (e.g. the run file's bytes), if
    the task asked for it. The samples (``result``, the arrays of ``monitors`` and
    ``ellipsoid``) may have been dropped once written (:meth:`without_samples`); everything
    the summary and the table need stays.
    """

    spec: RunSpec
    result: RunResult | None
    error: str | None
    metrics: Metrics | None = None
    checks: list[CheckOutcome] = field(default_factory=list)
    monitors: dict | None = None  # lyapunov.along_run: time, E, V, summary
    ellipsoid: dict | None = None  # ellipsoid.along_run
    wall_time_s: float | None = None
    files: dict | None = None
    outputs: tuple[str, ...] = ()  # the FMU outputs the user asked to log (columns of the run file)
    reload: Callable[[], RunResult] | None = None  # reads the samples back from the run's file once dropped

    @property
    def run_id(self) -> str:
        return self.spec.run_id

    @property
    def passed(self) -> bool:
        return self.error is None and all(c.passed is not False for c in self.checks if counts_toward_pass(c))

    @property
    def lyapunov(self) -> LyapunovSummary | None:
        """E(t) and V(t) summarised (Eq. 19, 29-38), the run's ``lyapunov`` entry in ``summary.json``
        (``monitors["summary"]`` typed); None for a failed run or one without the monitors."""
        return LyapunovSummary.from_dict(self.monitors["summary"]) if self.monitors else None

    @property
    def samples(self) -> RunResult | None:
        """The run's samples: :attr:`result` while in memory, else read back from the run's file
        (:class:`reacharm.outputs.results.RunFile`: its columns, to the file's precision);
        ``None`` for a failed run."""
        if self.result is not None or self.reload is None:
            return self.result
        return self.reload()

    def without_samples(self, *, keep_files: bool = False) -> "RunOutcome":
        """A copy without the arrays along the run (the V summary stays); with ``keep_files``
        the rendered files and the ellipsoid, which the run's files are written from, stay."""
        mon = {"summary": self.monitors["summary"]} if self.monitors else None
        return replace(self, result=None, monitors=mon, files=self.files if keep_files else None,
                       ellipsoid=self.ellipsoid if keep_files else None)


def execute(spec: RunSpec, checks: Sequence[Check], engine, *, ellipsoids: bool = False, lyapunov_V: bool = True,
            outputs: Sequence[str] = (), geometry: bool = False) -> RunOutcome:
    """Simulate one run on ``engine``, score it and evaluate the checks that apply to it.

    V(t) (``lyapunov_V``, Eq. 29) and the damping ellipsoid (``ellipsoids``, Eq. 41) are
    computed along the run from FMU outputs the run logs for them; ``outputs`` are further
    FMU outputs to log, ``geometry`` logs what the stick figures draw.
    """
    kwargs = _run_arguments(spec, outputs, lyapunov_V=lyapunov_V, ellipsoids=ellipsoids, geometry=geometry)
    try:
        result = engine.run(**kwargs)
    except SimulationError as e:
        result = e
    return score(spec, checks, result, ellipsoids=ellipsoids, lyapunov_V=lyapunov_V, outputs=outputs)


def _run_arguments(spec: RunSpec, outputs, *, lyapunov_V, ellipsoids, geometry) -> dict:
    """The keyword arguments of the engine's ``run`` for ``spec``."""
    logged = needed_outputs(outputs, lyapunov_V=lyapunov_V, ellipsoids=ellipsoids, geometry=geometry)
    return dict(target=spec.target, controller=spec.controller(), t_end=spec.t_end, dt=spec.dt,
                parameters=spec.parameters, tolerance=spec.tolerance, run_id=spec.run_id,
                hold=spec.hold, step=spec.step, outputs=logged)


def score(spec: RunSpec, checks: Sequence[Check], result, *, ellipsoids, lyapunov_V, outputs) -> RunOutcome:
    """The outcome of a run from the engine's result (or its SimulationError)."""
    from . import metrics

    if isinstance(result, SimulationError):
        return RunOutcome(spec, None, str(result), outputs=tuple(outputs))
    result.target_name = spec.target_name
    m = metrics.of_run(result, settling_fraction=spec.settling_fraction)
    mon = lyapunov.along_run(result) if lyapunov_V else None
    ell = ellipsoid.along_run(result, stride=ELLIPSOID_STRIDE) if ellipsoids else None
    return RunOutcome(spec, result, None, m, [c.evaluate(result, m) for c in checks], mon, ell,
                      wall_time_s=result.wall_time_s, outputs=tuple(outputs))


@dataclass(frozen=True)
class Task:
    """One run as a worker gets it: everything :func:`run_task` needs, and nothing of the worker.

    ``finish`` is applied to the outcome where the run executed (it must be picklable: a
    module-level function or an instance of a module-level class), e.g. to write the run's
    files there and drop the samples before they travel back.
    """

    index: int  # position among all runs of the command: results are reported in this order
    spec: RunSpec
    checks: tuple[Check, ...]
    lyapunov_V: bool
    ellipsoids: bool
    outputs: tuple[str, ...] = ()
    finish: Callable[[RunOutcome], RunOutcome] | None = None
    geometry: bool = False  # log what the stick figures draw

    @property
    def label(self) -> str:
        return f"{self.spec.scenario}/{self.spec.run_id}"


def run_task(task: Task, engine) -> RunOutcome:
    """Execute one run on a worker's engine, then ``task.finish`` there.

    Any exception is the run's failure, not the sweep's: it comes back as a failed outcome
    naming the run and the reason.
    """
    try:
        o = execute(task.spec, task.checks, engine, ellipsoids=task.ellipsoids, lyapunov_V=task.lyapunov_V,
                    outputs=task.outputs, geometry=task.geometry)
        if task.finish is not None:
            o = task.finish(o)
    except Exception as e:
        return RunOutcome(task.spec, None, f"run {task.spec.run_id!r} failed: {type(e).__name__}: {e}")
    return o


BATCH_MIN = 2
"""The fewest runs :func:`run_tasks` runs as a batch (fewer: one at a time)."""
BATCH_MAX = 64
"""The most runs of one batch (each holds an FMU instance and its samples in memory)."""


def batchable(engine) -> bool:
    """Whether ``engine`` runs batches of runs (the python engine: :meth:`CosimEngine.run_batch
    <reacharm.engines.cosim.CosimEngine.run_batch>`)."""
    return callable(getattr(engine, "run_batch", None))


def run_tasks(tasks: Sequence[Task], engine) -> list[RunOutcome]:
    """Execute ``tasks`` on a worker's engine, as one batch when it runs batches (the python
    engine: the runs in lockstep, one vectorised controller evaluation for all those due at a
    sample), else one at a time; then each task's ``finish`` there. Each outcome is what
    :func:`run_task` gives the task alone (a batched run is the run made alone, bit for bit); a
    task whose arguments the engine refuses is run alone, so that only it fails. A batched run's
    ``wall_time_s`` is its share of the batch's engine time (the batch's over its runs)."""
    tasks = list(tasks)
    if len(tasks) < BATCH_MIN or not batchable(engine):
        return [run_task(t, engine) for t in tasks]
    try:
        kwargs = [_run_arguments(t.spec, t.outputs, lyapunov_V=t.lyapunov_V, ellipsoids=t.ellipsoids,
                                 geometry=t.geometry) for t in tasks]
        t0 = time.perf_counter()
        results = engine.run_batch(kwargs)
        share = (time.perf_counter() - t0) / len(tasks)
    except Exception:  # an argument refused (before any run): each alone, so that only its run fails
        return [run_task(t, engine) for t in tasks]
    out = []
    for task, result in zip(tasks, results):
        if not isinstance(result, SimulationError):
            result = replace(result, wall_time_s=share)
        try:
            o = score(task.spec, task.checks, result, ellipsoids=task.ellipsoids, lyapunov_V=task.lyapunov_V,
                       outputs=task.outputs)
            if task.finish is not None:
                o = task.finish(o)
        except Exception as e:
            o = RunOutcome(task.spec, None, f"run {task.spec.run_id!r} failed: {type(e).__name__}: {e}")
        out.append(o)
    return out


def timed_tasks(tasks: Sequence[Task], engine, t0: float | None = None) -> list[tuple[RunOutcome, float]]:
    """:func:`run_tasks`, each outcome with its share of the time since ``t0`` (default: now)
    over the tasks: what every executor yields per run."""
    t0 = time.perf_counter() if t0 is None else t0
    outcomes = run_tasks(tasks, engine)
    seconds = (time.perf_counter() - t0) / len(tasks)
    return [(o, seconds) for o in outcomes]


def take_batch(queue, limit: int) -> list[Task]:
    """The next batch off the front of ``queue`` (a deque): at most ``limit`` runs, all of one
    scenario file (:func:`same_group`)."""
    return [queue.popleft() for _ in range(same_group(queue, limit))]


def same_group(tasks, limit: int) -> int:
    """How many of the first ``tasks`` (at most ``limit``, at least 1) belong to the scenario of the
    first: a batch never spans two scenario files, so that each file completes (and is written,
    and survives a Ctrl-C) as soon as its own runs are in. A study's samples (``name[i]``) are
    one group: the study is written when all of them are in."""
    if not tasks:
        return 0
    group = tasks[0].spec.scenario.split("[")[0]
    n = 0
    for task in tasks:
        if n >= limit or task.spec.scenario.split("[")[0] != group:
            break
        n += 1
    return max(1, n)


def batch_size(left: int, workers: int) -> int:
    """How many of the ``left`` runs to give a worker at once: about a quarter of its share (so
    that the workers finish together), at most :data:`BATCH_MAX`; 1 below :data:`BATCH_MIN`."""
    n = min(BATCH_MAX, max(1, left // (4 * max(1, workers))))
    return n if n >= BATCH_MIN else 1


def tasks_of(scenarios: Sequence[Scenario], ellipsoids: bool | None = None, outputs: Sequence[str] = (),
             finish: Sequence[Callable | None] | None = None, geometry: Sequence[bool] | None = None) -> list[Task]:
    """Every run of ``scenarios``, numbered in order.

    ``ellipsoids`` None follows each scenario's ``outputs.ellipsoids``; True or False
    overrides it. ``finish``, ``geometry``: per scenario, the :attr:`Task.finish` of its runs
    and whether they log what the stick figures draw (those the scenario's ``plots.runs``
    selects).
    """
    tasks = []
    for si, scenario in enumerate(scenarios):
        for spec in scenario.runs:
            tasks.append(Task(len(tasks), spec, tuple(scenario.checks_for(spec)), scenario.lyapunov,
                              scenario.ellipsoids if ellipsoids is None else ellipsoids, tuple(outputs),
                              finish[si] if finish is not None else None,
                              bool(geometry[si]) and scenario.plotted("runs", spec) if geometry is not None
                              else False))
    return tasks
