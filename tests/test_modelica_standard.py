"""The Modelica package is standard Modelica with the same physics as before (issue 11).

1. Golden reference: ``tests/data/fmu_golden.json`` holds the derivatives and every output of
   the FMUs built before the package was restyled, at seeded random states and inputs and at
   several parameter sets (``tests/data/make_fmu_golden.py`` wrote it). The rebuilt FMUs must
   give the same numbers under the same names to 1e-12 relative. Every state, input, output
   and parameter name of the golden FMUs must still exist with the same meaning and default;
   value references may shift, because new outputs are added and outputs come before the
   parameters in the value-reference layout, and the closed-loop FMU gains the plant's
   parameters.
2. Style of the source, as the Modelica Standard Library has it: one class per file, named as
   the file, listed in its package.order, with a description string; every Real declaration
   with a unit and a description.
3. A second, independent compiler: rumoca 0.10.2 (a Rust Modelica compiler, pinned in the
   test extra) loads both top models and every non-partial model and block as a top model
   and finds each balanced (MLS 4.7; MLS 9.3.1 for the connectors, which it refuses when
   unbalanced), with fixed start values on every state. Its own simulations of the plant
   under a fixed input and of the closed loop agree with the FMUs to the integrators'
   tolerance (its wheel has no FMI export, so its solver is compared, not an FMU).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import rumoca
from scipy.integrate import solve_ivp

from reacharm import compiler
from reacharm.engines.modelexchange import ModelExchange

GOLDEN = json.loads((Path(__file__).parent / "data" / "fmu_golden.json").read_text())
MODELICA = Path(__file__).resolve().parents[1] / "modelica"
PACKAGE_FILE = MODELICA / "ReachingArm" / "package.mo"
RTOL = 1e-12
ATOL = 1e-13  # floor for values that are 0 up to rounding (moment arms, forces at rest)


@pytest.fixture(scope="module")
def closed_loop_fmu() -> Path:
    return compiler.ensure_fmu("ClosedLoopReach")


@pytest.fixture(scope="module")
def fmus(plant_fmu, closed_loop_fmu) -> dict[str, Path]:
    return {"MusculoskeletalArm": plant_fmu, "ClosedLoopReach": closed_loop_fmu}


@pytest.mark.parametrize("model", ["MusculoskeletalArm", "ClosedLoopReach"])
def test_names_and_defaults_are_kept(fmus, model):
    golden = GOLDEN[model]
    with ModelExchange(fmus[model]) as me:
        assert me.state_names == golden["states"]
        assert me.input_names == golden["inputs"]
        missing = [n for n in golden["outputs"] if n not in me.output_names]
        assert not missing, f"outputs lost: {missing}"
        for name, value in golden["parameter_defaults"].items():
            assert name in me.parameter_names, f"parameter lost: {name}"
            if name.startswith("l0["):  # now computed from theta0: the exact length, the literal's 10 um rounding
                assert abs(float(me.variables[name].start) - value) < 5e-6, name
                continue
            assert float(me.variables[name].start) == value, name


@pytest.mark.parametrize("model", ["MusculoskeletalArm", "ClosedLoopReach"])
def test_derivatives_and_outputs_match_the_golden_fmus(fmus, model):
    golden = GOLDEN[model]
    names = golden["outputs"]
    with ModelExchange(fmus[model]) as me:
        # the golden FMUs had the rounded literal l0; l0 is now computed from theta0 unless set
        literal = {n: v for n, v in golden["parameter_defaults"].items() if n.startswith("l0[")}
        for case in golden["cases"]:
            me.reset({**literal, **case["parameters"]})
            np.testing.assert_allclose(me.initial_state(), case["initial_state"], rtol=RTOL, atol=ATOL,
                                       err_msg=f"{case['name']}: initial state")
            for k, (x, u) in enumerate(zip(case["x"], case["u"])):
                where = f"{model}, {case['name']}, point {k}"
                np.testing.assert_allclose(me.derivatives(x, u), case["derivatives"][k], rtol=RTOL, atol=ATOL,
                                           err_msg=f"{where}: derivatives")
                y = me.outputs(x, u, names)
                got = np.array([y[n] for n in names])
                want = np.array(case["y"][k])
                bad = ~np.isclose(got, want, rtol=RTOL, atol=ATOL)
                assert not bad.any(), f"{where}: " + ", ".join(
                    f"{n} = {g!r} (golden {w!r})" for n, g, w in zip(np.array(names)[bad], got[bad], want[bad]))


# ------------------------------------------------------------------ style of the source


def _classes() -> list[tuple[Path, str, str]]:
    """(file, kind, qualified name) of every class of the package, one per file."""
    out = []
    for path in sorted(MODELICA.rglob("*.mo")):
        text = path.read_text(encoding="utf-8")
        within = re.match(r"within\s*([\w.]*)\s*;", text)
        assert within, f"{path}: no within clause"
        kinds = re.findall(r"^(?:partial\s+)?(package|model|block|connector|record|function)\s+(\w+)", text, re.M)
        assert len(kinds) == 1, f"{path}: {len(kinds)} classes, expected one"
        kind, name = kinds[0]
        out.append((path, kind, ".".join(filter(None, [within.group(1), name]))))
    return out


CLASSES = _classes()
NON_PARTIAL_MODELS = [q for path, kind, q in CLASSES if kind in ("model", "block")
                      and not re.search(r"^partial\s", path.read_text(encoding="utf-8"), re.M)]


def test_one_class_per_file_listed_in_package_order():
    for path, kind, qualified in CLASSES:
        name = qualified.rsplit(".", 1)[-1]
        expected = path.parent.name if path.name == "package.mo" else path.stem
        assert name == expected, f"{path}: class {name}"
        folder = path.parent if path.name == "package.mo" else None
        if folder is not None:
            members = sorted([p.stem for p in folder.glob("*.mo") if p.name != "package.mo"]
                             + [d.name for d in folder.iterdir() if (d / "package.mo").is_file()])
            order = (folder / "package.order").read_text().split()
            assert sorted(order) == members, f"{folder}/package.order lists {order}, files {members}"
        within = ".".join(path.relative_to(MODELICA).parts[:-1 if path.name != "package.mo" else -2])
        assert qualified == ".".join(filter(None, [within, name])), f"{path}: within clause"


def test_every_class_and_declaration_has_a_description_and_real_a_unit():
    header = re.compile(r"^(?:partial\s+)?(?:package|model|block|connector|record|function)\s+\w+\s*(=[^\"]*)?\"[^\"]+\"", re.M)
    declaration = re.compile(r"^\s+(?:final\s+)?(?:parameter\s+|input\s+|output\s+|flow\s+)*"
                             r"(Real|Boolean|Integer|[\w.]+\.(?:RealInput|RealOutput|\w+))\s+(\w+)(.*);\s*$")
    for path, kind, qualified in CLASSES:
        text = path.read_text(encoding="utf-8")
        assert header.search(text), f"{path}: {qualified} has no description string"
        for line in text.splitlines():
            m = declaration.match(line)
            if not m or line.strip().startswith(("connect(", "//")):
                continue
            typ, name, rest = m.groups()
            rest = re.sub(r"\s+annotation\(.*\)$", "", rest)  # a Placement follows the description
            assert re.search(r'"[^"]+"\s*$', rest), f"{path}: {name} has no description"
            if typ in ("Real", ) or typ.endswith(("RealInput", "RealOutput")):
                assert "unit" in rest, f"{path}: {name} has no unit"



def test_the_arm_and_the_closed_loop_draw_as_diagrams_in_a_graphical_editor():
    """Every model, block, connector and record has an Icon; every component and connector
    instance declared in a model or block has a Placement and every connect() a Line, so a
    graphical editor (OMEdit, Dymola) draws MusculoskeletalArm and ClosedLoopReach as
    diagrams of their parts."""
    instance = re.compile(r"^\s+ReachingArm\.[\w.]+\s+(\w+)\b.*;\s*$")
    by_name = {q: path for path, _, q in CLASSES}
    for path, kind, qualified in CLASSES:
        if kind in ("package", "function"):
            continue
        text = path.read_text(encoding="utf-8")
        bases = re.findall(r"^\s+extends\s+([\w.]+)", text, re.M)  # an Icon is inherited, as in the MSL
        assert "Icon(" in text or any("Icon(" in by_name[b].read_text(encoding="utf-8") for b in bases), (
            f"{path}: {qualified} has no Icon annotation")
        for line in text.splitlines():
            m = instance.match(line)
            if m and not line.strip().startswith(("parameter", "protected", "//")):
                assert "Placement(" in line, f"{path}: {m.group(1)} has no Placement annotation"
            if line.strip().startswith("connect("):
                assert "annotation(Line(points" in line, f"{path}: {line.strip()} is drawn nowhere"


# ------------------------------------------------------------------ a second compiler


def rumoca_model(model: str, source: str | None = None):
    """``model`` compiled by rumoca from the package (or from ``source`` that uses it).

    One session per model: a rumoca 0.10.2 session that has loaded one model of the package
    refuses a second one ("Duplicate class ... with non-identical definition").
    """
    session = rumoca.Session(roots=[str(MODELICA)])
    if source is not None:
        return session.loads(source, model=model, filename=f"{model}.mo")
    return session.load(str(PACKAGE_FILE), model=model)


def test_rumoca_finds_nothing_to_report_in_the_package():
    problems = [f"{d.level}: {d.message} ({d.file}:{d.line})" for d in rumoca.validate(str(PACKAGE_FILE))]
    assert not problems, problems


def test_every_model_and_block_is_found():
    assert {"ReachingArm.MusculoskeletalArm", "ReachingArm.Examples.ClosedLoopReach",
            "ReachingArm.Mechanics.PlanarArm3Link", "ReachingArm.Muscles.HillMashimaMuscle",
            "ReachingArm.Muscles.MonoArticularPath", "ReachingArm.Muscles.BiArticularPath",
            "ReachingArm.Controllers.TaskSpaceController"} <= set(NON_PARTIAL_MODELS)


@pytest.mark.parametrize("model", NON_PARTIAL_MODELS)
def test_rumoca_balances_every_model_on_its_own(model):
    """Locally balanced (MLS 4.7): each class, compiled as the top model, balances."""
    structure = rumoca_model(model).structure()
    assert structure.is_balanced and structure.n_equations == structure.n_unknowns, (
        f"{model}: {structure.n_equations} equations, {structure.n_unknowns} unknowns")


def test_rumoca_refuses_an_unbalanced_connector():
    """The check above can fail: the package's old joint connector (two potentials, one flow)."""
    source = """
model OldFlange "A component with the connector the package had before issue 11"
  connector JointFlange "phi and w potentials, tau flow"
    Real phi(unit = "rad") "Angle";
    Real w(unit = "rad/s") "Angular velocity";
    flow Real tau(unit = "N.m") "Torque";
  end JointFlange;
  JointFlange flange "Flange";
  Real phi(start = 0, fixed = true) "Angle";
equation
  der(phi) = 1;
  flange.phi = phi;
  flange.w = 1;
end OldFlange;
"""
    with pytest.raises(rumoca.RumocaError, match=r"unbalanced.*MLS §9\.3\.1"):
        rumoca_model("OldFlange", source).structure()


