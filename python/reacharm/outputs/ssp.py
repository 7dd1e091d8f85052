"""One run of a scenario as an SSP system: the plant FMU, the controller FMU and their wiring.

The FMI 2.0 FMUs give an SSP 1.0 system of scalar connectors; the FMI 3.0 FMUs (``fmi=3``,
``reacharm export-ssp --fmi 3``) an SSP 2.0 system of array connectors (SSP 2.0 supports FMI
3.0: ``ssc:Float64`` connectors with ``ssc:Dimension`` elements, connections of whole arrays,
array parameters in the ``.ssv`` as space-separated values in row-major order, as in FMI), in
the same namespaces; everything below holds for both, with ``x`` for ``x[1]``, ``x[2]``.

:func:`export` writes a self-contained ``.ssp`` archive::

    SystemStructure.ssd                 system "loop": the two components, every connection
    resources/TaskSpaceController.fmu   the controller (Eq. 14/43), configured for the run
    resources/MusculoskeletalArm.fmu    the arm, configured for the run
    resources/<run id>.ssv              the run's target, gains and plant overrides

The controller's inputs carry the names of the plant's outputs (``x[1]``, ``J[1,2]``,
``W[3,9]``, ``p[4]``), so every connection joins two equal names. The run's values reach the
FMUs twice, and either way alone gives the same reach:

- as a parameter set bound on the system (SSP 1.0, SSD ParameterBindings: the hierarchical names
  ``controller.k``, ``plant.theta0[1]``), for tools that apply parameter bindings
  (``fmpy.ssp.simulate_ssp(..., parameter_set=...)``);
- as the start values in the modelDescription.xml of the FMU copies, for tools that ignore
  bindings (fmpy without ``parameter_set``, fmucontainer). The FMI layer takes its start
  values from that description (``fmu/src/layer_start.c``), so the copies keep the GUID and the
  binary of the built FMUs; a bound parameter (``l0`` from ``theta0``) is written as its binding
  gives it and keeps following it.

The copies' default experiment is the run's (stop time ``t_end``, step ``dt``, tolerance):
SSP 1.0 has no step size, and fmucontainer takes it from there. The controller comes first
in the system: a master that steps the components one after the other in that order hands
it the plant outputs of the same communication point, as the python engine does.
"""

from __future__ import annotations

import io
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .._version import __version__
from ..compiler import ensure_fmu
from ..arm import N_MUSCLES
from ..engines.errors import FmuError
from ..engines.modelexchange import ModelExchange
from ..engines.session import read_description
from ..engines.variables import Variables, fmi_version
from ..experiments.scenario import RunSpec, Scenario, ScenarioError
from .atomic import replace_file

__all__ = ["export", "run_of", "PLANT", "CONTROLLER", "SYSTEM"]

SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC_NS = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
for _prefix, _uri in (("ssd", SSD_NS), ("ssc", SSC_NS), ("ssv", SSV_NS)):
    ET.register_namespace(_prefix, _uri)

SYSTEM, PLANT, CONTROLLER = "loop", "plant", "controller"
_MODELS = {PLANT: "MusculoskeletalArm", CONTROLLER: "TaskSpaceController"}
# what the system shows of the reach besides the loop itself (plant outputs, controller outputs)
_SHOWN = {PLANT: ("x", "v", "F"), CONTROLLER: ("abar",)}
_FIXED_TIME = (1980, 1, 1, 0, 0, 0)  # zip timestamps: the same run gives the same archive


def _ssd(tag: str) -> str:
    return f"{{{SSD_NS}}}{tag}"


def _ssc(tag: str) -> str:
    return f"{{{SSC_NS}}}{tag}"


def _ssv(tag: str) -> str:
    return f"{{{SSV_NS}}}{tag}"


def run_of(scenario: Scenario, run_id: str) -> RunSpec:
    """The run ``run_id`` of ``scenario``; a ScenarioError listing the run ids if there is none."""
    for spec in scenario.runs:
        if spec.run_id == run_id:
            return spec
    raise ScenarioError(scenario.path, "run", f"one of the run ids of {scenario.name} "
                        f"({', '.join(s.run_id for s in scenario.runs)})", run_id)


