"""Reach metrics computed from a logged run: errors, settling, overshoot, path, speed, energy (Eq. 19).

Every function takes plain arrays (time, end point, ...), so the same code scores an FMU
co-simulation and any other closed-loop run; the parts return plain numbers or dicts, and
:func:`reach_metrics` and :func:`of_run` gather them into a typed
:class:`~.records.Metrics`. The definitions are those of ``docs/model.md`` (section "Metrics"):

* settling time of a coordinate: the last exit from the band
  ``max(2 % of |x_d - x(0)|, 1 mm)`` around the target (:func:`settling_time`);
* speed settling time: the last time ``|v|`` exceeds 2 % of its peak
  (:func:`speed_settling_time`), and the number of speed peaks (:func:`speed_peaks`):
  the paper's "oscillatory" and "settling after 3 s" of Fig. 13 are read off |v|;
* path deviation: the signed perpendicular distance from the straight line start-target,
  the largest on each side (:func:`path_deviation`); travel past the target along that
  line is the overshoot (:func:`overshoot`), not deviation;
* for a run that logged the damping ellipsoid's D (Eq. 41), its shape and orientation during
  the movement (:func:`ellipsoid_metrics`, Section 5).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..analysis.lyapunov import ENERGY_RTOL, energy_monotone
from . import range_of_motion
from .humanlike import humanlike_metrics
from .records import EllipsoidShape, EnergyMonotone, Humanlike, Metrics, PerAxis, PerSide, RangeOfMotion

__all__ = [
    "settling_time",
    "speed_settling_time",
    "speed_peaks",
    "overshoot",
    "path_deviation",
    "energy_monotone",
    "convergence_time",
    "reach_metrics",
    "ellipsoid_metrics",
    "of_run",
    "Metrics",
    "SETTLING_FRACTION",
    "band_rule",
    "SETTLING_MIN_BAND",
    "SPEED_SETTLING_FRACTION",
    "SPEED_PEAK_PROMINENCE",
    "ENERGY_RTOL",
]

SETTLING_FRACTION = 0.02
"""Settling band: 2 % of a coordinate's own displacement |x_d - x(0)| (docs/model.md) ..."""

SETTLING_MIN_BAND = 1e-3
"""... but never narrower than 1 mm (m): the band is max(2 % |x_d - x(0)|, 1 mm), continuous in
the displacement (2 % and 1 mm meet at 50 mm); a coordinate that barely moves gets 1 mm."""

SPEED_SETTLING_FRACTION = 0.02
"""Speed settling: |v| stays below 2 % of its peak from then on (the fraction of the position band)."""

SPEED_PEAK_PROMINENCE = 0.05
"""A speed peak counts when it rises at least 5 % of the peak speed above the deeper of the two
troughs that separate it from higher ground (its topographic prominence): a bell-shaped
profile has one, every reversal of the motion adds one."""

BAND_RULE = "max(2 % of |x_d - x(0)|, 1 mm)"
NOT_SETTLED = "not settled within t_end"


def band_rule(fraction: float = SETTLING_FRACTION) -> str:
    """The settling band's rule in words, for a band of ``fraction`` of the displacement."""
    return BAND_RULE if fraction == SETTLING_FRACTION else f"max({100 * fraction:g} % of |x_d - x(0)|, 1 mm)"


def _last_exit(time, outside) -> tuple[float | None, str]:
    """Time of the first sample after the last one flagged ``outside``, and a status.

    A signal still outside at the last sample, or back inside only at the last sample, has
    not been seen to stay inside: ``None``, "not settled within t_end".
    """
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return float(time[0]), "settled"
    if idx[-1] >= len(time) - 2:
        return None, NOT_SETTLED
    return float(time[idx[-1] + 1]), "settled"


