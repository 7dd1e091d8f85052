"""Package an :class:`~reacharm.compiler.fmu_spec.FmuSpec` as an FMI 2.0 FMU (Model Exchange and
Co-Simulation in one binary).

The FMU consists of the generic FMI layer in ``fmu/src`` (which knows nothing about the
model), the standard FMI 2.0 headers in ``fmu/include`` (both found through
:mod:`reacharm.resources`) and the model sources of the spec,
which implement ``fmu/src/model_interface.h``. :func:`build_fmu` writes
``modelDescription.xml`` and ``sources/fmu_config.h`` (GUID and sizes, so that the binary
refuses a modelDescription.xml of another build), compiles the shipped ``sources/``
directory itself into ``binaries/linux64/<modelIdentifier>.so`` - what is shipped is what
was built -, instantiates the binary once as a consistency check and zips everything.

The GUID is ``spec.guid`` - the one the generator compiled into ``model_info.guid`` - or,
if that is empty, a hash of the model description and of all sources, available to the
model as ``FMU_GUID``: rebuilding unchanged inputs gives the same FMU, any change gives a
new GUID.

About 500 lines in one module on purpose: the XML it writes, the configuration header and
the consistency check of the compiled binary must agree on every value reference and size.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import re
import shlex
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from .. import resources
from .fmu_spec import FmuSpec, FmuVariable

__all__ = ["FmuBuildError", "build_fmu"]

log = logging.getLogger(__name__)


CONFIG_HEADER = "fmu_config.h"
# The generic layer, split by job (see fmu/src/fmi2_instance.h), and its integrator; every FMU
# compiles and ships exactly these next to its model sources.
LAYER_SOURCES = ("fmi2_instance.h", "fmi2_calls.c", "fmi2_eval.c", "fmi2_api.c", "fmi2_start.c",
                 "fmi2_values.c", "fmi2_me.c", "fmi2_cs.c", "fmi2_state.c", "fmi2_jacobian.c",
                 "dopri5.h", "dopri5.c", "model_interface.h")
PLATFORM = "linux64"

# Must match layer_log_category_names in fmu/src/fmi2_calls.c.
LOG_CATEGORIES = (
    ("logStatusError", "Errors; always logged"),
    ("logStatusDiscard", "Calls answered with fmi2Discard"),
    ("logFmiCall", "Mode changes and calls without effect"),
    ("logIntegrator", "Integrator statistics of every fmi2DoStep"),
)

# the paper's reaches: 5 s; 1 ms is the communication step the controller is designed for
DEFAULT_EXPERIMENT = {"startTime": "0", "stopTime": "5", "tolerance": "1e-6", "stepSize": "0.001"}

_GUID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "reacharm/fmu_package")
_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class FmuBuildError(RuntimeError):
    """The FMU could not be built: invalid spec, missing compiler or compilation failure."""


def build_fmu(spec: FmuSpec, out_path: str | os.PathLike[str], *, build_dir: str | os.PathLike[str],
              cc: str | None = None) -> Path:
    """Build the FMU described by ``spec`` and write it atomically to ``out_path``.

    Args:
        spec: the model; its ``model_sources`` must implement ``fmu/src/model_interface.h``.
        out_path: the ``.fmu`` file to write (replaced only once the build has succeeded).
        build_dir: scratch directory; the unzipped FMU is staged in
            ``build_dir/<modelIdentifier>.fmu.d`` (recreated on every build).
        cc: C compiler command, possibly with arguments; default ``$CC`` or ``gcc``.

    Returns:
        ``out_path`` as a :class:`~pathlib.Path`.

    Raises:
        FmuBuildError: the spec is inconsistent, the compiler is missing or compilation failed.
    """
    _check_spec(spec)
    compiler = _compiler_command(cc)
    if not (sys.platform.startswith("linux") and struct.calcsize("P") == 8):
        raise FmuBuildError(f"build_fmu builds {PLATFORM} binaries only, this is {sys.platform} "
                            f"({8 * struct.calcsize('P')} bit)")
    out_path = Path(out_path)
    stage = Path(build_dir) / f"{spec.model_identifier}.fmu.d"
    if stage.exists():
        shutil.rmtree(stage)
    sources = stage / "sources"
    sources.mkdir(parents=True)

    for src in _source_files(spec):
        shutil.copyfile(src, sources / src.name)
    c_files = sorted(p.name for p in sources.glob("*.c"))

    guid = spec.guid or _guid(spec, c_files, sources)
    (sources / CONFIG_HEADER).write_text(_config_header(spec, guid), encoding="utf-8")
    (stage / "modelDescription.xml").write_bytes(_model_description(spec, guid, c_files))

    binary = stage / "binaries" / PLATFORM / f"{spec.model_identifier}.so"
    binary.parent.mkdir(parents=True)
    _compile(compiler, sources, c_files, binary)
    _check_binary(stage, spec.model_identifier, guid)

    _zip_atomically(stage, out_path)
    return out_path


# -- checks --------------------------------------------------------------------------------

def _check_spec(spec: FmuSpec) -> None:
    """Raise FmuBuildError unless the spec can be packaged as the layer expects."""
    name = spec.model_identifier
    if not _C_IDENTIFIER.match(name):
        raise FmuBuildError(f"model_identifier {name!r} must be a C identifier (it names the "
                            f"shared library and FMI function prefixes)")
    try:
        spec.check()
    except ValueError as e:
        raise FmuBuildError(f"FmuSpec {name!r}: {e}") from e
    counts: dict[str, int] = {}
    for v in spec.variables:
        expected = counts.get(v.kind, 0)
        counts[v.kind] = expected + 1
        if v.index != expected:
            raise FmuBuildError(f"FmuSpec {name!r}: {v.kind} {v.name!r} has index {v.index}, "
                                f"expected {expected} (its position among the {v.kind}s)")
        if v.kind in ("input", "parameter"):
            if v.start is None or not math.isfinite(v.start):
                raise FmuBuildError(f"FmuSpec {name!r}: {v.kind} {v.name!r} needs a finite start "
                                    f"value, got {v.start!r}")
            lo, hi = v.bounds
            if any(x is not None and math.isnan(x) for x in v.bounds) or (
                    lo is not None and hi is not None and lo > hi):
                raise FmuBuildError(f"FmuSpec {name!r}: {v.kind} {v.name!r} has the declared range "
                                    f"[{lo}, {hi}]; min must be <= max and neither NaN")
            if (lo is not None and v.start < lo) or (hi is not None and v.start > hi):
                raise FmuBuildError(f"FmuSpec {name!r}: {v.kind} {v.name!r} has start={v.start!r} outside "
                                    f"its declared range [{lo}, {hi}]")
        elif v.start is not None:
            raise FmuBuildError(f"FmuSpec {name!r}: {v.kind} {v.name!r} has start={v.start!r}, but "
                                f"only inputs and parameters have start values (states come "
                                f"from model_init(p), the rest is calculated)")
    if spec.guid and not re.fullmatch(r"[!#-\[\]-~]+", spec.guid):
        raise FmuBuildError(f"FmuSpec {name!r}: guid {spec.guid!r} must be printable ASCII without "
                            f"spaces, quotes or backslashes (it becomes a C string literal)")
    if not spec.model_sources:
        raise FmuBuildError(f"FmuSpec {name!r}: model_sources is empty; the model's C code "
                            f"implementing model_interface.h is needed")
    for src in spec.model_sources:
        if not Path(src).is_file():
            raise FmuBuildError(f"FmuSpec {name!r}: model source {src} does not exist")


def _compiler_command(cc: str | None) -> list[str]:
    """The compiler as an argument list, checked to exist on PATH."""
    command = cc if cc is not None else os.environ.get("CC") or "gcc"
    argv = shlex.split(command)
    if not argv:
        raise FmuBuildError("empty C compiler command (check cc or $CC)")
    if shutil.which(argv[0]) is None:
        raise FmuBuildError(f"C compiler {argv[0]!r} not found on PATH; install gcc (e.g. "
                            f"'apt-get install gcc') or pass cc= / set $CC to a C compiler")
    return argv


def _source_files(spec: FmuSpec) -> list[Path]:
    """Layer sources, standard headers and model sources; names must be unique in sources/."""
    try:
        src, include = resources.fmi_src_dir(), resources.fmi_include_dir()
    except FileNotFoundError as exc:
        raise FmuBuildError(str(exc)) from None
    layer = [src / name for name in LAYER_SOURCES]
    missing = [p.name for p in layer if not p.is_file()]
    if missing:
        raise FmuBuildError(f"FMI layer sources {', '.join(missing)} not found in {src}; "
                            f"reinstall reacharm")
    files = layer + sorted(include.glob("*.h"))
    files = [p.resolve() for p in files]
    for src in spec.model_sources:
        src = Path(src).resolve()
        if src not in files:
            files.append(src)
    seen: dict[str, Path] = {}
    for p in files:
        if p.name == CONFIG_HEADER or p.name in seen:
            raise FmuBuildError(f"source file name {p.name!r} is used twice ({seen.get(p.name, p)} "
                                f"and {p}); sources/ of an FMU is flat and {CONFIG_HEADER} is "
                                f"generated")
        seen[p.name] = p
    return files


# -- GUID and generated header -------------------------------------------------------------

def _guid(spec: FmuSpec, c_files: list[str], sources: Path) -> str:
    """Name-based UUID of the model description and all shipped sources."""
    digest = hashlib.sha256(_model_description(spec, "", c_files))
    for p in sorted(sources.iterdir()):
        digest.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest.hexdigest())) + "}"


def _config_header(spec: FmuSpec, guid: str) -> str:
    return (
        "/* Generated by reacharm.compiler.fmu_package: what modelDescription.xml declares, so that the\n"
        " * FMI layer can refuse a mismatching description or model. Do not edit. */\n"
        "#ifndef REACHARM_FMU_CONFIG_H\n"
        "#define REACHARM_FMU_CONFIG_H\n"
        "#include <math.h> /* INFINITY */\n"
        f'#define FMU_GUID "{guid}"\n'
        f'#define FMU_MODEL_IDENTIFIER "{spec.model_identifier}"\n'
        f"#define FMU_NX {spec.nx}\n"
        f"#define FMU_NU {spec.nu}\n"
        f"#define FMU_NY {spec.ny}\n"
        f"#define FMU_NP {spec.np}\n"
        "/* start values and bound parameters' indices into p, each followed by a comma */\n"
        f"#define FMU_U_START {_c_list(spec, 'input')}\n"
        f"#define FMU_P_START {_c_list(spec, 'parameter')}\n"
        f"#define FMU_N_BOUND {len(spec.bound)}\n"
        f"#define FMU_BOUND {''.join(f'{k}, ' for k in spec.bound)}\n"
        "/* declared min and max of the inputs, then of the parameters (INFINITY: none) */\n"
        f"#define FMU_MIN {_c_limits(spec, 0)}\n"
        f"#define FMU_MAX {_c_limits(spec, 1)}\n"
        "#endif\n"
    )


def _c_list(spec: FmuSpec, kind: str) -> str:
    # repr() round-trips: C parses the very double that modelDescription.xml declares.
    return "".join(f"{float(v.start)!r}, " for v in spec.of_kind(kind))


def _c_limits(spec: FmuSpec, side: int) -> str:
    infinite = "-INFINITY, " if side == 0 else "INFINITY, "
    limits = [v.bounds[side] for kind in ("input", "parameter") for v in spec.of_kind(kind)]
    return "".join(infinite if x is None else f"{float(x)!r}, " for x in limits)


# -- modelDescription.xml ------------------------------------------------------------------

def _model_description(spec: FmuSpec, guid: str, c_files: list[str]) -> bytes:
    """modelDescription.xml in the value-reference layout of model_interface.h."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": spec.model_identifier,
        "guid": guid,
        "description": spec.description,
        "generationTool": spec.generation_tool,
        "numberOfEventIndicators": "0",
    })
    common = {
        "modelIdentifier": spec.model_identifier,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "true",
    }
    me = ET.SubElement(root, "ModelExchange",
                       {**common, "completedIntegratorStepNotNeeded": "true"})
    cs = ET.SubElement(root, "CoSimulation", {
        **common,
        "canHandleVariableCommunicationStepSize": "true",
        # first-order hold of inputs and dy/dt from the Jacobian (fmi2_cs.c)
        "canInterpolateInputs": "true",
        "maxOutputDerivativeOrder": "1",
        "canRunAsynchronuously": "false",
    })
    for interface in (me, cs):
        files = ET.SubElement(interface, "SourceFiles")
        for name in c_files:
            ET.SubElement(files, "File", {"name": name})

    units = sorted({v.unit for v in spec.variables if v.unit})
    if units:
        definitions = ET.SubElement(root, "UnitDefinitions")
        for unit in units:
            element = ET.SubElement(definitions, "Unit", {"name": unit})
            base = _base_unit(unit)
            if base is not None:
                ET.SubElement(element, "BaseUnit", base)
    categories = ET.SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", {"name": name, "description": description})
    ET.SubElement(root, "DefaultExperiment", DEFAULT_EXPERIMENT)

    variables = ET.SubElement(root, "ModelVariables")
    for v in spec.variables:
        _scalar_variable(variables, v)
    _model_structure(root, spec)

    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


