"""The sizing problem: a design, the design variables free to move (with bounds), the
requirements (payload, height, speeds, temperatures, free lift, trim band, safety factor,
blow-by) and the objective (envelope volume, total mass or fabric area).

Every constraint is a differentiable function of the design through ``build``, written as
g(x) >= 0 on the library's outputs, one entry per condition (``constraint_vector``), each
scaled to be of order one:

- ``free_lift``: 1 - (WS + W_tether) / Bg at each temperature (eq 1.10 read as a margin:
  the gross lift, less the fraction FL held as free lift, carries the structure, payload
  included, and a tether of length Kt * height) >= FL;
- ``trim_min_deg``, ``trim_max_deg``: the trim angle (``jaxstat.statics.trim``; where the
  moment does not change sign inside +-30 deg, its continuation past the bracket,
  ``optimize.problem``) inside the band at every condition;
- ``static_stability``: dCmg/dalpha (eq 3.17) < 0 at every condition with wind;
- ``dynamic_stability``: every eigenvalue of the linear model (``jaxstat.linear``: AG, AT) at every
  condition with wind has a real part below -MIN_MARGIN, as the Routh-Hurwitz determinants of
  the shifted matrices (``_hurwitz``: smooth where eigenvalues meet, unlike the real parts);
  reported as the margin -max Re (1/s);
- ``tether_strength``: safety factor * T1 at the top speed <= the tether's breaking strength;
- ``blowby_m`` (when a limit is given): the PA-2 blow-by at the top speed <= the limit.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jaxstat.arrays import as_float
from jaxstat.atmosphere import check_condition, envelope_volume_for_payload
from jaxstat.cache import LOOP_EMITTERS, cached
from jaxstat.design import Design, PointMasses, derive
from jaxstat.errors import InputError
from jaxstat.linear import MIN_SPEED, lateral_matrix, longitudinal_matrix, margin_of_points
from jaxstat.operating import OperatingPointResults, operating_point
from jaxstat.statics import TRIM_BRACKET, check_speed

from ..objectives import BlowBy, Evaluation, TrimBand
from ..problem import DesignProblem
from ._hurwitz import stability_constraints

OBJECTIVES = ("volume", "mass", "fabric-area")
OBJECTIVE_UNITS = {"volume": "m3", "mass": "kg", "fabric-area": "m2"}


def _at(where):
    return lambda d, value: eqx.tree_at(where, d, value)


def _set_root_chord(d, ratio):
    # the taper ratio stays: the tip chord follows the root chord
    root = ratio * d.hull.length
    return eqx.tree_at(lambda d: (d.fins.root_chord, d.fins.tip_chord), d,
                       (root, root * d.fins.tip_chord / d.fins.root_chord))


class Variable(eqx.Module):
    """A design variable: get(design) -> value, set(design, value) -> design (static
    callables), its unit and default bounds. Ratios are to the hull's length L or diameter D,
    so a fin or confluence point keeps its place on a hull that grows or shrinks."""

    get: object = eqx.field(static=True)
    set: object = eqx.field(static=True)
    unit: str = eqx.field(static=True)
    bounds: tuple = eqx.field(static=True)
    description: str = eqx.field(static=True, default="")


# applied in this order (the ratios read the hull's new length and diameter)
VARIABLES = {
    "hull_diameter": Variable(lambda d: d.hull.diameter, _at(lambda d: d.hull.diameter), "m", (4.0, 25.0),
                              "maximum hull diameter D"),
    "hull_fineness": Variable(lambda d: d.hull.length / d.hull.diameter,
                              lambda d, v: eqx.tree_at(lambda d: d.hull.length, d, v * d.hull.diameter), "",
                              (2.5, 5.0), "hull length / diameter L/D"),
    "fin_span_ratio": Variable(lambda d: d.fins.span / (0.5 * d.hull.diameter),
                               lambda d, v: eqx.tree_at(lambda d: d.fins.span, d, v * 0.5 * d.hull.diameter), "",
                               (1.3, 3.0), "fin span from the axis / hull radius"),
    "fin_root_chord_ratio": Variable(lambda d: d.fins.root_chord / d.hull.length, _set_root_chord, "", (0.1, 0.35),
                                     "fin root chord / L (taper ratio held)"),
    "fin_station_ratio": Variable(lambda d: d.fins.station / d.hull.length,
                                  lambda d, v: eqx.tree_at(lambda d: d.fins.station, d, v * d.hull.length), "",
                                  (0.55, 0.8), "fin root leading edge from the nose / L"),
    "XC_ratio": Variable(lambda d: d.XC / d.hull.length, lambda d, v: eqx.tree_at(lambda d: d.XC, d, v * d.hull.length),
                         "", (0.1, 0.6), "confluence point XC / L"),
    "ZC_ratio": Variable(lambda d: d.ZC / d.hull.diameter,
                         lambda d, v: eqx.tree_at(lambda d: d.ZC, d, v * d.hull.diameter), "", (0.5, 2.0),
                         "confluence point ZC / D"),
    "tether_diameter": Variable(lambda d: d.tether.diameter, _at(lambda d: d.tether.diameter), "m", (0.004, 0.04),
                                "tether diameter (its mass, stiffness and strength follow from the material)"),
}

PAYLOAD_STATION = (0.57, 0.5)
"""The payload hangs at (0.57 L, 0.5 D): under the hull at the test aerostat's structural CM
station (19.28 m of 33.855 m)."""

CONSTRAINTS = ("free_lift", "trim_min_deg", "trim_max_deg", "static_stability", "dynamic_stability",
               "tether_strength", "blowby_m")

TETHER_LENGTH_FACTOR = 1.1
"""Kt of eq 1.10: the tether is this many times the operating height (its weight is carried)."""

MIN_MARGIN = 5e-4
"""1/s: every eigenvalue of AG and AT at every condition with wind >= MIN_SPEED must have a real
part below -MIN_MARGIN (the slowest modes of the test aerostat have Re ~ -1.4e-3/s at 1 m/s):
a strict margin, so that the sized design is stable, not on the boundary."""

SLOPE_SCALE = 0.1
"""1/rad: the static-stability constraint is -dCmg/dalpha / SLOPE_SCALE >= 0."""

SENSE = {"free_lift": 1.0, "trim_min_deg": 1.0, "trim_max_deg": -1.0, "static_stability": -1.0,
         "dynamic_stability": 1.0, "tether_strength": -1.0, "blowby_m": -1.0}
"""+1 where a constraint asks value >= limit, -1 where value <= limit."""

ACTIVE_RTOL = 1e-3
"""A constraint is reported active when its worst value is within ACTIVE_RTOL * max(|limit|, 1)
of the limit (in its physical unit)."""

LIFT_SCALE = 0.1
"""The free-lift constraint is (free-lift fraction - FL) / LIFT_SCALE >= 0."""


class Requirements(eqx.Module):
    """What the sized aerostat must do. payload_kg; height_m (pressure height of the
    confluence point); delta_Ts (K, ISA offsets) and speeds (m/s): every pair is a
    condition; free_lift (fraction of the gross lift, eq 1.10's FL); trim_band (rad,
    (low, high)); safety_factor on the tether's breaking strength at the top speed;
    max_blowby_m (m, inf: no limit)."""

    payload_kg: jnp.ndarray = eqx.field(converter=as_float)
    height_m: jnp.ndarray = eqx.field(converter=as_float)
    delta_Ts: jnp.ndarray = eqx.field(converter=as_float)
    speeds: jnp.ndarray = eqx.field(converter=as_float)
    free_lift: jnp.ndarray = eqx.field(converter=as_float)
    trim_band: jnp.ndarray = eqx.field(converter=as_float)
    safety_factor: jnp.ndarray = eqx.field(converter=as_float)
    max_blowby_m: jnp.ndarray = eqx.field(converter=as_float)


class SizingProblem(eqx.Module):
    """design: the starting design (the fixed fields keep their values); names (static): the
    free variables; lower, upper: their bounds; requirements; objective_name (static, one of
    OBJECTIVES); elements (static): PA-2 elements of the tether in the margin and blow-by;
    has_blowby (static): whether the blow-by limit is a constraint."""

    design: Design
    names: tuple = eqx.field(static=True)
    lower: jnp.ndarray = eqx.field(converter=as_float)
    upper: jnp.ndarray = eqx.field(converter=as_float)
    requirements: Requirements
    objective_name: str = eqx.field(static=True, default="volume")
    elements: int = eqx.field(static=True, default=40)
    has_blowby: bool = eqx.field(static=True, default=False)

    # --- variables ------------------------------------------------------------------
    def to_unit(self, x):
        return (jnp.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, u):
        return self.lower + u * (self.upper - self.lower)

    def start(self):
        """The design's own values of the free variables (numpy)."""
        return np.array([float(VARIABLES[n].get(self.design)) for n in self.names])

    def design_at(self, x) -> Design:
        """The design with the free variables at x and every fixed one at the start design's
        value (a fixed ratio stays a ratio), in the order of VARIABLES; the point masses move
        with the hull (x with L, z with D); the payload is added as a point mass at
        PAYLOAD_STATION; the operating condition is the requirements' height at the hottest
        ISA offset and the tether is TETHER_LENGTH_FACTOR times the height."""
        x = jnp.asarray(x, dtype=float)
        d0 = self.design
        values = {n: VARIABLES[n].get(d0) for n in VARIABLES}
        values.update({n: x[i] for i, n in enumerate(self.names)})
        d = d0
        for n, var in VARIABLES.items():
            d = var.set(d, values[n])
        req = self.requirements
        L, D = d.hull.length, d.hull.diameter
        pm = d0.point_masses
        sx, sz = L / d0.hull.length, D / d0.hull.diameter
        masses = PointMasses(mass=jnp.concatenate([pm.mass, req.payload_kg[None]]),
                             x=jnp.concatenate([pm.x * sx, (PAYLOAD_STATION[0] * L)[None]]),
                             z=jnp.concatenate([pm.z * sz, (PAYLOAD_STATION[1] * D)[None]]),
                             names=tuple(pm.names) + ("payload",))
        return eqx.tree_at(lambda d: (d.point_masses, d.height_m, d.delta_T, d.tether.length), d,
                           (masses, req.height_m, jnp.max(req.delta_Ts), TETHER_LENGTH_FACTOR * req.height_m))

    def built(self, x):
        """(Aerostat, derived properties, design) of x (``jaxstat.design.derive``)."""
        d = self.design_at(x)
        v, props = derive(d)
        return v, props, d

    def vehicle(self, x):
        """The built aerostat of design x."""
        return self.built(x)[0]

    def _objective(self, props):
        return props[{"volume": "hull_volume", "mass": "total_mass", "fabric-area": "fabric_area"}[self.objective_name]]

    def objective(self, x):
        """The objective (m^3, kg or m^2) of design x."""
        return self._objective(self.built(x)[1])

    # --- evaluation -----------------------------------------------------------------
    def evaluate(self, x):
        """(the trims of the built design over every condition, ``optimize.problem``; the
        derived properties; the design)."""
        req = self.requirements
        v, props, d = self.built(x)
        p = DesignProblem(vehicle=v, names=(), lower=np.zeros(0), upper=np.zeros(0),
                          speeds=req.speeds, delta_Ts=req.delta_Ts, objective=TrimBand(0.0, 0.0))
        return p.evaluate(jnp.zeros(0)), props, d

    def measures(self, x):
        """{name: per-condition values} in physical units, and the evaluation."""
        ev, props, d = self.evaluate(x)
        v = ev.vehicle
        tether_weight = v.tether.unit_weight * v.tether.length
        lift = 1.0 - (v.mass.structural_weight + tether_weight) / v.gross_lift(ev.rho)
        windy = ev.speeds > 0.0
        # double where: the -inf slope at zero wind must not reach the gradient
        slope = jnp.where(windy[None, :], ev.dCmg_dalpha, -1.0)
        # the linear model at the Evaluation's alpha, every condition (as optimize.StabilityMargin)
        dT = jnp.broadcast_to(ev.delta_Ts[:, None], ev.alpha.shape).ravel()
        sp = jnp.broadcast_to(ev.speeds[None, :], ev.alpha.shape).ravel()
        ops = jax.vmap(lambda V, a, t: operating_point(v, V, delta_T=t, alpha=a, elements=self.elements,
                                                       throw=False))(sp, ev.alpha.ravel(), dT)
        # reported: the margin -max Re (a vanishing smoothing width); constrained: the Hurwitz test
        margin = margin_of_points(v, ops, temperature=1e-9)
        hurwitz = jax.vmap(lambda op: jnp.concatenate([stability_constraints(longitudinal_matrix(v, op), MIN_MARGIN),
                                                       stability_constraints(lateral_matrix(v, op), MIN_MARGIN)]))(ops)
        ok = ops.result == OperatingPointResults.successful
        linear = ops.speed >= MIN_SPEED
        hurwitz = jnp.where(ok[:, None], hurwitz, jnp.where(linear[:, None], -1.0, 1.0))
        top = jnp.argmax(ev.speeds)
        T1 = ev.T1[:, top]
        out = {
            "free_lift": lift,
            "alpha": ev.alpha,
            "slope": slope,
            "windy": jnp.broadcast_to(windy[None, :], ev.alpha.shape),
            "margin": margin,
            "hurwitz": hurwitz,
            "T1_top": T1,
            "breaking": d.tether.breaking_strength,
        }
        if self.has_blowby:
            blow = BlowBy(elements=self.elements)
            per_T = ("delta_Ts", "rho", "alpha", "trimmed", "dCmg_dalpha", "T1", "gamma1", "result")

            def one(parts):  # the Evaluation of one temperature: BlowBy takes the mean over temperatures
                parts = jax.tree.map(lambda a: a[None], parts)
                return blow(Evaluation(vehicle=v, speeds=ev.speeds, **dict(zip(per_T, parts))))

            out["blowby"] = jax.vmap(one)(tuple(getattr(ev, k) for k in per_T))
        out["objective"] = self._objective(props)
        return out, ev

    def constraints(self, x):
        """{name: g (per condition, flattened)}: scaled constraints, feasible where g >= 0."""
        return self.constraints_of(self.measures(x)[0])

    def constraints_of(self, m):
        """The scaled constraints from ``measures``."""
        req = self.requirements
        lo, hi = req.trim_band[0], req.trim_band[1]
        width = hi - lo
        windy = m["windy"].ravel()
        g = {
            "free_lift": (m["free_lift"] - req.free_lift) / LIFT_SCALE,
            "trim_min_deg": ((m["alpha"] - lo) / width).ravel(),
            "trim_max_deg": ((hi - m["alpha"]) / width).ravel(),
            # no constraint at zero wind (there is no aerodynamic moment): a satisfied dummy
            "static_stability": jnp.where(windy, -m["slope"].ravel() / SLOPE_SCALE, 1.0),
            "dynamic_stability": m["hurwitz"].ravel(),
            "tether_strength": 1.0 - req.safety_factor * m["T1_top"] / m["breaking"],
        }
        if self.has_blowby:
            g["blowby_m"] = 1.0 - m["blowby"] / req.max_blowby_m
        return g

    def constraint_vector(self, x):
        """The scaled constraints of x as one vector (feasible where every entry >= 0)."""
        return flatten(self.constraints(x))

    def constraint_vector_of(self, m):
        """``constraint_vector`` from ``measures``."""
        return flatten(self.constraints_of(m))

    def report(self, x, *, tol=1e-4, measured=None):
        """{name: {"value", "limit", "satisfied", "active"}} in physical units (the worst
        condition of each), plus "trim_exists". Satisfied where every scaled entry is >= -tol;
        active where the worst value is at its limit (ACTIVE_RTOL; not from the multipliers: the
        Hurwitz entries can share one with the constraint that really binds). measured:
        ``measures(x)`` when the caller has it."""
        req = self.requirements
        m, ev = jax.device_get(measured if measured is not None else _measures(self, jnp.asarray(x, dtype=float)))
        g = jax.device_get(self.constraints_of(m))
        lo, hi = np.rad2deg(np.asarray(req.trim_band))
        alpha = np.rad2deg(np.asarray(m["alpha"]))
        windy = np.asarray(m["windy"])
        slope = np.asarray(m["slope"])[windy]
        rows = {
            "free_lift": (float(np.min(m["free_lift"])), float(req.free_lift), ">="),
            "trim_min_deg": (float(alpha.min()), float(lo), ">="),
            "trim_max_deg": (float(alpha.max()), float(hi), "<="),
            "static_stability": (float(slope.max()) if slope.size else -math.inf, 0.0, "<"),
            "dynamic_stability": (float(m["margin"]), MIN_MARGIN, ">="),
            "tether_strength": (float(req.safety_factor * np.max(m["T1_top"])), float(m["breaking"]), "<="),
        }
        if "blowby" in m:
            rows["blowby_m"] = (float(np.max(m["blowby"])), float(req.max_blowby_m), "<=")
        out = {}
        for name, (value, limit, _) in rows.items():
            gi = np.asarray(g[name])
            active = abs(value - limit) <= ACTIVE_RTOL * max(abs(limit), 1.0)
            out[name] = {"value": value, "limit": limit, "satisfied": bool(np.min(gi) >= -tol), "active": active}
        trimmed = np.asarray(ev.trimmed)
        out["trim_exists"] = {"value": int(trimmed.sum()), "limit": int(trimmed.size),
                              "satisfied": bool(trimmed.all()), "active": False}
        return out


