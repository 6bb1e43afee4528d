"""The design card (optimize): trim curves of designs before and after. Arrays in, Figure out."""

from __future__ import annotations

import numpy as np


def design_trim_figure(speeds, curves, *, delta_Ts=None, target_deg=None):
    """Trim angle vs speed for each design, at each ISA offset (the design card's before and
    after). curves: {label: alpha_t (deg), shape (len(delta_Ts), len(speeds)) or
    (len(speeds),)}, NaN where a design does not trim; one line style per design."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    styles = ["--", "-", ":", "-."]
    for k, (label, alpha_deg) in enumerate(curves.items()):
        alpha_deg = np.atleast_2d(alpha_deg)
        offsets = [None] * len(alpha_deg) if delta_Ts is None else list(np.atleast_1d(delta_Ts))
        for i, dT in enumerate(offsets):
            suffix = f", ISA{dT:+g}" if dT is not None and len(offsets) > 1 else ""
            ax.plot(speeds, alpha_deg[i], styles[k % len(styles)], label=f"{label}{suffix}")
    if target_deg is not None:
        ax.axhline(target_deg, color="k", lw=0.8, alpha=0.6, label=f"target {target_deg:g} deg")
    ax.set_xlabel("wind speed (m/s)")
    ax.set_ylabel("trim angle alpha_t (deg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
