"""Plain description of a model to be packaged as an FMU.

The Modelica compiler (``modelica_compile``) produces an :class:`FmuSpec`; the packager
(``fmu_package``) turns it, with the generic FMI layer in ``fmu/src``, into an ``.fmu``.
Value references follow the layout of ``fmu/src/model_interface.h``: states, derivatives,
inputs, outputs, parameters, in that order, value reference = position in ``variables``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

KINDS = ("state", "derivative", "input", "output", "parameter")


@dataclass(frozen=True)
class FmuVariable:
    """One fmi2Real scalar of the model."""

    name: str
    kind: str  # one of KINDS
    index: int  # position within its kind (0-based)
    description: str = ""
    unit: str | None = None
    start: float | None = None  # inputs and parameters; states start from model_init(p)
    # a bound parameter: the parameters its default is computed from (ModelInfo.bound_defaults)
    computed_from: tuple[str, ...] = ()
    # declared (min, max) of an input or parameter, None where unbounded (modelDescription min/max)
    bounds: tuple[float | None, float | None] = (None, None)


@dataclass
class FmuSpec:
    """Everything model specific that the FMU packager needs."""

    model_identifier: str
    description: str
    variables: list[FmuVariable]
    # (nx + ny) x (nx + nu) structural sparsity of d[xdot; y]/d[x; u]
    jacobian_sparsity: np.ndarray
    # (nx + ny) x np structural sparsity of d[xdot; y]/dp, for InitialUnknowns
    parameter_sparsity: np.ndarray
    # C sources implementing fmu/src/model_interface.h (generated), copied into sources/
    model_sources: list[Path] = field(default_factory=list)
    generation_tool: str = "reacharm"
    # the guid compiled into the model sources (ModelInfo.guid); modelDescription.xml must match
    guid: str = ""

    def of_kind(self, kind: str) -> list[FmuVariable]:
        return [v for v in self.variables if v.kind == kind]

    @property
    def nx(self) -> int:
        return len(self.of_kind("state"))

    @property
    def nu(self) -> int:
        return len(self.of_kind("input"))

    @property
    def ny(self) -> int:
        return len(self.of_kind("output"))

    @property
    def np(self) -> int:
        return len(self.of_kind("parameter"))

    @property
    def bound(self) -> list[int]:
        """Indices (among the parameters) of the bound parameters, ascending."""
        return [v.index for v in self.of_kind("parameter") if v.computed_from]

    def check(self) -> None:
        """Raise ValueError unless the variables follow the value-reference layout."""
        order = {k: i for i, k in enumerate(KINDS)}
        ranks = [order[v.kind] for v in self.variables]
        if ranks != sorted(ranks):
            raise ValueError("variables must be ordered states, derivatives, inputs, outputs, parameters")
        if self.nx != len(self.of_kind("derivative")):
            raise ValueError("every state needs exactly one derivative")
        names = [v.name for v in self.variables]
        if len(set(names)) != len(names):
            raise ValueError("duplicate variable names")
        shape = (self.nx + self.ny, self.nx + self.nu)
        if self.jacobian_sparsity.shape != shape:
            raise ValueError(f"jacobian_sparsity must have shape {shape}")
        if self.parameter_sparsity.shape != (self.nx + self.ny, self.np):
            raise ValueError("parameter_sparsity has the wrong shape")
        parameters = {v.name for v in self.of_kind("parameter")}
        for v in self.variables:
            if v.computed_from and (v.kind != "parameter" or v.name in v.computed_from
                                    or not set(v.computed_from) <= parameters):
                raise ValueError(f"{v.name}: computed_from must name other parameters, and only "
                                 f"a parameter can be computed from them")
