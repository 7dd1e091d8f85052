"""``reacharm stability`` on the workers: every run of a scenario simulated and analysed where it ran.

:func:`stability_entries` spreads the runs over an executor (:mod:`.parallel`); each worker
analyses its run (:func:`reacharm.analysis.stability.analyze`) on Model Exchange instances
and fmu engines it keeps for its next runs (closed when the pool shuts it down), and only the
entry travels back, the samples stay in the worker.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..engines import EngineSpec, FmuError
from . import parallel
from .runs import RunOutcome
from .scenario import Scenario
from .sweep import run_scenarios

__all__ = ["stability_entries"]


def stability_entries(scenario: Scenario | Sequence[Scenario], *, fmu: Path | None = None,
                      engine: str | None = None, t_end: float | None = None, jobs: int | None = None,
                      fmu_dir: Path | None = None, stream=None):
    """Run every run of ``scenario`` and analyse it where it ran.

    Returns one plain entry per run for :mod:`reacharm.outputs.stability`: the run's
    description, ``status`` / ``error`` (a failed run or a missing equilibrium is reported,
    not raised) and the analysis. ``t_end`` simulates every run that long instead. The runs
    and their analyses spread over ``jobs`` worker processes (default: one per core); only
    the entries travel back. Given a list of scenarios, returns one list of entries each.

    ``fmu`` is the arm FMU to linearise (default: the built one). The trajectories come from
    ``engine``: by default the fmu engine (the continuous closed loop, three times faster on
    the long runs this needs), or the python engine when ``fmu`` is given (ClosedLoopReach.fmu
    is built from the default arm, not from another FMU).
    """
    import sys

    from ..analysis import feasibility, lyapunov
    from .sweep import Collect

    many = isinstance(scenario, (list, tuple))
    scenarios = list(scenario) if many else [scenario]
    stream = stream or sys.stderr
    horizons = []
    for s in scenarios:
        h = s if t_end is None else s.with_simulation(t_end=t_end)
        horizons.append(dataclasses.replace(h, lyapunov=False, ellipsoids=False, checks=[], comparisons=[]))
    engine = engine or ("python" if fmu is not None else "fmu")
    if engine == "fmu" and fmu is not None:
        raise ValueError("the fmu engine runs ClosedLoopReach.fmu, built from the default arm: to analyse "
                         f"{fmu}, use the python engine")
    spec = EngineSpec.resolve(engine, None if engine == "fmu" else fmu, fmu_dir=fmu_dir)
    finish = _AnalyseWhereRun(str(spec.plant_fmu))

    class Sink(Collect):
        def finisher(self, index):
            return finish

        def draws_stick_figures(self, index):
            return False

    total = sum(len(h.runs) for h in horizons)
    entries: dict[int, dict] = {}  # by task index

    def finished(task, o, seconds):
        # a run whose worker died comes back without its entry: it failed, nothing to analyse
        entry = entries[task.index] = (o.files or {}).get("stability") or _stability_entry(o, None)
        state = entry["status"] if entry["error"] is None else f"{entry['status']}: {entry['error']}"
        print(f"[{len(entries)}/{total}] {task.label}: {state}", file=stream)

    try:
        with spec.open() as eng, parallel.open_executor(spec, eng, runs=total, jobs=jobs) as executor:
            results = run_scenarios(horizons, executor, sink=Sink(), engine=spec.kind, fmu=spec.fmu,
                                    plant_fmu=spec.plant_fmu,
                                    outputs=tuple(dict.fromkeys(lyapunov.OUTPUTS + feasibility.RUN_OUTPUTS)),
                                    finished=finished)
    finally:
        _close_instances()
    order = iter(sorted(entries))
    out = [[entries[next(order)] for _ in r.runs] for r in results]
    return out if many else out[0]


_INSTANCES: dict[tuple, object] = {}  # this process's Model Exchange instances and fmu engines, kept for its next runs


def _kept(key: tuple, make):
    """The instance kept under ``key`` in this process, made by ``make()`` the first time; a
    worker process closes them all when the pool shuts it down."""
    if key not in _INSTANCES:
        if not _INSTANCES:
            import multiprocessing.util

            multiprocessing.util.Finalize(None, _close_instances, exitpriority=10)
        _INSTANCES[key] = make()
    return _INSTANCES[key]


def _model_exchange(fmu: str, parameters: Mapping[str, float]):
    """A Model Exchange instance of ``fmu`` with ``parameters``, kept for the process's next runs."""
    from ..engines.modelexchange import ModelExchange

    return _kept(("me", fmu, tuple(sorted(parameters.items()))),
                 lambda: ModelExchange(fmu, parameters=dict(parameters), instance_name=f"stability{len(_INSTANCES)}"))


def _closed_loop_engine(fmu, plant_fmu):
    """An fmu engine of ``fmu``, kept for the process's next runs."""
    from ..engines.fmu_loop import FmuLoopEngine

    return _kept(("engine", str(fmu)), lambda: FmuLoopEngine(Path(fmu), Path(plant_fmu)))


def _close_instances() -> None:
    while _INSTANCES:
        _INSTANCES.popitem()[1].close()


@dataclasses.dataclass(frozen=True)
class _AnalyseWhereRun:
    """:attr:`Task.finish` of :func:`stability_entries`: the run's stability entry, made in the
    worker that ran it; the samples stay there (E and V travel back thinned, for the plot)."""

    plant_fmu: str
    series_points: int = 2000

    def __call__(self, o: RunOutcome) -> RunOutcome:
        import numpy as np

        me = _model_exchange(self.plant_fmu, o.spec.parameters) if o.error is None else None
        engine = None
        if o.result is not None and o.result.engine == "fmu":  # continue on the closed-loop FMU too
            engine = _closed_loop_engine(o.result.fmu, self.plant_fmu)
        entry = _stability_entry(o, me, engine)
        series = entry.get("_series")
        if series is not None:
            keep = slice(None, None, max(1, -(-len(series["time"]) // self.series_points)))
            entry["_series"] = {name: np.asarray(v)[keep] for name, v in series.items()}
        return dataclasses.replace(o, files={"stability": entry}).without_samples(keep_files=True)


def _stability_entry(o: RunOutcome, me, engine=None) -> dict:
    """One run's entry of ``stability.json``; failures become a status, not an exception."""
    import numpy as np

    from ..analysis import linear, stability

    entry = o.spec.describe()
    entry.update(status="ok", error=None)
    if o.error is not None:
        entry.update(status="run failed", error=f"{o.error}: no equilibrium to analyse")
        return entry
    r = o.result
    err_end = float(np.linalg.norm(r.x[-1] - np.asarray(o.spec.target)))
    entry["run_end"] = {"time_s": float(r.time[-1]), "theta_rad": r.theta[-1].tolist(),
                        "omega_rad_s": r.omega[-1].tolist(), "error_m": err_end}
    try:
        entry.update(stability.analyze(r, me, label=o.spec.run_id, engine=engine).describe())
    except linear.EquilibriumError as e:
        entry.update(status="no equilibrium", error=str(e))
    except (np.linalg.LinAlgError, ValueError, FmuError) as e:
        entry.update(status="analysis failed", error=f"run {o.spec.run_id!r}: linearisation failed: {e}")
    return entry
