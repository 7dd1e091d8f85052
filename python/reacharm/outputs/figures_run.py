"""Per-run figures: the arm and its nine muscles at several instants (Figs. 4, 5, 10, 11,
20, 21) and the muscle forces against time (Figs. 22, 23).

Both are drawn once per run, many times per worker, always with the same layout: each
process builds the figure, its axes, legend and artists once and, for every run, only
sets the new data, limits and title before saving it (:func:`clear` closes them). That
halves the figures' cost, most of which is matplotlib building and laying out artists;
the image is the one a fresh figure would give (tests/test_runner.py checks it).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import SimpleNamespace
from pathlib import Path

import numpy as np

from .figure_style import DPI, fmt_gain, grid_figure, plt, thin

__all__ = ["MUSCLE_LABELS", "MUSCLE_COLORS", "stick_instants", "plot_stick_figure", "plot_forces", "clear"]

MUSCLE_LABELS = (
    "1 shoulder flexor", "2 shoulder extensor", "3 elbow flexor", "4 elbow extensor",
    "5 bi-art. flexor", "6 bi-art. extensor", "7 wrist flexor", "8 wrist extensor",
    "9 bi-art. elbow-wrist",
)
MUSCLE_COLORS = plt.get_cmap("tab10").colors[:9]


# the figures this process reuses, by kind (see the module's docstring)
_REUSED: dict[str, SimpleNamespace] = {}
_STICK_PANEL = 4.4  # inches: the stick figure's square panel


def clear() -> None:
    """Close the figures this process keeps for reuse (the next run builds them again)."""
    for t in _REUSED.values():
        plt.close(t.fig)
    _REUSED.clear()


def _reused(kind: str, build: Callable[[], SimpleNamespace]) -> SimpleNamespace:
    t = _REUSED.get(kind)
    if t is None:
        t = _REUSED[kind] = build()
    return t


def _save(fig, path: Path) -> Path:
    path = Path(path)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})
    return path


def stick_instants(t_end: float) -> list[float]:
    """Instants drawn in the stick figure: dense early, where the arm moves most."""
    return [t for t in (0.0, 0.2, 0.4, 0.7, 1.0, 1.5) if t < t_end] + [t_end]


def _stick_template() -> SimpleNamespace:
    from matplotlib.collections import LineCollection

    fig, axes = grid_figure(1, 1, (_STICK_PANEL, _STICK_PANEL), left=0.7, right=2.0, top=0.6, bottom=0.55)
    ax = axes[0, 0]
    t = SimpleNamespace(fig=fig, ax=ax, postures=[], labels=[])
    t.path = ax.plot([], [], color="tab:blue", lw=1.0, alpha=0.7, label="end-point path")[0]
    _postures(t, len(stick_instants(10.0)))
    t.muscles = [ax.add_collection(LineCollection([], colors=MUSCLE_COLORS, linewidths=1.1, linestyles=style))
                 for style in ("--", "-")]
    ax.plot([-0.12, 0.12], [0, 0], color="0.3", lw=3)  # trunk
    t.target = ax.plot([], [], marker="x", color="red", ms=9, mew=2)[0]
    ax.set_aspect("equal")  # the panel is square; the axes box shrinks to the span's shape
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    handles = [plt.Line2D([], [], color=c, lw=1.1) for c in MUSCLE_COLORS]
    fig.legend(handles, MUSCLE_LABELS, loc="center right", fontsize=7,
               title="muscle (dashed: start,\nsolid: end)", title_fontsize=7)
    return t


def _postures(t: SimpleNamespace, n: int) -> None:
    """At least ``n`` posture lines with their time labels."""
    while len(t.postures) < n:
        t.postures.append(t.ax.plot([], [], "-o", lw=2.2, ms=3)[0])
        t.labels.append(t.ax.annotate("", (0.0, 0.0), textcoords="offset points", xytext=(4, 2), fontsize=6))


def plot_stick_figure(run, path: Path, instants: Sequence[float] | None = None) -> Path:
    """The arm at several instants on one stroboscopic panel, as in Figs. 4, 5, 10, 11: links
    from light to dark grey as time goes on, the nine muscles of the first and the last
    posture in colour, the end-point path and the target.

    The joint positions and the muscles' attachment points are the FMU's outputs
    ``joints``, ``origin`` and ``insertion`` logged along the run (the run must log them).
    """
    instants = list(instants) if instants is not None else stick_instants(float(run.time[-1]))
    idx = [int(np.clip(round(t / run.dt), 0, len(run.time) - 1)) for t in instants]
    joints, origin, insertion = run["joints"], run["origin"], run["insertion"]
    pts = np.vstack([joints[idx].reshape(-1, 2), origin[idx].reshape(-1, 2), insertion[idx].reshape(-1, 2),
                     run.x, run.target[None]])
    lo, hi = pts.min(axis=0) - 0.03, pts.max(axis=0) + 0.03
    t = _reused("stick", _stick_template)
    _postures(t, len(idx))
    k = thin(len(run.time), 800)
    t.path.set_data(run.x[k, 0], run.x[k, 1])
    shades = np.linspace(0.8, 0.0, len(idx))
    for n, (line, label) in enumerate(zip(t.postures, t.labels)):
        shown = n < len(idx)
        line.set_visible(shown)
        label.set_visible(shown)
        if shown:
            i, grey = idx[n], str(shades[n])
            line.set_data(joints[i, :, 0], joints[i, :, 1])
            line.set_color(grey)
            label.xy = tuple(joints[i, -1])
            label.set_text(f"{run.time[i]:.2f} s")
            label.set_color(grey)
    for collection, i in zip(t.muscles, (idx[0], idx[-1])):
        collection.set_segments(np.stack([origin[i], insertion[i]], axis=1))
    t.target.set_data([run.target[0]], [run.target[1]])
    t.ax.set_xlim(lo[0], hi[0])
    t.ax.set_ylim(lo[1], hi[1])
    c = run.controller
    t.ax.set_title(f"{run.run_id}\nk = {c.k:g}, kₑ = {fmt_gain(c.ke)}, ζ = {c.zeta:g}; the arm at "
                   f"{', '.join(f'{run.time[i]:.1f}' for i in idx)} s", fontsize=9)
    return _save(t.fig, path)


def _forces_template() -> SimpleNamespace:
    fig, axes = grid_figure(1, 1, (5.4, 3.0), left=0.8, right=1.9, top=0.45, bottom=0.55)
    ax = axes[0, 0]
    lines = [ax.plot([], [], color=MUSCLE_COLORS[m], lw=1.2, label=MUSCLE_LABELS[m])[0]
             for m in range(len(MUSCLE_LABELS))]
    ax.set_xlabel("time [s]")
    ax.set_ylabel("muscle force F [N]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5), title="muscle")
    return SimpleNamespace(fig=fig, ax=ax, lines=lines)


def plot_forces(run, path: Path) -> Path:
    """The nine muscle forces against time (Figs. 22, 23)."""
    t = _reused("forces", _forces_template)
    k = thin(len(run.time))
    for m, line in enumerate(t.lines):
        line.set_data(run.time[k], run.F[k, m])
    t.ax.relim()
    t.ax.autoscale_view(scalex=False)
    t.ax.set_xlim(0, run.time[-1])
    c = run.controller
    t.ax.set_title(f"{run.run_id}: muscle forces, k = {c.k:g}, kₑ = {fmt_gain(c.ke)}, ζ = {c.zeta:g}",
                   fontsize=10)
    return _save(t.fig, path)
