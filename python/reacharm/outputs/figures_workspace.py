"""Heat maps of a workspace sweep: settling time and final error over a grid of targets."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .figure_style import fmt_gain, plt, save_figure

__all__ = ["plot_workspace_heatmap", "workspace_settling_time"]


def _edges(lines: Sequence[float], fallback: float) -> np.ndarray:
    """Cell edges around grid lines: half-way between neighbours, half a spacing past the ends."""
    c = np.asarray(lines, dtype=float)
    if len(c) == 1:
        return np.array([c[0] - fallback / 2, c[0] + fallback / 2])
    mid = (c[1:] + c[:-1]) / 2
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def workspace_settling_time(metrics) -> float | None:
    """The time from which both end-point coordinates stay in their bands (None: not settled),
    of a run's :class:`~reacharm.experiments.records.Metrics` (None: a failed run)."""
    if metrics is None:
        return None
    ts = metrics.settling_time_s
    return None if ts.x is None or ts.y is None else max(ts.x, ts.y)


def plot_workspace_heatmap(grid, runs: Sequence[tuple], path: Path, title: str = "", *,
                           start: Sequence[float] | None = None, reach: float | None = None) -> Path:
    """Settling time and final error over a grid of targets, one column per controller setting.

    ``grid`` is a :class:`reacharm.experiments.scenario.TargetGrid`; ``runs`` are ``(RunSpec, Metrics)``
    pairs (metrics None for a failed run). Settling time is the later of the x and y
    settling times (2 % bands); cells whose run did not settle by t_end are hatched, cells
    of failed runs crossed, cells without a target left blank. In both rows, cells whose run
    left the human range of motion (metric ``range_of_motion``: a joint outside [thetaMin,
    thetaMax]) are cross-hatched, and runs with a muscle force above its Fmax carry a triangle;
    the legend says so.
    """
    settings: dict[tuple, list] = {}
    for spec, m in runs:
        if spec.target_name in grid.cells:
            settings.setdefault((spec.k, spec.ke, spec.zeta), []).append((spec, m))
    nx, ny = len(grid.x), len(grid.y)
    spacing = min([abs(b - a) for line in (grid.x, grid.y) for a, b in zip(line, line[1:])] or [0.05])
    xe, ye = _edges(grid.x, spacing), _edges(grid.y, spacing)
    maps = []
    for key, entries in settings.items():
        ts, err = np.full((ny, nx), np.nan), np.full((ny, nx), np.nan)
        unsettled, failed, human = [], [], {"outside": [], "over_Fmax": []}
        for spec, m in entries:
            i, j = grid.cells[spec.target_name]
            if m is None:
                failed.append(spec.target)
                continue
            rom = m.range_of_motion
            for flag, cells in human.items():
                if rom is not None and getattr(rom, flag):
                    cells.append((i, j))
            err[j, i] = max(m.final_error_m * 1e3, 1e-4)
            t = workspace_settling_time(m)
            if t is None:
                unsettled.append((i, j))
            else:
                ts[j, i] = t
        maps.append((key, ts, err, unsettled, failed, human))

    from matplotlib.colors import LogNorm
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, Patch, Rectangle

    # the range-of-motion marks are known only for runs whose FMU declares the human limits
    known = any(m is not None and m.range_of_motion is not None for _, m in runs)

    cols = max(1, len(maps))
    span = (xe[-1] - xe[0], ye[-1] - ye[0])
    w = 3.6 * span[0] / max(span) + 0.8
    h = 3.6 * span[1] / max(span) + 0.8
    fig, axes = plt.subplots(2, cols, figsize=(w * cols + 1.2, 2 * h + 0.6), squeeze=False,
                             sharex=True, sharey=True, constrained_layout=True)
    t_all = np.concatenate([m[1][np.isfinite(m[1])] for m in maps] or [np.zeros(0)])
    e_all = np.concatenate([m[2][np.isfinite(m[2])] for m in maps] or [np.zeros(0)])
    t_lim = (0.0, float(t_all.max()) if t_all.size else 1.0)
    e_lim = (float(e_all.min()), float(e_all.max())) if e_all.size else (1e-3, 1.0)
    if e_lim[1] <= e_lim[0]:
        e_lim = (e_lim[0] / 2, e_lim[0] * 2)
    rows = (("settling time [s]", "viridis", dict(vmin=t_lim[0], vmax=t_lim[1]), 1),
            ("final error |x - x_d| [mm]", "magma_r", dict(norm=LogNorm(*e_lim)), 2))
    for row, (label, cmap, scale, field) in enumerate(rows):
        mesh = None
        for col, entry in enumerate(maps):
            (k, ke, zeta), data, unsettled, failed, human = entry[0], entry[field], entry[3], entry[4], entry[5]
            ax = axes[row, col]
            mesh = ax.pcolormesh(xe, ye, np.ma.masked_invalid(data), cmap=cmap, shading="flat", **scale)
            if row == 0:
                for i, j in unsettled:
                    ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j],
                                           facecolor="0.85", edgecolor="0.4", hatch="///", lw=0.4))
            for i, j in human["outside"]:  # black hatch on white, visible on light and dark cells alike
                for colour, width in (("white", 2.2), ("black", 0.8)):
                    ax.add_patch(Rectangle((xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j], fill=False, lw=0.0,
                                           hatch="xx", hatchcolor=colour, hatch_linewidth=width))
            for i, j in human["over_Fmax"]:
                ax.plot((xe[i] + xe[i + 1]) / 2, (ye[j] + ye[j + 1]) / 2, marker="^", color="white", mec="black",
                        ms=4, mew=0.6, ls="none")
            for point in failed:
                ax.plot(*point, marker="x", color="red", ms=7, mew=2)
            if reach:
                ax.add_patch(Circle((0, 0), reach, fill=False, ls="--", lw=0.8, color="0.4"))
            ax.plot(0, 0, marker="o", color="black", ms=5)
            if start is not None:
                ax.plot(*start, marker="*", color="white", mec="black", ms=12, zorder=5)
            ax.set_aspect("equal")
            ax.set_xlim(xe[0], xe[-1])
            ax.set_ylim(ye[0], ye[-1])
            ax.set_title(f"k = {k:g}, kₑ = {fmt_gain(ke)}, ζ = {zeta:g}", fontsize=9)
            if row == 1:
                ax.set_xlabel("target x [m]")
            if col == 0:
                ax.set_ylabel("target y [m]")
        if mesh is not None:
            fig.colorbar(mesh, ax=axes[row, :], label=label, shrink=0.9)
    handles = [Patch(facecolor="0.85", edgecolor="0.4", hatch="///", lw=0.4, label="not settled by t_end"),
               Line2D([], [], marker="x", color="red", ms=7, mew=2, ls="none", label="run failed"),
               Line2D([], [], marker="*", color="white", mec="black", ms=12, ls="none", label="start"),
               Line2D([], [], ls="--", lw=0.8, color="0.4", label="reach L1 + L2 + L3")]
    if known:
        handles += [Patch(facecolor="0.6", hatch="xx", hatchcolor="black", lw=0.0,
                          label="left the human range of motion (a joint outside [thetaMin, thetaMax])"),
                    Line2D([], [], marker="^", color="white", mec="black", ms=5, mew=0.6, ls="none",
                           label="a muscle force above its Fmax")]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(3, len(handles)), fontsize=7, frameon=False)
    fig.suptitle((f"{title}: " if title else "") + "settling time (later of x and y, 2 % bands) and "
                 "final error over the targets", fontsize=9)
    return save_figure(fig, path)
