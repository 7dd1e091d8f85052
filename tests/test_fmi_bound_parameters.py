"""Bound parameters: a Modelica binding such as l0 = f(theta0) stays a settable FMU parameter.

Built through the real pipeline from tests/fmi_layer/LayerTests/BoundParameters.mo, a spring
whose rest length is the length of a muscle path at a joint angle,
l0 = sqrt(r^2 + s^2 - 2 r s cos(theta0)), that starts at rest (x(0) = l0), with the damping
d = 2 sqrt(k m) and lengths = {l0, l0 + s} bound as well (a chain through l0).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave

from fmi_layer.pipeline import build_test_fmu, unzip
from reacharm.compiler.modelica_compile import ModelicaError, causalise, flatten
from test_fmi_layer import Host, expect_error

R, S, THETA0, K, M = 0.05, 0.25, 0.5, 100.0, 1.0


def rest_length(theta0: float, r: float = R, s: float = S) -> float:
    return math.sqrt(r**2 + s**2 - 2 * r * s * math.cos(theta0))


@pytest.fixture(scope="module")
def fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_test_fmu("BoundParameters", tmp_path_factory.mktemp("bound"))


@pytest.fixture(scope="module")
def unzipped(fmu: Path) -> str:
    return unzip(fmu)


class Instance:
    def __init__(self, unzipped: str, cls=FMU2Slave, host: Host | None = None, name: str = "bound"):
        self.md = read_model_description(unzipped)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = cls(guid=self.md.guid, unzipDirectory=unzipped, modelIdentifier="BoundParameters",
                       instanceName=name)
        self.fmu.instantiate(callbacks=None if host is None else host.callbacks)

    def setup(self):
        self.fmu.setupExperiment(tolerance=1e-10, startTime=0.0)
        self.fmu.enterInitializationMode()

    def get(self, *names: str) -> list[float]:
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, **values: float) -> None:
        self.fmu.setReal([self.vr[n] for n in values], list(values.values()))


def test_bound_parameters_in_the_model_description(fmu: Path) -> None:
    variables = {v.name: v for v in read_model_description(str(fmu)).modelVariables}
    l0 = variables["l0"]
    assert (l0.causality, l0.variability, l0.initial) == ("parameter", "fixed", "exact")
    assert float(l0.start) == pytest.approx(rest_length(THETA0), rel=1e-15)
    assert "Computed from r, s, theta0 unless set." in l0.description
    assert l0.description.startswith("Rest length")
    assert float(variables["d"].start) == pytest.approx(2 * math.sqrt(K * M), rel=1e-15)
    assert float(variables["lengths[2]"].start) == pytest.approx(rest_length(THETA0) + S, rel=1e-15)
    assert "Computed from l0 unless set." in variables["lengths[1]"].description
    assert "unless set" not in (variables["theta0"].description or "")


def test_bound_value_follows_its_dependencies_until_set(unzipped) -> None:
    spring = Instance(unzipped)
    spring.setup()
    assert spring.get("l0") == [pytest.approx(rest_length(THETA0), rel=1e-15)]
    spring.set(theta0=1.2)
    l0 = rest_length(1.2)
    assert spring.get("l0", "lengths[1]", "lengths[2]", "x") == pytest.approx([l0, l0, l0 + S, l0],
                                                                           rel=1e-15)
    spring.set(k=400.0, m=0.25)
    assert spring.get("d") == [pytest.approx(2 * math.sqrt(400.0 * 0.25), rel=1e-15)]
    # setting the bound value wins, also against later changes of what it is computed from;
    # what is computed from it follows the host's value
    spring.set(l0=0.3)
    spring.set(theta0=0.1, r=0.06)
    assert spring.get("l0", "lengths[1]", "lengths[2]", "x") == pytest.approx([0.3, 0.3, 0.3 + S, 0.3])
    spring.set(**{"lengths[2]": 1.0})
    assert spring.get("lengths[1]", "lengths[2]", "span") == pytest.approx([0.3, 1.0, 0.7])
    spring.fmu.exitInitializationMode()
    # the spring starts at its (set) rest length and stays there without a force
    spring.set(f=0.0)
    for i in range(10):
        spring.fmu.doStep(0.1 * i, 0.1)
    assert spring.get("x", "stretch") == pytest.approx([0.3, 0.0], abs=1e-12)
    spring.fmu.freeInstance()


def test_dynamics_use_the_recomputed_value(unzipped) -> None:
    """With theta0 changed, the spring starts at the new l0, and a force stretches it by f/k."""
    spring = Instance(unzipped)
    spring.setup()
    spring.set(theta0=2.0, f=5.0)
    spring.fmu.exitInitializationMode()
    assert spring.get("x") == [pytest.approx(rest_length(2.0), rel=1e-15)]
    for i in range(100):
        spring.fmu.doStep(0.05 * i, 0.05)
    assert spring.get("x", "stretch") == pytest.approx([rest_length(2.0) + 5.0 / K, 5.0 / K], abs=1e-7)
    spring.fmu.freeInstance()


def test_reset_clears_what_the_host_set(unzipped) -> None:
    spring = Instance(unzipped)
    spring.setup()
    spring.set(l0=0.3, theta0=1.0)
    spring.fmu.exitInitializationMode()
    spring.fmu.reset()
    spring.setup()
    assert spring.get("l0", "theta0") == [pytest.approx(rest_length(THETA0), rel=1e-15), THETA0]
    spring.set(theta0=1.0)
    assert spring.get("l0") == [pytest.approx(rest_length(1.0), rel=1e-15)]
    spring.fmu.freeInstance()


def test_fmu_state_keeps_what_the_host_set(unzipped) -> None:
    spring = Instance(unzipped)
    spring.setup()
    spring.set(l0=0.3)
    state = spring.fmu.getFMUstate()  # in initialization mode: l0 set, theta0 free to change
    blob = spring.fmu.serializeFMUstate(state)
    spring.fmu.reset()
    spring.setup()
    spring.fmu.setFMUstate(state)
    spring.set(theta0=1.0)
    assert spring.get("l0", "lengths[1]") == [0.3, 0.3]
    other = Instance(unzipped, name="other")
    other.setup()
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    other.set(theta0=1.5, s=0.3)
    assert other.get("l0", "lengths[2]") == pytest.approx([0.3, 0.6])
    # a state taken before anything was set: the bound values follow again after restoring
    other.fmu.reset()
    other.setup()
    fresh = other.fmu.getFMUstate()
    other.set(l0=0.4)
    other.fmu.setFMUstate(fresh)
    other.set(theta0=1.5)
    assert other.get("l0") == [pytest.approx(rest_length(1.5), rel=1e-15)]
    for inst, states in ((spring, [state]), (other, [restored, fresh])):
        for s in states:
            inst.fmu.freeFMUstate(s)
        inst.fmu.freeInstance()


def test_model_exchange_follows_as_well(unzipped) -> None:
    model = Instance(unzipped, cls=FMU2Model)
    model.setup()
    model.set(theta0=0.8)
    model.fmu.exitInitializationMode()
    assert model.get("x", "l0", "stretch") == pytest.approx([rest_length(0.8), rest_length(0.8), 0.0],
                                                            abs=1e-15)
    model.fmu.freeInstance()


def test_a_binding_without_a_finite_value_is_an_error(unzipped) -> None:
    host = Host()
    spring = Instance(unzipped, host=host)
    spring.setup()
    spring.set(k=-1.0)  # d = 2 sqrt(k m)
    expect_error(spring.fmu.getReal, [spring.vr["d"]])
    assert "parameter 'd'" in host.last_error() and "nan" in host.last_error()
    spring.fmu.reset()  # leaves the error state
    spring.setup()
    assert spring.get("d") == [20.0]
    spring.fmu.freeInstance()


def test_cyclic_bindings_are_refused(tmp_path: Path) -> None:
    package = tmp_path / "LayerTests"
    package.mkdir()
    (package / "package.mo").write_text("within;\npackage LayerTests\nend LayerTests;\n")
    (package / "package.order").write_text("Cycle\n")
    (package / "Cycle.mo").write_text(
        "within LayerTests;\nmodel Cycle\n  parameter Real a = 2*b;\n  parameter Real b = a + 1;\n"
        "  Real x(start = 0, fixed = true);\nequation\n  der(x) = a - x;\nend Cycle;\n")
    with pytest.raises(ModelicaError, match="cyclic parameter bindings"):
        flat, tree = flatten(tmp_path, "LayerTests.Cycle")
        causalise(flat, tree, "LayerTests.Cycle")


def test_model_and_description_must_agree_on_bound_parameters(tmp_path: Path) -> None:
    from dataclasses import replace

    from reacharm.compiler.fmu_package import FmuBuildError, build_fmu
    from test_fmi_layer import toy_spec

    spec = toy_spec()  # the toy model has no bound parameters
    spec.variables[-1] = replace(spec.variables[-1], computed_from=("k",))
    with pytest.raises(FmuBuildError, match="bound parameters .* differ"):
        build_fmu(spec, tmp_path / "x.fmu", build_dir=tmp_path)
