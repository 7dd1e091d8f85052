"""Faults never crash a command or leave a half-written file (one test per class of fault).

Corrupt and wrong-kind FMUs, damaged builds, a full disk (RLIMIT_FSIZE), SIGTERM and SIGINT in
each long command, commands and workers killed with SIGKILL, a lost Dask worker, concurrent
runs and unpacking, tampered results, overwrites. Each asserts the message (the file and what
is wrong), the exit status, and what is left on disk. Covered elsewhere and not repeated
here: a run that kills its worker and workers killed from outside
(tests/test_parallel.py), Ctrl-C with workers (tests/test_parallel.py), SIGTERM and an
ignored SIGINT in `reacharm run` in a real process (tests/test_bad_input.py), staging left
by a killed run (tests/test_bad_input.py).
"""

from __future__ import annotations

import gzip
import os
import re
import resource
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from reacharm import cli, compiler
from reacharm.engines import verify
from reacharm.outputs.reproduction import PAPER_SCENARIOS, Results
from test_bad_input import GOOD, run, snapshot, write
from test_parallel import SWEEP, scheduler  # noqa: F401  (the Dask cluster fixture)
from test_parallel import snapshot as results_snapshot

BIN = Path(sys.executable).parent
TWO = GOOD.replace("name: tiny", "name: two").replace("ke: 20}", "ke: [10, 20]}").replace("t_end: 0.1", "t_end: 0.5")
LONG = GOOD.replace("name: tiny", "name: long").replace("ke: 20}", "ke: [5, 10, 15, 20]}").replace(
    "t_end: 0.1", "t_end: 5.0")


@pytest.fixture(scope="module")
def fmus() -> dict[str, Path]:
    return {m: compiler.ensure_fmu(m) for m in compiler.MODELS}


def reacharm(*argv, tmpdir: Path | None = None, fsize: int | None = None, **kw) -> subprocess.CompletedProcess:
    """``reacharm ARGV`` in a process of its own (own temporary directory, file-size limit)."""
    env = dict(os.environ, **({"TMPDIR": str(tmpdir)} if tmpdir else {}))

    def limit():
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run([str(BIN / "reacharm"), *map(str, argv)], capture_output=True, text=True, env=env,
                          preexec_fn=limit, timeout=180, **kw)


