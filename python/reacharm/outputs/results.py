"""The result files of a scenario, written atomically:

    DIR/<scenario name>/summary.json
    DIR/<scenario name>/runs/<run id>.npz            (with E(t), Eq. 19, and V(t), Eq. 29)
    DIR/<scenario name>/runs/<run id>.ellipsoid.npz  (damping ellipsoid, Eq. 41, if computed)
    DIR/<scenario name>/plots/*.png                  (workspace.png for grid targets)

The run files' arrays and formats (.npz by default, gzip CSV on request) are in
:mod:`reacharm.outputs.run_files`; each run's ``summary.json`` entry names its files (``file``;
``csv`` in results written before the .npz files).

:func:`save` writes in-memory :class:`~reacharm.experiments.sweep.ScenarioResult` objects
and :func:`load` reads them back into the same objects (the samples from the run files,
:class:`RunFile`, when asked for);
:class:`ScenarioWriter` is the same as a sink of
:func:`reacharm.experiments.sweep.run_scenarios`, writing each run's files as soon as the
run is in (by the worker itself when it shares this file system), so a long sweep never
holds every sample in memory. Each scenario's directory is filled in a hidden staging
directory and swapped in when all its runs are in; files of other commands in it
(``reacharm stability``) are kept.

A run that fails never costs earlier results: when a scenario has a failed run and
``DIR/<scenario>`` already holds results, those stay as they are and the new attempt, with
its failure report, goes to ``DIR/<scenario>.failed`` instead (replaced by the next failed
attempt, removed by the next complete one).

The notes that define the summary's fields, the writer that makes the files atomically and the
reader that reads them back are read together when a field changes.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from .._version import __version__
from ..analysis import ellipsoid
from ..engines.result import RunResult
from ..experiments.checks import CheckOutcome, ComparisonOutcome
from ..experiments.records import Metrics
from ..experiments.runs import RunOutcome
from ..experiments.scenario import RunSpec, Scenario
from ..experiments.sweep import ScenarioResult
from ..layout import FAILED_SUFFIX, FILE_FORMATS
from . import jsonio
from ..experiments.checks import counts_toward_pass
from .atomic import clean_stale, staging_dir, swap_in, write_bytes
from .run_files import (CSV_COLUMNS, CSV_ELLIPSOID_SUFFIX, CSV_RUN_SUFFIX, ELLIPSOID_ARRAYS, ELLIPSOID_COLUMNS,
                        ELLIPSOID_SUFFIX, RUN_ARRAYS, RUN_SUFFIX, load_run, render_csv, render_ellipsoid, render_run,
                        run_columns, suffixes, write_ellipsoid_csv)

__all__ = ["CSV_COLUMNS", "ELLIPSOID_COLUMNS", "RUN_ARRAYS", "ELLIPSOID_ARRAYS", "NOTES", "TIMING_FIELDS",
           "RUN_OUTPUTS", "RUN_SUFFIX", "ELLIPSOID_SUFFIX", "CSV_RUN_SUFFIX", "CSV_ELLIPSOID_SUFFIX", "FILE_FORMATS",
           "suffixes", "render_run", "render_ellipsoid", "render_csv", "run_columns", "write_ellipsoid_csv",
           "load_run", "run_file_of", "ellipsoid_file_of", "provenance", "fmu_stamp", "run_entry", "summary", "ScenarioWriter",
           "WriteRunFiles", "save", "RunFile", "load"]

NOTES = {
    "settling_time_s": "last exit of the coordinate from the band max(2 % of its own displacement "
                       "|x_d - x(0)|, 1 mm) around the target; null: not settled within t_end (still "
                       "outside at the last sample, or entering only there)",
    "speed_settling_time_s": "last time |v| exceeds 2 % of its peak (the same last-exit rule); null: not settled",
    "speed_peaks": "local maxima of |v| with a prominence of at least 5 % of the peak speed",
    "overshoot_m": "largest travel past the target along the unit vector from the start to the target",
    "max_path_deviation_m": "largest perpendicular distance of the end point from the straight line "
                            "start-target, on either side (path_deviation_m gives each side: left is "
                            "counter-clockwise from the reach direction)",
    "final_wrist_angle_deg": "wrist angle theta3 at the last sample",
    "max_force_N": "largest muscle force F_i over all muscles and samples",
    "energy_monotone": "E = Ekin + k/2 |x - x_d|^2 (Eq. 19) does not increase over any communication "
                       "step where no unclamped abar component is negative at either end; increases "
                       "up to 1e-6 E(0) are tolerated as numerical noise",
    "abar": "saturated input max(0, abar) at the sample; the python engine ramps it to the next controller "
            "output (first-order hold, simulation.hold), the fmu engine's controller is continuous",
    "E": "Eq. (19), in the run file",
    "V": "Eq. (29), V = E + beta k dx' J H theta_dot, in the run file; beta in each run's lyapunov entry",
    "run_files": "runs/<id>.npz: numpy archive (numpy.load), one array per signal by its FMU name, time in "
                 "float64, the others in float32 (7 significant digits; the integration tolerance is 1e-6 "
                 "relative); written with --csv (outputs.file_format: csv), runs/<id>.csv.gz: gzip-compressed "
                 "CSV, time to 1e-9 s, other values to 6 significant digits; 'file' in each run names its file",
    "ellipsoid": "dynamic damping ellipsoid D = (J')^+ W P (A C + C0) W' J^+ (Eq. 41 without its "
                 "leading minus); axes in N s/m, angle of the major axis from +x; in metrics: while the "
                 "end point moves (|v| >= 10 % of its peak), the medians of the minor axis' angle to the "
                 "line to the target, of the major axis' angle to the line to the shoulder and of the "
                 "axis ratio, and the major semi-axis at the start, at peak speed and at the end",
    "timing_fields": "fields that record when or how fast the runs went, not what they gave; every other "
                     "field is the same however the runs were spread over workers (--jobs, --dask)",
}
# summary.json fields that depend on the clock or the machine, not on the model ("runs[]." per run)
TIMING_FIELDS = ("created", "runs[].wall_time_s")

# what `reacharm run` writes into DIR/<scenario name>; anything else there belongs to other commands
RUN_OUTPUTS = ("summary.json", "runs", "plots")


def fmu_stamp(fmu, key: str = "fmu") -> dict:
    """Which FMU file a result came from: ``{key: path, key_sha256: its content hash,
    key_fmi_version: "2.0" or "3.0"}`` (hash and version None for a file no longer there)."""
    if not fmu:
        return {key: None}
    digest = version = None
    try:
        from ..compiler import file_hash
        from ..engines.session import read_description

        digest = file_hash(Path(fmu))
        version = str(read_description(Path(fmu)).fmiVersion)
    except Exception:  # a path recorded elsewhere (a Dask worker's copy), or removed since
        pass
    return {key: str(fmu), f"{key}_sha256": digest, f"{key}_fmi_version": version}


def provenance(scenario, fmu, plant_fmu=None) -> dict:
    """Header of every result file of a scenario: what was run, from which file, with which FMU
    (its path, SHA-256 and FMI version; and the plant FMU of the monitors when it is another file)."""
    doc = {
        "scenario": scenario.name,
        "description": scenario.description,
        "file": str(scenario.path),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "reacharm_version": __version__,
        **fmu_stamp(fmu),
    }
    if plant_fmu and str(plant_fmu) != str(fmu):
        doc.update(fmu_stamp(plant_fmu, "plant_fmu"))
    return doc


def run_file_of(entry: dict) -> str | None:
    """The run file a run's ``summary.json`` entry names (relative to the scenario's directory):
    ``file``, or ``csv`` in results written before the .npz files; None for a failed run."""
    name = entry.get("file", entry.get("csv")) if isinstance(entry, dict) else None
    return name if isinstance(name, str) else None


def ellipsoid_file_of(entry: dict) -> str | None:
    """The ellipsoid file a run's ``summary.json`` entry names (as :func:`run_file_of`), or None."""
    ell = entry.get("ellipsoid") if isinstance(entry, dict) else None
    return run_file_of(ell) if isinstance(ell, dict) else None


