"""The numbers the docs quote are what the code gives today.

Every ``<!-- generated:NAME -->`` block of README.md, scenarios/README.md and docs/*.md is
rendered again from results computed in this session (tests/conftest.py: the paper's files as
`make paper` runs them, and the workspace sweep) and compared with the text in the docs. A
block that differs fails with the one command that rewrites it.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from reacharm.outputs import docblocks, docrules

ROOT = Path(__file__).resolve().parents[1]
FIX = "rewrite the blocks with `make docs` after `make paper` and the workspace sweep (see README.md)"


def _blocks_present() -> set[str]:
    return {name for path in docblocks.doc_files(ROOT) for name, _ in docblocks.blocks_in(path.read_text())}


def test_every_block_the_code_knows_is_in_the_docs():
    assert _blocks_present() == set(docblocks.BLOCKS)


def test_the_paper_blocks_are_what_the_paper_runs_give(paper_results, plant_fmu):
    differ, skipped = docblocks.update(ROOT, paper_results, check=True, fmu=plant_fmu)
    assert differ == [], f"{', '.join(differ)}: {FIX}"
    assert [s.split(" (")[0] for s in skipped] == ["scenarios/README.md: workspace"]


def test_the_workspace_block_is_what_the_sweep_gives(workspace_sweep_results):
    rc, _, out = workspace_sweep_results
    assert rc == 0
    differ, skipped = docblocks.update(ROOT, out, check=True)
    assert differ == [], f"{', '.join(differ)}: {FIX}"
    assert "scenarios/README.md: workspace" not in " ".join(skipped)


def _doc_with(tmp_path, body: str) -> Path:
    (tmp_path / "docs").mkdir()
    doc = tmp_path / "docs" / "x.md"
    doc.write_text(f"# x\n\nkept\n\n<!-- generated:stability -->\n{body}\n<!-- /generated:stability -->\n\nkept too\n")
    return doc


def test_a_stale_block_is_rewritten_and_nothing_else(tmp_path, paper_results, capsys):
    doc = _doc_with(tmp_path, "| 1 | stale |")
    assert docblocks.main([str(paper_results), "--root", str(tmp_path), "--check"]) == 1
    assert "differs docs/x.md: stability" in capsys.readouterr().out
    assert "stale" in doc.read_text()  # --check changes nothing
    assert docblocks.main([str(paper_results), "--root", str(tmp_path)]) == 0
    text = doc.read_text()
    assert text.startswith("# x\n\nkept\n\n<!-- generated:stability -->\n") and text.endswith("kept too\n")
    assert "stale" not in text and "| middle, ke = 30 | branch |" in text
    assert docblocks.main([str(paper_results), "--root", str(tmp_path), "--check"]) == 0


def test_bad_input_is_a_message_naming_what_is_wrong(tmp_path, capsys):
    doc = _doc_with(tmp_path, "x")
    doc.write_text(doc.read_text().replace("stability", "stabilty"))
    assert docblocks.main([str(tmp_path), "--root", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "docs/x.md: unknown generated block(s) stabilty" in err and "known: short-range" in err
    assert docblocks.main([str(tmp_path / "nowhere"), "--root", str(tmp_path)]) == 2
    assert "nowhere: no such results directory" in capsys.readouterr().err


def test_missing_results_leave_the_block_and_say_which_file(tmp_path, capsys):
    doc = _doc_with(tmp_path, "as it was")
    (tmp_path / "results").mkdir()
    assert docblocks.main([str(tmp_path / "results"), "--root", str(tmp_path), "--check"]) == 0
    out = capsys.readouterr().out
    assert "skipped docs/x.md: stability" in out and "paper_short_range/stability.json is missing" in out
    assert "as it was" in doc.read_text()


def test_the_ring_sentence_follows_the_overshoots(tmp_path, paper_results):
    """The words come from the values: give G an overshoot without the damper and the ring
    findings name it among the extension targets that overshoot, and as removed by the damper."""
    shutil.copytree(paper_results / "all_range", tmp_path / "all_range")
    path = tmp_path / "all_range" / "summary.json"
    summary = json.loads(path.read_text())
    before = docblocks.render("all-range", docrules.Results(paper_results))
    for run in summary["runs"]:
        if run["id"] == "G_k10_ke25_zeta0":
            run["metrics"]["overshoot_m"] = 0.005
    path.write_text(json.dumps(summary))
    after = docblocks.render("all-range", docrules.Results(tmp_path))
    assert "of the extension targets F, G, H: F." in " ".join(before.split())
    flat = " ".join(after.split())
    assert "of the extension targets F, G, H: F and G." in flat
    assert "G 5.0 mm" in flat and "The damper removes the overshoot at F and G" in flat


@pytest.mark.parametrize("value, text", [(0.0007, "+0.07 %"), (-0.1335, "-13.35 %"), (-4e-6, "0.00 %"),
                                          (3e-7, "0.00 %")])
def test_signed_percentages(value, text):
    assert docrules.signed_pct(value) == text
