"""The python engine: the arm FMU (Co-Simulation) in closed loop with the Python controller.

One communication step of length ``dt`` is

    outputs(t) -> controller -> setReal(abar) [and its rate] -> doStep(t, dt)

with the controller evaluated every ``step`` and its output held in between: ramped with
its exact rate by default (``hold="linear"``, first-order hold), or held constant
(``hold="constant"``, zero-order hold); see :meth:`CosimEngine.run`.

and every step is logged into preallocated arrays. A :class:`CosimEngine` holds one
extracted and instantiated FMU and resets it (``fmi2Reset``) between runs, so a sweep
extracts and loads the FMU once per worker.

An FMI 3.0 arm FMU works too, with the zero-order hold only (:data:`HOLDS`): FMI 3.0
Co-Simulation has no input derivatives, so the first-order hold is refused
(:func:`hold_refused`) rather than approximated; with ``hold="constant"`` the results are
those of the FMI 2.0 FMU (the same C layer, the same integrator).
"""

from __future__ import annotations

import ctypes
from ctypes import c_double, c_int, c_size_t, c_void_p

import numpy as np

from ..arm import N_MUSCLES
from ..controllers import TaskSpaceController
from . import batched
from .errors import FmuError, SimulationError
from .result import RunResult, layout, scalar_names
from .holds import DEFAULT_INPUT_TOL, DEFAULT_STEP, HOLDS, hold_refused, hold_samples
from .session import STEPS_LOG, FMICallException, FmuSession, real_parameters


__all__ = ["CosimEngine", "LOGGED", "INPUTS", "DEFAULT_STEP", "HOLDS", "hold_refused", "hold_samples"]

# FMU outputs and states logged at every communication point, in this order. Matrices are
# read row by row (J[1,1], J[1,2], ...), so a reshape gives the matrix. The muscle forces F
# (and any extra output asked for) come last: they may depend on the input, so they are read
# after abar(t) is set, and F(t) is the force of the input held over [t, t + dt].
LOGGED: tuple[tuple[str, tuple[int, ...]], ...] = (
    ("x", (2,)),
    ("v", (2,)),
    ("J", (2, 3)),
    ("W", (3, N_MUSCLES)),
    ("p", (N_MUSCLES,)),
    ("theta", (3,)),
    ("omega", (3,)),
    ("Ekin", ()),
    ("F", (N_MUSCLES,)),
)
_PRE_INPUT = len(LOGGED) - 1  # everything before F
INPUTS = tuple(f"abar[{i}]" for i in range(1, N_MUSCLES + 1))