def run_entry(o, file_format: str = "npz") -> dict:
    """The entry of one run (a RunOutcome) in ``summary.json``; ``file`` names its run file
    (in ``file_format``), ``ellipsoid.file`` its ellipsoid file."""
    run_suffix, ellipsoid_suffix = suffixes(file_format)
    entry = o.spec.describe()
    entry["status"] = "ok" if o.error is None else "failed"
    entry["error"] = o.error
    entry["wall_time_s"] = o.wall_time_s
    entry["metrics"] = o.metrics
    entry["checks"] = [c.to_dict() for c in o.checks]
    entry["passed"] = o.passed
    entry["file"] = f"runs/{o.spec.run_id}{run_suffix}" if o.error is None else None
    entry["lyapunov"] = o.monitors["summary"] if o.monitors else None
    entry["ellipsoid"] = ({"file": f"runs/{o.spec.run_id}{ellipsoid_suffix}", **ellipsoid.summary(o.ellipsoid)}
                          if o.ellipsoid else None)
    return jsonio.jsonable(entry)


def summary(scenario, entries: Sequence[dict], comparisons: Sequence[ComparisonOutcome], fmu, engine: str = "",
            plant_fmu=None) -> dict:
    return jsonio.jsonable({
        **provenance(scenario, fmu, plant_fmu),
        "engine": engine,
        "timing_fields": list(TIMING_FIELDS),
        "parameters": scenario.parameters,
        "targets": {k: list(v) for k, v in scenario.targets.items()},
        "notes": NOTES,
        "runs": list(entries),
        "comparisons": list(comparisons),
        "passed": all(e["passed"] for e in entries) and all(c.passed for c in comparisons if counts_toward_pass(c)),
    })


