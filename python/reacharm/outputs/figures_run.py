"""Per-run figures: the arm and its nine muscles at several instants (Figs. 4, 5, 10, 11,
20, 21) and the muscle forces against time (Figs. 22, 23)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .figures import fmt_gain, grid_figure, plt, save_figure, thin

__all__ = ["MUSCLE_LABELS", "MUSCLE_COLORS", "stick_instants", "plot_stick_figure", "plot_forces"]

MUSCLE_LABELS = (
    "1 shoulder flexor", "2 shoulder extensor", "3 elbow flexor", "4 elbow extensor",
    "5 bi-art. flexor", "6 bi-art. extensor", "7 wrist flexor", "8 wrist extensor",
    "9 bi-art. elbow-wrist",
)
MUSCLE_COLORS = plt.get_cmap("tab10").colors[:9]


def stick_instants(t_end: float) -> list[float]:
    """Instants drawn in the stick figure: dense early, where the arm moves most."""
    return [t for t in (0.0, 0.2, 0.4, 0.7, 1.0, 1.5) if t < t_end] + [t_end]


def plot_stick_figure(run, path: Path, instants: Sequence[float] | None = None) -> Path:
    """The arm at several instants on one stroboscopic panel, as in Figs. 4, 5, 10, 11: links
    from light to dark grey as time goes on, the nine muscles of the first and the last
    posture in colour, the end-point path and the target.

    The joint positions and the muscles' attachment points are the FMU's outputs
    ``joints``, ``origin`` and ``insertion`` logged along the run (the run must log them).
    """
    from matplotlib.collections import LineCollection

    instants = list(instants) if instants is not None else stick_instants(float(run.time[-1]))
    idx = [int(np.clip(round(t / run.dt), 0, len(run.time) - 1)) for t in instants]
    joints, origin, insertion = run["joints"], run["origin"], run["insertion"]
    pts = np.vstack([joints[idx].reshape(-1, 2), origin[idx].reshape(-1, 2), insertion[idx].reshape(-1, 2),
                     run.x, run.target[None]])
    lo, hi = pts.min(axis=0) - 0.03, pts.max(axis=0) + 0.03
    span = hi - lo
    panel = (4.4 * span[0] / max(span), 4.4 * span[1] / max(span))
    fig, axes = grid_figure(1, 1, panel, left=0.7, right=2.0, top=0.6, bottom=0.55)
    ax = axes[0, 0]
    k = thin(len(run.time), 800)
    ax.plot(run.x[k, 0], run.x[k, 1], color="tab:blue", lw=1.0, alpha=0.7, label="end-point path")
    shades = np.linspace(0.8, 0.0, len(idx))
    for n, (i, g) in enumerate(zip(idx, shades)):
        ax.plot(joints[i, :, 0], joints[i, :, 1], "-o", color=str(g), lw=2.2, ms=3)
        ax.annotate(f"{run.time[i]:.2f} s", joints[i, -1], textcoords="offset points", xytext=(4, 2),
                    fontsize=6, color=str(g))
    for i, style in ((idx[0], "--"), (idx[-1], "-")):
        ax.add_collection(LineCollection(np.stack([origin[i], insertion[i]], axis=1), colors=MUSCLE_COLORS,
                                         linewidths=1.1, linestyles=style))
    ax.plot([-0.12, 0.12], [0, 0], color="0.3", lw=3)  # trunk
    ax.plot(*run.target, marker="x", color="red", ms=9, mew=2)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    handles = [plt.Line2D([], [], color=c, lw=1.1) for c in MUSCLE_COLORS]
    fig.legend(handles, MUSCLE_LABELS, loc="center right", fontsize=7,
               title="muscle (dashed: start,\nsolid: end)", title_fontsize=7)
    c = run.controller
    ax.set_title(f"{run.run_id}\nk = {c.k:g}, $k_e$ = {fmt_gain(c.ke)}, $\\zeta$ = {c.zeta:g}; the arm at "
                 f"{', '.join(f'{run.time[i]:.1f}' for i in idx)} s", fontsize=9)
    return save_figure(fig, path)


def plot_forces(run, path: Path) -> Path:
    """The nine muscle forces against time (Figs. 22, 23)."""
    fig, axes = grid_figure(1, 1, (5.4, 3.0), left=0.8, right=1.9, top=0.45, bottom=0.55)
    ax = axes[0, 0]
    k = thin(len(run.time))
    for m in range(run.F.shape[1]):
        ax.plot(run.time[k], run.F[k, m], color=MUSCLE_COLORS[m], lw=1.2, label=MUSCLE_LABELS[m])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("muscle force F [N]")
    ax.set_xlim(0, run.time[-1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), title="muscle")
    c = run.controller
    ax.set_title(f"{run.run_id}: muscle forces, k = {c.k:g}, $k_e$ = {fmt_gain(c.ke)}, $\\zeta$ = {c.zeta:g}",
                 fontsize=10)
    return save_figure(fig, path)
