"""``reacharm run --jobs N`` and ``--dask``: the same results whatever the workers, failures
kept to their runs, Ctrl-C keeps what is complete.

Dask is needed here (``pip install -e '.[dask]'``): without it the Dask tests fail, they are
not skipped.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from reacharm import api, cli
from reacharm.engines import ArmModel, EngineSpec
from reacharm.engines.cosim import CosimEngine as Plant
from reacharm.experiments import parallel, runs
from reacharm.experiments.checks import Check, Selector
from reacharm.experiments.scenario import load
from reacharm.outputs import results
from reacharm.outputs.results import WriteRunFiles

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / ".venv" / "bin"

SWEEP = """\
name: sweep
description: six short reaches with V and the damping ellipsoids
controller:
  - {k: 10, ke: [15, 25]}
  - {k: 10, ke: 5, zeta: 1}
targets:
  points: {short: [-0.20, 0.40], middle: [-0.40, 0.20]}
outputs: {ellipsoids: true}
simulation: {t_end: 0.3, dt: 0.001}
checks:
  - energy_monotone: true
compare:
  - {metric: max_force_N, less: {ke: 15}, than: {ke: 25}}
"""

GRID = """\
name: grid
description: four targets on a grid
controller: {k: 10, ke: 20}
targets:
  grid: {x: {min: -0.30, max: 0.0, n: 2}, y: {min: 0.30, max: 0.45, n: 2}}
outputs: {lyapunov: false}
simulation: {t_end: 0.3}
checks:
  - where: {target_x: {max: -0.1}}
    max_force: 100
"""

# elbow and wrist straight: the moment arms of l3, l4, l7, l8 vanish and Wbar Wbar^T is singular
OUTSTRETCHED = """\
name: outstretched
description: a posture the controller cannot act from
model: {theta0: [51.357, 0.0, 0.0]}
controller: {k: 10, ke: 20}
targets:
  points: {short: [-0.20, 0.40]}
simulation: {t_end: 0.3}
"""



def write(tmp_path, text, name):
    p = tmp_path / f"{name}.yaml"
    p.write_text(textwrap.dedent(text))
    return p


def run_cli(*argv) -> int:
    return cli.main(["run", *[str(a) for a in argv]])


def _drop(doc, field: str) -> None:
    """Remove a field named as in summary.json's timing_fields ('runs[].wall_time_s')."""
    head, _, rest = field.partition(".")
    if head.endswith("[]"):
        for item in doc[head[:-2]]:
            _drop(item, rest)
    elif rest:
        _drop(doc[head], rest)
    else:
        doc.pop(head)


def snapshot(out: Path) -> dict:
    """Every result file under ``out``: bytes, and summaries without their timing fields."""
    files = {}
    for p in sorted(out.rglob("*")):
        if not p.is_file():
            continue
        if p.name == "summary.json":
            doc = json.loads(p.read_text())
            assert doc["timing_fields"] == ["created", "runs[].wall_time_s"]
            for f in doc["timing_fields"]:
                _drop(doc, f)
            files[str(p.relative_to(out))] = doc
        else:
            files[str(p.relative_to(out))] = p.read_bytes()
    return files


@pytest.fixture(scope="module")
def plant(plant_fmu):
    with Plant(plant_fmu) as p:
        yield p


@pytest.fixture(scope="module")
def scheduler():
    """A Dask cluster reached by its address, as a remote one is: the results come over the wire."""
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  scheduler_kwargs={"dashboard_address": ":0"}) as c:
        yield c.scheduler_address


