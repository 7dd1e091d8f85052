"""Task-space feedback with internal forces: the controller of Eq. (14) and Eq. (43).

The controller reads only what the arm FMU outputs (end point ``x``, its velocity ``v``,
the task Jacobian ``J``, the moment-arm matrix ``W`` and the diagonal ``p`` of ``P``) and
the target ``x_d``; the arm's kinematics live in the Modelica model, never here.

    Wbar   = W P,  Wbar^+ = Wbar^T (Wbar Wbar^T)^-1
    abar   = -Wbar^+ J^T f + (I9 - Wbar^+ Wbar) ke,   f = k dx + zeta sqrt(k) xdot
    abar  <- max(abar, 0)                                          (Fig. 3)

With ``zeta = 0`` this is Eq. (14); with ``zeta > 0`` it is the virtual spring-damper of
Eq. (43), the damper opposing the end-point velocity as Eq. (44) requires.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arm import N_MUSCLES

__all__ = ["TaskSpaceController", "Gains", "DEFAULT_KE", "DEFAULT_K"]

DEFAULT_K = 10.0
"""Virtual spring stiffness k (N/m) of the paper's experiments (Table 3)."""
DEFAULT_KE = 25.0
"""Internal force ke (N) when none is given: the same default as the Modelica controller."""


def _mv(A, b):
    """Matrix times vector for stacks: (N, r, c) @ (N, c) -> (N, r)."""
    return (A @ b[:, :, None])[:, :, 0]


def _t(A):
    """Transpose of each matrix of a stack."""
    return A.transpose(0, 2, 1)


@dataclass(frozen=True, eq=False)
class Gains:
    """The gains of N controllers as arrays, for the controller evaluated on a batch of N arms.

    Every row of :meth:`solve` and :meth:`rate` is what :meth:`TaskSpaceController.solve` and
    :meth:`TaskSpaceController.rate` give for that arm alone, to the last bit: the same
    operations in the same order, and numpy's stacked ``matmul`` and ``linalg.inv`` treat each
    matrix of a stack as the 2-D ones do (tests/test_batched.py checks it).
    """

    k: np.ndarray  # (N,) N/m
    ke: np.ndarray  # (N, 9) N
    damping: np.ndarray  # (N,) zeta sqrt(k)

    @classmethod
    def of(cls, controllers) -> "Gains":
        cs = list(controllers)
        return cls(np.array([c.k for c in cs], dtype=float), np.array([c._ke_vec for c in cs]),
                   np.array([c._damping for c in cs], dtype=float))

    def take(self, rows) -> "Gains":
        """The gains of the arms ``rows`` (indices into the batch)."""
        return Gains(self.k[rows], self.ke[rows], self.damping[rows])

    def solve(self, x, v, J, W, p, target):
        """abar of Eq. (14)/(43) before saturation for each arm (N, 9), with what :meth:`rate`
        reuses: ``abar = ke - Wbar' y``, ``(Wbar Wbar') y = J' f + Wbar ke``, one 3 x 3 inverse
        per arm. Arguments are stacks: x, v, target (N, 2), J (N, 2, 3), W (N, 3, 9), p (N, 9)."""
        Wbar = W * p[:, None, :]
        f = self.k[:, None] * (x - target) + self.damping[:, None] * v
        Minv = np.linalg.inv(Wbar @ _t(Wbar))
        y = _mv(Minv, _mv(_t(J), f) + _mv(Wbar, self.ke))
        return self.ke - _mv(_t(Wbar), y), (Wbar, Minv, y, f)

    def rate(self, state, v, J, W, p, a, dJ, dW, dp):
        """Time derivative of the unsaturated abar of each arm (N, 9); see :meth:`TaskSpaceController.rate`."""
        Wbar, Minv, y, f = state
        dWbar = dW * p[:, None, :] + W * dp[:, None, :]
        df = self.k[:, None] * v + self.damping[:, None] * a
        G = dWbar @ _t(Wbar)
        dy = _mv(Minv, _mv(_t(dJ), f) + _mv(_t(J), df) + _mv(dWbar, self.ke) - _mv(G + _t(G), y))
        return -(_mv(_t(dWbar), y) + _mv(_t(Wbar), dy))


