"""A model without states (a static controller block) through the real pipeline.

tests/fmi_layer/LayerTests/StaticController.mo maps inputs e to outputs through parameters
only: f = ke - k e (elementwise), fpos = max(0, f[1]), total = gain2 e[1] + f[2] with the
bound parameter gain2 = 2 k[1]. Both interfaces, the checkers, directional derivatives, the
ModelStructure and FMU state must work with nx = 0.
"""

from __future__ import annotations

import ctypes
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

from fmi_layer.pipeline import build_test_fmu, unzip

K1, K2, KE = 40.0, 25.0, 5.0
OUTPUTS = ["f[1]", "f[2]", "fpos", "total"]


def expected(e1, e2, k1=K1, k2=K2, ke=KE, gain2=None):
    gain2 = 2 * k1 if gain2 is None else gain2
    f1, f2 = ke - k1 * np.asarray(e1), ke - k2 * np.asarray(e2)
    return {"f[1]": f1, "f[2]": f2, "fpos": np.maximum(f1, 0.0), "total": gain2 * np.asarray(e1) + f2}


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("StaticController", tmp_path_factory.mktemp("static"))


@pytest.fixture(scope="module")
def unzipped(fmu: Path) -> str:
    return unzip(fmu)


@pytest.fixture(scope="module")
def vr(fmu: Path) -> dict[str, int]:
    return {v.name: v.valueReference for v in read_model_description(str(fmu)).modelVariables}


def start(unzipped: str, cls=FMU2Slave, **parameters: float):
    md = read_model_description(unzipped)
    refs = {v.name: v.valueReference for v in md.modelVariables}
    instance = cls(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="StaticController",
                   instanceName="static")
    instance.instantiate()
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    if parameters:
        instance.setReal([refs[n] for n in parameters], list(parameters.values()))
    instance.exitInitializationMode()
    return instance


def test_checkers_accept_it(fmu: Path) -> None:
    assert validate_fmu(str(fmu)) == []
    fmutool = Path(sys.executable).with_name("fmutool")
    proc = subprocess.run([str(fmutool), "-input", str(fmu), "-check"], capture_output=True,
                          text=True, timeout=120)
    report = proc.stdout + proc.stderr
    assert proc.returncode == 0, report
    assert "compliant with FMI-2.0" in report and "No semantic error" in report, report


def test_model_structure(fmu: Path) -> None:
    md = read_model_description(str(fmu))
    assert md.numberOfContinuousStates == 0 and md.derivatives == []
    assert [v.name for v in md.modelVariables if v.causality == "input"] == ["e[1]", "e[2]"]

    def deps(unknowns):
        return {u.variable.name: [d.name for d in u.dependencies] for u in unknowns}

    assert deps(md.outputs) == {"f[1]": ["e[1]"], "f[2]": ["e[2]"], "fpos": ["e[1]"],
                                "total": ["e[1]", "e[2]"]}
    assert deps(md.initialUnknowns) == {
        "f[1]": ["e[1]", "k[1]", "ke"], "f[2]": ["e[2]", "k[2]", "ke"],
        "fpos": ["e[1]", "k[1]", "ke"], "total": ["e[1]", "e[2]", "k[2]", "ke", "gain2"],
    }


@pytest.mark.parametrize("fmi_type", ["ModelExchange", "CoSimulation"])
def test_simulate_fmu_gives_the_static_map(fmu: Path, fmi_type: str) -> None:
    signal = np.array([(0.0, 0.1, -0.2), (1.0, -0.3, 0.4)],
                      dtype=[("time", float), ("e[1]", float), ("e[2]", float)])
    result = simulate_fmu(str(fmu), fmi_type=fmi_type, stop_time=1.0, output_interval=0.125,
                          input=signal, output=OUTPUTS, start_values={"k[2]": 30.0})
    t = result["time"]
    assert t[-1] == pytest.approx(1.0)
    e1, e2 = 0.1 - 0.4 * t, -0.2 + 0.6 * t
    if fmi_type == "CoSimulation":  # fmpy sets the inputs at t, then steps: held for a step
        e1, e2 = np.r_[e1[0], e1[:-1]], np.r_[e2[0], e2[:-1]]
    for name, value in expected(e1, e2, k2=30.0).items():
        np.testing.assert_allclose(result[name], value, rtol=1e-12, atol=1e-12, err_msg=name)


