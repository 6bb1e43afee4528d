"""Rows for chapter 5: the nonlinear 6-DOF envelope on a 10-segment lumped-mass tether."""

import json
import math
import pathlib

import numpy as np

TITLE = "Chapter 5: nonlinear dynamics (N = 10, Table 5.1's mt = 29.4 kg, rtol 1e-5, sampled every 0.5 s)"
DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data"

MT_NOTE = ("with Table 3.4's 0.3 kg/m (mt = 30 kg) instead of Table 5.1's 29.4 kg: 134.1 m, 998.8 m, 151.4 m, 996.4 m; "
           "the thesis's runs use 29.4 kg = wc l0 / 10")


def rows():
    import jax.numpy as jnp

    import jaxstat
    from jaxstat import dynamics as dyn
    from jaxstat.statics import trim

    tables = json.loads((DATA / "thesis_tables.json").read_text())
    rep = json.loads((DATA / "thesis_reported_results.json").read_text())["nonlinear"]
    t51 = tables["table_5_1_nonlinear"]
    v = jaxstat.load_vehicle("test-aerostat")
    model = dyn.make_model(v, nodes=t51["N_segments"], tether_unit_mass=t51["mt_kg"] / t51["l0_m"])
    runs = {}
    for name in ("thesis-sim1", "thesis-sim2", "thesis-sim3", "thesis-sim4"):
        tr = dyn.simulate(model, dyn.thesis_wind(name, 10.0), duration=350.0, save_every=0.5, rtol=1e-5, atol=1e-5)
        runs[name] = {k: np.asarray(x) for k, x in tr.outputs.items()}
    out = []

    def add(section, quantity, thesis, value, tol, note=""):
        out.append(dict(section=section, quantity=quantity, thesis=thesis, jaxstat=float(value), tolerance=tol,
                        note=note))

    add("Table 5.1", "Ks = EA / l0, N/m", t51["Ks_Nm"], model.stiffness, "0.05", "")
    add("Table 5.1", "Cv = c l / l0, N s/m", t51["Cv_Nsm"], model.damping, "0.005", "")
    add("Table 5.1", "B, N", t51["B_N"], v.buoyancy(model.rho), "0.5", "")
    y0 = dyn.initial_state(model)
    add("§5.7", "initial CM x, m", rep["initial_cm_earth_m"][0], y0[-3], "0.05", "")
    add("§5.7", "initial CM z, m", rep["initial_cm_earth_m"][2], y0[-1], "0.05", "")

    o, r = runs["thesis-sim1"], rep["sim1_ramp_0_to_10ms_in_10s"]
    t = o["t_s"]
    s = "§5.7.1 sim 1"
    add(s, "final pitch, deg", r["final_pitch_deg"], o["pitch_deg"][-1], "0.001",
        "thesis: 2.094 (run) and 2.095 (trim) for the same state; slow mode still +-0.0002 at 350 s")
    add(s, "final tension, N", r["final_tension_N"], o["tension_N"][-1], "0.5")
    add(s, "final CM x, m", r["final_x_m"], o["x_m"][-1], "0.5", MT_NOTE)
    add(s, "final CM height, m", r["final_height_m"], o["height_m"][-1], "0.5")
    add(s, "max CM x, m", r["max_x_m"], o["x_m"].max(), "0.05")
    add(s, "min CM height, m", r["min_height_m"], o["height_m"].min(), "0.05")
    add(s, "peak tension, N", r["peak_tension_N"], o["tension_N"].max(), "3",
        "'approximately'; ode45 at rtol 1e-3 moves it by about +-3 N")
    add(s, "min forward speed U, m/s", r["min_forward_speed_ms"], o["U_ms"].min(), "0.05")
    add(s, "time of min U, s", r["t_min_forward_s"], t[o["U_ms"].argmin()], "0.5")
    add(s, "max vertical speed W, m/s", r["max_vertical_speed_ms"], o["W_ms"].max(), "0.005")
    add(s, "max pitch rate, deg/s", r["max_pitch_rate_degs"], o["Q_degs"].max(), "-",
        "NOT reproduced: 22% higher (ERRATA: no reading tried reproduces the post-ramp pitch-rate peak)")
    add(s, "time of max pitch rate, s", r["t_max_pitch_rate_s"], t[o["Q_degs"].argmax()], "0.5")

    o, r = runs["thesis-sim2"], rep["sim2_then_10_to_20ms_170_to_180s"]
    t = o["t_s"]
    s = "§5.7.2 sim 2"
    T20 = trim(model.vehicle, 20.0, rho=model.rho)
    add(s, "final pitch, deg", r["final_pitch_deg"], o["pitch_deg"][-1], "0.002",
        f"trim at 20 m/s: {math.degrees(float(T20.alpha)):.4f} deg (thesis 3.708)")
    add(s, "final tension, N", r["final_tension_N"], o["tension_N"][-1], "50", "printed to 3 figures; trim gives "
        f"{float(T20.T1):.1f} N")
    add(s, "peak tension, N", r["peak_tension_N"], o["tension_N"].max(), "5")
    add(s, "final height, m", r["final_height_m"], o["height_m"][-1], "0.5")
    add(s, "min forward speed U, m/s", r["min_forward_speed_ms"], o["U_ms"].min(), "0.05")
    add(s, "time of min U, s", r["t_min_forward_s"], t[o["U_ms"].argmin()], "1")
    add(s, "max vertical speed W, m/s", r["max_vertical_speed_ms"], o["W_ms"].max(), "-", "NOT reproduced (7% high)")
    add(s, "max pitch rate, deg/s", r["max_pitch_rate_degs"], np.abs(o["Q_degs"]).max(), "-",
        "NOT reproduced: 24% higher (ERRATA)")
    add(s, "min pitch, deg", r["min_pitch_deg"], o["pitch_deg"].min(), "-", "NOT reproduced: the post-ramp dip (ERRATA)")
    add(s, "max CM x, m", r["max_x_m"], o["x_m"].max(), "-",
        "NOT reproduced: 316 printed; about 336 m results under every reading (sim 3's 325 m = 336 cos 15 deg)")

    o, r = runs["thesis-sim3"], rep["sim3_direction_15_to_minus15deg"]
    t = o["t_s"]
    s = "§5.7.3 sim 3"
    i170 = int(np.argmin(np.abs(t - 170.0)))
    add(s, "tension at 170 s, N", r["tension_N"]["at_170s"], o["tension_N"][i170], "2",
        "the slow pendulum mode still swings +-2 N at 170 s")
    add(s, "final tension, N", r["tension_N"]["final"], o["tension_N"][-1], "50", "printed to 3 figures")
    add(s, "height at 170 s, m", r["height_m"]["at_170s"], o["height_m"][i170], "0.5")
    add(s, "final height, m", r["height_m"]["final"], o["height_m"][-1], "0.5")
    add(s, "CM x at 170 s, m", r["x_m"]["at_170s"], o["x_m"][i170], "1",
        f"'approximately 128'; the distance from the anchor is {math.hypot(o['x_m'][i170], o['y_m'][i170]):.1f} m")
    add(s, "final x, m", r["x_m"]["final"], o["x_m"][-1], "0.5")
    add(s, "first peak tension, N", r["peak_tension_N"]["first"], o["tension_N"][t < 170].max(), "3")
    add(s, "second peak tension, N", r["peak_tension_N"]["second"], o["tension_N"][t > 170].max(), "-",
        "NOT reproduced to 10 N")
    add(s, "yaw before 170 s, deg", r["yaw_plateaus_deg"][0], o["yaw_deg"][i170], "1", "plateau read from the text")
    add(s, "final yaw, deg", r["yaw_plateaus_deg"][1], o["yaw_deg"][-1], "1")
    add(s, "max roll, deg", r["max_roll_deg"], np.abs(o["roll_deg"]).max(), "-", "lateral peaks NOT reproduced (ERRATA)")
    add(s, "max yaw rate, deg/s", r["max_rates_degs"]["yaw"], np.abs(o["R_degs"]).max(), "-", "NOT reproduced (ERRATA)")

    o, r = runs["thesis-sim4"], rep["sim4_horizontal_1cos_gust_Tg50_170_to_220s"]
    t = o["t_s"]
    s = "§5.7.4 sim 4, Um = 10"
    add(s, "peak tension, N", r["peak_tension_N_Um10"], o["tension_N"].max(), "-",
        "NOT reproduced to the printed 1 N: 0.15% high (the settled values match)")
    add(s, "time of peak tension, s", r["t_peak_tension_s"], t[o["tension_N"].argmax()], "2")
    add(s, "max pitch, deg", r["max_pitch_deg_by_Um"]["10.0"], o["pitch_deg"].max(), "0.05")
    add(s, "max CM x, m", r["max_x_m_Um10"], o["x_m"].max(), "0.5")
    add(s, "min height, m", r["min_height_m_Um10"], o["height_m"].min(), "0.5")
    add(s, "tension at 350 s, N", r["final_tension_N"], o["tension_N"][-1], "2", "slow mode still +-2 N at 350 s")

    state, _ = dyn.equilibrium_state(model, jnp.array([10.0, 0.0, 0.0]))
    add("§5.10", "equilibrium pitch at 10 m/s (Newton on the RHS), deg", 2.095, math.degrees(float(state[-5])),
        "0.0005", "equals the statics' trim angle to 1e-10 rad")
    out.extend(_linearisation_rows(v))
    return out


