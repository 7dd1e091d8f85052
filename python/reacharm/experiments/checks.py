"""Pass/fail criteria of a scenario: checks on single runs and comparisons between runs.

A ``checks`` entry of a scenario file selects runs (``where``) and bounds their metrics
(:class:`Check`); a ``compare`` entry relates a metric of two runs with the same target
(:class:`Comparison`). Both evaluate a run's typed :class:`~.records.Metrics` and give typed
outcomes, :class:`CheckOutcome` and :class:`ComparisonOutcome`, whose ``to_dict()`` is their
entry in ``summary.json``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..arm import N_MUSCLES
from . import metrics
from .records import Metrics, RangeOfMotion
from .run_spec import RunSpec
from .schema import Reader, read_ke, target_ref

__all__ = ["Selector", "Check", "CheckOutcome", "Comparison", "ComparisonOutcome", "COMPARABLE_METRICS", "CHECK_KEYS", "HUMAN_LIMITS",
           "counts_toward_pass", "read_selector", "read_checks", "read_comparisons"]

COMPARABLE_METRICS = (
    "final_error_m",
    "settling_time_x",
    "settling_time_y",
    "speed_settling_time_s",
    "speed_peaks",
    "overshoot_m",
    "peak_speed_mps",
    "max_path_deviation_m",
    "path_deviation_left_m",
    "path_deviation_right_m",
    "max_force_N",
    "final_wrist_angle_abs_deg",
    "ellipsoid_axis_ratio",
    "ellipsoid_major_at_peak_speed_Ns_per_m",
    "ellipsoid_minor_to_target_deg",
    "ellipsoid_major_to_shoulder_deg",
    "humanlike_min_jerk_speed_error",
    "humanlike_path_length_ratio",
    "humanlike_peak_time_ratio",
)
"""Metrics a ``compare`` entry may relate; the nested and derived ones are read by :meth:`.records.Metrics.value`."""
_SELECTOR_KEYS = ("k", "ke", "zeta", "target", "target_x", "target_y")
_RANGE_KEYS = {"target_x": 0, "target_y": 1}  # selector keys that take {min, max}: target coordinates
CHECK_KEYS = ("where", "claim", "regression", "convergence", "settling_time", "speed_settling_time", "speed_peaks", "overshoot",
              "path_deviation", "final_wrist_angle", "ellipsoid", "max_force", "energy_monotone", "range_of_motion",
              "physiological_force")
HUMAN_LIMITS = ("range_of_motion", "physiological_force")
"""Checks against the human arm (the FMU's thetaMin/thetaMax and Fmax, :mod:`.range_of_motion`): the
paper's arm has no such limits, so they flag a run, never fail it. Every scenario has them on every
run unless an entry names them (``true`` with a ``where``: those runs only; ``false``: none)."""
_BOUNDED = {  # check kind -> (metric, unit, what a bare number bounds)
    "speed_settling_time": ("speed_settling_time_s", "s", "max"),
    "speed_peaks": ("speed_peaks", "", "max"),
    "path_deviation.left": ("path_deviation_left_m", "m", "max"),
    "path_deviation.right": ("path_deviation_right_m", "m", "max"),
    "path_deviation.max": ("max_path_deviation_m", "m", "max"),
    "final_wrist_angle": ("final_wrist_angle_deg", "deg", "max"),
    "ellipsoid.minor_to_target_deg": ("ellipsoid_minor_to_target_deg", "deg", "max"),
    "ellipsoid.major_to_shoulder_deg": ("ellipsoid_major_to_shoulder_deg", "deg", "max"),
    "ellipsoid.axis_ratio": ("ellipsoid_axis_ratio", "", "max"),
    "ellipsoid.growth_to_peak_speed": ("ellipsoid_growth_to_peak_speed", "", "max"),
}
_ELLIPSOID_KEYS = ("minor_to_target_deg", "major_to_shoulder_deg", "axis_ratio", "growth_to_peak_speed")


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
class CheckOutcome:
    """What one :class:`Check` gave on one run; :meth:`to_dict` is its entry in ``summary.json``.

    Attributes:
        check: the check's kind (``max_force``, ``settling_time.x``, ``convergence``, ...).
        source: where the check is written: its field in the scenario file
            (``checks[1].settling_time.x``), or ``default.<kind>`` for a default check.
        passed: True or False, or None when the check does not apply to what the run did.
        status: ``pass``, ``fail``, ``not applicable`` (``notes["why"]`` says why) or, for a
            check against the human arm, ``flagged``.
        value: what the run gave, in the unit of ``limit``'s keys or ``notes["unit"]`` (None:
            the run has no such metric, or e.g. it never converged).
        limit: the bound it was held to, keys naming the side and the unit (``max_N``,
            ``tol_m``, ``min``, ``max``).
        claim: the paper's statement the check tests ("" if none): it flags, never fails.
        notes: the kind's own fields (``unit``, ``band_m``, ``meaning``, ``why``).
        regression: what of our own results the check holds ("" if not labelled).
    """

    check: str
    source: str
    passed: bool | None
    status: str
    value: object = None
    limit: Mapping[str, float] = field(default_factory=dict)
    claim: str = ""
    notes: Mapping[str, object] = field(default_factory=dict)
    regression: str = ""  # what of our own results the check holds (its entry's `regression` label)

    @property
    def flag_only(self) -> bool:
        """A claim's and a human-limit check's outcome flags; it never fails its run
        (:attr:`Check.flags_only`)."""
        return bool(self.claim) or self.check in HUMAN_LIMITS

    @property
    def message(self) -> str:
        """The outcome in one line: ``"checks[0].max_force: pass (value 23.6, limit max_N 52)"``."""
        limit = ", ".join(f"{k} {v:g}" if isinstance(v, (int, float)) else f"{k} {v}" for k, v in self.limit.items())
        value = f"{self.value:.4g}" if isinstance(self.value, float) else str(self.value)
        why = f": {self.notes['why']}" if "why" in self.notes else ""
        flag = ", flags only" if self.flag_only else ""
        return f"{self.source}: {self.status}{why} (value {value}, limit {limit or '-'}{flag})"

    def to_dict(self) -> dict:
        """The outcome's entry in ``summary.json``."""
        out = {"check": self.check, "source": self.source}
        if self.claim:
            out["claim"] = self.claim
        if self.flag_only:
            out["flag_only"] = True
        if self.regression:
            out["regression"] = self.regression
        out.update(limit=dict(self.limit), value=self.value, passed=self.passed)
        notes = {k: v for k, v in self.notes.items() if k != "why"}
        out.update(notes)
        # the order summary.json has always had: why before a pass/fail, after "not applicable"
        tail = [("status", self.status)] + ([("why", self.notes["why"])] if "why" in self.notes else [])
        out.update(tail if self.status == "not applicable" else tail[::-1])
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> "CheckOutcome":
        """The outcome of a ``summary.json`` check entry (:meth:`to_dict` read back)."""
        known = ("check", "source", "claim", "limit", "value", "passed", "status", "flag_only", "regression")
        return cls(check=d["check"], source=d["source"], passed=d["passed"], status=d["status"],
                   value=d.get("value"), limit=dict(d.get("limit") or {}), claim=d.get("claim", ""),
                   notes={k: v for k, v in d.items() if k not in known}, regression=d.get("regression", ""))