def test_serial_local_pool_and_dask_give_identical_results(tmp_path, plant_fmu, capsys, scheduler):
    files = [write(tmp_path, SWEEP, "sweep"), write(tmp_path, GRID, "grid")]
    snaps = {}
    for name, options in (("serial", ["--jobs", "1"]), ("jobs2", ["--jobs", "2"]),
                          ("dask", ["--dask", "local", "--jobs", "2"]), ("scheduler", ["--dask", scheduler])):
        out = tmp_path / name
        assert run_cli(*files, "--out", out, "--fmu", plant_fmu, "--no-plots", *options) == 0, name
        snaps[name] = snapshot(out)
        table = capsys.readouterr().out
        snaps[name]["table"] = table[:table.rindex("results in")]
    serial = snaps["serial"]
    assert len([f for f in serial if f.endswith(results.RUN_SUFFIX) and "ellipsoid" not in f]) == 10
    assert len([f for f in serial if f.endswith(results.ELLIPSOID_SUFFIX)]) == 6
    run = serial["sweep/summary.json"]["runs"][0]
    assert run["lyapunov"]["V_positive"] and run["ellipsoid"]["file"]  # V and ellipsoids came back
    assert serial["grid/summary.json"]["runs"][0]["lyapunov"] is None  # outputs.lyapunov: false
    for name in ("jobs2", "dask", "scheduler"):
        assert snaps[name].keys() == serial.keys(), name
        for f in serial:
            assert snaps[name][f] == serial[f], (name, f)


def test_figures_shared_with_idle_workers_are_the_serial_figures(tmp_path, plant_fmu, capsys):
    """With --jobs 2 the last scenario's figures are dealt between this process and the idle
    worker; every figure is the one a serial run draws, pixel for pixel."""
    from matplotlib.image import imread

    f = write(tmp_path, SWEEP, "sweep")
    for name, jobs in (("serial", "1"), ("pool", "2")):
        assert run_cli(f, "--out", tmp_path / name, "--fmu", plant_fmu, "--jobs", jobs) == 0, name
    capsys.readouterr()
    serial = sorted(p.name for p in (tmp_path / "serial" / "sweep" / "plots").glob("*.png"))
    assert "ellipsoids.png" in serial and len(serial) == 4 + 2 * 6
    for png in serial:
        a, b = (imread(tmp_path / d / "sweep" / "plots" / png) for d in ("serial", "pool"))
        assert a.shape == b.shape and np.array_equal(a, b), png


def test_figures_are_dealt_round_robin_to_idle_workers(tmp_path):
    """_draw_shared: most expensive first, every (n + 1)-th figure here, the rest elsewhere."""
    from concurrent.futures import ThreadPoolExecutor

    from reacharm.outputs import figures, results

    drawn = {}

    class Helpers:
        def __init__(self, idle):
            self.idle, self.pool = idle, ThreadPoolExecutor(1)

        def idle_workers(self):
            return self.idle

        def submit(self, fn, job):
            return self.pool.submit(lambda: drawn.setdefault(job[1], "worker"))

    jobs = [(None, name, {}) for name in "abcde"]
    real_jobs, real_draw = figures.figure_jobs, figures.draw
    try:
        figures.figure_jobs = lambda *a, **k: jobs
        figures.draw = lambda job: drawn.setdefault(job[1], "here")
        results._draw_shared(None, tmp_path, True, Helpers(1))
        assert drawn == {"a": "here", "b": "worker", "c": "here", "d": "worker", "e": "here"}
        drawn.clear()
        results._draw_shared(None, tmp_path, True, Helpers(0))  # nobody idle: all here
        assert set(drawn.values()) == {"here"} and len(drawn) == 5
    finally:
        figures.figure_jobs, figures.draw = real_jobs, real_draw


def test_the_fmu_engine_ships_both_fmus(tmp_path, plant_fmu, scheduler):
    """--engine fmu: the closed-loop FMU runs the reach, the plant FMU computes V in the workers."""
    scen = write(tmp_path, GRID.replace("outputs: {lyapunov: false}", "outputs: {ellipsoids: true}"), "grid")
    snaps = []
    for name, options in (("serial", ["--jobs", "1"]), ("jobs2", ["--jobs", "2"]), ("scheduler", ["--dask", scheduler])):
        out = tmp_path / name
        assert run_cli(scen, "--out", out, "--engine", "fmu", "--plant-fmu", plant_fmu, "--no-plots", *options) == 0
        snaps.append(snapshot(out))
    summary = snaps[0]["grid/summary.json"]
    assert summary["fmu"].endswith("ClosedLoopReach.fmu") and summary["runs"][0]["lyapunov"]["V_positive"]
    assert snaps[1] == snaps[0] and snaps[2] == snaps[0]


