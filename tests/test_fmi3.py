"""The FMI 3.0 FMUs (``reacharm build-fmu --fmi 3``): checked by fmpy, simulated in Model
Exchange and Co-Simulation, against their FMI 2.0 twins built from the same Modelica source
and model code, rebuilt from their sources as sources/buildDescription.xml says. (The engines
on them: tests/test_fmi3_engines.py; their SSP export: tests/test_ssp.py.) The session fixture
``fmi3_fmus`` is in conftest.py."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.validation import validate_fmu

from reacharm.compiler import MODELS, ensure_fmu, fmu_path

# the paper's middle-range reach
TARGET = (-0.40, 0.20)
GAINS = {"k": [10.0], "ke": [25.0] * 9, "zeta": [0.0]}
ABAR = [30.0, 10.0, 50.0, 5.0, 20.0, 15.0, 40.0, 25.0, 10.0]  # a fixed input of the arm (N)
RTOL = 1e-9


@pytest.fixture(scope="session")
def fmi2_fmus() -> dict[str, Path]:
    return {m: ensure_fmu(m) for m in MODELS}


@pytest.fixture(scope="session")
def unzipped(fmi2_fmus, fmi3_fmus, tmp_path_factory) -> dict[tuple[str, int], str]:
    root = tmp_path_factory.mktemp("fmi3_unzipped")
    out = {}
    for fmi, fmus in ((2, fmi2_fmus), (3, fmi3_fmus)):
        for model, path in fmus.items():
            target = root / f"{model}{fmi}"
            with zipfile.ZipFile(path) as zf:
                zf.extractall(target)
            out[model, fmi] = str(target)
    return out


class Twin:
    """One instance of a model's FMU of either version, addressed by FMI 2.0 scalar names or
    FMI 3.0 array names (an array gets and takes all its elements)."""

    def __init__(self, unzipped: str, model: str, fmi: int, interface: str = "CS"):
        self.fmi = fmi
        self.md = read_model_description(unzipped)
        cls = {(2, "CS"): FMU2Slave, (2, "ME"): FMU2Model, (3, "CS"): FMU3Slave, (3, "ME"): FMU3Model}
        self.fmu = cls[fmi, interface](guid=self.md.guid, unzipDirectory=unzipped, modelIdentifier=model,
                                       instanceName=f"{model}{fmi}")
        self.fmu.instantiate()
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.time = 0.0

    def size(self, name: str) -> int:
        return math.prod(d.start for d in self.variables[name].dimensions) if self.fmi == 3 else 1

    def scalars(self, name: str) -> list[str]:
        """FMI 2.0 names of the elements of ``name`` (``name`` itself for a scalar)."""
        if self.fmi == 2:
            return [name] if name in self.variables else [n for n in self.variables if n.startswith(name + "[")]
        return [name]

    def set(self, name: str, values) -> None:
        values = [float(v) for v in np.atleast_1d(values)]
        if self.fmi == 3:
            self.fmu.setFloat64([self.variables[name].valueReference], values)
        else:
            names = [name] if len(values) == 1 and name in self.variables else _elements(name, self.variables)
            self.fmu.setReal([self.variables[n].valueReference for n in names], values)

    def get(self, name: str) -> np.ndarray:
        if self.fmi == 3:
            v = self.variables[name]
            return np.array(self.fmu.getFloat64([v.valueReference], self.size(name)))
        names = [name] if name in self.variables else _elements(name, self.variables)
        return np.array(self.fmu.getReal([self.variables[n].valueReference for n in names]))

    def initialize(self, tolerance: float = 1e-8, **values) -> None:
        if self.fmi == 3:
            self.fmu.enterInitializationMode(tolerance=tolerance, startTime=0.0)
        else:
            self.fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
            self.fmu.enterInitializationMode()
        for name, value in values.items():
            self.set(name, value)
        self.fmu.exitInitializationMode()

    def step(self, h: float) -> None:
        self.fmu.doStep(self.time, h)
        self.time += h

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def _elements(name: str, variables) -> list[str]:
    """FMI 2.0 scalar names of array ``name`` in row-major order: "x[1]", "J[2,1]",
    "der(theta[3])" of "x", "J", "der(theta)"."""
    derivative = re.fullmatch(r"der\((.*)\)", name)
    element = re.escape(derivative[1] if derivative else name) + r"\[(?P<i>[\d,]+)\]"
    pattern = re.compile(rf"der\({element}\)\Z" if derivative else rf"{element}\Z")
    found = {n: tuple(int(i) for i in m["i"].split(",")) for n in variables if (m := pattern.match(n))}
    return sorted(found, key=found.get)


def _text(description: str) -> str:
    """A description without element indices and the bound parameters' sentence."""
    return re.sub(r"\[[\d,]+\]", "", (description or "").split(" Computed from")[0])


