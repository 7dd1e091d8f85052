"""Figures of a parameter study: Morris mu*-sigma, Sobol' S1/ST with confidence bars, response curves."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .figures import plt, save_figure

__all__ = ["draw", "plot_morris", "plot_sobol", "plot_curve", "plot_region", "curve_file"]

_COLS = 3


def curve_file(parameter: str) -> str:
    """The file name of a parameter's response curves (``theta0[3]`` -> ``study_curve_theta0_3.png``)."""
    return "study_curve_" + re.sub(r"[^A-Za-z0-9_.-]+", "_", parameter).strip("_") + ".png"


def _panels(n: int, width: float = 4.2, height: float = 3.2):
    cols = min(_COLS, n)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _computed(indices: dict, method: str) -> dict:
    return {k: v for k, v in indices.items() if v.get("method") == method and "parameters" in v}


def plot_morris(indices: dict, path: Path, title: str = "") -> Path | None:
    """mu* against sigma per response, each parameter a labelled point with its mu* confidence bar."""
    entries = _computed(indices, "morris")
    if not entries:
        return None
    fig, axes = _panels(len(entries))
    for ax, (response, e) in zip(axes, entries.items()):
        for name, v in e["parameters"].items():
            ax.errorbar(v["mu_star"], v["sigma"], xerr=v["mu_star_conf"], fmt="o", capsize=3)
            ax.annotate(name, (v["mu_star"], v["sigma"]), textcoords="offset points", xytext=(4, 4), fontsize=8)
        top = max(max(v["mu_star"] + v["mu_star_conf"], v["sigma"]) for v in e["parameters"].values()) or 1.0
        ax.plot([0, top], [0, top], color="0.7", lw=0.8, ls="--")  # sigma = mu*: effects as varied as large
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.set_xlabel("mu* (mean |elementary effect|)")
        ax.set_ylabel("sigma")
        ax.set_title(response, fontsize=8)
    fig.suptitle(title or "Morris screening")
    fig.tight_layout()
    return save_figure(fig, path)


