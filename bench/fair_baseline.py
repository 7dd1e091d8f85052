"""The fair baseline: the closed reaching loop as a user would write it in numpy and scipy.

The whole loop is one explicit ODE: the arm of the paper (Eq. 1-3, 5, 6, 12, 13, 15), its
nine muscles and the controller of Eq. (14)/(43) evaluated inside the right-hand side,
integrated by a single ``scipy.integrate.solve_ivp`` call and sampled every ``dt`` from its
dense output. It is written for speed the way a careful user would: constants computed
once, scalar trigonometry with ``math``, the inertia matrix and the velocity terms in
closed form, one 3 x 3 solve for the controller and one for the accelerations, no
Python-level loops. It is an independent implementation (it shares nothing with the Modelica
model or the FMUs, only the paper's numbers); tests/test_fair_baseline.py checks it against
tests/reference_arm.py and against the closed-loop FMU.

    python bench/fair_baseline.py            # the three scipy methods on one reach
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["Arm", "simulate", "signals", "METHODS", "fastest_method"]

METHODS = ("DOP853", "RK45", "LSODA")


@dataclass
class Arm:
    """The paper's arm (Tables 1, 2; defaults as in docs/model.md) with its constants precomputed."""

    L: tuple = (0.31, 0.27, 0.15)
    m: tuple = (1.93, 1.32, 0.35)
    Ic: tuple = (0.0141, 0.0120, 0.0010)
    lg: tuple = (0.165, 0.135, 0.075)
    rs: tuple = ((0.055, 0.080), (0.055, 0.080), (0.030, 0.120), (0.030, 0.120), (0.035, 0.220), (0.050, 0.250))
    w5: tuple = (0.040, 0.045)
    w6: tuple = (0.040, 0.045)
    w9: tuple = (0.040, 0.030)
    l0: tuple | None = None  # default: each muscle's length at theta0 (docs/model.md)
    c0: float = 0.2
    theta0: tuple = (math.radians(51.357), math.radians(56.431), math.radians(30.0))
    derived: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        L1, L2, _ = self.L
        m1, m2, m3 = self.m
        lg1, lg2, lg3 = self.lg
        d = self.derived
        d["a"] = m2 * L1 * lg2 + m3 * L1 * L2
        d["b"] = m3 * L1 * lg3
        d["d"] = m3 * L2 * lg3
        d["h3"] = self.Ic[2] + m3 * lg3 ** 2
        d["h2"] = self.Ic[1] + m2 * lg2 ** 2 + m3 * L2 ** 2 + d["h3"]
        d["h1"] = self.Ic[0] + m1 * lg1 ** 2 + (m2 + m3) * L1 ** 2 + d["h2"]
        if self.l0 is None:
            theta = np.asarray(self.theta0)[None]
            self.l0 = tuple(_lengths(self, theta)[0])
        b = 0.9 * np.asarray(self.l0)
        d["bm"] = b
        d["c_short"], d["c_long"] = 0.25 / b, 2.25 / b


def _lengths(arm: Arm, theta) -> np.ndarray:
    """Muscle lengths of Eq. (1) at each row of ``theta`` (N, 3)."""
    (r1, s1), (r2, s2), (r3, s3), (r4, s4), (r7, s7), (r8, s8) = arm.rs
    (w51, w52), (w61, w62), (w91, w92) = arm.w5, arm.w6, arm.w9
    L1, L2 = arm.L[0], arm.L[1]
    t1, t2, t3 = np.asarray(theta, dtype=float).T
    c1, c2, c3, c12, c23 = np.cos(t1), np.cos(t2), np.cos(t3), np.cos(t1 + t2), np.cos(t2 + t3)
    return np.sqrt(np.stack([
        r1 * r1 + s1 * s1 + 2 * r1 * s1 * c1, r2 * r2 + s2 * s2 - 2 * r2 * s2 * c1,
        r3 * r3 + s3 * s3 + 2 * r3 * s3 * c2, r4 * r4 + s4 * s4 - 2 * r4 * s4 * c2,
        w51 ** 2 + w52 ** 2 + L1 ** 2 + 2 * w51 * L1 * c1 + 2 * w52 * L1 * c2 + 2 * w51 * w52 * c12,
        w61 ** 2 + w62 ** 2 + L1 ** 2 - 2 * w61 * L1 * c1 - 2 * w62 * L1 * c2 + 2 * w61 * w62 * c12,
        r7 * r7 + s7 * s7 + 2 * r7 * s7 * c3, r8 * r8 + s8 * s8 - 2 * r8 * s8 * c3,
        w91 ** 2 + w92 ** 2 + L2 ** 2 + 2 * w91 * L2 * c2 + 2 * w92 * L2 * c3 + 2 * w91 * w92 * c23], axis=1))


