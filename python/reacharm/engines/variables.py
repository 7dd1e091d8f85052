"""FMI 2.0 and FMI 3.0 variables addressed alike, by the FMI 2.0 scalar names reacharm uses.

An FMI 2.0 FMU has one ``<ScalarVariable>`` per element (``x[1]``, ``J[1,2]``,
``der(theta[1])``), each with its own value reference. An FMI 3.0 FMU has array variables
(``x`` with a ``<Dimension>`` of 2, ``J`` 2x3, ``der(theta)`` 3), one value reference for the
whole array, its elements in row-major order; fmi3GetFloat64/fmi3SetFloat64 always move
every element of each value reference passed. :class:`Variables` maps each element onto
``(value reference, index)`` and plans the reads and writes:

- :meth:`Variables.read_plan`: the value references to pass and, for each requested scalar,
  its position in the values that come back (an element of an array costs the whole array);
- :meth:`Variables.layout`: the same for the rows a run logs, as
  :func:`reacharm.engines.result.layout` gives them for FMI 2.0 (an FMI 3.0 row may hold more
  values than the requested scalars: those of the whole arrays read).

Every part of reacharm above the engines keeps speaking FMI 2.0 scalar names (scenario
overrides such as ``L[3]``, outputs such as ``lm[4]``, state names ``theta[1]``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from .result import scalar_names

__all__ = ["Scalar", "Variables", "fmi_version", "element_names"]

_DER = re.compile(r"^der\((.*)\)$")


def fmi_version(md) -> int:
    """2 or 3: the major FMI version of a model description (1.0 counts as 2: refused elsewhere)."""
    return 3 if str(md.fmiVersion).startswith("3") else 2


def element_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """FMI 2.0 scalar names of the elements of an FMI 3.0 array variable, row-major:
    ``x`` (2,) -> ``x[1]``, ``x[2]``; ``der(theta)`` (3,) -> ``der(theta[1])``, ...; a scalar: itself."""
    m = _DER.match(name)
    if m is None:
        return scalar_names(name, shape)
    return [f"der({n})" for n in scalar_names(m.group(1), shape)]


@dataclass(frozen=True)
class Scalar:
    """One scalar (an FMI 2.0 variable, or one element of an FMI 3.0 array)."""

    name: str  # FMI 2.0 name: "x[1]", "J[1,2]", "k", "der(theta[1])"
    vr: int  # value reference (of the whole array in FMI 3.0)
    index: int  # row-major position in its variable (0 for a scalar and in FMI 2.0)
    size: int  # number of elements of its variable (1 for a scalar and in FMI 2.0)
    variable: object  # fmpy's ModelVariable
    start: float | None  # this element's start value

    @property
    def causality(self) -> str:
        return self.variable.causality

    @property
    def variability(self) -> str:
        return self.variable.variability

    @property
    def real(self) -> bool:
        """Whether it is a floating-point variable (Real in FMI 2.0, Float64 or Float32 in FMI 3.0)."""
        return self.variable.type in ("Real", "Float64", "Float32")

    @property
    def unit(self) -> str:
        v = self.variable
        return v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None) or ""

    @property
    def min(self):
        return self.variable.min

    @property
    def max(self):
        return self.variable.max

    @property
    def bounds(self) -> tuple[float | None, float | None]:
        v = self.variable
        return (None if v.min is None else float(v.min), None if v.max is None else float(v.max))


def _starts(v, size: int) -> list[float | None]:
    if v.start is None:
        return [None] * size
    values = [float(s) for s in str(v.start).split()] if isinstance(v.start, str) else [float(v.start)]
    if len(values) == 1 and size > 1:
        values = values * size  # FMI 3.0: one start value for every element
    return values if len(values) == size else [None] * size


class Variables:
    """The scalars of a model description by FMI 2.0 name, and how to read and write them."""

    def __init__(self, md):
        self.fmi = fmi_version(md)
        self.scalars: dict[str, Scalar] = {}
        self.arrays: dict[str, tuple[int, tuple[int, ...]]] = {}  # FMI 3.0: variable name -> (vr, shape)
        self.by_vr: dict[int, object] = {}
        for v in md.modelVariables:
            if self.fmi == 3 and v.causality == "independent":
                continue  # time: value reference 0, never an element of anything
            shape = tuple(int(d.start) for d in getattr(v, "dimensions", None) or ()) if self.fmi == 3 else ()
            size = math.prod(shape) if shape else 1
            starts = _starts(v, size)
            names = element_names(v.name, shape) if shape else [v.name]
            for k, n in enumerate(names):
                self.scalars[n] = Scalar(n, v.valueReference, k, size, v, starts[k])
            self.by_vr[v.valueReference] = v
            if self.fmi == 3:
                self.arrays[v.name] = (v.valueReference, shape)

    def __contains__(self, name: str) -> bool:
        return name in self.scalars

    def __getitem__(self, name: str) -> Scalar:
        return self.scalars[name]

    def size_of(self, vr: int) -> int:
        """Number of values one value reference moves."""
        v = self.by_vr[vr]
        if self.fmi == 2:
            return 1
        return math.prod(int(d.start) for d in v.dimensions) if v.dimensions else 1

    def read_plan(self, names) -> tuple[list[int], int, list[int]]:
        """``(value references, number of values, positions)``: passing the value references
        returns that many values, and the scalar ``names[i]`` is at ``positions[i]`` among them.
        FMI 2.0: one value reference per name. FMI 3.0: each array once, wholly, in the order of
        first use. KeyError for an unknown name."""
        if self.fmi == 2:
            vrs = [self.scalars[n].vr for n in names]
            return vrs, len(vrs), list(range(len(vrs)))
        vrs: list[int] = []
        offsets: dict[int, int] = {}
        total = 0
        positions = []
        for n in names:
            s = self.scalars[n]
            if s.vr not in offsets:
                offsets[s.vr] = total
                vrs.append(s.vr)
                total += s.size
            positions.append(offsets[s.vr] + s.index)
        return vrs, total, positions

    def layout(self, logged) -> tuple[list[int], dict[str, tuple[slice, tuple[int, ...]]], int]:
        """For the rows of a log of ``logged`` ((name, shape), ...: an array by its FMI 2.0 base name
        and shape, a scalar element such as ``lm[3]`` with shape ()): the value references to read
        per row, each logged variable's slice of the row and the row length. FMI 2.0: exactly
        :func:`reacharm.engines.result.layout`. FMI 3.0: whole arrays, each once; a logged variable's
        elements are contiguous in its array, so each has a slice."""
        names = [n for name, shape in logged for n in scalar_names(name, shape)]
        vrs, total, positions = self.read_plan(names)
        slices, k = {}, 0
        for name, shape in logged:
            size = int(np.prod(shape, dtype=int))
            first = positions[k]
            if positions[k:k + size] != list(range(first, first + size)):
                raise ValueError(f"the elements of {name} are not contiguous in the FMU's variables")
            slices[name] = (slice(first, first + size), tuple(shape))
            k += size
        return vrs, slices, total
