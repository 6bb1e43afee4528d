"""Polygonal approximations of the tether (thesis §3.4.2, eqs 3.36-3.41), and the solver
that makes a ground-referenced profile consistent with the solution (``cable``).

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

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from ..errors import InputError
from .profiles import AbstractProfile, ConstantProfile

METHODS = ("neumark", "pa1", "pa2")
PA1_NEWTON_ITERATIONS = 6


class CableSolution(eqx.Module):
    """Nodes from the confluence point (index 0) to the anchor (index N).

    x, z: horizontal (downwind) and vertical position of each node relative to the anchor (m);
    T: tension (N) and gamma: angle with the horizontal (rad) at each node.
    """

    x: jnp.ndarray
    z: jnp.ndarray
    T: jnp.ndarray
    gamma: jnp.ndarray

    @property
    def height(self):
        """Height of the confluence point above the anchor (m)."""
        return self.z[0]

    @property
    def blowby(self):
        """Horizontal distance of the confluence point downwind of the anchor (m)."""
        return self.x[0]

    @property
    def T0(self):
        return self.T[-1]

    @property
    def gamma0(self):
        return self.gamma[-1]


def normal_drag_per_length(rho, speed, diameter, drag_coefficient):
    """n_d = CDc dc rho V^2 / 2 (N/m): drag per length of a cable normal to the wind (§3.4.1)."""
    return 0.5 * drag_coefficient * diameter * rho * speed**2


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
    dl = length / _check_elements(elements)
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


def _check_elements(elements):
    if isinstance(elements, bool) or not isinstance(elements, int) or elements < 1:
        raise InputError(f"elements {elements!r}: the number of tether elements must be an integer >= 1")
    return elements


def check_top(T1, gamma1):
    """T1 > 0 and 0 < gamma1 <= 90 deg, checked inside jit (equinox.error_if)."""
    T1 = jnp.asarray(T1, float)
    gamma1 = jnp.asarray(gamma1, float)
    gamma1 = eqx.error_if(gamma1, (gamma1 <= 0.0) | (gamma1 > 0.5 * jnp.pi + 1e-12),
                          "tether top angle gamma1 must be in (0, 90] deg: at or below 0 the aerostat "
                          "cannot hold the tether up (its net lift is not positive)")
    T1 = eqx.error_if(T1, T1 <= 0.0, "tether top tension T1 must be positive")
    return T1, gamma1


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
    dl = length / _check_elements(elements)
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


def _method(method):
    if method == "pa2":
        return pa2
    if method == "pa1":
        return pa1
    if method == "neumark":
        from .neumark import neumark_profiles

        return neumark_profiles
    raise InputError(f"method {method!r}: use one of {', '.join(METHODS)}")


def cable(
    T1,
    gamma1,
    *,
    method: str = "pa2",
    length,
    unit_weight,
    diameter,
    drag_coefficient,
    wind: AbstractProfile,
    density: AbstractProfile,
    top_altitude=None,
    anchor_altitude=None,
    elements: int = 100,
):
    """The tether from the confluence point to the anchor by ``method`` ("neumark", "pa1",
    "pa2"), consistent with ground-referenced profiles.

    Give either ``top_altitude`` (m MSL of the confluence point; the anchor is then ``height``
    below it) or ``anchor_altitude`` (m MSL of the anchor; the confluence point is then
    ``height`` above it). A profile that depends on the anchor (power law, log law, table:
    ``needs_anchor``), or a density by altitude with the anchor fixed, makes the solution
    depend on its own height h: h is then the root of F(h) - h = 0 (Newton, implicit
    differentiation), F(h) being the height the method gives with the profiles anchored at h.
    """
    if (top_altitude is None) == (anchor_altitude is None):
        raise InputError("cable: give exactly one of top_altitude and anchor_altitude (m MSL)")
    solver = _method(method)
    uniform = isinstance(wind, ConstantProfile) and isinstance(density, ConstantProfile)
    needs_root = wind.needs_anchor or density.needs_anchor or (anchor_altitude is not None and not uniform)
    T1 = jnp.asarray(T1, float)
    gamma1 = jnp.asarray(gamma1, float)

    def solve(h):
        if top_altitude is not None:
            top = jnp.asarray(top_altitude, float)
            anchor = top - h
        else:
            anchor = jnp.asarray(anchor_altitude, float)
            top = anchor + h
        return solver(
            T1,
            gamma1,
            length=length,
            unit_weight=unit_weight,
            diameter=diameter,
            drag_coefficient=drag_coefficient,
            wind=wind.anchored(anchor, h),
            density=density.anchored(anchor, h),
            top_altitude=top,
            elements=elements,
        )

    h_guess = jnp.asarray(length, float) * jnp.sin(gamma1)
    if not needs_root:
        return solve(h_guess)
    h0 = jax.lax.stop_gradient(solve(h_guess).height)
    sol = optx.root_find(
        lambda h, _: solve(h).height - h,
        optx.Newton(rtol=1e-12, atol=1e-9),
        h0,
        max_steps=50,
        adjoint=optx.ImplicitAdjoint(),
    )
    return solve(sol.value)
