"""The dynamic damping ellipsoid at the end point (Section 5, Eq. 39-42, Figs. 16-18).

The part of the closed loop that damps the motion, tau_D = -W P (A C + C0) W^T theta_dot
(Eq. 39), seen at the end point is F_D = -D xdot (Eq. 40) with

    D = (J^T)^+ W P (A C + C0) W^T J^+                                   (Eq. 41)

A = diag(abar), C = diag(c_i) with c_i = 0.25/b_i if vm_i >= 0 else 2.25/b_i, b_i = 0.9 l0_i,
C0 = c0 I. (The leading minus printed in Eq. 41 contradicts F_D = -D xdot; docs/model.md.)
For |xdot| <= 1 the damping forces fill the ellipse F_D^T D^-T D^-1 F_D <= 1 (Eq. 42), whose
semi-axes are the eigenvalues of the symmetric matrix D (N s/m) along its eigenvectors.

J, W, p and vm come from the FMU's outputs at each logged sample, l0 and c0 from its
parameters: nothing of the arm is re-derived here.
"""

from __future__ import annotations

import numpy as np

from ..controllers import N_MUSCLES
from ..engines.modelexchange import ModelExchange

__all__ = ["damping_matrix", "ellipse_axes", "along_run", "summary"]

_J = tuple(f"J[{i},{j}]" for i in (1, 2) for j in (1, 2, 3))
_W = tuple(f"W[{i},{j}]" for i in (1, 2, 3) for j in range(1, N_MUSCLES + 1))
_P = tuple(f"p[{i}]" for i in range(1, N_MUSCLES + 1))
_VM = tuple(f"vm[{i}]" for i in range(1, N_MUSCLES + 1))
_X = ("x[1]", "x[2]")
_V = ("v[1]", "v[2]")
_L0 = tuple(f"l0[{i}]" for i in range(1, N_MUSCLES + 1))


def damping_matrix(J, W, p, abar, vm, l0, c0) -> np.ndarray:
    """End-point damping matrix D of Eq. (41) (2x2, N s/m), symmetric.

    ``J`` (2x3), ``W`` (3x9), ``p`` (9,) diagonal of P, ``abar`` (9,) the applied input
    (clamped to >= 0 here, as the muscles do), ``vm`` (9,) shortening velocities (they pick
    the branch of c), ``l0`` (9,) rest lengths, ``c0`` the intrinsic viscosity.
    Positive definite whenever W has full row rank and c0 > 0.
    """
    J = np.asarray(J, dtype=float)
    W = np.asarray(W, dtype=float)
    b = 0.9 * np.asarray(l0, dtype=float)
    c = np.where(np.asarray(vm) >= 0.0, 0.25 / b, 2.25 / b)
    a = np.maximum(np.asarray(abar, dtype=float), 0.0)
    joint = (W * (np.asarray(p) * (a * c + c0))) @ W.T  # W P (A C + C0) W^T
    Jp = np.linalg.pinv(J)  # J^+ (3x2); (J^T)^+ = (J^+)^T
    D = Jp.T @ joint @ Jp
    return 0.5 * (D + D.T)


def ellipse_axes(D) -> tuple[float, float, float]:
    """Semi-axes (major, minor) in N s/m and the major axis angle from +x (rad, in (-pi/2, pi/2]).

    The ellipse of Eq. (42) is {D u : |u| <= 1}: for symmetric D its semi-axes are the
    eigenvalues of D, along the eigenvectors.
    """
    w, v = np.linalg.eigh(np.asarray(D, dtype=float))
    major = v[:, 1]
    angle = float(np.arctan2(major[1], major[0]))
    if angle <= -np.pi / 2:
        angle += np.pi
    elif angle > np.pi / 2:
        angle -= np.pi
    return float(w[1]), float(w[0]), angle


def along_run(result, fmu, *, stride: int = 1) -> dict[str, np.ndarray]:
    """The damping ellipsoid at every ``stride``-th sample of a run.

    ``result`` is a :class:`reacharm.engines.RunResult`; ``fmu`` the arm FMU's path or a
    :class:`~reacharm.modelexchange.ModelExchange` already set to the run's parameters.
    Returns arrays ``time``, ``x`` (N,2), ``speed`` |v|, ``D`` (N,2,2), ``major``, ``minor`` (N s/m),
    ``angle_rad`` (major axis from +x) and ``angle_to_shoulder_deg``: the angle between the
    major axis and the line from the end point to the shoulder (the origin), 0..90 deg.
    """
    own = not isinstance(fmu, ModelExchange)
    me = ModelExchange(fmu, parameters=result.parameters) if own else fmu
    try:
        names = _X + _V + _J + _W + _P + _VM
        prm = me.outputs(me.initial_state(), np.zeros(N_MUSCLES), _L0 + ("c0",))
        l0 = np.array([prm[n] for n in _L0])
        c0 = prm["c0"]
        idx = np.arange(0, len(result.time), stride)
        n = len(idx)
        out = {"time": result.time[idx], "x": np.empty((n, 2)), "speed": np.empty(n), "D": np.empty((n, 2, 2)),
               "major": np.empty(n), "minor": np.empty(n), "angle_rad": np.empty(n),
               "angle_to_shoulder_deg": np.empty(n)}
        for k, i in enumerate(idx):
            state = np.concatenate([result.theta[i], result.omega[i]])
            y = me.outputs(state, result.abar[i], names)
            x = np.array([y[m] for m in _X])
            J = np.array([y[m] for m in _J]).reshape(2, 3)
            W = np.array([y[m] for m in _W]).reshape(3, N_MUSCLES)
            p = np.array([y[m] for m in _P])
            vm = np.array([y[m] for m in _VM])
            D = damping_matrix(J, W, p, result.abar[i], vm, l0, c0)
            major, minor, angle = ellipse_axes(D)
            to_shoulder = np.arctan2(-x[1], -x[0])
            rel = (angle - to_shoulder) % np.pi
            out["x"][k], out["D"][k] = x, D
            out["speed"][k] = np.hypot(y["v[1]"], y["v[2]"])
            out["major"][k], out["minor"][k], out["angle_rad"][k] = major, minor, angle
            out["angle_to_shoulder_deg"][k] = np.degrees(min(rel, np.pi - rel))
        return out
    finally:
        if own:
            me.close()


def summary(ell: dict[str, np.ndarray]) -> dict:
    """Axis lengths (N s/m) and angle to the shoulder at the start, at peak speed and at the end."""
    i_peak = int(np.argmax(ell["speed"]))
    picks = {"start": 0, "at_peak_speed": i_peak, "end": len(ell["time"]) - 1}
    out = {"peak_speed_time_s": float(ell["time"][i_peak])}
    for key in ("major", "minor", "angle_to_shoulder_deg"):
        name = key if key.endswith("_deg") else f"{key}_Ns_per_m"
        out[name] = {k: float(ell[key][i]) for k, i in picks.items()}
    return out
