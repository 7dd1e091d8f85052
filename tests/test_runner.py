"""``reacharm run`` / ``reacharm report``: outputs, exit codes, atomic writes, failures."""

import csv
import gzip
import io
import json
import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

import reacharm
from reacharm import cli
from reacharm.engines import SimulationError
from reacharm.engines.cosim import CosimEngine as Plant
from reacharm.experiments import runs
from reacharm.outputs import figures, figures_run, results
from reacharm.outputs.atomic import write_atomically
from reacharm.outputs.progress import Progress

SCENARIO = """\
name: tiny
description: two short reaches for the runner tests
controller:
  k: 10
  ke: [20, 25]
targets:
  points: {short: [-0.20, 0.40]}
simulation: {t_end: 0.3, dt: 0.001}
checks:
  - energy_monotone: true
    max_force: 200
"""


@pytest.fixture(scope="module")
def plant(plant_fmu):
    with Plant(plant_fmu) as p:
        yield p


def write(tmp_path, text, name="tiny.yaml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def main(*argv) -> int:
    return cli.main([str(a) for a in argv])


def run_scenarios(paths, out, plant_fmu, *, plots=True, stream=None):
    """What ``reacharm run`` does, through the API: (all passed, table rows, comparisons)."""
    progress = Progress(stream=stream) if stream is not None else None
    done = reacharm.run(paths, out_dir=out, plots=plots, fmu=plant_fmu, jobs=1, progress=progress)
    rows = [(r.name, o) for r in done for o in r.runs]
    comparisons = [{"scenario": r.name, **c.to_dict()} for r in done for c in r.comparisons]
    return all(r.passed for r in done), rows, comparisons


def run_cli(*argv):
    return main("run", *argv)


def test_run_writes_summary_csv_and_plots(tmp_path, plant_fmu, capsys):
    scen = write(tmp_path, SCENARIO)
    out = tmp_path / "res"
    assert run_cli(scen, "--out", out, "--fmu", plant_fmu) == 0
    table = capsys.readouterr().out
    assert "short_k10_ke20_zeta0" in table and "pass" in table

    summary = json.loads((out / "tiny" / "summary.json").read_text())
    assert summary["passed"] is True
    assert [r["id"] for r in summary["runs"]] == ["short_k10_ke20_zeta0", "short_k10_ke25_zeta0"]
    run = summary["runs"][0]
    assert run["target"] == [-0.2, 0.4] and run["controller"] == {"k": 10.0, "ke": 20.0, "zeta": 0.0}
    m = run["metrics"]
    for key in ("final_error_m", "settling_time_s", "overshoot_m", "peak_speed_mps",
                "max_path_deviation_m", "max_force_N", "energy_monotone"):
        assert key in m
    assert set(m["settling_time_s"]) == {"x", "y"}
    assert m["energy_monotone"]["tolerance_rule"]
    assert {c["check"] for c in run["checks"]} == {"energy_monotone", "max_force", "range_of_motion", "physiological_force"}
    assert m["range_of_motion"]["outside"] is False  # the short reach stays in the human range

    assert run["file"] == "runs/short_k10_ke20_zeta0.npz"
    with np.load(out / "tiny" / run["file"]) as z:  # a plain numpy archive, one array per signal
        assert z.files == list(results.RUN_ARRAYS) == ["time", "x", "v", "theta", "omega", "abar", "F", "E", "V"]
        assert z["time"].dtype == np.float64 and all(z[k].dtype == np.float32 for k in z.files[1:])
        time_, x, F = z["time"], z["x"], z["F"]
    np.testing.assert_allclose(time_, np.arange(301) * 1e-3, atol=1e-12)
    np.testing.assert_allclose(x[0], [0.0, 0.6], atol=1e-4)
    assert F.shape == (301, 9)
    loaded = results.load_run(out / "tiny" / run["file"])
    assert loaded["x"].shape == (301, 2) and loaded["F"].shape == (301, 9) and loaded["x"].dtype == np.float64
    np.testing.assert_array_equal(loaded["x[2]"], x[:, 1])

    pngs = {p.name for p in (out / "tiny" / "plots").glob("*.png")}
    assert {"paths.png", "speed.png", "transients.png", "stick_short_k10_ke20_zeta0.png",
            "forces_short_k10_ke25_zeta0.png"} <= pngs

    # the report links every figure where it is; --self-contained embeds them instead
    assert main("report", out) == 0
    page = (out / "report.html").read_text()
    linked = re.findall(r'src="([^"]+\.png)"', page)
    assert sorted(Path(src).name for src in linked) == sorted(pngs)
    assert all((out / src).is_file() for src in linked) and "data:image" not in page
    assert "short_k10_ke25_zeta0" in page and 'src="http' not in page
    assert main("report", out, "--self-contained", "--output", tmp_path / "mail.html") == 0
    page = (tmp_path / "mail.html").read_text()
    assert page.count("data:image/png;base64,") == len(pngs)


def test_failing_check_exits_1(tmp_path, plant_fmu, capsys):
    scen = write(tmp_path, SCENARIO.replace("max_force: 200", "max_force: 0.5"))
    assert run_cli(scen, "--out", tmp_path / "res", "--fmu", plant_fmu, "--no-plots") == 1
    assert "FAIL checks[0].max_force" in capsys.readouterr().out
    summary = json.loads((tmp_path / "res" / "tiny" / "summary.json").read_text())
    assert summary["passed"] is False
    assert not (tmp_path / "res" / "tiny" / "plots").exists()


def test_scenario_error_exits_2_with_file_and_field(tmp_path, plant_fmu, capsys):
    scen = write(tmp_path, SCENARIO.replace("ke: [20, 25]", "ke: [20, x]"))
    assert run_cli(scen, "--out", tmp_path / "res", "--fmu", plant_fmu) == 2
    assert f"error: {scen}: controller.ke[1]: expected a number >= 0, got 'x'" in capsys.readouterr().err
    assert not (tmp_path / "res" / "tiny").exists()


def test_missing_fmu_exits_2(tmp_path, capsys):
    scen = write(tmp_path, SCENARIO)
    assert run_cli(scen, "--fmu", tmp_path / "missing.fmu", "--out", tmp_path / "res") == 2
    assert "FMU not found" in capsys.readouterr().err


def test_a_failed_run_does_not_stop_the_sweep(tmp_path, plant, monkeypatch):
    real = Plant.run

    def flaky(self, target, controller, **kw):
        if kw["run_id"] == "short_k10_ke20_zeta0":
            raise SimulationError(kw["run_id"], 0.123, "synthetic divergence")
        return real(self, target, controller, **kw)

    real_batch = Plant.run_batch

    def flaky_batch(self, requests):  # the runner hands the python engine its runs in batches
        requests = list(requests)
        out = real_batch(self, requests)
        return [SimulationError(q["run_id"], 0.123, "synthetic divergence") if q["run_id"] == "short_k10_ke20_zeta0"
                else o for q, o in zip(requests, out)]

    monkeypatch.setattr(Plant, "run", flaky)
    monkeypatch.setattr(Plant, "run_batch", flaky_batch)
    ok, rows, _ = run_scenarios([write(tmp_path, SCENARIO)], tmp_path / "res", plant.path, plots=False)
    assert not ok
    assert [o.error is None for _, o in rows] == [False, True]
    summary = json.loads((tmp_path / "res" / "tiny" / "summary.json").read_text())
    failed, good = summary["runs"]
    assert failed["status"] == "failed" and "failed at t = 0.1230 s: synthetic divergence" in failed["error"]
    assert good["status"] == "ok" and good["passed"]
    assert failed["file"] is None and good["file"] == f"runs/short_k10_ke25_zeta0{results.RUN_SUFFIX}"
    assert not (tmp_path / "res" / "tiny" / "runs" / f"short_k10_ke20_zeta0{results.RUN_SUFFIX}").exists()


@pytest.mark.parametrize("where", ["run", "plots"])
def test_interrupted_run_leaves_previous_results_untouched(tmp_path, plant, monkeypatch, where):
    scen = write(tmp_path, SCENARIO)
    out = tmp_path / "res"
    run_scenarios([scen], out, plant.path, plots=False)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}

    calls = []
    if where == "run":
        real = runs.score  # every run's outcome, batched or not

        def interrupted(*a, **k):
            calls.append(1)
            if len(calls) == 2:
                raise KeyboardInterrupt
            return real(*a, **k)

        monkeypatch.setattr(runs, "score", interrupted)
        exc = KeyboardInterrupt
    else:
        def broken(*a, **k):
            raise RuntimeError("disk full while plotting")

        monkeypatch.setattr(figures, "figure_jobs", broken)
        exc = RuntimeError
    with pytest.raises(exc):
        run_scenarios([scen], out, plant.path, plots=True)
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert [p.name for p in out.iterdir()] == ["tiny"]  # no temp dirs left behind


