"""What scenario validation needs to know of the arm, read from the plant FMU without running it.

:class:`ArmModel` reads modelDescription.xml (parameter names, defaults, units) and answers
the two questions a scenario file asks of the arm: how far it reaches, and where the end
point starts for given overrides. Only the second needs the FMU evaluated: a Model Exchange
instance is created on first use (a target ring centred on the start), never for the
rest.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .session import read_description, real_parameters

__all__ = ["ArmModel", "arm_reach"]


def arm_reach(parameters: Mapping[str, float]) -> float:
    """L1 + L2 + L3 (m): the farthest the end point gets from the shoulder.

    A sum of the FMU's link-length parameters, not kinematics; the one place reacharm
    computes it (target validation, divergence checks, drawings).
    """
    return float(sum(parameters[f"L[{i}]"] for i in (1, 2, 3)))


class ArmModel:
    """The plant FMU's parameters and start point, for validating scenarios (no simulation)."""

    def __init__(self, fmu: str | Path):
        self.path = Path(fmu)
        md = read_description(self.path)
        self.parameter_defaults = real_parameters(md)
        self.units = {v.name: v.unit or "" for v in md.modelVariables}
        self._me = None
        self._starts: dict[tuple, np.ndarray] = {}

    @classmethod
    def default(cls) -> "ArmModel":
        """The model of the default plant FMU (built first if it is missing or stale)."""
        from ..build import BuildError, ensure_fmu
        from .errors import FmuError

        try:
            return cls(ensure_fmu("MusculoskeletalArm"))
        except BuildError as e:
            raise FmuError(f"cannot build MusculoskeletalArm.fmu: {e}") from None

    def reach(self, overrides: Mapping[str, float] | None = None) -> float:
        """L1 + L2 + L3 with these overrides (m)."""
        return arm_reach({**self.parameter_defaults, **dict(overrides or {})})

    def start_point(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """The end point ``x`` at t = 0 with these parameter overrides (m), from the FMU."""
        key = tuple(sorted((overrides or {}).items()))
        if key not in self._starts:
            from .modelexchange import ModelExchange

            if self._me is None:
                self._me = ModelExchange(self.path, instance_name="start_point")
            self._me.reset(dict(overrides or {}))
            x = self._me.outputs(self._me.initial_state(), np.zeros(len(self._me.input_names)), ["x[1]", "x[2]"])
            self._starts[key] = np.array([x["x[1]"], x["x[2]"]])
        return self._starts[key].copy()

    def close(self) -> None:
        if self._me is not None:
            self._me.close()
            self._me = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __getstate__(self):  # travels to workers without its FMU instance
        state = dict(self.__dict__)
        state["_me"] = None
        return state
