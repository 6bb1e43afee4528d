"""Polygonal approximations of the tether (thesis §3.4.2, eqs 3.36-3.41).

The tether of length l is cut into N straight elements (N static). Starting from the
tension T1 and angle gamma1 at the confluence point, each element's balance (eqs 3.36-3.37)
gives the tension and angle at its lower end; the element takes the wind speed and air
density at the altitude of its upper end (the confluence point's for the first).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .profiles import AbstractProfile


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
    dl = length / elements

    def step(carry, _):
        T, gamma, altitude = carry
        nd = normal_drag_per_length(density(altitude), wind(altitude), diameter, drag_coefficient)
        T_next, gamma_next = _element_step(T, gamma, gamma, dl, nd, unit_weight)
        dx, dz = dl * jnp.cos(gamma), dl * jnp.sin(gamma)
        return (T_next, gamma_next, altitude - dz), (T_next, gamma_next, dx, dz)

    init = (jnp.asarray(T1, float), jnp.asarray(gamma1, float), jnp.asarray(top_altitude, float))
    _, (Ts, gammas, dxs, dzs) = jax.lax.scan(step, init, None, length=elements)
    return _assemble(T1, gamma1, Ts, gammas, dxs, dzs)
