"""What the FMI 2.0 and FMI 3.0 model descriptions of an :class:`FmuSpec` share: log
categories, the default experiment, unit definitions and the dependencies of the
ModelStructure (:mod:`.fmi2_description`, :mod:`.fmi3_description` write the rest).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

import numpy as np

from .fmu_spec import FmuSpec

# Must match layer_log_category_names in fmu/src/layer_calls.c.
LOG_CATEGORIES = (
    ("logStatusError", "Errors; always logged"),
    ("logStatusDiscard", "Calls answered with status Discard"),
    ("logFmiCall", "Mode changes and calls without effect"),
    ("logIntegrator", "Integrator statistics of every DoStep"),
)

# the paper's reaches: 5 s; 1 ms is the communication step the controller is designed for
DEFAULT_EXPERIMENT = {"startTime": "0", "stopTime": "5", "tolerance": "1e-6", "stepSize": "0.001"}


def units_and_categories(root: ET.Element, spec: FmuSpec) -> None:
    """<UnitDefinitions>, <LogCategories> and <DefaultExperiment>, in the order both schemas
    put them."""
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


def described(v) -> str:
    """The variable's description, with the parameters a bound parameter is computed from."""
    if not v.computed_from:
        return v.description
    sentence = f"Computed from {', '.join(v.computed_from)} unless set."
    return f"{v.description.rstrip('. ')}. {sentence}" if v.description else sentence


class Dependencies:
    """The ModelStructure's dependencies of derivative or output ``row`` (0-based among
    derivatives, then outputs), as positions in ``spec.variables`` (= FMI 2.0 value
    references).

    In Continuous-Time/Event Mode and at communication points the knowns are states and
    inputs: their dependencies come from ``jacobian_sparsity``. In Initialization Mode the
    knowns are inputs and variables with initial="exact", i.e. our parameters; the
    unknowns are the outputs, derivatives and states (all initial="calculated"). States
    start from x0 = model_init(p), whose sparsity is not part of the spec, so a state is
    taken to depend on every parameter, and so is anything that depends on a state.
    """

    def __init__(self, spec: FmuSpec) -> None:
        nx, nu, ny, np_ = spec.nx, spec.nu, spec.ny, spec.np
        self.nx = nx
        self.jac = np.asarray(spec.jacobian_sparsity, dtype=bool)
        self.par = np.asarray(spec.parameter_sparsity, dtype=bool)
        self.states = list(range(nx))
        self.inputs = list(range(2 * nx, 2 * nx + nu))
        self.parameters = list(range(2 * nx + nu + ny, 2 * nx + nu + ny + np_))
        self.knowns = self.states + self.inputs  # columns of jacobian_sparsity

    def runtime(self, row: int) -> list[int]:
        return [self.knowns[k] for k in np.flatnonzero(self.jac[row])]

    def initial(self, row: int) -> list[int]:
        inputs = [self.inputs[k] for k in np.flatnonzero(self.jac[row, self.nx:])]
        if self.jac[row, :self.nx].any():
            return inputs + self.parameters
        return inputs + [self.parameters[k] for k in np.flatnonzero(self.par[row])]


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


