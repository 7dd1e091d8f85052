"""The numbers of ``reacharm run`` results, as a compact digest, and their comparison.

    python tests/compare_summaries.py digest RESULTS_DIR > tests/data/reference_metrics.json
    python tests/compare_summaries.py compare REFERENCE NEW [--rtol 1e-9] [--atol 1e-12]

A digest holds, per scenario and run, the status, the check outcomes and every number of
the metrics, the Lyapunov and the ellipsoid summaries (for target grids only the main
metrics, to stay small), and the comparisons. REFERENCE and NEW are results directories or
digest files. ``compare`` prints every difference beyond the tolerances and exits 1 if there
is one. tests/data/reference_metrics.json is the digest of every shipped scenario; a change
that moves a number on purpose regenerates it (and says so in its commit).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

GRID_METRICS = ("final_error_m", "settling_time_s", "overshoot_m", "max_force_N", "peak_speed_mps")


def _numbers(obj):
    """Only the numbers, booleans and None of a nested summary (strings describe rules)."""
    if isinstance(obj, dict):
        out = {k: _numbers(v) for k, v in obj.items() if not isinstance(v, str)}
        return {k: v for k, v in out.items() if v != {}}
    if isinstance(obj, list):
        return [_numbers(v) for v in obj]
    return obj


def digest_summary(summary: dict) -> dict:
    grid = len(summary["runs"]) > 60  # a workspace sweep: keep it small
    runs = {}
    for r in summary["runs"]:
        m = r.get("metrics")
        entry = {"status": r["status"], "passed": r["passed"]}
        if not grid:
            entry["checks"] = {c["source"]: c["passed"] for c in r.get("checks", [])}
        if m is not None:
            entry["metrics"] = _numbers({k: m[k] for k in GRID_METRICS} if grid else m)
        if not grid:
            entry["lyapunov"] = _numbers(r.get("lyapunov"))
            entry["ellipsoid"] = _numbers(r.get("ellipsoid"))
        runs[r["id"]] = entry
    comparisons = [{"source": c["source"], "target": c["target"], "less": c["less_value"],
                    "than": c["than_value"], "passed": c["passed"]} for c in summary.get("comparisons", [])]
    return {"runs": runs, "comparisons": comparisons, "passed": summary["passed"]}


def digest(results_dir: Path) -> dict:
    out = {}
    for p in sorted(Path(results_dir).glob("*/summary.json")):
        if not p.parent.name.startswith("."):
            out[p.parent.name] = digest_summary(json.loads(p.read_text()))
    return out


def _load(source: Path) -> dict:
    source = Path(source)
    return json.loads(source.read_text()) if source.is_file() else digest(source)


def differences(ref, new, rtol: float = 1e-9, atol: float = 1e-12, path: str = "") -> list[str]:
    """Every place where ``new`` differs from ``ref`` (numbers within rtol/atol count as equal)."""
    if isinstance(ref, dict) and isinstance(new, dict):
        out = [f"{path}.{k}: missing" for k in ref if k not in new]
        return out + [d for k in ref if k in new for d in differences(ref[k], new[k], rtol, atol, f"{path}.{k}")]
    if isinstance(ref, list) and isinstance(new, list):
        if len(ref) != len(new):
            return [f"{path}: {len(ref)} entries, now {len(new)}"]
        return [d for i, (a, b) in enumerate(zip(ref, new)) for d in differences(a, b, rtol, atol, f"{path}[{i}]")]
    numbers = (int, float)
    if isinstance(ref, bool) or isinstance(new, bool) or not isinstance(ref, numbers) or not isinstance(new, numbers):
        return [] if ref == new else [f"{path}: {ref!r} -> {new!r}"]
    return [] if math.isclose(ref, new, rel_tol=rtol, abs_tol=atol) else [f"{path}: {ref!r} -> {new!r}"]


def compare(reference, new, rtol: float = 1e-9, atol: float = 1e-12, scenarios=None) -> list[str]:
    """Differences between two digests (or results directories), for ``scenarios`` (default: all of the reference)."""
    ref = reference if isinstance(reference, dict) else _load(reference)
    got = new if isinstance(new, dict) else _load(new)
    names = scenarios or list(ref)
    out = []
    for name in names:
        if name not in got:
            out.append(f"{name}: missing")
            continue
        out += [f"{name}{d}" for d in differences(ref[name], got[name], rtol, atol)]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("digest")
    d.add_argument("results", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("reference", type=Path)
    c.add_argument("new", type=Path)
    c.add_argument("--rtol", type=float, default=1e-9)
    c.add_argument("--atol", type=float, default=1e-12)
    args = p.parse_args(argv)
    if args.command == "digest":
        print(json.dumps(digest(args.results), indent=1, sort_keys=True))
        return 0
    diffs = compare(args.reference, args.new, args.rtol, args.atol)
    for line in diffs:
        print(line)
    print(f"{'identical within tolerance' if not diffs else f'{len(diffs)} difference(s)'}")
    return 0 if not diffs else 1


if __name__ == "__main__":
    sys.exit(main())
