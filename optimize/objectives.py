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
- ``StabilityMargin(min_margin=None)``: the linear model's smooth stability margin (1/s,
  ``jaxstat.linear``): minus the soft maximum of the real parts of the twelve eigenvalues of
  AG and AT at every condition with wind speed >= 0.5 m/s (``jaxstat.linear.MIN_SPEED``;
  lower operating speeds are left out, with a warning when the problem is built). Without
  ``min_margin`` the term is minus the margin (1/s; minimising it makes the vehicle more
  stable); with ``min_margin`` (1/s) it is max(min_margin - margin, 0)^2 ((1/s)^2), a
  requirement "at least this stable".
- ``GustPeakTension(...)``: the nonlinear model's (``jaxstat.dynamics``) smooth peak tension
  at the confluence point (N) under a 1-cosine gust (eq 5.28) on a steady wind, from the
  steady equilibrium state, on a coarse lumped-mass tether (5 segments) with the explicit
  Tsit5 solver over a short window (30 s), so that one evaluation and its gradient cost tens
  of milliseconds once compiled; the mean over temperatures.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from jaxstat.arrays import as_float as _asarray
from jaxstat.errors import InputError
from jaxstat.linear import MIN_SPEED, margin_of_points
from jaxstat.numerics import smooth_max
from jaxstat.operating import operating_point
from jaxstat.vehicle import Aerostat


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
    # Does the term's reverse-mode gradient recompute part of its forward pass (a simulation's
    # checkpointed solve)? Then the optimiser's step compiles with XLA's defaults, named
    # (jaxstat.cache.FUSION_EMITTERS), whose recomputation rounds like the forward pass
    # (docs/findings.md); otherwise with jaxstat.cache.LOOP_EMITTERS, faster. A term that does
    # not say (a user's) recomputes.
    recomputes: ClassVar[bool] = True

    @abc.abstractmethod
    def __call__(self, ev: Evaluation):
        ...

    @property
    def label(self):
        """The term's name in reports (``name`` unless a variant needs its own)."""
        return self.name

    def check(self, speeds, delta_Ts):
        """Called by ``design_problem`` with the operating conditions (numpy): raise
        ``InputError`` when the term cannot be evaluated there; return notes (strings) on
        what it leaves out, which ``design_problem`` issues as warnings."""
        return []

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

    @property
    def recomputes(self):
        """Whether any term's reverse-mode gradient recomputes part of its forward pass."""
        return any(t.recomputes for t in self.terms)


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
    recomputes: ClassVar[bool] = False

    def __call__(self, ev):
        return jnp.mean((ev.alpha_deg - self.target_deg) ** 2)


class TrimBand(AbstractTerm):
    """Mean over all conditions of the squared excursion (deg^2) of alpha_t outside
    [low_deg, high_deg]; zero inside the band, continuously differentiable."""

    low_deg: jnp.ndarray = eqx.field(converter=_asarray)
    high_deg: jnp.ndarray = eqx.field(converter=_asarray)
    name: ClassVar[str] = "trim_band"
    unit: ClassVar[str] = "deg2"
    recomputes: ClassVar[bool] = False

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
    recomputes: ClassVar[bool] = False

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
    recomputes: ClassVar[bool] = False

    def __call__(self, ev):
        i = jnp.argmax(ev.speeds)

        def one(alpha, dT):
            # the operating point at the Evaluation's alpha (T1, gamma1 from eqs 3.1-3.2 there);
            # a design without net lift at the top (in the no-trim continuation) has no cable
            # shape: count the whole tether length blown downwind
            op = operating_point(ev.vehicle, ev.speeds[i], delta_T=dT, alpha=alpha, elements=self.elements,
                                 throw=False)
            return jnp.where(op.has_state, op.cable.blowby, ev.vehicle.tether.length)

        return jnp.mean(jax.vmap(one)(ev.alpha[:, i], ev.delta_Ts))


