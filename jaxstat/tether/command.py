"""The ``jaxstat cable`` subcommand: the tether's equilibrium shape, tension and angle."""

from __future__ import annotations

import sys

import numpy as np

from .._cli_common import add_output_options, add_vehicle_options, emit, parse_float, save_figure, tolist, vehicle_from_args
from ..errors import InputError

# A vehicle flying at or below this height gets a constant density by default (the thesis
# assumes one for its 100 m small aerostat, §3.4.3); higher ones get the ISA density by altitude.
CONSTANT_DENSITY_MAX_HEIGHT_M = 200.0


def _note(text):
    sys.stderr.write(f"jaxstat cable: note: {text}\n")


def _solve(T1, gamma1, tether, wind, density, top_altitude, anchor_altitude, hold, method, elements):
    from .hold import hold_height
    from .polygonal import cable

    common = dict(method=method, unit_weight=tether.unit_weight, diameter=tether.diameter,
                  drag_coefficient=tether.drag_coefficient, wind=wind, density=density,
                  top_altitude=top_altitude, anchor_altitude=anchor_altitude, elements=elements)
    if hold is None:
        return cable(T1, gamma1, length=tether.length, **common), None
    res = hold_height(T1, gamma1, height=hold, nominal_length=tether.length, throw=False, **common)
    return res.solution, res


def _figure(sol, length, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, z, T, g = (np.asarray(a) for a in (sol.x, sol.z, sol.T, sol.gamma))
    lc = np.linspace(1.0, 0.0, x.size)  # arc length from the anchor, / l
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.8))
    ax[0].plot(x / length, z / length)
    ax[0].set(xlabel="x/l", ylabel="z/l", title="shape")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[1].plot(lc, T / T[0])
    ax[1].set(xlabel="lc/l", ylabel="T/T1", title="tension")
    ax[2].plot(lc, g / g[0])
    ax[2].set(xlabel="lc/l", ylabel="gamma/gamma1", title="angle")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def _cable(args):
    import equinox as eqx
    import jax.numpy as jnp

    from ..statics import equilibrium as trim_mod
    from ..statics import tension
    from .profiles import ConstantProfile, ISADensityProfile, wind_profile

    vehicle = vehicle_from_args(args)
    V = parse_float(args.speed, "speed", minimum=0.0)
    try:
        elements = int(args.elements)
    except ValueError:
        raise InputError(f"--elements {args.elements!r}: must be an integer >= 1") from None
    if elements < 1 or str(elements) != args.elements.strip():
        raise InputError(f"--elements {args.elements}: the number of tether elements must be an integer >= 1")
    dT = vehicle.operating.delta_T if args.delta_t is None else args.delta_t
    rho_top = vehicle.air_density(delta_T=dT)
    operating_height = float(vehicle.operating.height_m)

    density_kind = args.density or ("constant" if operating_height <= CONSTANT_DENSITY_MAX_HEIGHT_M else "isa")
    density = ConstantProfile(rho_top) if density_kind == "constant" else ISADensityProfile(jnp.asarray(dT, float))
    wind = wind_profile(args.wind_profile, V)

    if args.alpha is not None:
        alpha = parse_float(args.alpha, "alpha", minimum=-89.0, maximum=89.0)
        T1, gamma1 = tension(vehicle, np.deg2rad(alpha), V, rho_top)
    else:
        res = trim_mod.trim(vehicle, V, delta_T=dT, throw=False)
        if int(res.result) != 0:
            raise InputError(f"--speed {V:g}: no trim at ISA{dT:+g} K ({trim_mod.RESULT_MESSAGES[int(res.result)]}); "
                             "give --alpha to fix the angle of attack")
        T1, gamma1 = res.T1, res.gamma1
    T1, gamma1 = float(T1), float(gamma1)
    if not (gamma1 > 0.0 and T1 > 0.0):
        raise InputError(f"top angle gamma1 = {np.rad2deg(gamma1):.3f} deg: the tether angle at the confluence point "
                         "must be above 0 deg (the aerostat's net lift B + L - WS must be positive)")

    if args.method == "neumark":
        if not (isinstance(wind, ConstantProfile) and isinstance(density, ConstantProfile)):
            raise InputError("--method neumark: the closed form needs --wind-profile uniform and --density constant "
                             "(use pa1 or pa2 for profiles)")
        if V == 0.0:
            _note("zero wind: Neumark's closed form is singular there (n_d = 0); the tether hangs vertically "
                  "and that is what is reported")

    hold = None
    if args.hold_height is not None:
        hold = parse_float(args.hold_height, "hold-height")
        if hold <= 0.0:
            raise InputError(f"--hold-height {hold:g}: the height above the anchor must be positive (m)")
    anchor = None if args.anchor_altitude is None else parse_float(args.anchor_altitude, "anchor-altitude",
                                                                     minimum=-500.0, maximum=11000.0)
    top = operating_height if anchor is None else None

    sol, held = eqx.filter_jit(_solve, )(T1, gamma1, vehicle.tether, wind, density, top, anchor, hold,
                                         args.method, elements)
    length = float(vehicle.tether.length)
    extra = {}
    if held is not None:
        if int(held.result) != 0:
            raise InputError(
                f"--hold-height {hold:g}: no solution: no tether length holds the confluence point {hold:g} m above "
                f"the anchor with T1 = {T1:.1f} N, gamma1 = {np.rad2deg(gamma1):.2f} deg (the height peaks where the "
                "tether leaves the anchor horizontally)"
            )
        length = float(held.length)
        extra = {"hold_height_m": hold, "extra_tether_m": float(held.extra_length),
                 "extra_tether_weight_N": float(held.extra_weight)}
    x, z, T, g = (np.asarray(a) for a in (sol.x, sol.z, sol.T, sol.gamma))
    if not np.all(np.isfinite(z)) or np.any(g <= -0.5 * np.pi):
        raise InputError("no tether solution: the tether folds back below -90 deg before reaching the anchor "
                         "(too long for this top tension); shorten it")
    if g[-1] < 0.0:
        _note(f"the tether leaves the anchor {np.rad2deg(g[-1]):.2f} deg below the horizontal: part of it would "
              "lie on the ground")
    payload = {
        "height_m": float(z[0]),
        "blowby_m": float(x[0]),
        "T0_N": float(T[-1]),
        "gamma0_deg": float(np.rad2deg(g[-1])),
        "T1_N": T1,
        "gamma1_deg": float(np.rad2deg(gamma1)),
        "tether_length_m": length,
        "x_m": tolist(x),
        "z_m": tolist(z),
        "T_N": tolist(T),
        "gamma_deg": tolist(np.rad2deg(g)),
        **extra,
    }
    if args.plot:
        save_figure(_figure(sol, length, f"{vehicle.name}, {V:g} m/s, {args.method}, N = {elements}"), args.plot)
    lines = [
        f"method {args.method}, {elements} elements, wind {args.wind_profile}, density {density_kind}",
        f"height {payload['height_m']:.2f} m, blow-by {payload['blowby_m']:.2f} m, tether {length:.2f} m",
        f"T1 {T1:.1f} N at {payload['gamma1_deg']:.3f} deg; T0 {payload['T0_N']:.1f} N at {payload['gamma0_deg']:.3f} deg",
    ]
    if extra:
        lines.append(f"extra tether {extra['extra_tether_m']:.2f} m, weight {extra['extra_tether_weight_N']:.1f} N")
    emit(args, payload, lines)


