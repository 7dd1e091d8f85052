"""The FMI layer takes start values from the FMU's own modelDescription.xml.

FMI 2.0 has the start value "also stored in the C functions": a host sets only other values.
A tool that edits start values in modelDescription.xml (the SSP export does so for its FMU
copies) must therefore find the binary using them, with the GUID unchanged. Built on
tests/fmi_layer/LayerTests/BoundParameters.mo: l0 = f(theta0), lengths = {l0, l0 + s},
d = 2 sqrt(k m), an input f and two states.
"""

from __future__ import annotations

import ctypes
import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave, fmi2CoSimulation

from fmi_layer.pipeline import build_test_fmu
from test_fmi_layer import Host

R, S = 0.05, 0.25


def rest_length(theta0: float) -> float:
    return math.sqrt(R * R + S * S - 2 * R * S * math.cos(theta0))


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("BoundParameters", tmp_path_factory.mktemp("start_values"))


def with_starts(fmu: Path, out: Path, **starts: str | float) -> Path:
    """A copy of ``fmu`` whose modelDescription.xml has other start values (GUID, binary and
    everything else as they are), as an SSP export or fmutool writes it."""
    with zipfile.ZipFile(fmu) as zin:
        root = ET.fromstring(zin.read("modelDescription.xml"))
        for sv in root.iter("ScalarVariable"):
            if sv.get("name") in starts:
                sv.find("Real").set("start", str(starts[sv.get("name")]))
        with zipfile.ZipFile(out, "w") as zout:
            for item in zin.infolist():
                data = zin.read(item)
                if item.filename == "modelDescription.xml":
                    data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
                zout.writestr(item, data)
    return out


def unzip(fmu: Path, target: Path) -> Path:
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(target)
    return target


def instance(unzipped: Path, cls=FMU2Slave, host: Host | None = None):
    """An instance in Initialization Mode (where values can be read), and the value references."""
    md = read_model_description(str(unzipped / "modelDescription.xml"))
    fmu = cls(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="BoundParameters",
              instanceName="start")
    fmu.instantiate(callbacks=None if host is None else host.callbacks)
    initialization_mode(fmu)
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def initialization_mode(fmu) -> None:
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()


def values(fmu, vr, *names: str) -> list[float]:
    return fmu.getReal([vr[n] for n in names])


PARAMETERS = ("theta0", "l0", "k", "d", "lengths[1]", "lengths[2]")


@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_edited_start_values_are_the_defaults(fmu: Path, tmp_path: Path, fmi_type: str) -> None:
    theta0 = 0.8
    l0 = rest_length(theta0)
    edited = with_starts(fmu, tmp_path / "edited.fmu", theta0=repr(theta0), **{
        "l0": repr(l0), "lengths[1]": repr(l0), "lengths[2]": repr(l0 + S), "k": "150",
        "d": repr(2 * math.sqrt(150.0)), "f": "0.5"})
    assert read_model_description(str(edited)).guid == read_model_description(str(fmu)).guid
    outputs = ["x", "v", "stretch", "span"]
    common = dict(fmi_type=fmi_type, stop_time=1.0, output_interval=0.05, output=outputs)
    # a directory: simulate_fmu unpacks only binaries/ and resources/ of an .fmu file
    nothing_set = simulate_fmu(str(unzip(edited, tmp_path / "edited")), **common)
    set_by_host = simulate_fmu(str(fmu), start_values={"theta0": theta0, "k": 150.0, "f": 0.5}, **common)
    for name in outputs:
        np.testing.assert_allclose(nothing_set[name], set_by_host[name], rtol=1e-13, atol=1e-15, err_msg=name)
    # it did move: the default run starts elsewhere and is pushed by no force
    default = simulate_fmu(str(fmu), **common)
    assert abs(nothing_set["x"][0] - default["x"][0]) > 1e-3
    assert abs(nothing_set["x"][-1] - nothing_set["x"][0]) > 1e-4


def test_reset_restores_the_description_and_so_does_a_new_instance(fmu: Path, tmp_path: Path) -> None:
    unzipped = unzip(with_starts(fmu, tmp_path / "edited.fmu", k="150", f="0.5"), tmp_path / "u")
    slave, vr = instance(unzipped)
    assert values(slave, vr, "k", "f") == [150.0, 0.5]
    slave.setReal([vr["k"], vr["f"]], [300.0, -1.0])
    slave.reset()
    initialization_mode(slave)
    assert values(slave, vr, "k", "f") == [150.0, 0.5]
    slave.freeInstance()


