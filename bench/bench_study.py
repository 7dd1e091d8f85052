"""Benchmark (issue 18): parameter studies of many reaches, against the fair baseline of the same reaches.

Every figure is measured in this run and printed beside its goal:

- a study of 256 reaches of 5 s (a Latin hypercube over k, ke and zeta at the middle-range
  target, metrics only: no V monitor, no ellipsoids, no figures) through ``reacharm study
  --no-plots`` with ``--jobs 1`` and ``--jobs 2``, each in a fresh process: the speed-up
  (goal >= 1.8x on >= 200 runs);
- the same design with 1,000 reaches through ``reacharm study --jobs 2``, on both engines,
  against the fair baseline (bench/fair_baseline.py, its fastest scipy method) simulating as
  many reaches on the 2 cores (its time per reach, measured on a random subset of the study's
  own reaches, times the reaches, over 2);
- a study of 10,000 reaches of 2 s on the fmu engine, ``--jobs 2``: its rows reach the disk
  while it runs (``study.partial.csv``, watched as it grows; ``study.csv`` is written in sample
  order at the end), and the largest process's peak resident memory (goal: under 1 GB).

    .venv/bin/python bench/bench_study.py [--quick] [--json]    (~4 min; --quick: 1,000 -> 300, 10,000 -> 2,000)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(HERE))

import fair_baseline as fair  # noqa: E402

GOALS = {"jobs2_speedup": 1.8, "jobs2_min_runs": 200, "peak_rss_mb": 1024.0}
MIDDLE = (-0.40, 0.20)
FAIR_SUBSET = 40  # reaches of the study the fair baseline simulates to measure its time per reach


def study_file(tmp: Path, name: str, samples: int, t_end: float) -> Path:
    """A Latin-hypercube study of ``samples`` reaches to the middle-range target, metrics only."""
    path = tmp / f"{name}.yaml"
    path.write_text(f"""\
name: {name}
description: bench_study.py, {samples} reaches of {t_end:g} s, metrics only
controller: {{k: 10, ke: 25, zeta: 0}}
targets:
  points: {{middle: [{MIDDLE[0]}, {MIDDLE[1]}]}}
simulation: {{t_end: {t_end}, dt: 0.001, tolerance: 1.0e-6}}
outputs: {{ellipsoids: false, lyapunov: false}}
study:
  design: lhs
  samples: {samples}
  seed: 1
  parameters:
    k: {{min: 5, max: 20}}
    ke: {{min: 5, max: 30}}
    zeta: {{min: 0, max: 1}}
  analyse: [settling_time_x, settling_time_y]
