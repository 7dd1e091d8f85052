"""Dense output in the Co-Simulation step and the block of steps in one call, on the toy
oscillator of tests/test_fmi_layer.py (whose solution is known in closed form).

The rules (fmu/src/layer.h, before ``RUN_CARRY`` and ``STEPS_DONE``): the first step of a run
lands on its communication point; while the host sets nothing after initialization the
integrator carries on past the communication points with its own step sizes and each step's
state comes from the continuous extension of DOPRI5 (never past a declared stopTime); the step
after the host sets an input, its slope or a parameter lands, and the integrator carries on
again from there (a host that sets an input before every step gets landing steps only, as
before dense output). An FMU state holds the
integrator's own trajectory. ``reacharm_fmi2DoStepsLog`` is the standard calls in a loop.
"""

from __future__ import annotations

import ctypes
import re
from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_void_p

import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model
from test_fmi_layer import (F, FMI2_ERROR, VR, Host, analytic, expect_error, fmu, initialize,  # noqa: F401
                            instantiate, unzipped)

DT = 0.01
ALL = list(range(10))  # every variable of the toy model


def accepted(host: Host) -> list[int]:
    """Integrator steps of each DoStep, from the logIntegrator messages."""
    return [int(re.search(r"(\d+) accepted", m)[1]) for _, c, m in host.messages if c == "logIntegrator"]


def kinds(host: Host) -> list[str]:
    """'dense' or 'landed' for each DoStep, from the logIntegrator messages."""
    return ["dense" if "by dense output" in m else "landed" for _, c, m in host.messages
            if c == "logIntegrator" and "reached" in m]


def integrator_times(host: Host) -> list[float]:
    """Where the integrator was after each dense-output step."""
    return [float(re.search(r"the integrator at t = (\S+);", m)[1]) for _, c, m in host.messages
            if c == "logIntegrator" and "by dense output" in m]


def logging_slave(unzipped, name="dense", tolerance=1e-8, stop_time=None, **values):
    host = Host()
    slave = instantiate(unzipped, host=host, name=name, logging_on=True)
    slave.setDebugLogging(True, ["logIntegrator"])
    slave.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=stop_time)
    slave.enterInitializationMode()
    if values:
        slave.setReal([VR[n] for n in values], list(values.values()))
    slave.exitInitializationMode()
    return slave, host


def steps(slave, t0: float, n: int, h: float = DT, drive: bool = False) -> np.ndarray:
    """n doSteps of h from t0 with all variables after each; ``drive``: set the input F (to
    its unchanged value) before every step, as a co-simulation master does."""
    rows = []
    for i in range(n):
        if drive:
            slave.setReal([VR["F"]], [F])
        slave.doStep(t0 + i * h, h)
        rows.append(slave.getReal(ALL))
    return np.array(rows)


# -- dense output -----------------------------------------------------------------------------

def test_an_undriven_run_carries_on_with_dense_output_within_the_tolerance(unzipped) -> None:
    free, free_host = logging_slave(unzipped, "free")
    driven, driven_host = logging_slave(unzipped, "driven")
    t = DT * np.arange(1, 501)
    x, v = analytic(t)
    runs = {"free": steps(free, 0.0, 500), "driven": steps(driven, 0.0, 500, drive=True)}
    for rows in runs.values():
        np.testing.assert_allclose(rows[:, VR["x"]], x, atol=2e-7)
        np.testing.assert_allclose(rows[:, VR["v"]], v, atol=2e-7)
        np.testing.assert_array_equal(rows[:, VR["pos"]], rows[:, VR["x"]])  # outputs at the same point
    # the first step lands, then the integrator goes its own way; driven, every step lands
    assert kinds(free_host) == ["landed"] + ["dense"] * 499
    assert kinds(driven_host) == ["landed"] * 500
    # far fewer integrator steps than samples, against at least one per sample when landing
    assert sum(accepted(free_host)) < 250 <= 500 <= sum(accepted(driven_host))
    assert accepted(free_host).count(0) > 250  # most samples fall inside a step already taken
    times = integrator_times(free_host)
    assert all(b >= a for a, b in zip(times, times[1:])) and all(ti >= tc - 1e-15 for ti, tc in zip(times, t[1:]))
    for s in (free, driven):
        s.freeInstance()


