"""Command line: ``reacharm build-fmu | run | stability | report | reproduce | export-ssp``.

Argument parsing, calls into the public API (:mod:`reacharm.api`) and printing; nothing
else. Exit codes: 0 success (every check passes), 1 a check or a run failed, 2 bad input
(scenario file, FMU, options, an output directory that cannot be written), 130 interrupted
(Ctrl-C), 143 terminated (SIGTERM).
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
from .engines import ENGINES, FmuError
from .experiments.scenario import ScenarioError

__all__ = ["main"]


def _error(text) -> int:
    print(f"error: {text}", file=sys.stderr)
    return 2


class Terminated(KeyboardInterrupt):
    """SIGTERM: stop as on Ctrl-C (workers stopped, complete scenarios kept, staging removed)."""


def _on_sigterm(signum, frame):
    raise Terminated()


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


# ---------------------------------------------------------------------- build-fmu
def _cmd_build(args) -> int:
    models = list(MODELS) if args.model == "all" else [args.model]
    try:
        for model in models:
            paths = api.build_fmus(model, force=args.force, cc=args.cc, fmu_dir=args.build_dir,
                                   modelica_dir=args.modelica_dir)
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


def _cmd_run(args) -> int:
    from .experiments import parallel
    from .experiments.sweep import Interrupted
    from .outputs.progress import Progress
    from .outputs.tables import comparison_lines, run_table

    if args.dask is not None:
        if args.dask != "local" and args.jobs is not None:
            return _error("--jobs sets the workers of --dask local; a cluster at a scheduler address has its own")
        try:
            parallel.require_dask()
        except parallel.DaskError as e:
            return _error(e)
    engine_args = dict(engine=args.engine, fmu=args.fmu, plant_fmu=args.plant_fmu, fmu_dir=args.fmu_dir)
    try:
        scenarios = api.load_scenarios(args.scenarios, **engine_args)
    except (FmuError, ScenarioError) as e:
        return _error(e)
    problem = _writable_dir(args.out)
    if problem:
        return _error(problem)
    progress = Progress()
    try:
        results = api.run(scenarios, **engine_args, jobs=args.jobs, dask=args.dask, ellipsoids=args.ellipsoids,
                          out_dir=args.out, plots=not args.no_plots, progress=progress)
    except (FmuError, ScenarioError, parallel.DaskError) as e:
        return _error(e)
    except OSError as e:  # writing the results (disk full, permissions changed meanwhile)
        return _error(f"cannot write the results into {args.out}: {e}")
    except Interrupted as e:
        kept = ", ".join(r.name for r in e.complete) or "none"
        terminated = isinstance(e.__context__, Terminated)
        text = (f"{'terminated' if terminated else 'interrupted'}: results kept in {args.out} for "
                f"{len(e.complete)} complete scenario(s): {kept}")
        if e.dropped:
            text += f"; not written (incomplete): {', '.join(e.dropped)}"
        print(text, file=sys.stderr)
        return 143 if terminated else 130
    rows = [(r.name, o) for r in results for o in r.runs]
    comparisons = [{"scenario": r.name, **c} for r in results for c in r.comparisons]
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
    failed = sum(1 for _, o in rows if not o.passed) + sum(1 for c in comparisons if not c["passed"])
    ok = all(r.passed for r in results)
    print()
    print(f"{len(rows)} runs, {failed_runs} failed to finish; "
          f"{'all checks pass' if ok else f'{failed} run(s)/comparison(s) failing'}; results in {args.out}")
    return 0 if ok else 1


# ---------------------------------------------------------------------- stability
def _stability_line(done, total, label, entry) -> None:
    state = entry.status if entry.error is None else f"{entry.status}: {entry.error}"
    print(f"[{done}/{total}] {label}: {state}", file=sys.stderr)


def _cmd_stability(args) -> int:
    from .outputs.stability import format_table

    try:
        every = api.stability(list(args.scenarios), out_dir=args.out, plant_fmu=args.fmu, engine=args.engine,
                              t_end=args.t_end, jobs=args.jobs, fmu_dir=args.fmu_dir, finished=_stability_line)
    except (FmuError, ScenarioError, ValueError) as e:
        return _error(e)
    for entries in every:
        name = entries[0].scenario
        print(f"== {name}")
        print(format_table(entries))
        print(f"results in {Path(args.out) / name}")
    return 0 if all(e.stable_on_manifold for entries in every for e in entries) else 1


# ---------------------------------------------------------------------- report
def _cmd_report(args) -> int:
    try:
        path = api.report(args.dir, args.output, self_contained=args.self_contained)
    except (FileNotFoundError, ValueError) as e:
        return _error(e)
    print(path)
    return 0


# ---------------------------------------------------------------------- reproduce
def _cmd_reproduce(args) -> int:
    try:
        path = api.reproduce(args.dir, fmu=args.fmu)
    except (FileNotFoundError, KeyError, ValueError, FmuError) as e:
        return _error(e.args[0] if isinstance(e, KeyError) and e.args else e)
    print(path)
    return 0


# ---------------------------------------------------------------------- export-ssp
def _cmd_export_ssp(args) -> int:
    if args.out.is_dir():
        return _error(f"--out {args.out}: expected the path of the .ssp file to write, got a directory")
    try:
        path = api.export_ssp(args.scenario, args.run, args.out, fmu_dir=args.fmu_dir)
    except (FmuError, ScenarioError, BuildError) as e:
        return _error(e)
    except OSError as e:
        return _error(f"--out {args.out}: cannot write there: {e.strerror or e}")
    print(path)
    return 0


# ---------------------------------------------------------------------- the parser
def _fmu_dir(p) -> None:
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help="where the FMUs are built and found (default: fmu/build of a source checkout, "
                        "else the user cache; or $REACHARM_FMU_DIR)")


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(
        prog="reacharm",
        description="Reaching movements of a musculo-skeletal redundant arm (FMI 2.0 co-simulation).",
    )
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build-fmu", help="build the FMUs from the Modelica source (skips when up to date)")
    p.add_argument("--model", default="all", help=f"model to build: {', '.join(MODELS)} or 'all' (default)")
    p.add_argument("--force", action="store_true", help="rebuild even when nothing changed")
    p.add_argument("--cc", default=None, help="C compiler (default: $CC or gcc)")
    p.add_argument("--modelica-dir", type=Path, default=None,
                   help="Modelica source directory (default: the shipped modelica/)")
    p.add_argument("--build-dir", "--fmu-dir", dest="build_dir", type=Path, default=None,
                   help="output directory (default: fmu/build of a source checkout, else the user cache)")
    p.set_defaults(func=_cmd_build)

    p = sub.add_parser("run", help="run scenario files, write summaries, CSVs and plots")
    p.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO", help="scenario YAML file(s)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--engine", choices=ENGINES, default="python",
                   help="python: the plant FMU under the Python controller block (default, the reference); "
                        "fmu: the closed-loop FMU with the Modelica controller (fast path)")
    p.add_argument("--fmu", type=Path, default=None,
                   help="FMU of the engine (default: MusculoskeletalArm.fmu, or ClosedLoopReach.fmu with "
                        "--engine fmu, in the FMU directory; built if missing)")
    p.add_argument("--plant-fmu", type=Path, default=None,
                   help="with --engine fmu: the plant FMU used for E, V and the ellipsoids "
                        "(default: MusculoskeletalArm.fmu in the FMU directory)")
    _fmu_dir(p)
    ell = p.add_mutually_exclusive_group()
    ell.add_argument("--ellipsoids", dest="ellipsoids", action="store_true", default=None,
                     help="compute and draw the damping ellipsoid along every run (Eq. 41)")
    ell.add_argument("--no-ellipsoids", dest="ellipsoids", action="store_false",
                     help="skip the ellipsoids even where the scenario asks for them")
    p.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                   help="run the runs in N local worker processes (default: one per core; 1: in this "
                        "process); with --dask local, the number of Dask workers")
    p.add_argument("--dask", metavar="SCHEDULER", default=None,
                   help="send the runs to the Dask cluster at SCHEDULER (e.g. tcp://host:8786), or 'local' "
                        "for a LocalCluster on this machine; needs pip install 'reacharm[dask]'")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("stability", help="equilibria, closed-loop eigenvalues and stability on the "
                                         "self-motion manifold of every run of scenario files")
    p.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO", help="scenario YAML file(s)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output directory (default: results)")
    p.add_argument("--t-end", type=float, default=None, dest="t_end",
                   help="simulate every run this long instead of the scenario's t_end (s), e.g. to "
                        "fit the late-time decay of slow runs")
    p.add_argument("--fmu", type=Path, default=None,
                   help="arm FMU to use (default: MusculoskeletalArm.fmu in the FMU directory, built if missing)")
    p.add_argument("-j", "--jobs", type=_jobs, default=None, metavar="N",
                   help="worker processes that run and analyse the runs (default: one per core; 1: this process)")
    p.add_argument("--engine", choices=ENGINES, default=None,
                   help="where the trajectories come from (default: fmu, the closed-loop FMU; python with --fmu)")
    _fmu_dir(p)
    p.set_defaults(func=_cmd_stability)

    p = sub.add_parser("report", help="one HTML page of every scenario in DIR")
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

    p = sub.add_parser("export-ssp", help="one run of a scenario as an SSP 1.0 system: plant FMU, controller "
                                          "FMU, their connections and the run's parameters")
    p.add_argument("scenario", type=Path, metavar="SCENARIO", help="scenario YAML file")
    p.add_argument("--run", required=True, metavar="RUN_ID", help="id of the run to export (as `reacharm run` "
                                                                  "lists them, e.g. middle_k10_ke25_zeta0)")
    p.add_argument("--out", type=Path, required=True, metavar="FILE.ssp", help="the .ssp archive to write")
    _fmu_dir(p)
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
        print(f"reacharm: {'terminated' if isinstance(e, Terminated) else 'interrupted'}", file=sys.stderr)
        return 143 if isinstance(e, Terminated) else 130
    finally:  # a caller in the same process (tests, notebooks) gets its own handlers back
        for signum, handler in previous.items():
            signal.signal(signum, handler)


if __name__ == "__main__":
    sys.exit(main())
