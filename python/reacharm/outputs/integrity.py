"""Is a results file there, complete and ours? What ``report`` and ``reproduce`` ask before reading.

Each function returns what is wrong with a file in a few words (None: nothing), so that a
page can name the file and mark what it could not show instead of crashing on a results
directory that was tampered with, cut short or copied from elsewhere: a missing file, a
gzip stream cut in half, a CSV whose header is not a run's, fewer rows than the run's
``t_end / dt``, a JSON document that is not a summary.
"""

from __future__ import annotations

import csv
import gzip
import json
import zlib
from collections.abc import Sequence
from pathlib import Path

from .results import CSV_COLUMNS, ELLIPSOID_COLUMNS

__all__ = ["csv_problem", "run_file_problem", "ellipsoid_file_problem", "read_json", "summary_problem"]


def csv_problem(path: Path, columns: Sequence[str], rows: int | None = None) -> str | None:
    """What is wrong with the gzip CSV ``path`` that should start with ``columns`` (and hold
    ``rows`` data rows), or None."""
    path = Path(path)
    if not path.is_file():
        return "missing"
    try:
        with gzip.open(path, "rt", newline="") as f:
            header = next(csv.reader([f.readline()]), [])
            n = sum(1 for line in f if line.strip())
    except (EOFError, gzip.BadGzipFile, zlib.error) as e:
        return f"truncated or not a gzip file ({e})"
    except (OSError, UnicodeDecodeError) as e:
        return f"unreadable ({e})"
    if list(header[:len(columns)]) != list(columns):
        return f"not a reacharm file of this kind: its columns start {', '.join(header[:4]) or '(none)'}"
    if rows is not None and n != rows:
        return f"{n} data rows, expected {rows} (cut short?)"
    return None


def run_file_problem(path: Path, entry: dict | None = None) -> str | None:
    """:func:`csv_problem` of a run file; ``entry`` (its summary entry) gives the expected rows."""
    sim = (entry or {}).get("simulation") or {}
    rows = None
    if isinstance(sim.get("t_end"), (int, float)) and isinstance(sim.get("dt"), (int, float)) and sim["dt"] > 0:
        rows = round(sim["t_end"] / sim["dt"]) + 1
    return csv_problem(path, CSV_COLUMNS, rows)


def ellipsoid_file_problem(path: Path) -> str | None:
    return csv_problem(path, ELLIPSOID_COLUMNS)


def read_json(path: Path) -> tuple[object | None, str | None]:
    """The JSON document in ``path`` and None, or None and what is wrong."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8")), None
    except FileNotFoundError:
        return None, "missing"
    except (OSError, UnicodeDecodeError) as e:
        return None, f"unreadable ({e})"
    except json.JSONDecodeError as e:
        return None, f"not valid JSON ({e}; cut short?)"


def summary_problem(doc, scenario: str | None = None) -> str | None:
    """What keeps ``doc`` from being a summary.json of ``reacharm run`` (of ``scenario``), or None."""
    if not isinstance(doc, dict) or not isinstance(doc.get("runs"), list) or not isinstance(doc.get("scenario"), str):
        return "not a summary of `reacharm run` (expected an object with 'scenario' and 'runs')"
    if not all(isinstance(r, dict) and isinstance(r.get("id"), str) for r in doc["runs"]):
        return "not a summary of `reacharm run`: a run without an 'id'"
    if scenario is not None and doc["scenario"] != scenario:
        return f"the summary of scenario {doc['scenario']!r}, not of {scenario!r}"
    return None
