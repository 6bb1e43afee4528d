"""Chapter 4: root loci, damping and frequency over speed, disturbance responses. Arrays
in, Figure out; a sweep is any object with the arrays ``speeds``, ``longitudinal``,
``lateral`` (a ``jaxstat.linear.Sweep``). The caller passes the labels: the thesis's mode
numbers (``jaxstat.linear.THESIS_MODE_NUMBERS``), the state names (``states_of(family)``)
and their units (``TABLE_UNITS``)."""

from __future__ import annotations

import numpy as np

_TITLES = {
    "us": "Forward velocity", "ws": "Vertical velocity", "qs": "Pitch rate", "xs": "Forward position",
    "zs": "Vertical position", "theta_s": "Pitch angle", "vs": "Side velocity", "ps": "Roll rate",
    "rs": "Yaw rate", "ys": "Side position", "phi_s": "Roll angle", "psi_s": "Yaw angle",
}


def _mode_curves(sweep, family, mode_numbers):
    """(label, eigenvalue column) per mode of a tracked sweep: the +Im member of each pair
    that starts complex, plus its partner where it has become real (modes 1a, 1b)."""
    lam = np.asarray(getattr(sweep, family))
    numbers = mode_numbers[family]
    curves = []
    for j in range(0, 6, 2):
        first, second = lam[:, j], lam[:, j + 1]
        if np.any(first.imag < 0):
            first, second = second, first
        real = np.abs(second.imag) < 1e-12
        if np.any(real) and np.any(np.abs(first.imag) < 1e-12):
            curves.append((f"mode {numbers[j]}a", first))
            curves.append((f"mode {numbers[j]}b", np.where(real, second, np.nan)))
        else:
            curves.append((f"mode {numbers[j]}", first))
    return curves


def root_locus_figure(sweep, mode_numbers, marked_speeds=()):
    """Root loci (eta, omega) of both families over a tracked ``Sweep`` (Figs 4.9, 4.12),
    with the ``marked_speeds`` (m/s) shown as dots. mode_numbers: {family: the mode number of
    each eigenvalue column} (the thesis's, valid for a sweep that starts below the
    longitudinal split, ~14.4 m/s for the test aerostat)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    speeds = np.asarray(sweep.speeds)
    for ax, name in zip(axes, ("longitudinal", "lateral")):
        for k, (label, lam) in enumerate(_mode_curves(sweep, name, mode_numbers)):
            ax.plot(lam.real, np.abs(lam.imag), lw=1.4, color=f"C{k}", label=label)
        lam = np.asarray(getattr(sweep, name))
        for V in marked_speeds:
            i = int(np.argmin(np.abs(speeds - V)))
            ax.plot(lam[i].real, np.abs(lam[i].imag), "k.", ms=6)
            j = int(np.argmax(np.abs(lam[i].imag)))
            ax.annotate(f"{speeds[i]:g} m/s", (lam[i, j].real, abs(lam[i, j].imag)), fontsize=7)
        ax.set_xlabel("eta (1/s)")
        ax.set_ylabel("omega (rad/s)")
        ax.set_title(f"{name} root locus, {speeds[0]:g}-{speeds[-1]:g} m/s")
        ax.axvline(0.0, color="k", lw=0.5)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def damping_frequency_figure(sweep, mode_numbers):
    """Damping parameter eta and circular frequency omega vs speed (Figs 4.7-4.8, 4.10-4.11);
    mode_numbers as ``root_locus_figure``."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    speeds = np.asarray(sweep.speeds)
    for col, name in enumerate(("longitudinal", "lateral")):
        for k, (label, lam) in enumerate(_mode_curves(sweep, name, mode_numbers)):
            axes[0, col].plot(speeds, lam.real, lw=1.4, color=f"C{k}", label=label)
            axes[1, col].plot(speeds, np.abs(lam.imag), lw=1.4, color=f"C{k}", label=label)
        axes[0, col].set_title(name)
        axes[0, col].set_ylabel("eta (1/s)")
        axes[1, col].set_ylabel("omega (rad/s)")
        axes[1, col].set_xlabel("wind speed (m/s)")
        axes[0, col].legend(fontsize=8)
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return fig


def response_figure(t, x, states, units, title=""):
    """Six panels of a disturbance response (Figs 4.13-4.26): x (len(t), 6) in table units,
    its columns the ``states`` (names, e.g. ``jaxstat.linear.states_of(family)``) in
    ``units`` ({name: unit})."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5))
    for ax, name, col in zip(axes.ravel(), states, np.asarray(x).T):
        ax.plot(np.asarray(t), col, lw=1.2)
        ax.set_title(f"{_TITLES[name]} ({units[name]})", fontsize=9)
        ax.set_xlabel("t (s)", fontsize=8)
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


