"""Parameters the Modelica package adds to the paper's model (docs/model.md, sections 1 and 7).

- ``l0Scale``: the default rest lengths are ``l0Scale`` times each muscle's length at
  ``theta0``, in the plant and in the closed loop (same FMI name in both FMUs).
- Range of motion ``thetaMin``, ``thetaMax`` and maximum forces ``Fmax`` (data the FMUs
  carry for the host), and the optional joint limits ``kLimit``, ``dLimit`` (off by default).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from reacharm import compiler
from reacharm.engines.modelexchange import ModelExchange

L0 = [f"l0[{i}]" for i in range(1, 10)]


@pytest.fixture(scope="module")
def closed_loop_fmu():
    return compiler.ensure_fmu("ClosedLoopReach")


@pytest.fixture(scope="module", params=["MusculoskeletalArm", "ClosedLoopReach"])
def arm_fmu(request, plant_fmu, closed_loop_fmu):
    return {"MusculoskeletalArm": plant_fmu, "ClosedLoopReach": closed_loop_fmu}[request.param]


def _moving_point(me: ModelExchange):
    """A state away from rest (every muscle moves) and, for the plant, an input."""
    x = me.initial_state() + np.array([0.05, -0.08, 0.1, 0.7, -1.1, 1.6])
    return x, np.full(len(me.input_names), 20.0)


def test_l0_scale_scales_the_default_rest_lengths(arm_fmu):
    with ModelExchange(arm_fmu) as me:
        assert float(me.variables["l0Scale"].start) == 1.0
        assert float(me.variables["l0Scale"].min) > 0.0
        base = np.array(list(me.get_by_name(L0).values()))
        x, u = _moving_point(me)
        damping_base = np.array(list(me.outputs(x, u, [f"damping[{i}]" for i in range(1, 10)]).values()))
        me.reset({"l0Scale": 1.7})
        scaled = np.array(list(me.get_by_name(L0).values()))
        np.testing.assert_allclose(scaled, 1.7 * base, rtol=1e-15)
        # the dynamics use the scaled lengths: the same as setting l0 = 1.7 l0 by hand
        d_knob, y_knob = me.derivatives(x, u), me.outputs(x, u)
        me.reset(dict(zip(L0, 1.7 * base)))
        np.testing.assert_array_equal(me.derivatives(x, u), d_knob)
        assert me.outputs(x, u) == y_knob
        # c = 0.25/b or 2.25/b with b = 0.9 l0: the damping of a muscle changes with l0
        damping = np.array([y_knob[f"damping[{i}]"] for i in range(1, 10)])
        assert np.all(np.abs(damping - damping_base) > 1e-6 * np.abs(damping_base))


def test_a_rest_length_set_by_the_host_wins_over_the_scale(arm_fmu):
    with ModelExchange(arm_fmu, parameters={"l0Scale": 2.0, "l0[3]": 0.15}) as me:
        got = me.get_by_name(["l0[3]", "l0[4]"])
    with ModelExchange(arm_fmu) as me:
        default = me.get_by_name(["l0[4]"])["l0[4]"]
    assert got["l0[3]"] == 0.15
    assert got["l0[4]"] == pytest.approx(2.0 * default, rel=1e-15)


RANGE = [f"{n}[{i}]" for n in ("thetaMin", "thetaMax") for i in (1, 2, 3)]
FMAX = [f"Fmax[{i}]" for i in range(1, 10)]


def test_both_arm_fmus_carry_the_same_range_of_motion_and_forces(plant_fmu, closed_loop_fmu):
    starts = []
    for fmu in (plant_fmu, closed_loop_fmu):
        with ModelExchange(fmu) as me:
            starts.append({n: float(me.variables[n].start) for n in RANGE + FMAX + ["kLimit", "dLimit"]})
            theta0 = np.array(list(me.get_by_name([f"theta0[{i}]" for i in (1, 2, 3)]).values()))
    assert starts[0] == starts[1]
    s = starts[0]
    lo, hi = np.array([s[f"thetaMin[{i}]"] for i in (1, 2, 3)]), np.array([s[f"thetaMax[{i}]"] for i in (1, 2, 3)])
    assert np.all(lo < theta0) and np.all(theta0 < hi)  # the paper's start posture is a human one
    assert all(s[n] > 0 for n in FMAX) and s["kLimit"] == 0.0 and s["dLimit"] == 0.0


MIDDLE_KE5 = {**{f"ke[{i}]": 5.0 for i in range(1, 10)}, "xd[1]": -0.40, "xd[2]": 0.20}


def _reach(fmu, parameters, t_end=5.0):
    """The closed loop's states at 1 ms steps (DOP853, 1e-8) and its last outputs."""
    with ModelExchange(fmu, parameters=parameters) as me:
        sol = solve_ivp(lambda t, x: me.derivatives(x, []), (0.0, t_end), me.initial_state(), method="DOP853",
                        rtol=1e-8, atol=1e-10, t_eval=np.linspace(0.0, t_end, int(t_end * 1000) + 1))
        assert sol.success, sol.message
        lo = np.array(list(me.get_by_name(RANGE[:3]).values()))
        hi = np.array(list(me.get_by_name(RANGE[3:]).values()))
        last = me.outputs(sol.y[:, -1], [], ["x[1]", "x[2]"])
    theta = sol.y[:3]
    excursion = np.maximum(theta - hi[:, None], 0.0) + np.maximum(lo[:, None] - theta, 0.0)
    return theta, excursion, last


