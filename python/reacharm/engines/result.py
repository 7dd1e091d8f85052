"""What every engine returns for one reach: named time series in memory (:class:`RunResult`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..controllers import TaskSpaceController

__all__ = ["RunResult", "step_count", "scalar_names", "layout"]


def scalar_names(name: str, shape: tuple[int, ...]) -> list[str]:
    """FMI scalar names of an array variable, matrices row by row: J[1,1], J[1,2], ..."""
    if shape == ():
        return [name]
    if len(shape) == 1:
        return [f"{name}[{i}]" for i in range(1, shape[0] + 1)]
    return [f"{name}[{i},{j}]" for i in range(1, shape[0] + 1) for j in range(1, shape[1] + 1)]


def layout(logged) -> tuple[list[str], dict[str, tuple[slice, tuple[int, ...]]], int]:
    """Scalar names of ``logged`` ((name, shape), ...) in order, each variable's slice of a
    row holding them all, and the row length."""
    names, slices, start = [], {}, 0
    for name, shape in logged:
        size = int(np.prod(shape, dtype=int))
        slices[name] = (slice(start, start + size), tuple(shape))
        names += scalar_names(name, shape)
        start += size
    return names, slices, start


def step_count(t_end, dt) -> int:
    """Number of communication steps of a run; ValueError unless t_end is a whole number of dt."""
    if not dt > 0 or not t_end > 0:
        raise ValueError(f"dt and t_end must be positive, got dt={dt!r}, t_end={t_end!r}")
    n = int(round(t_end / dt))
    if n < 1 or abs(n * dt - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end = {t_end!r} is not a whole number of steps dt = {dt!r}")
    return n


@dataclass
class RunResult:
    """The logged samples of one closed-loop reach, one row per communication point.

    ``signals`` maps FMU variable names (array names as in the modelDescription without
    the index: ``x``, ``J``, ``lm``) to arrays with one row per sample, matrices as
    ``(samples, rows, cols)``; ``result["lm"]`` is ``result.signals["lm"]``. Every engine
    logs ``x``, ``v``, ``theta``, ``omega``, ``F``, ``Ekin`` and the controller signals
    ``abar`` (the saturated input applied from that sample on) and ``abar_raw`` (Eq. 14/43
    before saturation); ``saturated`` is True where some component of ``abar_raw`` is
    negative. Other FMU outputs are logged when asked for (``outputs=[...]`` of the run).
    """

    run_id: str
    target: np.ndarray
    controller: TaskSpaceController
    parameters: dict[str, float]
    t_end: float
    dt: float
    tolerance: float
    time: np.ndarray
    signals: dict[str, np.ndarray]
    saturated: np.ndarray
    wall_time_s: float = 0.0
    target_name: str = ""
    engine: str = ""
    fmu: str = ""  # the engine's FMU file
    units: dict[str, str] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"run {self.run_id!r} has no signal {name!r}; it has {', '.join(self.signals)} "
                           f"(ask for other FMU outputs with outputs=[...])") from None

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    @property
    def x(self) -> np.ndarray:
        return self.signals["x"]

    @property
    def v(self) -> np.ndarray:
        return self.signals["v"]

    @property
    def theta(self) -> np.ndarray:
        return self.signals["theta"]

    @property
    def omega(self) -> np.ndarray:
        return self.signals["omega"]

    @property
    def abar(self) -> np.ndarray:
        return self.signals["abar"]

    @property
    def abar_raw(self) -> np.ndarray:
        return self.signals["abar_raw"]

    @property
    def F(self) -> np.ndarray:
        return self.signals["F"]

    @property
    def Ekin(self) -> np.ndarray:
        return self.signals["Ekin"]

    @property
    def E(self) -> np.ndarray:
        """Closed-loop energy of Eq. (19): the FMU's ``E`` where the engine's FMU holds the
        controller, else kinetic energy plus the controller's virtual spring energy."""
        if "E" in self.signals:
            return self.signals["E"]
        return self.Ekin + self.controller.spring_energy(self.x, self.target)

    @property
    def speed(self) -> np.ndarray:
        """End-point speed |v| (m/s)."""
        return np.linalg.norm(self.v, axis=1)

    def to_pandas(self):
        """The samples as a ``pandas.DataFrame`` indexed by ``time``, one column per FMU scalar
        (:meth:`to_dict`); ImportError when pandas is not installed (it is not a dependency)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("RunResult.to_pandas needs pandas, which reacharm does not install: "
                              "pip install pandas (or use to_dict())") from None
        columns = self.to_dict()
        time = columns.pop("time")
        return pd.DataFrame(columns, index=pd.Index(time, name="time"))

    def to_dict(self) -> dict[str, np.ndarray]:
        """Every signal as flat columns named like the FMU's scalars (``x[1]``, ``J[1,2]``), with ``time``:
        ready for ``pandas.DataFrame(result.to_dict())``."""
        out = {"time": self.time}
        for name, values in self.signals.items():
            shape = values.shape[1:]
            flat = values.reshape(len(values), -1)
            for k, scalar in enumerate(scalar_names(name, shape)):
                out[scalar] = flat[:, k]
        return out