def test_workspace_heat_map_is_the_same_from_workers(tmp_path, plant_fmu):
    scen = write(tmp_path, GRID, "grid")
    for jobs in ("1", "2"):
        assert run_cli(scen, "--out", tmp_path / jobs, "--fmu", plant_fmu, "--jobs", jobs) == 0
    png = [(tmp_path / j / "grid" / "plots" / "workspace.png").read_bytes() for j in ("1", "2")]
    assert len(png[0]) > 20_000 and png[0] == png[1]
    assert sorted(p.name for p in (tmp_path / "2" / "grid" / "plots").iterdir()) == ["workspace.png"]
    from reacharm.outputs import report

    assert report.render(tmp_path / "2").count('alt="workspace.png"') == 1


@pytest.mark.parametrize("options", [["--jobs", "2"], ["--dask", "local", "--jobs", "2"], ["--dask"]],
                         ids=["jobs2", "dask", "scheduler"])
def test_runs_failing_in_workers_are_reported_and_the_rest_complete(tmp_path, plant_fmu, capsys, options, scheduler):
    if options == ["--dask"]:
        options = ["--dask", scheduler]
    files = [write(tmp_path, OUTSTRETCHED, "outstretched"), write(tmp_path, SWEEP, "sweep")]
    out = tmp_path / "res"
    assert run_cli(*files, "--out", out, "--fmu", plant_fmu, "--no-plots", *options) == 1
    captured = capsys.readouterr()
    lines = [line for line in captured.err.splitlines() if line.startswith("[")]
    assert len(lines) == 7
    assert any("outstretched/short_k10_ke20_zeta0: failed: run 'short_k10_ke20_zeta0' failed at t = 0.0000 s: "
               "singular Wbar Wbar^T in the controller" in line for line in lines)
    assert "7 runs, 1 failed to finish" in captured.out
    (entry,) = json.loads((out / "outstretched" / "summary.json").read_text())["runs"]
    assert entry["status"] == "failed" and entry["file"] is None and entry["error"]
    sweep = json.loads((out / "sweep" / "summary.json").read_text())
    assert all(r["status"] == "ok" and r["passed"] for r in sweep["runs"])


@dataclass(frozen=True)
class FatalCheck(Check):
    """A check that kills the worker process evaluating it, as a crash inside an FMU would."""

    def evaluate(self, result, run_metrics):
        os._exit(3)


@dataclass(frozen=True)
class RaisingCheck(Check):
    """A check that raises inside the worker: an error that is not a SimulationError."""

    def evaluate(self, result, run_metrics):
        raise MemoryError("Unable to allocate the moon")


def test_an_exception_in_a_worker_fails_that_run_only(tmp_path, plant, plant_fmu):
    tasks = _tasks(tmp_path, plant)
    tasks[1] = replace(tasks[1], checks=(RaisingCheck("raising", {}, Selector({}), "test"),))
    with parallel.LocalPool(EngineSpec.resolve("python", plant_fmu), 2) as pool:
        got = _by_index(pool.run(tasks))
    assert sorted(got) == list(range(6))
    assert got[1].error == f"run {tasks[1].spec.run_id!r} failed: MemoryError: Unable to allocate the moon"
    assert all(got[i].error is None for i in (0, 2, 3, 4, 5))


def _tasks(tmp_path, plant):
    """The runs of SWEEP, each sending its run file back as bytes (no samples)."""
    with ArmModel(plant.path) as model:
        scenario = load(write(tmp_path, SWEEP, "sweep"), model)
    return runs.tasks_of([scenario], finish=[WriteRunFiles(None, keep_samples=False)])


def _by_index(finished):
    return {task.index: o for task, o, _ in finished}