@pytest.mark.parametrize("model", list(MODELS))
def test_fmpy_validates(fmi3_fmus, model) -> None:
    assert validate_fmu(str(fmi3_fmus[model])) == []
    assert read_model_description(str(fmi3_fmus[model])).fmiVersion == "3.0"


def test_build_puts_them_beside_the_fmi2_fmus(fmi3_fmus) -> None:
    for model, path in fmi3_fmus.items():
        assert path == fmu_path(model, fmi=3) and path.parent.name == "fmi3"
        assert path.parent.parent == fmu_path(model).parent


@pytest.mark.parametrize("model", list(MODELS))
def test_arrays_keep_the_units_descriptions_ranges_and_starts_of_the_2_0_scalars(fmi2_fmus, fmi3_fmus, model) -> None:
    md2 = read_model_description(str(fmi2_fmus[model]))
    md3 = read_model_description(str(fmi3_fmus[model]))
    scalars = {v.name: v for v in md2.modelVariables}
    covered = []
    for v in md3.modelVariables:
        if v.causality == "independent":
            assert v.name == "time"
            continue
        names = _elements(v.name, scalars) if v.dimensions else [v.name]
        assert len(names) == math.prod(d.start for d in v.dimensions) > 0, v.name
        covered += names
        for n in names:
            s = scalars[n]
            assert (s.causality, s.variability, s.unit) == (v.causality, v.variability, v.unit), n
            assert (s.min, s.max) == (v.min, v.max), n
            # the array's text is its elements' without their indices
            assert _text(s.description) == _text(v.description), n
        if v.start is not None:
            starts = [float(s) for s in str(v.start).split()]
            assert starts == [float(scalars[n].start) for n in names], v.name
    assert sorted(covered) == sorted(scalars)  # every scalar once
    dims = {v.name: [d.start for d in v.dimensions] for v in md3.modelVariables}
    if model == "MusculoskeletalArm":
        assert (dims["abar"], dims["F"], dims["theta"], dims["x"], dims["J"], dims["W"], dims["p"], dims["lm"]) == (
            [9], [9], [3], [2], [2, 3], [3, 9], [9], [9])
    if model == "TaskSpaceController":  # inputs that come column by column are arrays too
        assert (dims["J"], dims["W"], dims["abar"]) == ([2, 3], [3, 9], [9])


def test_sources_carry_a_build_description(fmi3_fmus) -> None:
    with zipfile.ZipFile(fmi3_fmus["ClosedLoopReach"]) as zf:
        root = ET.fromstring(zf.read("sources/buildDescription.xml"))
        c_files = sorted(n[len("sources/"):] for n in zf.namelist() if n.startswith("sources/") and n.endswith(".c"))
    assert root.get("fmiVersion") == "3.0"
    listed = [f.get("name") for f in root.iter("SourceFile")]
    assert sorted(listed) == c_files and root.find("BuildConfiguration").get("modelIdentifier") == "ClosedLoopReach"


def test_the_sources_rebuild_with_the_build_description(unzipped, tmp_path) -> None:
    """Compile sources/ as buildDescription.xml says (gcc, C99), load the result in fmpy and
    check it steps exactly as the shipped binary."""
    copy = tmp_path / "ClosedLoopReach"
    shutil.copytree(unzipped["ClosedLoopReach", 3], copy)
    binary = next((copy / "binaries").rglob("ClosedLoopReach.so"))
    binary.unlink()
    sources = copy / "sources"
    config = ET.parse(sources / "buildDescription.xml").getroot().find("BuildConfiguration")
    files = config.find("SourceFileSet")
    assert files.get("language") == "C99"
    libraries = [f"-l{lib.get('name')}" for lib in config.iter("Library")]
    subprocess.run(["gcc", "-std=c99", "-O0", "-fPIC", "-shared", "-fvisibility=hidden", f"-I{sources}",
                    *(str(sources / f.get("name")) for f in files.iter("SourceFile")), "-o", str(binary),
                    *libraries], check=True)
    rebuilt = Twin(str(copy), "ClosedLoopReach", 3)
    shipped = Twin(unzipped["ClosedLoopReach", 3], "ClosedLoopReach", 3)
    for twin in (rebuilt, shipped):
        twin.initialize(xd=TARGET)
    start = np.linalg.norm(shipped.get("x") - TARGET)
    for twin in (rebuilt, shipped):
        for _ in range(20):
            twin.step(0.01)
    np.testing.assert_array_equal(rebuilt.get("x"), shipped.get("x"))
    assert np.linalg.norm(shipped.get("x") - TARGET) < start - 0.1  # it moved towards the target
    for twin in (rebuilt, shipped):
        twin.free()


