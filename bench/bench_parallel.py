"""Benchmark: a workspace sweep in this process, on 2 local worker processes, on a 2-worker Dask LocalCluster.

The external cluster is a ``dask scheduler`` and a ``dask worker --nworkers 2 --nthreads 1``
started on this machine for the run (and stopped after). Each strategy runs the same sweep (``scenarios/workspace_sweep.yaml``, 339 runs of 5 s;
``--quick``: the same file on a coarser grid, 57 runs) through ``reacharm.run``
in a fresh Python process, with the figures, as ``reacharm run`` does after loading the
scenario. Reported per strategy: wall time (worker start-up, the runs, writing the CSVs,
the summary and the heat map), runs per second, the start-up (time to the first result),
the scaling efficiency ``(rate_N / rate_1) / N``, the peak resident memory (VmHWM) of each
worker process and of the parent, and whether every result file is identical to the
serial run's (summary.json without its timing fields).

    .venv/bin/python bench/bench_parallel.py            # ~2 min on 2 cores
    .venv/bin/python bench/bench_parallel.py --quick    # ~25 s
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

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "python"))

SWEEP = ROOT / "scenarios" / "workspace_sweep.yaml"
CASES = {"serial": ("--jobs 1 (this process)", 1), "jobs2": ("--jobs 2", 2), "dask2": ("--dask local --jobs 2", 2),
         "dask_ext": ("--dask ADDR: `dask scheduler` + `dask worker --nworkers 2`", 2)}
DASK_GOAL = 0.15  # the external Dask cluster within 15 % of --jobs 2 (issue 18)


def _quick(path: Path, tmp: Path) -> Path:
    """workspace_sweep.yaml on an 18 x 14 cm grid (19 targets x 3 ke)."""
    text = path.read_text()
    text = text.replace("x: {min: -0.54, max: 0.54, n: 19}", "x: {min: -0.54, max: 0.54, n: 7}")
    text = text.replace("y: {min: 0.12, max: 0.54, n: 8}", "y: {min: 0.12, max: 0.54, n: 4}")
    out = tmp / "workspace_sweep.yaml"
    out.write_text(text)
    return out


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        children.setdefault(ppid, []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.append(child)
            todo.append(child)
    return out


def _status(pid: int) -> dict[str, str]:
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return {}
    return dict(line.split(":", 1) for line in lines if ":" in line)


def _peak_mb(pid: int) -> float | None:
    hwm = _status(pid).get("VmHWM")
    return int(hwm.split()[0]) / 1024 if hwm else None


def run_case(case: str, scenario: Path, out: Path, address: str | None = None) -> dict:
    """One strategy in this process; returns its timings and memory."""
    import reacharm

    (loaded,) = [reacharm.load_scenario(scenario)]
    runs = len(loaded.runs)
    options = {"serial": dict(jobs=1), "jobs2": dict(jobs=2), "dask2": dict(dask="local", jobs=2),
               "dask_ext": dict(dask=address, jobs=None)}[case]
    t0 = time.perf_counter()
    t_open = 0.0  # opening the workers is part of the run
    first = []
    worker_mb = []

    class Progress:  # tells when the first result arrived, and the workers' memory while they live
        def finished(self, task, outcome, seconds):
            if not first:
                first.append(time.perf_counter() - t0)
            workers = [p for p in _descendants(os.getpid())
                       if "python" in Path(f"/proc/{p}/cmdline").read_bytes().decode(errors="replace")
                       and b"resource_tracker" not in Path(f"/proc/{p}/cmdline").read_bytes()]
            worker_mb[:] = [m for m in (_peak_mb(p) for p in workers) if m is not None] or worker_mb

    result = reacharm.run(loaded, out_dir=out, progress=Progress(), **options)  # one scenario, one result
    wall = time.perf_counter() - t0
    return {"case": case, "runs": runs, "passed": result.passed, "failed_runs": len(result.failed_runs),
            "wall_s": wall, "open_s": t_open, "first_result_s": first[0] if first else None,
            "runs_per_s": runs / wall, "worker_peak_rss_mb": worker_mb, "parent_peak_rss_mb": _peak_mb(os.getpid())}


class ExternalDask:
    """A ``dask scheduler`` and one ``dask worker`` process with 2 single-threaded workers, as
    separate processes on this machine (stopped, by their process ids, on exit)."""

    def __init__(self, tmp: Path):
        self.tmp = tmp
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> str:
        import distributed

        dask = str(Path(sys.executable).parent / "dask")
        file = self.tmp / "scheduler.json"
        quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
        self.procs.append(subprocess.Popen([dask, "scheduler", "--scheduler-file", str(file), "--port", "0",
                                            "--no-dashboard"], **quiet))
        for _ in range(600):
            if file.is_file():
                break
            time.sleep(0.1)
        self.procs.append(subprocess.Popen([dask, "worker", "--scheduler-file", str(file), "--nworkers", "2",
                                            "--nthreads", "1", "--no-dashboard"], **quiet))
        with distributed.Client(scheduler_file=str(file), timeout=60) as client:
            client.wait_for_workers(2, timeout=120)
            return client.scheduler.address

    def __exit__(self, *exc):
        for proc in reversed(self.procs):
            proc.terminate()
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def snapshot(out: Path) -> dict:
    files = {}
    for p in sorted(out.rglob("*")):
        if p.is_file() and p.suffix != ".png":
            if p.name == "summary.json":
                doc = json.loads(p.read_text())
                doc.pop("created")
                for r in doc["runs"]:
                    r.pop("wall_time_s")
                files[str(p.relative_to(out))] = doc
            else:
                files[str(p.relative_to(out))] = p.read_bytes()
    return files


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 57-run subset of the sweep")
    ap.add_argument("--case", choices=CASES, help=argparse.SUPPRESS)  # one strategy, in a child process
    ap.add_argument("--scenario", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--address", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.case:
        print(json.dumps(run_case(args.case, args.scenario, args.out, args.address)))
        return 0

    from reacharm import compiler

    compiler.ensure_fmu()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-parallel-") as tmp:
        tmp = Path(tmp)
        scenario = _quick(SWEEP, tmp) if args.quick else SWEEP
        results = {}
        for case in CASES:
            cmd = [sys.executable, __file__, "--case", case, "--scenario", str(scenario), "--out", str(tmp / case)]
            if case == "dask_ext":
                with ExternalDask(tmp) as address:
                    proc = subprocess.run(cmd + ["--address", address], capture_output=True, text=True)
            else:
                proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                print(proc.stderr, file=sys.stderr)
                return 1
            results[case] = json.loads(proc.stdout.strip().splitlines()[-1])
            print(f"  ... {case}: {results[case]['wall_s']:.1f} s", file=sys.stderr)
        reference = snapshot(tmp / "serial")
        for case, r in results.items():
            r["identical_to_serial"] = snapshot(tmp / case) == reference

    rate1 = results["serial"]["runs_per_s"]
    for case, r in results.items():
        n = CASES[case][1]
        r["workers"] = n
        r["speed_up"] = r["runs_per_s"] / rate1
        r["efficiency"] = r["speed_up"] / n

    head = ("strategy", "workers", "runs", "wall s", "runs/s", "speed-up", "efficiency", "first result s",
            "peak RSS/worker MB", "parent MB", "identical")
    rows = []
    for case, r in results.items():
        mb = r["worker_peak_rss_mb"]
        rows.append((CASES[case][0], r["workers"], r["runs"], f"{r['wall_s']:.1f}", f"{r['runs_per_s']:.1f}",
                     f"{r['speed_up']:.2f}", f"{r['efficiency']:.2f}", f"{r['first_result_s']:.2f}",
                     "-" if not mb else "/".join(f"{m:.0f}" for m in mb), f"{r['parent_peak_rss_mb']:.0f}",
                     "yes" if r["identical_to_serial"] else "NO"))
    widths = [max(len(str(x[i])) for x in rows + [head]) for i in range(len(head))]
    print(f"sweep: {'--quick subset of ' if args.quick else ''}{SWEEP.relative_to(ROOT)}, "
          f"{results['serial']['runs']} runs; {os.cpu_count()} cores; load average before: {load:.2f}")
    print("  ".join(str(c).ljust(w) for c, w in zip(head, widths)))
    print("  ".join("-" * w for w in widths))
    for row in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(row, widths)))
    behind = results["dask_ext"]["wall_s"] / results["jobs2"]["wall_s"] - 1
    print(f"external Dask cluster against --jobs 2: {100 * behind:+.0f} % wall time (goal within "
          f"{100 * DASK_GOAL:.0f} %: {'met' if behind <= DASK_GOAL else 'NOT met'}); --jobs 2 speed-up "
          f"{results['jobs2']['speed_up']:.2f}x (goal >= 1.8x on >= 200 runs: "
          f"{'met' if results['jobs2']['speed_up'] >= 1.8 and results['serial']['runs'] >= 200 else 'NOT met'})")

    out = HERE / "out"
    out.mkdir(exist_ok=True)
    (out / "parallel.json").write_text(json.dumps({
        "machine": platform.platform(), "python": platform.python_version(), "cores": os.cpu_count(),
        "sweep": str(SWEEP.relative_to(ROOT)), "quick": args.quick, "load_average_before": load,
        "results": results,
    }, indent=2) + "\n")
    print(f"wrote {out / 'parallel.json'}")
    return 0 if all(r["identical_to_serial"] and r["passed"] for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