@eqx.filter_jit
def _measures(problem, x):
    return problem.measures(x)


def flatten(g):
    """{name: scaled constraint entries} -> one vector (the order of ``constraint_vector``)."""
    return jnp.concatenate([jnp.atleast_1d(jnp.asarray(v, dtype=float)) for v in g.values()])


def _finite(name, value, argument):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(argument, f"{name}={value!r}: must be a number") from None
    if not math.isfinite(v):
        raise InputError(argument, f"{name}={value!r}: must be a finite number")
    return v


def sizing_problem(design, *, payload_kg, height_m, delta_Ts, speeds, free_lift=0.12, trim_band_deg=(-5.0, 6.0),
                   safety_factor=3.0, max_blowby_m=None, objective="volume", fix=(), bounds=None,
                   elements=40) -> SizingProblem:
    """Check the requirements and build a ``SizingProblem``.

    design: the starting ``Design``; fix: names of VARIABLES held at the design's values;
    bounds: {name: (low, high)} overriding VARIABLES' defaults. Raises ``InputError`` naming
    the argument: a non-positive payload, a condition outside the atmosphere model, an empty
    trim band, a payload the largest hull inside the bounds cannot lift (eq 1.10), ...
    """
    if objective not in OBJECTIVES:
        raise InputError("objective", f"{objective!r}: choose from {', '.join(OBJECTIVES)}")
    payload_kg = _finite("payload_kg", payload_kg, "payload_kg")
    if payload_kg < 0.0:
        raise InputError("payload_kg", f"{payload_kg:g} kg: must be >= 0")
    height_m = _finite("height_m", height_m, "height_m")
    if height_m <= 0.0:
        raise InputError("height_m", f"{height_m:g} m: the operating height must be above sea level (> 0 m)")
    delta_Ts = np.atleast_1d(np.asarray(delta_Ts, dtype=float))
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    if delta_Ts.size == 0:
        raise InputError("delta_Ts", "give at least one ISA offset (K)")
    check_condition(height_m, delta_Ts, delta_T_name="delta_Ts")
    if speeds.size == 0 or not np.any(speeds >= 0.5):
        raise InputError("speeds", f"{speeds.tolist()}: need at least one wind speed >= 0.5 m/s (the linear model's "
                         "smallest)")
    check_speed(speeds, "speeds")
    free_lift = _finite("free_lift", free_lift, "free_lift")
    if not 0.0 <= free_lift < 1.0:
        raise InputError("free_lift", f"{free_lift:g}: the free-lift fraction must be in [0, 1)")
    lo, hi = (_finite("trim_band_deg", b, "trim_band_deg") for b in trim_band_deg)
    bracket = math.degrees(float(TRIM_BRACKET))
    if not (-bracket < lo < hi < bracket):
        raise InputError("trim_band_deg", f"{lo:g}:{hi:g} deg: need low < high inside the trim search bracket "
                         f"(+-{bracket:g} deg)")
    safety_factor = _finite("safety_factor", safety_factor, "safety_factor")
    if safety_factor < 1.0:
        raise InputError("safety_factor", f"{safety_factor:g}: must be >= 1")
    if max_blowby_m is None:
        max_blowby_m = math.inf
    else:
        max_blowby_m = _finite("max_blowby_m", max_blowby_m, "max_blowby_m")
        if max_blowby_m <= 0.0:
            raise InputError("max_blowby_m", f"{max_blowby_m:g} m: must be positive")
    fix = tuple(fix or ())
    for name in fix:
        if name not in VARIABLES:
            raise InputError("fix", f"{name}: not a design variable; choose from {', '.join(VARIABLES)}")
    bounds = dict(bounds or {})
    for name in bounds:
        if name not in VARIABLES:
            raise InputError("bounds", f"{name}: not a design variable; choose from {', '.join(VARIABLES)}")
    names = tuple(n for n in VARIABLES if n not in fix)
    if not names:
        raise InputError("fix", "every design variable is fixed: nothing to size")
    lower, upper = [], []
    for n in names:
        a, b = (_finite(n, v, "bounds") for v in bounds.get(n, VARIABLES[n].bounds))
        if not a < b:
            raise InputError("bounds", f"{n}=({a:g}, {b:g}): need low < high")
        lower.append(a)
        upper.append(b)
    req = Requirements(payload_kg=payload_kg, height_m=height_m, delta_Ts=delta_Ts, speeds=speeds,
                       free_lift=free_lift, trim_band=np.deg2rad([lo, hi]), safety_factor=safety_factor,
                       max_blowby_m=max_blowby_m)
    problem = SizingProblem(design=design, names=names, lower=np.array(lower), upper=np.array(upper),
                            requirements=req, objective_name=objective, elements=elements,
                            has_blowby=math.isfinite(max_blowby_m))
    _check_liftable(problem)
    return problem