def plot_sobol(indices: dict, path: Path, title: str = "") -> Path | None:
    """First-order S1 and total ST indices per parameter with their confidence bars, per response."""
    entries = _computed(indices, "sobol")
    if not entries:
        return None
    fig, axes = _panels(len(entries))
    for ax, (response, e) in zip(axes, entries.items()):
        names = list(e["parameters"])
        x = np.arange(len(names))
        for off, key, label in ((-0.2, "S1", "S1"), (0.2, "ST", "ST")):
            vals = [e["parameters"][n][key] for n in names]
            conf = [e["parameters"][n][f"{key}_conf"] for n in names]
            ax.bar(x + off, vals, 0.38, yerr=conf, capsize=3, label=label)
        ax.axhline(0, color="0.5", lw=0.8)
        ax.set_xticks(x, names, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("index")
        ax.set_title(response, fontsize=8)
        ax.legend(fontsize=7)
    fig.suptitle(title or f"Sobol' indices ({round(100 * next(iter(entries.values()))['confidence_level'])} % "
                          "confidence bars)")
    fig.tight_layout()
    return save_figure(fig, path)


def _series(values):
    return np.array([np.nan if v is None else float(v) for v in values])


def plot_curve(curve: dict, path: Path, title: str = "") -> Path | None:
    """One parameter's response curves: a panel per analysed metric (one line per run), per check
    (its limits drawn) and per comparison (its threshold, factor x the smallest compared value)."""
    lines = curve["lines"]
    if not lines or len(curve["x"]) < 2:
        return None
    groups: dict[str, list[dict]] = {}
    for line in lines:
        key = line["response"].rpartition(".")[2] if line["kind"] == "analysed" else line["source"]
        groups.setdefault(key, []).append(line)
    fig, axes = _panels(len(groups))
    x = np.asarray(curve["x"])
    unit = f" [{curve['unit']}]" if curve["unit"] else ""
    for ax, (key, group) in zip(axes, groups.items()):
        for line in group:
            y = _series(line["values"])
            label = line["run"] if "run" in line else line["response"].rpartition(".")[0]
            (h,) = ax.plot(x, y, "o-", ms=3, label=label)
            if line["kind"] == "analysed" and any(line["censored"]):
                c = np.array(line["censored"], dtype=bool)
                ax.plot(x[c], y[c], "x", color=h.get_color(), ms=7, label=f"{label}: not settled (at t_end)")
            if line["kind"] == "check":
                for bound in ("min", "max"):
                    if line[bound] is not None:
                        ax.axhline(line[bound], color="C3", ls="--", lw=1)
                ax.set_title(f"{key}: limit dashed" + (f"\n{line['claim']}" if line["claim"] else ""), fontsize=7)
            elif line["kind"] == "comparison":
                ax.plot(x, _series(line["threshold"]), "--", color=h.get_color(),
                        label=f"threshold: {line['factor']:g} x min of {len(line['than'])} run(s)")
                ok = np.array([p is True for p in line["passed"]])
                if ok.any():
                    ax.plot(x[ok], y[ok], "s", mfc="none", mec="C2", ms=8, label="claim holds")
                ax.set_title(f"{key}: {line['metric']}" + (f"\n{line['claim']}" if line["claim"] else ""),
                             fontsize=7)
            else:
                ax.set_title(key, fontsize=8)
        ax.set_xlabel(curve["parameter"] + unit)
        ax.legend(fontsize=6)
    fixed = ", ".join(f"{k} = {v:g}" for k, v in curve["fixed"].items())
    fig.suptitle(title or f"response to {curve['parameter']}" + (f" ({fixed})" if fixed else ""), fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_region(region: dict | None, path: Path, title: str = "") -> Path | None:
    """A grid over two parameters: one panel per check or comparison, green where it holds, red
    where it does not, grey where the sample failed."""
    if not region or not region["holds"]:
        return None
    from matplotlib.colors import ListedColormap

    fig, axes = _panels(len(region["holds"]))
    x, y = np.asarray(region["x_values"]), np.asarray(region["y_values"])
    for ax, (source, holds) in zip(axes, region["holds"].items()):
        grid = np.array([[np.nan if v is None else float(v) for v in line] for line in holds])
        ax.pcolormesh(_edges(x, region["x_scale"]), _edges(y, region["y_scale"]), grid.T, cmap=ListedColormap(["#d9534f", "#5cb85c"]), vmin=0, vmax=1,
                      edgecolors="white", linewidth=0.5)
        ax.set_facecolor("0.8")  # failed samples (NaN) are not drawn
        ax.set_xscale(region["x_scale"])
        ax.set_yscale(region["y_scale"])
        ax.set_xlabel(region["x"])
        ax.set_ylabel(region["y"])
        ax.set_title(f"{source}: holds (green) / not (red)", fontsize=8)
    fig.suptitle(title or "where each claim holds", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def _edges(c: np.ndarray, scale: str) -> np.ndarray:
    """Cell edges around grid values: half-way between neighbours, half a spacing past the ends
    (in log10 of the values on a log scale)."""
    u = np.log10(c) if scale == "log" else c
    mid = (u[1:] + u[:-1]) / 2
    e = np.concatenate([[u[0] - (mid[0] - u[0])], mid, [u[-1] + (u[-1] - mid[-1])]])
    return np.power(10.0, e) if scale == "log" else e


def draw(result, plots: Path) -> list[Path]:
    """Every figure of a complete study into ``plots``; returns the files written."""
    out = [plot_morris(result.indices, plots / "study_morris.png", f"{result.name}: Morris screening"),
           plot_sobol(result.indices, plots / "study_sobol.png")]
    for curve in result.curves:
        out.append(plot_curve(curve, plots / curve_file(curve["parameter"])))
    out.append(plot_region(result.region, plots / "study_region.png", f"{result.name}: where each claim holds"))
    return [p for p in out if p is not None]
