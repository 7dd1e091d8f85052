"""Co-simulation of the arm FMU with the controller: physics, logging, plant life cycle."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import reference_arm as ra
from reacharm.controllers import TaskSpaceController
from reacharm.experiments import metrics
from reacharm.engines import FmuError, SimulationError, session
from reacharm.engines.cosim import CosimEngine as Plant

SHORT = np.array([-0.20, 0.40])
MIDDLE = np.array([-0.40, 0.20])


@pytest.fixture(scope="module")
def plant(plant_fmu):
    with Plant(plant_fmu) as p:
        yield p


def _baseline():
    path = Path(__file__).resolve().parents[1] / "bench" / "scipy_closed_loop.py"
    spec = importlib.util.spec_from_file_location("scipy_closed_loop", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_reach_converges_and_energy_never_increases(plant):
    """Eq. (18)-(20): E = Ekin + k/2 |dx|^2 never increases while no input saturates."""
    r = plant.run(SHORT, TaskSpaceController(k=10.0, ke=20.0), t_end=3.0)
    m = metrics.of_run(r)
    assert m.final_error_m < 2e-3
    assert m.settling_time_s.y is not None
    e = m.energy_monotone
    assert e.value, e
    assert e.intervals_checked > 0.9 * e.intervals_total  # the check is not vacuous
    E = r.E
    assert E[-1] < 1e-3 * E[0]
    # the start is the paper's initial point, at rest
    np.testing.assert_allclose(r.x[0], [0.0, 0.60], atol=1e-4)
    np.testing.assert_allclose(r.omega[0], 0.0, atol=0)


def test_energy_check_can_fail(plant):
    """The energy check fails on an energy that rises: a real run's E (Eq. 19) played backwards (a
    negative viscosity c0 would make one, but the FMU now refuses c0 < 0, its declared range)."""
    r = plant.run(SHORT, TaskSpaceController(k=10.0, ke=20.0), t_end=0.5)
    assert metrics.energy_monotone(r.E, r.saturated)["value"]
    assert not metrics.energy_monotone(r.E[::-1], r.saturated[::-1])["value"]


def test_logged_force_is_that_of_the_held_input(plant):
    """F(t_i) in the log is the muscle force of abar(t_i), the input held over the next step."""
    r = plant.run(MIDDLE, TaskSpaceController(k=10.0, ke=5.0), t_end=0.4)
    for i in (0, 1, 57, 200, 400):
        out = ra.outputs(r.theta[i], r.omega[i], r.abar[i])
        np.testing.assert_allclose(r.F[i], out["F"], rtol=1e-6, atol=1e-8)
        np.testing.assert_allclose(r.x[i], out["x"], atol=1e-9)
    assert (r.abar >= 0).all()
    assert r.saturated.any(), "ke = 5 on the middle range saturates early on"


def test_agrees_with_the_scipy_closed_loop(plant):
    """Same closed loop, two implementations: FMU + controller vs numpy model + solve_ivp."""
    base = _baseline()
    r = plant.run(MIDDLE, TaskSpaceController(k=10.0, ke=25.0, zeta=1.0), t_end=0.3, tolerance=1e-12, hold="constant")
    b = base.simulate(MIDDLE, k=10.0, ke=25.0, zeta=1.0, t_end=0.3, dt=1e-3, rtol=1e-12, atol=1e-14)
    # both hold the controller over each 1 ms step: the same discrete-time loop. Measured:
    # 1.5e-13 m and 8.3e-11 N; bound at what the README claims for the paths (1e-11 m)
    assert np.abs(r.x - b["x"]).max() < 1e-11
    assert np.abs(r.abar - b["abar"]).max() < 1e-9


def test_plant_is_extracted_once_and_reset_between_runs(plant_fmu, monkeypatch):
    calls = []
    real = session.load_ready  # the FMU's unpacked, verified folder
    monkeypatch.setattr(session, "load_ready", lambda *a, **k: calls.append(a) or real(*a, **k))
    c = TaskSpaceController(k=10.0, ke=15.0)
    with Plant(plant_fmu) as p:
        first = p.run(SHORT, c, t_end=0.2)
        # a run with other parameters, then the first again: nothing is inherited
        other = p.run(SHORT, c, t_end=0.2, parameters={"c0": 0.5, "theta0[3]": 0.6})
        again = p.run(SHORT, c, t_end=0.2)
    assert len(calls) == 1
    assert not np.allclose(other.x, first.x)
    np.testing.assert_array_equal(again.x, first.x)
    np.testing.assert_array_equal(again.F, first.F)


def test_start_point_follows_theta0(plant):
    np.testing.assert_allclose(plant.start_point(), [0.0, 0.60], atol=1e-4)
    theta0 = np.radians([40.0, 70.0, 20.0])
    got = plant.start_point({f"theta0[{i + 1}]": t for i, t in enumerate(theta0)})
    np.testing.assert_allclose(got, ra.end_point(theta0), atol=1e-12)


def test_a_refused_run_names_run_time_and_reason_and_the_plant_recovers(plant):
    with pytest.raises(SimulationError) as info:
        # a negative hand mass: outside the FMU's declared range, refused before the run starts
        plant.run(SHORT, TaskSpaceController(k=10.0, ke=20.0), t_end=1.0, run_id="broken",
                  parameters={"m[3]": -0.35})
    err = info.value
    assert "run 'broken' failed at t = 0.0000 s" in str(err) and err.run_id == "broken" and err.time == 0.0
    assert "m[3]" in err.reason and "range" in err.reason  # the FMU's own message is kept
    # the next run on the same plant is unaffected
    r = plant.run(SHORT, TaskSpaceController(k=10.0, ke=20.0), t_end=0.2)
    np.testing.assert_allclose(r.x[0], [0.0, 0.60], atol=1e-4)


def test_unknown_parameter_and_bad_steps_are_rejected(plant):
    with pytest.raises(KeyError, match="no_such_parameter"):
        plant.run(SHORT, TaskSpaceController(), t_end=0.1, parameters={"no_such_parameter": 1.0})
    with pytest.raises(ValueError, match="whole number of steps"):
        plant.run(SHORT, TaskSpaceController(), t_end=0.1005, dt=1e-3)


def test_missing_fmu_is_a_clear_error(tmp_path):
    with pytest.raises(FmuError, match="FMU not found"):
        Plant(tmp_path / "nothing.fmu")
