"""Scenario files: YAML descriptions of reach experiments, validated and expanded into runs.

A scenario names model parameter overrides (by FMU parameter name), controller gains,
a reach set of targets, simulation settings and checks. Every list-valued gain expands
into a sweep grid; each grid point and target is one :class:`RunSpec`. Example::

    name: paper_short_range
    description: Section 4, Figs. 6-9
    model:                      # FMU parameters; theta0 in degrees, the rest SI
      theta0: [51.357, 56.431, 30.0]
    controller:                 # a mapping, or a list of mappings (groups)
      k: 10
      ke: [5, 10, 15, 20, 25, 30]   # a list is a sweep; a 9-vector ke is [[...9 values]]
      zeta: 0
    targets:
      points: {short: [-0.20, 0.40]}
      # ring: {n: 8, radius: 0.1, center: start, start_angle_deg: 180, labels: [A, B, ...]}
      # grid: {x: {min: -0.5, max: 0.5, n: 11}, y: {min: 0.0, max: 0.6, n: 7},
      #        radius: {min: 0.25, max: 0.6}}   # optional: keep points this far from the shoulder
    simulation: {t_end: 5.0, dt: 0.001, tolerance: 1.0e-6}
    checks:                     # a mapping, or a list of mappings with optional `where`
      - where: {ke: [25, 30]}   # also target: [names], target_x / target_y: {min: .., max: ..}
        convergence: {tol: 0.002, after: 4.0}
        settling_time: {x: 2.0, y: 2.5}
        overshoot: 0.01
        max_force: 60
        energy_monotone: true
    compare:                    # relations between runs, paired by target
      - {metric: max_force_N, less: {ke: 5, zeta: 1}, than: {ke: 25, zeta: 0}}
    outputs: {ellipsoids: false, lyapunov: true, file_format: npz}   # the defaults (file_format: csv
                                                # writes the run files as gzip CSV)
    stability: {t_end: 20.0}    # optional: how long `reacharm stability` simulates each run
    plots:                      # which runs get figures of their own; default: every run
      runs: {ke: [5, 25]}       # stick figure and muscle forces (true: all, false: none, or a `where`)
      ellipsoids: {ke: [10, 25]}  # panels of the damping-ellipsoid figure (same forms)

Grid targets are named ``x<x>_y<y>`` (millimetre precision, e.g. ``x-0.250_y0.400``).

:func:`load` reads a file, :func:`from_dict` takes a document built in code; neither runs
the FMU (parameter names and defaults come from the plant FMU's modelDescription.xml; only a
target ring centred on the start evaluates the FMU once, for the start point). Every error
is a :class:`ScenarioError` naming the file, the field path and what was expected.

About 480 lines in one module on purpose: the loader reads one document top to bottom, and
every error it raises names the field path it was reading; the checks, the schema helpers and
the limits live in :mod:`.checks` and :mod:`.schema`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..arm import N_MUSCLES
from ..controllers import DEFAULT_KE
from ..layout import FAILED_SUFFIX, FILE_FORMATS
from .checks import Check, Comparison, Selector, read_checks, read_comparisons, read_selector
from .design import Study, read_study
from .metrics import SETTLING_FRACTION
from .run_spec import RunSpec
from .schema import LIMITS, NAME, Reader, ScenarioError, parse_yaml, read_ke, target_ref

__all__ = ["ScenarioError", "Scenario", "RunSpec", "TargetGrid", "load", "from_dict"]

_DEGREES = "theta0"  # given in degrees in scenario files, radians in the FMU
HOLDS = ("linear", "constant")  # the python engine's holds (reacharm.engines.cosim)
_TOLERANCE = (1e-12, 1e-2)  # the FMU's relative integration tolerance: tighter is round-off, looser is noise
REACH_MARGIN = 1e-6
"""A target must lie at least this far (m) inside the arm's reach: at full stretch J loses rank."""


# ---------------------------------------------------------------------- data classes
@dataclass(frozen=True)
class TargetGrid:
    """``targets.grid``: the grid lines and which cell each grid target occupies."""

    x: tuple[float, ...]
    y: tuple[float, ...]
    cells: Mapping[str, tuple[int, int]]  # target name -> (index into x, index into y)


