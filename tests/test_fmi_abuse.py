"""The abuse the FMI layer must survive, against both front ends (FMI 2.0 and FMI 3.0): wrong
call order, bad references and values, NULL arrays, failing model evaluations, corrupt FMU
states, values outside their declared range. Each is an error with a message, never a crash,
and a refused call changes nothing.

On the toy oscillator of tests/fmi_layer/toy_model.c (states x, v; input F; outputs pos,
acc; parameters k, d, x0; model_init fails for k <= 0) and on
tests/fmi_layer/LayerTests/Ranges.mo.
"""

from __future__ import annotations

import math
import shutil
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from fmi_layer.hosts import ERROR, Host
from fmi_layer.pipeline import build_test_fmu
from reacharm.compiler.fmu_package import build_fmu
from test_fmi_layer import D, F, K, X0, analytic, toy_spec

VERSIONS = [2, 3]


def _unzip(fmu: Path) -> str:
    target = fmu.with_suffix(".unzipped")
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(target)
    return str(target)


@pytest.fixture(scope="module")
def toys(tmp_path_factory) -> dict[int, str]:
    out = {}
    for fmi in VERSIONS:
        tmp = tmp_path_factory.mktemp(f"toy{fmi}")
        out[fmi] = _unzip(build_fmu(toy_spec(), tmp / "Oscillator.fmu", build_dir=tmp / "build", fmi=fmi))
    return out


def toy(toys, fmi: int, interface: str = "CS", name: str = "toy") -> Host:
    return Host(toys[fmi], "Oscillator", fmi, interface, name)


def expect_error(call, *args, **kwargs) -> None:
    with pytest.raises(FMICallException) as info:
        call(*args, **kwargs)
    assert info.value.status == ERROR


@pytest.mark.parametrize("fmi", VERSIONS)
def test_wrong_call_order_is_rejected(toys, fmi) -> None:
    h = toy(toys, fmi)
    expect_error(h.fmu.doStep, 0.0, 0.1)
    assert f"{h.function('DoStep')}: illegal call sequence" in h.last_error()
    expect_error(h.fmu.exitInitializationMode)
    expect_error(h.get, "x")  # nothing to read before initialization
    h.enter_initialization()
    expect_error(h.enter_initialization)
    h.fmu.exitInitializationMode()
    assert h.raw("EnterContinuousTimeMode") == ERROR  # a Model Exchange function
    assert "only for Model Exchange" in h.last_error()
    h.fmu.terminate()
    expect_error(h.fmu.doStep, 0.0, 0.1)
    h.fmu.reset()
    h.initialize()
    h.fmu.doStep(0.0, 0.1)
    h.fmu.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_invalid_arguments_are_rejected_without_side_effects(toys, fmi) -> None:
    h = toy(toys, fmi)
    h.enter_initialization()
    expect_error(h.get_refs, [99])
    assert "unknown value reference 99" in h.last_error()
    expect_error(h.set_refs, [h.vr["F"], 99], [1.0, 1.0])
    expect_error(h.set, F=math.nan)
    assert "'F'" in h.last_error() and "not finite" in h.last_error()
    expect_error(h.set, k=math.inf)
    assert "'k'" in h.last_error()
    expect_error(h.set, pos=1.0)
    assert "'pos'" in h.last_error()
    expect_error(h.set, x=1.0)
    assert "'x'" in h.last_error()
    expect_error(h.set_integer, 0, 1)
    assert h.null_get() == ERROR
    assert "must not be NULL" in h.last_error()
    assert h.get("F", "k") == [F, K]  # a refused call with a valid first element changed nothing
    h.fmu.exitInitializationMode()

    expect_error(h.set, k=5.0)
    assert "'k'" in h.last_error() and "fixed" in h.last_error()
    expect_error(h.fmu.doStep, 1.0, 0.1)
    assert "does not match" in h.last_error()
    expect_error(h.fmu.doStep, 0.0, 0.0)
    expect_error(h.fmu.doStep, 0.0, -0.1)
    expect_error(h.output_derivative, "pos", 2)
    expect_error(h.output_derivative, "k", 1)  # not an output

    h.fmu.doStep(0.0, 0.5)  # none of this disturbed the simulation
    assert h.get("x", "v") == pytest.approx(list(analytic(0.5)), abs=1e-7)
    h.fmu.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_failing_model_enters_error_state_until_reset(toys, fmi) -> None:
    h = toy(toys, fmi)
    h.enter_initialization()
    h.set(k=-1.0)  # model_init refuses k <= 0
    expect_error(h.fmu.exitInitializationMode)
    assert "model_init failed" in h.last_error()
    expect_error(h.fmu.doStep, 0.0, 0.1)
    assert "state 'error'" in h.last_error()
    h.fmu.reset()
    h.enter_initialization()
    h.set(x0=1e308)  # k * x0 overflows
    h.fmu.exitInitializationMode()
    expect_error(h.get, "der(v)")
    assert "model_rhs returned -inf for 'der(v)'" in h.last_error()
    expect_error(h.fmu.doStep, 0.0, 0.1)
    h.fmu.reset()
    h.initialize()
    h.fmu.doStep(0.0, 0.1)
    assert h.get("x")[0] == pytest.approx(analytic(0.1)[0], abs=1e-7)
    h.fmu.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_corrupt_serialized_state_is_rejected(toys, fmi) -> None:
    h = toy(toys, fmi)
    h.initialize()
    state = h.get_state()
    blob = h.serialize(state)
    expect_error(h.deserialize, blob[:-8])
    expect_error(h.deserialize, b"\0" + blob[1:])
    assert "magic" in h.last_error()
    wrong = bytearray(blob)
    wrong[12] ^= 1  # nx
    expect_error(h.deserialize, bytes(wrong))
    assert "different FMU" in h.last_error()
    h.free_state(state)
    h.fmu.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_model_exchange_state_cannot_be_set_into_cosimulation(toys, fmi) -> None:
    me = toy(toys, fmi, "ME", "me")
    me.initialize()
    me_state = me.get_state()
    blob = me.serialize(me_state)
    cs = toy(toys, fmi, "CS", "cs")
    state = cs.deserialize(blob)
    expect_error(cs.set_state, state)
    assert "does not exist for this interface type" in cs.last_error()
    cs.free_state(state)
    me.free_state(me_state)
    me.fmu.freeInstance()
    cs.fmu.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_stop_time_is_enforced_in_cs(toys, fmi) -> None:
    h = toy(toys, fmi)
    h.enter_initialization(stop_time=1.0)
    h.fmu.exitInitializationMode()
    h.fmu.doStep(0.0, 1.0)
    expect_error(h.fmu.doStep, 1.0, 0.1)
    assert "stopTime" in h.last_error()
    h.fmu.freeInstance()


