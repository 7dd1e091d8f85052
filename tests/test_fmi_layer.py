"""Tests of the generic FMI 2.0 layer (fmu/src) and the FMU packager (reacharm.compiler.fmu_package).

Everything runs on the toy damped oscillator in tests/fmi_layer/toy_model.c, whose solution
and Jacobian are known in closed form, with fmpy as the host.
"""

from __future__ import annotations

import ctypes
import math
import os
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu

from reacharm.compiler.fmu_package import FmuBuildError, build_fmu
from reacharm.compiler.fmu_spec import FmuSpec, FmuVariable

TOY_MODEL = Path(__file__).resolve().parent / "fmi_layer" / "toy_model.c"
FMI2_ERROR = 3

# default parameters and input of the toy model
K, D, X0, F = 4.0, 0.4, 1.0, 0.5
# value references, in the layout of model_interface.h
VR = {"x": 0, "v": 1, "der(x)": 2, "der(v)": 3, "F": 4, "pos": 5, "acc": 6, "k": 7, "d": 8, "x0": 9}


def toy_spec(model_sources: list[Path] | None = None, **starts: float) -> FmuSpec:
    """FmuSpec of the toy oscillator; ``starts`` overrides start values by variable name."""
    s = {"F": F, "k": K, "d": D, "x0": X0, **starts}
    variables = [
        FmuVariable("x", "state", 0, "position", "m"),
        FmuVariable("v", "state", 1, "velocity", "m/s"),
        FmuVariable("der(x)", "derivative", 0, "", "m/s"),
        FmuVariable("der(v)", "derivative", 1, "", "m/s2"),
        FmuVariable("F", "input", 0, "force", "N", s["F"]),
        FmuVariable("pos", "output", 0, "position", "m"),
        FmuVariable("acc", "output", 1, "acceleration", "m/s2"),
        FmuVariable("k", "parameter", 0, "stiffness", "N/m", s["k"]),
        FmuVariable("d", "parameter", 1, "damping", "N.s/m", s["d"]),
        FmuVariable("x0", "parameter", 2, "initial position", "m", s["x0"]),
    ]
    return FmuSpec(
        model_identifier="Oscillator",
        description="damped oscillator (FMI layer test model)",
        variables=variables,
        # rows der(x), der(v), pos, acc; columns x, v, F / k, d, x0
        jacobian_sparsity=np.array([[0, 1, 0], [1, 1, 1], [1, 0, 0], [1, 1, 1]], dtype=bool),
        parameter_sparsity=np.array([[0, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0]], dtype=bool),
        model_sources=model_sources or [TOY_MODEL],
    )


def analytic(t: np.ndarray | float, k: float = K, d: float = D, x0: float = X0, f: float = F):
    """Position and velocity of the underdamped oscillator with constant force f, v(0) = 0."""
    w0 = math.sqrt(k)
    sigma = d / 2
    wd = math.sqrt(w0**2 - sigma**2)
    e0 = x0 - f / k
    decay = np.exp(-sigma * np.asarray(t))
    x = f / k + e0 * decay * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))
    v = -e0 * decay * (w0**2 / wd) * np.sin(wd * t)
    return x, v


def exact_jacobian(k: float = K, d: float = D) -> np.ndarray:
    """d[der(x), der(v), pos, acc]/d[x, v, F]."""
    return np.array([[0, 1, 0], [-k, -d, 1], [1, 0, 0], [-k, -d, 1]], dtype=float)