def test_a_run_that_kills_its_worker_fails_alone(tmp_path, plant, plant_fmu):
    tasks = _tasks(tmp_path, plant)
    fatal = FatalCheck("fatal", {}, Selector({}), "test")
    tasks[2] = replace(tasks[2], checks=(fatal,))
    expected = _by_index(parallel.Serial(plant).run([t for t in tasks if t.index != 2]))
    with parallel.LocalPool(EngineSpec.resolve("python", plant_fmu), 2) as pool:
        got = _by_index(pool.run(tasks))
    assert sorted(got) == list(range(6))
    assert got[2].error == (f"run {tasks[2].spec.run_id!r} failed: the worker process running it died "
                            "(it died again when the run was run alone)")
    for i, o in expected.items():
        assert got[i].error is None and got[i].metrics == o.metrics and got[i].files == o.files, i


def test_a_run_that_kills_its_dask_worker_fails_alone_and_its_batch_is_run_again(tmp_path, plant, plant_fmu):
    """On Dask the python engine's runs go in batches; a batch whose worker dies (after Dask's
    own retries) is sent again one run at a time: only the run that kills its worker fails."""
    import dask
    import distributed

    base = _tasks(tmp_path, plant)
    tasks = [replace(t, index=k * len(base) + t.index) for k in range(3) for t in base]  # 18: enough to batch
    fatal = FatalCheck("fatal", {}, Selector({}), "test")
    tasks[8] = replace(tasks[8], checks=(fatal,))
    expected = _by_index(parallel.Serial(plant).run([t for t in tasks if t.index != 8]))
    assert runs.batch_size(len(tasks), 2) >= runs.BATCH_MIN  # the cluster gets batches
    with dask.config.set({"distributed.scheduler.allowed-failures": 3}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                     scheduler_kwargs={"dashboard_address": ":0"}) as cluster, \
            parallel.DaskCluster(EngineSpec.resolve("python", plant_fmu), cluster.scheduler_address) as dask_run:
        got = _by_index(dask_run.run(tasks))
    assert sorted(got) == [t.index for t in tasks]
    # KilledWorker, or the cancellation of its last attempt when the worker took the FMUs with it
    assert got[8].error is not None and got[8].error.startswith(f"run {tasks[8].spec.run_id!r} failed: on the "
                                                                "Dask cluster: "), got[8].error
    for i, o in expected.items():
        assert got[i].error is None, (i, got[i].error)
        assert got[i].metrics == o.metrics, (i, "metrics")
        assert got[i].files == o.files, (i, "files")


@pytest.mark.parametrize("start_method", ["fork", "spawn"])  # Linux's default, and elsewhere's
def test_workers_killed_from_outside_are_replaced(tmp_path, plant, plant_fmu, start_method):
    """A worker killed mid-sweep (OOM killer, kill -9): the runs in flight are run again."""
    import multiprocessing

    tasks = _tasks(tmp_path, plant)
    expected = _by_index(parallel.Serial(plant).run(tasks))
    got = {}
    with parallel.LocalPool(EngineSpec.resolve("python", plant_fmu), 2, start_method=start_method) as pool:
        for task, o, _ in pool.run(tasks):
            if not got:
                prefix = f"{start_method.capitalize()}Process"
                victim = next(p for p in multiprocessing.active_children() if p.name.startswith(prefix))
                os.kill(victim.pid, signal.SIGKILL)
            got[task.index] = o
    assert sorted(got) == list(range(6))
    for i, o in expected.items():
        assert got[i].error is None and got[i].metrics == o.metrics and got[i].files == o.files, i


