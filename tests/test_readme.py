"""Every command and Python snippet of the README and the docs runs as written.

The fenced ```sh and ```python blocks of README.md, scenarios/README.md, docs/*.md and
modelica/README.md run in document order, each file in a fresh directory that looks like the
repository root (its .venv, fmu, python, modelica and scenarios linked in), so that what they
write (results/, loop.ssp, ...) stays out of the checkout. NOT_RUN lists the commands that
are not run, each with its reason; a command added to the docs runs unless it is listed there.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from reacharm.outputs import docblocks, docrules

ROOT = Path(__file__).resolve().parents[1]

# (file, command as written without its comment) -> why the test does not run it
_PAPER = "make paper's commands: tests/conftest.py's paper_results runs them, without figures, for tests/test_docs.py"
NOT_RUN = {
    ("README.md", "make paper"): "the main job (a minute or more); " + _PAPER,
    ("README.md", "make test"): "the whole test suite, of which this test is part",
    ("README.md", "make bench"): "benchmarks, about 8 minutes; not tests",
    ("README.md", "make bench-quick"): "benchmarks, about a minute; not tests",
    ("README.md", ".venv/bin/reacharm run scenarios/*.yaml --out results"):
        "every scenario file, the 339-run workspace sweep included; tests/test_runner.py runs each file",
    ("README.md", ".venv/bin/reacharm reproduce results"):
        "needs the results of the four paper files (make paper); tests/test_reproduction.py runs it on them",
    ("README.md", ".venv/bin/reacharm run scenarios/workspace_sweep.yaml --jobs 2"):
        "the 339-run sweep; tests/conftest.py's workspace_sweep_results runs it so",
    ("README.md", ".venv/bin/reacharm run scenarios/workspace_sweep.yaml --dask local"):
        "the 339-run sweep again, on Dask; tests/test_parallel.py runs scenarios on Dask clusters",
    ("README.md", ".venv/bin/reacharm run scenarios/workspace_sweep.yaml --dask tcp://scheduler:8786"):
        "needs a Dask scheduler at that address",
    ("scenarios/README.md", ".venv/bin/reacharm run scenarios/paper_*.yaml scenarios/all_range.yaml --out results"):
        _PAPER,
    ("scenarios/README.md", ".venv/bin/reacharm stability scenarios/paper_*.yaml scenarios/all_range.yaml --out results"):
        _PAPER,
    ("scenarios/README.md", ".venv/bin/reacharm report results"): _PAPER,
    ("scenarios/README.md", ".venv/bin/reacharm reproduce results"): _PAPER,
}
DOCS = ("README.md", "scenarios/README.md", "docs/model.md", "docs/ssp.md", "modelica/README.md")

FENCE = re.compile(r"^```(sh|python|yaml)\n(.*?)^```$", re.S | re.M)


def blocks(rel: str) -> list[tuple[str, str]]:
    return [(m[1], m[2]) for m in FENCE.finditer((ROOT / rel).read_text())]


def commands(script: str) -> list[str]:
    """The lines of a sh block without their comments."""
    return [line.split("  #")[0].split(" # ")[0].strip() for line in script.splitlines()
            if line.strip() and not line.lstrip().startswith("#")]


def _root_copy(tmp_path: Path) -> Path:
    for name in (".venv", "fmu", "python", "modelica", "scenarios", "tests"):
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def _run(argv, cwd, timeout=600, **kw):
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env["PYTHONPATH"] = str(ROOT / "python")
    env["MPLBACKEND"] = "Agg"
    proc = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env, **kw)
    assert proc.returncode == 0, f"{argv}: exit {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


def run_doc(rel: str, cwd: Path) -> dict[str, str]:
    """Run the sh and python blocks of ``rel`` in order; the output of each, by its text."""
    out = {}
    for i, (lang, body) in enumerate(blocks(rel)):
        if lang == "sh":
            for cmd in commands(body):
                if (rel, cmd) in NOT_RUN:
                    continue
                out[cmd] = _run(["bash", "-c", cmd], cwd)
        elif lang == "python":
            script = cwd / f"snippet{i}.py"
            script.write_text(body)
            out[body] = _run([str(ROOT / ".venv" / "bin" / "python"), script.name], cwd)
    return out


def test_every_command_not_run_is_in_the_docs():
    written = {(rel, cmd) for rel in DOCS for lang, body in blocks(rel) if lang == "sh" for cmd in commands(body)}
    assert set(NOT_RUN) <= written, set(NOT_RUN) - written
    assert set(DOCS) == {str(p.relative_to(ROOT)) for p in docblocks.doc_files(ROOT)}


@pytest.mark.slow
def test_the_readme_runs_as_written(tmp_path, plant_fmu):
    root = _root_copy(tmp_path)
    out = run_doc("README.md", root)
    example = next(body for lang, body in blocks("README.md") if lang == "python")
    printed = out[example]
    assert "['short_k10_ke20_zeta0']" in printed and "True" in printed
    assert "(2001,) (2001, 2) (2001, 9)" in printed  # 2 s at 1 ms: time, x, lm
    assert "StateSpace" in printed or "A = [[" in printed
    assert (root / "my_results" / "my_sweep" / "summary.json").is_file()
    assert (root / "my_results" / "my_sweep" / "plots" / "paths.png").is_file()
    assert "Co-Simulation" in out[".venv/bin/fmpy info fmu/build/MusculoskeletalArm.fmu"]
    # the stability command shown above the README's decay-rate table gives that table
    results = docrules.Results(root / "results")
    rows = [(str(ke), "paper_middle_range", docrules.rid("middle", ke)) for ke in docrules.KES]
    table = docrules.stability_table(results, rows, extra=False)
    assert table in (ROOT / "README.md").read_text()
    assert (root / "results" / "report.html").is_file()


def test_the_example_scenario_passes_its_checks(tmp_path, plant_fmu):
    """scenarios/README.md's scenario example, as a file, passes its own checks."""
    yaml = next(body for lang, body in blocks("scenarios/README.md") if lang == "yaml")  # the first: the example
    (tmp_path / "my_sweep.yaml").write_text(yaml)
    printed = _run([str(ROOT / ".venv" / "bin" / "reacharm"), "run", "my_sweep.yaml", "--out", "results"],
                   tmp_path)
    assert "2 runs, 0 failed to finish; all checks pass" in printed


RUNNABLE = [rel for rel in DOCS[1:] if any(lang in ("sh", "python") and
            any((rel, c) not in NOT_RUN for c in (commands(body) if lang == "sh" else [body]))
            for lang, body in blocks(rel))]


@pytest.mark.slow
@pytest.mark.parametrize("rel", RUNNABLE)
def test_the_docs_run_as_written(rel, tmp_path, plant_fmu):
    root = _root_copy(tmp_path)
    out = run_doc(rel, root)
    assert out
    if rel == "docs/ssp.md":
        assert (root / "loop.ssp").is_file() and (root / "loop.fmu").is_file()
