"""Rows for chapters 1-2 and §3.2 (atmosphere, hull, apparent mass, aerodynamics, tension)."""

import json
import pathlib

import jax
import numpy as np

TITLE = "Chapters 1-2 and §3.2: atmosphere, hull, apparent mass, aerodynamics, tension"
DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data"
PACKAGE_DATA = pathlib.Path(__file__).resolve().parents[2] / "jaxstat" / "data"  # the aerodynamic tables


def _csv(name):
    import csv

    with open((PACKAGE_DATA if name.startswith("aero_") else DATA) / name) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def rows():
    import jaxstat
    from jaxstat import apparent_mass, atmosphere, geometry, statics

    tables = json.loads((DATA / "thesis_tables.json").read_text())
    out = []
    add = lambda **r: out.append(r)  # noqa: E731
    add(section="Table 3.2", quantity="rho(1000 m, ISA+15), kg/m^3", thesis=1.0554,
        jaxstat=float(atmosphere.air_density(1000.0, 15.0)), tolerance="5e-5", note="density exponent g/(RL)-1 = 4.258")
    add(section="Table 3.1", quantity="rho(100 m, ISA+15), kg/m^3", thesis=1.1531,
        jaxstat=float(atmosphere.air_density(100.0, 15.0)), tolerance="5e-5", note="")
    for h, r in ((1, 113), (5, 250), (20, 510)):
        add(section="§1.3.1", quantity=f"line of sight at {h} km, km", thesis=float(r),
            jaxstat=float(atmosphere.line_of_sight_radius(1000.0 * h)) / 1000.0,
            tolerance="1 km" if h == 1 else ("1%" if h == 5 else "1.2%"),
            note="'about'; the 20 km value is read off Fig 1.3 (eq 1.1 gives 504 km)" if h == 20 else "")
    hull = geometry.ThesisHull(11.1)
    solid = tables["table_2_1_hull_Dh_11_1"]["solid_model"]
    for key, fn in (("volume_m3", geometry.volume), ("cb_from_nose_m", geometry.centre_of_buoyancy),
                    ("surface_area_m2", geometry.surface_area),
                    ("centre_of_surface_from_nose_m", geometry.centre_of_surface),
                    ("hull_rotational_MI_kgm2", lambda h: geometry.shell_axial_inertia(h, 0.35)),
                    ("helium_MI_kgm2", lambda h: geometry.gas_axial_inertia(h, 0.165))):
        add(section="Table 2.1 (solid model)", quantity=key, thesis=solid[key], jaxstat=float(fn(hull)), tolerance="0.01%",
            note="MI with 0.35 kg/m^2 fabric and 0.165 kg/m^3 helium (implied, not stated)" if "MI" in key else
            "the analytical column is a coarser integration")
    v = jaxstat.load_vehicle("test-aerostat")
    ints = geometry.semi_empirical_integrals(hull, v.envelope.fin_start)
    t23 = tables["table_2_3_semi_empirical"]
    for k in ("I1", "I3", "J1", "J2"):
        note = "lh chosen so that A(lh) = I1 (lh not printed): 25.40 m" if k == "I1" else ""
        if k == "I3":
            note = "NOT reproduced: eq 2.31 with xi from the nose gives -530.5; -1204.9 would need xi from 13.24 m"
        add(section="Table 2.3", quantity=k, thesis=t23[k], jaxstat=float(getattr(ints, k)),
            tolerance="-" if k == "I3" else "0.05%", note=note)
    fr = geometry.equivalent_fineness_ratio(hull)
    k1, k2, kr = apparent_mass.lamb_coefficients(fr)
    t41 = tables["table_4_1_test_aerostat"]
    add(section="Table 4.1", quantity="mxb (Lamb closed form), kg", thesis=t41["mxb_kg"],
        jaxstat=float(k1 * 1.0554 * 2023.0), tolerance="1%", note=f"FRe = {float(fr):.4f}; Table 4.1 implies k1 = 0.110")
    add(section="Table 4.1", quantity="myb = mzb (Lamb closed form), kg", thesis=t41["myb_kg"],
        jaxstat=float(k2 * 1.0554 * 2023.0), tolerance="1%", note="Table 4.1 implies k3 = 0.820")
    _, inertias = apparent_mass.apparent_mass_matrices(hull, 1.0554, 2023.0, 18.24)
    add(section="Table 5.1", quantity="Iat, kg m^2", thesis=tables["table_5_1_nonlinear"]["Iat_kgm2"],
        jaxstat=float(inertias[1]), tolerance="1%", note="kr x displaced-air transverse inertia about the CG")
    t24 = _csv("aero_semi_empirical_table_2_4.csv")
    semi = jaxstat.load_vehicle("test-aerostat", aero_source="semi-empirical").aero.static
    a = np.deg2rad(t24["alpha_deg"])
    CL, CD, Cmn = jax.vmap(semi.coefficients)(a)
    add(section="Table 2.4", quantity="Cmn, max abs error over 21 angles", thesis=0.0,
        jaxstat=float(np.max(np.abs(Cmn - t24["Cmn"]))), tolerance="2e-4", note="(Cdc)h = 0.32, (Cdc)f = 1.0")
    add(section="Table 2.4", quantity="CL, max abs error (printed eq 2.40)", thesis=0.0,
        jaxstat=float(np.max(np.abs(CL - t24["CL"]))), tolerance="-",
        note="NOT reproduced by the printed axial force; Ca = 0.0453 cos^2 a - 0.935 sin^2 a reproduces CL, CD to 2e-4")
    add(section="Table 2.4", quantity="CD, max abs error (printed eq 2.40)", thesis=0.0,
        jaxstat=float(np.max(np.abs(CD - t24["CD"]))), tolerance="-", note="as above")
    from jaxstat import aero as aero_mod

    fin = tables["table_2_2_fin"]
    A = fin["span_m"] ** 2 / fin["Sf_m2"]
    add(section="Table 2.3", quantity="(Cn_alpha*)f from eq 2.42 and Table 2.2, per rad", thesis=t23["Cn_alpha_star_f"],
        jaxstat=float(aero_mod.fin_lift_curve_slope(A, (fin["Sf_m2"] - fin["Sfh_m2"]) / fin["Sf_m2"], 1.0, 0.95, 0.0)),
        tolerance="-", note="NOT reproduced unswept: 2.2062 needs a 30.2 deg sweep of the max-thickness line (not listed)")
    d42 = tables["table_4_2_derivatives_about_cm"]
    add(section="Table 4.2", quantity="tail arm l/c implied by Cnbeta/(-CYbeta) and by -Cmq/CLq", thesis=-d42["Cmq"] / d42["CLq"],
        jaxstat=d42["Cnbeta"] / -d42["CYbeta"], tolerance="2e-4",
        note="Table 4.2 is consistent with eqs 2.47-2.75 and one arm 0.2847 c; the tail slopes/arms are not printed")
    t33 = _csv("tether_table_3_3.csv")
    for name, which in (("small-aerostat", "small"), ("test-aerostat", "test")):
        vv = jaxstat.load_vehicle(name)
        rho = vv.air_density()
        for V, T_ref, g_ref in zip(t33["speed_ms"], t33[f"{which}_T1_N"], t33[f"{which}_gamma1_deg"]):
            T1, g1 = statics.tension(vv, np.deg2rad(5.0), V, rho)
            add(section="Table 3.3", quantity=f"{which} T1 at {V:g} m/s, N", thesis=float(T_ref), jaxstat=float(T1),
                tolerance="2e-4 rel", note="")
            add(section="Table 3.3", quantity=f"{which} gamma1 at {V:g} m/s, deg", thesis=float(g_ref),
                jaxstat=float(np.rad2deg(g1)), tolerance="0.01 deg", note="")
    return out
