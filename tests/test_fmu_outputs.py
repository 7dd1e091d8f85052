"""The physics outputs both FMUs give the Python side, against an independent derivation.

H, momentum, joints, origin/insertion, damping and D of ``MusculoskeletalArm.fmu`` are
checked against ``tests/reference_arm.py`` (numpy from the paper, sharing nothing with the
Modelica but parameter values), at random states and inputs and at parameter sets that move
every link and attachment value. ``ClosedLoopReach.fmu`` must give every plant output, and
take every plant parameter, under the plant's names: its outputs are compared with the
plant FMU's at the same state and the controller's abar.
"""

from __future__ import annotations

import numpy as np
import pytest

import reference_arm as ref
from test_fmu_model import fmu_parameters, random_points
from reacharm import compiler
from reacharm.engines.modelexchange import ModelExchange
from reacharm.engines.session import read_description

NEW_OUTPUTS = {  # name: (shape, unit)
    "H": ((3, 3), "kg.m2"),
    "momentum": ((3,), "N.m.s"),
    "joints": ((4, 2), "m"),
    "origin": ((9, 2), "m"),
    "insertion": ((9, 2), "m"),
    "damping": ((9,), "N.s/m"),
    "D": ((2, 2), "N.s/m"),
}
PLANT_OUTPUTS = ("x", "v", "J", "W", "p", "lm", "vm", "F", "tau", "Ekin", *NEW_OUTPUTS)

# every value of Tables 1 and 2 moved by its own factor: a value wired to the wrong place shows
_RNG = np.random.default_rng(7)
_TABLES = ("L", "m", "Ic", "lg", "r1", "s1", "r2", "s2", "r3", "s3", "r4", "s4", "w51", "w52",
           "w61", "w62", "r7", "s7", "r8", "s8", "w91", "w92")
MOVED_ARM = ref.params(**{k: np.asarray(ref.DEFAULTS[k]) * _RNG.uniform(0.85, 1.15, np.shape(ref.DEFAULTS[k]))
                          for k in _TABLES}, c0=0.35, l0=1.1 * ref.DEFAULTS["l0"])


