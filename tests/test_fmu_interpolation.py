"""Input derivatives and output derivatives on the arm FMU (Co-Simulation).

Output derivatives must obey the arm's kinematics and power balance: dx/dt = J omega (the
output v), dl/dt = -vm (vm is the shortening velocity), dEkin/dt = tau . omega (no gravity,
no friction). And a co-simulation that gives the FMU the inputs' slopes (first-order hold)
must converge at second order in the communication step, a zero-order hold at first order.
"""

from __future__ import annotations

import ctypes
import shutil

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from scipy.integrate import solve_ivp

INPUTS = [f"abar[{i}]" for i in range(1, 10)]
STATES = [f"theta[{i}]" for i in (1, 2, 3)] + [f"omega[{i}]" for i in (1, 2, 3)]

# a smooth input signal: abar_i(t) = a0_i + a1_i sin(2 pi 2 Hz t + phase_i), always > 0
_rng = np.random.default_rng(3)
A0, A1, PHASE = _rng.uniform(10, 30, 9), _rng.uniform(5, 10, 9), _rng.uniform(0, 2 * np.pi, 9)
OMEGA = 2 * np.pi * 2.0


def abar(t: float) -> np.ndarray:
    return A0 + A1 * np.sin(OMEGA * t + PHASE)


def abar_dot(t: float) -> np.ndarray:
    return A1 * OMEGA * np.cos(OMEGA * t + PHASE)