@dataclass
class Scenario:
    """A validated scenario and its expanded runs."""

    path: Path
    name: str
    description: str
    parameters: dict[str, float]  # FMU overrides, SI units (theta0 in rad)
    targets: dict[str, tuple[float, float]]
    runs: list[RunSpec]
    checks: list[Check] = field(default_factory=list)
    comparisons: list[Comparison] = field(default_factory=list)
    t_end: float = 5.0
    dt: float = 1e-3
    tolerance: float = 1e-6
    ellipsoids: bool = False  # outputs.ellipsoids: damping ellipsoid along every run (Eq. 41)
    lyapunov: bool = True  # outputs.lyapunov: V(t) of Eq. (29) along every run
    file_format: str = "npz"  # outputs.file_format: the run files' format (FILE_FORMATS)
    grid: TargetGrid | None = None  # targets.grid, if the scenario has one
    notes: list[str] = field(default_factory=list)  # how ambiguous fields were read
    plots: Mapping[str, Selector | bool] = field(default_factory=dict)  # plots.runs / plots.ellipsoids
    study: Study | None = None  # the `study:` block of a study file (reacharm.experiments.design)
    stability_t_end: float | None = None  # stability.t_end: the horizon of `reacharm stability` (s)

    def plotted(self, kind: str, spec: RunSpec) -> bool:
        """Whether run ``spec`` gets the figure ``kind`` (``runs``: its stick figure and forces;
        ``ellipsoids``: a panel of the ellipsoid figure), by the scenario's ``plots`` field."""
        choice = self.plots.get(kind, True)
        return choice if isinstance(choice, bool) else choice.matches(spec)

    def checks_for(self, spec: RunSpec) -> list[Check]:
        return [c for c in self.checks if c.applies(spec)]

    def run(self, run_id: str) -> RunSpec:
        """The run named ``run_id`` (KeyError listing the ids when there is none)."""
        for spec in self.runs:
            if spec.run_id == run_id:
                return spec
        raise KeyError(f"{self.path}: no run {run_id!r}; the runs are {', '.join(s.run_id for s in self.runs)}")

    def with_simulation(self, *, t_end: float | None = None, dt: float | None = None,
                        tolerance: float | None = None) -> "Scenario":
        """A copy whose runs use other simulation settings (e.g. a longer ``t_end``)."""
        change = {k: float(v) for k, v in (("t_end", t_end), ("dt", dt), ("tolerance", tolerance)) if v is not None}
        runs = [dataclasses.replace(s, **change) for s in self.runs]
        return dataclasses.replace(self, runs=runs, **change)


# ---------------------------------------------------------------------- the loader
_TOP = ("name", "description", "model", "controller", "targets", "simulation", "metrics", "checks", "compare",
        "outputs", "plots", "study", "stability")
_PLOTS = ("runs", "ellipsoids")
_GROUP = ("k", "ke", "zeta", "targets")


def load(path, model=None) -> Scenario:
    """Read, validate and expand one scenario file.

    ``model`` is what the overrides and targets are checked against: an
    :class:`reacharm.engines.ArmModel` (parameter names and defaults of the plant FMU, its
    reach, its start point) or any object with ``parameter_defaults``, ``reach(overrides)``
    and ``start_point(overrides)``; default: the model of the default plant FMU.
    """
    path = Path(path)
    try:
        if not path.is_file():
            raise ScenarioError(path, "(file)", "", message="expected a scenario file: no such file"
                                if not path.exists() else "expected a scenario file, got a directory")
        with path.open("rb") as f:
            data = f.read(LIMITS["file_bytes"] + 1)
    except OSError as e:
        raise ScenarioError(path, "(file)", "a readable file", message=f"cannot read: {e.strerror}") from None
    return from_dict(parse_yaml(data, path), source=path, model=model)


def from_dict(doc, *, source="<scenario>", model=None) -> Scenario:
    """Validate and expand a scenario document (the parsed YAML, or a dict built in code).

    ``source`` names the document in error messages and in the results; ``model`` as in
    :func:`load`.
    """
    own = model is None
    if own:
        from ..engines import ArmModel

        model = ArmModel.default()
    try:
        return _expand(Reader(source), doc, Path(str(source)), model)
    finally:
        if own:
            model.close()


