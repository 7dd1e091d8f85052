"""The closed-loop FMU (fmu engine) against the Python controller (python engine), and in other hosts.

Two implementations of one closed loop: ``CosimEngine`` runs the arm FMU with the Python
controller sampled every controller step and held in between (first-order hold by
default, zero-order hold on request), ``FmuLoopEngine`` runs ClosedLoopReach.fmu, whose
Modelica controller is evaluated inside the integrator. They must agree up to the hold's
error: O(step^2) for the first-order hold, O(step) for the zero-order hold.
"""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from reacharm import compiler
from reacharm.controllers import TaskSpaceController
from reacharm.experiments import metrics
from reacharm.engines import SimulationError, session, verify
from reacharm.engines.cosim import CosimEngine
from reacharm.engines.fmu_loop import FmuLoopEngine
from reacharm.engines.modelexchange import ModelExchange

MIDDLE = (-0.40, 0.20)
SHORT = (-0.20, 0.40)
BIN = Path(sys.executable).parent


@pytest.fixture(scope="module")
def closed_loop_fmu() -> Path:
    return compiler.ensure_fmu("ClosedLoopReach")


@pytest.fixture(scope="module")
def fmu_engine(closed_loop_fmu, plant_fmu):
    with FmuLoopEngine(closed_loop_fmu, plant_fmu) as engine:
        yield engine


@pytest.fixture(scope="module")
def python_engine(plant_fmu):
    with CosimEngine(plant_fmu) as engine:
        yield engine


def _path_difference(a, b) -> float:
    """Largest end-point distance between two runs sampled at the same times (m)."""
    np.testing.assert_allclose(a.time, b.time, rtol=0, atol=1e-12)
    return float(np.linalg.norm(a.x - b.x, axis=1).max())


# ------------------------------------------------------------------ compliance


def test_fmpy_validate_finds_no_problem(closed_loop_fmu):
    assert validate_fmu(str(closed_loop_fmu)) == []


