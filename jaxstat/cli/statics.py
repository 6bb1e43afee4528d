"""Chapters 2-3: ``atmosphere``, ``hull``, ``aero``, ``tension``, ``trim``, ``sensitivity``,
``moment``; and the arrays their figures draw (``*_curves``, ``sensitivity_study``: library
calls only, also used by the notebooks), which ``jaxstat.plotting`` turns into figures."""

from __future__ import annotations

import numpy as np

from ..cache import LOOP_EMITTERS, cached
from ..errors import InputError, raise_if_failed
from ..geometry import ThesisHull
from .common import (
    add_output_options,
    add_vehicle_options,
    check_figure_path,
    check_payload,
    emit,
    finite_float,
    parse_angle_deg,
    parse_float,
    parse_range,
    load_plotting,
    save_figure,
    tolist,
    vehicle_from_args,
    vehicle_options,
)

AERO_METHODS = ("semi-empirical", "cfd", "wind-tunnel", "fit")


# --- the arrays of the figures ----------------------------------------------------------
def aero_curves(vehicle_ref, alpha_deg, methods=AERO_METHODS, *, set=None, scale=None):
    """{method: (CL, CD, Cmn)} over ``alpha_deg`` for each aerodynamic source of the vehicle."""
    import jax

    from ..vehicle import load_vehicle

    a = np.deg2rad(np.asarray(alpha_deg, float))
    curves = {}
    for m in methods:
        model = load_vehicle(vehicle_ref, set=set, scale=scale, aero_source=m).aero
        curves[m] = tuple(np.asarray(v) for v in jax.vmap(model.coefficients)(a))
    return curves


def tension_curves(vehicle, rho, alphas_deg=(0.0, 5.0, 10.0, 15.0), speeds=np.linspace(0.0, 25.0, 51)):
    """(speeds, {alpha_deg: (T1 (N), gamma1 (deg))}) at density ``rho`` (Figs 3.2-3.5)."""
    import jax

    from ..statics import tension

    curves = {}
    for a in alphas_deg:
        T1, g1 = jax.vmap(lambda V: tension(vehicle, np.deg2rad(a), V, rho))(speeds)
        curves[a] = (np.asarray(T1), np.rad2deg(np.asarray(g1)))
    return speeds, curves


def trim_curves(vehicle, speeds, delta_Ts=(0.0, 15.0, 30.0), approximate_too=False):
    """{label: (alpha_t (deg), dCmg/dalpha (per rad))} over ``speeds`` per ISA offset, and the
    approximate eqs 3.20-3.22 at ISA+15 with ``approximate_too`` (Figs 3.6-3.7, 3.18-3.19)."""
    from ..statics import trim_sweep

    res = trim_sweep(vehicle, speeds, np.asarray(delta_Ts, float))
    curves = {f"ISA{dT:+g}": (np.rad2deg(np.asarray(res.alpha[i])), np.asarray(res.dCmg_dalpha[i]))
              for i, dT in enumerate(delta_Ts)}
    if approximate_too:
        approx = trim_sweep(vehicle, speeds, np.array([15.0]), approximate=True)
        curves["approximate, ISA+15"] = (np.rad2deg(np.asarray(approx.alpha[0])), np.asarray(approx.dCmg_dalpha[0]))
    return curves


def moment_curves(vehicle, speed, alpha_deg, delta_Ts=(0.0, 15.0, 30.0)):
    """{label: Cmg over alpha_deg} at one speed per ISA offset (Figs 3.8-3.9)."""
    import jax

    from ..statics import moment_coefficient

    a = np.deg2rad(np.asarray(alpha_deg, float))
    curves = {}
    for dT in delta_Ts:
        rho = vehicle.air_density(delta_T=dT)
        curves[f"ISA{dT:+g}"] = np.asarray(jax.vmap(lambda x: moment_coefficient(vehicle, x, speed, rho))(a))
    return curves


def sensitivity_study(vehicle, delta_T=15.0, speeds=np.linspace(0.0, 25.0, 26), factor=0.1):
    """The arrays of ``jaxstat.plotting.sensitivity_figure``: the nominal trim angle (deg),
    the exact derivatives d alpha_t / d p (rad per unit), the nominal parameters and the
    trim angles (deg) with each parameter scaled by (1 -+ factor) (``perturbed_trims``)."""
    from ..statics import nominal_parameters, perturbed_trims, sensitivities, trim_sweep

    rho = vehicle.air_density(delta_T=delta_T)
    nominal = {k: float(v) for k, v in nominal_parameters(vehicle, rho).items()}
    dalpha, _ = sensitivities(vehicle, speeds, delta_T=delta_T)
    base = np.rad2deg(np.asarray(trim_sweep(vehicle, speeds, np.array([delta_T])).alpha[0]))
    perturbed = perturbed_trims(vehicle, speeds, factor=factor, delta_T=delta_T)
    perturbed = {k: (np.rad2deg(np.asarray(lo)), np.rad2deg(np.asarray(hi))) for k, (lo, hi) in perturbed.items()}
    return dict(speeds=speeds, base_deg=base, dalpha={k: np.asarray(v) for k, v in dalpha.items()},
                nominal=nominal, perturbed_deg=perturbed, factor=factor)


