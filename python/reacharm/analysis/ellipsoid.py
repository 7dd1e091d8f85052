"""The dynamic damping ellipsoid at the end point (Section 5, Eq. 39-42, Figs. 16-18).

The part of the closed loop that damps the motion, tau_D = -W P (A C + C0) W^T theta_dot
(Eq. 39), seen at the end point is F_D = -D xdot (Eq. 40) with

    D = (J^T)^+ W P (A C + C0) W^T J^+                                   (Eq. 41)

(the leading minus printed in Eq. 41 contradicts F_D = -D xdot; docs/model.md). The FMU
outputs D itself (``D[i,j]``, N s/m); a run logs it when asked (:data:`OUTPUTS`). For
|xdot| <= 1 the damping forces fill the ellipse F_D^T D^-T D^-1 F_D <= 1 (Eq. 42), whose
semi-axes are the eigenvalues of the symmetric matrix D along its eigenvectors.

Section 5 reads the ellipse's orientation: with a suitable ke "the long axis of the damping
ellipsoid turns on the shoulder ... the short axis ... turns on the desired point", so the
damping is small toward the target. :func:`orientation` measures both angles:
the major axis against the line to the shoulder (the origin) and the minor axis against the
line to the target, each 0..90 deg (an axis has no sense of direction).
"""

from __future__ import annotations

import numpy as np

__all__ = ["OUTPUTS", "MOVING_FRACTION", "ellipse_axes", "orientation", "along_run", "summary"]

OUTPUTS = ("D",)
"""The FMU outputs a run must log for :func:`along_run`."""

MOVING_FRACTION = 0.1
""""During movement": samples whose end-point speed is at least 10 % of the run's peak speed
(the direction to the target is undefined once the end point is on it)."""


def ellipse_axes(D) -> tuple[float, float, float]:
    """Semi-axes (major, minor) in N s/m and the major axis angle from +x (rad, in (-pi/2, pi/2]).

    The ellipse of Eq. (42) is {D u : |u| <= 1}: for symmetric D its semi-axes are the
    eigenvalues of D, along the eigenvectors.
    """
    major, minor, angle = _axes(np.asarray(D, dtype=float)[None])
    return float(major[0]), float(minor[0]), float(angle[0])


def _axes(D: np.ndarray):
    """:func:`ellipse_axes` of a stack of matrices (n, 2, 2)."""
    w, v = np.linalg.eigh(0.5 * (D + np.swapaxes(D, 1, 2)))
    angle = np.arctan2(v[:, 1, 1], v[:, 0, 1])
    angle = np.where(angle <= -np.pi / 2, angle + np.pi, np.where(angle > np.pi / 2, angle - np.pi, angle))
    return w[:, 1], w[:, 0], angle


def _axis_angle(axis_angle, direction_angle) -> np.ndarray:
    """Angle (deg, 0..90) between an axis and a direction, both given as angles from +x (rad)."""
    rel = (np.asarray(axis_angle) - np.asarray(direction_angle)) % np.pi
    return np.degrees(np.minimum(rel, np.pi - rel))


def orientation(x, D, target) -> dict[str, np.ndarray]:
    """Axes of the damping ellipses ``D`` (n, 2, 2) at end points ``x`` (n, 2) and their orientation.

    Returns ``major``, ``minor`` (N s/m), ``angle_rad`` (major axis from +x),
    ``angle_to_shoulder_deg`` (major axis against the line from the end point to the shoulder)
    and ``angle_minor_to_target_deg`` (minor axis against the line to ``target``), 0..90 deg.
    """
    x = np.asarray(x, dtype=float)
    major, minor, angle = _axes(np.asarray(D, dtype=float))
    to_shoulder = np.arctan2(-x[:, 1], -x[:, 0])
    d = np.asarray(target, dtype=float) - x
    to_target = np.arctan2(d[:, 1], d[:, 0])
    return {"major": major, "minor": minor, "angle_rad": angle,
            "angle_to_shoulder_deg": _axis_angle(angle, to_shoulder),
            "angle_minor_to_target_deg": _axis_angle(angle + np.pi / 2, to_target)}


def along_run(result, *, stride: int = 1) -> dict[str, np.ndarray]:
    """The damping ellipsoid at every ``stride``-th sample of a run (which logged :data:`OUTPUTS`).

    Returns arrays ``time``, ``x`` (N,2), ``speed`` |v|, ``D`` (N,2,2) and those of
    :func:`orientation`.
    """
    idx = np.arange(0, len(result.time), stride)
    D = np.array(result["D"][idx])
    x = result.x[idx]
    return {"time": result.time[idx], "x": x, "speed": np.linalg.norm(result.v[idx], axis=1), "D": D,
            **orientation(x, D, result.target)}


def summary(ell: dict[str, np.ndarray]) -> dict:
    """Axis lengths (N s/m), their ratio and the two angles of :func:`orientation` at the start, at
    peak speed and at the end, and the median angles during movement (:data:`MOVING_FRACTION`)."""
    i_peak = int(np.argmax(ell["speed"]))
    picks = {"start": 0, "at_peak_speed": i_peak, "end": len(ell["time"]) - 1}
    out = {"peak_speed_time_s": float(ell["time"][i_peak])}
    for key in ("major", "minor", "angle_to_shoulder_deg", "angle_minor_to_target_deg"):
        if key not in ell:  # an ellipsoid file written before the angle to the target was measured
            continue
        name = key if key.endswith("_deg") else f"{key}_Ns_per_m"
        out[name] = {k: float(ell[key][i]) for k, i in picks.items()}
    moving = ell["speed"] >= MOVING_FRACTION * ell["speed"][i_peak]
    ratio = ell["major"] / ell["minor"]
    out["axis_ratio"] = {k: float(ratio[i]) for k, i in picks.items()}
    out["moving"] = {
        "rule": f"|v| >= {MOVING_FRACTION:g} x peak speed",
        "samples": int(moving.sum()),
        "median_axis_ratio": float(np.median(ratio[moving])),
        "median_angle_to_shoulder_deg": float(np.median(ell["angle_to_shoulder_deg"][moving])),
        **({"median_angle_minor_to_target_deg": float(np.median(ell["angle_minor_to_target_deg"][moving]))}
           if "angle_minor_to_target_deg" in ell else {}),
    }
    return out
