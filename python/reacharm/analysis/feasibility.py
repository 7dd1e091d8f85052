"""The conditions of Section 3 evaluated along a run: Eq. (32)-(35) and the rate of Eq. (38).

The paper proves ``dV/dt <= -gamma V`` (Eq. 37) for numbers k, beta, gamma and an internal
force vector ke that satisfy, along the motion,

    (33)  I2 - beta^2 k J H J^T > 0
    (34)  (1 - beta k/4) Dm - gamma/2 (1 + beta k/2) H - beta k zeta0 I3 > 0
    (35)  beta k J J^T - gamma/2 I2 - beta J (gamma H + Dm) J^T > 0

with the joint damping ``Dm = W P (A C + C0) W^T`` of Eq. (16) and ``zeta0`` the bound of
Eq. (32), ``|h| <= zeta0 |theta_dot|^2``. The printed Eq. (24) for h has lost a dot; from
Eq. (21)-(23) it is

    h = -theta_dot^T J^T J H theta_dot - dx^T Jdot H theta_dot - dx^T J dT/dtheta

(``(-Hdot/2 + S) theta_dot = -dT/dtheta`` with ``T = 1/2 theta_dot^T H theta_dot``). The
printed ``J^T J`` of Eq. (33) and (35) is read as the 2 x 2 ``J J^T``: it multiplies ``I2``.

Everything comes from the FMU: J, H, W, ``damping`` = p (a c + c0) per muscle (so Dm), the
momentum ``p = H theta_dot`` and the joint torques ``tau``. When the run logged them
(:data:`RUN_OUTPUTS`) they are read from the run, and one directional derivative per sample
along the motion (Model Exchange) gives ``Jdot`` and ``dp/dt``, whence ``dT/dtheta = dp/dt -
tau`` (Lagrange's equation of the arm, Eq. 15: ``dp/dt = tau + dT/dtheta``); otherwise the
FMU evaluates everything at each state, ``dT/dtheta`` as the gradient of the output ``Ekin``.
Both are exact; they agree to round-off (tests/test_stability.py), the first with a third of
the FMU calls. Eq. (16) holds only while no input saturates (W P abar = -J^T k dx
needs abar >= 0), so the conditions are evaluated on the run's unsaturated tail: from the
first sample after which no input saturates again. The inequalities mix units (``1 - beta
k/4``; Eq. 26-27 use Young's inequality with weight 1), so they are evaluated as printed, in
SI units, as the paper does.

:func:`evaluate` scans beta and returns the largest gamma for which (33)-(35) hold at every
evaluated sample, with the beta that gives it; :func:`eq38_rate` measures the decay of V on
the same tail, which Eq. (38) says is at least gamma.
"""

from __future__ import annotations

import numpy as np

__all__ = ["OUTPUTS", "RUN_OUTPUTS", "h_term", "evaluate", "eq38_rate"]

OUTPUTS = ("J", "H", "W", "damping", "momentum", "x", "v")
"""What :func:`evaluate` reads from the FMU at each sample."""

RUN_OUTPUTS = OUTPUTS + ("tau",)
"""What a run logs for :func:`evaluate` to read everything from it."""

_BETAS = 60  # beta grid points, log-spaced below the bound of Eq. (33)


def _matrix(values: dict, name: str, shape) -> np.ndarray:
    rows, cols = shape if len(shape) == 2 else (shape[0], None)
    if cols is None:
        return np.array([values[f"{name}[{i}]"] for i in range(1, rows + 1)])
    return np.array([[values[f"{name}[{i},{j}]"] for j in range(1, cols + 1)] for i in range(1, rows + 1)])


def _names(name, shape) -> list[str]:
    if len(shape) == 1:
        return [f"{name}[{i}]" for i in range(1, shape[0] + 1)]
    return [f"{name}[{i},{j}]" for i in range(1, shape[0] + 1) for j in range(1, shape[1] + 1)]


_SHAPES = {"J": (2, 3), "H": (3, 3), "W": (3, 9), "damping": (9,), "momentum": (3,), "x": (2,), "v": (2,)}


def _point(me, state, abar) -> dict[str, np.ndarray]:
    """J, H, W, damping, momentum, x, v, dT/dtheta and Jdot at one state and input."""
    names = [n for key in OUTPUTS for n in _names(key, _SHAPES[key])]
    values = me.outputs(state, abar, names)
    out = {key: _matrix(values, key, _SHAPES[key]) for key in OUTPUTS}
    thetas = list(me.state_names[:3])
    out["dT_dtheta"] = me.jacobian(state, abar, ["Ekin"], thetas)[0]
    dJ = me.jacobian(state, abar, _names("J", (2, 3)), thetas)  # (6, 3): d J[i,j] / d theta
    out["Jdot"] = (dJ @ np.asarray(state[3:], dtype=float)).reshape(2, 3)
    return out


