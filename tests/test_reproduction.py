"""``reacharm reproduce``: the paper figure by figure, from the results of the paper's scenarios.

The paper's scenarios run once for the session as `make paper` runs them (python engine, two
workers, ``reacharm stability`` of every file; tests/conftest.py's ``paper_results``); the
report is built from those files.
"""

from __future__ import annotations

import html
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

import reference_arm as ra
from reacharm import api, cli
from reacharm.analysis import muscle
from reacharm.engines.modelexchange import ModelExchange
from reacharm.outputs import reproduction

ROOT = Path(__file__).resolve().parents[1]

# what the shipped model reproduces (scenarios/README.md has the same table): a change that
# moves a figure's verdict fails here; the numbers behind them are held by the regression checks
EXPECTED = {
    2: "reproduced", 3: "reproduced", 4: "reproduced", 5: "reproduced", 6: "not reproduced",
    7: "not reproduced", 8: "partly reproduced", 9: "partly reproduced", 10: "reproduced", 11: "reproduced",
    12: "reproduced", 13: "partly reproduced", 14: "partly reproduced", 15: "not reproduced",
    16: "not comparable", 17: "partly reproduced", 18: "partly reproduced", 19: "not comparable",
    20: "reproduced", 21: "reproduced", 22: "reproduced", 23: "reproduced", 24: "partly reproduced",
    25: "not testable as published", 26: "reproduced", 27: "reproduced",
}


@pytest.fixture(scope="module")
def results(paper_results):
    """The paper's files as `make paper` runs them (tests/conftest.py, shared with tests/test_docs.py),
    with a study of the settling band alone (its samples share the six runs of the short-range sweep)."""
    out = paper_results
    if not (out / "study_band" / "study.json").is_file():
        doc = yaml.safe_load((ROOT / "scenarios" / "study_short_range.yaml").read_text())
        doc["study"]["parameters"].pop("l0Scale")
        doc["name"] = "study_band"
        path = out.parent / f"{out.name}_study_band.yaml"
        path.write_text(yaml.safe_dump(doc))
        assert cli.main(["study", str(path), "--out", str(out), "--engine", "fmu", "--jobs", "2"]) in (0, 1)
    return out


@pytest.fixture(scope="module")
def page(results, plant_fmu):
    assert cli.main(["reproduce", str(results), "--fmu", str(plant_fmu)]) == 0
    return (results / "reproduction.html").read_text()


def test_every_paper_figure_has_a_section_with_its_figure_and_verdict(results, page):
    for n in range(2, 28):
        section = page[page.index(f'<h2 id="fig{n}">'):]
        section = section[:section.index("<h2", 5)]
        assert f"Fig. {n}: " in section
        png = results / "reproduction" / f"fig{n:02d}.png"
        assert f'src="reproduction/fig{n:02d}.png"' in section and png.stat().st_size > 3_000
        verdicts = re.findall(r'<span class="\w+">([a-z ]+)</span>', section)
        assert verdicts[0] == EXPECTED[n], n
        # every claim row: the claim, our numbers, a verdict
        claims = section[:section.index("</table>")]  # the claims table comes first
        rows = re.findall(r"<tr><td>(.*?)</td><td>(.*?)</td><td>(.*?)</td>", claims)
        assert rows and all(num and re.search(r"reproduced|comparable|testable", v) for _, num, v in rows)
        if EXPECTED[n] != "not comparable":
            assert all(re.search(r"\d", num) for _, num, _ in rows), n
    assert "data:image" not in page  # linked, not embedded
    total = (results / "reproduction.html").stat().st_size + sum(
        p.stat().st_size for p in (results / "reproduction").glob("*.png"))
    assert total < 1_500_000


def test_the_closing_note_lists_every_verdict(page):
    note = page[page.index('id="verdicts"'):]
    got = dict((int(n), v) for n, v in re.findall(r'>Fig\. (\d+)</a></td><td><span class="\w+">([a-z ]+)<', note))
    assert got == EXPECTED
    counts = {v: list(EXPECTED.values()).count(v) for v in set(EXPECTED.values())}
    assert f"26 figures: " + ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) + "." in note


def test_claim_checks_and_regression_checks_are_apart(page):
    """A figure's scenario checks are listed by role: the paper's claims (limits from its words, they
    flag) apart from the regressions that hold our numbers (none of which fails)."""
    for n in (4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 20, 22, 24, 25, 26, 27):
        section = page[page.index(f'<h2 id="fig{n}">'):]
        section = section[:section.index("<h2", 5)]
        assert "Regression checks holding our own numbers" in section, n
        assert "<b>FAIL</b>" not in section
    fig8 = page[page.index('<h2 id="fig8">'):page.index('<h2 id="fig9">')]
    claims = fig8[fig8.index("Checks of the paper's claim"):fig8.index("Regression checks")]
    assert "the shortest x settling time is about 1.5 s, at ke = 30" in claims and "does not hold" in claims


def test_verdicts_say_why_from_their_numbers(page):
    """The defects the reproduction was reviewed for: each verdict's reason is the page's numbers."""
    def section(n):
        s = page[page.index(f'<h2 id="fig{n}">'):]
        return html.unescape(s[:s.index("<h2", 5)])

    assert "all 6 profiles are smooth already at ke = 5" in section(7)
    fig24 = section(24)
    assert re.search(r"with the damper D \d+\.\d mm overshoot by more than 5 mm where the spring alone does not", fig24)
    assert "G, H had no excessive overshoot" in fig24
    assert "not testable as published" in section(25) and "the paper does not give its targets" in section(25)
    assert "(from 5 to 15)" not in page
    assert re.search(r"ke = 5's ratio \d\.\d\d is above 1\.5: more elongated than ke = 25", section(18))
    assert "opposite the shoulder" not in page and "creeps into the band" not in page


