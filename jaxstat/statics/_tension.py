"""Aerodynamic forces and the tether tension vector at the confluence point (eqs 3.1-3.7)."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from ..cache import LOOP_EMITTERS, cached
from ..errors import InputError
from ._inputs import check_density, check_finite, check_speed, concrete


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
    Concrete input is checked (``InputError``): alpha finite with |alpha| < 90 deg, speed
    finite in [0, MAX_SPEED] m/s, rho finite and positive.
    """
    check_finite(alpha, "alpha", "the angle of attack (rad)")
    if concrete(alpha):
        largest = float(np.max(np.abs(np.asarray(alpha, dtype=float))))
        if not largest < 0.5 * math.pi:
            raise InputError("alpha", f"|alpha| must be below 90 deg (pi/2 rad), got {largest:g} rad")
    check_speed(speed)
    check_density(rho)
    if concrete(vehicle, alpha, speed, rho):  # on the host: one cached program
        return _tension_program(vehicle, *(np.asarray(x, dtype=float) for x in (alpha, speed, rho)))
    return tension_of(vehicle, alpha, speed, rho)


def tension_of(vehicle, alpha, speed, rho):
    """``tension`` without the input checks (for solves that pass their own iterates)."""
    L, D, _ = aerodynamic_forces(vehicle, alpha, speed, rho)
    vertical = vehicle.gross_lift(rho) + L - vehicle.mass.structural_weight
    T1 = jnp.sqrt(D**2 + vertical**2)
    gamma1 = jnp.arctan2(vertical, D)
    return T1, gamma1


_tension_program = cached(tension_of, name="tension", compiler_options=LOOP_EMITTERS)
