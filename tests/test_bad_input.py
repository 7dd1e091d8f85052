"""Bad input never hangs the runner and never costs earlier results (one test per class of defect).

Every malformed input is written here; each must give a message naming the file and the
field, exit code 2 (or 1 for a run that fails while running), no traceback, bounded time,
and leave the results already in the output directory as they were.
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from reacharm import cli
from reacharm.analysis.lyapunov import energy_monotone
from reacharm.experiments.checks import Check, Selector
from reacharm.outputs import atomic

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

GOOD = """\
name: tiny
description: one short reach
controller: {k: 10, ke: 20}
targets:
  points: {short: [-0.20, 0.40]}
simulation: {t_end: 0.1, dt: 0.001}
checks:
  - energy_monotone: true
"""


def write(tmp_path, text, name="s.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def run(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


def snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture
def results(tmp_path, plant_fmu):
    """An output directory holding good results of the scenario ``tiny``."""
    out = tmp_path / "res"
    code, _, err = run("run", write(tmp_path, GOOD, "good.yaml"), "--out", out, "--fmu", plant_fmu, "--no-plots")
    assert code == 0, err
    return out


def refused(tmp_path, plant_fmu, results, text, field, *, name="bad.yaml", raw: bytes | None = None) -> str:
    """Run a bad scenario into ``results``: exit 2, a message naming file and field, nothing changed."""
    path = tmp_path / name
    if raw is not None:
        path.write_bytes(raw)
    else:
        path.write_text(textwrap.dedent(text))
    before = snapshot(results)
    t0 = time.monotonic()
    code, _, err = run("run", path, "--out", results, "--fmu", plant_fmu, "--no-plots")
    assert time.monotonic() - t0 < 20
    assert code == 2, err
    assert err.startswith(f"error: {path}: {field}"), err
    assert "Traceback" not in err and len(err) < 1000
    assert snapshot(results) == before
    return err


# ---------------------------------------------------------------------- 1. unbounded documents
BOMB = """\
name: tiny
a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g]
i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h]
"""


@pytest.mark.parametrize("field", ["description: *i", "name: *i", "targets: {points: {short: *i}}"])
def test_an_alias_bomb_is_refused_before_it_is_expanded(tmp_path, plant_fmu, results, field):
    text = BOMB + field + "\ncontroller: {k: 10}\nsimulation: {t_end: 0.1}\n"
    if "targets" not in field:
        text += "targets: {points: {short: [-0.2, 0.4]}}\n"
    err = refused(tmp_path, plant_fmu, results, text, "(yaml)")
    assert "100,000 values with every YAML alias expanded" in err


@pytest.mark.parametrize("targets, field", [
    ("ring: {n: 100000000, radius: 0.1}", "targets.ring.n"),
    ("grid: {x: {min: -0.5, max: 0.5, n: 100000000}, y: {min: 0.1, max: 0.5, n: 3}}", "targets.grid.x.n"),
    ("grid: {x: {min: -0.5, max: 0.5, n: 1000}, y: {min: 0.1, max: 0.5, n: 1000}}", "targets.grid"),
])
def test_huge_rings_and_grids_are_refused_before_expansion(tmp_path, plant_fmu, results, targets, field):
    text = GOOD.replace("points: {short: [-0.20, 0.40]}", targets)
    err = refused(tmp_path, plant_fmu, results, text, field)
    assert "at most" in err or "<= 10,000" in err or "<= 1,000" in err


def test_a_huge_sweep_is_refused_before_expansion(tmp_path, plant_fmu, results):
    sweep = "[" + ", ".join(str(k) for k in range(1, 101)) + "]"
    text = GOOD.replace("controller: {k: 10, ke: 20}", f"controller: {{k: {sweep}, ke: {sweep}, zeta: {sweep}}}")
    assert "100,000 runs" in refused(tmp_path, plant_fmu, results, text, "controller")


# ---------------------------------------------------------------------- 2. run ids
def test_runs_that_differ_get_different_ids(tmp_path, plant_fmu):
    from reacharm.engines import ArmModel
    from reacharm.experiments.scenario import load

    with ArmModel(plant_fmu) as model:
        s = load(write(tmp_path, GOOD.replace("ke: 20", "ke: [20, 20.000001, 20.0000000001]")), model)
        ids = [r.run_id for r in s.runs]
        assert ids == ["short_k10_ke20_zeta0", "short_k10_ke20.000001_zeta0", "short_k10_ke20.0000000001_zeta0"]
        s = load(write(tmp_path, GOOD.replace("k: 10", "k: [10, 10.00000001]")), model)
        assert len({r.run_id for r in s.runs}) == 2


# ---------------------------------------------------------------------- 3. names that are paths
@pytest.mark.parametrize("name", [".", "..", ".hidden", "a/b", "tiny.failed", "x" * 101])
def test_names_that_would_leave_or_shadow_the_output_directory_are_refused(tmp_path, plant_fmu, results, name):
    refused(tmp_path, plant_fmu, results, GOOD.replace("name: tiny", f"name: '{name}'"), "name")
    assert sorted(p.name for p in results.parent.iterdir()) == sorted(["res", "good.yaml", "bad.yaml"])


# ---------------------------------------------------------------------- 4. tracebacks
def test_out_naming_a_file_or_an_unwritable_place_is_a_clear_error(tmp_path, plant_fmu):
    scen = write(tmp_path, GOOD)
    afile = tmp_path / "afile"
    afile.write_text("keep me")
    code, _, err = run("run", scen, "--out", afile, "--fmu", plant_fmu)
    assert code == 2 and err == f"error: --out {afile}: expected a directory, got a file\n"
    assert afile.read_text() == "keep me"
    code, _, err = run("run", scen, "--out", "/sys/reacharm-results", "--fmu", plant_fmu)
    assert code == 2 and err.startswith("error: --out /sys/reacharm-results: cannot write there:") and "Traceback" not in err


@pytest.mark.parametrize("raw, text", [
    (b"\x00\x01\x02binary\xff", "expected a YAML text file, got binary data"),
    ("name: tiny\ndescription: caf\xe9\n".encode("latin-1"), "expected UTF-8 text, byte 27 is not"),
    (b"[" * 20000, "nested at most 40 levels deep"),
    (b"a:\n" + b"".join(b"  " * i + b"- \n" for i in range(1, 60)), "nested at most 40 levels deep"),
])
def test_binary_non_utf8_and_deeply_nested_files_are_scenario_errors(tmp_path, plant_fmu, results, raw, text):
    err = refused(tmp_path, plant_fmu, results, None, "(", raw=raw)
    assert text in err


# ---------------------------------------------------------------------- 5. failed runs keep earlier results
def test_a_run_that_fails_keeps_the_earlier_results_and_reports_beside_them(tmp_path, plant_fmu, results):
    before = snapshot(results / "tiny")
    scen = write(tmp_path, GOOD.replace("k: 10", "k: 1.0e300"), "diverging.yaml")
    code, out, err = run("run", scen, "--out", results, "--fmu", plant_fmu, "--no-plots")
    assert code == 1 and "Traceback" not in err
    assert snapshot(results / "tiny") == before  # the good results are untouched
    attempt = json.loads((results / "tiny.failed" / "summary.json").read_text())
    assert attempt["runs"][0]["status"] == "failed" and attempt["runs"][0]["error"]
    assert f"the previous results in {results / 'tiny'} are kept" in out and str(results / "tiny.failed") in out
    # a later complete run replaces the results and removes the failed attempt
    code, _, _ = run("run", write(tmp_path, GOOD.replace("ke: 20", "ke: 21"), "good2.yaml"), "--out", results,
                     "--fmu", plant_fmu, "--no-plots")
    assert code == 0 and not (results / "tiny.failed").exists()
    assert json.loads((results / "tiny" / "summary.json").read_text())["runs"][0]["id"] == "short_k10_ke21_zeta0"


# ---------------------------------------------------------------------- 6. checks that check nothing
def test_a_check_that_selects_no_run_is_refused(tmp_path, plant_fmu, results):
    text = GOOD.replace("  - energy_monotone: true", "  - where: {ke: 99}\n    max_force: 10")
    assert "matching at least one run, matched none" in refused(tmp_path, plant_fmu, results, text,
                                                                 "checks[0].where")


def test_energy_monotone_is_not_applicable_when_every_step_saturates():
    e = energy_monotone(np.array([1.0, 2.0, 3.0]), np.array([True, True, True]))
    assert e["value"] is None and e["intervals_checked"] == 0
    from reacharm.experiments.records import EnergyMonotone, Metrics, PerAxis, PerSide
    from reacharm.experiments.runs import RunOutcome
    from reacharm.outputs.tables import run_table

    m = Metrics(final_error_m=0.0, settling_time_s=PerAxis(0.0, 0.0), settling_band_m=PerAxis(1e-3, 1e-3),
                settling_band_rule=PerAxis("", ""), speed_settling_time_s=0.0, speed_settling_threshold_mps=0.0,
                speed_peaks=0, overshoot_m=0.0, peak_speed_mps=0.0, max_path_deviation_m=0.0,
                path_deviation_m=PerSide(0.0, 0.0), max_force_N=0.0, energy_monotone=EnergyMonotone(**e),
                saturated_fraction=1.0)
    check = Check("energy_monotone", {}, Selector({}), "checks[0].energy_monotone")
    out = check.evaluate(None, m)
    assert out.passed is None and out.status == "not applicable" and "saturated" in out.notes["why"]
    o = RunOutcome(spec=type("S", (), {"run_id": "r"})(), result=None, error=None, metrics=m, checks=[out])
    assert o.passed and "not applicable: checks[0].energy_monotone" in run_table([("s", o)])
    assert energy_monotone(np.array([1.0, 2.0]), np.array([False, False]))["value"] is False


# ---------------------------------------------------------------------- 7. duplicate keys
@pytest.mark.parametrize("text, line", [
    (GOOD.replace("points: {short: [-0.20, 0.40]}", "points:\n    short: [-0.2, 0.4]\n    short: [-0.4, 0.2]"), 7),
    (GOOD.replace("controller: {k: 10, ke: 20}", "controller:\n  k: 10\n  ke: 20\n  ke: 25"), 6),
])
def test_duplicate_keys_are_refused_with_their_line(tmp_path, plant_fmu, results, text, line):
    assert "duplicate key" in refused(tmp_path, plant_fmu, results, text, f"line {line}")


# ---------------------------------------------------------------------- 8. values refused before any run
@pytest.mark.parametrize("change, field, text", [
    (("t_end: 0.1", "t_end: 1.0e300"), "simulation.t_end", "at most 1,000,000 steps"),
    (("dt: 0.001", "dt: 1.0e-9"), "simulation.t_end", "at most 1,000,000 steps"),
    (("dt: 0.001", "dt: 1.0"), "simulation.dt", "no longer than t_end"),
    (("dt: 0.001", "dt: 0.001, tolerance: 1.0e300"), "simulation.tolerance", "between 1e-12 and 0.01"),
    (("[-0.20, 0.40]", "[0, 0.73]"), "targets.points.short", "within reach"),
    (("name: tiny", "name: tiny\nmodel: {'l0[1]': 0}"), "model", "with l0[1] = 0 the model cannot start: "
                                                               "model_outputs returned -nan for 'p[1]'"),
    (("name: tiny", "name: tiny\nmodel: {'l0[1]': -0.1}"), "model.l0[1]", ">= 0 (the FMU's range of l0[1])"),
    (("name: tiny", "name: tiny\nmodel: {'m[1]': -1}"), "model.m[1]", ">= 0 (the FMU's range of m[1])"),
    (("name: tiny", "name: tiny\nmodel: {Ic: [0.01, -1, 0.001]}"), "model.Ic[1]", ">= 0 (the FMU's range of Ic[2])"),
])
def test_values_that_cannot_run_are_refused_before_any_run(tmp_path, plant_fmu, results, change, field, text):
    assert text in refused(tmp_path, plant_fmu, results, GOOD.replace(*change), field)


# ---------------------------------------------------------------------- 9. interrupts
def test_staging_left_by_a_killed_run_is_cleaned_and_live_ones_are_not(tmp_path, plant_fmu, results):
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = results / f".tiny.tmp-{dead.pid}-abcdef"
    live = results / f".tiny.tmp-{os.getpid() + 0}-ghijkl"  # this process: alive
    stale.mkdir()
    live.mkdir()
    code, _, _ = run("run", write(tmp_path, GOOD), "--out", results, "--fmu", plant_fmu, "--no-plots")
    assert code == 0 and not stale.exists() and live.exists()


def test_the_swap_is_one_atomic_exchange(tmp_path, monkeypatch):
    """Replacing an existing directory never renames it away first (no moment without results)."""
    dest = tmp_path / "x"
    atomic.write_atomically(dest, lambda d: (d / "a").write_text("1"))
    renames = []
    real = os.rename
    monkeypatch.setattr(os, "rename", lambda a, b: renames.append((a, b)) or real(a, b))
    atomic.write_atomically(dest, lambda d: (d / "b").write_text("2"))
    assert renames == [] and sorted(p.name for p in dest.iterdir()) == ["b"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]


LONG = GOOD.replace("ke: 20}", "ke: [5, 10, 15, 20, 25, 30]}").replace("t_end: 0.1", "t_end: 5.0")


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["sigterm", "sigint-ignored"])
def test_signals_stop_the_runner_cleanly_even_when_sigint_was_ignored_at_start(tmp_path, plant_fmu, sig, code):
    first = write(tmp_path, GOOD.replace("name: tiny", "name: first"), "first.yaml")
    long = write(tmp_path, LONG.replace("name: tiny", "name: long"), "long.yaml")
    out = tmp_path / "res"

    def ignore_sigint():  # what a background job of a non-interactive shell starts with
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    proc = subprocess.Popen([str(BIN / "reacharm"), "run", str(first), str(long), "--out", str(out), "--fmu",
                             str(plant_fmu), "--no-plots", "--jobs", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=ignore_sigint)
    deadline = time.monotonic() + 120
    while not (out / "first" / "summary.json").exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    time.sleep(0.2)  # into the long scenario
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err and "results kept in" in err
    assert sorted(p.name for p in out.iterdir()) == ["first"]  # no staging directory left behind


# ---------------------------------------------------------------------- 10. messages
def test_a_document_that_is_not_a_mapping_says_so_briefly(tmp_path, plant_fmu, results):
    err = refused(tmp_path, plant_fmu, results, "- " + "[1, 2, 3]\n- " * 50 + "x\n", "(document)")
    assert "expected a mapping of scenario fields" in err and "got a list" in err


def test_a_misspelt_option_prints_the_sub_commands_usage(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", "x.yaml", "--jbos", "1"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "usage: reacharm run" in err and "unrecognized arguments: --jbos 1" in err


def test_a_flat_list_of_nine_ke_is_a_sweep_and_the_table_says_so(tmp_path, plant_fmu):
    scen = write(tmp_path, GOOD.replace("ke: 20", "ke: [20, 21, 22, 23, 24, 25, 26, 27, 28]")
                 .replace("t_end: 0.1", "t_end: 0.01"))
    code, out, _ = run("run", scen, "--out", tmp_path / "res", "--fmu", plant_fmu, "--no-plots", "--jobs", "1")
    assert code == 0 and out.count("short_k10_ke") == 9
    assert "controller.ke: a list of 9 numbers, read as a sweep of 9 values" in out
    assert "[[ke1, ..., ke9]]" in out