# ---------------------------------------------------------------------- writing
def _draws_runs(scenario, plots: bool) -> bool:
    """Whether the figures of ``scenario`` draw every run's samples (a grid gets a heat map instead)."""
    return plots and scenario.grid is None


SWEEP_SIGNALS = ("x", "v")
"""What the sweep figures draw of each run: all a worker sends back of the samples."""


@dataclass(frozen=True)
class WriteRunFiles:
    """A task's finisher (:attr:`reacharm.experiments.runs.Task.finish`): the run's files where it ran.

    The run's file (in ``file_format``) and, with ``figures``, its own figures (stick
    figure, muscle forces) are made by the worker: written into ``directory`` and ``plots``
    (a worker on this file system), or sent back as bytes in ``outcome.files`` (a remote
    one). Of the samples only :data:`SWEEP_SIGNALS` travel back, and only when
    ``keep_samples`` (the scenario's sweep figures draw them). ``only``: the run ids that get
    figures (the scenario's ``plots.runs``).
    """

    directory: str | None
    keep_samples: bool
    plots: str | None = None
    figures: bool = False
    only: frozenset[str] | None = None
    file_format: str = "npz"

    def __call__(self, o):
        if o.result is None:
            return o if self.keep_samples else o.without_samples(keep_files=True)
        files = {}
        data = render_run(o.result, o.monitors, o.outputs, self.file_format)
        try:  # a failed write is the command's failure, not the run's: it travels back to the writer
            if self.directory is not None:
                write_bytes(Path(self.directory) / f"{o.spec.run_id}{suffixes(self.file_format)[0]}", data)
                files["run_written"] = True
            else:
                files["run"] = data
            if self.figures and (self.only is None or o.spec.run_id in self.only):
                from .figures import draw_run

                if self.plots is not None:
                    draw_run(o, Path(self.plots))
                    files["figures_drawn"] = True
                else:
                    with tempfile.TemporaryDirectory() as tmp:
                        files["figures"] = {p.name: p.read_bytes() for p in draw_run(o, Path(tmp))}
        except OSError as e:
            files = {"write_error": (e.errno, e.strerror, e.filename)}
        o = replace(o, files=files)
        if not self.keep_samples:
            return o.without_samples(keep_files=True)
        light = replace(o.result, signals={k: o.result.signals[k] for k in SWEEP_SIGNALS})
        return replace(o, result=light, monitors={"summary": o.monitors["summary"]} if o.monitors else None)


