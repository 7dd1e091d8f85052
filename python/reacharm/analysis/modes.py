"""Eigen-structure of a closed-loop linearisation (Section 3) and the decay of a nonlinear run.

:func:`modes` takes a linearised closed loop (a ``control.StateSpace`` with states theta,
omega, from :func:`reacharm.analysis.linear.linearize_closed_loop`) and returns a
:class:`ModeAnalysis`: eigenvalues sorted by real part, ``control.damp``'s natural
frequencies and damping ratios, time constants, the self-motion mode along null(J) and
stability on the manifold. :func:`nonlinear_decay` fits the late-time exponential decay of a
run's end-point error, to compare with the slowest mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np

__all__ = ["ModeAnalysis", "modes", "nonlinear_decay", "STEADY_RTOL"]


@dataclass
class ModeAnalysis:
    """Eigen-structure of a closed-loop linearisation at an equilibrium (Section 3).

    ``eigenvalues`` are sorted by real part (most negative first); ``wn``, ``zeta`` come
    from ``control.damp`` in the same order; ``time_constants_s`` = 1/|Re(lambda)|.
    ``self_motion`` is the index of the zero eigenvalue whose eigenvector's theta part lies
    along null(J) (``None`` if there is none), ``self_motion_angle_deg`` the angle between
    them. ``stable_on_manifold``: every other eigenvalue has Re < 0. ``slowest`` indexes
    the non-self-motion mode with the largest real part.
    """

    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    wn: np.ndarray
    zeta: np.ndarray
    time_constants_s: np.ndarray
    null_J: np.ndarray
    zero_tol: float
    self_motion: int | None
    self_motion_angle_deg: float | None
    candidate: int = 0  # smallest |lambda|, whether or not it passed as self-motion
    candidate_angle_deg: float = 0.0
    stable_on_manifold: bool = False
    slowest: int | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def self_motion_eigenvalue(self) -> complex | None:
        return None if self.self_motion is None else complex(self.eigenvalues[self.self_motion])

    @property
    def slowest_eigenvalue(self) -> complex | None:
        return None if self.slowest is None else complex(self.eigenvalues[self.slowest])

    @property
    def slowest_time_constant_s(self) -> float | None:
        """1/|Re| of the slowest non-self-motion mode; ``None`` if it does not decay."""
        if self.slowest is None or not self.eigenvalues[self.slowest].real < 0:
            return None
        return float(self.time_constants_s[self.slowest])

    @property
    def unstable(self) -> list[complex]:
        return [complex(l) for i, l in enumerate(self.eigenvalues)
                if i != self.self_motion and not l.real < -self.zero_tol]

    def describe(self) -> dict:
        pair = lambda l: [float(l.real), float(l.imag)]  # noqa: E731
        return {
            "eigenvalues": [pair(l) for l in self.eigenvalues],
            "modes": [
                {"eigenvalue": pair(l), "wn_rad_s": float(w), "zeta": float(z),
                 "time_constant_s": None if not np.isfinite(tc) else float(tc),
                 "self_motion": i == self.self_motion}
                for i, (l, w, z, tc) in enumerate(zip(self.eigenvalues, self.wn, self.zeta,
                                                      self.time_constants_s))
            ],
            "self_motion_eigenvalue": None if self.self_motion is None else pair(self.eigenvalues[self.self_motion]),
            "self_motion_angle_to_null_J_deg": self.self_motion_angle_deg,
            "null_J": self.null_J.tolist(),
            "zero_tolerance_per_s": self.zero_tol,
            "stable_on_manifold": self.stable_on_manifold,
            "slowest_eigenvalue": None if self.slowest is None else pair(self.eigenvalues[self.slowest]),
            "slowest_time_constant_s": self.slowest_time_constant_s,
            "notes": list(self.notes),
        }


def _real_direction(v) -> np.ndarray:
    """A complex eigenvector rotated to be (nearly) real, for a real eigenvalue."""
    v = np.asarray(v)
    k = np.argmax(np.abs(v))
    return np.real(v * np.conj(v[k]) / abs(v[k]))


def modes(sys: control.StateSpace, J, *, zero_tol: float | None = None,
          max_angle_deg: float = 2.0) -> ModeAnalysis:
    """Eigenvalues, damping and the self-motion mode of a closed-loop linearisation.

    ``sys`` has states (theta, omega) (as from :func:`linearize_closed_loop`), ``J`` is the task
    Jacobian (2x3, the FMU's output) at the same point. The eigenvalue of smallest modulus
    is the self-motion mode when |lambda| <= ``zero_tol`` (default 1e-6 max|lambda|, at
    least 1e-8 1/s) and the theta part of its eigenvector is within ``max_angle_deg`` of
    null(J). The equilibrium is stable on the manifold when all other eigenvalues have
    Re < -``zero_tol``.
    """
    A = np.asarray(sys.A, dtype=float)
    nq = A.shape[0] // 2
    lam, vec = np.linalg.eig(A)
    order = np.lexsort((lam.imag, lam.real))
    lam, vec = lam[order], vec[:, order]
    with np.errstate(divide="ignore", invalid="ignore"):  # zeta of a zero eigenvalue is 0/0
        wn_d, zeta_d, poles = control.damp(sys, doprint=False)
    # control.damp orders its output like sys.poles(): match to ours by nearest pole
    match = [int(np.argmin(np.abs(poles - l))) for l in lam]
    wn, zeta = np.asarray(wn_d)[match], np.asarray(zeta_d)[match]
    with np.errstate(divide="ignore"):
        tc = 1.0 / np.abs(lam.real)
    if zero_tol is None:
        zero_tol = max(1e-6 * float(np.max(np.abs(lam))), 1e-8)
    _, _, vt = np.linalg.svd(np.asarray(J, dtype=float))
    null_J = vt[-1]
    cand = int(np.argmin(np.abs(lam)))
    u = _real_direction(vec[:nq, cand])
    angle = float(np.degrees(np.arccos(min(1.0, abs(u @ null_J) / np.linalg.norm(u)))))
    notes = []
    sm = None
    if abs(lam[cand]) <= zero_tol and angle <= max_angle_deg:
        sm = cand
    else:
        notes.append(f"no self-motion eigenvalue: smallest |lambda| = {abs(lam[cand]):.3g} 1/s "
                     f"(tolerance {zero_tol:.3g}), its eigenvector at {angle:.2f} deg from null(J)")
    others = [i for i in range(len(lam)) if i != sm]
    slowest = max(others, key=lambda i: lam[i].real) if others else None
    stable = all(lam[i].real < -zero_tol for i in others)
    return ModeAnalysis(eigenvalues=lam, eigenvectors=vec, wn=wn, zeta=zeta, time_constants_s=tc,
                        null_J=null_J, zero_tol=zero_tol, self_motion=sm,
                        self_motion_angle_deg=angle if sm is not None else None, candidate=cand,
                        candidate_angle_deg=angle, stable_on_manifold=stable, slowest=slowest,
                        notes=notes)


# ---------------------------------------------------------------------- nonlinear decay
STEADY_RTOL = 0.01
"""The decay is "steady" when the two halves of the fit window give rates within 1 % of each other:
the faster modes have died out and one mode is left."""


def _fit(t, le) -> tuple[float, float]:
    slope, icpt = np.polyfit(t, le, 1)
    resid = le - (slope * t + icpt)
    ss = float(np.sum((le - le.mean()) ** 2))
    return -float(slope), 1.0 - float(resid @ resid) / ss if ss > 0 else 1.0


def nonlinear_decay(time, x, target, *, fraction: float = 0.4, floor: float = 1e-8,
                    min_samples: int = 10) -> dict:
    """Late-time exponential decay rate of the end-point error |x - x_d| of a run.

    Fits log|x - x_d| to a line over the last ``fraction`` of the samples whose error is
    above ``floor`` (m, numerical noise): the window ends where the error last exceeds the
    floor, so a run that reaches the noise early is not fitted on noise. When the error oscillates in the
    window (at least 3 local maxima) the fit goes through the local maxima, i.e. the
    envelope, instead of every sample. Returns ``rate_per_s`` (minus the slope),
    ``time_constant_s`` (1/rate, ``None`` if the error does not decay), the window, the
    method, the number of points fitted and the fit's R^2; ``rate_per_s`` is ``None`` when
    fewer than ``min_samples`` samples qualify. ``half_rates_per_s`` are the rates of the two
    halves of the window and ``steady`` says whether they agree within :data:`STEADY_RTOL`
    (if not, a faster mode still shows in the window and the fitted rate is not one mode's).
    """
    time = np.asarray(time, dtype=float)
    err = np.linalg.norm(np.asarray(x, dtype=float) - np.asarray(target, dtype=float), axis=1)
    above = np.flatnonzero(err > floor)
    last = int(above[-1]) if above.size else 0
    t_from = time[last] - fraction * (time[last] - time[0])
    sel = (time >= t_from) & (time <= time[last]) & (err > floor)
    out = {"window_s": [float(t_from), float(time[last])], "fraction": fraction, "floor_m": floor,
           "method": "all samples", "points": int(sel.sum()),
           "error_start_m": float(err[time >= t_from][0]), "error_end_m": float(err[last]),
           "rate_per_s": None, "time_constant_s": None, "r2": None, "half_rates_per_s": None, "steady": None}
    if sel.sum() < min_samples:
        return out
    inner = np.flatnonzero(sel[1:-1]) + 1
    peaks = inner[(err[inner] > err[inner - 1]) & (err[inner] >= err[inner + 1])]
    if len(peaks) >= 3:
        sel = peaks
        out.update(method="envelope (local maxima of |x - x_d|)", points=len(peaks))
    else:
        sel = np.flatnonzero(sel)
    t, le = time[sel], np.log(err[sel])
    rate, r2 = _fit(t, le)
    out.update(rate_per_s=rate, time_constant_s=1.0 / rate if rate > 0 else None, r2=r2)
    mid = 0.5 * (t[0] + t[-1])
    halves = [(t <= mid), (t >= mid)]
    if all(h.sum() >= 2 for h in halves):
        rates = [_fit(t[h], le[h])[0] for h in halves]
        out["half_rates_per_s"] = rates
        out["steady"] = bool(abs(rates[0] - rates[1]) <= STEADY_RTOL * abs(rate))
    return out