_ATTRIBUTES = {
    "state": {"causality": "local", "variability": "continuous", "initial": "calculated"},
    "derivative": {"causality": "local", "variability": "continuous", "initial": "calculated"},
    "input": {"causality": "input", "variability": "continuous"},
    "output": {"causality": "output", "variability": "continuous", "initial": "calculated"},
    "parameter": {"causality": "parameter", "variability": "fixed", "initial": "exact"},
}


def _scalar_variable(parent: ET.Element, v: FmuVariable) -> None:
    vr = len(parent)  # value reference = position, see model_interface.h
    attributes = {"name": v.name, "valueReference": str(vr)}
    description = v.description
    if v.computed_from:
        sentence = f"Computed from {', '.join(v.computed_from)} unless set."
        description = f"{description.rstrip('. ')}. {sentence}" if description else sentence
    if description:
        attributes["description"] = description
    element = ET.SubElement(parent, "ScalarVariable", {**attributes, **_ATTRIBUTES[v.kind]})
    real: dict[str, str] = {}
    if v.unit:
        real["unit"] = v.unit
    if v.kind == "derivative":
        real["derivative"] = str(v.index + 1)  # states are ScalarVariables 1..nx
    lo, hi = v.bounds
    if lo is not None:
        real["min"] = repr(float(lo))
    if hi is not None:
        real["max"] = repr(float(hi))
    if v.start is not None:
        real["start"] = repr(float(v.start))
    ET.SubElement(element, "Real", real)


