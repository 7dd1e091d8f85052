"""Our results drawn in the layout of the paper's figures (Figs. 2-27), for the reproduction report.

One function per kind of paper figure; each takes plain arrays (what the result files and the
FMU give, see :mod:`reacharm.outputs.reproduction`) and writes one small PNG:

    force_velocity        Fig. 2        F against the shortening velocity, Eq. (12), several abar
    saturation            Fig. 3        the muscle's applied input against abar
    stick_figure          Figs. 4, 5, 10, 11, 20, 21   the arm and its muscles, stroboscopic
    paths                 Figs. 6, 12, 24, 25          end-point paths of several runs
    curves                Figs. 7-9, 13-15, 22, 23, 26, 27   signals against time, one panel
    ellipses_on_path      Figs. 17, 18  damping ellipses (Eq. 41-42) along the path
    ellipse_schematic     Fig. 16       one ellipse at the end point: F_D for |xdot| <= 1
    spring_damper         Fig. 19       the virtual spring-damper between end point and target

The figures are small (about 5 x 4 in at 100 dpi, palette PNG) so that the report, which links
them, stays well under 3 MB.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

__all__ = ["force_velocity", "saturation", "stick_figure", "paths", "curves", "ellipses_on_path",
           "ellipse_schematic", "spring_damper", "save", "MUSCLE_COLORS", "DPI"]

DPI = 100
SIZE = (5.4, 4.0)
MUSCLE_COLORS = plt.get_cmap("tab10").colors[:9]
MUSCLES = ("1 sh. flexor", "2 sh. extensor", "3 elb. flexor", "4 elb. extensor", "5 bi-art. flexor",
           "6 bi-art. extensor", "7 wrist flexor", "8 wrist extensor", "9 bi-art. elb.-wrist")


def save(fig, path: Path) -> Path:
    """PNG with a 256-colour palette (a third of the RGBA size); closes the figure."""
    from PIL import Image

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    plt.close(fig)
    Image.fromarray(rgba).convert("RGB").quantize(colors=256, method=Image.Quantize.FASTOCTREE).save(path)
    return path


def _figure(size=SIZE):
    fig, ax = plt.subplots(figsize=size, dpi=DPI)
    return fig, ax


def _thin(n: int, most: int = 800) -> slice:
    return slice(None, None, max(1, -(-n // most)))


def _finish(fig, ax, title: str, legend: bool = True, loc: str = "best"):
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=7, loc=loc, framealpha=0.85)
    # fixed margins (inches): tight_layout measured every label again and took a third of the time
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=0.8 / w, right=1 - 0.2 / w, bottom=0.55 / h, top=1 - 0.62 / h)


# ---------------------------------------------------------------------- Figs. 2, 3: the muscle
def force_velocity(path, vm, abar, F, b: float, title: str) -> Path:
    """Fig. 2: F against the shortening velocity vm (positive = shortening), one curve per abar;
    the lengthening branch (vm < 0, c = 2.25/b) left of 0, the shortening branch (c = 0.25/b) right."""
    fig, ax = _figure()
    cmap = plt.get_cmap("viridis")
    for i, a in enumerate(abar):
        ax.plot(vm, F[i], color=cmap(0.9 * i / max(1, len(abar) - 1)), lw=1.5, label=f"$\\bar\\alpha$ = {a:g} N")
    ax.axvline(0.0, color="0.3", lw=0.8)
    ax.axvspan(vm.min(), 0.0, color="0.92", zorder=0)
    ax.text(0.02, 0.04, "lengthening\n$c = 2.25/b$", transform=ax.transAxes, fontsize=7)
    ax.text(0.75, 0.85, "shortening\n$c = 0.25/b$", transform=ax.transAxes, fontsize=7)
    ax.set_xlabel(f"shortening velocity $v_m$ [m/s]   ($b = 0.9\\,l_0$ = {b:.3f} m/s)")
    ax.set_ylabel("muscle force F [N]")
    _finish(fig, ax, title, loc="upper center")
    return save(fig, path)


def saturation(path, abar, applied, title: str) -> Path:
    """Fig. 3: the input abar against what the muscle applies (its force at rest)."""
    fig, ax = _figure((4.6, 3.6))
    ax.plot(abar, applied, lw=2.0, label="FMU: muscle force at rest")
    ax.plot(abar, abar, ":", color="0.5", lw=1.0, label="no saturation")
    ax.set_xlabel("control input $\\bar\\alpha$ [N]")
    ax.set_ylabel("applied input $\\max(0, \\bar\\alpha)$ [N]")
    _finish(fig, ax, title, loc="upper left")
    return save(fig, path)


# ---------------------------------------------------------------------- stick figures
def stick_figure(path, x, target, snapshots: Sequence[dict], title: str) -> Path:
    """Figs. 4, 5, 10, 11, 20, 21: the arm at several instants, light to dark, the muscles of the
    first and last posture in colour, the end-point path and the target.

    ``snapshots``: dicts with ``time`` (s), ``joints`` (4, 2), ``origin`` and ``insertion``
    (9, 2), all from the FMU at the run's logged joint angles.
    """
    fig, ax = _figure((5.0, 4.6))
    k = _thin(len(x))
    ax.plot(x[k, 0], x[k, 1], color="tab:blue", lw=1.0, alpha=0.8, label="end-point path")
    shades = np.linspace(0.8, 0.0, len(snapshots))
    for snap, g in zip(snapshots, shades):
        j = snap["joints"]
        ax.plot(j[:, 0], j[:, 1], "-o", color=str(g), lw=2.0, ms=2.5)
        ax.annotate(f"{snap['time']:.1f} s", j[-1], textcoords="offset points", xytext=(3, 2), fontsize=6,
                    color=str(g))
    for snap, style in ((snapshots[0], "--"), (snapshots[-1], "-")):
        ax.add_collection(LineCollection(np.stack([snap["origin"], snap["insertion"]], axis=1),
                                         colors=MUSCLE_COLORS, linewidths=1.0, linestyles=style))
    ax.plot([-0.12, 0.12], [0.0, 0.0], color="0.3", lw=3)
    ax.plot(*target, "rx", ms=8, mew=2, label="target")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _finish(fig, ax, title + "\n(muscles dashed at the start, solid at the end)", loc="lower left")
    return save(fig, path)


# ---------------------------------------------------------------------- sweeps
def _colors(n):
    cmap = plt.get_cmap("viridis")
    return [cmap(0.9 * i / max(1, n - 1)) for i in range(n)]


def paths(path, runs: Sequence[tuple[str, np.ndarray]], start, targets: dict[str, Sequence[float]], title: str,
          *, line: bool = True) -> Path:
    """Figs. 6, 12, 24, 25: end-point paths (label, x) from ``start``, with the targets and the
    straight lines to them."""
    fig, ax = _figure((5.0, 4.4))
    colors = plt.get_cmap("tab10").colors if len(runs) > 6 else _colors(len(runs))
    for (label, x), col in zip(runs, colors):
        k = _thin(len(x))
        ax.plot(x[k, 0], x[k, 1], color=col, lw=1.3, label=label)
    for name, t in targets.items():
        if line:
            ax.plot([start[0], t[0]], [start[1], t[1]], color="0.75", lw=0.8, zorder=0)
        ax.plot(*t, "rx", ms=7, mew=1.6)
        if len(targets) > 1:
            ax.annotate(name, t, textcoords="offset points", xytext=(4, 4), fontsize=8, color="red")
    ax.plot(*start, "ko", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _finish(fig, ax, title + "\n(grey: straight line start-target)", loc="best")
    return save(fig, path)


def curves(path, runs: Sequence[tuple[str, np.ndarray, np.ndarray]], ylabel: str, title: str, *,
           hline: float | None = None, marks: Sequence[float | None] | None = None, colors=None,
           legend_title: str | None = None) -> Path:
    """Figs. 7-9, 13-15, 22, 23, 26, 27: ``(label, time, y)`` curves in one panel; ``hline`` a
    reference (the target coordinate), ``marks`` a time per curve marked with a dot (settling)."""
    fig, ax = _figure()
    if colors is None:
        colors = plt.get_cmap("tab10").colors if len(runs) > 6 else _colors(len(runs))
    for i, ((label, t, y), col) in enumerate(zip(runs, colors)):
        k = _thin(len(t))
        ax.plot(t[k], y[k], color=col, lw=1.2, label=label)
        if marks is not None and marks[i] is not None:
            ax.plot(marks[i], np.interp(marks[i], t, y), "o", color=col, ms=4)
    if hline is not None:
        ax.axhline(hline, color="red", lw=0.8, ls="--")
    ax.set_xlim(0.0, max(float(t[-1]) for _, t, _ in runs))
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    _finish(fig, ax, title, legend=False)
    ax.legend(fontsize=7, loc="best", ncol=2 if len(runs) > 6 else 1, title=legend_title, title_fontsize=7)
    return save(fig, path)


# ---------------------------------------------------------------------- damping ellipsoid
def _picks(x, n: int) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
    if s[-1] == 0.0:
        return np.array([0])
    return np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], n)).clip(0, len(x) - 1))


def ellipses_on_path(path, x, major, minor, angle_rad, target, title: str, *, n: int = 12,
                     scale: float | None = None) -> float:
    """Figs. 17, 18: the path with ``n`` damping ellipses evenly spaced along it and the shoulder.

    ``scale`` (m per N s/m) draws the axis lengths; default: the largest drawn major semi-axis
    is 8 % of the path's extent. Returns the scale, so a second figure can share it.
    """
    picks = _picks(x, n)
    if scale is None:
        extent = max(float(np.ptp(x[:, 0])), float(np.ptp(x[:, 1])), 0.05)
        scale = 0.08 * extent / float(np.max(major[picks]))
    fig, ax = _figure((5.0, 4.4))
    ax.plot(x[:, 0], x[:, 1], color="tab:blue", lw=1.0)
    for i in picks:
        ax.add_patch(Ellipse(tuple(x[i]), 2 * scale * major[i], 2 * scale * minor[i],
                             angle=float(np.degrees(angle_rad[i])), fill=False, color="tab:blue", lw=0.9))
        ax.plot([x[i, 0], 0.0], [x[i, 1], 0.0], color="0.85", lw=0.5, zorder=0)
    ax.plot([0.0], [0.0], "ks", ms=6)
    ax.annotate("shoulder", (0.0, 0.0), textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax.plot(*target, "rx", ms=8, mew=2)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _finish(fig, ax, title + f"\n(drawn {scale * 1e3:.3g} mm per N s/m; grey: line to the shoulder)", legend=False)
    save(fig, path)
    return scale


def ellipse_schematic(path, joints, D, title: str) -> Path:
    """Fig. 16: the arm and the damping force F_D = -D xdot for every |xdot| = 1 (Eq. 40-42)."""
    fig, ax = _figure((4.8, 4.4))
    ax.plot(joints[:, 0], joints[:, 1], "-o", color="0.2", lw=2.2, ms=3)
    ax.plot([-0.12, 0.12], [0.0, 0.0], color="0.3", lw=3)
    x = joints[-1]
    w, v = np.linalg.eigh(0.5 * (D + D.T))
    scale = 0.12 / w[-1]
    phi = np.linspace(0, 2 * np.pi, 200)
    u = np.stack([np.cos(phi), np.sin(phi)])
    FD = -(D @ u)
    ax.plot(x[0] + scale * FD[0], x[1] + scale * FD[1], color="tab:red", lw=1.5,
            label="$F_D = -D\\dot{x}$, $|\\dot{x}| = 1$ (Eq. 42)")
    for k, name in ((1, "long"), (0, "short")):
        a = scale * w[k] * v[:, k]
        ax.plot([x[0] - a[0], x[0] + a[0]], [x[1] - a[1], x[1] + a[1]], color="tab:red", lw=0.8, ls=":")
        ax.annotate(f"{name} axis {w[k]:.2g} N s/m", x + a, fontsize=7, color="tab:red")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _finish(fig, ax, title, loc="lower left")
    return save(fig, path)


def spring_damper(path, joints, target, title: str) -> Path:
    """Fig. 19: the arm with a virtual spring and a virtual damper from its end point to the target."""
    fig, ax = _figure((4.8, 4.4))
    ax.plot(joints[:, 0], joints[:, 1], "-o", color="0.2", lw=2.2, ms=3)
    ax.plot([-0.12, 0.12], [0.0, 0.0], color="0.3", lw=3)
    x, t = np.asarray(joints[-1]), np.asarray(target, dtype=float)
    d = t - x
    n = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    off = 0.025 * n
    s = np.linspace(0.0, 1.0, 120)
    zig = 0.012 * np.sign(np.sin(2 * np.pi * 8 * np.clip((s - 0.2) / 0.6, 0, 1))) * ((s > 0.2) & (s < 0.8))
    spring = x + off + s[:, None] * d + zig[:, None] * n
    ax.plot(spring[:, 0], spring[:, 1], color="tab:green", lw=1.2, label="virtual spring k")
    # dashpot beside the spring: rod with a piston at a, cylinder from c to e around it
    x0, t0 = x - off, t - off
    a, c, e = x0 + 0.45 * d, x0 + 0.40 * d, x0 + 0.62 * d
    w = 0.015 * n
    purple = dict(color="tab:purple", lw=1.2)
    ax.plot(*np.stack([x0, a]).T, **purple, label="virtual damper $\\zeta\\sqrt{k}$")
    ax.plot(*np.stack([a + 0.7 * w, a - 0.7 * w]).T, color="tab:purple", lw=2.2)
    ax.plot(*np.stack([c + w, e + w, e - w, c - w]).T, **purple)
    ax.plot(*np.stack([e, t0]).T, **purple)
    for p in (x, t):  # yokes joining spring and damper to the end point and to the target
        ax.plot(*np.stack([p + off, p - off]).T, color="0.3", lw=1.5)
    ax.plot(*t, "rx", ms=8, mew=2, label="desired point $x_d$")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _finish(fig, ax, title, loc="lower left")
    return save(fig, path)