@pytest.mark.parametrize("model", ["ReachingArm.MusculoskeletalArm", "ReachingArm.Examples.ClosedLoopReach"])
def test_rumoca_sees_the_initial_conditions_as_fixed(model):
    m = rumoca_model(model)
    assert sorted(v.name.rsplit(".", 1)[-1] for v in m.states) == ["omega", "theta"]
    assert all(v.fixed for v in m.states), [(v.name, v.fixed) for v in m.states]


INPUT = [30.0, 10.0, 25.0, 5.0, 40.0, 15.0, 20.0, 12.0, -5.0]
PLANT_UNDER_FIXED_INPUT = f"""
model PlantUnderFixedInput "The plant under a fixed input, moving at the start"
  ReachingArm.MusculoskeletalArm plant(abar = {{{", ".join(map(str, INPUT))}}}, omega0 = {{0.5, -1.0, 2.0}}) "Plant";
end PlantUnderFixedInput;
"""
OTHER_ARM_DAMPED_REACH = """
model OtherArmDampedReach "Table 4's virtual damper, short range, on an arm with other link data"
  extends ReachingArm.Examples.ClosedLoopReach(zeta = 1.0, ke = fill(5.0, 9), xd = {-0.2, 0.4},
    L = {0.32, 0.26, 0.15}, m = {2.0, 1.3, 0.35}, w52 = 0.05, r8 = 0.045);
end OtherArmDampedReach;
"""
RUMOCA_TOLERANCE = rumoca.SimConfig(solver="bdf", rtol=1e-10, atol=1e-12)


