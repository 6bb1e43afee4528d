"""The linearised model about an operating point: matrices AG and AT (thesis §4.4-4.5).

States (stability axes, perturbations about trim, eqs 4.11-4.13, 4.39-4.40):
longitudinal (us, ws, qs, xs, zs, theta_s) and lateral (vs, ps, rs, ys, phi_s, psi_s), in
m/s, rad/s, m and rad. x is forward (upwind, towards the anchor), z down, theta nose-up.

Each family is a second-order system M q'' + C q' + K q = 0 in q = (x, z, theta) or
(y, phi, psi), put in first-order form A = [[-M^-1 C, -M^-1 K], [I, 0]]. The terms are
those of eqs 4.31/4.34-4.35 with the readings of ERRATA.md:

- T1, gamma1 at the trim angle (eqs 3.1-3.2); the tether by PA-2 (eqs 3.40-3.41), 100
  elements, air density by element altitude; x1, z1 in eqs 4.23-4.24 are the confluence
  point's coordinates relative to the anchor;
- eq 4.23c,d with the bracket -(wc + nd sin^2 g1 cos g1)(...);
- eq 4.23e as kyy = nd sqrt(tau1 (sin^2 g1 + 2p cos g1)) / int sqrt(tau/(sin^2 g + 2p cos g)) dg;
- eq 4.27c with +(T1 cos g1 - kz_theta) theta (as eqs 4.31c, 4.34b);
- eq 4.22d with the Cl_beta * y' coefficient rho V S c/2 (as eqs 4.31d, 4.35b);
- Cm about the CM transferred exactly from the nose (``moment_coefficient_about_cm``).

The derivatives that Table 4.2 gives as zero (alpha-dot, beta-dot, u-derivatives) are not
represented by ``DynamicDerivatives`` and are left out here.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ..aero import coefficient_slopes, transfer_to_cm
from ..errors import InputError
from ..operating import CABLE_ELEMENTS, MIN_SPEED, OperatingPoint, operating_point  # noqa: F401 (re-exported)
from ..statics import dynamic_pressure

LONGITUDINAL_STATES = ("us", "ws", "qs", "xs", "zs", "theta_s")
LATERAL_STATES = ("vs", "ps", "rs", "ys", "phi_s", "psi_s")
STATE_UNITS = {
    "us": "m/s", "ws": "m/s", "qs": "rad/s", "xs": "m", "zs": "m", "theta_s": "rad",
    "vs": "m/s", "ps": "rad/s", "rs": "rad/s", "ys": "m", "phi_s": "rad", "psi_s": "rad",
}
ANGULAR_STATES = ("qs", "theta_s", "ps", "rs", "phi_s", "psi_s")

THESIS_QUIRK_ALPHA = 0.05
"""The angle of attack (rad) that reproduces the thesis's lateral tables (ERRATA.md)."""

FAMILIES = ("longitudinal", "lateral")


def select_family(family, longitudinal, lateral):
    """``longitudinal`` or ``lateral``, whichever ``family`` ("longitudinal" or "lateral")
    names: the one switch between the two families (values, state names, functions)."""
    if family == "longitudinal":
        return longitudinal
    if family == "lateral":
        return lateral
    raise InputError("family", f"must be one of {', '.join(FAMILIES)}, got {family!r}")


# ----------------------------------------------------------------------------------------
# Shared pieces
# ----------------------------------------------------------------------------------------
def moment_coefficient_about_cm(vehicle, alpha, rho):
    """Aerodynamic pitching moment coefficient about the combined CM and its exact slope.

    Cm = Cmn + (ZG/c)(CD cos a - CL sin a) + (XG/c)(CD sin a + CL cos a) (ERRATA.md, the
    transfer from the nose of Table 4.2); Cm_alpha = dCm/dalpha (per rad) by forward mode.
    alpha in rad, rho the air density that sets the gas weight and so (XG, ZG).
    Returns (Cm, Cm_alpha).
    """
    XG, ZG = vehicle.centre_of_mass(rho)
    cbar = vehicle.envelope.reference_length

    def cm(a):
        CL, CD, Cmn = vehicle.aero.coefficients(a)
        return transfer_to_cm(CL, CD, Cmn, a, XG, ZG, cbar)

    alpha = jnp.asarray(alpha, dtype=float)
    return jax.jvp(cm, (alpha,), (jnp.ones_like(alpha),))


def stability_axes_offset(X, Z, alpha):
    """Body-axis offset (X, Z) (m, X aft, Z down: e.g. XG - XC, ZC - ZG) in stability axes,
    eq 4.25-4.26: (X cos a + Z sin a, Z cos a - X sin a)."""
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    return X * c + Z * s, Z * c - X * s