def _run_cs(unzipped, model: str, fmi: int, t_end: float, h: float, outputs: list[str], inputs=None,
            **parameters) -> np.ndarray:
    twin = Twin(unzipped[model, fmi], model, fmi)
    twin.initialize(**parameters)
    for name, value in (inputs or {}).items():
        twin.set(name, value)
    rows = []
    for _ in range(round(t_end / h)):
        twin.step(h)
        rows.append(np.concatenate([twin.get(n) for n in outputs]))
    twin.free()
    return np.array(rows)


def _assert_agree(a3: np.ndarray, a2: np.ndarray) -> None:
    """Relative agreement to RTOL, relative to each signal's own scale."""
    scale = np.maximum(np.max(np.abs(a2), axis=0), 1e-300)
    assert np.max(np.abs(a3 - a2) / scale) <= RTOL


def _outputs(unzipped, model: str) -> list[str]:
    md = read_model_description(unzipped[model, 3])
    return [v.name for v in md.modelVariables if v.causality == "output"]


def test_closed_loop_reach_agrees_with_its_fmi2_twin_in_cs(unzipped) -> None:
    outputs = _outputs(unzipped, "ClosedLoopReach")
    runs = {fmi: _run_cs(unzipped, "ClosedLoopReach", fmi, 5.0, 0.01, outputs, xd=TARGET, **GAINS)
            for fmi in (2, 3)}
    assert runs[3].shape == runs[2].shape and runs[3].shape[0] == 500
    _assert_agree(runs[3], runs[2])
    # one layer under both: the same dense output of the same integrator steps, bit for bit
    np.testing.assert_array_equal(runs[3], runs[2])
    x_end = runs[3][-1, :2]
    assert np.linalg.norm(x_end - TARGET) < 0.01  # the reach arrived


def test_arm_under_a_fixed_input_agrees_with_its_fmi2_twin(unzipped) -> None:
    outputs = _outputs(unzipped, "MusculoskeletalArm")
    runs = {fmi: _run_cs(unzipped, "MusculoskeletalArm", fmi, 1.0, 0.01, outputs, inputs={"abar": ABAR})
            for fmi in (2, 3)}
    _assert_agree(runs[3], runs[2])
    np.testing.assert_array_equal(runs[3], runs[2])  # the same steps landing on each point
    assert np.ptp(runs[3][:, 0]) > 1e-3  # x[1] moved


@pytest.mark.parametrize("model", ["ClosedLoopReach", "MusculoskeletalArm"])
def test_model_exchange_agrees_with_its_fmi2_twin(fmi2_fmus, fmi3_fmus, model) -> None:
    start = {"ClosedLoopReach": {"xd": TARGET}, "MusculoskeletalArm": {"abar": ABAR}}[model]
    results = {}
    for fmi, fmus in ((2, fmi2_fmus), (3, fmi3_fmus)):
        values = {name: np.array(vec) for name, vec in start.items()}
        outputs = ["x"]
        if fmi == 2:
            values = {f"{name}[{i + 1}]": v for name, vec in start.items() for i, v in enumerate(vec)}
            outputs = ["x[1]", "x[2]"]
        results[fmi] = simulate_fmu(str(fmus[model]), fmi_type="ModelExchange", start_values=values, stop_time=1.0,
                                    relative_tolerance=1e-8, output_interval=0.05, output=outputs)
    x2 = np.column_stack([results[2]["x[1]"], results[2]["x[2]"]])
    x3 = np.asarray(results[3]["x"])
    assert x3.shape == x2.shape == (21, 2)
    _assert_agree(x3, x2)


def _controller_inputs(unzipped) -> list[dict[str, np.ndarray]]:
    """Plant outputs of the FMI 2.0 arm at a few points of a reach under ABAR."""
    arm = Twin(unzipped["MusculoskeletalArm", 2], "MusculoskeletalArm", 2)
    arm.initialize()
    arm.set("abar", ABAR)
    points = []
    for _ in range(4):
        for _ in range(10):
            arm.step(0.02)
        points.append({n: arm.get(n) for n in ("x", "v", "J", "W", "p")})
    arm.free()
    return points


