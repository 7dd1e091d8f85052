"""Is a results file there, complete and ours? What ``report`` and ``reproduce`` ask before reading.

Each function returns what is wrong with a file in a few words (None: nothing), so that a
page can name the file and mark what it could not show instead of crashing on a results
directory that was tampered with, cut short or copied from elsewhere: a missing file, a
gzip stream or a numpy archive cut in half, a CSV whose header is not a run's, an archive
without a run's arrays or with arrays of the wrong shape, fewer samples than the run's
``t_end / dt``, a JSON document that is not a summary. Run and ellipsoid files are checked
by their suffix: ``.npz`` (:func:`npz_problem`) or gzip CSV (:func:`csv_problem`).
"""

from __future__ import annotations

import csv
import gzip
import json
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .results import CSV_COLUMNS, ELLIPSOID_ARRAYS, ELLIPSOID_COLUMNS, RUN_ARRAYS

__all__ = ["csv_problem", "npz_problem", "run_file_problem", "ellipsoid_file_problem", "read_json",
           "summary_problem"]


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


def npz_problem(path: Path, arrays: Mapping[str, tuple[int, ...]], rows: int | None = None) -> str | None:
    """What is wrong with the numpy archive ``path`` that should hold ``arrays`` (name -> the
    shape of one sample), floats, each with the same number of samples (``rows``, if given),
    or None. Every array is read, so that a damaged member (its CRC) is found here."""
    path = Path(path)
    if not path.is_file():
        return "missing"
    shapes = {}
    try:
        with zipfile.ZipFile(path) as z:
            names = [n[:-len(".npy")] for n in z.namelist() if n.endswith(".npy")]
            missing = [n for n in arrays if n not in names]
            if missing:
                return (f"not a reacharm file of this kind: it has no array {', '.join(missing)} "
                        f"(its arrays: {', '.join(names[:6]) or '(none)'})")
            for name in names:
                with z.open(name + ".npy") as f:
                    a = np.lib.format.read_array(f, allow_pickle=False)
                    f.read()  # to the end of the member: its CRC is checked there
                shapes[name] = (a.shape, a.dtype.kind)
    except (zipfile.BadZipFile, EOFError, zlib.error) as e:
        return f"truncated or not a numpy archive ({e})"
    except ValueError as e:  # a member that is not an .npy array, or one that holds objects
        return f"not a reacharm file of this kind: {e}"
    except (OSError, UnicodeDecodeError) as e:
        return f"unreadable ({e})"
    for name, sample in arrays.items():
        shape, kind = shapes[name]
        if kind != "f" or len(shape) != 1 + len(sample) or tuple(shape[1:]) != tuple(sample):
            want = ", ".join(["samples", *map(str, sample)]) + ("," if not sample else "")
            return f"not a reacharm file of this kind: array {name} of shape {shape}, expected ({want}) floats"
    lengths = {name: shape[0] for name, (shape, _) in shapes.items() if shape}
    if len(set(lengths.values())) > 1:
        return f"arrays of different lengths ({', '.join(f'{k} {n}' for k, n in lengths.items())}; cut short?)"
    if rows is not None and lengths["time"] != rows:
        return f"{lengths['time']} samples, expected {rows} (cut short?)"
    return None


def _expected_rows(entry: dict | None) -> int | None:
    sim = (entry or {}).get("simulation") or {}
    if isinstance(sim.get("t_end"), (int, float)) and isinstance(sim.get("dt"), (int, float)) and sim["dt"] > 0:
        return round(sim["t_end"] / sim["dt"]) + 1
    return None


def run_file_problem(path: Path, entry: dict | None = None) -> str | None:
    """:func:`npz_problem` or :func:`csv_problem` of a run file, by its suffix; ``entry`` (its
    summary entry) gives the expected samples."""
    if Path(path).suffix == ".npz":
        return npz_problem(path, RUN_ARRAYS, _expected_rows(entry))
    return csv_problem(path, CSV_COLUMNS, _expected_rows(entry))


def ellipsoid_file_problem(path: Path) -> str | None:
    if Path(path).suffix == ".npz":
        return npz_problem(path, ELLIPSOID_ARRAYS)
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
