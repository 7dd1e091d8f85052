"""Co-Simulation input interpolation and output derivatives of the generic FMI layer.

The toy oscillator of tests/fmi_layer/toy_model.c, x'' + d x' + k x = F(t), has a closed-form
response to a ramp F(t) = F0 + s t: the layer must reproduce it to the integrator's tolerance
when the host gives the slope with fmi2SetRealInputDerivatives, and cannot without it.
"""

from __future__ import annotations

import ctypes
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model

from fmi_layer.pipeline import unzip
from reacharm.compiler.fmu_package import build_fmu
from test_fmi_layer import D, F, FMI2_ERROR, K, VR, X0, Host, expect_error, initialize, instantiate, toy_spec

SLOPE = 0.8  # dF/dt of the ramp, N/s


def ramp_response(t, k=K, d=D, x0=X0, f0=F, slope=SLOPE, v0=0.0):
    """x, v and acc = F - d v - k x of the oscillator under F(t) = f0 + slope t."""
    t = np.asarray(t, dtype=float)
    b = slope / k  # particular solution a + b t
    a = f0 / k - slope * d / k**2
    sigma = d / 2
    wd = math.sqrt(k - sigma**2)
    e0, de0 = x0 - a, v0 - b
    A, B = e0, (de0 + sigma * e0) / wd
    decay = np.exp(-sigma * t)
    c, s = np.cos(wd * t), np.sin(wd * t)
    x = a + b * t + decay * (A * c + B * s)
    v = b + decay * ((B * wd - sigma * A) * c - (A * wd + sigma * B) * s)
    return x, v, f0 + slope * t - d * v - k * x


@pytest.fixture(scope="module")
def unzipped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("interp")
    return Path(unzip(build_fmu(toy_spec(), tmp / "Oscillator.fmu", build_dir=tmp / "build")))


def states(slave) -> np.ndarray:
    return np.array(slave.getReal([VR["x"], VR["v"]]))


def test_capabilities_are_declared(unzipped: Path) -> None:
    cs = read_model_description(str(unzipped)).coSimulation
    assert cs.canInterpolateInputs and cs.maxOutputDerivativeOrder == 1


def test_ramp_input_gives_the_closed_form_response(unzipped: Path) -> None:
    """One call of fmi2SetRealInputDerivatives at t = 0 ramps F over all following steps."""
    h, n = 0.1, 30
    times = h * np.arange(1, n + 1)
    x, v, _ = ramp_response(times)

    ramped = instantiate(unzipped, name="ramped")
    initialize(ramped, tolerance=1e-10)
    ramped.setRealInputDerivatives([VR["F"]], [1], [SLOPE])
    held = instantiate(unzipped, name="held")  # the best a zero-order hold can do
    initialize(held, tolerance=1e-10)
    got_ramped, got_held, inputs = [], [], []
    for i in range(n):
        held.setReal([VR["F"]], [F + SLOPE * i * h])
        ramped.doStep(i * h, h)
        held.doStep(i * h, h)
        got_ramped.append(states(ramped))
        got_held.append(states(held))
        inputs.append(ramped.getReal([VR["F"]])[0])
    exact = np.column_stack([x, v])
    assert np.max(np.abs(np.array(got_ramped) - exact)) < 1e-8
    assert np.max(np.abs(np.array(got_held) - exact)) > 1e-2
    # the input itself is on the ramp at every communication point
    np.testing.assert_allclose(inputs, F + SLOPE * times, rtol=1e-15)
    for slave in (ramped, held):
        slave.freeInstance()


def test_host_may_set_value_and_slope_at_every_step(unzipped: Path) -> None:
    """A first-order-hold host resets both at each point: the same exact ramp response."""
    h, n = 0.05, 40
    slave = instantiate(unzipped)
    initialize(slave, tolerance=1e-10)
    for i in range(n):
        slave.setReal([VR["F"]], [F + SLOPE * i * h])
        slave.setRealInputDerivatives([VR["F"]], [1], [SLOPE])
        slave.doStep(i * h, h)
    np.testing.assert_allclose(states(slave), ramp_response(n * h)[:2], atol=1e-8)
    slave.freeInstance()


def test_slope_set_before_setup_ramps_from_the_start_time(unzipped: Path) -> None:
    t0, h, n = 2.0, 0.1, 10
    slave = instantiate(unzipped)
    slave.setRealInputDerivatives([VR["F"]], [1], [SLOPE])  # while instantiated, time is 0
    slave.setupExperiment(tolerance=1e-10, startTime=t0)
    slave.enterInitializationMode()
    assert slave.getReal([VR["F"]]) == [F]
    slave.exitInitializationMode()
    for i in range(n):
        slave.doStep(t0 + i * h, h)
    np.testing.assert_allclose(states(slave), ramp_response(n * h)[:2], atol=1e-8)
    slave.freeInstance()


def test_slope_holds_until_set_again(unzipped: Path) -> None:
    """A value set with fmi2SetReal keeps the slope; slope 0 returns to a zero-order hold."""
    h = 0.1
    slave = instantiate(unzipped)
    initialize(slave)
    slave.setRealInputDerivatives([VR["F"]], [1], [SLOPE])
    slave.doStep(0.0, h)
    slave.doStep(h, h)
    assert slave.getReal([VR["F"]])[0] == pytest.approx(F + 2 * h * SLOPE, rel=1e-15)
    slave.setReal([VR["F"]], [3.0])
    slave.doStep(2 * h, h)
    assert slave.getReal([VR["F"]])[0] == pytest.approx(3.0 + h * SLOPE, rel=1e-15)
    slave.setRealInputDerivatives([VR["F"]], [1], [0.0])
    value = slave.getReal([VR["F"]])[0]
    slave.doStep(3 * h, h)
    assert slave.getReal([VR["F"]])[0] == value
    slave.freeInstance()


