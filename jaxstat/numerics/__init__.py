"""Generic numerics that know nothing of aerostats: smooth reductions, small-matrix helpers,
the block-tridiagonal solve and the Rosenbrock solver."""

from .smooth import smooth_max

__all__ = ["smooth_max"]
