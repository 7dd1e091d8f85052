"""The plant FMU against an independent model of the paper, and its FMI behaviour.

The reference (tests/reference_arm.py) is written from the paper's equations with numpy; the
FMU comes from the Modelica source through pymoca, casadi and the generic FMI layer. They
share nothing but the parameter values.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, simulate_fmu
from fmpy.validation import validate_fmu
from fmpy.fmi2 import FMU2Slave
from scipy.integrate import solve_ivp

import reference_arm as ref
from reacharm.engines import FmuError
from reacharm.engines.modelexchange import ModelExchange
from reacharm.engines.session import read_description

ARRAYS = ("L", "m", "Ic", "lg", "l0", "theta0")


def fmu_parameters(prm: dict) -> dict[str, float]:
    """Reference parameters as FMI scalar names (L[1], ..., r1, ...)."""
    out = {}
    for key, value in prm.items():
        if np.ndim(value):
            out.update({f"{key}[{i + 1}]": float(v) for i, v in enumerate(value)})
        else:
            out[key] = float(value)
    return out


def random_points(n: int, seed: int = 1):
    """States around the default posture, mixed-sign velocities, inputs including negative ones."""
    rng = np.random.default_rng(seed)
    theta0 = np.asarray(ref.DEFAULTS["theta0"])
    for _ in range(n):
        theta = theta0 + rng.uniform(-0.6, 0.6, 3)
        omega = rng.uniform(-3.0, 3.0, 3)
        abar = rng.uniform(-10.0, 60.0, 9)
        yield theta, omega, abar


@pytest.fixture(scope="module")
def me(plant_fmu):
    with ModelExchange(plant_fmu) as model:
        yield model


class Slave:
    """Minimal Co-Simulation driver used only by these tests."""

    def __init__(self, fmu, parameters=None, tolerance=1e-10, name="cs"):
        self.md = read_description(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.unzip = extract(str(fmu))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
        self.fmu.enterInitializationMode()
        if parameters:
            self.set(parameters)
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def set(self, values):
        self.fmu.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def get(self, names):
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzip, ignore_errors=True)


STATES = [f"theta[{i}]" for i in (1, 2, 3)] + [f"omega[{i}]" for i in (1, 2, 3)]
INPUTS = [f"abar[{i}]" for i in range(1, 10)]


# ------------------------------------------------------------------ compliance


def test_fmpy_validate_finds_no_problem(plant_fmu):
    assert validate_fmu(str(plant_fmu)) == []


def test_fmutool_reports_compliance(plant_fmu):
    fmutool = Path(sys.executable).with_name("fmutool")
    proc = subprocess.run([str(fmutool), "-input", str(plant_fmu), "-check"], capture_output=True, text=True, timeout=120)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text
    assert "seems to be compliant with FMI-2.0" in text and "No semantic error" in text, text


def test_interface_is_the_contract(plant_fmu):
    md = read_description(plant_fmu)
    by = {v.name: v for v in md.modelVariables}
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.providesDirectionalDerivative and md.coSimulation.canGetAndSetFMUstate
    assert [v.name for v in md.modelVariables if v.causality == "input"] == INPUTS
    assert [d.variable.derivative.name for d in md.derivatives] == STATES
    outputs = {v.name for v in md.modelVariables if v.causality == "output"}
    expected = {"x[1]", "x[2]", "v[1]", "v[2]", "Ekin"} | {f"J[{i},{j}]" for i in (1, 2) for j in (1, 2, 3)}
    expected |= {f"W[{i},{j}]" for i in (1, 2, 3) for j in range(1, 10)} | {f"tau[{i}]" for i in (1, 2, 3)}
    expected |= {f"{k}[{i}]" for k in ("p", "lm", "vm", "F", "damping") for i in range(1, 10)}
    # what the monitors and the drawings read instead of re-deriving it in Python
    expected |= {f"H[{i},{j}]" for i in (1, 2, 3) for j in (1, 2, 3)} | {f"momentum[{i}]" for i in (1, 2, 3)}
    expected |= {f"joints[{i},{j}]" for i in (1, 2, 3, 4) for j in (1, 2)}
    expected |= {f"{k}[{i},{j}]" for k in ("origin", "insertion") for i in range(1, 10) for j in (1, 2)}
    expected |= {f"D[{i},{j}]" for i in (1, 2) for j in (1, 2)}
    assert outputs == expected
    params = {v.name for v in md.modelVariables if v.causality == "parameter"}
    assert set(fmu_parameters(ref.DEFAULTS)) <= params
    for name, value in fmu_parameters(ref.DEFAULTS).items():
        # l0 defaults to the muscle lengths at theta0, which the reference rounds to 10 um
        assert float(by[name].start) == pytest.approx(value, rel=1e-12, abs=5e-6 if name.startswith("l0") else 0), name
    assert "Computed from" in by["l0[1]"].description and float(by["m[1]"].min) == 0.0
    assert by["abar[1]"].unit == "N" and by["theta[1]"].unit == "rad" and by["W[1,1]"].unit == "m"


# ------------------------------------------------------------------ physics


def test_initial_state_is_default_posture_at_rest(me):
    x0 = me.initial_state()
    np.testing.assert_allclose(x0, np.r_[ref.DEFAULTS["theta0"], 0, 0, 0], atol=0)
    y = me.outputs(x0, np.zeros(9), ["x[1]", "x[2]"])
    assert abs(y["x[1]"]) < 1e-4 and abs(y["x[2]"] - 0.60) < 1e-4


def test_derivatives_match_independent_model(me):
    prm = ref.params()
    for theta, omega, abar in random_points(25):
        state = np.r_[theta, omega]
        expected = ref.rhs(state, abar, prm)
        got = me.derivatives(state, abar)
        np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-8 * np.max(np.abs(expected)))


def test_outputs_match_independent_model(me):
    prm = ref.params()
    for theta, omega, abar in random_points(20, seed=2):
        y = me.outputs(np.r_[theta, omega], abar)
        expected = ref.outputs(theta, omega, abar, prm)
        for key, value in expected.items():
            value = np.asarray(value)
            if value.ndim == 2:
                got = np.array([[y[f"{key}[{i + 1},{j + 1}]"] for j in range(value.shape[1])] for i in range(value.shape[0])])
            elif value.ndim == 1:
                got = np.array([y[f"{key}[{i + 1}]"] for i in range(value.size)])
            else:
                got = y[key]
            np.testing.assert_allclose(got, value, rtol=1e-10, atol=1e-12, err_msg=key)


def test_muscles_only_pull(me):
    """A negative abar is clamped to 0 inside the FMU: at rest the force is exactly 0."""
    x0 = me.initial_state()
    y = me.outputs(x0, -5.0 * np.ones(9), [f"F[{i}]" for i in range(1, 10)])
    assert all(v == 0.0 for v in y.values())


def test_W_is_minus_dl_dtheta_by_finite_differences(me):
    h = 1e-6
    lm = [f"lm[{i}]" for i in range(1, 10)]
    for theta, _, _ in random_points(5, seed=3):
        W = np.array([[me.outputs(np.r_[theta, 0, 0, 0], np.zeros(9), [f"W[{i},{j}]"])[f"W[{i},{j}]"]
                       for j in range(1, 10)] for i in (1, 2, 3)])
        dl = np.zeros((9, 3))
        for k in range(3):
            e = np.zeros(3)
            e[k] = h
            up = me.outputs(np.r_[theta + e, 0, 0, 0], np.zeros(9), lm)
            dn = me.outputs(np.r_[theta - e, 0, 0, 0], np.zeros(9), lm)
            dl[:, k] = [(up[n] - dn[n]) / (2 * h) for n in lm]
        np.testing.assert_allclose(W, -dl.T, atol=1e-9)


def test_power_balance_tau_omega_equals_F_vm(me):
    names = [f"tau[{i}]" for i in (1, 2, 3)] + [f"F[{i}]" for i in range(1, 10)] + [f"vm[{i}]" for i in range(1, 10)]
    for theta, omega, abar in random_points(20, seed=4):
        y = me.outputs(np.r_[theta, omega], abar, names)
        tau = np.array([y[f"tau[{i}]"] for i in (1, 2, 3)])
        F = np.array([y[f"F[{i}]"] for i in range(1, 10)])
        vm = np.array([y[f"vm[{i}]"] for i in range(1, 10)])
        assert tau @ omega == pytest.approx(F @ vm, rel=1e-12, abs=1e-12)


def test_kinetic_energy_conserved_without_muscle_forces(plant_fmu):
    """abar = 0 and c0 = 0: no force at all, so the free arm keeps its kinetic energy (5 s CS)."""
    params = {"c0": 0.0, "omega0[1]": 1.5, "omega0[2]": -2.0, "omega0[3]": 3.0}
    cs = Slave(plant_fmu, params, tolerance=1e-10)
    try:
        cs.set({n: 0.0 for n in INPUTS})
        e0 = cs.get(["Ekin"])[0]
        energies = []
        for _ in range(500):
            cs.step(0.01)
            energies.append(cs.get(["Ekin"])[0])
        assert e0 > 0.1
        assert np.max(np.abs(np.array(energies) - e0)) / e0 < 1e-6
        # and it really moved: the wrist turned through more than a full revolution
        assert abs(cs.get(["theta[3]"])[0] - ref.DEFAULTS["theta0"][2]) > 2 * np.pi
    finally:
        cs.close()


# ------------------------------------------------------------------ integration


def _piecewise_inputs(n_segments: int, seed: int = 5) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(0.0, 40.0, (n_segments, 9))


def test_cosimulation_matches_tight_scipy_solution(plant_fmu):
    """1 ms communication steps, inputs constant over 50 ms segments, 1 s: agreement to 1e-7."""
    prm = ref.params()
    segments = _piecewise_inputs(20)
    cs = Slave(plant_fmu, tolerance=1e-10)
    fmu_states = []
    try:
        for seg in segments:
            cs.set(dict(zip(INPUTS, seg)))
            for _ in range(50):
                cs.step(1e-3)
                fmu_states.append(cs.get(STATES))
    finally:
        cs.close()
    state = np.r_[ref.DEFAULTS["theta0"], 0.0, 0.0, 0.0]
    ref_states = []
    for k, seg in enumerate(segments):
        t0 = 0.05 * k
        t_eval = t0 + 1e-3 * np.arange(1, 51)
        sol = solve_ivp(lambda t, s: ref.rhs(s, seg, prm), (t0, t0 + 0.05), state, method="DOP853",
                        rtol=1e-12, atol=1e-13, t_eval=t_eval)
        ref_states.extend(sol.y.T)
        state = sol.y[:, -1]
    err = np.max(np.abs(np.array(fmu_states) - np.array(ref_states)))
    assert err < 1e-7, err


def test_model_exchange_with_cvode_agrees_with_cosimulation(plant_fmu):
    abar = dict(zip(INPUTS, _piecewise_inputs(1, seed=6)[0]))
    me_result = simulate_fmu(str(plant_fmu), fmi_type="ModelExchange", start_values=abar, stop_time=1.0,
                             output_interval=0.01, relative_tolerance=1e-10, output=STATES)
    cs = Slave(plant_fmu, tolerance=1e-10)
    try:
        cs.set(abar)
        cs_states = []
        for _ in range(100):
            cs.step(0.01)
            cs_states.append(cs.get(STATES))
    finally:
        cs.close()
    me_states = np.array([[row[n] for n in STATES] for row in me_result])
    # rows: t = 0, 0.01, ..., 1.0
    assert me_states.shape[0] == 101
    assert np.max(np.abs(me_states[1:] - np.array(cs_states))) < 1e-6


def test_directional_derivatives_match_finite_differences(me):
    unknowns = [f"der({s})" for s in STATES] + ["x[1]", "x[2]", "v[1]", "F[3]", "p[5]", "tau[2]", "W[2,9]", "Ekin"]
    knowns = STATES + INPUTS
    theta, omega, abar = next(random_points(1, seed=7))
    x = np.r_[theta, omega]
    jac = me.jacobian(x, abar, unknowns, knowns)

    def f(xx, uu):
        vals = me.outputs(xx, uu, unknowns[6:])
        return np.r_[me.derivatives(xx, uu), [vals[n] for n in unknowns[6:]]]

    fd = np.zeros_like(jac)
    h = 1e-6
    for j in range(len(knowns)):
        dx, du = np.zeros(6), np.zeros(9)
        (dx if j < 6 else du)[j if j < 6 else j - 6] = h
        fd[:, j] = (f(x + dx, abar + du) - f(x - dx, abar - du)) / (2 * h)
    np.testing.assert_allclose(jac, fd, rtol=1e-5, atol=1e-6)


def test_fmu_state_roundtrip_reproduces_a_run_exactly(plant_fmu):
    segments = _piecewise_inputs(2, seed=8)
    cs = Slave(plant_fmu, tolerance=1e-8)
    try:
        cs.set(dict(zip(INPUTS, segments[0])))
        for _ in range(100):
            cs.step(1e-3)
        saved = cs.fmu.getFMUstate()
        serialized = cs.fmu.serializeFMUstate(saved)
        t_saved = cs.t

        def run():
            cs.set(dict(zip(INPUTS, segments[1])))
            out = []
            for _ in range(200):
                cs.step(1e-3)
                out.append(cs.get(STATES + ["x[1]", "F[1]"]))
            return np.array(out)

        first = run()
        cs.fmu.setFMUstate(saved)
        cs.t = t_saved
        second = run()
        restored = cs.fmu.deSerializeFMUstate(serialized)
        cs.fmu.setFMUstate(restored)
        cs.t = t_saved
        third = run()
        cs.fmu.freeFMUstate(saved)
        cs.fmu.freeFMUstate(restored)
    finally:
        cs.close()
    assert np.array_equal(first, second)
    assert np.array_equal(first, third)


def test_missing_fmu_is_a_clear_error(tmp_path):
    with pytest.raises(FmuError, match="FMU not found"):
        ModelExchange(tmp_path / "nothing.fmu")
    bad = tmp_path / "broken.fmu"
    bad.write_text("not a zip")
    with pytest.raises(FmuError, match="not a readable FMI 2.0 or 3.0 FMU"):
        read_description(bad)


def test_runs_in_a_second_host_with_the_same_result(plant_fmu, tmp_path):
    """fmucontainer (fmu-manipulation-toolbox) wraps the FMU and drives it with its own C importer."""
    from fmu_manipulation_toolbox.assembly import Assembly

    shutil.copy(plant_fmu, tmp_path / "MusculoskeletalArm.fmu")
    (tmp_path / "arm.csv").write_text("rule;from_fmu;from_port;to_fmu;to_port\nFMU;MusculoskeletalArm.fmu;;;\n")
    Assembly("arm.csv", fmu_directory=tmp_path, default_step_size="0.001").make_fmu()
    container = tmp_path / "arm.fmu"
    assert container.is_file()
    abar = dict(zip(INPUTS, _piecewise_inputs(1, seed=9)[0]))
    outputs = ["x[1]", "x[2]", "F[4]", "Ekin"]
    hosted = simulate_fmu(str(container), start_values=abar, stop_time=0.5, step_size=1e-3, output_interval=1e-3, output=outputs)
    # the container declares no stopTime to the FMU it hosts: with start values only, the FMU's
    # integrator goes its own way past the last point (dense output), with a stopTime it lands there
    direct = simulate_fmu(str(plant_fmu), fmi_type="CoSimulation", start_values=abar, stop_time=0.5, step_size=1e-3,
                          output_interval=1e-3, output=outputs, set_stop_time=False)
    assert len(hosted) == len(direct) == 501
    for name in outputs:
        np.testing.assert_allclose(hosted[name], direct[name], rtol=1e-12, atol=1e-12, err_msg=name)
    assert abs(hosted["x[1]"][-1] - hosted["x[1]"][0]) > 1e-3  # it moved


def test_bad_calls_are_errors_not_crashes(plant_fmu):
    """The real FMU inherits the FMI layer's guards: NaN input, unknown reference, wrong order."""
    from fmpy.fmi1 import FMICallException

    cs = Slave(plant_fmu)
    try:
        with pytest.raises(FMICallException):
            cs.fmu.setReal([cs.vr["abar[1]"]], [float("nan")])
        with pytest.raises(FMICallException):
            cs.fmu.getReal([10_000])
        with pytest.raises(FMICallException):
            cs.fmu.setReal([cs.vr["L[1]"]], [0.5])  # a fixed parameter after initialisation
        with pytest.raises(FMICallException):
            cs.fmu.enterInitializationMode()  # not allowed once initialised
        # each refused call changed nothing: the instance still simulates
        cs.set({"abar[1]": 10.0})
        cs.step(1e-3)
        assert np.isfinite(cs.get(["x[1]"])[0])
    finally:
        cs.fmu.freeInstance()
        shutil.rmtree(cs.unzip, ignore_errors=True)