def _model_structure(root: ET.Element, spec: FmuSpec) -> None:
    """Outputs, Derivatives and InitialUnknowns with their dependencies (FMI 2.0, 2.2.8).

    In Continuous-Time/Event Mode and at communication points the knowns are states and
    inputs: their dependencies come from ``jacobian_sparsity``. In Initialization Mode the
    knowns are inputs and variables with initial="exact", i.e. our parameters; the
    unknowns are the outputs, derivatives and states (all initial="calculated"). States
    start from x0 = model_init(p), whose sparsity is not part of the spec, so a state is
    taken to depend on every parameter, and so is anything that depends on a state.
    """
    nx, nu = spec.nx, spec.nu
    jac = np.asarray(spec.jacobian_sparsity, dtype=bool)
    par = np.asarray(spec.parameter_sparsity, dtype=bool)
    # 1-based ScalarVariable indices
    state_idx = list(range(1, nx + 1))
    input_idx = list(range(2 * nx + 1, 2 * nx + nu + 1))
    output_idx = list(range(2 * nx + nu + 1, 2 * nx + nu + spec.ny + 1))
    param_idx = list(range(2 * nx + nu + spec.ny + 1, 2 * nx + nu + spec.ny + spec.np + 1))
    known_idx = state_idx + input_idx  # columns of jacobian_sparsity

    def runtime_deps(row: int) -> list[int]:
        return [known_idx[k] for k in np.flatnonzero(jac[row])]

    def initial_deps(row: int) -> list[int]:
        inputs = [input_idx[k] for k in np.flatnonzero(jac[row, nx:])]
        if jac[row, :nx].any():
            return inputs + param_idx
        return inputs + [param_idx[k] for k in np.flatnonzero(par[row])]

    structure = ET.SubElement(root, "ModelStructure")
    if spec.ny:
        outputs = ET.SubElement(structure, "Outputs")
        for j, index in enumerate(output_idx):
            _unknown(outputs, index, runtime_deps(nx + j))
    if nx:
        derivatives = ET.SubElement(structure, "Derivatives")
        for i in range(nx):
            _unknown(derivatives, nx + i + 1, runtime_deps(i))
    if nx or spec.ny:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in state_idx:  # increasing index: states, derivatives, outputs
            _unknown(initial, index, param_idx)
        for i in range(nx):
            _unknown(initial, nx + i + 1, initial_deps(i))
        for j, index in enumerate(output_idx):
            _unknown(initial, index, initial_deps(nx + j))


