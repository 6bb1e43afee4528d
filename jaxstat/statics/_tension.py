"""Aerodynamic forces and the tether tension vector at the confluence point (eqs 3.1-3.7)."""

from __future__ import annotations

import jax.numpy as jnp


def dynamic_pressure(rho, speed):
    """q0 = rho V^2 / 2 (Pa)."""
    return 0.5 * rho * speed**2


def aerodynamic_forces(vehicle, alpha, speed, rho):
    """Lift L, drag D (N) and the nose moment Mn (N m, nose-up positive), eqs 3.3-3.5."""
    CL, CD, Cmn = vehicle.aero.coefficients(alpha)
    qS = dynamic_pressure(rho, speed) * vehicle.envelope.reference_area
    return qS * CL, qS * CD, qS * vehicle.envelope.reference_length * Cmn


def tension(vehicle, alpha, speed, rho):
    """Tether tension T1 (N) and its angle with the horizontal gamma1 (rad), eqs 3.1-3.2.

    alpha: angle of attack (rad); speed: horizontal wind (m/s); rho: air density (kg/m^3).
    gamma1 = atan2(Bg + L - WS, D) is pi/2 at zero wind and stays defined there.
    """
    L, D, _ = aerodynamic_forces(vehicle, alpha, speed, rho)
    vertical = vehicle.gross_lift(rho) + L - vehicle.mass.structural_weight
    T1 = jnp.sqrt(D**2 + vertical**2)
    gamma1 = jnp.arctan2(vertical, D)
    return T1, gamma1
