"""Tether statics: the equilibrium shape, tension and angle from the confluence point to
the anchor (thesis §3.4)."""

from .profiles import AbstractProfile, ConstantProfile, ISADensityProfile
from .polygonal import CableSolution, pa2

__all__ = ["AbstractProfile", "CableSolution", "ConstantProfile", "ISADensityProfile", "pa2"]
