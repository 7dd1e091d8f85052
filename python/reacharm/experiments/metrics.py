"""Reach metrics computed from a logged run: errors, settling, overshoot, energy (Eq. 19).

Every function takes plain arrays (time, end point, ...) and returns plain numbers or
dicts, so the same code scores an FMU co-simulation and any other closed-loop run.
"""

from __future__ import annotations

import numpy as np

from ..analysis.lyapunov import ENERGY_RTOL, energy_monotone

__all__ = [
    "settling_time",
    "overshoot",
    "path_deviation",
    "energy_monotone",
    "convergence_time",
    "reach_metrics",
    "of_run",
    "SETTLING_FRACTION",
    "SETTLING_MIN_DISPLACEMENT",
    "ENERGY_RTOL",
]

SETTLING_FRACTION = 0.02
"""Settling band: 2 % of a coordinate's own displacement |x_d - x(0)| (docs/model.md)."""

SETTLING_MIN_DISPLACEMENT = 1e-3
"""Below this displacement (m) a coordinate "barely moves": use an absolute 1 mm band."""


def settling_time(time, y, y_target) -> dict:
    """Last time the coordinate ``y`` is outside its band around ``y_target``.

    The band is 2 % of the displacement ``|y_target - y(0)|``, or an absolute 1 mm when the
    displacement is below 1 mm. Returns ``{"value": s | None, "band_m", "band_rule"}``;
    ``value`` is ``None`` when ``y`` is still outside the band at the last sample.
    """
    time = np.asarray(time)
    y = np.asarray(y)
    displacement = abs(y_target - y[0])
    if displacement < SETTLING_MIN_DISPLACEMENT:
        band, rule = SETTLING_MIN_DISPLACEMENT, "absolute 1 mm (displacement < 1 mm)"
    else:
        band, rule = SETTLING_FRACTION * displacement, "2 % of |x_d - x(0)|"
    outside = np.flatnonzero(np.abs(y - y_target) > band)
    if outside.size == 0:
        value = 0.0
    elif outside[-1] == len(y) - 1:
        value = None
    else:
        # first sample inside the band for good
        value = float(time[outside[-1] + 1])
    return {"value": value, "band_m": float(band), "band_rule": rule}


def overshoot(x, target) -> float:
    """Largest travel past the target along the reach direction (m), 0 if none.

    The reach direction is the unit vector from the start ``x[0]`` to ``target``.
    """
    x = np.asarray(x)
    u = target - x[0]
    dist = np.linalg.norm(u)
    if dist == 0.0:
        return 0.0
    along = (x - target) @ (u / dist)
    return float(max(0.0, along.max()))


def path_deviation(x, target) -> float:
    """Largest distance of the end-point path from the straight segment start-target (m)."""
    x = np.asarray(x)
    a = x[0]
    d = target - a
    dd = float(d @ d)
    if dd == 0.0:
        return float(np.linalg.norm(x - a, axis=1).max())
    s = np.clip(((x - a) @ d) / dd, 0.0, 1.0)
    nearest = a + s[:, None] * d
    return float(np.linalg.norm(x - nearest, axis=1).max())


def convergence_time(time, x, target, tol) -> float | None:
    """First time from which ``|x - x_d| <= tol`` holds until the end, ``None`` if never."""
    err = np.linalg.norm(np.asarray(x) - target, axis=1)
    outside = np.flatnonzero(err > tol)
    if outside.size == 0:
        return float(time[0])
    if outside[-1] == len(err) - 1:
        return None
    return float(time[outside[-1] + 1])


def reach_metrics(time, x, v, F, E, saturated, target) -> dict:
    """All summary metrics of one reach (the ``metrics`` block of ``summary.json``).

    ``E`` is the closed-loop energy of Eq. (19) at every sample (``RunResult.E``).
    """
    target = np.asarray(target, dtype=float)
    time = np.asarray(time)
    x = np.asarray(x)
    sx = settling_time(time, x[:, 0], target[0])
    sy = settling_time(time, x[:, 1], target[1])
    return {
        "final_error_m": float(np.linalg.norm(x[-1] - target)),
        "settling_time_s": {"x": sx["value"], "y": sy["value"]},
        "settling_band_m": {"x": sx["band_m"], "y": sy["band_m"]},
        "settling_band_rule": {"x": sx["band_rule"], "y": sy["band_rule"]},
        "overshoot_m": overshoot(x, target),
        "peak_speed_mps": float(np.linalg.norm(v, axis=1).max()),
        "max_path_deviation_m": path_deviation(x, target),
        "max_force_N": float(np.max(F)),
        "energy_monotone": energy_monotone(E, saturated),
        "saturated_fraction": float(np.mean(saturated)),
    }


def of_run(result) -> dict:
    """:func:`reach_metrics` of a :class:`reacharm.engines.RunResult`."""
    return reach_metrics(result.time, result.x, result.v, result.F, result.E, result.saturated, result.target)