class Host:
    """fmpy callbacks that record the FMU's log messages as (status, category, message)."""

    def __init__(self) -> None:
        from fmpy import calloc, free

        self.messages: list[tuple[int, str, str]] = []
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)

    def _log(self, env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def errors(self) -> list[str]:
        return [m for s, c, m in self.messages if s == FMI2_ERROR and c == "logStatusError"]

    def last_error(self) -> str:
        errors = self.errors()
        assert errors, "an error should have been logged"
        return errors[-1]


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("fmu")
    return build_fmu(toy_spec(), tmp / "Oscillator.fmu", build_dir=tmp / "build")


@pytest.fixture(scope="module")
def unzipped(fmu: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    target = tmp_path_factory.mktemp("unzipped")
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(target)
    return target


def instantiate(unzipped: Path, cls: type[FMU2Slave] | type[FMU2Model] = FMU2Slave,
                host: Host | None = None, name: str = "instance", library: Path | None = None,
                logging_on: bool = False) -> FMU2Slave | FMU2Model:
    md = read_model_description(unzipped)
    fmu = cls(guid=md.guid, unzipDirectory=str(unzipped), modelIdentifier="Oscillator",
              instanceName=name, libraryPath=None if library is None else str(library))
    fmu.instantiate(callbacks=None if host is None else host.callbacks, loggingOn=logging_on)
    return fmu


def initialize(fmu: FMU2Slave | FMU2Model, tolerance: float = 1e-8, **values: float) -> None:
    fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
    fmu.enterInitializationMode()
    if values:
        fmu.setReal([VR[n] for n in values], list(values.values()))
    fmu.exitInitializationMode()


def expect_error(call: Callable[..., object], *args: object) -> None:
    with pytest.raises(FMICallException) as info:
        call(*args)
    assert info.value.status == FMI2_ERROR


def run(slave: FMU2Slave, t0: float, steps: int, h: float,
        force_at: int | None = None) -> list[list[float]]:
    """doStep ``steps`` times from t0, returning all variables after every step; optionally
    changes the input F before step ``force_at``."""
    rows = []
    for i in range(steps):
        if i == force_at:
            slave.setReal([VR["F"]], [1.5])
        slave.doStep(t0 + i * h, h)
        rows.append(slave.getReal(list(range(10))))
    return rows


# -- packaging and modelDescription.xml ---------------------------------------------------------

def test_validate_fmu(fmu: Path) -> None:
    assert validate_fmu(str(fmu)) == []


def test_fmutool_compliance_check(fmu: Path) -> None:
    fmutool = Path(sys.executable).parent / "fmutool"
    result = subprocess.run([str(fmutool), "-input", str(fmu), "-check"],
                            capture_output=True, text=True)
    report = result.stdout + result.stderr
    assert result.returncode == 0, report
    assert "compliant with FMI-2.0" in report
    assert "No semantic error" in report


def test_model_description(fmu: Path) -> None:
    md = read_model_description(str(fmu))
    assert md.fmiVersion == "2.0" and md.guid.startswith("{")
    for interface in (md.modelExchange, md.coSimulation):
        assert interface.modelIdentifier == "Oscillator"
        assert interface.providesDirectionalDerivative and interface.canGetAndSetFMUstate
        assert interface.canSerializeFMUstate and not interface.needsExecutionTool
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.defaultExperiment.stopTime == "5" and md.defaultExperiment.tolerance == "1e-6"
    assert md.defaultExperiment.stepSize == "0.001"
    assert [v.valueReference for v in md.modelVariables] == list(range(10))
    assert [v.name for v in md.modelVariables] == list(VR)
    names = {v.name: v for v in md.modelVariables}
    assert names["der(v)"].derivative is names["v"]
    assert names["x"].initial == "calculated" and names["x"].start is None
    assert names["k"].causality == "parameter" and names["k"].variability == "fixed"
    assert names["k"].start == "4.0" and names["F"].start == "0.5"
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (units["m/s2"].m, units["m/s2"].s) == (1, -2)
    assert (units["N.s/m"].kg, units["N.s/m"].m, units["N.s/m"].s) == (1, 0, -1)

    def deps(unknowns):
        return {u.variable.name: [d.name for d in u.dependencies] for u in unknowns}

    assert deps(md.outputs) == {"pos": ["x"], "acc": ["x", "v", "F"]}
    assert deps(md.derivatives) == {"der(x)": ["v"], "der(v)": ["x", "v", "F"]}
    # Initialization: states follow model_init(p), so whatever depends on a state depends on all p.
    assert deps(md.initialUnknowns) == {
        "x": ["k", "d", "x0"], "v": ["k", "d", "x0"], "der(x)": ["k", "d", "x0"],
        "der(v)": ["F", "k", "d", "x0"], "pos": ["k", "d", "x0"], "acc": ["F", "k", "d", "x0"],
    }
    assert all(set(u.dependenciesKind) <= {"dependent"} for u in md.outputs + md.derivatives)


def test_guid_is_reproducible_and_tracks_changes(fmu: Path, tmp_path: Path) -> None:
    again = build_fmu(toy_spec(), tmp_path / "again.fmu", build_dir=tmp_path / "b1")
    changed = build_fmu(replace(toy_spec(), description="changed"), tmp_path / "changed.fmu",
                        build_dir=tmp_path / "b2")
    guid = read_model_description(str(fmu)).guid
    assert read_model_description(str(again)).guid == guid
    assert read_model_description(str(changed)).guid != guid


def test_guid_comes_from_spec_and_must_match_the_model(tmp_path: Path) -> None:
    hardcoded = tmp_path / "hardcoded_guid.c"
    guid = "{12345678-9abc-def0-1234-56789abcdef0}"
    hardcoded.write_text(TOY_MODEL.read_text().replace("FMU_GUID, 2, 1", f'"{guid}", 2, 1'))
    fmu = build_fmu(replace(toy_spec([hardcoded]), guid=guid), tmp_path / "a.fmu",
                    build_dir=tmp_path / "a")
    assert read_model_description(str(fmu)).guid == guid
    with pytest.raises(FmuBuildError, match="the model's guid .* differs from the guid"):
        build_fmu(toy_spec([hardcoded]), tmp_path / "b.fmu", build_dir=tmp_path / "b")


def test_missing_compiler(tmp_path: Path) -> None:
    out = tmp_path / "x.fmu"
    with pytest.raises(FmuBuildError, match="'no-such-cc-1234' not found on PATH"):
        build_fmu(toy_spec(), out, build_dir=tmp_path, cc="no-such-cc-1234")
    assert not out.exists()


def test_compile_error_reports_stderr_and_keeps_old_fmu(tmp_path: Path) -> None:
    broken = tmp_path / "broken_model.c"
    broken.write_text(TOY_MODEL.read_text()
                      + "\nint model_broken(void) { return undeclared_name; }\n")
    out = tmp_path / "x.fmu"
    out.write_bytes(b"previous build")
    with pytest.raises(FmuBuildError) as info:
        build_fmu(toy_spec([broken]), out, build_dir=tmp_path / "build")
    assert "undeclared_name" in str(info.value) and "broken_model.c" in str(info.value)
    assert out.read_bytes() == b"previous build"
    assert [p.name for p in tmp_path.iterdir() if p.suffix == ".tmp"] == []


def test_fmu_file_mode_follows_umask(fmu: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    assert fmu.stat().st_mode & 0o777 == 0o666 & ~umask


def test_spec_disagreeing_with_model_fails_the_build(tmp_path: Path) -> None:
    with pytest.raises(FmuBuildError,
                       match="default 4 of 'k' in the model differs from its start value 5"):
        build_fmu(toy_spec(k=5.0), tmp_path / "x.fmu", build_dir=tmp_path)
    spec = toy_spec()
    spec.variables.insert(7, FmuVariable("extra", "output", 2))
    spec.jacobian_sparsity = np.ones((5, 3), dtype=bool)
    spec.parameter_sparsity = np.ones((5, 3), dtype=bool)
    with pytest.raises(FmuBuildError, match="ny=2 np=3.* differ from modelDescription.xml .*ny=3"):
        build_fmu(spec, tmp_path / "x.fmu", build_dir=tmp_path)


def test_invalid_spec_is_rejected(tmp_path: Path) -> None:
    spec = toy_spec()
    spec.variables[0] = replace(spec.variables[0], start=1.0)
    with pytest.raises(FmuBuildError, match="state 'x' has start"):
        build_fmu(spec, tmp_path / "x.fmu", build_dir=tmp_path)
    with pytest.raises(FmuBuildError, match="C identifier"):
        build_fmu(replace(toy_spec(), model_identifier="bad-name"), tmp_path / "x.fmu",
                  build_dir=tmp_path)


def test_sources_compile_standalone(fmu: Path, unzipped: Path, tmp_path: Path) -> None:
    """sources/ alone builds the FMU; strict flags also keep the layer warnings-clean."""
    sources = unzipped / "sources"
    c_files = sorted(str(p) for p in sources.glob("*.c"))
    library = tmp_path / "Oscillator.so"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-O2", "-fPIC",
                    "-shared", f"-I{sources}", *c_files, "-o", str(library), "-lm"], check=True)
    rebuilt = instantiate(unzipped, library=library)
    original = instantiate(unzipped)
    for slave in (rebuilt, original):
        initialize(slave)
    np.testing.assert_allclose(run(rebuilt, 0.0, 10, 0.1), run(original, 0.0, 10, 0.1),
                               rtol=1e-12, atol=1e-14)
    for slave in (rebuilt, original):
        slave.terminate()
        slave.freeInstance()


@pytest.mark.skipif(shutil.which("nm") is None, reason="needs binutils' nm")
def test_binary_exports_only_fmi2_functions(unzipped: Path) -> None:
    """The standard's 44 functions and the one documented extension (fmu/src/layer.h)."""
    library = unzipped / "binaries" / "linux64" / "Oscillator.so"
    listing = subprocess.run(["nm", "-D", "--defined-only", str(library)],
                             capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in listing.splitlines() if line.strip()}
    standard = exported - {"reacharm_fmi2DoStepsLog"}
    assert len(exported) == 45 and len(standard) == 44
    assert all(name.startswith("fmi2") for name in standard)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy builds sources with cmake")
def test_fmpy_rebuilds_from_sources(unzipped: Path, tmp_path: Path) -> None:
    from fmpy.build import build_platform_binary

    copy = tmp_path / "unzipped"
    shutil.copytree(unzipped, copy)
    shutil.rmtree(copy / "binaries")
    (tmp_path / "cmake").mkdir()
    build_platform_binary(copy, build_dir=tmp_path / "cmake")
    result = simulate_fmu(str(copy), relative_tolerance=1e-8, output_interval=0.5, output=["pos"])
    np.testing.assert_allclose(result["pos"], analytic(result["time"])[0], atol=1e-6)


# -- simulation -----------------------------------------------------------------------------

# In Model Exchange the accuracy is fmpy's CVode's, which needs a tighter tolerance for 1e-6.
@pytest.mark.parametrize("fmi_type, tolerance", [("CoSimulation", 1e-8), ("ModelExchange", 1e-10)])
def test_simulation_matches_analytic_solution(fmu: Path, fmi_type: str, tolerance: float) -> None:
    result = simulate_fmu(str(fmu), fmi_type=fmi_type, relative_tolerance=tolerance,
                          output_interval=0.01, output=["x", "v", "pos", "acc"])
    assert result["time"][-1] == pytest.approx(5.0)
    x, v = analytic(result["time"])
    assert np.max(np.abs(result["x"] - x)) < 1e-6
    assert np.max(np.abs(result["v"] - v)) < 1e-6
    np.testing.assert_array_equal(result["pos"], result["x"])
    np.testing.assert_allclose(result["acc"], F - D * result["v"] - K * result["x"], atol=1e-12)


def test_cs_step_size_is_adaptive_and_honours_tolerance(fmu: Path) -> None:
    """Long communication steps stay accurate; the error follows the requested tolerance."""
    errors = {}
    for tolerance in (1e-4, 1e-8):
        result = simulate_fmu(str(fmu), relative_tolerance=tolerance, output_interval=1.0,
                              output=["x"])
        errors[tolerance] = np.max(np.abs(result["x"] - analytic(result["time"])[0]))
    assert errors[1e-8] < 1e-6
    assert 1e-7 < errors[1e-4] < 1e-2


def test_parameters_and_inputs_are_used(unzipped: Path) -> None:
    slave = instantiate(unzipped)
    initialize(slave, k=9.0, d=0.6, x0=-2.0, F=1.0)
    rows = run(slave, 0.0, 20, 0.1)
    x, v = analytic(2.0, k=9.0, d=0.6, x0=-2.0, f=1.0)
    assert rows[-1][VR["x"]] == pytest.approx(x, abs=1e-6)
    assert rows[-1][VR["v"]] == pytest.approx(v, abs=1e-6)
    slave.freeInstance()


# -- directional derivatives ------------------------------------------------------------------

def check_directional_derivatives(fmu: FMU2Slave | FMU2Model, k: float, d: float) -> None:
    unknowns = [VR["der(x)"], VR["der(v)"], VR["pos"], VR["acc"]]
    knowns = [VR["x"], VR["v"], VR["F"]]
    jac = np.column_stack([fmu.getDirectionalDerivative(unknowns, knowns, list(seed))
                           for seed in np.eye(3)])
    np.testing.assert_array_equal(jac, exact_jacobian(k, d))
    seed = [0.5, -2.0, 3.0]
    np.testing.assert_allclose(fmu.getDirectionalDerivative(unknowns, knowns, seed),
                               exact_jacobian(k, d) @ seed)
    # a state as unknown: identity with respect to states, zero with respect to inputs
    assert fmu.getDirectionalDerivative([VR["v"], VR["x"]], knowns, seed) == [-2.0, 0.5]


def test_directional_derivatives_cs(unzipped: Path) -> None:
    slave = instantiate(unzipped)
    initialize(slave, k=9.0)
    run(slave, 0.0, 3, 0.1)
    check_directional_derivatives(slave, 9.0, D)
    slave.freeInstance()


def test_directional_derivatives_me(unzipped: Path) -> None:
    model = instantiate(unzipped, cls=FMU2Model)
    initialize(model, d=0.7)
    model.enterContinuousTimeMode()
    model.setContinuousStates((ctypes.c_double * 2)(0.3, -0.2), 2)
    check_directional_derivatives(model, K, 0.7)
    model.freeInstance()


def test_me_values_follow_states_and_inputs(unzipped: Path) -> None:
    model = instantiate(unzipped, cls=FMU2Model)
    initialize(model)
    model.enterContinuousTimeMode()
    derivatives = (ctypes.c_double * 2)()
    for x, v, f in [(0.3, -0.2, F), (0.3, -0.2, 2.0), (-1.0, 0.5, 2.0)]:
        model.setReal([VR["F"]], [f])
        model.setContinuousStates((ctypes.c_double * 2)(x, v), 2)
        model.getDerivatives(derivatives, 2)
        acc = f - D * v - K * x
        assert list(derivatives) == [v, acc]
        assert model.getReal([VR["der(x)"], VR["der(v)"], VR["pos"], VR["acc"]]) == [v, acc, x, acc]
    model.freeInstance()


def test_directional_derivative_rejects_bad_references(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    expect_error(slave.getDirectionalDerivative, [VR["der(v)"]], [VR["x"]], [1.0])  # before init
    initialize(slave)
    expect_error(slave.getDirectionalDerivative, [VR["der(v)"]], [VR["k"]], [1.0])
    assert "'k'" in host.last_error()
    expect_error(slave.getDirectionalDerivative, [VR["F"]], [VR["x"]], [1.0])
    expect_error(slave.getDirectionalDerivative, [VR["der(v)"]], [VR["x"]], [math.nan])
    slave.freeInstance()


# -- FMU state --------------------------------------------------------------------------------

def test_fmu_state_round_trip_is_bit_exact(unzipped: Path) -> None:
    slave = instantiate(unzipped)
    initialize(slave)
    run(slave, 0.0, 20, 0.05)
    state = slave.getFMUstate()
    reference = run(slave, 1.0, 40, 0.05, force_at=10)

    slave.setFMUstate(state)
    assert run(slave, 1.0, 40, 0.05, force_at=10) == reference

    blob = slave.serializeFMUstate(state)
    slave.freeFMUstate(state)
    restored = slave.deSerializeFMUstate(blob)
    slave.setFMUstate(restored)
    assert run(slave, 1.0, 40, 0.05, force_at=10) == reference

    # a fresh instance continues from the serialized state as well
    other = instantiate(unzipped, name="other")
    other_state = other.deSerializeFMUstate(blob)
    other.setFMUstate(other_state)
    assert run(other, 1.0, 40, 0.05, force_at=10) == reference
    other.freeFMUstate(other_state)
    slave.freeFMUstate(restored)
    other.freeInstance()
    slave.freeInstance()


def test_corrupt_serialized_state_is_rejected(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    initialize(slave)
    state = slave.getFMUstate()
    blob = slave.serializeFMUstate(state)
    expect_error(slave.deSerializeFMUstate, blob[:-8])
    expect_error(slave.deSerializeFMUstate, b"\0" + blob[1:])
    assert "magic" in host.last_error()
    wrong_size = bytearray(blob)
    wrong_size[12] ^= 1  # nx
    expect_error(slave.deSerializeFMUstate, bytes(wrong_size))
    assert "different FMU" in host.last_error()
    slave.freeFMUstate(state)
    slave.freeInstance()


def test_me_state_cannot_be_set_into_cs(unzipped: Path) -> None:
    model = instantiate(unzipped, cls=FMU2Model)
    initialize(model)
    me_state = model.getFMUstate()
    blob = model.serializeFMUstate(me_state)
    slave = instantiate(unzipped, name="cs")
    state = slave.deSerializeFMUstate(blob)
    expect_error(slave.setFMUstate, state)  # event mode exists in Model Exchange only
    slave.freeFMUstate(state)
    model.freeFMUstate(me_state)
    model.freeInstance()
    slave.freeInstance()


# -- state machine and error handling ------------------------------------------------------

def test_wrong_call_order_is_rejected(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    expect_error(slave.doStep, 0.0, 0.1)
    assert "fmi2DoStep: illegal call sequence" in host.last_error()
    expect_error(slave.exitInitializationMode)
    expect_error(slave.getReal, [VR["x"]])  # nothing to read before initialization
    slave.setupExperiment(tolerance=1e-8)
    slave.enterInitializationMode()
    expect_error(slave.setupExperiment)
    expect_error(slave.enterInitializationMode)
    slave.exitInitializationMode()
    # Model Exchange functions on a Co-Simulation instance
    assert slave.dll.fmi2EnterEventMode(ctypes.c_void_p(slave.component)) == FMI2_ERROR
    assert "only for Model Exchange" in host.last_error()
    slave.terminate()
    expect_error(slave.doStep, 0.0, 0.1)
    slave.reset()
    initialize(slave)
    slave.doStep(0.0, 0.1)
    slave.freeInstance()


def test_invalid_arguments_are_rejected_without_side_effects(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    slave.setupExperiment(tolerance=1e-8)
    slave.enterInitializationMode()
    expect_error(slave.getReal, [99])
    assert "unknown value reference 99" in host.last_error()
    expect_error(slave.setReal, [VR["F"], 99], [1.0, 1.0])
    expect_error(slave.setReal, [VR["F"]], [math.nan])
    assert "'F'" in host.last_error() and "not finite" in host.last_error()
    expect_error(slave.setReal, [VR["k"]], [math.inf])
    assert "'k'" in host.last_error()
    expect_error(slave.setReal, [VR["pos"]], [1.0])
    assert "'pos'" in host.last_error()
    expect_error(slave.setReal, [VR["x"]], [1.0])
    assert "'x'" in host.last_error()
    expect_error(slave.setInteger, [0], [1])
    expect_error(slave.fmi2GetReal, slave.component, None, 1, None)
    assert "must not be NULL" in host.last_error()
    # a rejected call with a valid first element changes nothing either
    assert slave.getReal([VR["F"], VR["k"]]) == [F, K]
    slave.exitInitializationMode()

    expect_error(slave.setReal, [VR["k"]], [5.0])
    assert "'k'" in host.last_error() and "fixed" in host.last_error()
    expect_error(slave.doStep, 1.0, 0.1)
    assert "does not match" in host.last_error()
    expect_error(slave.doStep, 0.0, 0.0)
    expect_error(slave.doStep, 0.0, -0.1)
    expect_error(slave.getRealOutputDerivatives, [VR["pos"]], [2])
    expect_error(slave.setRealInputDerivatives, [VR["F"]], [1], [math.nan])

    # none of this disturbed the simulation
    slave.doStep(0.0, 0.5)
    x, v = analytic(0.5)
    assert slave.getReal([VR["x"], VR["v"]]) == pytest.approx([x, v], abs=1e-7)
    assert slave.getRealStatus(2) == 0.5  # fmi2LastSuccessfulTime
    slave.freeInstance()


def test_stop_time_is_enforced_in_cs(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    slave.setupExperiment(tolerance=1e-8, startTime=0.0, stopTime=1.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    slave.doStep(0.0, 1.0)
    expect_error(slave.doStep, 1.0, 0.1)
    assert "stopTime" in host.last_error()
    slave.freeInstance()


def test_failing_model_enters_error_state_until_reset(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host)
    slave.setupExperiment()
    slave.enterInitializationMode()
    slave.setReal([VR["k"]], [-1.0])  # model_init refuses k <= 0
    expect_error(slave.exitInitializationMode)
    assert "model_init failed" in host.last_error()
    expect_error(slave.doStep, 0.0, 0.1)
    assert "state 'error'" in host.last_error()
    slave.reset()

    slave.setupExperiment()
    slave.enterInitializationMode()
    slave.setReal([VR["x0"]], [1e308])  # k * x0 overflows
    slave.exitInitializationMode()
    expect_error(slave.getReal, [VR["der(v)"]])
    assert "model_rhs returned -inf for 'der(v)'" in host.last_error()
    expect_error(slave.doStep, 0.0, 0.1)

    slave.reset()
    initialize(slave)
    slave.doStep(0.0, 0.1)
    slave.freeInstance()


def test_reset_restores_defaults(unzipped: Path) -> None:
    slave = instantiate(unzipped)
    initialize(slave, k=9.0, F=2.0, x0=3.0)
    run(slave, 0.0, 5, 0.1)
    slave.reset()
    slave.setupExperiment()
    slave.enterInitializationMode()
    names = ["F", "k", "d", "x0", "x", "v"]
    assert slave.getReal([VR[n] for n in names]) == [F, K, D, X0, X0, 0.0]
    slave.exitInitializationMode()
    slave.doStep(0.0, 0.1)
    slave.freeInstance()


def test_initial_unknowns_follow_parameters(unzipped: Path) -> None:
    slave = instantiate(unzipped)
    slave.setupExperiment()
    slave.enterInitializationMode()
    slave.setReal([VR["x0"]], [2.0])
    assert slave.getReal([VR["x"], VR["der(v)"], VR["acc"]]) == [2.0, F - K * 2.0, F - K * 2.0]
    slave.setReal([VR["x0"], VR["F"]], [-1.0, 0.0])
    assert slave.getReal([VR["x"], VR["acc"]]) == [-1.0, K]
    slave.freeInstance()


def test_guid_mismatch_is_refused(unzipped: Path) -> None:
    host = Host()
    slave = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=str(unzipped),
                      modelIdentifier="Oscillator")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=host.callbacks)
    assert "does not match" in host.last_error()
    slave.freeLibrary()


def test_two_instances_are_independent(unzipped: Path) -> None:
    a = instantiate(unzipped, name="a")
    b = instantiate(unzipped, name="b")
    initialize(a)
    initialize(b, k=9.0, x0=2.0)
    for i in range(20):
        a.doStep(i * 0.1, 0.1)
        b.doStep(i * 0.1, 0.1)
        if i == 9:
            a.freeInstance()  # b must not notice
            break
    for i in range(10, 20):
        b.doStep(i * 0.1, 0.1)
    assert b.getReal([VR["x"]])[0] == pytest.approx(analytic(2.0, k=9.0, x0=2.0)[0], abs=1e-6)
    b.freeInstance()


def test_logging_follows_debug_settings(unzipped: Path) -> None:
    host = Host()
    slave = instantiate(unzipped, host=host, logging_on=False)
    initialize(slave)
    slave.doStep(0.0, 0.1)
    assert host.messages == []
    slave.setDebugLogging(True, ["logIntegrator"])
    slave.doStep(0.1, 0.1)
    assert [c for _, c, _ in host.messages] == ["logIntegrator"]
    assert "accepted" in host.messages[-1][2]
    expect_error(slave.setDebugLogging, True, ["noSuchCategory"])
    assert "noSuchCategory" in host.last_error()
    slave.setDebugLogging(False, [])
    host.messages.clear()
    slave.doStep(0.2, 0.1)
    expect_error(slave.doStep, 5.0, 0.1)  # errors are logged regardless
    assert len(host.messages) == 1 and host.messages[0][1] == "logStatusError"
    slave.freeInstance()
