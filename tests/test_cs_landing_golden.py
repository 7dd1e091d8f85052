"""The Co-Simulation steps that land on the communication point compute, bit for bit, what every
step computed before dense output (fmu/src/layer.h, before ``RUN_CARRY``).

``tests/data/cs_landing_golden.json`` holds the numbers of the FMUs built from the layer
without dense output (``tests/data/make_cs_landing_golden.py`` wrote it): the arm FMU driven
as the python engine drives it (inputs and slopes set every 1 to 5 samples, plain steps in
between, which landed then and land today when told to), the closed-loop FMU after the first step of a run, and its first 0.4 s with every
step landing. The test replays the same calls on today's FMUs and asks for the same bits: the
python engine and the fmu engine told to land (the stability analysis) get what they got
before.
"""

from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path

import pytest

from reacharm import compiler

DATA = Path(__file__).resolve().parent / "data"
sys.path.insert(0, str(DATA))
import make_cs_landing_golden as make  # noqa: E402

GOLDEN = json.loads((DATA / "cs_landing_golden.json").read_text())


@pytest.fixture(scope="module")
def unpacked(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("landing")
    out = {}
    for model in ("MusculoskeletalArm", "ClosedLoopReach"):
        target = root / model
        with zipfile.ZipFile(compiler.ensure_fmu(model)) as zf:
            zf.extractall(target)
        out[model] = str(target)
    return out


def test_the_golden_file_is_of_these_signals():
    assert GOLDEN["logged"] == make.ARM_LOGGED and GOLDEN["closed_loop_logged"] == make.CLOSED_LOOP_LOGGED
    assert len(GOLDEN["arm"]["linear"]) == len(GOLDEN["arm"]["constant"]) == make.STEPS // make.KEEP


@pytest.mark.parametrize("hold", ["linear", "constant"])
def test_a_driven_arm_told_to_land_computes_what_it_computed_before_dense_output(unpacked, hold):
    assert make.arm_sequence(unpacked["MusculoskeletalArm"], hold, land=True) == GOLDEN["arm"][hold]
    # left to itself between the controller points it carries on: other bits, within the
    # tolerance (1e-6 relative, on inputs swinging by 60 N)
    dense = make.arm_sequence(unpacked["MusculoskeletalArm"], hold)
    assert dense != GOLDEN["arm"][hold]
    assert max(abs(a - b) for r, g in zip(dense, GOLDEN["arm"][hold]) for a, b in zip(r[:2], g[:2])) < 5e-6


def test_the_first_step_of_a_run_lands_as_before(unpacked):
    assert make.closed_loop_first_step(unpacked["ClosedLoopReach"]) == GOLDEN["closed_loop_first_step"]


def test_a_block_of_steps_told_to_land_computes_what_every_step_computed_before(unpacked):
    """reacharm_fmi2DoStepsLog with land (what the stability analysis asks the fmu engine for)."""
    assert make.closed_loop_landing(unpacked["ClosedLoopReach"], block=True) == GOLDEN["closed_loop_landing"]
    # and the closed loop left to itself does not land: it gives other bits, within the tolerance
    dense = make.closed_loop_landing(unpacked["ClosedLoopReach"], block=False)
    assert dense != GOLDEN["closed_loop_landing"]
    assert max(abs(a - b) for r, g in zip(dense, GOLDEN["closed_loop_landing"]) for a, b in zip(r[:2], g[:2])) < 1e-6


def test_the_fmu_engine_told_to_land_runs_the_reach_as_before():
    from reacharm.controllers import TaskSpaceController
    from reacharm.engines.fmu_loop import FmuLoopEngine

    values = make.CLOSED_LOOP_VALUES
    c = TaskSpaceController(k=values["k"], ke=values["ke[1]"], zeta=values["zeta"])
    with FmuLoopEngine(compiler.ensure_fmu("ClosedLoopReach"), compiler.ensure_fmu("MusculoskeletalArm"),
                       land=True) as engine:
        r = engine.run((values["xd[1]"], values["xd[2]"]), c, t_end=make.STEPS * make.DT, dt=make.DT)
    columns = [make.CLOSED_LOOP_LOGGED.index(n) for n in ("x[1]", "x[2]", "v[1]", "v[2]", "E")]
    got = [[*r.x[i], *r.v[i], r.E[i]] for i in range(make.KEEP, make.STEPS + 1, make.KEEP)]
    assert got == [[row[k] for k in columns] for row in GOLDEN["closed_loop_landing"]]
