"""Pass/fail criteria of a scenario: checks on single runs and comparisons between runs.

A ``checks`` entry of a scenario file selects runs (``where``) and bounds their metrics
(:class:`Check`); a ``compare`` entry relates a metric of two runs with the same target
(:class:`Comparison`). Both evaluate plain metric dicts (:mod:`.metrics`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..controllers import N_MUSCLES
from . import metrics
from .schema import Reader, read_ke, target_ref

if TYPE_CHECKING:
    from .scenario import RunSpec

__all__ = ["Selector", "Check", "Comparison", "COMPARABLE_METRICS", "CHECK_KEYS", "read_selector",
           "read_checks", "read_comparisons"]

COMPARABLE_METRICS = (
    "final_error_m",
    "settling_time_x",
    "settling_time_y",
    "overshoot_m",
    "peak_speed_mps",
    "max_path_deviation_m",
    "max_force_N",
)
_SELECTOR_KEYS = ("k", "ke", "zeta", "target", "target_x", "target_y")
_RANGE_KEYS = {"target_x": 0, "target_y": 1}  # selector keys that take {min, max}: target coordinates
CHECK_KEYS = ("where", "convergence", "settling_time", "overshoot", "max_force", "energy_monotone")


@dataclass(frozen=True)
class Selector:
    """``where`` / ``less`` / ``than`` blocks: run attributes and accepted values, and ranges of
    the target's coordinates (``target_x: {min: ..., max: ...}``, bounds included)."""

    values: Mapping[str, tuple]
    ranges: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    def matches(self, spec: RunSpec) -> bool:
        for key, (lo, hi) in self.ranges.items():
            if not lo <= spec.target[_RANGE_KEYS[key]] <= hi:
                return False
        for key, accepted in self.values.items():
            if key == "target":
                if spec.target_name not in accepted:
                    return False
                continue
            value = getattr(spec, key)
            if not any(_same(value, a) for a in accepted):
                return False
        return True

    def describe(self) -> dict:
        out = {k: [list(v) if isinstance(v, tuple) else v for v in vals] for k, vals in self.values.items()}
        out.update({k: {"min": lo, "max": hi} for k, (lo, hi) in self.ranges.items()})
        return out


def _same(a, b) -> bool:
    if isinstance(a, tuple) or isinstance(b, tuple):
        a_, b_ = np.broadcast_to(a, (N_MUSCLES,)), np.broadcast_to(b, (N_MUSCLES,))
        return bool(np.allclose(a_, b_, rtol=1e-12, atol=1e-12))
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)


@dataclass(frozen=True)
class Check:
    """One pass/fail criterion on a single run, from a ``checks`` entry."""

    kind: str  # convergence | settling_time.x | settling_time.y | overshoot | max_force | energy_monotone
    limit: Mapping[str, float]
    where: Selector
    source: str  # field path in the file, e.g. "checks[1].settling_time.x"

    def applies(self, spec: RunSpec) -> bool:
        return self.where.matches(spec)

    def evaluate(self, result, run_metrics: Mapping) -> dict:
        """Result of this check for one run (``result``: a :class:`reacharm.engines.RunResult`).

        ``passed`` is True or False, or None when the check does not apply to what the run did
        (``status`` says ``not applicable`` and why, e.g. energy monotonicity when every step
        saturates); None does not fail the run.
        """
        out = {"check": self.kind, "source": self.source}
        if self.kind == "convergence":
            tol, after = self.limit["tol"], self.limit["after"]
            reached = metrics.convergence_time(result.time, result.x, result.target, tol)
            passed = reached is not None and reached <= after + 1e-12
            out.update(limit={"tol_m": tol, "from_s": after}, value=reached, passed=passed,
                       meaning=f"|x - x_d| <= {tol:g} m from t = {after:g} s on; value: since when")
        elif self.kind.startswith("settling_time."):
            axis = self.kind.split(".")[1]
            value = run_metrics["settling_time_s"][axis]
            passed = value is not None and value <= self.limit["max"]
            out.update(limit={"max_s": self.limit["max"]}, value=value, passed=passed,
                       band_m=run_metrics["settling_band_m"][axis])
        elif self.kind == "overshoot":
            value = run_metrics["overshoot_m"]
            out.update(limit={"max_m": self.limit["max"]}, value=value, passed=value <= self.limit["max"])
        elif self.kind == "max_force":
            value = run_metrics["max_force_N"]
            out.update(limit={"max_N": self.limit["max"]}, value=value, passed=value <= self.limit["max"])
        elif self.kind == "energy_monotone":
            e = run_metrics["energy_monotone"]
            out.update(limit={"tolerance_J": e["tolerance_J"]}, value=e["max_increase_J"],
                       passed=e["value"], meaning=e["tolerance_rule"])
            if e["value"] is None:
                out["status"] = "not applicable"
                out["why"] = "every communication step has a saturated input: no interval to check"
        else:  # pragma: no cover - the loader only builds the kinds above
            raise ValueError(self.kind)
        if out["passed"] is not None:
            out["passed"] = bool(out["passed"])
            out.setdefault("status", "pass" if out["passed"] else "fail")
        return out