def signals(theta, omega, xd, k=10.0, ke=25.0, zeta=0.0, arm: Arm | None = None) -> dict:
    """What the engines log at every sample, from the sampled states, in one vectorised pass:
    ``x``, ``v`` (N, 2), ``abar`` (N, 9) saturated, ``F`` (N, 9) and ``E`` (N,) of Eq. (19)."""
    arm = arm or Arm()
    L = np.asarray(arm.L)
    (r1, s1), (r2, s2), (r3, s3), (r4, s4), (r7, s7), (r8, s8) = arm.rs
    (w51, w52), (w61, w62), (w91, w92) = arm.w5, arm.w6, arm.w9
    D = arm.derived
    t1, t2, t3 = theta.T
    phi = np.cumsum(theta, axis=1)
    x = np.stack([np.cos(phi) @ L, np.sin(phi) @ L], axis=1)
    dxp, dyp = -L * np.sin(phi), L * np.cos(phi)  # d(x, y)/d phi_k
    J = np.stack([np.cumsum(dxp[:, ::-1], axis=1)[:, ::-1], np.cumsum(dyp[:, ::-1], axis=1)[:, ::-1]], axis=1)
    c2, c3, c23 = np.cos(t2), np.cos(t3), np.cos(t2 + t3)
    n1, n2, n3, n12, n23 = np.sin(t1), np.sin(t2), np.sin(t3), np.sin(t1 + t2), np.sin(t2 + t3)
    L1, L2 = L[0], L[1]
    l = _lengths(arm, theta)
    W = np.zeros((len(theta), 3, 9))
    W[:, 0, 0], W[:, 0, 1] = r1 * s1 * n1 / l[:, 0], -r2 * s2 * n1 / l[:, 1]
    W[:, 1, 2], W[:, 1, 3] = r3 * s3 * n2 / l[:, 2], -r4 * s4 * n2 / l[:, 3]
    W[:, 0, 4], W[:, 1, 4] = (w51 * L1 * n1 + w51 * w52 * n12) / l[:, 4], (w52 * L1 * n2 + w51 * w52 * n12) / l[:, 4]
    W[:, 0, 5], W[:, 1, 5] = (-w61 * L1 * n1 + w61 * w62 * n12) / l[:, 5], (-w62 * L1 * n2 + w61 * w62 * n12) / l[:, 5]
    W[:, 2, 6], W[:, 2, 7] = r7 * s7 * n3 / l[:, 6], -r8 * s8 * n3 / l[:, 7]
    W[:, 1, 8], W[:, 2, 8] = (w91 * L2 * n2 + w91 * w92 * n23) / l[:, 8], (w92 * L2 * n3 + w91 * w92 * n23) / l[:, 8]
    v = np.einsum("nij,nj->ni", J, omega)
    vm = np.einsum("nij,ni->nj", W, omega)
    p = D["bm"] / (D["bm"] + np.abs(vm))
    Wb = W * p[:, None, :]
    kev = np.broadcast_to(np.asarray(ke, dtype=float), (9,))
    f = k * (x - np.asarray(xd)) + zeta * math.sqrt(k) * v
    y = np.linalg.solve(np.einsum("nik,njk->nij", Wb, Wb),
                        (np.einsum("nij,ni->nj", J, f) + Wb @ kev)[..., None])[..., 0]
    a = np.maximum(kev - np.einsum("ni,nij->nj", y, Wb), 0.0)
    c = np.where(vm >= 0.0, D["c_short"], D["c_long"])
    F = p * (a - (a * c + arm.c0) * vm)
    A, B, Dd = D["a"], D["b"], D["d"]
    H = np.empty((len(theta), 3, 3))
    H[:, 0, 0] = D["h1"] + 2 * A * c2 + 2 * B * c23 + 2 * Dd * c3
    H[:, 0, 1] = H[:, 1, 0] = D["h2"] + A * c2 + B * c23 + 2 * Dd * c3
    H[:, 0, 2] = H[:, 2, 0] = D["h3"] + B * c23 + Dd * c3
    H[:, 1, 1] = D["h2"] + 2 * Dd * c3
    H[:, 1, 2] = H[:, 2, 1] = D["h3"] + Dd * c3
    H[:, 2, 2] = D["h3"]
    dx = x - np.asarray(xd)
    E = 0.5 * np.einsum("ni,nij,nj->n", omega, H, omega) + 0.5 * k * np.einsum("ni,ni->n", dx, dx)
    return {"x": x, "v": v, "abar": a, "F": F, "E": E}


