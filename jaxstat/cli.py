"""The ``jaxstat`` command: parses, calls the library, prints JSON and writes figures.

Subcommands of chapter 2-3 live here; later chapters register theirs from
``jaxstat/<chapter>/command.py`` (each with ``register(subparsers)``).
"""

from __future__ import annotations

import importlib
import importlib.util
import sys

import numpy as np

from ._cli_common import (
    Parser,
    add_output_options,
    add_vehicle_options,
    emit,
    parse_angle_deg,
    parse_float,
    parse_range,
    save_figure,
    tolist,
    vehicle_from_args,
)
from .errors import InputError

_EXTENSIONS = ("jaxstat.tether.command", "jaxstat.linear.command", "jaxstat.dynamics.command")


# --- atmosphere -------------------------------------------------------------------------
def _atmosphere(args):
    from . import atmosphere as atm

    vehicle = vehicle_from_args(args)
    h = float(vehicle.operating.height_m) if args.height is None else parse_float(args.height, "height")
    if not (-500.0 <= h <= 11000.0):
        raise InputError(f"--height {h:g}: the ISA troposphere model covers -500 m to 11000 m")
    dT = float(vehicle.operating.delta_T) if args.delta_t is None else parse_float(args.delta_t, "delta-t")
    if not (-100.0 <= dT <= 100.0):
        raise InputError(f"--delta-t {dT:g}: must be within +-100 K of ISA")
    k = float(vehicle.purity) if args.purity is None else parse_float(args.purity, "purity")
    if not (0.0 < k <= 1.0):
        raise InputError(f"--purity {k}: helium purity must be in (0, 1]")
    rho = atm.air_density(h, dT)
    payload = {
        "density_kgm3": float(rho),
        "temperature_K": float(atm.air_temperature(h, dT)),
        "pressure_Pa": float(atm.isa_pressure(h)),
        "helium_density_kgm3": float(atm.helium_density(rho, k)),
        "line_of_sight_km": float(atm.line_of_sight_radius(h)) / 1000.0,
    }
    emit(args, payload)


# --- hull -------------------------------------------------------------------------------
def _hull(args):
    from . import geometry

    if args.diameter is None:
        D = float(getattr(vehicle_from_args(args).envelope.hull, "diameter", float("nan")))
        if D != D:
            raise InputError(f"--vehicle {args.vehicle}: its hull is tabulated; give --diameter for the thesis profile")
    else:
        D = parse_float(args.diameter, "diameter")
    if D <= 0:
        raise InputError(f"--diameter {D}: the maximum hull diameter must be positive (m)")
    hull = geometry.ThesisHull(D)
    payload = {
        "volume_m3": float(geometry.volume(hull)),
        "cb_from_nose_m": float(geometry.centre_of_buoyancy(hull)),
        "surface_area_m2": float(geometry.surface_area(hull)),
        "centre_of_surface_from_nose_m": float(geometry.centre_of_surface(hull)),
        "length_m": float(hull.length),
        "fineness_ratio_equivalent": float(geometry.equivalent_fineness_ratio(hull)),
    }
    emit(args, payload)


# --- aero -------------------------------------------------------------------------------
def aero_source(method, vehicle_ref):
    """The static aerodynamic model for --method, from the vehicle file ``vehicle_ref``."""
    from . import aero
    from .vehicle import SCHEMA, _flatten, read_vehicle_file

    if method in ("cfd", "wind-tunnel"):
        return aero.table_aero(method)
    flat = _flatten(read_vehicle_file(vehicle_ref))
    if method == "fit":
        return aero.PolynomialAero(CL=flat["aero.CL"], CD=flat["aero.CD"], Cmn=flat["aero.Cmn"])
    params = {k: flat.get(f"aero.semi_empirical.{k}") for k in SCHEMA["aero.semi_empirical"]}
    params = {k: v for k, v in params.items() if v is not None}
    try:
        return aero.SemiEmpiricalAero(**params)
    except TypeError:
        raise InputError(
            f"vehicle {vehicle_ref}: no complete [aero.semi_empirical] table for --method semi-empirical"
        ) from None


