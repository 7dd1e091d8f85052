"""The ``study:`` block of a study file, and the design it asks for: which values each sample takes.

A study file is a scenario file with one more top-level block::

    study:
      design: grid            # grid | oat | random | lhs | sobol | morris
      parameters:             # FMU parameters by FMI name (theta0 in degrees), k, zeta, a scalar ke,
        theta0[3]: {min: 10, max: 60, n: 6}          # and metric settings (settling_fraction)
        settling_fraction: {min: 0.01, max: 0.05, scale: log, n: 5}
      samples: 256            # random / lhs: N; sobol: Saltelli's base N (N (D + 2) samples); morris: trajectories
      levels: 4               # morris
      seed: 1
      analyse: [settling_time_x, final_error_m]

:func:`read_study` validates the block (every error a :class:`~.schema.ScenarioError` naming
the file and the field); :func:`points` draws the design: SALib's samplers for lhs, sobol
(Saltelli's scheme, scrambled Sobol' sequence) and morris, numpy for random, and the grid and
one-at-a-time designs written here. Sampling happens in each parameter's own scale: a
``scale: log`` parameter is sampled uniformly in log10 of its value. The same block and seed
give the same samples, bit for bit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import numpy as np

from . import metrics
from .checks import COMPARABLE_METRICS
from .run_spec import RunSpec
from .schema import LIMITS, Reader

__all__ = ["Parameter", "Study", "Design", "DESIGNS", "SAMPLED", "GAINS", "METRIC_SETTINGS", "CENSORED_METRICS",
           "read_study", "points", "sample_count"]

DESIGNS = ("grid", "oat", "random", "lhs", "sobol", "morris")
SAMPLED = ("random", "lhs", "sobol", "morris")  # designs that take `samples` instead of each parameter's `n`
GAINS = ("k", "ke", "zeta")  # controller gains a study may vary (a scalar ke: the paper's ke * (1, ..., 1))
METRIC_SETTINGS = {"settling_fraction": metrics.SETTLING_FRACTION}
"""Metric settings a study may vary, with their defaults: the settling band's fraction of the displacement."""
CENSORED_METRICS = ("settling_time_x", "settling_time_y", "speed_settling_time_s")
"""Times that are None when a run has not settled: an analysis counts them as the run's t_end."""
_DEGREES = "theta0"  # in degrees in scenario and study files, radians in the FMU
_PARAMETER_KEYS = ("min", "max", "scale", "n", "base")
_STUDY_KEYS = ("design", "parameters", "samples", "levels", "seed", "analyse")


@dataclass(frozen=True)
class Parameter:
    """One varied parameter, in the units of the study file (theta0 in degrees)."""

    name: str  # as written: theta0[3], l0[4], c0, k, ke, zeta, settling_fraction
    kind: str  # "fmu", "gain" or "metric"
    min: float
    max: float
    scale: str  # "linear" or "log"
    base: float  # the scenario's value unless the block gives one
    n: int | None = None  # grid / one-at-a-time points
    unit: str = ""

    @property
    def to_model(self) -> float:
        """Factor from the file's unit to the FMU's (degrees to radians for theta0)."""
        return math.pi / 180.0 if self.name.split("[")[0] == _DEGREES else 1.0

    def unit_bounds(self) -> tuple[float, float]:
        """The bounds in the space the samplers draw in: log10 of the value for a log scale."""
        if self.scale == "log":
            return math.log10(self.min), math.log10(self.max)
        return self.min, self.max

    def from_unit(self, u):
        """Values from sampler coordinates (:meth:`unit_bounds`)."""
        return np.power(10.0, u) if self.scale == "log" else np.asarray(u, dtype=float)

    def line(self) -> np.ndarray:
        """The ``n`` grid / one-at-a-time points from min to max, equally spaced in the scale."""
        lo, hi = self.unit_bounds()
        values = self.from_unit(np.linspace(lo, hi, self.n))
        values[0], values[-1] = self.min, self.max  # exactly the bounds given, also on a log scale
        return values

    def describe(self) -> dict:
        out = {"name": self.name, "kind": self.kind, "min": self.min, "max": self.max, "scale": self.scale,
               "base": self.base, "unit": self.unit}
        if self.n is not None:
            out["n"] = self.n
        return out


