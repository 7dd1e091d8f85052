"""The errors every engine raises: a missing or unusable FMU, and a run that failed."""

from __future__ import annotations

__all__ = ["FmuError", "SimulationError"]


class FmuError(Exception):
    """The FMU file is missing, is not an FMU, or lacks what was asked of it."""


class SimulationError(RuntimeError):
    """A run stopped before ``t_end``: NaN, end point beyond reach, or an FMU error.

    ``result`` holds the samples logged before the failure (a
    :class:`reacharm.engines.result.RunResult`), or None.
    """

    def __init__(self, run_id: str, time: float, reason: str, result=None):
        super().__init__(f"run {run_id!r} failed at t = {time:.4f} s: {reason}")
        self.run_id = run_id
        self.time = time
        self.reason = reason
        self.result = result