def _unknown(parent: ET.Element, index: int, dependencies: list[int]) -> None:
    # Only structural sparsity is known: "dependent" is the kind that is always right.
    ET.SubElement(parent, "Unknown", {
        "index": str(index),
        "dependencies": " ".join(map(str, dependencies)),
        "dependenciesKind": " ".join(["dependent"] * len(dependencies)),
    })


# SI base-unit exponents (kg, m, s, A, K, mol, cd, rad) and factor of unit symbols.
_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
_SYMBOLS: dict[str, tuple[tuple[int, ...], float]] = {
    "kg": ((1, 0, 0, 0, 0, 0, 0, 0), 1.0),
    "g": ((1, 0, 0, 0, 0, 0, 0, 0), 1e-3),
    "m": ((0, 1, 0, 0, 0, 0, 0, 0), 1.0),
    "cm": ((0, 1, 0, 0, 0, 0, 0, 0), 1e-2),
    "mm": ((0, 1, 0, 0, 0, 0, 0, 0), 1e-3),
    "s": ((0, 0, 1, 0, 0, 0, 0, 0), 1.0),
    "ms": ((0, 0, 1, 0, 0, 0, 0, 0), 1e-3),
    "A": ((0, 0, 0, 1, 0, 0, 0, 0), 1.0),
    "K": ((0, 0, 0, 0, 1, 0, 0, 0), 1.0),
    "mol": ((0, 0, 0, 0, 0, 1, 0, 0), 1.0),
    "cd": ((0, 0, 0, 0, 0, 0, 1, 0), 1.0),
    "rad": ((0, 0, 0, 0, 0, 0, 0, 1), 1.0),
    "deg": ((0, 0, 0, 0, 0, 0, 0, 1), math.pi / 180),
    "Hz": ((0, 0, -1, 0, 0, 0, 0, 0), 1.0),
    "N": ((1, 1, -2, 0, 0, 0, 0, 0), 1.0),
    "J": ((1, 2, -2, 0, 0, 0, 0, 0), 1.0),
    "W": ((1, 2, -3, 0, 0, 0, 0, 0), 1.0),
    "Pa": ((1, -1, -2, 0, 0, 0, 0, 0), 1.0),
    "V": ((1, 2, -3, -1, 0, 0, 0, 0), 1.0),
}
_FACTOR = re.compile(r"([A-Za-z]+)([+-]?\d+)?\Z")


