"""Hull profile families of a design, each an ``geometry.AbstractHull`` (so every hull
integral of ``jaxstat.geometry`` applies to it).

- ``StretchedThesisHull``: the ellipse-circle-parabola profile of eqs 2.1-2.3 with its length
  and maximum diameter free. The thesis's profile (length 3.05 Dh) is stretched along the
  axis by L / (3.05 Dh): r^2_L(xi) = r^2_thesis(xi 3.05 Dh / L). At L = 3.05 Dh it is the
  thesis's hull exactly (``geometry.ThesisHull``).
- ``PowerHull``: a general smooth two-parameter meridian r(t) = R (t/tm)^n ((1-t)/(1-tm))^m,
  t = xi/L, with its maximum R = D/2 at tm = n/(n+m). n = 1/2 gives an elliptic (blunt)
  nose, m = 1 a conical tail, m = 1/2 a blunt one; n, m are continuous (differentiable).
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp

from .. import geometry
from ..arrays import as_float


class StretchedThesisHull(geometry.AbstractHull):
    """Eqs 2.1-2.3 with free length L (m) and maximum diameter D (m)."""

    length_m: jnp.ndarray = eqx.field(converter=as_float)
    diameter: jnp.ndarray = eqx.field(converter=as_float)

    FINENESS: ClassVar[float] = geometry.ThesisHull.NOSE + geometry.ThesisHull.TAIL  # 3.05

    def _base(self):
        # built inside the method: a traced diameter skips ThesisHull's concrete check
        return geometry.ThesisHull(self.diameter)

    def _stretch(self):
        return self.length_m / (self.FINENESS * self.diameter)

    @property
    def breakpoints(self):
        return self._base().breakpoints * self._stretch()

    def radius_squared(self, xi):
        return self._base().radius_squared(xi / self._stretch())


class PowerHull(geometry.AbstractHull):
    """r(t) = R (t/tm)^n ((1-t)/(1-tm))^m, t = xi/L, tm = n/(n+m); L, D (m), n, m > 0."""

    length_m: jnp.ndarray = eqx.field(converter=as_float)
    diameter: jnp.ndarray = eqx.field(converter=as_float)
    nose_exponent: jnp.ndarray = eqx.field(converter=as_float)
    tail_exponent: jnp.ndarray = eqx.field(converter=as_float)

    @property
    def max_section(self):
        """Station of the maximum section from the nose, m."""
        n, m = self.nose_exponent, self.tail_exponent
        return self.length_m * n / (n + m)

    @property
    def breakpoints(self):
        L = self.length_m
        return jnp.stack([0.0 * L, self.max_section, L])

    def radius_squared(self, xi):
        n, m = self.nose_exponent, self.tail_exponent
        tm = n / (n + m)
        t = jnp.clip(xi / self.length_m, 1e-300, 1.0 - 1e-16)
        log_shape = 2.0 * (n * (jnp.log(t) - jnp.log(tm)) + m * (jnp.log1p(-t) - jnp.log1p(-tm)))
        inside = (xi > 0.0) & (xi < self.length_m)
        return jnp.where(inside, (0.5 * self.diameter) ** 2 * jnp.exp(log_shape), 0.0)
