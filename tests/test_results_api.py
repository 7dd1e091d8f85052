"""Results a notebook user can hold: one scenario in, one result out; a run by its id; samples
whether or not files were written; load_results the inverse of save_results; simulate with a
controller mapping; RunResult.to_pandas."""

from __future__ import annotations

import json

import numpy as np
import pytest

import reacharm
from reacharm import LyapunovSummary, Metrics, ScenarioResult, TaskSpaceController
from reacharm.outputs import jsonio

DOC = {
    "name": "notebook",
    "controller": {"k": 10, "ke": [10, 20]},
    "targets": {"points": {"middle": [-0.40, 0.20]}},
    "simulation": {"t_end": 0.5},
    "checks": {"max_force": 1000},
    "compare": [{"metric": "max_force_N", "less": {"ke": 10}, "than": {"ke": 20}}],
}
IDS = ["middle_k10_ke10_zeta0", "middle_k10_ke20_zeta0"]


@pytest.fixture(scope="module")
def in_memory(plant_fmu):
    return reacharm.run(DOC, fmu=plant_fmu)


@pytest.fixture(scope="module")
def written(plant_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    return reacharm.run(DOC, fmu=plant_fmu, out_dir=out, plots=False), out


def test_one_scenario_in_one_result_out_and_a_list_for_a_list(plant_fmu, in_memory):
    assert isinstance(in_memory, ScenarioResult) and [o.run_id for o in in_memory] == IDS
    listed = reacharm.run([DOC], fmu=plant_fmu)
    assert isinstance(listed, list) and len(listed) == 1
    np.testing.assert_array_equal(listed[0][IDS[1]].samples.x, in_memory[IDS[1]].samples.x)


def test_a_run_by_its_id(in_memory):
    assert in_memory[IDS[0]] is in_memory.run(IDS[0]) is in_memory.runs[0]
    with pytest.raises(KeyError, match="no run 'middle_k10_ke30_zeta0'; its runs are middle_k10_ke10_zeta0, "):
        in_memory["middle_k10_ke30_zeta0"]


def test_samples_are_there_whether_or_not_files_were_written(in_memory, written):
    on_disk, out = written
    saturated = []
    for run_id in IDS:
        mem, back = in_memory[run_id], on_disk[run_id]
        assert back.result is None  # not held in memory ...
        a, b = mem.samples, back.samples  # ... but read back from the run file when asked for
        assert b.run_id == run_id and b.controller == a.controller and b.engine == "python"
        np.testing.assert_allclose(b.time, a.time, rtol=0, atol=1e-12)  # time to 1e-9 s in the file
        for name in ("x", "v", "theta", "omega", "abar", "F"):
            np.testing.assert_allclose(b[name], a[name], rtol=1e-5, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(b.E, a.E, rtol=1e-5, atol=1e-12)
        np.testing.assert_array_equal(b.saturated, a.saturated)
        saturated.append(a.saturated)
    saturated = np.concatenate(saturated)
    assert saturated.any() and not saturated.all()  # the runs have samples of both kinds


def same(a, b) -> bool:
    """Equal, floats to the 12 significant decimals summary.json keeps."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return a == pytest.approx(b, rel=1e-11, abs=1e-12)
    return a == b


def test_load_results_returns_what_run_returned(written):
    on_disk, out = written
    (back,) = reacharm.load_results(out)
    assert isinstance(back, ScenarioResult) and back.name == "notebook" and back.written_to == out / "notebook"
    assert back.engine == "python" and back.fmu == on_disk.fmu
    assert back.scenario.runs == on_disk.scenario.runs  # the RunSpecs, field by field
    assert same([c.to_dict() for c in back.comparisons], [c.to_dict() for c in on_disk.comparisons])
    assert back.passed is on_disk.passed is True
    for a, b in zip(on_disk, back):
        assert (b.run_id, b.error, b.passed) == (a.run_id, None, True)
        assert type(b.metrics) is type(a.metrics) is Metrics and type(b.lyapunov) is type(a.lyapunov) is LyapunovSummary
        assert same(b.metrics.to_dict(), a.metrics.to_dict())
        assert same([c.to_dict() for c in b.checks], [c.to_dict() for c in a.checks])
        assert b.metrics.max_force_N == pytest.approx(a.metrics.max_force_N, rel=1e-11)
        own = lambda o: [c for c in o.checks if not c.source.startswith("default.")]  # noqa: E731
        (ca,), (cb,) = own(a), own(b)  # typed outcomes, in memory and read back
        assert (cb.check, cb.status, cb.passed, cb.limit) == (ca.check, ca.status, ca.passed, ca.limit) \
            == ("max_force", "pass", True, {"max_N": 1000.0})
        assert cb.value == pytest.approx(ca.value, rel=1e-11) and 10.0 < ca.value < 1000.0
        assert same(b.lyapunov.to_dict(), a.lyapunov.to_dict()) and b.lyapunov.to_dict() == b.monitors["summary"]
        np.testing.assert_array_equal(b.samples.x, a.samples.x)


def test_the_typed_records_are_summary_json_exactly(written):
    """Metrics, check and comparison outcomes and the Lyapunov summary: to_dict() of what run
    returned and of what load_results read back is the file's JSON, keys in the file's order."""
    on_disk, out = written
    doc = json.loads((out / "notebook" / "summary.json").read_text())
    (back,) = reacharm.load_results(out)
    assert len(doc["comparisons"]) == len(back.comparisons) == 1
    for result in (on_disk, back):
        assert json.dumps(jsonio.jsonable([c.to_dict() for c in result.comparisons])) == json.dumps(doc["comparisons"])
        for entry, o in zip(doc["runs"], result):
            for typed, block in ((o.metrics, entry["metrics"]), (o.lyapunov, entry["lyapunov"]),
                                 ([c.to_dict() for c in o.checks], entry["checks"])):
                assert json.dumps(jsonio.jsonable(typed)) == json.dumps(block)
    c = back.comparisons[0]
    assert (c.metric, c.less_run, c.than_run, c.passed) == ("max_force_N", IDS[0], IDS[1], True)
    assert c.less_value == pytest.approx(back[IDS[0]].metrics.max_force_N) and "pass" in c.message


def test_load_results_of_a_directory_without_results_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="no results"):
        reacharm.load_results(tmp_path)


def test_simulate_takes_a_controller_mapping_as_a_scenario_writes_it(plant_fmu):
    a = reacharm.simulate([-0.40, 0.20], {"k": 10, "ke": 25, "zeta": 1}, fmu=plant_fmu, t_end=0.3)
    b = reacharm.simulate([-0.40, 0.20], TaskSpaceController(k=10, ke=25, zeta=1), fmu=plant_fmu, t_end=0.3)
    np.testing.assert_array_equal(a.x, b.x)
    vec = reacharm.simulate([-0.40, 0.20], {"ke": [25] * 9}, fmu=plant_fmu, t_end=0.3)
    np.testing.assert_array_equal(vec.F, reacharm.simulate([-0.40, 0.20], {}, fmu=plant_fmu, t_end=0.3).F)
    with pytest.raises(ValueError, match="controller: unknown key 'kd'; expected k, ke, zeta"):
        reacharm.simulate([-0.40, 0.20], {"k": 10, "kd": 1}, fmu=plant_fmu)


def test_to_pandas_where_pandas_is_installed(in_memory):
    run = in_memory[IDS[0]].samples
    try:
        import pandas  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="needs pandas, which reacharm does not install"):
            run.to_pandas()
        return
    df = run.to_pandas()
    assert list(df.columns) == [c for c in run.to_dict() if c != "time"]
    np.testing.assert_array_equal(df.index.to_numpy(), run.time)
    np.testing.assert_array_equal(df["x[2]"].to_numpy(), run.x[:, 1])
