"""Reading the results of the paper's scenarios (and the plant FMU) for the reproduction page."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ...analysis import ellipsoid as ell_analysis
from ..integrity import ellipsoid_file_problem, read_json, run_file_problem, summary_problem
from ..results import ellipsoid_file_of, load_run, run_file_of

__all__ = ["PAPER_SCENARIOS", "Results", "run_id", "figures_named"]

PAPER_SCENARIOS = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range")
"""The scenario files whose results the report reads (``scenarios/<name>.yaml``)."""


# ---------------------------------------------------------------------- reading the results
def _read_ellipsoid(path: Path) -> dict[str, np.ndarray]:
    """An ellipsoid file (.npz, or gzip CSV with the three entries of the symmetric D) as
    arrays: time, x (n, 2) and D (n, 2, 2)."""
    col = load_run(path)
    return {"time": col["time"], "x": col["x"], "D": col["D"]}


def run_id(target: str, ke: float, zeta: float, k: float = 10.0) -> str:
    """The id ``reacharm run`` gives a run of the paper's scenarios (k = 10 throughout)."""
    return f"{target}_k{k:g}_ke{ke:g}_zeta{zeta:g}"


class Results:
    """The paper scenarios' result files in ``directory`` and the plant FMU, read on demand.

    Read defensively: a summary, run, ellipsoid or stability file that is missing, cut short
    or not reacharm's is recorded in :attr:`problems` as ``(path, what is wrong)``, once, and
    the lookup that needed it returns None, as does a lookup of a run or scenario that is not
    in the results (another ``t_end``, other targets, a subset of runs). Only a missing
    directory, or one without any readable paper summary (nothing to reproduce), raises
    FileNotFoundError, naming the files and the command that writes them.
    """

    def __init__(self, directory, fmu=None):
        self.dir = Path(directory)
        if not self.dir.is_dir():
            raise FileNotFoundError(f"{self.dir}: no such results directory")
        self._fmu = fmu
        self._me = None
        self._summaries: dict[str, dict | None] = {}
        self._series: dict[tuple, dict | None] = {}
        self.problems: list[tuple[Path, str]] = []
        summaries = [self.summary(name) for name in PAPER_SCENARIOS]  # every problem known from the start
        if all(s is None for s in summaries):
            missing = [n for n in PAPER_SCENARIOS if (self.dir / n / "summary.json", "missing") in self.problems]
            raise FileNotFoundError(
                f"{self.dir}: no readable results of the paper's scenarios ("
                + "; ".join(f"{p}: {why}" for p, why in self.problems) + ")"
                + (f"; run `reacharm run {' '.join(f'scenarios/{n}.yaml' for n in missing)} --out {self.dir}` first"
                   if missing else ""))

    def _problem(self, path: Path, what: str) -> None:
        if (path, what) not in self.problems:
            self.problems.append((path, what))

    # -- files
    def summary(self, scenario: str) -> dict | None:
        """``<scenario>/summary.json``, or None (missing or damaged: recorded in :attr:`problems`)."""
        if scenario not in self._summaries:
            path = self.dir / scenario / "summary.json"
            doc, problem = read_json(path)
            problem = problem or summary_problem(doc, scenario)
            if problem:
                self._problem(path, problem)
                doc = None
            self._summaries[scenario] = doc
        return self._summaries[scenario]

    def entry(self, scenario: str, rid: str) -> dict | None:
        """The summary entry of a run that completed, or None (no such run, a failed run, no summary)."""
        for r in (self.summary(scenario) or {}).get("runs", []):
            if r["id"] == rid:
                return r if isinstance(r.get("metrics"), dict) else None
        return None

    def metrics(self, scenario: str, rid: str) -> dict | None:
        e = self.entry(scenario, rid)
        return None if e is None else e["metrics"]

    def series(self, scenario: str, rid: str) -> dict[str, np.ndarray] | None:
        """The run file's columns (:func:`~reacharm.outputs.results.load_run`), or None."""
        key = (scenario, rid)
        if key not in self._series:
            e = self.entry(scenario, rid)
            data = None
            if e is not None and run_file_of(e):
                path = self.dir / scenario / run_file_of(e)
                problem = run_file_problem(path, e)
                if problem:
                    self._problem(path, problem)
                else:
                    data = load_run(path)
            self._series[key] = data
        return self._series[key]

    def ellipsoid(self, scenario: str, rid: str) -> dict[str, np.ndarray] | None:
        """The run's damping ellipsoid file with the axes and angles of Section 5 (and the speed),
        or None (no ellipsoid computed, or its file or the run file missing or damaged)."""
        e = self.entry(scenario, rid)
        if e is None or not ellipsoid_file_of(e):
            return None
        path = self.dir / scenario / ellipsoid_file_of(e)
        problem = ellipsoid_file_problem(path)
        s = self.series(scenario, rid)
        if problem:
            self._problem(path, problem)
        if problem or s is None:
            return None
        ell = _read_ellipsoid(path)
        ell["speed"] = np.interp(ell["time"], s["time"], np.linalg.norm(s["v"], axis=1))
        ell.update(ell_analysis.orientation(ell["x"], ell["D"], e["target"]))
        return ell

    def stability(self, scenario: str) -> dict[str, dict] | None:
        """``<scenario>/stability.json`` by run id, or None (not computed, or damaged: recorded)."""
        path = self.dir / scenario / "stability.json"
        if not path.is_file():
            return None
        doc, problem = read_json(path)
        runs = doc.get("runs") if isinstance(doc, dict) else None
        if problem is None and not (isinstance(runs, list) and all(isinstance(r, dict) and "id" in r for r in runs)):
            problem = "not a stability file of `reacharm stability` (expected an object with 'runs', each with an 'id')"
        if problem:
            self._problem(path, problem)
            return None
        return {r["id"]: r for r in runs}

    # -- the FMU
    @property
    def me(self):
        if self._me is None:
            from ...engines.modelexchange import ModelExchange

            fmu = self._fmu
            if fmu is None:
                from ...engines import ArmModel

                fmu = ArmModel.default().path
            params = (self.summary(PAPER_SCENARIOS[0]) or {}).get("parameters") or {}
            self._me = ModelExchange(fmu, parameters=params, instance_name="reproduction")
        return self._me

    def geometry(self, theta) -> dict[str, np.ndarray]:
        """Joint positions (4, 2) and muscle attachment points (9, 2) from the FMU at joint angles ``theta``."""
        me = self.me
        names = ([f"joints[{i},{j}]" for i in range(1, 5) for j in (1, 2)]
                 + [f"{k}[{i},{j}]" for k in ("origin", "insertion") for i in range(1, 10) for j in (1, 2)])
        out = me.outputs(np.concatenate([theta, np.zeros(3)]), np.zeros(len(me.input_names)), names)
        v = np.array([out[n] for n in names])
        return {"joints": v[:8].reshape(4, 2), "origin": v[8:26].reshape(9, 2), "insertion": v[26:].reshape(9, 2)}

    def close(self):
        if self._me is not None:
            self._me.close()
            self._me = None