def _run_points(me, result, idx) -> dict[str, np.ndarray]:
    """:func:`_point`'s values at the samples ``idx`` of a run that logged :data:`RUN_OUTPUTS`,
    stacked: the outputs read from the run, ``Jdot`` and ``dp/dt`` as one exact directional
    derivative along the motion per sample, ``dT/dtheta = dp/dt - tau``."""
    out = {key: np.asarray(result[key])[idx] for key in OUTPUTS}
    names = _names("momentum", (3,)) + _names("J", (2, 3))
    theta, omega, abar = np.asarray(result.theta), np.asarray(result.omega), np.asarray(result.abar)
    d = np.array([me.rates(np.concatenate([theta[i], omega[i]]), abar[i], names)[1] for i in idx]).reshape(-1, 9)
    out["dT_dtheta"] = d[:, :3] - np.asarray(result["tau"])[idx]
    out["Jdot"] = d[:, 3:].reshape(-1, 2, 3)
    return out


def _h_terms(points: dict, omega, dx) -> np.ndarray:
    """:func:`h_term` of stacked points (n samples)."""
    J, p = points["J"], points["momentum"]
    v = np.einsum("nij,nj->ni", J, omega)
    return (-np.einsum("ni,ni->n", v, np.einsum("nij,nj->ni", J, p))
            - np.einsum("ni,ni->n", dx, np.einsum("nij,nj->ni", points["Jdot"], p))
            - np.einsum("ni,ni->n", dx, np.einsum("nij,nj->ni", J, points["dT_dtheta"])))


def h_term(point: dict, omega, dx) -> float:
    """h of Eq. (24) as derived from Eq. (21)-(23) (module docstring), from :func:`_point`'s values."""
    J, p = point["J"], point["momentum"]
    v = J @ np.asarray(omega, dtype=float)
    return float(-v @ (J @ p) - dx @ (point["Jdot"] @ p) - dx @ (J @ point["dT_dtheta"]))


def _min_eig_sym3(M) -> np.ndarray:
    """Smallest eigenvalue of each symmetric 3 x 3 matrix of the stack ``M``, in closed form
    (the trigonometric solution of the characteristic cubic; numpy's eigvalsh is 20x slower on
    many small matrices)."""
    q = np.trace(M, axis1=1, axis2=2) / 3
    off = M[:, 0, 1] ** 2 + M[:, 0, 2] ** 2 + M[:, 1, 2] ** 2
    d = M[:, [0, 1, 2], [0, 1, 2]] - q[:, None]
    p = np.sqrt((np.sum(d * d, axis=1) + 2 * off) / 6)
    safe = np.where(p > 0, p, 1.0)
    Bm = (M - q[:, None, None] * np.eye(3)) / safe[:, None, None]
    r = np.clip(np.linalg.det(Bm) / 2, -1.0, 1.0)
    phi = np.arccos(r) / 3
    return np.where(p > 0, q + 2 * p * np.cos(phi + 2 * np.pi / 3), q)


def _min_gen_eig2(A, B) -> np.ndarray:
    """Largest g with A - g B >= 0 for each pair of symmetric 2 x 2 matrices (B > 0): the
    smaller root of det(A - g B) = 0, in closed form."""
    a = B[:, 0, 0] * B[:, 1, 1] - B[:, 0, 1] ** 2
    b = A[:, 0, 0] * B[:, 1, 1] + A[:, 1, 1] * B[:, 0, 0] - 2 * A[:, 0, 1] * B[:, 0, 1]
    c = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] ** 2
    disc = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
    return np.where(b >= 0, 2 * c / (b + disc + (b + disc == 0)), (b - disc) / (2 * a))


def _gamma_bound(A, B) -> np.ndarray:
    """Largest gamma with A - gamma B > 0, per matrix of the stacks A, B (B > 0): the smallest
    eigenvalue of L^-1 A L^-T with B = L L^T (<= 0 where A itself is not positive definite)."""
    Li = np.linalg.inv(np.linalg.cholesky(B))
    return np.linalg.eigvalsh(Li @ A @ np.swapaxes(Li, -1, -2))[..., 0]


