"""The exported SSP system runs the paper's reach in other masters as the python engine does.

The middle-range reaches with ke = 25 and ke = 5 (scenarios/paper_middle_range.yaml), one
communication step h = 1 ms everywhere. What a master does with the loop decides the path:

- The python engine with ``hold="constant"``: at each communication point t_n the Python
  controller reads the plant outputs y(t_n) and its abar is held over [t_n, t_n + h]. The
  controller sees the plant outputs of the *same* communication point.
- fmpy.ssp.simulate_ssp (fmpy 0.3.32) is a Jacobi master: every component steps with the
  connector values of the previous point, and every connector starts at 0. The controller
  therefore sees the plant outputs of the *previous* point: abar(y(t_{n-1})) drives the arm
  over [t_n, t_n + h], after abar = 0 on the first step and abar = ke (the controller's answer
  without plant outputs) on the second. A one-step lag: the gap to the python engine is
  O(h), and halves with h.
- fmucontainer from the .ssp is a Jacobi master too (its -sequential flag is not read for an
  .ssp), but it initialises the loop, so abar(y(0)) drives the first step.
- The same container scheduled sequentially (``AssemblyNode.sequential``; the controller
  comes first in the SSD) hands the controller the outputs of the same point: the python
  engine's scheme, and its path.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.ssp.simulation import simulate_ssp
from fmpy.ssp.ssd import read_ssd

import reacharm
from reacharm.controllers import TaskSpaceController
from reacharm.engines import open_engine

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "paper_middle_range.yaml"
TARGET = np.array([-0.40, 0.20])
T_END, H = 8.0, 1e-3
SIGNALS = ["x[1]", "x[2]", "v[1]", "v[2]"] + [f"J[{i},{j}]" for i in (1, 2) for j in (1, 2, 3)] \
    + [f"W[{i},{j}]" for i in (1, 2, 3) for j in range(1, 10)] + [f"p[{i}]" for i in range(1, 10)]


def run_id(ke: int) -> str:
    return f"middle_k10_ke{ke}_zeta0"


@pytest.fixture(scope="module")
def archives(tmp_path_factory) -> dict[int, Path]:
    out = tmp_path_factory.mktemp("ssp")
    scenario = reacharm.load_scenario(SCENARIO)
    archives = {ke: reacharm.export_ssp(scenario, run_id(ke), out / f"{run_id(ke)}.ssp") for ke in (25, 5)}
    for archive in archives.values():
        read_ssd(str(archive), validate=True)
    return archives


@pytest.fixture(scope="module")
def python_paths() -> dict[tuple, np.ndarray]:
    """x(t_n) of the python engine: zero-order hold at h and h/2, and the default engine."""
    paths = {}
    with open_engine("python") as engine:
        for ke in (25, 5):
            c = TaskSpaceController(k=10.0, ke=float(ke))
            for h in (H, H / 2):
                paths[ke, "constant", h] = engine.run(TARGET, c, t_end=T_END, dt=h, hold="constant", step=h).x
            paths[ke, "default", H] = engine.run(TARGET, c, t_end=T_END, dt=H).x
    return paths


def fmpy_path(archive: Path, h: float, start: np.ndarray) -> np.ndarray:
    """x(t_n), n = 0, 1, ... from fmpy.ssp: each row holds the values at the end of the step
    that starts at its time (fmpy accumulates the time, so it may run one step longer)."""
    r = simulate_ssp(str(archive), stop_time=T_END, step_size=h)
    n = int(round(T_END / h))
    return np.vstack([start, np.column_stack([r["plant.x[1]"], r["plant.x[2]"]])[:n]])


def lagged_reference(plant_fmu: Path, ke: float, h: float, initialised: bool) -> np.ndarray:
    """The plant FMU under the Python controller with the Jacobi masters' one-step lag.

    ``initialised``: abar(y(0)) drives the first step (fmucontainer); else abar = 0 does, and
    abar = ke the second (fmpy.ssp, whose connectors start at 0).
    """
    md = read_model_description(str(plant_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outputs = [vr[n] for n in SIGNALS]
    inputs = [vr[f"abar[{i}]"] for i in range(1, 10)]
    unzipped = extract(str(plant_fmu))
    controller = TaskSpaceController(k=10.0, ke=ke)

    def abar(y):
        y = np.asarray(y)
        return controller(y[0:2], y[2:4], y[4:10].reshape(2, 3), y[10:37].reshape(3, 9), y[37:46], TARGET)

    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="lagged")
    try:
        slave.instantiate()
        slave.setupExperiment(startTime=0.0, tolerance=1e-6)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        n = int(round(T_END / h))
        x = np.empty((n + 1, 2))
        y = slave.getReal(outputs)
        x[0] = y[:2]
        drive, nxt = (abar(y), None) if initialised else (np.zeros(9), np.full(9, ke))
        for i in range(n):
            if nxt is None:
                nxt = abar(y)  # computed now, applied one step later
            slave.setReal(inputs, list(drive))
            slave.doStep(i * h, h)
            drive, nxt = nxt, None
            y = slave.getReal(outputs)
            x[i + 1] = y[:2]
        slave.terminate()
    finally:
        slave.freeInstance()
        shutil.rmtree(unzipped, ignore_errors=True)
    return x


def gap_mm(a: np.ndarray, b: np.ndarray) -> float:
    return 1e3 * float(np.max(np.linalg.norm(a - b, axis=1)))


@pytest.mark.parametrize("ke", [25, 5])
def test_fmpy_ssp_is_the_python_controller_with_the_one_step_lag(archives, plant_fmu, ke) -> None:
    reference = lagged_reference(plant_fmu, float(ke), H, initialised=False)
    path = fmpy_path(archives[ke], H, reference[0])
    assert gap_mm(path, reference) < 1e-6  # 1 nm: the scheme is the whole story


@pytest.mark.parametrize("ke, bound_mm", [(25, 2.5), (5, 10.0)])
def test_fmpy_ssp_follows_the_python_engine_to_first_order_in_the_step(archives, python_paths, ke, bound_mm) -> None:
    """Measured (t_end = 8 s): ke = 25: 1.93 mm at 1 ms, 0.96 mm at 0.5 ms (1.92 mm from the
    default engine); ke = 5: 8.77 mm and 4.17 mm (12.3 mm from the default engine). The lag
    is the gap: it halves with the step, and the reach ends where the python engine's does."""
    zoh = python_paths[ke, "constant", H]
    path = fmpy_path(archives[ke], H, zoh[0])
    gap = gap_mm(path, zoh)
    fine = python_paths[ke, "constant", H / 2]
    gap_fine = gap_mm(fmpy_path(archives[ke], H / 2, fine[0]), fine)
    assert gap < bound_mm, gap
    assert 0.4 < gap_fine / gap < 0.6, (gap, gap_fine)
    assert np.linalg.norm(path[-1] - zoh[-1]) < 2e-4  # where the reach ends (final error 0.5 / 4 mm)


