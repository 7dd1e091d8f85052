"""The controller FMU: ReachingArm.Controllers.TaskSpaceController through the FMU pipeline.

A block without states whose inputs are the plant FMU's outputs under the same names, so an
SSP system wires the two name to name. It must compute what the Python controller computes
(Eq. 14/43, then the clamp of Fig. 3) at any plant state, with exact directional derivatives.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from reacharm import compiler
from reacharm.controllers import TaskSpaceController
from reacharm.engines.modelexchange import ModelExchange
from test_fmi_zero_states import test_checkers_accept_it as checkers_accept

SIGNALS = {"x": (2,), "v": (2,), "J": (2, 3), "W": (3, 9), "p": (9,)}


def scalar_names(name: str, shape: tuple[int, ...]) -> list[str]:
    if len(shape) == 1:
        return [f"{name}[{i + 1}]" for i in range(shape[0])]
    return [f"{name}[{i + 1},{j + 1}]" for i in range(shape[0]) for j in range(shape[1])]


INPUTS = [n for name, shape in SIGNALS.items() for n in scalar_names(name, shape)]
ABAR = scalar_names("abar", (9,))
ABAR_RAW = scalar_names("abarRaw", (9,))


@pytest.fixture(scope="module")
def controller_fmu() -> Path:
    return compiler.ensure_fmu("TaskSpaceController")


def test_checkers_accept_it(controller_fmu: Path) -> None:
    checkers_accept(controller_fmu)  # fmpy's validate_fmu and fmutool -check


def test_interface_is_the_plant_outputs_in_and_abar_out(controller_fmu: Path, plant_fmu: Path) -> None:
    md = read_model_description(str(controller_fmu))
    plant = {v.name: v for v in read_model_description(str(plant_fmu)).modelVariables}
    assert md.fmiVersion == "2.0" and md.modelExchange and md.coSimulation
    assert md.numberOfContinuousStates == 0
    assert md.coSimulation.providesDirectionalDerivative and md.modelExchange.providesDirectionalDerivative
    by_kind = {kind: [v for v in md.modelVariables if v.causality == kind] for kind in ("input", "output", "parameter")}
    assert sorted(v.name for v in by_kind["input"]) == sorted(INPUTS)
    for v in by_kind["input"]:  # what the plant outputs under this name, in the same unit
        assert plant[v.name].causality == "output" and plant[v.name].unit == v.unit, v.name
    assert [v.name for v in by_kind["output"]] == ABAR + ABAR_RAW
    assert all(v.unit == "N" for v in by_kind["output"])
    assert {v.name for v in by_kind["parameter"]} == {"xd[1]", "xd[2]", "k", "zeta", "mRef", *scalar_names("ke", (9,))}
    assert plant["abar[1]"].causality == "input"


def test_model_structure_is_complete(controller_fmu: Path) -> None:
    md = read_model_description(str(controller_fmu))
    inputs = set(INPUTS)
    assert [u.variable.name for u in md.outputs] == ABAR + ABAR_RAW
    assert [u.variable.name for u in md.initialUnknowns] == ABAR + ABAR_RAW
    assert md.derivatives == []
    for u in md.outputs:  # the spring term needs the end point and the Jacobian, the damper v
        deps = {d.name for d in u.dependencies}
        assert deps <= inputs and {"x[1]", "x[2]", "v[1]", "J[1,1]", "W[1,1]", "p[1]"} <= deps, u.variable.name
    for u in md.initialUnknowns:
        deps = {d.name for d in u.dependencies}
        assert {"k", "zeta", "xd[1]", "ke[1]"} <= deps, u.variable.name


def random_plant_states(plant_fmu: Path, n: int, seed: int) -> list[dict[str, np.ndarray]]:
    """The plant's x, v, J, W, p at n random postures and joint velocities."""
    rng = np.random.default_rng(seed)
    states = []
    with ModelExchange(plant_fmu, instance_name="plant_states") as me:
        for _ in range(n):
            theta = rng.uniform([0.3, 0.3, 0.2], [1.5, 2.0, 0.9])
            omega = rng.uniform(-2.0, 2.0, 3)
            y = me.outputs(np.concatenate([theta, omega]), np.zeros(9))
            states.append({name: np.array([y[s] for s in scalar_names(name, shape)]).reshape(shape)
                           for name, shape in SIGNALS.items()})
    return states


