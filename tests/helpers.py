"""Test helpers: central finite differences with the step sqrt(eps)-scaled under x64."""

import json
import pathlib

import numpy as np

DATA = pathlib.Path(__file__).parent / "data"


def central_fd(f, x, rel_step=1e-6, abs_step=1e-7):
    """Central finite difference of scalar f at scalar x."""
    x = float(x)
    h = max(abs(x) * rel_step, abs_step)
    return (float(f(x + h)) - float(f(x - h))) / (2.0 * h)


def thesis_tables():
    return json.loads((DATA / "thesis_tables.json").read_text())


def thesis_results():
    return json.loads((DATA / "thesis_reported_results.json").read_text())


def read_csv(name):
    import csv

    with open(DATA / name) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) if _isnum(r[k]) else r[k] for r in rows]) for k in rows[0]}


def _isnum(s):
    try:
        float(s)
        return True
    except ValueError:
        return False
