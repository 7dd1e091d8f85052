"""Per-run figures: the arm and its nine muscles at several instants (Figs. 4, 5, 10, 11,
20, 21) and the muscle forces against time (Figs. 22, 23)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .figures import fmt_gain, plt, save_figure

__all__ = ["MUSCLE_LABELS", "MUSCLE_COLORS", "arm_geometry", "stick_instants", "plot_stick_figure", "plot_forces"]

MUSCLE_LABELS = (
    "1 shoulder flexor", "2 shoulder extensor", "3 elbow flexor", "4 elbow extensor",
    "5 bi-art. flexor", "6 bi-art. extensor", "7 wrist flexor", "8 wrist extensor",
    "9 bi-art. elbow-wrist",
)
MUSCLE_COLORS = plt.get_cmap("tab10").colors[:9]


def arm_geometry(theta, prm: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions (4, 2) and muscle insertion points (9, 2, 2) for drawing only.

    The FMU outputs no joint positions, so the drawing places the links from ``theta`` and
    the FMU's ``L`` parameters, and each straight-line muscle between two points whose
    distance is the length of Eq. (1) (``r``, ``s``, ``w`` of Table 2; the shoulder on the
    origin, the trunk along the x axis). The tests check the drawn end point against the
    FMU's ``x`` and the drawn muscle lengths against an independent model of Eq. (1).
    """
    t1, t2, t3 = theta
    phi = np.cumsum([t1, t2, t3])
    e = np.stack([np.cos(phi), np.sin(phi)], axis=1)  # link directions
    L = [prm[f"L[{i}]"] for i in (1, 2, 3)]
    S = np.zeros(2)
    E = S + L[0] * e[0]
    Wr = E + L[1] * e[1]
    H = Wr + L[2] * e[2]
    ex = np.array([1.0, 0.0])
    # r/s of the elbow and wrist muscles: the short one on the distal link, the long one on
    # the proximal link (Table 2's s7 = 0.22 m exceeds the hand's 0.15 m); lengths are
    # symmetric in r and s, so this choice changes the picture only
    m = np.array([
        [S - prm["r1"] * ex, S + prm["s1"] * e[0]],  # angle pi - th1: + cos th1
        [S + prm["r2"] * ex, S + prm["s2"] * e[0]],  # angle th1: - cos th1
        [E - prm["s3"] * e[0], E + prm["r3"] * e[1]],
        [E - prm["s4"] * e[0], E - prm["r4"] * e[1]],  # behind the elbow (olecranon)
        [S - prm["w51"] * ex, E + prm["w52"] * e[1]],
        [S + prm["w61"] * ex, E - prm["w62"] * e[1]],
        [Wr - prm["s7"] * e[1], Wr + prm["r7"] * e[2]],
        [Wr - prm["s8"] * e[1], Wr - prm["r8"] * e[2]],
        [E - prm["w91"] * e[0], Wr + prm["w92"] * e[2]],
    ])
    return np.array([S, E, Wr, H]), m


def stick_instants(t_end: float) -> list[float]:
    """Instants drawn in the stick figure: dense early, where the arm moves most."""
    return [t for t in (0.0, 0.2, 0.4, 0.7, 1.0, 1.5) if t < t_end] + [t_end]


def plot_stick_figure(run, prm: Mapping[str, float], path: Path, instants: Sequence[float] | None = None) -> Path:
    """The arm (links, joints, nine muscles) at several instants (Figs. 4, 5, 10, 11)."""
    instants = list(instants) if instants is not None else stick_instants(float(run.time[-1]))
    idx = [int(np.clip(round(t / run.dt), 0, len(run.time) - 1)) for t in instants]
    frames = [arm_geometry(run.theta[i], prm) for i in idx]
    pts = np.vstack([np.vstack([j, m.reshape(-1, 2)]) for j, m in frames] + [run.x, run.target[None]])
    lo, hi = pts.min(axis=0) - 0.03, pts.max(axis=0) + 0.03
    ncol = min(4, len(idx))
    nrow = -(-len(idx) // ncol)
    span = hi - lo
    w = 2.6 * span[0] / max(span[0], span[1]) + 0.6
    h = 2.6 * span[1] / max(span[0], span[1]) + 0.7
    fig, axes = plt.subplots(nrow, ncol, figsize=(w * ncol + 1.8, h * nrow + 0.5), sharex=True, sharey=True,
                             constrained_layout=True, squeeze=False)
    for ax in axes.flat[len(idx):]:
        ax.set_visible(False)
    for k, (ax, i, (joints, muscles)) in enumerate(zip(axes.flat, idx, frames)):
        ax.plot(run.x[: i + 1, 0], run.x[: i + 1, 1], color="0.6", lw=0.8)
        for m, (a, b) in enumerate(muscles):
            ax.plot([a[0], b[0]], [a[1], b[1]], color=MUSCLE_COLORS[m], lw=1.1,
                    label=MUSCLE_LABELS[m] if k == 0 else None)
        ax.plot(joints[:, 0], joints[:, 1], "-o", color="black", lw=2.5, ms=3.5)
        ax.plot([-0.12, 0.12], [0, 0], color="0.3", lw=3)  # trunk
        ax.plot(*run.target, marker="x", color="red", ms=8, mew=2)
        ax.set_title(f"t = {run.time[i]:.2f} s", fontsize=9)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    axes[0, 0].set_xlim(lo[0], hi[0])
    axes[0, 0].set_ylim(lo[1], hi[1])
    fig.legend(loc="outside right center", fontsize=7, title="muscle", title_fontsize=8)
    c = run.controller
    fig.suptitle(f"{run.run_id}: k = {c.k:g}, $k_e$ = {fmt_gain(c.ke)}, $\\zeta$ = {c.zeta:g} "
                 "(grey: end-point path, red x: target)", fontsize=10)
    return save_figure(fig, path)


def plot_forces(run, path: Path) -> Path:
    """The nine muscle forces against time (Figs. 22, 23)."""
    fig, ax = plt.subplots(figsize=(7.5, 4.0), constrained_layout=True)
    for m in range(run.F.shape[1]):
        ax.plot(run.time, run.F[:, m], color=MUSCLE_COLORS[m], lw=1.2, label=MUSCLE_LABELS[m])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("muscle force F [N]")
    ax.set_xlim(0, run.time[-1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), title="muscle")
    c = run.controller
    ax.set_title(f"{run.run_id}: muscle forces, k = {c.k:g}, $k_e$ = {fmt_gain(c.ke)}, $\\zeta$ = {c.zeta:g}",
                 fontsize=10)
    return save_figure(fig, path)
