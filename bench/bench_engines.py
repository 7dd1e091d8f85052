"""Benchmark per reach: the two engines against the closed loop a user would write in scipy.

One 5 s middle-range reach (k = 10, ke = 25, zeta = 0, samples every 1 ms), timed in this
process for:

- python engine: the arm FMU co-simulated with the Python controller (first-order hold);
- fmu engine: ClosedLoopReach.fmu, arm and Modelica controller in one FMU;
- fair baseline (bench/fair_baseline.py): the closed loop hand-written in numpy for speed,
  controller inside the right-hand side, one ``solve_ivp`` call with the fastest of DOP853,
  RK45 and LSODA at the engines' tolerance (rtol 1e-6), with what the engines log (x, v,
  abar, F, E) computed from its samples. Every ratio the README quotes is against this one;
- plain baseline: the same continuous loop written plainly on the numpy reference arm
  (tests/reference_arm.py via bench/scipy_closed_loop.py), fastest method at rtol 1e-6, its
  logged signals computed sample by sample, as a user following the paper would write it;
- step-by-step baseline: scipy_closed_loop's zero-order hold, one ``solve_ivp`` per 1 ms
  (labelled; it is what the earlier benchmark compared against).

Accuracy: every path's largest distance from the continuous closed loop (the fair baseline
at rtol 1e-10). Marginal cost through the command line: ``reacharm run -j 1 --no-plots`` with
its default monitors and result files on 7 reaches minus 1 reach, over 6, for both engines,
against the fair baseline of the same 6 reaches. Goals are printed beside: the engine alone
>= 20x fair for the fmu engine (issue 18) and the python engine (issue 10); through the runner
20x and 100x (issue 10).

    .venv/bin/python bench/bench_engines.py [--quick] [--json]     (~1.5 min; --quick ~40 s)
"""

from __future__ import annotations

import argparse
import json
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
sys.path.insert(0, str(HERE))

import fair_baseline as fair  # noqa: E402
import scipy_closed_loop as plain  # noqa: E402

from reacharm import compiler  # noqa: E402
from reacharm.controllers import TaskSpaceController  # noqa: E402
from reacharm.engines.cosim import CosimEngine  # noqa: E402
from reacharm.engines.fmu_loop import FmuLoopEngine  # noqa: E402

MIDDLE = (-0.40, 0.20)
CASE = dict(k=10.0, ke=25.0, zeta=0.0)
# x the fair baseline per reach, and the issue that set each goal
GOALS = {"python": 20.0, "fmu": 20.0}  # the engine alone: python (issue 10), fmu (issue 18)
RUNNER_GOALS = {"python": 20.0, "fmu": 100.0}  # one more reach through `reacharm run` (issue 10)
PATH_GOAL_M = 1e-3
# the reaches of the marginal-cost runs: around the middle-range target
TARGETS = [(-0.40, 0.20), (-0.38, 0.22), (-0.42, 0.18), (-0.36, 0.24), (-0.44, 0.20), (-0.40, 0.24), (-0.36, 0.18)]


def _median(run, repeat: int):
    """(median wall time, last result) of ``repeat`` calls of ``run``."""
    times, result = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), result


def _diff(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=1).max())


def per_reach(repeat: int, step_by_step: bool) -> dict:
    """Wall time and path difference to the continuous loop of one reach, every way."""
    ref = fair.simulate(MIDDLE, **CASE, method="DOP853", rtol=1e-10, atol=1e-12)["x"]
    rows = {}
    # fair baseline: each method, the fastest is the baseline
    for method in fair.METHODS:
        wall, r = _median(lambda: fair.simulate(MIDDLE, **CASE, method=method), repeat)
        rows[f"fair {method}"] = {"wall_s": wall, "path_m": _diff(r["x"], ref), "nfev": int(r["nfev"])}
    best = min(fair.METHODS, key=lambda m: rows[f"fair {m}"]["wall_s"])
    # plain baseline: fastest method, timed once each (about a second per reach)
    for method in fair.METHODS:
        wall, r = _median(lambda: plain.simulate(MIDDLE, **CASE, mode="continuous", method=method,
                                                 rtol=1e-6, atol=1e-9), 1)
        rows[f"plain {method}"] = {"wall_s": wall, "path_m": _diff(r["x"], ref)}
    plain_best = min(fair.METHODS, key=lambda m: rows[f"plain {m}"]["wall_s"])
    if step_by_step:
        wall, r = _median(lambda: plain.simulate(MIDDLE, **CASE, mode="zoh", rtol=1e-6, atol=1e-9), 1)
        rows["step-by-step RK45"] = {"wall_s": wall, "path_m": _diff(r["x"], ref)}
    c = TaskSpaceController(**CASE)
    with CosimEngine(compiler.ensure_fmu("MusculoskeletalArm")) as py, \
            FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), compiler.ensure_fmu("MusculoskeletalArm")) as fm:
        for name, engine in (("python engine", py), ("fmu engine", fm)):
            engine.run(MIDDLE, c, t_end=1.0)  # warm: the first run pays for lazy set-up
            wall, r = _median(lambda: engine.run(MIDDLE, c, t_end=5.0, dt=1e-3), repeat)
            rows[name] = {"wall_s": wall, "path_m": _diff(r.x, ref)}
    return {"rows": rows, "fair": f"fair {best}", "plain": f"plain {plain_best}"}