def _expand(r: Reader, doc, path: Path, model) -> Scenario:
    parameters = model.parameter_defaults
    if not isinstance(doc, dict):
        r.fail("", "", message=f"expected a mapping of scenario fields ({', '.join(_TOP)}), got "
                               f"{'nothing' if doc is None else 'a ' + type(doc).__name__}")
    doc = r.mapping(doc, "", _TOP, required=("name", "controller", "targets", "simulation"))

    name = r.string(doc["name"], "name", NAME)
    if name.endswith(FAILED_SUFFIX):
        r.fail("name", f"a name not ending in {FAILED_SUFFIX!r} (that suffix marks a failed attempt's results)", name)
    description = r.string(doc.get("description", ""), "description")
    overrides = _model(r, doc.get("model", {}) or {}, parameters, getattr(model, "bounds", {}))
    check = getattr(model, "check_overrides", None)
    if overrides and check is not None:
        bad = check(overrides)  # the FMU itself: finite at the start with these parameters?
        if bad:
            r.fail("model", "", message=f"expected parameters the model can start from: {bad}")

    sim = r.mapping(doc["simulation"], "simulation", ("t_end", "dt", "tolerance", "hold", "step"),
                    required=("t_end",))
    t_end = r.number(sim["t_end"], "simulation.t_end", positive=True)
    dt = r.number(sim.get("dt", 1e-3), "simulation.dt", positive=True)
    tolerance = r.number(sim.get("tolerance", 1e-6), "simulation.tolerance", positive=True)
    if not _TOLERANCE[0] <= tolerance <= _TOLERANCE[1]:
        r.fail("simulation.tolerance", f"a relative tolerance between {_TOLERANCE[0]:g} and {_TOLERANCE[1]:g}",
               tolerance)
    if not dt <= t_end:
        r.fail("simulation.dt", f"a step no longer than t_end = {t_end:g} s", dt)
    _whole_steps(r, t_end, dt, "simulation.t_end")
    hold = sim.get("hold", "linear")
    if hold not in HOLDS:
        r.fail("simulation.hold", f"one of {', '.join(HOLDS)}", hold)
    settings = r.mapping(doc.get("metrics", {}) or {}, "metrics", ("settling_fraction",))
    fraction = SETTLING_FRACTION
    if "settling_fraction" in settings:
        fraction = r.number(settings["settling_fraction"], "metrics.settling_fraction", positive=True)
        if not fraction < 0.5:
            r.fail("metrics.settling_fraction", "a fraction of the displacement > 0 and < 0.5 (default 0.02)",
                   fraction)
    step = None
    if "step" in sim:
        step = r.number(sim["step"], "simulation.step", positive=True)
        m = round(step / dt)
        if m < 1 or abs(m * dt - step) > 1e-9 * step or step > t_end:
            r.fail("simulation.step", f"a whole number of dt = {dt:g} s, at most t_end", step)

    reach = model.reach(overrides) if "L[1]" in parameters else math.inf
    targets, grid = _targets(r, doc["targets"], reach, overrides, model.start_point)

    groups = doc["controller"]
    group_list = groups if isinstance(groups, list) else [groups]
    base = "controller" if not isinstance(groups, list) else None
    if isinstance(groups, list) and not groups:
        r.fail("controller", "a mapping or a non-empty list of mappings", groups)

    runs: list[RunSpec] = []
    notes: list[str] = []
    seen = set()
    ids: dict[str, tuple] = {}
    for gi, group in enumerate(group_list):
        gpath = base or f"controller[{gi}]"
        group = r.mapping(group, gpath, _GROUP, required=("k",))
        ks = r.values(group["k"], f"{gpath}.k", lambda v, p: r.number(v, p, positive=True))
        kes = r.values(group.get("ke", DEFAULT_KE), f"{gpath}.ke", lambda v, p: read_ke(r, v, p))
        zetas = r.values(group.get("zeta", 0.0), f"{gpath}.zeta", lambda v, p: r.number(v, p, minimum=0))
        names = list(targets)
        if "targets" in group:
            names = r.values(group["targets"], f"{gpath}.targets", lambda v, p: target_ref(r, v, p, targets))
        count = len(runs) + len(names) * len(ks) * len(kes) * len(zetas)
        if count > LIMITS["runs"]:
            r.fail(gpath, "", message=f"expected at most {LIMITS['runs']:,} runs in a scenario, got {count:,}")
        raw_ke = group.get("ke")
        if isinstance(raw_ke, list) and len(raw_ke) == N_MUSCLES and not any(isinstance(v, list) for v in raw_ke):
            notes.append(f"{gpath}.ke: a list of {N_MUSCLES} numbers, read as a sweep of {N_MUSCLES} values "
                         f"(one {N_MUSCLES}-vector is written [[ke1, ..., ke{N_MUSCLES}]])")
        for tname, k, ke, zeta in itertools.product(names, ks, kes, zetas):
            key = (tname, k, ke, zeta)
            if key in seen:
                continue
            seen.add(key)
            run_id = _run_id(tname, k, ke, zeta)
            if run_id in ids:  # cannot happen with distinct floats; the files would overwrite each other
                r.fail(gpath, "", message=f"expected runs with distinct ids, got {run_id!r} twice")
            ids[run_id] = key
            runs.append(RunSpec(
                scenario=name, run_id=run_id, target_name=tname,
                target=targets[tname], k=k, ke=ke, zeta=zeta, parameters=dict(overrides),
                t_end=t_end, dt=dt, tolerance=tolerance, hold=hold, step=step, settling_fraction=fraction,
            ))

    outputs = r.mapping(doc.get("outputs", {}) or {}, "outputs", ("ellipsoids", "lyapunov", "file_format"))
    ellipsoids = outputs.get("ellipsoids", False)
    lyapunov = outputs.get("lyapunov", True)
    for key, value in (("ellipsoids", ellipsoids), ("lyapunov", lyapunov)):
        if not isinstance(value, bool):
            r.fail(f"outputs.{key}", "true or false", value)
    file_format = outputs.get("file_format", FILE_FORMATS[0])
    if file_format not in FILE_FORMATS:
        r.fail("outputs.file_format", " or ".join(FILE_FORMATS), file_format)

    checks = read_checks(r, doc.get("checks", []), targets, runs)
    comparisons = read_comparisons(r, doc.get("compare", []), targets, runs)
    plots = _plots(r, doc.get("plots", {}), targets, runs)
    if isinstance(plots.get("ellipsoids"), Selector) and not ellipsoids:
        r.fail("plots.ellipsoids", "", message="selects ellipsoid panels, but the runs compute no ellipsoids "
               "(set outputs: {ellipsoids: true})")
    study = read_study(r, doc["study"], model, overrides, runs) if "study" in doc else None
    stability_t_end = None
    if "stability" in doc:
        stab = r.mapping(doc["stability"], "stability", ("t_end",), required=("t_end",))
        stability_t_end = r.number(stab["t_end"], "stability.t_end", positive=True)
        _whole_steps(r, stability_t_end, dt, "stability.t_end")
    return Scenario(path=path, name=name, description=description, parameters=overrides,
                    targets=targets, runs=runs, checks=checks, comparisons=comparisons,
                    t_end=t_end, dt=dt, tolerance=tolerance, ellipsoids=ellipsoids, lyapunov=lyapunov,
                    file_format=file_format, grid=grid, notes=notes, plots=plots, study=study,
                    stability_t_end=stability_t_end)


