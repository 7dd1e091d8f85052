"""Benchmark: FMU co-simulation (reacharm.engines.cosim) against the plain scipy closed loop.

Both run the same closed loop (Eq. 14/43, zero-order hold over 1 ms communication steps) in
this process: the co-simulation drives the arm FMU (embedded Dormand-Prince 5(4)), the
baseline ``bench/scipy_closed_loop.py`` integrates the numpy reference arm with
``solve_ivp(RK45)`` step by step. Reported: wall time per reach and per paper scenario file,
the speed-up ratio, and the largest end-point path difference between the two.

    PYTHONPATH=python .venv/bin/python bench/bench_reach.py            # everything (~6 min)
    PYTHONPATH=python .venv/bin/python bench/bench_reach.py --quick    # the single reach only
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

import scipy_closed_loop as baseline  # noqa: E402

from reacharm import build  # noqa: E402
from reacharm.controllers import Controller  # noqa: E402
from reacharm.engines import ArmModel  # noqa: E402
from reacharm.engines.cosim import CosimEngine as Plant  # noqa: E402
from reacharm.experiments.scenario import load  # noqa: E402

PAPER_SCENARIOS = ("paper_short_range.yaml", "paper_middle_range.yaml", "paper_virtual_damper.yaml",
                   "all_range.yaml")


def _baseline_prm(plant: Plant, overrides: dict) -> dict:
    """The reference model's parameters with the scenario's FMU overrides applied."""
    prm = baseline.ra.params()
    for name, value in overrides.items():
        base, _, idx = name.partition("[")
        if idx:
            prm[base][int(idx[:-1]) - 1] = value
        else:
            prm[base] = value
    return prm


def bench_single(plant: Plant, repeat: int, t_end: float, dt: float, tolerance: float) -> dict:
    xd = np.array([-0.40, 0.20])
    c = Controller(k=10.0, ke=25.0, zeta=0.0)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = plant.run(xd, c, t_end=t_end, dt=dt, tolerance=tolerance)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    b = baseline.simulate(xd, k=10.0, ke=25.0, zeta=0.0, t_end=t_end, dt=dt, mode="zoh")
    t_base = time.perf_counter() - t0
    diff = float(np.linalg.norm(r.x - b["x"], axis=1).max())
    return {
        "case": f"middle range, k=10, ke=25, zeta=0, {t_end:g} s at dt={dt:g} s",
        "cosim_s": float(np.median(times)), "cosim_min_s": float(min(times)), "repeat": repeat,
        "scipy_s": t_base, "ratio": t_base / float(np.median(times)),
        "max_path_difference_m": diff,
        "final_error_cosim_m": float(np.linalg.norm(r.x[-1] - xd)),
        "final_error_scipy_m": float(np.linalg.norm(b["x"][-1] - xd)),
    }


def bench_scenario(plant: Plant, path: Path, with_baseline: bool) -> dict:
    s = load(path, ArmModel(plant.path))
    t0 = time.perf_counter()
    results = [plant.run(r.target, r.controller(), t_end=r.t_end, dt=r.dt, parameters=r.parameters,
                         tolerance=r.tolerance, run_id=r.run_id) for r in s.runs]
    t_cosim = time.perf_counter() - t0
    out = {"scenario": s.name, "runs": len(s.runs), "simulated_s": sum(r.t_end for r in s.runs),
           "cosim_s": t_cosim, "scipy_s": None, "ratio": None, "max_path_difference_m": None}
    if with_baseline:
        t0 = time.perf_counter()
        diffs = []
        for spec, res in zip(s.runs, results):
            b = baseline.simulate(np.array(spec.target), k=spec.k, ke=spec.ke, zeta=spec.zeta,
                                  t_end=spec.t_end, dt=spec.dt, prm=_baseline_prm(plant, spec.parameters),
                                  mode="zoh")
            diffs.append(float(np.linalg.norm(res.x - b["x"], axis=1).max()))
        out["scipy_s"] = time.perf_counter() - t0
        out["ratio"] = out["scipy_s"] / t_cosim
        out["max_path_difference_m"] = max(diffs)
    return out


def _row(cells, widths):
    return "  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="only the single 5 s reach")
    ap.add_argument("--no-scenario-baseline", action="store_true",
                    help="time the scenario files with the co-simulation only")
    ap.add_argument("--repeat", type=int, default=3, help="co-simulation repeats of the single reach")
    ap.add_argument("--tolerance", type=float, default=1e-6, help="FMU integration tolerance")
    ap.add_argument("--json", action="store_true", help="also write bench/out/bench_reach.json")
    args = ap.parse_args(argv)

    fmu = build.ensure_fmu()
    t0 = time.perf_counter()
    plant = Plant(fmu)
    t_load = time.perf_counter() - t0
    with plant:
        single = bench_single(plant, args.repeat, 5.0, 1e-3, args.tolerance)
        scenarios = []
        if not args.quick:
            for name in PAPER_SCENARIOS:
                scenarios.append(bench_scenario(plant, ROOT / "scenarios" / name, not args.no_scenario_baseline))
                print(f"  ... {name} done", file=sys.stderr)

    print(f"FMU {fmu.name}: extracted and instantiated in {t_load:.3f} s (once per worker)")
    print(f"single reach: {single['case']}, FMU tolerance {args.tolerance:g}")
    head = ("case", "runs", "cosim [s]", "scipy [s]", "ratio", "max path diff. [m]")
    rows = [("one 5 s reach", 1, f"{single['cosim_s']:.3f}", f"{single['scipy_s']:.2f}",
             f"{single['ratio']:.1f}x", f"{single['max_path_difference_m']:.1e}")]
    for s in scenarios:
        rows.append((s["scenario"], s["runs"], f"{s['cosim_s']:.2f}",
                     "-" if s["scipy_s"] is None else f"{s['scipy_s']:.1f}",
                     "-" if s["ratio"] is None else f"{s['ratio']:.1f}x",
                     "-" if s["max_path_difference_m"] is None else f"{s['max_path_difference_m']:.1e}"))
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    print(_row(head, widths))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print(_row(r, widths))
    goal = single["ratio"] >= 20 and single["max_path_difference_m"] <= 1e-3
    print(f"goal (>= 20x faster per reach, paths within 1 mm): {'met' if goal else 'NOT met'}")

    if args.json:
        out = HERE / "out"
        out.mkdir(exist_ok=True)
        (out / "bench_reach.json").write_text(json.dumps({
            "machine": platform.platform(), "python": platform.python_version(),
            "fmu_load_s": t_load, "tolerance": args.tolerance, "single": single, "scenarios": scenarios,
            "goal_met": goal,
        }, indent=2) + "\n")
        print(f"wrote {out / 'bench_reach.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
