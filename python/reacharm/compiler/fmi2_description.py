"""modelDescription.xml of an FMI 2.0 FMU: one ScalarVariable per scalar of the
:class:`FmuSpec`, value reference = position (the layout of ``fmu/src/model_interface.h``)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from .fmu_description import Dependencies, described, units_and_categories
from .fmu_spec import FmuSpec, FmuVariable


def model_description(spec: FmuSpec, guid: str, c_files: list[str]) -> bytes:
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
        # first-order hold of inputs (fmi2_cs.c) and dy/dt from the Jacobian (layer_step.c)
        "canInterpolateInputs": "true",
        "maxOutputDerivativeOrder": "1",
        "canRunAsynchronuously": "false",
    })
    for interface in (me, cs):
        files = ET.SubElement(interface, "SourceFiles")
        for name in c_files:
            ET.SubElement(files, "File", {"name": name})

    units_and_categories(root, spec)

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
    description = described(v)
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
    """Outputs, Derivatives and InitialUnknowns with their dependencies (FMI 2.0, 2.2.8; see
    :class:`~.fmu_description.Dependencies`), as 1-based ScalarVariable indices."""
    nx, ny = spec.nx, spec.ny
    deps = Dependencies(spec)

    def one_based(positions: list[int]) -> list[int]:
        return [k + 1 for k in positions]

    output_idx = list(range(2 * nx + spec.nu + 1, 2 * nx + spec.nu + ny + 1))
    structure = ET.SubElement(root, "ModelStructure")
    if ny:
        outputs = ET.SubElement(structure, "Outputs")
        for j, index in enumerate(output_idx):
            _unknown(outputs, index, one_based(deps.runtime(nx + j)))
    if nx:
        derivatives = ET.SubElement(structure, "Derivatives")
        for i in range(nx):
            _unknown(derivatives, nx + i + 1, one_based(deps.runtime(i)))
    if nx or ny:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for i in range(nx):  # increasing index: states, derivatives, outputs
            _unknown(initial, i + 1, one_based(deps.parameters))
        for i in range(nx):
            _unknown(initial, nx + i + 1, one_based(deps.initial(i)))
        for j, index in enumerate(output_idx):
            _unknown(initial, index, one_based(deps.initial(nx + j)))


def _unknown(parent: ET.Element, index: int, dependencies: list[int]) -> None:
    # Only structural sparsity is known: "dependent" is the kind that is always right.
    ET.SubElement(parent, "Unknown", {
        "index": str(index),
        "dependencies": " ".join(map(str, dependencies)),
        "dependenciesKind": " ".join(["dependent"] * len(dependencies)),
    })
