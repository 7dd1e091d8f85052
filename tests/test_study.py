"""Parameter studies (reacharm study, reacharm.study): known answers of the sensitivity indices,
reproducible seeds, failed and interrupted samples, bad study blocks, the command end to end.

Short reaches (0.3-0.5 s) on the fmu engine: a study of 40 samples takes about a second.
"""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pandas as pd
import pytest

import reacharm
from reacharm import cli
from reacharm.engines import SimulationError
from reacharm.engines.fmu_loop import FmuLoopEngine
from reacharm.experiments import runs, studies
from reacharm.experiments.scenario import ScenarioError

BASE = """
name: {name}
controller: {{k: 10, ke: {ke}}}
targets: {{points: {{short: [-0.20, 0.40]}}}}
simulation: {{t_end: {t_end}}}
"""
# ke enters the muscle forces (they grow with it), c0 a little, the settling band's fraction not at all
SCREENING = """
study:
  design: {design}
  parameters:
    ke: {{min: 10, max: 30}}
    c0: {{min: 0.15, max: 0.25}}
    settling_fraction: {{min: 0.01, max: 0.05}}
  samples: {samples}
  seed: 3
  analyse: [max_force_N]
"""


def study_file(tmp_path, text, name="s", t_end=0.5, ke="20"):
    p = tmp_path / f"{name}.yaml"
    p.write_text(textwrap.dedent(BASE.format(name=name, t_end=t_end, ke=ke)) + textwrap.dedent(text))
    return p


@pytest.fixture(scope="module")
def tmp(tmp_path_factory):
    return tmp_path_factory.mktemp("study")


@pytest.fixture(scope="module")
def sobol(tmp):
    return reacharm.study(study_file(tmp, SCREENING.format(design="sobol", samples=8), "sobol"), engine="fmu")


def test_a_setting_that_does_not_enter_the_response_has_sobol_indices_of_zero(sobol):
    assert len(sobol.rows) == 8 * (3 + 2)  # Saltelli: N (D + 2)
    # the 8 samples that differ from the base matrix only in the band fraction share its runs
    assert len(studies.plan(sobol.scenario).tasks) == 8 * (3 + 1)
    idx = sobol.indices["short_k10_ke20_zeta0.max_force_N"]["parameters"]
    # the band fraction changes settling times only: f(A_B) = f(A) exactly, both estimators vanish
    assert idx["settling_fraction"]["S1"] == 0 and idx["settling_fraction"]["ST"] == 0
    assert idx["ke"]["ST"] > 0.5 and idx["ke"]["ST"] > 100 * idx["c0"]["ST"]
    assert all(np.isfinite(v["ST_conf"]) and v["ST_conf"] >= 0 for v in idx.values())
    # and it does what it says on the quantity it sets: the band is its fraction of the 0.2 m displacement
    table = sobol.table
    band = table["short_k10_ke20_zeta0.settling_band_m.x"]
    assert np.allclose(band, np.maximum(table["settling_fraction"] * 0.2, 1e-3), rtol=1e-3)  # starts at x ~ 0


def test_morris_ranks_the_monotone_response_first(tmp):
    result = reacharm.study(study_file(tmp, SCREENING.format(design="morris", samples=4), "morris"), engine="fmu")
    assert len(result.rows) == 4 * (3 + 1)
    idx = result.indices["short_k10_ke20_zeta0.max_force_N"]["parameters"]
    ranked = sorted(idx, key=lambda p: -idx[p]["mu_star"])
    assert ranked[0] == "ke"
    assert idx["ke"]["mu"] == pytest.approx(idx["ke"]["mu_star"])  # monotone: every elementary effect > 0
    assert idx["settling_fraction"]["mu_star"] == 0 and idx["settling_fraction"]["sigma"] == 0


LHS = """
study:
  design: lhs
  parameters:
    theta0[3]: {{min: 20, max: 40}}
    c0: {{min: 0.1, max: 0.4, scale: log}}
  samples: 4
  seed: {seed}
  analyse: [settling_time_x]
"""


