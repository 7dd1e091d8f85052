"""One host interface over fmpy's FMI 2.0 and FMI 3.0 classes, so that the abuse tests of the
FMI layer run against both front ends (tests/test_fmi_abuse.py)."""

from __future__ import annotations

import ctypes

from fmpy import calloc, free, read_model_description
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.fmi3 import FMU3Model, FMU3Slave

ERROR = 3  # fmi2Error == fmi3Error

CLASSES = {(2, "CS"): FMU2Slave, (2, "ME"): FMU2Model, (3, "CS"): FMU3Slave, (3, "ME"): FMU3Model}


class Host:
    """An instance of an FMU of either version, addressed by FMI 2.0 scalar names (FMI 3.0
    scalars have the same names), recording the FMU's error messages."""

    def __init__(self, unzipped: str, model: str, fmi: int, interface: str = "CS", name: str = "host",
                 guid: str | None = None):
        self.fmi, self.interface = fmi, interface
        self.messages: list[tuple[int, str, str]] = []
        md = read_model_description(unzipped)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = CLASSES[fmi, interface](guid=guid or md.guid, unzipDirectory=unzipped, modelIdentifier=model,
                                           instanceName=name)
        if fmi == 2:
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(self._log2)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            self._callbacks = callbacks
            self.fmu.instantiate(callbacks=callbacks)
        else:
            self.fmu.instantiate(logMessage=self._log3)

    def _log2(self, env, name, status, category, message) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def _log3(self, env, status, category, message) -> None:
        self.messages.append((status, category.decode(), message.decode()))

    def last_error(self) -> str:
        errors = [m for s, c, m in self.messages if s == ERROR and c == "logStatusError"]
        assert errors, "an error should have been logged"
        return errors[-1]

    def function(self, name: str) -> str:
        """The standard's name of a function in this version ("DoStep" -> "fmi3DoStep")."""
        return f"fmi{self.fmi}{name}"

    # -- modes ---------------------------------------------------------------------------

    def enter_initialization(self, tolerance: float = 1e-8, stop_time: float | None = None) -> None:
        if self.fmi == 3:
            self.fmu.enterInitializationMode(tolerance=tolerance, startTime=0.0, stopTime=stop_time)
        else:
            self.fmu.setupExperiment(tolerance=tolerance, startTime=0.0, stopTime=stop_time)
            self.fmu.enterInitializationMode()

    def initialize(self, **values: float) -> None:
        self.enter_initialization()
        if values:
            self.set(**values)
        self.fmu.exitInitializationMode()

    # -- values --------------------------------------------------------------------------

    def get_refs(self, refs: list[int]) -> list[float]:
        return self.fmu.getFloat64(refs) if self.fmi == 3 else self.fmu.getReal(refs)

    def set_refs(self, refs: list[int], values: list[float]) -> None:
        if self.fmi == 3:
            self.fmu.setFloat64(refs, values)
        else:
            self.fmu.setReal(refs, values)

    def get(self, *names: str) -> list[float]:
        return self.get_refs([self.vr[n] for n in names])

    def set(self, **values: float) -> None:
        self.set_refs([self.vr[n] for n in values], list(values.values()))

    def set_integer(self, ref: int, value: int) -> None:
        if self.fmi == 3:
            self.fmu.setInt32([ref], [value])
        else:
            self.fmu.setInteger([ref], [value])

    def null_get(self) -> int:
        """GetReal / GetFloat64 with NULL arrays, as a careless host calls it."""
        if self.fmi == 3:
            return self.fmu.dll.fmi3GetFloat64(ctypes.c_void_p(self.fmu.component), None, 1, None, 1)
        return self.fmu.dll.fmi2GetReal(ctypes.c_void_p(self.fmu.component), None, 1, None)

    def raw(self, name: str) -> int:
        """A function of the instance only (EnterContinuousTimeMode, Terminate ...), called directly."""
        return getattr(self.fmu.dll, self.function(name))(ctypes.c_void_p(self.fmu.component))

    def output_derivative(self, name: str, order: int) -> list[float]:
        if self.fmi == 3:
            return self.fmu.getOutputDerivatives([self.vr[name]], [order])
        return self.fmu.getRealOutputDerivatives([self.vr[name]], [order])

    # -- FMU state -----------------------------------------------------------------------

    def get_state(self):
        return self.fmu.getFMUState() if self.fmi == 3 else self.fmu.getFMUstate()

    def set_state(self, state) -> None:
        (self.fmu.setFMUState if self.fmi == 3 else self.fmu.setFMUstate)(state)

    def free_state(self, state) -> None:
        (self.fmu.freeFMUState if self.fmi == 3 else self.fmu.freeFMUstate)(state)

    def serialize(self, state) -> bytes:
        return (self.fmu.serializeFMUState if self.fmi == 3 else self.fmu.serializeFMUstate)(state)

    def deserialize(self, blob: bytes):
        return (self.fmu.deserializeFMUState if self.fmi == 3 else self.fmu.deSerializeFMUstate)(blob)
