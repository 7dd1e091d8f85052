"""Benchmark of the plant FMU (issue 2): build time, co-simulation throughput, C derivative rate.

Every figure is a ratio against a baseline run in the same process:
- FMU build time (a forced rebuild into a temporary directory), against the time to flatten
  the Modelica model with pymoca alone;
- Co-Simulation throughput: 5 s of simulated time at 1 ms communication steps, driven step
  by step from Python (set inputs, doStep, get outputs), constant input; baseline: the same
  5000 zero-order-hold intervals with the numpy reference model of the tests under
  scipy's solve_ivp (RK45, rtol 1e-6 like the FMU's default tolerance);
- derivative evaluations per second in C (a small C driver calls fmi2SetContinuousStates +
  fmi2GetDerivatives in a loop), against the numpy reference right-hand side in Python.

Run: ``.venv/bin/python bench/bench_fmu.py`` (or ``make bench``). Writes bench/out/fmu.json.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import reference_arm as ref  # noqa: E402
from reacharm import compiler, resources  # noqa: E402
from reacharm.compiler import modelica_compile  # noqa: E402

T_END, DT = 5.0, 1e-3
ABAR = np.linspace(5.0, 40.0, 9)  # unequal forces: the arm moves

C_DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String i, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)i; (void)s; (void)c; fprintf(stderr, "%s\n", m);
}
int main(int argc, char **argv) {
    void *lib = dlopen(argv[1], RTLD_NOW);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    long n = atol(argv[4]);
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(lib, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(lib, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(lib, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exitm = (fmi2ExitInitializationModeTYPE *)dlsym(lib, "fmi2ExitInitializationMode");
    fmi2EnterContinuousTimeModeTYPE *ctm = (fmi2EnterContinuousTimeModeTYPE *)dlsym(lib, "fmi2EnterContinuousTimeMode");
    fmi2SetContinuousStatesTYPE *setx = (fmi2SetContinuousStatesTYPE *)dlsym(lib, "fmi2SetContinuousStates");
    fmi2GetContinuousStatesTYPE *getx = (fmi2GetContinuousStatesTYPE *)dlsym(lib, "fmi2GetContinuousStates");
    fmi2GetDerivativesTYPE *getdx = (fmi2GetDerivativesTYPE *)dlsym(lib, "fmi2GetDerivatives");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = inst("bench", fmi2ModelExchange, argv[2], argv[3], &cb, fmi2False, fmi2False);
    if (!c) return 2;
    setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
    enter(c); exitm(c); ctm(c);
    double x[6], dx[6], acc = 0.0;
    getx(c, x, 6);
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (long i = 0; i < n; i++) {
        x[3] = 1e-3 * (double)(i % 1000);  /* a new state every call: no cached result */
        setx(c, x, 6);
        getdx(c, dx, 6);
        acc += dx[5];
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.9f %g\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec), acc);
    return 0;
}
"""


def bench_build() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        modelica_compile.flatten(resources.modelica_dir(), compiler.MODELS["MusculoskeletalArm"].modelica_name)
        t_flatten = time.perf_counter() - t0
        t0 = time.perf_counter()
        compiler.ensure_fmu("MusculoskeletalArm", force=True, build_dir=Path(tmp), log=lambda m: None)
        t_build = time.perf_counter() - t0
    return {"build_s": t_build, "pymoca_flatten_s": t_flatten, "build_over_flatten": t_build / t_flatten}


def cosim_fmu(fmu: Path) -> tuple[float, np.ndarray]:
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    u_vr = [vr[f"abar[{i}]"] for i in range(1, 10)]
    y_vr = [vr[n] for n in ["theta[1]", "theta[2]", "theta[3]", "omega[1]", "omega[2]", "omega[3]"]]
    n = int(round(T_END / DT))
    traj = np.empty((n, 6))
    t0 = time.perf_counter()
    t = 0.0
    for i in range(n):
        slave.setReal(u_vr, list(ABAR))
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=DT)
        t += DT
        traj[i] = slave.getReal(y_vr)
    wall = time.perf_counter() - t0
    slave.terminate()
    slave.freeInstance()
    shutil.rmtree(unzip, ignore_errors=True)
    return wall, traj