@dataclass(frozen=True)
class Check:
    """One pass/fail criterion on a single run, from a ``checks`` entry."""

    kind: str  # convergence | settling_time.x | settling_time.y | overshoot | max_force | energy_monotone |
    #            range_of_motion | physiological_force (HUMAN_LIMITS, flag only),
    #            or one of _BOUNDED: speed_settling_time | speed_peaks | path_deviation.{left,right,max} |
    #            final_wrist_angle (a {min, max} range)
    limit: Mapping[str, float]
    where: Selector
    source: str  # field path in the file, e.g. "checks[1].settling_time.x"; "default.<kind>" for a default check
    claim: str = ""  # the paper's claim the entry tests (its `claim` field), for the reproduction report
    regression: str = ""  # what of our own results the entry holds (its `regression` field)

    @property
    def flags_only(self) -> bool:
        """A claim check reports whether the paper's statement holds; it never fails a run (a claim
        we do not reproduce is a finding, shown by `reacharm reproduce`, not an error). A check
        against the human arm (:data:`HUMAN_LIMITS`) flags a reach no human makes, of a model that
        has no such limits: neither fails."""
        return bool(self.claim) or self.kind in HUMAN_LIMITS

    def applies(self, spec: RunSpec) -> bool:
        return self.where.matches(spec)

    def evaluate(self, result, run_metrics: Metrics) -> CheckOutcome:
        """Result of this check for one run (``result``: a :class:`reacharm.engines.RunResult`;
        ``run_metrics`` its metrics).

        ``passed`` is True or False, or None when the check does not apply to what the run did
        (``status`` says ``not applicable`` and why, e.g. energy monotonicity when every step
        saturates); None does not fail the run.
        """
        out: dict = {}
        if self.kind in _BOUNDED:
            value = run_metrics.value(_BOUNDED[self.kind][0])
            lo, hi = self.limit.get("min", -math.inf), self.limit.get("max", math.inf)
            # a speed settling time of None is "not settled within t_end": later than any bound inside
            # the run; any other None is a metric the run could not give (no ellipsoid logged): a fail
            late = value is None and self.kind == "speed_settling_time" and hi == math.inf
            passed = late or (value is not None and lo <= value <= hi)
            out.update(limit=dict(self.limit), value=value, passed=passed, unit=_BOUNDED[self.kind][1])
            if value is None and not late:
                out["why"] = "the run has no such metric (an ellipsoid check needs outputs.ellipsoids: true)"
        elif self.kind == "convergence":
            tol, after = self.limit["tol"], self.limit["after"]
            reached = metrics.convergence_time(result.time, result.x, result.target, tol)
            passed = reached is not None and reached <= after + 1e-12
            out.update(limit={"tol_m": tol, "from_s": after}, value=reached, passed=passed,
                       meaning=f"|x - x_d| <= {tol:g} m from t = {after:g} s on; value: since when")
        elif self.kind.startswith("settling_time."):
            axis = self.kind.split(".")[1]
            value = getattr(run_metrics.settling_time_s, axis)
            passed = value is not None and value <= self.limit["max"]
            out.update(limit={"max_s": self.limit["max"]}, value=value, passed=passed,
                       band_m=getattr(run_metrics.settling_band_m, axis))
        elif self.kind == "overshoot":
            value = run_metrics.overshoot_m
            out.update(limit={"max_m": self.limit["max"]}, value=value, passed=value <= self.limit["max"])
        elif self.kind == "max_force":
            value = run_metrics.max_force_N
            out.update(limit={"max_N": self.limit["max"]}, value=value, passed=value <= self.limit["max"])
        elif self.kind == "energy_monotone":
            e = run_metrics.energy_monotone
            out.update(limit={"tolerance_J": e.tolerance_J}, value=e.max_increase_J,
                       passed=e.value, meaning=e.tolerance_rule)
            if e.value is None:
                out["status"] = "not applicable"
                out["why"] = "every communication step has a saturated input: no interval to check"
        elif self.kind in HUMAN_LIMITS:
            out.update(_human_limits(self.kind, run_metrics.range_of_motion))
        else:  # pragma: no cover - the loader only builds the kinds above
            raise ValueError(self.kind)
        passed = None if out["passed"] is None else bool(out["passed"])
        status = out.pop("status", None) or ("pass" if passed else "fail")
        return CheckOutcome(self.kind, self.source, passed, status, out.pop("value"), out.pop("limit"), self.claim,
                            {k: v for k, v in out.items() if k != "passed"}, self.regression)


