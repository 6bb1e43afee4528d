"""Aerostat sizing: the smallest envelope (or mass, or fabric area) that meets the requirements."""

from ._problem import (
    CONSTRAINTS,
    OBJECTIVES,
    VARIABLES,
    Requirements,
    SizingProblem,
    sizing_problem,
)

__all__ = ["CONSTRAINTS", "OBJECTIVES", "Requirements", "SizingProblem", "VARIABLES", "sizing_problem"]
