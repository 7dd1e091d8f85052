"""`reacharm export-ssp`: one run of a scenario as a self-contained SSP 1.0 archive.

The archive must be valid SSP 1.0, wire every input of both FMUs, carry the run's values as a
bound parameter set and as the start values of its FMU copies (each way alone giving the same
reach), and refuse unknown runs and bad scenarios the way `reacharm run` does.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd, read_ssv
from fmpy.validation import validate_fmu

import reacharm
from reacharm import compiler, cli
from reacharm.engines import open_engine
from reacharm.engines.modelexchange import ModelExchange
from reacharm.outputs import ssp

ROOT = Path(__file__).resolve().parents[1]
MIDDLE = ROOT / "scenarios" / "paper_middle_range.yaml"
RUN = "middle_k10_ke25_zeta0"

# a run with plant overrides, a 9-vector ke and the damper: every kind of value the export carries
CUSTOM = {
    "name": "custom_arm",
    "model": {"theta0": [50.0, 60.0, 35.0], "c0": 0.3, "L[3]": 0.16},
    "controller": {"k": 12, "ke": [[20, 21, 22, 23, 24, 25, 26, 27, 28]], "zeta": 0.5},
    "targets": {"points": {"near": [-0.25, 0.45]}},
    "simulation": {"t_end": 0.3, "dt": 0.001, "tolerance": 1e-7},
}
CUSTOM_RUN = "near_k12_ke20-21-22-23-24-25-26-27-28_zeta0.5"


@pytest.fixture(scope="module")
def controller_fmu() -> Path:
    return compiler.ensure_fmu("TaskSpaceController")


@pytest.fixture(scope="module")
def middle(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    return reacharm.export_ssp(MIDDLE, RUN, tmp_path_factory.mktemp("middle") / "loop.ssp")


@pytest.fixture(scope="module")
def custom(tmp_path_factory, plant_fmu, controller_fmu) -> Path:
    return reacharm.export_ssp(CUSTOM, CUSTOM_RUN, tmp_path_factory.mktemp("custom") / "custom.ssp")


def description(archive: Path, member: str):
    """fmpy's ModelDescription of an FMU inside the archive."""
    with zipfile.ZipFile(archive) as zf:
        target = archive.parent / Path(member).name
        target.write_bytes(zf.read(member))
    return read_model_description(str(target)), target


def starts(md) -> dict[str, float]:
    return {v.name: float(v.start) for v in md.modelVariables if v.start is not None}


def test_archive_is_self_contained_and_valid(middle: Path, plant_fmu: Path, controller_fmu: Path) -> None:
    with zipfile.ZipFile(middle) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/MusculoskeletalArm.fmu",
                                         "resources/TaskSpaceController.fmu", f"resources/{RUN}.ssv"]
    ssd = read_ssd(str(middle), validate=True)  # the SSD and the bound .ssv against the SSP 1.0 schemas
    assert ssd.version == "1.0" and ssd.system.name == "loop"
    read_ssv(str(middle), resource=f"resources/{RUN}.ssv", validate=True)
    for member, built in (("resources/MusculoskeletalArm.fmu", plant_fmu),
                          ("resources/TaskSpaceController.fmu", controller_fmu)):
        md, copy = description(middle, member)
        assert validate_fmu(str(copy)) == [], member
        assert md.guid == read_model_description(str(built)).guid  # the same build ...
        with zipfile.ZipFile(copy) as a, zipfile.ZipFile(built) as b:  # ... the same binary
            binary = next(n for n in a.namelist() if n.endswith(".so"))
            assert a.read(binary) == b.read(binary)


def test_every_input_of_both_fmus_is_connected_name_to_name(middle: Path, plant_fmu: Path, controller_fmu: Path) -> None:
    ssd = read_ssd(str(middle))
    components = {e.name: e for e in ssd.system.elements}
    assert [e.name for e in ssd.system.elements] == ["controller", "plant"]  # controller first (same-point masters)
    links = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    for sink, source, fmu in (("controller", "plant", controller_fmu), ("plant", "controller", plant_fmu)):
        inputs = [v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "input"]
        into = [c for c in links if c[2] == sink]
        assert {(c[0], c[3]) for c in into} == {(source, n) for n in inputs}
        assert all(c[1] == c[3] for c in into)  # equal names
        declared = {c.name: c.kind for c in components[sink].connectors}
        assert all(declared[n] == "input" for n in inputs)
    assert len([c for c in links if c[2] == "controller"]) == 46 and len([c for c in links if c[2] == "plant"]) == 9
    shown = {c.name for c in ssd.system.connectors}
    assert {"x[1]", "x[2]", "v[1]", "v[2]", "abar[1]", "F[9]"} <= shown
    assert all(("plant" if n[0] in "xvF" else "controller", n, None, n) in links for n in shown)


