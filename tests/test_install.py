"""A normal install: build the wheel, install it into a fresh virtual environment, run a scenario there.

The wheel must carry the Modelica and C sources (setup.py copies them into reacharm/_data)
and build its FMUs into the user cache, from another directory than the checkout. The
fresh environment installs only the wheel; its dependencies come from this environment's
site-packages (a path line in a .pth file, which adds the directory without running this
environment's own .pth files, so the editable reacharm of the checkout stays out of reach).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "python", "modelica", "fmu/src",
           "fmu/include", "scenarios")


def _copy_sources(dst: Path) -> None:
    for name in SOURCES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
        else:
            (dst / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / name)


def test_wheel_installs_and_runs_a_scenario_from_elsewhere(tmp_path):
    src = tmp_path / "src"
    _copy_sources(src)
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(wheels)], check=True, capture_output=True, text=True)
    (wheel,) = wheels.glob("reacharm-*.whl")

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True, text=True)

    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "REACHARM_FMU_DIR")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    located = subprocess.run([str(py), "-c", "import reacharm, reacharm.resources as r; "
                              "print(reacharm.__file__); print(r.modelica_dir()); print(r.default_fmu_dir())"],
                             cwd=work, env=env, check=True, capture_output=True, text=True).stdout.split()
    assert all(Path(p).is_relative_to(tmp_path) for p in located), located  # nothing of the checkout
    assert Path(located[1]).is_relative_to(site) and Path(located[2]).is_relative_to(tmp_path / "cache")

    proc = subprocess.run([str(venv / "bin" / "reacharm"), "run", str(ROOT / "scenarios" / "quick.yaml"),
                           "--out", "results", "--no-plots", "--jobs", "1"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "all checks pass" in proc.stdout
    summary = json.loads((work / "results" / "quick" / "summary.json").read_text())
    assert summary["passed"] and Path(summary["fmu"]).is_relative_to(tmp_path / "cache")
    assert (Path(summary["fmu"]).parent / "MusculoskeletalArm.stamp").is_file()
