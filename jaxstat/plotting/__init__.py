"""Matplotlib figures, one module per chapter. Every function takes arrays (and labels,
titles) and returns a ``matplotlib.figure.Figure``; none calls the physics: the caller (the
CLI, a notebook) computes the arrays with the library. Nothing in the library imports this
package. Importing it does not select a matplotlib backend (the CLI selects Agg before it
draws: ``jaxstat.cli.common.plotting``)."""

from ._design import design_trim_figure
from ._dynamics import trajectory_figure
from ._linear import damping_frequency_figure, response_figure, root_locus_figure
from ._sizing import sizing_figure
from ._statics import (
    SENSITIVITY_GROUPS,
    aero_figure,
    moment_figure,
    sensitivity_figure,
    tension_figure,
    trim_figure,
)
from ._study import sweep_heatmap_figure
from ._tether import cable_figure

__all__ = [
    "SENSITIVITY_GROUPS",
    "aero_figure",
    "cable_figure",
    "damping_frequency_figure",
    "design_trim_figure",
    "moment_figure",
    "response_figure",
    "root_locus_figure",
    "sensitivity_figure",
    "sizing_figure",
    "sweep_heatmap_figure",
    "tension_figure",
    "trajectory_figure",
    "trim_figure",
]
