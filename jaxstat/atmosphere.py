"""ISA troposphere, off-standard temperature, helium density, line of sight (thesis §1.3).

Every function acts on one height/condition and is jit/vmap-able and differentiable.
Heights are pressure heights above mean sea level in metres; temperatures in kelvin.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import optimistix as optx

from .constants import (
    EARTH_RADIUS_M,
    G,
    HELIUM_RHO0,
    ISA_LAPSE,
    ISA_P0,
    ISA_RHO0,
    ISA_T0,
    R_AIR,
)

from .arrays import as_float

_PRESSURE_EXPONENT = G / (R_AIR * ISA_LAPSE)  # 5.2577; printed "5.3" in eq 1.6
_DENSITY_EXPONENT = _PRESSURE_EXPONENT - 1.0  # 4.2577; printed "4.3" in eq 1.5


def isa_temperature(height_m):
    """ISA temperature Th (K) at pressure height hp (m), eq 1.4."""
    return ISA_T0 - ISA_LAPSE * jnp.asarray(height_m)


def isa_pressure(height_m):
    """ISA pressure ph (Pa) at pressure height hp (m), eq 1.6."""
    return ISA_P0 * (isa_temperature(height_m) / ISA_T0) ** _PRESSURE_EXPONENT


def isa_density(height_m):
    """ISA air density rho_h (kg/m^3) at pressure height hp (m), eq 1.5."""
    return ISA_RHO0 * (isa_temperature(height_m) / ISA_T0) ** _DENSITY_EXPONENT


def air_density(height_m, delta_T=0.0):
    """Off-standard air density rho_a (kg/m^3) at ISA + delta_T (K), eq 1.7.

    The pressure is the ISA pressure at that pressure height; only the temperature
    differs, so rho_a = rho_h * Th / (Th + delta_T).
    """
    Th = isa_temperature(height_m)
    return isa_density(height_m) * Th / (Th + delta_T)


def air_temperature(height_m, delta_T=0.0):
    """Actual air temperature Th + delta_T (K)."""
    return isa_temperature(height_m) + delta_T


def helium_density(rho_air, purity):
    """Density of impure helium (kg/m^3) in air of density rho_air, eqs 1.8-1.9.

    purity: helium volume fraction k in (0, 1]; the rest is air.
    """
    rho_g0 = HELIUM_RHO0 * purity + ISA_RHO0 * (1.0 - purity)
    return rho_g0 * rho_air / ISA_RHO0


def purity_from_gross_lift(gross_lift_N, gas_volume_m3, rho_air):
    """Inverse of eqs 1.3, 1.8, 1.9: the purity k that gives gross lift Bg at rho_air."""
    rho_g = rho_air - gross_lift_N / (gas_volume_m3 * G)
    rho_g0 = rho_g * ISA_RHO0 / rho_air
    return (ISA_RHO0 - rho_g0) / (ISA_RHO0 - HELIUM_RHO0)


def line_of_sight_radius(height_m, earth_radius_m=EARTH_RADIUS_M):
    """Radial line of sight ls (m) from height ha (m) above a spherical Earth, eq 1.1."""
    RE = earth_radius_m
    return RE * jnp.arccos(RE / (RE + jnp.asarray(height_m)))


class Atmosphere(eqx.Module):
    """An operating condition: pressure height of the vehicle and ISA offset.

    height_m: pressure height of the confluence point above mean sea level, m.
    delta_T: temperature offset from ISA, K (the thesis's default is ISA+15).
    """

    height_m: jnp.ndarray = eqx.field(converter=as_float)
    delta_T: jnp.ndarray = eqx.field(converter=as_float)

    @property
    def density(self):
        return air_density(self.height_m, self.delta_T)

    @property
    def temperature(self):
        return air_temperature(self.height_m, self.delta_T)

    @property
    def pressure(self):
        return isa_pressure(self.height_m)


def envelope_volume_for_payload(
    payload_kg,
    height_m,
    delta_T=0.0,
    *,
    purity=0.979,
    free_lift_fraction=0.13,
    tether_length_factor=1.1,
    tether_unit_mass_kgm=0.3,
    fabric_areal_mass_kgm2=0.35,
    fixed_mass_kg=0.0,
    area_per_volume_23=7.4481 / 1.4792 ** (2.0 / 3.0),
    volume_guess_m3=1000.0,
):
    """Gas volume Vg (m^3) that carries payload PL (kg) to height hp (m), eq 1.10.

    PL = Vg (rho_a - rho_g)(1 - FL) - ms(Vg) - Kt mc hp, with the structural mass
    ms = fabric areal mass * surface area + fixed mass and the surface area of a hull of
    the thesis's shape, A = area_per_volume_23 * Vg^(2/3) (Table 2.1: A/Dh^2 = 7.4481,
    V/Dh^3 = 1.4792). Solved by Newton's method (optimistix); differentiable in every
    argument through implicit differentiation.
    """
    rho_a = air_density(height_m, delta_T)
    rho_g = helium_density(rho_a, purity)

    def residual(V, _):
        ms = fabric_areal_mass_kgm2 * area_per_volume_23 * V ** (2.0 / 3.0) + fixed_mass_kg
        lift = V * (rho_a - rho_g) * (1.0 - free_lift_fraction)
        return lift - ms - tether_length_factor * tether_unit_mass_kgm * height_m - payload_kg

    solver = optx.Newton(rtol=1e-12, atol=1e-9)
    sol = optx.root_find(
        residual, solver, jnp.asarray(volume_guess_m3, dtype=float), throw=False, max_steps=64
    )
    V = sol.value
    return eqx.error_if(
        V,
        (sol.result != optx.RESULTS.successful) | (V <= 0.0),
        "no envelope volume carries this payload: check payload_kg, height_m and free lift",
    )