class CosimEngine(FmuSession):
    """The arm FMU under the Python controller block (``engine="python"``).

    Use as a context manager (or call :meth:`close`) to free the instance (the unpacked files
    stay in the shared cache of :mod:`.verify`).
    """

    kind = "python"
    steps_in_c = True
    """Between controller points, the FMU's :data:`STEPS_LOG` does the samples in one call when it
    has one (False: one fmi2DoStep and one fmi2GetReal per sample, the same log bit for bit)."""

    def __init__(self, fmu_path, instance_name: str = "arm", *, land: bool = False):
        names, _, _ = layout(LOGGED)
        self._peers: list[CosimEngine] = []  # further instances of the FMU for run_batch
        super().__init__(fmu_path, instance_name, needed=names + list(INPUTS))
        self.land = bool(land)
        self.parameter_defaults = real_parameters(self.model_description)
        vrs, n_in, positions = self.variables.read_plan(INPUTS)
        if n_in != N_MUSCLES or positions != list(range(N_MUSCLES)):
            raise FmuError(f"{self.path}: the inputs {', '.join(INPUTS)} are not one array of {N_MUSCLES} elements "
                           f"or {N_MUSCLES} scalars")
        self._vr_in = self.vr_array(vrs)
        self._in_buf = (ctypes.c_double * N_MUSCLES)()
        self._in = np.frombuffer(self._in_buf, dtype=np.float64)
        self.holds = HOLDS[self.fmi]
        if "linear" in self.holds:
            # the first-order hold: d(v, J, W, p)/dt from the FMU, dabar/dt back to it
            rate_names = [n for name in ("v", "J", "W", "p") for n in scalar_names(name, dict(LOGGED)[name])]
            self._vr_rate = (ctypes.c_uint * len(rate_names))(*[self.value_references[n] for n in rate_names])
            self._rate_buf = (ctypes.c_double * len(rate_names))()
            self._rate = np.frombuffer(self._rate_buf, dtype=np.float64)
            self._ones = (ctypes.c_int * len(rate_names))(*([1] * len(rate_names)))  # derivative order 1
            self._du_buf = (ctypes.c_double * N_MUSCLES)()
            self._du = np.frombuffer(self._du_buf, dtype=np.float64)
        self._configure(())

    def _configure(self, outputs) -> None:
        """Buffers for the logged outputs plus ``outputs`` ((name, shape) pairs) after F."""
        vrs = self._lay_out(LOGGED, outputs)
        start = self._n_out
        # the values before F (one value reference each in FMI 2.0, one per array in FMI 3.0)
        n_pre = self._layout[LOGGED[_PRE_INPUT][0]][0].start
        k_pre = len(self.variables.read_plan([n for name, shape in LOGGED[:_PRE_INPUT]
                                              for n in scalar_names(name, shape)])[0])
        self._vr_pre = self.vr_array(vrs[:k_pre])
        self._vr_post = self.vr_array(vrs[k_pre:])
        self._n_pre, self._n_post = n_pre, start - n_pre  # numbers of values
        self._out_buf = (ctypes.c_double * start)()
        # numpy views sharing memory with the ctypes buffers: no copies per step
        self._out = np.frombuffer(self._out_buf, dtype=np.float64)
        self._post_buf = (ctypes.c_double * (start - n_pre)).from_buffer(self._out_buf, n_pre * 8)
        self._vr_all = self.vr_array(vrs)

    def _start(self, parameters, tolerance):
        """Bring the FMU to the start of a run: reset, the overrides, initialisation.

        Only the overrides are set: fmi2Reset restores every default, and a parameter the FMU
        computes from others (l0 from theta0) then follows them. Returns all the values.
        """
        parameters = {n: float(v) for n, v in dict(parameters or {}).items()}
        self.check_parameters(parameters)
        self.restart(parameters, tolerance)
        return {**self.parameter_defaults, **parameters}

    def initial_outputs(self, parameters=None) -> dict[str, np.ndarray]:
        """The logged outputs at t = 0 (arm at rest at ``theta0``, zero input)."""
        try:
            self._start(parameters, None)
            c, get = self._slave.component, self.raw("fmi2GetReal")
            for vr, n, buf in ((self._vr_pre, self._n_pre, self._out_buf), (self._vr_post, self._n_post, self._post_buf)):
                status = get(c, vr, n, buf)
                if status > 1:
                    raise FMICallException("fmi2GetReal", status)
        except FMICallException:
            self._state = "error"
            raise
        return {name: self._out[sl].reshape(shape).copy() for name, (sl, shape) in self._layout.items()}

    def start_point(self, parameters=None) -> np.ndarray:
        """End point at t = 0 for these parameter overrides (m)."""
        return self.initial_outputs(parameters)["x"]

    # ------------------------------------------------------------------ one run
    def run(self, target, controller: TaskSpaceController, *, t_end=5.0, dt=1e-3, parameters=None,
            tolerance=1e-6, run_id="run", outputs=(), hold: str = "linear", step: float | None = None,
            input_tol: float | None = DEFAULT_INPUT_TOL) -> RunResult:
        """Simulate one reach from rest at ``theta0`` to ``target``, logged every ``dt``.

        The controller is evaluated at samples and its output held until the next
        evaluation: ``hold="linear"`` ramps the input with its exact time derivative
        (first-order hold: the FMU's output derivatives give d(x, v, J, W, p)/dt,
        :meth:`TaskSpaceController.rate` gives dabar/dt, fmi2SetRealInputDerivatives ramps
        it), an error O(step^2); ``hold="constant"`` holds it (zero-order hold), an error
        O(step), every ``step``. With the first-order hold and ``input_tol`` (N) the step is
        controlled, from one sample up to ``step``: it grows where the ramp predicts the
        next controller output well and shrinks where it does not; ``input_tol=None`` keeps
        it fixed at ``step``. ``step`` is a whole number of ``dt`` (default
        :data:`DEFAULT_STEP` of the hold). ``tolerance`` is the
        FMU's relative integration tolerance, ``parameters`` overrides of FMU parameters by
        FMI name (SI units, radians), ``outputs`` further FMU outputs to log (array names such
        as ``"lm"`` or scalar names such as ``"lm[3]"``). Raises
        :class:`~reacharm.engines.errors.SimulationError` naming the run and the time if
        the run diverges, with the samples logged before.
        """
        r = batched._Reach(self, target, controller, t_end=t_end, dt=dt, parameters=parameters, tolerance=tolerance,
                   run_id=run_id, outputs=outputs, hold=hold, step=step, input_tol=input_tol)
        batched.lockstep([r])
        if isinstance(r.outcome, SimulationError):
            raise r.outcome
        return r.outcome

    def run_batch(self, requests) -> list[RunResult | SimulationError]:
        """Many reaches at once: each request (a dict of :meth:`run`'s keyword arguments) on its own
        instance of the FMU (this one and instances opened for batches and kept for the next, with
        the same ``land``), all advanced in lockstep with one vectorised controller evaluation for
        the instances due at a sample (:mod:`reacharm.engines.batched`). Returns, in order, each
        run's :class:`RunResult` or :class:`SimulationError`: what :meth:`run` gives it alone, bit
        for bit. An argument error of a request (ValueError, KeyError) is raised before any run."""
        requests = list(requests)
        while len(self._peers) < len(requests) - 1:
            self._peers.append(CosimEngine(self.path, f"{self.instance_name}{len(self._peers) + 1}", land=self.land))
        return batched.run_batch([self] + self._peers[:len(requests) - 1], requests)

    def close(self):
        """Free the FMU instance and those opened for batches."""
        while self._peers:
            self._peers.pop().close()
        super().close()

    def _result(self, run_id, target, controller, parameters, t_end, dt, tolerance, log, abar_raw,
                wall0) -> RunResult:
        return self.run_result(run_id=run_id, target=target, controller=controller, parameters=parameters,
                               t_end=t_end, dt=dt, tolerance=tolerance, log=log,
                               abar=np.maximum(abar_raw, 0.0), abar_raw=abar_raw, wall0=wall0,
                               kind=self.kind)
