"""How human-like a reach is, by the measures of the motor-control literature.

Human point-to-point reaches are close to straight with a single, nearly symmetric bell of
speed; Flash and Hogan (1985, J. Neurosci. 5:1688) showed that the minimum-jerk trajectory
of the same distance and duration reproduces it:

    x(t) = x0 + (xf - x0) (10 tau^3 - 15 tau^4 + 6 tau^5),   tau = t / T,
    |v|(t) = D / T (30 tau^2 - 60 tau^3 + 30 tau^4),          D = |xf - x0|.

For a reach of the end point from ``x(0)`` to the target ``x_d`` (distance D) the movement
time T is the speed settling time (the last time |v| exceeds 2 % of its peak; t_end if it
never falls below); over [0, T]:

* ``min_jerk_speed_error``: the RMS difference between |v| and the minimum-jerk speed
  profile, divided by that profile's peak (15 D / 8 T): 0 for a minimum-jerk reach;
* ``path_length_ratio``: the length of the path over D: 1 for a straight reach;
* ``peak_time_ratio``: the time of peak speed over T: 0.5 for the symmetric bell of minimum
  jerk (measured human reaches lie near 0.4-0.5).
"""

from __future__ import annotations

import numpy as np

__all__ = ["min_jerk_speed", "humanlike_metrics", "RULE"]

RULE = ("over [0, T], T = speed settling time (t_end if |v| never settles): RMS(|v| - minimum-jerk speed of the "
        "same distance and T) / its peak; path length / distance to the target; time of peak speed / T")


def min_jerk_speed(t, distance: float, duration: float) -> np.ndarray:
    """Speed of the minimum-jerk reach of ``distance`` (m) in ``duration`` (s) at times ``t`` (0 after it)."""
    tau = np.clip(np.asarray(t, dtype=float) / duration, 0.0, 1.0)
    return distance / duration * (30 * tau ** 2 - 60 * tau ** 3 + 30 * tau ** 4)


def humanlike_metrics(time, x, v, target, movement_time: float | None, *, speed=None) -> dict:
    """The three measures of the module docstring for one reach (``movement_time``: T, or None for
    t_end); ``speed``: |v| if the caller has it already."""
    time = np.asarray(time, dtype=float)
    x = np.asarray(x, dtype=float)
    speed = np.linalg.norm(np.asarray(v, dtype=float), axis=1) if speed is None else np.asarray(speed, dtype=float)
    T = float(time[-1] if movement_time is None else movement_time)
    distance = float(np.linalg.norm(np.asarray(target, dtype=float) - x[0]))
    moving = time <= T + 1e-12
    if distance == 0.0 or not T > 0 or moving.sum() < 3:
        return {"movement_time_s": T, "min_jerk_speed_error": None, "path_length_ratio": None,
                "peak_time_ratio": None, "rule": RULE}
    t, s = time[moving], speed[moving]
    ref = min_jerk_speed(t, distance, T)
    rms = float(np.sqrt(np.trapezoid((s - ref) ** 2, t) / (t[-1] - t[0])))
    length = float(np.sum(np.linalg.norm(np.diff(x[moving], axis=0), axis=1)))
    return {
        "movement_time_s": T,
        "min_jerk_speed_error": rms / (15.0 * distance / (8.0 * T)),
        "path_length_ratio": length / distance,
        "peak_time_ratio": float(t[int(np.argmax(s))] / T),
        "rule": RULE,
    }
