"""Sizing (``jaxstat-optimize size``): the constraint margins at the sized design and the
augmented Lagrangian's convergence. Arrays in, Figure out."""

from __future__ import annotations

import numpy as np


def sizing_figure(names, margins, active, objective_history, violation_history, *, objective_label="objective"):
    """Left: each constraint's relative margin to its limit (>= 0 satisfied, 0 at the limit),
    active constraints (at their limit) in red. Right: the objective and the
    largest violation after each multiplier update."""
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    margins = np.asarray(margins, dtype=float)
    active = np.asarray(active, dtype=bool)
    y = np.arange(len(names))
    colours = ["tab:red" if a else "tab:blue" for a in active]
    ax.barh(y, margins, color=colours, alpha=0.8)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, [f"{n}{' (active)' if a else ''}" for n, a in zip(names, active)], fontsize=8)
    ax.set_xlabel("relative margin to the limit (>= 0 satisfied)")
    ax.grid(alpha=0.3, axis="x")
    k = np.arange(1, len(objective_history) + 1)
    bx.plot(k, objective_history, "o-", color="tab:blue", label=objective_label)
    bx.set_xlabel("multiplier update")
    bx.set_ylabel(objective_label)
    cx = bx.twinx()
    cx.semilogy(k, np.maximum(np.asarray(violation_history, dtype=float), 1e-16), "s--", color="tab:red",
                label="largest violation")
    cx.set_ylabel("largest scaled violation")
    bx.grid(alpha=0.3)
    lines = bx.get_lines() + cx.get_lines()
    bx.legend(lines, [ln.get_label() for ln in lines], fontsize=8)
    fig.tight_layout()
    return fig
