"""What every figure module draws with: the matplotlib backend, the resolution, the PNG writer,
fixed-margin panel grids, curve thinning and gain labels (:mod:`.figures`, :mod:`.figures_run`,
:mod:`.figures_workspace`, :mod:`.figures_stability` import it; it imports none of them)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["DPI", "plt", "save_figure", "thin", "grid_figure", "fmt_gain"]

DPI = 100


def save_figure(fig, path: Path) -> Path:
    """Write ``fig`` as PNG to ``path`` and close it.

    zlib level 1: our line plots compress nearly as well as at PIL's default level 6, which
    took a fifth of a figure's time.
    """
    path = Path(path)
    fig.savefig(path, dpi=DPI, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    return path


def thin(n: int, most: int = 1500) -> slice:
    """A slice keeping at most about ``most`` of ``n`` samples: a curve drawn 3 to 5 inches
    wide shows no more, and drawing 8,000 points per curve is most of a figure's time."""
    return slice(None, None, max(1, -(-n // most)))


def grid_figure(n_cols: int, n_rows: int = 1, panel=(4.6, 3.6), *, left=0.8, right=0.25, top=0.75,
                bottom=0.55, wspace=0.8, hspace=0.75, sharex=False, sharey=False):
    """A figure of ``n_rows`` x ``n_cols`` panels with a fixed layout (margins in inches).

    matplotlib's constrained layout measured every label of every panel at each save and took
    most of the drawing time; fixed margins do not.
    """
    w = left + right + n_cols * panel[0] + (n_cols - 1) * wspace
    h = top + bottom + n_rows * panel[1] + (n_rows - 1) * hspace
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(w, h), squeeze=False, sharex=sharex, sharey=sharey)
    fig.subplots_adjust(left=left / w, right=1 - right / w, bottom=bottom / h, top=1 - top / h,
                        wspace=wspace / panel[0], hspace=hspace / panel[1])
    return fig, axes


def fmt_gain(v) -> str:
    """A gain for a label: the number, or 'vec' for a 9-vector ke."""
    return f"{v:g}" if not isinstance(v, tuple) else "vec"
