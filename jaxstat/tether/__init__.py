"""Tether statics: the equilibrium shape, tension and angle from the confluence point to
the anchor (thesis §3.4): Neumark's closed form, polygonal approximations PA-1 and PA-2,
wind and density profiles, the tether length that holds a height, and the cable
stiffnesses at the confluence point (eqs 4.23-4.24)."""

from .profiles import (
    AbstractProfile,
    ConstantProfile,
    ISADensityProfile,
    LogLawProfile,
    PowerLawProfile,
    TabulatedProfile,
    read_wind_table,
    wind_profile,
)
from ._common import (
    CableResults,
    CableSolution,
    check_elements,
    top_arrays,
    check_uniform,
    normal_drag_per_length,
    tau,
    top_and_anchor,
    valid_top,
)
from .polygonal import pa1, pa2
from ._neumark import NeumarkEnds, neumark, neumark_ends, neumark_profiles
from ._cable import METHODS, cable, method_solver
from .hold import HoldResult, HoldResults, hold_height
from .derivatives import CableDerivatives, cable_derivatives

__all__ = [
    "AbstractProfile",
    "CableDerivatives",
    "CableResults",
    "CableSolution",
    "ConstantProfile",
    "HoldResult",
    "HoldResults",
    "ISADensityProfile",
    "LogLawProfile",
    "METHODS",
    "NeumarkEnds",
    "PowerLawProfile",
    "TabulatedProfile",
    "cable",
    "cable_derivatives",
    "check_elements",
    "top_arrays",
    "check_uniform",
    "hold_height",
    "method_solver",
    "neumark",
    "neumark_ends",
    "neumark_profiles",
    "normal_drag_per_length",
    "pa1",
    "pa2",
    "read_wind_table",
    "tau",
    "top_and_anchor",
    "valid_top",
    "wind_profile",
]
