"""The batched python engine: N arm instances in lockstep, one vectorised controller call for the
instances due at a sample (python/reacharm/engines/batched.py).

A run gives the same samples in a batch as alone, to the last bit, whatever else is in the
batch (other targets, gains, holds, lengths, outputs, a run that fails), and the vectorised
controller gives each arm what the scalar one gives it.
"""

from __future__ import annotations

import numpy as np
import pytest

from reacharm.controllers import Gains, TaskSpaceController as Controller
from reacharm.engines import SimulationError
from reacharm.engines.cosim import CosimEngine

MIDDLE = (-0.40, 0.20)
SHORT = (-0.20, 0.40)


@pytest.fixture(scope="module", params=[False, True], ids=["dense", "land"])
def engine(request, plant_fmu):
    with CosimEngine(plant_fmu, land=request.param) as e:
        yield e


def _same(a, b):
    assert a.run_id == b.run_id
    assert set(a.signals) == set(b.signals)
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name], err_msg=f"{a.run_id}: {name}")
    np.testing.assert_array_equal(a.time, b.time)


def test_vectorised_controller_rows_are_the_scalar_controller():
    rng = np.random.default_rng(3)
    n = 40
    cs = [Controller(k=float(rng.uniform(5, 20)), ke=tuple(rng.uniform(5, 30, 9)), zeta=float(rng.uniform(0, 1)))
          for _ in range(n)]
    x, v, a, target = (rng.normal(size=(n, 2)) for _ in range(4))
    J, dJ = rng.normal(size=(n, 2, 3)), rng.normal(size=(n, 2, 3))
    W, dW = 0.03 * rng.normal(size=(n, 3, 9)), rng.normal(size=(n, 3, 9))
    p, dp = rng.uniform(0.5, 1.0, (n, 9)), rng.normal(size=(n, 9))
    gains = Gains.of(cs)
    abar, state = gains.solve(x, v, J, W, p, target)
    rate = gains.rate(state, v, J, W, p, a, dJ, dW, dp)
    for j, c in enumerate(cs):
        one, s1 = c.solve(x[j], v[j], J[j], W[j], p[j], target[j])
        np.testing.assert_array_equal(abar[j], one)
        np.testing.assert_array_equal(rate[j], c.rate(s1, v[j], J[j], W[j], p[j], a[j], dJ[j], dW[j], dp[j]))
        np.testing.assert_allclose(one, sum(c.terms(x[j], v[j], J[j], W[j], p[j], target[j])), rtol=1e-9, atol=1e-9)


def test_a_batch_gives_each_run_what_it_gives_alone(engine):
    """Reaches of different targets, gains, holds, lengths and outputs in one batch: bit for bit
    the runs made one at a time (each keeps its own controller steps)."""
    requests = [
        dict(target=MIDDLE, controller=Controller(k=10, ke=5), t_end=1.5, run_id="m5"),
        dict(target=MIDDLE, controller=Controller(k=10, ke=25, zeta=1), t_end=1.0, run_id="m25d"),
        dict(target=SHORT, controller=Controller(k=10, ke=15), t_end=1.2, run_id="s15"),
        dict(target=SHORT, controller=Controller(k=10, ke=5, zeta=1), t_end=0.8, run_id="s5d", outputs=("lm",)),
        dict(target=(-0.3, 0.3), controller=Controller(k=10, ke=20), t_end=1.0, run_id="zoh", hold="constant",
             step=0.002),
        dict(target=(-0.3, 0.3), controller=Controller(k=10, ke=20), t_end=1.0, run_id="fixed", input_tol=None,
             step=0.003),
        dict(target=MIDDLE, controller=Controller(k=10, ke=30), t_end=1.0, run_id="tilted",
             parameters={"theta0[3]": 0.7}),
        dict(target=SHORT, controller=Controller(k=10, ke=10), t_end=1.5, dt=0.0005, run_id="fine"),
    ]
    batch = engine.run_batch(requests)
    alone = [engine.run(**r) for r in requests]
    assert len(batch) == len(requests)
    for a, b in zip(batch, alone):
        _same(a, b)
    assert batch[3]["lm"].shape == (801, 9) and "lm" not in batch[0]
    # each run kept its own controller steps (abar_raw is a ramp between controller points,
    # kinked at each): no common step sequence was imposed
    points = [tuple(np.flatnonzero(np.abs(np.diff(r.abar_raw[:300], 2, axis=0)).max(1) > 1e-9) + 1)
              for r in batch[:3]]
    assert all(len(p) > 20 for p in points) and len(set(points)) == 3


