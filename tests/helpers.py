"""Test helpers: central finite differences (step sqrt(eps) max(1, |x|) under x64) and the thesis data."""

import json
import pathlib
from importlib import resources

import numpy as np

DATA = pathlib.Path(__file__).parent / "data"


SQRT_EPS = float(np.sqrt(np.finfo(float).eps))


def central_fd(f, x, rel_step=None):
    """Central finite difference of scalar f at scalar x, with the step
    h = rel_step * max(1, |x|); rel_step defaults to sqrt(eps) (float64: 1.49e-8).

    Pass a larger rel_step where f is itself the result of an iterative solve, whose
    tolerance makes sqrt(eps) too small a step."""
    x = float(x)
    h = (SQRT_EPS if rel_step is None else rel_step) * max(1.0, abs(x))
    return (float(f(x + h)) - float(f(x - h))) / (2.0 * h)


def thesis_tables():
    return json.loads((DATA / "thesis_tables.json").read_text())


def thesis_results():
    return json.loads((DATA / "thesis_reported_results.json").read_text())


def read_csv(name):
    """A CSV of tests/data, or one of the package's aerodynamic tables (jaxstat/data/aero_*.csv,
    the one copy of Tables 2.4-2.6), as a dict of columns."""
    import csv

    if name.startswith("aero_"):
        text = resources.files("jaxstat").joinpath("data", name).read_text()
    else:
        text = (DATA / name).read_text()
    rows = list(csv.DictReader(text.splitlines()))
    return {k: np.array([float(r[k]) if _isnum(r[k]) else r[k] for r in rows]) for k in rows[0]}


def _isnum(s):
    try:
        float(s)
        return True
    except ValueError:
        return False