def test_controller_agrees_with_its_fmi2_twin_and_its_adjoint_is_the_transpose(unzipped) -> None:
    twins = {fmi: Twin(unzipped["TaskSpaceController", fmi], "TaskSpaceController", fmi) for fmi in (2, 3)}
    for twin in twins.values():
        twin.initialize(xd=TARGET)
    c2, c3 = twins[2], twins[3]
    inputs = ["x", "v", "J", "W", "p"]
    for point in _controller_inputs(unzipped):
        for twin in twins.values():
            for name in inputs:
                twin.set(name, point[name])
            twin.step(1e-3)
        abar2, abar3 = c2.get("abar"), c3.get("abar")
        assert np.max(np.abs(abar3 - abar2)) <= RTOL * np.max(np.abs(abar2))
        # d abar / d x: FMI 2.0 scalar by scalar, FMI 3.0 array by array, both ways
        vr2 = [c2.variables[n].valueReference for n in _elements("abar", c2.variables)]
        known2 = [c2.variables[n].valueReference for n in ("x[1]", "x[2]")]
        jac2 = np.column_stack([c2.fmu.getDirectionalDerivative(vr2, known2, list(e)) for e in np.eye(2)])
        abar, x = c3.variables["abar"].valueReference, c3.variables["x"].valueReference
        jac3 = np.column_stack([c3.fmu.getDirectionalDerivative([abar], [x], list(e), 9) for e in np.eye(2)])
        adjoint = np.vstack([c3.fmu.getAdjointDerivative([abar], [x], list(e), 2) for e in np.eye(9)])
        np.testing.assert_allclose(jac3, jac2, rtol=RTOL, atol=RTOL * np.max(np.abs(jac2)))
        np.testing.assert_allclose(adjoint, jac3, rtol=1e-15, atol=0)
        assert np.max(np.abs(jac3)) > 0
    for twin in twins.values():
        twin.free()


def test_a_block_of_steps_is_the_standard_calls_in_both_versions(unzipped) -> None:
    """reacharm_fmi2DoStepsLog and reacharm_fmi3DoStepsLog (fmu/src/layer.h) write what a
    host's own loop of DoStep and Get reads, and both versions the same bits."""
    import ctypes
    from ctypes import POINTER, c_double, c_int, c_size_t, c_uint, c_void_p

    n, h = 300, 0.005
    logs = {}
    for fmi in (2, 3):
        for how in ("block", "host"):
            twin = Twin(unzipped["ClosedLoopReach", fmi], "ClosedLoopReach", fmi)
            twin.initialize(xd=TARGET, **GAINS)
            names = ["x", "v"] if fmi == 3 else ["x[1]", "x[2]", "v[1]", "v[2]"]
            vrs = [twin.variables[name].valueReference for name in names]
            if how == "host":
                rows = []
                for i in range(n):
                    twin.fmu.doStep(i * h, h)
                    rows.append(np.concatenate([twin.get(name) for name in names]))
                logs[fmi, how] = np.array(rows)
            else:
                f = twin.fmu.dll[f"reacharm_fmi{fmi}DoStepsLog"]
                sizes = [c_size_t] if fmi == 3 else []  # FMI 3.0 passes the values per row
                f.argtypes = [c_void_p, c_double, c_double, c_size_t, POINTER(c_uint), c_size_t, POINTER(c_double),
                              *sizes, POINTER(c_size_t), c_size_t, c_double, c_int, POINTER(c_size_t),
                              POINTER(c_int)]
                buf, written, why = (c_double * (4 * n))(), c_size_t(), c_int()
                checked = (c_size_t * 2)(0, 1)  # |x| stays below 1 m
                status = f(twin.fmu.component, 0.0, h, n, (c_uint * len(vrs))(*vrs), len(vrs), buf,
                           *([4] if fmi == 3 else []), checked, 2, 1.0, 0, ctypes.byref(written),
                           ctypes.byref(why))
                assert (status, written.value, why.value) == (0, n, 0)
                logs[fmi, how] = np.array(buf).reshape(n, 4)
            twin.free()
    for key, log in logs.items():
        np.testing.assert_array_equal(log, logs[2, "host"], err_msg=str(key))


