"""Both engines on the FMI 3.0 FMUs (``reacharm run --fmi 3``, ``fmi=3`` in the API) against
their FMI 2.0 twins, on the paper's middle-range reach (target (-0.40, 0.20), k = 10,
ke = 25): the fmu engine to 1e-9 relative, the python engine with ``hold="constant"`` to
1e-12 (both are bit-identical: the same C layer and integrator behind either front end);
the python engine's first-order hold refused on FMI 3.0 before any run; the Model Exchange
evaluations of the monitors and the stability analysis on the FMI 3.0 plant."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import reacharm
from reacharm import cli
from reacharm.engines import EngineSpec, FmuError, open_engine
from reacharm.engines.modelexchange import ModelExchange
from reacharm.engines.model import ArmModel

ROOT = Path(__file__).resolve().parents[1]
MIDDLE = ROOT / "scenarios" / "paper_middle_range.yaml"
TARGET = (-0.40, 0.20)
CONTROLLER = reacharm.TaskSpaceController(k=10, ke=25)
OUTPUTS = ["lm", "tau[2]", "J[1,2]", "F[3]"]  # whole arrays and single elements of FMI 3.0 arrays

# the middle-range reach at two gains, held constant (the hold FMI 3.0 offers the python engine)
HELD = """\
name: middle_held
description: the paper's middle-range reach, controller output held constant over each 1 ms step
model: {"theta0[1]": 0.9, "L[3]": 0.16}
controller: {k: 10, ke: [5, 25]}
targets:
  points: {middle: [-0.40, 0.20]}
outputs: {ellipsoids: true}
simulation: {t_end: 3.0, dt: 0.001, hold: constant}
checks:
  - energy_monotone: true
"""


def relative(a: np.ndarray, b: np.ndarray) -> float:
    """Largest difference relative to the signal's own scale."""
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), 1e-300))


def assert_twins(run3, run2, rtol: float) -> None:
    assert run3.signals.keys() == run2.signals.keys()
    for name, values in run2.signals.items():
        assert run3[name].shape == values.shape, name
        assert relative(run3[name], values) <= rtol, name


@pytest.fixture(scope="module")
def held_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fmi3_held") / "middle_held.yaml"
    path.write_text(HELD)
    return path


@pytest.mark.parametrize("engine, hold, rtol", [("fmu", None, 1e-9), ("python", "constant", 1e-12)])
def test_each_engine_on_fmi3_is_its_fmi2_twin_on_the_middle_reach(fmi3_fmus, plant_fmu, engine, hold, rtol) -> None:
    held = {"hold": hold} if hold else {}
    runs = {}
    for fmi in (2, 3):
        with open_engine(engine, fmi=fmi) as eng:
            assert eng.fmi == fmi
            runs[fmi] = eng.run(TARGET, CONTROLLER, t_end=5.0, outputs=OUTPUTS, **held)
            again = eng.run(TARGET, CONTROLLER, t_end=0.5, parameters={"theta0[1]": 0.9, "l0[3]": 0.14, "L[3]": 0.16},
                            **held)  # parts of arrays, and l0 computed from theta0 where not given
            runs[fmi, "overrides"] = again
    assert Path(runs[3].fmu).parent.name == "fmi3" and Path(runs[2].fmu).parent.name != "fmi3"
    assert_twins(runs[3], runs[2], rtol)
    assert_twins(runs[3, "overrides"], runs[2, "overrides"], rtol)
    assert np.linalg.norm(runs[3].x[-1] - TARGET) < 5e-3  # the reach arrived
    assert runs[3]["lm"].shape == (5001, 9) and runs[3]["tau[2]"].shape == (5001,)