@dataclass(frozen=True)
class Comparison:
    """``metric(less) < factor * metric(than)`` for every target both selectors match.

    ``less`` selects one run per target, ``than`` one or more: the ``less`` run is compared
    with each of them, so ``less: {ke: 15}, than: {ke: [5, 10, 20]}`` says "ke = 15 is the
    smallest of the sweep". A metric that is None ("not settled within t_end") fails on the
    ``less`` side and passes on the ``than`` side (later than any settling time inside the run).
    """

    metric: str
    less: Selector
    than: Selector
    factor: float
    description: str
    source: str
    claim: str = ""  # the paper's statement the comparison tests: it flags, never fails (see Check.flags_only)

    def pairs(self, runs: Sequence[RunSpec]) -> list[tuple[RunSpec, RunSpec]]:
        by_target: dict[str, tuple[list, list]] = {}
        for spec in runs:
            slot = by_target.setdefault(spec.target_name, ([], []))
            if self.less.matches(spec):
                slot[0].append(spec)
            if self.than.matches(spec):
                slot[1].append(spec)
        return [(a[0], other) for a, b in by_target.values() if a for other in b if other is not a[0]]

    def evaluate(self, metrics_by_id: Mapping[str, Metrics | None], runs: Sequence[RunSpec]) -> list[ComparisonOutcome]:
        """One outcome per pair of runs (:meth:`pairs`), from the runs' metrics by run id (None: the
        run failed, and the pair fails)."""
        out = []
        for a, b in self.pairs(runs):
            ma, mb = metrics_by_id.get(a.run_id), metrics_by_id.get(b.run_id)
            va = None if ma is None else ma.value(self.metric)
            vb = None if mb is None else mb.value(self.metric)
            passed = ma is not None and mb is not None and va is not None and (vb is None or va < self.factor * vb)
            out.append(ComparisonOutcome(f"compare.{self.metric}", self.source, self.description, a.target_name,
                                         a.run_id, va, b.run_id, vb, self.factor, bool(passed), self.claim))
        return out


