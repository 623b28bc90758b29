"""Matplotlib helpers (Agg backend, PNG output) shared by the analyses."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["MAX_ANNOTATED_ROWS", "NO_VALUE_COLOR", "heatmap", "save"]

#: colour of the cells without a value (invalid, or NaN)
NO_VALUE_COLOR = "#f4b6b0"
#: heatmaps with more rows than this are drawn without cell annotations, at a bounded height
MAX_ANNOTATED_ROWS = 60


def heatmap(
    values: np.ndarray,
    row_labels: list[int],
    col_labels: list[str],
    *,
    title: str,
    xlabel: str,
    ylabel: str,
    invalid: np.ndarray | None = None,
    fmt: str = "{:.1f}",
    annotate: bool = True,
    value_label: str = "",
) -> Figure:
    """A light-is-low heatmap of ``values`` (rows x cols); invalid or NaN cells in light red,
    marked X where ``invalid`` is True and the cells are annotated.

    Beyond ``MAX_ANNOTATED_ROWS`` rows the cells are not annotated, the figure's height is
    bounded, only every n-th row is labelled and a span of more than 20x is drawn on a log
    colour scale, so that a whole-range phi scan stays legible.
    """
    values = np.asarray(values, dtype=float)
    many = len(row_labels) > MAX_ANNOTATED_ROWS
    annotate = annotate and not many
    height = 0.32 * len(row_labels) + 2 if not many else 0.32 * MAX_ANNOTATED_ROWS / 2 + 2
    width = max(8.0 if many else 6.0, 0.42 * len(col_labels) + 2)
    fig, ax = plt.subplots(figsize=(width, height))
    shown = np.ma.masked_invalid(
        np.where(invalid, np.nan, values) if invalid is not None else values
    )
    lo = float(shown.min()) if shown.count() else 0.0
    hi = float(shown.max()) if shown.count() else 1.0
    # a whole-range phi scan spans orders of magnitude: a log scale keeps the low values legible
    norm = LogNorm(lo, hi) if many and lo > 0 and hi > 20 * lo else None
    cmap = plt.get_cmap("Blues").with_extremes(bad=NO_VALUE_COLOR)  # invalid or NaN cells
    im = ax.imshow(shown, cmap=cmap, aspect="auto", norm=norm)
    label = value_label + (" (log scale)" if norm is not None else "")
    fig.colorbar(im, ax=ax, label=label)
    ax.set_xticks(range(len(col_labels)), col_labels, fontsize=7)
    every = -(-len(row_labels) // (MAX_ANNOTATED_ROWS // 2)) if many else 1
    ticks = list(range(0, len(row_labels), every))
    ax.set_yticks(ticks, [str(row_labels[i]) for i in ticks], fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if annotate:
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                if invalid is not None and invalid[i, j]:
                    ax.text(j, i, "X", ha="center", va="center", fontsize=6, color="red")
                elif np.isfinite(values[i, j]):
                    # light text on the dark end of the colour scale, as the scale is drawn
                    color = "white" if float(im.norm(values[i, j])) > 0.55 else "black"
                    ax.text(
                        j,
                        i,
                        fmt.format(values[i, j]),
                        ha="center",
                        va="center",
                        fontsize=6,
                        color=color,
                    )
    fig.tight_layout()
    return fig


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as PNG to ``path`` (parents created), close it and return the path."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, format="png")
    plt.close(fig)
    return path
