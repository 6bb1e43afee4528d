"""Chapters 2-3: aerodynamic coefficients, tension at the confluence point, trim and static
stability, the pitching moment and the sensitivity study. Arrays in, Figure out."""

from __future__ import annotations

import numpy as np


def _speed_panels(fig, axes, title):
    """Finish panels over wind speed: axis label, grid, legend, the figure's title."""
    for ax in axes:
        ax.set_xlabel("V (m/s)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def aero_figure(alpha_deg, curves):
    """CL, CD, Cmn vs alpha for several sources (Figs 2.25-2.27).
    curves: {label: (CL, CD, Cmn)}, each over ``alpha_deg``."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for label, values in curves.items():
        for ax, v in zip(axes, values):
            ax.plot(alpha_deg, np.asarray(v), marker=".", label=label)
    for ax, name in zip(axes, ("CL", "CD", "Cmn (about the nose)")):
        ax.set_xlabel("angle of attack (deg)")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    return fig


def tension_figure(speeds, curves, title=""):
    """T1 and gamma1 vs speed for several alpha (Figs 3.2-3.5).
    curves: {alpha_deg: (T1 (N), gamma1 (deg))}, each over ``speeds``."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for a, (T1, g1_deg) in curves.items():
        ax1.plot(speeds, T1, label=f"alpha = {a:g} deg")
        ax2.plot(speeds, g1_deg, label=f"alpha = {a:g} deg")
    ax1.set_ylabel("T1 (N)")
    ax2.set_ylabel("gamma1 (deg)")
    return _speed_panels(fig, (ax1, ax2), title)


def trim_figure(speeds, curves, title=""):
    """Trim angle and dCmg/dalpha vs speed (Figs 3.6-3.7, 3.18-3.19).
    curves: {label: (alpha_t (deg), dCmg/dalpha (per rad))}, each over ``speeds``; a label
    starting with "approximate" is drawn dashed black. The slope is drawn for V > 0 only
    (it is infinite at zero wind)."""
    import matplotlib.pyplot as plt

    speeds = np.asarray(speeds)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for label, (alpha_deg, slope) in curves.items():
        style = ("k--",) if label.startswith("approximate") else ()
        ax1.plot(speeds, alpha_deg, *style, label=label)
        ax2.plot(speeds[speeds > 0], np.asarray(slope)[speeds > 0], *style, label=label)
    ax1.set_ylabel("trim angle alpha_t (deg)")
    ax2.set_ylabel("dCmg/dalpha (per rad)")
    return _speed_panels(fig, (ax1, ax2), title)


def moment_figure(alpha_deg, curves, title=""):
    """Cmg vs alpha at one speed (Figs 3.8-3.9). curves: {label: Cmg over ``alpha_deg``}."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, Cmg in curves.items():
        ax.plot(alpha_deg, Cmg, label=label)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("alpha (deg)")
    ax.set_ylabel("Cmg")
    if title:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig


SENSITIVITY_GROUPS = {
    "CG": ("XG", "ZG"),
    "confluence point": ("XC", "ZC"),
    "CB": ("XB", "ZB"),
    "aerodynamic coefficients": ("CL", "CD", "Cmn"),
}


def sensitivity_figure(speeds, base_deg, dalpha, nominal, perturbed_deg, factor=0.1, groups=SENSITIVITY_GROUPS):
    """Per parameter group: the first-order prediction from the exact derivative beside the
    actual +/-``factor`` result, at each speed (the thesis's Figs 3.10-3.17 redone with
    derivatives).

    base_deg: the nominal trim angle (deg) over ``speeds``; dalpha: {name: d alpha_t / d p
    (rad per unit)}; nominal: {name: p0}; perturbed_deg: {name: (alpha_t (deg) at p0 (1 -
    factor), at p0 (1 + factor))} (``jaxstat.statics.perturbed_trims``, in degrees)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 4), sharey=False)
    for ax, (group, names) in zip(axes, groups.items()):
        for name in names:
            for sign, style in ((+1, "-"), (-1, "--")):
                dp = sign * factor * nominal[name]
                actual = perturbed_deg[name][1 if sign > 0 else 0]
                line, = ax.plot(speeds, actual, style, label=f"{name} x{1 + sign * factor:.1f}")
                ax.plot(speeds, base_deg + np.rad2deg(np.asarray(dalpha[name]) * dp), "o", ms=3,
                        color=line.get_color(), alpha=0.6)
        ax.plot(speeds, base_deg, "k", lw=1, label="nominal")
        ax.set_title(f"{group} (lines: actual, dots: derivative)")
        ax.set_xlabel("V (m/s)")
        ax.set_ylabel("alpha_t (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