@pytest.mark.parametrize("fmi", VERSIONS)
def test_another_builds_token_is_refused(toys, fmi) -> None:
    with pytest.raises(Exception, match="Failed to instantiate"):
        Host(toys[fmi], "Oscillator", fmi, guid="{00000000-0000-0000-0000-000000000000}")


@pytest.mark.parametrize("fmi", VERSIONS)
def test_parameters_and_inputs_defaults_and_reset(toys, fmi) -> None:
    h = toy(toys, fmi)
    h.initialize(k=9.0, F=2.0, x0=3.0)
    h.fmu.doStep(0.0, 0.5)
    h.fmu.reset()
    h.enter_initialization()
    assert h.get("F", "k", "d", "x0", "x", "v") == [F, K, D, X0, X0, 0.0]
    h.fmu.freeInstance()


@pytest.fixture(scope="module")
def ranges(tmp_path_factory) -> dict[int, str]:
    return {fmi: _unzip(build_test_fmu("Ranges", tmp_path_factory.mktemp(f"ranges{fmi}"), fmi=fmi))
            for fmi in VERSIONS}


@pytest.mark.parametrize("fmi", VERSIONS)
def test_values_outside_the_declared_range_are_refused(ranges, fmi) -> None:
    h = Host(ranges[fmi], "Ranges", fmi)
    expect_error(h.set, zeta=1.5)  # before initialisation
    assert "'zeta'" in h.last_error() and "outside its declared range [0, 1]" in h.last_error()
    h.enter_initialization()
    expect_error(h.set, m=-1.0)
    assert "value -1 for 'm' is outside its declared range min 0" in h.last_error()
    h.set(zeta=1.0, m=0.5)
    h.fmu.exitInitializationMode()
    expect_error(h.set, f=11.0)
    assert "'f'" in h.last_error() and "[-10, 10]" in h.last_error()
    assert h.get("zeta", "m", "f") == [1.0, 0.5, 0.0]
    h.fmu.freeInstance()


def _with_fmi3_starts(unzipped: str, tmp: Path, **starts: str) -> str:
    """A copy of an unzipped FMI 3.0 FMU whose modelDescription.xml has other start lists."""
    copy = tmp / "edited"
    shutil.copytree(unzipped, copy)
    path = copy / "modelDescription.xml"
    root = ET.parse(path).getroot()
    for v in root.iter("Float64"):
        if v.get("name") in starts:
            v.set("start", starts[v.get("name")])
    path.write_bytes(ET.tostring(root, encoding="UTF-8", xml_declaration=True))
    return str(copy)


def test_fmi3_array_starts_come_from_the_description(ranges, tmp_path) -> None:
    h = Host(_with_fmi3_starts(ranges[3], tmp_path, k="80 40", zeta="0.25"), "Ranges", 3)
    h.enter_initialization()
    assert h.fmu.getFloat64([h.vr["k"], h.vr["zeta"]], 3) == [80.0, 40.0, 0.25]
    h.fmu.freeInstance()


@pytest.mark.parametrize("k, message", [("80", "missing (too few values)"), ("80 40 20", "more start values"),
                                        ("80 x", "'x' of 'k[2]' is not a finite number"),
                                        ("80 -1", "outside its declared range min 0")])
def test_fmi3_a_bad_start_list_refuses_instantiation(ranges, tmp_path, k, message) -> None:
    edited = _with_fmi3_starts(ranges[3], tmp_path, k=k)
    messages = []
    with pytest.raises(Exception, match="Failed to instantiate"):
        fmu = FMU3Slave(guid=read_model_description(edited, validate=False).guid, unzipDirectory=edited, modelIdentifier="Ranges",
                        instanceName="edited")
        fmu.instantiate(logMessage=lambda env, status, category, text: messages.append(text.decode()))
    assert any(message in m for m in messages), messages


def test_fmi3_array_sizes_and_time_are_checked(ranges) -> None:
    h = Host(ranges[3], "Ranges", 3)
    h.enter_initialization()
    expect_error(h.fmu.getFloat64, [h.vr["k"]], 1)  # k has two elements
    assert "nValues = 1, but the model has 2" in h.last_error()
    expect_error(h.fmu.setFloat64, [h.vr["k"]], [1.0, 2.0, 3.0])
    expect_error(h.fmu.setFloat64, [0], [1.0])  # time is the independent variable
    assert "independent variable time" in h.last_error()
    assert h.fmu.getFloat64([0, h.vr["k"]], 3) == [0.0, 100.0, 50.0]
    h.fmu.freeInstance()
