"""Write ``cs_landing_golden.json``: what the FMUs' Co-Simulation step computed before dense output.

Before dense output (fmu/src/layer.h, before ``RUN_CARRY``) every fmi2DoStep landed its
integrator on the communication point. A step still does exactly that right after the host has
set an input (the python engine's controller points, 1 to 5 samples apart), and the first step
of every run does; a block of steps told to land makes every step do it (the python engine's
and the fmu engine's ``land``). This file freezes those numbers, so that
``tests/test_cs_landing_golden.py`` can show that the layer's landing path computes them bit for
bit. It was written against the FMUs built from commit 9464705 (the layer without dense
output):

    python tests/data/make_cs_landing_golden.py FMU_DIR [OUT.json]

``FMU_DIR`` holds ``MusculoskeletalArm.fmu`` and ``ClosedLoopReach.fmu``. Every number is
written with ``repr`` so that it reads back bit for bit; the test replays the same calls
(:func:`arm_sequence`, :func:`closed_loop_first_step`) on today's FMUs, and asks
``reacharm_fmi2DoStepsLog`` with ``land`` for the closed loop of :func:`closed_loop_landing`.
"""

from __future__ import annotations

import json
import math
import sys
import zipfile
from pathlib import Path
from tempfile import TemporaryDirectory

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

DT = 1e-3
STEPS = 400
KEEP = 8  # every KEEP-th row is stored
ARM_LOGGED = ["x[1]", "x[2]", "v[1]", "v[2]", "theta[1]", "theta[2]", "theta[3]", "omega[1]", "omega[2]",
              "omega[3]", "Ekin"] + [f"F[{i}]" for i in range(1, 10)]
INPUTS = [f"abar[{i}]" for i in range(1, 10)]
CLOSED_LOOP_LOGGED = ["x[1]", "x[2]", "v[1]", "v[2]", "Ekin", "E"] + [f"abar[{i}]" for i in range(1, 10)]
# the middle-range reach of the paper, as the fmu engine sets it
CLOSED_LOOP_VALUES = {"xd[1]": -0.40, "xd[2]": 0.20, "k": 10.0, "zeta": 0.0, **{f"ke[{i}]": 25.0 for i in range(1, 10)}}


def _slave(unzipped: str, tolerance: float) -> tuple[FMU2Slave, dict[str, int]]:
    md = read_model_description(unzipped)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="golden")
    slave.instantiate()
    slave.setupExperiment(tolerance=tolerance, startTime=0.0)
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def _abar(i: int) -> list[float]:
    """A smooth, deterministic muscle input at sample i (N), some of it negative (clamped)."""
    return [25.0 + 30.0 * math.sin(0.013 * i + 0.7 * k) for k in range(9)]


def _landing_step(slave: FMU2Slave, t: float, logged: list[int]) -> list[float]:
    """One step from t over DT that lands (reacharm_fmi2DoStepsLog of one step with land = 1:
    what every step did before dense output), and the values ``logged`` after it."""
    from ctypes import POINTER, byref, c_double, c_int, c_size_t, c_uint, c_void_p

    f = slave.dll.reacharm_fmi2DoStepsLog
    f.argtypes = [c_void_p, c_double, c_double, c_size_t, POINTER(c_uint), c_size_t, POINTER(c_double),
                  POINTER(c_size_t), c_size_t, c_double, c_int, POINTER(c_size_t), POINTER(c_int)]
    buf, n_rows, why = (c_double * len(logged))(), c_size_t(), c_int()
    status = f(slave.component, t, DT, 1, (c_uint * len(logged))(*logged), len(logged), buf,
               (c_size_t * 1)(), 0, 0.0, 1, byref(n_rows), byref(why))
    assert (status, n_rows.value, why.value) == (0, 1, 0)
    return list(buf)