def truncated_binary(fmu: Path, out: Path) -> Path:
    """A valid zip of ``fmu`` whose shared library is cut in half."""
    with zipfile.ZipFile(fmu) as zi, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zo:
        for name in zi.namelist():
            data = zi.read(name)
            zo.writestr(name, data[:len(data) // 2] if name.endswith(".so") else data)
    return out


# ---------------------------------------------------------------------- corrupt and wrong-kind FMUs
def test_a_corrupt_fmu_binary_is_refused_without_crashing(tmp_path, fmus):
    bad = truncated_binary(fmus["MusculoskeletalArm"], tmp_path / "corrupt.fmu")
    code, _, err = run("run", write(tmp_path, GOOD), "--out", tmp_path / "res", "--fmu", bad, "--no-plots")
    assert code == 2, err
    assert (f"error: {bad}: its binary binaries/linux64/MusculoskeletalArm.so crashed the process that loaded it "
            "(SIGBUS): the FMU is damaged") in err
    assert not (tmp_path / "res").exists()


@pytest.mark.parametrize("command, options, model, named", [
    ("run", ["--fmu"], "ClosedLoopReach", "abar[1] has causality 'output', expected 'input'"),
    ("run", ["--engine", "fmu", "--fmu"], "MusculoskeletalArm", "it has no variable xd[1]"),
    ("run", ["--engine", "fmu", "--plant-fmu"], "TaskSpaceController", "abar[1] has causality 'output', expected 'input'"),
    ("stability", ["--fmu"], "ClosedLoopReach", "abar[1] has causality 'output', expected 'input'"),
], ids=["closed-loop-as-arm", "arm-as-closed-loop", "controller-as-plant", "stability"])
def test_an_fmu_of_the_wrong_kind_is_refused_before_any_run(tmp_path, fmus, command, options, model, named):
    code, _, err = run(command, write(tmp_path, GOOD), "--out", tmp_path / "res", *options, fmus[model])
    assert code == 2, err
    assert f"error: {options[-1]} {fmus[model]}: cannot be used as the" in err and named in err
    assert not (tmp_path / "res").exists()


def test_the_api_refuses_an_fmu_of_the_wrong_kind_before_any_run(tmp_path, fmus):
    from reacharm import api
    from reacharm.engines import FmuError

    with pytest.raises(FmuError, match=r"cannot be used as the plant FMU .*abar\[1\] has causality 'output'"):
        api.run(write(tmp_path, GOOD), fmu=fmus["ClosedLoopReach"], out_dir=tmp_path / "res")
    assert not (tmp_path / "res").exists()


def test_a_built_fmu_that_no_longer_matches_its_stamp_is_refused_or_rebuilt(tmp_path, fmus, monkeypatch):
    for suffix in (".fmu", ".stamp"):
        (tmp_path / f"MusculoskeletalArm{suffix}").write_bytes(fmus["MusculoskeletalArm"].with_suffix(suffix).read_bytes())
    built = tmp_path / "MusculoskeletalArm.fmu"
    assert compiler.ensure_fmu(build_dir=tmp_path) == built  # intact: nothing rebuilt
    with zipfile.ZipFile(built, "a") as z:  # still a valid FMU, but not the one built
        z.writestr("documentation/x.txt", "changed")
    code, _, err = run("run", write(tmp_path, GOOD), "--out", tmp_path / "res", "--fmu", built)
    assert code == 2 and "does not match the hash its build stamp MusculoskeletalArm.stamp records" in err, err

    from reacharm.compiler import modelica_compile

    def refuse(*a, **k):
        raise modelica_compile.ModelicaError("rebuild attempted")

    monkeypatch.setattr(modelica_compile, "flatten", refuse)
    lines = []
    with pytest.raises(compiler.BuildError, match="rebuild attempted"):
        compiler.ensure_fmu(build_dir=tmp_path, log=lines.append)
    assert "does not match the hash in its build stamp MusculoskeletalArm.stamp" in lines[0]


# ---------------------------------------------------------------------- the unpacked FMUs
def test_concurrent_processes_unpack_one_fmu_once(tmp_path, fmus):
    code = ("import sys; from reacharm.engines import verify; "
            f"print(verify.unpacked(__import__('pathlib').Path({str(fmus['MusculoskeletalArm'])!r})))")
    env = dict(os.environ, TMPDIR=str(tmp_path))
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
             for _ in range(4)]
    folders = {p.communicate(timeout=60)[0].strip() for p in procs}
    assert all(p.returncode == 0 for p in procs)
    root = tmp_path / f"reacharm-fmus-{os.getuid()}"
    digest = verify.content_hash(fmus["MusculoskeletalArm"])
    assert folders == {str(root / digest)} and [p.name for p in root.iterdir()] == [digest]
    assert (root / digest / "modelDescription.xml").read_bytes() == zipfile.ZipFile(
        fmus["MusculoskeletalArm"]).read("modelDescription.xml")


def test_stale_unpacked_folders_are_removed_and_live_ones_kept(tmp_path, fmus, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(verify.tempfile, "tempdir", None)  # gettempdir reads TMPDIR again
    root = verify.cache_root()
    dead = subprocess.Popen(["true"])
    dead.wait()
    digest = "0" * 64
    (root / f".{digest}.tmp-{dead.pid}-x").mkdir(parents=True)  # a SIGKILLed unpacker's
    (root / f".{digest}.tmp-{os.getpid()}-y").mkdir()  # a live one's
    old = root / ("1" * 64)
    old.mkdir()
    os.utime(old, (time.time() - (verify.STALE_DAYS + 1) * 86400,) * 2)
    folder = verify.unpacked(fmus["MusculoskeletalArm"])
    assert sorted(p.name for p in root.iterdir()) == sorted([f".{digest}.tmp-{os.getpid()}-y", folder.name])


def test_a_killed_run_leaves_earlier_results_and_no_unpacked_fmu_behind(tmp_path, fmus):
    out, tmp = tmp_path / "res", tmp_path / "tmp"
    tmp.mkdir()
    assert run("run", write(tmp_path, GOOD.replace("name: tiny", "name: long")), "--out", out, "--fmu",
               fmus["MusculoskeletalArm"], "--no-plots")[0] == 0
    before = snapshot(out / "long")
    proc = subprocess.Popen([str(BIN / "reacharm"), "run", str(write(tmp_path, LONG, "long.yaml")), "--out", str(out),
                             "--fmu", str(fmus["MusculoskeletalArm"]), "--no-plots", "--jobs", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            env=dict(os.environ, TMPDIR=str(tmp)))
    assert proc.stderr.readline().startswith("[1/4]")  # running in both workers
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=30)
    assert snapshot(out / "long") == before  # a hidden staging directory beside it is all that is new
    # the next run cleans the staging directory; the temporary directory holds only the FMU cache
    assert reacharm("run", write(tmp_path, GOOD), "--out", out, "--fmu", fmus["MusculoskeletalArm"], "--no-plots",
                    tmpdir=tmp).returncode == 0
    assert sorted(p.name for p in out.iterdir()) == ["long", "tiny"]
    assert [p.name for p in tmp.iterdir()] == [f"reacharm-fmus-{os.getuid()}"]
    cached = list((tmp / f"reacharm-fmus-{os.getuid()}").iterdir())
    assert [p.name for p in cached] == [verify.content_hash(fmus["MusculoskeletalArm"])]


# ---------------------------------------------------------------------- a full disk
def test_a_file_size_limit_names_the_write_that_failed_and_leaves_nothing_half_written(tmp_path, fmus):
    out, scenario = tmp_path / "res", write(tmp_path, TWO)
    fmu = fmus["MusculoskeletalArm"]
    # unpacking the FMU (a fresh temporary directory: nothing cached yet)
    (tmp_path / "tmp").mkdir()
    p = reacharm("run", scenario, "--out", out, "--fmu", fmu, "--no-plots", tmpdir=tmp_path / "tmp", fsize=50_000)
    assert p.returncode == 2, p.stderr
    assert f"error: {fmu}: cannot unpack the FMU into the temporary folder" in p.stderr and "File too large" in p.stderr
    assert not out.exists()
    # writing the results, earlier ones present: they stay, and nothing cut short is left
    assert run("run", scenario, "--out", out, "--fmu", fmu, "--no-plots")[0] == 0
    before = snapshot(out)
    for jobs in ("1", "2"):
        p = reacharm("run", scenario, "--out", out, "--fmu", fmu, "--jobs", jobs, fsize=20_000)
        assert p.returncode == 2, p.stderr
        assert re.search(rf"^error: cannot write the results into {out}: {out}/two/runs/short_k10_ke(10|20)_zeta0"
                         r"\.npz: File too large$", p.stderr, re.M), p.stderr
        assert "Traceback" not in p.stderr
        assert snapshot(out) == before and sorted(x.name for x in out.iterdir()) == ["two"]


# ---------------------------------------------------------------------- signals
def _signal_in(monkeypatch, target, name: str, sig) -> None:
    """``target.name`` sends ``sig`` to this process when called (the command is then at work)."""
    def arrive(*a, **k):
        os.kill(os.getpid(), sig)
        time.sleep(5)  # the handler raises before this ends
        raise AssertionError("the signal did not stop the command")

    monkeypatch.setattr(target, name, arrive)


@pytest.mark.parametrize("sig, code, word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")],
                         ids=["sigterm", "sigint"])