def build_container(archive: Path, directory: Path, sequential: bool) -> Path:
    directory.mkdir()
    shutil.copy(archive, directory)
    if sequential:  # the toolbox's -sequential flag is not passed on for an .ssp: set it on the node
        from fmu_manipulation_toolbox.assembly import Assembly

        assembly = Assembly(archive.name, fmu_directory=directory)
        assembly.root.sequential = True
        assembly.make_fmu()
    else:
        fmucontainer = Path(sys.executable).with_name("fmucontainer")
        proc = subprocess.run([str(fmucontainer), "-container", archive.name, "-no-auto-input", "-no-auto-output"],
                              cwd=directory, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return directory / archive.with_suffix(".fmu").name


def container_path(fmu: Path) -> np.ndarray:
    md = read_model_description(str(fmu))
    assert {"x[1]", "x[2]", "v[1]", "abar[9]"} <= {v.name for v in md.modelVariables if v.causality == "output"}
    assert not [v for v in md.modelVariables if v.causality == "input"]  # the loop is closed inside
    r = simulate_fmu(str(fmu), stop_time=T_END, step_size=H, output_interval=H, output=["x[1]", "x[2]"])
    return np.column_stack([r["x[1]"], r["x[2]"]])


@pytest.mark.parametrize("ke", [25, 5])
def test_fmucontainer_of_the_ssp_is_the_python_controller_with_the_one_step_lag(archives, plant_fmu, python_paths,
                                                                                 tmp_path, ke) -> None:
    """Measured against the python engine: 0.84 mm (ke = 25), 7.86 mm (ke = 5)."""
    path = container_path(build_container(archives[ke], tmp_path / "container", sequential=False))
    assert gap_mm(path, lagged_reference(plant_fmu, float(ke), H, initialised=True)) < 1e-6
    assert gap_mm(path, python_paths[ke, "constant", H]) < {25: 1.0, 5: 9.0}[ke]


@pytest.mark.parametrize("ke", [25, 5])
def test_sequential_container_is_the_python_engine(archives, python_paths, tmp_path, ke) -> None:
    """Controller first, then the plant: the controller sees the same point, as in the python engine."""
    path = container_path(build_container(archives[ke], tmp_path / "sequential", sequential=True))
    assert gap_mm(path, python_paths[ke, "constant", H]) < 1e-6


# ---------------------------------------------------------------------- FMI 3.0: the SSP 2.0 system runs
@pytest.fixture(scope="module")
def archive3(tmp_path_factory, fmi3_fmus) -> Path:
    """The middle-range reach with ke = 25 exported from the FMI 3.0 FMUs (SSP 2.0, array connectors)."""
    return reacharm.export_ssp(SCENARIO, run_id(25), tmp_path_factory.mktemp("ssp3") / f"{run_id(25)}_fmi3.ssp",
                               fmi=3)


def build_container3(archive: Path, directory: Path, sequential: bool) -> Path:
    """fmucontainer of the SSP 2.0 archive with an FMI 3.0 interface (an FMI 2.0 container cannot show arrays)."""
    directory.mkdir()
    shutil.copy(archive, directory)
    if sequential:
        from fmu_manipulation_toolbox.assembly import Assembly

        assembly = Assembly(archive.name, fmu_directory=directory)
        assembly.root.sequential = True
        assembly.make_fmu(fmi_version=3)
    else:
        fmucontainer = Path(sys.executable).with_name("fmucontainer")
        proc = subprocess.run([str(fmucontainer), "-container", archive.name, "-no-auto-input", "-no-auto-output",
                               "-fmi", "3"], cwd=directory, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stdout + proc.stderr
    return directory / archive.with_suffix(".fmu").name


def container3_path(fmu: Path) -> np.ndarray:
    md = read_model_description(str(fmu))
    assert md.fmiVersion == "3.0"
    shown = {v.name: [d.start for d in v.dimensions] for v in md.modelVariables if v.causality == "output"}
    assert shown == {"x": [2], "v": [2], "F": [9], "abar": [9]}  # the system's array connectors
    r = simulate_fmu(str(fmu), stop_time=T_END, step_size=H, output_interval=H, output=["x"])
    return np.asarray(r["x"])


def test_the_fmi3_package_runs_sequentially_as_the_python_engine(archive3, python_paths, tmp_path) -> None:
    """The FMU copies of the FMI 3.0 archive, wired by its SSD (whole arrays) and scheduled controller
    first, give the python engine's reach (FMI 2.0, hold constant): measured 2e-13 mm over 8 s."""
    path = container3_path(build_container3(archive3, tmp_path / "sequential3", sequential=True))
    assert gap_mm(path, python_paths[25, "constant", H]) < 1e-6


def test_the_fmi3_package_in_a_parallel_container_is_the_fmi2_ones_lag(archive3, plant_fmu, tmp_path) -> None:
    """fmucontainer's Jacobi master on the FMI 3.0 package: the one-step lag of the FMI 2.0 one."""
    path = container3_path(build_container3(archive3, tmp_path / "parallel3", sequential=False))
    assert gap_mm(path, lagged_reference(plant_fmu, 25.0, H, initialised=True)) < 1e-6
