"""The Modelica package is standard Modelica with the same physics as before (issue 11).

1. Golden reference: ``tests/data/fmu_golden.json`` holds the derivatives and every output of
   the FMUs built before the package was restyled, at seeded random states and inputs and at
   several parameter sets (``tests/data/make_fmu_golden.py`` wrote it). The rebuilt FMUs must
   give the same numbers under the same names to 1e-12 relative. Every state, input, output
   and parameter name of the golden FMUs must still exist with the same meaning and default;
   value references may shift, because new outputs are added and outputs come before the
   parameters in the value-reference layout, and the closed-loop FMU gains the plant's
   parameters.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from reacharm import build
from reacharm.modelexchange import ModelExchange

GOLDEN = json.loads((Path(__file__).parent / "data" / "fmu_golden.json").read_text())
RTOL = 1e-12
ATOL = 1e-13  # floor for values that are 0 up to rounding (moment arms, forces at rest)


@pytest.fixture(scope="module")
def closed_loop_fmu() -> Path:
    return build.ensure_fmu("ClosedLoopReach")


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
            assert float(me.variables[name].start) == value, name


@pytest.mark.parametrize("model", ["MusculoskeletalArm", "ClosedLoopReach"])
def test_derivatives_and_outputs_match_the_golden_fmus(fmus, model):
    golden = GOLDEN[model]
    names = golden["outputs"]
    with ModelExchange(fmus[model]) as me:
        for case in golden["cases"]:
            me.reset(case["parameters"])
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
