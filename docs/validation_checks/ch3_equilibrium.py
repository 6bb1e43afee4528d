"""Rows for §3.3: trim, temperature and sensitivity ranges."""

import json
import pathlib

import jax.numpy as jnp
import numpy as np

DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data"
TITLE = "§3.3: trim and static stability (ISA+15 unless stated)"


def rows():
    import jaxstat
    from jaxstat import statics

    rep = json.loads((DATA / "thesis_reported_results.json").read_text())
    trim_ref, sens_ref = rep["trim_deg"], rep["sensitivity_trim_deg"]
    v = jaxstat.load_vehicle("test-aerostat")
    rho = v.air_density()
    out = []
    deg = lambda vv, V, dT=15.0: float(np.rad2deg(statics.trim(vv, V, delta_T=dT).alpha))  # noqa: E731
    out.append(dict(section="§3.3.3", quantity="alpha_t at 10 m/s, deg", thesis=trim_ref["ISA15"]["10"], jaxstat=deg(v, 10.0),
                    tolerance="0.005 deg", note="nonlinear model settles at 2.094 (§5.10)"))
    out.append(dict(section="§3.3.3", quantity="alpha_t at 20 m/s, deg", thesis=trim_ref["ISA15"]["20"], jaxstat=deg(v, 20.0),
                    tolerance="0.005 deg", note=""))
    res = statics.trim_sweep(v, jnp.array([0.0, 25.0]), jnp.array([0.0, 15.0, 30.0]))
    a = np.rad2deg(np.asarray(res.alpha))
    ranges = trim_ref["range_over_ISA_ISA15_ISA30"]
    for j, (V, (lo, hi)) in enumerate(((0, ranges["V0"]), (25, ranges["V25"]))):
        out.append(dict(section="Fig 3.6", quantity=f"min alpha_t over ISA..ISA+30 at {V} m/s", thesis=lo,
                        jaxstat=float(a[:, j].min()), tolerance="0.06 deg", note="CG moves with the gas weight"))
        out.append(dict(section="Fig 3.6", quantity=f"max alpha_t over ISA..ISA+30 at {V} m/s", thesis=hi,
                        jaxstat=float(a[:, j].max()), tolerance="0.06 deg", note=""))

    def span(names, V, factors=(0.9, 1.1)):
        p0 = {k: float(x) for k, x in statics.nominal_parameters(v, rho).items()}
        import itertools

        vals = [deg(statics.apply_parameters(v, {n: f * p0[n] for n, f in zip(names, fs)}, rho), V)
                for fs in itertools.product(factors, repeat=len(names))]
        return min(vals), max(vals)

    cg, cp, ae = (sens_ref[k] for k in ("CG_XG_ZG_x0.9_x1.1", "CP_XC_ZC_x0.9_x1.1", "aero_CL_CD_Cmn_x0.9_x1.1"))
    for names, label, ref in ((("XG", "ZG"), "CG", {0: cg["V0"], 25: cg["V25"]}),
                              (("XC", "ZC"), "confluence point", {0: cp["V0"], 25: cp["V25"]}),
                              (("CL", "CD", "Cmn"), "aero coefficients", {25: ae["V25"]})):
        for V, (lo, hi) in ref.items():
            got = span(names, float(V))
            for which, t, g in (("min", lo, got[0]), ("max", hi, got[1])):
                note = ""
                if label == "CG" and V == 25 and which == "max":
                    note = "NOT reproduced to print precision: 6.68 (XG x1.1, ZG x0.9)"
                if label == "aero coefficients" and which == "max":
                    note = "NOT reproduced: scaling CL, CD, Cmn gives 6.78; the thesis's scheme is unknown (ERRATA)"
                out.append(dict(section="§3.3.4", quantity=f"{label} x0.9/x1.1, {which} alpha_t at {V} m/s",
                                thesis=t, jaxstat=g, tolerance="0.06 deg" if not note else "-", note=note))
    t5 = statics.trim(v, 5.0)
    out.append(dict(section="Fig 3.8", quantity="dCmg/dalpha at 5 m/s, per rad", thesis="slope of Fig 3.8 (about -1.7)",
                    jaxstat=float(t5.dCmg_dalpha), tolerance="-",
                    note="Fig 3.7's axis (-1..-10) does not match the slopes of Figs 3.8-3.9, which jaxstat reproduces"))
    return out
