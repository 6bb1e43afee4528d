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

from ._common import (
    CableSolution,
    check_elements,
    check_profile,
    check_tether,
    top_arrays,
    check_top_host,
    check_number,
    finish,
    inputs_ok,
    node_result,
    normal_drag_per_length,
    table_coverage_error,
)
from .profiles import AbstractProfile

PA1_NEWTON_ITERATIONS = 6


def _element_step(T, gamma, delta, dl, nd, wc):
    """Eqs 3.36-3.37 with the element at angle delta: (T, gamma) at the lower end."""
    P = nd * jnp.sin(delta) ** 2  # drag per length, normal to the element
    horizontal = T * jnp.cos(gamma) + P * dl * jnp.sin(delta)
    vertical = T * jnp.sin(gamma) - wc * dl - P * dl * jnp.cos(delta)
    return jnp.hypot(horizontal, vertical), jnp.arctan2(vertical, horizontal)


def _check(T1, gamma1, length, unit_weight, diameter, drag_coefficient, wind, density, top_altitude, elements):
    """The host checks of the polygonal methods' inputs (InputError; traced values pass)."""
    elements = check_elements(elements)
    check_top_host(T1, gamma1)
    check_tether(length, unit_weight, diameter, drag_coefficient)
    check_profile("wind", wind, "wind")
    check_profile("density", density, "density")
    check_number("top_altitude", top_altitude, what="the altitude of the confluence point", unit="m MSL")
    return elements


def _assemble(T1, gamma1, Ts, gammas, dxs, dzs, speeds, densities, *, length, unit_weight, diameter,
              drag_coefficient, wind, density, top_altitude, throw):
    T = jnp.concatenate([jnp.atleast_1d(T1), Ts])
    gamma = jnp.concatenate([jnp.atleast_1d(gamma1), gammas])
    # positions relative to the anchor: sum the elements below each node
    x_below = jnp.concatenate([jnp.cumsum(dxs[::-1])[::-1], jnp.zeros(1)])
    z_below = jnp.concatenate([jnp.cumsum(dzs[::-1])[::-1], jnp.zeros(1)])
    top_altitude = jnp.asarray(top_altitude, float)
    altitudes = top_altitude - z_below[0] + z_below  # of the nodes, m MSL
    ok = inputs_ok(T1=T1, gamma1=gamma1, length=length, unit_weight=unit_weight, diameter=diameter,
                   drag_coefficient=drag_coefficient, wind_speeds=speeds, densities=densities,
                   top_altitude=top_altitude)
    covered = jnp.all(wind.covers(altitudes)) & jnp.all(density.covers(altitudes))
    result = node_result(ok, covered, T, gamma, x_below, z_below)
    solution = CableSolution(x=x_below, z=z_below, T=T, gamma=gamma, result=result)
    anchor = getattr(wind, "anchor_altitude", 0.0)

    def coverage():
        return table_coverage_error("wind", wind, altitudes[-1] - anchor, altitudes[0] - anchor)

    return finish(solution, throw, coverage=coverage)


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
    throw: bool = True,
):
    """Polygonal approximation 2 (eqs 3.40-3.41): each element lies at its upper angle.

    T1 (N), gamma1 (rad): tension and angle at the confluence point; length (m);
    unit_weight wc (N/m); diameter dc (m); wind, density: profiles of altitude; top_altitude:
    altitude MSL of the confluence point (m); elements: N (static).

    Concrete inputs out of range raise InputError naming the argument (T1 > 0, 0 < gamma1 <= 90
    deg, length, unit_weight, diameter, drag_coefficient > 0, wind speeds >= 0, densities > 0,
    all finite). The solution's ``result`` (``CableResults``) says whether it is a tether: a
    tether that folds back below -90 deg before the anchor, a non-finite number, a wind table
    that does not cover the tether, or (traced) an input out of range is not. With ``throw``
    such a result raises (on the host: InputError for the table, SolveError otherwise; under
    jit: an error_if); with ``throw=False`` read ``result`` (vmap, grad, the optimiser).
    """
    elements = _check(T1, gamma1, length, unit_weight, diameter, drag_coefficient, wind, density, top_altitude,
                      elements)
    dl = length / elements
    T1, gamma1 = top_arrays(T1, gamma1)

    def step(carry, _):
        T, gamma, altitude = carry
        rho, V = density(altitude), wind(altitude)
        nd = normal_drag_per_length(rho, V, diameter, drag_coefficient)
        T_next, gamma_next = _element_step(T, gamma, gamma, dl, nd, unit_weight)
        dx, dz = dl * jnp.cos(gamma), dl * jnp.sin(gamma)
        return (T_next, gamma_next, altitude - dz), (T_next, gamma_next, dx, dz, V, rho)

    init = (jnp.asarray(T1, float), jnp.asarray(gamma1, float), jnp.asarray(top_altitude, float))
    _, (Ts, gammas, dxs, dzs, Vs, rhos) = jax.lax.scan(step, init, None, length=elements)
    return _assemble(T1, gamma1, Ts, gammas, dxs, dzs, Vs, rhos, length=length, unit_weight=unit_weight,
                     diameter=diameter, drag_coefficient=drag_coefficient, wind=wind, density=density,
                     top_altitude=top_altitude, throw=throw)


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
    throw: bool = True,
):
    """Polygonal approximation 1 (eqs 3.38-3.39): each element at the mean of its end angles.

    Same arguments, checks and result as ``pa2``.
    """
    elements = _check(T1, gamma1, length, unit_weight, diameter, drag_coefficient, wind, density, top_altitude,
                      elements)
    dl = length / elements
    T1, gamma1 = top_arrays(T1, gamma1)

    def step(carry, _):
        T, gamma, altitude = carry
        rho, V = density(altitude), wind(altitude)
        nd = normal_drag_per_length(rho, V, diameter, drag_coefficient)
        gamma_next = _pa1_lower_angle(T, gamma, dl, nd, unit_weight)
        delta = 0.5 * (gamma + gamma_next)
        T_next, _ = _element_step(T, gamma, delta, dl, nd, unit_weight)  # eq 3.39 (as hypot)
        dx, dz = dl * jnp.cos(delta), dl * jnp.sin(delta)
        return (T_next, gamma_next, altitude - dz), (T_next, gamma_next, dx, dz, V, rho)

    init = (T1, gamma1, jnp.asarray(top_altitude, float))
    _, (Ts, gammas, dxs, dzs, Vs, rhos) = jax.lax.scan(step, init, None, length=elements)
    return _assemble(T1, gamma1, Ts, gammas, dxs, dzs, Vs, rhos, length=length, unit_weight=unit_weight,
                     diameter=diameter, drag_coefficient=drag_coefficient, wind=wind, density=density,
                     top_altitude=top_altitude, throw=throw)
