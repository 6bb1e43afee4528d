"""Dynamic and lateral derivatives from the tails (thesis §2.4.5-2.4.7, eqs 2.47-2.75).

The inverted-Y tail is replaced by a projected horizontal tail (PHT, both panels together),
the vertical tail (VT) and two projected vertical tails (PVT). Lift slopes a_* are per rad
on the hull reference area Vh^(2/3); l_* are the horizontal and h_* the vertical distances
from the CM to each tail's mean aerodynamic chord (m); the sidewash terms are neglected,
as in the thesis.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ..arrays import as_float

_NAMES = (
    "CLq", "Cmq", "CYbeta", "Clbeta", "Cnbeta", "CYp", "Clp", "Cnp", "CYr", "Clr", "Cnr",
)


class DynamicDerivatives(eqx.Module):
    """The derivatives of Table 4.2 beyond CL, CD, Cmn (per rad; rates non-dimensionalised
    by c/(2V) in the thesis's convention). Zero-valued entries of Table 4.2 (CLalphadot,
    Cmalphadot, the beta-dot terms, CLu, CDu, Cmu) are not represented."""

    CLq: jnp.ndarray = eqx.field(converter=as_float)
    Cmq: jnp.ndarray = eqx.field(converter=as_float)
    CYbeta: jnp.ndarray = eqx.field(converter=as_float)
    Clbeta: jnp.ndarray = eqx.field(converter=as_float)
    Cnbeta: jnp.ndarray = eqx.field(converter=as_float)
    CYp: jnp.ndarray = eqx.field(converter=as_float)
    Clp: jnp.ndarray = eqx.field(converter=as_float)
    Cnp: jnp.ndarray = eqx.field(converter=as_float)
    CYr: jnp.ndarray = eqx.field(converter=as_float)
    Clr: jnp.ndarray = eqx.field(converter=as_float)
    Cnr: jnp.ndarray = eqx.field(converter=as_float)

    @staticmethod
    def names():
        return _NAMES


class TailGeometry(eqx.Module):
    """Lift slopes (per rad, on Vh^(2/3)) and arms (m) of the projected tails, with the
    reference length c (m)."""

    a_pht: jnp.ndarray = eqx.field(converter=as_float)
    a_vt: jnp.ndarray = eqx.field(converter=as_float)
    a_pvt: jnp.ndarray = eqx.field(converter=as_float)
    l_pht: jnp.ndarray = eqx.field(converter=as_float)
    l_vt: jnp.ndarray = eqx.field(converter=as_float)
    l_pvt: jnp.ndarray = eqx.field(converter=as_float)
    h_vt: jnp.ndarray = eqx.field(converter=as_float)
    h_pvt: jnp.ndarray = eqx.field(converter=as_float)
    cbar: jnp.ndarray = eqx.field(converter=as_float)


def tail_derivatives(tail: TailGeometry) -> DynamicDerivatives:
    """Eqs 2.47-2.75: the vertical tail plus twice one projected vertical tail."""
    c = tail.cbar
    a, l, h = tail.a_vt, tail.l_vt / c, tail.h_vt / c
    ap, lp, hp = tail.a_pvt, tail.l_pvt / c, tail.h_pvt / c
    lh = tail.l_pht / c
    vt = dict(
        CYbeta=-a, Clbeta=-a * h, Cnbeta=a * l, CYp=-2 * a * h, Clp=-2 * a * h**2, Cnp=2 * a * l * h,
        CYr=2 * a * l, Clr=2 * a * h * l, Cnr=-2 * a * l**2,
    )
    pvt = dict(
        CYbeta=-ap, Clbeta=ap * hp, Cnbeta=ap * lp, CYp=2 * ap * hp, Clp=-2 * ap * hp**2, Cnp=-2 * ap * lp * hp,
        CYr=2 * ap * lp, Clr=-2 * ap * hp * lp, Cnr=-2 * ap * lp**2,
    )
    lateral = {k: vt[k] + 2.0 * pvt[k] for k in vt}
    return DynamicDerivatives(CLq=2.0 * tail.a_pht * lh, Cmq=-2.0 * tail.a_pht * lh**2, **lateral)