def _whole_steps(r: Reader, t_end: float, dt: float, path: str) -> None:
    """``t_end`` at ``path``: a whole number of steps dt, and no more than a run may hold."""
    steps = t_end / dt
    if steps > LIMITS["samples"]:
        r.fail(path, "", message=f"expected at most "
               f"{LIMITS['samples']:,} steps of dt = {dt:g} s per run (the samples of one run are kept in "
               f"memory), got t_end = {t_end:g} s: {steps:.3g} steps")
    steps = round(steps)
    if steps < 1 or abs(steps * dt - t_end) > 1e-9 * t_end:
        r.fail(path, f"a whole number of steps dt = {dt:g} s", t_end)


def _plots(r: Reader, doc, targets, runs) -> dict[str, Selector | bool]:
    """``plots``: per kind, true (every run, the default), false (none) or a selector that
    matches at least one run."""
    doc = r.mapping(doc if doc is not None else {}, "plots", _PLOTS)
    out: dict[str, Selector | bool] = {}
    for kind, value in doc.items():
        path = f"plots.{kind}"
        if isinstance(value, bool):
            out[kind] = value
            continue
        if not isinstance(value, Mapping) or not value:
            r.fail(path, "true, false or a non-empty selector like {ke: [5, 25]} (the keys of a check's `where`)",
                   value)
        selector = read_selector(r, value, path, targets)
        if not any(selector.matches(spec) for spec in runs):
            r.fail(path, "", message="expected a selector matching at least one run, matched none "
                   f"(the runs are {', '.join(s.run_id for s in runs[:6])}{', ...' if len(runs) > 6 else ''})")
        out[kind] = selector
    return out


