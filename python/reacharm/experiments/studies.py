"""Parameter studies: a scenario run once per sample of a design, one table row per sample.

Each sample is the study file's scenario with the sample's values substituted (FMU
parameters, gains, metric settings: :mod:`.design`); every run of the scenario runs for every
sample, and the scenario's checks and comparisons are evaluated per sample on the runs of the
scenario as written (a varied gain does not change which checks apply). Every run of every
sample goes to the executor as one task list (:func:`plan`, :func:`run_study`); samples that
differ only in metric settings share their runs (the metrics are computed once per setting
where the run ran). Each run's samples are dropped where it ran, so a study holds only rows.

A row (:func:`sample_row`) holds, by column:

    sample                          the sample's index in the design
    <parameter>                     its value, in the study file's units (theta0 in degrees)
    status                          ok, or failed: the reasons of the runs that failed
    passed                          every check and comparison of the sample passes
    <run id>.<metric>[.<key>]       every metric of every run; nested entries joined with '.'
                                    (short_k10_ke20_zeta0.settling_time_s.x); text fields are left out
    <run id>.<check source>.passed  each check of each run it applies to, and .value: the checked value
    <compare source>.passed         each comparison over all its pairs, and per pair
    <compare source>.<less run>.<than run>.passed | .less_value | .than_value

The run ids are those of the scenario as written, whatever a sample's gains. Empty cells are
values the run does not have ("not settled within t_end", a failed run). A failed run makes
its sample's status ``failed: ...``; it never stops the study.

The analysis (:func:`analyse`) computes Morris (mu, mu*, sigma, mu* confidence) and Sobol'
(S1, ST with confidence intervals) indices with SALib's analysers for each response of the
``analyse`` list, and for grid and one-at-a-time designs the response curves
(:func:`curves`): each parameter varied through the base point, every analysed response and
every value a check or a comparison bounds, with its limit, and the intervals of the parameter
in which each check and comparison holds (``claims``); for a grid over two parameters, where
each claim holds on the grid (:func:`region`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import metrics
from .checks import Check, counts_toward_pass
from .design import CENSORED_METRICS, Design, Study, points
from .runs import RunOutcome, Task
from .scenario import RunSpec, Scenario

__all__ = ["StudyResult", "StudyInterrupted", "StudyPlan", "plan", "run_study", "sample_runs", "sample_row", "analyse",
           "curves", "region", "claims_passing", "claim_holds", "CONFIDENCE", "RESAMPLES"]

CONFIDENCE = 0.95  # confidence level of the indices' intervals (SALib's bootstrap)
RESAMPLES = 100  # bootstrap resamples of the confidence intervals


# ---------------------------------------------------------------------- the result
@dataclass
class StudyResult:
    """A study's rows in sample order, its columns, sensitivity indices and response curves."""

    scenario: Scenario
    design: Design
    rows: list[dict]
    columns: list[str]
    indices: dict = field(default_factory=dict)  # response -> {"method", "parameters": {name: {...}}} or why not
    curves: list[dict] = field(default_factory=list)
    region: dict | None = None  # a grid over two parameters: where each claim holds (:func:`region`)
    complete: bool = True
    engine: str = "python"
    fmu: str | None = None
    written_to: object = None

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def study(self) -> Study:
        return self.scenario.study

    @property
    def failed(self) -> list[dict]:
        return [row for row in self.rows if row["status"] != "ok"]

    def to_pandas(self):
        """The rows as a ``pandas.DataFrame``, one row per sample, columns in :attr:`columns` order."""
        import pandas as pd

        return pd.DataFrame(self.rows, columns=self.columns)

    @property
    def table(self):
        return self.to_pandas()


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM) during a study: ``result`` holds the samples complete so far."""

    def __init__(self, result: StudyResult):
        super().__init__()
        self.result = result


# ---------------------------------------------------------------------- samples and their runs
def sample_runs(scenario: Scenario, design: Design) -> list[list[RunSpec]]:
    """The runs of each sample: the scenario's runs with the sample's FMU parameters and gains."""
    study = scenario.study
    out = []
    for i, values in enumerate(design.values):
        fmu = {p.name: float(v) * p.to_model for p, v in zip(study.parameters, values) if p.kind == "fmu"}
        gains = {p.name: float(v) for p, v in zip(study.parameters, values) if p.kind == "gain"}
        out.append([dataclasses.replace(spec, scenario=f"{scenario.name}[{i}]",
                                        parameters={**spec.parameters, **fmu}, **gains) for spec in scenario.runs])
    return out


def _key(spec: RunSpec) -> tuple:
    """What a run simulates: samples that differ only in metric settings share their runs."""
    return tuple(getattr(spec, f.name) for f in dataclasses.fields(spec) if f.name not in ("scenario", "parameters")
                 ) + (tuple(sorted(spec.parameters.items())),)


@dataclass(frozen=True)
class _Finish:
    """Where a run ran: its metrics and the checks of the scenario as written, for each settling
    fraction of the samples that share the run (None: the default, the metrics the run has), in
    ``files["study"]``; then the samples are dropped (only the numbers travel back)."""

    checks: Mapping[str, tuple[Check, ...]]  # by run id
    fractions: tuple[float | None, ...]

    def __call__(self, o: RunOutcome) -> RunOutcome:
        variants = {}
        if o.result is not None:
            for f in self.fractions:
                m = o.metrics if f is None else metrics.of_run(o.result, settling_fraction=f)
                variants[f] = {"metrics": m, "checks": [c.evaluate(o.result, m) for c in self.checks[o.run_id]]}
        return dataclasses.replace(o.without_samples(), files={"study": variants})


@dataclass
class StudyPlan:
    """A study ready to run: its design, and the distinct runs of all its samples as one task list."""

    scenario: Scenario
    design: Design
    tasks: list[Task]
    uses: list[list[tuple[int, int]]]  # per task: (sample, position among the scenario's runs)
    fractions: list[float | None]  # per sample: its settling fraction (None: the default)


def plan(scenario: Scenario) -> StudyPlan:
    """The design of ``scenario.study`` and the task list of its runs (each distinct run once)."""
    design = points(scenario.study)
    names = scenario.study.names
    j = names.index("settling_fraction") if "settling_fraction" in names else None
    fractions = [None if j is None else float(design.values[i, j]) for i in range(len(design))]
    checks = {spec.run_id: tuple(scenario.checks_for(spec)) for spec in scenario.runs}
    index: dict[tuple, int] = {}
    specs: list[RunSpec] = []
    uses: list[list[tuple[int, int]]] = []
    for i, sample in enumerate(sample_runs(scenario, design)):
        for pos, spec in enumerate(sample):
            t = index.setdefault(_key(spec), len(specs))
            if t == len(specs):
                specs.append(spec)
                uses.append([])
            uses[t].append((i, pos))
    tasks = [Task(t, spec, (), lyapunov_V=False, ellipsoids=scenario.ellipsoids,
                  finish=_Finish(checks, tuple(dict.fromkeys(fractions[i] for i, _ in uses[t]))))
             for t, spec in enumerate(specs)]
    return StudyPlan(scenario, design, tasks, uses, fractions)


def run_study(study: StudyPlan, executor, *, on_row: Callable[[int, dict], None] | None = None,
              engine: str = "python", fmu=None, started=None, finished=None) -> StudyResult:
    """Run every task of ``study`` on ``executor``; rows in sample order, indices, curves.

    A sample's row is made as soon as its last run is in; ``on_row(index, row)`` is told of it
    (to stream it to a file). ``started`` / ``finished`` are told of each run (progress).
    Ctrl-C raises :class:`StudyInterrupted` with the samples complete so far (no indices: an
    incomplete design has none).
    """
    scenario, design = study.scenario, study.design
    n = len(scenario.runs)
    waiting: dict[int, list] = {}  # sample -> its outcomes so far
    rows: dict[int, dict] = {}
    responses: dict[int, dict] = {}
    stream = None
    try:
        stream = executor.run(study.tasks, started=started)
        for task, o, seconds in stream:
            if finished is not None:
                finished(task, o, seconds)
            variants = (o.files or {}).get("study", {})
            for i, pos in study.uses[task.index]:
                mine = o if o.error is not None else dataclasses.replace(
                    o, files=None, **variants[study.fractions[i]])
                slot = waiting.setdefault(i, [None] * n)
                slot[pos] = mine
                if all(x is not None for x in slot):
                    rows[i], responses[i] = sample_row(i, design.values[i], waiting.pop(i), scenario)
                    if on_row is not None:
                        on_row(i, rows[i])
    except KeyboardInterrupt:
        raise StudyInterrupted(_result(scenario, design, rows, responses, engine, fmu)) from None
    finally:
        if stream is not None:
            stream.close()  # a pool stops its workers here when the loop did not finish
    return _result(scenario, design, rows, responses, engine, fmu)


def _result(scenario, design, rows: dict, responses: dict, engine, fmu) -> StudyResult:
    order = sorted(rows)
    complete = len(order) == len(design)
    table = [rows[i] for i in order]
    columns = list(dict.fromkeys(["sample", *scenario.study.names, "status", "passed"]
                                 + [c for row in table for c in row]))
    result = StudyResult(scenario, design, table, columns, complete=complete, engine=engine,
                         fmu=str(fmu) if fmu else None)
    if complete:
        answers = [responses[i] for i in order]
        result.indices = analyse(scenario.study, design, answers)
        result.curves = curves(scenario, design, table, answers)
        result.region = region(scenario, design, table)
    return result


def claim_holds(scenario: Scenario, row: Mapping) -> dict[str, bool]:
    """Per check and comparison (by source), whether it holds in the sample of ``row``: a check
    in every run it applies to (a check that does not apply to what a run did does not fail it)."""
    out = {}
    for c in scenario.checks:
        keys = [f"{spec.run_id}.{c.source}.passed" for spec in scenario.runs if c.applies(spec)]
        out[c.source] = all(row.get(k) is not False for k in keys) and any(row.get(k) for k in keys)
    for c in scenario.comparisons:
        out[c.source] = bool(row.get(f"{c.source}.passed"))
    return out


def claims_passing(result: StudyResult) -> dict[str, int]:
    """Per check and comparison (by source): the samples in which it holds (:func:`claim_holds`)."""
    counts = {c.source: 0 for c in (*result.scenario.checks, *result.scenario.comparisons)}
    for row in result.rows:
        for source, ok in claim_holds(result.scenario, row).items():
            counts[source] += ok
    return counts


def _intervals(x: Sequence[float], ok: Sequence[bool]) -> list[list[float]]:
    """The runs of consecutive points where ``ok`` holds, as [first x, last x]."""
    out: list[list[float]] = []
    for i, (xi, good) in enumerate(zip(x, ok)):
        if good and i > 0 and ok[i - 1]:
            out[-1][1] = xi
        elif good:
            out.append([xi, xi])
    return out


# ---------------------------------------------------------------------- one row
def _flatten(prefix: str, value, out: dict) -> None:
    if isinstance(value, Mapping):
        for key, v in value.items():
            _flatten(f"{prefix}.{key}", v, out)
    elif not isinstance(value, str):
        out[prefix] = value


def sample_row(index: int, values, outcomes: Sequence[RunOutcome], scenario: Scenario) -> tuple[dict, dict]:
    """The table row of one sample, and its analysed responses: ``"<run id>.<metric>"`` -> (value,
    censored); a settling time that is "not settled within t_end" counts as t_end, censored."""
    study = scenario.study
    row = {"sample": index, **{p.name: float(v) for p, v in zip(study.parameters, values)}}
    errors = [o.error for o in outcomes if o.error is not None]
    row["status"] = "ok" if not errors else "failed: " + "; ".join(errors)
    passed = not errors
    by_id = {o.run_id: o for o in outcomes}
    for o in outcomes:
        if o.metrics is not None:
            _flatten(o.run_id, o.metrics.to_dict(), row)
        for c in o.checks:
            row[f"{o.run_id}.{c.source}.passed"] = c.passed
            row[f"{o.run_id}.{c.source}.value"] = c.value
            passed = passed and (c.passed is not False or not counts_toward_pass(c))  # claims and limits flag
    mets = {o.run_id: o.metrics for o in outcomes}
    for cmp in scenario.comparisons:
        pairs = cmp.evaluate(mets, scenario.runs)
        row[f"{cmp.source}.passed"] = all(e.passed for e in pairs)
        passed = passed and (row[f"{cmp.source}.passed"] or not cmp.claim)  # a claim flags, never fails
        for e in pairs:
            key = f"{cmp.source}.{e.less_run}.{e.than_run}"
            row[f"{key}.passed"], row[f"{key}.less_value"], row[f"{key}.than_value"] = (
                e.passed, e.less_value, e.than_value)
    row["passed"] = passed
    responses = {}
    for run_id, metric in study.responses:
        o = by_id[run_id]
        v = None if o.metrics is None else o.metrics.value(metric)
        censored = v is None and o.metrics is not None and metric in CENSORED_METRICS
        responses[f"{run_id}.{metric}"] = (o.spec.t_end if censored else v, censored)  # not settled: t_end
    return row, responses


# ---------------------------------------------------------------------- the analysis
def analyse(study: Study, design: Design, responses: Sequence[Mapping]) -> dict:
    """Sensitivity indices of each analysed response (Morris or Sobol' designs), with SALib."""
    if study.design not in ("morris", "sobol"):
        return {}
    out = {}
    problem = study.problem()
    for name in (f"{r}.{m}" for r, m in study.responses):
        y = [resp[name][0] for resp in responses]
        missing = sum(v is None for v in y)
        if missing:
            out[name] = {"method": study.design, "not_computed": f"{missing} of {len(y)} samples have no value "
                                                                 "(a failed run)"}
            continue
        y = np.asarray(y, dtype=float)
        censored = sum(resp[name][1] for resp in responses)
        if np.ptp(y) == 0:
            why = f" ({censored} not settled, counted as t_end)" if censored else ""
            out[name] = {"method": study.design, "not_computed": f"the response is the same in every sample, "
                                                                 f"{y[0]:g}{why}: no variance to apportion"}
            continue
        entry = {"method": study.design, "confidence_level": CONFIDENCE, "resamples": RESAMPLES,
                 "mean": float(y.mean()), "std": float(y.std()), "censored_at_t_end": censored}
        if study.design == "morris":
            from SALib.analyze import morris

            si = morris.analyze(problem, design.unit, y, num_resamples=RESAMPLES, conf_level=CONFIDENCE,
                                num_levels=study.levels, seed=study.seed + 1)
            keys = ("mu", "mu_star", "sigma", "mu_star_conf")
        else:
            from SALib.analyze import sobol

            # SALib seeds its bootstrap only with a non-zero seed: seed + 1 keeps seed 0 reproducible too
            si = sobol.analyze(problem, y, calc_second_order=False, num_resamples=RESAMPLES, conf_level=CONFIDENCE,
                               seed=study.seed + 1)
            keys = ("S1", "S1_conf", "ST", "ST_conf")
        entry["parameters"] = {p: {k: float(si[k][j]) for k in keys} for j, p in enumerate(study.names)}
        out[name] = entry
    return out


def curves(scenario: Scenario, design: Design, rows: Sequence[dict], responses: Sequence[Mapping]) -> list[dict]:
    """Grid and one-at-a-time designs: for each parameter, the samples where every other parameter
    is at the base point (the grid point nearest it), and along them every analysed response and
    every value a check or comparison bounds, with the limit where the claim holds."""
    study = scenario.study
    if study.design not in ("grid", "oat"):
        return []
    values = design.values
    anchor = np.array([min(p.line() if study.design == "grid" else [p.base], key=lambda v: abs(v - p.base))
                       for p in study.parameters])
    out = []
    for j, p in enumerate(study.parameters):
        others = [k for k in range(len(study.parameters)) if k != j]
        on = [i for i in range(len(values)) if all(math.isclose(values[i, k], anchor[k], rel_tol=1e-12,
                                                                abs_tol=1e-15) for k in others)]
        on.sort(key=lambda i: values[i, j])
        x = [float(values[i, j]) for i in on]
        lines = []
        for name in (f"{r}.{m}" for r, m in study.responses):
            lines.append({"response": name, "kind": "analysed", "values": [responses[i][name][0] for i in on],
                          "censored": [responses[i][name][1] for i in on]})
        for check in scenario.checks:
            lo, hi = check.limit.get("min"), check.limit.get("max")
            if check.kind == "convergence":
                hi = check.limit["after"]
            if check.kind == "energy_monotone":
                continue
            for spec in scenario.runs:
                if check.applies(spec):
                    key = f"{spec.run_id}.{check.source}"
                    lines.append({"response": f"{key}.value", "kind": "check", "source": check.source,
                                  "claim": check.claim, "run": spec.run_id, "min": lo, "max": hi,
                                  "values": [rows[i].get(f"{key}.value") for i in on],
                                  "passed": [rows[i].get(f"{key}.passed") for i in on]})
        for cmp in scenario.comparisons:
            pairs = cmp.pairs(scenario.runs)
            for less in dict.fromkeys(a.run_id for a, _ in pairs):
                thans = [b.run_id for a, b in pairs if a.run_id == less]
                keys = [f"{cmp.source}.{less}.{b}" for b in thans]
                threshold = []
                for i in on:
                    vb = [rows[i].get(f"{k}.than_value") for k in keys]
                    vb = [v for v in vb if v is not None]
                    threshold.append(cmp.factor * min(vb) if vb else None)
                lines.append({"response": f"{cmp.source}.{less}", "kind": "comparison", "source": cmp.source,
                              "claim": cmp.description, "run": less, "metric": cmp.metric, "than": thans,
                              "factor": cmp.factor,
                              "values": [rows[i].get(f"{keys[0]}.less_value") for i in on],
                              "threshold": threshold,
                              "passed": [rows[i].get(f"{cmp.source}.passed") for i in on]})
        holds = [claim_holds(scenario, rows[i]) for i in on]
        claims = {c.source: {"passed": [h[c.source] for h in holds],
                             "holds": _intervals(x, [h[c.source] for h in holds])}
                  for c in (*scenario.checks, *scenario.comparisons)}
        out.append({"parameter": p.name, "unit": p.unit, "x": x, "samples": on,
                    "fixed": {study.parameters[k].name: float(anchor[k]) for k in others}, "lines": lines,
                    "claims": claims})
    return out


def region(scenario: Scenario, design: Design, rows: Sequence[dict]) -> dict | None:
    """A grid over two parameters: whether each check and comparison holds at every grid point
    (``holds[source][i][j]``: the i-th value of the first parameter, the j-th of the second;
    None where the sample failed). None for other designs."""
    study = scenario.study
    if study.design != "grid" or len(study.parameters) != 2:
        return None
    a, b = study.parameters
    shape = (a.n, b.n)  # points() enumerates the grid in this order (meshgrid, indexing="ij")
    sources = [c.source for c in (*scenario.checks, *scenario.comparisons)]
    holds = {src: np.full(shape, None, dtype=object) for src in sources}
    for i, row in enumerate(rows):
        if row["status"] == "ok":
            for src, ok in claim_holds(scenario, row).items():
                holds[src][np.unravel_index(i, shape)] = ok
    return {"x": a.name, "y": b.name, "x_scale": a.scale, "y_scale": b.scale,
            "x_values": [float(v) for v in a.line()],
            "y_values": [float(v) for v in b.line()], "holds": {src: h.tolist() for src, h in holds.items()}}