def test_a_failing_run_fails_alone_and_the_batch_goes_on(engine):
    stretched = {f"theta0[{i}]": 0.0 for i in (1, 2, 3)}  # zero moment arms: Wbar Wbar^T singular
    good = dict(target=SHORT, controller=Controller(k=10, ke=20), t_end=0.5, run_id="good")
    stiff = dict(good, controller=Controller(k=1e7, ke=20), run_id="stiff")  # the FMU's integrator gives up
    negative = dict(good, parameters={"m[3]": -0.3}, run_id="negative")  # refused at initialisation
    failing = [dict(good, parameters=stretched, run_id="broken"), stiff, negative]
    out = engine.run_batch([good, *failing, dict(good, run_id="again")])
    alone = []
    for r in failing:
        with pytest.raises(SimulationError) as e:
            engine.run(**r)
        alone.append(e.value)
    assert "singular" in alone[0].reason and "fmi2DoStep failed" in alone[1].reason
    assert "more than 1000000 integrator steps" in alone[1].reason  # the instance's own FMU messages
    for got, want in zip(out[1:4], alone):
        assert isinstance(got, SimulationError) and str(got) == str(want) and got.time == want.time
        assert (got.result is None) == (want.result is None)
        if want.result is not None:
            _same(got.result, want.result)
    _same(out[0], engine.run(**good))
    _same(out[4], engine.run(**dict(good, run_id="again")))
    # the instances that failed are usable for the next batch
    after = engine.run_batch([good] * 4)
    for r in after:
        _same(r, out[0])


def test_an_argument_error_is_raised_before_any_run(engine):
    good = dict(target=SHORT, controller=Controller(k=10, ke=20), t_end=0.2, run_id="good")
    with pytest.raises(ValueError, match="hold"):
        engine.run_batch([good, dict(good, hold="cubic")])
    with pytest.raises(KeyError):
        engine.run_batch([good, dict(good, parameters={"nonsense": 1.0})])
    _same(engine.run_batch([good, good])[1], engine.run(**good))


def test_a_batch_on_the_fmi3_arm_is_the_runs_alone():
    """FMI 3.0 (the zero-order hold): the same block function (reacharm_fmi3DoStepsLog) and
    the same bits in a batch as alone."""
    from reacharm.engines import open_engine

    requests = [dict(target=t, controller=Controller(k=10, ke=ke), t_end=0.6, hold="constant", step=0.002,
                     run_id=f"r{j}") for j, (t, ke) in enumerate([(MIDDLE, 5), (SHORT, 25), ((-0.3, 0.3), 15)])]
    with open_engine("python", fmi=3) as e:
        assert e.fmi == 3
        batch = e.run_batch(requests)
        for b, q in zip(batch, requests):
            _same(b, e.run(**q))


def test_the_runner_batches_give_each_task_its_outcome_alone(engine):
    """runs.run_tasks (what the sweeps' workers call) on a batch: each outcome is run_task's for
    the task alone; a task whose arguments the engine refuses fails alone."""
    import dataclasses

    import yaml

    from reacharm.experiments import runs, scenario

    doc = yaml.safe_load("""
name: tiny
controller: {k: 10, ke: [5, 20, 25]}
targets: {points: {short: [-0.20, 0.40], middle: [-0.40, 0.20]}}
simulation: {t_end: 0.3, dt: 0.001}
checks: [{energy_monotone: true, max_force: 200}]
""")
    tasks = runs.tasks_of([scenario.from_dict(doc)])
    bad = dataclasses.replace(tasks[1], spec=dataclasses.replace(tasks[1].spec, parameters={"nonsense": 1.0}))
    for batch in (tasks, [tasks[0], bad, *tasks[2:]]):
        got, want = runs.run_tasks(batch, engine), [runs.run_task(t, engine) for t in batch]
        assert len(got) == len(batch) == 6
        for g, w in zip(got, want):
            assert (g.error, g.metrics, [c.passed for c in g.checks]) == (w.error, w.metrics,
                                                                           [c.passed for c in w.checks])
            if w.result is not None:
                _same(g.result, w.result)
    assert got[1].error is not None and "nonsense" in got[1].error and all(o.error is None for o in got[2:])


def test_a_batch_never_spans_two_scenario_files_but_spans_a_studys_samples():
    from types import SimpleNamespace

    from reacharm.experiments.runs import same_group

    def tasks(*names):
        return [SimpleNamespace(spec=SimpleNamespace(scenario=n)) for n in names]

    assert same_group(tasks("a", "a", "b", "a"), 64) == 2
    assert same_group(tasks("a", "a", "a"), 2) == 2
    assert same_group(tasks("s[0]", "s[1]", "s[7]", "t[0]"), 64) == 3
    assert same_group(tasks("b"), 64) == 1 and same_group([], 64) == 0
