"""Objective terms assembled from jaxstat outputs, composable with weights.

Every term is a small ``eqx.Module`` whose numbers (targets, thresholds) are array leaves,
so a new target or weight does not recompile the optimisation step. A term maps an
``Evaluation`` (the trims of one design over the operating conditions) to a scalar.

    objective = TrimTracking(3.0) * 1.0 + BlowBy() * 0.01      # an Objective

Terms:
- ``TrimTracking(target_deg)``: mean over the conditions of (alpha_t in deg - target)^2 (deg^2).
- ``TrimBand(low_deg, high_deg)``: mean squared excursion of alpha_t outside the band (deg^2).
- ``StabilitySlope(max_slope=None)``: static stability, dCmg/dalpha (1/rad, eq 3.17) at the
  conditions with wind: the mean slope (lower is stiffer) or, with ``max_slope``, the mean
  squared amount by which the slope exceeds it ((1/rad)^2).
- ``BlowBy(elements=100)``: downwind distance of the confluence point from the anchor (m) at
  the top speed, by PA-2 (``jaxstat.tether.pa2``) from trim's T1, gamma1, with the ISA density
  of each element's altitude; the mean over temperatures.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp

from jaxstat.tether import ConstantProfile, ISADensityProfile, pa2
from jaxstat.vehicle import Aerostat


def _asarray(x):
    return jnp.asarray(x, dtype=float)


class Evaluation(eqx.Module):
    """The trims of one design over the operating conditions (temperatures x speeds).

    alpha (rad): the trim angle where ``trimmed``; elsewhere a continuation beyond the
    search bracket (see ``optimize.problem``), so a design without trim is penalised with
    a gradient pointing back. dCmg_dalpha (1/rad, -inf at zero wind), T1 (N), gamma1 (rad)
    at trim; result: trim's result code. Leaves of shape (len(delta_Ts), len(speeds));
    speeds (m/s), delta_Ts (K), rho (kg/m^3, per temperature).
    """

    vehicle: Aerostat
    speeds: jnp.ndarray
    delta_Ts: jnp.ndarray
    rho: jnp.ndarray
    alpha: jnp.ndarray
    trimmed: jnp.ndarray
    dCmg_dalpha: jnp.ndarray
    T1: jnp.ndarray
    gamma1: jnp.ndarray
    result: jnp.ndarray

    @property
    def alpha_deg(self):
        return jnp.rad2deg(self.alpha)


class AbstractTerm(eqx.Module):
    """One objective term: a scalar function of an ``Evaluation``."""

    name: ClassVar[str]
    unit: ClassVar[str]

    @abc.abstractmethod
    def __call__(self, ev: Evaluation):
        ...

    @property
    def label(self):
        """The term's name in reports (``name`` unless a variant needs its own)."""
        return self.name

    def __mul__(self, weight):
        return Objective((self,), jnp.asarray([weight], dtype=float))

    __rmul__ = __mul__

    def __add__(self, other):
        return Objective((self,), jnp.ones(1)) + other


class Objective(eqx.Module):
    """A weighted sum of terms. ``weights`` is an array leaf (a new weight: no retrace)."""

    terms: tuple
    weights: jnp.ndarray = eqx.field(converter=_asarray)

    def __check_init__(self):
        if len(self.terms) == 0:
            raise ValueError("an objective needs at least one term")
        if jnp.shape(self.weights) != (len(self.terms),):
            raise ValueError(f"weights: need one weight per term ({len(self.terms)}), "
                             f"got shape {jnp.shape(self.weights)}")

    def values(self, ev: Evaluation):
        """Each term's (unweighted) value, stacked."""
        return jnp.stack([jnp.asarray(t(ev), dtype=float) for t in self.terms])

    def __call__(self, ev: Evaluation):
        return jnp.sum(self.weights * self.values(ev))

    def __add__(self, other):
        if isinstance(other, AbstractTerm):
            other = Objective((other,), jnp.ones(1))
        if not isinstance(other, Objective):
            return NotImplemented
        return Objective(self.terms + other.terms, jnp.concatenate([self.weights, other.weights]))

    def __mul__(self, factor):
        return Objective(self.terms, self.weights * factor)

    __rmul__ = __mul__

    def with_weights(self, weights):
        return Objective(self.terms, weights)

    @property
    def names(self):
        return tuple(t.label for t in self.terms)


