"""One FMU instance's life cycle and what both co-simulation engines share.

:class:`FmuSession` instantiates a Co-Simulation FMU once (from the verified, unpacked copy
of :mod:`.verify`) and resets it between runs; :func:`read_description`, :func:`real_parameters` and :func:`array_variables` read
what an engine needs from modelDescription.xml without instantiating anything.

FMI 2.0 and FMI 3.0 FMUs both work: the version comes from the FMU itself. The engines
address variables by FMI 2.0 scalar names (``x[1]``, ``ke[3]``) either way;
:mod:`.variables` maps them onto the array variables of an FMI 3.0 FMU, and :meth:`FmuSession.raw`
and :meth:`FmuSession.c_function` give the hot loops the FMI 3.0 functions behind the FMI 2.0
call signatures they use (fmi3GetFloat64 for fmi2GetReal, fmi3DoStep for fmi2DoStep, ...).
"""

from __future__ import annotations

import ctypes
import re
import time as _time
import weakref
from pathlib import Path

import numpy as np
from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Slave

from .errors import FmuError
from .result import RunResult, scalar_names
from .variables import Variables, fmi_version
from .verify import load_ready

__all__ = ["STEPS_LOG", "STEPS_LOG_ARGS", "STEPS_DONE", "STEP_FAILED", "GET_FAILED", "OUT_OF_BOUND",
           "read_description", "real_parameters", "array_variables", "resolve_outputs", "FmuSession",
           "FMICallException", "collecting_callbacks", "fmi3_logger", "set_by_name", "get_by_name", "fmi_version"]

_INDEXED = re.compile(r"^(.*)\[(\d+)(?:,(\d+))?\]$")


_DESCRIPTIONS: dict[tuple, object] = {}  # (path, inode, size, mtime) -> ModelDescription
_MAX_DESCRIPTIONS = 16