def test_fmutool_reports_compliance(closed_loop_fmu):
    proc = subprocess.run([str(BIN / "fmutool"), "-input", str(closed_loop_fmu), "-check"],
                          capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert "seems to be compliant with FMI-2.0" in text and "No semantic error" in text, text


def test_shares_the_arm_fmu_defaults_and_start_point(closed_loop_fmu, fmu_engine, python_engine):
    """The plant inside ClosedLoopReach is the arm FMU's: every parameter under the same name
    and default, the same start."""
    assert fmu_engine.parameter_defaults == python_engine.parameter_defaults
    # Tables 1, 2 (30), l0 (9), c0, theta0, omega0 (3 each), l0Scale, the range of motion thetaMin,
    # thetaMax (3 each), the maximum forces Fmax (9) and the joint-limit coefficients kLimit, dLimit
    assert len(fmu_engine.parameter_defaults) == 46 + 1 + 6 + 9 + 2
    tilted = {"theta0[3]": 0.7}
    np.testing.assert_allclose(fmu_engine.start_point(tilted), python_engine.start_point(tilted), atol=1e-12)
    np.testing.assert_allclose(fmu_engine.start_point(), [0.0, 0.60], atol=1e-4)


# ------------------------------------------------------------------ the two engines agree

# (target, ke, zeta, bound on the path difference with the default first-order hold: steps
# controlled to a 0.01 N input tolerance, at most 5 ms, 1 ms samples). Measured: 0.003 ...
# 0.03 mm, the largest on the middle range with ke = 5 and no damper (a long saturated phase
# at up to 2.2 m/s); the zero-order hold at every 1 ms sample gave 0.1 ... 3.6 mm.
CASES = [
    (MIDDLE, 5.0, 0.0, 1e-4), (MIDDLE, 5.0, 1.0, 1e-4), (MIDDLE, 25.0, 0.0, 1e-4), (MIDDLE, 25.0, 1.0, 1e-4),
    (SHORT, 5.0, 0.0, 1e-4), (SHORT, 5.0, 1.0, 1e-4), (SHORT, 25.0, 0.0, 1e-4), (SHORT, 25.0, 1.0, 1e-4),
]


@pytest.mark.parametrize("target, ke, zeta, bound", CASES,
                         ids=[f"{'middle' if t == MIDDLE else 'short'}-ke{ke:g}-zeta{z:g}" for t, ke, z, _ in CASES])
def test_engines_agree_over_a_5s_reach(fmu_engine, python_engine, target, ke, zeta, bound):
    c = TaskSpaceController(k=10.0, ke=ke, zeta=zeta)
    a = fmu_engine.run(target, c, t_end=5.0, dt=1e-3)
    b = python_engine.run(target, c, t_end=5.0, dt=1e-3)
    diff = _path_difference(a, b)
    print(f"{target} ke={ke:g} zeta={zeta:g}: max path difference {diff * 1e3:.3f} mm")
    assert diff < bound
    assert np.linalg.norm(a.x[-1] - target) < 0.02  # both actually reach
    # same state at t = 0: both controllers give the same input
    np.testing.assert_allclose(a.abar[0], b.abar[0], rtol=1e-10, atol=1e-10)
    assert abs(a.saturated.mean() - b.saturated.mean()) < 0.01


def test_modelica_controller_is_the_python_controller(fmu_engine, plant_fmu):
    """Along a closed-loop FMU run, the Python TaskSpaceController fed with the arm FMU's J, W, p at the
    logged state gives the FMU's unsaturated abar, and the arm FMU gives its muscle forces."""
    c = TaskSpaceController(k=10.0, ke=5.0, zeta=1.0)
    r = fmu_engine.run(MIDDLE, c, t_end=1.5)
    me = ModelExchange(plant_fmu)
    try:
        names = (["x[1]", "x[2]", "v[1]", "v[2]"] + [f"J[{i},{j}]" for i in (1, 2) for j in (1, 2, 3)]
                 + [f"W[{i},{j}]" for i in (1, 2, 3) for j in range(1, 10)]
                 + [f"p[{i}]" for i in range(1, 10)] + [f"F[{i}]" for i in range(1, 10)])
        samples = np.linspace(0, len(r.time) - 1, 61).astype(int)
        saturated = 0
        for i in samples:
            y = np.array(list(me.outputs(np.concatenate([r.theta[i], r.omega[i]]), r.abar[i], names).values()))
            x, v, J, W, p, F = y[:2], y[2:4], y[4:10].reshape(2, 3), y[10:37].reshape(3, 9), y[37:46], y[46:]
            np.testing.assert_allclose(x, r.x[i], atol=1e-12)
            raw = c.unsaturated(x, v, J, W, p, np.array(MIDDLE))
            np.testing.assert_allclose(np.maximum(raw, 0.0), r.abar[i], rtol=1e-9, atol=1e-9)
            assert (raw.min() < 0) == r.saturated[i]
            np.testing.assert_allclose(F, r.F[i], rtol=1e-9, atol=1e-9)
            saturated += bool(r.saturated[i])
        assert 0 < saturated < len(samples)  # both branches of the saturation are compared
    finally:
        me.close()


@pytest.mark.parametrize("ke, zeta", [(5.0, 0.0), (25.0, 0.0)])
def test_difference_is_the_zero_order_hold(fmu_engine, python_engine, ke, zeta):
    """Zero-order hold: halving the controller step halves the difference, an O(step) error."""
    c = TaskSpaceController(k=10.0, ke=ke, zeta=zeta)
    steps = (4e-3, 2e-3, 1e-3, 5e-4)
    diffs = [_path_difference(fmu_engine.run(MIDDLE, c, dt=dt),
                              python_engine.run(MIDDLE, c, dt=dt, hold="constant", step=dt)) for dt in steps]
    print("middle ke=%g zeta=%g: " % (ke, zeta)
          + ", ".join(f"dt={dt * 1e3:g} ms: {d * 1e3:.3f} mm" for dt, d in zip(steps, diffs)))
    ratios = [d0 / d1 for d0, d1 in zip(diffs, diffs[1:])]
    assert all(1.5 < r < 2.5 for r in ratios), ratios  # first order


@pytest.mark.parametrize("ke, zeta", [(5.0, 1.0), (25.0, 0.0)])
def test_difference_is_second_order_with_the_first_order_hold(fmu_engine, python_engine, ke, zeta):
    """First-order hold: halving the controller step quarters the difference, an O(step^2) error."""
    c = TaskSpaceController(k=10.0, ke=ke, zeta=zeta)
    reference = fmu_engine.run(MIDDLE, c, tolerance=1e-9)
    steps = (4e-3, 2e-3, 1e-3)
    diffs = [_path_difference(reference, python_engine.run(MIDDLE, c, hold="linear", step=s, tolerance=1e-9,
                                                           input_tol=None))
             for s in steps]
    print("middle ke=%g zeta=%g: " % (ke, zeta)
          + ", ".join(f"step={s * 1e3:g} ms: {d * 1e3:.4f} mm" for s, d in zip(steps, diffs)))
    ratios = [d0 / d1 for d0, d1 in zip(diffs, diffs[1:])]
    assert all(3.0 < r < 6.0 for r in ratios), ratios  # second order


# (target, ke, zeta, settling-time tolerance): the paper's two Table 4 settings. With ke = 25
# the y coordinate leaves its 8 mm band for the last time at only 5.4 mm/s, so the hold's
# 0.1 mm path difference there moves the crossing by 18 ms.
METRIC_CASES = [(MIDDLE, 5.0, 1.0, 5e-3), (MIDDLE, 25.0, 0.0, 0.025)]


@pytest.mark.parametrize("target, ke, zeta, settle_tol", METRIC_CASES, ids=["ke5-zeta1", "ke25-zeta0"])
def test_engines_give_the_same_metrics(fmu_engine, python_engine, target, ke, zeta, settle_tol):
    c = TaskSpaceController(k=10.0, ke=ke, zeta=zeta)
    ma = metrics.of_run(fmu_engine.run(target, c))
    mb = metrics.of_run(python_engine.run(target, c))
    assert abs(ma.final_error_m - mb.final_error_m) < 1e-4
    for axis in ("x", "y"):
        assert abs(getattr(ma.settling_time_s, axis) - getattr(mb.settling_time_s, axis)) <= settle_tol, axis
    assert ma.settling_band_m == mb.settling_band_m
    assert abs(ma.overshoot_m - mb.overshoot_m) < 5e-4
    assert abs(ma.max_force_N - mb.max_force_N) < 0.05
    # Eq. (18)-(20): E never increases while no input saturates, checked on nearly every step
    ea, eb = ma.energy_monotone, mb.energy_monotone
    assert ea.value and eb.value
    assert abs(ea.intervals_checked - eb.intervals_checked) <= 5
    assert ea.intervals_checked > 0.85 * ea.intervals_total


def test_supported_overrides_reach_the_plant(fmu_engine, python_engine):
    """theta0, l0 and c0 overrides act in the fmu engine as in the python engine."""
    parameters = {"theta0[3]": 0.7, "l0[5]": 0.30, "c0": 0.5}
    c = TaskSpaceController(k=10.0, ke=20.0, zeta=0.0)
    a = fmu_engine.run(SHORT, c, t_end=2.0, parameters=parameters)
    b = python_engine.run(SHORT, c, t_end=2.0, parameters=parameters)
    default = fmu_engine.run(SHORT, c, t_end=2.0)
    assert _path_difference(a, b) < 1e-3
    assert _path_difference(a, default) > 10 * _path_difference(a, b)
    assert a.parameters == parameters


def test_is_a_drop_in_engine_for_the_runner(fmu_engine):
    """Scenario loading (a ring around the start) and one scored run, on the fmu engine."""
    from reacharm.engines import ArmModel
    from reacharm.experiments import runs, scenario as scenarios

    with ArmModel(fmu_engine.plant_path) as model:
        scenario = scenarios.load(Path(__file__).resolve().parents[1] / "scenarios" / "all_range.yaml", model)
    spec = next(s for s in scenario.runs if s.target_name == "A" and s.zeta == 1.0)
    outcome = runs.execute(spec, scenario.checks_for(spec), fmu_engine)
    assert outcome.error is None and outcome.passed, outcome.checks
    assert outcome.metrics.final_error_m < 2e-3


# ------------------------------------------------------------------ other hosts


def test_runs_in_a_second_host_with_the_same_result(closed_loop_fmu, fmu_engine, tmp_path):
    """fmucontainer drives the FMU with its own C importer: same path as direct CS, to 1e-9."""
    from fmu_manipulation_toolbox.assembly import Assembly

    shutil.copy(closed_loop_fmu, tmp_path / "ClosedLoopReach.fmu")
    (tmp_path / "cl.csv").write_text("rule;from_fmu;from_port;to_fmu;to_port\nFMU;ClosedLoopReach.fmu;;;\n")
    Assembly("cl.csv", fmu_directory=tmp_path, default_step_size="0.001").make_fmu()
    container = tmp_path / "cl.fmu"
    assert container.is_file()
    outputs = ["x[1]", "x[2]", "Ekin", "F[5]"]
    hosted = simulate_fmu(str(container), stop_time=5.0, output_interval=1e-3, output=outputs)
    # The container declares no stopTime to the FMU it hosts. Without one the FMU's integrator
    # takes its last step past 5 s (dense output, fmu/src/layer.h); with one it lands there,
    # which moves the samples of that last step by about 1e-9.
    direct = simulate_fmu(str(closed_loop_fmu), fmi_type="CoSimulation", stop_time=5.0,
                          output_interval=1e-3, output=outputs, set_stop_time=False)
    assert len(hosted) == len(direct) == 5001
    for name in outputs:
        np.testing.assert_allclose(hosted[name], direct[name], rtol=0, atol=1e-9, err_msg=name)
    # and the fmu engine is the same FMU run the same way (its defaults: middle range, ke = 25),
    # declaring stopTime as fmpy does by default
    declared = simulate_fmu(str(closed_loop_fmu), fmi_type="CoSimulation", stop_time=5.0,
                            output_interval=1e-3, output=["x[1]", "x[2]"])
    ours = fmu_engine.run(MIDDLE, TaskSpaceController(k=10.0, ke=25.0, zeta=0.0), t_end=5.0, dt=1e-3)
    np.testing.assert_allclose(ours.x, np.column_stack([declared["x[1]"], declared["x[2]"]]), rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours.x, np.column_stack([hosted["x[1]"], hosted["x[2]"]]), rtol=0, atol=1e-8)


def test_fmpy_command_line_runs_a_reach_from_parameters_only(closed_loop_fmu, fmu_engine, tmp_path):
    """`fmpy simulate` with start values only: Table 4's virtual damper, ke = 5, zeta = 1."""
    out = tmp_path / "reach.csv"
    proc = subprocess.run(
        [str(BIN / "fmpy"), "simulate", str(closed_loop_fmu), "--stop-time", "5", "--output-interval", "0.001",
         "--start-values", "xd[1]", "-0.4", "xd[2]", "0.2", "zeta", "1",
         *[arg for i in range(1, 10) for arg in (f"ke[{i}]", "5")], "--output-file", str(out)],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with out.open() as f:
        rows = list(csv.reader(f))
    columns = dict(zip(rows[0], np.array(rows[1:], dtype=float).T))
    x = np.column_stack([columns["x[1]"], columns["x[2]"]])
    assert columns["time"][-1] == 5.0
    assert np.linalg.norm(x[-1] - MIDDLE) < 5e-3
    # the start values arrived: it is the fmu engine's run of Table 4's damper setting
    ours = fmu_engine.run(MIDDLE, TaskSpaceController(k=10.0, ke=5.0, zeta=1.0), t_end=5.0, dt=1e-3)
    np.testing.assert_allclose(ours.x, x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ours.E, columns["E"], rtol=1e-9, atol=1e-12)


# ------------------------------------------------------------------ errors and life cycle


def test_unknown_override_is_a_clear_error_and_l0_follows_theta0(fmu_engine, python_engine):
    with pytest.raises(KeyError, match="unknown FMU parameter.*foo"):
        fmu_engine.check_parameters({"foo": 1.0})
    # l0 is computed from theta0 unless set: a tilted wrist moves the wrist muscles' rest lengths
    c = TaskSpaceController(k=10.0, ke=20.0)
    tilted = fmu_engine.run(MIDDLE, c, t_end=0.5, parameters={"theta0[3]": 0.7}, outputs=["lm"])
    kept = fmu_engine.run(MIDDLE, c, t_end=0.5, parameters={"theta0[3]": 0.7, "l0[7]": 0.2509},
                          outputs=["lm"])
    assert not np.allclose(tilted.F[:50], kept.F[:50])
    np.testing.assert_allclose(tilted.F[0], python_engine.run(MIDDLE, c, t_end=0.5,
                                                              parameters={"theta0[3]": 0.7}).F[0], rtol=1e-12)


def test_failed_run_names_run_and_reason_and_the_engine_recovers(fmu_engine):
    stretched = {f"theta0[{i}]": 0.0 for i in (1, 2, 3)}  # every moment arm of l1..l4, l7, l8 is 0
    with pytest.raises(SimulationError) as info:
        fmu_engine.run(SHORT, TaskSpaceController(k=10.0, ke=20.0), t_end=1.0, parameters=stretched, run_id="broken")
    err = info.value
    assert "run 'broken' failed at t = 0.0000 s" in str(err) and "FMU error" in str(err)
    assert "abarRaw" in err.reason  # the FMU's own message is kept
    assert len(err.result.time) == 0
    r = fmu_engine.run(SHORT, TaskSpaceController(k=10.0, ke=20.0), t_end=0.2)
    np.testing.assert_allclose(r.x[0], [0.0, 0.60], atol=1e-4)


def test_extracted_once_and_reset_between_runs(closed_loop_fmu, plant_fmu, monkeypatch):
    calls = []
    real = session.load_ready  # the FMU life cycle is session.FmuSession's
    monkeypatch.setattr(session, "load_ready", lambda *a, **k: calls.append(a) or real(*a, **k))
    c = TaskSpaceController(k=10.0, ke=15.0)
    with FmuLoopEngine(closed_loop_fmu, plant_fmu) as engine:
        first = engine.run(SHORT, c, t_end=0.3)
        engine.run(MIDDLE, TaskSpaceController(k=10.0, ke=5.0, zeta=1.0), t_end=0.3, parameters={"c0": 0.4})
        again = engine.run(SHORT, c, t_end=0.3)
        unzipped = engine._unzipdir
    assert len(calls) == 1
    assert unzipped.parent == verify.cache_root()  # kept for the next process with this FMU
    np.testing.assert_array_equal(first.x, again.x)
    np.testing.assert_array_equal(first.F, again.F)


def test_fmu_engine_refuses_a_scenario_with_an_unknown_parameter(tmp_path, capsys):
    """An override the arm does not have is a scenario error (exit 2), before any run."""
    from reacharm import cli

    scen = tmp_path / "bad.yaml"
    scen.write_text('name: bad\ncontroller: {k: 10, ke: 20}\nmodel: {"Lx[1]": 0.32}\n'
                    "targets:\n  points: {short: [-0.20, 0.40]}\nsimulation: {t_end: 0.2}\n")
    assert cli.main(["run", str(scen), "--engine", "fmu", "--out", str(tmp_path / "out"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml: model.Lx[1]: expected an FMU parameter name" in err
    assert not (tmp_path / "out" / "bad").exists()


def test_the_fmu_engine_refuses_a_hold_it_cannot_apply(fmu_engine, tmp_path, capsys):
    """hold and step set the python engine's sampled controller; the fmu engine's is continuous:
    asked for them, the engine raises, and a scenario that sets them is refused before any run."""
    c = TaskSpaceController(k=10.0, ke=20.0)
    for kw in ({"hold": "constant"}, {"step": 0.002}):
        with pytest.raises(ValueError, match="the fmu engine's controller is continuous"):
            fmu_engine.run(SHORT, c, t_end=0.1, **kw)
    from reacharm import cli

    scen = tmp_path / "held.yaml"
    scen.write_text("name: held\ncontroller: {k: 10, ke: 20}\ntargets:\n  points: {short: [-0.20, 0.40]}\n"
                    "simulation: {t_end: 0.2, hold: constant}\n")
    assert cli.main(["run", str(scen), "--engine", "fmu", "--out", str(tmp_path / "out"), "--no-plots"]) == 2
    assert "held.yaml: simulation.hold: expected no hold or step with the fmu engine" in capsys.readouterr().err
    assert not (tmp_path / "out" / "held").exists()
    assert cli.main(["run", str(scen), "--out", str(tmp_path / "out"), "--no-plots"]) == 0  # the python engine holds


def test_python_engine_follows_the_continuous_loop_in_every_shipped_scenario(plant_fmu, closed_loop_fmu):
    """With its default first-order hold the python engine's path is within 1 mm of the
    continuous closed loop (the fmu engine) in every run of every shipped scenario (the
    339-run workspace sweep on a few ke: tests/test_parallel.py runs the whole sweep)."""
    import reacharm

    # the studies (study_*.yaml) run in tests/test_study.py
    files = sorted(p for p in (Path(__file__).resolve().parents[1] / "scenarios").glob("*.yaml")
                   if p.name != "workspace_sweep.yaml" and not p.name.startswith("study_"))
    python = reacharm.run(files, engine="python", fmu=plant_fmu, ellipsoids=False)
    fmu = reacharm.run(files, engine="fmu", fmu=closed_loop_fmu, plant_fmu=plant_fmu, ellipsoids=False)
    worst = {}
    for a, b in zip(python, fmu):
        for oa, ob in zip(a.runs, b.runs):
            assert oa.spec.run_id == ob.spec.run_id and oa.error is None and ob.error is None
            worst[f"{a.name}/{oa.spec.run_id}"] = _path_difference(oa.result, ob.result)
    name = max(worst, key=worst.get)
    print(f"{len(worst)} runs, largest path difference {worst[name] * 1e3:.3f} mm ({name})")
    assert len(worst) == 42 and worst[name] < 1e-3


def test_leaving_the_reach_stops_at_the_first_sample_outside(fmu_engine, monkeypatch):
    """The end point is checked against the reach in blocks of samples: a run that leaves it is
    reported at the first sample outside, with the samples before it, as a per-sample check gives."""
    from reacharm.engines import fmu_loop

    c = TaskSpaceController(k=10.0, ke=5.0)
    outwards = (0.05, 0.68)  # farther from the shoulder than the start
    whole = fmu_engine.run(outwards, c, t_end=1.0)
    r = np.linalg.norm(whole.x, axis=1)
    limit = 0.5 * (r[0] + r.max())  # a reach the path crosses part-way through a block
    first = int(np.flatnonzero(r > limit * (1 + 1e-6))[0])
    assert first % fmu_loop._BLOCK not in (0, fmu_loop._BLOCK - 1)
    monkeypatch.setattr(fmu_loop, "arm_reach", lambda values: limit)
    with pytest.raises(SimulationError) as info:
        fmu_engine.run(outwards, c, t_end=1.0, run_id="far")
    err = info.value
    assert f"failed at t = {first * 1e-3:.4f} s" in str(err) and "beyond reach" in str(err)
    np.testing.assert_array_equal(err.result.x, whole.x[:first])


# ------------------------------------------------------------------ one C call per run

def _outcome(engine, monkeypatch, case):
    """What one run gives: its signals, or its error's time, reason and partial signals."""
    from reacharm.engines import fmu_loop

    kwargs = {"t_end": 1.0}
    target, c = MIDDLE, TaskSpaceController(k=10.0, ke=25.0)
    if case == "outputs":
        kwargs["outputs"] = ["lm", "J"]
    elif case == "beyond reach":  # part-way through the run (test_leaving_the_reach_...)
        target, c = (0.05, 0.68), TaskSpaceController(k=10.0, ke=5.0)
        monkeypatch.setattr(fmu_loop, "arm_reach", lambda values: 0.6335)
    elif case == "failing first sample":
        kwargs["parameters"] = {f"theta0[{i}]": 0.0 for i in (1, 2, 3)}
    elif case == "failing first step":
        kwargs["tolerance"] = 1e-300  # the step size falls to round-off at once
    try:
        r = engine.run(target, c, **kwargs)
        return {"signals": r.signals}
    except SimulationError as err:
        return {"t": err.time, "reason": err.reason,
                "partial": None if err.result is None else err.result.signals}


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], dict):
            assert a[key].keys() == b[key].keys()
            for name in a[key]:
                np.testing.assert_array_equal(a[key][name], b[key][name], err_msg=name)
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize("case", ["whole", "outputs", "beyond reach", "failing first sample", "failing first step"])
def test_one_call_per_run_logs_what_the_per_step_calls_log(fmu_engine, monkeypatch, case):
    """FmuLoopEngine does the steps of a run in one call of the FMU's reacharm_fmi2DoStepsLog; the
    standard calls per step (``steps_in_c = False``, or a binary without the function) give the
    same log bit for bit, and the same failure at the same sample with the FMU's same messages.
    (tests/test_fmi_dense_output.py fails a step part-way through a block.)"""
    from reacharm.engines import fmu_loop

    seen = []
    real = fmu_engine.c_function
    monkeypatch.setattr(fmu_engine, "c_function", lambda name, argtypes: seen.append(name) or real(name, argtypes))
    in_c = _outcome(fmu_engine, monkeypatch, case)
    used = fmu_loop.STEPS_LOG in seen
    monkeypatch.setattr(fmu_engine, "steps_in_c", False)
    per_step = _outcome(fmu_engine, monkeypatch, case)
    _assert_same(in_c, per_step)
    assert used == (case != "failing first sample")  # that one fails before any step
    if case in ("whole", "outputs"):
        assert "signals" in in_c
    else:
        assert {"beyond reach": "beyond reach", "failing first sample": "fmi2GetReal failed",
                "failing first step": "fmi2DoStep failed"}[case] in in_c["reason"]
        assert in_c["t"] > 0.1 if case == "beyond reach" else in_c["t"] == 0.0
    if case == "failing first step":
        assert "round-off" in in_c["reason"]  # the FMU's own message of the failing step


def test_a_binary_without_the_block_function_runs_per_step(fmu_engine, monkeypatch):
    from reacharm.engines import fmu_loop

    c = TaskSpaceController(k=10.0, ke=25.0)
    ours = fmu_engine.run(MIDDLE, c, t_end=0.5)
    real = fmu_engine.c_function

    def standard_only(name, argtypes):
        if name == fmu_loop.STEPS_LOG:
            raise AttributeError(name)  # as ctypes says for a symbol the library lacks
        return real(name, argtypes)

    monkeypatch.setattr(fmu_engine, "c_function", standard_only)
    other = fmu_engine.run(MIDDLE, c, t_end=0.5)
    for name in ours.signals:
        np.testing.assert_array_equal(ours.signals[name], other.signals[name], err_msg=name)
