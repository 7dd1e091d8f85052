"""The controller of Eq. (14)/(43), checked on the independent numpy reference arm.

These tests need no FMU: W, J, p, x, v come from ``tests/reference_arm.py`` at random
states around the paper's postures, exactly the quantities the FMU outputs.
"""

import numpy as np
import pytest

import reference_arm as ra
from reacharm.controllers import TaskSpaceController

RNG = np.random.default_rng(20240613)
TARGETS = [np.array([-0.20, 0.40]), np.array([-0.40, 0.20])]


def states(n=20):
    """Random postures (within +-0.6 rad of the start) and velocities (rad/s)."""
    for _ in range(n):
        theta = ra.DEFAULTS["theta0"] + RNG.uniform(-0.6, 0.6, 3)
        omega = RNG.normal(0.0, 1.5, 3)
        yield theta, omega


def plant_outputs(theta, omega):
    out = ra.outputs(theta, omega, np.zeros(9))
    return out["x"], out["v"], out["J"], out["W"], out["p"], out


@pytest.mark.parametrize("ke", [5.0, 25.0, tuple(np.linspace(2.0, 40.0, 9))])
def test_null_space_term_gives_no_joint_torque(ke):
    """Wbar (I - Wbar^+ Wbar) ke = 0: internal forces do not move the joints (Eq. 4)."""
    c = TaskSpaceController(k=10.0, ke=ke)
    for theta, omega in states():
        x, v, J, W, p, _ = plant_outputs(theta, omega)
        _, internal = c.terms(x, v, J, W, p, TARGETS[0])
        torque = (W * p) @ internal
        assert np.abs(torque).max() <= 1e-12 * max(1.0, np.abs(internal).max())
        assert np.abs(internal).max() > 0.1  # the term itself is not trivially zero


@pytest.mark.parametrize("target", TARGETS)
def test_spring_term_is_the_transposed_jacobian_force(target):
    """W P abar_spring = -J^T k dx exactly (Eq. 14 with zeta = 0)."""
    c = TaskSpaceController(k=10.0, ke=25.0)
    for theta, omega in states():
        x, v, J, W, p, _ = plant_outputs(theta, omega)
        spring, _ = c.terms(x, v, J, W, p, target)
        np.testing.assert_allclose((W * p) @ spring, -J.T @ (10.0 * (x - target)), rtol=1e-10, atol=1e-12)


def test_damper_opposes_velocity():
    """Eq. (43) with the sign of Eq. (44): W P abar = -J^T (k dx + zeta sqrt(k) xdot)."""
    k, zeta = 10.0, 1.0
    c = TaskSpaceController(k=k, ke=5.0, zeta=zeta)
    for theta, omega in states():
        x, v, J, W, p, _ = plant_outputs(theta, omega)
        abar = c.unsaturated(x, v, J, W, p, TARGETS[1])
        np.testing.assert_allclose((W * p) @ abar, -J.T @ (k * (x - TARGETS[1]) + zeta * np.sqrt(k) * v),
                                   rtol=1e-10, atol=1e-12)
        # the damper's part of the controller output, measured as the difference to the same
        # controller without it, does the negative work -zeta sqrt(k) |xdot|^2 on the joints
        damper = abar - TaskSpaceController(k=k, ke=5.0, zeta=0.0).unsaturated(x, v, J, W, p, TARGETS[1])
        power = omega @ ((W * p) @ damper)
        assert power == pytest.approx(-zeta * np.sqrt(k) * (v @ v), rel=1e-9, abs=1e-12)
        assert power < 0.0


def test_fast_path_equals_the_literal_pseudo_inverse_form():
    for ke in (5.0, tuple(RNG.uniform(0, 30, 9))):
        c = TaskSpaceController(k=7.5, ke=ke, zeta=0.6)
        for theta, omega in states(10):
            x, v, J, W, p, _ = plant_outputs(theta, omega)
            spring, internal = c.terms(x, v, J, W, p, TARGETS[0])
            np.testing.assert_allclose(c.unsaturated(x, v, J, W, p, TARGETS[0]), spring + internal,
                                       rtol=1e-10, atol=1e-10)


def test_saturation_keeps_inputs_non_negative():
    c = TaskSpaceController(k=10.0, ke=5.0)
    seen_negative = False
    for theta, omega in states(40):
        x, v, J, W, p, _ = plant_outputs(theta, omega)
        raw = c.unsaturated(x, v, J, W, p, TARGETS[1])
        abar = c(x, v, J, W, p, TARGETS[1])
        seen_negative |= bool((raw < 0).any())
        assert (abar >= 0).all()
        np.testing.assert_array_equal(abar, np.maximum(raw, 0.0))
    assert seen_negative, "the sample never exercised the saturation"


def test_closed_loop_torque_is_eq16():
    """Unsaturated, the arm's tau = W F is the spring plus the muscle damping of Eq. (16)."""
    k = 10.0
    c = TaskSpaceController(k=k, ke=25.0)
    for theta, omega in states():
        x, v, J, W, p, _ = plant_outputs(theta, omega)
        abar = c.unsaturated(x, v, J, W, p, TARGETS[0])
        if abar.min() < 0:
            continue
        out = ra.outputs(theta, omega, abar)
        vm = out["vm"]
        b = 0.9 * ra.DEFAULTS["l0"]
        cc = np.where(vm >= 0, 0.25 / b, 2.25 / b)
        damping = (W * p) @ ((abar * cc + ra.DEFAULTS["c0"]) * vm)
        np.testing.assert_allclose(out["tau"], -J.T @ (k * (x - TARGETS[0])) - damping, rtol=1e-9, atol=1e-12)


def test_agrees_with_the_scipy_baseline_controller():
    """Same input as the independent implementation in bench/scipy_closed_loop.py."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "scipy_closed_loop", Path(__file__).resolve().parents[1] / "bench" / "scipy_closed_loop.py")
    base = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(base)
    for zeta in (0.0, 1.0):
        c = TaskSpaceController(k=10.0, ke=15.0, zeta=zeta)
        for theta, omega in states(10):
            x, v, J, W, p, _ = plant_outputs(theta, omega)
            np.testing.assert_allclose(c(x, v, J, W, p, TARGETS[1]),
                                       base.controller(theta, omega, TARGETS[1], k=10.0, ke=15.0, zeta=zeta),
                                       rtol=1e-9, atol=1e-9)


def test_gains_are_validated():
    with pytest.raises(ValueError, match="k must be a positive"):
        TaskSpaceController(k=0.0)
    with pytest.raises(ValueError, match="zeta"):
        TaskSpaceController(zeta=-1.0)
    with pytest.raises(ValueError, match="9-vector"):
        TaskSpaceController(ke=(1.0, 2.0))
    c = TaskSpaceController(ke=[3.0] * 9)
    assert c.ke == (3.0,) * 9
    np.testing.assert_array_equal(TaskSpaceController(ke=3.0).ke_vector, np.full(9, 3.0))
