"""A design problem: a vehicle, named design variables with bounds, operating conditions
and an objective.

Design variables are the thesis symbols of ``jaxstat.statics.SENSITIVITY_PARAMETERS``
(XC, ZC, XG, ZG, XB, ZB, CL, CD, Cmn, Bg, WS), set on the vehicle by
``jaxstat.statics.equilibrium.apply_parameters`` at the vehicle's operating condition
(so XG, ZG are the combined CM there, as a vehicle loaded with ``set={"XG": ...}`` reads them; at
another temperature the gas weight, and so the combined CM, moves). Trim at every speed and
temperature comes from ``jaxstat.statics.trim`` with ``throw=False``; its gradient with
respect to the design is exact (implicit differentiation of the moment balance).

Where a condition does not trim inside the search bracket (|alpha| < 30 deg), the trim
angle is continued past the bracket end by the normalised moment left there: the objective
then grows (a penalty) and its gradient points back towards designs that trim.
"""

from __future__ import annotations

import math
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxstat.arrays import as_float as _asarray
from jaxstat.atmosphere import check_condition
from jaxstat.cache import LOOP_EMITTERS, cached, loop_emitters_jit
from jaxstat.errors import InputError, result_message, succeeded
from jaxstat.statics import (
    SENSITIVITY_PARAMETERS,
    SENSITIVITY_UNITS,
    TRIM_BRACKET,
    TrimResults,
    apply_parameters,
    check_speed,
    moment_about_cg,
    nominal_parameters,
    tension,
    trim,
    trim_residual_scale,
)
from jaxstat.vehicle import Aerostat

from .objectives import Evaluation, Objective, as_objective

DESIGN_VARIABLES = SENSITIVITY_PARAMETERS
UNITS = SENSITIVITY_UNITS


def _continued_alpha(vehicle, alpha, speed, rho):
    """alpha where the moment changes sign inside the bracket (trimmed, or a trim solve that
    did not converge there: its last iterate); past the bracket end otherwise (rad).

    No trim with the moment still nose-up at +30 deg: alpha = 30 deg + residual(30 deg);
    still nose-down at -30 deg: alpha = -30 deg + residual(-30 deg) (residual = Mg/(B c),
    dimensionless, read as radians). Continuous where a trim leaves the bracket.
    """
    scale = trim_residual_scale(vehicle, rho)
    f_hi = moment_about_cg(vehicle, TRIM_BRACKET, speed, rho) / scale
    f_lo = moment_about_cg(vehicle, -TRIM_BRACKET, speed, rho) / scale
    above = TRIM_BRACKET + jnp.maximum(f_hi, 0.0)
    below = -TRIM_BRACKET + jnp.minimum(f_lo, 0.0)
    beyond = jnp.where(f_hi >= 0.0, above, below)
    bracketed = (f_lo > 0.0) & (f_hi < 0.0)  # the bracket test of jaxstat.statics.trim_alpha
    return jnp.where(bracketed, alpha, beyond)


class DesignProblem(eqx.Module):
    """vehicle; names (static): design variables; lower, upper: bounds (units of UNITS);
    speeds (m/s) and delta_Ts (K, ISA offsets): the operating conditions (every pair);
    objective: an ``optimize.objectives.Objective``.

    Build it with ``design_problem(...)``, which checks the input.
    """

    vehicle: Aerostat
    names: tuple = eqx.field(static=True)
    lower: jnp.ndarray = eqx.field(converter=_asarray)
    upper: jnp.ndarray = eqx.field(converter=_asarray)
    speeds: jnp.ndarray = eqx.field(converter=_asarray)
    delta_Ts: jnp.ndarray = eqx.field(converter=_asarray)
    objective: Objective

    # --- variables ------------------------------------------------------------------
    def to_unit(self, x):
        """Physical design -> the unit box [0, 1]^n the solvers work in."""
        return (jnp.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, u):
        return self.lower + u * (self.upper - self.lower)

    def design_vehicle(self, x) -> Aerostat:
        """The vehicle with the design ``x`` (physical units) applied (on the host: one cached
        program)."""
        if not isinstance(x, jax.core.Tracer) and not any(
                isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(self.vehicle)):
            return _design_vehicle_program(self.vehicle, tuple(self.names), np.asarray(x, dtype=float))
        return _design_vehicle(self.vehicle, tuple(self.names), x)

    def nominal(self):
        """The vehicle's own values of the design variables (numpy)."""
        p = nominal_values(self.vehicle)
        return np.array([float(p[n]) for n in self.names])

    # --- evaluation -----------------------------------------------------------------
    def evaluate(self, x) -> Evaluation:
        v = self.design_vehicle(x)
        rho = jax.vmap(lambda dT: v.air_density(delta_T=dT))(self.delta_Ts)

        def one(speed, r):
            t = trim(v, speed, rho=r, throw=False)
            ok = t.result == TrimResults.successful
            alpha = _continued_alpha(v, t.alpha, speed, r)
            T1, gamma1 = tension(v, alpha, speed, r)  # = t.T1, t.gamma1 where trimmed
            return alpha, ok, t.dCmg_dalpha, T1, gamma1, t.result

        alpha, ok, slope, T1, gamma1, result = jax.vmap(lambda r: jax.vmap(lambda s: one(s, r))(self.speeds))(rho)
        return Evaluation(vehicle=v, speeds=self.speeds, delta_Ts=self.delta_Ts, rho=rho, alpha=alpha, trimmed=ok,
                          dCmg_dalpha=slope, T1=T1, gamma1=gamma1, result=result)

    def __call__(self, x):
        """The objective at the physical design x (scalar)."""
        return self.objective(self.evaluate(x))

    def term_values(self, x):
        return self.objective.values(self.evaluate(x))

    def unit_value(self, u):
        """The objective as a function of the unit-box variables."""
        return self(self.from_unit(u))