@dataclass(frozen=True)
class ComparisonOutcome:
    """What one :class:`Comparison` gave on one pair of runs; :meth:`to_dict` is its entry in
    ``summary.json``.

    Attributes:
        check: ``compare.<metric>`` (:data:`COMPARABLE_METRICS`).
        source: the entry in the scenario file (``compare[0]``).
        description: the comparison in words.
        target: the target both runs reach.
        less_run, less_value: the run that should give less, and its value (None: the run
            failed or has no such value, e.g. it never settled).
        than_run, than_value: the run it is compared with, and its value.
        factor: ``less_value < factor * than_value`` is what passes.
        passed: whether it did.
        claim: the paper's statement the comparison tests ("" if none): it flags, never fails.
    """

    check: str
    source: str
    description: str
    target: str
    less_run: str
    less_value: object
    than_run: str
    than_value: object
    factor: float
    passed: bool
    claim: str = ""

    @property
    def metric(self) -> str:
        return self.check[len("compare."):]

    @property
    def flag_only(self) -> bool:
        """A claim's comparison flags; it never fails its scenario."""
        return bool(self.claim)

    @property
    def message(self) -> str:
        """The outcome in one line, as ``reacharm run`` prints it."""
        def short(v):
            return "-" if v is None else f"{v:.4g}"

        verdict = "pass" if self.passed else "claim not held (flags, does not fail)" if self.flag_only else "FAIL"
        return (f"{self.check} [{self.target}] {self.less_run} = {short(self.less_value)} < {self.factor:g} x "
                f"{self.than_run} = {short(self.than_value)}: {verdict}")

    def to_dict(self) -> dict:
        out = {"check": self.check, "source": self.source, "description": self.description, "target": self.target,
               "less_run": self.less_run, "less_value": self.less_value, "than_run": self.than_run,
               "than_value": self.than_value, "factor": self.factor, "passed": self.passed}
        if self.claim:
            out.update(claim=self.claim, flag_only=True)
        return out

    @classmethod
    def from_dict(cls, d: Mapping) -> "ComparisonOutcome":
        """The outcome of a ``summary.json`` comparison entry (:meth:`to_dict` read back)."""
        return cls(d["check"], d["source"], d["description"], d["target"], d["less_run"], d["less_value"],
                   d["than_run"], d["than_value"], d["factor"], d["passed"], d.get("claim", ""))