def controller_parameters(spec: RunSpec) -> dict[str, float]:
    """The controller FMU's parameters for the run: target, k, ke (9 values), zeta."""
    ke = np.broadcast_to(np.asarray(spec.ke, dtype=float), (N_MUSCLES,))
    values = {"xd[1]": float(spec.target[0]), "xd[2]": float(spec.target[1]), "k": float(spec.k)}
    values.update({f"ke[{i + 1}]": float(v) for i, v in enumerate(ke)})
    values["zeta"] = float(spec.zeta)
    return values


def export(scenario: Scenario, run_id: str, path, *, plant_fmu: Path | None = None,
           controller_fmu: Path | None = None, fmu_dir: Path | None = None, fmi: int | None = None) -> Path:
    """Write run ``run_id`` of ``scenario`` as the SSP archive ``path``; returns its path.

    ``plant_fmu`` and ``controller_fmu`` default to ``MusculoskeletalArm.fmu`` and
    ``TaskSpaceController.fmu`` of FMI version ``fmi`` (2, the default, or 3: ``fmu_dir/fmi3/``)
    in ``fmu_dir`` (built first if missing or stale). Two FMI 2.0 FMUs give SSP 1.0, two FMI 3.0
    FMUs SSP 2.0. Raises ScenarioError for an unknown run id, FmuError for an unusable or wrong FMU
    (or FMUs of two versions, or not of version ``fmi``), OSError when ``path`` cannot be written
    (an existing archive is then left as it was).
    """
    spec = run_of(scenario, run_id)
    fmus = {PLANT: Path(plant_fmu) if plant_fmu else ensure_fmu(_MODELS[PLANT], build_dir=fmu_dir, fmi=fmi or 2),
            CONTROLLER: Path(controller_fmu) if controller_fmu
            else ensure_fmu(_MODELS[CONTROLLER], build_dir=fmu_dir, fmi=fmi or 2)}
    descriptions = {name: read_description(fmu) for name, fmu in fmus.items()}
    versions = {name: fmi_version(md) for name, md in descriptions.items()}
    for name, version in versions.items():
        if fmi is not None and version != fmi:
            raise FmuError(f"{fmus[name]}: an FMI {version}.0 FMU, but FMI {fmi}.0 was asked for (--fmi {fmi})")
    if versions[PLANT] != versions[CONTROLLER]:
        raise FmuError(f"{fmus[PLANT]} is an FMI {versions[PLANT]}.0 FMU and {fmus[CONTROLLER]} an FMI "
                       f"{versions[CONTROLLER]}.0 one: the system joins two FMUs of one version")
    values = {PLANT: dict(spec.parameters), CONTROLLER: controller_parameters(spec)}
    starts = {PLANT: _all_parameters(fmus[PLANT], values[PLANT]), CONTROLLER: values[CONTROLLER]}
    if versions[PLANT] == 3:  # an array parameter is set whole: each one given in part with all its values
        values = {name: _whole_arrays(values[name], starts[name], descriptions[name]) for name in values}
    experiment = {"startTime": "0", "stopTime": repr(float(spec.t_end)), "tolerance": repr(float(spec.tolerance)),
                  "stepSize": repr(float(spec.dt))}
    ssv_name = f"resources/{spec.run_id}.ssv"
    entries = {
        "SystemStructure.ssd": _system_structure(scenario, spec, descriptions, ssv_name),
        ssv_name: _parameter_set(spec, values, descriptions),
    }
    for name, fmu in fmus.items():
        entries[_source(descriptions[name])] = _configured_copy(fmu, starts[name], experiment)

    def write(tmp: Path) -> None:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
            for arcname, data in entries.items():
                info = zipfile.ZipInfo(arcname, _FIXED_TIME)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, data)

    return replace_file(Path(path), write)


def _source(md) -> str:
    return f"resources/{md.coSimulation.modelIdentifier}.fmu"


