"""Figures of a parameter study: Morris mu*-sigma, Sobol' S1/ST with confidence bars, response curves."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from .figures import plt, save_figure

__all__ = ["draw", "plot_morris", "plot_sobol", "plot_curve", "curve_file"]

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


def draw(result, plots: Path) -> list[Path]:
    """Every figure of a complete study into ``plots``; returns the files written."""
    out = [plot_morris(result.indices, plots / "study_morris.png", f"{result.name}: Morris screening"),
           plot_sobol(result.indices, plots / "study_sobol.png")]
    for curve in result.curves:
        out.append(plot_curve(curve, plots / curve_file(curve["parameter"])))
    return [p for p in out if p is not None]
