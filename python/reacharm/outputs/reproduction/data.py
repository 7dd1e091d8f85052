"""Reading the results of the paper's scenarios (and the plant FMU) for the reproduction page."""

from __future__ import annotations

import csv
import gzip
import json
import re
from pathlib import Path

import numpy as np

from ...analysis import ellipsoid as ell_analysis
from ..results import load_run

__all__ = ["PAPER_SCENARIOS", "Results", "run_id", "figures_named"]

PAPER_SCENARIOS = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range")
"""The scenario files whose results the report reads (``scenarios/<name>.yaml``)."""


# ---------------------------------------------------------------------- reading the results
def _read_ellipsoid(path: Path) -> dict[str, np.ndarray]:
    """An ellipsoid file (time, x, the three entries of the symmetric D, ...) as arrays, D as (n, 2, 2)."""
    with gzip.open(path, "rt") as f:
        columns = next(csv.reader([f.readline()]))
        data = np.loadtxt(f, delimiter=",", ndmin=2)
    col = {c: data[:, i] for i, c in enumerate(columns)}
    D = np.empty((len(data), 2, 2))
    D[:, 0, 0], D[:, 0, 1], D[:, 1, 1] = col["D[1,1]"], col["D[1,2]"], col["D[2,2]"]
    D[:, 1, 0] = D[:, 0, 1]
    return {"time": col["time"], "x": np.column_stack([col["x[1]"], col["x[2]"]]), "D": D}


def run_id(target: str, ke: float, zeta: float, k: float = 10.0) -> str:
    """The id ``reacharm run`` gives a run of the paper's scenarios (k = 10 throughout)."""
    return f"{target}_k{k:g}_ke{ke:g}_zeta{zeta:g}"


class Results:
    """The paper scenarios' result files in ``directory`` and the plant FMU, read on demand."""

    def __init__(self, directory, fmu=None):
        self.dir = Path(directory)
        if not self.dir.is_dir():
            raise FileNotFoundError(f"{self.dir}: no such results directory")
        self._fmu = fmu
        self._me = None
        self._summaries: dict[str, dict] = {}
        self._series: dict[tuple, dict] = {}
        missing = [n for n in PAPER_SCENARIOS if not (self.dir / n / "summary.json").is_file()]
        if missing:
            raise FileNotFoundError(
                f"{self.dir}: no results of {', '.join(missing)} (expected {self.dir}/<scenario>/summary.json); "
                f"run `reacharm run {' '.join(f'scenarios/{n}.yaml' for n in missing)} --out {self.dir}` first")

    # -- files
    def summary(self, scenario: str) -> dict:
        if scenario not in self._summaries:
            path = self.dir / scenario / "summary.json"
            try:
                self._summaries[scenario] = json.loads(path.read_text())
            except json.JSONDecodeError as e:
                raise ValueError(f"{path}: not valid JSON ({e})") from None
        return self._summaries[scenario]

    def entry(self, scenario: str, rid: str) -> dict:
        for r in self.summary(scenario)["runs"]:
            if r["id"] == rid:
                if r.get("metrics") is None:
                    raise ValueError(f"{self.dir / scenario / 'summary.json'}: run {rid!r} failed: {r.get('error')}")
                return r
        raise KeyError(f"{self.dir / scenario / 'summary.json'}: no run {rid!r} (the paper's scenarios were changed?)")

    def metrics(self, scenario: str, rid: str) -> dict:
        return self.entry(scenario, rid)["metrics"]

    def series(self, scenario: str, rid: str) -> dict[str, np.ndarray]:
        key = (scenario, rid)
        if key not in self._series:
            self._series[key] = load_run(self.dir / scenario / self.entry(scenario, rid)["csv"])
        return self._series[key]

    def ellipsoid(self, scenario: str, rid: str) -> dict[str, np.ndarray]:
        """The run's damping ellipsoid file with the axes and angles of Section 5 (and the speed)."""
        e = self.entry(scenario, rid).get("ellipsoid")
        if not e:
            raise ValueError(f"{self.dir / scenario}: run {rid!r} has no ellipsoid file (outputs.ellipsoids: true)")
        ell = _read_ellipsoid(self.dir / scenario / e["csv"])
        s = self.series(scenario, rid)
        ell["speed"] = np.interp(ell["time"], s["time"], np.linalg.norm(s["v"], axis=1))
        ell.update(ell_analysis.orientation(ell["x"], ell["D"], self.entry(scenario, rid)["target"]))
        return ell

    def stability(self, scenario: str) -> dict[str, dict] | None:
        path = self.dir / scenario / "stability.json"
        if not path.is_file():
            return None
        return {r["id"]: r for r in json.loads(path.read_text())["runs"]}

    def checks(self, number: int) -> list[dict]:
        """Every check and comparison of the paper scenarios whose claim or description names Fig. ``number``."""
        out = []
        for scenario in PAPER_SCENARIOS:
            s = self.summary(scenario)
            for r in s["runs"]:
                for c in r.get("checks", []):
                    if number in figures_named(c.get("claim", "")):
                        out.append({"scenario": scenario, "run": r["id"], "source": c["source"], "text": c["claim"],
                                    "value": c.get("value"), "passed": c["passed"]})
            for c in s.get("comparisons", []):
                if number in figures_named(c.get("description", "")):
                    out.append({"scenario": scenario, "run": f"{c['less_run']} vs {c['than_run']}",
                                "source": c["source"], "text": c["description"],
                                "value": [c["less_value"], c["than_value"]], "passed": c["passed"]})
        return out

    # -- the FMU
    @property
    def me(self):
        if self._me is None:
            from ...engines.modelexchange import ModelExchange

            fmu = self._fmu
            if fmu is None:
                from ...engines import ArmModel

                fmu = ArmModel.default().path
            params = self.summary(PAPER_SCENARIOS[0]).get("parameters") or {}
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


