"""The fmu engine: the whole reaching loop, arm and controller, in one FMU.

``ClosedLoopReach.fmu`` (``modelica/ReachingArm/Examples/ClosedLoopReach.mo``) holds the
musculo-skeletal arm and the task-space controller of Eq. (14)/(43) connected in Modelica:
no inputs, the controller is part of the ODE. :class:`FmuLoopEngine` runs it behind the
same interface as :class:`reacharm.engines.cosim.CosimEngine`, so the experiments and the
metrics take either engine:

    python engine (CosimEngine)    outputs(t) -> Python controller -> abar held between its
                                   evaluations (first-order hold by default) -> doStep
    fmu engine (FmuLoopEngine)     one doStep per logged sample, controller inside the integrator

``dt`` is therefore only the logging interval here: the FMU's integrator takes its own step
sizes across the samples and gives each sample from its dense output (fmu/src/layer.h),
and one call of the FMU's ``reacharm_fmi2DoStepsLog`` does all the steps of a run and logs
them (:data:`STEPS_LOG`). The python engine's hold makes the two paths differ by O(step^2)
with its default first-order hold, O(step) with ``hold="constant"``
(tests/test_closed_loop.py measures both).

The closed-loop FMU takes every parameter of the arm FMU under the same name, so both
engines accept the same scenario overrides.
"""

from __future__ import annotations

import ctypes
import time as _time
from ctypes import c_double, c_int, c_size_t, c_void_p
from pathlib import Path

import numpy as np

from ..arm import N_MUSCLES
from ..controllers import TaskSpaceController
from .errors import SimulationError
from .model import arm_reach
from .result import RunResult, layout, scalar_names, step_count
from .session import (GET_FAILED, OUT_OF_BOUND, STEP_FAILED, STEPS_DONE, STEPS_LOG, FMICallException, FmuSession,
                      real_parameters, resolve_outputs)

__all__ = ["FmuLoopEngine", "CONTROLLER_PARAMETERS", "LOGGED"]

CONTROLLER_PARAMETERS: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("xd", (2,)), ("k", ()), ("ke", (N_MUSCLES,)), ("zeta", ()),
)
"""Parameters of ClosedLoopReach.fmu set from the target and the controller of each run."""

_BLOCK = 64  # samples between the vectorised reach checks of a run (per-step calls)

# FMU outputs logged at every communication point, in this order.
LOGGED: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("x", (2,)),
    ("v", (2,)),
    ("theta", (3,)),
    ("omega", (3,)),
    ("abar", (N_MUSCLES,)),
    ("abarRaw", (N_MUSCLES,)),
    ("F", (N_MUSCLES,)),
    ("Ekin", ()),
    ("E", ()),
)


