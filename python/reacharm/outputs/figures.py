"""PNG figures of a scenario's runs, after the paper's Figs. 4-27.

Sweep figures (one panel per (k, zeta) pair, one curve per run): end-point paths
(Figs. 6, 12, 24, 25), speed profiles (Figs. 7, 13, 26, 27), x and y transients
(Figs. 8, 9, 14, 15) and the dynamic damping ellipsoids on the paths (Figs. 17, 18).
Per-run figures are in :mod:`.figures_run` (stick figures, muscle forces), the heat maps
of workspace sweeps in :mod:`.figures_workspace`. :func:`draw_scenario` draws every figure
of a scenario result.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from . import figures_run, figures_workspace
from .figure_style import fmt_gain, grid_figure, plt, save_figure, thin

__all__ = ["plot_paths", "plot_speeds", "plot_transients", "plot_on_path", "plot_ellipsoids", "draw_run",
           "figure_jobs", "draw", "draw_scenario"]


def _panels(runs) -> list[tuple[str, list]]:
    """Group runs by (k, zeta): one panel each."""
    groups: dict[tuple, list] = {}
    for r in runs:
        groups.setdefault((r.controller.k, r.controller.zeta), []).append(r)
    return [(f"k = {k:g}, ζ = {z:g}", rs) for (k, z), rs in groups.items()]


def _styles(runs) -> list[tuple[str, tuple, str]]:
    """(label, colour, linestyle) per run: colour by ke when ke varies, else by target."""
    kes = sorted({r.controller.ke for r in runs}, key=lambda v: (isinstance(v, tuple), v))
    targets = list(dict.fromkeys((r.target_name or r.run_id) for r in runs))
    by_ke = len(kes) > 1
    ke_cmap = plt.get_cmap("viridis")
    lines = ("-", "--", ":", "-.")
    out = []
    for r in runs:
        tname = (r.target_name or r.run_id)
        ti = targets.index(tname)
        if by_ke:
            ci = kes.index(r.controller.ke)
            color = ke_cmap(ci / max(1, len(kes) - 1) * 0.9)
            label = f"kₑ = {fmt_gain(r.controller.ke)}" + (f" ({tname})" if len(targets) > 1 else "")
            ls = lines[ti % len(lines)]
        else:
            color = plt.get_cmap("tab10")(ti % 10)
            label = tname if len(targets) > 1 else f"kₑ = {fmt_gain(r.controller.ke)}"
            ls = "-"
        out.append((label, color, ls))
    return out


def _mark_targets(ax, runs):
    done = set()
    for r in runs:
        tname = r.target_name
        if tname in done:
            continue
        done.add(tname)
        ax.plot(*r.target, marker="x", color="red", markersize=9, mew=2, zorder=5)
        ax.annotate(tname, r.target, textcoords="offset points", xytext=(5, 5), color="red", fontsize=8)
    x0 = runs[0].x[0]
    ax.plot(*x0, marker="o", color="black", markersize=6, zorder=5)
    ax.annotate("start", x0, textcoords="offset points", xytext=(5, -12), fontsize=8)


def _figure(n_panels, rows=1, size=(5.2, 4.2)):
    return grid_figure(n_panels, rows, (size[0] - 0.9, size[1] - 0.9))


def _legend(ax, n, loc="upper right"):
    # a fixed corner: loc="best" tries every position against every point of every curve
    ax.legend(fontsize=7 if n > 8 else 8, ncol=2 if n > 8 else 1, loc=loc, framealpha=0.8)


def plot_paths(runs, path: Path, title: str = "") -> Path:
    """End-point paths of a sweep with start, targets and straight lines (Figs. 6, 12, 24)."""
    panels = _panels(runs)
    fig, axes = _figure(len(panels))
    for ax, (ptitle, rs) in zip(axes[0], panels):
        for r, (label, color, ls) in zip(rs, _styles(rs)):
            ax.plot([r.x[0, 0], r.target[0]], [r.x[0, 1], r.target[1]], color="0.8", lw=0.8, zorder=1)
            k = thin(len(r.time))
            ax.plot(r.x[k, 0], r.x[k, 1], color=color, ls=ls, lw=1.4, label=label)
        _mark_targets(ax, rs)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(ptitle, fontsize=10)
        ax.grid(alpha=0.3)
        _legend(ax, len(rs))
    fig.suptitle((f"{title}: " if title else "") + "end-point paths\n(grey: straight line to the target)",
                 fontsize=10)
    return save_figure(fig, path)


def plot_speeds(runs, path: Path, title: str = "") -> Path:
    """End-point speed |v| against time (Figs. 7, 13, 26, 27)."""
    panels = _panels(runs)
    fig, axes = _figure(len(panels), size=(5.6, 3.8))
    for ax, (ptitle, rs) in zip(axes[0], panels):
        for r, (label, color, ls) in zip(rs, _styles(rs)):
            k = thin(len(r.time))
            ax.plot(r.time[k], r.speed[k], color=color, ls=ls, lw=1.3, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("end-point speed |v| [m/s]")
        ax.set_title(ptitle, fontsize=10)
        ax.set_xlim(0, rs[0].time[-1])
        ax.grid(alpha=0.3)
        _legend(ax, len(rs))
    fig.suptitle((f"{title}: " if title else "") + "end-point speed", fontsize=10)
    return save_figure(fig, path)


def plot_transients(runs, path: Path, title: str = "", settling: Mapping | None = None) -> Path:
    """x(t) and y(t) of the end point with the targets (Figs. 8, 9, 14, 15).

    ``settling`` maps run ids to their :class:`~reacharm.experiments.records.Metrics`; settling
    times are then marked with dots.
    """
    panels = _panels(runs)
    fig, axes = _figure(len(panels), rows=2, size=(5.6, 3.3))
    for col, (ptitle, rs) in enumerate(panels):
        for row, (axis, name) in enumerate(((0, "x"), (1, "y"))):
            ax = axes[row, col]
            for r, (label, color, ls) in zip(rs, _styles(rs)):
                k = thin(len(r.time))
                ax.plot(r.time[k], r.x[k, axis], color=color, ls=ls, lw=1.3, label=label)
                ax.axhline(r.target[axis], color="red", lw=0.7, ls="--")
                m = settling.get(r.run_id) if settling else None
                ts = getattr(m.settling_time_s, name) if m is not None else None
                if ts is not None:
                    ax.plot(ts, np.interp(ts, r.time, r.x[:, axis]), "o", color=color, ms=4)
            ax.set_xlabel("time [s]")
            ax.set_ylabel(f"end-point {name} [m]")
            ax.set_xlim(0, rs[0].time[-1])
            ax.set_title(f"{name}(t), {ptitle}", fontsize=10)
            ax.grid(alpha=0.3)
            if row == 0:
                _legend(ax, len(rs))
    fig.suptitle((f"{title}: " if title else "") + "end-point transients\n"
                 "(red dashed: target; dots: settling time, band max(2 %, 1 mm))", fontsize=10)
    return save_figure(fig, path)


# ---------------------------------------------------------------------- damping ellipsoids
def plot_on_path(ax, ell: dict[str, np.ndarray], *, n: int = 12, scale: float | None = None,
                 color="C0", label: str | None = None) -> float:
    """Draw the end-point path and ``n`` damping ellipses on it, evenly spaced along the path.

    ``scale`` (m per N s/m) maps axis lengths to the drawing; by default the largest
    drawn major semi-axis is 6 % of the path's extent. Returns the scale used.
    """
    from matplotlib.patches import Ellipse

    x = ell["x"]
    picks = _picks_along_path(x, n)
    if scale is None:
        extent = max(float(np.ptp(x[:, 0])), float(np.ptp(x[:, 1])), 0.05)
        scale = 0.06 * extent / float(np.max(ell["major"][picks]))
    k = thin(len(x))
    ax.plot(x[k, 0], x[k, 1], color=color, lw=1.0, label=label)
    for i in picks:
        ax.add_patch(Ellipse(tuple(x[i]), 2 * scale * ell["major"][i], 2 * scale * ell["minor"][i],
                             angle=float(np.degrees(ell["angle_rad"][i])), fill=False, color=color,
                             lw=0.9))
    ax.plot(x[picks, 0], x[picks, 1], ".", color=color, ms=3)
    return scale


def _picks_along_path(x, n: int) -> np.ndarray:
    """Sample indices at ``n`` equal steps of arc length (the first and the last included)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
    if s[-1] == 0.0:
        return np.array([0])
    return np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], n)).clip(0, len(x) - 1))


