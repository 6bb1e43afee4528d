"""Chapter 3.4: the tether's shape, tension and angle. Arrays in, Figure out."""

from __future__ import annotations

import numpy as np


def cable_figure(x, z, T, gamma, length, title=""):
    """Shape z(x), tension T/T1 and angle gamma/gamma1 along the tether, nodes from the
    confluence point (index 0) to the anchor; ``length`` (m) scales the axes."""
    import matplotlib.pyplot as plt

    x, z, T, g = (np.asarray(a) for a in (x, z, T, gamma))
    lc = np.linspace(1.0, 0.0, x.size)  # arc length from the anchor, / l
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.8))
    ax[0].plot(x / length, z / length)
    ax[0].set(xlabel="x/l", ylabel="z/l", title="shape")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[1].plot(lc, T / T[0])
    ax[1].set(xlabel="lc/l", ylabel="T/T1", title="tension")
    ax[2].plot(lc, g / g[0])
    ax[2].set(xlabel="lc/l", ylabel="gamma/gamma1", title="angle")
    for a in ax:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
