"""Apparent (added) air mass of the hull as an equivalent prolate spheroid (thesis §2.3, §4.4.1).

The hull is replaced by the prolate spheroid of the same length and meridian area
(equivalent fineness ratio, eq 2.26). Its coefficients come from Lamb's closed form
(default, differentiable) or from linear interpolation in Lamb's table, as the thesis did.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from . import geometry
from .errors import InputError


def _spheroid_integrals(fineness_ratio):
    """Lamb's alpha0, beta0 for a prolate spheroid of fineness ratio a/b > 1."""
    f = jnp.asarray(fineness_ratio)
    e2 = 1.0 - 1.0 / f**2
    e = jnp.sqrt(e2)
    log_term = jnp.log((1.0 + e) / (1.0 - e))
    alpha0 = 2.0 * (1.0 - e2) / e**3 * (0.5 * log_term - e)
    beta0 = 1.0 / e2 - (1.0 - e2) / (2.0 * e**3) * log_term
    return e2, alpha0, beta0


def lamb_coefficients(fineness_ratio):
    """(k1, k2 = k3, kr) of a prolate spheroid of fineness ratio a/b (closed form, Lamb).

    k1: axial added mass / displaced mass; k2 = k3: transverse; kr: added transverse
    moment of inertia / displaced-fluid transverse moment of inertia.
    """
    e2, a0, b0 = _spheroid_integrals(fineness_ratio)
    k1 = a0 / (2.0 - a0)
    k2 = b0 / (2.0 - b0)
    kr = e2**2 * (b0 - a0) / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * (b0 - a0)))
    return k1, k2, kr


# Lamb's table (Hydrodynamics, §373; the source of the thesis's Fig 2.3): fineness ratio,
# k1, k2, kr.
LAMB_TABLE = np.array(
    [
        [1.00, 0.500, 0.500, 0.000],
        [1.50, 0.305, 0.621, 0.094],
        [2.00, 0.209, 0.702, 0.240],
        [2.51, 0.156, 0.763, 0.367],
        [2.99, 0.122, 0.803, 0.465],
        [3.99, 0.082, 0.860, 0.608],
        [4.99, 0.059, 0.895, 0.701],
        [6.01, 0.045, 0.918, 0.764],
        [6.97, 0.036, 0.933, 0.805],
        [8.01, 0.029, 0.945, 0.840],
        [9.02, 0.024, 0.954, 0.865],
        [9.97, 0.021, 0.960, 0.883],
    ]
)


def table_coefficients(fineness_ratio):
    """(k1, k2, kr) by linear interpolation in Lamb's table, as the thesis did (§2.3)."""
    f = jnp.asarray(fineness_ratio)
    t = jnp.asarray(LAMB_TABLE)
    return tuple(jnp.interp(f, t[:, 0], t[:, j]) for j in (1, 2, 3))


def displaced_air_transverse_inertia(hull, rho_air, about_m):
    """Transverse moment of inertia of the air displaced by the hull about a point on
    the axis ``about_m`` from the nose (kg m^2): rho int pi r^2 ((xi - x0)^2 + r^2/4) dxi."""
    integrand = lambda h, s: h.radius_squared(s) * ((s - about_m) ** 2 + 0.25 * h.radius_squared(s))
    return rho_air * jnp.pi * geometry.integrate(hull, integrand)


def apparent_mass_matrices(hull, rho_air, volume_m3, about_m, *, method="lamb"):
    """Body-axis apparent mass (3,) and inertia (3,) diagonals (kg, kg m^2).

    Masses: rho Vh (k1, k2, k3) with the hull volume Vh (Table 4.1 uses Vh, not Vg);
    inertias: (0, kr I, kr I) with I the displaced-air transverse inertia about ``about_m``
    (the CM, m from the nose). ``method``: "lamb" (closed form) or "table".
    """
    if method not in ("lamb", "table"):
        raise InputError("method", f"must be 'lamb' or 'table', got {method!r}")
    fr = geometry.equivalent_fineness_ratio(hull)
    k1, k2, kr = lamb_coefficients(fr) if method == "lamb" else table_coefficients(fr)
    m_disp = rho_air * volume_m3
    masses = jnp.stack([k1 * m_disp, k2 * m_disp, k2 * m_disp])
    I_air = displaced_air_transverse_inertia(hull, rho_air, about_m)
    inertias = jnp.stack([0.0 * I_air, kr * I_air, kr * I_air])
    return masses, inertias