@dataclass(frozen=True)
class Study:
    """A validated ``study:`` block."""

    design: str
    parameters: tuple[Parameter, ...]
    samples: int | None  # N of the sampled designs
    levels: int  # Morris grid levels
    seed: int
    analyse: tuple[str, ...]  # responses: a comparable metric (every run) or "<run id>.<metric>"
    count: int  # samples the design makes
    responses: tuple[tuple[str, str], ...]  # (run id, metric) of every analysed response

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parameters]

    def problem(self) -> dict:
        """SALib's problem dict; bounds in the sampling space (log10 for a log scale)."""
        return {"num_vars": len(self.parameters), "names": self.names,
                "bounds": [list(p.unit_bounds()) for p in self.parameters]}

    def describe(self) -> dict:
        return {"design": self.design, "parameters": [p.describe() for p in self.parameters],
                "samples": self.samples, "levels": self.levels if self.design == "morris" else None,
                "seed": self.seed, "analyse": list(self.analyse), "count": self.count,
                "problem": self.problem()}


@dataclass(frozen=True)
class Design:
    """The samples of a study: ``values[i, j]`` is parameter j of sample i (the file's units);
    ``unit`` the same in sampling coordinates (what SALib's analysers read)."""

    values: np.ndarray
    unit: np.ndarray

    def __len__(self) -> int:
        return len(self.values)


# ---------------------------------------------------------------------- reading the block
def read_study(r: Reader, doc, model, overrides: Mapping[str, float], runs: Sequence[RunSpec]) -> Study:
    """The ``study`` block, checked against the arm (``model``: its parameter names, defaults and
    declared ranges), the scenario's overrides (the default base point) and its runs."""
    doc = r.mapping(doc, "study", _STUDY_KEYS, required=("design", "parameters"))
    design = doc["design"]
    if design not in DESIGNS:
        r.fail("study.design", f"one of {', '.join(DESIGNS)}", design)
    raw = doc["parameters"]
    if not isinstance(raw, dict) or not raw:
        r.fail("study.parameters", "a mapping of parameter names to {min, max, ...}", raw)
    parameters = tuple(_parameter(r, str(name), spec, design, model, overrides, runs) for name, spec in raw.items())

    samples = None
    if design in SAMPLED:
        if "samples" not in doc:
            r.fail("study.samples", "a number of samples (required by design " + design + ")",
                   message=f"missing required field (design {design} draws `samples` samples)")
        samples = r.integer(doc["samples"], "study.samples", minimum=2 if design in ("sobol", "morris") else 1,
                            maximum=LIMITS["study_runs"])
        if design == "sobol" and samples & (samples - 1):
            r.fail("study.samples", "a power of 2 (Sobol' sequences are balanced at powers of 2)", samples)
    elif "samples" in doc:
        r.fail("study.samples", "", message=f"expected no samples with design {design}: its parameters' n "
                                            "say how many points each takes")
    levels = 4
    if "levels" in doc:
        if design != "morris":
            r.fail("study.levels", "", message=f"expected no levels with design {design} (a Morris setting)")
        levels = r.integer(doc["levels"], "study.levels", minimum=2, maximum=1000)
    seed = r.integer(doc.get("seed", 0), "study.seed", minimum=0, maximum=2**32 - 1)

    analyse = doc.get("analyse", [])
    if isinstance(analyse, str):
        analyse = [analyse]
    if not isinstance(analyse, list):
        r.fail("study.analyse", "a list of metrics (e.g. settling_time_x, or <run id>.<metric>)", analyse)
    responses: list[tuple[str, str]] = []
    ids = [s.run_id for s in runs]
    for i, entry in enumerate(analyse):
        path = f"study.analyse[{i}]"
        if not isinstance(entry, str):
            r.fail(path, "a metric name", entry)
        run_id, _, metric = entry.rpartition(".")
        if metric not in COMPARABLE_METRICS:
            r.fail(path, f"a metric (one of {', '.join(COMPARABLE_METRICS)}), optionally after a run id and '.'",
                   entry)
        if run_id and run_id not in ids:
            r.fail(path, f"a run id of the scenario (one of {', '.join(ids[:6])}{', ...' if len(ids) > 6 else ''})",
                   run_id)
        responses += [(rid, metric) for rid in ([run_id] if run_id else ids) if (rid, metric) not in responses]
    if design in ("sobol", "morris") and not responses:
        r.fail("study.analyse", "", message=f"expected the responses to analyse (design {design} computes "
                                            "sensitivity indices of them), got none")

    count = sample_count(design, parameters, samples)
    total = count * len(runs)
    if total > LIMITS["study_runs"]:
        field = "study.samples" if design in SAMPLED else "study.parameters"
        r.fail(field, "", message=f"expected at most {LIMITS['study_runs']:,} runs in a study (samples x the "
                                  f"scenario's runs), got {count:,} samples x {len(runs)} runs = {total:,}")
    return Study(design, parameters, samples, levels, seed, tuple(analyse), count, tuple(responses))