def test_setting_an_input_makes_the_next_step_land_and_the_integrator_carry_on_from_there(unzipped) -> None:
    slave, host = logging_slave(unzipped)
    free = steps(slave, 0.0, 20)
    slave.setReal([VR["F"]], [F])  # the same value: the next step lands all the same
    steps(slave, 0.2, 20)
    assert kinds(host) == ["landed"] + ["dense"] * 19 + ["landed"] + ["dense"] * 19
    # a reset starts a new run; a slope set lands the next step too
    slave.reset()
    host.messages.clear()
    initialize(slave)
    again = steps(slave, 0.0, 20)
    np.testing.assert_array_equal(again, free)
    slave.setRealInputDerivatives([VR["F"]], [1], [0.0])
    steps(slave, 0.2, 5)
    assert kinds(host) == ["landed"] + ["dense"] * 19 + ["landed"] + ["dense"] * 4
    # values set before the end of initialization are the run's start values: only the first step lands
    slave.reset()
    host.messages.clear()
    initialize(slave, F=1.0, k=5.0)
    steps(slave, 0.0, 5)
    assert kinds(host) == ["landed"] + ["dense"] * 4
    slave.freeInstance()


def test_the_integrator_never_steps_beyond_a_declared_stop_time(unzipped) -> None:
    stop = 1.234
    slave, host = logging_slave(unzipped, stop_time=stop)
    n = 123
    rows = steps(slave, 0.0, n)
    slave.doStep(n * DT, stop - n * DT)  # the last, shorter step to stopTime
    last = slave.getReal([VR["x"], VR["v"]])
    times = integrator_times(host)
    assert max(times) == stop and times[-1] == stop
    np.testing.assert_allclose(last, [a[-1] for a in analytic(np.array([stop]))], atol=2e-7)
    expect_error(slave.doStep, stop, DT)  # beyond stopTime: refused as before
    # without a stopTime the same samples come from steps that go on past 1.234
    unbounded, unbounded_host = logging_slave(unzipped, "unbounded")
    np.testing.assert_allclose(steps(unbounded, 0.0, n), rows, rtol=0, atol=1e-7)
    assert max(integrator_times(unbounded_host)) > stop
    for s in (slave, unbounded):
        s.freeInstance()


def test_a_large_step_takes_as_many_integrator_steps_as_it_needs(unzipped) -> None:
    slave, host = logging_slave(unzipped)
    slave.doStep(0.0, DT)
    slave.doStep(DT, 5.0 - DT)  # dense output from the integrator's own steps
    x = slave.getReal([VR["x"], VR["v"]])
    np.testing.assert_allclose(x, [a[-1] for a in analytic(np.array([5.0]))], atol=2e-7)
    assert kinds(host) == ["landed", "dense"] and accepted(host)[1] > 10
    slave.freeInstance()


def test_an_fmu_state_holds_the_integrators_own_trajectory(unzipped) -> None:
    slave, _ = logging_slave(unzipped)
    steps(slave, 0.0, 17)  # the integrator is now somewhere past t = 0.17
    state = slave.getFMUstate()
    reference = steps(slave, 0.17, 30)
    slave.setFMUstate(state)
    np.testing.assert_array_equal(steps(slave, 0.17, 30), reference)
    blob = slave.serializeFMUstate(state)
    other, _ = logging_slave(unzipped, "other")
    restored = other.deSerializeFMUstate(blob)
    other.setFMUstate(restored)
    np.testing.assert_array_equal(steps(other, 0.17, 30), reference)
    # a state taken before an input was set goes on undriven: the set belongs to the future
    slave.setFMUstate(state)
    slave.setReal([VR["F"]], [F])
    steps(slave, 0.17, 5)
    slave.setFMUstate(state)
    np.testing.assert_array_equal(steps(slave, 0.17, 30), reference)
    for s, st in ((slave, state), (other, restored)):
        s.freeFMUstate(st)
        s.freeInstance()


def test_a_step_whose_dense_attempt_fails_starts_again_from_the_communication_point(unzipped) -> None:
    """With negative damping the oscillation grows until der(x) overflows. A failure of the
    integrator carrying on says nothing yet about the step the host asked for (it may lie past
    the communication point): that step starts again from the communication point and lands,
    and only that landing's errors are logged."""
    slave, host = logging_slave(unzipped, d=-60.0)
    with pytest.raises(Exception):
        for i in range(2000):
            failed_at = i
            slave.doStep(i * DT, DT)
    notes = [k for k, (_, c, m) in enumerate(host.messages) if c == "logIntegrator" and "starts again" in m]
    errors = [k for k, (s, c, _) in enumerate(host.messages) if s == FMI2_ERROR]
    assert len(notes) == 1
    assert abs(float(host.messages[notes[0]][2].rsplit("t = ", 1)[1]) - failed_at * DT) < 1e-12
    assert len(errors) == 2 and notes[0] < errors[0]  # the model's message and the step's
    assert "model_rhs returned inf" in host.messages[errors[0]][2]
    assert "integration stopped" in host.messages[errors[1]][2]
    assert kinds(host)[-1] == "landed"
    slave.freeInstance()


# -- reacharm_fmi2DoStepsLog --------------------------------------------------------------------

