"""A built ``Aerostat`` as a vehicle file (the TOML of ``jaxstat.load_vehicle``), so that every
``jaxstat`` command accepts a sized design.

The hull is written as a table (``envelope.hull = "table"``: r at stations, r^2 interpolated
linearly between them by ``geometry.TabulatedHull``) with the built hull's volume, reference
length and fin start stated; masses, inertias and apparent masses as built; the aerodynamics
as the built semi-empirical parameters (``aero.source = "semi-empirical"``) and the built tail
derivatives. The file format requires ``aero.CL/CD/Cmn`` polynomials whatever the source: they
are least-squares fits of the same semi-empirical curves over |alpha| <= 10 deg (used only if
``aero.source`` is changed to "fit").
"""

from __future__ import annotations

import numpy as np

from jaxstat import aero as aero_mod

HULL_STATIONS = 81
FIT_RANGE_DEG = 10.0


def _num(x):
    return repr(float(x))


def _vec(xs):
    return "[" + ", ".join(_num(x) for x in np.ravel(np.asarray(xs, dtype=float))) + "]"


def vehicle_toml(vehicle, *, name, description="") -> str:
    """The vehicle file text of a built aerostat (concrete leaves)."""
    env, m, t, st = vehicle.envelope, vehicle.mass, vehicle.tether, vehicle.aero.static
    hull = env.hull
    L = float(hull.length)
    # stations clustered at the ends (the radius' square-root behaviour at nose and tail)
    u = np.linspace(0.0, 1.0, HULL_STATIONS)
    xi = L * (3.0 * u**2 - 2.0 * u**3)
    r = np.array([float(hull.radius(s)) for s in xi])
    alpha = np.deg2rad(np.linspace(-FIT_RANGE_DEG, FIT_RANGE_DEG, 41))
    coeffs = np.array([np.asarray(vehicle.aero.coefficients(a), dtype=float)[:3] for a in alpha])
    fits = {k: np.polynomial.polynomial.polyfit(alpha, coeffs[:, i], deg)
            for i, (k, deg) in enumerate((("CL", 1), ("CD", 2), ("Cmn", 1)))}
    semi = [f"{k} = {_num(getattr(st, k))}" for k in ("I1_hat", "I3_hat", "J1_hat", "J2_hat", "Sf_hat", "Sh_hat",
                                                        "k3_minus_k1", "eta_k", "Cn_alpha_f", "eta_f", "lf1_hat",
                                                        "lf2_hat", "Cdh0", "Cdf0", "Cdc_h", "Cdc_f", "Ct_f",
                                                        "axial_sin2")]
    d = vehicle.aero.derivatives
    lines = [
        f"name = {name!r}".replace("'", '"'), f"description = {description!r}".replace("'", '"'), "",
        "[envelope]", 'hull = "table"', f"max_diameter_m = {_num(2.0 * r.max())}",
        f"hull_stations_m = {_vec(xi)}", f"hull_radii_m = {_vec(r)}",
        f"hull_volume_m3 = {_num(env.hull_volume)}", f"gas_volume_m3 = {_num(env.gas_volume)}",
        f"reference_length_m = {_num(env.reference_length)}", f"fin_start_from_nose_m = {_num(env.fin_start)}", "",
        "[gas]", f"purity = {_num(vehicle.purity)}", "",
        "[mass]", f"structural_weight_N = {_num(m.structural_weight)}", f"XS_m = {_num(m.XS)}", f"ZS_m = {_num(m.ZS)}",
        f"XB_m = {_num(m.XB)}", f"ZB_m = {_num(m.ZB)}",
        *(f"{k} = {_num(x)}" for k, x in zip(("Ixx_kgm2", "Iyy_kgm2", "Izz_kgm2", "Ixz_kgm2"), np.ravel(m.inertia))),
        f"apparent_mass_kg = {_vec(m.apparent_mass)}", f"apparent_pitch_inertia_kgm2 = {_num(m.apparent_pitch_inertia)}",
        "",
        "[confluence]", f"XC_m = {_num(vehicle.XC)}", f"ZC_m = {_num(vehicle.ZC)}", "",
        "[aero]", 'source = "semi-empirical"',
        "# fits of the semi-empirical curves over |alpha| <= " + f"{FIT_RANGE_DEG:g}" + ' deg (used only with source = "fit")',
        *(f"{k} = {_vec(v)}" for k, v in fits.items()), "",
        "[aero.derivatives]", *(f"{k} = {_num(getattr(d, k))}" for k in aero_mod.DynamicDerivatives.names()), "",
        "[aero.semi_empirical]", *semi, "",
        "[tether]", f"diameter_m = {_num(t.diameter)}", f"unit_mass_kgm = {_num(t.unit_mass)}",
        f"length_m = {_num(t.length)}", f"drag_coefficient = {_num(t.drag_coefficient)}",
        f"axial_stiffness_N = {_num(t.axial_stiffness)}", f"axial_damping_Ns = {_num(t.axial_damping)}",
        f"lumped_unit_mass_kgm = {_num(t.lumped_unit_mass)}", "",
        "[operating]", f"height_m = {_num(vehicle.operating.height_m)}", f"delta_T_K = {_num(vehicle.operating.delta_T)}",
        "",
    ]
    return "\n".join(lines)