def test_run_values_are_a_bound_parameter_set_and_the_start_values_of_the_copies(custom: Path, plant_fmu) -> None:
    read_ssd(str(custom), validate=True)
    with zipfile.ZipFile(custom) as zf:
        root = ET.fromstring(zf.read("SystemStructure.ssd"))
    ns = {"ssd": ssp.SSD_NS}
    assert [b.get("source") for b in root.findall("ssd:System/ssd:ParameterBindings/ssd:ParameterBinding", ns)] \
        == [f"resources/{CUSTOM_RUN}.ssv"]
    assert root.find("ssd:DefaultExperiment", ns).attrib == {"startTime": "0", "stopTime": "0.3"}
    bound = {p.name: float(p.value) for p in read_ssv(str(custom), resource=f"resources/{CUSTOM_RUN}.ssv").parameters}
    theta0 = [math.radians(a) for a in (50.0, 60.0, 35.0)]
    expected = {"controller.xd[1]": -0.25, "controller.xd[2]": 0.45, "controller.k": 12.0, "controller.zeta": 0.5,
                **{f"controller.ke[{i}]": 19.0 + i for i in range(1, 10)},
                **{f"plant.theta0[{i}]": theta0[i - 1] for i in (1, 2, 3)}, "plant.c0": 0.3, "plant.L[3]": 0.16}
    assert bound == pytest.approx(expected, rel=1e-15)
    controller, _ = description(custom, "resources/TaskSpaceController.fmu")
    plant, _ = description(custom, "resources/MusculoskeletalArm.fmu")
    for name, value in expected.items():
        component, variable = name.split(".", 1)
        assert starts(controller if component == "controller" else plant)[variable] == pytest.approx(value, rel=1e-15)
    # l0 is bound to theta0: the copy says what it is at the run's theta0 (and keeps following it)
    with ModelExchange(plant_fmu, parameters={f"theta0[{i}]": theta0[i - 1] for i in (1, 2, 3)}) as me:
        l0 = me.outputs(me.initial_state(), np.zeros(9), names=[f"l0[{i}]" for i in range(1, 10)])
    assert {n: starts(plant)[n] for n in l0} == pytest.approx(l0, rel=1e-15)
    assert starts(plant)["l0[7]"] != starts(read_model_description(str(plant_fmu)))["l0[7]"]
    for md in (controller, plant):
        experiment = md.defaultExperiment
        assert (experiment.stopTime, experiment.stepSize, experiment.tolerance) == ("0.3", "0.001", "1e-07")


def test_the_same_reach_with_or_without_the_parameter_binding(custom: Path, plant_fmu) -> None:
    parameter_set = read_ssv(str(custom), resource=f"resources/{CUSTOM_RUN}.ssv")
    without = simulate_ssp(str(custom), stop_time=0.3, step_size=1e-3)
    with_binding = simulate_ssp(str(custom), stop_time=0.3, step_size=1e-3, parameter_set=parameter_set)
    for name in without.dtype.names:
        np.testing.assert_array_equal(without[name], with_binding[name], err_msg=name)
    # and it is this run's arm: after the first step (abar = 0) the end point is where the
    # plant with these overrides moves without input, not where the default arm does
    overrides = {p.name.split(".", 1)[1]: float(p.value) for p in parameter_set.parameters
                 if p.name.startswith("plant.")}
    with open_engine("python") as engine:
        start = engine.start_point(overrides)
        default_start = engine.start_point()
    first = np.array([without["plant.x[1]"][0], without["plant.x[2]"][0]])
    assert np.linalg.norm(first - start) < 1e-6 and np.linalg.norm(first - default_start) > 1e-3
    # and this run's controller: each row's abar is Eq. (14)/(43) with the run's gains and target
    # at the plant outputs of the row before (fmpy's master: see test_ssp_agreement.py)
    controller = reacharm.TaskSpaceController(k=12, ke=tuple(range(20, 29)), zeta=0.5)
    for row in (50, 150, 299):
        y = {name: np.array([without[f"plant.{name}[{i}]"][row - 1] for i in index]).reshape(shape)
             for name, index, shape in (("x", ("1", "2"), (2,)), ("v", ("1", "2"), (2,)),
                                        ("J", [f"{i},{j}" for i in (1, 2) for j in (1, 2, 3)], (2, 3)),
                                        ("W", [f"{i},{j}" for i in (1, 2, 3) for j in range(1, 10)], (3, 9)),
                                        ("p", [str(i) for i in range(1, 10)], (9,)))}
        raw = controller.unsaturated(y["x"], y["v"], y["J"], y["W"], y["p"], np.array([-0.25, 0.45]))
        got = np.array([without[f"controller.abarRaw[{i}]"][row] for i in range(1, 10)])
        np.testing.assert_allclose(got, raw, rtol=1e-10, atol=1e-10 * np.max(np.abs(raw)))