def _human_limits(kind: str, rom: RangeOfMotion | None) -> dict:
    """The outcome fields of a :data:`HUMAN_LIMITS` check from the run's ``range_of_motion`` metric."""
    if rom is None:
        return {"limit": {}, "value": None, "passed": None, "status": "not applicable",
                "why": "the run's FMU declares no thetaMin, thetaMax and Fmax (rebuild it)"}
    if kind == "range_of_motion":
        out = {"limit": {j: [v.range_min_deg, v.range_max_deg] for j, v in rom.joints.items()},
               "value": rom.max_excursion_deg, "unit": "deg", "passed": not rom.outside,
               "meaning": "every joint inside [thetaMin, thetaMax] throughout; value: the largest excursion outside "
                          "(deg)" + (f", {rom.worst_joint}; {rom.time_outside_s:.3f} s outside in all"
                                     if rom.outside else "")}
    else:
        out = {"limit": {"max_ratio": 1.0}, "value": rom.max_force_ratio, "unit": "F/Fmax",
               "passed": not rom.over_Fmax, "muscle": rom.max_force_muscle,
               "meaning": f"every muscle force at most its Fmax; value: the largest F/Fmax, muscle "
                          f"{rom.max_force_muscle} (Fmax = {rom.max_force_muscle_Fmax_N:g} N)"}
    out["status"] = "pass" if out["passed"] else "flagged"  # a reach no human makes: a flag, not a failure
    return out


def counts_toward_pass(outcome) -> bool:
    """Whether a check or comparison outcome (a :class:`CheckOutcome`, a :class:`ComparisonOutcome`
    or an entry of summary.json) counts toward passing: a claim's does not (it flags)."""
    if isinstance(outcome, (CheckOutcome, ComparisonOutcome)):
        return not outcome.flag_only
    return not outcome.get("flag_only", False)


def _bounds(r: Reader, value, path: str, bare: str, integer: bool = False) -> dict[str, float]:
    """A limit: a bare number bounds ``bare`` ("max"), a mapping gives {min, max} (either may be left out)."""
    def num(v, p):
        if integer:
            return float(r.integer(v, p, minimum=0))
        return r.number(v, p)

    if not isinstance(value, dict):
        return {bare: num(value, path)}
    value = r.mapping(value, path, ("min", "max"))
    if not value:
        r.fail(path, "a number, or a range {min: ..., max: ...}", value)
    out = {k: num(v, f"{path}.{k}") for k, v in value.items()}
    if "min" in out and "max" in out and out["min"] > out["max"]:
        r.fail(f"{path}.max", f"a number >= min = {out['min']:g}", out["max"])
    return out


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
    named: set[str] = set()  # the HUMAN_LIMITS kinds an entry names
    for ci, entry in enumerate(entries):
        cpath = base or f"checks[{ci}]"
        entry = r.mapping(entry, cpath, CHECK_KEYS)
        if not set(entry) - {"where", "claim", "regression"}:
            r.fail(cpath, f"at least one of the checks {', '.join(CHECK_KEYS[3:])}", entry)
        if "claim" in entry and "regression" in entry:
            r.fail(f"{cpath}.regression", "", message="expected either a claim (the paper's statement, its limit "
                   "from the paper) or a regression label (a value of ours), not both")
        where = read_selector(r, entry.get("where", {}), f"{cpath}.where", targets)
        claim = r.string(entry.get("claim", ""), f"{cpath}.claim")
        label = {"claim": claim, "regression": r.string(entry.get("regression", ""), f"{cpath}.regression")}
        if not any(where.matches(spec) for spec in runs):
            r.fail(f"{cpath}.where", "", message="expected a selector matching at least one run, matched none "
                                                 "(the check would check nothing)")
        for kind, value in entry.items():
            p = f"{cpath}.{kind}"
            if kind in ("where", "claim", "regression"):
                continue
            if kind == "convergence":
                value = r.mapping(value, p, ("tol", "after"), required=("tol", "after"))
                limit = {"tol": r.number(value["tol"], f"{p}.tol", positive=True),
                         "after": r.number(value["after"], f"{p}.after", minimum=0)}
                out.append(Check(kind, limit, where, p, **label))
            elif kind in ("speed_settling_time", "speed_peaks", "final_wrist_angle"):
                out.append(Check(kind, _bounds(r, value, p, "max", integer=kind == "speed_peaks"), where, p, **label))
            elif kind == "ellipsoid":
                value = r.mapping(value, p, _ELLIPSOID_KEYS)
                if not value:
                    r.fail(p, f"a limit for one of {', '.join(_ELLIPSOID_KEYS)}", value)
                for key, limit in value.items():
                    out.append(Check(f"ellipsoid.{key}", _bounds(r, limit, f"{p}.{key}", "max"), where,
                                     f"{p}.{key}", **label))
            elif kind == "path_deviation":
                if not isinstance(value, dict):
                    value = {"max": value}
                value = r.mapping(value, p, ("left", "right", "max"))
                if not value:
                    r.fail(p, "a limit for left, right and/or max in metres", value)
                for side, limit in value.items():
                    out.append(Check(f"path_deviation.{side}", _bounds(r, limit, f"{p}.{side}", "max"), where,
                                     f"{p}.{side}", **label))
            elif kind == "settling_time":
                value = r.mapping(value, p, ("x", "y"))
                if not value:
                    r.fail(p, "a limit for x and/or y in seconds", value)
                for axis, limit in value.items():
                    out.append(Check(f"settling_time.{axis}",
                                     {"max": r.number(limit, f"{p}.{axis}", positive=True)}, where,
                                     f"{p}.{axis}", **label))
            elif kind in ("overshoot", "max_force"):
                out.append(Check(kind, {"max": r.number(value, p, minimum=0)}, where, p, **label))
            elif kind == "energy_monotone":
                if not isinstance(value, bool):
                    r.fail(p, "true or false", value)
                if value:
                    out.append(Check(kind, {}, where, p, **label))
            elif kind in HUMAN_LIMITS:
                if not isinstance(value, bool):
                    r.fail(p, "true or false (the check is on for every run by default; false turns it off)", value)
                if not value and "where" in entry:
                    r.fail(f"{cpath}.where", "", message=f"expected no where with {kind}: false (false turns "
                           f"the default check off for every run; {kind}: true with a where checks only those)")
                named.add(kind)
                if value:
                    out.append(Check(kind, {}, where, p, **label))
    # the human-arm checks are on for every run unless the file names them
    out += [Check(kind, {}, Selector({}), f"default.{kind}") for kind in HUMAN_LIMITS if kind not in named]
    return out