def cosim_numpy() -> tuple[float, np.ndarray]:
    prm = ref.params()
    state = np.r_[ref.DEFAULTS["theta0"], 0.0, 0.0, 0.0]
    n = int(round(T_END / DT))
    traj = np.empty((n, 6))
    t0 = time.perf_counter()
    for i in range(n):
        sol = solve_ivp(lambda t, s: ref.rhs(s, ABAR, prm), (i * DT, (i + 1) * DT), state, rtol=1e-6, atol=1e-6)
        state = traj[i] = sol.y[:, -1]
    return time.perf_counter() - t0, traj


def derivative_rate(fmu: Path, n: int = 200_000) -> dict:
    md = read_model_description(str(fmu))
    unzip = Path(extract(str(fmu)))
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "driver.c"
        src.write_text(C_DRIVER)
        exe = Path(tmp) / "driver"
        subprocess.run(["gcc", "-O2", "-I", str(ROOT / "fmu" / "include"), str(src), "-o", str(exe), "-ldl"], check=True)
        lib = unzip / "binaries" / "linux64" / f"{md.modelExchange.modelIdentifier}.so"
        out = subprocess.run([str(exe), str(lib), md.guid, unzip.as_uri(), str(n)], capture_output=True, text=True, check=True)
    shutil.rmtree(unzip, ignore_errors=True)
    c_seconds = float(out.stdout.split()[0])
    prm = ref.params()
    state = np.r_[ref.DEFAULTS["theta0"], 0.0, 0.0, 0.0]
    m = 2000
    t0 = time.perf_counter()
    for i in range(m):
        state[3] = 1e-3 * (i % 1000)
        ref.rhs(state, ABAR, prm)
    py_seconds = time.perf_counter() - t0
    return {"c_evals_per_s": n / c_seconds, "numpy_evals_per_s": m / py_seconds,
            "c_over_numpy": (n / c_seconds) / (m / py_seconds)}


def main() -> int:
    fmu = compiler.ensure_fmu()
    results = {"build": bench_build()}
    wall_fmu, y_fmu = cosim_fmu(fmu)
    wall_np, y_np = cosim_numpy()
    results["cosim"] = {
        "simulated_s": T_END, "dt_s": DT,
        "fmu_wall_s": wall_fmu, "fmu_sim_s_per_wall_s": T_END / wall_fmu,
        "numpy_wall_s": wall_np, "numpy_sim_s_per_wall_s": T_END / wall_np,
        "speedup_fmu_over_numpy": wall_np / wall_fmu,
        "max_state_difference": float(np.max(np.abs(y_fmu - y_np))),
        "max_theta_change_rad": float(np.max(np.abs(y_fmu[:, :3] - np.asarray(ref.DEFAULTS["theta0"])))),
    }
    results["derivatives"] = derivative_rate(fmu)
    out = ROOT / "bench" / "out"
    out.mkdir(parents=True, exist_ok=True)
    (out / "fmu.json").write_text(json.dumps(results, indent=2) + "\n")
    b, c, d = results["build"], results["cosim"], results["derivatives"]
    print(f"FMU build (forced)            {b['build_s']:8.2f} s   ({b['build_over_flatten']:.1f} x pymoca flatten alone, {b['pymoca_flatten_s']:.2f} s)")
    print(f"Co-Simulation, 5 s at 1 ms    {c['fmu_sim_s_per_wall_s']:8.1f} simulated s / wall s   "
          f"(numpy model + solve_ivp: {c['numpy_sim_s_per_wall_s']:.2f}; ratio {c['speedup_fmu_over_numpy']:.1f} x; "
          f"trajectories agree to {c['max_state_difference']:.1e})")
    print(f"Derivative evaluations in C   {d['c_evals_per_s']:8.3g} / s   (numpy: {d['numpy_evals_per_s']:.3g} / s; ratio {d['c_over_numpy']:.0f} x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
