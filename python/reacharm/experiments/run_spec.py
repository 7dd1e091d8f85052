"""One run of a scenario as a plain value (:class:`RunSpec`): what any worker needs to execute it.

Its own module so that the checks (:mod:`.checks`), which select runs, and the loader
(:mod:`.scenario`), which makes them, both import it without importing each other.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ..controllers import TaskSpaceController
from .metrics import SETTLING_FRACTION

__all__ = ["RunSpec"]


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs: a pure description, executable by any worker."""

    scenario: str
    run_id: str
    target_name: str
    target: tuple[float, float]
    k: float
    ke: float | tuple[float, ...]
    zeta: float
    parameters: Mapping[str, float]
    t_end: float
    dt: float
    tolerance: float
    hold: str = "linear"  # the python engine's hold of the controller output between evaluations
    step: float | None = None  # the python engine's controller step (s); None: the hold's default
    settling_fraction: float = SETTLING_FRACTION  # metrics.settling_fraction: the settling band's fraction

    def controller(self) -> TaskSpaceController:
        return TaskSpaceController(k=self.k, ke=self.ke, zeta=self.zeta)

    def describe(self) -> dict:
        return {
            "id": self.run_id,
            "target_name": self.target_name,
            "target": list(self.target),
            "controller": {"k": self.k, "ke": list(self.ke) if isinstance(self.ke, tuple) else self.ke,
                           "zeta": self.zeta},
            "parameters": dict(self.parameters),
            "simulation": {"t_end": self.t_end, "dt": self.dt, "tolerance": self.tolerance,
                           "hold": self.hold, "step": self.step},
            **({"metric_settings": {"settling_fraction": self.settling_fraction}}
               if self.settling_fraction != SETTLING_FRACTION else {}),
        }