@pytest.mark.parametrize("command", ["run", "stability", "report", "reproduce", "build-fmu", "export-ssp"])
def test_each_long_command_stops_on_a_signal_with_its_status(tmp_path, fmus, monkeypatch, command, sig, code, word):
    from reacharm import api
    from reacharm.outputs import report, reproduction

    scenario, out = write(tmp_path, GOOD), tmp_path / "res"
    argv = {"run": ["run", scenario, "--out", out, "--fmu", fmus["MusculoskeletalArm"]],
            "stability": ["stability", scenario, "--out", out],
            "report": ["report", out], "reproduce": ["reproduce", out], "build-fmu": ["build-fmu"],
            "export-ssp": ["export-ssp", scenario, "--run", "short_k10_ke20_zeta0", "--out", tmp_path / "a.ssp"]}
    from reacharm.experiments import stability_runs

    target = {"run": (api, "run"), "stability": (stability_runs, "stability_entries"), "report": (report, "write_report"),
              "reproduce": (reproduction, "write_reproduction"), "build-fmu": (api, "build_fmus"),
              "export-ssp": (api, "export_ssp")}[command]
    if command in ("report", "reproduce"):
        out.mkdir()
    _signal_in(monkeypatch, *target, sig)
    got, _, err = run(*argv[command])
    assert got == code and err.strip().endswith(word) and "Traceback" not in err, err
    assert not (tmp_path / "a.ssp").exists() and (not out.exists() or not list(out.iterdir()))


