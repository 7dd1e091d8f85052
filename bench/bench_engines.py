"""Benchmark: the python engine (CosimEngine) and the fmu engine (FmuLoopEngine) against scipy.

The same closed loop, Eq. (14)/(43), three ways in this process:
- python engine: the arm FMU co-simulated with the Python controller, held over 1 ms steps;
- fmu engine: ClosedLoopReach.fmu, arm and Modelica controller in one FMU, one doStep per
  1 ms logged sample (no Python in the loop; the controller acts continuously);
- baseline: ``bench/scipy_closed_loop.py``, the numpy reference arm under solve_ivp (RK45,
  rtol 1e-8) with the controller held over 1 ms steps ("zoh").

Reported: wall times, speed ratios against the baseline, and the largest end-point path
differences (the fmu engine differs from the two held loops by the hold's O(dt) error).
For the scenario sweep the baseline runs only ``--baseline-runs`` of the runs (default 2)
and its time is extrapolated to the whole sweep, as the table says.

    PYTHONPATH=python .venv/bin/python bench/bench_engines.py [--json]      (~1 min)
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(HERE))

from bench_reach import _baseline_prm, _row, baseline  # noqa: E402

from reacharm import build  # noqa: E402
from reacharm.controllers import Controller  # noqa: E402
from reacharm.engines import ArmModel  # noqa: E402
from reacharm.engines.cosim import CosimEngine as Plant  # noqa: E402
from reacharm.engines.fmu_loop import FmuLoopEngine as ClosedLoopPlant  # noqa: E402
from reacharm.experiments.scenario import load  # noqa: E402

MIDDLE = np.array([-0.40, 0.20])
SWEEP = ROOT / "scenarios" / "paper_middle_range.yaml"


def _diff(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=1).max())


def _timed(run, repeat: int):
    """(median wall time, last result) of ``repeat`` calls of ``run``."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), result


def bench_single(engines: dict, repeat: int) -> dict:
    """One 5 s middle-range reach (k = 10, ke = 25, zeta = 0) on every engine and the baseline."""
    c = Controller(k=10.0, ke=25.0, zeta=0.0)
    out = {"case": "middle range, k=10, ke=25, zeta=0, 5 s, dt=1 ms", "engines": {}}
    paths = {}
    for name, engine in engines.items():
        wall, r = _timed(lambda: engine.run(MIDDLE, c, t_end=5.0, dt=1e-3), repeat)
        out["engines"][name] = {"wall_s": wall, "repeat": repeat}
        paths[name] = r.x
    t0 = time.perf_counter()
    b = baseline.simulate(MIDDLE, k=10.0, ke=25.0, zeta=0.0, t_end=5.0, dt=1e-3, prm=None,
                          rtol=1e-8, atol=1e-10, mode="zoh")
    out["scipy_s"] = time.perf_counter() - t0
    for name, e in out["engines"].items():
        e["ratio"] = out["scipy_s"] / e["wall_s"]
        e["diff_scipy_m"] = _diff(paths[name], b["x"])
        e["diff_python_m"] = _diff(paths[name], paths["python"])
    return out