def read_comparisons(r: Reader, compares, targets, runs) -> list[Comparison]:
    if not isinstance(compares, list):
        r.fail("compare", "a list of comparisons", compares)
    out = []
    for ci, entry in enumerate(compares):
        p = f"compare[{ci}]"
        entry = r.mapping(entry, p, ("metric", "less", "than", "factor", "description", "claim"),
                          required=("metric", "less", "than"))
        metric = entry["metric"]
        if metric not in COMPARABLE_METRICS:
            r.fail(f"{p}.metric", f"one of {', '.join(COMPARABLE_METRICS)}", metric)
        cmp = Comparison(
            metric=metric,
            less=read_selector(r, entry["less"], f"{p}.less", targets),
            than=read_selector(r, entry["than"], f"{p}.than", targets),
            factor=r.number(entry.get("factor", 1.0), f"{p}.factor", positive=True),
            description=r.string(entry.get("description", entry.get("claim", "")), f"{p}.description"),
            source=p,
            claim=r.string(entry.get("claim", ""), f"{p}.claim"),
        )
        for side in ("less", "than"):
            sel = getattr(cmp, side)
            counts: dict[str, int] = {}
            for spec in runs:
                if sel.matches(spec):
                    counts[spec.target_name] = counts.get(spec.target_name, 0) + 1
            if side == "less" and (not counts or any(c != 1 for c in counts.values())):
                r.fail(f"{p}.{side}", "a selector matching exactly one run per target",
                       message=f"expected a selector matching exactly one run per target, "
                               f"matched {counts or 'none'}")
            if side == "than" and not counts:
                r.fail(f"{p}.{side}", "a selector matching at least one run per target",
                       message="expected a selector matching at least one run, matched none")
        if not cmp.pairs(runs):
            r.fail(p, "selectors sharing at least one target", message="the two selectors share no target")
        out.append(cmp)
    return out
