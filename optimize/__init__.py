"""optimize: gradient-based design of tethered aerostats on top of jaxstat.

A ``DesignProblem`` is a vehicle, named design variables with bounds, operating conditions
(speeds, ISA offsets) and an objective built from jaxstat outputs (``optimize.objectives``: trim tracking, trim band,
static-stability slope, blow-by, the linear model's stability margin and the nonlinear
model's peak tension under a gust, weighted and summed);
``solve`` minimises it with optax (L-BFGS or Adam, projected onto the bounds), with exact
gradients through the trim by implicit differentiation. jaxstat never imports this package.

    import jaxstat, optimize
    v = jaxstat.load_vehicle("test-aerostat")
    p = optimize.design_problem(v, {"XC": (5, 25), "ZC": (6, 15)}, speeds=[0, 5, 10, 15, 20, 25],
                                objective=optimize.TrimTracking(3.0))
    x0, notes = optimize.project_start(p)
    sol = optimize.solve(p, x0)
"""

import jaxstat  # noqa: F401  (turns on float64)

from .objectives import (
    AbstractTerm,
    BlowBy,
    Evaluation,
    GustPeakTension,
    Objective,
    StabilityMargin,
    StabilitySlope,
    TrimBand,
    TrimTracking,
    as_objective,
)
from .problem import (
    DESIGN_VARIABLES,
    UNITS,
    DesignProblem,
    design_problem,
    evaluate,
    project_start,
    term_values,
    untrimmed_conditions,
)
from .solvers import METHODS, Solution, solve, step_trace_count

__all__ = [
    "AbstractTerm",
    "BlowBy",
    "DESIGN_VARIABLES",
    "DesignProblem",
    "Evaluation",
    "GustPeakTension",
    "METHODS",
    "Objective",
    "Solution",
    "StabilityMargin",
    "StabilitySlope",
    "TrimBand",
    "TrimTracking",
    "UNITS",
    "as_objective",
    "design_problem",
    "evaluate",
    "project_start",
    "solve",
    "step_trace_count",
    "term_values",
    "untrimmed_conditions",
]