def simulate(xd, k=10.0, ke=25.0, zeta=0.0, *, t_end=5.0, dt=1e-3, method="LSODA", rtol=1e-6, atol=1e-9,
             arm: Arm | None = None, with_signals: bool = True) -> dict:
    """One reach from rest at ``arm.theta0`` to ``xd``; arrays sampled every ``dt``.

    Returns ``time``, ``theta`` (N, 3), ``omega`` (N, 3), ``x`` (N, 2), with ``with_signals``
    also what the engines log (:func:`signals`), the solver's statistics (``nfev``) and
    ``wall_s``: the time of the ``solve_ivp`` call and of the signals.
    """
    arm = arm or Arm()
    L1, L2, L3 = arm.L
    (r1, s1), (r2, s2), (r3, s3), (r4, s4), (r7, s7), (r8, s8) = arm.rs
    w51, w52 = arm.w5
    w61, w62 = arm.w6
    w91, w92 = arm.w9
    D = arm.derived
    A, B, Dd, h1, h2, h3 = D["a"], D["b"], D["d"], D["h1"], D["h2"], D["h3"]
    bm, c_short, c_long, c0 = D["bm"], D["c_short"], D["c_long"], arm.c0
    xd1, xd2 = float(xd[0]), float(xd[1])
    kev = np.broadcast_to(np.asarray(ke, dtype=float), (9,)).copy()
    damp = zeta * math.sqrt(k)
    q = np.array([r1 * r1 + s1 * s1, r2 * r2 + s2 * s2, r3 * r3 + s3 * s3, r4 * r4 + s4 * s4,
                  w51 * w51 + w52 * w52 + L1 * L1, w61 * w61 + w62 * w62 + L1 * L1,
                  r7 * r7 + s7 * s7, r8 * r8 + s8 * s8, w91 * w91 + w92 * w92 + L2 * L2])
    W = np.zeros((3, 9))
    H = np.empty((3, 3))
    J = np.empty((2, 3))
    lsq = np.empty(9)

    def rhs(_t, s):
        t1, t2, t3, w1, w2, w3 = s
        c1, c2, c3 = math.cos(t1), math.cos(t2), math.cos(t3)
        n1, n2, n3 = math.sin(t1), math.sin(t2), math.sin(t3)
        c12, n12 = math.cos(t1 + t2), math.sin(t1 + t2)
        c23, n23 = math.cos(t2 + t3), math.sin(t2 + t3)
        c123, n123 = math.cos(t1 + t2 + t3), math.sin(t1 + t2 + t3)
        # end point and task Jacobian (Eq. 5, 6)
        x1 = L1 * c1 + L2 * c12 + L3 * c123
        x2 = L1 * n1 + L2 * n12 + L3 * n123
        J[0, 2], J[1, 2] = -L3 * n123, L3 * c123
        J[0, 1], J[1, 1] = J[0, 2] - L2 * n12, J[1, 2] + L2 * c12
        J[0, 0], J[1, 0] = J[0, 1] - L1 * n1, J[1, 1] + L1 * c1
        # muscle lengths (Eq. 1) and moment arms W = -(dl/dtheta)' (Eq. 2, 3)
        lsq[:] = q
        lsq[0] += 2 * r1 * s1 * c1
        lsq[1] -= 2 * r2 * s2 * c1
        lsq[2] += 2 * r3 * s3 * c2
        lsq[3] -= 2 * r4 * s4 * c2
        lsq[4] += 2 * w51 * L1 * c1 + 2 * w52 * L1 * c2 + 2 * w51 * w52 * c12
        lsq[5] += -2 * w61 * L1 * c1 - 2 * w62 * L1 * c2 + 2 * w61 * w62 * c12
        lsq[6] += 2 * r7 * s7 * c3
        lsq[7] -= 2 * r8 * s8 * c3
        lsq[8] += 2 * w91 * L2 * c2 + 2 * w92 * L2 * c3 + 2 * w91 * w92 * c23
        inv = 1.0 / np.sqrt(lsq)
        W[0, 0] = r1 * s1 * n1 * inv[0]
        W[0, 1] = -r2 * s2 * n1 * inv[1]
        W[1, 2] = r3 * s3 * n2 * inv[2]
        W[1, 3] = -r4 * s4 * n2 * inv[3]
        W[0, 4] = (w51 * L1 * n1 + w51 * w52 * n12) * inv[4]
        W[1, 4] = (w52 * L1 * n2 + w51 * w52 * n12) * inv[4]
        W[0, 5] = (-w61 * L1 * n1 + w61 * w62 * n12) * inv[5]
        W[1, 5] = (-w62 * L1 * n2 + w61 * w62 * n12) * inv[5]
        W[2, 6] = r7 * s7 * n3 * inv[6]
        W[2, 7] = -r8 * s8 * n3 * inv[7]
        W[1, 8] = (w91 * L2 * n2 + w91 * w92 * n23) * inv[8]
        W[2, 8] = (w92 * L2 * n3 + w91 * w92 * n23) * inv[8]
        omega = s[3:]
        vm = omega @ W  # shortening velocities W' omega
        p = bm / (bm + np.abs(vm))
        # controller, Eq. (14)/(43): abar = ke - Wbar' y with (Wbar Wbar') y = J' f + Wbar ke
        Wb = W * p
        v1 = J[0] @ omega
        v2 = J[1] @ omega
        f1, f2 = k * (x1 - xd1) + damp * v1, k * (x2 - xd2) + damp * v2
        y = np.linalg.solve(Wb @ Wb.T, J[0] * f1 + J[1] * f2 + Wb @ kev)
        a = np.maximum(kev - y @ Wb, 0.0)
        # muscles (Eq. 12, 13) and joint torques
        c = np.where(vm >= 0.0, c_short, c_long)
        tau = W @ (p * (a - (a * c + c0) * vm))
        # arm (Eq. 15): H der(omega) = tau - (Hdot/2 + S) omega, in closed form
        H[0, 0] = h1 + 2 * A * c2 + 2 * B * c23 + 2 * Dd * c3
        H[0, 1] = H[1, 0] = h2 + A * c2 + B * c23 + 2 * Dd * c3
        H[0, 2] = H[2, 0] = h3 + B * c23 + Dd * c3
        H[1, 1] = h2 + 2 * Dd * c3
        H[1, 2] = H[2, 1] = h3 + Dd * c3
        H[2, 2] = h3
        # velocity terms (Hdot/2 + S) omega = (dH/dth2 w2 + dH/dth3 w3) w - 1/2 (0, w'dH2 w, w'dH3 w)
        g, e, f = A * n2, B * n23, Dd * n3
        dH2 = np.array(((-2 * g - 2 * e, -g - e, -e), (-g - e, 0.0, 0.0), (-e, 0.0, 0.0)))
        dH3 = np.array(((-2 * e - 2 * f, -e - 2 * f, -e - f), (-e - 2 * f, -2 * f, -f), (-e - f, -f, 0.0)))
        h = (dH2 * w2 + dH3 * w3) @ omega
        h[1] -= 0.5 * omega @ dH2 @ omega
        h[2] -= 0.5 * omega @ dH3 @ omega
        acc = np.linalg.solve(H, tau - h)
        return (w1, w2, w3, acc[0], acc[1], acc[2])

    n = int(round(t_end / dt))
    t_eval = np.arange(n + 1) * dt
    y0 = np.concatenate([arm.theta0, np.zeros(3)])
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), y0, method=method, t_eval=t_eval, rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(f"solve_ivp ({method}) failed: {sol.message}")
    theta, omega = sol.y[:3].T, sol.y[3:].T
    out = {"time": sol.t, "theta": theta, "omega": omega, "nfev": sol.nfev, "method": method}
    if with_signals:
        out.update(signals(theta, omega, xd, k, ke, zeta, arm))
    else:
        phi = np.cumsum(theta, axis=1)
        out["x"] = np.column_stack([np.cos(phi) @ np.asarray(arm.L), np.sin(phi) @ np.asarray(arm.L)])
    out["wall_s"] = time.perf_counter() - t0
    return out


def fastest_method(xd=(-0.40, 0.20), **kw) -> tuple[str, dict[str, float]]:
    """The fastest of :data:`METHODS` on one reach (median of three), and each one's time."""
    times = {}
    for method in METHODS:
        times[method] = float(np.median([simulate(xd, method=method, **kw)["wall_s"] for _ in range(3)]))
    return min(times, key=times.get), times


if __name__ == "__main__":
    best, times = fastest_method()
    for method, t in times.items():
        print(f"{method:7s} {t:.3f} s per 5 s middle-range reach (ke = 25, rtol 1e-6)")
    print(f"fastest: {best}")
    sys.exit(0)