def test_the_command_line_exports_and_fmpy_reaches_the_target_as_the_python_engine(tmp_path, plant_fmu,
                                                                                   controller_fmu) -> None:
    out = tmp_path / "loop.ssp"
    assert cli.main(["export-ssp", str(MIDDLE), "--run", RUN, "--out", str(out)]) == 0
    read_ssd(str(out), validate=True)
    result = simulate_ssp(str(out), stop_time=5.0, step_size=0.001)
    steps = len(result)  # the last row holds x at the end of step number `steps`
    end = np.array([result["x[1]"][-1], result["x[2]"][-1]])
    with open_engine("python") as engine:
        python = engine.run((-0.40, 0.20), reacharm.TaskSpaceController(k=10, ke=25), t_end=5.1, dt=0.001,
                            hold="constant", step=0.001)
    assert 4999 <= steps <= 5001
    assert np.linalg.norm(end - [-0.40, 0.20]) < 4e-3  # 3.4 mm from the target at 5 s, as the python engine
    assert np.linalg.norm(end - python.x[steps]) < 1e-5


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "reacharm", *args], capture_output=True, text=True, timeout=300,
                          cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT / "python")})


def test_unknown_run_id_names_the_file_the_field_and_the_runs(tmp_path) -> None:
    proc = run_cli("export-ssp", str(MIDDLE), "--run", "middle_k10_ke26_zeta0", "--out", str(tmp_path / "x.ssp"))
    assert proc.returncode == 2, proc.stderr
    assert f"error: {MIDDLE}: run: expected one of the run ids of paper_middle_range (middle_k10_ke5_zeta0, " \
           in proc.stderr and "got 'middle_k10_ke26_zeta0'" in proc.stderr
    assert not (tmp_path / "x.ssp").exists()
    with pytest.raises(reacharm.ScenarioError, match="run: expected one of the run ids"):
        reacharm.export_ssp(MIDDLE, "nope", tmp_path / "y.ssp")