def settling_time(time, y, y_target, fraction: float = SETTLING_FRACTION) -> dict:
    """Last exit of the coordinate ``y`` from its band around ``y_target``.

    The band is ``max(fraction |y_target - y(0)|, 1 mm)`` (default 2 %, :data:`SETTLING_FRACTION`;
    :data:`SETTLING_MIN_BAND`); the value is the first sample after the last one outside
    the band (a "last exit", not a first entry). Returns ``{"value": s | None, "band_m",
    "band_rule", "status"}``; ``value`` is ``None`` ("not settled within t_end") when ``y``
    is outside the band at the last sample or only enters it there.
    """
    time = np.asarray(time, dtype=float)
    y = np.asarray(y, dtype=float)
    band = max(fraction * abs(y_target - y[0]), SETTLING_MIN_BAND)
    value, status = _last_exit(time, np.abs(y - y_target) > band)
    return {"value": value, "band_m": float(band), "band_rule": band_rule(fraction), "status": status}


def speed_settling_time(time, speed, fraction: float = SPEED_SETTLING_FRACTION) -> dict:
    """Last time the end-point speed exceeds ``fraction`` of its peak (s).

    Returns ``{"value": s | None, "threshold_mps", "status"}`` with the same "not settled
    within t_end" rule as :func:`settling_time`.
    """
    time = np.asarray(time, dtype=float)
    speed = np.asarray(speed, dtype=float)
    threshold = fraction * float(speed.max())
    value, status = _last_exit(time, speed > threshold)
    return {"value": value, "threshold_mps": threshold, "status": status}


def speed_peaks(speed, prominence: float = SPEED_PEAK_PROMINENCE) -> int:
    """Number of local maxima of |v| whose prominence is at least ``prominence`` x peak speed."""
    speed = np.asarray(speed, dtype=float)
    peak = float(speed.max())
    if not peak > 0:
        return 0
    # a maximum at the first or last sample is not a local maximum: pad with 0 (a reach starts
    # at rest; one cut off mid-motion still has its last rise counted)
    padded = np.concatenate([[0.0], speed, [0.0]])
    return int(len(prominent_peaks(padded, prominence * peak)))


