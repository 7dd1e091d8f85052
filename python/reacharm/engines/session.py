"""One FMU instance's life cycle and what both co-simulation engines share.

:class:`FmuSession` instantiates a Co-Simulation FMU once (from the verified, unpacked copy
of :mod:`.verify`) and resets it between runs; :func:`read_description`, :func:`real_parameters` and :func:`array_variables` read
what an engine needs from modelDescription.xml without instantiating anything.
"""

from __future__ import annotations

import ctypes
import re
import time as _time
from pathlib import Path

import numpy as np
from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

from .errors import FmuError
from .result import RunResult, layout, scalar_names
from .verify import load_ready

__all__ = ["read_description", "real_parameters", "array_variables", "resolve_outputs", "FmuSession",
           "FMICallException", "collecting_callbacks"]

_INDEXED = re.compile(r"^(.*)\[(\d+)(?:,(\d+))?\]$")


def read_description(fmu: str | Path):
    """fmpy's ModelDescription of ``fmu``, with a clear error when the file is missing or broken."""
    fmu = Path(fmu)
    if not fmu.is_file():
        raise FmuError(f"{fmu}: FMU not found (build it with `reacharm build-fmu`)")
    try:
        return read_model_description(str(fmu))
    except Exception as exc:  # fmpy raises zipfile, XML and its own errors
        raise FmuError(f"{fmu}: not a readable FMI 2.0 FMU: {exc}") from None


def real_parameters(md) -> dict[str, float]:
    """Real parameters of a model description and their default (start) values."""
    return {v.name: float(v.start) for v in md.modelVariables
            if v.causality == "parameter" and v.type == "Real"}


def array_variables(md, causalities=("output", "local")) -> dict[str, tuple[int, ...]]:
    """Array (and scalar) variables of these causalities by base name: ``{"J": (2, 3), "Ekin": ()}``.

    States count as ``local`` (their causality in our FMUs); the shape comes from the
    largest index of each base name.
    """
    shapes: dict[str, list[int]] = {}
    for v in md.modelVariables:
        if v.causality not in causalities or v.type != "Real" or v.name.startswith("der("):
            continue
        m = _INDEXED.match(v.name)
        if m is None:
            shapes.setdefault(v.name, [])
            continue
        dims = [int(m.group(2))] + ([int(m.group(3))] if m.group(3) else [])
        old = shapes.setdefault(m.group(1), [0] * len(dims))
        shapes[m.group(1)] = [max(a, b) for a, b in zip(old, dims)]
    return {k: tuple(v) for k, v in shapes.items()}


def resolve_outputs(path: Path, md, names) -> list[tuple[str, tuple[int, ...]]]:
    """``(name, shape)`` for each requested output, by array name (``lm``) or scalar name (``lm[3]``).

    Raises :class:`FmuError` naming the FMU and listing what it has for an unknown name.
    """
    if not names:  # every run asks: no need to read the variables for none
        return []
    arrays = array_variables(md)
    scalars = {v.name for v in md.modelVariables if v.type == "Real"}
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


class FmuSession:
    """One Co-Simulation instance of an FMU, extracted and instantiated once, reset between runs.

    The life cycle shared by both engines: load with a logger that keeps the FMU's own
    messages for the :class:`~reacharm.engines.errors.SimulationError`, :meth:`restart` for
    each run (reset, or a fresh instance after an fmi2Error), :meth:`close`. Use as a
    context manager.
    """

    def __init__(self, fmu_path, instance_name: str, needed=()):
        self.path = Path(fmu_path)
        md = read_description(self.path)
        if md.coSimulation is None:
            raise FmuError(f"{self.path}: the FMU has no Co-Simulation interface")
        self.model_description = md
        self.instance_name = instance_name
        self.value_references = {v.name: v.valueReference for v in md.modelVariables}
        self.units = {v.name: (v.unit or (v.declaredType.unit if v.declaredType else None) or "")
                      for v in md.modelVariables}
        missing = [n for n in needed if n not in self.value_references]
        if missing:
            raise FmuError(f"{self.path}: the FMU lacks the variables {', '.join(missing)}")
        self._unzipdir = load_ready(self.path, md)  # shared with other processes: never deleted here
        self._slave: FMU2Slave | None = None
        self._state = "closed"
        try:
            self._instantiate()
        except Exception as e:
            raise FmuError(f"{self.path}: cannot load or instantiate the FMU: {e}") from None

    def _instantiate(self):
        md = self.model_description
        self._messages: list[str] = []
        self._callbacks = collecting_callbacks(self._messages)
        self._slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(self._unzipdir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.instance_name,
        )
        self._slave.instantiate(callbacks=self._callbacks)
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
        whatever the FMU's reset does), initialise; ``stop_time``: the stopTime to declare,
        if any."""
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
        self._slave.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=stop_time)
        self._slave.setReal([self.value_references[n] for n in values], list(values.values()))
        self._slave.enterInitializationMode()
        self._slave.exitInitializationMode()
        self._state = "running"

    def close(self):
        """Free the FMU instance (the unpacked files stay in the cache of :mod:`.verify`)."""
        self._free()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def raw(self, name: str):
        """The FMU's C function ``name`` itself (argument types set by fmpy), for hot loops:
        it returns the fmi2Status instead of raising; > 1 (fmi2Error, fmi2Fatal) is a failure."""
        return self._slave._functions[name]

    def c_function(self, name: str, argtypes):
        """The FMU's C function ``name`` as a new ctypes function with these ``argtypes``
        (e.g. ``c_void_p`` for pointers, which then take plain integer addresses: a hot loop
        passes ``array.ctypes.data + offset`` without building a ctypes object per call); it
        returns the fmi2Status. fmpy's own function objects keep their argument types."""
        f = self._slave.dll[name]  # indexing makes a new function object; attribute access is cached
        f.argtypes, f.restype = tuple(argtypes), ctypes.c_int
        return f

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

    def _lay_out(self, logged, outputs) -> list[str]:
        """Rows of the log: the engine's ``logged`` outputs, then the user's ``outputs`` ((name,
        shape) pairs) not among them. Sets the layout and row width; returns the scalar names."""
        known = dict(logged)
        names, self._layout, self._n_out = layout(tuple(logged) + tuple(o for o in outputs if o[0] not in known))
        self._outputs = tuple(outputs)
        return names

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
