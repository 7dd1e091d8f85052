"""The FMU build: incremental, and clear errors for broken input.

Each error case runs ``reacharm build-fmu`` (through ``cli.main``) on a copy of the Modelica
source in a temporary directory, so the real build is never touched.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from reacharm import cli, resources

MODELICA = resources.modelica_dir()


@pytest.fixture
def source(tmp_path) -> Path:
    dst = tmp_path / "modelica"
    shutil.copytree(MODELICA, dst)
    return dst


def run_build(source: Path, out: Path, *extra: str) -> int:
    return cli.main(["build-fmu", "--model", "MusculoskeletalArm", "--modelica-dir", str(source), "--build-dir", str(out), *extra])


def test_build_is_incremental(source, tmp_path, capsys):
    out = tmp_path / "build"
    assert run_build(source, out) == 0
    fmu = out / "MusculoskeletalArm.fmu"
    first = fmu.stat().st_mtime_ns
    assert "building" in capsys.readouterr().err
    assert run_build(source, out) == 0
    assert fmu.stat().st_mtime_ns == first
    assert "building" not in capsys.readouterr().err
    # a change to the model (a new default) rebuilds it
    muscle = source / "ReachingArm" / "Muscles" / "HillMashimaMuscle.mo"
    text = muscle.read_text()
    assert 'c0(unit = "N.s/m", min = 0) = 0.2' in text
    muscle.write_text(text.replace('c0(unit = "N.s/m", min = 0) = 0.2', 'c0(unit = "N.s/m", min = 0) = 0.3'))
    assert run_build(source, out) == 0
    assert fmu.stat().st_mtime_ns != first
    assert "building" in capsys.readouterr().err


def test_modelica_syntax_error_names_the_file(source, tmp_path, capsys):
    path = source / "ReachingArm" / "Interfaces" / "PartialMusclePath.mo"
    assert "port.l = l;" in path.read_text()
    path.write_text(path.read_text().replace("port.l = l;", "port.l = = l;"))
    assert run_build(source, tmp_path / "build") == 2
    err = capsys.readouterr().err
    assert "PartialMusclePath.mo" in err and "syntax error" in err and "line" in err
    assert not (tmp_path / "build" / "MusculoskeletalArm.fmu").exists()


def test_non_affine_block_names_its_equations(source, tmp_path, capsys):
    path = source / "ReachingArm" / "Muscles" / "HillMashimaMuscle.mo"
    text = path.read_text()
    assert "  F = p*(a - (a*c + c0)*vm);" in text
    path.write_text(text.replace("  F = p*(a - (a*c + c0)*vm);", "  F^3 = (p*(a - (a*c + c0)*vm))^3;"))
    assert run_build(source, tmp_path / "build") == 2
    err = capsys.readouterr().err
    assert "not affine" in err and "muscle1.F" in err


def test_missing_c_compiler_is_a_clear_error(source, tmp_path, capsys):
    assert run_build(source, tmp_path / "build", "--cc", "no-such-compiler-here") == 2
    err = capsys.readouterr().err
    assert "no-such-compiler-here" in err and "not found" in err


def test_unknown_model_and_missing_source(tmp_path, capsys):
    assert cli.main(["build-fmu", "--model", "NoSuchModel"]) == 2
    assert "unknown model 'NoSuchModel'" in capsys.readouterr().err
    assert run_build(tmp_path / "nowhere", tmp_path / "build") == 2
    assert "does not exist" in capsys.readouterr().err