def _base_unit(unit: str) -> dict[str, str] | None:
    """BaseUnit attributes of a Modelica unit string ("N.m", "m/s2", "kg.m2", "1"), or
    None if it uses a symbol not in the table (the Unit is then declared without one)."""
    numerator, _, denominator = unit.partition("/")
    exponents = [0] * len(_BASE)
    factor = 1.0
    for text, sign in ((numerator, 1), (denominator.strip("()"), -1)):
        if text in ("", "1"):
            continue
        for item in text.split("."):
            match = _FACTOR.match(item)
            if not match or match.group(1) not in _SYMBOLS:
                return None
            power = sign * int(match.group(2) or 1)
            base, scale = _SYMBOLS[match.group(1)]
            exponents = [e + power * b for e, b in zip(exponents, base)]
            factor *= scale ** power
    attributes = {name: str(e) for name, e in zip(_BASE, exponents) if e}
    if factor != 1.0:
        attributes["factor"] = repr(factor)
    return attributes


# -- compile and zip -----------------------------------------------------------------------

def _compile(compiler: list[str], sources: Path, c_files: list[str], binary: Path) -> None:
    """Compile sources/ into the shared library, exporting only the fmi2 functions."""
    command = [*compiler, "-O2", "-fPIC", "-shared", "-fvisibility=hidden", f"-I{sources}",
               *(str(sources / f) for f in c_files), "-o", str(binary), "-lm",
               "-Wl,--no-undefined"]
    try:
        result = subprocess.run(command, capture_output=True, text=True, check=False)
    except OSError as e:
        raise FmuBuildError(f"cannot run C compiler {compiler[0]!r}: {e}") from e
    if result.returncode != 0:
        raise FmuBuildError(f"compiling {binary.name} failed (exit code {result.returncode}):\n"
                            f"{shlex.join(command)}\n{result.stderr.strip()}")
    if result.stderr.strip():
        log.warning("compiler messages for %s:\n%s", binary.name, result.stderr.strip())