def prominent_peaks(x, min_prominence: float) -> np.ndarray:
    """Indices of the local maxima of ``x`` with a topographic prominence of at least
    ``min_prominence``, as ``scipy.signal.find_peaks(x, prominence=...)`` finds them (a flat
    top counts once, at its middle sample; tests/test_metrics.py compares the two), without
    importing scipy.signal, which takes 0.6 s.

    A peak's prominence is its height above the higher of its two bases: the lowest sample
    between it and the nearest strictly higher sample (or the end) on each side.
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    if n < 3:
        return np.array([], dtype=int)
    # local maxima, plateaus included: a rise, a flat run (possibly empty), a fall
    d = np.diff(x)
    nz = np.flatnonzero(d != 0)  # the changes; a peak is a rise followed by a fall among them
    rise_fall = nz[:-1][(d[nz[:-1]] > 0) & (d[nz[1:]] < 0)]
    if not len(rise_fall):
        return np.array([], dtype=int)
    nxt = nz[np.searchsorted(nz, rise_fall, side="right")]
    peaks = (rise_fall + 1 + nxt) // 2  # the middle of the flat top [rise + 1, fall]
    if len(peaks) <= _FEW_PEAKS:  # a reach has one or two: a direct search each is cheaper than the table
        prom = np.empty(len(peaks))
        for i, p in enumerate(peaks):
            higher_left, higher_right = np.flatnonzero(x[:p] > x[p]), np.flatnonzero(x[p + 1:] > x[p])
            left = higher_left[-1] if len(higher_left) else -1
            right = p + 1 + higher_right[0] if len(higher_right) else n
            prom[i] = x[p] - max(x[left + 1:p + 1].min(), x[p:right].min())
        return peaks[prom >= min_prominence]
    table = _SparseTable(x)
    left = table.nearest_higher(peaks, -1)
    right = table.nearest_higher(peaks, +1)
    base_left = table.min(left + 1, peaks)
    base_right = table.min(peaks, right - 1)
    prom = x[peaks] - np.maximum(base_left, base_right)
    return peaks[prom >= min_prominence]


_FEW_PEAKS = 8


class _SparseTable:
    """Range minima and maxima of ``x`` in O(1) per query, every query vectorised.

    Row ``k`` of each table holds the extreme of the 2**k samples from each index on
    (padded past the end so that every row has n entries); the search for a peak's nearest
    strictly higher sample descends over the powers of two, all peaks at once.
    """

    def __init__(self, x):
        n = len(x)
        self.x, self.n = x, n
        levels = max(1, int(n).bit_length())
        self.lo = np.full((levels, n), np.inf)
        self.hi = np.full((levels, n), -np.inf)
        self.lo[0], self.hi[0] = x, x
        for k in range(1, levels):
            h = 1 << (k - 1)
            self.lo[k, :n - h] = np.minimum(self.lo[k - 1, :n - h], self.lo[k - 1, h:])
            self.hi[k, :n - h] = np.maximum(self.hi[k - 1, :n - h], self.hi[k - 1, h:])

    def min(self, a, b):
        """Minimum of ``x[a..b]`` (inclusive) for arrays of bounds."""
        k = np.log2(b - a + 1).astype(int)  # exact for the powers of two, floor otherwise
        return np.minimum(self.lo[k, a], self.lo[k, b - (1 << k) + 1])

    def nearest_higher(self, peaks, side: int):
        """Index of the nearest sample strictly higher than each peak on ``side`` (-1: left,
        +1: right); -1 or n where there is none."""
        x, n = self.x, self.n
        height = x[peaks]
        pos = peaks.copy()  # x[pos..peak] (left) or x[peak..pos] (right) stays <= the peak
        for k in range(len(self.hi) - 1, -1, -1):
            w = 1 << k
            if side < 0:
                ok = pos - w >= 0
                start = np.where(ok, pos - w, 0)
            else:
                ok = pos + w <= n - 1
                start = np.where(ok, pos + 1, 0)
            ok &= self.hi[k, start] <= height
            pos = np.where(ok, pos + side * w, pos)
        return pos + side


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


def path_deviation(x, target) -> dict:
    """Largest perpendicular distance of the path from the straight line start-target, per side (m).

    The signed distance is positive to the left of the reach direction (the unit vector from
    the start ``x[0]`` to ``target`` turned 90 deg counter-clockwise), negative to the right.
    Returns ``{"left": m, "right": m, "max": m}`` (each >= 0). Motion along the line, past
    the target included, is not deviation (:func:`overshoot` measures it). A reach to its
    own start has no line: the largest distance from the start is returned on both sides.
    """
    x = np.asarray(x, dtype=float)
    a = x[0]
    d = np.asarray(target, dtype=float) - a
    dist = float(np.linalg.norm(d))
    if dist == 0.0:
        r = float(np.linalg.norm(x - a, axis=1).max())
        return {"left": r, "right": r, "max": r}
    normal = np.array([-d[1], d[0]]) / dist
    signed = (x - a) @ normal
    left, right = float(max(0.0, signed.max())), float(max(0.0, -signed.min()))
    return {"left": left, "right": right, "max": max(left, right)}


def convergence_time(time, x, target, tol) -> float | None:
    """First time from which ``|x - x_d| <= tol`` holds until the end, ``None`` if never."""
    err = np.linalg.norm(np.asarray(x) - target, axis=1)
    outside = np.flatnonzero(err > tol)
    if outside.size == 0:
        return float(time[0])
    if outside[-1] == len(err) - 1:
        return None
    return float(time[outside[-1] + 1])


def reach_metrics(time, x, v, F, E, saturated, target, theta=None, *,
                  settling_fraction: float = SETTLING_FRACTION) -> Metrics:
    """All summary metrics of one reach, typed (the ``metrics`` block of ``summary.json`` is its
    :meth:`~.records.Metrics.to_dict`).

    ``E`` is the closed-loop energy of Eq. (19) at every sample (``RunResult.E``); with the
    joint angles ``theta`` the final wrist angle is reported too (the paper's remark on the
    wrist's final orientation, Section 6). ``settling_fraction``: the settling band's fraction
    of the displacement (:func:`settling_time`; a parameter studies vary). The ellipsoid and the
    range of motion need the run itself: :func:`of_run` adds them.
    """
    target = np.asarray(target, dtype=float)
    time = np.asarray(time)
    x = np.asarray(x)
    speed = np.linalg.norm(v, axis=1)
    sx = settling_time(time, x[:, 0], target[0], settling_fraction)
    sy = settling_time(time, x[:, 1], target[1], settling_fraction)
    sv = speed_settling_time(time, speed)
    dev = path_deviation(x, target)
    return Metrics(
        final_error_m=float(np.linalg.norm(x[-1] - target)),
        settling_time_s=PerAxis(sx["value"], sy["value"]),
        settling_band_m=PerAxis(sx["band_m"], sy["band_m"]),
        settling_band_rule=PerAxis(sx["band_rule"], sy["band_rule"]),
        speed_settling_time_s=sv["value"],
        speed_settling_threshold_mps=sv["threshold_mps"],
        speed_peaks=speed_peaks(speed),
        overshoot_m=overshoot(x, target),
        peak_speed_mps=float(speed.max()),
        max_path_deviation_m=dev["max"],
        path_deviation_m=PerSide(dev["left"], dev["right"]),
        max_force_N=float(np.max(F)),
        energy_monotone=EnergyMonotone(**energy_monotone(E, saturated)),
        saturated_fraction=float(np.mean(saturated)),
        final_wrist_angle_deg=float(np.degrees(np.asarray(theta)[-1, 2])) if theta is not None else None,
        # the same |v| (computed once) when v is float64 already, as the engines log it
        humanlike=Humanlike(**humanlike_metrics(time, x, v, target, sv["value"],
                                                speed=speed if np.asarray(v).dtype == np.float64 else None)),
    )


def ellipsoid_metrics(time, x, v, D, target, stride: int = 10) -> dict:
    """Shape and orientation of the damping ellipse (Eq. 41-42) during a reach (Section 5).

    From every ``stride``-th sample: the medians, while the end point moves
    (:data:`reacharm.analysis.ellipsoid.MOVING_FRACTION`), of the angle of the minor axis to
    the line to the target, of the major axis to the line to the shoulder, and of the axis
    ratio major/minor; the major semi-axis (N s/m) at the start, at peak speed and at the end.
    """
    from ..analysis import ellipsoid

    idx = np.arange(0, len(time), stride)
    x = np.asarray(x)[idx]
    D = np.asarray(D)[idx]
    ell = {"time": np.asarray(time)[idx], "x": x, "speed": np.linalg.norm(np.asarray(v)[idx], axis=1), "D": D,
           **ellipsoid.orientation(x, D, target)}
    s = ellipsoid.summary(ell)
    return {
        "minor_to_target_deg": s["moving"]["median_angle_minor_to_target_deg"],
        "major_to_shoulder_deg": s["moving"]["median_angle_to_shoulder_deg"],
        "axis_ratio": s["moving"]["median_axis_ratio"],
        "major_Ns_per_m": s["major_Ns_per_m"],
        "rule": f"medians over {s['moving']['rule']}, every {stride}th sample",
    }


def of_run(result, *, settling_fraction: float = SETTLING_FRACTION) -> Metrics:
    """:func:`reach_metrics` of a :class:`reacharm.engines.RunResult`, with :func:`ellipsoid_metrics`
    as ``ellipsoid`` when the run logged the FMU's ``D`` and the human range of motion
    (:func:`.range_of_motion.of_run`; None when the run's FMU declares no limits)."""
    m = reach_metrics(result.time, result.x, result.v, result.F, result.E, result.saturated, result.target,
                      theta=result.theta, settling_fraction=settling_fraction)
    ell = ellipsoid_metrics(result.time, result.x, result.v, result["D"], result.target) if "D" in result else None
    rom = range_of_motion.of_run(result)
    return dataclasses.replace(m, ellipsoid=EllipsoidShape.from_dict(ell) if ell is not None else None,
                               range_of_motion=RangeOfMotion.from_dict(rom) if rom is not None else None)
