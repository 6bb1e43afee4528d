"""The plain numpy/scipy models of ``benchmarks/bench_*.py``, loaded without JAX.

Those modules import jax and jaxstat at the top for their own jaxstat half; a plain script must
not pay for (or lean on) JAX, so ``load(name)`` executes ``benchmarks/bench_NAME.py`` with every
JAX-side module (jax, equinox, jaxstat, optimize, ...) replaced by a stand-in that fails loudly
when used. ``jaxstat.constants`` (plain Python numbers) is the real file. The numpy functions
are the benchmark's own: nothing here re-implements a model.

A plain script reads its inputs (numbers jaxstat derived from the vehicle, prepared by
``benchmarks/bench_cli.py`` outside the timing) from the JSON file named on its command line,
and ends with ``done(result)``, which prints the result as JSON and checks that JAX was never
imported.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import json
import pathlib
import sys
import types

import numpy as np

BENCH = pathlib.Path(__file__).resolve().parents[1]
ROOT = BENCH.parent
JAX_SIDE = ("jax", "jaxlib", "equinox", "diffrax", "optimistix", "lineax", "optax", "jaxstat", "optimize",
            "matplotlib")


class _Absent(types.ModuleType):
    """A stand-in for a JAX-side module or name: calling it raises."""

    def __getattr__(self, name):
        if name.startswith("__"):
            raise AttributeError(name)
        return _Absent(f"{self.__name__}.{name}")

    def __call__(self, *args, **kwargs):
        raise RuntimeError(f"the plain baseline used {self.__name__}, a JAX-side name")


class _StandIns(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    def find_spec(self, name, path, target=None):
        if name == "jaxstat.constants":
            return importlib.util.spec_from_file_location(name, ROOT / "jaxstat" / "constants.py")
        if name.split(".")[0] in JAX_SIDE:
            return importlib.machinery.ModuleSpec(name, self, is_package=True)
        return None

    def create_module(self, spec):
        return _Absent(spec.name)

    def exec_module(self, module):
        pass


def load(name):
    """``benchmarks/bench_NAME.py`` as a module, its JAX-side imports replaced by stand-ins."""
    before = set(sys.modules)
    finder = _StandIns()
    sys.meta_path.insert(0, finder)
    sys.path.insert(0, str(BENCH))
    try:
        module = importlib.import_module(f"bench_{name}")
    finally:
        sys.meta_path.remove(finder)
        sys.path.remove(str(BENCH))
        for key in set(sys.modules) - before:
            if key.split(".")[0] in JAX_SIDE:
                del sys.modules[key]
    return module


def inputs():
    """The JSON inputs named on the command line, lists as numpy arrays."""
    raw = json.loads(pathlib.Path(sys.argv[1]).read_text())
    return {k: np.asarray(v, dtype=float) if isinstance(v, list) else v for k, v in raw.items()}


def done(result):
    """Print the result as JSON; JAX must not have been imported."""
    assert not any(k.split(".")[0] in JAX_SIDE and k != "jaxstat.constants" and not isinstance(m, _Absent)
                   for k, m in sys.modules.items()), "a plain baseline imported JAX"
    print(json.dumps(result, default=lambda x: np.asarray(x).tolist()))