def _draw_shared(result, outdir: Path, per_run: bool, helpers) -> None:
    """A scenario's figures, dealt round-robin (most expensive first) between this process
    and the idle worker processes of ``helpers``, if any; back when every one is written."""
    from .figures import draw, figure_jobs

    jobs = figure_jobs(result, outdir, per_run=per_run)
    n = helpers.idle_workers() if helpers is not None and len(jobs) > 1 else 0
    elsewhere = [helpers.submit(draw, job) for i, job in enumerate(jobs) if i % (n + 1)] if n else []
    for job in jobs[::n + 1]:
        draw(job)
    for future in elsewhere:
        future.result()


class ScenarioWriter:
    """Sink of :func:`~reacharm.experiments.sweep.run_scenarios`: each scenario's files, atomically.

    ``shares_files``: the workers write the run files into the staging directories
    themselves. ``figures`` draws a complete scenario's figures into a directory (default:
    :func:`reacharm.outputs.figures.draw_scenario`). ``file_format``: the run and ellipsoid
    files' format, "npz" or "csv" (:data:`FILE_FORMATS`); None: each scenario's
    ``outputs.file_format``.
    """

    def __init__(self, out_dir: Path, scenarios: Sequence, *, plots: bool = True, shares_files: bool = False,
                 figures=None, helpers=None, file_format: str | None = None):
        if file_format is not None:
            suffixes(file_format)
        self.file_format = file_format
        self.out_dir = Path(out_dir)
        self.scenarios = list(scenarios)
        self.plots = plots
        self.shares_files = shares_files
        self.figures = figures
        self.helpers = helpers  # idle worker processes that draw a share of the figures (LocalPool)
        self._staging: dict[int, Path] = {}
        self._entries: dict[int, dict[str, dict]] = {}  # scenario -> run id -> summary entry
        self.written: list[Path] = []
        self.failed_attempts: dict[str, tuple[Path, Path]] = {}  # name -> (kept results, this attempt)
        self._drawn: set[tuple[int, str]] = set()  # runs whose own figures a worker drew
        clean_stale(self.out_dir)  # staging directories of writers that were killed

    def _runs_dir(self, index: int) -> Path:
        if index not in self._staging:
            tmp = staging_dir(self.out_dir / self.scenarios[index].name)
            (tmp / "runs").mkdir()
            self._staging[index] = tmp
        return self._staging[index] / "runs"

    def format_of(self, index: int) -> str:
        """The run files' format of scenario ``index``: the writer's, else the scenario's."""
        return self.file_format or getattr(self.scenarios[index], "file_format", "npz")

    def draws_stick_figures(self, index: int) -> bool:
        """Whether the runs of scenario ``index`` must log the arm's geometry for the figures."""
        return _draws_runs(self.scenarios[index], self.plots)

    def finisher(self, index: int):
        scenario = self.scenarios[index]
        draws = _draws_runs(scenario, self.plots)
        only = frozenset(s.run_id for s in scenario.runs if scenario.plotted("runs", s))
        fmt = self.format_of(index)
        if self.shares_files:
            runs = self._runs_dir(index)
            return WriteRunFiles(str(runs), draws, str(runs.parent / "plots"), draws, only, fmt)
        return WriteRunFiles(None, draws, None, draws, only, fmt)

    def add(self, index: int, task, o):
        """Write one run's files; returns the outcome without the samples the figures do not need."""
        runs = self._runs_dir(index)
        if (o.files or {}).get("write_error"):  # the worker could not write the run's files
            raise OSError(*o.files["write_error"])
        fmt = self.format_of(index)
        run_suffix, ellipsoid_suffix = suffixes(fmt)
        if o.error is None and not (o.files or {}).get("run_written"):
            data = (o.files or {}).get("run")
            write_bytes(runs / f"{o.spec.run_id}{run_suffix}",
                        data if data is not None else render_run(o.result, o.monitors, o.outputs, fmt))
        if o.ellipsoid is not None:
            write_bytes(runs / f"{o.spec.run_id}{ellipsoid_suffix}", render_ellipsoid(o.ellipsoid, fmt))
        for name, png in (o.files or {}).get("figures", {}).items():  # drawn by a remote worker
            (runs.parent / "plots").mkdir(exist_ok=True)
            write_bytes(runs.parent / "plots" / name, png)
        if (o.files or {}).get("figures_drawn") or (o.files or {}).get("figures"):
            self._drawn.add((index, o.spec.run_id))
        # the entry now: it summarises arrays (the ellipsoid) that are dropped below
        self._entries.setdefault(index, {})[o.spec.run_id] = run_entry(o, fmt)
        return replace(o, files=None) if _draws_runs(self.scenarios[index], self.plots) else o.without_samples()

    def commit(self, index: int, result) -> None:
        """Summary and plots into the staging directory, then swap it in."""
        self._runs_dir(index)
        tmp = self._staging.pop(index)
        try:
            if self.plots:
                drawn = all((index, o.spec.run_id) in self._drawn for o in result.runs
                            if o.error is None and result.scenario.plotted("runs", o.spec))
                if self.figures is not None:
                    self.figures(result, tmp / "plots", per_run=not drawn)
                else:
                    _draw_shared(result, tmp / "plots", not drawn, self.helpers)
            known = self._entries.pop(index, {})
            entries = [known.get(o.spec.run_id) or run_entry(o, self.format_of(index)) for o in result.runs]
            for part in (tmp / "runs").glob(".*"):  # the temporary file of a worker killed mid-write
                part.unlink()
            text = jsonio.dumps(summary(result.scenario, entries, result.comparisons, result.fmu, result.engine,
                                        result.plant_fmu), plain=True)  # summary() made it plain JSON
            (tmp / "summary.json").write_text(text)
            name = result.scenario.name
            dest, attempt = self.out_dir / name, self.out_dir / (name + FAILED_SUFFIX)
            if result.failed_runs and (dest / "summary.json").is_file():
                swap_in(tmp, attempt)  # the previous results stay; this attempt goes beside them
                self.failed_attempts[name] = (dest, attempt)
                result.kept_previous = dest
                dest = attempt
            else:
                swap_in(tmp, dest, RUN_OUTPUTS)
                if not result.failed_runs and attempt.is_dir():
                    shutil.rmtree(attempt, ignore_errors=True)  # superseded by a complete result
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        self.written.append(dest)
        result.written_to = dest
        # what the caller keeps: no samples once written, read back from the run files when asked for
        files = {e["id"]: run_file_of(e) for e in entries}
        result.runs[:] = [replace(o.without_samples(), reload=RunFile.of(dest, o.spec, result.engine, result.fmu,
                                                                         files.get(o.spec.run_id))
                                  if o.error is None else None) for o in result.runs]

    def discard(self) -> None:
        for tmp in self._staging.values():
            shutil.rmtree(tmp, ignore_errors=True)
        self._staging.clear()