def test_a_seed_reproduces_the_table_exactly(tmp):
    a = reacharm.study(study_file(tmp, LHS.format(seed=7), "lhs", t_end=0.3), engine="fmu")
    b = reacharm.study(study_file(tmp, LHS.format(seed=7), "lhs", t_end=0.3), engine="fmu")
    c = reacharm.study(study_file(tmp, LHS.format(seed=8), "lhs", t_end=0.3), engine="fmu")
    pd.testing.assert_frame_equal(a.table, b.table)
    assert not np.array_equal(a.table["c0"], c.table["c0"])
    c0 = a.table["c0"]
    assert ((0.1 <= c0) & (c0 <= 0.4)).all()
    # Latin hypercube in log10(c0): one sample in each quarter of [-1, log10(0.4)]
    edges = np.linspace(-1, np.log10(0.4), 5)
    assert sorted(np.searchsorted(edges, np.log10(c0)) - 1) == [0, 1, 2, 3]
    # theta0[3] is in degrees in the table (one sample in each 5 deg stratum of 20..40)
    assert sorted((a.table["theta0[3]"] - 20) // 5) == [0, 1, 2, 3]
    # ... and in radians in the FMU
    first = studies.sample_runs(a.scenario, a.design)[0][0]
    assert first.parameters["theta0[3]"] == pytest.approx(np.radians(a.table["theta0[3]"][0]), rel=1e-15)


OAT = """
compare:
  - {metric: max_force_N, less: {ke: 20}, than: {ke: 25}, description: smaller forces with the smaller ke}
checks:
  - where: {ke: 20}
    max_force: 40
study:
  design: oat
  parameters:
    c0: {min: 0.15, max: 0.25, n: 3}
  analyse: [max_force_N]
"""


def test_a_failed_sample_is_a_row_with_its_reason(tmp, monkeypatch):
    real = FmuLoopEngine.run

    def flaky(self, target, controller, **kw):
        if kw["parameters"]["c0"] > 0.24:
            raise SimulationError(kw["run_id"], 0.125, "synthetic divergence")
        return real(self, target, controller, **kw)

    monkeypatch.setattr(FmuLoopEngine, "run", flaky)
    result = reacharm.study(study_file(tmp, OAT, "oat", t_end=0.3, ke="[20, 25]"), engine="fmu", jobs=1,
                            out_dir=tmp / "out")
    assert result.study.count == len(result.rows) == 3  # the base point c0 = 0.2 is one of the three
    rows = {row["c0"]: row for row in result.rows}
    assert sorted(rows) == [0.15, 0.2, 0.25] and [r["sample"] for r in result.rows] == [0, 1, 2]
    bad = rows[0.25]
    assert bad["status"].startswith("failed: ") and "synthetic divergence" in bad["status"]
    assert bad["passed"] is False and "short_k10_ke20_zeta0.max_force_N" not in bad
    good = rows[0.2]
    assert good["status"] == "ok" and good["short_k10_ke20_zeta0.checks[0].max_force.passed"] is True
    assert good["compare[0].passed"] is True and "short_k10_ke25_zeta0.checks[0].max_force.passed" not in good
    pair = "compare[0].short_k10_ke20_zeta0.short_k10_ke25_zeta0"
    assert good[f"{pair}.less_value"] == good["short_k10_ke20_zeta0.max_force_N"] < good[f"{pair}.than_value"]
    assert bad["compare[0].passed"] is False
    table = pd.read_csv(tmp / "out" / "oat" / "study.csv")
    assert list(table["status"].str.startswith("failed")) == [False, False, True]
    assert np.isnan(table.loc[2, "short_k10_ke20_zeta0.max_force_N"])
    curve = json.loads((tmp / "out" / "oat" / "study.json").read_text())["curves"][0]
    assert curve["x"] == [0.15, 0.2, 0.25]
    check = next(line for line in curve["lines"] if line["kind"] == "check")
    assert check["max"] == 40 and check["passed"] == [True, True, None]
    assert (tmp / "out" / "oat" / "plots" / "study_curve_c0.png").is_file()


@pytest.mark.parametrize("signal, code, word", [(KeyboardInterrupt, 130, "interrupted"),
                                                 (cli.Terminated, 143, "terminated")], ids=["ctrl-c", "sigterm"])
def test_an_interrupted_study_keeps_its_completed_samples(tmp, monkeypatch, capsys, signal, code, word):
    path = study_file(tmp, SCREENING.format(design="lhs", samples=6).replace("analyse: [max_force_N]", ""),
                      "stopped", t_end=0.3)
    real, calls = runs.execute, []

    def stop_at_the_fourth(*a, **k):
        calls.append(1)
        if len(calls) == 4:
            raise signal
        return real(*a, **k)

    monkeypatch.setattr(runs, "execute", stop_at_the_fourth)
    out = tmp / word
    assert cli.main(["study", str(path), "--engine", "fmu", "--jobs", "1", "--out", str(out)]) == code
    assert f"{word}: stopped: 3 of 6 samples complete" in capsys.readouterr().err
    table = pd.read_csv(out / "stopped" / "study.csv")
    assert list(table["sample"]) == [0, 1, 2] and (table["status"] == "ok").all()
    summary = json.loads((out / "stopped" / "study.json").read_text())
    assert summary["complete"] is False and summary["samples_done"] == 3 and summary["count"] == 6
    assert sorted(p.name for p in (out / "stopped").iterdir()) == ["study.csv", "study.json"]


@pytest.mark.parametrize("block, field, words", [
    ("design: grid\n  parameters: {l0: {min: 0.1, max: 0.2, n: 2}}", "study.parameters.l0", "l0[1]"),
    ("design: grid\n  parameters: {nonsense: {min: 0.1, max: 0.2, n: 2}}", "study.parameters.nonsense",
     "unknown name 'nonsense'"),
    ("design: grid\n  parameters: {c0: {min: 0.3, max: 0.2, n: 2}}", "study.parameters.c0.max", "> min = 0.3"),
    ("design: grid\n  parameters: {c0: {min: 0, max: 0.2, n: 2, scale: log}}", "study.parameters.c0.min",
     "a log scale"),
    ("design: fancy\n  parameters: {c0: {min: 0.1, max: 0.2}}", "study.design", "one of grid, oat"),
    ("design: grid\n  parameters: {c0: {min: 0.1, max: 0.2}}", "study.parameters.c0.n", "missing required"),
    ("design: lhs\n  parameters: {c0: {min: 0.1, max: 0.2, n: 3}}\n  samples: 4", "study.parameters.c0.n",
     "expected no n"),
    ("design: sobol\n  parameters: {c0: {min: 0.1, max: 0.2}}\n  samples: 6\n  analyse: [max_force_N]",
     "study.samples", "power of 2"),
    ("design: morris\n  parameters: {c0: {min: 0.1, max: 0.2}}\n  samples: 4", "study.analyse",
     "responses to analyse"),
    ("design: lhs\n  parameters: {c0: {min: 0.1, max: 0.2}}\n  samples: 4\n  analyse: [speed]",
     "study.analyse[0]", "a metric"),
    ("design: grid\n  parameters: {c0: {min: -1, max: 0.2, n: 2}}", "study.parameters.c0.min",
     "the FMU's range of c0"),
    ("design: grid\n  parameters: {ke: {min: 10, max: 30, n: 3}}", "study.parameters.ke", "sweep ke"),
    ("design: oat\n  parameters: {c0: {min: 0.3, max: 0.4, n: 3}}", "study.parameters.c0.base", "within [0.3, 0.4]"),
    ("design: grid\n  parameters: {c0: {min: 0.1, max: 0.2, n: 400}, 'theta0[3]': {min: 10, max: 50, n: 300}}",
     "study.parameters", "at most 100,000 runs in a study"),
])
def test_bad_study_blocks_name_the_file_and_the_field(tmp, plant_fmu, block, field, words):
    p = tmp / "bad.yaml"
    p.write_text("name: bad\ncontroller: {k: 10, ke: [20, 25]}\ntargets: {points: {short: [-0.2, 0.4]}}\n"
                 f"simulation: {{t_end: 0.3}}\nstudy:\n  {block}\n")
    with reacharm.ArmModel(plant_fmu) as model, pytest.raises(ScenarioError) as e:
        reacharm.load_scenario(p, model=model)
    assert str(e.value).startswith(f"{p}: {field}: ") and words in str(e.value)


def test_the_command_end_to_end(tmp, capsys):
    path = study_file(tmp, LHS.format(seed=7), "lhs", t_end=0.3)
    out = tmp / "cli"
    assert cli.main(["study", str(path), "--engine", "fmu", "--jobs", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "== lhs: lhs, 4 samples x 1 runs (fmu engine): 4 ok, 0 failed" in printed
    # the same samples and numbers as in this process, whatever the workers
    here = reacharm.study(path, engine="fmu", jobs=1, out_dir=tmp / "api")
    assert (out / "lhs" / "study.csv").read_bytes() == (tmp / "api" / "lhs" / "study.csv").read_bytes()
    table = pd.read_csv(out / "lhs" / "study.csv")
    assert list(table.columns[:5]) == ["sample", "theta0[3]", "c0", "status", "passed"]
    assert list(table["c0"]) == list(here.table["c0"])
    summary = json.loads((out / "lhs" / "study.json").read_text())
    assert summary["design"] == "lhs" and summary["seed"] == 7 and summary["complete"] is True
    assert summary["problem"]["bounds"][1] == pytest.approx([-1, np.log10(0.4)])
    assert cli.main(["report", str(out)]) == 0
    assert "study lhs" in (out / "report.html").read_text()
    not_a_study = tmp / "plain.yaml"
    not_a_study.write_text(textwrap.dedent(BASE.format(name="plain", t_end=0.3, ke=20)))
    assert cli.main(["study", str(not_a_study), "--out", str(out)]) == 2
    assert "plain.yaml: study: expected a study file" in capsys.readouterr().err


def test_the_shipped_study_gives_the_verdicts_its_readme_states(tmp):
    """scenarios/README.md: Fig. 8's "fastest x at ke = 30" holds for bands of 3 to 4.5 % of the
    displacement, Fig. 9's "fastest y at ke = 20" from 2 % on (the fmu engine: the continuous loop)."""
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "scenarios" / "study_settling.yaml"
    result = reacharm.study(path, engine="fmu", jobs=2)
    assert len(studies.plan(result.scenario).tasks) == 6  # 9 bands, one simulation per ke
    table = result.table.set_index("settling_fraction")
    holds = lambda source: [round(f, 3) for f, ok in table[f"{source}.passed"].items() if ok]  # noqa: E731
    assert holds("compare[0]") == [0.03, 0.035, 0.04, 0.045]
    assert holds("compare[1]") == [0.02, 0.025, 0.03, 0.035, 0.04, 0.045, 0.05]
    (curve,) = result.curves  # and the same read as intervals along the parameter, for the pages
    assert curve["claims"]["compare[0]"]["holds"] == [[0.03, pytest.approx(0.045)]]
    assert curve["claims"]["compare[1]"]["holds"] == [[0.02, 0.05]]
    ke30 = table["short_k10_ke30_zeta0.settling_time_s.x"]
    assert ke30[0.02] == pytest.approx(2.97, abs=0.01) and ke30[0.03] == pytest.approx(0.94, abs=0.01)


GRID = """
compare:
  - {metric: settling_time_y, less: {ke: 20}, than: {ke: 25}}
study:
  design: grid
  parameters:
    settling_fraction: {min: 0.01, max: 0.05, n: 3}
    c0: {min: 0.15, max: 0.25, n: 2}
"""


def test_a_grid_over_two_parameters_maps_where_each_claim_holds(tmp, monkeypatch):
    real = FmuLoopEngine.run

    def flaky(self, target, controller, **kw):
        if kw["parameters"]["c0"] > 0.24:
            raise SimulationError(kw["run_id"], 0.125, "synthetic divergence")
        return real(self, target, controller, **kw)

    monkeypatch.setattr(FmuLoopEngine, "run", flaky)
    result = reacharm.study(study_file(tmp, GRID, "grid", t_end=2.0, ke="[20, 25]"), engine="fmu", jobs=1)
    assert len(result.rows) == 6 and len(studies.plan(result.scenario).tasks) == 4  # 2 c0 x 2 ke
    region = result.region
    assert (region["x"], region["y"]) == ("settling_fraction", "c0") and region["y_values"] == [0.15, 0.25]
    holds = region["holds"]["compare[0]"]
    for row in result.rows:
        i, j = region["x_values"].index(row["settling_fraction"]), region["y_values"].index(row["c0"])
        assert holds[i][j] == (row["compare[0].passed"] if row["status"] == "ok" else None)
    # with the 1 % band ke = 20 settles y later than ke = 25; from 3 % on sooner (see study_settling.yaml)
    assert [line[0] for line in holds] == [False, True, True] and [line[1] for line in holds] == [None] * 3