def _linearisation_rows(v):
    """jax.jacfwd of the nonlinear RHS about the 10 m/s equilibrium vs jaxstat.linear (the
    'thesis' column holds the linear model's value: an internal consistency check)."""
    import equinox as eqx
    import jax.numpy as jnp

    from jaxstat import dynamics as dyn
    from jaxstat import linear
    from jaxstat.constants import G

    d = v.aero.derivatives
    z = 0.0 * d.CLq
    vc = eqx.tree_at(lambda q: (q.aero.derivatives.CLq, q.aero.derivatives.CYp, q.aero.derivatives.CYr,
                                q.aero.derivatives.Clr, q.aero.derivatives.Cnp, q.mass.apparent_pitch_inertia),
                     v, (z, z, z, z, z, 0.0 * v.mass.apparent_pitch_inertia))
    vc = eqx.tree_at(lambda q: q.mass.apparent_mass, vc, jnp.full(3, vc.mass.apparent_mass[1]))
    vn = eqx.tree_at(lambda q: (q.tether.axial_damping, q.tether.axial_stiffness), vc,
                     (0.0 * vc.tether.axial_damping, 100.0 * vc.tether.axial_stiffness))
    model = dyn.make_model(vn, nodes=10, tether_unit_mass=vc.tether.unit_weight / G)
    wv = jnp.array([10.0, 0.0, 0.0])
    state, _ = dyn.equilibrium_state(model, wv, rtol=1e-8, atol=1e-5, max_steps=300)
    J, _ = dyn.linearise(model, wv, state=state)
    fam = dyn.family_eigenvalues(dyn.quasi_static_envelope_matrix(model, J))
    lin = linear.modes(vc, 10.0)

    def pairs(lam):
        lam = np.asarray(lam)
        up = lam[lam.imag > 1e-9]
        return up[np.argsort(-up.imag)]

    names = {"longitudinal": ("fast pitch", "pitch-heave", "surge pendulum"),
             "lateral": ("roll-sway", "yaw-sway", "sway pendulum")}
    tols = {"longitudinal": ("6%", "12%", "4%"), "lateral": ("1%", "1%", "4%")}
    note = ("jaxstat.linear (chapter 4) in the 'thesis' column. Same envelope physics in both (eq 5.9's derivative "
            "set, no Iat, isotropic apparent mass), tether condensed quasi-statically (massless), EA x 100, Cv = 0; "
            "left: 10 straight segments in uniform air vs PA-2 (ISA density by altitude)")
    rows = []
    for family in ("longitudinal", "lateral"):
        a, b = pairs(fam[family]), pairs(lin[family].eigenvalues)
        for k in range(3):
            rows.append(dict(section="§4.6 vs ch. 5 (linearised, 10 m/s)", quantity=f"{family} {names[family][k]}: "
                             "frequency, rad/s", thesis=float(b[k].imag), jaxstat=float(a[k].imag),
                             tolerance=tols[family][k], note=note if not rows else "as above"))
    # The full nonlinear model, every difference left in (reported, not tested).
    model = dyn.make_model(v, nodes=10)
    J, _ = dyn.linearise(model, wv)
    lin = linear.modes(v, 10.0)
    full = dyn.envelope_dominated_modes(model, J)
    for family in ("longitudinal", "lateral"):
        for lam_lin, name in zip(pairs(lin[family].eigenvalues), names[family]):
            cands = [lam for lam, _, f in full if f == family]
            best = min(cands, key=lambda lam: abs(lam - lam_lin))
            rows.append(dict(section="§4.6 vs ch. 5 (full model, 10 m/s)", quantity=f"{family} {name}: eigenvalue "
                             "(nearest envelope-dominated mode)", thesis=f"{lam_lin.real:.4f}{lam_lin.imag:+.4f}j",
                             jaxstat=f"{best.real:.4f}{best.imag:+.4f}j", tolerance="-",
                             note="not compared: chapter 5 adds Iat (38% of Iyy, Izz), the (mx - mz)|w|Q "
                                  "apparent-mass force, a tether of 9 x 29.4 kg with drag, elasticity and "
                                  "damping; chapter 4 has CLq, CYp, CYr, Clr, Cnp"))
    return rows
