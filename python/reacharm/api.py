"""The public API: load scenarios, run them, keep the results in memory, save them, analyse them.

Everything the command line does is a call here; the names are re-exported by
``reacharm`` itself::

    import reacharm

    scenario = reacharm.load_scenario("scenarios/quick.yaml")
    result = reacharm.run(scenario, outputs=["lm", "tau"])    # one scenario in, one result out
    outcome = result["short_k10_ke20_zeta0"]                  # a RunOutcome
    outcome.metrics.settling_time_s.y                         # typed Metrics, units in the names
    [(c.source, c.passed, c.value) for c in outcome.checks]   # typed CheckOutcomes
    run = outcome.samples                                     # a RunResult: named numpy arrays
    run["x"], run["lm"], run.abar, run.E
    reacharm.save_results(result, "results")
    again = reacharm.load_results("results")                 # the same objects, read back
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
from .layout import FILE_FORMATS

__all__ = ["check_fmus", "load_scenario", "load_scenarios", "run", "study", "simulate", "save_results", "load_results",
           "analyze_stability", "linearize", "stability", "report", "reproduce", "build_fmus", "export_ssp",
           "calibrate"]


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


def check_fmus(engine: str = "python", fmu: Path | None = None, plant_fmu: Path | None = None, *,
               fmu_dir: Path | None = None, options: Mapping[str, str] | None = None,
               fmi: int | None = None) -> EngineSpec:
    """The FMUs of ``engine`` checked before any run: each against its role (variables, causality,
    FMI kind) and its binary loaded once in a child process, where a damaged one cannot take this
    process down (:func:`reacharm.engines.roles.ready_for`). Returns the engine's spec; raises
    FmuError naming the FMU (and ``options[name]``, e.g. the command-line option that gave it).
    ``fmi``: the FMI version of the default FMUs (2, or 3 for those of ``build-fmu --fmi 3``), and
    the version a given FMU must have."""
    from .engines import fmu_fmi_version
    from .engines.roles import ready_for

    options = dict(options or {})
    for name, path in (("fmu", fmu), ("plant_fmu", plant_fmu)):
        if path is not None and fmi is not None and Path(path).is_file():
            found = fmu_fmi_version(Path(path))
            if found != fmi:
                given = f"{options[name]} " if name in options else ""
                raise FmuError(f"{given}{path}: an FMI {found}.0 FMU, but FMI {fmi}.0 was asked for (--fmi {fmi}); "
                               f"give an FMI {fmi}.0 FMU or leave --fmi out")
    spec = EngineSpec.resolve(engine, fmu, plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    if spec.kind == "fmu":
        ready_for(spec.fmu, "closed loop", options.get("fmu"))
        ready_for(spec.plant_fmu, "plant", options.get("plant_fmu"))
    else:
        ready_for(spec.fmu, "plant", options.get("fmu"))
    return spec


def load_scenarios(sources, *, engine: str = "python", fmu: Path | None = None, plant_fmu: Path | None = None,
                   fmu_dir: Path | None = None, fmi: int | None = None) -> list[Scenario]:
    """The scenarios of ``sources`` (paths, dicts or :class:`Scenario` objects), each validated
    against the plant of ``engine`` as :func:`run` would: load them first to report bad input
    before anything is written."""
    from .engines.holds import HOLDS

    spec = EngineSpec.resolve(engine, fmu, plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    with ArmModel(spec.plant_fmu) as model:
        loaded = _loaded(sources, model)
    if spec.kind == "python":  # the first-order hold needs FMI 2.0: say so before anything is written
        _check_holds(loaded, HOLDS[spec.fmi], spec.fmu)
    return loaded


def _loaded(sources, model: ArmModel) -> list[Scenario]:
    items = sources if isinstance(sources, (list, tuple)) else [sources]
    return [s if isinstance(s, Scenario) else load_scenario(s, model=model) for s in items]


def _check_holds(scenarios: Sequence[Scenario], offered, fmu: Path) -> None:
    """ScenarioError for a run whose hold the python engine does not offer on ``fmu`` (``offered``:
    :data:`reacharm.engines.cosim.HOLDS` of its FMI version; None: any)."""
    from .engines.holds import hold_refused

    for s in scenarios:
        if offered is not None and any(r.hold not in offered for r in s.runs):
            raise ScenarioError(s.path, "simulation.hold", "", message=hold_refused(fmu))


def _check_scenarios(scenarios: Sequence[Scenario], simulator, *, holds: bool = True) -> None:
    """Raise ScenarioError for duplicate scenario names, and for overrides or (``holds``) controller
    holds that ``simulator`` (an open engine) cannot take: a hold with the fmu engine, the
    first-order hold with the python engine on an FMI 3.0 FMU (:func:`~reacharm.engines.cosim.hold_refused`)."""
    names: dict[str, Path] = {}
    for s in scenarios:
        if s.name in names:
            raise ScenarioError(s.path, "name", f"a scenario name not used by {names[s.name]}", s.name)
        names[s.name] = s.path
        held = next((r for r in s.runs if r.hold != "linear" or r.step is not None), None)
        if holds and simulator.kind == "python":
            _check_holds([s], getattr(simulator, "holds", None), simulator.path)
        if holds and simulator.kind == "fmu" and held is not None:
            raise ScenarioError(s.path, "simulation.hold" if held.hold != "linear" else "simulation.step", "",
                                message="expected no hold or step with the fmu engine: its controller is "
                                        "continuous, inside the FMU (they set the python engine's hold)")
        try:
            simulator.check_parameters(s.parameters)
        except (KeyError, ValueError) as e:
            raise ScenarioError(s.path, "model", "", message=str(e.args[0] if e.args else e)) from None


def run(scenarios, *, engine: str = "python", jobs: int | None = 1, dask: str | None = None,
        outputs: Sequence[str] = (), ellipsoids: bool | None = None, out_dir: Path | None = None,
        plots: bool = True, fmu: Path | None = None, plant_fmu: Path | None = None,
        fmu_dir: Path | None = None, progress=None, fmi: int | None = None,
        file_format: str | None = None) -> ScenarioResult | list[ScenarioResult]:
    """Run every run of one or more scenarios: one scenario in, one :class:`ScenarioResult` out.

    ``scenarios``: a :class:`Scenario`, a path, a dict, or a list of them (all are loaded
    and validated before any run starts; a list gives a list of results, in its order). ``engine``: ``"python"`` (the plant FMU under the
    Python controller) or ``"fmu"`` (the closed-loop FMU). ``jobs``: worker processes (1:
    this process; None: one per core); ``dask``: a scheduler address or ``"local"``.
    ``outputs``: further FMU outputs to log in every run (``"lm"``, ``"tau"``, ...).
    ``ellipsoids``: override the scenarios' ``outputs.ellipsoids``. ``fmi``: 3 runs the FMI 3.0
    FMUs (``build-fmu --fmi 3``) instead of the FMI 2.0 ones, the plant of the monitors included;
    the python engine then offers only ``hold: constant`` (FMI 3.0 Co-Simulation has no input
    derivatives; a scenario with the default first-order hold is a ScenarioError before any run).

    A run is ``result[run_id]`` (a :class:`~reacharm.experiments.runs.RunOutcome`: typed
    :class:`~reacharm.experiments.records.Metrics`, :class:`~reacharm.experiments.checks.CheckOutcome`
    check outcomes, the :class:`~reacharm.experiments.records.LyapunovSummary` of the monitors)
    and its samples ``result[run_id].samples`` (a :class:`~reacharm.engines.RunResult`);
    ``result.comparisons`` are :class:`~reacharm.experiments.checks.ComparisonOutcome`. Each
    typed record's ``to_dict()`` is its entry in ``summary.json``. Without ``out_dir`` everything stays in memory.
    With ``out_dir`` the result files are written as the runs come in (as ``reacharm run``
    does, figures unless ``plots=False``); the samples are then read back from the run's
    file when asked for, so a long sweep never holds them all. ``file_format``: the run files'
    format, ``"npz"`` (numpy archives) or ``"csv"`` (gzip CSV); None follows each scenario's
    ``outputs.file_format`` (default ``"npz"``).
    ``progress`` is an object with ``begin(total)``, ``started(task)`` and
    ``finished(task, outcome, seconds)`` (e.g. :class:`reacharm.outputs.progress.Progress`). Ctrl-C raises
    :class:`~reacharm.experiments.sweep.Interrupted` with the scenarios complete so far.
    """
    if file_format is not None and file_format not in FILE_FORMATS:
        raise ValueError(f"file_format: expected one of {', '.join(FILE_FORMATS)} or None, got {file_format!r}")
    spec = EngineSpec.resolve(engine, fmu, plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    with ArmModel(spec.plant_fmu) as model:
        loaded = _loaded(scenarios, model)
        with spec.open() as eng:
            _check_scenarios(loaded, eng)
            total = sum(len(s.runs) for s in loaded)
            if hasattr(progress, "begin"):
                progress.begin(total)
            if out_dir is not None and plots:
                importlib.import_module(".outputs.figures_run", __package__)  # forked workers start with matplotlib
            with parallel.open_executor(spec, eng, runs=total, jobs=jobs, dask=dask) as executor:
                sink = None
                if out_dir is not None:
                    from .outputs.results import ScenarioWriter

                    sink = ScenarioWriter(out_dir, loaded, plots=plots, file_format=file_format,
                                          shares_files=getattr(executor, "shares_files", False),
                                          helpers=executor if hasattr(executor, "idle_workers") else None)
                results = run_scenarios(
                    loaded, executor, sink=sink, ellipsoids=ellipsoids, outputs=outputs, engine=spec.kind,
                    fmu=spec.fmu, plant_fmu=spec.plant_fmu, parameter_defaults=eng.parameter_defaults,
                    start_point=model.start_point,
                    started=getattr(progress, "started", None), finished=getattr(progress, "finished", None))
    return results if isinstance(scenarios, (list, tuple)) else results[0]


def study(source, *, engine: str = "python", jobs: int | None = 1, dask: str | None = None,
          out_dir: Path | None = None, plots: bool = True, fmu: Path | None = None, plant_fmu: Path | None = None,
          fmu_dir: Path | None = None, progress=None, fmi: int | None = None):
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

    spec = EngineSpec.resolve(engine, fmu, plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    with ArmModel(spec.plant_fmu) as model:
        scenario = source if isinstance(source, Scenario) else load_scenario(source, model=model)
        if scenario.study is None:
            raise ScenarioError(scenario.path, "study", "", message="expected a study file: a scenario with a "
                                "`study:` block (design, parameters, ...)")
        with spec.open() as eng:
            _check_scenarios([scenario], eng)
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


def _controller(controller) -> TaskSpaceController:
    """A controller from a :class:`TaskSpaceController` or a mapping like a scenario's ``controller``
    (``k``, ``ke`` a number or 9 numbers, ``zeta``; one value each)."""
    if controller is None:
        return TaskSpaceController()
    if isinstance(controller, TaskSpaceController):
        return controller
    if not isinstance(controller, Mapping):
        raise TypeError(f"controller: expected a TaskSpaceController or a mapping of k, ke, zeta, "
                        f"got {type(controller).__name__}")
    unknown = [k for k in controller if k not in ("k", "ke", "zeta")]
    if unknown:
        raise ValueError(f"controller: unknown key {unknown[0]!r}; expected k, ke, zeta")
    gains = dict(controller)
    if isinstance(gains.get("ke"), (list, tuple)):
        gains["ke"] = tuple(gains["ke"])
    return TaskSpaceController(**gains)


def simulate(target, controller: TaskSpaceController | Mapping | None = None, *, engine: str = "python",
             t_end: float = 5.0, dt: float = 1e-3, parameters: Mapping[str, float] | None = None,
             tolerance: float = 1e-6, outputs: Sequence[str] = (), run_id: str = "run",
             fmu: Path | None = None, plant_fmu: Path | None = None, fmi: int | None = None,
             hold: str | None = None, step: float | None = None, land: bool = False) -> RunResult:
    """One reach to ``target`` (m) without a scenario: the engine's :class:`RunResult`.

    ``controller`` is a :class:`TaskSpaceController` or a mapping as a scenario's
    ``controller`` holds it (``{"k": 10, "ke": 25}``); default ``TaskSpaceController()``
    (k = 10, ke = 25, zeta = 0);
    ``parameters`` are FMU parameter overrides by FMI name (SI units, radians). ``fmi=3`` runs
    the FMI 3.0 FMUs; ``hold``/``step`` the python engine's hold (on FMI 3.0 only
    ``hold="constant"``). ``land``: every step of the FMU lands on its sample (no dense output:
    what an analysis of the decay far below the tolerance needs, as ``reacharm stability``
    does). For many runs, open one engine (:func:`reacharm.engines.open_engine`) and call its
    ``run``.
    """
    held = {k: v for k, v in (("hold", hold), ("step", step)) if v is not None}
    with open_engine(engine, fmu, plant_fmu, fmi=fmi, land=land) as eng:
        return eng.run(target, _controller(controller), t_end=t_end, dt=dt, parameters=parameters,
                       tolerance=tolerance, run_id=run_id, outputs=outputs, **held)


def save_results(results: Sequence[ScenarioResult] | ScenarioResult, out_dir: Path, *, plots: bool = True,
                 file_format: str | None = None) -> list[Path]:
    """Write in-memory results to ``out_dir/<scenario name>/`` (atomically); returns the directories.
    ``file_format``: the run files' format, ``"npz"`` or ``"csv"`` (None: each scenario's
    ``outputs.file_format``)."""
    from .outputs.results import save

    items = [results] if isinstance(results, ScenarioResult) else list(results)
    return save(items, Path(out_dir), plots=plots, file_format=file_format)


def load_results(results_dir: Path) -> list[ScenarioResult]:
    """The results :func:`save_results` or ``reacharm run`` wrote into ``results_dir``, as the
    :class:`ScenarioResult` objects :func:`run` returns, one per scenario directory (sorted by
    name), with the same typed metrics and check outcomes; each run's samples are read from
    its run file when asked for (``.samples``), a .npz or, written with ``--csv`` or
    before the .npz files, a .csv.gz.
    Raises FileNotFoundError when the directory holds no results."""
    from .outputs.results import load

    return load(Path(results_dir))


def export_ssp(scenario, run_id: str, path: Path, *, fmu_dir: Path | None = None,
               plant_fmu: Path | None = None, controller_fmu: Path | None = None, fmi: int | None = None) -> Path:
    """Write run ``run_id`` of ``scenario`` as a self-contained SSP archive; returns its path.

    ``scenario``: a :class:`Scenario`, a path or a dict. The archive holds the plant and the
    controller FMU (``TaskSpaceController.fmu``), every connection between them, and the run's
    target, gains and plant overrides both as a parameter set bound in the system and as the
    start values of the FMU copies (see :mod:`reacharm.outputs.ssp`). ``fmi``: 2 (default) for
    the FMI 2.0 FMUs in an SSP 1.0 system, 3 for the FMI 3.0 FMUs in an SSP 2.0 system (array
    connectors). Run an SSP 1.0 archive with ``fmpy.ssp.simulate_ssp(path, stop_time=...,
    step_size=...)`` or turn it into one FMU with ``fmucontainer``. Raises ScenarioError (bad
    scenario, unknown run id), FmuError, OSError.
    """
    from .outputs import ssp

    try:
        plant = Path(plant_fmu) if plant_fmu else ensure_fmu("MusculoskeletalArm", build_dir=fmu_dir, fmi=fmi or 2)
        controller = Path(controller_fmu) if controller_fmu else ensure_fmu("TaskSpaceController", build_dir=fmu_dir,
                                                                           fmi=fmi or 2)
    except BuildError as e:
        raise FmuError(f"cannot build the FMUs: {e}") from None
    if not isinstance(scenario, Scenario):
        with ArmModel(plant) as model:
            scenario = load_scenario(scenario, model=model)
    return ssp.export(scenario, run_id, path, plant_fmu=plant, controller_fmu=controller, fmi=fmi)


def calibrate(objective: str = "paper", *, out_dir: Path | None = None, scenarios_dir: Path | None = None,
              engine: str = "fmu", max_evals: int | None = None, fmu_dir: Path | None = None, progress=None,
              fmi: int | None = None):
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
    spec = EngineSpec.resolve(engine, fmu_dir=fmu_dir, fmi=fmi)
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
    result = run.samples if isinstance(run, RunOutcome) else run
    if not isinstance(result, RunResult):
        raise TypeError("expected a RunResult or a RunOutcome of a run that finished (a failed run has no samples)")
    return result


def analyze_stability(run, *, plant_fmu: Path | None = None):
    """The linear stability of a finished run at the equilibrium it comes to rest at.

    ``run`` is a :class:`RunResult` or a :class:`RunOutcome`; ``plant_fmu`` the plant FMU
    (default: the run's plant). Returns a
    :class:`reacharm.analysis.stability.StabilityAnalysis` (``.system`` is the closed loop
    as a ``control.StateSpace``, ``.modes`` its eigen-structure).
    """
    from .analysis import stability

    result = _result_of(run)
    return stability.analyze(result, plant_fmu or _plant_of(result))


def linearize(run, *, at: str = "equilibrium", rest: str = "average", plant_fmu: Path | None = None):
    """The closed loop of a run linearised as a named ``control.StateSpace``.

    ``at="equilibrium"`` refines the run's end to its rest point first (Newton);
    ``at="end"`` linearises at the last logged state as it is. ``rest`` chooses the
    treatment of the kink at vm = 0 (see :mod:`reacharm.analysis.linear`). ``plant_fmu``:
    the arm FMU to linearise (default: the run's plant).
    """
    import numpy as np

    from .analysis import linear, stability
    from .engines.modelexchange import ModelExchange

    result = _result_of(run)
    with ModelExchange(plant_fmu or _plant_of(result), parameters=result.parameters, instance_name="linearize") as me:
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
    """The plant FMU a run used (the fmu engine's FMU is the closed loop: use the default plant of
    its FMI version)."""
    if result.engine == "python" and result.fmu:
        return Path(result.fmu)
    fmi = 2
    if result.fmu and Path(result.fmu).is_file():
        from .engines import fmu_fmi_version

        fmi = fmu_fmi_version(Path(result.fmu))
    return ArmModel.default(fmi).path


def stability(scenarios, *, out_dir: Path | None = None, plant_fmu: Path | None = None, engine: str | None = None,
              t_end: float | None = None, jobs: int | None = None, fmu_dir: Path | None = None, finished=None,
              fmi: int | None = None):
    """Simulate every run of the scenarios and analyse its stability where it ran (``reacharm stability``).

    ``scenarios``: a :class:`Scenario`, a path, a dict, or a list of them. Returns one
    :class:`~reacharm.experiments.stability_runs.StabilityEntry` per run (for a list, one list
    per scenario); a failed run or a missing equilibrium is an entry with its ``status``, not
    an exception. With ``out_dir`` the files of :mod:`reacharm.outputs.stability` are written
    to ``out_dir/<scenario name>/``. Each run is simulated over the scenario's ``stability.t_end``
    (its reach's ``t_end`` without one); ``t_end`` simulates every run that long instead (a whole
    number of each scenario's steps). ``plant_fmu`` is the arm FMU to linearise (default: the
    built one); the trajectories come from ``engine``: the fmu engine by default (the
    continuous closed loop, three times faster on the long runs this needs), the python engine
    when ``plant_fmu`` is given. ``jobs``: worker processes (default: one per core).
    ``finished(done, total, label, entry)`` is told about each run as it comes in.
    ``fmi=3``: the FMI 3.0 FMUs, for the trajectories and the linearisation alike.
    Raises ScenarioError, FmuError, and ValueError for a ``t_end`` or ``engine`` that cannot be used.
    """
    from .experiments import stability_runs

    many = isinstance(scenarios, (list, tuple))
    spec = EngineSpec.resolve("python", plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    with ArmModel(spec.plant_fmu) as model:
        loaded = _loaded(scenarios, model)
        defaults = model.parameter_defaults
    with spec.open() as eng:
        _check_scenarios(loaded, eng, holds=(engine or ("python" if plant_fmu else "fmu")) == "python")
    if t_end is not None:
        for s in loaded:
            steps = round(t_end / s.dt)
            if not t_end > 0 or steps < 1 or abs(steps * s.dt - t_end) > 1e-9 * t_end:
                raise ValueError(f"t_end {t_end:g}: expected a whole number of steps dt = {s.dt:g} s of {s.path}")
    every = stability_runs.stability_entries(loaded, plant_fmu=plant_fmu, engine=engine, t_end=t_end, jobs=jobs,
                                             fmu_dir=fmu_dir, finished=finished, fmi=fmi)
    if out_dir is not None:
        from .outputs.stability import write_outputs

        for scenario, entries in zip(loaded, every):
            write_outputs(Path(out_dir), scenario, entries, fmu=spec.fmu,
                          t_end=stability_runs.horizon(scenario, t_end), defaults=defaults)
    return every if many else every[0]


def report(results_dir: Path, output: Path | None = None, *, self_contained: bool = False):
    """One HTML page of every scenario and study in ``results_dir`` (``reacharm report``): returns
    its path (default ``results_dir/report.html``) and the ``(file, what is wrong)`` of every result
    file that could not be read as complete, which the page lists and marks. Raises
    FileNotFoundError for a directory without readable results."""
    from .outputs.report import write_report

    return write_report(Path(results_dir), output, self_contained=self_contained)


def reproduce(results_dir: Path, *, fmu: Path | None = None) -> Path:
    """The paper figure by figure against the results in ``results_dir`` (``reacharm reproduce``):
    ``results_dir/reproduction.html`` and its figures; returns the page's path. ``fmu``: the
    plant FMU for Figs. 2, 3 and the arm's geometry (default: the built one)."""
    from .outputs.reproduction import write_reproduction

    return write_reproduction(Path(results_dir), fmu=fmu)
