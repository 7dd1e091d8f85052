"""Independent pure-numpy reference model of the musculo-skeletal redundant arm.

Written directly from the paper "On control of reaching movements for musculo-skeletal
redundant arm model" (equation numbers below are the paper's) and the project notes
(``docs/model.md``), not from any generated code.  The tests use it to check the FMU,
the benchmarks use it for a plain-scipy closed-loop baseline.

System: planar 3-link arm (shoulder, elbow, wrist) in the horizontal plane, no gravity,
no friction.  ``theta1`` is the upper-arm angle from +x, ``theta2`` and ``theta3`` are the
relative elbow and wrist angles.  Nine straight-line muscles (Eq. 1, Table 2) with the
contractile-element force law of Eq. (12)-(13).

Sign conventions: ``W = -(dl/dtheta)^T`` (3x9), so that the muscle velocity in the force law
is the *shortening* velocity ``vm = W^T omega = -dl/dt`` (Eq. 2 with shortening positive)
and ``tau = W F`` (Eq. 3) is virtual work: ``tau . omega = F . vm``.

Only numpy is used here.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DEFAULTS",
    "params",
    "end_point",
    "jacobian",
    "muscle_lengths",
    "moment_arms",
    "inertia_matrix",
    "coriolis",
    "muscle_force",
    "rhs",
    "kinetic_energy",
    "joint_positions",
    "attachment_points",
    "damping_coefficients",
    "damping_matrix",
    "outputs",
]

DEFAULTS: dict = {
    # Table 1
    "L": np.array([0.31, 0.27, 0.15]),
    "m": np.array([1.93, 1.32, 0.35]),
    "Ic": np.array([0.0141, 0.0120, 0.0010]),
    "lg": np.array([0.165, 0.135, 0.075]),
    # Table 2 (row l8 read as r8, s8: see docs/model.md)
    "r1": 0.055, "s1": 0.080,
    "r2": 0.055, "s2": 0.080,
    "r3": 0.030, "s3": 0.120,
    "r4": 0.030, "s4": 0.120,
    "w51": 0.040, "w52": 0.045,
    "w61": 0.040, "w62": 0.045,
    "r7": 0.035, "s7": 0.220,
    "r8": 0.050, "s8": 0.250,
    "w91": 0.040, "w92": 0.030,
    # rest lengths = muscle lengths at the default initial posture (set below, from Eq. 1)
    "l0": np.array([0.12215, 0.06269, 0.13886, 0.10639, 0.35992,
                    0.26021, 0.25092, 0.20821, 0.31863]),
    # intrinsic muscle viscosity (Section 2.3)
    "c0": 0.2,
    # default initial posture, end point (0.0, 0.60) (Table 3)
    "theta0": np.radians([51.357, 56.431, 30.000]),
}


def params(**overrides) -> dict:
    """Return a (deep enough) copy of :data:`DEFAULTS` with ``overrides`` applied."""
    prm = {k: (np.array(v, dtype=float) if isinstance(v, np.ndarray) else v)
           for k, v in DEFAULTS.items()}
    for key, val in overrides.items():
        if key not in DEFAULTS:
            raise KeyError(f"unknown parameter {key!r}")
        prm[key] = np.array(val, dtype=float) if np.ndim(val) else float(val)
    return prm


def _prm(prm):
    return DEFAULTS if prm is None else prm


def _abs_angles(theta):
    """Absolute link angles phi1 = th1, phi2 = th1 + th2, phi3 = phi2 + th3."""
    return np.cumsum(np.asarray(theta, dtype=float))


# --------------------------------------------------------------------------- kinematics
def end_point(theta, prm=None) -> np.ndarray:
    """End-point position x = (x, y), Eq. (5)."""
    prm = _prm(prm)
    phi = _abs_angles(theta)
    L = prm["L"]
    return np.array([np.sum(L * np.cos(phi)), np.sum(L * np.sin(phi))])


def jacobian(theta, prm=None) -> np.ndarray:
    """Task Jacobian J = dx/dtheta (2x3) of Eq. (6), analytic.

    Column j is the sum over the segments k >= j of L_k (-sin phi_k, cos phi_k).
    """
    prm = _prm(prm)
    phi = _abs_angles(theta)
    L = prm["L"]
    dx = -L * np.sin(phi)  # d x / d phi_k
    dy = L * np.cos(phi)
    # theta_j moves every phi_k with k >= j: reverse cumulative sums
    Jx = np.cumsum(dx[::-1])[::-1]
    Jy = np.cumsum(dy[::-1])[::-1]
    return np.vstack([Jx, Jy])


# --------------------------------------------------------------------------- muscles
def muscle_lengths(theta, prm=None) -> np.ndarray:
    """Muscle lengths l(theta) (9,), Eq. (1) with l8 = sqrt(r8^2 + s8^2 - 2 r8 s8 cos th3)."""
    p = _prm(prm)
    t1, t2, t3 = np.asarray(theta, dtype=float)
    L1, L2 = p["L"][0], p["L"][1]
    c1, c2, c3 = np.cos(t1), np.cos(t2), np.cos(t3)
    c12, c23 = np.cos(t1 + t2), np.cos(t2 + t3)
    sq = [
        p["r1"] ** 2 + p["s1"] ** 2 + 2 * p["r1"] * p["s1"] * c1,
        p["r2"] ** 2 + p["s2"] ** 2 - 2 * p["r2"] * p["s2"] * c1,
        p["r3"] ** 2 + p["s3"] ** 2 + 2 * p["r3"] * p["s3"] * c2,
        p["r4"] ** 2 + p["s4"] ** 2 - 2 * p["r4"] * p["s4"] * c2,
        (p["w51"] ** 2 + p["w52"] ** 2 + L1 ** 2 + 2 * p["w51"] * L1 * c1
         + 2 * p["w52"] * L1 * c2 + 2 * p["w51"] * p["w52"] * c12),
        (p["w61"] ** 2 + p["w62"] ** 2 + L1 ** 2 - 2 * p["w61"] * L1 * c1
         - 2 * p["w62"] * L1 * c2 + 2 * p["w61"] * p["w62"] * c12),
        p["r7"] ** 2 + p["s7"] ** 2 + 2 * p["r7"] * p["s7"] * c3,
        p["r8"] ** 2 + p["s8"] ** 2 - 2 * p["r8"] * p["s8"] * c3,
        (p["w91"] ** 2 + p["w92"] ** 2 + L2 ** 2 + 2 * p["w91"] * L2 * c2
         + 2 * p["w92"] * L2 * c3 + 2 * p["w91"] * p["w92"] * c23),
    ]
    return np.sqrt(np.array(sq))


DEFAULTS["l0"] = muscle_lengths(DEFAULTS["theta0"], DEFAULTS)  # exact, as the model computes it


def moment_arms(theta, prm=None) -> np.ndarray:
    """Moment-arm matrix W = -(dl/dtheta)^T (3x9), Eq. (2)-(3).

    The derivative of Eq. (1) is written out by hand: for l = sqrt(q(theta)),
    dl/dtheta_j = (dq/dtheta_j) / (2 l).
    """
    p = _prm(prm)
    t1, t2, t3 = np.asarray(theta, dtype=float)
    L1, L2 = p["L"][0], p["L"][1]
    s1, s2, s3 = np.sin(t1), np.sin(t2), np.sin(t3)
    s12, s23 = np.sin(t1 + t2), np.sin(t2 + t3)
    l = muscle_lengths(theta, p)
    dl = np.zeros((9, 3))  # dl_i / dtheta_j
    dl[0, 0] = -p["r1"] * p["s1"] * s1 / l[0]
    dl[1, 0] = p["r2"] * p["s2"] * s1 / l[1]
    dl[2, 1] = -p["r3"] * p["s3"] * s2 / l[2]
    dl[3, 1] = p["r4"] * p["s4"] * s2 / l[3]
    dl[4, 0] = -(p["w51"] * L1 * s1 + p["w51"] * p["w52"] * s12) / l[4]
    dl[4, 1] = -(p["w52"] * L1 * s2 + p["w51"] * p["w52"] * s12) / l[4]
    dl[5, 0] = (p["w61"] * L1 * s1 - p["w61"] * p["w62"] * s12) / l[5]
    dl[5, 1] = (p["w62"] * L1 * s2 - p["w61"] * p["w62"] * s12) / l[5]
    dl[6, 2] = -p["r7"] * p["s7"] * s3 / l[6]
    dl[7, 2] = p["r8"] * p["s8"] * s3 / l[7]
    dl[8, 1] = -(p["w91"] * L2 * s2 + p["w91"] * p["w92"] * s23) / l[8]
    dl[8, 2] = -(p["w92"] * L2 * s3 + p["w91"] * p["w92"] * s23) / l[8]
    return -dl.T


def muscle_force(abar, vm, prm=None):
    """Contractile-element force law, Eq. (12)-(13).

    ``abar`` (9,) is the control input in newtons, saturated first to max(0, abar)
    (Fig. 3); ``vm`` (9,) is the shortening velocity (positive = shortening).
    With b = 0.9 l0: p = b / (b + |vm|), c = 0.25/b if vm >= 0 else 2.25/b, and
    F = p (abar - (abar c + c0) vm).  Returns ``(F, p)``.
    """
    prm = _prm(prm)
    a, vm, p, c = _force_velocity(abar, vm, prm)
    F = p * (a - (a * c + prm["c0"]) * vm)
    return F, p


def _force_velocity(abar, vm, prm):
    """(a, vm, p, c) of Eq. (12)-(13): the clamped input, p = b/(b + |vm|) and the branch of c."""
    a = np.maximum(np.asarray(abar, dtype=float), 0.0)
    vm = np.asarray(vm, dtype=float)
    b = 0.9 * np.asarray(prm["l0"], dtype=float)
    p = b / (b + np.abs(vm))
    c = np.where(vm >= 0.0, 0.25 / b, 2.25 / b)
    return a, vm, p, c


# --------------------------------------------------------------------------- dynamics
_TRIL = np.tril(np.ones((3, 3)))  # phi = T theta


def _segments(prm):
    """Row i: lengths of the segments from the shoulder to the mass centre of link i."""
    L, lg = np.asarray(prm["L"], dtype=float), np.asarray(prm["lg"], dtype=float)
    return np.array([[lg[0], 0.0, 0.0],
                     [L[0], lg[1], 0.0],
                     [L[0], L[1], lg[2]]])


def _link_jacobians(theta, prm):
    """Mass-centre linear Jacobians Jv_i (2x3) and angular Jacobians Jw_i (1x3).

    The mass centre of link i is c_i = sum_k seg_ik (cos phi_k, sin phi_k), so
    d c_i / d phi_k = seg_ik (-sin phi_k, cos phi_k); with phi = T theta (T lower triangular
    ones) d c_i / d theta = (d c_i / d phi) T.  The absolute angle of link i is phi_i, so
    Jw_i = row i of T.
    """
    phi = _abs_angles(theta)
    seg = _segments(prm)
    Jv = [np.vstack([-seg[i] * np.sin(phi), seg[i] * np.cos(phi)]) @ _TRIL for i in range(3)]
    Jw = [_TRIL[i:i + 1] for i in range(3)]
    return Jv, Jw


def _inertia(Jv, Jw, prm):
    H = np.zeros((3, 3))
    for i in range(3):
        H += prm["m"][i] * Jv[i].T @ Jv[i] + prm["Ic"][i] * Jw[i].T @ Jw[i]
    return H


def _coriolis(theta, omega, Jv, prm):
    phi = _abs_angles(theta)
    phid2 = _abs_angles(omega) ** 2
    seg = _segments(prm)
    out = np.zeros(3)
    for i in range(3):
        a = -np.array([np.sum(seg[i] * phid2 * np.cos(phi)),
                       np.sum(seg[i] * phid2 * np.sin(phi))])
        out += prm["m"][i] * Jv[i].T @ a
    return out


def inertia_matrix(theta, prm=None) -> np.ndarray:
    """Inertia matrix H(theta) (3x3) of Eq. (15).

    Built from the link Jacobians: H = sum_i m_i Jv_i^T Jv_i + Ic_i Jw_i^T Jw_i, where Jv_i
    is the Jacobian of the mass centre of link i and Jw_i that of its absolute angle.
    """
    prm = _prm(prm)
    Jv, Jw = _link_jacobians(theta, prm)
    return _inertia(Jv, Jw, prm)


def coriolis(theta, omega, prm=None) -> np.ndarray:
    """Velocity term (Hdot/2 + S(theta, omega)) omega of Eq. (15).

    Computed as sum_i m_i Jv_i^T a_i with a_i the mass-centre acceleration of link i at zero
    joint acceleration, a_i = -sum_k l_k phidot_k^2 (cos phi_k, sin phi_k) over the segments
    up to the mass centre (l_k = L_k for k < i, lg_i for k = i).  The angular Jacobians of a
    planar chain are constant, so the rotational part contributes nothing.
    """
    prm = _prm(prm)
    Jv, _ = _link_jacobians(theta, prm)
    return _coriolis(theta, np.asarray(omega, dtype=float), Jv, prm)


def kinetic_energy(theta, omega, prm=None) -> float:
    """Kinetic energy 1/2 omega^T H omega (first term of Eq. 19)."""
    omega = np.asarray(omega, dtype=float)
    return 0.5 * float(omega @ inertia_matrix(theta, prm) @ omega)


def rhs(state, abar, prm=None) -> np.ndarray:
    """Open-loop state derivative for state = (theta, omega) (6,) and input abar (9,).

    Solves Eq. (15), H theta_ddot = tau - (Hdot/2 + S) omega, with tau = W F (Eq. 3),
    F from Eq. (12)-(13) at the shortening velocity vm = W^T omega (Eq. 2).
    """
    prm = _prm(prm)
    state = np.asarray(state, dtype=float)
    theta, omega = state[:3], state[3:]
    W = moment_arms(theta, prm)
    F, _ = muscle_force(abar, W.T @ omega, prm)
    Jv, Jw = _link_jacobians(theta, prm)  # shared by H and the velocity term
    H = _inertia(Jv, Jw, prm)
    acc = np.linalg.solve(H, W @ F - _coriolis(theta, omega, Jv, prm))
    return np.concatenate([omega, acc])


def joint_positions(theta, prm=None) -> np.ndarray:
    """Shoulder (the origin), elbow, wrist and end point (4, 2), by forward kinematics."""
    prm = _prm(prm)
    phi = _abs_angles(theta)
    steps = np.asarray(prm["L"], dtype=float)[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def attachment_points(theta, prm=None) -> tuple[np.ndarray, np.ndarray]:
    """Origin and insertion (9, 2) each of the straight-line muscles.

    Placed so that |insertion - origin| is the length of Eq. (1), with the drawing's
    convention (MODEL_NOTES, python/reacharm/plots.py): the trunk is the -x axis through
    the shoulder; a shoulder muscle has r on the trunk line (l1 at -x, l2 at +x) and s on the
    upper arm; an elbow or wrist muscle has s on the proximal link and r on the distal one,
    behind the joint (on the distal link's backward line) for l4 and l8; a bi-articular
    muscle has w_i1 on the line of the link before its first joint and w_i2 on the link
    after its second, both across the joints for l6.
    """
    p = _prm(prm)
    S, E, Wr, _ = joint_positions(theta, p)
    phi = _abs_angles(theta)
    up, fore, hand = (np.array([np.cos(a), np.sin(a)]) for a in phi)
    ex = np.array([1.0, 0.0])
    pairs = [
        (S - p["r1"] * ex, S + p["s1"] * up),
        (S + p["r2"] * ex, S + p["s2"] * up),
        (E - p["s3"] * up, E + p["r3"] * fore),
        (E - p["s4"] * up, E - p["r4"] * fore),
        (S - p["w51"] * ex, E + p["w52"] * fore),
        (S + p["w61"] * ex, E - p["w62"] * fore),
        (Wr - p["s7"] * fore, Wr + p["r7"] * hand),
        (Wr - p["s8"] * fore, Wr - p["r8"] * hand),
        (E - p["w91"] * up, Wr + p["w92"] * hand),
    ]
    return np.array([o for o, _ in pairs]), np.array([i for _, i in pairs])


def damping_coefficients(abar, vm, prm=None) -> np.ndarray:
    """p_i (a_i c_i + c0) (9,): the coefficient of vm in F = p a - p (a c + c0) vm, Eq. (12)-(13).

    a = max(0, abar), c = 0.25/b when vm >= 0 (shortening) else 2.25/b, b = 0.9 l0.
    """
    prm = _prm(prm)
    a, _, p, c = _force_velocity(abar, vm, prm)
    return p * (a * c + prm["c0"])


def damping_matrix(theta, omega, abar, prm=None) -> np.ndarray:
    """End-point damping matrix D (2x2) of Eq. (41), without its printed leading minus.

    D = (J^T)^+ W P (A C + C0) W^T J^+, with numpy's pseudo-inverses (Moore-Penrose by SVD).
    """
    prm = _prm(prm)
    J = jacobian(theta, prm)
    W = moment_arms(theta, prm)
    d = damping_coefficients(abar, W.T @ np.asarray(omega, dtype=float), prm)
    return np.linalg.pinv(J.T) @ (W * d) @ W.T @ np.linalg.pinv(J)


def outputs(theta, omega, abar, prm=None) -> dict:
    """All model outputs at one instant, named like the FMU outputs.

    x, v = J omega (Eq. 5-6), J, W, p, lm (Eq. 1), vm = W^T omega (shortening velocity),
    F (Eq. 12-13), tau = W F (Eq. 3), Ekin = 1/2 omega^T H omega.
    """
    prm = _prm(prm)
    theta = np.asarray(theta, dtype=float)
    omega = np.asarray(omega, dtype=float)
    J = jacobian(theta, prm)
    W = moment_arms(theta, prm)
    vm = W.T @ omega
    F, p = muscle_force(abar, vm, prm)
    return {
        "x": end_point(theta, prm),
        "v": J @ omega,
        "J": J,
        "W": W,
        "p": p,
        "lm": muscle_lengths(theta, prm),
        "vm": vm,
        "F": F,
        "tau": W @ F,
        "Ekin": kinetic_energy(theta, omega, prm),
    }
