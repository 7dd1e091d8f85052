"""Point evaluation of an FMU through its Model Exchange interface.

:class:`ModelExchange` holds one instantiated ``FMU2Model`` and evaluates, at any state and
input, the derivatives, named outputs and directional derivatives. It is what the linear
analysis (:mod:`reacharm.analysis.linear`) and the physics tests use: no integration, just ``f(x, u)`` and
its Jacobians straight from the FMU's C code.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
from fmpy.fmi2 import FMU2Model

from .errors import FmuError
from .session import FMICallException, collecting_callbacks, read_description
from .verify import load_ready

__all__ = ["ModelExchange"]


class ModelExchange:
    """One Model Exchange instance of an FMU, for evaluating f(x, u) and its Jacobians.

    Parameters are applied at construction (by FMI name); states and inputs are set per call.
    """

    def __init__(self, fmu: str | Path, parameters: dict[str, float] | None = None, instance_name: str = "me"):
        self.path = Path(fmu)
        self.md = read_description(self.path)
        if self.md.modelExchange is None:
            raise FmuError(f"{self.path}: the FMU has no Model Exchange interface")
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.state_names = [d.variable.derivative.name for d in self.md.derivatives]
        self.derivative_names = [d.variable.name for d in self.md.derivatives]
        self.input_names = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.output_names = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.parameter_names = [v.name for v in self.md.modelVariables if v.causality == "parameter"]
        self.nx = len(self.state_names)
        self._unzip = str(load_ready(self.path, self.md))  # shared: never deleted here
        self._fmu = FMU2Model(
            guid=self.md.guid,
            unzipDirectory=self._unzip,
            modelIdentifier=self.md.modelExchange.modelIdentifier,
            instanceName=instance_name,
        )
        self.messages: list[str] = []  # the FMU's warnings and errors, newest last
        self._callbacks = collecting_callbacks(self.messages)
        self._fmu.instantiate(callbacks=self._callbacks)
        self._x = (ctypes.c_double * self.nx)()
        self._dx = (ctypes.c_double * self.nx)()
        self._initialise(parameters)

    def _initialise(self, parameters) -> None:
        self._fmu.setupExperiment(startTime=0.0)
        self._fmu.enterInitializationMode()
        if parameters:
            self.set_by_name(parameters)
        self._fmu.exitInitializationMode()
        self._fmu.enterContinuousTimeMode()
        self._fmu.getContinuousStates(self._x, self.nx)
        self._x0 = np.array(self._x)

    def reset(self, parameters: dict[str, float] | None = None) -> None:
        """Start again from the defaults with new parameters (fmi2Reset), without reloading."""
        self._fmu.reset()
        self._initialise(parameters)

    def vrs(self, names) -> list[int]:
        try:
            return [self.vr[n] for n in names]
        except KeyError as exc:
            raise FmuError(f"{self.path}: no variable named {exc.args[0]!r}") from None

    def set_by_name(self, values: dict[str, float]) -> None:
        names = list(values)
        self._fmu.setReal(self.vrs(names), [float(values[n]) for n in names])

    def get_by_name(self, names) -> dict[str, float]:
        """Current values of variables (parameters included) by name."""
        names = list(names)
        return dict(zip(names, self._fmu.getReal(self.vrs(names))))

    def initial_state(self) -> np.ndarray:
        """The state the FMU computed at initialisation (from its parameters)."""
        return self._x0.copy()

    def set_point(self, x, u) -> None:
        """Set the continuous state x (order of the FMU's derivatives) and all inputs u."""
        self._x[:] = [float(v) for v in x]
        self._fmu.setContinuousStates(self._x, self.nx)
        if self.input_names:
            self._fmu.setReal(self.vrs(self.input_names), [float(v) for v in u])

    def derivatives(self, x, u) -> np.ndarray:
        self.set_point(x, u)
        self._fmu.getDerivatives(self._dx, self.nx)
        return np.array(self._dx)

    def outputs(self, x, u, names=None) -> dict[str, float]:
        names = list(names or self.output_names)
        self.set_point(x, u)
        return dict(zip(names, self._fmu.getReal(self.vrs(names))))

    def jacobian(self, x, u, unknowns: list[str], knowns: list[str]) -> np.ndarray:
        """d(unknowns)/d(knowns) at (x, u) from fmi2GetDirectionalDerivative, one column per known."""
        self.set_point(x, u)
        uv, kv = self.vrs(unknowns), self.vrs(knowns)
        cols = []
        for j in range(len(kv)):
            seed = [0.0] * len(kv)
            seed[j] = 1.0
            cols.append(self._fmu.getDirectionalDerivative(uv, kv, seed))
        return np.array(cols, dtype=float).T.reshape(len(uv), len(kv))

    def rates(self, x, u, unknowns: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """``(dx/dt, d(unknowns)/dt)`` at (x, u) with the inputs held: the state derivatives and
        one directional derivative of the unknowns along them (fmi2GetDirectionalDerivative)."""
        dx = self.derivatives(x, u)
        states = self.state_names
        d = self._fmu.getDirectionalDerivative(self.vrs(unknowns), self.vrs(states), [float(v) for v in dx])
        return dx, np.array(d, dtype=float)

    def close(self) -> None:
        if self._fmu is not None:
            try:
                self._fmu.terminate()
            except FMICallException:  # an instance in the error state can only be freed
                pass
            self._fmu.freeInstance()
            self._fmu = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
