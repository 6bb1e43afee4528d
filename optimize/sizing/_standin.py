"""TEMPORARY stand-in for ``jaxstat.design`` (helper D's builder), removed at the merge.

A scaled copy of the test aerostat: the thesis hull of diameter D, the fit aerodynamics, masses
from fabric areal density, payload and fixed hardware. Only the interface matters here.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from jaxstat import apparent_mass, geometry
from jaxstat.arrays import as_float
from jaxstat.constants import G
from jaxstat.vehicle import load_vehicle


class Design(eqx.Module):
    max_diameter: jnp.ndarray = eqx.field(converter=as_float)
    fin_scale: jnp.ndarray = eqx.field(converter=as_float)
    XC: jnp.ndarray = eqx.field(converter=as_float)
    ZC: jnp.ndarray = eqx.field(converter=as_float)
    tether_diameter: jnp.ndarray = eqx.field(converter=as_float)
    payload_kg: jnp.ndarray = eqx.field(converter=as_float)
    fabric_kgm2: jnp.ndarray = eqx.field(converter=as_float, default=0.35)
    fixed_kg: jnp.ndarray = eqx.field(converter=as_float, default=300.0)
    purity: jnp.ndarray = eqx.field(converter=as_float, default=0.979)
    tether_strength_Pa: jnp.ndarray = eqx.field(converter=as_float, default=1.0e9)


def load_design(name="test-aerostat-design"):
    return Design(max_diameter=11.1, fin_scale=1.0, XC=11.2, ZC=10.9, tether_diameter=0.017, payload_kg=300.0)


def fabric_area(d):
    hull = geometry.ThesisHull(d.max_diameter)
    return geometry.surface_area(hull) * (1.0 + 0.1 * d.fin_scale**2)


def breaking_strength(d):
    return d.tether_strength_Pa * jnp.pi * d.tether_diameter**2 / 4.0


import functools


@functools.lru_cache(maxsize=1)
def _base():
    return load_vehicle("test-aerostat")


def build(d):
    base = _base()
    s = d.max_diameter / 11.1
    hull = geometry.ThesisHull(d.max_diameter)
    Vh = geometry.volume(hull)
    WS = (d.fabric_kgm2 * fabric_area(d) + d.payload_kg + d.fixed_kg) * G
    XB = geometry.centre_of_buoyancy(hull)
    unit_mass = 0.3 * (d.tether_diameter / 0.017) ** 2
    v = eqx.tree_at(
        lambda a: (a.envelope.hull, a.envelope.hull_volume, a.envelope.gas_volume, a.envelope.reference_length,
                   a.envelope.fin_start, a.mass.structural_weight, a.mass.XS, a.mass.ZS, a.mass.XB, a.mass.ZB,
                   a.mass.inertia, a.purity, a.XC, a.ZC, a.tether.diameter, a.tether.unit_mass,
                   a.tether.lumped_unit_mass, a.aero.Cmn_scale),
        base,
        (hull, Vh, Vh * (1.0 + 0.0415 * d.fin_scale**2), 3.05 * d.max_diameter, 25.4045 * s, WS, 18.94 * s
         - 0.5 * (d.fin_scale - 1.0), 2.4 * s, XB, 0.0325 * s, base.mass.inertia * s**5, d.purity, d.XC, d.ZC,
         d.tether_diameter, unit_mass, unit_mass, 1.0 + 0.5 * (d.fin_scale - 1.0)),
    )
    rho = v.air_density()
    m, I = apparent_mass.apparent_mass_matrices(hull, rho, Vh, v.centre_of_mass(rho)[0])
    return eqx.tree_at(lambda a: (a.mass.apparent_mass, a.mass.apparent_pitch_inertia), v, (m, I[1]))


def vehicle_toml(v, *, name, description=""):
    """The vehicle file of a built aerostat (stand-in: the fit aerodynamics of the base)."""
    import numpy as np

    f = lambda x: repr(float(x))
    vec = lambda xs: "[" + ", ".join(f(x) for x in np.ravel(xs)) + "]"
    st = v.aero.static
    d = v.aero.derivatives
    lines = [
        f'name = "{name}"', f'description = "{description}"', "",
        "[envelope]", 'hull = "thesis"', f"max_diameter_m = {f(v.envelope.hull.diameter)}",
        f"hull_volume_m3 = {f(v.envelope.hull_volume)}", f"gas_volume_m3 = {f(v.envelope.gas_volume)}",
        f"reference_length_m = {f(v.envelope.reference_length)}",
        f"fin_start_from_nose_m = {f(v.envelope.fin_start)}", "",
        "[gas]", f"purity = {f(v.purity)}", "",
        "[mass]", f"structural_weight_N = {f(v.mass.structural_weight)}", f"XS_m = {f(v.mass.XS)}",
        f"ZS_m = {f(v.mass.ZS)}", f"XB_m = {f(v.mass.XB)}", f"ZB_m = {f(v.mass.ZB)}",
        *(f"{k} = {f(x)}" for k, x in zip(("Ixx_kgm2", "Iyy_kgm2", "Izz_kgm2", "Ixz_kgm2"), np.ravel(v.mass.inertia))),
        f"apparent_mass_kg = {vec(v.mass.apparent_mass)}",
        f"apparent_pitch_inertia_kgm2 = {f(v.mass.apparent_pitch_inertia)}", "",
        "[confluence]", f"XC_m = {f(v.XC)}", f"ZC_m = {f(v.ZC)}", "",
        "[aero]", 'source = "fit"', f"CL = {vec(np.asarray(st.CL) * float(v.aero.CL_scale))}",
        f"CD = {vec(np.asarray(st.CD) * float(v.aero.CD_scale))}",
        f"Cmn = {vec(np.asarray(st.Cmn) * float(v.aero.Cmn_scale))}", "",
        "[aero.derivatives]", *(f"{k} = {f(getattr(d, k))}" for k in d.names()), "",
        "[tether]", f"diameter_m = {f(v.tether.diameter)}", f"unit_mass_kgm = {f(v.tether.unit_mass)}",
        f"length_m = {f(v.tether.length)}", f"drag_coefficient = {f(v.tether.drag_coefficient)}",
        f"axial_stiffness_N = {f(v.tether.axial_stiffness)}", f"axial_damping_Ns = {f(v.tether.axial_damping)}",
        f"lumped_unit_mass_kgm = {f(v.tether.lumped_unit_mass)}", "",
        "[operating]", f"height_m = {f(v.operating.height_m)}", f"delta_T_K = {f(v.operating.delta_T)}", "",
    ]
    return "\n".join(lines)
