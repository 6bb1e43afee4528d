"""Trim and static longitudinal stability (thesis §3.3, eqs 3.12-3.22).

The pitching-moment balance about the combined CM (eq 3.14) is solved for the trim angle
by bisection then Newton on a bracket (|alpha| < 30 deg by default: with the CG moved a spurious root
near -53 deg exists), with implicit differentiation (optimistix ``ImplicitAdjoint``), so
the derivative of alpha_t with respect to any vehicle parameter is exact.

The balance is solved in dimensional form, Mg(alpha) = 0, which is regular at zero wind;
Cmg = Mg / (q0 S c) (eq 3.16) is reported where q0 > 0.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from ..aero import coefficient_slopes, transfer_to_cm
from ..atmosphere import purity_from_gross_lift
from ..vehicle import Aerostat, with_combined_cg
from .tension import aerodynamic_forces, dynamic_pressure, tension

TRIM_BRACKET = math.radians(30.0)

RESULT_OK = 0
RESULT_NO_TRIM = 1
RESULT_NOT_CONVERGED = 2
RESULT_MESSAGES = {
    RESULT_OK: "trimmed",
    RESULT_NO_TRIM: "no stable trim angle inside the bracket (the moment does not change sign from + to -)",
    RESULT_NOT_CONVERGED: "the trim solve did not converge",
}


def moment_about_cg(vehicle: Aerostat, alpha, speed, rho, *, approximate=False):
    """Total pitching moment about the combined CM, Mg (N m, nose-up positive).

    Full form: eq 3.13 with eqs 3.6-3.7 (= eq 3.14's left side). ``approximate``: eq 3.20
    (ZB = ZG = 0, small alpha).
    """
    L, D, Mn = aerodynamic_forces(vehicle, alpha, speed, rho)
    B = vehicle.buoyancy(rho)
    Bg = vehicle.gross_lift(rho)
    WS = vehicle.mass.structural_weight
    XG, ZG = vehicle.centre_of_mass(rho)
    XB, ZB = vehicle.mass.XB, vehicle.mass.ZB
    XC, ZC = vehicle.XC, vehicle.ZC
    qSc = dynamic_pressure(rho, speed) * vehicle.envelope.reference_area * vehicle.envelope.reference_length
    if approximate:
        W = WS + vehicle.gas_weight(rho)
        return (
            Mn
            + (XC * L - (XB - XC) * B + (XG - XC) * W + ZC * D)
            + (XC * D - ZC * B + ZC * W - ZC * L) * alpha
        )
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    CL, CD, Cmn = vehicle.aero.coefficients(alpha)
    aero_about_cm = qSc * transfer_to_cm(CL, CD, Cmn, alpha, XG, ZG, vehicle.envelope.reference_length)
    return (
        aero_about_cm  # Mn + Fa ZG + Fn XG
        + (XG - XB) * B * c
        - (ZG - ZB) * B * s
        - (Bg + L - WS) * ((XG - XC) * c + (ZC - ZG) * s)
        + D * ((ZC - ZG) * c - (XG - XC) * s)
    )


def moment_coefficient(vehicle, alpha, speed, rho, *, approximate=False):
    """Cmg = Mg / (q0 S c), eq 3.16 (or eq 3.21 with ``approximate``). Needs speed > 0."""
    qSc = dynamic_pressure(rho, speed) * vehicle.envelope.reference_area * vehicle.envelope.reference_length
    return moment_about_cg(vehicle, alpha, speed, rho, approximate=approximate) / qSc


def moment_slope_closed_form(vehicle, alpha, speed, rho):
    """dCmg/dalpha (per rad) from the closed form eq 3.18 (for cross-checking autodiff)."""
    (CL, CD, _), (CLa, CDa, Cmna) = coefficient_slopes(vehicle.aero, alpha)
    q = dynamic_pressure(rho, speed)
    S, cbar = vehicle.envelope.reference_area, vehicle.envelope.reference_length
    B, Bg, WS = vehicle.buoyancy(rho), vehicle.gross_lift(rho), vehicle.mass.structural_weight
    XG, ZG = vehicle.centre_of_mass(rho)
    XB, ZB, XC, ZC = vehicle.mass.XB, vehicle.mass.ZB, vehicle.XC, vehicle.ZC
    c, s = jnp.cos(alpha), jnp.sin(alpha)
    return (
        Cmna
        - ZG / cbar * (CL * c + CD * s + CLa * s - CDa * c)
        - XG / cbar * (CL * s - CD * c - CLa * c - CDa * s)
        - B / (q * S * cbar) * ((XG - XB) * s + (ZG - ZB) * c)
        + (CL + (Bg - WS) / (q * S)) / cbar * ((XG - XC) * s - (ZC - ZG) * c)
        - ((XG - XC) * c + (ZC - ZG) * s) * CLa / cbar
        - CD / cbar * ((ZC - ZG) * s + (XG - XC) * c)
        + ((ZC - ZG) * c - (XG - XC) * s) * CDa / cbar
    )


def moment_slope_approximate(vehicle, alpha, speed, rho):
    """dCmg/dalpha (per rad) of the approximate expression, eq 3.22."""
    (CL, CD, _), (CLa, CDa, Cmna) = coefficient_slopes(vehicle.aero, alpha)
    q = dynamic_pressure(rho, speed)
    S, cbar = vehicle.envelope.reference_area, vehicle.envelope.reference_length
    B, W = vehicle.buoyancy(rho), vehicle.total_weight(rho)
    XC, ZC = vehicle.XC, vehicle.ZC
    return (
        Cmna
        - ZC / cbar * (CL + CLa * alpha - CDa)
        + XC / cbar * (CD + CLa + CDa * alpha)
        - (B - W) * ZC / (q * S * cbar)
    )


class TrimResult(eqx.Module):
    """Trim at one condition. alpha (rad); dMg_dalpha (N m/rad); dCmg_dalpha (per rad, inf
    at zero wind); stable (dMg/dalpha < 0, eq 3.17); T1 (N), gamma1 (rad) at trim; result:
    RESULT_OK, RESULT_NO_TRIM or RESULT_NOT_CONVERGED."""

    alpha: jnp.ndarray
    dMg_dalpha: jnp.ndarray
    dCmg_dalpha: jnp.ndarray
    stable: jnp.ndarray
    T1: jnp.ndarray
    gamma1: jnp.ndarray
    result: jnp.ndarray


def _residual(alpha, args):
    vehicle, speed, rho, approximate = args
    scale = vehicle.buoyancy(rho) * vehicle.envelope.reference_length
    return moment_about_cg(vehicle, alpha, speed, rho, approximate=approximate) / scale


def _bracketing_start(args, lo, hi, steps=12):
    """A few bisection steps (no gradient) to start Newton inside the stable root's basin."""

    def body(_, bounds):
        a, b = bounds
        mid = 0.5 * (a + b)
        go_right = _residual(mid, args) > 0.0  # Mg > 0 below the stable root
        return jnp.where(go_right, mid, a), jnp.where(go_right, b, mid)

    a, b = jax.lax.fori_loop(0, steps, body, (lo, hi))
    return jax.lax.stop_gradient(0.5 * (a + b))


def trim_alpha(vehicle: Aerostat, speed, rho, *, approximate=False, bracket=TRIM_BRACKET):
    """Trim angle (rad) and a result code; differentiable (implicit function theorem).

    Twelve bisection steps on [-bracket, bracket] locate the stable root (Mg changing from +
    to -) to 0.03 deg; Newton's method (optimistix, implicit adjoint) then converges it.
    """
    lo, hi = -bracket, bracket
    args = (vehicle, speed, rho, approximate)
    f_lo, f_hi = _residual(lo, args), _residual(hi, args)
    bracketed = (f_lo > 0.0) & (f_hi < 0.0)
    y0 = _bracketing_start(args, jnp.asarray(lo, float), jnp.asarray(hi, float))
    solver = optx.Newton(rtol=1e-13, atol=1e-13)
    sol = optx.root_find(_residual, solver, y0, args=args, throw=False, max_steps=32,
                         adjoint=optx.ImplicitAdjoint())
    converged = (sol.result == optx.RESULTS.successful) & (jnp.abs(sol.value) <= bracket)
    result = jnp.where(bracketed, jnp.where(converged, RESULT_OK, RESULT_NOT_CONVERGED), RESULT_NO_TRIM)
    return sol.value, result


def trim(vehicle: Aerostat, speed, *, delta_T=None, rho=None, approximate=False, throw=True):
    """Trim at wind speed ``speed`` (m/s) and ISA+``delta_T`` (K, default the vehicle's).

    Returns a ``TrimResult``. With ``throw`` (the default) a case without trim raises
    inside jit (``equinox.error_if``); under vmap use ``throw=False`` and read ``result``.
    """
    speed = jnp.asarray(speed, dtype=float)
    rho = vehicle.air_density(delta_T=delta_T) if rho is None else rho
    alpha, result = trim_alpha(vehicle, speed, rho, approximate=approximate)
    if throw:
        alpha = eqx.error_if(alpha, result != RESULT_OK, "no trim found: the moment about the CG has no stable "
                             "root with |alpha| < 30 deg; check XG, ZG, XC, ZC and the coefficients")
    dMg = jax.grad(lambda a: moment_about_cg(vehicle, a, speed, rho, approximate=approximate))(alpha)
    qSc = dynamic_pressure(rho, speed) * vehicle.envelope.reference_area * vehicle.envelope.reference_length
    if approximate:
        slope = moment_slope_approximate(vehicle, alpha, speed, rho)
    else:
        slope = dMg / jnp.where(qSc > 0.0, qSc, 1.0)
    slope = jnp.where(qSc > 0.0, slope, -jnp.inf)
    T1, gamma1 = tension(vehicle, alpha, speed, rho)
    return TrimResult(alpha=alpha, dMg_dalpha=dMg, dCmg_dalpha=slope, stable=dMg < 0.0, T1=T1, gamma1=gamma1,
                      result=result)


@eqx.filter_jit
def trim_sweep(vehicle: Aerostat, speeds, delta_Ts, *, approximate=False):
    """Trim over a grid of speeds (m/s) x temperatures (ISA + K) in one jitted call.

    Returns a TrimResult whose leaves have shape (len(delta_Ts), len(speeds)); cases that
    do not trim carry result != 0 instead of stopping the batch.
    """
    speeds = jnp.asarray(speeds, dtype=float)
    delta_Ts = jnp.asarray(delta_Ts, dtype=float)

    def one(v, dT):
        return trim(vehicle, v, delta_T=dT, approximate=approximate, throw=False)

    return jax.vmap(lambda dT: jax.vmap(lambda v: one(v, dT))(speeds))(delta_Ts)


# ----------------------------------------------------------------------------------------
# Sensitivities: exact derivatives in place of the thesis's ±10% studies
# ----------------------------------------------------------------------------------------

SENSITIVITY_PARAMETERS = ("XC", "ZC", "XG", "ZG", "XB", "ZB", "CL", "CD", "Cmn", "Bg", "WS")
SENSITIVITY_UNITS = {
    "XC": "m", "ZC": "m", "XG": "m", "ZG": "m", "XB": "m", "ZB": "m",
    "CL": "1", "CD": "1", "Cmn": "1", "Bg": "N", "WS": "N",
}


def nominal_parameters(vehicle: Aerostat, rho):
    """The design parameters of SENSITIVITY_PARAMETERS at air density rho, as a dict of arrays.

    CL, CD, Cmn are the curve scale factors; Bg the gross lift (N) at rho; WS the structural
    weight (N). XG, ZG are the combined CM at rho.
    """
    XG, ZG = vehicle.centre_of_mass(rho)
    return {
        "XC": vehicle.XC, "ZC": vehicle.ZC, "XG": XG, "ZG": ZG, "XB": vehicle.mass.XB, "ZB": vehicle.mass.ZB,
        "CL": vehicle.aero.CL_scale, "CD": vehicle.aero.CD_scale, "Cmn": vehicle.aero.Cmn_scale,
        "Bg": vehicle.gross_lift(rho), "WS": vehicle.mass.structural_weight,
    }


def apply_parameters(vehicle: Aerostat, params, rho):
    """A vehicle with the given parameters (any subset of SENSITIVITY_PARAMETERS) set.

    Order matters and is fixed: weights and gas first, then the centre of buoyancy, then
    the combined CM (XG, ZG move the structural CM at rho, holding the combined CM).
    """
    nominal = nominal_parameters(vehicle, rho)
    p = {**nominal, **params}
    v = eqx.tree_at(lambda a: a.mass.structural_weight, vehicle, jnp.asarray(p["WS"], float))
    purity = purity_from_gross_lift(p["Bg"], v.envelope.gas_volume, rho)
    v = eqx.tree_at(lambda a: a.purity, v, jnp.asarray(purity, float))
    v = eqx.tree_at(lambda a: (a.mass.XB, a.mass.ZB, a.XC, a.ZC), v,
                    tuple(jnp.asarray(p[k], float) for k in ("XB", "ZB", "XC", "ZC")))
    v = eqx.tree_at(lambda a: (a.aero.CL_scale, a.aero.CD_scale, a.aero.Cmn_scale), v,
                    tuple(jnp.asarray(p[k], float) for k in ("CL", "CD", "Cmn")))
    return with_combined_cg(v, p["XG"], p["ZG"], rho)


@eqx.filter_jit
def sensitivities(vehicle: Aerostat, speeds, *, delta_T=None):
    """d(alpha_t)/dp (rad per unit of p) and d(dCmg/dalpha)/dp for every parameter p of
    SENSITIVITY_PARAMETERS, at each speed (m/s), by reverse mode through the implicit trim.

    Returns (dalpha, dslope): dicts of arrays over speeds.
    """
    speeds = jnp.asarray(speeds, dtype=float)
    rho = vehicle.air_density(delta_T=delta_T)
    p0 = nominal_parameters(vehicle, rho)

    def outputs(p, speed):
        v = apply_parameters(vehicle, p, rho)
        t = trim(v, speed, rho=rho, throw=False)
        return t.alpha, t.dCmg_dalpha

    def one(speed):
        da = jax.grad(lambda p: outputs(p, speed)[0])(p0)
        ds = jax.grad(lambda p: outputs(p, speed)[1])(p0)
        return da, ds

    return jax.vmap(one)(speeds)