def bench_sweep(engines: dict, path: Path, baseline_runs: int) -> dict:
    """The scenario's whole sweep on every engine; the baseline on ``baseline_runs`` of its runs."""
    first = next(iter(engines.values()))
    s = load(path, ArmModel(build.ensure_fmu()))
    out = {"scenario": s.name, "runs": len(s.runs), "simulated_s": sum(r.t_end for r in s.runs), "engines": {}}
    paths = {}
    for name, engine in engines.items():
        t0 = time.perf_counter()
        paths[name] = [engine.run(r.target, r.controller(), t_end=r.t_end, dt=r.dt, parameters=r.parameters,
                                  tolerance=r.tolerance, run_id=r.run_id).x for r in s.runs]
        out["engines"][name] = {"wall_s": time.perf_counter() - t0}
    # spread the timed baseline runs over the sweep (first and last ke by default)
    picked = sorted({round(i * (len(s.runs) - 1) / max(1, baseline_runs - 1)) for i in range(baseline_runs)})
    t0 = time.perf_counter()
    base = {i: baseline.simulate(np.array(s.runs[i].target), k=s.runs[i].k, ke=s.runs[i].ke, zeta=s.runs[i].zeta,
                                 t_end=s.runs[i].t_end, dt=s.runs[i].dt,
                                 prm=_baseline_prm(first, s.runs[i].parameters), mode="zoh")["x"]
            for i in picked}
    measured = time.perf_counter() - t0
    out["scipy_runs"] = [s.runs[i].run_id for i in picked]
    out["scipy_measured_s"] = measured
    out["scipy_s"] = measured * len(s.runs) / len(picked)
    out["scipy_extrapolated"] = len(picked) < len(s.runs)
    for name, e in out["engines"].items():
        e["ratio"] = out["scipy_s"] / e["wall_s"]
        e["diff_scipy_m"] = max(_diff(paths[name][i], base[i]) for i in picked)
        e["diff_python_m"] = max(_diff(a, b) for a, b in zip(paths[name], paths["python"]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="engine repeats of the single reach (median)")
    ap.add_argument("--baseline-runs", type=int, default=2,
                    help="sweep runs the scipy baseline simulates (the rest is extrapolated)")
    ap.add_argument("--json", action="store_true", help="also write bench/out/bench_engines.json")
    args = ap.parse_args(argv)

    arm_fmu, closed_fmu = build.ensure_fmu("MusculoskeletalArm"), build.ensure_fmu("ClosedLoopReach")
    load_s = {}
    t0 = time.perf_counter()
    python_engine = Plant(arm_fmu)
    load_s["python"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    fmu_engine = ClosedLoopPlant(closed_fmu, arm_fmu)
    load_s["fmu"] = time.perf_counter() - t0
    engines = {"python": python_engine, "fmu": fmu_engine}
    try:
        single = bench_single(engines, args.repeat)
        print("  ... single reach done", file=sys.stderr)
        sweep = bench_sweep(engines, SWEEP, args.baseline_runs)
    finally:
        python_engine.close()
        fmu_engine.close()

    print(f"engines loaded in {load_s['python']:.3f} s (python: {arm_fmu.name}), "
          f"{load_s['fmu']:.3f} s (fmu: {closed_fmu.name}), once per worker")
    head = ("case", "engine", "wall [s]", "scipy [s]", "ratio", "diff. scipy [m]", "diff. python [m]")
    rows = []
    for label, res in ((f"one 5 s reach (x{args.repeat}, median)", single),
                       (f"{sweep['scenario']} ({sweep['runs']} runs)", sweep)):
        scipy = f"{res['scipy_s']:.1f}" + ("*" if res.get("scipy_extrapolated") else "")
        for name, e in res["engines"].items():
            rows.append((label, name, f"{e['wall_s']:.3f}", scipy, f"{e['ratio']:.0f}x",
                         f"{e['diff_scipy_m']:.1e}", "-" if name == "python" else f"{e['diff_python_m']:.1e}"))
            label = scipy = ""
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    print(_row(head, widths))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print(_row(r, widths))
    if sweep["scipy_extrapolated"]:
        print(f"* scipy timed on {', '.join(sweep['scipy_runs'])} ({sweep['scipy_measured_s']:.1f} s) and "
              f"extrapolated to the {sweep['runs']} runs; its path differences are over those runs only")
    speedup = single["engines"]["python"]["wall_s"] / single["engines"]["fmu"]["wall_s"]
    print(f"fmu engine vs python engine: {speedup:.1f}x faster per reach; paths differ by the python "
          f"engine's 1 ms hold (O(dt), see tests/test_closed_loop.py)")

    if args.json:
        out = HERE / "out"
        out.mkdir(exist_ok=True)
        (out / "bench_engines.json").write_text(json.dumps({
            "machine": platform.platform(), "python": platform.python_version(), "load_s": load_s,
            "single": single, "sweep": sweep,
        }, indent=2) + "\n")
        print(f"wrote {out / 'bench_engines.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
