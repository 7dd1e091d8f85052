"""Engines: what simulates one reach and returns its samples in memory.

Two implementations of one declared interface, :class:`Engine`:

    python   :class:`.cosim.CosimEngine`      the plant FMU in Co-Simulation under the Python
                                               controller block (the reference)
    fmu      :class:`.fmu_loop.FmuLoopEngine` the closed-loop FMU: arm and Modelica controller

plus point evaluation of an FMU (:class:`.modelexchange.ModelExchange`), the arm's
description for validation (:class:`.model.ArmModel`) and the errors
(:class:`FmuError`, :class:`SimulationError`). :class:`EngineSpec` names an engine and its
FMU files: it is what a worker process receives and opens. Both engines run FMI 2.0 and
FMI 3.0 FMUs (the version is the file's own); ``fmi=3`` chooses the FMI 3.0 FMUs built by
``reacharm build-fmu --fmi 3`` as the defaults.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from .errors import FmuError, SimulationError
from .model import ArmModel, arm_reach
from .result import RunResult, step_count

__all__ = ["Engine", "EngineSpec", "ENGINES", "FMI_VERSIONS", "fmu_fmi_version", "open_engine", "ArmModel", "arm_reach", "RunResult",
           "FmuError", "SimulationError", "step_count"]

ENGINES = ("python", "fmu")


class Engine(Protocol):
    """One instantiated engine: runs reaches one after the other, reset in between."""

    kind: str  # "python" or "fmu"
    path: Path  # the engine's FMU
    parameter_defaults: dict[str, float]  # the arm's Real parameters and their defaults

    def check_parameters(self, parameters) -> None:
        """KeyError for an unknown arm parameter, ValueError for one this engine cannot set."""

    def start_point(self, parameters=None) -> np.ndarray:
        """End point at t = 0 (m) for these overrides."""

    def run(self, target, controller, *, t_end: float = 5.0, dt: float = 1e-3, parameters=None,
            tolerance: float = 1e-6, run_id: str = "run", outputs=(), hold: str = "linear",
            step: float | None = None) -> RunResult:
        """One reach from rest, logged every ``dt``; :class:`SimulationError` when it diverges.

        ``hold``/``step``: how a sampled controller's output is held between its evaluations
        (the python engine; the fmu engine's controller is continuous, and it raises ValueError
        unless they keep their defaults)."""

    def close(self) -> None:
        """Free the FMU instance (its unpacked files stay in the shared cache of :mod:`.verify`)."""


FMI_VERSIONS = (2, 3)


def _ensure(model: str, fmu_dir: Path | None, fmi: int | None = None) -> Path:
    from ..compiler import BuildError, ensure_fmu

    try:
        return ensure_fmu(model, build_dir=fmu_dir, fmi=fmi or 2)
    except BuildError as e:
        raise FmuError(f"cannot build {'fmi3/' if fmi == 3 else ''}{model}.fmu: {e}") from None


def fmu_fmi_version(fmu: Path) -> int:
    """2 or 3: the FMI version of an FMU file, from its modelDescription.xml (FmuError if unreadable)."""
    from .session import read_description
    from .variables import fmi_version

    return fmi_version(read_description(fmu))


def _check_version(fmu: Path, fmi: int | None) -> Path:
    if fmi is not None:
        found = fmu_fmi_version(fmu)
        if found != fmi:
            raise FmuError(f"{fmu}: an FMI {found}.0 FMU, but FMI {fmi}.0 was asked for (--fmi {fmi}); "
                           f"give an FMI {fmi}.0 FMU or leave --fmi out")
    return fmu


@dataclass(frozen=True)
class EngineSpec:
    """An engine by kind and FMU files: a plain, picklable value that any worker can open."""

    kind: str
    fmu: Path  # the engine's FMU: the plant (python) or the closed loop (fmu)
    plant_fmu: Path  # the plant FMU (the same file for the python engine)
    land: bool = False  # every step lands on its sample (no dense output between the controller points)

    @classmethod
    def resolve(cls, kind: str = "python", fmu: Path | None = None, plant_fmu: Path | None = None,
                *, fmu_dir: Path | None = None, fmi: int | None = None) -> "EngineSpec":
        """The FMU files of ``kind``; the default ones (in ``fmu_dir``) are built first if missing or stale.

        ``fmi``: the FMI version of the default FMUs, 2 (None: the default) or 3 (``fmu_dir/fmi3/``);
        given 2 or 3, an FMU passed as ``fmu`` or ``plant_fmu`` must be of that version (FmuError).
        An engine runs an FMU of either version; what it is comes from the file itself.
        """
        if kind not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {kind!r}")
        if fmi is not None and fmi not in FMI_VERSIONS:
            raise ValueError(f"fmi must be one of {', '.join(map(str, FMI_VERSIONS))}, got {fmi!r}")
        given = {}
        for name, path in (("fmu", fmu), ("plant_fmu", plant_fmu)):
            given[name] = None if path is None else _check_version(Path(path), fmi)
        fmu, plant_fmu = given["fmu"], given["plant_fmu"]
        if kind == "fmu":
            return cls(kind, Path(fmu or _ensure("ClosedLoopReach", fmu_dir, fmi)),
                       Path(plant_fmu or _ensure("MusculoskeletalArm", fmu_dir, fmi)))
        fmu = Path(fmu or plant_fmu or _ensure("MusculoskeletalArm", fmu_dir, fmi))
        return cls(kind, fmu, fmu)

    @property
    def fmi(self) -> int:
        """The FMI version of the engine's FMU (2 or 3)."""
        return fmu_fmi_version(self.fmu)

    def open(self) -> Engine:
        """Extract and instantiate the engine (:class:`FmuError` if an FMU is unusable or does not
        fit its role, :func:`.roles.check_role`: before any run, not in every run)."""
        from .roles import check_role

        if self.kind == "fmu":
            from .fmu_loop import FmuLoopEngine

            check_role(self.fmu, "closed loop")
            check_role(self.plant_fmu, "plant")
            return FmuLoopEngine(self.fmu, self.plant_fmu, land=self.land)
        from .cosim import CosimEngine

        check_role(self.fmu, "plant")
        return CosimEngine(self.fmu, land=self.land)


def open_engine(kind: str = "python", fmu: Path | None = None, plant_fmu: Path | None = None, *,
                fmu_dir: Path | None = None, fmi: int | None = None, land: bool = False) -> Engine:
    """An instantiated engine of ``kind`` (``"python"`` or ``"fmu"``) on the FMUs of FMI version
    ``fmi`` (default 2; see :meth:`EngineSpec.resolve`); ``land``: every step lands on its sample
    (:attr:`EngineSpec.land`); use it as a context manager."""
    spec = EngineSpec.resolve(kind, fmu, plant_fmu, fmu_dir=fmu_dir, fmi=fmi)
    return replace(spec, land=bool(land)).open()
