"""``reacharm calibrate``: the start posture on the FMU's kinematics, the objective, the shipped calibration."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

import reference_arm as ra
from reacharm import api, cli
from reacharm.engines import EngineSpec
from reacharm.engines.modelexchange import ModelExchange
from reacharm.experiments import calibration
from reacharm.outputs.calibration import calibrated_document

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "scenarios" / "calibrated"


@pytest.mark.parametrize("theta3_deg", [15.0, 30.0, 45.0])
def test_the_start_posture_keeps_the_papers_start_point(plant_fmu, theta3_deg):
    with ModelExchange(plant_fmu, instance_name="posture") as me:
        theta = calibration.start_posture(me, math.radians(theta3_deg))
    # the independent kinematics of Eq. (5) put the end point at (0, 0.60) m
    np.testing.assert_allclose(ra.end_point(theta), calibration.PAPER_START, atol=1e-10)
    assert theta[2] == pytest.approx(math.radians(theta3_deg))
    if theta3_deg == 30.0:  # the default posture of docs/model.md
        np.testing.assert_allclose(np.degrees(theta), [51.357, 56.431, 30.0], atol=1e-3)


def test_a_posture_out_of_reach_is_refused(plant_fmu):
    with ModelExchange(plant_fmu, instance_name="posture") as me, pytest.raises(ValueError, match="no posture"):
        calibration.start_posture(me, 0.3, end_point=(0.0, 0.74))


def test_a_calibrated_document_keeps_the_claims_and_sets_the_parameters():
    doc = yaml.safe_load((ROOT / "scenarios" / "paper_short_range.yaml").read_text())
    result = calibration.CalibrationResult(
        "paper", {"theta3_deg": 40.0, "l0Scale": 1.2, "settling_fraction": 0.03},
        {"theta0[1]": 0.9, "theta0[2]": 1.0, "theta0[3]": math.radians(40.0), "l0Scale": 1.2}, 1.0, {}, 2.0, {}, 1, 0.1)
    out = calibrated_document(doc, result)
    assert out["model"]["theta0"][2] == pytest.approx(40.0) and out["model"]["l0Scale"] == 1.2
    assert out["metrics"] == {"settling_fraction": 0.03}
    assert out["checks"] and all("claim" in c for c in out["checks"])
    assert out["compare"] and all("claim" in c for c in out["compare"])
    assert sum("regression" in c for c in doc["checks"]) > 0


def test_the_shipped_calibration_reproduces_its_recorded_objective():
    """The parameters in scenarios/calibrated/calibration.json give the objective value recorded there."""
    record = json.loads((SHIPPED / "calibration.json").read_text())
    spec = EngineSpec.resolve("fmu")
    short, middle = (api.load_scenario(ROOT / "scenarios" / f"{n}.yaml") for n in ("paper_short_range",
                                                                                  "paper_middle_range"))
    with spec.open() as eng:
        s, m = calibration._sweeps(((short, "short", False), (middle, "middle", True)), record["overrides"], eng,
                                   0.02)
    terms = calibration.paper_objective(s, m, record["parameters"]["settling_fraction"])
    assert sum(terms.values()) == pytest.approx(record["value"], rel=1e-9)
    assert record["value"] < record["default_value"]
    # the calibrated scenario files carry the same parameters
    doc = yaml.safe_load((SHIPPED / "paper_short_range.yaml").read_text())
    theta = [record["overrides"][f"theta0[{i}]"] for i in (1, 2, 3)]
    np.testing.assert_allclose(np.radians(doc["model"]["theta0"]), theta, atol=1e-7)
    assert doc["metrics"]["settling_fraction"] == record["parameters"]["settling_fraction"]


def test_a_short_search_returns_its_best_evaluation(tmp_path, capsys):
    assert cli.main(["calibrate", "--max-evals", "4", "--out", str(tmp_path)]) == 0
    record = json.loads((tmp_path / "calibration.json").read_text())
    assert record["evaluations"] == len(record["history"]) >= 2
    assert record["value"] == pytest.approx(min(h[1] for h in record["history"]))
    names = sorted(p.name for p in tmp_path.glob("*.yaml"))
    assert names == ["all_range.yaml", "paper_middle_range.yaml", "paper_short_range.yaml",
                     "paper_virtual_damper.yaml"]
    for p in tmp_path.glob("*.yaml"):
        api.load_scenario(p)  # every calibrated file is a valid scenario
    assert "objective paper" in capsys.readouterr().out


def test_calibrate_refuses_a_file_as_its_output_directory(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert cli.main(["calibrate", "--out", str(f)]) == 2
    assert "expected a directory" in capsys.readouterr().err