def _check_finite(name, value, what):
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(float(value))):
        raise InputError(what, f"{name}={value!r}: must be a finite number")


def _design_vehicle(vehicle, names, x):
    x = jnp.asarray(x, dtype=float)
    return apply_parameters(vehicle, {n: x[i] for i, n in enumerate(names)}, vehicle.air_density())


def _nominal_values(vehicle, rho=None):
    return nominal_parameters(vehicle, vehicle.air_density() if rho is None else rho)


# the host evaluations of the command line (each one program, from the cache in a warm process)
_design_vehicle_program = cached(_design_vehicle, name="design_vehicle", compiler_options=LOOP_EMITTERS)
_nominal_program = cached(_nominal_values, name="design_nominal", compiler_options=LOOP_EMITTERS)


def nominal_values(vehicle: Aerostat, rho=None) -> dict:
    """``jaxstat.statics.nominal_parameters`` of ``vehicle`` at air density ``rho`` (default: its
    operating condition), as one cached program where the inputs are concrete."""
    if rho is not None and not isinstance(rho, jax.core.Tracer):
        rho = np.asarray(rho, dtype=float)
    return _nominal_program(vehicle, rho)


def design_problem(vehicle: Aerostat, bounds, *, speeds, objective, delta_Ts=None) -> DesignProblem:
    """Check the input and build a ``DesignProblem``.

    bounds: {name: (low, high)} in the order of the design vector; names from
    DESIGN_VARIABLES; need low < high. speeds (m/s, >= 0); delta_Ts (K; default the
    vehicle's operating ISA offset). Raises ``InputError`` with the field, value and what
    is allowed. Each objective term checks the conditions (``AbstractTerm.check``): e.g. the
    stability margin warns that speeds below 0.5 m/s are left out of it.
    """
    if not bounds:
        raise InputError("bounds", "give at least one design variable with its (low, high) range")
    names, lower, upper = [], [], []
    for name, pair in bounds.items():
        if name not in DESIGN_VARIABLES:
            raise InputError(
                "bounds", f"{name}: not a vehicle design parameter; choose from {', '.join(DESIGN_VARIABLES)}"
            )
        try:
            lo, hi = pair
        except (TypeError, ValueError):
            raise InputError("bounds", f"{name}={pair!r}: expected (low, high)") from None
        _check_finite(name, lo, "bounds")
        _check_finite(name, hi, "bounds")
        if not float(lo) < float(hi):
            raise InputError("bounds", f"{name}=({lo:g}, {hi:g}): empty or inverted range; need low < high")
        names.append(name)
        lower.append(float(lo))
        upper.append(float(hi))
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    if speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
        raise InputError("speeds", f"{speeds.tolist()}: need at least one finite speed >= 0 m/s")
    check_speed(speeds, "speeds")  # and at most MAX_SPEED
    if delta_Ts is None:
        delta_Ts = [float(vehicle.operating.delta_T)]
    delta_Ts = np.atleast_1d(np.asarray(delta_Ts, dtype=float))
    if delta_Ts.size == 0 or not np.all(np.isfinite(delta_Ts)):
        raise InputError("delta_Ts", f"{delta_Ts.tolist()}: need at least one finite ISA offset (K)")
    check_condition(vehicle.operating.height_m, delta_Ts, height_name="operating.height_m", delta_T_name="delta_Ts")
    objective = as_objective(objective)
    for term in objective.terms:
        for note in term.check(speeds, delta_Ts):
            warnings.warn(note, UserWarning, stacklevel=2)
    return DesignProblem(vehicle=vehicle, names=tuple(names), lower=np.array(lower), upper=np.array(upper),
                         speeds=speeds, delta_Ts=delta_Ts, objective=objective)


def project_start(problem: DesignProblem, x0=None):
    """The start (default: the vehicle's own values) projected into the bounds.

    Returns (x0 projected, notes): one note per variable that was moved, for the caller
    to report.
    """
    x = problem.nominal() if x0 is None else np.asarray(x0, dtype=float)
    if x.shape != (len(problem.names),):
        raise InputError("start", f"need {len(problem.names)} values ({', '.join(problem.names)}), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("start", f"{x.tolist()}: must be finite")
    lo, hi = np.asarray(problem.lower), np.asarray(problem.upper)
    xp = np.clip(x, lo, hi)
    notes = [
        f"start {n}={x[i]:g} {UNITS[n]} is outside the bounds {lo[i]:g}:{hi[i]:g}; projected to {xp[i]:g}"
        for i, n in enumerate(problem.names)
        if xp[i] != x[i]
    ]
    return xp, notes


@cached(name="design_evaluation", compiler_options=LOOP_EMITTERS)
def evaluate(problem: DesignProblem, x) -> Evaluation:
    """``problem.evaluate(x)``, jitted (one compile per problem structure, kept by ``jaxstat.cache``)."""
    return problem.evaluate(x)


@loop_emitters_jit
def term_values(problem: DesignProblem, x):
    """``problem.term_values(x)``, jitted: each objective term's unweighted value."""
    return problem.term_values(x)


def untrimmed_conditions(problem: DesignProblem, x):
    """[(speed, delta_T, message)] for the conditions where design x does not trim."""
    ev = evaluate(problem, jnp.asarray(x, dtype=float))
    ok = succeeded(ev.result)
    out = []
    for i, dT in enumerate(np.asarray(problem.delta_Ts)):
        for j, s in enumerate(np.asarray(problem.speeds)):
            if not ok[i, j]:
                out.append((float(s), float(dT), result_message(ev.result, (i, j))))
    return out
