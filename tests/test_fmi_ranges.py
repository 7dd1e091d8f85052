"""Declared ranges: fmi2SetReal of a parameter or input outside its min/max is an error.

Built through the real pipeline from tests/fmi_layer/LayerTests/Ranges.mo: parameters with a
min only (m), min and max (zeta), a max only (offset), an array with `each min` (k), a bound
parameter with a min (gap = offset - 0.25), one without a range (free) and an input with min
and max (f). Then the arm FMU: every parameter that declares a range refuses a value outside it.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

from fmi_layer.pipeline import build_test_fmu, unzip
from test_fmi_layer import Host, expect_error
from test_fmi_start_values import with_starts

# (name, a value outside the range, the range as the message gives it, a value at its edge)
OUTSIDE = [
    ("m", -1.0, "min 0", 0.0),
    ("zeta", 1.5, "[0, 1]", 1.0),
    ("zeta", -0.1, "[0, 1]", 0.0),
    ("offset", 2.5, "max 2", 2.0),
    ("k[2]", -50.0, "min 0", 0.0),
    ("f", -10.5, "[-10, 10]", -10.0),
]


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("Ranges", tmp_path_factory.mktemp("ranges"))


@pytest.fixture(scope="module")
def unzipped(fmu: Path) -> str:
    return unzip(fmu)


def instance(unzipped: str, cls=FMU2Slave, name: str = "ranges"):
    host = Host()
    md = read_model_description(unzipped)
    fmu = cls(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="Ranges", instanceName=name)
    fmu.instantiate(callbacks=host.callbacks)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}, host


def test_ranges_reach_the_model_description(fmu: Path) -> None:
    variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    declared = {n: (v.min, v.max) for n, v in variables.items() if v.min is not None or v.max is not None}
    assert declared == {"f": ("-10.0", "10.0"), "m": ("0.0", None), "zeta": ("0.0", "1.0"),
                        "offset": (None, "2.0"), "k[1]": ("0.0", None), "k[2]": ("0.0", None),
                        "gap": ("0.0", None)}


@pytest.mark.parametrize("cls", [FMU2Slave, FMU2Model])
@pytest.mark.parametrize("when", ["instantiated", "initialization"])
@pytest.mark.parametrize("name, outside, shown, edge", OUTSIDE)
def test_a_value_outside_the_range_is_refused_and_changes_nothing(unzipped, cls, when, name, outside,
                                                                  shown, edge) -> None:
    fmu, vr, host = instance(unzipped, cls)
    fmu.setupExperiment(startTime=0.0)
    if when == "initialization":
        fmu.enterInitializationMode()
    # one valid value before the bad one: the whole call is refused
    expect_error(fmu.setReal, [vr["free"], vr[name]], [7.0, outside])
    message = host.last_error()
    assert f"'{name}'" in message and f"outside its declared range {shown}" in message
    assert f"{outside:g}" in message
    fmu.setReal([vr[name]], [edge])  # the edge belongs to the range
    if when == "instantiated":
        fmu.enterInitializationMode()
    assert fmu.getReal([vr["free"], vr[name]]) == [3.0, edge]
    fmu.freeInstance()


def test_an_input_outside_its_range_is_refused_while_simulating(unzipped) -> None:
    fmu, vr, host = instance(unzipped)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.setReal([vr["f"]], [10.0])
    expect_error(fmu.setReal, [vr["f"]], [10.0 + 1e-9])
    assert "'f'" in host.last_error()
    fmu.doStep(0.0, 0.1)
    assert fmu.getReal([vr["f"]]) == [10.0] and fmu.getReal([vr["x"]])[0] > 0
    fmu.freeInstance()


def test_a_binding_that_leaves_the_range_is_an_error_until_set(unzipped) -> None:
    fmu, vr, host = instance(unzipped)
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["offset"]], [0.1])  # in its range, but gap = offset - 0.25 < 0
    expect_error(fmu.getReal, [vr["gap"]])
    assert "binding of parameter 'gap' gives -0.15" in host.last_error()
    assert "declared range min 0" in host.last_error()
    fmu.reset()  # the error state is left by a reset, as after any failed computation
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["offset"], vr["gap"]], [0.1, 0.05])  # chosen by the host: no binding
    fmu.exitInitializationMode()
    assert fmu.getReal([vr["y"]]) == [pytest.approx(0.1 + 0.05 + 3.0)]
    fmu.freeInstance()


def test_a_start_value_edited_outside_the_range_refuses_instantiation(fmu: Path, tmp_path: Path) -> None:
    unzipped = unzip(with_starts(fmu, tmp_path / "edited.fmu", zeta=2.0))
    host = Host()
    md = read_model_description(unzipped)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="Ranges")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=host.callbacks)
    assert "start value 2 of 'zeta'" in host.last_error()
    assert "outside its declared range [0, 1]" in host.last_error()
    slave.freeLibrary()


# -- the arm ---------------------------------------------------------------------------------

def declared_ranges(fmu: Path) -> dict[str, tuple[float, float]]:
    """(min, max) of every parameter of ``fmu`` that declares either, -inf/inf where it does not."""
    ranges = {}
    for v in read_model_description(str(fmu)).modelVariables:
        if v.causality == "parameter" and (v.min is not None or v.max is not None):
            ranges[v.name] = (-math.inf if v.min is None else float(v.min),
                              math.inf if v.max is None else float(v.max))
    return ranges


def arm_instance(plant_fmu: Path, tmp: Path):
    with zipfile.ZipFile(plant_fmu) as zf:
        zf.extractall(tmp / "arm")
    unzipped = str(tmp / "arm")
    host = Host()
    md = read_model_description(unzipped)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="MusculoskeletalArm",
                      instanceName="arm")
    slave.instantiate(callbacks=host.callbacks)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    return slave, {v.name: v.valueReference for v in md.modelVariables}, host


def test_every_declared_range_of_the_arm_is_enforced(plant_fmu: Path, tmp_path: Path) -> None:
    ranges = declared_ranges(plant_fmu)
    assert {"m[1]", "L[1]", "Ic[1]"} <= set(ranges)  # the masses, lengths and inertias at least
    slave, vr, host = arm_instance(plant_fmu, tmp_path)
    defaults = slave.getReal([vr[n] for n in ranges])
    for name, (lo, hi) in ranges.items():
        for outside in (lo - max(1.0, abs(lo)), hi + max(1.0, abs(hi))):
            if math.isinf(outside):
                continue
            expect_error(slave.setReal, [vr[name]], [outside])
            assert f"'{name}'" in host.last_error() and "outside its declared range" in host.last_error()
    assert slave.getReal([vr[n] for n in ranges]) == defaults  # every refused call changed nothing
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.01)
    assert math.isfinite(slave.getReal([vr["x[1]"]])[0])
    slave.freeInstance()


@pytest.mark.parametrize("name, value", [("m[1]", -1.0), ("c0", -1.0), ("l0[1]", -0.1)])
def test_the_arm_refuses_the_values_it_used_to_simulate(plant_fmu: Path, tmp_path: Path, name, value) -> None:
    if name not in declared_ranges(plant_fmu):
        pytest.skip(f"{name} declares no min in the arm's Modelica model yet")
    slave, vr, host = arm_instance(plant_fmu, tmp_path)
    expect_error(slave.setReal, [vr[name]], [value])
    assert f"value {value:g} for '{name}' is outside its declared range" in host.last_error()
    slave.freeInstance()
