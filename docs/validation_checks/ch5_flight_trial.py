"""Rows for §5.8-5.9: the flight-trial configuration (Table 5.2) and its equilibrium pitch.

The thesis prints only the ends of its equilibrium pitch range (-8.5 deg at 2.5 m/s, -7.3 deg at
4.6 m/s) and the measured range (-8.0 to -6.1 deg). Each reading of Table 5.2 is a vehicle built
from the built-in ``flight-trial`` (reading A) with ``load_vehicle``'s ``set``; the pitch is
jaxstat's trim (horizontal wind, so the pitch angle theta equals the trim angle of attack).
"""

import json
import math
import pathlib

import numpy as np

TITLE = "§5.8-5.9: the flight trial (Table 5.2, ISA+12) and its equilibrium pitch"
DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data"
SPEEDS = (2.5, 3.0, 3.5, 4.0, 4.6)
TOL = "0.05 deg (printed to 0.1)"


def readings():
    """{label: (vehicle, what it reads Table 5.2 as)}; "A" is the built-in ``flight-trial``."""
    import jaxstat
    from jaxstat.constants import G

    t52 = json.loads((DATA / "thesis_tables.json").read_text())["table_5_2_flight_trial_ISA12"]
    mb, XG, ZG = t52["mb_kg"], t52["XG_m"], t52["ZG_m"]
    load = jaxstat.load_vehicle
    a = load("flight-trial")
    rho = a.air_density()
    pure = load("flight-trial", set={"gas.purity": 1.0})
    WS_pure = mb * G - float(pure.gas_weight(rho))
    WS = float(a.mass.structural_weight)
    XC, ZC = float(a.XC), float(a.ZC)
    Wt = float(a.tether.unit_weight * a.tether.length)  # the whole tether's weight, 2943 N
    at_C = {"WS": WS + Wt, "XS": (WS * float(a.mass.XS) + Wt * XC) / (WS + Wt),
            "ZS": (WS * float(a.mass.ZS) + Wt * ZC) / (WS + Wt)}
    # reading I: Table 5.2's B as the gross lift, at the file's purity (at Vg = 2107 m^3 it would need
    # purity 1.16): the gas volume that gives that gross lift, and its gas weight
    Vg_I = t52["B_N"] / float(a.gross_lift(rho)) * float(a.envelope.gas_volume)
    WG_I = float(a.gas_weight(rho)) * Vg_I / float(a.envelope.gas_volume)
    return {
        "A": (a, "mb = structure + helium, (XG, ZG) their combined CM, B = Vg rho g (adopted)"),
        "A1": (load("flight-trial", set={"gas.purity": 1.0, "WS": WS_pure, "XG": XG, "ZG": ZG}),
               "A with pure helium (k = 1, eq 1.8): same mb and CM, so the same trim"),
        "A2": (load("flight-trial", set=at_C),
               "A plus the 1000 m tether's weight (2943 N) hung at the confluence point"),
        "B": (load("flight-trial", set={"XS": XG, "ZS": ZG}),
              "mb combined, but (18.39, 1.79) the structure's CM (helium at the CB besides)"),
        "C": (load("flight-trial", set={"WS": mb * G, "XG": XG, "ZG": ZG}),
              "mb = structure only (helium weight added), (XG, ZG) combined"),
        "D": (load("flight-trial", set={"WS": mb * G, "XS": XG, "ZS": ZG}),
              "mb = structure only, (18.39, 1.79) the structure's CM"),
        "E": (load("flight-trial", aero_source="wind-tunnel"), "A with Table 2.6's wind-tunnel coefficients"),
        "E2": (load("flight-trial", aero_source="cfd"), "A with Table 2.5's CFD coefficients"),
        "F": (a, "A solved with the small-angle moment, eq 3.20 (ZB = ZG = 0)"),
        "I": (load("flight-trial", set={"envelope.gas_volume_m3": Vg_I, "WS": mb * G - WG_I, "XG": XG, "ZG": ZG}),
              f"B = 22038 N read as the gross lift Bg (needs Vg = {Vg_I:.0f} m^3 at purity 0.9788, more than the 2023 m^3 hull), mb and CM combined"),
        "G": (load("flight-trial", set={"XS": 18.94, "ZS": 2.4}),
              "the flight's WS at Table 4.1's structural CM (18.94, 2.4): combined (18.17, 1.795)"),
        "H": (load("flight-trial", set={"gas.purity": 1.0, "XG": XG, "ZG": ZG}),
              "gross lift with pure helium but WS = mb g - WG(k = 0.9788): mb becomes 1331.5 kg"),
        "X": (load("flight-trial", set={"XG": 18.19, "ZG": ZG}),
              "A with XG = 18.19 m (18.39 with one digit changed)"),
    }