def evaluate(me, result, *, stride: int = 10) -> dict:
    """Eq. (32)-(35) along the unsaturated tail of ``result`` (a RunResult), every ``stride``-th sample.

    Returns ``zeta0`` (Eq. 32, the largest |h|/|theta_dot|^2 met), the beta bound of Eq. (33)
    and ``beta k/4 < 1``, the best ``beta`` and the largest ``gamma`` (1/s) for which (33)-(35)
    hold at every sample (``feasible``: gamma > 0), which condition binds at that beta and
    when, the smallest eigenvalue of each condition's matrix there, and the samples used.
    """
    k = float(result.controller.k)
    sat = np.asarray(result.saturated, dtype=bool)
    start = int(np.flatnonzero(sat)[-1]) + 1 if sat.any() else 0
    out = {"from_s": float(result.time[start]) if start < len(result.time) else None,
           "saturated_before_s": float(result.time[start - 1]) if start else None,
           "conditions": "Eq. (33)-(35) with zeta0 of Eq. (32), in SI units as printed",
           "feasible": False, "beta": None, "gamma_per_s": None, "binding": None}
    logged = all(name in result for name in RUN_OUTPUTS)
    idx = np.arange(start, len(result.time), stride)
    out["samples"], out["stride"] = len(idx), stride
    if not len(idx):
        return out
    target = np.asarray(result.target, dtype=float)
    if logged:
        pts = _run_points(me, result, idx)
        out["source"] = "the run's logged outputs"
    else:
        each = [_point(me, np.concatenate([result.theta[i], result.omega[i]]), result.abar[i]) for i in idx]
        pts = {key: np.array([p[key] for p in each]) for key in each[0]}
        out["source"] = "the FMU at each state (Model Exchange)"
    omega = np.asarray(result.omega)[idx]
    dx = pts["x"] - target
    J, H = pts["J"], pts["H"]
    Dm = np.einsum("nik,nk,njk->nij", pts["W"], pts["damping"], pts["W"])
    h = _h_terms(pts, omega, dx)
    w2 = np.einsum("ni,ni->n", omega, omega)
    # Eq. (32): near rest both |h| and |theta_dot|^2 vanish; the ratio stays bounded, take the largest met
    zeta0 = float(np.max(np.abs(h[w2 > 0]) / w2[w2 > 0])) if np.any(w2 > 0) else 0.0
    jhj = float(np.linalg.eigvalsh(J @ H @ np.swapaxes(J, 1, 2))[:, -1].max())
    beta_max = min(1.0 / np.sqrt(k * jhj), 4.0 / k)  # Eq. (33) and 1 - beta k/4 > 0
    out.update(zeta0=zeta0, beta_max=float(beta_max))
    times = np.asarray(result.time)[idx]
    JJ, JHJ, JDJ = J @ np.swapaxes(J, 1, 2), J @ H @ np.swapaxes(J, 1, 2), J @ Dm @ np.swapaxes(J, 1, 2)
    I2, I3 = np.eye(2), np.eye(3)

    # Eq. (34): B = (1 + beta k/2) H/2 is a multiple of H, so with H = L L' the reduced matrix is
    # 2/(1 + beta k/2) [(1 - beta k/4) L^-1 Dm L^-T - beta k zeta0 H^-1]: two fixed stacks
    Li = np.linalg.inv(np.linalg.cholesky(H))
    M_D, M_I = Li @ Dm @ np.swapaxes(Li, 1, 2), Li @ np.swapaxes(Li, 1, 2)

    def bounds(beta):
        g34 = 2 / (1 + beta * k / 2) * _min_eig_sym3((1 - beta * k / 4) * M_D - beta * k * zeta0 * M_I)
        g35 = _min_gen_eig2(beta * k * JJ - beta * JDJ, 0.5 * I2 + beta * JHJ)
        return g34, g35

    best = (-np.inf, None)
    for beta in beta_max * np.logspace(-4, 0, _BETAS, endpoint=False):
        g = min(b.min() for b in bounds(beta))
        if g > best[0]:
            best = (g, beta)
    beta = best[1]
    g34, g35 = bounds(beta)
    gamma = float(min(g34.min(), g35.min()))
    eq, i = ("34", int(np.argmin(g34))) if g34.min() <= g35.min() else ("35", int(np.argmin(g35)))
    out.update(feasible=bool(gamma > 0), beta=float(beta), gamma_per_s=float(gamma),
               binding={"equation": eq, "time_s": float(times[i])})
    out["min_eigenvalues"] = {
        "33": float(np.linalg.eigvalsh(I2 - beta ** 2 * k * JHJ)[:, 0].min()),
        "34": float(np.linalg.eigvalsh((1 - beta * k / 4) * Dm - gamma / 2 * (1 + beta * k / 2) * H
                                       - beta * k * zeta0 * I3)[:, 0].min()),
        "35": float(np.linalg.eigvalsh(beta * k * JJ - gamma / 2 * I2 - beta * (gamma * JHJ + JDJ))[:, 0].min()),
    }
    return out


def eq38_rate(result, beta: float, t_from: float, *, floor: float = 1e-12) -> dict:
    """The measured decay of V (Eq. 29, this ``beta``) from ``t_from`` on: the largest g with
    ``V(t) <= V(t_from) exp(-g (t - t_from))`` at every later sample with V above ``floor`` V(t_from).

    Eq. (38) says g >= gamma wherever (33)-(35) hold with that gamma and beta.
    """
    from .lyapunov import lyapunov_V

    V = lyapunov_V(result, beta)
    t = np.asarray(result.time)
    i0 = int(np.searchsorted(t, t_from))
    v0 = float(V[i0])
    later = (t > t[i0]) & (V > floor * v0)
    if not v0 > 0 or not later.any() or np.any(V[later] <= 0):
        return {"rate_per_s": None, "V_from_J": v0}
    rates = -np.log(V[later] / v0) / (t[later] - t[i0])
    return {"rate_per_s": float(rates.min()), "V_from_J": v0, "samples": int(later.sum())}
