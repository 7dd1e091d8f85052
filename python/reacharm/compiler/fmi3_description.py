"""modelDescription.xml and sources/buildDescription.xml of an FMI 3.0 FMU.

FMI 3.0 has array variables: the scalars ``abar[1]`` ... ``abar[9]`` or ``J[1,1]`` ...
``J[2,3]`` of an :class:`FmuSpec` become one ``<Float64 name="abar">`` with ``<Dimension>``s
when they are consecutive, of one kind, unit and range, and fill the whole array (in any
order: the controller's inputs come column by column). Anything else stays a scalar. Value
reference 0 is the independent variable ``time``, k >= 1 the k-th :class:`Array`;
``fmu_config.h`` gets the same table (:func:`config_lines`), with which the C layer
(``fmu/src/fmi3_layer.h``) maps an array, in row-major order, onto the scalars of
``fmu/src/model_interface.h``.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from itertools import product

from .fmu_description import Dependencies, described, units_and_categories
from .fmu_spec import FmuSpec, FmuVariable

_ELEMENT = re.compile(r"(?P<der>der\()?(?P<base>[^\[\]()]+)\[(?P<index>\d+(?:,\d+)*)\](?(der)\))\Z")

_ATTRIBUTES = {
    "state": {"causality": "local", "variability": "continuous", "initial": "calculated"},
    "derivative": {"causality": "local", "variability": "continuous", "initial": "calculated"},
    "input": {"causality": "input", "variability": "continuous"},
    "output": {"causality": "output", "variability": "continuous", "initial": "calculated"},
    "parameter": {"causality": "parameter", "variability": "fixed", "initial": "exact"},
}


@dataclass(frozen=True)
class Array:
    """One FMI 3.0 variable: its scalars' positions in the spec's variables, in row-major
    order; ``dims`` empty for a scalar."""

    name: str
    positions: tuple[int, ...]
    dims: tuple[int, ...]

    @property
    def first(self) -> int:
        return self.positions[0]


def _element(name: str) -> tuple[str, tuple[int, ...]] | None:
    """("abar", (3,)) for "abar[3]", ("der(theta)", (1,)) for "der(theta[1])", else None."""
    match = _ELEMENT.match(name)
    if not match:
        return None
    base = f"der({match['base']})" if match["der"] else match["base"]
    return base, tuple(int(i) for i in match["index"].split(","))


def _same_array(a: FmuVariable, b: FmuVariable) -> bool:
    return (a.kind, a.unit, a.bounds) == (b.kind, b.unit, b.bounds)


def arrays(spec: FmuSpec) -> list[Array]:
    """The FMI 3.0 variables of ``spec``, in the order of its scalars."""
    result: list[Array] = []
    variables = spec.variables
    k = 0
    while k < len(variables):
        element = _element(variables[k].name)
        end = k + 1
        if element is not None:
            while end < len(variables):
                nxt = _element(variables[end].name)
                if nxt is None or nxt[0] != element[0] or not _same_array(variables[k], variables[end]):
                    break
                end += 1
            indices = {_element(v.name)[1]: p for p, v in enumerate(variables[k:end], start=k)}
            dims = tuple(max(i[d] for i in indices) for d in range(len(element[1])))
            grid = [tuple(i + 1 for i in idx) for idx in product(*(range(n) for n in dims))]
            if sorted(indices) == grid:
                result.append(Array(element[0], tuple(indices[i] for i in grid), dims))
                k = end
                continue
            end = k + 1
        result.append(Array(variables[k].name, (k,), ()))
        k = end
    return result


def _value_references(groups: list[Array]) -> dict[int, int]:
    """Value reference (1-based, 0 is time) of the array holding each scalar position."""
    return {p: vr for vr, g in enumerate(groups, start=1) for p in g.positions}


def config_lines(spec: FmuSpec) -> str:
    """The array table for fmu_config.h: value reference k is entry k - 1, its scalars entries
    offset, offset + 1, ... of FMU3_SCALARS."""
    groups = arrays(spec)
    offsets = [0]
    for g in groups:
        offsets.append(offsets[-1] + len(g.positions))
    entries = "".join(f'{{{o}, {len(g.positions)}, "{g.name}"}}, ' for o, g in zip(offsets, groups))
    scalars = "".join(f"{p}, " for g in groups for p in g.positions)
    return ("/* FMI 3.0: the arrays of value references 1, 2, ... (offset into FMU3_SCALARS, count,\n"
            " * name) and their scalars in row-major order, each followed by a comma */\n"
            f"#define FMU3_N_VARIABLES {len(groups)}\n"
            f"#define FMU3_VARIABLES {entries}\n"
            f"#define FMU3_SCALARS {scalars}\n")


def model_description(spec: FmuSpec, token: str) -> bytes:
    """modelDescription.xml (fmiVersion 3.0) with the arrays of :func:`arrays`."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "3.0",
        "modelName": spec.model_identifier,
        "instantiationToken": token,
        "description": spec.description,
        "generationTool": spec.generation_tool,
    })
    common = {
        "modelIdentifier": spec.model_identifier,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true",
        "providesDirectionalDerivatives": "true",
        "providesAdjointDerivatives": "true",
        "providesPerElementDependencies": "false",
    }
    ET.SubElement(root, "ModelExchange", {**common, "needsCompletedIntegratorStep": "false"})
    ET.SubElement(root, "CoSimulation", {
        **common,
        "canHandleVariableCommunicationStepSize": "true",
        "maxOutputDerivativeOrder": "1",  # dy/dt from the Jacobian (fmu/src/layer_step.c)
        "providesIntermediateUpdate": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false",
        "hasEventMode": "false",
    })
    units_and_categories(root, spec)

    groups = arrays(spec)
    vr_of = _value_references(groups)
    variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(variables, "Float64", {"name": "time", "valueReference": "0",
                                         "causality": "independent", "variability": "continuous",
                                         "description": "Simulation time"})
    for vr, group in enumerate(groups, start=1):
        _variable(variables, spec, group, vr, vr_of)
    _model_structure(root, spec, groups, vr_of)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _variable(parent: ET.Element, spec: FmuSpec, group: Array, vr: int, vr_of: dict[int, int]) -> None:
    scalars = [spec.variables[p] for p in group.positions]
    first = scalars[0]
    attributes = {"name": group.name, "valueReference": str(vr)}
    computed = [name for v in scalars for name in v.computed_from]
    text = first.description
    if any(v.description != text for v in scalars):
        # element-wise texts ("Time derivative of theta[1]") name the array instead
        element = re.sub(r"\Ader\((.*)\)\Z", r"\1", first.name)
        text = text.replace(element, re.sub(r"\[[\d,]+\]\Z", "", element))
    description = described(FmuVariable(first.name, first.kind, first.index, text,
                                        computed_from=tuple(dict.fromkeys(computed))))
    if description:
        attributes["description"] = description
    attributes.update(_ATTRIBUTES[first.kind])
    if first.kind == "derivative":
        attributes["derivative"] = str(vr_of[first.index])  # states are positions 0..nx-1
    if first.unit:
        attributes["unit"] = first.unit
    lo, hi = first.bounds
    if lo is not None:
        attributes["min"] = repr(float(lo))
    if hi is not None:
        attributes["max"] = repr(float(hi))
    if first.start is not None:
        attributes["start"] = " ".join(repr(float(v.start)) for v in scalars)
    element = ET.SubElement(parent, "Float64", attributes)
    for n in group.dims:
        ET.SubElement(element, "Dimension", {"start": str(n)})