class Arm:
    """The unzipped plant FMU and its value references."""

    def __init__(self, fmu):
        self.md = read_model_description(str(fmu))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.unzip = extract(str(fmu))

    def refs(self, names):
        return [self.vr[n] for n in names]

    def slave(self, tolerance: float) -> FMU2Slave:
        s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                      modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="cs")
        s.instantiate()
        s.setupExperiment(tolerance=tolerance, startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        return s


@pytest.fixture(scope="module")
def arm(plant_fmu):
    a = Arm(plant_fmu)
    yield a
    shutil.rmtree(a.unzip, ignore_errors=True)


def moving_slave(arm: Arm, t_end: float = 0.3, h: float = 0.01) -> FMU2Slave:
    """A slave driven with first-order-hold inputs up to t_end, so the arm moves."""
    s = arm.slave(1e-12)
    for i in range(int(round(t_end / h))):
        s.setReal(arm.refs(INPUTS), list(abar(i * h)))
        s.setRealInputDerivatives(arm.refs(INPUTS), [1] * 9, list(abar_dot(i * h)))
        s.doStep(i * h, h)
    return s


def s_time(s: FMU2Slave) -> float:
    return s.getRealStatus(2)  # fmi2LastSuccessfulTime


def test_output_derivatives_obey_kinematics_and_power_balance(arm):
    s = moving_slave(arm)
    try:
        for _ in range(5):
            names = ["x[1]", "x[2]"] + [f"lm[{i}]" for i in range(1, 10)] + ["Ekin"]
            d = dict(zip(names, s.getRealOutputDerivatives(arm.refs(names), [1] * len(names))))
            y = dict(zip(arm.outputs + STATES, s.getReal(arm.refs(arm.outputs + STATES))))
            assert abs(y["v[1]"]) + abs(y["v[2]"]) > 0.05  # the end point is moving
            for i in (1, 2):
                assert d[f"x[{i}]"] == pytest.approx(y[f"v[{i}]"], rel=1e-12, abs=1e-14)
            for i in range(1, 10):
                assert d[f"lm[{i}]"] == pytest.approx(-y[f"vm[{i}]"], rel=1e-12, abs=1e-14)
            power = sum(y[f"tau[{i}]"] * y[f"omega[{i}]"] for i in (1, 2, 3))
            assert abs(power) > 1e-2
            assert d["Ekin"] == pytest.approx(power, rel=1e-10)
            s.doStep(s_time(s), 0.01)
    finally:
        s.terminate()
        s.freeInstance()


def test_output_derivatives_match_finite_differences_with_ramped_inputs(arm):
    """Every output, including those the inputs drive (F, tau, p), against a one-sided
    second-order difference of the outputs over two tiny steps with the same ramp."""
    s = moving_slave(arm)
    try:
        t, delta = s_time(s), 1e-5
        s.setReal(arm.refs(INPUTS), list(abar(t)))
        s.setRealInputDerivatives(arm.refs(INPUTS), [1] * 9, list(abar_dot(t)))
        refs = arm.refs(arm.outputs)
        derivative = np.array(s.getRealOutputDerivatives(refs, [1] * len(refs)))
        y0 = np.array(s.getReal(refs))
        s.doStep(t, delta)
        y1 = np.array(s.getReal(refs))
        s.doStep(t + delta, delta)
        y2 = np.array(s.getReal(refs))
    finally:
        s.terminate()
        s.freeInstance()
    fd = (-3 * y0 + 4 * y1 - y2) / (2 * delta)
    scale = np.maximum(np.abs(derivative), 1e-3 * np.max(np.abs(derivative)))
    worst = np.argmax(np.abs(derivative - fd) / scale)
    assert np.max(np.abs(derivative - fd) / scale) < 1e-4, arm.outputs[worst]
    # the inputs' slopes matter: without them the muscle forces' derivatives would differ
    forces = [k for k, n in enumerate(arm.outputs) if n.startswith("F[")]
    assert np.max(np.abs(derivative[forces])) > 10.0


def _reference(arm: Arm, t_end: float):
    """The arm under the continuous input, Model Exchange + DOP853 at rtol 1e-12."""
    me = FMU2Model(guid=arm.md.guid, unzipDirectory=arm.unzip,
                   modelIdentifier=arm.md.modelExchange.modelIdentifier, instanceName="ref")
    me.instantiate()
    me.setupExperiment(startTime=0.0)
    me.enterInitializationMode()
    me.exitInitializationMode()
    me.enterContinuousTimeMode()
    x, dx = (ctypes.c_double * 6)(), (ctypes.c_double * 6)()
    me.getContinuousStates(x, 6)
    inputs = arm.refs(INPUTS)

    def rhs(t, state):
        x[:] = list(state)
        me.setTime(t)
        me.setContinuousStates(x, 6)
        me.setReal(inputs, list(abar(t)))
        me.getDerivatives(dx, 6)
        return np.array(dx)

    sol = solve_ivp(rhs, (0.0, t_end), np.array(x), method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=True)
    me.terminate()
    me.freeInstance()
    assert sol.success
    return sol.sol


def _cosim_error(arm: Arm, reference, t_end: float, h: float, first_order: bool) -> float:
    s = arm.slave(1e-12)
    inputs, states = arm.refs(INPUTS), arm.refs(STATES)
    error = 0.0
    for i in range(int(round(t_end / h))):
        s.setReal(inputs, list(abar(i * h)))
        if first_order:
            s.setRealInputDerivatives(inputs, [1] * 9, list(abar_dot(i * h)))
        s.doStep(i * h, h)
        error = max(error, np.max(np.abs(np.array(s.getReal(states)) - reference((i + 1) * h))))
    s.terminate()
    s.freeInstance()
    return error


def test_first_order_hold_converges_at_second_order_and_zero_order_hold_at_first(arm):
    t_end, steps = 0.5, np.array([0.02, 0.01, 0.005, 0.0025])
    reference = _reference(arm, t_end)
    orders, errors = {}, {}
    for first_order in (False, True):
        e = np.array([_cosim_error(arm, reference, t_end, h, first_order) for h in steps])
        errors[first_order] = e
        orders[first_order] = np.polyfit(np.log(steps), np.log(e), 1)[0]
    # measured: zero-order hold 1.06, first-order hold 2.09
    assert 0.85 < orders[False] < 1.25, orders
    assert 1.8 < orders[True] < 2.4, orders
    assert errors[True][-1] < errors[False][-1] / 20