def test_sigterm_during_stability_in_a_real_process_exits_143(tmp_path, fmus):
    longer = LONG.replace("t_end: 5.0", "t_end: 20.0").replace("ke: [5, 10, 15, 20]", "ke: [5, 10, 15, 20, 25, 30]")
    proc = subprocess.Popen([str(BIN / "reacharm"), "stability", str(write(tmp_path, longer, "long.yaml")), "--out",
                             str(tmp_path / "res"), "--jobs", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stderr.readline().startswith("[1/6]")  # into the second of six 20 s reaches
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "terminated" in err and "Traceback" not in err, err
    assert not (tmp_path / "res" / "long").exists()


# ---------------------------------------------------------------------- workers, Dask, concurrency
def test_a_lost_dask_worker_changes_no_result(tmp_path, fmus, scheduler):  # noqa: F811
    import distributed

    scenario = write(tmp_path, SWEEP.replace("t_end: 0.3", "t_end: 1.0"), "sweep.yaml")
    fmu = fmus["MusculoskeletalArm"]
    assert run("run", scenario, "--out", tmp_path / "serial", "--fmu", fmu, "--jobs", "1", "--no-plots")[0] == 0
    with distributed.Client(scheduler) as client:
        pids = client.run(os.getpid)
        proc = subprocess.Popen([str(BIN / "reacharm"), "run", str(scenario), "--out", str(tmp_path / "dask"), "--fmu",
                                 str(fmu), "--dask", scheduler, "--no-plots"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        assert proc.stderr.readline().startswith("[1/6]")
        os.kill(next(iter(pids.values())), signal.SIGKILL)  # its nanny starts another
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert results_snapshot(tmp_path / "dask") == results_snapshot(tmp_path / "serial")


def test_two_concurrent_runs_into_one_folder_both_complete(tmp_path, fmus):
    out = tmp_path / "res"
    fmu = fmus["MusculoskeletalArm"]
    scenarios = [write(tmp_path, TWO.replace("name: two", f"name: {n}"), f"{n}.yaml") for n in ("a", "b")]
    procs = [subprocess.Popen([str(BIN / "reacharm"), "run", *map(str, order), "--out", str(out), "--fmu",
                               str(fmu), "--no-plots", "--jobs", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for order in (scenarios, scenarios[::-1])]  # both write both
    for p in procs:
        assert p.wait(timeout=120) == 0, p.stderr.read()
    assert sorted(p.name for p in out.iterdir()) == ["a", "b"]
    from reacharm.outputs.report import read_results

    found, problems = read_results(out)
    assert problems == [] and sorted(s["scenario"] for _, s in found) == ["a", "b"]


# ---------------------------------------------------------------------- tampered results
@pytest.fixture(scope="module")
def good_results(tmp_path_factory, fmus) -> Path:
    d = tmp_path_factory.mktemp("good")
    scenario = write(d, TWO.replace("simulation:", "outputs: {ellipsoids: true}\nsimulation:"))
    assert run("run", scenario, "--out", d / "res", "--fmu", fmus["MusculoskeletalArm"], "--no-plots")[0] == 0
    return d / "res"


@pytest.fixture(scope="module")
def good_csv_results(tmp_path_factory, fmus) -> Path:
    """As good_results, with the run files in gzip CSV (--csv; results written before the .npz files)."""
    d = tmp_path_factory.mktemp("good_csv")
    scenario = write(d, TWO.replace("simulation:", "outputs: {ellipsoids: true}\nsimulation:"))
    assert run("run", scenario, "--out", d / "res", "--fmu", fmus["MusculoskeletalArm"], "--no-plots",
               "--csv")[0] == 0
    return d / "res"


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def _rewrite_npz(path: Path, change) -> None:
    """Write ``path`` again with its arrays as ``change(dict of arrays)`` returns them."""
    import numpy as np

    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(path, **change(arrays))


def test_report_names_and_marks_missing_truncated_and_foreign_csv_files(tmp_path, good_csv_results):
    out = _copy(good_csv_results, tmp_path / "res")
    runs = out / "two" / "runs"
    assert run("report", out)[0] == 0
    cut = runs / "short_k10_ke10_zeta0.csv.gz"
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])
    (runs / "short_k10_ke20_zeta0.ellipsoid.csv.gz").unlink()
    short = gzip.decompress((runs / "short_k10_ke20_zeta0.csv.gz").read_bytes()).splitlines()[:100]
    (runs / "short_k10_ke20_zeta0.csv.gz").write_bytes(gzip.compress(b"\n".join(short) + b"\n"))
    (out / "other").mkdir()
    (out / "other" / "summary.json").write_text('{"runs": [')
    code, stdout, err = run("report", out)
    assert code == 1 and stdout.strip() == str(out / "report.html"), err
    expected = [f"warning: {out}/other/summary.json: not valid JSON",
                f"warning: {cut}: truncated or not a gzip file",
                f"warning: {runs}/short_k10_ke20_zeta0.csv.gz: 99 data rows, expected 501 (cut short?)",
                f"warning: {runs}/short_k10_ke20_zeta0.ellipsoid.csv.gz: missing"]
    for line, want in zip(err.splitlines(), expected):
        assert line.startswith(want), err
    page = (out / "report.html").read_text()
    assert "4 result file(s) are missing or cannot be read as complete" in page
    assert '<td class="l">short_k10_ke10_zeta0 <span class="fail">short_k10_ke10_zeta0.csv.gz: truncated' in page


def test_report_names_and_marks_damaged_npz_files(tmp_path, good_results):
    """The same for the default .npz files: cut short, missing, an array cut short, a foreign archive."""
    out = _copy(good_results, tmp_path / "res")
    runs = out / "two" / "runs"
    assert sorted(p.name for p in runs.iterdir()) == [f"short_k10_ke{ke}_zeta0{suffix}" for ke in (10, 20)
                                                       for suffix in (".ellipsoid.npz", ".npz")]
    assert run("report", out)[0] == 0
    cut = runs / "short_k10_ke10_zeta0.npz"
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])
    (runs / "short_k10_ke10_zeta0.ellipsoid.npz").write_bytes(b"not an archive")
    _rewrite_npz(runs / "short_k10_ke20_zeta0.npz", lambda a: {k: v[:100] for k, v in a.items()})
    (runs / "short_k10_ke20_zeta0.ellipsoid.npz").unlink()
    code, stdout, err = run("report", out)
    assert code == 1 and stdout.strip() == str(out / "report.html"), err
    expected = [f"warning: {cut}: truncated or not a numpy archive",
                f"warning: {runs}/short_k10_ke10_zeta0.ellipsoid.npz: truncated or not a numpy archive",
                f"warning: {runs}/short_k10_ke20_zeta0.npz: 100 samples, expected 501 (cut short?)",
                f"warning: {runs}/short_k10_ke20_zeta0.ellipsoid.npz: missing"]
    assert len(err.splitlines()) == len(expected), err
    for line, want in zip(err.splitlines(), expected):
        assert line.startswith(want), err
    page = (out / "report.html").read_text()
    assert "4 result file(s) are missing or cannot be read as complete" in page
    assert '<td class="l">short_k10_ke10_zeta0 <span class="fail">short_k10_ke10_zeta0.npz: truncated' in page


def test_each_kind_of_damage_to_an_npz_file_is_named(tmp_path, good_results):
    """Garbage, a member whose bytes changed (its CRC), a missing array, an array of the wrong shape
    or kind, arrays of different lengths, pickled objects: each a clear problem, never a crash."""
    import numpy as np

    from reacharm.outputs.integrity import ellipsoid_file_problem, run_file_problem

    src = good_results / "two" / "runs" / "short_k10_ke10_zeta0.npz"
    entry = {"simulation": {"t_end": 0.5, "dt": 0.001}}
    assert run_file_problem(src, entry) is None
    assert ellipsoid_file_problem(src.with_name("short_k10_ke10_zeta0.ellipsoid.npz")) is None

    def damaged(name: str, change=None, data: bytes | None = None) -> str | None:
        path = tmp_path / f"{name}.npz"
        path.write_bytes(src.read_bytes() if data is None else data)
        if change is not None:
            _rewrite_npz(path, change)
        return run_file_problem(path, entry)

    flipped = bytearray(src.read_bytes())
    at = len(flipped) // 2  # inside the data of a member: the archive's directory is intact
    flipped[at] ^= 0xFF
    cases = {
        "garbage": damaged("garbage", data=b"\x00" * 1000),
        "empty": damaged("empty", data=b""),
        "crc": damaged("crc", data=bytes(flipped)),
        "missing": damaged("missing", lambda a: {k: v for k, v in a.items() if k not in ("F", "V")}),
        "shape": damaged("shape", lambda a: {**a, "x": a["theta"]}),
        "kind": damaged("kind", lambda a: {**a, "E": a["E"].astype(np.int64)}),
        "length": damaged("length", lambda a: {**a, "F": a["F"][:-1]}),
        "objects": damaged("objects", lambda a: {**a, "V": np.array([{"a": 1}] * 501, dtype=object)}),
        "other run": run_file_problem(src, {"simulation": {"t_end": 1.0, "dt": 0.001}}),
    }
    assert cases["garbage"].startswith("truncated or not a numpy archive (File is not a zip file)")
    assert cases["empty"].startswith("truncated or not a numpy archive")
    assert cases["crc"].startswith("truncated or not a numpy archive (Bad CRC-32") \
        or cases["crc"].startswith("not a reacharm file of this kind"), cases["crc"]
    assert cases["missing"] == ("not a reacharm file of this kind: it has no array F, V (its arrays: time, x, v, "
                                "theta, omega, abar)")
    assert cases["shape"] == ("not a reacharm file of this kind: array x of shape (501, 3), expected "
                              "(samples, 2) floats")
    assert cases["kind"] == ("not a reacharm file of this kind: array E of shape (501,), expected "
                             "(samples,) floats")
    assert cases["length"].startswith("arrays of different lengths (time 501, x 501, "), cases["length"]
    assert cases["objects"].startswith("not a reacharm file of this kind: "), cases["objects"]
    assert cases["other run"] == "501 samples, expected 1001 (cut short?)"


def test_the_samples_of_a_damaged_npz_file_are_an_error_naming_it(tmp_path, good_results):
    """load_results reads the summaries; a run's samples from a damaged .npz raise a ValueError
    that names the file and what is wrong (numpy alone would try the bytes as a pickle)."""
    import re

    import reacharm

    out = _copy(good_results, tmp_path / "res")
    cut = out / "two" / "runs" / "short_k10_ke10_zeta0.npz"
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])
    (back,) = reacharm.load_results(out)
    with pytest.raises(ValueError, match=re.escape(f"{cut}: not a readable run file (.npz): truncated or not a "
                                                   "numpy archive")):
        back["short_k10_ke10_zeta0"].samples
    assert back["short_k10_ke20_zeta0"].samples.x.shape == (501, 2)