def _model_structure(root: ET.Element, spec: FmuSpec, groups: list[Array], vr_of: dict[int, int]) -> None:
    """Outputs, continuous-state derivatives and initial unknowns (FMI 3.0, 2.4.8), each array
    depending on the union of its elements' dependencies (:class:`~.fmu_description.Dependencies`)."""
    deps = Dependencies(spec)
    nx, nu = spec.nx, spec.nu
    structure = ET.SubElement(root, "ModelStructure")

    def row(position: int) -> int:  # row of jacobian_sparsity of a derivative or output
        return position - nx if position < 2 * nx else position - nx - nu

    def union(group: Array, rule) -> list[int]:
        return sorted({vr_of[p] for q in group.positions for p in rule(q)})

    kinds = {g: spec.variables[g.first].kind for g in groups}
    for kind, tag in (("output", "Output"), ("derivative", "ContinuousStateDerivative")):
        for g in groups:
            if kinds[g] == kind:
                _unknown(structure, tag, vr_of[g.first], union(g, lambda q: deps.runtime(row(q))))
    for g in groups:  # increasing value reference: states, derivatives, outputs
        if kinds[g] == "state":
            _unknown(structure, "InitialUnknown", vr_of[g.first], union(g, lambda q: deps.parameters))
        elif kinds[g] in ("derivative", "output"):
            _unknown(structure, "InitialUnknown", vr_of[g.first], union(g, lambda q: deps.initial(row(q))))


def _unknown(parent: ET.Element, tag: str, vr: int, dependencies: list[int]) -> None:
    # Only structural sparsity is known: "dependent" is the kind that is always right.
    ET.SubElement(parent, tag, {
        "valueReference": str(vr),
        "dependencies": " ".join(map(str, dependencies)),
        "dependenciesKind": " ".join(["dependent"] * len(dependencies)),
    })


def build_description(model_identifier: str, c_files: list[str]) -> bytes:
    """sources/buildDescription.xml: every C file of sources/, C99, linked with libm."""
    root = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ET.SubElement(root, "BuildConfiguration", {"modelIdentifier": model_identifier})
    files = ET.SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for name in c_files:
        ET.SubElement(files, "SourceFile", {"name": name})
    ET.SubElement(configuration, "Library", {"name": "m"})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
