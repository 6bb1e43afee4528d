"""The operating-point pipeline: the state the linear model (and the optimiser's linear terms)
is built around, at one wind speed: trim (or an imposed angle of attack), the tether top
boundary condition (eqs 3.1-3.2), the PA-2 tether (eqs 3.40-3.41) and the cable stiffnesses
at the confluence point (eqs 4.23-4.24).

    op = operating_point(vehicle, 5.0)                  # trimmed
    op = operating_point(vehicle, 5.0, alpha=0.05)      # alpha imposed (the thesis's lateral quirk)

The tether is PA-2 with ``elements`` elements in a uniform wind equal to ``speed`` and the
ISA + delta_T density of each element's altitude, the confluence point at ``height`` (m MSL).

Where no state exists (no trim, or no net lift to hold the tether up) the state fields
``alpha``, ``T1``, ``gamma1`` and the cable hold a harmless substitute (alpha 0, the tether top
at twice the tether's weight and 45 deg), and wherever the result is not successful (also below
MIN_SPEED, where the linear cable model is 0/0) ``stiffness`` is built from a fixed,
non-degenerate substitute cable. Both are chosen with a double where, so the cable solve gets
valid input and no NaN reaches a gradient; ``speed``, ``delta_T``, ``height`` and ``rho`` are
always the condition asked for. The caller masks what it computes from such a point:
``has_state`` says where the state (and the cable) is the vehicle's own, ``result`` where the
whole operating point is. vmap-safe, jit-able, differentiable.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .arrays import is_concrete as _is_concrete
from .atmosphere import check_condition, density_and_validity, valid_condition
from .cache import loop_emitters_jit
from .constants import ISA_RHO0
from .errors import InputError, checked
from .statics import TrimResults, check_speed, net_static_lift, tension, trim, valid_speed
from .tether import (
    CableDerivatives,
    CableResults,
    CableSolution,
    ISADensityProfile,
    ConstantProfile,
    cable_derivatives,
    normal_drag_per_length,
    pa2,
    valid_top,
)

MIN_SPEED = 0.5
"""Smallest wind speed (m/s) at which the linear cable model is evaluated. As V -> 0 the cable
drag vanishes, the cable straightens and delta (eq 4.24) goes to zero like V^6 while its
terms go like V^2: at 0.5 m/s delta is 4e-8 of its largest term (about 8 digits left) and
the vertical stiffness kzz (infinite for an inextensible straight cable) is already
1.3e8 N/m; at 0 m/s the formulas are 0/0."""

CABLE_ELEMENTS = 100
"""PA-2 elements of the operating point's tether (the linear model's default)."""


class OperatingPointResults(eqx.Enumeration):
    """The outcome of ``operating_point``."""

    successful = ""
    no_trim = "no stable trim angle inside the bracket (the moment does not change sign from + to -)"
    trim_not_converged = "the trim solve did not converge"
    no_net_lift = "the tether top angle gamma1 <= 0: the net lift B + L - WS does not hold the tether up"
    below_min_speed = (f"the wind speed is below {MIN_SPEED} m/s, the smallest at which the linear cable model is "
                       "defined (the cable drag and delta of eq 4.24 vanish as V -> 0)")
    no_lift = ("the gross lift at this air density is at or below the structural weight: the aerostat cannot fly "
               "there")
    cable_failed = ("the PA-2 tether at this operating point does not solve: it folds back below the anchor or "
                    "is not finite (the tether is too long for its top tension)")
    invalid_condition = ("the condition is outside the model: the wind speed must be finite, from 0 to 100 m/s, and "
                         "the air finite (pressure heights -500 to 11000 m, ISA offsets -100 to +100 K, a positive "
                         "density)")


class OperatingPoint(eqx.Module):
    """The state at one wind speed (see the module docstring for failed points).

    speed (m/s), delta_T (K, ISA offset), height (m MSL of the confluence point), rho (air
    density at the confluence point, kg/m^3), alpha (rad: the trim angle or the imposed one),
    T1, gamma1 (N, rad: tension and angle at the confluence point, eqs 3.1-3.2), cable (the
    PA-2 ``CableSolution``), stiffness (``CableDerivatives``, eqs 4.23-4.24), result (an
    ``OperatingPointResults`` item), elements (PA-2 elements, static)."""

    speed: jnp.ndarray
    delta_T: jnp.ndarray
    height: jnp.ndarray
    rho: jnp.ndarray
    alpha: jnp.ndarray
    T1: jnp.ndarray
    gamma1: jnp.ndarray
    cable: CableSolution
    stiffness: CableDerivatives
    result: OperatingPointResults
    elements: int = eqx.field(static=True)

    @property
    def has_state(self):
        """True where alpha, T1, gamma1 and a solved cable are the vehicle's own (trimmed, or at
        the imposed alpha, with net lift and a tether that lays out to the anchor); False where
        they are the substitute or the cable failed."""
        R = OperatingPointResults
        return (self.result == R.successful) | (self.result == R.below_min_speed)




def check_operating_condition(vehicle, speed, *, delta_T=None, height=None, rho=None, alpha=None,
                              speed_name="speed"):
    """Host-side checks of an operating condition where it enters the library (concrete values
    only; traced ones are flagged by ``operating_point``'s result). Raises ``InputError``:
    speed (argument ``speed_name``) finite in [0, MAX_SPEED] m/s; delta_T and height inside the
    atmosphere model (``jaxstat.atmosphere``); rho finite and positive; alpha finite with
    |alpha| < 90 deg; the gross lift at the condition above the structural weight (argument
    ``delta_T``, ``height``, ``rho`` or ``mass.structural_weight_N``, with the deficit in N)."""
    check_speed(speed, speed_name)
    dT = vehicle.operating.delta_T if delta_T is None else delta_T
    h = vehicle.operating.height_m if height is None else height
    check_condition(h, dT, height_name="operating.height_m" if height is None else "height",
                    delta_T_name="operating.delta_T_K" if delta_T is None else "delta_T")
    if rho is not None and _is_concrete(rho):
        r = np.asarray(rho, dtype=float)
        if not np.all(np.isfinite(r) & (r > 0.0)):
            raise InputError("rho", f"the air density must be a finite positive number (kg/m^3), got {r.tolist()}")
    if alpha is not None and _is_concrete(alpha):
        a = np.asarray(alpha, dtype=float)
        if not np.all(np.isfinite(a) & (np.abs(a) < 0.5 * math.pi)):
            raise InputError("alpha", f"the angle of attack must be finite with |alpha| < 90 deg (pi/2 rad), got "
                             f"{a.tolist()} rad")
    if _is_concrete(vehicle, h, dT, rho):
        r = vehicle.air_density(delta_T=dT, height_m=h) if rho is None else rho
        lift = net_static_lift(vehicle, r)
        # inside jit even arithmetic on constants is staged (a tracer): the result code says it there
        if _is_concrete(lift) and not np.all(np.asarray(lift, dtype=float) > 0.0):
            Bg = float(np.min(np.asarray(vehicle.gross_lift(r))))
            WS = float(vehicle.mass.structural_weight)
            argument = ("rho" if rho is not None else "delta_T" if delta_T is not None else "height"
                        if height is not None else "mass.structural_weight_N")
            where = (f"at air density {float(np.min(r)):g} kg/m^3" if rho is not None
                     else f"at ISA{float(np.max(dT)):+g} K, {float(np.max(h)):g} m")
            raise InputError(argument, f"{where}: the gross lift Bg = {Bg:.1f} N is {WS - Bg:.1f} N short of the "
                             f"structural weight WS = {WS:.1f} N: the aerostat cannot fly there (raise the gas volume "
                             "or purity, lower the weight, or choose a colder condition)")


def operating_point(vehicle, speed, *, delta_T=None, height=None, rho=None, alpha=None, elements=CABLE_ELEMENTS,
                    throw=True) -> OperatingPoint:
    """The ``OperatingPoint`` of ``vehicle`` at wind speed ``speed`` (m/s).

    delta_T (K, default the vehicle's); height (m MSL of the confluence point, default the
    vehicle's operating height); rho (kg/m^3): the air density at the confluence point, default
    the ISA + delta_T density at ``height`` (the cable always takes the ISA + delta_T density of
    each element's altitude); alpha (rad): None trims (``jaxstat.statics.trim``), a value
    is imposed (T1, gamma1 then follow from eqs 3.1-3.2 at it); elements: PA-2 elements
    (static). Concrete input is checked first (``check_operating_condition``: InputError);
    traced input outside the model gives ``invalid_condition``, a gross lift at or below the
    structural weight ``no_lift``. With ``throw`` a point whose result is not successful raises:
    ``SolveError`` on the host where the result is concrete (eager calls of the jitted,
    callback-free core), inside the caller's jit with the result's message
    (``jaxstat.errors.checked``); with ``throw=False`` read ``result``.
    """
    check_operating_condition(vehicle, speed, delta_T=delta_T, height=height, rho=rho, alpha=alpha)
    speed = jnp.asarray(speed, dtype=float)
    dT = vehicle.operating.delta_T if delta_T is None else jnp.asarray(delta_T, dtype=float)
    h = vehicle.operating.height_m if height is None else jnp.asarray(height, dtype=float)
    rho = None if rho is None else jnp.asarray(rho, dtype=float)
    alpha = None if alpha is None else jnp.asarray(alpha, dtype=float)
    op = _operating_point(vehicle, speed, dT, h, rho, alpha, elements)
    return checked(op, op.result, "operating point", throw=throw,
                   describe=lambda i: f"at {float(speed):g} m/s, ISA{float(dT):+g} K, {float(h):g} m")


@loop_emitters_jit
def _operating_point(vehicle, speed, dT, h, rho, alpha, elements):
    """The callback-free core of ``operating_point`` (arrays, or None for rho and alpha)."""
    R = OperatingPointResults
    if rho is None:
        rho, ok = density_and_validity(h, dT)
    else:
        rho = jnp.asarray(rho, dtype=float)
        ok = valid_condition(h, dT) & jnp.isfinite(rho) & (rho > 0.0)
    ok = ok & valid_speed(speed)
    # where the condition is outside the model: a harmless one for the solves (double where)
    V, r = jnp.where(ok, speed, MIN_SPEED), jnp.where(ok, rho, ISA_RHO0)
    dT_s, h_s = jnp.where(ok, dT, 0.0), jnp.where(ok, h, 0.0)
    no_lift = ~(net_static_lift(vehicle, r) > 0.0)
    if alpha is None:
        t = trim(vehicle, V, rho=r, throw=False)
        # where the trim failed its angle is replaced (the result says so): the tension below is
        # evaluated at a harmless angle
        alpha = jnp.where(t.result == TrimResults.successful, t.alpha, 0.0)
        no_trim, not_converged = t.result == TrimResults.no_trim, t.result == TrimResults.not_converged
    else:
        alpha = jnp.asarray(alpha, dtype=float)
        no_trim = not_converged = jnp.asarray(False)
        ok = ok & jnp.isfinite(alpha)
        alpha = jnp.where(jnp.isfinite(alpha), alpha, 0.0)
    T1, gamma1 = tension(vehicle, alpha, V, r)

    result = R.where(valid_top(T1, gamma1), R.successful, R.no_net_lift)
    result = R.where(not_converged, R.trim_not_converged, result)
    result = R.where(no_trim, R.no_trim, result)
    result = R.where(no_lift, R.no_lift, result)
    result = R.where(ok, result, R.invalid_condition)
    result = R.where((speed < MIN_SPEED) & (result == R.successful), R.below_min_speed, result)
    speed_asked, rho_asked, dT_asked, h_asked = speed, rho, dT, h
    speed, rho, dT, h = V, r, dT_s, h_s

    # double where: where no state exists, a harmless one; the cable is solved at the real speed
    state = (result == R.successful) | (result == R.below_min_speed)
    tether = vehicle.tether
    wl = tether.unit_weight * tether.length
    alpha = jnp.where(state, alpha, 0.0)
    T1 = jnp.where(state, T1, 2.0 * wl)
    gamma1 = jnp.where(state, gamma1, 0.25 * jnp.pi)

    sol = pa2(T1, gamma1, length=tether.length, unit_weight=tether.unit_weight, diameter=tether.diameter,
              drag_coefficient=tether.drag_coefficient, wind=ConstantProfile(speed), density=ISADensityProfile(dT),
              top_altitude=h, elements=elements, throw=False)
    # a state whose tether does not solve (it folds back below the anchor): no operating point
    cable_failed = state & (sol.result != CableResults.successful)
    result = R.where(cable_failed, R.cable_failed, result)
    R_ok = result == R.successful
    # the stiffnesses of a point that is not successful come from a fixed substitute cable (top at
    # 45 deg and twice the tether's weight, anchor at 30 deg, the top at (0.5 l, 0.8 l) from it,
    # MIN_SPEED): not the vehicle's, but finite with finite derivatives
    l = tether.length
    nd = normal_drag_per_length(rho, jnp.where(R_ok, speed, MIN_SPEED), tether.diameter, tether.drag_coefficient)
    sub = (2.0 * wl, 0.25 * jnp.pi, 2.0 * wl - 0.8 * wl, jnp.pi / 6.0, 0.5 * l, 0.8 * l)
    real = (T1, gamma1, sol.T0, sol.gamma0, sol.blowby, sol.height)
    k_in = [jnp.where(R_ok, r, s_) for r, s_ in zip(real, sub)]
    stiffness = cable_derivatives(*k_in, length=l, unit_weight=tether.unit_weight, nd=nd)
    return OperatingPoint(speed=speed_asked, delta_T=jnp.asarray(dT_asked, dtype=float),
                          height=jnp.asarray(h_asked, dtype=float), rho=rho_asked, alpha=alpha, T1=T1, gamma1=gamma1, cable=sol, stiffness=stiffness, result=result,
                          elements=elements)


__all__ = ["CABLE_ELEMENTS", "MIN_SPEED", "OperatingPoint", "OperatingPointResults", "check_operating_condition",
           "operating_point"]
