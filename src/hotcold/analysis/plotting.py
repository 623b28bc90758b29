"""Matplotlib helpers (Agg backend, PNG output) shared by the analyses."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["heatmap", "save"]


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
) -> Figure:
    """A light-is-low heatmap of ``values`` (rows x cols); X where ``invalid`` is True."""
    values = np.asarray(values, dtype=float)
    fig, ax = plt.subplots(
        figsize=(max(6.0, 0.42 * len(col_labels) + 2), 0.32 * len(row_labels) + 2)
    )
    shown = np.ma.masked_invalid(
        np.where(invalid, np.nan, values) if invalid is not None else values
    )
    im = ax.imshow(shown, cmap="Blues", aspect="auto")
    fig.colorbar(im, ax=ax)
    ax.set_xticks(range(len(col_labels)), col_labels, fontsize=7)
    ax.set_yticks(range(len(row_labels)), [str(r) for r in row_labels], fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if annotate:
        vmax = float(np.nanmax(shown)) if shown.count() else 1.0
        for i in range(values.shape[0]):
            for j in range(values.shape[1]):
                if invalid is not None and invalid[i, j]:
                    ax.text(j, i, "X", ha="center", va="center", fontsize=6, color="red")
                elif np.isfinite(values[i, j]):
                    color = "white" if values[i, j] > 0.6 * vmax else "black"
                    ax.text(
                        j,
                        i,
                        fmt.format(values[i, j]),
                        ha="center",
                        va="center",
                        fontsize=4.5,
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
