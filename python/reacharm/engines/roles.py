"""Is an FMU fit for the role it is given? Checked from modelDescription.xml before any run.

Each role lists the FMI kind it needs and the variables it sets or reads, with the
causality and variability that setting or reading them takes: the plant (the arm under
the Python controller, ``--fmu`` of ``--engine python`` and ``--plant-fmu``), the closed
loop (``--fmu`` of ``--engine fmu``) and the controller of the SSP export. The variable
lists are the engines' own (:mod:`.cosim`, :mod:`.fmu_loop`), so a role and the engine that
uses it cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..arm import N_MUSCLES
from . import cosim, fmu_loop
from .errors import FmuError
from .result import layout, scalar_names
from .session import read_description
from .variables import Variables

__all__ = ["Role", "ROLES", "check_role", "ready_for"]

_READ = ("output", "local")  # what an engine may read with fmi2GetReal / fmi3GetFloat64
_SETTABLE = ("fixed", "tunable")  # a parameter set before initialisation


@dataclass(frozen=True)
class Role:
    """What an FMU must offer to be used as ``name``."""

    name: str
    hint: str  # which shipped FMU plays it
    interfaces: tuple[str, ...]  # "coSimulation", "modelExchange"
    inputs: tuple[str, ...] = ()  # causality input, variability continuous
    parameters: tuple[str, ...] = ()  # causality parameter, variability fixed or tunable
    outputs: tuple[str, ...] = ()  # causality output or local


def _names(pairs) -> tuple[str, ...]:
    return tuple(layout(tuple(pairs))[0])


ROLES: dict[str, Role] = {
    "plant": Role("plant", "MusculoskeletalArm.fmu", ("coSimulation", "modelExchange"),
                  inputs=cosim.INPUTS, parameters=tuple(f"L[{i}]" for i in (1, 2, 3)),
                  outputs=_names(cosim.LOGGED)),
    "closed loop": Role("closed loop", "ClosedLoopReach.fmu", ("coSimulation",),
                        parameters=_names(fmu_loop.CONTROLLER_PARAMETERS), outputs=_names(fmu_loop.LOGGED)),
    "controller": Role("controller", "TaskSpaceController.fmu", ("coSimulation",),
                       inputs=_names((name, shape) for name, shape in cosim.LOGGED if name in ("x", "v", "J", "W", "p")),
                       parameters=_names(fmu_loop.CONTROLLER_PARAMETERS),
                       outputs=tuple(scalar_names("abar", (N_MUSCLES,)))),
}


def _problems(md, role: Role) -> list[str]:
    found = []
    if md.fmiVersion not in ("2.0", "3.0"):
        found.append(f"it is an FMI {md.fmiVersion} FMU, expected FMI 2.0 or 3.0")
        return found
    for interface in role.interfaces:
        if getattr(md, interface) is None:
            found.append(f"it has no {interface[0].upper()}{interface[1:]} interface")
    variables = Variables(md).scalars  # FMI 2.0 scalar names, the elements of FMI 3.0 arrays too
    wanted = [(n, ("input",), ("continuous",)) for n in role.inputs]
    wanted += [(n, ("parameter",), _SETTABLE) for n in role.parameters]
    wanted += [(n, _READ, None) for n in role.outputs]
    for name, causalities, variabilities in wanted:
        v = variables.get(name)
        if v is None:
            found.append(f"it has no variable {name}")
        elif not v.real:
            found.append(f"{name} is of type {v.variable.type}, expected {'Float64' if md.fmiVersion == '3.0' else 'Real'}")
        elif v.causality not in causalities:
            found.append(f"{name} has causality {v.causality!r}, expected {' or '.join(map(repr, causalities))}")
        elif variabilities and v.variability not in variabilities:
            found.append(f"{name} has variability {v.variability!r}, expected {' or '.join(map(repr, variabilities))}")
    return found


def check_role(fmu: str | Path, role: str, option: str | None = None) -> None:
    """:class:`FmuError` naming the FMU (and ``option``, the command-line option that gave it),
    the role and the first variables that do not fit, when the FMU cannot play ``role``."""
    r = ROLES[role]
    fmu = Path(fmu)
    found = _problems(read_description(fmu), r)
    if found:
        shown = "; ".join(found[:3]) + (f" (and {len(found) - 3} more)" if len(found) > 3 else "")
        given = f"{option} " if option else ""
        raise FmuError(f"{given}{fmu}: cannot be used as the {r.name} FMU (as {r.hint} is): {shown}")


def ready_for(fmu: str | Path, role: str, option: str | None = None) -> Path:
    """Check the FMU against ``role`` and its binary (:func:`~reacharm.engines.verify.load_ready`:
    build stamp, unpacked once, loaded in a child process) before any run; returns its path."""
    from .verify import load_ready

    check_role(fmu, role, option)
    load_ready(Path(fmu), read_description(fmu))
    return Path(fmu)