@dataclass(frozen=True)
class Comparison:
    """``metric(less) < factor * metric(than)`` for every target both selectors match."""

    metric: str
    less: Selector
    than: Selector
    factor: float
    description: str
    source: str

    def pairs(self, runs: Sequence[RunSpec]) -> list[tuple[RunSpec, RunSpec]]:
        by_target: dict[str, tuple[list, list]] = {}
        for spec in runs:
            slot = by_target.setdefault(spec.target_name, ([], []))
            if self.less.matches(spec):
                slot[0].append(spec)
            if self.than.matches(spec):
                slot[1].append(spec)
        return [(a[0], b[0]) for a, b in by_target.values() if a and b]

    def evaluate(self, metrics_by_id: Mapping[str, Mapping | None], runs: Sequence[RunSpec]) -> list[dict]:
        out = []
        for a, b in self.pairs(runs):
            va = _metric_value(metrics_by_id.get(a.run_id), self.metric)
            vb = _metric_value(metrics_by_id.get(b.run_id), self.metric)
            passed = va is not None and vb is not None and va < self.factor * vb
            out.append({
                "check": f"compare.{self.metric}", "source": self.source,
                "description": self.description, "target": a.target_name,
                "less_run": a.run_id, "less_value": va, "than_run": b.run_id, "than_value": vb,
                "factor": self.factor, "passed": bool(passed),
            })
        return out


def _metric_value(m: Mapping | None, name: str):
    if m is None:
        return None
    if name.startswith("settling_time_"):
        return m["settling_time_s"][name[-1]]
    return m[name]


def read_selector(r: Reader, value, path, targets) -> Selector:
    value = r.mapping(value, path, _SELECTOR_KEYS)
    out, ranges = {}, {}
    for key, v in value.items():
        p = f"{path}.{key}"
        if key in _RANGE_KEYS:
            bounds = r.mapping(v, p, ("min", "max"))
            if not bounds:
                r.fail(p, "a range {min: ..., max: ...} in metres (either bound may be left out)", v)
            lo = r.number(bounds["min"], f"{p}.min") if "min" in bounds else -math.inf
            hi = r.number(bounds["max"], f"{p}.max") if "max" in bounds else math.inf
            if lo > hi:
                r.fail(f"{p}.max", f"a number >= min = {lo:g}", hi)
            ranges[key] = (lo, hi)
        elif key == "target":
            out[key] = tuple(r.values(v, p, lambda x, q: target_ref(r, x, q, targets)))
        elif key == "ke":
            out[key] = tuple(r.values(v, p, lambda x, q: read_ke(r, x, q)))
        else:
            out[key] = tuple(r.values(v, p, lambda x, q: r.number(x, q)))
    return Selector(out, ranges)


def read_checks(r: Reader, checks, targets, runs: Sequence[RunSpec]) -> list[Check]:
    """The checks of a ``checks`` field; each entry's ``where`` must match at least one of ``runs``."""
    entries = checks if isinstance(checks, list) else [checks]
    base = "checks" if not isinstance(checks, list) else None
    out = []
    for ci, entry in enumerate(entries):
        cpath = base or f"checks[{ci}]"
        entry = r.mapping(entry, cpath, CHECK_KEYS)
        if not set(entry) - {"where"}:
            r.fail(cpath, f"at least one of the checks {', '.join(CHECK_KEYS[1:])}", entry)
        where = read_selector(r, entry.get("where", {}), f"{cpath}.where", targets)
        if not any(where.matches(spec) for spec in runs):
            r.fail(f"{cpath}.where", "", message="expected a selector matching at least one run, matched none "
                                                 "(the check would check nothing)")
        for kind, value in entry.items():
            p = f"{cpath}.{kind}"
            if kind == "where":
                continue
            if kind == "convergence":
                value = r.mapping(value, p, ("tol", "after"), required=("tol", "after"))
                limit = {"tol": r.number(value["tol"], f"{p}.tol", positive=True),
                         "after": r.number(value["after"], f"{p}.after", minimum=0)}
                out.append(Check(kind, limit, where, p))
            elif kind == "settling_time":
                value = r.mapping(value, p, ("x", "y"))
                if not value:
                    r.fail(p, "a limit for x and/or y in seconds", value)
                for axis, limit in value.items():
                    out.append(Check(f"settling_time.{axis}",
                                     {"max": r.number(limit, f"{p}.{axis}", positive=True)}, where,
                                     f"{p}.{axis}"))
            elif kind in ("overshoot", "max_force"):
                out.append(Check(kind, {"max": r.number(value, p, minimum=0)}, where, p))
            elif kind == "energy_monotone":
                if not isinstance(value, bool):
                    r.fail(p, "true or false", value)
                if value:
                    out.append(Check(kind, {}, where, p))
    return out


def read_comparisons(r: Reader, compares, targets, runs) -> list[Comparison]:
    if not isinstance(compares, list):
        r.fail("compare", "a list of comparisons", compares)
    out = []
    for ci, entry in enumerate(compares):
        p = f"compare[{ci}]"
        entry = r.mapping(entry, p, ("metric", "less", "than", "factor", "description"),
                          required=("metric", "less", "than"))
        metric = entry["metric"]
        if metric not in COMPARABLE_METRICS:
            r.fail(f"{p}.metric", f"one of {', '.join(COMPARABLE_METRICS)}", metric)
        cmp = Comparison(
            metric=metric,
            less=read_selector(r, entry["less"], f"{p}.less", targets),
            than=read_selector(r, entry["than"], f"{p}.than", targets),
            factor=r.number(entry.get("factor", 1.0), f"{p}.factor", positive=True),
            description=r.string(entry.get("description", ""), f"{p}.description"),
            source=p,
        )
        for side in ("less", "than"):
            sel = getattr(cmp, side)
            counts: dict[str, int] = {}
            for spec in runs:
                if sel.matches(spec):
                    counts[spec.target_name] = counts.get(spec.target_name, 0) + 1
            if not counts or any(c != 1 for c in counts.values()):
                r.fail(f"{p}.{side}", "a selector matching exactly one run per target",
                       message=f"expected a selector matching exactly one run per target, "
                               f"matched {counts or 'none'}")
        if not cmp.pairs(runs):
            r.fail(p, "selectors sharing at least one target", message="the two selectors share no target")
        out.append(cmp)
    return out