def test_joint_limits_push_a_reach_back_into_the_range_of_motion(closed_loop_fmu):
    """Middle range, ke = 5: the paper's arm bends the wrist to about -153 deg (83 deg past
    thetaMin[3] = -70 deg); with the optional limits every joint stays within a few degrees
    of its range and the reach still ends at the target."""
    theta, excursion, last = _reach(closed_loop_fmu, MIDDLE_KE5)
    assert np.degrees(theta[2, -1]) < -150.0
    assert np.degrees(excursion[2].max()) > 80.0

    theta, excursion, last = _reach(closed_loop_fmu, {**MIDDLE_KE5, "kLimit": 20.0, "dLimit": 1.0})
    assert np.degrees(excursion.max()) < 6.0
    assert -70.0 - 3.0 < np.degrees(theta[2, -1]) < 70.0
    assert np.hypot(last["x[1]"] + 0.40, last["x[2]"] - 0.20) < 5e-3


def test_the_joint_limit_torque_is_a_one_sided_spring_damper(closed_loop_fmu):
    """Outside the range the limits add H^-1 (-kLimit e - dLimit omega) to der(omega) (the
    controller's inputs do not depend on them), inside the range nothing."""
    k, d = 20.0, 1.5
    H = [f"H[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)]
    with ModelExchange(closed_loop_fmu) as off, ModelExchange(closed_loop_fmu, parameters={"kLimit": k, "dLimit": d}) as on:
        lo = np.array(list(on.get_by_name(RANGE[:3]).values()))
        hi = np.array(list(on.get_by_name(RANGE[3:]).values()))
        omega = np.array([0.4, -0.9, 1.3])
        inside = np.r_[off.initial_state()[:3], omega]
        np.testing.assert_array_equal(on.derivatives(inside, []), off.derivatives(inside, []))
        outside = np.r_[hi[0] + 0.2, lo[1] - 0.1, lo[2] - 0.5, omega]  # shoulder above, elbow and wrist below
        excess = np.array([0.2, -0.1, -0.5])
        h = np.array(list(off.outputs(outside, [], H).values())).reshape(3, 3)
        gained = on.derivatives(outside, []) - off.derivatives(outside, [])
    np.testing.assert_allclose(gained[:3], 0.0, atol=1e-15)  # der(theta) = omega either way
    np.testing.assert_allclose(h @ gained[3:], -k * excess - d * omega, rtol=1e-9, atol=1e-12)
