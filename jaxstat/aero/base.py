"""The aerodynamic interface shared by the statics, linear and nonlinear models."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp

from .tail import DynamicDerivatives

from ..arrays import as_float


class AbstractAero(eqx.Module):
    """A static aerodynamic model: ``coefficients(alpha) -> (CL, CD, Cmn)``, alpha in rad."""

    @abc.abstractmethod
    def coefficients(self, alpha):
        """(CL, CD, Cmn about the nose) at angle of attack alpha (rad)."""


def coefficient_slopes(aero, alpha):
    """(CL, CD, Cmn) and their exact alpha-derivatives (per rad), by forward-mode autodiff."""
    alpha = jnp.asarray(alpha, dtype=float)
    values, slopes = jax.jvp(aero.coefficients, (alpha,), (jnp.ones_like(alpha),))
    return values, slopes


def transfer_to_cm(CL, CD, Cmn, alpha, XG, ZG, cbar):
    """Aerodynamic pitching-moment coefficient about a point (XG, ZG) (m from the nose, X aft,
    Z down) from the nose coefficients: Cm = Cmn + (ZG/c)(CD cos a - CL sin a)
    + (XG/c)(CD sin a + CL cos a), i.e. Mn + Fa ZG + Fn XG of eq 3.13 in coefficient form, with
    the axial force Fa = D cos a - L sin a and the normal force Fn = D sin a + L cos a (eqs
    3.6-3.7). The one place this transfer is written; statics and the linear model use it."""
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    return Cmn + ZG / cbar * (CD * c - CL * s) + XG / cbar * (CD * s + CL * c)


class AeroModel(eqx.Module):
    """The aerodynamics of one vehicle: a static source, curve scales and derivatives.

    CL_scale, CD_scale, Cmn_scale multiply whole coefficient curves (``load_vehicle(..., scale={"CL": 1.1})``).
    """

    static: AbstractAero
    derivatives: DynamicDerivatives
    CL_scale: jnp.ndarray = eqx.field(converter=as_float, default=1.0)
    CD_scale: jnp.ndarray = eqx.field(converter=as_float, default=1.0)
    Cmn_scale: jnp.ndarray = eqx.field(converter=as_float, default=1.0)

    def coefficients(self, alpha):
        CL, CD, Cmn = self.static.coefficients(alpha)
        return self.CL_scale * CL, self.CD_scale * CD, self.Cmn_scale * Cmn
