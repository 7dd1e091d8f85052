"""Compare the summary.json files of two results directories, number by number.

    python tests/compare_summaries.py REFERENCE_DIR NEW_DIR [--rtol 1e-9] [--atol 1e-12]

Every scenario directory of REFERENCE_DIR must be in NEW_DIR with the same runs, the same
check outcomes and the same numbers within the tolerances. Fields that record when, where
or how fast the runs went (``created``, ``file``, ``fmu``, ``wall_time_s``) are not
compared. Exit code 0 when everything agrees, 1 otherwise (each difference is printed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

IGNORED = {"created", "file", "fmu", "wall_time_s", "reacharm_version"}


def differences(ref, new, rtol: float, atol: float, path: str = "") -> list[str]:
    """Every place where ``new`` differs from ``ref`` (numbers within rtol/atol count as equal)."""
    if isinstance(ref, dict) and isinstance(new, dict):
        out = []
        for key in ref:
            if key in IGNORED:
                continue
            if key not in new:
                out.append(f"{path}.{key}: missing")
                continue
            out += differences(ref[key], new[key], rtol, atol, f"{path}.{key}")
        return out
    if isinstance(ref, list) and isinstance(new, list):
        if len(ref) != len(new):
            return [f"{path}: {len(ref)} entries, now {len(new)}"]
        return [d for i, (a, b) in enumerate(zip(ref, new)) for d in differences(a, b, rtol, atol, f"{path}[{i}]")]
    if isinstance(ref, bool) or isinstance(new, bool) or not isinstance(ref, (int, float)) \
            or not isinstance(new, (int, float)):
        return [] if ref == new else [f"{path}: {ref!r} -> {new!r}"]
    if math.isclose(ref, new, rel_tol=rtol, abs_tol=atol):
        return []
    return [f"{path}: {ref!r} -> {new!r}"]


def compare_dirs(ref_dir: Path, new_dir: Path, rtol: float = 1e-9, atol: float = 1e-12) -> list[str]:
    out = []
    summaries = sorted(Path(ref_dir).glob("*/summary.json"))
    if not summaries:
        return [f"{ref_dir}: no */summary.json"]
    for ref in summaries:
        new = Path(new_dir) / ref.parent.name / "summary.json"
        if not new.is_file():
            out.append(f"{ref.parent.name}: no {new}")
            continue
        out += [f"{ref.parent.name}{d}" for d in differences(json.loads(ref.read_text()),
                                                              json.loads(new.read_text()), rtol, atol)]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("reference", type=Path)
    p.add_argument("new", type=Path)
    p.add_argument("--rtol", type=float, default=1e-9)
    p.add_argument("--atol", type=float, default=1e-12)
    args = p.parse_args(argv)
    diffs = compare_dirs(args.reference, args.new, args.rtol, args.atol)
    for d in diffs:
        print(d)
    n = len(list(args.reference.glob("*/summary.json")))
    print(f"{n} scenario(s) compared: {'identical within tolerance' if not diffs else f'{len(diffs)} difference(s)'}")
    return 0 if not diffs else 1


if __name__ == "__main__":
    sys.exit(main())