def test_output_derivatives_are_the_analytic_ones(unzipped: Path) -> None:
    """d(pos)/dt = v and d(acc)/dt = dF/dt - d acc - k v, along the ramp response."""
    slave = instantiate(unzipped)
    initialize(slave, tolerance=1e-10)
    slave.setRealInputDerivatives([VR["F"]], [1], [SLOPE])
    outputs = [VR["pos"], VR["acc"]]
    for i in range(10):
        slave.doStep(i * 0.1, 0.1)
        dpos, dacc = slave.getRealOutputDerivatives(outputs, [1, 1])
        x, v, acc = slave.getReal([VR["x"], VR["v"], VR["acc"]])
        assert dpos == v
        assert dacc == pytest.approx(SLOPE - D * acc - K * v, rel=1e-14, abs=1e-14)
        _, v_exact, acc_exact = ramp_response((i + 1) * 0.1)
        assert dacc == pytest.approx(SLOPE - D * acc_exact - K * v_exact, abs=1e-7)
    # without a slope, only the state part remains
    slave.setRealInputDerivatives([VR["F"]], [1], [0.0])
    v, acc = slave.getReal([VR["v"], VR["acc"]])
    assert slave.getRealOutputDerivatives([VR["acc"]], [1])[0] == pytest.approx(-D * acc - K * v)
    slave.freeInstance()


def test_derivative_orders_and_references_are_checked(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    initialize(slave)
    expect_error(slave.setRealInputDerivatives, [VR["F"]], [2], [1.0])
    assert "order 2 for 'F' is not supported" in host.last_error()
    expect_error(slave.setRealInputDerivatives, [VR["F"]], [0], [1.0])
    assert "must be >= 1" in host.last_error()
    expect_error(slave.setRealInputDerivatives, [VR["k"]], [1], [1.0])
    assert "'k'" in host.last_error() and "not an input" in host.last_error()
    expect_error(slave.getRealOutputDerivatives, [VR["acc"]], [2])
    assert "order 2 for 'acc'" in host.last_error() and "maxOutputDerivativeOrder" in host.last_error()
    expect_error(slave.getRealOutputDerivatives, [VR["x"]], [1])
    assert "'x'" in host.last_error() and "not an output" in host.last_error()
    # refused calls changed nothing: the input still holds
    slave.doStep(0.0, 0.1)
    assert slave.getReal([VR["F"]]) == [F]
    slave.freeInstance()
    model = instantiate(unzipped, cls=FMU2Model, host=host)
    vr, order, value = (ctypes.c_uint * 1)(VR["F"]), (ctypes.c_int * 1)(1), (ctypes.c_double * 1)(1.0)
    status = model.dll.fmi2SetRealInputDerivatives(ctypes.c_void_p(model.component), vr, 1, order, value)
    assert status == FMI2_ERROR
    assert "only for Co-Simulation" in host.last_error()
    model.freeInstance()


def test_fmu_state_keeps_the_input_slope(unzipped: Path) -> None:
    slave = instantiate(unzipped)
    initialize(slave, tolerance=1e-10)
    slave.setRealInputDerivatives([VR["F"]], [1], [SLOPE])
    for i in range(5):
        slave.doStep(i * 0.1, 0.1)
    state = slave.getFMUstate()
    blob = slave.serializeFMUstate(state)

    def go_on(s):
        rows = []
        for i in range(5, 15):
            s.doStep(i * 0.1, 0.1)
            rows.append(s.getReal([VR["x"], VR["v"], VR["F"], VR["acc"]]))
        return rows

    reference = go_on(slave)
    slave.setRealInputDerivatives([VR["F"]], [1], [-5.0])  # disturb, then restore
    slave.setFMUstate(state)
    assert go_on(slave) == reference
    other = instantiate(unzipped, name="other")
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    assert go_on(other) == reference
    np.testing.assert_allclose(np.array(reference)[:, :2],
                               np.column_stack(ramp_response(0.1 * np.arange(6, 16))[:2]),
                               atol=1e-8)
    other.freeFMUstate(restored)
    slave.freeFMUstate(state)
    other.freeInstance()
    slave.freeInstance()


def test_serialized_state_of_an_older_layer_is_refused(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    initialize(slave)
    state = slave.getFMUstate()
    blob = bytearray(slave.serializeFMUstate(state))
    _, version = struct.unpack_from("=II", blob)
    assert version == 3  # 3: the integrator's own trajectory for dense output
    for older in (1, 2):
        struct.pack_into("=I", blob, 4, older)
        expect_error(slave.deSerializeFMUstate, bytes(blob))
        assert f"layer version {older}" in host.last_error()
    corrupt = bytearray(slave.serializeFMUstate(state))
    struct.pack_into("=d", corrupt, len(corrupt) - 8, math.nan)
    expect_error(slave.deSerializeFMUstate, bytes(corrupt))
    assert "corrupt state" in host.last_error()
    slave.freeFMUstate(state)
    slave.freeInstance()
