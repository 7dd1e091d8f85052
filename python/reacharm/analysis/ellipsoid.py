"""The dynamic damping ellipsoid at the end point (Section 5, Eq. 39-42, Figs. 16-18).

The part of the closed loop that damps the motion, tau_D = -W P (A C + C0) W^T theta_dot
(Eq. 39), seen at the end point is F_D = -D xdot (Eq. 40) with

    D = (J^T)^+ W P (A C + C0) W^T J^+                                   (Eq. 41)

(the leading minus printed in Eq. 41 contradicts F_D = -D xdot; docs/model.md). The FMU
outputs D itself (``D[i,j]``, N s/m); a run logs it when asked (:data:`OUTPUTS`). For
|xdot| <= 1 the damping forces fill the ellipse F_D^T D^-T D^-1 F_D <= 1 (Eq. 42), whose
semi-axes are the eigenvalues of the symmetric matrix D along its eigenvectors.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OUTPUTS", "ellipse_axes", "along_run", "summary"]

OUTPUTS = ("D",)
"""The FMU outputs a run must log for :func:`along_run`."""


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


def along_run(result, *, stride: int = 1) -> dict[str, np.ndarray]:
    """The damping ellipsoid at every ``stride``-th sample of a run (which logged :data:`OUTPUTS`).

    Returns arrays ``time``, ``x`` (N,2), ``speed`` |v|, ``D`` (N,2,2), ``major``, ``minor``
    (N s/m), ``angle_rad`` (major axis from +x) and ``angle_to_shoulder_deg``: the angle
    between the major axis and the line from the end point to the shoulder (the origin),
    0..90 deg.
    """
    idx = np.arange(0, len(result.time), stride)
    D = np.array(result["D"][idx])
    x = result.x[idx]
    major, minor, angle = _axes(D)
    to_shoulder = np.arctan2(-x[:, 1], -x[:, 0])
    rel = (angle - to_shoulder) % np.pi
    return {"time": result.time[idx], "x": x, "speed": np.linalg.norm(result.v[idx], axis=1), "D": D,
            "major": major, "minor": minor, "angle_rad": angle,
            "angle_to_shoulder_deg": np.degrees(np.minimum(rel, np.pi - rel))}


def summary(ell: dict[str, np.ndarray]) -> dict:
    """Axis lengths (N s/m) and angle to the shoulder at the start, at peak speed and at the end."""
    i_peak = int(np.argmax(ell["speed"]))
    picks = {"start": 0, "at_peak_speed": i_peak, "end": len(ell["time"]) - 1}
    out = {"peak_speed_time_s": float(ell["time"][i_peak])}
    for key in ("major", "minor", "angle_to_shoulder_deg"):
        name = key if key.endswith("_deg") else f"{key}_Ns_per_m"
        out[name] = {k: float(ell[key][i]) for k, i in picks.items()}
    return out
