"""Polygonal approximations of the tether (thesis §3.4.2, eqs 3.36-3.41).

The tether of length l is cut into N straight elements (N static). Starting from the
tension T1 and angle gamma1 at the confluence point, each element's balance (eqs 3.36-3.37)
gives the tension and angle at its lower end; the element takes the wind speed and air
density at the altitude of its upper end (the confluence point's for the first).

PA-2 (eqs 3.40-3.41) lays each element at its upper angle, delta_n = gamma_n: explicit.
PA-1 (eqs 3.38-3.39) lays it at the mean angle, delta_n = (gamma_n + gamma_n+1)/2: implicit
in gamma_n+1, solved per element by a fixed number of Newton iterations (no gradient through
them) followed by one differentiable Newton step, which carries the exact implicit derivative.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._common import CableSolution, check_elements, check_top, normal_drag_per_length
from .profiles import AbstractProfile

PA1_NEWTON_ITERATIONS = 6


def _element_step(T, gamma, delta, dl, nd, wc):
    """Eqs 3.36-3.37 with the element at angle delta: (T, gamma) at the lower end."""
    P = nd * jnp.sin(delta) ** 2  # drag per length, normal to the element
    horizontal = T * jnp.cos(gamma) + P * dl * jnp.sin(delta)
    vertical = T * jnp.sin(gamma) - wc * dl - P * dl * jnp.cos(delta)
    return jnp.hypot(horizontal, vertical), jnp.arctan2(vertical, horizontal)


def _assemble(T1, gamma1, Ts, gammas, dxs, dzs):
    T = jnp.concatenate([jnp.atleast_1d(T1), Ts])
    gamma = jnp.concatenate([jnp.atleast_1d(gamma1), gammas])
    # positions relative to the anchor: sum the elements below each node
    x_below = jnp.concatenate([jnp.cumsum(dxs[::-1])[::-1], jnp.zeros(1)])
    z_below = jnp.concatenate([jnp.cumsum(dzs[::-1])[::-1], jnp.zeros(1)])
    return CableSolution(x=x_below, z=z_below, T=T, gamma=gamma)


def pa2(
    T1,
    gamma1,
    *,
    length,
    unit_weight,
    diameter,
    drag_coefficient,
    wind: AbstractProfile,
    density: AbstractProfile,
    top_altitude,
    elements: int = 100,
):
    """Polygonal approximation 2 (eqs 3.40-3.41): each element lies at its upper angle.

    T1 (N), gamma1 (rad): tension and angle at the confluence point; length (m);
    unit_weight wc (N/m); diameter dc (m); wind, density: profiles of altitude; top_altitude:
    altitude MSL of the confluence point (m); elements: N (static).
    """
    dl = length / check_elements(elements)
    T1, gamma1 = check_top(T1, gamma1)

    def step(carry, _):
        T, gamma, altitude = carry
        nd = normal_drag_per_length(density(altitude), wind(altitude), diameter, drag_coefficient)
        T_next, gamma_next = _element_step(T, gamma, gamma, dl, nd, unit_weight)
        dx, dz = dl * jnp.cos(gamma), dl * jnp.sin(gamma)
        return (T_next, gamma_next, altitude - dz), (T_next, gamma_next, dx, dz)

    init = (jnp.asarray(T1, float), jnp.asarray(gamma1, float), jnp.asarray(top_altitude, float))
    _, (Ts, gammas, dxs, dzs) = jax.lax.scan(step, init, None, length=elements)
    return _assemble(T1, gamma1, Ts, gammas, dxs, dzs)


def _pa1_lower_angle(T, gamma, dl, nd, wc):
    """gamma_n+1 of eq 3.38: the root of g - atan2(vertical, horizontal) at delta = (gamma + g)/2."""

    def residual(g, T, gamma, nd):
        return g - _element_step(T, gamma, 0.5 * (gamma + g), dl, nd, wc)[1]

    frozen = jax.lax.stop_gradient((T, gamma, nd))

    def newton(_, g):
        r, dr = jax.jvp(lambda u: residual(u, *frozen), (g,), (jnp.ones_like(g),))
        return g - r / dr

    T0, gamma0, nd0 = frozen
    g = _element_step(T0, gamma0, gamma0, dl, nd0, wc)[1]  # start from PA-2's angle
    g = jax.lax.stop_gradient(jax.lax.fori_loop(0, PA1_NEWTON_ITERATIONS, newton, g))
    # one live Newton step at the converged root: value unchanged, derivative = implicit one
    dr = jax.lax.stop_gradient(jax.jvp(lambda u: residual(u, *frozen), (g,), (jnp.ones_like(g),))[1])
    return g - residual(g, T, gamma, nd) / dr


def pa1(
    T1,
    gamma1,
    *,
    length,
    unit_weight,
    diameter,
    drag_coefficient,
    wind: AbstractProfile,
    density: AbstractProfile,
    top_altitude,
    elements: int = 100,
):
    """Polygonal approximation 1 (eqs 3.38-3.39): each element at the mean of its end angles.

    Same arguments and result as ``pa2``.
    """
    dl = length / check_elements(elements)
    T1, gamma1 = check_top(T1, gamma1)

    def step(carry, _):
        T, gamma, altitude = carry
        nd = normal_drag_per_length(density(altitude), wind(altitude), diameter, drag_coefficient)
        gamma_next = _pa1_lower_angle(T, gamma, dl, nd, unit_weight)
        delta = 0.5 * (gamma + gamma_next)
        T_next, _ = _element_step(T, gamma, delta, dl, nd, unit_weight)  # eq 3.39 (as hypot)
        dx, dz = dl * jnp.cos(delta), dl * jnp.sin(delta)
        return (T_next, gamma_next, altitude - dz), (T_next, gamma_next, dx, dz)

    init = (T1, gamma1, jnp.asarray(top_altitude, float))
    _, (Ts, gammas, dxs, dzs) = jax.lax.scan(step, init, None, length=elements)
    return _assemble(T1, gamma1, Ts, gammas, dxs, dzs)
