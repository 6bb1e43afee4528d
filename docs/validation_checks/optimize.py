"""Rows for the design optimisation (issue 7): the thesis's confluence point beside the one
gradient descent places for a 3 deg trim over 0..25 m/s.

The thesis chose XC, ZC from +-10% sensitivity plots (section 3.3.4.2) with no stated
objective, so these rows compare designs, not a reproduction: no tolerance applies.

The richer objective terms are checked against the thesis where it has a number: the
stability-margin term at the thesis's design (§4.9: "no positive real parts" over the
operating speeds) and the gust term run at the thesis's simulation-4 gust (§5.7.4).
"""

import json
import pathlib

TITLE = "§3.3.4.2: confluence-point placement (thesis choice vs jaxstat-optimize)"


def rows():
    import contextlib
    import io
    import sys

    root = pathlib.Path(__file__).resolve().parents[2]
    sys.path.insert(0, str(root))
    from optimize import cli

    table = json.loads((root / "tests" / "data" / "thesis_tables.json").read_text())["table_3_2_test_aerostat_ISA15"]
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        rc = cli.main(["confluence", "--speeds", "0:25:5", "--target-trim-deg", "3", "--bounds", "XC=5:25",
                       "--bounds", "ZC=6:15", "--json"])
    r = json.loads(out.getvalue())
    note = ("a design, not a reproduction: the thesis places C by +-10% sensitivity plots with no stated "
            "objective; jaxstat minimises mean (alpha_t - 3 deg)^2 over 0:25:5 m/s, ISA+15, XC in 5..25 m, "
            "ZC in 6..15 m (L-BFGS, exact gradients through trim)")
    rows = _confluence_rows(r, rc, table, note)
    rows += _margin_rows(r)
    rows += _gust_rows(root)
    return rows


def _margin_rows(r):
    import warnings

    import jax.numpy as jnp
    import numpy as np

    import jaxstat
    import optimize

    v = jaxstat.load_vehicle("test-aerostat")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 0 m/s left out of the margin: said in the note
        p = optimize.design_problem(v, {"XC": (5, 25), "ZC": (6, 15)}, speeds=np.arange(0.0, 26.0, 5.0),
                                    objective=optimize.StabilityMargin())
    m0 = -float(optimize.term_values(p, jnp.array([float(v.XC), float(v.ZC)]))[0])
    m1 = -float(optimize.term_values(p, jnp.array([r["XC_m"], r["ZC_m"]]))[0])
    return [
        dict(section="§4.9.1-4.9.2", quantity="smooth stability margin over 5:25:5 m/s at the thesis's XC, ZC, 1/s",
             thesis="> 0 (no positive real parts)", jaxstat=round(m0, 5), tolerance="sign",
             note="optimize.StabilityMargin: minus a soft maximum (temperature 2e-4/s) of the real parts of "
                  "AG and AT's eigenvalues; 0 m/s is left out (the linear model starts at 0.5 m/s)"),
        dict(section="§4.9.1 (design)", quantity="the same margin at the trim-tracking optimum, 1/s",
             thesis="n/a", jaxstat=round(m1, 5), tolerance="n/a",
             note="a design finding, not a reproduction: the 3-deg tracking optimum (ZC on its 6 m bound) is "
                  "longitudinally unstable from 10 m/s; requiring margin >= 0 moves ZC to about 10.2 m "
                  "(notebooks/06_design_optimisation.py, section 4)"),
    ]


def _gust_rows(root):
    import equinox as eqx
    import jax.numpy as jnp

    import jaxstat
    import optimize

    reported = json.loads((root / "tests" / "data" / "thesis_reported_results.json").read_text())
    thesis = reported["nonlinear"]["sim4_horizontal_1cos_gust_Tg50_170_to_220s"]["peak_tension_N_Um10"]
    v = jaxstat.load_vehicle("test-aerostat")
    out = []
    for nodes in (10, 5):
        term = optimize.GustPeakTension(gust_duration=50.0, gust_start=10.0, duration=100.0, nodes=nodes,
                                        save_every=0.5)
        p = optimize.design_problem(v, {"XC": (5, 25)}, speeds=[10.0], objective=term)
        ev = optimize.evaluate(p, jnp.array([float(v.XC)]))
        smooth, sampled = (float(a[0]) for a in eqx.filter_jit(term.peaks)(ev))
        out.append(dict(
            section="§5.7.4", quantity=f"peak tension, sim 4 gust (Um 10 m/s, Tg 50 s), N = {nodes} segments, N",
            thesis=thesis, jaxstat=round(sampled, 1), tolerance="n/a",
            note=("optimize.GustPeakTension at the thesis's gust, from the 10 m/s equilibrium instead of the "
                  "170 s ramp, Tsit5, 0.5 s samples; smooth peak (width 20 N) "
                  f"{smooth:.1f} N. " + ("The dynamics rows compare the full thesis run (170 s ramp, then the gust)"
                                         if nodes == 10 else
                                         "The optimisation default (N = 5, Tg 10 s) trades this accuracy for cost"))))
    return out


def _confluence_rows(r, rc, table, note):
    return [
        dict(section="Table 3.2", quantity="confluence point XC, m", thesis=table["XC_m"], jaxstat=r["XC_m"],
             tolerance="n/a", note=note + f"; exit status {rc}, converged {r['converged']}"),
        dict(section="Table 3.2", quantity="confluence point ZC, m", thesis=table["ZC_m"], jaxstat=r["ZC_m"],
             tolerance="n/a", note="on the lower bound: the objective's valley floor rises with ZC "
                                   "(the optimum is unique but ZC is weakly determined)"),
        dict(section="Table 3.2", quantity="objective mean (alpha_t - 3 deg)^2, deg^2",
             thesis=r["objective_initial_deg2"], jaxstat=r["objective_deg2"], tolerance="n/a",
             note="'thesis' column: the objective at the thesis's XC, ZC"),
    ]