def _aero(args):
    import jax

    vehicle_from_args(args)  # validates --vehicle/--set/--scale
    alpha_deg = parse_angle_deg(args.alpha, "alpha")
    model = aero_source(args.method, args.vehicle)
    CL, CD, Cmn = jax.vmap(model.coefficients)(np.deg2rad(alpha_deg))
    payload = {"alpha_deg": tolist(alpha_deg), "CL": tolist(CL), "CD": tolist(CD), "Cmn": tolist(Cmn)}
    if args.plot:
        from . import plotting

        models = {m: aero_source(m, args.vehicle) for m in ('semi-empirical', 'cfd', 'wind-tunnel', 'fit')}
        save_figure(plotting.aero_comparison(models, alpha_deg), args.plot)
    emit(args, payload)


# --- tension ----------------------------------------------------------------------------
def _tension(args):
    import jax

    from .statics import tension

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "speed", minimum=0.0)
    alpha = parse_angle_deg(args.alpha, "alpha")
    if alpha.size != 1:
        raise InputError("--alpha: give one angle for the table (the plot shows several)")
    rho = vehicle.air_density(delta_T=args.delta_t)
    T1, g1 = jax.vmap(lambda V: tension(vehicle, np.deg2rad(alpha[0]), V, rho))(speeds)
    payload = {"speed_ms": tolist(speeds), "T1_N": tolist(T1), "gamma1_deg": tolist(np.rad2deg(g1))}
    if args.plot:
        from . import plotting

        save_figure(plotting.tension_curves(vehicle, rho), args.plot)
    emit(args, payload)


# --- trim, sensitivity, moment ----------------------------------------------------------
def _trim(args):
    from .statics import equilibrium as trim_mod

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "speed", minimum=0.0)
    res = trim_mod.trim_sweep(vehicle, speeds, np.array([args.delta_t]), approximate=args.approximate)
    res = type(res)(**{k: np.asarray(getattr(res, k))[0] for k in res.__dataclass_fields__})
    bad = np.nonzero(np.asarray(res.result) != 0)[0]
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"trim: no trim at speed {speeds[i]:g} m/s, ISA{args.delta_t:+g} K: "
            f"{trim_mod.RESULT_MESSAGES[int(res.result[i])]}"
        )
    payload = {
        "speed_ms": tolist(speeds),
        "alpha_trim_deg": tolist(np.rad2deg(res.alpha)),
        "dCmg_dalpha_per_rad": tolist(res.dCmg_dalpha),
        "stable": [bool(s) for s in np.asarray(res.stable)],
        "T1_N": tolist(res.T1),
        "gamma1_deg": tolist(np.rad2deg(res.gamma1)),
    }
    if args.plot:
        from . import plotting

        save_figure(plotting.trim_curves(vehicle, speeds), args.plot)
    lines = [f"{'V (m/s)':>8} {'alpha_t (deg)':>14} {'dCmg/da (/rad)':>15} {'T1 (N)':>10} {'gamma1 (deg)':>13}"]
    for V, a, s, T, g in zip(speeds, payload["alpha_trim_deg"], payload["dCmg_dalpha_per_rad"], payload["T1_N"],
                             payload["gamma1_deg"]):
        lines.append(f"{V:8.2f} {a:14.4f} {('-inf' if s is None else f'{s:.4f}'):>15} {T:10.1f} {g:13.3f}")
    emit(args, payload, lines)


def _sensitivity(args):
    from .statics import equilibrium as trim_mod

    vehicle = vehicle_from_args(args)
    speeds = parse_range(args.speed, "speed", minimum=0.0)
    dalpha, dslope = trim_mod.sensitivities(vehicle, speeds, delta_T=args.delta_t)
    units = {k: f"rad/{u}" if u != "1" else "rad" for k, u in trim_mod.SENSITIVITY_UNITS.items()}
    slope_units = {k: f"1/(rad {u})" if u != "1" else "1/rad" for k, u in trim_mod.SENSITIVITY_UNITS.items()}
    payload = {
        "speed_ms": tolist(speeds),
        "dalpha_trim_dparam": {k: tolist(v) for k, v in dalpha.items()},
        "dslope_dparam": {k: tolist(v) for k, v in dslope.items()},
        "units": units,
        "slope_units": slope_units,
    }
    if args.plot:
        from . import plotting

        save_figure(plotting.sensitivity_figure(vehicle, args.delta_t), args.plot)
    emit(args, payload)


