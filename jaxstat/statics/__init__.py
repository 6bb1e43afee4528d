"""Equilibrium of the aerostat: tether tension at the confluence point, trim, static stability."""

from .tension import aerodynamic_forces, dynamic_pressure, tension
from .equilibrium import (
    TrimResult,
    moment_about_cg,
    moment_coefficient,
    moment_slope_closed_form,
    moment_slope_approximate,
    trim,
    trim_sweep,
    sensitivities,
    SENSITIVITY_PARAMETERS,
    apply_parameters,
    nominal_parameters,
)

__all__ = [
    "SENSITIVITY_PARAMETERS",
    "TrimResult",
    "aerodynamic_forces",
    "apply_parameters",
    "dynamic_pressure",
    "moment_about_cg",
    "moment_coefficient",
    "moment_slope_approximate",
    "moment_slope_closed_form",
    "nominal_parameters",
    "sensitivities",
    "tension",
    "trim",
    "trim_sweep",
]