def _check_liftable(problem: SizingProblem):
    """A payload the largest envelope inside the bounds cannot lift is a bad request: the
    design with every size variable at its upper bound (the others at the start) must carry
    its structure, the payload and the tether with the free lift to spare at the hottest
    temperature; the message gives eq 1.10's volume for the payload
    (``jaxstat.atmosphere.envelope_volume_for_payload``, thesis hull shape, the design's hull
    fabric and point masses as the fixed mass)."""
    req = problem.requirements
    start = problem.start()
    x_big = np.array([problem.upper[i] if n in SIZE_VARIABLES else start[i] for i, n in enumerate(problem.names)])
    v, props, d = _built(problem, jnp.asarray(x_big))
    dT = float(np.max(req.delta_Ts))
    rho = float(props["air_density"])
    tether_weight = float(v.tether.unit_weight * v.tether.length)
    carried = (1.0 - float(req.free_lift)) * float(v.gross_lift(rho)) - float(v.mass.structural_weight) - tether_weight
    if carried >= 0.0:
        return
    try:
        need = float(envelope_volume_for_payload(
            float(req.payload_kg), float(req.height_m), dT, purity=float(d.purity),
            free_lift_fraction=float(req.free_lift), tether_length_factor=TETHER_LENGTH_FACTOR,
            tether_unit_mass_kgm=float(v.tether.unit_mass), fabric_areal_mass_kgm2=float(d.hull.fabric_areal_density),
            fixed_mass_kg=float(np.sum(problem.design.point_masses.mass)),
            volume_guess_m3=float(props["gas_volume"])))
        need_text = f"eq 1.10 needs about {need:.0f} m^3 of gas"
    except RuntimeError:  # eqx.error_if: no volume at all carries it
        need_text = "eq 1.10 finds no envelope volume that carries it"
    raise InputError("payload_kg", f"{float(req.payload_kg):g} kg at {float(req.height_m):g} m, ISA{dT:+g} K with "
                     f"free lift {float(req.free_lift):g}: the largest envelope inside the bounds "
                     f"({float(props['gas_volume']):.0f} m^3 of gas) cannot lift it ({need_text}); "
                     "raise the size bounds or lower the payload")


def _built_body(problem, x):
    return problem.built(x)


# stored, so that a warm run loads it (jaxstat.cache); the build recomputes nothing (LOOP_EMITTERS)
_built = cached(_built_body, name="sizing_built", compiler_options=LOOP_EMITTERS)


SIZE_VARIABLES = ("hull_diameter", "hull_fineness")
"""The variables that make the envelope larger at their upper bound."""
