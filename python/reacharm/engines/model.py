"""What scenario validation needs to know of the arm, read from the plant FMU without running it.

:class:`ArmModel` reads modelDescription.xml (parameter names, defaults, units, the declared
``min``/``max`` of each parameter) and answers the questions a scenario file asks of the
arm: how far it reaches, whether the model can start from given parameter overrides, and
where the end point starts. Only the last two evaluate the FMU: a Model Exchange instance
is created on first use (overrides to check, a target ring centred on the start), never
for a scenario without them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .session import read_description, real_parameters
from .variables import Variables, fmi_version

__all__ = ["ArmModel", "arm_reach"]


def _float(text) -> float | None:
    return None if text is None else float(text)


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
        self.fmi = fmi_version(md)
        self.parameter_defaults = real_parameters(md)
        scalars = Variables(md).scalars  # FMI 2.0 scalar names on either version
        self.units = {n: s.variable.unit or "" for n, s in scalars.items()}
        self.bounds = {n: (_float(s.min), _float(s.max)) for n, s in scalars.items()
                       if n in self.parameter_defaults and (s.min is not None or s.max is not None)}
        self._me = None
        self._starts: dict[tuple, np.ndarray] = {}

    @classmethod
    def default(cls, fmi: int = 2) -> "ArmModel":
        """The model of the default plant FMU of FMI version ``fmi`` (built first if it is missing or stale)."""
        from ..compiler import BuildError, ensure_fmu
        from .errors import FmuError

        try:
            return cls(ensure_fmu("MusculoskeletalArm", fmi=fmi))
        except BuildError as e:
            raise FmuError(f"cannot build MusculoskeletalArm.fmu: {e}") from None

    def reach(self, overrides: Mapping[str, float] | None = None) -> float:
        """L1 + L2 + L3 with these overrides (m)."""
        return arm_reach({**self.parameter_defaults, **dict(overrides or {})})

    def _instance(self):
        if self._me is None:
            from .modelexchange import ModelExchange

            self._me = ModelExchange(self.path, instance_name="arm_model")
        return self._me

    def _nonfinite(self, overrides: Mapping[str, float]) -> list[str]:
        """The FMU's outputs and derivatives that are not finite at t = 0 (at rest, zero input)."""
        me = self._instance()
        try:
            me.reset(dict(overrides))
            x0 = me.initial_state()
            u = np.zeros(len(me.input_names))
            values = {**me.outputs(x0, u), **dict(zip(me.derivative_names, me.derivatives(x0, u)))}
        except Exception as e:  # the FMU refused to evaluate (fmi2Error): its message names what
            return [me.messages[-1] if me.messages else str(e)]
        bad = [f"{n} is not finite" for n, v in values.items() if not np.isfinite(v)]
        bad += [f"{n} is not finite" for n, v in zip(me.state_names, x0) if not np.isfinite(v)]
        return bad

    def check_overrides(self, overrides: Mapping[str, float]) -> str | None:
        """None if the model starts with finite values from these overrides, else what is wrong and
        which overrides cause it (each tried alone)."""
        bad = self._nonfinite(overrides)
        if not bad:
            return None
        culprits = [n for n in overrides if self._nonfinite({n: overrides[n]})] or list(overrides)
        shown = ", ".join(bad[:6]) + (f" and {len(bad) - 6} more" if len(bad) > 6 else "")
        return f"with {', '.join(f'{n} = {overrides[n]:g}' for n in culprits)} the model cannot start: {shown}"

    def start_point(self, overrides: Mapping[str, float] | None = None) -> np.ndarray:
        """The end point ``x`` at t = 0 with these parameter overrides (m), from the FMU."""
        key = tuple(sorted((overrides or {}).items()))
        if key not in self._starts:
            me = self._instance()
            me.reset(dict(overrides or {}))
            x = me.outputs(me.initial_state(), np.zeros(len(me.input_names)), ["x[1]", "x[2]"])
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
