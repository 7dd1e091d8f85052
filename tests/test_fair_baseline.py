"""The benchmarks' fair baseline (bench/fair_baseline.py) is the same closed loop as the engines.

It is a hand-optimised, independent implementation, so it is checked twice: against the
numpy reference arm with the controller in the right-hand side (bench/scipy_closed_loop.py,
continuous mode, written for clarity) and against the closed-loop FMU (fmu engine, Modelica).
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from reacharm import compiler
from reacharm.controllers import TaskSpaceController
from reacharm.engines.fmu_loop import FmuLoopEngine

BENCH = Path(__file__).resolve().parents[1] / "bench"


def _module(name):
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


fair = _module("fair_baseline")
plain = _module("scipy_closed_loop")


@pytest.fixture(scope="module")
def fmu_engine(plant_fmu):
    with FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), plant_fmu) as engine:
        yield engine


def test_default_rest_lengths_are_the_lengths_at_theta0():
    arm = fair.Arm()
    ref = plain.ra.muscle_lengths(np.asarray(arm.theta0))
    np.testing.assert_allclose(arm.l0, ref, rtol=1e-12)


@pytest.mark.parametrize("target, ke, zeta", [((-0.40, 0.20), 25.0, 0.0), ((-0.20, 0.40), 5.0, 1.0)])
def test_agrees_with_the_reference_loop(target, ke, zeta):
    """Same path and logged signals as the reference arm's continuous loop, 2 s at tight tolerance."""
    mine = fair.simulate(target, k=10.0, ke=ke, zeta=zeta, t_end=2.0, dt=1e-2, method="DOP853",
                         rtol=1e-10, atol=1e-12)
    ref = plain.simulate(target, k=10.0, ke=ke, zeta=zeta, t_end=2.0, dt=1e-2, mode="continuous",
                         rtol=1e-10, atol=1e-12)
    assert np.abs(mine["x"] - ref["x"]).max() < 1e-8
    for key in ("v", "abar", "F", "E"):
        np.testing.assert_allclose(mine[key], ref[key], rtol=1e-6, atol=1e-7, err_msg=key)


@pytest.mark.parametrize("method", fair.METHODS)
def test_every_method_follows_the_closed_loop_fmu(fmu_engine, method):
    """At the engines' tolerance each scipy method stays within 0.01 mm of the fmu engine."""
    target = (-0.40, 0.20)
    run = fmu_engine.run(target, TaskSpaceController(k=10.0, ke=25.0, zeta=0.0), t_end=5.0, dt=1e-3, tolerance=1e-10)
    mine = fair.simulate(target, k=10.0, ke=25.0, zeta=0.0, t_end=5.0, dt=1e-3, method=method)
    assert np.linalg.norm(mine["x"] - run.x, axis=1).max() < 1e-5
    np.testing.assert_allclose(mine["E"], run.E, rtol=1e-3, atol=1e-6)


def test_nonuniform_ke_and_other_arm_data():
    """A per-muscle ke and changed link data reach the loop (checked against the reference arm)."""
    ke = np.array([25.0, 20.0, 25.0, 20.0, 15.0, 15.0, 25.0, 20.0, 10.0])
    prm = plain.ra.params(m=np.array([2.1, 1.2, 0.4]))
    arm = fair.Arm(m=(2.1, 1.2, 0.4))
    mine = fair.simulate((-0.30, 0.30), ke=ke, t_end=1.0, dt=1e-2, method="DOP853", rtol=1e-10, atol=1e-12, arm=arm)
    ref = plain.simulate((-0.30, 0.30), ke=ke, t_end=1.0, dt=1e-2, prm=prm, mode="continuous",
                         rtol=1e-10, atol=1e-12)
    assert np.abs(mine["x"] - ref["x"]).max() < 1e-8
