"""Package an :class:`~reacharm.compiler.fmu_spec.FmuSpec` as an FMI 2.0 or FMI 3.0 FMU (Model
Exchange and Co-Simulation in one binary).

The FMU consists of the generic FMI layer in ``fmu/src`` (which knows nothing about the
model: the shared ``layer_*`` files and the version's front end ``fmi2_*`` or ``fmi3_*``),
the standard FMI headers in ``fmu/include`` (both found through :mod:`reacharm.resources`)
and the model sources of the spec, which implement ``fmu/src/model_interface.h``; both
versions compile the same model code. :func:`build_fmu` writes ``modelDescription.xml``
(:mod:`.fmi2_description` or :mod:`.fmi3_description`), ``sources/fmu_config.h`` (GUID,
sizes, start values and ranges, so that the binary refuses a modelDescription.xml of another
build) and, for FMI 3.0, ``sources/buildDescription.xml``; it compiles the shipped
``sources/`` directory itself into ``binaries/<platform>/<modelIdentifier>.so`` - what is
shipped is what was built -, instantiates the binary once as a consistency check and zips
everything.

The GUID (FMI 3.0: instantiation token) is ``spec.guid`` - the one the generator compiled
into ``model_info.guid`` - or, if that is empty, a hash of the model description and of all
sources, available to the model as ``FMU_GUID``: rebuilding unchanged inputs gives the same
FMU, any change gives a new GUID.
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
import zipfile
from pathlib import Path

from fmpy import calloc, free
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave

from .. import resources
from . import fmi2_description, fmi3_description
from .fmu_spec import FmuSpec

__all__ = ["FmuBuildError", "build_fmu"]

log = logging.getLogger(__name__)


CONFIG_HEADER = "fmu_config.h"
# The generic layer, split by job (see fmu/src/layer.h), with its integrator, and the front end
# of each FMI version; every FMU compiles and ships exactly these next to its model sources.
COMMON_SOURCES = ("layer.h", "layer_calls.c", "layer_eval.c", "layer_instance.c", "layer_start.c",
                  "layer_step.c", "layer_state.c", "dopri5.h", "dopri5.c", "model_interface.h")
FRONT_END = ("layer.h", "api.c", "values.c", "me.c", "cs.c", "state.c", "jacobian.c")
LAYER_SOURCES = {fmi: COMMON_SOURCES + tuple(f"fmi{fmi}_{name}" for name in FRONT_END)
                 for fmi in (2, 3)}
# the standard headers of each version in fmu/include
HEADERS = {2: "fmi2*.h", 3: "fmi3*.h"}
# FMI 2.0 and FMI 3.0 name the 64-bit Linux platform differently
PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
FMI_VERSIONS = (2, 3)

_GUID_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "reacharm/fmu_package")
_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class FmuBuildError(RuntimeError):
    """The FMU could not be built: invalid spec, missing compiler or compilation failure."""


def build_fmu(spec: FmuSpec, out_path: str | os.PathLike[str], *, build_dir: str | os.PathLike[str],
              cc: str | None = None, fmi: int = 2) -> Path:
    """Build the FMU described by ``spec`` and write it atomically to ``out_path``.

    Args:
        spec: the model; its ``model_sources`` must implement ``fmu/src/model_interface.h``.
        out_path: the ``.fmu`` file to write (replaced only once the build has succeeded).
        build_dir: scratch directory; the unzipped FMU is staged in
            ``build_dir/<modelIdentifier>.fmu.d`` (recreated on every build).
        cc: C compiler command, possibly with arguments; default ``$CC`` or ``gcc``.
        fmi: the FMI version, 2 (``fmiVersion="2.0"``) or 3 (``"3.0"``, vectors as arrays).

    Returns:
        ``out_path`` as a :class:`~pathlib.Path`.

    Raises:
        FmuBuildError: the spec is inconsistent, the compiler is missing or compilation failed.
    """
    if fmi not in FMI_VERSIONS:
        raise FmuBuildError(f"fmi={fmi!r}: the FMI version must be one of {FMI_VERSIONS}")
    _check_spec(spec)
    compiler = _compiler_command(cc)
    platform = PLATFORMS[fmi]
    if not (sys.platform.startswith("linux") and struct.calcsize("P") == 8):
        raise FmuBuildError(f"build_fmu builds {platform} binaries only, this is {sys.platform} "
                            f"({8 * struct.calcsize('P')} bit)")
    out_path = Path(out_path)
    stage = Path(build_dir) / f"{spec.model_identifier}.fmu.d"
    if stage.exists():
        shutil.rmtree(stage)
    sources = stage / "sources"
    sources.mkdir(parents=True)

    for src in _source_files(spec, fmi):
        shutil.copyfile(src, sources / src.name)
    c_files = sorted(p.name for p in sources.glob("*.c"))

    guid = spec.guid or _guid(spec, c_files, sources, fmi)
    (sources / CONFIG_HEADER).write_text(_config_header(spec, guid, fmi), encoding="utf-8")
    (stage / "modelDescription.xml").write_bytes(_model_description(spec, guid, c_files, fmi))
    if fmi == 3:
        (sources / "buildDescription.xml").write_bytes(
            fmi3_description.build_description(spec.model_identifier, c_files))

    binary = stage / "binaries" / platform / f"{spec.model_identifier}.so"
    binary.parent.mkdir(parents=True)
    _compile(compiler, sources, c_files, binary)
    _check_binary(stage, spec.model_identifier, guid, fmi)

    _zip_atomically(stage, out_path)
    return out_path


def _model_description(spec: FmuSpec, guid: str, c_files: list[str], fmi: int) -> bytes:
    if fmi == 3:
        return fmi3_description.model_description(spec, guid)
    return fmi2_description.model_description(spec, guid, c_files)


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


def _source_files(spec: FmuSpec, fmi: int) -> list[Path]:
    """Layer sources, standard headers and model sources; names must be unique in sources/."""
    try:
        src, include = resources.fmi_src_dir(), resources.fmi_include_dir()
    except FileNotFoundError as exc:
        raise FmuBuildError(str(exc)) from None
    layer = [src / name for name in LAYER_SOURCES[fmi]]
    missing = [p.name for p in layer if not p.is_file()]
    if missing:
        raise FmuBuildError(f"FMI layer sources {', '.join(missing)} not found in {src}; "
                            f"reinstall reacharm")
    files = layer + sorted(include.glob(HEADERS[fmi]))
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

def _guid(spec: FmuSpec, c_files: list[str], sources: Path, fmi: int) -> str:
    """Name-based UUID of the model description and all shipped sources."""
    digest = hashlib.sha256(_model_description(spec, "", c_files, fmi))
    for p in sorted(sources.iterdir()):
        digest.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest.hexdigest())) + "}"


def _config_header(spec: FmuSpec, guid: str, fmi: int) -> str:
    arrays = fmi3_description.config_lines(spec) if fmi == 3 else ""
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
        f"{arrays}"
        "#endif\n"
    )


def _c_list(spec: FmuSpec, kind: str) -> str:
    # repr() round-trips: C parses the very double that modelDescription.xml declares.
    return "".join(f"{float(v.start)!r}, " for v in spec.of_kind(kind))


def _c_limits(spec: FmuSpec, side: int) -> str:
    infinite = "-INFINITY, " if side == 0 else "INFINITY, "
    limits = [v.bounds[side] for kind in ("input", "parameter") for v in spec.of_kind(kind)]
    return "".join(infinite if x is None else f"{float(x)!r}, " for x in limits)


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


def _check_binary(stage: Path, model_identifier: str, guid: str, fmi: int) -> None:
    """Instantiate the fresh binary once, so that a model disagreeing with its FmuSpec (GUID,
    sizes, start values; see layer_instantiate in fmu/src/layer_instance.c) fails the build,
    not a simulation."""
    messages: list[str] = []
    if fmi == 3:
        def log_message(env: object, status: int, category: bytes, message: bytes) -> None:
            messages.append(message.decode(errors="replace"))

        binary3 = FMU3Slave(guid=guid, unzipDirectory=str(stage), modelIdentifier=model_identifier,
                            instanceName="build_fmu_check")
        try:
            binary3.instantiate(logMessage=log_message)
        except Exception as e:
            binary3.freeLibrary()
            raise FmuBuildError(f"the built {model_identifier}.so refuses to instantiate: "
                                f"{'; '.join(messages) or e}") from e
        binary3.freeInstance()  # also unloads the library
        return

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
