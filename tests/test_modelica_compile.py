"""What the Modelica front end accepts beyond plain pymoca 0.12: signal connectors, functions.

pymoca 0.12 loses every component whose type is a short-class signal connector
(``connector RealInput = input Real``) and names the casadi Function of a Modelica function
after its dotted qualified name, which casadi 3.7 refuses. ``modelica_compile.frontend`` works around
both; these small packages fail without the workarounds.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from reacharm.compiler import modelica_compile as mc

PACKAGE = {
    "package.mo": 'within;\npackage Sig "Signals"\nend Sig;\n',
    "package.order": "RealInput\nRealOutput\nhalfSquare\nGain\nTop\n",
    "RealInput.mo": 'within Sig;\nconnector RealInput = input Real "\'input Real\' as connector";\n',
    "RealOutput.mo": 'within Sig;\nconnector RealOutput = output Real "\'output Real\' as connector";\n',
    "halfSquare.mo": ('within Sig;\nfunction halfSquare "u^2/2"\n  input Real u "Argument";\n'
                      '  output Real y "Value";\nalgorithm\n  y := 0.5*u^2;\nend halfSquare;\n'),
    "Gain.mo": ('within Sig;\nblock Gain "y = k u"\n  parameter Real k(unit = "1") = 2 "Gain";\n'
                '  Sig.RealInput u(unit = "m") "Input";\n  Sig.RealOutput y(unit = "m") "Output";\n'
                'equation\n  y = k*u;\nend Gain;\n'),
    "Top.mo": ('within Sig;\nmodel Top "Two gains in a row and a state"\n'
               '  parameter Real k2(unit = "1") = 3 "Second gain";\n'
               '  Sig.RealInput u[2](each unit = "m") "Inputs";\n  Sig.RealOutput y(unit = "m") "Output";\n'
               '  Sig.RealOutput e(unit = "m2") "Energy-like output";\n'
               '  Real s(start = 1, fixed = true, unit = "m") "State";\n'
               '  Sig.Gain g1 "First gain";\n  Sig.Gain g2(k = k2) "Second gain";\n'
               'equation\n  connect(u[2], g1.u);\n  connect(g1.y, g2.u);\n  connect(g2.y, y);\n'
               '  der(s) = u[1] - s;\n  e = Sig.halfSquare(s);\nend Top;\n'),
}


@pytest.fixture
def package(tmp_path) -> Path:
    root = tmp_path / "Sig"
    root.mkdir()
    for name, text in PACKAGE.items():
        (root / name).write_text(text)
    return tmp_path


def test_signal_connectors_and_a_packaged_function_compile(package):
    flat, tree = mc.flatten(package, "Sig.Top")
    cm = mc.causalise(flat, tree, "Sig.Top")
    assert cm.input_names == ["u[1]", "u[2]"]
    assert cm.output_names == ["y", "e"]
    assert cm.state_names == ["s"]
    assert cm.units["u[1]"] == "m" and cm.units["y"] == "m"
    f = ca.Function("f", [cm.x, cm.u, cm.p], [cm.xdot, cm.y])
    xdot, y = (np.array(v).ravel() for v in f([0.5], [2.0, 0.25], cm.parameter_values))
    np.testing.assert_allclose(xdot, [1.5])
    np.testing.assert_allclose(y, [2 * 3 * 0.25, 0.5 * 0.5**2])  # k2 = 3 reaches the second gain


def test_signal_connector_qualified_names_come_from_the_within_clause():
    text = 'within A.B;\nconnector RealInput = input Real "in";\n'
    assert mc.frontend._signal_connectors(text) == {"A.B.RealInput": "input"}
    assert mc.frontend._signal_connectors("connector RealOutput = output Real;\n") == {"RealOutput": "output"}
    assert mc.frontend._signal_connectors("connector Pin\n  Real v;\n  flow Real i;\nend Pin;\n") == {}


DEFAULTS = {
    "package.mo": 'within;\npackage Def "Defaults from a record"\nend Def;\n',
    "package.order": "Data\nTop\n",
    "Data.mo": ('within Def;\nrecord Data "Defaults"\n  parameter Real L[2](each unit = "m") = {0.3, 0.2} "Lengths";\n'
                '  parameter Real c(unit = "1") = 4 "Factor";\nend Data;\n'),
    "Top.mo": ('within Def;\nmodel Top "Parameters whose defaults come from the record"\n'
               '  parameter Real L[2](each unit = "m", each min = 0) = data.L "Lengths";\n'
               '  parameter Real c(unit = "1") = data.c "Factor";\n'
               '  parameter Real l(unit = "m") = c*L[1] "Bound to other parameters";\n'
               '  output Real y(unit = "m") "Output";\nprotected\n'
               '  parameter Def.Data data "Defaults";\nequation\n  y = l + L[2];\nend Top;\n'),
}


def test_a_parameter_bound_to_a_constant_is_free_with_that_value(tmp_path):
    """``L = data.L`` (the defaults record) gives a free FMU parameter with the record's value;
    ``l = c*L[1]`` stays bound, computed from the others unless set."""
    root = tmp_path / "Def"
    root.mkdir()
    for name, text in DEFAULTS.items():
        (root / name).write_text(text)
    flat, tree = mc.flatten(tmp_path, "Def.Top")
    cm = mc.causalise(flat, tree, "Def.Top")
    assert cm.parameter_names == ["L[1]", "L[2]", "c", "l"]
    assert cm.parameter_values == [0.3, 0.2, 4.0, 4.0 * 0.3]
    assert [cm.parameter_names[i] for i in cm.bound] == ["l"]
    assert cm.computed_from == {"l": ("L[1]", "c")} and cm.bounds["L[1]"] == (0.0, None)


NESTED = {
    "package.mo": 'within;\npackage Nest "Modifiers that name the component\'s own parameters"\nend Nest;\n',
    "package.order": "Inner\nMid\nTop\n",
    "Inner.mo": ('within Nest;\nmodel Inner "A parameter vector and a scalar"\n'
                 '  parameter Real L[3](each unit = "m") = {1, 1, 1} "Lengths";\n'
                 '  parameter Real a(unit = "m") = 1 "Scalar";\n'
                 '  parameter Real b(unit = "m") = 0.9*a "Bound inside the component";\n'
                 '  output Real y[3](each unit = "m") "Lengths";\n  output Real z(unit = "m") "a and b";\n'
                 'equation\n  y = L;\n  z = a + 1000*b;\nend Inner;\n'),
    "Mid.mo": ('within Nest;\nmodel Mid "Passes its parameters on, under the same names"\n'
               '  parameter Real L[3](each unit = "m") = {2, 2, 2} "Lengths";\n'
               '  parameter Real a(unit = "m") = 2 "Scalar";\n'
               '  Nest.Inner sub(L = L, a = a) "Inner";\n'
               '  output Real y[3](each unit = "m") "Lengths";\n  output Real z(unit = "m") "a and b";\n'
               'equation\n  y = sub.y;\n  z = sub.z;\nend Mid;\n'),
    "Top.mo": ('within Nest;\nmodel Top "Same-named and indexed modifiers, two levels deep"\n'
               '  parameter Real L[3](each unit = "m") = {3, 4, 5} "Lengths";\n'
               '  Nest.Mid mid(L = L, a = L[3]) "Two levels";\n  Nest.Inner c(L = L, a = L[2]) "One level";\n'
               '  output Real y[3](each unit = "m") "Lengths, two levels down";\n'
               '  output Real z(unit = "m") "a and b, two levels down";\n  output Real zc(unit = "m") "a and b, one level down";\n'
               'equation\n  y = mid.y;\n  z = mid.z;\n  zc = c.z;\nend Top;\n'),
}


def test_same_named_and_indexed_modifiers_reach_the_components(tmp_path):
    """pymoca 0.12 alone binds ``c.L`` to itself (``c(L = L)``: cyclic bindings) and drops the
    index of ``a = L[3]``; the build moves such values into aliases of the enclosing class."""
    root = tmp_path / "Nest"
    root.mkdir()
    for name, text in NESTED.items():
        (root / name).write_text(text)
    flat, tree = mc.flatten(tmp_path, "Nest.Top")
    cm = mc.causalise(flat, tree, "Nest.Top")
    assert cm.parameter_names == ["L[1]", "L[2]", "L[3]"]
    y = ca.Function("y", [cm.x, cm.u, cm.p], [cm.y])(ca.DM(), ca.DM(), [3.0, 4.0, 6.0])
    got = dict(zip(cm.output_names, np.array(y).ravel()))
    assert [got[f"y[{i}]"] for i in (1, 2, 3)] == [3.0, 4.0, 6.0]  # L reaches mid.sub.L
    assert got["z"] == pytest.approx(6.0 + 1000 * 0.9 * 6.0)  # a = L[3], its index kept
    assert got["zc"] == pytest.approx(4.0 + 1000 * 0.9 * 4.0)