def read_description(fmu: str | Path):
    """fmpy's ModelDescription of ``fmu``, with a clear error when the file is missing or broken.

    Parsed once per file as it is on disk (its path, inode, size and modification time): a
    command asks for the same FMU's description several times as it starts (its role, its
    parameters, each engine), 12 ms each; a rebuilt or replaced FMU is read again. The object
    is shared: read it, do not change it."""
    fmu = Path(fmu)
    if not fmu.is_file():
        raise FmuError(f"{fmu}: FMU not found (build it with `reacharm build-fmu`)")
    try:
        st = fmu.stat()
        key = (str(fmu.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    except OSError:
        key = None
    if key is not None and key in _DESCRIPTIONS:
        return _DESCRIPTIONS[key]
    try:
        md = read_model_description(str(fmu))
    except Exception as exc:  # fmpy raises zipfile, XML and its own errors
        raise FmuError(f"{fmu}: not a readable FMI 2.0 or 3.0 FMU: {exc}") from None
    if key is not None:
        if len(_DESCRIPTIONS) >= _MAX_DESCRIPTIONS:
            _DESCRIPTIONS.clear()
        _DESCRIPTIONS[key] = md
    return md


def real_parameters(md) -> dict[str, float]:
    """Real parameters of a model description and their default (start) values, by FMI 2.0
    scalar name (the elements of an FMI 3.0 array parameter one by one: ``L[1]``, ``L[2]``, ...)."""
    return {n: float(s.start) for n, s in Variables(md).scalars.items()
            if s.causality == "parameter" and s.real and s.start is not None}


def array_variables(md, causalities=("output", "local")) -> dict[str, tuple[int, ...]]:
    """Array (and scalar) variables of these causalities by base name: ``{"J": (2, 3), "Ekin": ()}``.

    States count as ``local`` (their causality in our FMUs); the shape comes from the
    largest index of each base name.
    """
    shapes: dict[str, list[int]] = {}
    for name, s in Variables(md).scalars.items():
        if s.causality not in causalities or not s.real or name.startswith("der("):
            continue
        m = _INDEXED.match(name)
        if m is None:
            shapes.setdefault(name, [])
            continue
        dims = [int(m.group(2))] + ([int(m.group(3))] if m.group(3) else [])
        old = shapes.setdefault(m.group(1), [0] * len(dims))
        shapes[m.group(1)] = [max(a, b) for a, b in zip(old, dims)]
    return {k: tuple(v) for k, v in shapes.items()}


_VARIABLES: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()  # md -> (arrays, Real scalar names)


def resolve_outputs(path: Path, md, names) -> list[tuple[str, tuple[int, ...]]]:
    """``(name, shape)`` for each requested output, by array name (``lm``) or scalar name (``lm[3]``).

    Raises :class:`FmuError` naming the FMU and listing what it has for an unknown name. The
    variables of ``md`` are gathered once (every run asks, 1 ms each time).
    """
    if not names:  # every run asks: no need to read the variables for none
        return []
    if md not in _VARIABLES:
        _VARIABLES[md] = (array_variables(md), frozenset(n for n, s in Variables(md).scalars.items() if s.real))
    arrays, scalars = _VARIABLES[md]
    out = []
    for name in names:
        if name in arrays:
            out.append((name, arrays[name]))
        elif name in scalars and _INDEXED.match(name):
            out.append((name, ()))
        else:
            raise FmuError(f"{path.name}: no output named {name!r}; it has {', '.join(sorted(arrays))}")
    return out


def _row_min(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=1)`` column by column: a reduction over 9 values per row costs numpy 6x more
    than 9 vectorised minimums (0.17 ms of a 3 ms fmu-engine run); the same values, NaN too."""
    m = a[:, 0].copy()
    for j in range(1, a.shape[1]):
        np.minimum(m, a[:, j], out=m)
    return m


def collecting_callbacks(messages: list[str]) -> fmi2CallbackFunctions:
    """FMI callbacks whose logger appends the FMU's warnings and errors to ``messages``.

    The FMU's own account of a failure belongs in the error reacharm raises, not on stdout
    (the FMU passes its message pre-formatted with '%' escaped, as FMI's printf-style logger
    expects; fmpy's native formatting proxy is one global, not per instance). Keep the
    returned object alive as long as the instance: the FMU holds pointers into it.
    """
    def log(component, instance, status, category, message):
        if status >= 1:  # fmi2Warning and worse
            messages.append(message.decode("utf-8", "replace").replace("%%", "%"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


def fmi3_logger(messages: list[str]):
    """The FMI 3.0 logMessage callback that appends the FMU's warnings and errors to ``messages``
    (FMI 3.0 messages are plain text: nothing to unescape). fmpy's instantiate keeps it alive."""
    def log(environment, status, category, message):
        if status >= 1:  # fmi3Warning and worse
            messages.append(message.decode("utf-8", "replace"))

    return log


def set_by_name(fmu, variables: Variables, values: dict[str, float]) -> None:
    """Set Real variables by FMI 2.0 scalar name on an fmpy FMU instance of either version.

    FMI 3.0 sets whole arrays: the elements not given keep their current value, read from the
    FMU first (allowed from initialisation mode on), so ``L[3]`` alone changes only ``L[3]``.
    The arrays given whole go first, then those given in part; among the latter the parameters
    computed from others (``l0`` from ``theta0``: "Computed from ... unless set" in their
    description) come last, so that their elements not given are read at the new values of
    what they are computed from, as the FMI 2.0 FMU computes them.
    """
    if not values:
        return
    if variables.fmi == 2:
        names = list(values)
        fmu.setReal([variables[n].vr for n in names], [float(values[n]) for n in names])
        return
    groups: dict[int, dict[int, float]] = {}
    for n, value in values.items():
        s = variables[n]
        groups.setdefault(s.vr, {})[s.index] = float(value)
    whole = [vr for vr, given in groups.items() if len(given) == variables.size_of(vr)]
    partial = [vr for vr in groups if vr not in whole]
    partial.sort(key=lambda vr: "Computed from" in (variables.by_vr[vr].description or ""))
    if whole:
        fmu.setFloat64(whole, [groups[vr][k] for vr in whole for k in range(variables.size_of(vr))])
    for vr in partial:
        current = list(fmu.getFloat64([vr], variables.size_of(vr)))
        for k, value in groups[vr].items():
            current[k] = value
        fmu.setFloat64([vr], current)


def get_by_name(fmu, variables: Variables, names) -> list[float]:
    """Values of Real variables by FMI 2.0 scalar name from an fmpy FMU instance of either version."""
    names = list(names)
    if variables.fmi == 2:
        return list(fmu.getReal([variables[n].vr for n in names]))
    vrs, total, positions = variables.read_plan(names)
    got = fmu.getFloat64(vrs, total) if vrs else []
    return [float(got[k]) for k in positions]


STEPS_LOG = "reacharm_fmi2DoStepsLog"
"""The FMU's non-standard function that does a block of steps and logs them in one call
(fmu/src/layer.h, before ``STEPS_DONE``; ``reacharm_fmi3DoStepsLog`` in FMI 3.0, behind the same
signature through :meth:`FmuSession.c_function`). The engines fall back to one doStep and one
getReal per sample where the binary has none."""
STEPS_LOG_ARGS = (ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_size_t, ctypes.c_void_p,
                  ctypes.c_size_t, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double,
                  ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
STEPS_DONE, STEP_FAILED, GET_FAILED, OUT_OF_BOUND = 0, 1, 2, 3
"""Why :data:`STEPS_LOG` stopped (``STEPS_*`` in fmu/src/layer.h)."""


class FmuSession:
    """One Co-Simulation instance of an FMU, extracted and instantiated once, reset between runs.

    The life cycle shared by both engines: load with a logger that keeps the FMU's own
    messages for the :class:`~reacharm.engines.errors.SimulationError`, :meth:`restart` for
    each run (reset, or a fresh instance after an fmi2Error), :meth:`close`. Use as a
    context manager. FMI 2.0 or FMI 3.0, as the FMU is (:attr:`fmi`); variables by FMI 2.0
    scalar name either way (:attr:`variables`).
    """

    def __init__(self, fmu_path, instance_name: str, needed=()):
        self.path = Path(fmu_path)
        md = read_description(self.path)
        if md.coSimulation is None:
            raise FmuError(f"{self.path}: the FMU has no Co-Simulation interface")
        self.model_description = md
        self.fmi = fmi_version(md)
        self.variables = Variables(md)
        self.instance_name = instance_name
        # by FMI 2.0 scalar name; in FMI 3.0 the value reference of the element's array
        self.value_references = {n: s.vr for n, s in self.variables.scalars.items()}
        self.units = {n: s.unit for n, s in self.variables.scalars.items()}
        missing = [n for n in needed if n not in self.value_references]
        if missing:
            raise FmuError(f"{self.path}: the FMU lacks the variables {', '.join(missing)}")
        self._vr_arrays: dict[int, tuple[int, object]] = {}  # address of a vr_array -> (length, the array)
        self._unzipdir = load_ready(self.path, md)  # shared with other processes: never deleted here
        self._slave: FMU2Slave | FMU3Slave | None = None
        self._state = "closed"
        try:
            self._instantiate()
        except Exception as e:
            raise FmuError(f"{self.path}: cannot load or instantiate the FMU: {e}") from None

    def _instantiate(self):
        md = self.model_description
        self._messages: list[str] = []
        kwargs = dict(guid=md.guid, unzipDirectory=str(self._unzipdir),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.instance_name)
        if self.fmi == 3:
            self._slave = FMU3Slave(**kwargs)
            self._slave.instantiate(logMessage=fmi3_logger(self._messages))
        else:
            self._callbacks = collecting_callbacks(self._messages)
            self._slave = FMU2Slave(**kwargs)
            self._slave.instantiate(callbacks=self._callbacks)
        self._adapters: dict[str, object] = {}
        self._state = "instantiated"

    def _free(self):
        if self._slave is not None:
            try:
                if self._state == "running":
                    self._slave.terminate()
            except FMICallException:
                pass
            self._slave.freeInstance()
        self._slave = None
        self._state = "closed"

    def restart(self, values: dict[str, float], tolerance, stop_time: float | None = None) -> None:
        """Bring the FMU to the start of a run: reset (or reload after an error), set
        ``values`` (every parameter: a run never inherits the previous run's values,
        whatever the FMU's reset does), initialise; ``stop_time``: the stopTime to declare, if any.
        FMI 3.0 sets them in initialisation mode, where the elements of an array not given can be
        read first (:func:`set_by_name`)."""
        if self._state == "error":
            # after fmi2Error only freeing is always allowed: load a new instance
            # from the same extracted files
            self._free()
            self._instantiate()
        elif self._state in ("running", "initialized"):
            self._slave.terminate()
            self._slave.reset()
        elif self._state == "closed":
            raise RuntimeError(f"{self.path.name} has been closed")
        if self.fmi == 3:
            self._slave.enterInitializationMode(tolerance=tolerance, startTime=0.0, stopTime=stop_time)
            set_by_name(self._slave, self.variables, values)
        else:
            self._slave.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=stop_time)
            set_by_name(self._slave, self.variables, values)
            self._slave.enterInitializationMode()
        self._slave.exitInitializationMode()
        self._state = "running"

    def get_values(self, names) -> np.ndarray:
        """The current values of these variables (FMI 2.0 scalar names); slow: not for hot loops."""
        return np.array(get_by_name(self._slave, self.variables, names), dtype=float)

    def close(self):
        """Free the FMU instance (the unpacked files stay in the cache of :mod:`.verify`)."""
        self._free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def vr_array(self, vrs):
        """A ctypes array of value references for :meth:`raw` and :meth:`c_function`'s getters and
        setters (which, on FMI 3.0, look up how many value references it holds by its address)."""
        array = (ctypes.c_uint * len(vrs))(*vrs)
        self._vr_arrays[ctypes.addressof(array)] = (len(vrs), array)
        return array

    steps_in_c = True
    """Use the FMU's :data:`STEPS_LOG` when it has one (False: the standard calls per sample)."""

    def _steps_log(self):
        """The FMU's :data:`STEPS_LOG` as a ctypes function, or None (absent, or not wanted)."""
        if not self.steps_in_c:
            return None
        try:
            return self.c_function(STEPS_LOG, STEPS_LOG_ARGS)
        except AttributeError:  # a binary without it: any standard FMU
            return None

    def raw(self, name: str):
        """The FMU's C function ``name`` itself (argument types set by fmpy), for hot loops:
        it returns the fmi2Status instead of raising; > 1 (fmi2Error, fmi2Fatal) is a failure.

        On FMI 3.0, ``fmi2GetReal``, ``fmi2SetReal`` and ``fmi2DoStep`` give fmi3GetFloat64,
        fmi3SetFloat64 and fmi3DoStep behind the FMI 2.0 signatures: the value references an
        array of :meth:`vr_array`, the count the number of *values* (all elements of each
        array); the statuses compare alike (fmi3Error 3, fmi3Fatal 4)."""
        if self.fmi == 3:
            return self._fmi3(name)
        return self._slave._functions[name]

    def c_function(self, name: str, argtypes):
        """The FMU's C function ``name`` as a new ctypes function with these ``argtypes``
        (e.g. ``c_void_p`` for pointers, which then take plain integer addresses: a hot loop
        passes ``array.ctypes.data + offset`` without building a ctypes object per call); it
        returns the fmi2Status. fmpy's own function objects keep their argument types.
        On FMI 3.0 the FMI 2.0 names map as in :meth:`raw` (``argtypes`` then fixed there)."""
        if self.fmi == 3:
            return self._fmi3(name)
        f = self._slave.dll[name]  # indexing makes a new function object; attribute access is cached
        f.argtypes, f.restype = tuple(argtypes), ctypes.c_int
        return f

    def _fmi3(self, name: str):
        """The FMI 3.0 function behind the FMI 2.0 ``name``, with the FMI 2.0 call signature."""
        if name in self._adapters:
            return self._adapters[name]
        from ctypes import c_double, c_int, c_size_t, c_void_p

        dll, arrays = self._slave.dll, self._vr_arrays

        def count(vr):
            return arrays[vr if isinstance(vr, int) else ctypes.addressof(vr)][0]

        if name in ("fmi2GetReal", "fmi2SetReal"):
            f = dll["fmi3GetFloat64" if name == "fmi2GetReal" else "fmi3SetFloat64"]
            f.argtypes, f.restype = (c_void_p, c_void_p, c_size_t, c_void_p, c_size_t), c_int

            def adapter(instance, vr, n_values, values):
                return f(instance, vr, count(vr), values, n_values)
        elif name == "fmi2DoStep":
            f = dll["fmi3DoStep"]
            f.argtypes = (c_void_p, c_double, c_double, ctypes.c_bool, c_void_p, c_void_p, c_void_p, c_void_p)
            f.restype = c_int
            flags = (ctypes.c_int * 3)()  # eventHandlingNeeded, terminateSimulation, earlyReturn
            last = ctypes.c_double()  # lastSuccessfulTime
            a, b, c, d = (ctypes.addressof(flags), ctypes.addressof(flags) + 4, ctypes.addressof(flags) + 8,
                          ctypes.addressof(last))
            keep = (flags, last)

            def adapter(instance, t, h, no_set_prior, _keep=keep):
                return f(instance, t, h, no_set_prior, a, b, c, d)
        elif name == "reacharm_fmi2DoStepsLog":  # our block of steps (fmu/src/fmi3_cs.c); AttributeError if absent
            f = dll["reacharm_fmi3DoStepsLog"]
            f.argtypes = (c_void_p, c_double, c_double, c_size_t, c_void_p, c_size_t, c_void_p, c_size_t, c_void_p,
                          c_size_t, c_double, c_int, c_void_p, c_void_p)
            f.restype = c_int

            def adapter(instance, t0, dt, n_steps, vr, n_values, rows, checked, n_checked, bound, land, n_rows,
                        stopped):
                return f(instance, t0, dt, n_steps, vr, count(vr), rows, n_values, checked, n_checked, bound, land,
                         n_rows, stopped)
        else:
            raise FmuError(f"{self.path.name}: an FMI 3.0 FMU has no counterpart of {name}")
        self._adapters[name] = adapter
        return adapter

    def failure(self, run_id: str, t: float, reason: str, partial: RunResult | None):
        """The :class:`SimulationError` of a run that stopped at ``t``, with the FMU's last messages."""
        from .errors import SimulationError

        if self._messages:
            reason += " (FMU: " + "; ".join(self._messages[-3:]) + ")"
        self._state = "error"
        return SimulationError(run_id, t, reason, partial)

    def check_parameters(self, parameters) -> None:
        """Raise KeyError naming every name that is not a parameter the engine sets
        (``self.parameter_defaults``)."""
        unknown = [n for n in parameters if n not in self.parameter_defaults]
        if unknown:
            raise KeyError(f"{self.path.name}: unknown FMU parameter(s) {', '.join(unknown)}")

    def _lay_out(self, logged, outputs) -> list[int]:
        """Rows of the log: the engine's ``logged`` outputs, then the user's ``outputs`` ((name,
        shape) pairs) not among them. Sets the layout and row width (:meth:`Variables.layout`:
        on FMI 3.0 a row holds whole arrays); returns the value references one row reads, in order."""
        known = dict(logged)
        vrs, self._layout, self._n_out = self.variables.layout(
            tuple(logged) + tuple(o for o in outputs if o[0] not in known))
        self._outputs = tuple(outputs)
        return vrs

    def column(self, log: np.ndarray, name: str) -> np.ndarray:
        """The samples of logged variable ``name`` from the rows of ``log`` (one row per sample)."""
        sl, shape = self._layout[name]
        return log[:, sl].reshape((len(log),) + shape)

    def run_result(self, *, run_id, target, controller, parameters, t_end, dt, tolerance, log,
                   abar, abar_raw, wall0, kind: str) -> RunResult:
        """A :class:`RunResult` from the logged rows; the engine supplies the controller signals."""
        signals = {name: self.column(log, name) for name in self._layout}
        signals["abar"] = abar
        signals["abar_raw"] = abar_raw
        saturated = _row_min(abar_raw) < 0.0 if len(abar_raw) else np.zeros(0, bool)
        units = {name: self.units.get(scalar_names(name, shape)[0], "")
                 for name, (_, shape) in self._layout.items()}
        units.update(abar="N", abar_raw="N")
        return RunResult(
            run_id=run_id, target=target, controller=controller,
            parameters=dict(parameters or {}), t_end=t_end, dt=dt, tolerance=tolerance,
            time=np.arange(len(log)) * dt, signals=signals, saturated=saturated,
            wall_time_s=_time.perf_counter() - wall0, engine=kind, fmu=str(self.path), units=units,
        )