def metrics(R: Results, scenario: str, rid: str) -> dict:
    """The metrics of run ``rid`` (:class:`~.verdicts.Missing` when the results lack the run)."""
    try:
        m = R.metrics(scenario, rid)
    except (KeyError, ValueError, FileNotFoundError, OSError) as e:
        raise _missing(f"{scenario}/{rid}", e) from None
    if m is None:
        raise _missing(f"{scenario}: no metrics of run {rid}")
    return m


def entry(R: Results, scenario: str, rid: str) -> dict:
    try:
        e = R.entry(scenario, rid)
    except (KeyError, ValueError, FileNotFoundError, OSError) as e:
        raise _missing(f"{scenario}/{rid}", e) from None
    if e is None:
        raise _missing(f"{scenario}: no run {rid}")
    return e


def series(R: Results, scenario: str, rid: str) -> dict:
    """The samples of run ``rid`` (Missing when its run file is absent or unreadable)."""
    try:
        s = R.series(scenario, rid)
    except (KeyError, ValueError, FileNotFoundError, OSError, EOFError) as e:
        raise _missing(f"{scenario}/{rid}: run file", e) from None
    if s is None:
        raise _missing(f"{scenario}: no readable run file of {rid}")
    return s


def ellipsoid(R: Results, scenario: str, rid: str) -> dict:
    try:
        e = R.ellipsoid(scenario, rid)
    except (KeyError, ValueError, FileNotFoundError, OSError, EOFError) as e:
        raise _missing(f"{scenario}/{rid}: ellipsoid file", e) from None
    if e is None:
        raise _missing(f"{scenario}: no ellipsoid file of {rid}")
    return e


def by_id(R: Results, scenario: str) -> dict[str, dict]:
    """Every run's metrics of ``scenario`` by run id (failed runs left out)."""
    try:
        runs = R.summary(scenario)["runs"]
    except (KeyError, ValueError, FileNotFoundError, OSError, TypeError) as e:
        raise _missing(f"{scenario}: summary.json", e) from None
    return {r["id"]: r["metrics"] for r in runs if r.get("metrics") is not None}