def _number_id(v: float) -> str:
    """A number in a run id: integers without a point (``25``), others in the shortest form that
    reads back to the same float (``20.000001``), so that different values never share an id."""
    v = float(v)
    return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)


def _run_id(target: str, k: float, ke, zeta: float) -> str:
    ke_s = "-".join(_number_id(e) for e in ke) if isinstance(ke, tuple) else _number_id(ke)
    return f"{target}_k{_number_id(k)}_ke{ke_s}_zeta{_number_id(zeta)}"


def _model(r: Reader, model, parameters: Mapping[str, float], bounds: Mapping[str, tuple] = {}) -> dict[str, float]:
    """FMU parameter overrides, by scalar name (``L[1]``) or array name (``L: [...]``)."""
    if not isinstance(model, dict):
        r.fail("model", "a mapping of FMU parameter names to values", model)
    arrays: dict[str, int] = {}
    for pname in parameters:
        m = re.match(r"^(\w+)\[(\d+)\]$", pname)
        if m:
            arrays[m.group(1)] = max(arrays.get(m.group(1), 0), int(m.group(2)))
    out: dict[str, float] = {}
    for key, value in model.items():
        path = f"model.{key}"
        key = str(key)
        scale = math.pi / 180.0 if key.split("[")[0] == _DEGREES else 1.0
        unit = " (degrees)" if scale != 1.0 else ""
        if key in parameters:
            out[key] = _bounded(r, value, path, key, bounds, scale)
        elif key in arrays:
            n = arrays[key]
            if not isinstance(value, list) or len(value) != n:
                r.fail(path, f"a list of {n} numbers{unit}", value)
            for i, v in enumerate(value):
                out[f"{key}[{i + 1}]"] = _bounded(r, v, f"{path}[{i}]", f"{key}[{i + 1}]", bounds, scale)
        else:
            known = sorted(set(arrays) | {p for p in parameters if "[" not in p})
            r.fail(path, f"an FMU parameter name (one of {', '.join(known)}, or NAME[i])",
                   f"unknown key {key!r}")
    return out


def _bounded(r: Reader, value, path: str, name: str, bounds: Mapping[str, tuple], scale: float) -> float:
    """An override within the FMU's declared range of the parameter (its min and max)."""
    lo, hi = bounds.get(name, (None, None))
    unit = " (degrees)" if scale != 1.0 else ""
    v = r.number(value, path)
    if (lo is not None and v * scale < lo) or (hi is not None and v * scale > hi):
        rng = " and ".join(t for t in (f">= {lo / scale:g}" if lo is not None else "",
                                       f"<= {hi / scale:g}" if hi is not None else "") if t)
        r.fail(path, f"a number {rng}{unit} (the FMU's range of {name})", value)
    return v * scale