def _parameter(r: Reader, name: str, spec, design: str, model, overrides, runs) -> Parameter:
    path = f"study.parameters.{name}"
    defaults = model.parameter_defaults
    spec = r.mapping(spec, path, _PARAMETER_KEYS, required=("min", "max"))
    if name in defaults:
        kind = "fmu"
    elif name in GAINS:
        kind = "gain"
    elif name in METRIC_SETTINGS:
        kind = "metric"
    else:
        arrays = sorted({m.group(1) for p in defaults if (m := re.match(r"^(\w+)\[\d+\]$", p))})
        hint = f" (an array: vary its elements, e.g. {name}[1])" if name in arrays else ""
        r.fail(path, "", message=f"expected a parameter to vary: an FMU parameter by FMI name (e.g. theta0[3], "
                                 f"l0[4], c0), a gain ({', '.join(GAINS)}) or a metric setting "
                                 f"({', '.join(METRIC_SETTINGS)}), got unknown name {name!r}{hint}")
    lo = r.number(spec["min"], f"{path}.min")
    hi = r.number(spec["max"], f"{path}.max")
    if not hi > lo:
        r.fail(f"{path}.max", f"a number > min = {lo:g}", hi)
    scale = spec.get("scale", "linear")
    if scale not in ("linear", "log"):
        r.fail(f"{path}.scale", "linear or log", scale)
    if scale == "log" and not lo > 0:
        r.fail(f"{path}.min", "a number > 0 (a log scale)", lo)
    factor = math.pi / 180.0 if name.split("[")[0] == _DEGREES else 1.0
    unit = "deg" if factor != 1.0 else getattr(model, "units", {}).get(name, "")
    if kind == "fmu":
        flo, fhi = getattr(model, "bounds", {}).get(name, (None, None))
        for side, v in (("min", lo), ("max", hi)):
            if (flo is not None and v * factor < flo) or (fhi is not None and v * factor > fhi):
                rng = " and ".join(t for t in (f">= {flo / factor:g}" if flo is not None else "",
                                               f"<= {fhi / factor:g}" if fhi is not None else "") if t)
                r.fail(f"{path}.{side}", f"a number {rng} (the FMU's range of {name})", v)
        default = overrides.get(name, defaults[name]) / factor
    elif kind == "gain":
        values = {getattr(s, name) for s in runs}
        if len(values) > 1:
            shown = ", ".join(sorted(str(v) for v in values)[:6])
            r.fail(path, "", message=f"expected a gain the scenario holds fixed, but its runs sweep {name} "
                                     f"({shown}): vary it in the study or in the scenario, not both")
        if (name == "k" and not lo > 0) or lo < 0:
            r.fail(f"{path}.min", f"a number {'> 0' if name == 'k' else '>= 0'} (the gain {name})", lo)
        default = next(iter(values))
        unit = {"k": "N/m", "ke": "N", "zeta": ""}[name]
    else:
        if not 0 < lo or not hi < 1:
            r.fail(f"{path}.{'min' if not 0 < lo else 'max'}", "a fraction between 0 and 1 (exclusive)",
                   lo if not 0 < lo else hi)
        default = METRIC_SETTINGS[name]
    if "base" in spec:
        base = r.number(spec["base"], f"{path}.base")
    elif isinstance(default, tuple):
        r.fail(f"{path}.base", "", message=f"expected a base value: the scenario's {name} is a "
                                           f"{len(default)}-vector, a study varies a scalar")
    else:
        base = float(default)
    if design == "oat" and not lo <= base <= hi:
        r.fail(f"{path}.base", f"a base value within [{lo:g}, {hi:g}] (one-at-a-time varies each parameter around "
                               f"it; default: the scenario's value)", base)
    n = None
    if design in ("grid", "oat"):
        if "n" not in spec:
            r.fail(f"{path}.n", "", message=f"missing required field (design {design}: the number of points)")
        n = r.integer(spec["n"], f"{path}.n", minimum=2, maximum=LIMITS["study_runs"])
    elif "n" in spec:
        r.fail(f"{path}.n", "", message=f"expected no n with design {design} (n is the number of grid or "
                                        "one-at-a-time points; study.samples says how many samples it draws)")
    return Parameter(name, kind, lo, hi, scale, base, n, unit)


