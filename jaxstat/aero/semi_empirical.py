"""The semi-empirical hull-fin model of Jones & DeLaurier (thesis §2.4.1, eqs 2.27-2.44)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .. import geometry
from .base import AbstractAero

from ..arrays import as_float


class SemiEmpiricalAero(AbstractAero):
    """Normal, axial and nose-moment coefficients of eqs 2.39-2.41 turned into CL, CD.

    The hats are the thesis's non-dimensional integrals (eqs 2.36-2.38, Table 2.3):
    I1_hat, J1_hat, Sf_hat, Sh_hat per S; I3_hat, J2_hat per S*c; lf1_hat, lf2_hat per c.
    ``axial_sin2`` is an extra axial term axial_sin2 * sin^2(alpha) that eq 2.40 does not
    contain (0 = the printed equation); Table 2.4 implies a value near -0.935 (see
    docs/validation.md). ``cos_half_alpha`` keeps the cos(alpha/2) factors of eqs 2.27-2.29
    that eqs 2.39-2.41 drop. ``hull_axial_term`` keeps eq 2.40's
    -(k3-k1) eta_k I1 sin(2a) sin(a/2) term; the reading that reproduces Table 2.4 drops it
    and uses axial_sin2 = -0.935 instead.
    """

    I1_hat: jnp.ndarray = eqx.field(converter=as_float)
    I3_hat: jnp.ndarray = eqx.field(converter=as_float)
    J1_hat: jnp.ndarray = eqx.field(converter=as_float)
    J2_hat: jnp.ndarray = eqx.field(converter=as_float)
    Sf_hat: jnp.ndarray = eqx.field(converter=as_float)
    Sh_hat: jnp.ndarray = eqx.field(converter=as_float)
    k3_minus_k1: jnp.ndarray = eqx.field(converter=as_float)
    eta_k: jnp.ndarray = eqx.field(converter=as_float)
    Cn_alpha_f: jnp.ndarray = eqx.field(converter=as_float)
    eta_f: jnp.ndarray = eqx.field(converter=as_float)
    lf1_hat: jnp.ndarray = eqx.field(converter=as_float)
    lf2_hat: jnp.ndarray = eqx.field(converter=as_float)
    Cdh0: jnp.ndarray = eqx.field(converter=as_float)
    Cdf0: jnp.ndarray = eqx.field(converter=as_float)
    Cdc_h: jnp.ndarray = eqx.field(converter=as_float)
    Cdc_f: jnp.ndarray = eqx.field(converter=as_float)
    Ct_f: jnp.ndarray = eqx.field(converter=as_float, default=0.0)
    axial_sin2: jnp.ndarray = eqx.field(converter=as_float, default=0.0)
    cos_half_alpha: bool = eqx.field(static=True, default=False)
    hull_axial_term: bool = eqx.field(static=True, default=True)

    def normal_axial_moment(self, alpha):
        """(Cn, Ca, Cmn) of eqs 2.39-2.41."""
        a = jnp.asarray(alpha)
        s2a = jnp.sin(2.0 * a)
        cross = jnp.sin(a) * jnp.abs(jnp.sin(a))
        half = jnp.cos(0.5 * a) if self.cos_half_alpha else 1.0
        hull_potential = self.k3_minus_k1 * self.eta_k
        Cn = (hull_potential * self.I1_hat * half + 0.5 * self.Cn_alpha_f * self.eta_f * self.Sf_hat) * s2a + (
            self.Cdc_h * self.J1_hat + self.Cdc_f * self.Sf_hat
        ) * cross
        Ca = (
            (self.Cdh0 * self.Sh_hat + self.Cdf0 * self.Sf_hat) * jnp.cos(a) ** 2
            - (hull_potential * self.I1_hat * s2a * jnp.sin(0.5 * a) if self.hull_axial_term else 0.0)
            - self.Ct_f * self.Sf_hat
            + self.axial_sin2 * jnp.sin(a) ** 2
        )
        Cmn = -(
            hull_potential * self.I3_hat * half + 0.5 * self.lf1_hat * self.Cn_alpha_f * self.eta_f * self.Sf_hat
        ) * s2a - (self.Cdc_h * self.J2_hat + self.Cdc_f * self.lf2_hat * self.Sf_hat) * cross
        return Cn, Ca, Cmn

    def coefficients(self, alpha):
        Cn, Ca, Cmn = self.normal_axial_moment(alpha)
        CL = Cn * jnp.cos(alpha) - Ca * jnp.sin(alpha)
        CD = Cn * jnp.sin(alpha) + Ca * jnp.cos(alpha)
        return CL, CD, Cmn


def semi_empirical_parameters(hull, fin_start_m, reference_area_m2, reference_length_m):
    """The hull hats of eqs 2.36-2.37 computed from geometry: dict I1_hat, I3_hat, J1_hat, J2_hat."""
    ints = geometry.semi_empirical_integrals(hull, fin_start_m)
    S, c = reference_area_m2, reference_length_m
    return {"I1_hat": ints.I1 / S, "I3_hat": ints.I3 / (S * c), "J1_hat": ints.J1 / S, "J2_hat": ints.J2 / (S * c)}


def fin_lift_curve_slope(aspect_ratio, exposed_area_ratio, beta=1.0, eta=0.95, tan_sweep=0.0):
    """Fin lift-curve slope (per rad, on the fin reference area), eq 2.42 (DATCOM form).

    2 pi A (Sexp/Sf) / (2 + sqrt(4 + A^2 beta^2 / eta^2 (1 + tan^2(sweep) / beta^2))).
    """
    A = aspect_ratio
    root = jnp.sqrt(4.0 + (A * beta / eta) ** 2 * (1.0 + tan_sweep**2 / beta**2))
    return 2.0 * jnp.pi * A * exposed_area_ratio / (2.0 + root)


def turbulent_skin_friction(reynolds):
    """Turbulent flat-plate skin-friction coefficient Cf = 0.455 / (log10 Re)^2.58
    (Prandtl-Schlichting, the curve Hoerner gives; §2.4.1 reads Cfh, Cff off it)."""
    return 0.455 / jnp.log10(reynolds) ** 2.58


def hull_zero_lift_drag(skin_friction, diameter, length):
    """(Cdh)wet = Cfh (1 + 1.5 (Dh/c)^1.5 + 7 (Dh/c)^3) on the hull's wetted area, eq 2.43."""
    r = diameter / length
    return skin_friction * (1.0 + 1.5 * r**1.5 + 7.0 * r**3)


def fin_zero_lift_drag(skin_friction, thickness_ratio):
    """(Cdf)wet = 2 Cff (1 + 2 t/c + 60 (t/c)^4) on the fin's planform area, eq 2.44."""
    return 2.0 * skin_friction * (1.0 + 2.0 * thickness_ratio + 60.0 * thickness_ratio**4)