def test_write_atomically_replaces_a_complete_result(tmp_path):
    dest = tmp_path / "x"
    write_atomically(dest, lambda d: (d / "a").write_text("1"))
    write_atomically(dest, lambda d: (d / "b").write_text("2"))
    assert sorted(p.name for p in dest.iterdir()) == ["b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]


def test_progress_without_tty_prints_one_line_per_run(tmp_path, plant, capsys):
    import io

    stream = io.StringIO()
    run_scenarios([write(tmp_path, SCENARIO)], tmp_path / "res", plant.path, plots=False, stream=stream)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("[1/2] tiny/short_k10_ke20_zeta0: ok")


def test_stick_figure_geometry_is_the_model_geometry(plant, tmp_path):
    """The drawing takes the FMU's joints and attachment points: the last joint is x, each
    muscle segment has the length of Eq. (1) in the independent reference model."""
    import reference_arm as ra
    from reacharm.controllers import TaskSpaceController
    from reacharm.experiments.runs import GEOMETRY_OUTPUTS

    r = plant.run([-0.4, 0.2], TaskSpaceController(k=10.0, ke=10.0), t_end=0.5, outputs=GEOMETRY_OUTPUTS)
    for i in (0, 250, 500):
        np.testing.assert_allclose(r["joints"][i, -1], r.x[i], atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(r["insertion"][i] - r["origin"][i], axis=1),
                                   ra.muscle_lengths(r.theta[i]), rtol=1e-9)
    png = figures_run.plot_stick_figure(r, tmp_path / "stick.png")
    assert png.stat().st_size > 20_000


def test_plots_field_limits_the_figures_to_the_selected_runs(tmp_path, plant):
    """plots.runs: only the selected runs get a stick figure and forces (and log the geometry);
    plots.ellipsoids: the panels; the sweep figures still show every run."""
    text = SCENARIO.replace("ke: [20, 25]", "ke: [20, 25, 30]") + (
        "outputs: {ellipsoids: true}\nplots: {runs: {ke: 25}, ellipsoids: {ke: [20, 30]}}\n")
    seen = []
    real = figures.plot_ellipsoids

    def spy(ells, *args, **kw):
        seen.append(sorted(ells))
        return real(ells, *args, **kw)

    import unittest.mock

    with unittest.mock.patch.object(figures, "plot_ellipsoids", spy):
        ok, rows, _ = run_scenarios([write(tmp_path, text)], tmp_path / "res", plant.path)
    assert ok
    pngs = {p.name for p in (tmp_path / "res" / "tiny" / "plots").glob("*.png")}
    assert pngs == {"paths.png", "speed.png", "transients.png", "ellipsoids.png",
                    "stick_short_k10_ke25_zeta0.png", "forces_short_k10_ke25_zeta0.png"}
    assert seen == [["short_k10_ke20_zeta0", "short_k10_ke30_zeta0"]]
    tasks = runs.tasks_of([reacharm.load_scenario(write(tmp_path, text), model=None)], geometry=[True])
    assert [t.geometry for t in tasks] == [False, True, False]


def test_reused_run_figures_are_the_fresh_figures(plant, tmp_path):
    """A per-run figure drawn on the figure a worker reuses after another run (other
    target, gains, duration, number of postures) is pixel for pixel the figure drawn fresh."""
    from matplotlib.image import imread

    from reacharm.controllers import TaskSpaceController
    from reacharm.experiments.runs import GEOMETRY_OUTPUTS

    a = plant.run([-0.2, 0.4], TaskSpaceController(k=10.0, ke=30.0, zeta=1.0), t_end=2.0, outputs=GEOMETRY_OUTPUTS)
    b = plant.run([-0.4, 0.2], TaskSpaceController(k=10.0, ke=5.0), t_end=0.5, outputs=GEOMETRY_OUTPUTS)
    draw = {"stick": figures_run.plot_stick_figure, "forces": figures_run.plot_forces}
    for kind, plot in draw.items():
        figures_run.clear()
        fresh = imread(plot(b, tmp_path / f"{kind}_fresh.png"))
        plot(a, tmp_path / f"{kind}_a.png")
        reused = imread(plot(b, tmp_path / f"{kind}_reused.png"))
        assert fresh.shape == reused.shape and np.array_equal(fresh, reused), kind
        assert not np.array_equal(imread(tmp_path / f"{kind}_a.png"), reused)
    figures_run.clear()


def test_shipped_scenarios_pass_their_checks(tmp_path, plant):
    """The limits in scenarios/*.yaml hold for the current model (they were set from it)."""
    from pathlib import Path

    # the 339-run workspace sweep runs on two workers in tests/test_parallel.py, the studies
    # (study_*.yaml) in tests/test_study.py
    files = sorted(p for p in (Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml")
                   if p.name != "workspace_sweep.yaml" and not p.name.startswith("study_"))
    ok, rows, comparisons = run_scenarios(files, tmp_path / "res", plant.path, plots=False)
    failing = [(s, o.spec.run_id, o.error or [c.source for c in o.checks if not c.passed])
               for s, o in rows if not o.passed]
    failing += [c for c in comparisons if not c["passed"] and not c.get("flag_only")]
    assert ok and not failing, failing
    # the paper's claims that our defaults do not reproduce flag, they do not fail
    flagged = [c for c in comparisons if not c["passed"] and c.get("flag_only")]
    assert flagged and all(c.get("claim") for c in flagged)
    assert len(rows) == 42 and len(comparisons) == 89
    # and they give the numbers of tests/data/reference_metrics.json (see tests/compare_summaries.py)
    import compare_summaries

    reference = Path(__file__).resolve().parent / "data" / "reference_metrics.json"
    names = [f.stem for f in files]
    assert compare_summaries.compare(reference, tmp_path / "res", scenarios=names) == []


class Tty(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


def test_progress_bar_on_a_terminal(monkeypatch):
    from reacharm.outputs import progress

    clock = iter([100.0, 103.0, 110.0, 120.0])  # start, then 3 s per run: 1 of 4 done at 103 s
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    stream = Tty()
    bar = Progress(4, stream, width=8)
    bar.start("a")
    bar.finish("a", "ok", 0.1)
    bar.finish("b", "ok", 0.1)
    text = stream.getvalue()
    assert "\r[##......] 1/4 ETA 9 s a: ok" in text  # 3 s for 1 run, 3 left
    assert "\r[####....] 2/4 ETA 10 s b: ok" in text  # 10 s for 2 runs, 2 left
    bar.finish("c", "ok", 0.1)
    bar.finish("d", "ok", 0.1)
    assert "4/4 d: ok" in stream.getvalue() and stream.getvalue().endswith("\n")


def test_progress_bar_counts_failures_and_reports_each_on_its_own_line():
    stream = Tty()
    bar = Progress(3, stream, width=6)
    bar.finish("s/a", "ok", 0.1)
    bar.finish("s/b", "failed: run 'b' failed at t = 0.1 s: diverged", None, failed=True)
    bar.finish("s/c", "ok", 0.1)
    text = stream.getvalue()
    assert "\rs/b: failed: run 'b' failed at t = 0.1 s: diverged\n" in text  # stays on screen
    assert "\r[####..] 2/3 (1 failed) ETA" in text and "\r[######] 3/3 (1 failed) s/c: ok" in text


def test_run_logs_energy_lyapunov_and_ellipsoids(tmp_path, plant_fmu):
    """E (Eq. 19) and V (Eq. 29) in every run file; with outputs.ellipsoids the damping ellipsoid too."""
    scen = write(tmp_path, SCENARIO.replace("simulation:", "outputs: {ellipsoids: true}\nsimulation:"))
    out = tmp_path / "res"
    assert run_cli(scen, "--out", out, "--fmu", plant_fmu) == 0
    d = out / "tiny"
    data = results.load_run(d / "runs" / "short_k10_ke25_zeta0.npz")
    E, V, x = data["E"], data["V"], data["x"]
    # E(0) is the spring energy alone (the arm starts at rest): k/2 |x(0) - xd|^2 (float32 in the file)
    assert E[0] == pytest.approx(0.5 * 10 * np.sum((x[0] - [-0.2, 0.4]) ** 2), rel=1e-5)
    assert V[0] == pytest.approx(E[0], rel=1e-9)  # the cross term vanishes at rest
    assert np.all(V > 0) and not np.allclose(V, E)
    run = json.loads((d / "summary.json").read_text())["runs"][1]
    assert run["lyapunov"]["V_positive"] and run["lyapunov"]["beta"] > 0
    assert run["ellipsoid"]["file"] == "runs/short_k10_ke25_zeta0.ellipsoid.npz"
    ell = results.load_run(d / run["ellipsoid"]["file"])
    major, minor = ell["major_Ns_per_m"], ell["minor_Ns_per_m"]
    assert len(major) == 31 and np.all(major >= minor) and np.all(minor > 0)
    assert ell["D"].shape == (31, 2, 2) and np.array_equal(ell["D"][:, 0, 1], ell["D"][:, 1, 0])
    assert (d / "plots" / "ellipsoids.png").stat().st_size > 10_000
    # --no-ellipsoids overrides the scenario
    assert run_cli(scen, "--out", out, "--fmu", plant_fmu, "--no-ellipsoids", "--no-plots") == 0
    assert not (d / "runs" / "short_k10_ke25_zeta0.ellipsoid.npz").exists()
    assert not (d / "plots").exists()


def test_csv_on_request_holds_what_the_npz_holds(tmp_path, plant_fmu):
    """`reacharm run --csv` (or the scenario's outputs.file_format: csv): gzip CSV run and ellipsoid
    files with the standard columns, the values of the default .npz to the CSV's 6 significant
    digits, read by load_run and load_results alike; --npz overrides the scenario's csv."""
    scen = write(tmp_path, SCENARIO.replace("simulation:", "outputs: {ellipsoids: true}\nsimulation:"))
    assert run_cli(scen, "--out", tmp_path / "npz", "--fmu", plant_fmu, "--no-plots") == 0
    assert run_cli(scen, "--out", tmp_path / "csv", "--fmu", plant_fmu, "--no-plots", "--csv") == 0
    d = tmp_path / "csv" / "tiny"
    run = json.loads((d / "summary.json").read_text())["runs"][1]
    assert run["file"] == "runs/short_k10_ke25_zeta0.csv.gz"
    assert run["ellipsoid"]["file"] == "runs/short_k10_ke25_zeta0.ellipsoid.csv.gz"
    assert sorted(p.name for p in (d / "runs").iterdir()) == ["short_k10_ke20_zeta0.csv.gz",
                                                              "short_k10_ke20_zeta0.ellipsoid.csv.gz",
                                                              "short_k10_ke25_zeta0.csv.gz",
                                                              "short_k10_ke25_zeta0.ellipsoid.csv.gz"]
    with gzip.open(d / run["file"], "rt") as f:
        rows = list(csv.reader(f))
    assert rows[0] == results.CSV_COLUMNS and len(rows) == 1 + 301
    for name in (run["file"], run["ellipsoid"]["file"]):
        a = results.load_run(d / name)
        b = results.load_run(tmp_path / "npz" / "tiny" / name.replace(".csv.gz", ".npz"))
        assert set(a) <= set(b)
        for key in a:
            np.testing.assert_allclose(a[key], b[key], rtol=1e-5, atol=1e-9, err_msg=key)
    (back,) = reacharm.load_results(tmp_path / "csv")
    np.testing.assert_allclose(back["short_k10_ke25_zeta0"].samples.x, results.load_run(d / run["file"])["x"])
    # the scenario asks for CSV; --npz overrides it
    scen = write(tmp_path, SCENARIO.replace("simulation:", "outputs: {file_format: csv}\nsimulation:"))
    assert run_cli(scen, "--out", tmp_path / "scen", "--fmu", plant_fmu, "--no-plots") == 0
    assert (tmp_path / "scen" / "tiny" / "runs" / "short_k10_ke20_zeta0.csv.gz").is_file()
    assert run_cli(scen, "--out", tmp_path / "scen", "--fmu", plant_fmu, "--no-plots", "--npz") == 0
    assert sorted(p.name for p in (tmp_path / "scen" / "tiny" / "runs").iterdir()) == [
        "short_k10_ke20_zeta0.npz", "short_k10_ke25_zeta0.npz"]


def test_run_files_read_back_agree_with_the_run_in_memory_to_float32(plant_fmu, tmp_path):
    """What the figures and the reproduction compute from a re-read .npz is what they would from
    the samples in memory, to float32 precision (the CSV kept 6 significant digits: less)."""
    from reacharm.experiments import metrics

    result = reacharm.run(reacharm.load_scenario(write(tmp_path, SCENARIO)), fmu=plant_fmu)
    reacharm.save_results(result, tmp_path / "res", plots=False)
    (back,) = reacharm.load_results(tmp_path / "res")
    for o in result:
        a, b = o.samples, back[o.run_id].samples
        np.testing.assert_array_equal(b.time, a.time)  # float64: exactly
        for name in ("x", "v", "theta", "omega", "abar", "F"):
            np.testing.assert_allclose(b[name], a[name], rtol=2 ** -24, atol=1e-30, err_msg=name)
        np.testing.assert_allclose(b.E, a.E, rtol=2 ** -24, atol=1e-30)
        np.testing.assert_allclose(b["V"], o.monitors["V"], rtol=2 ** -24, atol=1e-30)
        np.testing.assert_array_equal(b.saturated, a.saturated)
        again = metrics.of_run(b, settling_fraction=o.spec.settling_fraction)
        for key in ("final_error_m", "max_force_N", "peak_speed_mps", "overshoot_m", "max_path_deviation_m"):
            assert getattr(again, key) == pytest.approx(getattr(o.metrics, key), rel=1e-6, abs=1e-7), key  # 1e-7 m: f32


def test_run_keeps_the_files_of_other_commands(tmp_path, plant_fmu):
    scen = write(tmp_path, SCENARIO)
    out = tmp_path / "res"
    (out / "tiny").mkdir(parents=True)
    (out / "tiny" / "stability.json").write_text("{}")
    (out / "tiny" / "runs").mkdir()
    (out / "tiny" / "runs" / "stale.csv").write_text("old")
    assert run_cli(scen, "--out", out, "--fmu", plant_fmu, "--no-plots") == 0
    assert (out / "tiny" / "stability.json").read_text() == "{}"
    assert not (out / "tiny" / "runs" / "stale.csv").exists()


def test_outputs_ellipsoids_must_be_a_boolean(tmp_path, plant_fmu, capsys):
    scen = write(tmp_path, SCENARIO.replace("simulation:", "outputs: {ellipsoids: maybe}\nsimulation:"))
    assert run_cli(scen, "--out", tmp_path / "res", "--fmu", plant_fmu) == 2
    err = capsys.readouterr().err
    assert "tiny.yaml" in err and "outputs.ellipsoids" in err and "true or false" in err
