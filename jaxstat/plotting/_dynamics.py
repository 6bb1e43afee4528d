"""Chapter 5: a nonlinear run in the thesis's sets (Figs 5.3-5.7): velocities, rates, Euler
angles, CM position and confluence-point tension. Arrays in, Figure out."""

from __future__ import annotations

import numpy as np


def trajectory_figure(outputs, title=None):
    """A 5 x 3 grid of the time histories in ``outputs`` (a dict of arrays with
    jaxstat.dynamics.OUTPUT_KEYS, several runs allowed as a list of dicts with a 'label')."""
    import matplotlib.pyplot as plt

    runs = outputs if isinstance(outputs, (list, tuple)) else [outputs]
    rows = [
        [("U_ms", "Ub (m/s)"), ("V_ms", "Vb (m/s)"), ("W_ms", "Wb (m/s)")],
        [("P_degs", "Pb (deg/s)"), ("Q_degs", "Qb (deg/s)"), ("R_degs", "Rb (deg/s)")],
        [("roll_deg", "Phi (deg)"), ("pitch_deg", "Theta (deg)"), ("yaw_deg", "Psi (deg)")],
        [("x_m", "xe (m)"), ("y_m", "ye (m)"), ("height_m", "height (m)")],
        [("tension_N", "FT (N)"), None, None],
    ]
    fig, axes = plt.subplots(5, 3, figsize=(12, 13), sharex=True)
    for r, row in enumerate(rows):
        for c, item in enumerate(row):
            ax = axes[r, c]
            if item is None:
                ax.axis("off")
                continue
            key, label = item
            for run in runs:
                ax.plot(np.asarray(run["t_s"]), np.asarray(run[key]), lw=1.0, label=run.get("label"))
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    axes[4, 0].set_xlabel("t (s)")
    for c in (1, 2):  # the last row has one panel: label the time axis above the empty ones
        axes[3, c].tick_params(labelbottom=True)
        axes[3, c].set_xlabel("t (s)")
    if any(run.get("label") for run in runs):
        axes[4, 0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
