"""Generic numerics that know nothing of aerostats: smooth reductions, small-matrix helpers,
the bordered block-tridiagonal solve and the Rosenbrock solver.

``smooth_max``, the small-matrix helpers, the bordered solve and the stage-solve protocol import
with the package (jax and equinox only); the solvers (``Rodas4``, ``BlockTridiagonal``, ...)
load diffrax and lineax on first use, so that neither ``import jaxstat`` nor a warm run of a
cached solve (which only loads its executable) imports them.
"""

from .bordered import BorderedFactors, factor_bordered, pivoted_inverse, solve_bordered
from .smallmat import dot, inv3, mm, mv, mv_unrolled
from .smooth import smooth_max
from .stage import AbstractStageSolve

_LAZY = {
    "DenseStageSolve": "rosenbrock",
    "Rodas4": "rosenbrock",
    "RodasInterpolation": "rosenbrock",
    "BlockTridiagonal": "block_tridiagonal",
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["AbstractStageSolve", "BlockTridiagonal", "BorderedFactors", "DenseStageSolve", "Rodas4",
           "RodasInterpolation", "dot", "factor_bordered", "inv3", "mm", "mv", "mv_unrolled", "pivoted_inverse",
           "smooth_max", "solve_bordered"]
