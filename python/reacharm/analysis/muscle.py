"""The muscle model as the FMU computes it, evaluated at chosen states and inputs (Figs. 2, 3).

Eq. (12), ``f = p (abar - (abar c + c0) vm)`` with ``p = b / (b + |vm|)`` and the two branches
of ``c``, and the saturation of the input (Fig. 3), are read off the plant FMU through
Model Exchange: a joint velocity is chosen so that one muscle shortens (or lengthens) at
the wanted speed, the muscle's input is set, and the FMU's outputs ``F``, ``p``, ``vm``
and ``damping`` are read. Nothing of the force law is re-implemented here.
"""

from __future__ import annotations

import numpy as np

__all__ = ["force_velocity", "saturation", "rate_constant"]


def _setup(me, muscle: int, state=None):
    state = me.initial_state() if state is None else np.asarray(state, dtype=float)
    names = [f"W[{i},{muscle}]" for i in (1, 2, 3)]
    w = np.array([me.outputs(state, np.zeros(len(me.input_names)), names)[n] for n in names])
    if not np.linalg.norm(w) > 0:
        raise ValueError(f"muscle {muscle} has no moment arm at this posture: choose another state")
    return state, w


def _joint_velocity(w, vm) -> np.ndarray:
    """The smallest joint velocity giving muscle velocity ``vm`` (W^T omega = vm for that muscle)."""
    return vm * w / float(w @ w)


def force_velocity(me, abar, vm, *, muscle: int = 1, state=None) -> dict[str, np.ndarray]:
    """F (N) and p of ``muscle`` for each input ``abar`` (N, rows) and shortening velocity ``vm``
    (m/s, columns; positive = shortening, as in Eq. 9-12), at the posture of ``state``
    (default: the FMU's initial state); the other muscles' inputs are 0.

    Returns ``F`` (len(abar), len(vm)), ``p`` (len(vm),), ``vm`` as the FMU reports it.
    """
    state, w = _setup(me, muscle, state)
    abar, vm = np.atleast_1d(np.asarray(abar, dtype=float)), np.atleast_1d(np.asarray(vm, dtype=float))
    F = np.empty((len(abar), len(vm)))
    p, got = np.empty(len(vm)), np.empty(len(vm))
    u = np.zeros(len(me.input_names))
    k = me.input_names.index(f"abar[{muscle}]")
    for j, v in enumerate(vm):
        s = state.copy()
        s[3:] = _joint_velocity(w, v)
        for i, a in enumerate(abar):
            u[k] = a
            out = me.outputs(s, u, [f"F[{muscle}]", f"p[{muscle}]", f"vm[{muscle}]"])
            F[i, j] = out[f"F[{muscle}]"]
        p[j], got[j] = out[f"p[{muscle}]"], out[f"vm[{muscle}]"]
    return {"F": F, "p": p, "vm": got, "abar": abar}


def saturation(me, abar, *, muscle: int = 1, state=None) -> dict[str, np.ndarray]:
    """The input ``abar`` (N, negative values included) against what the muscle applies (Fig. 3):
    its force at rest (``F`` = p abar with p = 1 at vm = 0) and the activation in its damping
    (``damping`` = p (a c + c0), which is c0 where the input is clamped to a = 0)."""
    state, _ = _setup(me, muscle, state)
    s = state.copy()
    s[3:] = 0.0
    abar = np.atleast_1d(np.asarray(abar, dtype=float))
    u = np.zeros(len(me.input_names))
    k = me.input_names.index(f"abar[{muscle}]")
    F, damping = np.empty(len(abar)), np.empty(len(abar))
    for i, a in enumerate(abar):
        u[k] = a
        out = me.outputs(s, u, [f"F[{muscle}]", f"damping[{muscle}]"])
        F[i], damping[i] = out[f"F[{muscle}]"], out[f"damping[{muscle}]"]
    return {"abar": abar, "F": F, "damping": damping}


def rate_constant(me, *, muscle: int = 1, state=None, probe: float = 0.01) -> float:
    """Mashima's b of ``muscle`` (m/s), from the FMU's p at a shortening velocity ``probe``:
    p = b / (b + |vm|) gives b = p |vm| / (1 - p)."""
    out = force_velocity(me, [0.0], [probe], muscle=muscle, state=state)
    p, v = float(out["p"][0]), abs(float(out["vm"][0]))
    return p * v / (1.0 - p)
