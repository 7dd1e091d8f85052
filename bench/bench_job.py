"""Benchmark: the main job a user runs, with every figure, against the fair baseline of its reaches.

Measured here, each beside its goal (issues 10 and 18, see GOALS):

- ``make paper`` after set-up (runs, stability, report, every figure), and each paper
  scenario file through ``reacharm run`` (default jobs, every figure), against the fair
  baseline (bench/fair_baseline.py, its fastest scipy method) simulating the same reaches
  with no figures at all: goal >= 3x for the main job (issue 10), which should take at most 30 s
  (issue 18); the four files together in at most 1.5x the fair baseline's time (issue 18);
- figure time per run: ``reacharm run -j 1`` with figures minus ``--no-plots``, over the
  runs, against the python engine's simulation time of the same runs in this process;
- result bytes: the run and ellipsoid files of paper_middle_range as written now (.npz, and
  the gzip CSV of ``--csv``) against the plain CSV (10 significant digits) written before,
  for the same runs: goal <= 1/5 (issue 10; the default .npz trades bytes for the time of
  writing them, issue 18: bench/bench_runs.py);
- the HTML report of the main job (figures linked beside it) and, for comparison, the same
  report with every figure embedded (``--self-contained``): goal <= 3 MB;
- ``--jobs 2`` against ``--jobs 1`` on paper_middle_range with every figure: goal >= 1.6x.

    .venv/bin/python bench/bench_job.py [--repeat N] [--json]     (~3 min)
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
sys.path.insert(0, str(HERE))

import fair_baseline as fair  # noqa: E402

from reacharm import api, compiler  # noqa: E402
from reacharm.engines.cosim import CosimEngine  # noqa: E402
from reacharm.outputs import results as res, run_files  # noqa: E402

PAPER = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range")
GOALS = {"job_vs_fair": 3.0, "make_paper_s": 30.0, "files_vs_fair": 1.5, "bytes_ratio": 5.0, "report_mb": 3.0,
         "jobs2": 1.6}
"""make_paper_s (issue 18: 30 s on 2 cores, with the studies and the calibrated runs), files_vs_fair (issue 18:
the four paper files through `reacharm run` with every figure in at most 1.5x the fair baseline's time for
their reaches), jobs2 (issues 10 and 18); job_vs_fair, bytes_ratio and report_mb from issue 10."""


def _reacharm(*args, cwd=ROOT) -> float:
    """Wall time of one ``reacharm`` command in a fresh process."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "reacharm", *map(str, args)], check=True, cwd=cwd, capture_output=True)
    return time.perf_counter() - t0


def _median(fn, repeat: int) -> float:
    return float(np.median([fn() for _ in range(repeat)]))


def _scenarios():
    return {name: api.load_scenario(ROOT / "scenarios" / f"{name}.yaml") for name in PAPER}


def fair_seconds(scenario, method: str) -> float:
    """The fair baseline simulating every reach of ``scenario`` (no figures, no files)."""
    total = 0.0
    for r in scenario.runs:
        if r.parameters:
            raise SystemExit(f"{scenario.name}: run {r.run_id} overrides {sorted(r.parameters)}; "
                             "the fair baseline here simulates the default arm only")
        total += fair.simulate(r.target, k=r.k, ke=r.ke, zeta=r.zeta, t_end=r.t_end, dt=r.dt, method=method)["wall_s"]
    return total


def simulation_seconds(scenario, engine) -> float:
    """The python engine alone on every run of ``scenario``, in this process."""
    t0 = time.perf_counter()
    for r in scenario.runs:
        engine.run(r.target, r.controller(), t_end=r.t_end, dt=r.dt, tolerance=r.tolerance, run_id=r.run_id)
    return time.perf_counter() - t0


