"""Cable stiffnesses at the confluence point (thesis §4.4, eqs 4.23-4.24, Redd et al.): the
force on the aerostat per unit displacement of the confluence point, for the linear model."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._common import tau

QUADRATURE_ORDER = 32
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(QUADRATURE_ORDER)


class CableDerivatives(eqx.Module):
    """Cable stiffnesses at the confluence point (N/m), eqs 4.23a-e, with delta (m) of
    eq 4.24, and the cable state they come from: T1, gamma1 (N, rad) at the confluence
    point, T0, gamma0 at the anchor, x1, z1 (m) the confluence point relative to the
    anchor, nd (N/m) the normal drag per length at the confluence point's density."""

    kxx: jnp.ndarray
    kxz: jnp.ndarray
    kzx: jnp.ndarray
    kzz: jnp.ndarray
    kyy: jnp.ndarray
    delta: jnp.ndarray
    T1: jnp.ndarray
    gamma1: jnp.ndarray
    T0: jnp.ndarray
    gamma0: jnp.ndarray
    x1: jnp.ndarray
    z1: jnp.ndarray
    nd: jnp.ndarray


def cable_derivatives(T1, gamma1, T0, gamma0, x1, z1, *, length, unit_weight, nd):
    """Eqs 4.23-4.24 (Redd et al.) with the ERRATA readings of 4.23c-e:

    - eq 4.23c,d with the bracket -(wc + nd sin^2 g1 cos g1)(...);
    - eq 4.23e as kyy = nd sqrt(tau1 (sin^2 g1 + 2p cos g1)) / int sqrt(tau/(sin^2 g + 2p cos g)) dg.

    x1, z1 are the confluence point's coordinates relative to the anchor. The kyy integral
    over gamma0..gamma1 is fixed-order Gauss-Legendre (QUADRATURE_ORDER points): the
    integrand is smooth for 0 < gamma < pi/2. Undefined (0/0) at nd = 0 (no wind).
    """
    l, wc = length, unit_weight
    s1, c1, s0, c0 = jnp.sin(gamma1), jnp.cos(gamma1), jnp.sin(gamma0), jnp.cos(gamma0)
    delta = x1 * (s1 - s0) + z1 * (c0 - c1) - l * jnp.sin(gamma1 - gamma0)
    a = z1 - l * s0
    b = l * c0 - x1
    kxx = (T1 * c1 * (s1 - s0) + nd * a * s1**3) / delta
    kxz = (T1 * c1 * (c0 - c1) + nd * b * s1**3) / delta
    w = wc + nd * s1**2 * c1
    kzx = (T1 * s1 * (s1 - s0) - w * a) / delta
    kzz = (T1 * s1 * (c0 - c1) - w * b) / delta

    p = wc / (2.0 * nd)
    half = 0.5 * (gamma1 - gamma0)
    g = 0.5 * (gamma1 + gamma0) + half * jnp.asarray(_GL_NODES)
    integrand = jnp.sqrt(tau(g, p) / (jnp.sin(g) ** 2 + 2.0 * p * jnp.cos(g)))
    integral = half * jnp.sum(jnp.asarray(_GL_WEIGHTS) * integrand)
    kyy = nd * jnp.sqrt(tau(gamma1, p) * (s1**2 + 2.0 * p * c1)) / integral
    return CableDerivatives(kxx=kxx, kxz=kxz, kzx=kzx, kzz=kzz, kyy=kyy, delta=delta, T1=T1, gamma1=gamma1,
                            T0=T0, gamma0=gamma0, x1=x1, z1=z1, nd=nd)