def stability_axes_inertia(inertia, alpha):
    """(Ixs, Iys, Izs, Ixzs) from the body-axis (Ixb, Iyb, Izb, Ixzb), eq 4.18."""
    Ix, Iy, Iz, Ixz = inertia[0], inertia[1], inertia[2], inertia[3]
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    Ib = jnp.array([[Ix, 0.0, -Ixz], [0.0, Iy, 0.0], [-Ixz, 0.0, Iz]])
    R = jnp.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    Is = R @ Ib @ R.T
    return Is[0, 0], Is[1, 1], Is[2, 2], -Is[0, 2]


def stability_axes_apparent_mass(apparent_mass, alpha):
    """(mxs, mys, mzs) from the body-axis apparent masses, eq 4.16."""
    mx, my, mz = apparent_mass[0], apparent_mass[1], apparent_mass[2]
    c2, s2 = jnp.cos(alpha) ** 2, jnp.sin(alpha) ** 2
    return mx * c2 + mz * s2, my, mx * s2 + mz * c2


def static_moments(vehicle, alpha, rho):
    """MS1, MS2 (N m) of eq 4.32: buoyancy-gravity moments about the CM."""
    XG, ZG = vehicle.centre_of_mass(rho)
    m = vehicle.mass
    Bg, WS = vehicle.gross_lift(rho), m.structural_weight
    X = (XG - m.XB) * Bg + (m.XS - XG) * WS
    Z = (ZG - m.ZB) * Bg + (m.ZS - ZG) * WS
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    return X * s + Z * c, X * c - Z * s


def _first_order(M, C, K):
    """[[-M^-1 C, -M^-1 K], [I, 0]] for M q'' + C q' + K q = 0."""
    top = -jnp.linalg.solve(M, jnp.concatenate([C, K], axis=1))
    bottom = jnp.concatenate([jnp.eye(3), jnp.zeros((3, 3))], axis=1)
    return jnp.concatenate([top, bottom], axis=0)


# ----------------------------------------------------------------------------------------
# The matrices
# ----------------------------------------------------------------------------------------
def longitudinal_matrix(vehicle, op: OperatingPoint):
    """AG (6x6, 1/s) of eq 4.39 about the operating point ``op``
    (``jaxstat.operating.operating_point``); states LONGITUDINAL_STATES.

    Rows from eqs 4.31a,c,e / 4.34: x-force, z-force, pitching moment about the CM.
    """
    V, rho, alpha, k = op.speed, op.rho, op.alpha, op.stiffness
    S, cbar = vehicle.envelope.reference_area, vehicle.envelope.reference_length
    d = vehicle.aero.derivatives
    (CL, CD, _), (CLa, CDa, _) = coefficient_slopes(vehicle.aero, alpha)
    Cm, Cma = moment_coefficient_about_cm(vehicle, alpha, rho)
    XG, ZG = vehicle.centre_of_mass(rho)
    xcs, zcs = stability_axes_offset(XG - vehicle.XC, vehicle.ZC - ZG, alpha)
    _, Iys, _, _ = stability_axes_inertia(vehicle.mass.inertia, alpha)
    mxs, _, mzs = stability_axes_apparent_mass(vehicle.mass.apparent_mass, alpha)
    mb = vehicle.total_mass(rho)
    MS1, _ = static_moments(vehicle, alpha, rho)

    T1s, T1c = k.T1 * jnp.sin(k.gamma1), k.T1 * jnp.cos(k.gamma1)
    kxtheta = zcs * k.kxx - xcs * k.kxz  # eq 4.28a-g
    kztheta = zcs * k.kzx - xcs * k.kzz
    kthetax = zcs * k.kxx - xcs * k.kzx
    kthetaz = zcs * k.kxz - xcs * k.kzz
    kthetatheta = (zcs**2 * k.kxx - zcs * xcs * (k.kxz + k.kzx) + xcs**2 * k.kzz) + zcs * T1s + xcs * T1c

    rVS2 = 0.5 * rho * V * S
    rVSc4 = 0.25 * rho * V * S * cbar
    rVSc2 = 0.5 * rho * V * S * cbar
    rVScc4 = 0.25 * rho * V * S * cbar**2
    qS = dynamic_pressure(rho, V) * S
    qSc = qS * cbar

    M = jnp.diag(jnp.stack([mb + mxs, mb + mzs, Iys]))
    C = jnp.array([
        [rVS2 * 2.0 * CD, rVS2 * (CDa - CL), 0.0],
        [rVS2 * 2.0 * CL, rVS2 * (CLa + CD), rVSc4 * d.CLq],
        [-rVSc2 * 2.0 * Cm, -rVSc2 * Cma, -rVScc4 * d.Cmq],
    ])
    K = jnp.array([
        [k.kxx, k.kxz, kxtheta + qS * CDa],
        [k.kzx, k.kzz, kztheta + qS * CLa],
        [kthetax, kthetaz, kthetatheta + MS1 - qSc * Cma],
    ])
    return _first_order(M, C, K)