def _fmi3(md) -> bool:
    return fmi_version(md) == 3


def _dimensions(md) -> dict[str, list[int]]:
    """The array sizes of each variable (FMI 3.0; [] for a scalar and every FMI 2.0 variable)."""
    if not _fmi3(md):
        return {v.name: [] for v in md.modelVariables}
    return {v.name: [int(d.start) for d in v.dimensions] for v in md.modelVariables}


def _whole_arrays(values: Mapping[str, float], starts: Mapping[str, float], md) -> dict[str, list[float] | float]:
    """FMI 3.0: ``values`` (FMI 2.0 scalar names) as whole variables, by FMI 3.0 name: an array
    given in part gets its other elements from ``starts`` (every value of the run)."""
    scalars = Variables(md).scalars
    touched = dict.fromkeys(scalars[n].variable.name for n in values)
    out = {}
    for name in touched:
        elements = [n for n, sc in scalars.items() if sc.variable.name == name]
        if len(elements) == 1 and elements[0] == name:
            out[name] = float(values.get(name, starts.get(name)))
        else:
            out[name] = [float(values[n]) if n in values else float(starts[n]) for n in elements]
    return out


def _all_parameters(plant_fmu: Path, overrides: Mapping[str, float]) -> dict[str, float]:
    """Every plant parameter with the overrides set: those bound to them (l0 to theta0) follow."""
    with ModelExchange(plant_fmu, parameters=dict(overrides), instance_name="ssp_export") as me:
        got = me.outputs(me.initial_state(), np.zeros(len(me.input_names)), names=me.parameter_names)
    return {name: float(v) for name, v in got.items()}


def _configured_copy(fmu: Path, starts: Mapping[str, float], experiment: Mapping[str, str]) -> bytes:
    """The FMU archive with ``starts`` as start values and the run's default experiment; every
    other file as it is (the binary, its GUID, the sources)."""
    out = io.BytesIO()
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = _with_starts(data, starts, experiment, fmu)
            zout.writestr(item, data)
    return out.getvalue()


def _with_starts(xml: bytes, starts: Mapping[str, float], experiment: Mapping[str, str], fmu: Path) -> bytes:
    root = ET.fromstring(xml)
    if root.get("fmiVersion", "").startswith("3"):
        _with_fmi3_starts(root, starts, fmu)
    else:
        _with_fmi2_starts(root, starts, fmu)
    default = root.find("DefaultExperiment")
    if default is None:
        default = ET.SubElement(root, "DefaultExperiment")
    default.attrib.update(experiment)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _with_fmi3_starts(root: ET.Element, starts: Mapping[str, float], fmu: Path) -> None:
    """FMI 3.0: each array's start is the space-separated list of its elements (FMI 2.0 names in ``starts``)."""
    md = read_description(fmu)
    scalars = Variables(md).scalars
    elements = {v.get("name"): v for v in root.find("ModelVariables") if v.tag == "Float64"}
    changed: dict[str, list[float]] = {}
    for name, value in starts.items():
        sc = scalars.get(name)
        element = elements.get(sc.variable.name) if sc is not None else None
        if element is None or element.get("start") is None:
            raise FmuError(f"{fmu}: expected a Float64 variable for {name!r} with a start value to set")
        if sc.variable.name not in changed:
            current = [float(t) for t in element.get("start").split()]
            changed[sc.variable.name] = current * sc.size if len(current) == 1 else current
        changed[sc.variable.name][sc.index] = float(value)
    for name, values in changed.items():
        element = elements[name]
        if [float(t) for t in element.get("start").split()] != values:
            element.set("start", " ".join(repr(float(v)) for v in values))


def _with_fmi2_starts(root: ET.Element, starts: Mapping[str, float], fmu: Path) -> None:
    variables = {sv.get("name"): sv for sv in root.iter("ScalarVariable")}
    for name, value in starts.items():
        real = variables[name].find("Real") if name in variables else None
        if real is None or real.get("start") is None:
            raise FmuError(f"{fmu}: expected a Real variable {name!r} with a start value to set")
        if float(real.get("start")) != value:
            real.set("start", repr(float(value)))