# --- atmosphere -------------------------------------------------------------------------
@cached(name="atmosphere_table", compiler_options=LOOP_EMITTERS)
def _atmosphere_table(h, dT, k):
    """The atmosphere command's numbers at height h (m), ISA + dT (K), helium purity k: one
    compiled program (kept by ``jaxstat.cache``) instead of a dozen eager operations."""
    from .. import atmosphere as atm

    rho = atm.air_density(h, dT)
    return {"density": rho, "temperature": atm.air_temperature(h, dT), "pressure": atm.isa_pressure(h),
            "helium": atm.helium_density(rho, k), "line_of_sight": atm.line_of_sight_radius(h)}


def _atmosphere(args):
    from .. import atmosphere as atm

    vehicle = vehicle_from_args(args)
    # a value from the vehicle file is named by its field, a value typed by its flag
    h_name = "operating.height_m" if args.height is None else "--height"
    h = float(vehicle.operating.height_m) if args.height is None else parse_float(args.height, "--height")
    dT_name = "operating.delta_T_K" if args.delta_t is None else "--delta-t"
    dT = float(vehicle.operating.delta_T) if args.delta_t is None else parse_float(args.delta_t, "--delta-t")
    atm.check_condition(h, dT, height_name=h_name, delta_T_name=dT_name)  # the library's one range check
    k_name = "gas.purity" if args.purity is None else "--purity"
    k = float(vehicle.purity) if args.purity is None else parse_float(args.purity, "--purity")
    if not (0.0 < k <= 1.0):
        raise InputError(k_name, f"{k}: helium purity must be in (0, 1]")
    values = _atmosphere_table(*(np.asarray(x, dtype=float) for x in (h, dT, k)))
    payload = {
        "density_kgm3": float(values["density"]),
        "temperature_K": float(values["temperature"]),
        "pressure_Pa": float(values["pressure"]),
        "helium_density_kgm3": float(values["helium"]),
        # no horizon from below sea level: null (documented), not NaN
        "line_of_sight_km": float(values["line_of_sight"]) / 1000.0 if h >= 0.0 else None,
    }
    emit(args, payload)


# --- hull -------------------------------------------------------------------------------
HULL_KEYS = ("volume_m3", "cb_from_nose_m", "surface_area_m2", "centre_of_surface_from_nose_m", "length_m",
             "fineness_ratio_equivalent")


@cached(name="hull_table", compiler_options=LOOP_EMITTERS)
def _hull_table(hull):
    """The hull command's integrals (eqs 2.8-2.18, 2.26) of ``hull``: one compiled program."""
    from .. import geometry

    return {
        "volume_m3": geometry.volume(hull),
        "cb_from_nose_m": geometry.centre_of_buoyancy(hull),
        "surface_area_m2": geometry.surface_area(hull),
        "centre_of_surface_from_nose_m": geometry.centre_of_surface(hull),
        "length_m": hull.length,
        "fineness_ratio_equivalent": geometry.equivalent_fineness_ratio(hull),
    }


def _hull(args):
    from .. import geometry

    if args.diameter is None:
        D = float(getattr(vehicle_from_args(args).envelope.hull, "diameter", float("nan")))
        if D != D:
            raise InputError("--vehicle", f"{args.vehicle}: its hull is tabulated; give --diameter for the thesis "
                             "profile")
    else:
        D = parse_float(args.diameter, "--diameter")
    values = _hull_table(geometry.ThesisHull(D))
    payload = {k: float(values[k]) for k in HULL_KEYS}
    emit(args, payload)


# --- aero -------------------------------------------------------------------------------
@cached(name="aero_table", compiler_options=LOOP_EMITTERS)
def _aero_table(model, alpha):
    """(CL, CD, Cmn) of the aerodynamic ``model`` at each angle of attack (rad)."""
    import jax

    return jax.vmap(model.coefficients)(alpha)


