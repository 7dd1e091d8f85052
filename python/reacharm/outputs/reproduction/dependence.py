"""How a verdict depends on what the paper does not state: the shipped studies, claim by claim.

A study (``reacharm study``, scenarios/study_*.yaml) runs a paper scenario's sweep once per
sample of the parameters the paper leaves open (the rest-length scale, the settling band,
...). Each claim that knows how to test itself on a set of run metrics (``Claim.holds``) is
evaluated on every sample, and the page states, computed from those outcomes, in which
region of each parameter the claim holds, or that it holds nowhere (or everywhere) in the
range tried.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .verdicts import Claim, Missing

__all__ = ["StudySamples", "load_studies", "dependence", "region_text"]


@dataclass
class StudySamples:
    """The samples of one study: parameter values and the run metrics by run id of each."""

    name: str
    scenario: str  # the study's scenario name
    parameters: dict[str, dict]  # name -> {"min", "max", "base", "scale"}
    samples: list[tuple[dict[str, float], dict[str, dict] | None, str]] = field(default_factory=list)
    problem: str = ""  # why the study could not be read, if it could not

    def varied_alone(self, name: str) -> list[tuple[float, Mapping[str, dict]]]:
        """(value, metrics) of the completed samples in which only ``name`` differs from the base point."""
        out = []
        for values, M, status in self.samples:
            if M is None or status != "ok":
                continue
            others = all(_close(values.get(p), spec.get("base")) for p, spec in self.parameters.items() if p != name)
            if others:
                out.append((float(values[name]), M))
        return sorted(out, key=lambda vm: vm[0])


def _close(a, b) -> bool:
    if a is None or b is None:
        return a is b
    return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)


def _unflatten(row: Mapping[str, str], run_ids: Sequence[str]) -> dict[str, dict]:
    """Nested metrics per run id from the flat columns ``<run id>.<metric>[.<key>...]`` of a row."""
    out: dict[str, dict] = {}
    for col, text in row.items():
        rid, dot, path = col.partition(".")
        if not dot or rid not in run_ids:
            continue
        node = out.setdefault(rid, {})
        keys = path.split(".")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = _value(text)
    return out


def _value(text):
    if text in ("", "None", "nan"):
        return None
    if text in ("True", "False", "true", "false"):
        return text in ("True", "true")
    try:
        v = float(text)
    except (TypeError, ValueError):
        return text
    return int(v) if v.is_integer() and "." not in text and "e" not in text.lower() else v


def _run_ids(columns: Sequence[str], skip: set[str]) -> set[str]:
    """The run ids of a study table: the prefixes of its ``<run id>.<metric>`` columns."""
    return {c.partition(".")[0] for c in columns
            if "." in c and c not in skip and not c.startswith(("compare[", "checks["))}


def load_studies(results_dir: Path) -> list[StudySamples]:
    """Every study in ``results_dir`` (``<study>/study.json`` and ``study.csv`` of ``reacharm study``)."""
    out = []
    for meta in sorted(Path(results_dir).glob("*/study.json")):
        try:
            doc = json.loads(meta.read_text())
            raw = doc.get("parameters", [])
            params = {p["name"]: dict(p) for p in raw} if isinstance(raw, list) else {k: dict(v) for k, v in raw.items()}
        except (OSError, ValueError, TypeError, KeyError, AttributeError) as e:
            out.append(StudySamples(meta.parent.name, "", {}, problem=f"{meta}: unreadable ({e})"))
            continue
        study = StudySamples(meta.parent.name, str(doc.get("scenario", "")), params)
        table = meta.parent / "study.csv"
        try:
            with table.open(newline="") as f:
                reader = csv.DictReader(f)
                ids = _run_ids(reader.fieldnames or [], set(params))
                for row in reader:
                    values = {p: _value(row.get(p)) for p in params}
                    status = row.get("status") or "ok"
                    study.samples.append((values, _unflatten(row, ids) if status == "ok" else None, status))
        except (OSError, csv.Error, UnicodeDecodeError) as e:
            study.problem = f"{table}: unreadable ({e})"
        out.append(study)
    return out


def _segments(points: Sequence[tuple[float, bool]]) -> list[tuple[float, float]]:
    """The runs of consecutive True values, as (first, last) parameter values."""
    out, start, prev = [], None, None
    for value, ok in points:
        if ok and start is None:
            start = value
        if not ok and start is not None:
            out.append((start, prev))
            start = None
        prev = value
    if start is not None:
        out.append((start, prev))
    return out


def region_text(name: str, points: Sequence[tuple[float, bool]], base=None) -> str:
    """One sentence, from the outcomes: where along ``name`` the claim holds."""
    if not points:
        return f"{name}: no completed sample"
    lo, hi = points[0][0], points[-1][0]
    tried = f"{name} = {lo:.3g} ... {hi:.3g}, {len(points)} values tried"
    held = [v for v, ok in points if ok]
    at_base = next((ok for v, ok in points if base is not None and _close(v, base)), None)
    base_text = "" if at_base is None else f"; at our default {base:.3g} it {'holds' if at_base else 'does not'}"
    if not held:
        return f"holds nowhere in {tried}{base_text}"
    if len(held) == len(points):
        return f"holds everywhere in {tried}"
    parts = [f"at {a:.3g}" if a == b else f"from {a:.3g} to {b:.3g}" for a, b in _segments(points)]
    return f"holds for {name} {' and '.join(parts)} ({tried}){base_text}"


def dependence(claim: Claim, studies: Sequence[StudySamples]) -> list[dict]:
    """For each study that has the claim's runs and each parameter it varies alone: the outcomes of
    ``claim`` along that parameter (a study without the runs the claim reads gives none)."""
    if claim.holds is None:
        return []
    rows = []
    for study in studies:
        if study.problem:
            continue
        for name, spec in study.parameters.items():
            points = []
            for value, M in study.varied_alone(name):
                try:
                    points.append((value, bool(claim.holds(M))))
                except (Missing, KeyError, TypeError, ValueError):
                    continue  # a sample without what this claim needs
            if len(points) > 1:
                rows.append({"study": study.name, "parameter": name, "points": points,
                             "text": region_text(name, points, spec.get("base"))})
    return rows