def _moment(args):
    import jax

    from .statics import equilibrium as trim_mod

    vehicle = vehicle_from_args(args)
    V = parse_float(args.speed, "speed", minimum=0.0)
    if V <= 0:
        raise InputError("--speed: Cmg = Mg/(q0 S c) needs a speed above 0 m/s")
    alpha_deg = parse_angle_deg(args.alpha, "alpha")
    rho = vehicle.air_density(delta_T=args.delta_t)
    Cmg = jax.vmap(lambda a: trim_mod.moment_coefficient(vehicle, a, V, rho, approximate=args.approximate))(
        np.deg2rad(alpha_deg)
    )
    payload = {"alpha_deg": tolist(alpha_deg), "Cmg": tolist(Cmg)}
    if args.plot:
        from . import plotting

        save_figure(plotting.moment_curves(vehicle, V, alpha_deg), args.plot)
    emit(args, payload)


def build_parser():
    parser = Parser(prog="jaxstat", description="Differentiable tethered-aerostat analysis (SI units, degrees at the edges).")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)

    p = sub.add_parser("atmosphere", help="ISA / off-standard air and helium at a height")
    p.add_argument("--height", default=None, help="pressure height, m (default: the vehicle's operating height)")
    p.add_argument("--delta-t", default=None, help="ISA temperature offset, K (default: the vehicle's)")
    p.add_argument("--purity", default=None, help="helium purity in (0, 1] (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p, plot=False)
    p.set_defaults(func=_atmosphere)

    p = sub.add_parser("hull", help="hull geometry integrals of the thesis profile")
    p.add_argument("--diameter", default=None, help="maximum hull diameter Dh, m (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p, plot=False)
    p.set_defaults(func=_hull)

    p = sub.add_parser("aero", help="CL, CD, Cmn vs alpha from one source")
    p.add_argument("--method", choices=["semi-empirical", "cfd", "wind-tunnel", "fit"], default="fit")
    p.add_argument("--alpha", default="-20:20:2", help="angles of attack, deg")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_aero)

    p = sub.add_parser("tension", help="tether tension and angle at the confluence point")
    p.add_argument("--alpha", default="5", help="angle of attack, deg")
    p.add_argument("--speed", default="0:25:5", help="wind speeds, m/s")
    p.add_argument("--delta-t", type=float, default=None, help="ISA offset, K (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_tension)

    p = sub.add_parser("trim", help="trim angle and static stability over speeds")
    p.add_argument("--speed", default="0:25:1", help="wind speeds, m/s")
    p.add_argument("--delta-t", type=float, default=15.0, help="ISA offset, K")
    p.add_argument("--approximate", action="store_true", help="use the approximate eqs 3.20-3.22")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_trim)

    p = sub.add_parser("sensitivity", help="exact derivatives of trim and slope w.r.t. parameters")
    p.add_argument("--speed", default="25", help="wind speeds, m/s")
    p.add_argument("--delta-t", type=float, default=15.0, help="ISA offset, K")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_sensitivity)

    p = sub.add_parser("moment", help="Cmg vs alpha at one speed")
    p.add_argument("--speed", default="5", help="wind speed, m/s")
    p.add_argument("--alpha", default="-10:10:0.5", help="angles of attack, deg")
    p.add_argument("--delta-t", type=float, default=15.0, help="ISA offset, K")
    p.add_argument("--approximate", action="store_true", help="use the approximate eq 3.21")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_moment)

    for name in _EXTENSIONS:
        if importlib.util.find_spec(name.rsplit(".", 1)[0]) is not None and importlib.util.find_spec(name) is not None:
            importlib.import_module(name).register(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except InputError as e:
        sys.stderr.write(f"jaxstat {args.command}: error: {e}\n")
        return 2
    except RuntimeError as e:  # equinox.error_if inside jitted code
        lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
        message = next((ln for ln in lines if not ln.startswith(("Traceback", "File", "---", "jax"))), str(e))
        sys.stderr.write(f"jaxstat {args.command}: error: {message}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