def _aero(args):
    alpha_deg = parse_angle_deg(args.alpha, "--alpha")
    if args.plot:
        check_figure_path(args.plot)
    model = vehicle_from_args(args, aero_source=args.method).aero
    CL, CD, Cmn = _aero_table(model, np.deg2rad(alpha_deg))
    payload = {"alpha_deg": tolist(alpha_deg), "CL": tolist(CL), "CD": tolist(CD), "Cmn": tolist(Cmn)}
    check_payload(payload)
    if args.plot:
        curves = aero_curves(args.vehicle, alpha_deg, **vehicle_options(args))
        save_figure(load_plotting().aero_figure(alpha_deg, curves), args.plot)
    emit(args, payload)


# --- tension ----------------------------------------------------------------------------
def _tension(args):

    from ..statics import tension

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "--speed", minimum=0.0)
    alpha = parse_angle_deg(args.alpha, "--alpha")
    if alpha.size != 1:
        raise InputError("--alpha", f"{args.alpha}: give one angle for the table (the plot shows several)")
    if args.plot:
        check_figure_path(args.plot)
    rho = vehicle.air_density(delta_T=_delta_t(args, vehicle))
    T1, g1 = tension(vehicle, np.deg2rad(alpha[0]), speeds, rho)  # eager: the library checks the speeds
    payload = {"speed_ms": tolist(speeds), "T1_N": tolist(T1), "gamma1_deg": tolist(np.rad2deg(g1))}
    check_payload(payload)
    if args.plot:
        V, curves = tension_curves(vehicle, rho)
        save_figure(load_plotting().tension_figure(V, curves, title=f"{vehicle.name}: tension at the confluence point"),
                    args.plot)
    emit(args, payload)


# --- trim, sensitivity, moment ----------------------------------------------------------
def _delta_t(args, vehicle):
    """--delta-t, or the vehicle file's operating ISA offset when the flag is not given."""
    return float(vehicle.operating.delta_T) if args.delta_t is None else args.delta_t


def _trim(args):
    import jax

    from ..statics import trim_sweep

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "--speed", minimum=0.0)
    if args.plot:
        check_figure_path(args.plot)
    dT = _delta_t(args, vehicle)
    res = trim_sweep(vehicle, speeds, np.array([dT]), approximate=args.approximate)
    res = jax.tree.map(lambda v: np.asarray(v)[0], res)
    raise_if_failed(res.result, "trim", lambda i: f"at {speeds[i]:g} m/s, ISA{dT:+g} K")
    payload = {
        "speed_ms": tolist(speeds),
        "alpha_trim_deg": tolist(np.rad2deg(res.alpha)),
        # -inf at zero wind (Cmg = Mg/(q0 S c) with q0 = 0): null in the JSON, '-inf' in the table
        "dCmg_dalpha_per_rad": tolist(res.dCmg_dalpha, neg_inf_as_null=True),
        "stable": [bool(s) for s in np.asarray(res.stable)],
        "T1_N": tolist(res.T1),
        "gamma1_deg": tolist(np.rad2deg(res.gamma1)),
    }
    check_payload(payload)
    if args.plot:
        curves = trim_curves(vehicle, speeds)
        save_figure(load_plotting().trim_figure(speeds, curves, title=f"{vehicle.name}: trim and static stability"),
                    args.plot)
    lines = [f"{'V (m/s)':>8} {'alpha_t (deg)':>14} {'dCmg/da (/rad)':>15} {'T1 (N)':>10} {'gamma1 (deg)':>13}"]
    for V, a, s, T, g in zip(speeds, payload["alpha_trim_deg"], payload["dCmg_dalpha_per_rad"], payload["T1_N"],
                             payload["gamma1_deg"]):
        lines.append(f"{V:8.2f} {a:14.4f} {('-inf' if s is None else f'{s:.4f}'):>15} {T:10.1f} {g:13.3f}")
    emit(args, payload, lines)


def _sensitivity(args):
    from ..statics import SENSITIVITY_UNITS, sensitivities

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "--speed", minimum=0.0)
    if args.plot:
        check_figure_path(args.plot)
    dalpha, dslope = sensitivities(vehicle, speeds, delta_T=_delta_t(args, vehicle))
    units = {k: f"rad/{u}" if u != "1" else "rad" for k, u in SENSITIVITY_UNITS.items()}
    slope_units = {k: f"1/(rad {u})" if u != "1" else "1/rad" for k, u in SENSITIVITY_UNITS.items()}
    payload = {
        "speed_ms": tolist(speeds),
        "dalpha_trim_dparam": {k: tolist(v) for k, v in dalpha.items()},
        "dslope_dparam": {k: tolist(v) for k, v in dslope.items()},
        "units": units,
        "slope_units": slope_units,
    }
    check_payload(payload)
    if args.plot:
        save_figure(load_plotting().sensitivity_figure(**sensitivity_study(vehicle, _delta_t(args, vehicle))), args.plot)
    emit(args, payload)