def result_bytes(scenario) -> dict:
    """Bytes of the run files (and ellipsoid files) now (.npz; gzip CSV with --csv) and in the
    earlier plain-CSV format."""
    import io

    from reacharm.experiments.runs import execute

    def plain_csv(columns, data) -> int:
        buf = io.BytesIO()
        np.savetxt(buf, data, delimiter=",", header=",".join(columns), comments="", fmt="%.10g")
        return len(buf.getvalue())

    now = csv = before = 0
    with CosimEngine(compiler.ensure_fmu()) as engine:
        for spec in scenario.runs:
            o = execute(spec, [], engine, ellipsoids=scenario.ellipsoids)
            r = o.result
            now += len(res.render_run(r, o.monitors, (), "npz"))
            csv += len(res.render_run(r, o.monitors, (), "csv"))
            before += plain_csv(res.CSV_COLUMNS, np.column_stack([r.time, r.x, r.v, r.theta, r.omega, r.abar,
                                                                  r.F, r.E, o.monitors["V"]]))
            if o.ellipsoid is not None:
                now += len(res.render_ellipsoid(o.ellipsoid, "npz"))
                csv += len(res.render_ellipsoid(o.ellipsoid, "csv"))
                before += plain_csv(res.ELLIPSOID_COLUMNS, run_files.ellipsoid_rows(o.ellipsoid))
    return {"runs": len(scenario.runs), "now_bytes": now, "csv_bytes": csv, "before_bytes": before,
            "ratio": before / now, "csv_ratio": before / csv}