def test_bound_parameter_follows_its_binding_unless_the_description_chooses(fmu: Path, tmp_path: Path) -> None:
    # only k edited: d = 2 sqrt(k m), still at its built start value, follows the new k
    slave, vr = instance(unzip(with_starts(fmu, tmp_path / "k.fmu", k="150"), tmp_path / "k"))
    assert values(slave, vr, "d") == [pytest.approx(2 * math.sqrt(150.0), rel=1e-15)]
    slave.freeInstance()
    # theta0 changed, l0 and lengths written as their bindings give them: they keep following
    l0 = rest_length(0.8)
    follows = unzip(with_starts(fmu, tmp_path / "a.fmu", theta0=repr(0.8), l0=repr(l0),
                                **{"lengths[1]": repr(l0), "lengths[2]": repr(l0 + S)}), tmp_path / "a")
    slave, vr = instance(follows)
    assert values(slave, vr, "l0") == [pytest.approx(l0, rel=1e-15)]
    slave.setReal([vr["theta0"]], [1.1])
    assert values(slave, vr, "l0", "lengths[1]", "lengths[2]") == pytest.approx(
        [rest_length(1.1), rest_length(1.1), rest_length(1.1) + S], rel=1e-14)
    slave.freeInstance()
    # l0 = 0.3 is no binding's value: it is chosen, and what is bound to it follows it
    chosen = unzip(with_starts(fmu, tmp_path / "b.fmu", l0="0.3",
                               **{"lengths[1]": "0.3", "lengths[2]": repr(0.3 + S)}), tmp_path / "b")
    slave, vr = instance(chosen)
    slave.setReal([vr["theta0"]], [1.1])
    assert values(slave, vr, "l0", "lengths[1]", "lengths[2]") == pytest.approx([0.3, 0.3, 0.3 + S], rel=1e-15)
    slave.exitInitializationMode()
    assert values(slave, vr, "stretch") == pytest.approx([0.0], abs=1e-15)  # x starts at l0 = 0.3
    slave.freeInstance()


@pytest.mark.parametrize("start, needle", [("abc", "'abc' of 'k' is not a finite number"),
                                           ("inf", "'inf' of 'k' is not a finite number"),
                                           ("1.5 2", "'1.5 2' of 'k' is not a finite number")])
def test_a_start_value_that_is_no_number_refuses_instantiation(fmu: Path, tmp_path: Path, start: str,
                                                                 needle: str) -> None:
    unzipped = unzip(with_starts(fmu, tmp_path / "bad.fmu", k=start), tmp_path / "u")
    slave = FMU2Slave(guid=read_model_description(str(fmu)).guid, unzipDirectory=str(unzipped),
                      modelIdentifier="BoundParameters", instanceName="bad")  # fmpy cannot read it
    host = Host()
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=host.callbacks)
    assert needle in host.last_error() and "modelDescription.xml" in host.last_error(), host.errors()


def test_the_description_of_another_build_is_refused(fmu: Path, tmp_path: Path) -> None:
    unzipped = unzip(fmu, tmp_path / "u")
    guid = read_model_description(str(unzipped / "modelDescription.xml")).guid
    path = unzipped / "modelDescription.xml"
    path.write_text(path.read_text().replace(guid, "{00000000-0000-0000-0000-000000000000}"))
    slave = FMU2Slave(guid=guid, unzipDirectory=str(unzipped), modelIdentifier="BoundParameters",
                      instanceName="other")
    host = Host()
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=host.callbacks)
    assert "description of another build" in host.last_error(), host.errors()


def test_without_a_description_the_compiled_defaults_apply(fmu: Path, tmp_path: Path) -> None:
    unzipped = unzip(with_starts(fmu, tmp_path / "edited.fmu", k="150"), tmp_path / "u")
    md = read_model_description(str(unzipped / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    (unzipped / "modelDescription.xml").unlink()  # a host that unpacked only the binary
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="BoundParameters",
                      instanceName="bare")
    slave.instantiate()
    initialization_mode(slave)
    assert values(slave, vr, "k") == [100.0]
    slave.freeInstance()


@pytest.mark.parametrize("style", ["percent-encoded", "raw", "localhost", "one slash"])
def test_resource_locations_as_hosts_write_them(fmu: Path, tmp_path: Path, style: str) -> None:
    unzipped = unzip(with_starts(fmu, tmp_path / "edited.fmu", k="150"), tmp_path / "dir with space")
    md = read_model_description(str(unzipped / "modelDescription.xml"))
    resources = unzipped / "resources"
    location = {"percent-encoded": resources.as_uri(),            # fmpy
                "raw": "file:///" + str(resources),                # fmucontainer: file:////dir with space/...
                "localhost": "file://localhost" + str(resources).replace(" ", "%20"),
                "one slash": "file:" + str(resources)}[style]
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="BoundParameters",
                      instanceName="located")
    host = Host()
    component = slave.fmi2Instantiate(b"located", fmi2CoSimulation, md.guid.encode(), location.encode(),
                                      ctypes.byref(host.callbacks), 0, 0)
    assert component, host.errors()
    slave.component = component
    initialization_mode(slave)
    k = md.modelVariables[[v.name for v in md.modelVariables].index("k")].valueReference
    assert slave.getReal([k]) == [150.0]
    slave.freeInstance()


def test_model_exchange_reads_them_too(fmu: Path, tmp_path: Path) -> None:
    unzipped = unzip(with_starts(fmu, tmp_path / "edited.fmu", k="150", f="0.5"), tmp_path / "u")
    model, vr = instance(unzipped, cls=FMU2Model)
    assert values(model, vr, "k", "f") == [150.0, 0.5]
    model.freeInstance()


def test_unedited_fmu_keeps_its_compiled_defaults(fmu: Path, tmp_path: Path) -> None:
    slave, vr = instance(unzip(fmu, tmp_path / "u"))
    assert values(slave, vr, *PARAMETERS) == pytest.approx(
        [0.5, rest_length(0.5), 100.0, 20.0, rest_length(0.5), rest_length(0.5) + S], rel=1e-15)
    slave.freeInstance()
