"""reacharm: reaching movements of a musculo-skeletal redundant arm (3 links, 9 muscles).

The arm lives in Modelica (``modelica/ReachingArm``) and is exported as an FMI 2.0 FMU;
the task-space controller of the paper (Eq. 14, Eq. 43) drives it from Python. The public
API (see :mod:`reacharm.api`)::

    import reacharm
    scenario = reacharm.load_scenario("scenarios/quick.yaml")   # validated, nothing simulated
    (result,) = reacharm.run(scenario, outputs=["lm"])         # in memory
    run = result.runs[0].result                                # named numpy arrays
    reacharm.save_results([result], "results")                 # files, when you want them
    stab = reacharm.analyze_stability(result.runs[0])          # python-control + dataclasses

Layers (each imports only the ones before it): ``compiler`` (Modelica -> FMU), ``engines``
(simulation), ``controllers``, ``analysis``, ``experiments`` (scenarios, runs, parallel),
``outputs`` (files, figures, report), ``api``, ``cli``.
"""

from ._version import __version__

from .api import (analyze_stability, build_fmus, calibrate, export_ssp, linearize, load_scenario,
                  run, save_results, simulate, study)
from .compiler import BuildError
from .controllers import Controller, TaskSpaceController
from .engines import ArmModel, EngineSpec, FmuError, RunResult, SimulationError, open_engine
from .experiments.runs import RunOutcome
from .experiments.scenario import RunSpec, Scenario, ScenarioError
from .experiments.studies import StudyInterrupted, StudyResult
from .experiments.sweep import Interrupted, ScenarioResult

__all__ = [
    "__version__",
    "load_scenario", "run", "study", "simulate", "save_results", "analyze_stability", "linearize", "build_fmus",
    "export_ssp", "calibrate",
    "open_engine", "EngineSpec", "ArmModel", "RunResult", "RunOutcome", "ScenarioResult", "StudyResult", "Scenario",
    "RunSpec",
    "TaskSpaceController", "Controller",
    "ScenarioError", "FmuError", "SimulationError", "BuildError", "Interrupted",
    "StudyInterrupted",
]