class StabilityMargin(AbstractTerm):
    """The linear model's smooth stability margin (1/s, ``jaxstat.linear.stability_margin``).

    margin = -smooth_max(Re lambda, temperature) over the twelve eigenvalues of AG and AT
    (thesis chapter 4, PA-2 cable with ``elements`` elements) at every condition with a wind
    speed >= ``jaxstat.linear.MIN_SPEED`` (0.5 m/s: below it the linear cable model is 0/0).
    Lower operating speeds, e.g. 0 m/s, are left out (``design_problem`` warns). The linear
    model is built at the Evaluation's alpha: the trim where there is one (as
    ``jaxstat.linear.stability_margin``); where the moment does not balance inside the
    +-30 deg bracket, at its continuation past the bracket end (``optimize.problem``), which
    keeps the margin continuous where a trim leaves the bracket instead of rewarding the
    design by dropping the condition (the trim terms penalise such designs as well). A
    condition without net lift (gamma1 <= 0) counts as Re = ``jaxstat.linear.UNHELD_REAL_PART`` = 1/s
    (unstable). The margin is conservative: below -max Re by at most temperature * log(12 n).

    Without ``min_margin``: the term is -margin (1/s), so minimising it raises the margin.
    With ``min_margin`` (1/s): max(min_margin - margin, 0)^2 ((1/s)^2), a requirement.
    No second trim solve is needed; the eigenvalue derivative is the first-order perturbation formula of ``jaxstat.linear``,
    which is singular where two eigenvalues coincide (a complex pair splitting, e.g. the
    longitudinal mode 1 at 14.4 m/s for the test aerostat): keep the speeds off the split.
    """

    min_margin: jnp.ndarray | None = eqx.field(default=None, converter=lambda x: None if x is None else _asarray(x))
    temperature: jnp.ndarray = eqx.field(default=2e-4, converter=_asarray)
    elements: int = eqx.field(static=True, default=100)
    name: ClassVar[str] = "stability_margin"
    unit: ClassVar[str] = "1/s"
    recomputes: ClassVar[bool] = False

    @property
    def label(self):
        return "stability_margin" if self.min_margin is None else "margin_requirement"

    def check(self, speeds, delta_Ts):
        speeds = np.asarray(speeds, dtype=float)
        low = speeds[speeds < MIN_SPEED]
        if low.size == speeds.size:
            raise InputError("speeds", f"{speeds.tolist()}: the stability margin needs at least one speed >= "
                             f"{MIN_SPEED:g} m/s (the smallest at which the linear cable model is defined)")
        if low.size:
            return [f"{self.label}: the linear model is defined from {MIN_SPEED:g} m/s; operating speed(s) "
                    f"{', '.join(f'{s:g}' for s in low)} m/s left out of the stability margin"]
        return []

    def margin(self, ev):
        """The smooth margin (1/s) of the design in ``ev``: ``jaxstat.linear.margin_of_points``
        at the operating points of the Evaluation's alpha, every temperature and speed."""
        v = ev.vehicle
        dT = jnp.broadcast_to(ev.delta_Ts[:, None], ev.alpha.shape).ravel()
        sp = jnp.broadcast_to(ev.speeds[None, :], ev.alpha.shape).ravel()
        ops = jax.vmap(lambda V, a, t: operating_point(v, V, delta_T=t, alpha=a, elements=self.elements,
                                                       throw=False))(sp, ev.alpha.ravel(), dT)
        return margin_of_points(v, ops, temperature=self.temperature)

    def __call__(self, ev):
        m = self.margin(ev)
        if self.min_margin is None:
            return -m
        return jnp.maximum(self.min_margin - m, 0.0) ** 2




