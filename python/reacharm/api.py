"""The public API: load scenarios, run them, keep the results in memory, save them, analyse them.

Everything the command line does is a call here; the names are re-exported by
``reacharm`` itself::

    import reacharm

    scenario = reacharm.load_scenario("scenarios/quick.yaml")
    (result,) = reacharm.run(scenario, outputs=["lm", "tau"])
    run = result.runs[0].result            # a RunResult: named numpy arrays
    run["x"], run["lm"], run.abar, run.E
    reacharm.save_results([result], "results")
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Mapping, Sequence
from pathlib import Path

from .compiler import MODELS, BuildError, ensure_fmu
from .controllers import TaskSpaceController
from .engines import ArmModel, EngineSpec, FmuError, RunResult, open_engine
from .experiments import parallel
from .experiments.runs import RunOutcome
from .experiments.scenario import Scenario, ScenarioError, from_dict, load
from .experiments.sweep import ScenarioResult, run_scenarios

__all__ = ["load_scenario", "run", "study", "simulate", "save_results", "analyze_stability", "linearize",
           "stability_entries", "build_fmus", "check_scenarios", "export_ssp", "calibrate"]


def build_fmus(models: str | Sequence[str] = "all", *, force: bool = False, fmu_dir: Path | None = None,
               cc: str | None = None, modelica_dir: Path | None = None, log=None, fmi: int = 2) -> dict[str, Path]:
    """Build (or reuse, when up to date) the FMUs; returns their paths by model name.

    ``fmi`` is the FMI version, 2 or 3; FMI 3.0 FMUs go to the subdirectory ``fmi3`` of
    ``fmu_dir`` and are built from the same Modelica source and generated model code.

    Raises :class:`reacharm.compiler.BuildError` saying which input is wrong and why.
    """
    names = list(MODELS) if models == "all" else [models] if isinstance(models, str) else list(models)
    return {m: ensure_fmu(m, force=force, build_dir=fmu_dir, cc=cc, modelica_dir=modelica_dir, log=log, fmi=fmi)
            for m in names}


def load_scenario(source, *, model: ArmModel | None = None) -> Scenario:
    """A validated scenario from a YAML file (path) or from a dict built in code.

    Validation reads the plant FMU's modelDescription.xml (parameter names and defaults); it
    runs nothing, except one evaluation of the FMU for a target ring centred on the start.
    ``model`` is the :class:`~reacharm.engines.ArmModel` to validate against (default: the
    default plant FMU, built first if needed). Raises
    :class:`~reacharm.experiments.scenario.ScenarioError` naming the file and the field.
    """
    if isinstance(source, Mapping):
        return from_dict(dict(source), model=model)
    return load(source, model=model)


def check_scenarios(scenarios: Sequence[Scenario], engine) -> None:
    """Raise ScenarioError for duplicate scenario names and for overrides ``engine`` cannot set."""
    names: dict[str, Path] = {}
    for s in scenarios:
        if s.name in names:
            raise ScenarioError(s.path, "name", f"a scenario name not used by {names[s.name]}", s.name)
        names[s.name] = s.path
        try:
            engine.check_parameters(s.parameters)
        except (KeyError, ValueError) as e:
            raise ScenarioError(s.path, "model", "", message=str(e.args[0] if e.args else e)) from None


def run(scenarios, *, engine: str = "python", jobs: int | None = 1, dask: str | None = None,
        outputs: Sequence[str] = (), ellipsoids: bool | None = None, out_dir: Path | None = None,
        plots: bool = True, fmu: Path | None = None, plant_fmu: Path | None = None,
        fmu_dir: Path | None = None, progress=None) -> list[ScenarioResult]:
    """Run every run of one or more scenarios; one :class:`ScenarioResult` per scenario.

    ``scenarios``: a :class:`Scenario`, a path, a dict, or a list of them (all are loaded
    and validated before any run starts). ``engine``: ``"python"`` (the plant FMU under the
    Python controller) or ``"fmu"`` (the closed-loop FMU). ``jobs``: worker processes (1:
    this process; None: one per core); ``dask``: a scheduler address or ``"local"``.
    ``outputs``: further FMU outputs to log in every run (``"lm"``, ``"tau"``, ...).
    ``ellipsoids``: override the scenarios' ``outputs.ellipsoids``.

    Without ``out_dir`` everything stays in memory: each run's
    :class:`~reacharm.experiments.runs.RunOutcome` holds its
    :class:`~reacharm.engines.RunResult` (``outcome.result``), metrics and checks. With
    ``out_dir`` the result files are written as the runs come in (as ``reacharm run``
    does, figures unless ``plots=False``) and the returned results keep no samples.
    ``progress`` is an object with ``begin(total)``, ``started(task)`` and
    ``finished(task, outcome, seconds)`` (e.g. :class:`reacharm.outputs.progress.Progress`). Ctrl-C raises
    :class:`~reacharm.experiments.sweep.Interrupted` with the scenarios complete so far.
    """
    spec = EngineSpec.resolve(engine, fmu, plant_fmu, fmu_dir=fmu_dir)
    items = scenarios if isinstance(scenarios, (list, tuple)) else [scenarios]
    with ArmModel(spec.plant_fmu) as model:
        loaded = [s if isinstance(s, Scenario) else load_scenario(s, model=model) for s in items]
        with spec.open() as eng:
            check_scenarios(loaded, eng)
            total = sum(len(s.runs) for s in loaded)
            if hasattr(progress, "begin"):
                progress.begin(total)
            if out_dir is not None and plots:
                importlib.import_module(".outputs.figures_run", __package__)  # forked workers start with matplotlib
            with parallel.open_executor(spec, eng, runs=total, jobs=jobs, dask=dask) as executor:
                sink = None
                if out_dir is not None:
                    from .outputs.results import ScenarioWriter

                    sink = ScenarioWriter(out_dir, loaded, plots=plots,
                                          shares_files=getattr(executor, "shares_files", False),
                                          helpers=executor if hasattr(executor, "idle_workers") else None)
                return run_scenarios(
                    loaded, executor, sink=sink, ellipsoids=ellipsoids, outputs=outputs, engine=spec.kind,
                    fmu=spec.fmu, plant_fmu=spec.plant_fmu, parameter_defaults=eng.parameter_defaults,
                    start_point=model.start_point,
                    started=getattr(progress, "started", None), finished=getattr(progress, "finished", None))


def study(source, *, engine: str = "python", jobs: int | None = 1, dask: str | None = None,
          out_dir: Path | None = None, plots: bool = True, fmu: Path | None = None, plant_fmu: Path | None = None,
          fmu_dir: Path | None = None, progress=None):
    """Run the parameter study of a study file (a path, a dict or a loaded :class:`Scenario` with a
    ``study`` block); returns a :class:`~reacharm.experiments.studies.StudyResult` in memory.

    ``result.rows`` (one dict per sample), ``result.columns``, ``result.table`` /
    ``result.to_pandas()`` (a ``pandas.DataFrame``), ``result.indices`` (Morris or Sobol' indices
    with confidence intervals per analysed response) and ``result.curves`` (grid and
    one-at-a-time designs). Every run of every sample goes to the executor as one task list
    (``engine``, ``jobs``, ``dask`` as in :func:`run`). With ``out_dir`` the rows are streamed to
    ``out_dir/<name>/study.partial.csv`` as the samples complete, then ``study.csv``,
    ``study.json`` and the figures (unless ``plots=False``) are written
    (:mod:`reacharm.outputs.study_files`). Ctrl-C raises
    :class:`~reacharm.experiments.studies.StudyInterrupted`; its ``result`` holds the samples
    complete so far, which are written to ``out_dir`` too, marked incomplete.
    """
    from .experiments import studies

    spec = EngineSpec.resolve(engine, fmu, plant_fmu, fmu_dir=fmu_dir)
    with ArmModel(spec.plant_fmu) as model:
        scenario = source if isinstance(source, Scenario) else load_scenario(source, model=model)
        if scenario.study is None:
            raise ScenarioError(scenario.path, "study", "", message="expected a study file: a scenario with a "
                                "`study:` block (design, parameters, ...)")
        with spec.open() as eng:
            check_scenarios([scenario], eng)
            fmu_parameters = {p.name: p.base * p.to_model for p in scenario.study.parameters if p.kind == "fmu"}
            try:
                eng.check_parameters(fmu_parameters)
            except (KeyError, ValueError) as e:
                raise ScenarioError(scenario.path, "study.parameters", "",
                                    message=str(e.args[0] if e.args else e)) from None
            work = studies.plan(scenario)
            total = len(work.tasks)
            if hasattr(progress, "begin"):
                progress.begin(total)
            writer = None
            if out_dir is not None:
                from .outputs.study_files import StudyWriter

                writer = StudyWriter(out_dir, scenario.name)
            try:
                with parallel.open_executor(spec, eng, runs=total, jobs=jobs, dask=dask) as executor:
                    result = studies.run_study(work, executor, on_row=writer.row if writer else None,
                                               engine=spec.kind, fmu=spec.fmu,
                                               started=getattr(progress, "started", None),
                                               finished=getattr(progress, "finished", None))
            except studies.StudyInterrupted as e:
                if writer is not None:
                    writer.finish(e.result, plots=False)
                raise
            finally:
                if writer is not None:
                    writer.close()
            if writer is not None:
                writer.finish(result, plots=plots)
            return result


def simulate(target, controller: TaskSpaceController | None = None, *, engine: str = "python",
             t_end: float = 5.0, dt: float = 1e-3, parameters: Mapping[str, float] | None = None,
             tolerance: float = 1e-6, outputs: Sequence[str] = (), run_id: str = "run",
             fmu: Path | None = None, plant_fmu: Path | None = None) -> RunResult:
    """One reach to ``target`` (m) without a scenario: the engine's :class:`RunResult`.

    ``controller`` defaults to ``TaskSpaceController()`` (k = 10, ke = 25, zeta = 0);
    ``parameters`` are FMU parameter overrides by FMI name (SI units, radians). For many
    runs, open one engine (:func:`reacharm.engines.open_engine`) and call its ``run``.
    """
    with open_engine(engine, fmu, plant_fmu) as eng:
        return eng.run(target, controller or TaskSpaceController(), t_end=t_end, dt=dt, parameters=parameters,
                       tolerance=tolerance, run_id=run_id, outputs=outputs)


def save_results(results: Sequence[ScenarioResult] | ScenarioResult, out_dir: Path, *, plots: bool = True) -> list[Path]:
    """Write in-memory results to ``out_dir/<scenario name>/`` (atomically); returns the directories."""
    from .outputs.results import save

    items = [results] if isinstance(results, ScenarioResult) else list(results)
    return save(items, Path(out_dir), plots=plots)


def export_ssp(scenario, run_id: str, path: Path, *, fmu_dir: Path | None = None,
               plant_fmu: Path | None = None, controller_fmu: Path | None = None) -> Path:
    """Write run ``run_id`` of ``scenario`` as a self-contained SSP 1.0 archive; returns its path.

    ``scenario``: a :class:`Scenario`, a path or a dict. The archive holds the plant and the
    controller FMU (``TaskSpaceController.fmu``), every connection between them, and the run's
    target, gains and plant overrides both as a parameter set bound in the system and as the
    start values of the FMU copies (see :mod:`reacharm.outputs.ssp`). Run it with
    ``fmpy.ssp.simulate_ssp(path, stop_time=..., step_size=...)`` or turn it into one FMU with
    ``fmucontainer``. Raises ScenarioError (bad scenario, unknown run id), FmuError, OSError.
    """
    from .outputs import ssp

    try:
        plant = Path(plant_fmu) if plant_fmu else ensure_fmu("MusculoskeletalArm", build_dir=fmu_dir)
        controller = Path(controller_fmu) if controller_fmu else ensure_fmu("TaskSpaceController", build_dir=fmu_dir)
    except BuildError as e:
        raise FmuError(f"cannot build the FMUs: {e}") from None
    if not isinstance(scenario, Scenario):
        with ArmModel(plant) as model:
            scenario = load_scenario(scenario, model=model)
    return ssp.export(scenario, run_id, path, plant_fmu=plant, controller_fmu=controller)


def calibrate(objective: str = "paper", *, out_dir: Path | None = None, scenarios_dir: Path | None = None,
              engine: str = "fmu", max_evals: int | None = None, fmu_dir: Path | None = None, progress=None):
    """Find the parameters the paper leaves open that best reproduce it (``objective="paper"``), or
    the ke vector of the most human-like middle-range reach (``"humanlike"``); see
    :mod:`reacharm.experiments.calibration`. Returns the
    :class:`~reacharm.experiments.calibration.CalibrationResult`; with ``out_dir``, also writes the
    calibrated scenario files and ``calibration.json`` there (:mod:`reacharm.outputs.calibration`).
    ``scenarios_dir`` holds the paper's scenario files (default: the shipped ``scenarios/``).
    """
    from . import resources
    from .engines.modelexchange import ModelExchange
    from .experiments import calibration

    if objective not in ("paper", "humanlike"):
        raise ValueError(f"objective must be 'paper' or 'humanlike', got {objective!r}")
    source = Path(scenarios_dir or resources.scenarios_dir() or "scenarios")
    names = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range") \
        if objective == "paper" else ("paper_middle_range",)
    files = {n: source / f"{n}.yaml" for n in names}
    spec = EngineSpec.resolve(engine, fmu_dir=fmu_dir)
    with ArmModel(spec.plant_fmu) as model:
        loaded = {n: load_scenario(f, model=model) for n, f in files.items()}
    with spec.open() as eng:
        if objective == "paper":
            sweeps = [dataclasses.replace(loaded[n], runs=[r for r in loaded[n].runs if r.zeta == 0])
                      for n in ("paper_short_range", "paper_middle_range")]
            with ModelExchange(spec.plant_fmu, instance_name="posture") as me:
                result = calibration.calibrate(*sweeps, eng, me, max_evals=max_evals or 60, progress=progress)
        else:
            base = loaded["paper_middle_range"]
            run25 = [r for r in base.runs if r.ke == 25 and r.zeta == 0]
            result = calibration.humanlike_ke(dataclasses.replace(base, runs=run25), eng,
                                              max_evals=max_evals or 200, progress=progress)
    if out_dir is not None:
        from .outputs.calibration import write_calibration

        write_calibration(result, Path(out_dir), files)
    return result


def _result_of(run) -> RunResult:
    result = run.result if isinstance(run, RunOutcome) else run
    if not isinstance(result, RunResult):
        raise TypeError("expected a RunResult or a RunOutcome that holds one (a failed run has none)")
    return result


def analyze_stability(run, *, fmu: Path | None = None):
    """The linear stability of a finished run at the equilibrium it comes to rest at.

    ``run`` is a :class:`RunResult` or a :class:`RunOutcome`; ``fmu`` the plant FMU
    (default: the run's plant). Returns a
    :class:`reacharm.analysis.stability.StabilityAnalysis` (``.system`` is the closed loop
    as a ``control.StateSpace``, ``.modes`` its eigen-structure).
    """
    from .analysis import stability

    result = _result_of(run)
    return stability.analyze(result, fmu or _plant_of(result))


def linearize(run, *, at: str = "equilibrium", rest: str = "average", fmu: Path | None = None):
    """The closed loop of a run linearised as a named ``control.StateSpace``.

    ``at="equilibrium"`` refines the run's end to its rest point first (Newton);
    ``at="end"`` linearises at the last logged state as it is. ``rest`` chooses the
    treatment of the kink at vm = 0 (see :mod:`reacharm.analysis.linear`).
    """
    import numpy as np

    from .analysis import linear, stability
    from .engines.modelexchange import ModelExchange

    result = _result_of(run)
    with ModelExchange(fmu or _plant_of(result), parameters=result.parameters, instance_name="linearize") as me:
        target = np.asarray(result.target, dtype=float)
        if at == "equilibrium":
            state = linear.find_equilibrium(me, result.controller, target, result.theta[-1],
                                            label=f"run {result.run_id!r}").state
        elif at == "end":
            state = np.concatenate([result.theta[-1], result.omega[-1]])
        else:
            raise ValueError(f"at must be 'equilibrium' or 'end', got {at!r}")
        return linear.linearize_closed_loop(me, result.controller, target, state, rest=rest,
                                            name=stability.system_name("closed_loop", result.run_id))


def _plant_of(result: RunResult) -> Path:
    """The plant FMU a run used (the fmu engine's FMU is the closed loop: use the default plant)."""
    if result.engine == "python" and result.fmu:
        return Path(result.fmu)
    return ArmModel.default().path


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

    from .analysis import feasibility, lyapunov
    from .experiments.sweep import Collect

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
    from .engines.modelexchange import ModelExchange

    return _kept(("me", fmu, tuple(sorted(parameters.items()))),
                 lambda: ModelExchange(fmu, parameters=dict(parameters), instance_name=f"stability{len(_INSTANCES)}"))


def _closed_loop_engine(fmu, plant_fmu):
    """An fmu engine of ``fmu``, kept for the process's next runs."""
    from .engines.fmu_loop import FmuLoopEngine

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

    from .analysis import linear, stability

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