def _targets(r: Reader, spec, reach: float, overrides,
             start_point) -> tuple[dict[str, tuple[float, float]], TargetGrid | None]:
    spec = r.mapping(spec, "targets", ("points", "ring", "grid"))
    if not spec:
        r.fail("targets", "at least one of points, ring, grid", spec)
    out: dict[str, tuple[float, float]] = {}

    def add(tname, point, path):
        if tname in out:
            r.fail(path, "a target name not used before", tname)
        if not math.hypot(*point) < reach - REACH_MARGIN:
            r.fail(path, f"a target within reach (|x_d| < L1 + L2 + L3 = {reach:.3f} m, by at least "
                         f"{REACH_MARGIN:g} m: at full stretch J loses rank)", list(point))
        if len(out) >= LIMITS["targets"]:
            r.fail(path, "", message=f"expected at most {LIMITS['targets']:,} targets")
        out[tname] = point

    if "points" in spec:
        points = spec["points"]
        if not isinstance(points, dict) or not points:
            r.fail("targets.points", "a mapping of target names to points [x, y]", points)
        for tname, point in points.items():
            path = f"targets.points.{tname}"
            r.string(tname, path, NAME)
            add(tname, r.point(point, path), path)
    if "ring" in spec:
        ring = r.mapping(spec["ring"], "targets.ring",
                         ("n", "radius", "center", "start_angle_deg", "labels"), required=("n", "radius"))
        n = r.integer(ring["n"], "targets.ring.n", maximum=LIMITS["targets"])
        radius = r.number(ring["radius"], "targets.ring.radius", positive=True)
        angle0 = r.number(ring.get("start_angle_deg", 0.0), "targets.ring.start_angle_deg")
        center = ring.get("center", "start")
        if center == "start":
            if start_point is None:
                r.fail("targets.ring.center", "a point [x, y] (no FMU to compute the start)", center)
            center = tuple(float(c) for c in start_point(dict(overrides)))
        else:
            center = r.point(center, "targets.ring.center")
        labels = ring.get("labels", [chr(ord("A") + i) if n <= 26 else f"T{i + 1}" for i in range(n)])
        if not isinstance(labels, list) or len(labels) != n:
            r.fail("targets.ring.labels", f"a list of {n} target names", labels)
        for i, label in enumerate(labels):
            path = f"targets.ring.labels[{i}]"
            label = r.string(label, path, NAME)
            a = math.radians(angle0 + 360.0 * i / n)
            add(label, (center[0] + radius * math.cos(a), center[1] + radius * math.sin(a)), path)
    grid = _grid(r, spec["grid"], add) if "grid" in spec else None
    return out, grid


def _grid(r: Reader, spec, add) -> TargetGrid:
    """``targets.grid``: x and y lines, optionally only the points in a ring around the shoulder."""
    spec = r.mapping(spec, "targets.grid", ("x", "y", "radius"), required=("x", "y"))
    lines = {}
    for axis in ("x", "y"):
        p = f"targets.grid.{axis}"
        line = r.mapping(spec[axis], p, ("min", "max", "n"), required=("min", "max", "n"))
        lo, hi = r.number(line["min"], f"{p}.min"), r.number(line["max"], f"{p}.max")
        n = r.integer(line["n"], f"{p}.n", maximum=LIMITS["grid_lines"])
        if n == 1 and hi != lo:
            r.fail(f"{p}.max", f"min = {lo:g} (a single grid line, n = 1)", hi)
        if n > 1 and not hi > lo:
            r.fail(f"{p}.max", f"a number > min = {lo:g}", hi)
        lines[axis] = tuple(round(float(v), 12) for v in np.linspace(lo, hi, n))
    if len(lines["x"]) * len(lines["y"]) > LIMITS["targets"]:
        r.fail("targets.grid", "", message=f"expected at most {LIMITS['targets']:,} grid points, got "
                                           f"{len(lines['x'])} x {len(lines['y'])}")
    rmin, rmax = 0.0, math.inf
    if "radius" in spec:
        p = "targets.grid.radius"
        ring = r.mapping(spec["radius"], p, ("min", "max"))
        rmin = r.number(ring.get("min", 0.0), f"{p}.min", minimum=0)
        if "max" in ring:
            rmax = r.number(ring["max"], f"{p}.max", positive=True)
        if not rmax > rmin:
            r.fail(f"{p}.max", f"a number > min = {rmin:g}", rmax)
    cells = {}
    for j, y in enumerate(lines["y"]):
        for i, x in enumerate(lines["x"]):
            if rmin <= math.hypot(x, y) <= rmax:
                name = f"x{x:.3f}_y{y:.3f}".replace("-0.000", "0.000")
                add(name, (x, y), "targets.grid")
                cells[name] = (i, j)
    if not cells:
        r.fail("targets.grid.radius", "limits that keep at least one grid point",
               {"min": rmin, "max": rmax})
    return TargetGrid(lines["x"], lines["y"], cells)