class FmuLoopEngine(FmuSession):
    """ClosedLoopReach.fmu, extracted and instantiated once, reset between runs (``engine="fmu"``).

    :attr:`parameter_defaults` are the arm's parameters (the closed-loop FMU's parameters
    other than the controller's), the same names as the arm FMU's; :attr:`path` is the
    closed-loop FMU, ``plant_fmu`` the arm FMU the monitors evaluate.

    ``land=True`` makes every step of a run start from its sample and land on the next, as the
    FMU's steps did before dense output (through :data:`STEPS_LOG`; an FMU without it is run
    by the standard calls, as it steps): slower, and more accurate than the tolerance asks,
    which an analysis of the motion's decay far below the tolerance needs (the stability
    command). By default the FMU's integrator takes its own steps with dense output at the
    samples, accurate to the tolerance.
    """

    kind = "fmu"
    steps_in_c = True
    """Use the FMU's :data:`STEPS_LOG` when it has one (False: the standard calls per sample,
    which give the same log bit for bit)."""

    def __init__(self, closed_loop_fmu, plant_fmu, instance_name: str = "reach", *, land: bool = False):
        names, _, _ = layout(LOGGED)
        needed = names + [n for name, shape in CONTROLLER_PARAMETERS for n in scalar_names(name, shape)]
        super().__init__(closed_loop_fmu, instance_name, needed=needed)
        self.plant_path = Path(plant_fmu)
        self.land = bool(land)
        controller = {n for name, shape in CONTROLLER_PARAMETERS for n in scalar_names(name, shape)}
        self.parameter_defaults = {n: v for n, v in real_parameters(self.model_description).items()
                                   if n not in controller}
        self._configure(())

    def _configure(self, outputs) -> None:
        vrs = self._lay_out(LOGGED, outputs)  # FMI 3.0: one per array, a row of whole arrays
        start = self._n_out
        self._vr_out = self.vr_array(vrs)
        self._out_buf = (ctypes.c_double * start)()
        self._out = np.frombuffer(self._out_buf, dtype=np.float64)
        sx = self._layout["x"][0]
        self._checked = (c_size_t * (sx.stop - sx.start))(*range(sx.start, sx.stop))  # the end point

    # ------------------------------------------------------------------ parameters
    def _values(self, parameters, target=None, controller: TaskSpaceController | None = None) -> dict[str, float]:
        """The FMU parameters one run sets: the overrides, the target and the gains (KeyError for a
        bad override); everything else keeps the default fmi2Reset restores, so that parameters
        computed from others (l0 from theta0) follow their inputs."""
        parameters = dict(parameters or {})
        self.check_parameters(parameters)
        values = {n: float(v) for n, v in parameters.items()}
        if target is not None:
            values["xd[1]"], values["xd[2]"] = (float(c) for c in target)
        if controller is not None:
            values["k"] = controller.k
            values["zeta"] = controller.zeta
            values.update((f"ke[{i + 1}]", float(e)) for i, e in enumerate(controller.ke_vector))
        return values

    def start_point(self, parameters=None) -> np.ndarray:
        """End point at t = 0 for these parameter overrides (m)."""
        values = self._values(parameters)
        try:
            self.restart(values, None)
            return self.get_values(["x[1]", "x[2]"])
        except FMICallException:
            self._state = "error"
            raise

    # ------------------------------------------------------------------ one run
    def run(self, target, controller: TaskSpaceController, *, t_end=5.0, dt=1e-3, parameters=None,
            tolerance=1e-6, run_id="run", outputs=(), hold: str = "linear", step: float | None = None) -> RunResult:
        """Simulate one reach from rest at ``theta0`` to ``target``, logged every ``dt``.

        Same arguments and result as :meth:`reacharm.engines.cosim.CosimEngine.run`; ``hold``
        and ``step`` must keep their defaults (ValueError otherwise): the Modelica controller is
        part of the ODE, its output is never held. ``abar`` is the saturated controller output
        at each sample, ``abar_raw`` the FMU's ``abarRaw`` (negative: that input is saturated).
        Raises :class:`~reacharm.engines.errors.SimulationError` when the run fails (FMU error,
        NaN, end point beyond reach), with the samples logged before the failure.
        """
        if hold != "linear" or step is not None:
            raise ValueError(f"the fmu engine's controller is continuous (inside the FMU): hold={hold!r}, "
                             f"step={step!r} apply to the python engine only")
        n = step_count(t_end, dt)
        target = np.array(target, dtype=float).reshape(2)
        values = self._values(parameters, target, controller)
        extra = resolve_outputs(self.path, self.model_description, outputs)
        if tuple(extra) != self._outputs:
            self._configure(extra)
        wall0 = _time.perf_counter()
        self._messages.clear()
        # stopTime as a standard host declares it: the FMU's integrator, which steps past the
        # samples (dense output, fmu/src/layer.h), lands on it rather than going beyond
        stop_time = max(t_end, (n - 1) * dt + dt)  # the last step's end, which may round up
        try:
            self.restart(values, tolerance, stop_time)
        except FMICallException as e:
            self._state = "error"
            raise self.failure(run_id, 0.0, f"FMU initialisation failed: {e}", None) from None
        reach = arm_reach({**self.parameter_defaults, **dict(parameters or {})})
        reach2 = (reach * (1.0 + 1e-6)) ** 2

        # The FMU writes each sample straight into its row of the log through functions that
        # take plain addresses (FmuSession.c_function). With STEPS_LOG it does every step and
        # its fmi2GetReal in one call, checking each end point against the reach itself;
        # otherwise one fmi2DoStep and one fmi2GetReal per step, no Python object built, and
        # the end point is checked against the reach in blocks, vectorised: a run that leaves
        # it stops within a block and is reported at the first sample outside, as a per-step
        # check would. Both give the same log, reasons and messages.
        log = np.empty((n + 1, self._n_out))
        base, row = log.ctypes.data, self._n_out * 8
        sx = self._layout["x"][0]
        comp = self._slave.component
        get = self.c_function("fmi2GetReal", (c_void_p, c_void_p, c_size_t, c_void_p))
        do_step = self.c_function("fmi2DoStep", (c_void_p, c_double, c_double, c_int))
        vr, n_out = ctypes.addressof(self._vr_out), self._n_out
        messages = self._messages
        heard = np.zeros(n + 1, dtype=np.int64)  # FMU messages logged up to each sample

        def fail(i, reason, beyond=False):
            if beyond:  # what the FMU said after sample i belongs to no step a per-step check takes
                del messages[heard[i]:]
            partial = self._result(run_id, target, controller, parameters, t_end, dt, tolerance,
                                   log[:i], wall0)
            return self.failure(run_id, i * dt, reason, partial)

        def first_outside(lo, hi):
            """The first sample of lo..hi whose end point is beyond reach or not finite, or None."""
            x = log[lo:hi + 1, sx]
            bad = np.flatnonzero(~(np.einsum("ij,ij->i", x, x) <= reach2))  # NaN compares False
            return lo + int(bad[0]) if len(bad) else None

        def stop(i, reason):
            j = first_outside(checked, i)
            if j is not None:
                x = log[j, sx]
                raise fail(j, f"end point {x.tolist()} beyond reach {reach:.3f} m or not finite", beyond=True)
            if reason is not None:
                raise fail(i, reason)

        checked = 0
        if get(comp, vr, n_out, base) > 1:
            raise fail(0, "FMU error: fmi2GetReal failed")
        heard[0] = len(messages)
        steps_log = self._steps_log()
        if steps_log is not None:
            stop(0, None)
            rows, why = c_size_t(0), c_int(STEPS_DONE)
            status = steps_log(comp, 0.0, dt, n, vr, n_out, base + row, ctypes.addressof(self._checked),
                               len(self._checked), reach2, int(self.land), ctypes.addressof(rows),
                               ctypes.addressof(why))
            k = rows.value
            # k rows after the first: samples 1..k (the last one outside the reach when so)
            if why.value == STEP_FAILED:
                raise fail(k, "FMU error: fmi2DoStep failed")
            if why.value == GET_FAILED:
                raise fail(k + 1, "FMU error: fmi2GetReal failed")
            if why.value == OUT_OF_BOUND:
                x = log[k, sx]
                raise fail(k, f"end point {x.tolist()} beyond reach {reach:.3f} m or not finite")
            if status > 1:  # refused before any step
                raise fail(0, f"FMU error: {STEPS_LOG} failed")
        for i in range(0 if steps_log is not None else n):
            if do_step(comp, i * dt, dt, 1) > 1:  # fmi2True: no rollback ever
                stop(i, "FMU error: fmi2DoStep failed")
            if get(comp, vr, n_out, base + (i + 1) * row) > 1:
                stop(i, None)
                raise fail(i + 1, "FMU error: fmi2GetReal failed")
            heard[i + 1] = len(messages)
            if i % _BLOCK == _BLOCK - 1:
                stop(i + 1, None)
                checked = i + 2
        stop(n, None)
        if not np.isfinite(log).all():
            raise fail(int(np.flatnonzero(~np.isfinite(log).all(1))[0]), "non-finite values in the outputs")
        return self._result(run_id, target, controller, parameters, t_end, dt, tolerance, log, wall0)

    def _result(self, run_id, target, controller, parameters, t_end, dt, tolerance, log, wall0) -> RunResult:
        raw = self.column(log, "abarRaw")
        result = self.run_result(run_id=run_id, target=target, controller=controller, parameters=parameters,
                                 t_end=t_end, dt=dt, tolerance=tolerance, log=log,
                                 abar=self.column(log, "abar"), abar_raw=raw, wall0=wall0, kind=self.kind)
        # abarRaw is the same signal as abar_raw: keep the one name every engine has
        result.signals.pop("abarRaw", None)
        return result