def _connector(parent: ET.Element, name: str, kind: str, unit: str | None, dims=None) -> None:
    """A connector; ``dims`` None: an SSP 1.0 ``ssc:Real``; a list (FMI 3.0, SSP 2.0): ``ssc:Float64``
    with one ``ssc:Dimension`` per size (none for a scalar)."""
    connector = ET.SubElement(parent, _ssd("Connector"), {"name": name, "kind": kind})
    ET.SubElement(connector, _ssc("Real" if dims is None else "Float64"), {"unit": unit} if unit else {})
    for size in dims or ():
        ET.SubElement(connector, _ssc("Dimension"), {"size": str(size)})


def _wiring(descriptions) -> tuple[list[str], list[str]]:
    """Names of the controller's inputs (plant outputs) and of the plant's inputs (controller outputs)."""
    inputs = {name: [v.name for v in md.modelVariables if v.causality == "input"] for name, md in descriptions.items()}
    outputs = {name: {v.name for v in md.modelVariables if v.causality == "output"} for name, md in descriptions.items()}
    for sink, source in ((CONTROLLER, PLANT), (PLANT, CONTROLLER)):
        missing = [n for n in inputs[sink] if n not in outputs[source]]
        if missing:
            raise FmuError(f"{descriptions[source].modelName} has no output for the input(s) "
                           f"{', '.join(missing)} of {descriptions[sink].modelName}: expected the "
                           f"{_MODELS[source]} FMU, whose outputs carry the names of those inputs")
    return inputs[CONTROLLER], inputs[PLANT]


def _shown(md, component: str) -> list[str]:
    """The scalar outputs of ``component`` the system exposes (x[1], x[2], ...)."""
    bases = _SHOWN[component]
    return [v.name for v in md.modelVariables if v.causality == "output" and v.name.split("[")[0] in bases]