def save(results: Sequence, out_dir: Path, *, plots: bool = True, file_format: str | None = None) -> list[Path]:
    """Write in-memory scenario results (:class:`~reacharm.experiments.sweep.ScenarioResult`)
    into ``out_dir``, one directory per scenario, each swapped in atomically; returns them.

    The results keep their samples (the files are written from copies). ``file_format``: the
    run files' format, "npz" or "csv"; None: each scenario's ``outputs.file_format``.
    """
    out = []
    for result in results:
        writer = ScenarioWriter(out_dir, [result.scenario], plots=plots, file_format=file_format)
        try:
            runs = [writer.add(0, None, o) for o in result.runs]
            copy = replace(result, runs=runs)
            writer.commit(0, copy)
        finally:
            writer.discard()
        out.extend(writer.written)
    return out


# ---------------------------------------------------------------------- reading back
@dataclass(frozen=True)
class RunFile:
    """A run's samples read back from its run file as a :class:`~reacharm.engines.RunResult`
    (what :attr:`RunOutcome.samples <reacharm.experiments.runs.RunOutcome.samples>` calls once
    the samples were dropped).

    The signals are the file's (x, v, theta, omega, abar, F, E, V and the outputs the run
    logged besides, to the file's precision: float32 in a .npz, 6 significant digits in a
    CSV); ``saturated`` is where some ``abar`` is 0, which the saturation max(0, abar) writes
    exactly.
    """

    path: str
    spec: RunSpec
    engine: str = ""
    fmu: str | None = None

    @classmethod
    def of(cls, scenario_dir: Path, spec: RunSpec, engine: str = "", fmu=None, file: str | None = None) -> "RunFile":
        """The run file ``file`` (relative to ``scenario_dir``, as the run's summary entry names
        it; default: the .npz of ``spec``)."""
        return cls(str(Path(scenario_dir) / (file or f"runs/{spec.run_id}{RUN_SUFFIX}")), spec, engine,
                   str(fmu) if fmu else None)

    def __call__(self) -> RunResult:
        columns = load_run(self.path)
        bases = dict.fromkeys(c.split("[")[0] for c in columns if c != "time")
        signals = {name: columns[name] for name in bases}
        s = self.spec
        return RunResult(run_id=s.run_id, target=np.asarray(s.target, dtype=float), controller=s.controller(),
                         parameters=dict(s.parameters), t_end=s.t_end, dt=s.dt, tolerance=s.tolerance,
                         time=columns["time"], signals=signals, saturated=np.any(signals["abar"] == 0.0, axis=1),
                         target_name=s.target_name, engine=self.engine, fmu=self.fmu or "")


