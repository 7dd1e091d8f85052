"""Benchmark (issue 18, "cheap runs"): the per-run work outside the engine, and start-up.

Measured here, each beside its goal:

- per-run work outside the engine, one 5 s middle-range reach (k = 10, ke = 25) on each
  engine, part by part: the metrics, the checks of a scenario (the default checks and the
  paper files' kinds), the V monitor (Eq. 29), the run file rendered and written atomically
  into a directory (.npz, the default, and the gzip CSV of ``--csv`` for comparison), and the
  run's summary entry with its share of writing ``summary.json``; against the engine's own time for
  the same reach: goal at most 1/4 (the sum over the engine);
- the same through the API as ``reacharm run -j 1 --no-plots`` runs it (``reacharm.run`` with
  ``out_dir``, in this process): the wall time of 7 reaches minus that of 1, over 6, less
  the engines' own time of those 6 reaches (each outcome's ``wall_time_s``), against that
  engine time: goal at most 1/4;
- run file bytes per 5 s reach in each format;
- start-up: ``python -m reacharm.cli --help`` and ``python -m reacharm.cli run`` of one 0.1 s
  reach with ``--no-plots`` (fresh processes, best of a few), and which of the heavy optional
  modules (matplotlib, pandas, SALib, dask, distributed, scipy, control, casadi, pymoca) each
  imports: goal none that the command does not use (``run`` reads casadi's and pymoca's
  versions: they are part of the fingerprint that says whether the default FMUs are stale).

    .venv/bin/python bench/bench_runs.py [--quick] [--json]     (~1 min; --quick ~20 s)
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "python"))

import reacharm  # noqa: E402
from reacharm import compiler  # noqa: E402
from reacharm.analysis import lyapunov  # noqa: E402
from reacharm.controllers import TaskSpaceController  # noqa: E402
from reacharm.engines.cosim import CosimEngine  # noqa: E402
from reacharm.engines.fmu_loop import FmuLoopEngine  # noqa: E402
from reacharm.experiments import metrics  # noqa: E402
from reacharm.experiments.runs import RunOutcome, needed_outputs  # noqa: E402
from reacharm.outputs import jsonio, results  # noqa: E402
from reacharm.outputs.atomic import write_bytes  # noqa: E402

MIDDLE = (-0.40, 0.20)
GOALS = {"outside_fraction": 0.25}
HEAVY = ("matplotlib", "pandas", "SALib", "dask", "distributed", "scipy", "control", "casadi", "pymoca")
# what each command needs of them: `run` checks that its default FMUs are up to date, and the
# build fingerprint holds casadi's and pymoca's versions (casadi's import is about 10 ms)
NEEDED = {"help": (), "run": ("casadi", "pymoca")}
TARGETS = [(-0.40, 0.20), (-0.38, 0.22), (-0.42, 0.18), (-0.36, 0.24), (-0.44, 0.20), (-0.40, 0.24), (-0.36, 0.18)]
CHECKS = [{"energy_monotone": True, "convergence": {"tol": 0.002, "after": 4.0}, "settling_time": {"x": 2.0, "y": 2.5},
           "overshoot": 0.01, "max_force": 60}]


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(min(times))


def _doc(n: int, name: str) -> dict:
    return {"name": name, "description": "bench_runs", "controller": {"k": 10, "ke": 25, "zeta": 0},
            "targets": {"points": {f"p{i}": list(t) for i, t in enumerate(TARGETS[:n])}},
            "simulation": {"t_end": 5.0, "dt": 0.001, "tolerance": 1.0e-6}, "checks": CHECKS}


def parts(repeat: int) -> dict:
    """Each part of the per-run work outside the engine, against the engine, both engines."""
    scenario = reacharm.load_scenario(_doc(1, "one"))
    spec = scenario.runs[0]
    checks = scenario.checks_for(spec)
    c = TaskSpaceController(k=10.0, ke=25.0)
    out = {}
    with tempfile.TemporaryDirectory() as tmp, \
            CosimEngine(compiler.ensure_fmu("MusculoskeletalArm")) as py, \
            FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), compiler.ensure_fmu("MusculoskeletalArm")) as fm:
        for name, engine in (("python", py), ("fmu", fm)):
            logged = needed_outputs(lyapunov_V=True)
            engine.run(MIDDLE, c, t_end=1.0, outputs=logged)  # warm: lazy set-up
            engine_s = _best(lambda: engine.run(MIDDLE, c, t_end=5.0, outputs=logged), repeat)
            r = engine.run(MIDDLE, c, t_end=5.0, outputs=logged, run_id=spec.run_id)
            m, mon = metrics.of_run(r), lyapunov.along_run(r)
            o = RunOutcome(spec, r, None, m, [ch.evaluate(r, m) for ch in checks], mon)
            doc = results.summary(scenario, [results.run_entry(o)], [], None)
            count = iter(range(10 ** 6))

            def write(fmt):  # a new file each time, as each run's file is in its staging directory
                path = Path(tmp) / f"{name}{next(count)}{results.suffixes(fmt)[0]}"
                return write_bytes(path, results.render_run(r, mon, (), fmt))

            def entry():  # the run's entry and its share of summary.json (8 runs' summary, over 8)
                entries = [results.run_entry(o) for _ in range(8)]
                jsonio.dumps(results.summary(scenario, entries, [], None), digits=None)

            t = {
                "metrics": _best(lambda: metrics.of_run(r), repeat),
                "checks": _best(lambda: [ch.evaluate(r, m) for ch in checks], repeat),
                "V monitor": _best(lambda: lyapunov.along_run(r), repeat),
                "run file": _best(lambda: write("npz"), repeat),
                "summary entry": _best(entry, repeat) / 8,
            }
            csv_s = _best(lambda: write("csv"), max(1, repeat // 2))
            outside = sum(t.values())
            out[name] = {"engine_s": engine_s, "parts_s": t, "outside_s": outside, "csv_file_s": csv_s,
                         "outside_with_csv_s": outside - t["run file"] + csv_s,
                         "npz_bytes": len(results.render_run(r, mon, (), "npz")),
                         "csv_bytes": len(results.render_run(r, mon, (), "csv")),
                         "summary_bytes_per_run": len(jsonio.dumps(doc, digits=None)) - len(jsonio.dumps(
                             results.summary(scenario, [], [], None), digits=None))}
    return out


def through_the_api(repeat: int) -> dict:
    """reacharm.run(out_dir=..., jobs=1, plots=False) of 7 reaches minus 1, over 6, less the
    engine's time of those reaches, in each format, on each engine."""
    docs = {n: _doc(n, f"api{n}") for n in (1, 7)}
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for engine in ("python", "fmu"):
            for fmt in ("npz", "csv"):
                best = None
                for i in range(repeat):
                    wall, eng = {}, {}
                    for n, doc in docs.items():
                        t0 = time.perf_counter()
                        res = reacharm.run(doc, engine=engine, jobs=1, out_dir=Path(tmp) / f"{engine}{fmt}{i}",
                                           plots=False, file_format=fmt)
                        wall[n] = time.perf_counter() - t0
                        eng[n] = sum(o.wall_time_s for o in res)
                    per = {"wall_s": (wall[7] - wall[1]) / 6, "engine_s": (eng[7] - eng[1]) / 6}
                    per["outside_s"] = per["wall_s"] - per["engine_s"]
                    if best is None or per["outside_s"] < best["outside_s"]:
                        best = per
                out[f"{engine} {fmt}"] = best
    return out


