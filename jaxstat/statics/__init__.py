"""Equilibrium of the aerostat: tether tension at the confluence point, trim, static stability,
and the sensitivities of the trim."""

from ._inputs import MAX_SPEED, check_speed, net_static_lift, valid_speed
from ._tension import aerodynamic_forces, dynamic_pressure, tension
from ._equilibrium import (
    TRIM_BRACKET,
    TrimResult,
    TrimResults,
    check_moment_inputs,
    moment_about_cg,
    moment_coefficient,
    moment_slope_approximate,
    moment_slope_closed_form,
    trim,
    trim_alpha,
    trim_condition,
    trim_residual_scale,
    trim_sweep,
)
from ._sensitivity import (
    SENSITIVITY_PARAMETERS,
    SENSITIVITY_UNITS,
    Sensitivities,
    apply_parameters,
    nominal_parameters,
    perturbed_trims,
    sensitivities,
)

__all__ = [
    "MAX_SPEED",
    "Sensitivities",
    "check_speed",
    "net_static_lift",
    "trim_condition",
    "valid_speed",
    "SENSITIVITY_PARAMETERS",
    "SENSITIVITY_UNITS",
    "TRIM_BRACKET",
    "TrimResult",
    "TrimResults",
    "aerodynamic_forces",
    "apply_parameters",
    "dynamic_pressure",
    "check_moment_inputs",
    "moment_about_cg",
    "moment_coefficient",
    "moment_slope_approximate",
    "moment_slope_closed_form",
    "nominal_parameters",
    "perturbed_trims",
    "sensitivities",
    "tension",
    "trim",
    "trim_alpha",
    "trim_residual_scale",
    "trim_sweep",
]