def test_section_3_reads_the_stability_files(page):
    section = page[page.index('id="section3"'):page.index('id="verdicts"')]
    assert "41 of 41 runs stable on the manifold" in section
    assert "41 of 41 runs: E never increases" in section
    assert "the measured V decays at least at gamma in 41 of 41" in section
    assert re.search(r"V decays at [\d.e+-]+ \.\.\. [\d.e+-]+ 1/s measured, [\d.e+-]+ to [\d.e+-]+ times the "
                     r"guaranteed rate gamma", section)
    assert re.search(r"\d runs keep one sign pattern with one mode left; their branch matches the nonlinear "
                     r"decay within 0\.\d\d %", section)


def test_figs_2_and_3_are_the_fmus_force_law(plant_fmu):
    """The curves of Figs. 2-3 read from the FMU equal Eq. (12) of the independent numpy model."""
    with ModelExchange(plant_fmu, instance_name="fig2") as me:
        b = muscle.rate_constant(me)
        vm = np.linspace(-b, b, 9)
        fv = muscle.force_velocity(me, [5.0, 25.0], vm)
        sat = muscle.saturation(me, [-10.0, -1.0, 0.0, 3.0, 12.0])
    assert b == pytest.approx(0.9 * ra.DEFAULTS["l0"][0], rel=1e-3)
    np.testing.assert_allclose(fv["vm"], vm, atol=1e-12)
    for i, a in enumerate((5.0, 25.0)):
        for j, v in enumerate(vm):
            F, p = ra.muscle_force(np.full(9, a), np.full(9, v))
            assert fv["F"][i, j] == pytest.approx(F[0], rel=1e-4)
            assert fv["p"][j] == pytest.approx(p[0], rel=1e-4)
    np.testing.assert_allclose(sat["F"], [0.0, 0.0, 0.0, 3.0, 12.0], atol=1e-12)


def test_the_dependence_on_the_band_agrees_with_the_study_table(results, page):
    """Where Fig. 8's "fastest at ke = 30" holds along the settling band, as the page says it, is what
    the study's table gives when read directly."""
    import csv

    with (results / "study_band" / "study.csv").open() as f:
        rows = list(csv.DictReader(f))

    def fastest(row):
        t = {ke: row[f"short_k10_ke{ke}_zeta0.settling_time_s.x"] for ke in (5, 10, 15, 20, 25, 30)}
        t = {ke: float(v) for ke, v in t.items() if v}
        return min(t, key=t.get)

    held = sorted(float(r["settling_fraction"]) for r in rows if fastest(r) == 30)
    fig8 = html.unescape(page[page.index('<h2 id="fig8">'):page.index('<h2 id="fig9">')])
    line = next(l for l in fig8.split("<tr>") if "study_band" in l and "is at ke = 30" in l)
    if held:
        assert "holds for settling_fraction" in line and f"{held[0]:.3g}" in line
    else:
        assert "holds nowhere" in line
    for r in rows:
        v = float(r["settling_fraction"])
        assert f"{v:.3g} {'yes' if fastest(r) == 30 else 'no'}" in line


def test_results_of_a_shorter_run_give_a_page_not_a_crash(tmp_path, plant_fmu):
    """Any valid result of the paper files (here t_end = 1 s) gives a page: what cannot be evaluated
    is "not measured" with the reason, the rest is evaluated on what is there."""
    scenarios = [api.load_scenario(ROOT / "scenarios" / f"{n}.yaml").with_simulation(t_end=1.0)
                 for n in reproduction.PAPER_SCENARIOS]
    api.run(scenarios, engine="fmu", jobs=2, out_dir=tmp_path, plots=False)
    assert cli.main(["reproduce", str(tmp_path), "--fmu", str(plant_fmu)]) == 0
    page = (tmp_path / "reproduction.html").read_text()
    note = page[page.index('id="verdicts"'):]
    assert len(re.findall(r'>Fig\. \d+</a>', note)) == 26
    assert "not settled" in page  # 1 s is too short to settle: said, not crashed on


def test_a_damaged_run_file_makes_its_claims_not_measured(tmp_path, results, plant_fmu):
    import shutil

    copy = tmp_path / "res"
    shutil.copytree(results, copy, ignore=shutil.ignore_patterns("reproduction*"))
    import json

    summary = json.loads((copy / "paper_short_range" / "summary.json").read_text())
    entry = next(r for r in summary["runs"] if r["id"] == "short_k10_ke5_zeta0")
    run = copy / "paper_short_range" / entry["file"]
    run.write_bytes(run.read_bytes()[: run.stat().st_size // 2])
    assert cli.main(["reproduce", str(copy), "--fmu", str(plant_fmu)]) == 0
    page = (copy / "reproduction.html").read_text()
    fig4 = page[page.index('<h2 id="fig4">'):page.index('<h2 id="fig5">')]
    assert "not measured" in fig4 and "short_k10_ke5_zeta0" in fig4


def test_missing_results_name_the_scenario_to_run(tmp_path, capsys):
    assert cli.main(["reproduce", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "paper_short_range" in err and "reacharm run scenarios/paper_short_range.yaml" in err


@pytest.mark.parametrize("text, numbers", [
    ("Fig. 6: ke = 15 has the straightest path", {6}),
    ("Figs. 20-21: both converge", {20, 21}),
    ("Figs. 24, 26: with the damper", {24, 26}),
    ("Figs. 22-25: a quarter of the force", {22, 23, 24, 25}),
    ("Fig. 24, Conclusion: heterogeneity", {24}),
    ("Table 4: settles x sooner (2.49 vs 3.69 s)", set()),
])
def test_claims_name_their_figures(text, numbers):
    assert reproduction.data.figures_named(text) == numbers