""")
    return path


def reacharm_study(path: Path, out: Path, *args, watch: Path | None = None) -> dict:
    """``reacharm study`` in a fresh process: wall time, and (``watch``) the bytes of that file
    seen while the command was still running."""
    seen = []
    stop = threading.Event()

    def poll():
        while not stop.wait(0.5):
            try:
                seen.append(watch.stat().st_size)
            except OSError:
                pass

    thread = threading.Thread(target=poll, daemon=True) if watch is not None else None
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "reacharm", "study", str(path), "--out", str(out), "--no-plots",
                             *map(str, args)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if thread is not None:
        thread.start()
    _, err = proc.communicate()
    wall = time.perf_counter() - t0
    stop.set()
    if proc.returncode != 0:
        raise SystemExit(f"reacharm study {path.name} failed ({proc.returncode}):\n{err}")
    return {"wall_s": wall, "sizes_while_running": sorted(set(seen))}


def fair_per_reach(path: Path, method: str) -> float:
    """The fair baseline's mean time per reach over a random subset of the study's reaches."""
    from reacharm import api
    from reacharm.experiments.studies import plan

    study = plan(api.load_scenario(path))
    rng = np.random.default_rng(0)
    specs = [study.tasks[i].spec for i in rng.choice(len(study.tasks), size=min(FAIR_SUBSET, len(study.tasks)),
                                                         replace=False)]
    return float(np.mean([fair.simulate(s.target, k=s.k, ke=s.ke, zeta=s.zeta, t_end=s.t_end, dt=s.dt,
                                        method=method)["wall_s"] for s in specs]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="300 and 2,000 reaches instead of 1,000 and 10,000")
    ap.add_argument("--json", action="store_true", help="also write bench/out/bench_study.json")
    args = ap.parse_args(argv)
    from reacharm import compiler

    compiler.ensure_fmu("MusculoskeletalArm")
    compiler.ensure_fmu("ClosedLoopReach")
    method, method_times = fair.fastest_method()
    n_big, n_huge = (300, 2000) if args.quick else (1000, 10000)
    load = os.getloadavg()[0]
    out: dict = {"fair_method": method, "fair_method_times_s": method_times, "load_average_before": load}
    with tempfile.TemporaryDirectory(prefix="bench-study-") as tmp:
        tmp = Path(tmp)
        # ---- --jobs 1 against --jobs 2
        f256 = study_file(tmp, "study256", 256, 5.0)
        j1 = reacharm_study(f256, tmp / "j1", "--jobs", "1")["wall_s"]
        j2 = reacharm_study(f256, tmp / "j2", "--jobs", "2")["wall_s"]
        same = (tmp / "j1" / "study256" / "study.csv").read_bytes() == (tmp / "j2" / "study256" / "study.csv").read_bytes()
        out["jobs"] = {"runs": 256, "jobs1_s": j1, "jobs2_s": j2, "speedup": j1 / j2, "identical_rows": same}
        print(f"  ... jobs: {j1:.1f} s / {j2:.1f} s", file=sys.stderr)
        # ---- 1,000 reaches on both engines, against the fair baseline on 2 cores
        fbig = study_file(tmp, "study_big", n_big, 5.0)
        fair_s = fair_per_reach(fbig, method)
        out["big"] = {"runs": n_big, "fair_per_reach_s": fair_s, "fair_on_2_cores_s": fair_s * n_big / 2}
        for engine in ("python", "fmu"):
            r = reacharm_study(fbig, tmp / f"big_{engine}", "--jobs", "2", "--engine", engine)
            out["big"][engine] = {"wall_s": r["wall_s"], "reaches_per_s": n_big / r["wall_s"],
                                  "vs_fair": out["big"]["fair_on_2_cores_s"] / r["wall_s"]}
            print(f"  ... {n_big} reaches, {engine} engine: {r['wall_s']:.1f} s", file=sys.stderr)
        # ---- 10,000 reaches: streamed rows, peak memory
        fhuge = study_file(tmp, "study_huge", n_huge, 2.0)
        before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
        r = reacharm_study(fhuge, tmp / "huge", "--jobs", "2", "--engine", "fmu",
                           watch=tmp / "huge" / "study_huge" / "study.partial.csv")
        peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # the largest child so far
        rows = sum(1 for _ in (tmp / "huge" / "study_huge" / "study.csv").open()) - 1
        out["huge"] = {"runs": n_huge, "wall_s": r["wall_s"], "rows": rows,
                       "sizes_while_running": r["sizes_while_running"],
                       "final_bytes": (tmp / "huge" / "study_huge" / "study.csv").stat().st_size,
                       "peak_rss_mb": peak_kb / 1024, "peak_rss_mb_before": before / 1024}

    def verdict(ok):
        return "met" if ok else "NOT met"

    j, b, h = out["jobs"], out["big"], out["huge"]
    partial = [size for size in h["sizes_while_running"] if 0 < size < h["final_bytes"]]
    print(f"fair baseline: {method} ({', '.join(f'{m} {t:.3f} s' for m, t in method_times.items())} per 5 s reach); "
          f"load average before: {load:.2f}; {os.cpu_count()} cores")
    print(f"\nstudy of {j['runs']} reaches of 5 s, metrics only, `reacharm study --no-plots`: --jobs 1 {j['jobs1_s']:.1f} s, "
          f"--jobs 2 {j['jobs2_s']:.1f} s: {j['speedup']:.2f}x (goal >= {GOALS['jobs2_speedup']:g}x on >= "
          f"{GOALS['jobs2_min_runs']} runs: {verdict(j['speedup'] >= GOALS['jobs2_speedup'])}); rows identical: "
          f"{'yes' if j['identical_rows'] else 'NO'}")
    print(f"\nstudy of {b['runs']} reaches of 5 s, metrics only, --jobs 2; fair baseline {b['fair_per_reach_s']:.4f} s per "
          f"reach ({FAIR_SUBSET} of the study's reaches), {b['fair_on_2_cores_s']:.1f} s for all of them on 2 cores")
    for engine in ("python", "fmu"):
        e = b[engine]
        print(f"  {engine} engine: {e['wall_s']:.1f} s, {e['reaches_per_s']:.1f} reaches per s: {e['vs_fair']:.2f}x the fair baseline")
    print(f"\nstudy of {h['runs']} reaches of 2 s, fmu engine, --jobs 2: {h['wall_s']:.1f} s; {h['rows']} rows in study.csv "
          f"(study.partial.csv seen at {len(partial)} sizes below study.csv's {h['final_bytes'] / 1e6:.2f} MB while the study ran, the "
          f"smallest {min(partial, default=0) / 1e6:.2f} MB: streamed {verdict(bool(partial))}); peak resident memory "
          f"of the largest process "
          f"{h['peak_rss_mb']:.0f} MB (goal < {GOALS['peak_rss_mb']:g} MB: {verdict(h['peak_rss_mb'] < GOALS['peak_rss_mb'])})")
    if args.json:
        d = HERE / "out"
        d.mkdir(exist_ok=True)
        (d / "bench_study.json").write_text(json.dumps({"machine": platform.platform(),
                                                        "python": platform.python_version(), "goals": GOALS, **out},
                                                       indent=2) + "\n")
        print(f"wrote {d / 'bench_study.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