def test_bad_scenarios_and_outputs_give_the_usual_messages(tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(MIDDLE.read_text().replace("k: 10", "k: -10"))
    proc = run_cli("export-ssp", str(bad), "--run", RUN, "--out", str(tmp_path / "x.ssp"))
    assert proc.returncode == 2 and f"error: {bad}: controller.k: expected" in proc.stderr, proc.stderr
    proc = run_cli("export-ssp", str(tmp_path / "missing.yaml"), "--run", RUN, "--out", str(tmp_path / "x.ssp"))
    assert proc.returncode == 2 and "missing.yaml: (file): expected a scenario file" in proc.stderr, proc.stderr
    proc = run_cli("export-ssp", str(MIDDLE), "--run", RUN, "--out", str(tmp_path))
    assert proc.returncode == 2 and "expected the path of the .ssp file to write, got a directory" in proc.stderr
    (tmp_path / "file").write_text("")
    proc = run_cli("export-ssp", str(MIDDLE), "--run", RUN, "--out", str(tmp_path / "file" / "x.ssp"))
    assert proc.returncode == 2 and "cannot write there" in proc.stderr, proc.stderr
    proc = run_cli("export-ssp", str(MIDDLE), "--out", str(tmp_path / "x.ssp"))
    assert proc.returncode == 2 and "--run" in proc.stderr
    assert not list(tmp_path.glob("*.ssp"))


def test_the_wrong_fmu_is_refused(tmp_path, plant_fmu) -> None:
    with pytest.raises(reacharm.FmuError, match="expected the MusculoskeletalArm FMU"):
        reacharm.export_ssp(MIDDLE, RUN, tmp_path / "x.ssp", controller_fmu=plant_fmu)
    assert not (tmp_path / "x.ssp").exists()


def test_export_is_reproducible(tmp_path, middle) -> None:
    again = reacharm.export_ssp(MIDDLE, RUN, tmp_path / "again.ssp")
    assert again.read_bytes() == middle.read_bytes()


# ---------------------------------------------------------------------- FMI 3.0: an SSP 2.0 system
SSP2_SCHEMA = os.environ.get("SSP2_SCHEMA")  # a directory with the SSP 2.0 XSDs (SystemStructureDescription.xsd, ...)


@pytest.fixture(scope="module")
def middle3(tmp_path_factory, fmi3_fmus) -> Path:
    out = tmp_path_factory.mktemp("middle3") / "loop3.ssp"
    assert cli.main(["export-ssp", str(MIDDLE), "--run", RUN, "--out", str(out), "--fmi", "3"]) == 0
    return out


@pytest.fixture(scope="module")
def custom3(tmp_path_factory, fmi3_fmus) -> Path:
    return reacharm.export_ssp(CUSTOM, CUSTOM_RUN, tmp_path_factory.mktemp("custom3") / "custom3.ssp", fmi=3)


def _ssd_root(archive: Path) -> ET.Element:
    with zipfile.ZipFile(archive) as zf:
        return ET.fromstring(zf.read("SystemStructure.ssd"))


def _dims(connector: ET.Element) -> list[int]:
    return [int(d.get("size")) for d in connector.findall(f"{{{ssp.SSC_NS}}}Dimension")]


@pytest.mark.skipif(not SSP2_SCHEMA, reason="set SSP2_SCHEMA to a directory with the SSP 2.0 schemas (the "
                    "schema/ folder of the SSP standard's v2.0 release) to validate the FMI 3.0 export against them")
def test_fmi3_archive_validates_against_the_ssp_2_0_schemas(middle3, custom3) -> None:
    import xmlschema

    ssd = xmlschema.XMLSchema(str(Path(SSP2_SCHEMA) / "SystemStructureDescription.xsd"))
    ssv = xmlschema.XMLSchema(str(Path(SSP2_SCHEMA) / "SystemStructureParameterValues.xsd"))
    for archive, run in ((middle3, RUN), (custom3, CUSTOM_RUN)):
        with zipfile.ZipFile(archive) as zf:
            ssd.validate(zf.read("SystemStructure.ssd").decode())
            ssv.validate(zf.read(f"resources/{run}.ssv").decode())


def test_fmi3_archive_is_ssp_2_0_with_array_connectors_wired_name_to_name(middle3, fmi3_fmus) -> None:
    """SSP 1.0 connectors name single ScalarVariables; SSP 2.0 has array connectors (ssc:Float64 with
    ssc:Dimension) and connections of whole arrays, which is what FMI 3.0 array variables need."""
    with zipfile.ZipFile(middle3) as zf:
        assert sorted(zf.namelist()) == ["SystemStructure.ssd", "resources/MusculoskeletalArm.fmu",
                                         "resources/TaskSpaceController.fmu", f"resources/{RUN}.ssv"]
    root = _ssd_root(middle3)
    ns = {"ssd": ssp.SSD_NS, "ssc": ssp.SSC_NS}
    assert root.tag == f"{{{ssp.SSD_NS}}}SystemStructureDescription" and root.get("version") == "2.0"
    system = root.find("ssd:System", ns)
    components = system.findall("ssd:Elements/ssd:Component", ns)
    assert [c.get("name") for c in components] == ["controller", "plant"]
    built = {"controller": fmi3_fmus["TaskSpaceController"], "plant": fmi3_fmus["MusculoskeletalArm"]}
    for component in components:
        md = read_model_description(str(built[component.get("name")]))
        variables = {v.name: v for v in md.modelVariables}
        assert component.get("source") == f"resources/{md.coSimulation.modelIdentifier}.fmu"
        connectors = component.findall("ssd:Connectors/ssd:Connector", ns)
        assert connectors
        for c in connectors:  # each connector is one FMI 3.0 variable: kind, type, unit, dimensions
            v = variables[c.get("name")]
            assert c.get("kind") == v.causality
            assert c.find("ssc:Float64", ns).get("unit") == v.unit
            assert _dims(c) == [d.start for d in v.dimensions]
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        assert inputs <= {c.get("name") for c in connectors if c.get("kind") == "input"}
    links = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in system.findall("ssd:Connections/ssd:Connection", ns)}
    assert all(c.get("startIndices") is None and c.get("endIndices") is None
               for c in system.findall("ssd:Connections/ssd:Connection", ns))  # whole arrays
    assert {link for link in links if link[2] is not None} == {
        *(("plant", n, "controller", n) for n in ("x", "v", "J", "W", "p")), ("controller", "abar", "plant", "abar")}
    shown = {c.get("name"): _dims(c) for c in system.findall("ssd:Connectors/ssd:Connector", ns)}
    assert shown == {"x": [2], "v": [2], "F": [9], "abar": [9]}
    assert {(e, n) for e, n, end, _ in links if end is None} == {("plant", "x"), ("plant", "v"), ("plant", "F"),
                                                                   ("controller", "abar")}
    for member, fmu in (("resources/MusculoskeletalArm.fmu", built["plant"]),
                        ("resources/TaskSpaceController.fmu", built["controller"])):
        md, copy = description(middle3, member)
        assert md.fmiVersion == "3.0" and validate_fmu(str(copy)) == [], member
        assert md.guid == read_model_description(str(fmu)).guid
        with zipfile.ZipFile(copy) as a, zipfile.ZipFile(fmu) as b:
            binary = next(n for n in a.namelist() if n.endswith(".so"))
            assert a.read(binary) == b.read(binary)