def test_results_of_reproduce_record_each_damaged_file_and_return_none(tmp_path, good_results, good_csv_results):
    out = tmp_path / "res"
    paper = _copy(good_results / "two", out / PAPER_SCENARIOS[0])
    text = (paper / "summary.json").read_text().replace('"scenario": "two"', f'"scenario": "{PAPER_SCENARIOS[0]}"')
    (paper / "summary.json").write_text(text)
    _copy(good_results / "two", out / PAPER_SCENARIOS[1])  # a summary of another scenario
    (paper / "runs" / "short_k10_ke10_zeta0.npz").write_bytes(b"time,x\n1,2\n")
    (paper / "stability.json").write_text("[]")
    older = _copy(good_csv_results / "two", out / PAPER_SCENARIOS[3])  # gzip CSV, as results written before
    text = (older / "summary.json").read_text().replace('"scenario": "two"', f'"scenario": "{PAPER_SCENARIOS[3]}"')
    (older / "summary.json").write_text(text.replace('"file": "runs/', '"csv": "runs/'))  # the key of before
    (older / "runs" / "short_k10_ke10_zeta0.csv.gz").write_bytes(b"time,x\n1,2\n")
    R = Results(out)
    for s, suffix, why in ((PAPER_SCENARIOS[0], ".npz", "truncated or not a numpy archive"),
                           (PAPER_SCENARIOS[3], ".csv.gz", "truncated or not a gzip file")):
        assert R.series(s, "short_k10_ke10_zeta0") is None and R.ellipsoid(s, "short_k10_ke10_zeta0") is None
        assert R.series(s, "short_k10_ke20_zeta0")["x"].shape == (501, 2)
        assert R.ellipsoid(s, "short_k10_ke20_zeta0")["D"].shape[1:] == (2, 2)
        problems = {str(p.relative_to(out)): why for p, why in R.problems}
        assert problems[f"{s}/runs/short_k10_ke10_zeta0{suffix}"].startswith(why), problems
    new, old = (R.ellipsoid(s, "short_k10_ke20_zeta0") for s in (PAPER_SCENARIOS[0], PAPER_SCENARIOS[3]))
    import numpy as np

    np.testing.assert_allclose(new["D"], old["D"], rtol=1e-5, atol=1e-9)  # either format, the same ellipsoid
    s = PAPER_SCENARIOS[0]
    assert R.entry(s, "no_such_run") is None and R.metrics(PAPER_SCENARIOS[2], "x") is None
    assert R.summary(PAPER_SCENARIOS[1]) is None and R.stability(s) is None
    from reacharm.outputs.reproduction.page import figure_checks

    assert all(c["scenario"] == s for c in figure_checks(R, 6))
    problems = {str(p.relative_to(out)): why for p, why in R.problems}
    assert problems[f"{PAPER_SCENARIOS[1]}/summary.json"] == (
        f"the summary of scenario 'two', not of {PAPER_SCENARIOS[1]!r}")
    assert problems[f"{PAPER_SCENARIOS[2]}/summary.json"] == "missing"
    assert problems[f"{s}/stability.json"].startswith("not a stability file")