def pitch_deg(vehicle, approximate=False):
    """Trim (deg) at SPEEDS at the vehicle's own condition (one jitted sweep)."""
    import jax.numpy as jnp

    from jaxstat import statics

    res = statics.trim_sweep(vehicle, jnp.asarray(SPEEDS), jnp.asarray([float(vehicle.operating.delta_T)]),
                             approximate=approximate)
    if not bool(np.all(np.asarray(res.result == statics.TrimResults.successful))):
        raise RuntimeError(f"{vehicle.name}: a flight-trial trim failed")
    return np.rad2deg(np.asarray(res.alpha)[0])


def rows():
    from jaxstat import statics

    tables = json.loads((DATA / "thesis_tables.json").read_text())
    t52 = tables["table_5_2_flight_trial_ISA12"]
    ref = json.loads((DATA / "thesis_reported_results.json").read_text())["nonlinear"]["flight_trial_comparison"]
    lo, hi = ref["equilibrium_pitch_range_deg_for_2.5_to_4.6ms"]
    m_lo, m_hi = ref["measured_pitch_range_deg"]
    R = readings()
    a = R["A"][0]
    rho = a.air_density()
    XG, ZG = (float(x) for x in a.centre_of_mass(rho))
    out = []

    def add(section, quantity, thesis, value, tol, note=""):
        out.append(dict(section=section, quantity=quantity, thesis=thesis, jaxstat=value, tolerance=tol, note=note))

    add("Table 5.2", "rho_a at 1000 m, ISA+12, kg/m^3", t52["rho_a_kgm3"], float(rho), "0.00005",
        "fixes the height: 1000 m")
    add("Table 5.2", "B = Vg rho_a g at the printed rho_a, N", t52["B_N"], float(a.buoyancy(t52["rho_a_kgm3"])), "0.5",
        f"total buoyancy, not gross lift (that would need purity 1.16); at the unrounded rho_a "
        f"{float(a.buoyancy(rho)):.1f} N")
    add("Table 5.2", "combined mass mb (structure + helium), kg", t52["mb_kg"], float(a.total_mass(rho)), "0.05",
        f"WS = {float(a.mass.structural_weight):.1f} N, WG = {float(a.gas_weight(rho)):.1f} N (purity 0.9788)")
    add("Table 5.2", "combined XG, m", t52["XG_m"], XG, "0.005", f"structure at XS = {float(a.mass.XS):.3f} m")
    add("Table 5.2", "combined ZG, m", t52["ZG_m"], ZG, "0.005",
        f"structure at ZS = {float(a.mass.ZS):.3f} m (Table 4.1: 2.4)")
    add("Table 5.2", "XC, m", t52["XC_m"], float(a.XC), "exact", "ZC = 10.9 m kept from Table 3.2")

    pa = pitch_deg(a)
    add("§5.9", "theta_t at 2.5 m/s, reading A, deg", lo, float(pa[0]), TOL,
        "NOT reproduced: 1.2 deg above the thesis (measured range starts at -8.0)")
    add("§5.9", "theta_t at 4.6 m/s, reading A, deg", hi, float(pa[-1]), TOL,
        "NOT reproduced: 1.1 deg above the thesis (measured range ends at -6.1)")
    add("§5.9", "measured pitch range over 2.5-4.6 m/s, deg", f"{m_lo} .. {m_hi} (measured)",
        f"{pa[0]:.2f} .. {pa[-1]:.2f} (reading A)", "-",
        "the thesis's -8.5 .. -7.3 is 0.5 deg below the measured range at its low end, jaxstat 0.7 deg above it")
    t0 = statics.trim(a, 0.0)
    T1 = [float(statics.trim(a, s).T1) for s in (SPEEDS[0], SPEEDS[-1])]
    add("Fig 5.38", "T1 at 2.5 / 4.6 m/s, reading A, N", "plotted between 7000 and 10000",
        f"{T1[0]:.0f} / {T1[1]:.0f}", "-", f"zero-wind trim {math.degrees(float(t0.alpha)):.2f} deg, T1 = B - mb g "
        f"= {float(t0.T1):.0f} N")
    for key in ("A1", "A2", "B", "C", "D", "I", "E", "E2", "F", "G", "H", "X"):
        v, what = R[key]
        p = pitch_deg(v, approximate=(key == "F"))
        hit = abs(p[0] - lo) <= 0.05 and abs(p[-1] - hi) <= 0.05
        add("§5.9", f"reading {key}: theta_t at {', '.join(f'{s:g}' for s in SPEEDS)} m/s, deg",
            f"{lo} .. {hi}", ", ".join(f"{x:.2f}" for x in p), TOL,
            what + ("; reproduces both printed ends" if hit else "; does not reproduce the printed ends"))
    return out