def _du(path: Path, pattern: str = "**/*") -> int:
    return sum(p.stat().st_size for p in Path(path).glob(pattern) if p.is_file())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the jobs-1/2 comparison (median)")
    ap.add_argument("--json", action="store_true", help="also write bench/out/bench_job.json")
    args = ap.parse_args(argv)
    compiler.ensure_fmu("MusculoskeletalArm")
    compiler.ensure_fmu("ClosedLoopReach")
    scenarios = _scenarios()
    method, method_times = fair.fastest_method()
    out: dict = {"fair_method": method, "fair_method_times_s": method_times, "files": {}}

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # ---- the whole main job, as the README's first command runs it after set-up
        job_dir = tmp / "paper"
        t0 = time.perf_counter()
        subprocess.run(["make", "-s", "paper", f"OUT={job_dir}"], check=True, cwd=ROOT, capture_output=True,
                       env={**os.environ, "MAKEFLAGS": ""})
        job_s = time.perf_counter() - t0
        fair_total = sum(fair_seconds(s, method) for s in scenarios.values())
        report = job_dir / "report.html"
        _reacharm("report", job_dir, "--self-contained", "--output", tmp / "embedded.html")
        out["main_job"] = {"make_paper_s": job_s, "fair_s": fair_total, "ratio": fair_total / job_s,
                           "reaches": sum(len(s.runs) for s in scenarios.values()),
                           "report_bytes": report.stat().st_size, "figure_bytes": _du(job_dir, "**/*.png"),
                           "embedded_report_bytes": (tmp / "embedded.html").stat().st_size,
                           "results_bytes": _du(job_dir)}

        # ---- each paper file: default jobs with figures; -j 1 with and without figures
        with CosimEngine(compiler.ensure_fmu()) as engine:
            for name, s in scenarios.items():
                f = ROOT / "scenarios" / f"{name}.yaml"
                wall = _reacharm("run", f, "--out", tmp / "each")
                plots1 = _reacharm("run", f, "--out", tmp / "each1", "-j", "1")
                noplots1 = _reacharm("run", f, "--out", tmp / "each0", "-j", "1", "--no-plots")
                sim = simulation_seconds(s, engine)
                out["files"][name] = {"runs": len(s.runs), "wall_s": wall, "fair_s": fair_seconds(s, method),
                                      "figures_per_run_s": (plots1 - noplots1) / len(s.runs),
                                      "simulation_per_run_s": sim / len(s.runs)}
                print(f"  ... {name} done", file=sys.stderr)

        # ---- jobs 1 against 2 on the middle range, every figure
        f = ROOT / "scenarios" / "paper_middle_range.yaml"
        j1 = _median(lambda: _reacharm("run", f, "--out", tmp / "j1", "-j", "1"), args.repeat)
        j2 = _median(lambda: _reacharm("run", f, "--out", tmp / "j2", "-j", "2"), args.repeat)
        out["jobs"] = {"jobs1_s": j1, "jobs2_s": j2, "speedup": j1 / j2}
    out["bytes"] = result_bytes(scenarios["paper_middle_range"])

    def verdict(ok):
        return "met" if ok else "NOT met"

    mj, b, j = out["main_job"], out["bytes"], out["jobs"]
    print(f"fair baseline: {method} ({', '.join(f'{m} {t:.3f} s' for m, t in method_times.items())} per 5 s reach)")
    print(f"\nmain job `make paper` after set-up ({mj['reaches']} reaches, every figure, stability, report): "
          f"{mj['make_paper_s']:.1f} s; fair baseline of the same reaches, no figures: {mj['fair_s']:.1f} s")
    print(f"  ratio {mj['ratio']:.2f}x (goal >= {GOALS['job_vs_fair']:g}x: {verdict(mj['ratio'] >= GOALS['job_vs_fair'])}); "
          f"after set-up in at most {GOALS['make_paper_s']:g} s: {verdict(mj['make_paper_s'] <= GOALS['make_paper_s'])}")
    print("\nper paper file: `reacharm run FILE` (default jobs, every figure)")
    print(f"{'file':22s} {'runs':>4s} {'wall [s]':>9s} {'fair [s]':>9s} {'ratio':>7s} {'figures/run [s]':>16s} "
          f"{'simulation/run [s]':>19s}  figure goal")
    for name, e in out["files"].items():
        ok = e["figures_per_run_s"] <= e["simulation_per_run_s"]
        print(f"{name:22s} {e['runs']:4d} {e['wall_s']:9.2f} {e['fair_s']:9.2f} {e['fair_s'] / e['wall_s']:6.2f}x "
              f"{e['figures_per_run_s']:16.3f} {e['simulation_per_run_s']:19.3f}  <= simulation: {verdict(ok)}")
    walls = sum(e["wall_s"] for e in out["files"].values())
    fairs = sum(e["fair_s"] for e in out["files"].values())
    out["files_vs_fair"] = walls / fairs
    print(f"the {len(out['files'])} files: {walls:.1f} s against the fair baseline's {fairs:.1f} s: "
          f"{walls / fairs:.2f} times as long (goal <= {GOALS['files_vs_fair']:g}: "
          f"{verdict(walls / fairs <= GOALS['files_vs_fair'])})")
    print(f"\nresult files of paper_middle_range ({b['runs']} runs): {b['now_bytes'] / 1e6:.2f} MB now (.npz), "
          f"{b['before_bytes'] / 1e6:.2f} MB as plain CSV: {b['ratio']:.1f}x smaller "
          f"(goal >= {GOALS['bytes_ratio']:g}x: {verdict(b['ratio'] >= GOALS['bytes_ratio'])}); "
          f"{b['now_bytes'] / b['runs'] / 1e3:.0f} KB per run; with --csv (gzip CSV) {b['csv_bytes'] / 1e6:.2f} MB, "
          f"{b['csv_ratio']:.1f}x smaller ({verdict(b['csv_ratio'] >= GOALS['bytes_ratio'])})")
    print(f"main job results: {mj['results_bytes'] / 1e6:.1f} MB in all, of which figures {mj['figure_bytes'] / 1e6:.1f} MB")
    print(f"report: {mj['report_bytes'] / 1e6:.3f} MB with its figures linked (goal <= {GOALS['report_mb']:g} MB: "
          f"{verdict(mj['report_bytes'] <= GOALS['report_mb'] * 1e6)}); "
          f"{mj['embedded_report_bytes'] / 1e6:.1f} MB with every figure embedded (--self-contained)")
    print(f"\npaper_middle_range with every figure: --jobs 1 {j['jobs1_s']:.2f} s, --jobs 2 {j['jobs2_s']:.2f} s "
          f"(median of {args.repeat}): {j['speedup']:.2f}x (goal >= {GOALS['jobs2']:g}x: "
          f"{verdict(j['speedup'] >= GOALS['jobs2'])}; {os.cpu_count()} cores here)")

    if args.json:
        d = HERE / "out"
        d.mkdir(exist_ok=True)
        (d / "bench_job.json").write_text(json.dumps({"machine": platform.platform(), "python": platform.python_version(),
                                                      "goals": GOALS, **out}, indent=2) + "\n")
        print(f"wrote {d / 'bench_job.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
