"""Energy and Lyapunov monitors of a run (Section 3, Eq. 18-20 and 29-38).

    E(t) = 1/2 theta_dot^T H theta_dot + k/2 |dx|^2                        (Eq. 19)
    V(t) = E(t) + beta k dx^T J H theta_dot                                (Eq. 29)

Everything comes from the FMU's outputs logged along the run (:data:`OUTPUTS`): the task
Jacobian ``J``, the generalised momentum ``momentum`` = H theta_dot and the inertia matrix
``H``; nothing of the arm is re-derived here, and no FMU is called afterwards.

beta: Eq. (33), I2 - beta^2 k J H J^T > 0, makes V positive definite in (theta_dot, dx),
and Eq. (34) needs beta k / 4 < 1. We take half of the largest beta allowed by both over the
run, beta = 1/2 min(1 / sqrt(k max_t lambda_max(J H J^T)), 4 / k); then I2 - beta^2 k J H J^T
>= 3/4 I2 along the whole run. Whether dV/dt <= -gamma V (Eq. 37) holds also depends on
Eq. (34)-(35), which are not checked here: :func:`along_run` measures the largest gamma with
V(t) <= V(0) exp(-gamma t) over the run instead (Eq. 38).
"""

from __future__ import annotations

import numpy as np

__all__ = ["OUTPUTS", "choose_beta", "lyapunov_V", "along_run", "energy_monotone", "ENERGY_RTOL"]

ENERGY_RTOL = 1e-6
"""Tolerated increase of E between two samples, relative to E(0) (numerical noise)."""

OUTPUTS = ("J", "momentum", "H")
"""The FMU outputs a run must log for :func:`along_run`."""


def choose_beta(k: float, jhj_max: float) -> float:
    """beta = 1/2 min(1/sqrt(k jhj_max), 4/k): Eq. (33) with margin 3/4, and beta k/4 <= 1/2."""
    return 0.5 * min(1.0 / np.sqrt(k * jhj_max), 4.0 / k)


def lyapunov_V(result, beta: float) -> np.ndarray:
    """V(t) of Eq. (29) along a run, from its logged J and momentum H theta_dot."""
    dx = result.x - result.target
    # dx' J H theta_dot per sample, as two pairwise products (a three-operand einsum is slower)
    JtDx = np.einsum("ti,tij->tj", dx, result["J"])
    return result.E + beta * result.controller.k * np.einsum("tj,tj->t", JtDx, result["momentum"])


def _eig2(S) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest eigenvalue of each symmetric 2 x 2 matrix of ``S`` (t, 2, 2), in
    closed form (LAPACK's per-matrix call costs more than the arithmetic)."""
    mean = 0.5 * (S[:, 0, 0] + S[:, 1, 1])
    radius = np.hypot(0.5 * (S[:, 0, 0] - S[:, 1, 1]), S[:, 0, 1])
    return mean - radius, mean + radius


def along_run(result, *, beta: float | None = None) -> dict:
    """E(t), V(t) and their checks for one run (which logged :data:`OUTPUTS`).

    ``beta`` defaults to :func:`choose_beta` from the largest lambda_max(J H J^T) over the
    run. Returns arrays ``time``, ``E``, ``V`` and a ``summary`` dict: beta and its rule, the
    smallest eigenvalue of I2 - beta^2 k J H J^T met (Eq. 33), ``energy_monotone``
    (:func:`energy_monotone`: E never increases over steps where no input saturates), the
    largest increase of V and the Eq. (38) rate gamma.
    """
    k = result.controller.k
    J, H = result["J"], result["H"]
    JHJ = np.matmul(np.matmul(J, H), J.transpose(0, 2, 1))
    jhj_max = float(_eig2(JHJ)[1].max())
    rule = "given"
    if beta is None:
        beta = choose_beta(k, jhj_max)
        rule = "1/2 min(1/sqrt(k max lambda_max(J H J^T)), 4/k) (Eq. 33, 34)"
    cond33 = float(_eig2(np.eye(2) - beta ** 2 * k * JHJ)[0].min())
    E = result.E
    V = lyapunov_V(result, beta)
    t = result.time
    later = t > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        rates = -np.log(V[later] / V[0]) / t[later]
    gamma = float(np.min(rates)) if V[0] > 0 and np.all(V[later] > 0) else None
    summary = {
        "beta": float(beta),
        "beta_rule": rule,
        "max_lambda_JHJt_kg_m2": jhj_max,
        "min_eig_I_minus_beta2_k_JHJt": cond33,
        "energy_monotone": energy_monotone(E, result.saturated),
        "E0_J": float(E[0]),
        "E_end_J": float(E[-1]),
        "V_positive": bool(np.all(V > 0)),
        "V_max_increase_J": float(max(0.0, np.max(np.diff(V)))) if len(V) > 1 else 0.0,
        "gamma_per_s": gamma,
        "gamma_rule": "largest gamma with V(t) <= V(0) exp(-gamma t) for all logged t (Eq. 38)",
    }
    return {"time": t, "E": E, "V": V, "summary": summary}


def energy_monotone(E, saturated, rtol=ENERGY_RTOL) -> dict:
    """Check that E never increases over intervals where no input saturates (Eq. 18-20).

    ``saturated[i]`` is True when some component of the unclamped abar was < 0 at sample i.
    An interval [t_i, t_i+1] is checked only when neither end is saturated. Increases up to
    ``rtol * E(0)`` count as numerical noise. ``value`` is None when no interval qualifies.
    """
    E = np.asarray(E)
    saturated = np.asarray(saturated, dtype=bool)
    free = ~(saturated[:-1] | saturated[1:])
    dE = np.diff(E)[free]
    tol = float(rtol * abs(E[0]))
    max_increase = float(max(0.0, dE.max())) if dE.size else 0.0
    return {
        # no interval without saturation: nothing to check, which is not a pass
        "value": bool(max_increase <= tol) if dE.size else None,
        "max_increase_J": max_increase,
        "tolerance_J": tol,
        "tolerance_rule": f"increase <= {rtol:g} * E(0) per communication step",
        "intervals_checked": int(free.sum()),
        "intervals_total": int(len(E) - 1),
        "E0_J": float(E[0]),
    }