def random_gains(rng: np.random.Generator) -> dict:
    return {"k": float(rng.uniform(5, 30)), "ke": tuple(rng.uniform(0.0, 40.0, 9)),
            "zeta": float(rng.uniform(0.0, 2.0)), "xd": rng.uniform([-0.5, 0.1], [0.2, 0.6])}


def controller_instance(controller_fmu: Path, gains: dict) -> ModelExchange:
    parameters = {"k": gains["k"], "zeta": gains["zeta"], "xd[1]": gains["xd"][0], "xd[2]": gains["xd"][1]}
    parameters.update({f"ke[{i + 1}]": v for i, v in enumerate(gains["ke"])})
    return ModelExchange(controller_fmu, parameters=parameters, instance_name="controller")


def as_inputs(state: dict[str, np.ndarray]) -> dict[str, float]:
    return {s: float(v) for name, shape in SIGNALS.items() for s, v in zip(scalar_names(name, shape),
                                                                            state[name].ravel())}


def test_abar_equals_the_python_controller_at_random_plant_states(controller_fmu: Path, plant_fmu: Path) -> None:
    rng = np.random.default_rng(14)
    clamped = 0
    for state in random_plant_states(plant_fmu, 20, seed=1):
        gains = random_gains(rng)
        python = TaskSpaceController(k=gains["k"], ke=gains["ke"], zeta=gains["zeta"])
        raw = python.unsaturated(state["x"], state["v"], state["J"], state["W"], state["p"], gains["xd"])
        with controller_instance(controller_fmu, gains) as me:
            inputs = as_inputs(state)
            u = np.array([inputs[n] for n in me.input_names])
            y = me.outputs(np.zeros(0), u)
        scale = np.max(np.abs(raw))
        np.testing.assert_allclose([y[n] for n in ABAR_RAW], raw, rtol=1e-10, atol=1e-10 * scale)
        np.testing.assert_allclose([y[n] for n in ABAR], np.maximum(raw, 0.0), rtol=1e-10, atol=1e-10 * scale)
        clamped += int(np.sum(raw < 0))
    assert clamped > 0  # the clamp was exercised


def test_directional_derivatives_are_the_python_controllers_rate(controller_fmu: Path, plant_fmu: Path) -> None:
    """d(abarRaw) along a motion (dx = v, dv = a, dJ, dW, dp) equals TaskSpaceController.rate."""
    rng = np.random.default_rng(3)
    for state in random_plant_states(plant_fmu, 5, seed=2):
        gains = random_gains(rng)
        python = TaskSpaceController(k=gains["k"], ke=gains["ke"], zeta=gains["zeta"])
        a, dJ, dW, dp = rng.normal(size=2), rng.normal(size=(2, 3)), 0.01 * rng.normal(size=(3, 9)), 0.1 * rng.normal(size=9)
        _, solved = python.solve(state["x"], state["v"], state["J"], state["W"], state["p"], gains["xd"])
        rate = python.rate(solved, state["v"], state["J"], state["W"], state["p"], a, dJ, dW, dp)
        seed = as_inputs({"x": state["v"], "v": a, "J": dJ, "W": dW, "p": dp})
        with controller_instance(controller_fmu, gains) as me:
            inputs = as_inputs(state)
            jac = me.jacobian(np.zeros(0), np.array([inputs[n] for n in me.input_names]), ABAR_RAW, me.input_names)
        along = jac @ np.array([seed[n] for n in me.input_names])
        np.testing.assert_allclose(along, rate, rtol=1e-9, atol=1e-9 * np.max(np.abs(rate)))


def test_before_any_plant_output_abar_is_ke(controller_fmu: Path) -> None:
    """fmpy.ssp steps the controller once with every input 0: Wbar = 0, whose pseudo-inverse is 0."""
    gains = {"k": 10.0, "ke": tuple(float(i) for i in range(1, 10)), "zeta": 1.0, "xd": np.array([-0.4, 0.2])}
    with controller_instance(controller_fmu, gains) as me:
        y = me.outputs(np.zeros(0), np.zeros(len(me.input_names)))
    assert [y[n] for n in ABAR] == list(gains["ke"])
