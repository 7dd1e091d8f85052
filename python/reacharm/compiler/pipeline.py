"""Modelica source -> FMI 2.0 or 3.0 FMU, rebuilt only when an input changed (``reacharm build-fmu``).

Pipeline: pymoca flattens the Modelica package, :mod:`.modelica_compile` makes a causal ODE
and C code, :mod:`.fmu_package` compiles it with the generic FMI layer and zips
``<fmu dir>/<Model>.fmu`` (FMI 2.0) or ``<fmu dir>/fmi3/<Model>.fmu`` (FMI 3.0, from the same
generated model code). The sources and the default FMU directory come from
:mod:`reacharm.resources` (a source checkout: ``modelica/``, ``fmu/src``, ``fmu/build``; an
installed wheel: packaged data and the user cache). A stamp file next to the FMU holds the
hash of every input (Modelica files, FMI layer, generator code, tool versions) and the
SHA-256 of the FMU file built from them; when both match, the build is skipped, and an FMU
that no longer matches its stamp (damaged, replaced) is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import resources

__all__ = ["BuildError", "ModelConfig", "MODELS", "fmu_path", "ensure_fmu", "recorded_fmu_hash", "file_hash"]


class BuildError(Exception):
    """The FMU cannot be built; the message says which input and why."""


@dataclass(frozen=True)
class ModelConfig:
    """A Modelica model exported as an FMU."""

    modelica_name: str
    description: str
    # flattened Modelica names of states -> FMI names (the skeleton's states are the arm's)
    state_rename: dict[str, str] = field(default_factory=dict)


MODELS: dict[str, ModelConfig] = {
    "MusculoskeletalArm": ModelConfig(
        modelica_name="ReachingArm.MusculoskeletalArm",
        description="Planar 3-link arm with 6 mono- and 3 bi-articular Hill-Mashima muscles "
        "(inputs abar in N; outputs end point, Jacobians W and J, muscle states)",
        state_rename={"arm.theta": "theta", "arm.omega": "omega"},
    ),
    "ClosedLoopReach": ModelConfig(
        modelica_name="ReachingArm.Examples.ClosedLoopReach",
        description="Reaching experiment: the musculo-skeletal arm under the task-space controller "
        "of Eq. (14) and Eq. (43) (parameters xd, k, ke, zeta, theta0, l0, c0; no inputs)",
    ),
    "TaskSpaceController": ModelConfig(
        modelica_name="ReachingArm.Controllers.TaskSpaceController",
        description="Task-space controller of Eq. (14) and Eq. (43) without states: inputs the plant's "
        "outputs x, v, J, W, p; outputs the muscle inputs abar (N); parameters xd, k, ke, zeta",
    ),
}


def fmu_path(model: str = "MusculoskeletalArm", build_dir: Path | None = None, fmi: int = 2) -> Path:
    """Where ``ensure_fmu(model, fmi=fmi)`` puts the FMU (default directory:
    :func:`reacharm.resources.default_fmu_dir`; FMI 3.0 FMUs in its subdirectory ``fmi3``)."""
    root = Path(build_dir or resources.default_fmu_dir())
    return (root / "fmi3" if fmi == 3 else root) / f"{model}.fmu"


def _fingerprint(model: str, config: ModelConfig, modelica_dir: Path, cc: str | None) -> str:
    import casadi
    import pymoca

    h = hashlib.sha256()
    h.update(json.dumps([model, config.modelica_name, config.description, sorted(config.state_rename.items()),
                         casadi.__version__, pymoca.__version__, cc or ""]).encode())
    here = Path(__file__).resolve().parent
    src, include = resources.fmi_src_dir(), resources.fmi_include_dir()
    # inputs are named relative to their root, so that a checkout and a wheel hash alike
    inputs = [(modelica_dir, p) for p in sorted(modelica_dir.rglob("*.mo")) + sorted(modelica_dir.rglob("package.order"))]
    inputs += [(src.parent, p) for p in sorted(src.glob("*"))] + [(include.parent, p) for p in sorted(include.glob("*"))]
    inputs += [(here, here / name) for name in ("fmu_package.py", "fmu_spec.py", "pipeline.py",
                                                "fmu_description.py", "fmi2_description.py", "fmi3_description.py")]
    inputs += [(here, p) for p in sorted((here / "modelica_compile").glob("*.py"))]
    for root, path in inputs:
        if path.is_file():
            h.update(path.relative_to(root).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()


def file_hash(path: Path) -> str:
    """SHA-256 of a file (hex)."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _read_stamp(stamp: Path) -> dict:
    """The stamp's ``inputs`` fingerprint and ``fmu_sha256``; {} for a missing or older stamp."""
    try:
        doc = json.loads(stamp.read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def recorded_fmu_hash(fmu: Path) -> str | None:
    """The SHA-256 the build stamp beside ``fmu`` records for it (None: no stamp of ours)."""
    value = _read_stamp(Path(fmu).with_suffix(".stamp")).get("fmu_sha256")
    return value if isinstance(value, str) else None


def _write_stamp(stamp: Path, fingerprint: str, fmu: Path) -> None:
    """Through a temporary file and a rename: a stamp is complete or the previous one."""
    tmp = stamp.with_name(f".{stamp.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(json.dumps({"inputs": fingerprint, "fmu_sha256": file_hash(fmu)}) + "\n")
        os.replace(tmp, stamp)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise BuildError(f"cannot write {stamp}: {exc.strerror}") from None


def ensure_fmu(
    model: str = "MusculoskeletalArm",
    *,
    force: bool = False,
    build_dir: Path | None = None,
    modelica_dir: Path | None = None,
    cc: str | None = None,
    log=None,
    fmi: int = 2,
) -> Path:
    """Return the path of ``<build_dir>/<model>.fmu``, building it first if it is missing or stale.

    ``build_dir`` defaults to :func:`reacharm.resources.default_fmu_dir`, ``modelica_dir`` to
    the shipped Modelica source; ``cc`` is the C compiler (default ``$CC`` or gcc); ``log``
    receives the progress lines (default: stderr); ``fmi`` the FMI version, 2 or 3 (then the
    FMU is ``<build_dir>/fmi3/<model>.fmu``, see :func:`fmu_path`).
    """
    from . import fmu_package, modelica_compile

    if model not in MODELS:
        raise BuildError(f"unknown model {model!r}; known models: {', '.join(MODELS)}")
    if fmi not in fmu_package.FMI_VERSIONS:
        raise BuildError(f"unknown FMI version {fmi!r}; known versions: "
                         f"{', '.join(map(str, fmu_package.FMI_VERSIONS))}")
    config = MODELS[model]
    # absolute: the built binary is instantiated from its unpacked folder, which a host names by a file URI
    build_dir = Path(build_dir or resources.default_fmu_dir()).absolute()
    modelica_dir = Path(modelica_dir or resources.modelica_dir())
    log = log or (lambda msg: print(msg, file=sys.stderr))
    if not modelica_dir.is_dir():
        raise BuildError(f"Modelica source directory {modelica_dir} does not exist")
    out = fmu_path(model, build_dir, fmi)
    stamp = out.with_suffix(".stamp")
    # the model code (and its GUID) is the same for both versions; the stamp tells them apart
    model_fingerprint = _fingerprint(model, config, modelica_dir, cc)
    fingerprint = model_fingerprint if fmi == 2 else hashlib.sha256(f"{model_fingerprint} fmi{fmi}".encode()).hexdigest()
    recorded = _read_stamp(stamp)
    if not force and out.is_file() and recorded.get("inputs") == fingerprint:
        if file_hash(out) == recorded.get("fmu_sha256"):
            return out
        log(f"reacharm: {_shown(out)} does not match the hash in its build stamp {stamp.name} "
            "(damaged or replaced since it was built): rebuilding it")

    t0 = time.perf_counter()
    log(f"reacharm: building {_shown(out)} from {config.modelica_name}")
    try:
        flat, tree = modelica_compile.flatten(modelica_dir, config.modelica_name)
        causal = modelica_compile.causalise(flat, tree, config.modelica_name, config.state_rename)
        gen_dir = out.parent / f"{model}.generated"
        sources, guid = modelica_compile.generate_c(causal, model, gen_dir, model_fingerprint)
        spec = modelica_compile.to_spec(causal, model, config.description, sources, guid)
        fmu_package.build_fmu(spec, out, build_dir=out.parent / f"{model}.work", cc=cc, fmi=fmi)
    except modelica_compile.ModelicaError as exc:
        raise BuildError(str(exc)) from None
    except fmu_package.FmuBuildError as exc:
        raise BuildError(str(exc)) from None
    except OSError as exc:  # an unwritable or full build directory
        raise BuildError(f"cannot build {model}.fmu in {out.parent}: {exc}") from None
    _write_stamp(stamp, fingerprint, out)
    log(
        f"reacharm: {out.name}: {causal.n_blocks} equation blocks (largest {causal.largest_block}), "
        f"{spec.nx} states, {spec.nu} inputs, {spec.ny} outputs, {spec.np} parameters, "
        f"built in {time.perf_counter() - t0:.1f} s"
    )
    return out


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when it is below it (shorter log lines)."""
    try:
        return str(path.resolve().relative_to(Path.cwd()))
    except ValueError:
        return str(path)
