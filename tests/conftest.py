"""Shared fixtures. The arm FMU is built once per session (or reused when up to date).

Nothing is skipped when the FMU cannot be built: the tests that need it fail loudly.
"""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
for path in (ROOT / "python", ROOT / "tests"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    """Path of ``fmu/build/MusculoskeletalArm.fmu``, built first if missing or stale."""
    from reacharm import compiler

    return compiler.ensure_fmu()


@pytest.fixture(scope="session")
def fmi3_fmus() -> dict[str, Path]:
    """The three FMI 3.0 FMUs of ``reacharm build-fmu --fmi 3`` (``fmu/build/fmi3/``), built once per
    session (or reused when up to date), by model name."""
    from reacharm import api

    return api.build_fmus("all", fmi=3)


PAPER_SCENARIOS = ("paper_short_range", "paper_middle_range", "paper_virtual_damper", "all_range")


@pytest.fixture(scope="session")
def paper_results(tmp_path_factory, plant_fmu) -> Path:
    """The result files of `make paper` without its figures and reports: the paper's four files
    on the python engine, their stability (to 20 s, the ring to 60 s: each file's stability.t_end)
    on the closed-loop FMU.
    About 30 s on 2 cores, once per session."""
    from reacharm import cli

    out = tmp_path_factory.mktemp("paper")
    files = [str(ROOT / "scenarios" / f"{name}.yaml") for name in PAPER_SCENARIOS]
    common = ["--out", str(out), "--jobs", "2", "--fmu-dir", str(plant_fmu.parent)]
    assert cli.main(["run", *files, "--no-plots", *common]) == 0
    assert cli.main(["stability", *files, *common]) == 0
    return out


@pytest.fixture(scope="session")
def workspace_sweep_results(tmp_path_factory, plant_fmu) -> tuple[int, str, Path]:
    """`reacharm run scenarios/workspace_sweep.yaml --jobs 2` (python engine, with its heat map):
    (exit status, what it printed, results directory). The sweep's 339 runs take about 30 s on
    2 cores: run once per session for every test that reads them."""
    from reacharm import cli

    out = tmp_path_factory.mktemp("sweep")
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        rc = cli.main(["run", str(ROOT / "scenarios" / "workspace_sweep.yaml"), "--out", str(out),
                       "--fmu", str(plant_fmu), "--jobs", "2"])
    return rc, printed.getvalue(), out
