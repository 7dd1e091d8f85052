"""Shared fixtures. The arm FMU is built once per session (or reused when up to date).

Nothing is skipped when the FMU cannot be built: the tests that need it fail loudly.
"""

from __future__ import annotations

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
