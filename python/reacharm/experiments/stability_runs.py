"""``reacharm stability`` on the workers: every run of a scenario simulated and analysed where it ran.

:func:`stability_entries` spreads the runs over an executor (:mod:`.parallel`); each worker
analyses its run (:func:`reacharm.analysis.stability.analyze`) on Model Exchange instances
and fmu engines it keeps for its next runs (closed when the pool shuts it down), and only the
:class:`StabilityEntry` travels back, the samples stay in the worker.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from ..engines import EngineSpec, FmuError
from . import parallel
from .runs import RunOutcome
from .scenario import Scenario
from .sweep import run_scenarios

__all__ = ["StabilityEntry", "stability_entries"]

STATUSES = ("ok", "run failed", "no equilibrium", "analysis failed")


@dataclasses.dataclass(frozen=True)
class StabilityEntry:
    """One run of ``reacharm stability``: its description, how the analysis went, and what it found.

    ``status`` is one of :data:`STATUSES` (a failed run or a missing equilibrium is an entry,
    not an exception), ``error`` says why when it is not ``ok``. ``scenario`` names the
    scenario the run belongs to, ``run`` is the run's
    description (:meth:`RunSpec.describe`); ``analysis`` the run's end state (``run_end``)
    and :meth:`reacharm.analysis.stability.StabilityAnalysis.describe` (empty when there is
    none); ``series`` E (Eq. 19) and V (Eq. 29) over ``time``, thinned, for the energy plot.
    :meth:`to_dict` is the entry of ``stability.json``.
    """

    scenario: str
    run: Mapping
    status: str
    error: str | None = None
    analysis: Mapping = dataclasses.field(default_factory=dict)
    series: Mapping[str, np.ndarray] | None = None

    @property
    def run_id(self) -> str:
        return self.run["id"]

    @property
    def stable_on_manifold(self) -> bool:
        """Analysed, and every mode but the self-motion decays."""
        return self.status == "ok" and bool(self.analysis["stable_on_manifold"])

    @property
    def theta(self) -> np.ndarray | None:
        """The equilibrium's joint angles (rad), ``None`` without an analysis."""
        return None if "theta" not in self.analysis else np.asarray(self.analysis["theta"])

    def to_dict(self) -> dict:
        return {**self.run, "status": self.status, "error": self.error, **self.analysis}


def horizon(scenario: Scenario, t_end: float | None = None) -> float | None:
    """How long the stability runs of ``scenario`` simulate instead of its ``simulation.t_end``:
    ``t_end`` when given (the command line's ``--t-end``), else the scenario's ``stability.t_end``;
    None: the reach's own ``t_end``."""
    return t_end if t_end is not None else scenario.stability_t_end