def test_fmi3_run_values_are_whole_arrays_in_the_parameter_set_and_the_copies(custom3, fmi3_fmus) -> None:
    with zipfile.ZipFile(custom3) as zf:
        root = ET.fromstring(zf.read(f"resources/{CUSTOM_RUN}.ssv"))
    assert root.get("version") == "2.0"
    ns = {"ssv": ssp.SSV_NS, "ssc": ssp.SSC_NS}
    bound = {p.get("name"): ([float(t) for t in p.find("ssv:Float64", ns).get("value").split()], _dims(p))
             for p in root.findall("ssv:Parameters/ssv:Parameter", ns)}
    theta0 = [math.radians(a) for a in (50.0, 60.0, 35.0)]
    expected = {"controller.xd": ([-0.25, 0.45], [2]), "controller.k": ([12.0], []), "controller.zeta": ([0.5], []),
                "controller.ke": ([19.0 + i for i in range(1, 10)], [9]), "plant.theta0": (theta0, [3]),
                "plant.c0": ([0.3], []), "plant.L": ([0.31, 0.27, 0.16], [3])}  # L[3] alone: L whole
    assert bound.keys() == expected.keys()
    for name, (values, dims) in expected.items():
        assert bound[name][1] == dims and bound[name][0] == pytest.approx(values, rel=1e-15), name
    plant, _ = description(custom3, "resources/MusculoskeletalArm.fmu")
    controller, _ = description(custom3, "resources/TaskSpaceController.fmu")
    start = {md.modelName: {v.name: [float(t) for t in str(v.start).split()] for v in md.modelVariables
                            if v.start is not None} for md in (plant, controller)}
    assert start[controller.modelName]["ke"] == [19.0 + i for i in range(1, 10)]
    assert start[plant.modelName]["theta0"] == pytest.approx(theta0, rel=1e-15)
    assert start[plant.modelName]["L"] == [0.31, 0.27, 0.16]
    with ModelExchange(fmi3_fmus["MusculoskeletalArm"], parameters={"theta0[1]": theta0[0], "theta0[2]": theta0[1],
                                                                    "theta0[3]": theta0[2]}) as me:
        l0 = list(me.get_by_name([f"l0[{i}]" for i in range(1, 10)]).values())
    assert start[plant.modelName]["l0"] == pytest.approx(l0, rel=1e-15)  # as its binding gives it at the run's theta0


def test_fmi3_export_refuses_fmus_of_another_or_of_two_versions(tmp_path, plant_fmu, fmi3_fmus) -> None:
    with pytest.raises(reacharm.FmuError, match="an FMI 2.0 FMU, but FMI 3.0 was asked for"):
        reacharm.export_ssp(MIDDLE, RUN, tmp_path / "x.ssp", fmi=3, plant_fmu=plant_fmu)
    with pytest.raises(reacharm.FmuError, match="the system joins two FMUs of one version"):
        reacharm.export_ssp(MIDDLE, RUN, tmp_path / "x.ssp", plant_fmu=fmi3_fmus["MusculoskeletalArm"])
    assert not (tmp_path / "x.ssp").exists()