def _system_structure(scenario: Scenario, spec: RunSpec, descriptions, ssv_name: str) -> bytes:
    to_controller, to_plant = _wiring(descriptions)
    units = {name: {v.name: v.unit for v in md.modelVariables} for name, md in descriptions.items()}
    shown = {name: _shown(md, name) for name, md in descriptions.items()}
    arrays = _fmi3(descriptions[PLANT])
    dims = {name: _dimensions(md) for name, md in descriptions.items()}
    if arrays:
        for sink, source in ((CONTROLLER, PLANT), (PLANT, CONTROLLER)):
            wrong = [n for n in (to_controller if sink == CONTROLLER else to_plant) if dims[sink][n] != dims[source][n]]
            if wrong:
                raise FmuError(f"{descriptions[sink].modelName}: the inputs {', '.join(wrong)} have other dimensions "
                               f"than the outputs of {descriptions[source].modelName}")

    def connector(parent, component, name, kind):
        _connector(parent, name, kind, units[component][name], dims[component][name] if arrays else None)

    root = ET.Element(_ssd("SystemStructureDescription"), {
        "version": "2.0" if arrays else "1.0", "name": f"{scenario.name}.{spec.run_id}",
        "generationTool": f"reacharm {__version__}"})
    system = ET.SubElement(root, _ssd("System"), {
        "name": SYSTEM,
        "description": f"Scenario {scenario.name}, run {spec.run_id}: the arm under the task-space "
                       f"controller, target ({spec.target[0]:g}, {spec.target[1]:g}) m; communication step "
                       f"{spec.dt:g} s (the FMUs' default experiment)"})
    connectors = ET.SubElement(system, _ssd("Connectors"))
    for component in (PLANT, CONTROLLER):
        for name in shown[component]:
            connector(connectors, component, name, "output")
    bindings = ET.SubElement(system, _ssd("ParameterBindings"))
    ET.SubElement(bindings, _ssd("ParameterBinding"), {"source": ssv_name})

    elements = ET.SubElement(system, _ssd("Elements"))
    ports = {CONTROLLER: [(n, "input") for n in to_controller] + [(n, "output") for n in to_plant]
             + [(v.name, "output") for v in descriptions[CONTROLLER].modelVariables
                if v.causality == "output" and v.name not in to_plant],
             PLANT: [(n, "input") for n in to_plant] + [(n, "output") for n in to_controller]
             + [(n, "output") for n in shown[PLANT] if n not in to_controller]}
    for component in (CONTROLLER, PLANT):  # the controller first: see the module docstring
        element = ET.SubElement(elements, _ssd("Component"), {
            "name": component, "type": "application/x-fmu-sharedlibrary",
            "source": _source(descriptions[component]), "implementation": "CoSimulation"})
        own = ET.SubElement(element, _ssd("Connectors"))
        for name, kind in ports[component]:
            connector(own, component, name, kind)

    connections = ET.SubElement(system, _ssd("Connections"))
    for names, start, end in ((to_controller, PLANT, CONTROLLER), (to_plant, CONTROLLER, PLANT)):
        for name in names:
            ET.SubElement(connections, _ssd("Connection"), {
                "startElement": start, "startConnector": name, "endElement": end, "endConnector": name})
    for component in (PLANT, CONTROLLER):
        for name in shown[component]:
            ET.SubElement(connections, _ssd("Connection"), {
                "startElement": component, "startConnector": name, "endConnector": name})

    used = {units[c][n] for c, names in ports.items() for n, _ in names if units[c][n]}
    _units(root, _ssd("Units"), used, descriptions)
    ET.SubElement(root, _ssd("DefaultExperiment"), {"startTime": "0", "stopTime": repr(float(spec.t_end))})
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _units(parent: ET.Element, tag: str, used, descriptions) -> None:
    """The unit definitions of ``used``, taken from the FMUs' own UnitDefinitions."""
    defined = {}
    for md in descriptions.values():
        for unit in md.unitDefinitions:
            defined.setdefault(unit.name, unit)
    element = ET.SubElement(parent, tag)
    for name in sorted(used):
        unit = ET.SubElement(element, _ssc("Unit"), {"name": name})
        base = defined[name].baseUnit if name in defined else None
        attributes = {}
        if base is not None:
            for key in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                if getattr(base, key):
                    attributes[key] = str(getattr(base, key))
            if base.factor != 1.0:
                attributes["factor"] = repr(float(base.factor))
            if base.offset != 0.0:
                attributes["offset"] = repr(float(base.offset))
        ET.SubElement(unit, _ssc("BaseUnit"), attributes)


def _parameter_set(spec: RunSpec, values, descriptions) -> bytes:
    """The run's values under their hierarchical names in the system (``controller.k``); with FMI
    3.0 (SSP 2.0) an array parameter is one ``ssv:Float64`` of all its values with its ``ssc:Dimension``s."""
    arrays = _fmi3(descriptions[PLANT])
    root = ET.Element(_ssv("ParameterSet"), {"version": "2.0" if arrays else "1.0", "name": spec.run_id,
                                            "generationTool": f"reacharm {__version__}"})
    parameters = ET.SubElement(root, _ssv("Parameters"))
    used = set()
    for component in (CONTROLLER, PLANT):
        units = {v.name: v.unit for v in descriptions[component].modelVariables}
        dims = _dimensions(descriptions[component])
        for name, value in values[component].items():
            parameter = ET.SubElement(parameters, _ssv("Parameter"), {"name": f"{component}.{name}"})
            shown = " ".join(repr(float(v)) for v in value) if isinstance(value, list) else repr(float(value))
            real = {"value": shown}
            if units.get(name):
                real["unit"] = units[name]
                used.add(units[name])
            ET.SubElement(parameter, _ssv("Float64" if arrays else "Real"), real)
            for size in dims[name] if arrays else ():
                ET.SubElement(parameter, _ssc("Dimension"), {"size": str(size)})
    _units(root, _ssv("Units"), used, descriptions)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
