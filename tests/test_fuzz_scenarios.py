"""Property-based fuzzing of ``reacharm run`` with generated scenario documents, valid and broken.

For every document: the exit code is 0, 1 (a check or a run failed) or 2 (refused), never a
traceback; a refusal names the file and a field; the call takes bounded time and memory;
the results already in the output directory are byte-identical unless the new attempt
completed (exit 0 or 1 with no failed run). The examples are derandomised, so CI runs the
same ones every time; the limits of the loader are lowered so that even a valid sweep stays
cheap.
"""

from __future__ import annotations

import io
import resource
import textwrap
import time
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from unittest import mock

import pytest
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from reacharm import cli
from reacharm.experiments import schema

BASE = {
    "name": "fuzz",
    "description": "a generated scenario",
    "controller": {"k": 10, "ke": 20, "zeta": 0},
    "targets": {"points": {"short": [-0.2, 0.4]}},
    "simulation": {"t_end": 0.02, "dt": 0.001},
    "checks": [{"energy_monotone": True, "max_force": 100}],
}
# every field a mutation may replace, remove, or put a value under
PATHS = [
    ("name",), ("description",), ("controller",), ("controller", "k"), ("controller", "ke"),
    ("controller", "zeta"), ("controller", "targets"), ("targets",), ("targets", "points"),
    ("targets", "points", "short"), ("targets", "ring"), ("targets", "grid"), ("simulation",),
    ("simulation", "t_end"), ("simulation", "dt"), ("simulation", "tolerance"), ("checks",),
    ("model",), ("model", "theta0"), ("model", "l0[1]"), ("model", "m[1]"), ("model", "c0"), ("compare",),
    ("outputs",), ("outputs", "ellipsoids"), ("unknown_field",),
]
SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(-1.0, 1.0), st.text(max_size=20),
    st.sampled_from([".", "..", "a/b", "x" * 200, "0.73", "1e-9", "-0.0", [[1] * 9], [0, 0.73], [1e300, 0]]),
)
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=10),
                                                      st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                      max_leaves=20)
RINGS = st.fixed_dictionaries({"n": st.one_of(st.integers(0, 12), st.just(10**8)),
                               "radius": st.floats(0.0, 0.5), "center": st.sampled_from(["start", [0.0, 0.6]])})


def _set(doc, path, value):
    node = doc
    for key in path[:-1]:
        if not isinstance(node.get(key), dict):
            node[key] = {}
        node = node[key]
    node[path[-1]] = value


def _delete(doc, path):
    node = doc
    for key in path[:-1]:
        node = node.get(key)
        if not isinstance(node, dict):
            return
    node.pop(path[-1], None)


@st.composite
def plausible(draw) -> dict:
    """A scenario that is valid most of the time: gains, targets and settings in sensible ranges."""
    doc = yaml.safe_load(yaml.safe_dump(BASE))
    gains = st.floats(0.5, 40.0, allow_nan=False)
    doc["controller"] = {"k": draw(gains), "ke": draw(st.one_of(gains, st.lists(gains, min_size=1, max_size=3))),
                         "zeta": draw(st.sampled_from([0, 0.5, 1]))}
    n = draw(st.integers(1, 3))
    doc["targets"] = {"points": {f"t{i}": [draw(st.floats(-0.75, 0.75)), draw(st.floats(-0.2, 0.75))]
                                 for i in range(n)}}
    dt = draw(st.sampled_from([0.0005, 0.001, 0.002]))
    doc["simulation"] = {"t_end": dt * draw(st.integers(1, 40)), "dt": dt}
    doc["checks"] = [{"energy_monotone": draw(st.booleans()), "max_force": draw(st.floats(0.0, 200.0))}]
    if draw(st.booleans()):
        doc["model"] = {"c0": draw(st.floats(0.0, 1.0)), "theta0": [draw(st.floats(10, 80)),
                                                                    draw(st.floats(10, 100)), draw(st.floats(5, 60))]}
    return doc


@st.composite
def documents(draw) -> bytes:
    """A scenario file: a plausible scenario with a few mutations, or text-level damage."""
    doc = draw(plausible())
    for _ in range(draw(st.sampled_from([0, 0, 0, 1, 1, 2, 3]))):
        path = draw(st.sampled_from(PATHS))
        action = draw(st.sampled_from(["set", "set", "delete", "ring"]))
        if action == "delete":
            _delete(doc, path)
        elif action == "ring":
            doc["targets"] = {"ring": draw(RINGS)}
        else:
            _set(doc, path, draw(VALUES))
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    damage = draw(st.sampled_from(["none"] * 10 + ["alias", "duplicate", "bytes", "truncate", "nest"]))
    if damage == "alias":
        text = "x: &a [1, 2, 3, 4, 5, 6, 7, 8, 9]\n" + "".join(
            f"x{i}: &a{i} [{', '.join(['*a' if i == 0 else f'*a{i - 1}'] * 9)}]\n" for i in range(8)) + text
        text = text.replace("description: a generated scenario", "description: *a7")
    elif damage == "duplicate":
        text += "name: again\n"
    elif damage == "bytes":
        return text.encode() + draw(st.binary(min_size=1, max_size=20))
    elif damage == "truncate":
        text = text[: draw(st.integers(0, max(0, len(text) - 1)))]
    elif damage == "nest":
        text += "deep: " + "[" * draw(st.integers(30, 3000)) + "\n"
    return text.encode()


GOOD = textwrap.dedent("""\
    name: fuzz
    description: earlier good results
    controller: {k: 10, ke: 20}
    targets: {points: {short: [-0.2, 0.4]}}
    simulation: {t_end: 0.02}
""")


def snapshot(d: Path) -> dict:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory, plant_fmu):
    d = tmp_path_factory.mktemp("fuzz")
    (d / "good.yaml").write_text(GOOD)
    out = d / "res"
    assert cli.main(["run", str(d / "good.yaml"), "--out", str(out), "--fmu", str(plant_fmu), "--no-plots",
                     "--jobs", "1"]) == 0
    return d, out


SMALL = {**schema.LIMITS, "runs": 12, "samples": 2_000, "targets": 50, "grid_lines": 20}


@settings(max_examples=250, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(data=documents())
def test_generated_scenarios_are_run_or_refused_cleanly(workspace, plant_fmu, data):
    d, out = workspace
    path = d / "doc.yaml"
    path.write_bytes(data)
    before = snapshot(out)
    stdout, stderr = io.StringIO(), io.StringIO()
    t0 = time.monotonic()
    with mock.patch.dict(schema.LIMITS, SMALL), redirect_stdout(stdout), redirect_stderr(stderr):
        code = cli.main(["run", str(path), "--out", str(out), "--fmu", str(plant_fmu), "--no-plots", "--jobs", "1"])
    elapsed = time.monotonic() - t0
    err = stderr.getvalue()
    assert code in (0, 1, 2), err
    event(f"exit {code}")
    assert "Traceback" not in err
    assert elapsed < 30, f"{elapsed:.1f} s"
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss < 3_000_000  # kB: bounded memory
    after = snapshot(out)
    if code == 2:
        assert err.startswith(f"error: {path}: "), err
        field = err[len(f"error: {path}: "):].split(":")[0]
        assert field and len(err) < 2000
        assert after == before
    elif " 0 failed to finish" not in stdout.getvalue():
        # a run failed: every earlier result stays as it was (the attempt goes to NAME.failed)
        kept = {k: v for k, v in before.items() if not k.split("/")[0].endswith(".failed")}
        assert {k: v for k, v in after.items() if k in kept or k.split("/")[0] in {n.split("/")[0] for n in kept}} == kept
