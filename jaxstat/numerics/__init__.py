"""Generic numerics that know nothing of aerostats: smooth reductions, small-matrix helpers,
the bordered block-tridiagonal solve and the Rosenbrock solver.

``smooth_max`` and the small-matrix helpers import with the package; the solvers
(``Rodas4``, ``BlockTridiagonal``, ...) load diffrax and lineax on first use, so that
``import jaxstat`` imports neither.
"""

from .smallmat import dot, inv3, mm, mv, mv_unrolled
from .smooth import smooth_max

_LAZY = {
    "AbstractStageSolve": "rosenbrock",
    "DenseStageSolve": "rosenbrock",
    "Rodas4": "rosenbrock",
    "RodasInterpolation": "rosenbrock",
    "BlockTridiagonal": "block_tridiagonal",
    "BorderedFactors": "block_tridiagonal",
    "factor_bordered": "block_tridiagonal",
    "solve_bordered": "block_tridiagonal",
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["AbstractStageSolve", "BlockTridiagonal", "BorderedFactors", "DenseStageSolve", "Rodas4",
           "RodasInterpolation", "dot", "factor_bordered", "inv3", "mm", "mv", "mv_unrolled", "smooth_max",
           "solve_bordered"]