def as_objective(obj) -> Objective:
    if isinstance(obj, Objective):
        return obj
    if isinstance(obj, AbstractTerm):
        return Objective((obj,), jnp.ones(1))
    raise TypeError(f"objective: expected an Objective or a term, got {type(obj).__name__}")


class TrimTracking(AbstractTerm):
    """Mean over all conditions of (alpha_t [deg] - target_deg)^2, in deg^2."""

    target_deg: jnp.ndarray = eqx.field(converter=_asarray)
    name: ClassVar[str] = "trim_tracking"
    unit: ClassVar[str] = "deg2"

    def __call__(self, ev):
        return jnp.mean((ev.alpha_deg - self.target_deg) ** 2)


class TrimBand(AbstractTerm):
    """Mean over all conditions of the squared excursion (deg^2) of alpha_t outside
    [low_deg, high_deg]; zero inside the band, continuously differentiable."""

    low_deg: jnp.ndarray = eqx.field(converter=_asarray)
    high_deg: jnp.ndarray = eqx.field(converter=_asarray)
    name: ClassVar[str] = "trim_band"
    unit: ClassVar[str] = "deg2"

    def __call__(self, ev):
        a = ev.alpha_deg
        below = jnp.maximum(self.low_deg - a, 0.0)
        above = jnp.maximum(a - self.high_deg, 0.0)
        return jnp.mean(below**2 + above**2)


class StabilitySlope(AbstractTerm):
    """Static stability from dCmg/dalpha (1/rad, eq 3.17; negative is stable).

    Without ``max_slope``: the mean slope over the conditions with wind (minimising it
    stiffens the vehicle). With ``max_slope`` (1/rad): the mean of max(slope - max_slope, 0)^2,
    a requirement "at least this stable". Zero-wind conditions (slope -inf) and conditions
    without trim are left out of the mean.
    """

    max_slope: jnp.ndarray | None = eqx.field(default=None, converter=lambda x: None if x is None else _asarray(x))
    name: ClassVar[str] = "stability_slope"
    unit: ClassVar[str] = "1/rad"

    @property
    def label(self):
        return "stability_slope" if self.max_slope is None else "stability_requirement"

    def __call__(self, ev):
        use = (ev.speeds[None, :] > 0.0) & ev.trimmed
        # double where: the -inf slope at zero wind must not reach the gradient
        slope = jnp.where(use, ev.dCmg_dalpha, 0.0)
        if self.max_slope is not None:
            slope = jnp.maximum(slope - self.max_slope, 0.0) ** 2
        count = jnp.maximum(jnp.sum(use), 1)
        return jnp.sum(jnp.where(use, slope, 0.0)) / count


class BlowBy(AbstractTerm):
    """Blow-by (m) at the top speed: the confluence point's downwind distance from the
    anchor by PA-2 with ``elements`` elements, uniform wind, ISA+delta_T density by element
    altitude from the vehicle's operating height; mean over the temperatures. A design with
    no net lift at the top speed counts the whole tether length."""

    elements: int = eqx.field(static=True, default=100)
    name: ClassVar[str] = "blowby"
    unit: ClassVar[str] = "m"

    def __call__(self, ev):
        i = jnp.argmax(ev.speeds)
        top = ev.speeds[i]
        t = ev.vehicle.tether

        def one(T1, gamma1, dT):
            # a design without net lift at the top (in the no-trim continuation) has no cable
            # shape: count the whole tether length blown downwind; double where keeps the
            # cable solve (which checks its input) on valid numbers
            valid = (T1 > 0.0) & (gamma1 > 0.0) & (gamma1 <= 0.5 * jnp.pi)
            cable = pa2(jnp.where(valid, T1, 1.0), jnp.where(valid, gamma1, 0.25 * jnp.pi), length=t.length,
                        unit_weight=t.unit_weight, diameter=t.diameter, drag_coefficient=t.drag_coefficient,
                        wind=ConstantProfile(top), density=ISADensityProfile(dT),
                        top_altitude=ev.vehicle.operating.height_m, elements=self.elements)
            return jnp.where(valid, cable.blowby, t.length)

        b = jax.vmap(one)(ev.T1[:, i], ev.gamma1[:, i], ev.delta_Ts)
        return jnp.mean(b)


TERMS = {cls.name: cls for cls in (TrimTracking, TrimBand, StabilitySlope, BlowBy)}
