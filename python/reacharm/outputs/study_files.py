"""The files of a parameter study:

    DIR/<study name>/study.csv     one row per sample (reacharm.experiments.studies), in sample order
    DIR/<study name>/study.json    the problem, the sensitivity indices, the response curves, provenance
    DIR/<study name>/plots/        study_morris.png, study_sobol.png, study_curve_<parameter>.png,
                                   study_region.png (a grid over two parameters)

While a study runs, each sample's row is appended to ``DIR/<study name>/study.partial.csv`` as
soon as the sample completes (in completion order; ``pandas.read_csv`` reads it at any time,
and it is what is left if the process is killed). At the end, and on Ctrl-C with the samples
complete so far, the directory's study files are written in a staging directory and swapped in
at once (:mod:`.atomic`): ``study.csv`` in sample order, ``study.json`` saying whether the study
is complete; the partial file goes. Files of other commands in the directory are kept.

Cells: numbers in the shortest form that reads back to the same float (a seed gives the same
file, byte for byte), True/False, empty for a value a run does not have.
"""

from __future__ import annotations

import csv
import shutil
from datetime import datetime, timezone
from pathlib import Path

from .._version import __version__
from ..experiments.studies import StudyResult, claims_passing
from . import jsonio
from .atomic import clean_stale, write_atomically
from .results import fmu_stamp

__all__ = ["StudyWriter", "write_study", "STUDY_CSV", "STUDY_JSON", "PARTIAL_CSV", "STUDY_OUTPUTS", "NOTES"]

STUDY_CSV = "study.csv"
STUDY_JSON = "study.json"
PARTIAL_CSV = "study.partial.csv"
STUDY_OUTPUTS = (STUDY_CSV, STUDY_JSON, PARTIAL_CSV)
FIGURE_PREFIX = "study_"  # the study's figures in plots/; a scenario run of the same name keeps its others

NOTES = {
    "columns": "sample, the parameters (the study file's units, theta0 in degrees), status (ok or failed: "
               "reasons), passed (every check and comparison of the sample), then <run id>.<metric>[.<key>] for "
               "every metric of every run (nested entries joined with '.'), <run id>.<check source>.passed and "
               ".value for every check, <compare source>.passed over all pairs and <compare source>.<less run>."
               "<than run>.passed / .less_value / .than_value per pair; run ids are those of the scenario as "
               "written; an empty cell is a value the run does not have (not settled within t_end, failed)",
    "responses": "a response is <run id>.<metric>; a settling time not reached within t_end counts as t_end "
                 "(censored_at_t_end says how many samples); a failed run leaves its response without indices",
    "morris": "SALib.analyze.morris: mu, mu_star (mean |elementary effect|, in response units per the whole "
              "range of the parameter, on a log scale per its log10 range), sigma, mu_star_conf (half-width of "
              "the bootstrap confidence interval)",
    "sobol": "SALib.analyze.sobol (Saltelli's scheme, first and total order): S1, ST and their *_conf "
             "half-widths of the bootstrap confidence interval",
    "region": "a grid over two parameters: holds[source][i][j] says whether the check or comparison holds with the "
              "i-th value of x and the j-th of y (null: the sample failed)",
    "curves": "grid and one-at-a-time designs: per parameter, the samples with every other parameter at the "
              "base point (on a grid: the grid point nearest it), each analysed response and each value a "
              "check or comparison bounds, with its limit (a comparison's: factor x the smallest value of the "
              "runs it is compared with)",
}


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, float):
        return repr(value) if value == value else ""
    return str(value)


def _write_csv(path: Path, columns, rows) -> None:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in rows:
            w.writerow([_cell(row.get(c)) for c in columns])


class StudyWriter:
    """Streams a study's rows to ``DIR/<name>/study.partial.csv``, then writes its files (:meth:`finish`).

    The partial file's header is taken from the first sample that ran without a failure (the
    rows of failed samples before it wait in memory): every sample of a scenario has the same
    columns, a failed run leaves its cells empty.
    """

    def __init__(self, out_dir: Path, name: str):
        self.dest = Path(out_dir) / name
        self.dest.mkdir(parents=True, exist_ok=True)
        clean_stale(self.dest.parent)
        self._file = (self.dest / PARTIAL_CSV).open("w", newline="", encoding="utf-8")
        self._csv = csv.writer(self._file)
        self._columns: list[str] | None = None
        self._waiting: list[dict] = []

    def row(self, index: int, row: dict) -> None:
        if self._columns is None:
            self._waiting.append(row)
            if row["status"] != "ok":
                return
            self._columns = list(row)
            self._csv.writerow(self._columns)
            rows, self._waiting = self._waiting, []
        else:
            rows = [row]
        for r in rows:
            self._csv.writerow([_cell(r.get(c)) for c in self._columns])
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def finish(self, result: StudyResult, *, plots: bool = True) -> Path:
        """Write ``study.csv``, ``study.json`` and (``plots``, a complete study) the figures; returns the directory."""
        self.close()
        path = write_study(result, self.dest.parent, plots=plots)
        result.written_to = path
        return path


def write_study(result: StudyResult, out_dir: Path, *, plots: bool = True) -> Path:
    """The files of ``result`` in ``out_dir/<name>/``, swapped in at once; returns the directory."""
    dest = Path(out_dir) / result.name
    old_plots = dest / "plots"

    def fill(tmp: Path) -> None:
        _write_csv(tmp / STUDY_CSV, result.columns, result.rows)
        (tmp / STUDY_JSON).write_text(jsonio.dumps(summary(result), digits=None), encoding="utf-8")
        if old_plots.is_dir():  # the figures of a scenario run of the same name stay
            (tmp / "plots").mkdir()
            for f in old_plots.iterdir():
                if f.is_file() and not f.name.startswith(FIGURE_PREFIX):
                    shutil.copy2(f, tmp / "plots" / f.name)
        if plots and result.complete:
            from . import figures_study

            (tmp / "plots").mkdir(exist_ok=True)
            figures_study.draw(result, tmp / "plots")

    return write_atomically(dest, fill, owned=(*STUDY_OUTPUTS, "plots"))


def summary(result: StudyResult) -> dict:
    """The content of ``study.json``."""
    s = result.scenario
    failed = result.failed
    return {
        "study": result.name,
        "description": s.description,
        "file": str(s.path),
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "reacharm_version": __version__,
        "engine": result.engine,
        **fmu_stamp(result.fmu),
        **result.study.describe(),
        "complete": result.complete,
        "samples_done": len(result.rows),
        "samples_failed": len(failed),
        "samples_passed": sum(1 for r in result.rows if r["passed"]),
        "runs_per_sample": len(s.runs),
        "runs": [spec.run_id for spec in s.runs],
        "checks": [{"source": c.source, "kind": c.kind, "limit": dict(c.limit), "claim": c.claim,
                    "where": c.where.describe()} for c in s.checks],
        "comparisons": [{"source": c.source, "metric": c.metric, "less": c.less.describe(),
                         "than": c.than.describe(), "factor": c.factor, "description": c.description}
                        for c in s.comparisons],
        "claims_passing": claims_passing(result),
        "indices": result.indices,
        "curves": result.curves,
        "region": result.region,
        "csv": STUDY_CSV,
        "columns": len(result.columns),
        "notes": NOTES,
    }
