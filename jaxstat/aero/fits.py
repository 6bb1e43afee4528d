"""Polynomial fits of the coefficients in alpha (rad), as in Table 3.2."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .base import AbstractAero

from ..arrays import as_float


def _polyval_ascending(coeffs, x):
    # Horner's rule, coefficients in ascending powers: c0 + c1 x + c2 x^2 + ...
    result = jnp.zeros_like(x) + coeffs[-1]
    for c in coeffs[-2::-1]:
        result = result * x + c
    return result


class PolynomialAero(AbstractAero):
    """CL, CD, Cmn as polynomials in alpha (rad), coefficients in ascending powers.

    Table 3.2: CL = -0.0245 + 1.8313 a, CD = 0.0294 + 0.0074 a + 1.4090 a^2,
    Cmn = 0.0214 - 0.8782 a.
    """

    CL: jnp.ndarray = eqx.field(converter=as_float)
    CD: jnp.ndarray = eqx.field(converter=as_float)
    Cmn: jnp.ndarray = eqx.field(converter=as_float)

    def coefficients(self, alpha):
        alpha = jnp.asarray(alpha)
        return (
            _polyval_ascending(self.CL, alpha),
            _polyval_ascending(self.CD, alpha),
            _polyval_ascending(self.Cmn, alpha),
        )