def array(y: dict, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """An FMU output as an array, from its scalars NAME[i] / NAME[i,j]."""
    if len(shape) == 1:
        return np.array([y[f"{name}[{i + 1}]"] for i in range(shape[0])])
    return np.array([[y[f"{name}[{i + 1},{j + 1}]"] for j in range(shape[1])] for i in range(shape[0])])


@pytest.fixture(scope="module")
def closed_loop_fmu():
    return compiler.ensure_fmu("ClosedLoopReach")


@pytest.fixture(scope="module", params=["default", "moved"])
def arm(request, plant_fmu):
    """(reference parameters, plant ModelExchange set to them)."""
    prm = ref.params() if request.param == "default" else MOVED_ARM
    with ModelExchange(plant_fmu, parameters=fmu_parameters(prm)) as me:
        yield prm, me


def evaluate(me, theta, omega, abar):
    y = me.outputs(np.r_[theta, omega], abar)
    return {name: array(y, name, shape) if shape else y[name] for name, shape in
            [(n, NEW_OUTPUTS[n][0]) for n in NEW_OUTPUTS] + [("lm", (9,)), ("x", (2,)), ("vm", (9,)),
                                                             ("J", (2, 3)), ("W", (3, 9)), ("p", (9,))]}


@pytest.mark.parametrize("fmu", ["plant", "closed loop"])
def test_new_outputs_are_declared_with_units_and_descriptions(plant_fmu, closed_loop_fmu, fmu):
    md = read_description(plant_fmu if fmu == "plant" else closed_loop_fmu)
    by = {v.name: v for v in md.modelVariables}
    for name, (shape, unit) in NEW_OUTPUTS.items():
        scalars = [f"{name}[{i + 1}]" for i in range(shape[0])] if len(shape) == 1 else [
            f"{name}[{i + 1},{j + 1}]" for i in range(shape[0]) for j in range(shape[1])]
        for s in scalars:
            assert s in by, s
            assert by[s].causality == "output" and by[s].unit == unit and by[s].description, s


def test_inertia_matrix_and_momentum(arm):
    prm, me = arm
    for theta, omega, abar in random_points(15, seed=31):
        y = evaluate(me, theta, omega, abar)
        H = ref.inertia_matrix(theta, prm)
        np.testing.assert_allclose(y["H"], H, rtol=1e-12, atol=1e-15)
        np.testing.assert_array_equal(y["H"], y["H"].T)
        assert np.linalg.eigvalsh(y["H"]).min() > 0
        np.testing.assert_allclose(y["momentum"], H @ omega, rtol=1e-12, atol=1e-14)


def test_joints_are_the_forward_kinematics(arm):
    prm, me = arm
    for theta, omega, abar in random_points(15, seed=32):
        y = evaluate(me, theta, omega, abar)
        np.testing.assert_allclose(y["joints"], ref.joint_positions(theta, prm), rtol=0, atol=1e-15)
        np.testing.assert_array_equal(y["joints"][3], y["x"])
        np.testing.assert_allclose(y["joints"][3], ref.end_point(theta, prm), rtol=0, atol=1e-15)
        links = np.linalg.norm(np.diff(y["joints"], axis=0), axis=1)
        np.testing.assert_allclose(links, prm["L"], rtol=1e-14)


def test_muscle_attachments_span_the_muscle_lengths(arm):
    prm, me = arm
    for theta, omega, abar in random_points(15, seed=33):
        y = evaluate(me, theta, omega, abar)
        origin, insertion = ref.attachment_points(theta, prm)
        np.testing.assert_allclose(y["origin"], origin, rtol=0, atol=1e-15)
        np.testing.assert_allclose(y["insertion"], insertion, rtol=0, atol=1e-15)
        span = np.linalg.norm(y["insertion"] - y["origin"], axis=1)
        np.testing.assert_allclose(span, y["lm"], rtol=1e-14)
        np.testing.assert_allclose(span, ref.muscle_lengths(theta, prm), rtol=1e-14)


def test_attachments_sit_on_their_links(arm):
    """Each attachment lies on the line of its link through the joint, at its Table 2 distance."""
    prm, me = arm
    theta = ref.DEFAULTS["theta0"] + np.array([0.2, -0.3, 0.25])
    y = evaluate(me, theta, np.zeros(3), np.zeros(9))
    S, E, Wr, _ = y["joints"]
    phi = np.cumsum(theta)
    up, fore, hand = (np.array([np.cos(a), np.sin(a)]) for a in phi)
    ex = np.array([1.0, 0.0])
    # (muscle, point, joint, direction along the link, signed distance)
    where = [(1, "origin", S, ex, -prm["r1"]), (2, "origin", S, ex, prm["r2"]), (1, "insertion", S, up, prm["s1"]),
             (3, "origin", E, up, -prm["s3"]), (3, "insertion", E, fore, prm["r3"]),
             (4, "insertion", E, fore, -prm["r4"]), (5, "origin", S, ex, -prm["w51"]),
             (5, "insertion", E, fore, prm["w52"]), (6, "origin", S, ex, prm["w61"]),
             (6, "insertion", E, fore, -prm["w62"]), (7, "origin", Wr, fore, -prm["s7"]),
             (8, "insertion", Wr, hand, -prm["r8"]), (9, "origin", E, up, -prm["w91"]),
             (9, "insertion", Wr, hand, prm["w92"])]
    for muscle, point, joint, direction, distance in where:
        np.testing.assert_allclose(y[point][muscle - 1], joint + distance * direction, atol=1e-15,
                                   err_msg=f"{point} of l{muscle}")


def test_damping_coefficients_and_end_point_damping_matrix(arm):
    prm, me = arm
    for theta, omega, abar in random_points(20, seed=34):
        y = evaluate(me, theta, omega, abar)
        np.testing.assert_allclose(y["damping"], ref.damping_coefficients(abar, y["vm"], prm), rtol=1e-12)
        D = y["D"]
        np.testing.assert_allclose(D, ref.damping_matrix(theta, omega, abar, prm), rtol=1e-12,
                                   atol=1e-13 * np.abs(D).max())
        assert D[0, 1] == D[1, 0]
        assert np.linalg.eigvalsh(D).min() > 0  # c0 > 0 and W of full row rank
        # F_D = -D xdot dissipates what the joint damping dissipates at theta_dot = J+ xdot
        K = (y["W"] * y["damping"]) @ y["W"].T
        xdot = np.array([0.3, -0.2])
        thdot = np.linalg.pinv(y["J"]) @ xdot
        assert xdot @ D @ xdot == pytest.approx(thdot @ K @ thdot, rel=1e-12)


def test_damping_picks_the_branch_of_c_and_clamps_the_input(plant_fmu):
    """At rest with abar = 0 only c0 damps; lengthening (vm < 0) damps 9x more per unit abar than shortening."""
    with ModelExchange(plant_fmu) as me:
        x0 = me.initial_state()
        y = evaluate(me, x0[:3], np.zeros(3), -np.ones(9))
        np.testing.assert_array_equal(y["damping"], np.full(9, ref.DEFAULTS["c0"]))
        omega = np.array([0.0, 0.0, 1e-3])  # l7 shortens (vm > 0), l8 lengthens
        y = evaluate(me, x0[:3], omega, np.full(9, 10.0))
        y0 = evaluate(me, x0[:3], omega, np.zeros(9))
        vm, b = y["vm"], 0.9 * ref.DEFAULTS["l0"]
        assert vm[6] > 0 > vm[7]
        per_newton = (y["damping"] - y0["damping"]) / (10.0 * y["p"])
        np.testing.assert_allclose(per_newton[6:8], [0.25 / b[6], 2.25 / b[7]], rtol=1e-12)


# ------------------------------------------------------------------ the closed loop


def test_closed_loop_takes_every_plant_parameter(plant_fmu, closed_loop_fmu):
    plant = {v.name: v for v in read_description(plant_fmu).modelVariables if v.causality == "parameter"}
    loop = {v.name: v for v in read_description(closed_loop_fmu).modelVariables if v.causality == "parameter"}
    missing = sorted(set(plant) - set(loop))
    assert not missing, missing
    for name, v in plant.items():
        assert float(loop[name].start) == float(v.start) and loop[name].unit == v.unit, name


@pytest.mark.parametrize("arm_prm", [ref.params(), MOVED_ARM], ids=["default", "moved"])
def test_closed_loop_outputs_are_the_plant_outputs(plant_fmu, closed_loop_fmu, arm_prm):
    arm_values = {k: v for k, v in fmu_parameters(arm_prm).items() if not k.startswith("theta0")}
    controller = {"k": 12.0, "zeta": 1.0, "xd[1]": -0.2, "xd[2]": 0.4, **{f"ke[{i}]": 5.0 + i for i in range(1, 10)}}
    with ModelExchange(closed_loop_fmu, parameters={**arm_values, **controller}) as loop, \
            ModelExchange(plant_fmu, parameters=arm_values) as plant:
        names = [n for n in plant.output_names]
        assert set(names) <= set(loop.output_names)
        for theta, omega, _ in random_points(10, seed=35):
            x = np.r_[theta, omega]
            y_loop = loop.outputs(x, [])
            abar = [y_loop[f"abar[{i}]"] for i in range(1, 10)]
            y_plant = plant.outputs(x, abar)
            for n in names:
                assert y_loop[n] == pytest.approx(y_plant[n], rel=1e-13, abs=1e-15), n
            np.testing.assert_allclose(loop.derivatives(x, []), plant.derivatives(x, abar), rtol=1e-13, atol=1e-13)
            assert y_loop["E"] == pytest.approx(
                y_plant["Ekin"] + 0.5 * 12.0 * ((y_plant["x[1]"] + 0.2) ** 2 + (y_plant["x[2]"] - 0.4) ** 2), rel=1e-13)


@pytest.mark.parametrize("theta", [[0.0, 0.0, 0.0], [0.7, 0.0, 0.0], [-0.4, 0.0, 0.0]])
def test_damping_matrix_stays_finite_where_the_links_are_aligned(plant_fmu, theta):
    """J has rank 1 there: D is the Moore-Penrose one, as numpy's pinv gives, and no output is NaN
    (the FMU refuses to return a NaN, so a NaN D would stop every simulation of a stretched arm)."""
    theta, omega, abar = np.array(theta), np.array([0.1, -0.2, 0.3]), np.full(9, 10.0)
    with ModelExchange(plant_fmu) as me:
        y = me.outputs(np.r_[theta, omega], abar)
        assert all(np.isfinite(v) for v in y.values())
        D = array(y, "D", (2, 2))
    np.testing.assert_allclose(D, ref.damping_matrix(theta, omega, abar), rtol=1e-12, atol=1e-14)


def test_fmu_engine_runs_an_arm_with_other_link_data(plant_fmu, closed_loop_fmu):
    """Link and attachment overrides, which the closed-loop FMU could not take before, act in
    the fmu engine as in the python engine (up to the python engine's zero-order hold)."""
    from reacharm.controllers import TaskSpaceController
    from reacharm.engines.cosim import CosimEngine as Plant
    from reacharm.engines.fmu_loop import FmuLoopEngine as ClosedLoopPlant

    parameters = {"L[1]": 0.32, "m[2]": 1.4, "w52": 0.05, "s7": 0.2}
    c = TaskSpaceController(k=10.0, ke=20.0, zeta=0.0)
    with ClosedLoopPlant(closed_loop_fmu, plant_fmu) as fmu_engine, Plant(plant_fmu) as python_engine:
        fmu_engine.check_parameters(parameters)
        a = fmu_engine.run((-0.20, 0.40), c, t_end=2.0, parameters=parameters)
        b = python_engine.run((-0.20, 0.40), c, t_end=2.0, parameters=parameters)
        default = fmu_engine.run((-0.20, 0.40), c, t_end=2.0)
    between = np.linalg.norm(a.x - b.x, axis=1).max()
    assert between < 1e-3
    assert np.linalg.norm(a.x - default.x, axis=1).max() > 10 * between