def _env() -> dict:
    """This checkout's package, byte-compiled as an installed one is (PYTHONDONTWRITEBYTECODE off)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _fresh(cmd, repeat: int) -> float:
    env = _env()
    return _best(lambda: subprocess.run(cmd, check=True, cwd=ROOT, env=env, capture_output=True), repeat)


def _imported(argv) -> list[str]:
    """The heavy modules ``python -m reacharm.cli ARGV`` imports (python -X importtime)."""
    env = _env()
    p = subprocess.run([sys.executable, "-X", "importtime", "-m", "reacharm.cli", *argv], cwd=ROOT, env=env,
                       capture_output=True, text=True, check=True)
    names = {line.rsplit("|", 1)[-1].strip() for line in p.stderr.splitlines() if line.startswith("import time:")}
    return sorted({n.split(".")[0] for n in names} & set(HEAVY))


def startup(repeat: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "s.yaml"
        scenario.write_text("name: s\ncontroller: {k: 10, ke: 20}\ntargets:\n  points: {short: [-0.20, 0.40]}\n"
                            "simulation: {t_end: 0.1}\n")
        run = ["run", str(scenario), "--out", str(Path(tmp) / "out"), "--no-plots", "-j", "1"]
        py = [sys.executable, "-m", "reacharm.cli"]
        _fresh(py + ["--help"], 1)  # byte-compile once
        return {"python_s": _fresh([sys.executable, "-c", "pass"], repeat),
                "numpy_s": _fresh([sys.executable, "-c", "import numpy"], repeat),
                "help_s": _fresh(py + ["--help"], repeat), "help_imports": _imported(["--help"]),
                "run_s": _fresh(py + run, repeat), "run_imports": _imported(run)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--json", action="store_true", help="also write bench/out/bench_runs.json")
    args = ap.parse_args(argv)
    compiler.ensure_fmu("MusculoskeletalArm")
    compiler.ensure_fmu("ClosedLoopReach")
    repeat = 3 if args.quick else 7

    def verdict(ok):
        return "met" if ok else "NOT met"

    goal = GOALS["outside_fraction"]
    p = parts(repeat)
    print("per-run work outside the engine, one 5 s middle-range reach (best of a few; the machine is shared)")
    for name, e in p.items():
        frac = e["outside_s"] / e["engine_s"]
        print(f"  {name} engine {1e3 * e['engine_s']:.1f} ms; outside it {1e3 * e['outside_s']:.1f} ms = {frac:.3f} "
              f"of it (goal <= {goal:g}: {verdict(frac <= goal)}): "
              + ", ".join(f"{k} {1e3 * v:.2f} ms" for k, v in e["parts_s"].items()))
        print(f"    the run file as gzip CSV (--csv) instead: {1e3 * e['csv_file_s']:.1f} ms, outside "
              f"{e['outside_with_csv_s'] / e['engine_s']:.2f} of the engine; bytes per run: .npz "
              f"{e['npz_bytes'] / 1e3:.0f} KB, .csv.gz {e['csv_bytes'] / 1e3:.0f} KB; summary.json "
              f"{e['summary_bytes_per_run'] / 1e3:.1f} KB per run")
    a = through_the_api(2 if args.quick else 3)
    print("\nthrough reacharm.run(out_dir=..., jobs=1, plots=False), per additional 5 s reach (7 minus 1, over 6):")
    for name, e in a.items():
        frac = e["outside_s"] / e["engine_s"]
        ok = frac <= goal if name.endswith("npz") else None
        print(f"  {name:10s} wall {1e3 * e['wall_s']:.1f} ms, engine {1e3 * e['engine_s']:.1f} ms, outside "
              f"{1e3 * e['outside_s']:.1f} ms = {frac:.3f} of the engine"
              + (f" (goal <= {goal:g}: {verdict(ok)})" if ok is not None else " (--csv, for comparison)"))
    s = startup(5 if args.quick else 10)
    print(f"\nstart-up, fresh processes (best of a few): python alone {1e3 * s['python_s']:.0f} ms, "
          f"python -c 'import numpy' {1e3 * s['numpy_s']:.0f} ms")
    for cmd, key in (("python -m reacharm.cli --help", "help"), ("python -m reacharm.cli run (0.1 s, --no-plots)",
                                                                  "run")):
        extra = [m for m in s[f"{key}_imports"] if m not in NEEDED[key]]
        print(f"  {cmd}: {1e3 * s[f'{key}_s']:.0f} ms; heavy modules imported: "
              f"{', '.join(s[f'{key}_imports']) or 'none'} (goal: none it does not use: {verdict(not extra)})")

    if args.json:
        d = HERE / "out"
        d.mkdir(exist_ok=True)
        (d / "bench_runs.json").write_text(json.dumps({"machine": platform.platform(),
                                                       "python": platform.python_version(), "goals": GOALS,
                                                       "parts": p, "api": a, "startup": s}, indent=2) + "\n")
        print(f"wrote {d / 'bench_runs.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
