"""Running the runs of several scenarios through an executor, scenario by scenario.

:func:`run_scenarios` hands every run to an executor (:mod:`.parallel`), collects the
outcomes in task order, evaluates each scenario's comparisons as soon as its last run is
in, and gives the complete :class:`ScenarioResult` to a *sink*: by default
:class:`Collect`, which keeps everything in memory; the result files of
:mod:`reacharm.outputs.results` are another sink. The results are the same, in the same
order, whatever the executor and however many workers.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from .checks import ComparisonOutcome, counts_toward_pass
from .runs import RunOutcome, Task, tasks_of
from .scenario import Scenario

__all__ = ["ScenarioResult", "Sink", "Collect", "Interrupted", "run_scenarios"]


@dataclass
class ScenarioResult:
    """Every run of one scenario, its comparisons and what it ran on.

    ``result[run_id]`` is a run (:class:`~.runs.RunOutcome`: typed metrics and check outcomes,
    its samples as ``.samples``); ``comparisons`` are typed too
    (:class:`~.checks.ComparisonOutcome`).
    """

    scenario: Scenario
    runs: list[RunOutcome]
    comparisons: list[ComparisonOutcome] = field(default_factory=list)
    engine: str = "python"
    fmu: str | None = None  # the engine's FMU file
    plant_fmu: str | None = None  # the plant FMU (monitors, defaults)
    parameter_defaults: dict[str, float] = field(default_factory=dict)  # the arm's, for figures
    start: list[float] | None = None  # the end point at t = 0 with the scenario's overrides (m)
    written_to: object = None  # the directory the results were written to, if they were
    kept_previous: object = None  # the earlier results kept because a run of this attempt failed

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.runs) and all(c.passed for c in self.comparisons if counts_toward_pass(c))

    @property
    def failed_runs(self) -> list[RunOutcome]:
        return [o for o in self.runs if o.error is not None]

    def run(self, run_id: str) -> RunOutcome:
        """The outcome of run ``run_id`` (KeyError listing the ids when there is none)."""
        for o in self.runs:
            if o.spec.run_id == run_id:
                return o
        raise KeyError(f"scenario {self.name!r} has no run {run_id!r}; its runs are "
                       f"{', '.join(o.spec.run_id for o in self.runs)}")

    def __getitem__(self, run_id: str) -> RunOutcome:
        """``result[run_id]`` is :meth:`run`."""
        return self.run(run_id)

    def __iter__(self):
        return iter(self.runs)

    def __len__(self) -> int:
        return len(self.runs)


class Sink(Protocol):
    """Where the outcomes go as they come in (see :class:`Collect`)."""

    def finisher(self, index: int) -> Callable[[RunOutcome], RunOutcome] | None:
        """What the workers apply to each outcome of scenario ``index`` where it ran (or None)."""

    def draws_stick_figures(self, index: int) -> bool:
        """Whether the runs of scenario ``index`` log the arm's geometry (joints) for stick figures."""

    def add(self, index: int, task: Task, outcome: RunOutcome) -> RunOutcome:
        """One outcome of scenario ``index``; returns what to keep of it in the result."""

    def commit(self, index: int, result: ScenarioResult) -> None:
        """Scenario ``index`` is complete."""

    def discard(self) -> None:
        """The sweep stopped: drop what was not committed."""


class Collect:
    """The in-memory sink: keeps every outcome with its samples (and the arm's geometry, so
    that the results can be saved with every figure later)."""

    def finisher(self, index):
        return None

    def draws_stick_figures(self, index):
        return True

    def add(self, index, task, outcome):
        return outcome

    def commit(self, index, result):
        pass

    def discard(self):
        pass


@contextlib.contextmanager
def ctrl_c_deferred():
    """Hold Ctrl-C back while the block runs; raise it (KeyboardInterrupt) as the block ends.

    A scenario's commit swaps its directory in and then counts it complete; a Ctrl-C between
    the two would leave a written scenario reported as dropped. The SIGINT handler is swapped
    for one that only notes the signal (a signal mask would not do: Python runs its handlers in
    the main thread whichever thread the kernel chose). Outside the main thread, a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            if callable(previous):
                previous(signal.SIGINT, None)  # the default handler raises KeyboardInterrupt
            elif previous != signal.SIG_IGN:
                raise KeyboardInterrupt


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_scenarios`: which scenarios were complete and which were dropped."""

    def __init__(self, complete: Sequence[ScenarioResult], dropped: Sequence[str]):
        super().__init__()
        self.complete = list(complete)
        self.dropped = list(dropped)


def run_scenarios(scenarios: Sequence[Scenario], executor, *, sink=None, ellipsoids: bool | None = None,
                  outputs: Sequence[str] = (), engine: str = "python", fmu=None, plant_fmu=None,
                  parameter_defaults=None, start_point=None, started: Callable[[Task], None] | None = None,
                  finished: Callable[[Task, RunOutcome, float | None], None] | None = None) -> list[ScenarioResult]:
    """Run every run of ``scenarios`` on ``executor`` and return one :class:`ScenarioResult` each.

    ``sink`` receives the outcomes (default :class:`Collect`); ``ellipsoids`` None follows
    each scenario's ``outputs.ellipsoids``; ``outputs`` are FMU outputs to log besides the
    engine's own; ``start_point(overrides)`` gives each result its start (for the figures);
    ``started`` / ``finished`` are told about each run (progress). On Ctrl-C
    the executor stops its workers and :class:`Interrupted` says which scenarios were
    complete (and committed to the sink); the others are dropped.
    """
    sink = sink or Collect()
    owner = [si for si, scenario in enumerate(scenarios) for _ in scenario.runs]  # scenario of each run
    left = [len(scenario.runs) for scenario in scenarios]
    rows: list[RunOutcome | None] = [None] * len(owner)
    results: dict[int, ScenarioResult] = {}
    provenance = dict(engine=engine, fmu=str(fmu) if fmu else None, plant_fmu=str(plant_fmu) if plant_fmu else None,
                      parameter_defaults=dict(parameter_defaults or {}))

    def complete(si: int) -> None:
        scenario = scenarios[si]
        runs = [o for o, s in zip(rows, owner) if s == si]
        mets = {o.spec.run_id: o.metrics for o in runs}
        comparisons = [c for cmp in scenario.comparisons for c in cmp.evaluate(mets, scenario.runs)]
        start = [float(c) for c in start_point(scenario.parameters)] if start_point is not None else None
        result = ScenarioResult(scenario, runs, comparisons, **provenance, start=start)
        with ctrl_c_deferred():  # written and counted complete, or neither: Ctrl-C waits for both
            sink.commit(si, result)
            results[si] = result

    stream = None
    try:
        geometry = [sink.draws_stick_figures(si) for si in range(len(scenarios))]
        tasks = tasks_of(scenarios, ellipsoids, outputs, [sink.finisher(si) for si in range(len(scenarios))],
                         geometry)
        stream = executor.run(tasks, started=started)
        for si in [si for si, n in enumerate(left) if n == 0]:
            complete(si)
        for task, o, seconds in stream:
            if finished is not None:
                finished(task, o, seconds)
            si = owner[task.index]
            rows[task.index] = sink.add(si, task, o)
            left[si] -= 1
            if left[si] == 0:
                complete(si)
    except KeyboardInterrupt:
        raise Interrupted([results[si] for si in sorted(results)],
                          [s.name for si, s in enumerate(scenarios) if si not in results]) from None
    finally:
        if stream is not None:
            stream.close()  # a pool stops its workers here when the loop did not finish
        sink.discard()
    return [results[si] for si in range(len(scenarios))]
