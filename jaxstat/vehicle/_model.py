"""The aerostat as an ``eqx.Module`` pytree.

Every physical number is an array leaf (differentiable, vmappable); only choices (which
aerodynamic source, which hull shape) are static. Derived quantities are computed from
the stated ones and never stored: reference area S = Vh^(2/3), buoyancy, gas weight and
gross lift from the gas volume, air density and helium purity, and the combined centre
of mass from the structure (XS, ZS) and the gas weight at the centre of buoyancy (XB, ZB).
These methods are the one place each of those formulas is written.

Axes: X aft from the nose, Z down from the hull axis (thesis Fig 3.1).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .. import aero as aero_mod
from .. import geometry
from ..arrays import as_float
from ..atmosphere import Atmosphere, air_density, check_condition, helium_density
from ..constants import G


class Envelope(eqx.Module):
    """Hull shape and volumes. hull_volume (Vh, m^3) sets the reference area S = Vh^(2/3);
    gas_volume (Vg, m^3) is hull plus gas-filled fins; reference_length (c, m);
    fin_start (lh, m from the nose) bounds the semi-empirical integrals."""

    hull: geometry.AbstractHull
    hull_volume: jnp.ndarray = eqx.field(converter=as_float)
    gas_volume: jnp.ndarray = eqx.field(converter=as_float)
    reference_length: jnp.ndarray = eqx.field(converter=as_float)
    fin_start: jnp.ndarray = eqx.field(converter=as_float)

    @property
    def reference_area(self):
        return self.hull_volume ** (2.0 / 3.0)


class MassProperties(eqx.Module):
    """Structural weight WS (N) at (XS, ZS) (m from the nose), centre of buoyancy (XB, ZB),
    body-axis inertia (Ixx, Iyy, Izz, Ixz) about the CM (kg m^2, structure + gas + apparent,
    as Table 4.1), and the body-axis apparent masses (mx, my, mz) (kg)."""

    structural_weight: jnp.ndarray = eqx.field(converter=as_float)
    XS: jnp.ndarray = eqx.field(converter=as_float)
    ZS: jnp.ndarray = eqx.field(converter=as_float)
    XB: jnp.ndarray = eqx.field(converter=as_float)
    ZB: jnp.ndarray = eqx.field(converter=as_float)
    inertia: jnp.ndarray = eqx.field(converter=as_float)
    apparent_mass: jnp.ndarray = eqx.field(converter=as_float)
    apparent_pitch_inertia: jnp.ndarray = eqx.field(converter=as_float)


class Tether(eqx.Module):
    """Tether diameter dc (m), mass per length (kg/m), length l (m), normal drag
    coefficient CDc, axial stiffness EA (N), axial damping per unit length c*l (N s), and the
    mass per length lumped into the nonlinear model's nodes (kg/m; the thesis's chapter 5 uses
    Table 5.1's 29.4 kg per 100 m segment, 0.294 kg/m, where Table 3.4 says 0.3 kg/m)."""

    diameter: jnp.ndarray = eqx.field(converter=as_float)
    unit_mass: jnp.ndarray = eqx.field(converter=as_float)
    length: jnp.ndarray = eqx.field(converter=as_float)
    drag_coefficient: jnp.ndarray = eqx.field(converter=as_float)
    axial_stiffness: jnp.ndarray = eqx.field(converter=as_float)
    axial_damping: jnp.ndarray = eqx.field(converter=as_float)
    lumped_unit_mass: jnp.ndarray = eqx.field(converter=as_float)

    @property
    def unit_weight(self):
        """wc, N/m."""
        return self.unit_mass * G


class Aerostat(eqx.Module):
    """One tethered aerostat. ``operating`` is the condition the vehicle file describes
    (pressure height of the confluence point, ISA offset)."""

    envelope: Envelope
    mass: MassProperties
    purity: jnp.ndarray = eqx.field(converter=as_float)
    XC: jnp.ndarray = eqx.field(converter=as_float)
    ZC: jnp.ndarray = eqx.field(converter=as_float)
    aero: aero_mod.AeroModel
    tether: Tether
    operating: Atmosphere
    name: str = eqx.field(static=True, default="aerostat")

    # --- derived quantities at air density rho (kg/m^3) -------------------------------
    def buoyancy(self, rho):
        """B = Vg rho g (N), eq 1.2."""
        return self.envelope.gas_volume * rho * G

    def gas_weight(self, rho):
        """WG = Vg rho_g g (N)."""
        return self.envelope.gas_volume * helium_density(rho, self.purity) * G

    def gross_lift(self, rho):
        """Bg = B - WG (N), eq 1.3."""
        return self.buoyancy(rho) - self.gas_weight(rho)

    def total_weight(self, rho):
        """WB = WS + WG (N)."""
        return self.mass.structural_weight + self.gas_weight(rho)

    def total_mass(self, rho):
        """mb = WB / g (kg): structure and gas."""
        return self.total_weight(rho) / G

    def centre_of_mass(self, rho):
        """(XG, ZG) (m from the nose): structure at (XS, ZS), gas weight at (XB, ZB)."""
        WS, WG = self.mass.structural_weight, self.gas_weight(rho)
        m = self.mass
        XG = (WS * m.XS + WG * m.XB) / (WS + WG)
        ZG = (WS * m.ZS + WG * m.ZB) / (WS + WG)
        return XG, ZG

    def air_density(self, delta_T=None, height_m=None):
        """Air density (kg/m^3) at ``height_m`` (default: the operating height) and
        ISA + ``delta_T`` (default: the operating offset)."""
        h = self.operating.height_m if height_m is None else height_m
        dT = self.operating.delta_T if delta_T is None else delta_T
        # a concrete condition outside the atmosphere model raises InputError naming the argument
        check_condition(h, dT, height_name="operating.height_m" if height_m is None else "height_m",
                        delta_T_name="operating.delta_T_K" if delta_T is None else "delta_T")
        return air_density(h, dT)


def with_combined_cg(vehicle: Aerostat, XG, ZG, rho=None) -> Aerostat:
    """Move the structural CM so that the combined CM is (XG, ZG) at air density rho
    (default: the operating condition). Differentiable in XG, ZG."""
    rho = vehicle.air_density() if rho is None else rho
    WS, WG = vehicle.mass.structural_weight, vehicle.gas_weight(rho)
    XS = (XG * (WS + WG) - WG * vehicle.mass.XB) / WS
    ZS = (ZG * (WS + WG) - WG * vehicle.mass.ZB) / WS
    return eqx.tree_at(lambda v: (v.mass.XS, v.mass.ZS), vehicle, (as_float(XS), as_float(ZS)))
