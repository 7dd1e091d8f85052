"""Plain-scipy closed loop: the baseline the FMU co-simulation benchmarks compare against.

Plant: the independent numpy reference model ``tests/reference_arm.py``.
Controller: task-space feedback with internal forces, Eq. (14), extended by the virtual
damper of Eq. (43) (damper sign chosen to oppose the velocity, as Eq. (44) shows):

    Wbar   = W P,  P = diag(p) at the current shortening velocity vm = W^T omega
    Wbar^+ = Wbar^T (Wbar Wbar^T)^-1
    abar   = -Wbar^+ J^T (k dx + zeta sqrt(k) xdot) + (I9 - Wbar^+ Wbar) ke * ones(9)
    abar   = max(abar, 0)                                   (saturation, Fig. 3)

Two modes:

* ``"zoh"``: the controller is sampled every ``dt`` and held while ``solve_ivp(RK45)``
  integrates each interval [t_n, t_n + dt]; this is what a co-simulation with ``dt``
  communication steps does.
* ``"continuous"``: the controller is evaluated inside the ODE right-hand side; a single
  ``solve_ivp`` covers the horizon and its dense output is sampled every ``dt``.
"""

from __future__ import annotations

import sys
import time as _time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import reference_arm as ra  # noqa: E402

__all__ = ["controller", "simulate", "energy"]


def controller(theta, omega, xd, k=10.0, ke=25.0, zeta=0.0, prm=None) -> np.ndarray:
    """Saturated muscle input abar (9,) of Eq. (14) / Eq. (43) at state (theta, omega)."""
    prm = ra.DEFAULTS if prm is None else prm
    theta = np.asarray(theta, dtype=float)
    omega = np.asarray(omega, dtype=float)
    W = ra.moment_arms(theta, prm)
    J = ra.jacobian(theta, prm)
    vm = W.T @ omega
    b = 0.9 * np.asarray(prm["l0"], dtype=float)
    p = b / (b + np.abs(vm))
    Wbar = W * p  # W P
    Wbar_pinv = Wbar.T @ np.linalg.inv(Wbar @ Wbar.T)
    dx = ra.end_point(theta, prm) - np.asarray(xd, dtype=float)
    xdot = J @ omega
    ke_vec = np.broadcast_to(np.asarray(ke, dtype=float), (9,))
    abar = (-Wbar_pinv @ (J.T @ (k * dx + zeta * np.sqrt(k) * xdot))
            + (np.eye(9) - Wbar_pinv @ Wbar) @ ke_vec)
    return np.maximum(abar, 0.0)


def energy(theta, omega, xd, k=10.0, prm=None) -> float:
    """E = 1/2 omega^T H omega + k/2 |x - xd|^2, Eq. (19)."""
    dx = ra.end_point(theta, prm) - np.asarray(xd, dtype=float)
    return ra.kinetic_energy(theta, omega, prm) + 0.5 * k * float(dx @ dx)


def simulate(xd, k=10.0, ke=25.0, zeta=0.0, t_end=5.0, dt=1e-3, prm=None,
             rtol=1e-8, atol=1e-10, mode="zoh", theta0=None, omega0=None, method="RK45") -> dict:
    """Simulate one reach to ``xd`` from rest at ``prm['theta0']`` (``method``: the
    ``solve_ivp`` method of the continuous mode; the step-by-step mode uses RK45).

    Returns a dict of numpy arrays sampled at ``time = n dt`` (N = round(t_end/dt) + 1):
    ``time``, ``theta`` (N,3), ``omega`` (N,3), ``x`` (N,2), ``v`` (N,2), ``abar`` (N,9)
    (the saturated input applied from that sample on), ``F`` (N,9) and ``E`` (N,) (Eq. 19).
    """
    prm = ra.DEFAULTS if prm is None else prm
    xd = np.asarray(xd, dtype=float)
    n_steps = int(round(t_end / dt))
    t = np.arange(n_steps + 1) * dt
    th0 = np.asarray(prm["theta0"] if theta0 is None else theta0, dtype=float)
    om0 = np.zeros(3) if omega0 is None else np.asarray(omega0, dtype=float)
    y = np.empty((n_steps + 1, 6))
    y[0] = np.concatenate([th0, om0])

    def ctrl(state):
        return controller(state[:3], state[3:], xd, k=k, ke=ke, zeta=zeta, prm=prm)

    if mode == "zoh":
        for n in range(n_steps):
            a = ctrl(y[n])
            sol = solve_ivp(lambda _t, s: ra.rhs(s, a, prm), (t[n], t[n + 1]), y[n],
                            method="RK45", rtol=rtol, atol=atol)
            if not sol.success:
                raise RuntimeError(f"solve_ivp failed at t={t[n]}: {sol.message}")
            y[n + 1] = sol.y[:, -1]
    elif mode == "continuous":
        sol = solve_ivp(lambda _t, s: ra.rhs(s, ctrl(s), prm), (0.0, t[-1]), y[0],
                        method=method, rtol=rtol, atol=atol, dense_output=True)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed: {sol.message}")
        y = sol.sol(t).T
        y[0] = np.concatenate([th0, om0])
    else:
        raise ValueError(f"unknown mode {mode!r} (use 'zoh' or 'continuous')")

    N = n_steps + 1
    res = {
        "time": t,
        "theta": y[:, :3].copy(),
        "omega": y[:, 3:].copy(),
        "x": np.empty((N, 2)),
        "v": np.empty((N, 2)),
        "abar": np.empty((N, 9)),
        "F": np.empty((N, 9)),
        "E": np.empty(N),
    }
    for i in range(N):
        th, om = y[i, :3], y[i, 3:]
        a = ctrl(y[i])
        out = ra.outputs(th, om, a, prm)
        res["x"][i] = out["x"]
        res["v"][i] = out["v"]
        res["abar"][i] = a
        res["F"][i] = out["F"]
        dx = out["x"] - xd
        res["E"][i] = out["Ekin"] + 0.5 * k * float(dx @ dx)
    return res


if __name__ == "__main__":
    xd = (-0.40, 0.20)
    for mode in ("zoh", "continuous"):
        t0 = _time.perf_counter()
        r = simulate(xd, k=10.0, ke=25.0, zeta=0.0, t_end=5.0, mode=mode)
        wall = _time.perf_counter() - t0
        err = np.linalg.norm(r["x"][-1] - np.asarray(xd))
        print(f"mode={mode:10s} middle-range reach xd={xd}, k=10, ke=25, zeta=0: "
              f"final |x - xd| = {err:.3e} m, wall time {wall:.2f} s")