def _fmu_path(me: ModelExchange, u, times) -> np.ndarray:
    """States of the FMU integrated from its initial state (DOP853, 1e-12), at ``times``."""
    sol = solve_ivp(lambda t, x: me.derivatives(x, u), (0.0, times[-1]), me.initial_state(), method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=times)
    assert sol.success, sol.message
    return sol.y.T


def _compare(result, me: ModelExchange, u, outputs: list[str], prefix: str) -> dict[str, float]:
    """Largest differences, rumoca against the FMU, along rumoca's time points.

    ``prefix`` is where rumoca's result holds the FMU's outputs ("plant." in a harness);
    its states are those of ``plant.arm`` in both models. Outputs are compared where no
    muscle velocity is within 1e-6 m/s of 0: rumoca puts its points on the events, where c,
    hence damping and D, jumps and either side is right. Returns the largest state
    difference and, per output, the largest difference relative to the output's size.
    """
    times = np.asarray(result.time)
    ours = _fmu_path(me, u, times)
    theirs = np.column_stack([np.asarray(result[f"plant.arm.{s}[{i}]"]) for s in ("theta", "omega") for i in (1, 2, 3)])
    vm = np.column_stack([np.asarray(result[f"{prefix}vm[{i}]"]) for i in range(1, 10)])
    away = np.flatnonzero(np.abs(vm).min(axis=1) > 1e-6)
    assert len(away) > 0.7 * len(times)  # the events are few
    diff = {"states": float(np.abs(ours - theirs).max())}
    for name in outputs:
        mine = np.array([me.outputs(ours[i], u, [name])[name] for i in away])
        other = np.asarray(result[prefix + name])[away]
        diff[name] = float(np.abs(mine - other).max() / max(np.abs(other).max(), 1e-3))
    return diff


