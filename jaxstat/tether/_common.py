"""Pieces every tether model shares: the solution type, the normal drag per length, tau of
eq 3.26, the checks of the top boundary condition and of the element count, the one
"uniform wind and density only" rule of the closed form, and the one convention that places
the confluence point and the anchor in altitude."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..errors import InputError
from .profiles import ConstantProfile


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


def tau(gamma, p):
    """tau(gamma) of eq 3.26: ((q + p - cos g)/(q - p + cos g))^(p/q), q = sqrt(1 + p^2),
    p = wc / (2 n_d).

    q - p is written 1/(q + p) so that it keeps its digits when p is large (low wind)."""
    q = jnp.sqrt(1.0 + p**2)
    c = jnp.cos(gamma)
    return jnp.exp((p / q) * (jnp.log(q + p - c) - jnp.log(1.0 / (q + p) + c)))


def valid_top(T1, gamma1):
    """True where the tether top is one the cable models accept: T1 > 0 and
    0 < gamma1 <= 90 deg (the aerostat's net lift holds the tether up). Elementwise, traceable."""
    return (T1 > 0.0) & (gamma1 > 0.0) & (gamma1 <= 0.5 * jnp.pi)


def check_top(T1, gamma1):
    """T1 > 0 and 0 < gamma1 <= 90 deg, checked inside jit (equinox.error_if)."""
    T1 = jnp.asarray(T1, float)
    gamma1 = jnp.asarray(gamma1, float)
    gamma1 = eqx.error_if(gamma1, (gamma1 <= 0.0) | (gamma1 > 0.5 * jnp.pi + 1e-12),
                          "tether top angle gamma1 must be in (0, 90] deg: at or below 0 the aerostat "
                          "cannot hold the tether up (its net lift is not positive)")
    T1 = eqx.error_if(T1, T1 <= 0.0, "tether top tension T1 must be positive")
    return T1, gamma1


def check_elements(elements):
    """The number of tether elements N: a Python int >= 1 (it is static: it sets array shapes)."""
    if isinstance(elements, bool) or not isinstance(elements, int) or elements < 1:
        raise InputError("elements", f"the number of tether elements must be an integer >= 1, got {elements!r}")
    return elements


def check_uniform(wind, density):
    """The closed form (Neumark, §3.4.1) holds only in a uniform wind and a constant density:
    raise InputError unless both are ``ConstantProfile`` (argument ``wind``, or ``density``
    where only the density varies)."""
    if not isinstance(wind, ConstantProfile):
        raise InputError("wind", f"the closed form (method neumark) needs a uniform wind (ConstantProfile), got "
                         f"{type(wind).__name__}; use method pa1 or pa2 for a wind profile")
    if not isinstance(density, ConstantProfile):
        raise InputError("density", f"the closed form (method neumark) needs a uniform, constant density "
                         f"(ConstantProfile), got {type(density).__name__}; use method pa1 or pa2 for a density "
                         "by altitude")


def top_and_anchor(height, top_altitude=None, anchor_altitude=None):
    """(top, anchor) altitudes MSL (m) of the confluence point and the anchor, ``height`` (m)
    apart: given ``top_altitude`` the anchor is ``height`` below it; given
    ``anchor_altitude`` the confluence point is ``height`` above it. Exactly one of the two
    must be given (InputError otherwise)."""
    if (top_altitude is None) == (anchor_altitude is None):
        which = "both" if top_altitude is not None else "neither"
        raise InputError("top_altitude", f"give exactly one of top_altitude and anchor_altitude (m MSL), got {which}")
    if top_altitude is not None:
        top = jnp.asarray(top_altitude, float)
        return top, top - height
    anchor = jnp.asarray(anchor_altitude, float)
    return anchor + height, anchor
