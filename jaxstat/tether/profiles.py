"""Wind-speed and air-density profiles with altitude, for the tether models.

A profile is a callable Module of the altitude above mean sea level (m). The cable scans
call it once per element, with the element's altitude.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp

from ..atmosphere import air_density


class AbstractProfile(eqx.Module):
    """value(altitude_msl_m)."""

    @abc.abstractmethod
    def __call__(self, altitude_m):
        ...


class ConstantProfile(AbstractProfile):
    """The same value at every altitude (uniform wind, constant density)."""

    value: jnp.ndarray = eqx.field(converter=jnp.asarray)

    def __call__(self, altitude_m):
        return self.value + 0.0 * altitude_m


class ISADensityProfile(AbstractProfile):
    """ISA + delta_T air density (kg/m^3) at each altitude (eqs 1.4, 1.5, 1.7)."""

    delta_T: jnp.ndarray = eqx.field(converter=jnp.asarray)

    def __call__(self, altitude_m):
        return air_density(altitude_m, self.delta_T)