@cached(name="moment_table", compiler_options=LOOP_EMITTERS)
def _moment_table(vehicle, alpha, speed, rho, *, approximate):
    """Cmg (eq 3.19; eq 3.21 with ``approximate``) at each angle of attack (rad)."""
    import jax

    from ..statics import moment_coefficient

    return jax.vmap(lambda a: moment_coefficient(vehicle, a, speed, rho, approximate=approximate))(alpha)


def _moment(args):
    import jax.numpy as jnp

    vehicle = vehicle_from_args(args)
    V = parse_float(args.speed, "--speed", minimum=0.0)
    if V <= 0:
        raise InputError("--speed", "Cmg = Mg/(q0 S c) needs a speed above 0 m/s")
    alpha_deg = parse_angle_deg(args.alpha, "--alpha")
    if args.plot:
        check_figure_path(args.plot)
    rho = vehicle.air_density(delta_T=_delta_t(args, vehicle))
    speed = jnp.asarray(V, float)  # a JAX number: an overflow is inf (refused below), not a Python OverflowError
    from ..statics import check_moment_inputs

    check_moment_inputs(vehicle, speed, rho)  # the library's checks, on the host (the table is compiled)
    Cmg = _moment_table(vehicle, np.deg2rad(alpha_deg), speed, rho, approximate=bool(args.approximate))
    payload = {"alpha_deg": tolist(alpha_deg), "Cmg": tolist(Cmg)}
    check_payload(payload)
    if args.plot:
        curves = moment_curves(vehicle, V, alpha_deg)
        save_figure(load_plotting().moment_figure(alpha_deg, curves, title=f"V = {V:g} m/s"), args.plot)
    emit(args, payload)


def register(sub):
    p = sub.add_parser("atmosphere", help="ISA / off-standard air and helium at a height")
    p.add_argument("--height", default=None, help="pressure height, m (default: the vehicle's operating height)")
    p.add_argument("--delta-t", default=None, help="ISA temperature offset, K (default: the vehicle's)")
    p.add_argument("--purity", default=None, help="helium purity in (0, 1] (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p, plot=False)
    p.set_defaults(func=_atmosphere)

    p = sub.add_parser("hull", help="hull geometry integrals of the thesis profile")
    p.add_argument("--diameter", default=None,
                   help=f"maximum hull diameter Dh, m, from {ThesisHull.MIN_DIAMETER:g} to {ThesisHull.MAX_DIAMETER:g} "
                        "(default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p, plot=False)
    p.set_defaults(func=_hull)

    p = sub.add_parser("aero", help="CL, CD, Cmn vs alpha from one source")
    p.add_argument("--method", choices=list(AERO_METHODS), default="fit")
    p.add_argument("--alpha", default="-20:20:2", help="angles of attack, deg")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_aero)

    p = sub.add_parser("tension", help="tether tension and angle at the confluence point")
    p.add_argument("--alpha", default="5", help="angle of attack, deg")
    p.add_argument("--speed", default="0:25:5", help="wind speeds, m/s")
    p.add_argument("--delta-t", type=finite_float, default=None, help="ISA offset, K (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_tension)

    p = sub.add_parser("trim", help="trim angle and static stability over speeds")
    p.add_argument("--speed", default="0:25:1", help="wind speeds, m/s")
    p.add_argument("--delta-t", type=finite_float, default=None, help="ISA offset, K (default: the vehicle's)")
    p.add_argument("--approximate", action="store_true", help="use the approximate eqs 3.20-3.22")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_trim)

    p = sub.add_parser("sensitivity", help="exact derivatives of trim and slope w.r.t. parameters")
    p.add_argument("--speed", default="25", help="wind speeds, m/s")
    p.add_argument("--delta-t", type=finite_float, default=None, help="ISA offset, K (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_sensitivity)

    p = sub.add_parser("moment", help="Cmg vs alpha at one speed")
    p.add_argument("--speed", default="5", help="wind speed, m/s")
    p.add_argument("--alpha", default="-10:10:0.5", help="angles of attack, deg")
    p.add_argument("--delta-t", type=finite_float, default=None, help="ISA offset, K (default: the vehicle's)")
    p.add_argument("--approximate", action="store_true", help="use the approximate eq 3.21")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_moment)