def test_missing_dask_is_a_clear_error(tmp_path, plant_fmu, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed raises ImportError
    scen = write(tmp_path, GRID, "grid")
    assert run_cli(scen, "--out", tmp_path / "res", "--fmu", plant_fmu, "--dask", "local") == 2
    assert capsys.readouterr().err == ("error: --dask needs the optional dependency dask[distributed]: "
                                       "pip install 'reacharm[dask]'\n")
    assert not (tmp_path / "res").exists()


def test_jobs_must_be_positive_and_not_given_with_a_scheduler_address(tmp_path, plant_fmu, capsys):
    scen = write(tmp_path, GRID, "grid")
    with pytest.raises(SystemExit):
        run_cli(scen, "--jobs", "0")
    assert "expected a number of worker processes >= 1, got '0'" in capsys.readouterr().err
    assert run_cli(scen, "--fmu", plant_fmu, "--dask", "tcp://127.0.0.1:1", "--jobs", "2") == 2
    assert "--jobs sets the workers of --dask local" in capsys.readouterr().err


@pytest.mark.parametrize("options", [["--jobs", "1"], ["--jobs", "2"], ["--dask", "local", "--jobs", "2"]],
                         ids=["serial", "jobs2", "dask"])
def test_ctrl_c_keeps_the_complete_scenarios(tmp_path, plant_fmu, options):
    first = write(tmp_path, GRID, "grid")
    long = write(tmp_path, GRID.replace("name: grid", "name: long").replace("n: 2}}", "n: 8}}")
                 .replace("ke: 20}", "ke: [10, 20, 30]}").replace("t_end: 0.3", "t_end: 5.0"), "long")
    out = tmp_path / "res"
    proc = subprocess.Popen([str(BIN / "reacharm"), "run", str(first), str(long), "--out", str(out),
                             "--fmu", str(plant_fmu), "--no-plots", *options],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not (out / "grid" / "summary.json").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C at a terminal does: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert (f"interrupted: results kept in {out} for 1 complete scenario(s): grid; "
            "not written (incomplete): long") in err
    assert "Traceback" not in err
    assert len(json.loads((out / "grid" / "summary.json").read_text())["runs"]) == 4
    assert sorted(p.name for p in out.iterdir()) == ["grid"]  # no staging directory left behind
    deadline = time.monotonic() + 10
    while _running_in_group(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _running_in_group(proc.pid)  # the workers are gone too


def test_ctrl_c_while_a_scenario_is_committed_counts_it_complete(tmp_path, plant_fmu, monkeypatch):
    """Ctrl-C right after a scenario's directory is swapped in (inside its commit) is held back
    until the scenario is counted complete: it is reported kept, not dropped."""
    from reacharm.experiments import sweep

    first = write(tmp_path, GRID, "grid")
    second = write(tmp_path, GRID.replace("name: grid", "name: other"), "other")
    real = results.ScenarioWriter.commit

    def commit_then_ctrl_c(self, index, result):
        real(self, index, result)
        if index == 0:
            os.kill(os.getpid(), signal.SIGINT)  # delivered here, between the swap and the count
            time.sleep(0.05)

    monkeypatch.setattr(results.ScenarioWriter, "commit", commit_then_ctrl_c)
    with pytest.raises(sweep.Interrupted) as caught:
        api.run([first, second], out_dir=tmp_path / "res", fmu=plant_fmu, jobs=1, plots=False)
    assert [r.name for r in caught.value.complete] == ["grid"] and caught.value.dropped == ["other"]
    assert sorted(p.name for p in (tmp_path / "res").iterdir()) == ["grid"]
    with sweep.ctrl_c_deferred():  # the handler is back afterwards: a later Ctrl-C still interrupts
        pass
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)


def _running_in_group(pgid: int) -> list[int]:
    """Processes of the process group that have not exited (zombies do not count)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            pids.append(int(stat.parent.name))
    return pids


def test_the_workspace_sweep_passes_its_checks_on_two_workers(workspace_sweep_results):
    rc, printed, out = workspace_sweep_results  # tests/conftest.py: `reacharm run ... --jobs 2`
    assert rc == 0
    assert "339 runs, 0 failed to finish; all checks pass" in printed
    import compare_summaries

    reference = ROOT / "tests" / "data" / "reference_metrics.json"
    assert compare_summaries.compare(reference, out, scenarios=["workspace_sweep"]) == []
    assert sorted(p.name for p in (out / "workspace_sweep" / "plots").iterdir()) == ["workspace.png"]
