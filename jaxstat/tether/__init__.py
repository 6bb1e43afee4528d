"""Tether statics: the equilibrium shape, tension and angle from the confluence point to
the anchor (thesis §3.4): Neumark's closed form, polygonal approximations PA-1 and PA-2,
wind and density profiles, and the tether length that holds a height."""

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
from .polygonal import METHODS, CableSolution, cable, normal_drag_per_length, pa1, pa2
from .neumark import NeumarkEnds, neumark, neumark_ends
from .hold import HOLD_NO_SOLUTION, HOLD_OK, HoldResult, hold_height

__all__ = [
    "AbstractProfile",
    "CableSolution",
    "ConstantProfile",
    "HOLD_NO_SOLUTION",
    "HOLD_OK",
    "HoldResult",
    "ISADensityProfile",
    "LogLawProfile",
    "METHODS",
    "NeumarkEnds",
    "PowerLawProfile",
    "TabulatedProfile",
    "cable",
    "hold_height",
    "neumark",
    "neumark_ends",
    "normal_drag_per_length",
    "pa1",
    "pa2",
    "read_wind_table",
    "wind_profile",
]