def lateral_matrix(vehicle, op: OperatingPoint, *, thesis_lateral_quirk=False):
    """AT (6x6, 1/s) of eq 4.40 about the operating point ``op``; states LATERAL_STATES.

    Rows from eqs 4.31b,d,f / 4.35: side force, rolling and yawing moments about the CM.
    ``thesis_lateral_quirk``: evaluate every alpha-dependent lateral quantity at alpha =
    THESIS_QUIRK_ALPHA (0.05 rad) and take Ixzb = 0, which reproduces the thesis's lateral
    tables (ERRATA.md) but is not the physics; the default uses the trim angle. "Every"
    includes T1, gamma1 and so the cable: the tension at 0.05 rad is about 2% higher at
    5 m/s, which is what the lateral cable mode of Table 4.5 needs: the quirk's operating point
    is ``operating_point(alpha=THESIS_QUIRK_ALPHA)`` at ``op``'s speed, temperature and height.
    """
    inertia = vehicle.mass.inertia
    if thesis_lateral_quirk:
        op = operating_point(vehicle, op.speed, delta_T=op.delta_T, height=op.height, alpha=THESIS_QUIRK_ALPHA,
                             elements=op.elements, throw=False)
        inertia = inertia.at[3].set(0.0)
    V, rho, k, alpha = op.speed, op.rho, op.stiffness, op.alpha
    S, cbar = vehicle.envelope.reference_area, vehicle.envelope.reference_length
    d = vehicle.aero.derivatives
    CL, CD, _ = vehicle.aero.coefficients(alpha)
    XG, ZG = vehicle.centre_of_mass(rho)
    xcs, zcs = stability_axes_offset(XG - vehicle.XC, vehicle.ZC - ZG, alpha)
    Ixs, _, Izs, Ixzs = stability_axes_inertia(inertia, alpha)
    _, mys, _ = stability_axes_apparent_mass(vehicle.mass.apparent_mass, alpha)
    my = vehicle.total_mass(rho) + mys
    MS1, MS2 = static_moments(vehicle, alpha, rho)

    T1s = k.T1 * jnp.sin(k.gamma1)
    kyphi = -zcs * k.kyy  # eq 4.28h-o
    kypsi = xcs * k.kyy
    kphiphi = zcs**2 * k.kyy
    kphipsi = -xcs * zcs * k.kyy
    kpsipsi = xcs**2 * k.kyy

    rVS2 = 0.5 * rho * V * S
    rVSc4 = 0.25 * rho * V * S * cbar
    rVSc2 = 0.5 * rho * V * S * cbar
    rVScc4 = 0.25 * rho * V * S * cbar**2
    qS = dynamic_pressure(rho, V) * S

    M = jnp.array([[my, 0.0, 0.0], [0.0, Ixs, -Ixzs], [0.0, -Ixzs, Izs]])
    C = jnp.array([
        [-rVS2 * d.CYbeta, -rVSc4 * d.CYp, -rVSc4 * d.CYr],
        [-rVSc2 * d.Clbeta, -rVScc4 * d.Clp, -rVScc4 * d.Clr],
        [-rVSc2 * d.Cnbeta, -rVScc4 * d.Cnp, -rVScc4 * d.Cnr],
    ])
    K = jnp.array([
        [k.kyy, kyphi - qS * CL, kypsi + qS * (d.CYbeta + CD)],
        [kyphi, kphiphi + zcs * T1s + MS1, kphipsi + qS * (cbar * d.Clbeta - zcs * CD)],
        [kypsi, kphipsi + MS2 - xcs * T1s, kpsipsi + qS * (cbar * d.Cnbeta + xcs * CD)],
    ])
    return _first_order(M, C, K)


def system_matrices(vehicle, speed, *, delta_T=None, elements=CABLE_ELEMENTS, thesis_lateral_quirk=False,
                    throw=True):
    """(AG, AT) at wind speed ``speed`` (m/s): the operating point (trim, cable, stiffnesses),
    then the two 6x6 matrices. With ``throw`` a speed below MIN_SPEED, no trim or no net
    lift raises (``jaxstat.operating.operating_point``)."""
    op = operating_point(vehicle, speed, delta_T=delta_T, elements=elements, throw=throw)
    return longitudinal_matrix(vehicle, op), lateral_matrix(vehicle, op, thesis_lateral_quirk=thesis_lateral_quirk)
