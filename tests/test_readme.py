"""The README's Python example runs as written (from a copy of the repository's scenarios)."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Using reacharm from Python"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_library_example_runs(tmp_path, plant_fmu):
    shutil.copytree(ROOT / "scenarios", tmp_path / "scenarios")
    (tmp_path / "example.py").write_text(_example())
    proc = subprocess.run([sys.executable, "example.py"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=300, env={"PYTHONPATH": str(ROOT / "python"), "PATH": "/usr/bin:/bin",
                                            "REACHARM_FMU_DIR": str(plant_fmu.parent)})
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "['short_k10_ke20_zeta0']" in out and "True" in out
    assert "(2001,) (2001, 2) (2001, 9)" in out  # 2 s at 1 ms: time, x, lm
    # the sweep read back from its files: the same scenario and runs
    assert "my_sweep ['middle_k10_ke10_zeta0', 'middle_k10_ke20_zeta0']" in out
    summary = tmp_path / "my_results" / "my_sweep" / "summary.json"
    assert summary.is_file() and (tmp_path / "my_results" / "my_sweep" / "plots" / "paths.png").is_file()
    assert "StateSpace" in out or "A = [[" in out
