"""Command line: ``reacharm build-fmu | run | study | stability | report | reproduce | export-ssp``.

Argument parsing, calls into the public API (:mod:`reacharm.api`) and printing; nothing
else. Exit codes (:data:`EXIT_STATUS`, also in ``--help``): 0 success (every check passes),
1 a check or a run failed, or ``report`` found a damaged results file, 2 bad input or a
fault before any result (scenario file, an FMU that is missing, damaged or of the wrong kind,
options, a file that exists, a write that failed: the message names the file), 130
interrupted (Ctrl-C), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import tempfile
import threading
from pathlib import Path

from . import api
from .compiler import MODELS, BuildError
from .engines import ENGINES, FMI_VERSIONS, FmuError
from .experiments.scenario import ScenarioError

__all__ = ["main", "EXIT_STATUS"]

EXIT_STATUS = """exit status: 0 success (every check passes); 1 a check or a run failed, or `report` found a
missing or damaged results file (named on stderr, marked in the page); 2 bad input or a fault,
with a message naming the file: a scenario file or option, an FMU that is missing, damaged or
of the wrong kind (checked before any run), a file that exists (export-ssp without --force), a
write that failed (full disk); 130 interrupted (Ctrl-C); 143 terminated (SIGTERM). Results
already in the output directory stay as they were on every fault."""


def _error(text) -> int:
    print(f"error: {text}", file=sys.stderr)
    return 2


class Terminated(KeyboardInterrupt):
    """SIGTERM: stop as on Ctrl-C (workers stopped, complete scenarios kept, staging removed)."""


def _on_sigterm(signum, frame):
    raise Terminated()


def _terminated(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt is SIGTERM's, also when a layer below caught it and raised
    its own (the sweep's :class:`~reacharm.experiments.sweep.Interrupted`)."""
    while exc is not None:
        if isinstance(exc, Terminated):
            return True
        exc = exc.__cause__ or exc.__context__
    return False


def _install_signal_handlers() -> dict:
    """Ctrl-C and SIGTERM stop the command cleanly, even when SIGINT was ignored at start
    (a background job of a non-interactive shell starts with SIGINT ignored); returns the
    previous handlers."""
    previous = {}
    if threading.current_thread() is threading.main_thread():  # signals can only be set there
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
        previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, _on_sigterm)
    return previous


def _writable_dir(path: Path) -> str | None:
    """Why results cannot be written into ``path`` (None: they can); creates it if missing."""
    if path.exists() and not path.is_dir():
        return f"--out {path}: expected a directory, got a file"
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".reacharm-write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        return f"--out {path}: cannot write there: {e.strerror or e}"
    return None


def _os_error(e: OSError) -> str:
    """``file: reason`` of a failed write (the file it failed on, when the error names one)."""
    from .outputs.atomic import final_path

    return f"{final_path(e.filename)}: {e.strerror}" if e.filename and e.strerror else str(e.strerror or e)


def _check_fmus(engine, fmu, plant_fmu, fmu_dir, plant_option="--plant-fmu", fmi=None) -> None:
    """The engine's FMUs checked against their roles, each binary loaded once where a crash cannot
    take this process down (:func:`reacharm.api.check_fmus`), the messages naming the options."""
    api.check_fmus(engine, fmu, plant_fmu, fmu_dir=fmu_dir, fmi=fmi,
                   options={"fmu": "--fmu", "plant_fmu": plant_option})


# ---------------------------------------------------------------------- build-fmu
def _cmd_build(args) -> int:
    models = list(MODELS) if args.model == "all" else [args.model]
    try:
        for model in models:
            paths = api.build_fmus(model, force=args.force, cc=args.cc, fmu_dir=args.build_dir,
                                   modelica_dir=args.modelica_dir, fmi=args.fmi)
            print(paths[model])
    except BuildError as exc:
        return _error(exc)
    return 0


