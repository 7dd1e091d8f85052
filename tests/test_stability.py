"""``reacharm stability`` end to end, and the energy / Lyapunov monitors (Section 3)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import reference_arm as ref
from reacharm import api, cli, simulate
from reacharm.analysis import lyapunov
from reacharm.controllers import Controller
from reacharm.engines import ArmModel
from reacharm.experiments.scenario import load
from reacharm.outputs import stability

MIDDLE = [-0.40, 0.20]
SCENARIO = """\
name: stab_middle
description: middle-range reach (Table 3), two internal-force levels
controller:
  k: 10
  ke: [10, 25]
  zeta: 0
targets:
  points: {{middle: {target}}}
simulation: {{t_end: {t_end}, dt: 0.001, tolerance: 1.0e-6}}
"""


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("scenarios") / "stab_middle.yaml"
    path.write_text(SCENARIO.format(target=MIDDLE, t_end=5.0))
    return path


@pytest.fixture(scope="module")
def cli_run(plant_fmu, scenario_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    rc = cli.main(["stability", str(scenario_file), "--out", str(out), "--fmu", str(plant_fmu)])
    return rc, out / "stab_middle"


def test_cli_writes_json_table_and_plots(cli_run, capsys):
    rc, d = cli_run
    assert rc == 0
    for name in ("stability.json", "stability.txt", "poles.png", "energy.png"):
        assert (d / name).is_file(), name
    assert (d / "poles.png").stat().st_size > 10_000
    doc = json.loads((d / "stability.json").read_text())
    assert doc["all_stable_on_manifold"] is True
    assert [r["id"] for r in doc["runs"]] == ["middle_k10_ke10_zeta0", "middle_k10_ke25_zeta0"]
    table = (d / "stability.txt").read_text()
    assert "middle_k10_ke25_zeta0" in table and "self-motion" in table


def test_json_holds_the_equilibrium_and_its_modes(cli_run):
    _, d = cli_run
    doc = json.loads((d / "stability.json").read_text())
    for run in doc["runs"]:
        assert run["status"] == "ok" and run["error"] is None
        theta = np.array(run["theta"])
        # the equilibrium is on the target: x(theta) by the independent model
        assert np.allclose(ref.end_point(theta), MIDDLE, atol=1e-9)
        ev = np.array(run["eigenvalues"])
        assert ev.shape == (6, 2)
        assert list(ev[:, 0]) == sorted(ev[:, 0])
        sm = run["self_motion_eigenvalue"]
        assert sm is not None and np.hypot(*sm) < 1e-6
        assert run["self_motion_angle_to_null_J_deg"] < 1e-3
        assert run["stable_on_manifold"] is True
        others = [l for l in ev if not np.allclose(l, sm)]
        assert len(others) == 5 and all(re < 0 for re, _ in others)
        slowest = max(re for re, _ in others)
        assert run["slowest_time_constant_s"] == pytest.approx(-1 / slowest)
        assert run["parameters"] == {}
        assert run["monitors"]["energy_monotone"]["value"] is True
    # ke = 25: a real slowest mode; the nonlinear run's error decays at its rate
    run = doc["runs"][1]
    assert run["slowest_eigenvalue"][1] == 0.0
    c = run["comparison"]
    assert c["nonlinear_rate_per_s"] == pytest.approx(c["linear_rate_per_s"], rel=0.03)
    # the one-sided branch the run ends on predicts it closer still
    assert c["nonlinear_rate_per_s"] == pytest.approx(c["branch_rate_per_s"], rel=0.01)
    assert run["nonlinear_decay"]["r2"] > 0.999


def test_a_run_without_equilibrium_is_reported_and_the_others_go_on(plant_fmu, scenario_file, tmp_path):
    with ArmModel(plant_fmu) as model:
        sc = load(scenario_file, model)
    # stop the first run mid-reach: no rest point near its end
    sc.runs[0] = dataclasses.replace(sc.runs[0], t_end=0.3)
    entries = api.stability_entries(sc, fmu=plant_fmu)
    stability.write_outputs(tmp_path, sc, entries, fmu=plant_fmu)
    bad, good = entries
    assert bad["status"] == "no equilibrium"
    assert "middle_k10_ke10_zeta0" in bad["error"] and "had not come to rest" in bad["error"]
    assert good["status"] == "ok" and good["stable_on_manifold"]
    doc = json.loads((tmp_path / "stab_middle" / "stability.json").read_text())
    assert doc["runs"][0]["status"] == "no equilibrium"
    assert "eigenvalues" not in doc["runs"][0] and doc["all_stable_on_manifold"] is False
    assert "had not come to rest" in (tmp_path / "stab_middle" / "stability.txt").read_text()


def test_cli_exit_code_when_no_run_has_an_equilibrium(plant_fmu, tmp_path, capsys):
    path = tmp_path / "early.yaml"
    path.write_text(SCENARIO.format(target=MIDDLE, t_end=0.3).replace("ke: [10, 25]", "ke: 25"))
    rc = cli.main(["stability", str(path), "--out", str(tmp_path), "--fmu", str(plant_fmu)])
    assert rc == 1
    assert "no equilibrium" in capsys.readouterr().out


def test_cli_bad_scenario_file(plant_fmu, tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\ncontroller: {k: 10}\n")
    assert cli.main(["stability", str(path), "--out", str(tmp_path), "--fmu", str(plant_fmu)]) == 2
    assert "bad.yaml" in capsys.readouterr().err


# ---------------------------------------------------------------------- monitors
@pytest.mark.parametrize("ke, zeta", [(25.0, 0.0), (5.0, 1.0)])
def test_energy_and_lyapunov_function_decrease(plant_fmu, ke, zeta):
    r = simulate(MIDDLE, Controller(k=10.0, ke=ke, zeta=zeta), fmu=plant_fmu, t_end=3.0, outputs=lyapunov.OUTPUTS)
    mon = lyapunov.along_run(r)
    s = mon["summary"]
    # Eq. (18)-(20): E never increases while no input saturates
    assert s["energy_monotone"]["value"] is True
    assert s["energy_monotone"]["intervals_checked"] > 0.5 * len(r.time)
    # Eq. (33) holds with the chosen beta, so V > 0; beta = 1/2 min(1/sqrt(k max JHJ^T), 4/k)
    assert s["min_eig_I_minus_beta2_k_JHJt"] >= 0.75 - 1e-12
    assert s["beta"] == pytest.approx(lyapunov.choose_beta(10.0, s["max_lambda_JHJt_kg_m2"]))
    assert s["V_positive"]
    # V differs from E by the cross term of Eq. (29), which vanishes at rest
    assert np.max(np.abs(mon["V"] - mon["E"])) > 1e-3 * mon["E"][0]
    assert mon["V"][0] == pytest.approx(mon["E"][0])
    # Eq. (38): V(t) <= V(0) exp(-gamma t) with some gamma > 0 over the run
    assert s["gamma_per_s"] is not None and s["gamma_per_s"] > 0
    assert np.all(mon["V"] <= mon["V"][0] * np.exp(-s["gamma_per_s"] * mon["time"]) * (1 + 1e-9))
