"""Trim and static longitudinal stability (thesis §3.3, eqs 3.12-3.22).

The pitching-moment balance about the combined CM (eq 3.14) is solved for the trim angle
by bisection then Newton on a bracket (|alpha| < 30 deg by default: with the CG moved a spurious root
near -53 deg exists), with implicit differentiation (``jaxstat.numerics.implicit``), so
the derivative of alpha_t with respect to any vehicle parameter is exact.

The balance is solved in dimensional form, Mg(alpha) = 0, which is regular at zero wind;
Cmg = Mg / (q0 S c) (eq 3.16) is reported where q0 > 0.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..aero import coefficient_slopes, transfer_to_cm
from ..arrays import pad_sweep, unpad_sweep
from ..atmosphere import check_condition, density_and_validity
from ..cache import LOOP_EMITTERS, cached, loop_emitters_jit
from ..constants import ISA_RHO0
from ..errors import InputError, checked
from ..numerics.implicit import implicit_root, no_gradient
from ..vehicle import Aerostat
from ._inputs import check_density, check_lift, check_speed, concrete, net_static_lift, valid_density, valid_speed
from ._tension import aerodynamic_forces, dynamic_pressure, tension_of

TRIM_BRACKET = math.radians(30.0)


class TrimResults(eqx.Enumeration):
    """The outcome of a trim solve (``TrimResult.result``)."""

    successful = ""
    no_trim = "no stable trim angle inside the bracket (the moment does not change sign from + to -)"
    not_converged = "the trim solve did not converge"
    no_lift = ("the gross lift at this air density is at or below the structural weight: the aerostat cannot fly "
               "there")
    invalid_condition = ("the condition is outside the model: the wind speed must be finite, from 0 to 100 m/s, and "
                         "the air finite (pressure heights -500 to 11000 m, ISA offsets -100 to +100 K, a positive "
                         "density)")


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
    """Cmg = Mg / (q0 S c), eq 3.16 (or eq 3.21 with ``approximate``). Needs a dynamic pressure
    q0 > 0: concrete speeds are checked (``InputError("speed")`` at 0 m/s, or where q0 underflows
    to 0 at a speed that is positive but tiny)."""
    qSc = check_moment_inputs(vehicle, speed, rho)
    return moment_about_cg(vehicle, alpha, speed, rho, approximate=approximate) / qSc


def check_moment_inputs(vehicle, speed, rho):
    """The checks of ``moment_coefficient`` (speed, density, q0 > 0 where concrete), for a caller
    that evaluates Cmg inside its own compiled function; returns q0 S c."""
    check_speed(speed)
    check_density(rho)
    qSc = dynamic_pressure(rho, speed) * vehicle.envelope.reference_area * vehicle.envelope.reference_length
    if concrete(qSc) and not np.all(np.asarray(qSc) > 0.0):
        raise InputError("speed", f"Cmg = Mg / (q0 S c) needs a dynamic pressure q0 > 0; at {np.min(speed):g} m/s "
                         "q0 is 0 (use the dimensional moment Mg at zero wind)")
    return qSc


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
    at zero wind); stable (dMg/dalpha < 0, eq 3.17); T1 (N), gamma1 (rad) at trim; result: a
    ``TrimResults`` item (``TrimResults.successful`` where trimmed)."""

    alpha: jnp.ndarray
    dMg_dalpha: jnp.ndarray
    dCmg_dalpha: jnp.ndarray
    stable: jnp.ndarray
    T1: jnp.ndarray
    gamma1: jnp.ndarray
    result: TrimResults


def trim_residual_scale(vehicle: Aerostat, rho):
    """B c (N m): the scale of the trim residual Mg / (B c), which is dimensionless and
    regular at zero wind (B the buoyancy at air density rho, c the reference length)."""
    return vehicle.buoyancy(rho) * vehicle.envelope.reference_length