def arm_sequence(unzipped: str, hold: str, land: bool = False) -> list[list[float]]:
    """The arm FMU driven as the python engine drives it: inputs (with their slopes for the
    first-order hold) set at irregular controller points, plain steps in between. Before dense
    output every step landed; today the steps between the controller points carry on (dense
    output) unless ``land`` makes each of them land (:func:`_landing_step`, what the python
    engine's ``land`` option does)."""
    slave, vr = _slave(unzipped, 1e-6)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    inputs, logged = [vr[n] for n in INPUTS], [vr[n] for n in ARM_LOGGED]
    rows, gap, next_c = [], 1, 0
    for i in range(STEPS):
        if i == next_c:
            slave.setReal(inputs, _abar(i))
            if hold == "linear":
                slope = [(b - a) / (5 * DT) for a, b in zip(_abar(i), _abar(i + 5))]
                slave.setRealInputDerivatives(inputs, [1] * 9, slope)
            gap = gap % 5 + 1  # 1, 2, 3, 4, 5, 1, ... samples to the next controller point
            next_c = i + gap
        if land:
            rows.append(_landing_step(slave, i * DT, logged))
            continue
        slave.doStep(i * DT, DT)
        rows.append(slave.getReal(logged))
    slave.terminate()
    slave.freeInstance()
    return rows[KEEP - 1::KEEP]


def _closed_loop(unzipped: str) -> tuple[FMU2Slave, list[int]]:
    slave, vr = _slave(unzipped, 1e-6)
    slave.setReal([vr[n] for n in CLOSED_LOOP_VALUES], list(CLOSED_LOOP_VALUES.values()))
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, [vr[n] for n in CLOSED_LOOP_LOGGED]


def closed_loop_first_step(unzipped: str) -> list[float]:
    """The closed-loop FMU after the first step of a run, which lands as every step used to."""
    slave, logged = _closed_loop(unzipped)
    slave.doStep(0.0, DT)
    row = slave.getReal(logged)
    slave.terminate()
    slave.freeInstance()
    return row


def closed_loop_landing(unzipped: str, block: bool) -> list[list[float]]:
    """The closed-loop FMU over STEPS samples, every step landing on its sample: the standard
    calls of a layer without dense output (block False), or one reacharm_fmi2DoStepsLog call
    with land = 1 (block True)."""
    slave, logged = _closed_loop(unzipped)
    if block:
        from ctypes import POINTER, byref, c_double, c_int, c_size_t, c_uint, c_void_p

        f = slave.dll.reacharm_fmi2DoStepsLog
        f.argtypes = [c_void_p, c_double, c_double, c_size_t, POINTER(c_uint), c_size_t, POINTER(c_double),
                      POINTER(c_size_t), c_size_t, c_double, c_int, POINTER(c_size_t), POINTER(c_int)]
        buf, n_rows, why = (c_double * (STEPS * len(logged)))(), c_size_t(), c_int()
        status = f(slave.component, 0.0, DT, STEPS, (c_uint * len(logged))(*logged), len(logged), buf,
                   (c_size_t * 1)(), 0, 0.0, 1, byref(n_rows), byref(why))
        assert (status, n_rows.value, why.value) == (0, STEPS, 0)
        rows = [list(buf[i * len(logged):(i + 1) * len(logged)]) for i in range(STEPS)]
    else:
        rows = []
        for i in range(STEPS):
            slave.doStep(i * DT, DT)
            rows.append(slave.getReal(logged))
    slave.terminate()
    slave.freeInstance()
    return rows[KEEP - 1::KEEP]


def unpacked(fmu: Path, into: Path) -> str:
    target = into / fmu.stem
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(target)
    return str(target)


def main(argv: list[str]) -> None:
    fmu_dir = Path(argv[1])
    out = Path(argv[2]) if len(argv) > 2 else Path(__file__).with_name("cs_landing_golden.json")
    with TemporaryDirectory() as tmp:
        arm = unpacked(fmu_dir / "MusculoskeletalArm.fmu", Path(tmp))
        closed = unpacked(fmu_dir / "ClosedLoopReach.fmu", Path(tmp))
        golden = {
            "logged": ARM_LOGGED,
            "arm": {hold: arm_sequence(arm, hold) for hold in ("linear", "constant")},
            "closed_loop_logged": CLOSED_LOOP_LOGGED,
            "closed_loop_first_step": closed_loop_first_step(closed),
            "closed_loop_landing": closed_loop_landing(closed, block=False),
        }
    out.write_text(json.dumps(golden, indent=0) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv)
