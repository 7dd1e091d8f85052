"""The holds of the python engine: how the Python controller's output is held between its
evaluations, their default steps and what each FMI version allows (shared by
:mod:`.cosim` and :mod:`.batched`)."""

from __future__ import annotations

__all__ = ["DEFAULT_STEP", "HOLDS", "DEFAULT_INPUT_TOL", "hold_refused", "hold_samples"]

DEFAULT_STEP = {"linear": 0.005, "constant": 0.0}
"""Default (largest) controller step (s) of each hold; 0: every sample (dt)."""

HOLDS = {2: ("linear", "constant"), 3: ("constant",)}
"""The holds the engine offers on an FMU of each FMI version. The first-order hold ramps the
input over a step with fmi2SetRealInputDerivatives; FMI 3.0 Co-Simulation has no input
derivatives (its inputs are held over a step, or changed in intermediate update mode, which
the FMUs do not provide), so on FMI 3.0 only the zero-order hold is exact."""


def hold_refused(fmu) -> str:
    """Why the first-order hold cannot run on the FMI 3.0 FMU ``fmu``, and what to do instead."""
    return (f"the python engine's default first-order hold (hold: linear) ramps the arm's input over each step "
            f"with fmi2SetRealInputDerivatives, and FMI 3.0 Co-Simulation has no input derivatives, so it "
            f"cannot run on the FMI 3.0 FMU {fmu}; set `simulation: {{hold: constant}}` (the zero-order hold, "
            f"exact on FMI 3.0), or use the fmu engine (--engine fmu), or the FMI 2.0 FMUs (without --fmi 3)")

DEFAULT_INPUT_TOL = 0.01
"""Input tolerance (N) of the first-order hold's step control: each controller step is
chosen so that the ramp misses the controller's next output by about this much (the miss
is O(step^2)). With it and a 5 ms largest step the path stays within 0.3 mm of the
continuous loop in every converging run of the shipped scenarios (tests/test_closed_loop.py)."""


def hold_samples(step: float, dt: float, t_end: float) -> int:
    """Samples per controller step; ValueError unless ``step`` is a whole number of ``dt`` within t_end."""
    m = int(round(step / dt))
    if m < 1 or abs(m * dt - step) > 1e-9 * step or step > t_end + 1e-12:
        raise ValueError(f"the controller step {step!r} s must be a whole number of dt = {dt!r} s, at most t_end")
    return m