def register(subparsers):
    p = subparsers.add_parser("cable", help="tether shape, tension and angle from the confluence point to the anchor")
    p.add_argument("--speed", default="25", help="wind speed at the confluence point, m/s")
    p.add_argument("--method", choices=["neumark", "pa1", "pa2"], default="pa2",
                   help="Neumark's closed form (uniform wind and density) or polygonal approximation 1/2")
    p.add_argument("--elements", default="100", help="number of tether elements N (also the closed form's nodes)")
    p.add_argument("--alpha", default=None, help="fixed angle of attack, deg (default: trim at --speed)")
    p.add_argument("--hold-height", default=None,
                   help="find the tether length that holds the confluence point this high above the anchor, m")
    p.add_argument("--wind-profile", default="uniform",
                   help="uniform, power:EXPONENT, log:Z0 (m) -- both equal to --speed at the confluence point -- "
                        "or FILE.csv of height above the anchor (m), speed (m/s), used as given")
    p.add_argument("--density", choices=["constant", "isa"], default=None,
                   help="air density along the tether (default: isa, or constant for a vehicle flying at or "
                        f"below {CONSTANT_DENSITY_MAX_HEIGHT_M:g} m)")
    p.add_argument("--anchor-altitude", default=None,
                   help="anchor altitude MSL, m (default: the confluence point at the vehicle's operating height)")
    p.add_argument("--delta-t", type=float, default=None, help="ISA offset, K (default: the vehicle's)")
    add_vehicle_options(p)
    add_output_options(p)
    p.set_defaults(func=_cable)
