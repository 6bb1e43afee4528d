"""Tabulated coefficients (CFD Table 2.5, wind tunnel Table 2.6, semi-empirical Table 2.4)
with smooth interpolation: a natural cubic spline through the table points, continued
linearly (with the end slope) outside the table's range."""

from __future__ import annotations

import csv
from importlib import resources

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .base import AbstractAero

from ..arrays import as_float
from ..errors import InputError

_TABLE_FILES = {
    "cfd": "aero_cfd_table_2_5.csv",
    "wind-tunnel": "aero_wind_tunnel_table_2_6.csv",
    "semi-empirical-table": "aero_semi_empirical_table_2_4.csv",
}


def spline_second_derivatives(x, y):
    """Second derivatives of the natural cubic spline through (x, y) (differentiable in y)."""
    n = x.shape[0]
    h = jnp.diff(x)
    rhs = 6.0 * (jnp.diff(y[1:]) / h[1:] - jnp.diff(y[:-1]) / h[:-1])
    A = jnp.diag(2.0 * (h[:-1] + h[1:])) + jnp.diag(h[1:-1], 1) + jnp.diag(h[1:-1], -1)
    inner = jnp.linalg.solve(A, rhs)
    return jnp.concatenate([jnp.zeros(1), inner, jnp.zeros(1)]) if n > 2 else jnp.zeros(n)


def spline_eval(x, y, M, xq):
    """Evaluate the natural cubic spline (x, y, M) at xq; linear beyond the ends."""
    n = x.shape[0]
    i = jnp.clip(jnp.searchsorted(x, xq) - 1, 0, n - 2)
    h = x[i + 1] - x[i]
    t = jnp.clip(xq, x[0], x[-1])
    a = (x[i + 1] - t) / h
    b = (t - x[i]) / h
    inside = a * y[i] + b * y[i + 1] + ((a**3 - a) * M[i] + (b**3 - b) * M[i + 1]) * h**2 / 6.0
    slope_lo = (y[1] - y[0]) / (x[1] - x[0]) - (x[1] - x[0]) * (2 * M[0] + M[1]) / 6.0
    slope_hi = (y[-1] - y[-2]) / (x[-1] - x[-2]) + (x[-1] - x[-2]) * (M[-2] + 2 * M[-1]) / 6.0
    below = y[0] + slope_lo * (xq - x[0])
    above = y[-1] + slope_hi * (xq - x[-1])
    return jnp.where(xq < x[0], below, jnp.where(xq > x[-1], above, inside))


class TableAero(AbstractAero):
    """Coefficients from a table of alpha (rad) and CL, CD, Cmn, by natural cubic spline."""

    alpha: jnp.ndarray = eqx.field(converter=as_float)
    CL: jnp.ndarray = eqx.field(converter=as_float)
    CD: jnp.ndarray = eqx.field(converter=as_float)
    Cmn: jnp.ndarray = eqx.field(converter=as_float)

    def __check_init__(self):
        # concrete tables are checked; traced ones (built inside jit, grad, vmap) cannot be
        if isinstance(self.alpha, jax.core.Tracer):
            return
        a = np.asarray(self.alpha)
        if a.ndim != 1 or a.shape[0] < 3 or not np.all(np.diff(a) > 0):
            raise InputError("alpha", f"an aerodynamic table needs at least 3 increasing angles (1-D), got {a}")
        for name in ("CL", "CD", "Cmn"):
            y = getattr(self, name)
            if not isinstance(y, jax.core.Tracer) and np.shape(y) != a.shape:
                raise InputError(name, f"must have one value per table angle ({a.shape[0]}), got shape {np.shape(y)}")

    def coefficients(self, alpha):
        alpha = jnp.asarray(alpha)
        out = []
        for y in (self.CL, self.CD, self.Cmn):
            M = spline_second_derivatives(self.alpha, y)
            out.append(spline_eval(self.alpha, y, M, alpha))
        return tuple(out)


def load_table(name_or_path):
    """Read a table CSV (columns alpha_deg, CL, CD, Cmn) -> dict of numpy arrays, alpha in rad."""
    if name_or_path in _TABLE_FILES:
        text = resources.files("jaxstat").joinpath("data", _TABLE_FILES[name_or_path]).read_text()
    else:
        with open(name_or_path) as f:
            text = f.read()
    rows = list(csv.DictReader(text.splitlines()))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in ("alpha_deg", "CL", "CD", "Cmn")}
    return {"alpha": np.deg2rad(cols["alpha_deg"]), "CL": cols["CL"], "CD": cols["CD"], "Cmn": cols["Cmn"]}


def table_aero(name_or_path):
    """A ``TableAero`` from a built-in table ("cfd", "wind-tunnel", "semi-empirical-table") or a CSV."""
    return TableAero(**load_table(name_or_path))
