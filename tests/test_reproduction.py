"""``reacharm reproduce``: the paper figure by figure, from the results of the paper's scenarios.

The paper's scenarios run once for the session as `make paper` runs them (python engine, two
workers, ``reacharm stability`` of every file; tests/conftest.py's ``paper_results``); the
report is built from those files.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import reference_arm as ra
from reacharm import cli
from reacharm.analysis import muscle
from reacharm.engines.modelexchange import ModelExchange
from reacharm.outputs import reproduction

ROOT = Path(__file__).resolve().parents[1]

# what the shipped model reproduces (scenarios/README.md has the same table): a change that
# moves a figure's verdict fails here; the numbers behind them are held by the scenario checks
EXPECTED = {
    2: "reproduced", 3: "reproduced", 4: "reproduced", 5: "reproduced", 6: "partly reproduced",
    7: "reproduced", 8: "not reproduced", 9: "partly reproduced", 10: "reproduced", 11: "reproduced",
    12: "reproduced", 13: "partly reproduced", 14: "partly reproduced", 15: "not reproduced",
    16: "not comparable", 17: "partly reproduced", 18: "partly reproduced", 19: "not comparable",
    20: "reproduced", 21: "reproduced", 22: "reproduced", 23: "reproduced", 24: "reproduced",
    25: "not reproduced", 26: "reproduced", 27: "reproduced",
}


@pytest.fixture(scope="module")
def results(paper_results):
    """The paper's files as `make paper` runs them (tests/conftest.py, shared with tests/test_docs.py)."""
    return paper_results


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
        rows = re.findall(r"<tr><td>(.*?)</td><td>(.*?)</td><td>(.*?)</td>", section)
        assert rows and all(num and re.search(r"reproduced|comparable", v) for _, num, v in rows)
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
    assert "26 figures: 2 not comparable, 3 not reproduced, 6 partly reproduced, 15 reproduced." in note


def test_claims_are_backed_by_scenario_checks(page):
    """Each figure with a comparable claim names the scenario checks that hold its numbers."""
    for n in (4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 20, 22, 24, 25, 26, 27):
        section = page[page.index(f'<h2 id="fig{n}">'):]
        section = section[:section.index("<h2", 5)]
        assert "Scenario checks holding these numbers" in section, n
        assert "<b>FAIL</b>" not in section


def test_section_3_reads_the_stability_files(page):
    section = page[page.index('id="section3"'):page.index('id="verdicts"')]
    assert "41 of 41 runs stable on the manifold" in section
    assert "41 of 41 runs: E never increases" in section
    assert "the measured V decays at least at gamma in 41 of 41" in section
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
    assert reproduction._figures_named(text) == numbers
