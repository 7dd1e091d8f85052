"""Figures of ``reacharm stability``: pole maps with time constants, and E(t), V(t)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..experiments.stability_runs import StabilityEntry
from .figure_style import plt, save_figure

__all__ = ["plot_poles", "plot_energy"]


def plot_poles(entries: Sequence[StabilityEntry], path: Path, title: str = "") -> Path:
    """Pole map (symlog real axis) and slowest decay rates: averaged and branch linearisations
    against the nonlinear run, the reported one marked."""
    ok = [e.to_dict() for e in entries if e.status == "ok"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.6, 1]})
    colors = plt.get_cmap("viridis")(np.linspace(0, 0.9, max(len(ok), 1)))
    for e, col in zip(ok, colors):
        lam = np.array([complex(*p) for p in e["eigenvalues"]])
        sm = [md["self_motion"] for md in e["modes"]]
        keep = ~np.array(sm)
        ax.plot(lam.real[keep], lam.imag[keep], "x", color=col, ms=7, mew=1.6, label=e["id"])
        if any(sm):
            z = lam[np.array(sm)]
            ax.plot(z.real, z.imag, "o", mfc="none", color=col, ms=11, mew=1.4)
    ax.plot([], [], "o", mfc="none", color="k", label="self-motion (null(J))")
    ax.axvline(0.0, color="r", lw=0.8)
    ax.set_xscale("symlog", linthresh=0.1)
    ax.set_xlim(right=1.0)
    ax.set_xlabel("Re $\\lambda$ [1/s] (symlog)")
    ax.set_ylabel("Im $\\lambda$ [rad/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{title} closed-loop poles at the equilibria", fontsize=10)
    ids = [e["id"] for e in ok]
    pos = np.arange(len(ok))
    vals = [[e["comparison"]["linear_rate_per_s"] for e in ok],
            [e["comparison"]["branch_rate_per_s"] for e in ok],
            [e["comparison"]["nonlinear_rate_per_s"] for e in ok]]
    for j, (v, lab) in enumerate(zip(vals, ("linear, averaged (c = 1.25/b)", "linear, branch of the decay window",
                                            "nonlinear run |x - x_d|"))):
        bx.bar(pos + (j - 1) * 0.27, [np.nan if a is None else a for a in v], 0.27, label=lab)
    for p, e in zip(pos, ok):  # which linear rate the analysis reports for the run
        off = -0.27 if e["prediction"]["model"] == "averaged" else 0.0
        bx.plot(p + off, 0, "k^", ms=5)
    bx.plot([], [], "k^", ms=5, label="reported prediction")
    bx.set_xticks(pos, ids, rotation=30, ha="right", fontsize=7)
    bx.set_ylabel("slowest decay rate [1/s]")
    bx.grid(alpha=0.3, axis="y")
    bx.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_energy(entries: Sequence[StabilityEntry], path: Path, title: str = "") -> Path:
    """E(t) (Eq. 19) and V(t) (Eq. 29) of every analysed run, log scale."""
    ok = [e for e in entries if e.series is not None]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for e in ok:
        s = e.series
        axes[0].semilogy(s["time"], np.maximum(s["E"], 1e-300), lw=1, label=e.run_id)
        axes[1].semilogy(s["time"], np.maximum(s["V"], 1e-300), lw=1,
                         label=f"{e.run_id} (beta {e.analysis['monitors']['beta']:.3g})")
    for ax, name in zip(axes, ("E(t), Eq. (19)", "V(t), Eq. (29)")):
        ax.set_xlabel("time [s]")
        ax.set_title(f"{title} {name}", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("[J]")
    fig.tight_layout()
    return save_figure(fig, path)