def steps_log(slave):
    f = slave.dll.reacharm_fmi2DoStepsLog
    f.argtypes = [c_void_p, c_double, c_double, c_size_t, POINTER(c_uint), c_size_t, POINTER(c_double),
                  POINTER(c_size_t), c_size_t, c_double, c_int, POINTER(c_size_t), POINTER(c_int)]
    f.restype = c_int
    return f


def block(slave, n: int, vrs, checked=(), bound=np.inf, t0=0.0, h=DT, land=False):
    """(status, rows written, why it stopped, buffer) of one call."""
    buf = (c_double * (n * len(vrs)))(*([-1.0] * (n * len(vrs))))
    rows, why = c_size_t(99), c_int(99)
    status = steps_log(slave)(slave.component, t0, h, n, (c_uint * len(vrs))(*vrs), len(vrs), buf,
                              (c_size_t * max(1, len(checked)))(*checked), len(checked), bound, int(land),
                              ctypes.byref(rows), ctypes.byref(why))
    return status, rows.value, why.value, np.array(buf).reshape(n, len(vrs))


def per_step(slave, n: int, vrs, checked=(), bound=np.inf):
    """The same with the standard calls from the host."""
    rows, status, why = [], 0, 0
    for i in range(n):
        try:
            slave.doStep(i * DT, DT)
        except Exception as e:
            status, why = e.status, 1
            break
        rows.append(slave.getReal(vrs))
        if checked and not sum(rows[-1][j] ** 2 for j in checked) <= bound:
            why = 3
            break
    return status, len(rows), why, np.array(rows)


@pytest.mark.parametrize("case", ["whole", "bound", "failure"])
def test_a_block_of_steps_is_the_standard_calls_bit_for_bit(unzipped, case) -> None:
    values = {"d": -60.0} if case == "failure" else {}
    # |v| passes 1 m/s part-way through the first swing
    checked, bound = ((1,), 1.0) if case == "bound" else ((), np.inf)
    vrs = [VR["pos"], VR["v"], VR["x"], VR["acc"]]
    n = 1500 if case == "failure" else 300
    results, messages = {}, {}
    for how in ("block", "host"):
        slave, host = logging_slave(unzipped, how, **values)
        results[how] = (block if how == "block" else per_step)(slave, n, vrs, checked, bound)
        messages[how] = host.messages
        slave.freeInstance()
    (status, rows, why, buf), (status2, rows2, why2, ref) = results["block"], results["host"]
    assert (status, rows, why) == (status2, rows2, why2)
    assert why == {"whole": 0, "bound": 3, "failure": 1}[case] and (rows == n) == (case == "whole")
    assert status == (FMI2_ERROR if case == "failure" else 0)
    np.testing.assert_array_equal(buf[:rows], ref)
    assert (buf[rows:] == -1.0).all()  # nothing written after the stop
    assert messages["block"] == messages["host"]  # the same log, the failing step's errors too
    if case == "bound":  # the last row written is the first outside
        assert 10 < rows < n and buf[rows - 1, 1] ** 2 > bound and (buf[:rows - 1, 1] ** 2 <= bound).all()


def test_a_block_told_to_land_lands_every_step_as_a_driven_run_does(unzipped) -> None:
    vrs = [VR["x"], VR["v"]]
    landed, host = logging_slave(unzipped, "landed")
    status, rows, why, buf = block(landed, 100, vrs, land=True)
    assert (status, rows, why) == (0, 100, 0) and kinds(host) == ["landed"] * 100
    driven, _ = logging_slave(unzipped, "driven")
    np.testing.assert_array_equal(buf, steps(driven, 0.0, 100, drive=True)[:, vrs])
    steps(landed, 1.0, 3)  # the host's own steps after it carry on again
    assert kinds(host)[100:] == ["dense"] * 3
    for s in (landed, driven):
        s.freeInstance()


def test_a_block_refuses_bad_arguments_and_modes(unzipped) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    vrs = [VR["x"]]
    status, rows, why, _ = block(slave, 3, vrs)
    assert status == FMI2_ERROR and "reacharm_fmi2DoStepsLog: illegal call sequence" in host.last_error()
    initialize(slave)
    status, *_ = block(slave, 3, vrs, checked=(1,))
    assert status == FMI2_ERROR and "checked[0] = 1 is beyond a row of 1 values" in host.last_error()
    status, *_ = block(slave, 3, vrs, h=-1.0)
    assert status == FMI2_ERROR and "dt > 0" in host.last_error()
    status, rows, why, buf = block(slave, 0, vrs)
    assert (status, rows, why) == (0, 0, 0)
    status, rows, why, buf = block(slave, 3, [99])
    assert (status, rows, why) == (FMI2_ERROR, 0, 2) and "unknown value reference 99" in host.last_error()
    slave.freeInstance()
    model = instantiate(unzipped, cls=FMU2Model, host=host)
    status, *_ = block(model, 3, vrs)
    assert status == FMI2_ERROR and "only for Co-Simulation" in host.last_error()
    model.freeInstance()