def _spec_of(scenario: str, entry: dict) -> RunSpec:
    """The :class:`RunSpec` a run's ``summary.json`` entry describes (:meth:`RunSpec.describe`)."""
    c, sim = entry["controller"], entry["simulation"]
    return RunSpec(scenario=scenario, run_id=entry["id"], target_name=entry["target_name"],
                   target=tuple(entry["target"]), k=c["k"], ke=tuple(c["ke"]) if isinstance(c["ke"], list) else c["ke"],
                   zeta=c["zeta"], parameters=dict(entry["parameters"]), t_end=sim["t_end"], dt=sim["dt"],
                   tolerance=sim["tolerance"], hold=sim["hold"], step=sim["step"])


def load(out_dir: Path) -> list[ScenarioResult]:
    """The scenario results in ``out_dir`` (what :func:`save` or ``reacharm run`` wrote there), as
    the :class:`~reacharm.experiments.sweep.ScenarioResult` objects :func:`reacharm.run` returns:
    the runs' metrics, checks, Lyapunov summaries and the comparisons from ``summary.json``, the
    samples read from the run files when asked for (:attr:`RunOutcome.samples`). A failed
    attempt kept beside earlier results (``<name>.failed``) is not read, nor the ellipsoid along
    each run (its summary is in the metrics; the file is ``runs/<id>.ellipsoid.npz``). Run files
    of either format are read (.npz, or the .csv.gz of ``--csv`` and of earlier results). The scenarios carry
    their runs and settings; their checks are the outcomes recorded, not the criteria (reload
    the scenario file for those). Raises FileNotFoundError when ``out_dir`` holds no results.
    """
    out_dir = Path(out_dir)
    found = sorted(p for p in out_dir.glob("*/summary.json")
                   if not p.parent.name.startswith(".") and not p.parent.name.endswith(FAILED_SUFFIX))
    if not found:
        raise FileNotFoundError(f"{out_dir}: no results (no <scenario>/summary.json written by reacharm run)")
    results = []
    for path in found:
        try:
            doc = json.loads(path.read_text())
            name = doc["scenario"]
            specs = [_spec_of(name, e) for e in doc["runs"]]
            scenario = Scenario(path=Path(doc["file"]), name=name, description=doc["description"],
                                parameters=dict(doc["parameters"]),
                                targets={k: tuple(v) for k, v in doc["targets"].items()}, runs=specs)
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{path}: not a summary.json of reacharm run ({type(e).__name__}: {e})") from None
        engine, fmu = doc.get("engine", ""), doc["fmu"]
        runs = [RunOutcome(spec, None, e["error"], Metrics.from_dict(e["metrics"]) if e["metrics"] else None,
                           [CheckOutcome.from_dict(c) for c in e["checks"]],
                           {"summary": e["lyapunov"]} if e["lyapunov"] else None, None, e["wall_time_s"],
                           reload=RunFile.of(path.parent, spec, engine, fmu, run_file_of(e))
                           if e["error"] is None else None)
                for spec, e in zip(specs, doc["runs"])]
        results.append(ScenarioResult(scenario, runs, [ComparisonOutcome.from_dict(c) for c in doc["comparisons"]],
                                      engine=engine, fmu=fmu, plant_fmu=doc.get("plant_fmu", fmu),
                                      written_to=path.parent))
    return results