@dataclass(frozen=True)
class TaskSpaceController:
    """Virtual spring (``k``, N/m), internal forces ``ke`` (N) and virtual damper ``zeta``.

    ``ke`` is a scalar (the paper's ``ke * (1, ..., 1)``) or a 9-vector; ``zeta`` is the
    dimensionless damping ratio of Eq. (43) (``zeta = 0``: Eq. 14).
    """

    k: float = DEFAULT_K
    ke: float | tuple[float, ...] = DEFAULT_KE
    zeta: float = 0.0

    def __post_init__(self):
        if not np.isfinite(self.k) or self.k <= 0:
            raise ValueError(f"k must be a positive number, got {self.k!r}")
        if not np.isfinite(self.zeta) or self.zeta < 0:
            raise ValueError(f"zeta must be a number >= 0, got {self.zeta!r}")
        ke = np.asarray(self.ke, dtype=float)
        if ke.shape not in ((), (N_MUSCLES,)):
            raise ValueError(f"ke must be a number or a {N_MUSCLES}-vector, got shape {ke.shape}")
        if not np.all(np.isfinite(ke)):
            raise ValueError(f"ke must be finite, got {self.ke!r}")
        # frozen dataclass: store the normalised value through object.__setattr__
        object.__setattr__(self, "ke", float(ke) if ke.ndim == 0 else tuple(float(e) for e in ke))
        object.__setattr__(self, "_ke_vec", np.broadcast_to(ke, (N_MUSCLES,)).astype(float))
        object.__setattr__(self, "_damping", self.zeta * np.sqrt(self.k))

    @property
    def ke_vector(self) -> np.ndarray:
        """The internal-force vector ke in R^9."""
        return self._ke_vec.copy()

    def task_force(self, x, v, target) -> np.ndarray:
        """Virtual spring(-damper) force magnitude ``f = k dx + zeta sqrt(k) xdot`` (2,)."""
        return self.k * (np.asarray(x) - target) + self._damping * np.asarray(v)

    def spring_energy(self, x, target) -> np.ndarray:
        """Potential of the virtual spring, k/2 |x - x_d|^2 (J), per row of ``x``: the second term of Eq. (19)."""
        dx = np.asarray(x, dtype=float) - np.asarray(target, dtype=float)
        return 0.5 * self.k * np.einsum("...i,...i->...", dx, dx)

    def unsaturated(self, x, v, J, W, p, target) -> np.ndarray:
        """abar of Eq. (14)/(43) before saturation (9,).

        Written as ``ke - Wbar^T y`` with ``(Wbar Wbar^T) y = J^T f + Wbar ke``, which is
        the same expression with one 3x3 solve instead of an explicit pseudo-inverse.
        """
        Wbar = W * p  # W @ diag(p): scales column i by p_i
        f = self.k * (x - target) + self._damping * v
        y = np.linalg.solve(Wbar @ Wbar.T, J.T @ f + Wbar @ self._ke_vec)
        return self._ke_vec - Wbar.T @ y

    def solve(self, x, v, J, W, p, target):
        """abar of Eq. (14)/(43) before saturation, with what :meth:`rate` reuses.

        Returns ``(abar, state)``; ``state`` holds Wbar, (Wbar Wbar')^-1, y and f.
        """
        Wbar = W * p
        f = self.k * (x - target) + self._damping * v
        Minv = np.linalg.inv(Wbar @ Wbar.T)
        y = Minv @ (J.T @ f + Wbar @ self._ke_vec)
        return self._ke_vec - Wbar.T @ y, (Wbar, Minv, y, f)

    def rate(self, state, v, J, W, p, a, dJ, dW, dp) -> np.ndarray:
        """Time derivative of the unsaturated abar (9,) at the point :meth:`solve` was called.

        ``a`` is the end-point acceleration dv/dt, ``dJ``, ``dW``, ``dp`` the time derivatives
        of J, W, p (the FMU's output derivatives); dx/dt is ``v``. Differentiating
        ``abar = ke - Wbar' y``, ``(Wbar Wbar') y = J' f + Wbar ke`` gives
        ``M dy = dJ' f + J' df + dWbar ke - dM y`` with ``M = Wbar Wbar'``,
        ``dM = dWbar Wbar' + Wbar dWbar'``, ``dWbar = dW P + W dP``, ``df = k v + zeta sqrt(k) a``,
        and ``dabar = -(dWbar' y + Wbar' dy)``. The python engine uses it to ramp the input
        over a communication step (first-order hold).
        """
        Wbar, Minv, y, f = state
        dWbar = dW * p + W * dp
        df = self.k * v + self._damping * a
        G = dWbar @ Wbar.T
        dy = Minv @ (dJ.T @ f + J.T @ df + dWbar @ self._ke_vec - (G + G.T) @ y)
        return -(dWbar.T @ y + Wbar.T @ dy)

    def __call__(self, x, v, J, W, p, target) -> np.ndarray:
        """Saturated muscle input ``abar = max(0, abar_Eq43)`` (9,) in newtons."""
        return np.maximum(self.unsaturated(x, v, J, W, p, target), 0.0)

    def terms(self, x, v, J, W, p, target) -> tuple[np.ndarray, np.ndarray]:
        """The two terms of Eq. (14)/(43), written literally with the pseudo-inverse.

        Returns ``(-Wbar^+ J^T f, (I9 - Wbar^+ Wbar) ke)``; their sum is
        :meth:`unsaturated`. For analysis and tests, not for the simulation loop.
        """
        Wbar = np.asarray(W) @ np.diag(p)
        Wbar_pinv = Wbar.T @ np.linalg.inv(Wbar @ Wbar.T)
        f = self.task_force(x, v, np.asarray(target, dtype=float))
        spring = -Wbar_pinv @ (np.asarray(J).T @ f)
        internal = (np.eye(N_MUSCLES) - Wbar_pinv @ Wbar) @ self._ke_vec
        return spring, internal

    def describe(self) -> dict:
        """Plain-data gains for logs and summaries."""
        return {"k": self.k, "ke": self.ke, "zeta": self.zeta}