def sample_count(design: str, parameters: Sequence[Parameter], samples: int | None) -> int:
    """How many samples a design makes (one-at-a-time: the base point once, then each parameter's
    points other than its base)."""
    d = len(parameters)
    if design == "grid":
        return math.prod(p.n for p in parameters)
    if design == "oat":
        return 1 + sum(sum(not _same(v, p.base) for v in p.line()) for p in parameters)
    if design == "sobol":
        return samples * (d + 2)
    if design == "morris":
        return samples * (d + 1)
    return samples


# ---------------------------------------------------------------------- drawing the design
def points(study: Study) -> Design:
    """The samples of ``study``, the same for the same block and seed."""
    params = study.parameters
    if study.design == "grid":
        lines = [p.line() for p in params]
        values = np.array(np.meshgrid(*lines, indexing="ij")).reshape(len(params), -1).T
        return _design(params, values)
    if study.design == "oat":
        base = np.array([p.base for p in params])
        rows = [base]
        for j, p in enumerate(params):
            for v in p.line():
                if not _same(v, p.base):
                    row = base.copy()
                    row[j] = v
                    rows.append(row)
        return _design(params, np.array(rows))
    problem = study.problem()
    if study.design == "random":
        lo, hi = np.array(problem["bounds"]).T
        unit = lo + (hi - lo) * np.random.default_rng(study.seed).random((study.samples, len(params)))
    elif study.design == "lhs":
        from SALib.sample import latin

        unit = latin.sample(problem, study.samples, seed=study.seed)
    elif study.design == "sobol":
        from SALib.sample import sobol

        unit = sobol.sample(problem, study.samples, calc_second_order=False, scramble=True, seed=study.seed)
    else:
        from SALib.sample import morris

        unit = morris.sample(problem, study.samples, num_levels=study.levels, seed=study.seed)
    values = np.column_stack([p.from_unit(unit[:, j]) for j, p in enumerate(params)])
    return Design(values, np.asarray(unit, dtype=float))


def _same(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)


def _design(params: Sequence[Parameter], values: np.ndarray) -> Design:
    unit = np.column_stack([np.log10(values[:, j]) if p.scale == "log" else values[:, j]
                            for j, p in enumerate(params)])
    return Design(values, unit)
