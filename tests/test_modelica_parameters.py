"""Parameters the Modelica package adds to the paper's model (docs/model.md, sections 1 and 7).

- ``l0Scale``: the default rest lengths are ``l0Scale`` times each muscle's length at
  ``theta0``, in the plant and in the closed loop (same FMI name in both FMUs).
"""

from __future__ import annotations

import numpy as np
import pytest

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