def figures_named(text: str) -> set[int]:
    """The figure numbers a claim names: "Fig. 6", "Figs. 20-21", "Figs. 24, 26", "Figs. 17-18"."""
    out = set()
    for m in re.finditer(r"Figs?\.\s*(\d+(?:\s*(?:-|,|and)\s*\d+)*)", text):
        for part in re.split(r"\s*(?:,|and)\s*", m.group(1)):
            a, _, b = part.partition("-")
            out.update(range(int(a), int(b or a) + 1))
    return out


# ---------------------------------------------------------------------- what the claims read
def _missing(what: str, e: BaseException | None = None):
    from .verdicts import Missing

    detail = (e.args[0] if isinstance(e, KeyError) and e.args else str(e)) if e is not None else ""
    return Missing(f"{what}: {detail}" if detail else what)


_READ_ERRORS = (KeyError, ValueError, FileNotFoundError, OSError, EOFError)


def _lookup(read, scenario: str, rid: str, file: str, absent: str):
    """``read(scenario, rid)``, or :class:`~.verdicts.Missing` naming what the results lack."""
    try:
        value = read(scenario, rid)
    except _READ_ERRORS as e:
        raise _missing(f"{scenario}/{rid}{file}", e) from None
    if value is None:
        raise _missing(f"{scenario}: {absent} {rid}")
    return value


def metrics(R: Results, scenario: str, rid: str) -> dict:
    """The metrics of run ``rid`` (:class:`~.verdicts.Missing` when the results lack the run)."""
    return _lookup(R.metrics, scenario, rid, "", "no metrics of run")


def entry(R: Results, scenario: str, rid: str) -> dict:
    return _lookup(R.entry, scenario, rid, "", "no run")


def series(R: Results, scenario: str, rid: str) -> dict:
    """The samples of run ``rid`` (Missing when its run file is absent or unreadable)."""
    return _lookup(R.series, scenario, rid, ": run file", "no readable run file of")


def ellipsoid(R: Results, scenario: str, rid: str) -> dict:
    return _lookup(R.ellipsoid, scenario, rid, ": ellipsoid file", "no ellipsoid file of")


def by_id(R: Results, scenario: str) -> dict[str, dict]:
    """Every run's metrics of ``scenario`` by run id (failed runs left out)."""
    try:
        runs = R.summary(scenario)["runs"]
    except (*_READ_ERRORS, TypeError) as e:
        raise _missing(f"{scenario}: summary.json", e) from None
    return {r["id"]: r["metrics"] for r in runs if r.get("metrics") is not None}