def plot_ellipsoids(ells: dict[str, dict], path, *, targets: dict[str, np.ndarray] | None = None,
                    title: str = "", n: int = 12) -> Path:
    """One panel per run (Figs. 17-18): path, damping ellipses and the shoulder; PNG to ``path``.

    All panels share one scale so their ellipse sizes compare.
    """
    ids = list(ells)
    cols = min(3, len(ids))
    rows = -(-len(ids) // cols)
    fig, axes = grid_figure(cols, rows, (3.8, 3.4), top=0.9, hspace=0.95)
    every = [float(np.max(e["major"])) for e in ells.values()]
    extent = max(max(float(np.ptp(e["x"][:, 0])), float(np.ptp(e["x"][:, 1]))) for e in ells.values())
    scale = 0.1 * max(extent, 0.05) / max(every)
    for ax, rid in zip(axes.flat, ids):
        e = ells[rid]
        plot_on_path(ax, e, n=n, scale=scale)
        ax.plot([0.0], [0.0], "ks", ms=6)
        ax.annotate("shoulder", (0.0, 0.0), textcoords="offset points", xytext=(5, 5), fontsize=8)
        if targets and rid in targets:
            ax.plot(*targets[rid], "r+", ms=10)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{rid}\nmajor axis {np.min(e['major']):.2g}..{np.max(e['major']):.2g} N s/m", fontsize=9)
    for ax in list(axes.flat)[len(ids):]:
        ax.set_visible(False)
    fig.suptitle(f"{title}  dynamic damping ellipsoid D (Eq. 41); "
                 f"drawn scale {scale * 1e3:.3g} mm per N s/m", fontsize=10)
    return save_figure(fig, path)


def draw_run(outcome, outdir: Path) -> list[Path]:
    """The per-run figures of one run (stick figure, muscle forces) into ``outdir``.

    Workers draw these where the run executed (reacharm.outputs.results.WriteRunFiles), so
    that figures are drawn in parallel like the runs.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if outcome.error is not None or outcome.result is None:
        return []
    files = []
    if "joints" in outcome.result:  # the run logged the arm's geometry (the runs of reacharm run do)
        files.append(figures_run.plot_stick_figure(outcome.result, outdir / f"stick_{outcome.spec.run_id}.png"))
    files.append(figures_run.plot_forces(outcome.result, outdir / f"forces_{outcome.spec.run_id}.png"))
    return files


def figure_jobs(result, outdir: Path, *, per_run: bool = True) -> list[tuple]:
    """The figures of a :class:`~reacharm.experiments.sweep.ScenarioResult`, not drawn yet:
    ``(function, args, kwargs)`` each, independent of one another (any process may draw any
    of them), the most expensive first.

    A grid of targets gets the workspace heat map; other scenarios the sweep figures (paths,
    speed, transients: they need each run's ``x`` and ``v`` only), the ellipsoids where they
    were computed, and with ``per_run`` the figures of :func:`draw_run`; the scenario's
    ``plots`` field says which runs get their own figures and which are ellipsoid panels.
    """
    from ..engines import arm_reach

    scenario = result.scenario
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if scenario.grid is not None:
        prm = {**result.parameter_defaults, **scenario.parameters}
        return [(figures_workspace.plot_workspace_heatmap,
                 (scenario.grid, [(o.spec, o.metrics) for o in result.runs], outdir / "workspace.png", scenario.name),
                 {"start": result.start, "reach": arm_reach(prm) if "L[1]" in prm else None})]
    ok = [o for o in result.runs if o.error is None and o.result is not None]
    if not ok:
        return []
    runs = [o.result for o in ok]
    jobs = []
    panels = [o for o in ok if o.ellipsoid is not None and scenario.plotted("ellipsoids", o.spec)]
    if panels:
        jobs.append((plot_ellipsoids, ({o.spec.run_id: o.ellipsoid for o in panels}, outdir / "ellipsoids.png"),
                     {"targets": {o.spec.run_id: np.asarray(o.spec.target) for o in panels}, "title": scenario.name}))
    jobs += [
        (plot_transients, (runs, outdir / "transients.png", scenario.name, {o.spec.run_id: o.metrics for o in ok}), {}),
        (plot_paths, (runs, outdir / "paths.png", scenario.name), {}),
        (plot_speeds, (runs, outdir / "speed.png", scenario.name), {}),
    ]
    if per_run:
        jobs += [(draw_run, (o, outdir), {}) for o in ok if scenario.plotted("runs", o.spec)]
    return jobs


def draw(job) -> list[Path]:
    """Draw one of :func:`figure_jobs`; the files written."""
    fn, args, kwargs = job
    out = fn(*args, **kwargs)
    return list(out) if isinstance(out, list) else [out]


def draw_scenario(result, outdir: Path, *, per_run: bool = True) -> list[Path]:
    """Every figure of :func:`figure_jobs`, drawn here, one after the other."""
    return [f for job in figure_jobs(result, outdir, per_run=per_run) for f in draw(job)]
