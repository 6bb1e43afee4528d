"""Matplotlib figures; nothing in the library imports this module (the CLI and notebooks do)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import jax  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def aero_comparison(models, alpha_deg):
    """CL, CD, Cmn vs alpha for several sources (Figs 2.25-2.27). models: {label: AbstractAero}."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    a = np.deg2rad(np.asarray(alpha_deg, float))
    for label, model in models.items():
        values = jax.vmap(model.coefficients)(a)
        for ax, v in zip(axes, values):
            ax.plot(alpha_deg, np.asarray(v), marker=".", label=label)
    for ax, name in zip(axes, ("CL", "CD", "Cmn (about the nose)")):
        ax.set_xlabel("angle of attack (deg)")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].legend()
    fig.tight_layout()
    return fig


def tension_curves(vehicle, rho, alphas_deg=(0.0, 5.0, 10.0, 15.0), speeds=np.linspace(0.0, 25.0, 51)):
    """T1 and gamma1 vs speed for several alpha (Figs 3.2-3.5)."""
    from .statics import tension

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    for a in alphas_deg:
        T1, g1 = jax.vmap(lambda V: tension(vehicle, np.deg2rad(a), V, rho))(speeds)
        ax1.plot(speeds, T1, label=f"alpha = {a:g} deg")
        ax2.plot(speeds, np.rad2deg(g1), label=f"alpha = {a:g} deg")
    ax1.set_ylabel("T1 (N)")
    ax2.set_ylabel("gamma1 (deg)")
    for ax in (ax1, ax2):
        ax.set_xlabel("V (m/s)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"{vehicle.name}: tension at the confluence point")
    fig.tight_layout()
    return fig


def trim_curves(vehicle, speeds, delta_Ts=(0.0, 15.0, 30.0), approximate_too=False):
    """Trim angle and dCmg/dalpha vs speed for several temperatures (Figs 3.6-3.7, 3.18-3.19)."""
    from .statics import trim_sweep

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
    res = trim_sweep(vehicle, speeds, np.asarray(delta_Ts, float))
    for i, dT in enumerate(delta_Ts):
        ax1.plot(speeds, np.rad2deg(res.alpha[i]), label=f"ISA{dT:+g}")
        ax2.plot(speeds[speeds > 0], np.asarray(res.dCmg_dalpha[i])[speeds > 0], label=f"ISA{dT:+g}")
    if approximate_too:
        approx = trim_sweep(vehicle, speeds, np.array([15.0]), approximate=True)
        ax1.plot(speeds, np.rad2deg(approx.alpha[0]), "k--", label="approximate, ISA+15")
        ax2.plot(speeds[speeds > 0], np.asarray(approx.dCmg_dalpha[0])[speeds > 0], "k--", label="approximate, ISA+15")
    ax1.set_ylabel("trim angle alpha_t (deg)")
    ax2.set_ylabel("dCmg/dalpha (per rad)")
    for ax in (ax1, ax2):
        ax.set_xlabel("V (m/s)")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle(f"{vehicle.name}: trim and static stability")
    fig.tight_layout()
    return fig


def moment_curves(vehicle, speed, alpha_deg, delta_Ts=(0.0, 15.0, 30.0)):
    """Cmg vs alpha at one speed for several temperatures (Figs 3.8-3.9)."""
    from .statics import moment_coefficient

    fig, ax = plt.subplots(figsize=(6, 4))
    a = np.deg2rad(np.asarray(alpha_deg, float))
    for dT in delta_Ts:
        rho = vehicle.air_density(delta_T=dT)
        ax.plot(alpha_deg, jax.vmap(lambda x: moment_coefficient(vehicle, x, speed, rho))(a), label=f"ISA{dT:+g}")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("alpha (deg)")
    ax.set_ylabel("Cmg")
    ax.set_title(f"V = {speed:g} m/s")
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


def sensitivity_figure(vehicle, delta_T=15.0, speeds=np.linspace(0.0, 25.0, 26), factor=0.1):
    """Per parameter group: the first-order prediction from the exact derivative beside the
    actual +/-10% result, at each speed (the thesis's Figs 3.10-3.17 redone with derivatives)."""
    from .statics import apply_parameters, nominal_parameters, sensitivities, trim_sweep

    rho = vehicle.air_density(delta_T=delta_T)
    p0 = {k: float(v) for k, v in nominal_parameters(vehicle, rho).items()}
    dalpha, _ = sensitivities(vehicle, speeds, delta_T=delta_T)
    base = np.rad2deg(np.asarray(trim_sweep(vehicle, speeds, np.array([delta_T])).alpha[0]))
    fig, axes = plt.subplots(1, len(SENSITIVITY_GROUPS), figsize=(4.2 * len(SENSITIVITY_GROUPS), 4), sharey=False)
    for ax, (group, names) in zip(axes, SENSITIVITY_GROUPS.items()):
        for name in names:
            for sign, style in ((+1, "-"), (-1, "--")):
                dp = sign * factor * p0[name]
                actual = trim_sweep(apply_parameters(vehicle, {name: p0[name] + dp}, rho), speeds, np.array([delta_T]))
                line, = ax.plot(speeds, np.rad2deg(np.asarray(actual.alpha[0])), style,
                                label=f"{name} x{1 + sign * factor:.1f}")
                ax.plot(speeds, base + np.rad2deg(np.asarray(dalpha[name]) * dp), "o", ms=3,
                        color=line.get_color(), alpha=0.6)
        ax.plot(speeds, base, "k", lw=1, label="nominal")
        ax.set_title(f"{group} (lines: actual, dots: derivative)")
        ax.set_xlabel("V (m/s)")
        ax.set_ylabel("alpha_t (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
