"""Rows for the design optimisation (issue 7): the thesis's confluence point beside the one
gradient descent places for a 3 deg trim over 0..25 m/s.

The thesis chose XC, ZC from +-10% sensitivity plots (section 3.3.4.2) with no stated
objective, so these rows compare designs, not a reproduction: no tolerance applies.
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