def test_cosimulation_step_by_step_with_ramped_inputs(unzipped, vr) -> None:
    slave = start(unzipped, **{"k[1]": 10.0})
    inputs = [vr["e[1]"], vr["e[2]"]]
    outputs = [vr[n] for n in OUTPUTS]
    h, slope = 0.1, np.array([0.5, -2.0])
    t = 0.0
    for i in range(5):
        e = np.array([0.2 - 0.1 * i, 0.05 * i])
        slave.setReal(inputs, list(e))
        assert slave.getReal(outputs) == pytest.approx(list(expected(*e, k1=10.0).values()))
        slave.setRealInputDerivatives(inputs, [1, 1], list(slope))
        derivative = slave.getRealOutputDerivatives(outputs, [1] * 4)
        f1 = KE - 10.0 * e[0]
        assert derivative == pytest.approx([-10.0 * slope[0], -K2 * slope[1],
                                            -10.0 * slope[0] if f1 > 0 else 0.0,
                                            20.0 * slope[0] - K2 * slope[1]])
        slave.doStep(t, h)
        t += h
        ramped = e + h * slope
        assert slave.getReal(inputs) == pytest.approx(list(ramped), rel=1e-15)
        assert slave.getReal(outputs) == pytest.approx(list(expected(*ramped, k1=10.0).values()))
    assert slave.getRealStatus(2) == pytest.approx(0.5)  # fmi2LastSuccessfulTime
    slave.terminate()
    slave.freeInstance()


@pytest.mark.parametrize("cls", [FMU2Slave, FMU2Model], ids=["CS", "ME"])
def test_directional_derivatives(unzipped, vr, cls) -> None:
    instance = start(unzipped, cls)
    if cls is FMU2Model:
        instance.enterContinuousTimeMode()
        none = (ctypes.c_double * 1)()
        instance.getContinuousStates(none, 0)
        instance.getDerivatives(none, 0)
    instance.setReal([vr["e[1]"], vr["e[2]"]], [0.5, 0.1])  # f[1] = -15 < 0: fpos is clamped
    unknowns, knowns = [vr[n] for n in OUTPUTS], [vr["e[1]"], vr["e[2]"]]
    jac = np.column_stack([instance.getDirectionalDerivative(unknowns, knowns, list(seed))
                           for seed in np.eye(2)])
    np.testing.assert_array_equal(jac, [[-K1, 0.0], [0.0, -K2], [0.0, 0.0], [2 * K1, -K2]])
    instance.setReal([vr["e[1]"]], [0.0])  # f[1] = 5 > 0
    assert instance.getDirectionalDerivative([vr["fpos"]], [vr["e[1]"]], [1.0]) == [-K1]
    instance.freeInstance()


def test_fmu_state_round_trip(unzipped, vr) -> None:
    slave = start(unzipped)
    inputs = [vr["e[1]"], vr["e[2]"]]
    slave.setReal(inputs, [0.3, -0.1])
    slave.setRealInputDerivatives(inputs, [1, 1], [1.0, 2.0])
    slave.doStep(0.0, 0.2)
    blob = slave.serializeFMUstate(slave.getFMUstate())
    other = start(unzipped)
    other.setFMUstate(other.deSerializeFMUstate(blob))
    for s in (slave, other):
        s.doStep(0.2, 0.3)
    refs = inputs + [vr[n] for n in OUTPUTS]
    assert other.getReal(refs) == slave.getReal(refs)
    assert slave.getReal(inputs) == pytest.approx([0.3 + 0.5, -0.1 + 1.0])
    slave.freeInstance()
    other.freeInstance()