def test_fmu_state_round_trip_and_serialisation(unzipped) -> None:
    twin = Twin(unzipped["ClosedLoopReach", 3], "ClosedLoopReach", 3)
    twin.initialize(xd=TARGET)
    for _ in range(10):
        twin.step(0.05)
    state = twin.fmu.getFMUState()
    t0 = twin.time
    reference = []
    for _ in range(10):
        twin.step(0.05)
        reference.append(twin.get("x"))
    blob = twin.fmu.serializeFMUState(state)
    other = Twin(unzipped["ClosedLoopReach", 3], "ClosedLoopReach", 3)
    for target, fmu_state in ((twin, state), (other, other.fmu.deserializeFMUState(blob))):
        target.fmu.setFMUState(fmu_state)
        target.time = t0
        again = []
        for _ in range(10):
            target.step(0.05)
            again.append(target.get("x"))
        np.testing.assert_array_equal(np.array(again), np.array(reference))
    twin.fmu.freeFMUState(state)
    twin.free()
    other.free()


@pytest.mark.skipif(shutil.which("nm") is None, reason="needs binutils' nm")
def test_binary_exports_exactly_the_standards_functions_and_one_extension(unzipped) -> None:
    import fmpy

    header = Path(fmpy.__file__).parent / "c-code" / "fmi3FunctionTypes.h"
    standard = set(re.findall(r"\b(fmi3\w+)TYPE\b", header.read_text()))
    library = next(Path(unzipped["MusculoskeletalArm", 3], "binaries").rglob("*.so"))
    listing = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True,
                             check=True).stdout
    # and the documented non-standard block of steps (fmu/src/layer.h), which hosts ignore
    assert {line.split()[-1] for line in listing.splitlines() if line.strip()} == standard | {"reacharm_fmi3DoStepsLog"}


@pytest.mark.parametrize("model", list(MODELS))
def test_both_versions_compile_the_same_model_code(fmi2_fmus, fmi3_fmus, model) -> None:
    def model_sources(fmu: Path) -> dict[str, bytes]:
        with zipfile.ZipFile(fmu) as zf:
            return {n: zf.read(n) for n in zf.namelist()
                    if n.startswith(f"sources/{model}_") or n == "sources/model_interface.h"}

    sources = model_sources(fmi3_fmus[model])
    assert len(sources) >= 2 and sources == model_sources(fmi2_fmus[model])
    assert read_model_description(str(fmi3_fmus[model])).guid == read_model_description(str(fmi2_fmus[model])).guid


@pytest.mark.skipif(not os.environ.get("FMUSIM"), reason="set FMUSIM to the fmusim program of the FMI Reference "
                    "FMUs (a tagged release, e.g. v0.0.39, built from its fmusim/ sources) to run it as a second host")
@pytest.mark.parametrize("interface", ["cs", "me"])
def test_fmusim_runs_the_closed_loop_as_fmpy_runs_its_fmi2_twin(unzipped, fmi3_fmus, tmp_path, interface) -> None:
    """The Reference FMUs' own importer as a second FMI 3.0 host: the reach it computes is the
    FMI 2.0 twin's in fmpy (CS: the same communication steps and tolerance; ME: its CVode)."""
    out = tmp_path / "out.csv"
    subprocess.run([os.environ["FMUSIM"], "--interface-type", interface, "--tolerance", "1e-8", "--stop-time", "5",
                    "--output-interval", "0.01", "--output-variable", "x", "--output-file", str(out), "--solver", "cvode",
                    "--log-level", "error", str(fmi3_fmus["ClosedLoopReach"])], check=True, timeout=300)
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    hosted = np.array([[float(v) for v in row[1].split()] for row in rows])
    direct = _run_cs(unzipped, "ClosedLoopReach", 2, 5.0, 0.01, ["x"])
    assert hosted.shape == (501, 2)
    np.testing.assert_allclose(hosted[1:], direct, rtol=1e-9 if interface == "cs" else 1e-5, atol=0)


def test_the_command_line_builds_fmi3_beside_fmi2(fmi3_fmus, capsys) -> None:
    from reacharm import cli

    assert cli.main(["build-fmu", "--fmi", "3", "--model", "TaskSpaceController"]) == 0  # up to date: no rebuild
    assert capsys.readouterr().out.strip() == str(fmi3_fmus["TaskSpaceController"])
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["build-fmu", "--fmi", "4"])
    assert exit_info.value.code == 2 and "invalid choice: 4" in capsys.readouterr().err
    with pytest.raises(Exception, match="unknown FMI version 4"):
        ensure_fmu("TaskSpaceController", fmi=4)
