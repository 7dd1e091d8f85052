"""reacharm: reaching movements of a musculo-skeletal redundant arm (3 links, 9 muscles).

The arm lives in Modelica (``modelica/ReachingArm``) and is exported as an FMI 2.0 FMU;
the task-space controller of the paper (Eq. 14, Eq. 43) drives it from Python. The public
API (see :mod:`reacharm.api`)::

    import reacharm
    scenario = reacharm.load_scenario("scenarios/quick.yaml")   # validated, nothing simulated
    result = reacharm.run(scenario, outputs=["lm"])            # one scenario in, one result out
    run = result["short_k10_ke20_zeta0"].samples               # named numpy arrays
    m = result["short_k10_ke20_zeta0"].metrics                 # typed: m.settling_time_s.y (s)
    reacharm.save_results(result, "results")                   # files, when you want them
    again = reacharm.load_results("results")                   # the same objects, read back
    stab = reacharm.analyze_stability(result.runs[0])          # python-control + dataclasses

Layers, top to bottom; each imports only itself and the layers below it::

    cli            the command line: arguments -> API calls -> printing
    api            the public functions, each delegating to one layer below
    outputs        result files, figures, stability files, report, reproduction, SSP
    experiments    scenarios, their runs, executors, sweeps, metrics, checks
    analysis       linearisation, stability, ellipsoid, Lyapunov, feasibility
    engines        the two simulation engines, FMU sessions, RunResult, errors
    controllers    the task-space controller of Eq. (14)/(43)

and every layer may import the leaves, which import nothing above them: ``compiler``
(Modelica -> FMU), ``resources`` (where sources and FMUs are), ``_version``, ``arm`` (the
arm's sizes) and ``layout`` (names in a results folder). This module re-exports the API;
no module of the package imports it (tests/test_layers.py walks every import).
"""

from ._version import __version__

from .api import (analyze_stability, build_fmus, calibrate, export_ssp, linearize, load_results, load_scenario,
                  load_scenarios, report, reproduce, run, save_results, simulate, stability, study)
from .compiler import BuildError
from .controllers import TaskSpaceController
from .engines import ArmModel, EngineSpec, FmuError, RunResult, SimulationError, open_engine
from .experiments.checks import CheckOutcome, ComparisonOutcome
from .experiments.records import LyapunovSummary, Metrics
from .experiments.runs import RunOutcome
from .experiments.scenario import RunSpec, Scenario, ScenarioError
from .experiments.studies import StudyInterrupted, StudyResult
from .experiments.sweep import Interrupted, ScenarioResult

__all__ = [
    "__version__",
    "load_scenario", "load_scenarios", "run", "study", "simulate", "save_results", "load_results",
    "analyze_stability", "linearize", "stability", "report", "reproduce", "build_fmus", "export_ssp", "calibrate",
    "open_engine", "EngineSpec", "ArmModel", "RunResult", "RunOutcome", "ScenarioResult", "StudyResult", "Scenario",
    "RunSpec", "Metrics", "CheckOutcome", "ComparisonOutcome", "LyapunovSummary",
    "TaskSpaceController",
    "ScenarioError", "FmuError", "SimulationError", "BuildError", "Interrupted",
    "StudyInterrupted",
]