def stability_entries(scenario: Scenario | Sequence[Scenario], *, plant_fmu: Path | None = None,
                      engine: str | None = None, t_end: float | None = None, jobs: int | None = None,
                      fmu_dir: Path | None = None,
                      finished: Callable[[int, int, str, StabilityEntry], None] | None = None,
                      fmi: int | None = None):
    """Run every run of ``scenario`` and analyse it where it ran.

    Returns one :class:`StabilityEntry` per run, simulated over :func:`horizon`. The runs and their analyses spread over ``jobs`` worker processes (default: one
    per core); only the entries travel back. Given a list of scenarios, returns one list of
    entries each. ``finished(done, total, label, entry)`` is told about each run as it comes in.

    ``plant_fmu`` is the arm FMU to linearise (default: the built one). The trajectories come from
    ``engine``: by default the fmu engine (the continuous closed loop, three times faster on
    the long runs this needs), or the python engine when ``plant_fmu`` is given (ClosedLoopReach.fmu
    is built from the default arm, not from another FMU). ``fmi``: the FMI version of the default
    FMUs (3: those of ``build-fmu --fmi 3``, for the runs and the linearisation alike).
    """
    from ..analysis import feasibility, lyapunov
    from .sweep import Collect

    many = isinstance(scenario, (list, tuple))
    scenarios = list(scenario) if many else [scenario]
    horizons = []
    for s in scenarios:
        te = horizon(s, t_end)
        h = s if te is None else s.with_simulation(t_end=te)
        horizons.append(dataclasses.replace(h, lyapunov=False, ellipsoids=False, checks=[], comparisons=[]))
    engine = engine or ("python" if plant_fmu is not None else "fmu")
    if engine == "fmu" and plant_fmu is not None:
        raise ValueError("the fmu engine runs ClosedLoopReach.fmu, built from the default arm: to analyse "
                         f"{plant_fmu}, use the python engine")
    spec = EngineSpec.resolve(engine, None if engine == "fmu" else plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    # the decay is measured far below the tolerance: the FMU lands on every sample (either engine)
    spec = dataclasses.replace(spec, land=True)
    finish = _AnalyseWhereRun(str(spec.plant_fmu))

    class Sink(Collect):
        def finisher(self, index):
            return finish

        def draws_stick_figures(self, index):
            return False

    total = sum(len(h.runs) for h in horizons)
    entries: dict[int, StabilityEntry] = {}  # by task index

    def arrived(task, o, seconds):
        # a run whose worker died comes back without its entry: it failed, nothing to analyse
        entry = entries[task.index] = (o.files or {}).get("stability") or _stability_entry(o, None)
        if finished is not None:
            finished(len(entries), total, task.label, entry)

    try:
        with spec.open() as eng, parallel.open_executor(spec, eng, runs=total, jobs=jobs) as executor:
            results = run_scenarios(horizons, executor, sink=Sink(), engine=spec.kind, fmu=spec.fmu,
                                    plant_fmu=spec.plant_fmu,
                                    outputs=tuple(dict.fromkeys(lyapunov.OUTPUTS + feasibility.RUN_OUTPUTS)),
                                    finished=arrived)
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

    return _kept(("engine", str(fmu)), lambda: FmuLoopEngine(Path(fmu), Path(plant_fmu), land=True))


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
        me = _model_exchange(self.plant_fmu, o.spec.parameters) if o.error is None else None
        closed_loop = None
        if o.result is not None and o.result.engine == "fmu":  # continue on the closed-loop FMU too
            closed_loop = _closed_loop_engine(o.result.fmu, self.plant_fmu)
        entry = _stability_entry(o, me, closed_loop, self.series_points)
        return dataclasses.replace(o, files={"stability": entry}).without_samples(keep_files=True)


def _stability_entry(o: RunOutcome, me, closed_loop=None, series_points: int = 2000) -> StabilityEntry:
    """One run's entry; failures become a status, not an exception."""
    from ..analysis import linear, stability

    if o.error is not None:
        return StabilityEntry(o.spec.scenario, o.spec.describe(), "run failed", f"{o.error}: no equilibrium to analyse")
    r = o.result
    err_end = float(np.linalg.norm(r.x[-1] - np.asarray(o.spec.target)))
    run_end = {"time_s": float(r.time[-1]), "theta_rad": r.theta[-1].tolist(),
               "omega_rad_s": r.omega[-1].tolist(), "error_m": err_end}
    try:
        a = stability.analyze(r, me, label=o.spec.run_id, closed_loop=closed_loop)
        found = a.describe()
    except linear.EquilibriumError as e:
        return StabilityEntry(o.spec.scenario, o.spec.describe(), "no equilibrium", str(e), {"run_end": run_end})
    except (np.linalg.LinAlgError, ValueError, FmuError) as e:
        return StabilityEntry(o.spec.scenario, o.spec.describe(), "analysis failed",
                              f"run {o.spec.run_id!r}: linearisation failed: {e}", {"run_end": run_end})
    keep = slice(None, None, max(1, -(-len(a.monitors["time"]) // series_points)))
    series = {name: np.asarray(a.monitors[name])[keep] for name in ("time", "E", "V")}
    return StabilityEntry(o.spec.scenario, o.spec.describe(), "ok", None, {"run_end": run_end, **found}, series)
