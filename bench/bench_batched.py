"""The batched python engine against the fair baseline, per 5 s reach, in one process.

    PYTHONPATH=python python bench/bench_batched.py [--sizes 16 64 128] [--repeat 3]

Prints the fair baseline (bench/fair_baseline.py, its fastest scipy method), the python engine
alone (dense output between the controller points, and with ``land``: every step landing, as
before), and batches of N reaches in lockstep (CosimEngine.run_batch: one vectorised
controller evaluation for the instances due at a sample), each as time per reach and the ratio
to the fair baseline beside the goal (>= 10x at N >= 64), and the largest difference between a
batched run and the same run alone (0: bit for bit). Times are the best of ``--repeat`` (CPU
time of this process: the machine may be shared).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "bench"))

import fair_baseline  # noqa: E402
from reacharm import compiler  # noqa: E402
from reacharm.controllers import TaskSpaceController  # noqa: E402
from reacharm.engines.cosim import CosimEngine  # noqa: E402

MIDDLE = (-0.40, 0.20)
GOAL = 10.0  # x the fair baseline, at N >= 64


def requests(n: int) -> list[dict]:
    """n reaches of a sweep: targets over the middle of the workspace, four controllers."""
    rng = np.random.default_rng(7)
    gains = [(5.0, 0.0), (25.0, 0.0), (5.0, 1.0), (25.0, 1.0)]
    out = []
    for k in range(n):
        ke, zeta = gains[k % 4]
        target = (float(rng.uniform(-0.45, -0.15)), float(rng.uniform(0.15, 0.45)))
        out.append(dict(target=target, controller=TaskSpaceController(k=10.0, ke=ke, zeta=zeta), run_id=f"r{k}"))
    return out


def best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        f()
        times.append(time.process_time() - t0)
    return min(times)


def max_difference(a, b) -> float:
    return max(float(np.max(np.abs(a.signals[k] - b.signals[k]))) for k in a.signals)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64, 128])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    method, times = fair_baseline.fastest_method(MIDDLE)
    fair = best(lambda: fair_baseline.simulate(MIDDLE, method=method), args.repeat)
    rows = [("fair baseline (scipy " + method + ")", fair, None, None)]
    fmu = compiler.ensure_fmu("MusculoskeletalArm")
    c = TaskSpaceController(k=10.0, ke=25.0)
    for land in (False, True):
        with CosimEngine(fmu, land=land) as e:
            e.run(MIDDLE, c)
            rows.append((f"python engine alone{' (land)' if land else ''}",
                         best(lambda: e.run(MIDDLE, c), args.repeat), None, 1))
    with CosimEngine(fmu) as e:
        for n in args.sizes:
            reqs = requests(n)
            e.run_batch(reqs)  # open the instances once
            per_reach = best(lambda: e.run_batch(reqs), args.repeat) / n
            batch = e.run_batch(reqs)
            diff = max(max_difference(b, e.run(**q)) for b, q in zip(batch, reqs))
            rows.append((f"batched, N = {n}", per_reach, diff, n))
    print(f"{'per 5 s reach (CPU)':36s} {'ms':>8s} {'x fair':>7s}  goal     batched - alone")
    for name, t, diff, n in rows:
        ratio = fair / t
        goal = f">= {GOAL:g}x {'met' if ratio >= GOAL else 'NOT met'}" if diff is not None and n >= 64 else ""
        print(f"{name:36s} {t * 1e3:8.2f} {ratio:7.2f}  {goal:15s}"
              f"{'' if diff is None else f'{diff:.3g}'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