def test_the_api_takes_fmi_3_or_the_fmi3_paths(fmi3_fmus, plant_fmu) -> None:
    by_version = reacharm.simulate(TARGET, {"k": 10, "ke": 25}, t_end=0.5, engine="fmu", fmi=3)
    by_path = reacharm.simulate(TARGET, {"k": 10, "ke": 25}, t_end=0.5, engine="fmu",
                                fmu=fmi3_fmus["ClosedLoopReach"], plant_fmu=fmi3_fmus["MusculoskeletalArm"])
    assert by_version.fmu == by_path.fmu == str(fmi3_fmus["ClosedLoopReach"])
    np.testing.assert_array_equal(by_version.x, by_path.x)
    held = reacharm.simulate(TARGET, CONTROLLER, t_end=0.5, fmi=3, hold="constant")
    assert held.fmu == str(fmi3_fmus["MusculoskeletalArm"])
    spec = EngineSpec.resolve("python", fmi=3)
    assert spec.fmi == 3 and spec.fmu == fmi3_fmus["MusculoskeletalArm"]
    with pytest.raises(FmuError, match="an FMI 2.0 FMU, but FMI 3.0 was asked for"):
        EngineSpec.resolve("python", plant_fmu, fmi=3)


def test_the_first_order_hold_is_refused_on_fmi3_before_any_run(fmi3_fmus, held_file, tmp_path, capsys) -> None:
    """FMI 3.0 Co-Simulation has no input derivatives: the default hold cannot run, and says so."""
    with open_engine("python", fmi=3) as eng:
        assert eng.holds == ("constant",)
        with pytest.raises(ValueError, match=r"FMI 3.0 Co-Simulation has no input derivatives.*hold: constant"):
            eng.run(TARGET, CONTROLLER, t_end=0.1)
    with pytest.raises(reacharm.ScenarioError, match=rf"{MIDDLE}: simulation.hold: .*first-order hold"):
        reacharm.run(MIDDLE, fmi=3)
    out = tmp_path / "out"
    assert cli.main(["run", str(MIDDLE), "--fmi", "3", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {MIDDLE}: simulation.hold: the python engine's default first-order hold")
    assert "set `simulation: {hold: constant}`" in err and "--engine fmu" in err and "without --fmi 3" in err
    assert "Traceback" not in err and not out.exists()  # refused before anything is written
    with open_engine("python") as eng:  # FMI 2.0 has both
        assert eng.holds == ("linear", "constant")


def test_run_fmi3_jobs_2_on_both_engines_records_the_fmus_and_matches_fmi2(fmi3_fmus, plant_fmu, held_file,
                                                                           tmp_path, capsys) -> None:
    """``reacharm run --fmi 3 --jobs 2`` (and ``--dask local``, ``--fmu-dir``): the workers load the FMI
    3.0 FMUs; the summary says which FMU (path, SHA-256, FMI version) the results came from; the
    numbers are the FMI 2.0 run's."""
    from reacharm.compiler import file_hash

    fmu_file = tmp_path / "middle_fmu.yaml"
    fmu_file.write_text(HELD.replace("name: middle_held", "name: middle_fmu").replace(", hold: constant", ""))
    workers = {"python": [["--jobs", "2"], ["--dask", "local", "--jobs", "2"]], "fmu": [["--jobs", "2"]]}
    for engine, scenario in (("python", held_file), ("fmu", fmu_file)):
        out = {}
        for fmi in ("2", "3"):
            for k, options in enumerate(workers[engine] if fmi == "3" else workers[engine][:1]):
                key = fmi if k == 0 else f"{fmi}{options[1]}"
                out[key] = tmp_path / f"{engine}{key}"
                assert cli.main(["run", str(scenario), "--engine", engine, "--fmi", fmi, *options, "--no-plots",
                                 "--fmu-dir", str(plant_fmu.parent), "--out", str(out[key])]) == 0, \
                    capsys.readouterr().err
        docs = {key: json.loads((out[key] / scenario.stem / "summary.json").read_text()) for key in out}
        if "3local" in docs:  # Dask's workers loaded the FMI 3.0 FMU (shipped to them) and gave the same numbers
            assert docs["3local"]["fmu"] == docs["3"]["fmu"]
            assert [r["metrics"] for r in docs["3local"]["runs"]] == [r["metrics"] for r in docs["3"]["runs"]]
        engine_fmu = fmi3_fmus["MusculoskeletalArm" if engine == "python" else "ClosedLoopReach"]
        assert docs["3"]["fmu"] == str(engine_fmu) and docs["3"]["fmu_fmi_version"] == "3.0"
        assert docs["3"]["fmu_sha256"] == file_hash(engine_fmu) and docs["2"]["fmu_fmi_version"] == "2.0"
        if engine == "fmu":  # the monitors' plant is another file: stamped too
            assert docs["3"]["plant_fmu"] == str(fmi3_fmus["MusculoskeletalArm"])
            assert docs["3"]["plant_fmu_fmi_version"] == "3.0"
        for run2, run3 in zip(docs["2"]["runs"], docs["3"]["runs"]):
            assert run3["status"] == "ok" and run3["passed"]
            assert (run3["metrics"], run3["lyapunov"], run3["ellipsoid"]) == (
                run2["metrics"], run2["lyapunov"], run2["ellipsoid"]), run3["id"]
        (again,) = reacharm.load_results(out["3"])
        assert again.fmu == str(engine_fmu)
    capsys.readouterr()


def test_a_given_fmu_of_the_other_version_is_refused_by_option(fmi3_fmus, plant_fmu, held_file, tmp_path, capsys) -> None:
    assert cli.main(["run", str(held_file), "--fmi", "3", "--fmu", str(plant_fmu), "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err == (f"error: --fmu {plant_fmu}: an FMI 2.0 FMU, but FMI 3.0 was asked for "
                                       "(--fmi 3); give an FMI 3.0 FMU or leave --fmi out\n")
    # without --fmi a given FMU runs whatever its version
    result = reacharm.run(held_file, fmu=fmi3_fmus["MusculoskeletalArm"])
    assert result.fmu == str(fmi3_fmus["MusculoskeletalArm"]) and result.passed


def test_model_exchange_and_the_arm_model_read_fmi3_as_fmi2(fmi3_fmus, plant_fmu) -> None:
    """What the monitors, the stability analysis and scenario validation evaluate."""
    overrides = {"theta0[1]": 0.9, "L[3]": 0.16}
    got = {}
    for fmi, fmu in ((2, plant_fmu), (3, fmi3_fmus["MusculoskeletalArm"])):
        with ModelExchange(fmu, parameters=overrides) as me:
            x = me.initial_state() + 0.01
            u = np.linspace(1.0, 20.0, 9)
            knowns = me.state_names + ["abar[2]"]
            got[fmi] = (me.state_names, me.derivative_names, me.input_names, me.output_names, me.parameter_names,
                        me.derivatives(x, u), me.outputs(x, u, ["x[1]", "J[2,3]", "W[3,9]", "l0[7]"]),
                        me.jacobian(x, u, me.derivative_names + ["x[2]", "p[4]"], knowns),
                        me.rates(x, u, ["v[1]", "J[1,1]"]), me.get_by_name(["L[3]", "l0[1]", "c0"]))
        with ArmModel(fmu) as model:
            got[fmi] += (model.parameter_defaults, model.bounds, model.start_point({"theta0[2]": 1.0}))
    for a, b in zip(got[3], got[2]):
        if isinstance(a, tuple):
            for p, q in zip(a, b):
                np.testing.assert_array_equal(p, q)
        elif isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
        else:
            assert a == b


def test_stability_of_an_fmi3_run_uses_the_fmi3_plant(fmi3_fmus, plant_fmu) -> None:
    from reacharm.analysis import lyapunov

    runs = {fmi: reacharm.simulate(TARGET, CONTROLLER, t_end=5.0, engine="fmu", fmi=fmi, outputs=lyapunov.OUTPUTS)
            for fmi in (2, 3)}
    analyses = {fmi: reacharm.analyze_stability(run) for fmi, run in runs.items()}
    np.testing.assert_array_equal(analyses[3].modes.eigenvalues, analyses[2].modes.eigenvalues)
    assert analyses[3].stable_on_manifold == analyses[2].stable_on_manifold
    assert reacharm.api._plant_of(runs[3]) == fmi3_fmus["MusculoskeletalArm"]


def test_the_help_says_what_fmi_3_does() -> None:
    proc = subprocess.run([sys.executable, "-m", "reacharm", "run", "--help"], capture_output=True, text=True,
                          cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT / "python")}, timeout=120)
    text = " ".join(proc.stdout.split())
    assert proc.returncode == 0 and "--fmi {2,3}" in text and "hold: constant" in text