class GustPeakTension(AbstractTerm):
    """Smooth peak tension (N) at the confluence point under a 1-cosine gust, by the
    nonlinear model (``jaxstat.dynamics``, thesis chapter 5).

    The design starts at rest in a steady wind ``speed`` (m/s, along earth x) at its
    equilibrium (``jaxstat.dynamics.equilibrium_state``: Newton on the full right-hand side,
    differentiable by the implicit function theorem), then a 1-cosine gust (eq 5.28) of
    amplitude ``amplitude`` (m/s) and length ``gust_duration`` (s) starts at ``gust_start``
    (s) along ``axis`` ("x": with the wind, as the thesis's simulation 4; "up"; "y"). The
    thesis's simulation 4 is a 10 m/s gust of 50 s on 10 m/s after a 170 s ramp; the defaults
    keep its speeds but shorten the gust to 10 s and start from equilibrium, so a 30 s window
    (``duration``) holds the response's peak. The tether has ``nodes`` segments (5; the
    thesis uses 10) and the solver is explicit (Tsit5, rtol = atol = ``tol``): its reverse
    pass compiles in a fraction of the default Rodas4's time (P5 in docs/benchmarks/dynamics.md);
    the coarse tether is not stiff enough to make the explicit solver slow.
    Tight tolerances (1e-8) keep the adaptive step sequence from adding noise to the
    objective, which matters to the line search and to finite-difference checks.

    The run may take ``max_steps`` steps (20 000; the default run takes about 600 on the test
    aerostat), and every step is checkpointed (``simulate(checkpoints=max_steps)``): the
    reverse pass recomputes nothing (``recomputes`` False), so the optimiser's step compiles
    with XLA:CPU's loop emitters (docs/findings.md). The stored states grow with max_steps; a
    run that needs more steps fails (NaN objective) instead of recomputing.

    The peak is ``width * logsumexp(T / width)`` over the tension sampled every
    ``save_every`` s (``jaxstat.numerics.smooth_max``): above the sampled maximum
    by at most width * log(samples) (20 N * log 121 = 96 N at the defaults), smooth in the
    design. The mean over the problem's temperatures (air density at the operating height).
    A failed solve gives NaN (the solver stops on a non-finite objective).
    """

    speed: jnp.ndarray = eqx.field(default=10.0, converter=_asarray)
    amplitude: jnp.ndarray = eqx.field(default=10.0, converter=_asarray)
    gust_duration: jnp.ndarray = eqx.field(default=10.0, converter=_asarray)
    gust_start: jnp.ndarray = eqx.field(default=2.0, converter=_asarray)
    width: jnp.ndarray = eqx.field(default=20.0, converter=_asarray)
    axis: str = eqx.field(static=True, default="x")
    nodes: int = eqx.field(static=True, default=5)
    duration: float = eqx.field(static=True, default=30.0)
    save_every: float = eqx.field(static=True, default=0.25)
    solver: str = eqx.field(static=True, default="tsit5")
    tol: float = eqx.field(static=True, default=1e-8)
    max_steps: int = eqx.field(static=True, default=20_000)
    name: ClassVar[str] = "gust_peak_tension"
    unit: ClassVar[str] = "N"
    recomputes: ClassVar[bool] = False  # every step of the gust run is checkpointed

    def __check_init__(self):
        from jaxstat.dynamics import GUST_AXES  # the nonlinear model (diffrax) loads on first use

        if self.axis not in GUST_AXES:
            raise InputError("axis", f"{self.axis!r}: choose from {', '.join(GUST_AXES)}")
        if not (isinstance(self.nodes, int) and self.nodes >= 2):
            raise InputError("nodes", f"{self.nodes!r}: need an integer number of tether segments >= 2")
        if isinstance(self.max_steps, bool) or not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise InputError("max_steps", f"{self.max_steps!r}: need an integer number of steps >= 1")
        if not (self.duration > 0 and self.save_every > 0 and self.tol > 0):
            raise InputError("duration", f"duration, save_every and tol must be positive; got {self.duration!r}, "
                             f"{self.save_every!r}, {self.tol!r}")

    def check(self, speeds, delta_Ts):
        end = float(self.gust_start) + float(self.gust_duration)
        if not (float(self.speed) > 0 and float(self.gust_duration) > 0 and float(self.gust_start) >= 0):
            raise InputError(self.name, "need speed > 0 m/s, gust_duration > 0 s and gust_start >= 0 s")
        if end > self.duration:
            raise InputError(self.name, f"the gust ends at {end:g} s, after the simulated window "
                             f"({self.duration:g} s); lengthen duration")
        return []

    def trajectory(self, vehicle, rho):
        """The solved run (``jaxstat.dynamics.Trajectory``) and the equilibrium's result code."""
        from jaxstat import dynamics as dyn
        from jaxstat.dynamics import GUST_AXES

        model = dyn.make_model(vehicle, nodes=self.nodes, rho=rho)
        steady = jnp.stack([self.speed, 0.0 * self.speed, 0.0 * self.speed])
        y0, result = dyn.equilibrium_state(model, steady)
        wind = dyn.ConstantWind(velocity=steady) + dyn.OneMinusCosineGust(
            start=self.gust_start, duration=self.gust_duration, amplitude=self.amplitude,
            axis=jnp.asarray(GUST_AXES[self.axis]))
        traj = dyn.simulate(model, wind, duration=self.duration, save_every=self.save_every, y0=y0,
                            solver=self.solver, rtol=self.tol, atol=self.tol, throw=False,
                            max_steps=self.max_steps, checkpoints=self.max_steps)
        return traj, result

    def peaks(self, ev):
        """(smooth peak, sampled peak) tension (N), one per temperature."""
        def one(rho):
            traj, result = self.trajectory(ev.vehicle, rho)
            T = traj.outputs["tension_N"]
            bad = ~traj.ok | (result != optx.RESULTS.successful)
            return (jnp.where(bad, jnp.nan, smooth_max(T, self.width)), jnp.where(bad, jnp.nan, jnp.max(T)))

        if ev.rho.shape[0] == 1:  # the usual case: no batching of the adaptive solve
            s, m = one(ev.rho[0])
            return s[None], m[None]
        return jax.vmap(one)(ev.rho)

    def __call__(self, ev):
        return jnp.mean(self.peaks(ev)[0])