# ---------------------------------------------------------------------- overwrites
def test_export_ssp_refuses_to_replace_a_file_unless_forced(tmp_path, fmus):
    scenario, target = write(tmp_path, GOOD), tmp_path / "loop.ssp"
    target.write_text("not mine")
    argv = ["export-ssp", scenario, "--run", "short_k10_ke20_zeta0", "--out", target]
    code, _, err = run(*argv)
    assert code == 2 and f"error: --out {target}: the file exists; give --force to replace it" in err
    assert target.read_text() == "not mine"
    assert "--force" in cli.parser()._subparsers._group_actions[0].choices["export-ssp"].format_help()
    code, _, err = run(*argv, "--force")
    assert code == 0, err
    assert "SystemStructure.ssd" in zipfile.ZipFile(target).namelist()


def test_an_unpacked_folder_with_files_deleted_under_it_is_unpacked_again(tmp_path, fmus, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(verify.tempfile, "tempdir", None)
    folder = verify.unpacked(fmus["MusculoskeletalArm"])
    (folder / "binaries" / "linux64" / "MusculoskeletalArm.so").unlink()  # what a temp-directory cleaner does
    assert verify.unpacked(fmus["MusculoskeletalArm"]) == folder
    assert (folder / "binaries" / "linux64" / "MusculoskeletalArm.so").is_file()
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]


def test_report_leaves_out_a_summary_without_the_fields_it_shows(tmp_path, good_results):
    import json

    out = _copy(good_results, tmp_path / "res")
    doc = json.loads((out / "two" / "summary.json").read_text())
    del doc["runs"][1]["controller"]
    (out / "two" / "summary.json").write_text(json.dumps(doc))
    code, _, err = run("report", out)
    assert code == 2 and "Traceback" not in err
    assert (f"error: {out}: no readable */summary.json or */study.json ({out}/two/summary.json: not a summary of `reacharm run`: "
            "KeyError: 'controller')") in err
    assert not (out / "report.html").exists()