def _residual(alpha, args):
    vehicle, speed, rho, approximate = args
    scale = trim_residual_scale(vehicle, rho)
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
    """Trim angle (rad) and its ``TrimResults`` item; differentiable (implicit function theorem).

    Twelve bisection steps on [-bracket, bracket] locate the stable root (Mg changing from +
    to -) to 0.03 deg; Newton's method (optimistix) then converges it, without gradient; the
    derivative is the implicit function theorem's (``jaxstat.numerics.implicit``).
    """
    lo, hi = -bracket, bracket
    args = (vehicle, speed, rho, approximate)
    f_lo, f_hi = _residual(lo, args), _residual(hi, args)
    bracketed = (f_lo > 0.0) & (f_hi < 0.0)
    y0 = _bracketing_start(args, jnp.asarray(lo, float), jnp.asarray(hi, float))
    import optimistix as optx  # on demand: a warm process runs the cached program without it

    solver = optx.Newton(rtol=1e-13, atol=1e-13)
    sol = optx.root_find(_residual, solver, y0, args=no_gradient(args), throw=False, max_steps=32)
    alpha = implicit_root(_residual, sol.value, args)
    converged = (sol.result == optx.RESULTS.successful) & (jnp.abs(alpha) <= bracket)
    result = TrimResults.where(
        bracketed, TrimResults.where(converged, TrimResults.successful, TrimResults.not_converged), TrimResults.no_trim
    )
    return alpha, result


def _condition_text(vehicle, delta_T, rho):
    if rho is not None:
        return f"at air density {float(rho):g} kg/m^3"
    dT = vehicle.operating.delta_T if delta_T is None else delta_T
    return f"at ISA{float(dT):+g} K, {float(vehicle.operating.height_m):g} m"


def check_trim_condition(vehicle: Aerostat, speed, *, delta_T=None, rho=None):
    """The host-side checks of ``trim_condition`` alone (``InputError``; traced values pass),
    for a caller whose compiled core computes the condition itself."""
    check_speed(speed)
    if rho is None:
        dT = vehicle.operating.delta_T if delta_T is None else delta_T
        check_condition(vehicle.operating.height_m, dT, height_name="operating.height_m",
                        delta_T_name="operating.delta_T_K" if delta_T is None else "delta_T")
        argument = "mass.structural_weight_N" if delta_T is None else "delta_T"
        if concrete(vehicle, dT):  # inside the model's range (checked above): the density is air_density's
            rho_host = vehicle.air_density(delta_T=None if delta_T is None else np.asarray(dT, dtype=float))
            check_lift(vehicle, rho_host, argument, lambda i: _condition_text(vehicle, delta_T, None))
    else:
        check_density(rho)
        if concrete(vehicle, rho):
            check_lift(vehicle, rho, "rho", lambda i: _condition_text(vehicle, delta_T, rho))


def trim_condition(vehicle: Aerostat, speed, *, delta_T=None, rho=None):
    """Check a trim condition where it enters the library and return (speed, rho, ok).

    Concrete values are checked on the host (``InputError``, ``check_trim_condition``): speed
    finite in [0, MAX_SPEED] m/s (argument ``speed``); delta_T (and the vehicle's operating
    height) inside the atmosphere model, or rho finite and positive; the gross lift there above
    the structural weight (argument ``delta_T``, ``rho``, or ``mass.structural_weight_N`` at the
    vehicle's own condition, with the deficit in N). ``ok`` is the traced counterpart of the
    first two (jnp bool); where it is False, speed and rho are a harmless substitute (0 m/s, the
    ISA sea-level density), so the solve stays NaN-free and its result says why.
    """
    check_trim_condition(vehicle, speed, delta_T=delta_T, rho=rho)
    speed = jnp.asarray(speed, dtype=float)
    if rho is None:
        dT = vehicle.operating.delta_T if delta_T is None else delta_T
        rho, ok = density_and_validity(vehicle.operating.height_m, jnp.asarray(dT, dtype=float))
    else:
        rho = jnp.asarray(rho, dtype=float)
        ok = valid_density(rho)
    ok = ok & valid_speed(speed)
    return jnp.where(ok, speed, 0.0), jnp.where(ok, rho, ISA_RHO0), ok