def _scenario(path: Path, n: int, engine_note: str) -> Path:
    points = ", ".join(f"p{i}: [{x}, {y}]" for i, (x, y) in enumerate(TARGETS[:n]))
    path.write_text(f"name: marginal{n}\ndescription: {engine_note}\ncontroller: {{k: 10, ke: 25, zeta: 0}}\n"
                    f"targets:\n  points: {{{points}}}\nsimulation: {{t_end: 5.0, dt: 0.001, tolerance: 1.0e-6}}\n")
    return path


def marginal(repeat: int, method: str) -> dict:
    """Seconds per additional 5 s reach through ``reacharm run -j 1 --no-plots`` (7 reaches minus 1, over 6)."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        files = {n: _scenario(tmp / f"m{n}.yaml", n, "bench_engines marginal cost") for n in (1, 7)}
        for engine in ("python", "fmu"):
            wall = {}
            for n, f in files.items():
                times = []
                for i in range(repeat):
                    cmd = [sys.executable, "-m", "reacharm", "run", str(f), "--out", str(tmp / f"out{i}"),
                           "-j", "1", "--no-plots", "--engine", engine]
                    t0 = time.perf_counter()
                    subprocess.run(cmd, check=True, cwd=ROOT, capture_output=True)
                    times.append(time.perf_counter() - t0)
                wall[n] = float(np.median(times))
            out[engine] = {"one_s": wall[1], "seven_s": wall[7], "per_reach_s": (wall[7] - wall[1]) / 6}
    base = [fair.simulate(t, **CASE, method=method)["wall_s"] for t in TARGETS[1:]]
    out["fair_per_reach_s"] = float(np.mean(base))
    return out


def _row(cells, widths):
    return "  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(cells, widths)))


def table(head, rows) -> str:
    widths = [max(len(str(r[i])) for r in list(rows) + [head]) for i in range(len(head))]
    return "\n".join([_row(head, widths), "  ".join("-" * w for w in widths)] + [_row(r, widths) for r in rows])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="no step-by-step baseline, 3 repeats, 1 CLI repeat")
    ap.add_argument("--json", action="store_true", help="also write bench/out/bench_engines.json")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 5
    compiler.ensure_fmu("MusculoskeletalArm")
    compiler.ensure_fmu("ClosedLoopReach")

    single = per_reach(repeat, step_by_step=not args.quick)
    rows = single["rows"]
    fair_s, plain_s = rows[single["fair"]]["wall_s"], rows[single["plain"]]["wall_s"]
    print(f"one 5 s middle-range reach (k = 10, ke = 25, zeta = 0), median of {repeat}; fair baseline = "
          f"{single['fair']}, plain baseline = {single['plain']}")
    body = []
    for name, r in rows.items():
        goal = GOALS.get(name.split()[0]) if name.endswith("engine") else None
        vs_fair = fair_s / r["wall_s"]
        body.append((name, f"{r['wall_s']:.4f}", f"{vs_fair:.2f}x", f"{plain_s / r['wall_s']:.1f}x",
                     f"{r['path_m']:.1e}",
                     "" if goal is None else f">= {goal:g}x fair: {'met' if vs_fair >= goal else 'NOT met'}; "
                                             f"path <= 1 mm: {'met' if r['path_m'] <= PATH_GOAL_M else 'NOT met'}"))
    print(table(("way", "wall [s]", "vs fair", "vs plain", "path to continuous [m]", "goal"), body))

    m = marginal(1 if args.quick else 3, single["fair"].split()[1])
    print("\nmarginal cost of one more 5 s reach through `reacharm run -j 1 --no-plots` "
          "(default monitors and result files; 7 reaches minus 1, over 6)")
    body = []
    for engine in ("python", "fmu"):
        e = m[engine]
        ratio = m["fair_per_reach_s"] / e["per_reach_s"]
        body.append((f"{engine} engine", f"{e['one_s']:.2f}", f"{e['seven_s']:.2f}", f"{e['per_reach_s']:.3f}",
                     f"{ratio:.2f}x", f"{plain_s / e['per_reach_s']:.1f}x",
                     f">= {RUNNER_GOALS[engine]:g}x fair: {'met' if ratio >= RUNNER_GOALS[engine] else 'NOT met'}"))
    print(table(("engine", "1 reach [s]", "7 reaches [s]", "per reach [s]", "vs fair", "vs plain", "goal"), body))
    print(f"fair baseline per reach over the same 6 reaches: {m['fair_per_reach_s']:.4f} s")

    if args.json:
        out = HERE / "out"
        out.mkdir(exist_ok=True)
        (out / "bench_engines.json").write_text(json.dumps({
            "machine": platform.platform(), "python": platform.python_version(), "per_reach": single,
            "marginal": m, "goals": GOALS, "runner_goals": RUNNER_GOALS, "path_goal_m": PATH_GOAL_M}, indent=2) + "\n")
        print(f"wrote {out / 'bench_engines.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