def _check_binary(stage: Path, model_identifier: str, guid: str) -> None:
    """Instantiate the fresh binary once, so that a model disagreeing with its FmuSpec (GUID,
    sizes, start values; see fmi2Instantiate in fmi2_api.c) fails the build, not a
    simulation."""
    messages: list[str] = []

    def logger(env: object, name: bytes, status: int, category: bytes, message: bytes) -> None:
        messages.append(message.decode(errors="replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    binary = FMU2Slave(guid=guid, unzipDirectory=str(stage), modelIdentifier=model_identifier,
                       instanceName="build_fmu_check")
    try:
        binary.instantiate(callbacks=callbacks)
    except Exception as e:
        binary.freeLibrary()
        raise FmuBuildError(f"the built {model_identifier}.so refuses to instantiate: "
                            f"{'; '.join(messages) or e}") from e
    binary.freeInstance()  # also unloads the library


def _zip_atomically(stage: Path, out_path: Path) -> None:
    """Zip the staged tree next to out_path, then move it into place in one step."""
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=out_path.parent, prefix=f".{out_path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp_name, "w", zipfile.ZIP_DEFLATED) as zf:
            for path in sorted(p for p in stage.rglob("*") if p.is_file()):
                # Fixed timestamps and modes: identical inputs give an identical archive.
                info = zipfile.ZipInfo(path.relative_to(stage).as_posix(), (1980, 1, 1, 0, 0, 0))
                info.external_attr = (0o755 if path.suffix == ".so" else 0o644) << 16
                info.compress_type = zipfile.ZIP_DEFLATED
                zf.writestr(info, path.read_bytes())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp_name, 0o666 & ~umask)  # mkstemp creates files private to the owner
        os.replace(tmp_name, out_path)
    except BaseException:
        os.unlink(tmp_name)
        raise