# ---------------------------------------------------------------------- run
def _jobs(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a number of worker processes >= 1, got {text!r}")
    return n


def _dask_problem(args) -> str | None:
    """Why ``--dask`` (with ``--jobs``) cannot be used as given, or None."""
    from .experiments import parallel

    if args.dask is None:
        return None
    if args.dask != "local" and args.jobs is not None:
        return "--jobs sets the workers of --dask local; a cluster at a scheduler address has its own"
    try:
        parallel.require_dask()
    except parallel.DaskError as e:
        return str(e)
    return None


def _cmd_run(args) -> int:
    from .experiments import parallel
    from .experiments.sweep import Interrupted
    from .outputs.progress import Progress
    from .outputs.tables import comparison_lines, run_table

    problem = _dask_problem(args)
    if problem:
        return _error(problem)
    engine_args = dict(engine=args.engine, fmu=args.fmu, plant_fmu=args.plant_fmu, fmu_dir=args.fmu_dir, fmi=args.fmi)
    try:
        _check_fmus(args.engine, args.fmu, args.plant_fmu, args.fmu_dir, fmi=args.fmi)
        scenarios = api.load_scenarios(args.scenarios, **engine_args)
    except (FmuError, ScenarioError) as e:
        return _error(e)
    problem = _writable_dir(args.out)
    if problem:
        return _error(problem)
    progress = Progress()
    try:
        results = api.run(scenarios, **engine_args, jobs=args.jobs, dask=args.dask, ellipsoids=args.ellipsoids,
                          out_dir=args.out, plots=not args.no_plots, progress=progress, file_format=args.file_format)
    except (FmuError, ScenarioError, parallel.DaskError) as e:
        return _error(e)
    except OSError as e:  # writing the results (disk full, permissions changed meanwhile)
        return _error(f"cannot write the results into {args.out}: {_os_error(e)}")
    except Interrupted as e:
        kept = ", ".join(r.name for r in e.complete) or "none"
        terminated = _terminated(e)
        text = (f"{'terminated' if terminated else 'interrupted'}: results kept in {args.out} for "
                f"{len(e.complete)} complete scenario(s): {kept}")
        if e.dropped:
            text += f"; not written (incomplete): {', '.join(e.dropped)}"
        print(text, file=sys.stderr)
        return 143 if terminated else 130
    rows = [(r.name, o) for r in results for o in r.runs]
    comparisons = [(r.name, c) for r in results for c in r.comparisons]
    print(run_table(rows))
    if comparisons:
        print()
        print(comparison_lines(comparisons))
    notes = [f"note: {r.name}: {n}" for r in results for n in r.scenario.notes]
    notes += [f"note: {r.name}: {len(r.failed_runs)} run(s) failed; the previous results in {r.kept_previous} "
              f"are kept, this attempt and its failure report are in {r.written_to}"
              for r in results if r.kept_previous]
    if notes:
        print()
        print("\n".join(notes))
    failed_runs = sum(1 for _, o in rows if o.error)
    failed = (sum(1 for _, o in rows if not o.passed)
              + sum(1 for _, c in comparisons if not c.passed and not c.flag_only))
    ok = all(r.passed for r in results)
    print()
    print(f"{len(rows)} runs, {failed_runs} failed to finish; "
          f"{'all checks pass' if ok else f'{failed} run(s)/comparison(s) failing'}; results in {args.out}")
    return 0 if ok else 1


# ---------------------------------------------------------------------- study
def _terminated(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt was raised by SIGTERM (anywhere in its chain of contexts)."""
    while exc is not None:
        if isinstance(exc, Terminated):
            return True
        exc = exc.__context__
    return False


def _cmd_study(args) -> int:
    from .experiments import parallel
    from .experiments.studies import StudyInterrupted
    from .outputs.progress import Progress
    from .outputs.tables import study_lines

    problem = _dask_problem(args)
    if problem:
        return _error(problem)
    engine_args = dict(engine=args.engine, fmu=args.fmu, plant_fmu=args.plant_fmu, fmu_dir=args.fmu_dir, fmi=args.fmi)
    try:
        _check_fmus(args.engine, args.fmu, args.plant_fmu, args.fmu_dir, fmi=args.fmi)
        studies = api.load_scenarios(args.studies, **engine_args)
        for s in studies:
            if s.study is None:
                raise ScenarioError(s.path, "study", "", message="expected a study file: a scenario with a "
                                    "`study:` block (design, parameters, ...)")
    except (FmuError, ScenarioError) as e:
        return _error(e)
    problem = _writable_dir(args.out)
    if problem:
        return _error(problem)
    failed = 0
    for scenario in studies:
        try:
            result = api.study(scenario, **engine_args, jobs=args.jobs, dask=args.dask, out_dir=args.out,
                               plots=not args.no_plots, progress=Progress())
        except (FmuError, ScenarioError, parallel.DaskError) as e:
            return _error(e)
        except OSError as e:
            return _error(f"cannot write the study into {args.out}: {e}")
        except StudyInterrupted as e:
            terminated = _terminated(e)
            print(f"{'terminated' if terminated else 'interrupted'}: {scenario.name}: {len(e.result.rows)} of "
                  f"{scenario.study.count} samples complete, kept in {e.result.written_to} (study.json: "
                  f"complete false)", file=sys.stderr)
            return 143 if terminated else 130
        print(study_lines(result))
        print()
        failed += len(result.failed)
    return 1 if failed else 0


# ---------------------------------------------------------------------- stability
def _stability_line(done, total, label, entry) -> None:
    state = entry.status if entry.error is None else f"{entry.status}: {entry.error}"
    print(f"[{done}/{total}] {label}: {state}", file=sys.stderr)


def _cmd_stability(args) -> int:
    from .outputs.stability import format_table

    try:
        _check_fmus("python", args.fmu, None, args.fmu_dir, fmi=args.fmi)
        if (args.engine or ("python" if args.fmu else "fmu")) == "fmu":
            _check_fmus("fmu", None, args.fmu, args.fmu_dir, plant_option="--fmu", fmi=args.fmi)
        every = api.stability(list(args.scenarios), out_dir=args.out, plant_fmu=args.fmu, engine=args.engine,
                              t_end=args.t_end, jobs=args.jobs, fmu_dir=args.fmu_dir, finished=_stability_line,
                              fmi=args.fmi)
    except (FmuError, ScenarioError, ValueError) as e:
        return _error(e)
    except OSError as e:
        return _error(f"cannot write the stability results into {args.out}: {_os_error(e)}")
    for entries in every:
        name = entries[0].scenario
        print(f"== {name}")
        print(format_table(entries))
        print(f"results in {Path(args.out) / name}")
    return 0 if all(e.stable_on_manifold for entries in every for e in entries) else 1


# ---------------------------------------------------------------------- report
def _cmd_report(args) -> int:
    try:
        path, problems = api.report(args.dir, args.output, self_contained=args.self_contained)
    except (FileNotFoundError, ValueError) as e:
        return _error(e)
    except OSError as e:
        return _error(f"cannot write the report: {_os_error(e)}")
    for file, why in problems:
        print(f"warning: {file}: {why} (listed and marked in the page)", file=sys.stderr)
    print(path)
    return 1 if problems else 0


# ---------------------------------------------------------------------- reproduce
def _cmd_reproduce(args) -> int:
    try:
        if args.fmu is not None:
            from .engines.roles import ready_for

            ready_for(args.fmu, "plant", "--fmu")
        path = api.reproduce(args.dir, fmu=args.fmu)
    except (FileNotFoundError, KeyError, ValueError, FmuError) as e:
        return _error(e.args[0] if isinstance(e, KeyError) and e.args else e)
    except OSError as e:
        return _error(f"cannot write the reproduction into {args.dir}: {_os_error(e)}")
    print(path)
    return 0


# ---------------------------------------------------------------------- calibrate
def _cmd_calibrate(args) -> int:
    def progress(n, params, value):
        shown = ", ".join(f"{k} = {v:.4g}" for k, v in params.items())
        print(f"[{n}] {shown}: objective {value:.4g}", file=sys.stderr)

    if args.out.exists() and not args.out.is_dir():
        return _error(f"--out {args.out}: expected a directory, got a file")
    try:
        result = api.calibrate(args.objective, out_dir=args.out, engine=args.engine, max_evals=args.max_evals,
                               fmu_dir=args.fmu_dir, progress=progress, fmi=args.fmi)
    except (FmuError, ScenarioError, ValueError) as e:
        return _error(e)
    except OSError as e:
        return _error(f"--out {args.out}: cannot write there: {e.strerror or e}")
    print(f"objective {result.objective}: {result.value:.4g} (defaults: {result.default_value:.4g}) after "
          f"{result.evaluations} evaluations, {result.seconds:.1f} s")
    for k, v in result.parameters.items():
        print(f"  {k} = {v:.6g}")
    width = max(len(k) for k in result.terms)
    for k in result.terms:
        print(f"  {k:<{width}}  {result.terms[k]:10.4g}  (defaults {result.default_terms.get(k, float('nan')):.4g})")
    print(f"files in {args.out}")
    return 0


# ---------------------------------------------------------------------- export-ssp
def _cmd_export_ssp(args) -> int:
    if args.out.is_dir():
        return _error(f"--out {args.out}: expected the path of the .ssp file to write, got a directory")
    if args.out.exists() and not args.force:
        return _error(f"--out {args.out}: the file exists; give --force to replace it")
    try:
        path = api.export_ssp(args.scenario, args.run, args.out, fmu_dir=args.fmu_dir, fmi=args.fmi)
    except (FmuError, ScenarioError, BuildError) as e:
        return _error(e)
    except OSError as e:
        return _error(f"--out {args.out}: cannot write there: {e.strerror or e}")
    print(path)
    return 0


# ---------------------------------------------------------------------- the parser
def _fmu_dir(p, fmi: str | None = None) -> None:
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="where the FMUs are built and found (default: fmu/build of a source checkout, "
                        "else the user cache; or $REACHARM_FMU_DIR)")
    if fmi is not None:
        p.add_argument("--fmi", type=int, choices=FMI_VERSIONS, default=None,
                       help="FMI version of the FMUs: 2 (default) or 3, the FMUs of `build-fmu --fmi 3` "
                            "(FMU_DIR/fmi3/, built if missing); an FMU given with an option must then be of that "
                            "version. " + fmi)


_FMI_ENGINES = ("Both engines run on FMI 3.0 as on FMI 2.0; the python engine then offers only the "
                "zero-order hold (a scenario needs simulation: {hold: constant}: FMI 3.0 Co-Simulation has no "
                "input derivatives), the fmu engine is unchanged; the monitors use the FMI 3.0 plant.")


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="reacharm",
        description="Reaching movements of a musculo-skeletal redundant arm (FMI 2.0 or 3.0 co-simulation).",
        epilog=EXIT_STATUS,
    )
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build-fmu", help="build the FMUs from the Modelica source (skips when up to date; "
                                         "rebuilds an FMU that no longer matches the hash in its build stamp)")
    p.add_argument("--model", default="all", help=f"model to build: {', '.join(MODELS)} or 'all' (default)")
    p.add_argument("--force", action="store_true", help="rebuild even when nothing changed")
    p.add_argument("--cc", default=None, help="C compiler (default: $CC or gcc)")
    p.add_argument("--modelica-dir", type=Path, default=None,
                   help="Modelica source directory (default: the shipped modelica/)")
    p.add_argument("--build-dir", "--fmu-dir", dest="build_dir", type=Path, default=None,
                   help="output directory (default: fmu/build of a source checkout, else the user cache)")
    p.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="FMI version: 2 (default) or 3 (written to the subdirectory fmi3/ of the output directory)")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("run", help="run scenario files, write summaries, run files and plots")
    p.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO", help="scenario YAML file(s)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--engine", choices=ENGINES, default="python",
                   help="python: the plant FMU under the Python controller block (default, the reference); "
                        "fmu: the closed-loop FMU with the Modelica controller (fast path)")
    p.add_argument("--fmu", type=Path, default=None,
                   help="FMU of the engine (default: MusculoskeletalArm.fmu, or ClosedLoopReach.fmu with "
                        "--engine fmu, in the FMU directory; built if missing). Every FMU is checked before any "
                        "run: its variables against its role, its binary loaded once in a child process")
    p.add_argument("--plant-fmu", type=Path, default=None,
                   help="with --engine fmu: the plant FMU used for E, V and the ellipsoids "
                        "(default: MusculoskeletalArm.fmu in the FMU directory)")
    _fmu_dir(p, _FMI_ENGINES)
    ell = p.add_mutually_exclusive_group()
    ell.add_argument("--ellipsoids", dest="ellipsoids", action="store_true", default=None,
                     help="compute and draw the damping ellipsoid along every run (Eq. 41)")
    ell.add_argument("--no-ellipsoids", dest="ellipsoids", action="store_false",
                     help="skip the ellipsoids even where the scenario asks for them")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", dest="file_format", action="store_const", const="csv", default=None,
                     help="write the run and ellipsoid files as gzip CSV (runs/<id>.csv.gz) instead of numpy "
                          "archives (runs/<id>.npz, the default; the scenario's outputs.file_format otherwise)")
    fmt.add_argument("--npz", dest="file_format", action="store_const", const="npz",
                     help="write them as numpy archives even where the scenario asks for CSV")
    p.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                   help="run the runs in N local worker processes (default: one per core; 1: in this "
                        "process); with --dask local, the number of Dask workers")
    p.add_argument("--dask", metavar="SCHEDULER", default=None,
                   help="send the runs to the Dask cluster at SCHEDULER (e.g. tcp://host:8786), or 'local' "
                        "for a LocalCluster on this machine; needs pip install 'reacharm[dask]'")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("study", help="parameter studies: run a study file's scenario for every sample of its "
                                     "design; DIR/<name>/study.csv, study.json (indices, curves), plots/")
    p.add_argument("studies", nargs="+", type=Path, metavar="FILE", help="study file(s): a scenario with a study: block")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--engine", choices=ENGINES, default="python",
                   help="python: the plant FMU under the Python controller block (default); fmu: the closed-loop FMU")
    p.add_argument("--fmu", type=Path, default=None, help="FMU of the engine (default: built in the FMU directory)")
    p.add_argument("--plant-fmu", type=Path, default=None, help="with --engine fmu: the plant FMU")
    _fmu_dir(p, _FMI_ENGINES)
    p.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                   help="run the runs in N local worker processes (default: one per core; 1: in this process); "
                        "with --dask local, the number of Dask workers")
    p.add_argument("--dask", metavar="SCHEDULER", default=None,
                   help="send the runs to the Dask cluster at SCHEDULER, or 'local' for a LocalCluster")
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser("stability", help="equilibria, closed-loop eigenvalues and stability on the "
                                         "self-motion manifold of every run of scenario files")
    p.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO", help="scenario YAML file(s)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--t-end", type=float, default=None, dest="t_end",
                   help="simulate every run this long (s) instead of the scenario's stability.t_end "
                        "(default: that, else its simulation.t_end), e.g. to fit the late-time decay of slow runs")
    p.add_argument("--fmu", type=Path, default=None,
                   help="arm FMU to use (default: MusculoskeletalArm.fmu in the FMU directory, built if missing)")
    p.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                   help="worker processes that run and analyse the runs (default: one per core; 1: this process)")
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help="where the trajectories come from (default: fmu, the closed-loop FMU; python with --fmu)")
    _fmu_dir(p, "The trajectories and the linearisation both use the FMI 3.0 FMUs.")
    p.set_defaults(func=_cmd_stability)

    p = sub.add_parser("report", help="one HTML page of every scenario in DIR",
                       epilog="A summary, run or ellipsoid file that is missing, cut short or not reacharm's is "
                              "named on stderr and listed and marked in the page; the exit status is then 1.")
    p.add_argument("dir", type=Path, metavar="DIR", help="results directory written by `reacharm run`")
    p.add_argument("--output", type=Path, default=None, help="HTML file (default: DIR/report.html)")
    p.add_argument("--self-contained", action="store_true",
                   help="embed the figures in the page (to mail or archive it alone) instead of linking them")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser("reproduce", help="the paper figure by figure against the results in DIR: "
                                         "DIR/reproduction.html with its figures in DIR/reproduction/")
    p.add_argument("dir", type=Path, metavar="DIR",
                   help="results directory of `reacharm run` (and `reacharm stability`) of the paper's scenarios")
    p.add_argument("--fmu", type=Path, default=None,
                   help="plant FMU for Figs. 2, 3 and the arm's geometry (default: MusculoskeletalArm.fmu, built "
                        "if missing)")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("calibrate", help="search the parameters the paper leaves open (start posture, rest-length "
                                         "scale, settling band) that best reproduce its stated numbers, or the "
                                         "ke vector of the most human-like reach; writes calibrated scenario files")
    p.add_argument("--objective", choices=("paper", "humanlike"), default="paper",
                   help="paper: Figs. 6, 8, 9, 13-15, 17, 18 as stated (default); humanlike: the ke vector whose "
                        "middle-range reach is closest to minimum jerk")
    p.add_argument("--out", type=Path, default=Path("scenarios") / "calibrated",
                   help="directory of the calibrated scenario files and calibration.json (default: "
                        "scenarios/calibrated; files there are replaced)")
    p.add_argument("--max-evals", type=_jobs, default=None, metavar="N",
                   help="evaluations of the objective (default: 60 for paper, 200 for humanlike)")
    p.add_argument("--engine", choices=ENGINES, default="fmu", help="engine of the runs (default: fmu)")
    _fmu_dir(p, _FMI_ENGINES)
    p.set_defaults(func=_cmd_calibrate)

    p = sub.add_parser("export-ssp", help="one run of a scenario as an SSP system: plant FMU, controller "
                                          "FMU, their connections and the run's parameters (SSP 1.0 of the "
                                          "FMI 2.0 FMUs, or SSP 2.0 of the FMI 3.0 FMUs with --fmi 3)")
    p.add_argument("scenario", type=Path, metavar="SCENARIO", help="scenario YAML file")
    p.add_argument("--run", required=True, metavar="RUN_ID", help="id of the run to export (as `reacharm run` "
                                                                  "lists them, e.g. middle_k10_ke25_zeta0)")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.ssp",
                   help="the .ssp archive to write (an existing file is refused unless --force)")
    p.add_argument("--force", action="store_true", help="replace FILE.ssp if it exists (atomically: "
                                                        "the old file stays if the export fails)")
    _fmu_dir(p, "With 3 the archive is an SSP 2.0 system of the FMI 3.0 FMUs, with array connectors.")
    p.set_defaults(func=_cmd_export_ssp)
    return top


def main(argv: list[str] | None = None) -> int:
    top = parser()
    args, extra = top.parse_known_args(argv)
    if extra:  # the sub-command's own usage, not the top level's
        sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
        sub.choices[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    previous = _install_signal_handlers()
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt as e:
        print(f"reacharm: {'terminated' if _terminated(e) else 'interrupted'}", file=sys.stderr)
        return 143 if _terminated(e) else 130
    finally:  # a caller in the same process (tests, notebooks) gets its own handlers back
        for signum, handler in previous.items():
            signal.signal(signum, handler)


if __name__ == "__main__":
    sys.exit(main())
