"""The design sweep's heat map (the figure of ``jaxstat sweep``)."""

from __future__ import annotations

import numpy as np


def sweep_heatmap_figure(x, y, values, *, xlabel, ylabel, label, title=None):
    """A heat map of ``values`` (len(x), len(y)) over the grid of x (the horizontal axis) and
    y (the vertical axis); NaN cells (no trim, no operating point) are left blank.
    With one axis only, pass y=None and values of shape (len(x),): a line."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    x = np.asarray(x, float)
    values = np.asarray(values, float)
    if y is None:
        ax.plot(x, values, marker="o")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(label)
    else:
        y = np.asarray(y, float)
        mesh = ax.pcolormesh(x, y, np.ma.masked_invalid(values).T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return fig


__all__ = ["sweep_heatmap_figure"]
