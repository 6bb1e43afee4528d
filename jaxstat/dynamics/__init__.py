"""Nonlinear dynamics (thesis chapter 5): the 6-DOF envelope on a lumped-mass tether,
winds and gusts, and their integration with diffrax."""

from .model import DynamicsModel, aerodynamic_loads, body_to_earth, euler_rates, make_model, state_size
from .simulate import (
    DEFAULT_SOLVER,
    OUTPUT_KEYS,
    SOLVERS,
    Trajectory,
    available_cores,
    batch_mesh,
    equilibrium_state,
    family_eigenvalues,
    initial_state,
    linearise,
    quasi_static_envelope_matrix,
    simulate,
    simulate_batch,
    smooth_max,
    stack_models,
    state_outputs,
    use_cpu_devices,
)
from .winds import (
    SCENARIOS,
    AbstractWind,
    ConstantWind,
    DrydenTurbulence,
    HorizontalWind,
    OneMinusCosineGust,
    StepWind,
    TabulatedWind,
    WindSum,
    ramp,
    read_wind_csv,
    thesis_wind,
    wind_and_rate,
)

__all__ = [
    "AbstractWind", "ConstantWind", "DEFAULT_SOLVER", "DrydenTurbulence", "DynamicsModel", "HorizontalWind",
    "OUTPUT_KEYS", "OneMinusCosineGust", "SCENARIOS", "SOLVERS", "StepWind", "TabulatedWind", "Trajectory",
    "WindSum", "aerodynamic_loads", "body_to_earth", "equilibrium_state", "euler_rates", "initial_state",
    "make_model", "ramp", "read_wind_csv", "simulate", "state_outputs", "state_size", "thesis_wind",
    "wind_and_rate", "batch_mesh", "family_eigenvalues", "linearise", "quasi_static_envelope_matrix",
    "simulate_batch", "smooth_max", "stack_models", "available_cores", "use_cpu_devices",
]