def test_rumoca_simulates_the_plant_as_the_fmu_does(plant_fmu):
    result = rumoca_model("PlantUnderFixedInput", PLANT_UNDER_FIXED_INPUT).simulate(
        t=(0.0, 0.5), dt=0.01, config=RUMOCA_TOLERANCE)
    with ModelExchange(plant_fmu, parameters={"omega0[1]": 0.5, "omega0[2]": -1.0, "omega0[3]": 2.0}) as me:
        diff = _compare(result, me, INPUT, ["x[1]", "x[2]", "F[5]", "F[9]", "lm[8]", "Ekin", "H[1,2]", "momentum[3]",
                                            "joints[3,1]", "origin[3,1]", "insertion[8,2]", "damping[4]",
                                            "D[1,1]", "D[1,2]", "D[2,2]"], "plant.")
    assert diff.pop("states") < 1e-7
    assert max(diff.values()) < 1e-6, diff


@pytest.mark.parametrize("model, source, parameters, t_end", [
    ("ReachingArm.Examples.ClosedLoopReach", None, {}, 1.0),
    ("OtherArmDampedReach", OTHER_ARM_DAMPED_REACH,
     {"zeta": 1.0, **{f"ke[{i}]": 5.0 for i in range(1, 10)}, "xd[1]": -0.2, "xd[2]": 0.4, "L[1]": 0.32,
      "L[2]": 0.26, "m[1]": 2.0, "m[2]": 1.3, "w52": 0.05, "r8": 0.045}, 2.0),
], ids=["middle range, ke = 25", "short range, damper, other arm"])
def test_rumoca_simulates_the_closed_loop_as_the_fmu_does(closed_loop_fmu, model, source, parameters, t_end):
    result = rumoca_model(model, source).simulate(t=(0.0, t_end), dt=0.01, config=RUMOCA_TOLERANCE)
    with ModelExchange(closed_loop_fmu, parameters=parameters) as me:
        diff = _compare(result, me, [], ["x[1]", "x[2]", "E", "abar[5]", "abarRaw[2]", "F[7]", "D[1,1]", "D[2,2]",
                                         "damping[2]", "origin[9,2]"], "")
    assert diff.pop("states") < 1e-7
    assert max(diff.values()) < 1e-6, diff