def trim(vehicle: Aerostat, speed, *, delta_T=None, rho=None, approximate=False, throw=True):
    """Trim at wind speed ``speed`` (m/s) and ISA+``delta_T`` (K, default the vehicle's), or at
    air density ``rho`` (kg/m^3).

    Returns a ``TrimResult``. Bad concrete input raises ``InputError`` (``trim_condition``);
    traced input outside the model gives ``TrimResults.invalid_condition``, a gross lift at or
    below the structural weight ``TrimResults.no_lift``. With ``throw`` (the default) a case
    without trim raises ``SolveError`` on the host (an eager call: the solve is one jitted,
    callback-free core) and inside the caller's jit an error with its ``TrimResults`` message
    (``jaxstat.errors.checked``); under vmap use ``throw=False`` and read ``result``.
    """
    speed, rho, ok = trim_condition(vehicle, speed, delta_T=delta_T, rho=rho)
    out = _trim(vehicle, speed, rho, ok, approximate=approximate)
    return checked(out, out.result, "trim", throw=throw,
                   describe=lambda i: f"at {float(np.ravel(np.asarray(speed))[i]):g} m/s")


@loop_emitters_jit
def _trim(vehicle: Aerostat, speed, rho, ok, *, approximate=False):
    """The callback-free core of ``trim`` at a checked condition (``trim_condition``)."""
    alpha, result = trim_alpha(vehicle, speed, rho, approximate=approximate)
    result = TrimResults.where(net_static_lift(vehicle, rho) > 0.0, result, TrimResults.no_lift)
    result = TrimResults.where(ok, result, TrimResults.invalid_condition)
    dMg = jax.grad(lambda a: moment_about_cg(vehicle, a, speed, rho, approximate=approximate))(alpha)
    qSc = dynamic_pressure(rho, speed) * vehicle.envelope.reference_area * vehicle.envelope.reference_length
    if approximate:
        slope = moment_slope_approximate(vehicle, alpha, speed, rho)
    else:
        slope = dMg / jnp.where(qSc > 0.0, qSc, 1.0)
    slope = jnp.where(qSc > 0.0, slope, -jnp.inf)
    T1, gamma1 = tension_of(vehicle, alpha, speed, rho)
    return TrimResult(alpha=alpha, dMg_dalpha=dMg, dCmg_dalpha=slope, stable=dMg < 0.0, T1=T1, gamma1=gamma1,
                      result=result)


def trim_sweep(vehicle: Aerostat, speeds, delta_Ts, *, approximate=False):
    """Trim over a grid of speeds (m/s) x temperatures (ISA + K) in one jitted call.

    Returns a TrimResult whose leaves have shape (len(delta_Ts), len(speeds)); cases that
    do not trim carry a ``result`` other than ``TrimResults.successful`` instead of
    stopping the batch. Concrete input is checked first (``InputError``): speeds finite in
    [0, MAX_SPEED] m/s (argument ``speeds``), delta_Ts inside the atmosphere model and the
    gross lift at each above the structural weight (argument ``delta_Ts``, with the deficit).
    A concrete sweep runs padded to a multiple of 64 speeds
    (``jaxstat.arrays.pad_sweep``), so that sweeps of other lengths share its compiled program;
    the result has the caller's length.
    """
    check_speed(speeds, "speeds")
    check_condition(vehicle.operating.height_m, delta_Ts, height_name="operating.height_m", delta_T_name="delta_Ts")
    if concrete(vehicle, delta_Ts):
        dTs = np.atleast_1d(np.asarray(delta_Ts, dtype=float))
        check_lift(vehicle, vehicle.air_density(delta_T=dTs), "delta_Ts",
                   lambda i: _condition_text(vehicle, dTs[i], None))
    swept, n = pad_sweep(speeds, vehicle, delta_Ts)  # sweeps of other lengths share its program
    return unpad_sweep(_trim_sweep(vehicle, swept, delta_Ts, approximate=approximate), None, n)


@cached(name="trim_sweep", compiler_options=LOOP_EMITTERS)
def _trim_sweep(vehicle: Aerostat, speeds, delta_Ts, *, approximate=False):
    speeds = jnp.asarray(speeds, dtype=float)
    delta_Ts = jnp.asarray(delta_Ts, dtype=float)

    def one(v, dT):
        return trim(vehicle, v, delta_T=dT, approximate=approximate, throw=False)

    return jax.vmap(lambda dT: jax.vmap(lambda v: one(v, dT))(speeds))(delta_Ts)
