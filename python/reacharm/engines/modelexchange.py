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
from fmpy.fmi3 import FMU3Model

from .errors import FmuError
from .session import FMICallException, collecting_callbacks, fmi3_logger, get_by_name, read_description, set_by_name
from .variables import Variables, element_names, fmi_version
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
        self.fmi = fmi_version(self.md)
        self.variables = Variables(self.md)
        scalars = self.variables.scalars
        self.vr = {n: sc.vr for n, sc in scalars.items()}  # FMI 3.0: the value reference of the element's array

        def expand(v):
            return element_names(v.name, tuple(int(d.start) for d in v.dimensions)) if self.fmi == 3 else [v.name]

        self.state_names = [n for d in self.md.derivatives for n in expand(d.variable.derivative)]
        self.derivative_names = [n for d in self.md.derivatives for n in expand(d.variable)]
        self.input_names = [n for n, sc in scalars.items() if sc.causality == "input"]
        self.output_names = [n for n, sc in scalars.items() if sc.causality == "output"]
        self.parameter_names = [n for n, sc in scalars.items() if sc.causality == "parameter"]
        self.nx = len(self.state_names)
        self._unzip = str(load_ready(self.path, self.md))  # shared: never deleted here
        self.messages: list[str] = []  # the FMU's warnings and errors, newest last
        kwargs = dict(guid=self.md.guid, unzipDirectory=self._unzip,
                      modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=instance_name)
        if self.fmi == 3:
            self._fmu = FMU3Model(**kwargs)
            self._fmu.instantiate(logMessage=fmi3_logger(self.messages))
        else:
            self._fmu = FMU2Model(**kwargs)
            self._callbacks = collecting_callbacks(self.messages)
            self._fmu.instantiate(callbacks=self._callbacks)
        self._x = (ctypes.c_double * self.nx)()
        self._dx = (ctypes.c_double * self.nx)()
        self._initialise(parameters)

    def _initialise(self, parameters) -> None:
        if self.fmi == 3:
            self._fmu.enterInitializationMode(startTime=0.0)
        else:
            self._fmu.setupExperiment(startTime=0.0)
            self._fmu.enterInitializationMode()
        if parameters:
            self.set_by_name(parameters)
        self._fmu.exitInitializationMode()
        self._fmu.enterContinuousTimeMode()  # from event mode, where initialisation ends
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
        self.vrs(values)  # FmuError for an unknown name
        set_by_name(self._fmu, self.variables, values)

    def get_by_name(self, names) -> dict[str, float]:
        """Current values of variables (parameters included) by name."""
        names = list(names)
        self.vrs(names)
        return dict(zip(names, get_by_name(self._fmu, self.variables, names)))

    def initial_state(self) -> np.ndarray:
        """The state the FMU computed at initialisation (from its parameters)."""
        return self._x0.copy()

    def set_point(self, x, u) -> None:
        """Set the continuous state x (order of the FMU's derivatives) and all inputs u."""
        self._x[:] = [float(v) for v in x]
        self._fmu.setContinuousStates(self._x, self.nx)
        if self.input_names:
            set_by_name(self._fmu, self.variables, dict(zip(self.input_names, (float(v) for v in u))))

    def derivatives(self, x, u) -> np.ndarray:
        self.set_point(x, u)
        if self.fmi == 3:
            self._fmu.getContinuousStateDerivatives(self._dx, self.nx)
        else:
            self._fmu.getDerivatives(self._dx, self.nx)
        return np.array(self._dx)

    def outputs(self, x, u, names=None) -> dict[str, float]:
        names = list(names or self.output_names)
        self.vrs(names)
        self.set_point(x, u)
        return dict(zip(names, get_by_name(self._fmu, self.variables, names)))

    def _directional(self, unknowns: list[str], knowns: list[str], seed) -> np.ndarray:
        """d(unknowns)/d(knowns) . seed (FMI 2.0 scalar names; one seed value per known)."""
        if self.fmi == 2:
            return np.array(self._fmu.getDirectionalDerivative(self.vrs(unknowns), self.vrs(knowns),
                                                               [float(v) for v in seed]), dtype=float)
        self.vrs(unknowns), self.vrs(knowns)
        uv, n_u, at_u = self.variables.read_plan(unknowns)
        kv, n_k, at_k = self.variables.read_plan(knowns)
        full = np.zeros(n_k)
        for k, v in zip(at_k, seed):
            full[k] += float(v)
        got = np.array(self._fmu.getDirectionalDerivative(uv, kv, list(full), n_u), dtype=float)
        return got[at_u]

    def jacobian(self, x, u, unknowns: list[str], knowns: list[str]) -> np.ndarray:
        """d(unknowns)/d(knowns) at (x, u) from fmi2GetDirectionalDerivative, one column per known."""
        self.set_point(x, u)
        cols = [self._directional(unknowns, knowns, np.eye(len(knowns))[j]) for j in range(len(knowns))]
        return np.array(cols, dtype=float).T.reshape(len(unknowns), len(knowns))

    def rates(self, x, u, unknowns: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """``(dx/dt, d(unknowns)/dt)`` at (x, u) with the inputs held: the state derivatives and
        one directional derivative of the unknowns along them (fmi2GetDirectionalDerivative)."""
        dx = self.derivatives(x, u)
        return dx, self._directional(unknowns, self.state_names, dx)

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
