"""Winds for the nonlinear model: uniform in space, functions of time (thesis §5.7).

A wind is an ``eqx.Module`` called as ``wind(t) -> (3,)``: the earth-axes wind velocity
(m/s) with earth z DOWN (thesis Fig 5.1). A horizontal wind of speed V "at direction chi"
is V (cos chi, sin chi, 0): with the aerostat's initial yaw of pi (nose towards -x) a wind
at 0 deg blows from nose to tail. An upward gust is w_z = -Ug; the side gust is along +y.

Winds compose with ``+`` (``WindSum``). Every physical number is an array leaf, so a batch
of gust amplitudes is ``jax.vmap`` over the amplitude, and a gradient with respect to a
wind parameter is exact. The wind's time derivative (needed by the apparent-mass terms,
eq 5.13) is taken by ``jax.jvp``; ``breakpoints()`` lists the times where it jumps, so the
step-size controller can step onto them.
"""

from __future__ import annotations

import abc
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..arrays import as_float, is_concrete
from ..errors import InputError


class AbstractWind(eqx.Module):
    """A wind field uniform in space: ``wind(t)`` is the earth-axes velocity (m/s, z down)."""

    @abc.abstractmethod
    def __call__(self, t):
        """Wind velocity (3,) at time t (s)."""

    def breakpoints(self):
        """Times (s) where the wind or its time derivative is not smooth (1-D array, possibly
        empty: every wind returns one and the solve handles an empty one)."""
        return jnp.zeros((0,))

    def coverage(self):
        """(start, end) (s) of the times where the wind is defined by its data, or None where
        it is defined for all times: numpy arrays where the wind's times are concrete (the host
        check by which ``simulate`` refuses a run outside it dispatches no JAX operation), JAX
        arrays where they are traced."""
        return None

    def __add__(self, other):
        if not isinstance(other, AbstractWind):
            return NotImplemented
        return WindSum(_parts(self) + _parts(other))


def _xp(*values):
    """numpy for concrete values (a host check), jax.numpy where any is traced."""
    return np if is_concrete(*values) else jnp


def _parts(w):
    return w.parts if isinstance(w, WindSum) else (w,)


def wind_and_rate(wind, t):
    """(w, dw/dt) at time t: the wind and its time derivative (m/s, m/s^2), by forward mode."""
    t = jnp.asarray(t, dtype=float)
    return jax.jvp(wind, (t,), (jnp.ones_like(t),))


class WindSum(AbstractWind):
    """The sum of several winds (a steady profile plus gusts plus turbulence)."""

    parts: tuple

    def __call__(self, t):
        total = jnp.zeros(3)
        for p in self.parts:
            total = total + p(t)
        return total

    def breakpoints(self):
        return jnp.concatenate([jnp.reshape(p.breakpoints(), (-1,)) for p in self.parts])

    def coverage(self):
        spans = [c for c in (p.coverage() for p in self.parts) if c is not None]
        if not spans:
            return None
        start = spans[0][0]
        end = spans[0][1]
        for s, e in spans[1:]:
            xp = _xp(start, end, s, e)
            start, end = xp.maximum(start, s), xp.minimum(end, e)
        return start, end


class ConstantWind(AbstractWind):
    """A steady wind vector (3,) in earth axes (m/s)."""

    velocity: jnp.ndarray = eqx.field(converter=as_float)

    def __call__(self, t):
        return self.velocity + 0.0 * t


class HorizontalWind(AbstractWind):
    """A horizontal wind whose speed (m/s) and direction (rad) are interpolated linearly
    between knots at ``times`` (s) and held constant after the last (a profile: the thesis's
    runs end their ramps at 180 s and run 350 s). It must start by the run's start:
    ``simulate`` refuses a run before the first knot (``coverage``; ``ramp`` adds a knot at 0).

    Covers ramps, stepped ramps and changes of direction (thesis simulations 1-3): the wind
    is speed (cos direction, sin direction, 0)."""

    times: jnp.ndarray = eqx.field(converter=as_float)
    speeds: jnp.ndarray = eqx.field(converter=as_float)
    directions: jnp.ndarray = eqx.field(converter=as_float)

    def __check_init__(self):
        if self.times.ndim != 1 or self.times.shape != self.speeds.shape or self.times.shape != self.directions.shape:
            raise InputError("times", f"HorizontalWind's times, speeds and directions must be 1-D arrays of one "
                                      f"length, got shapes {self.times.shape}, {self.speeds.shape}, "
                                      f"{self.directions.shape}")

    def __call__(self, t):
        V = jnp.interp(t, self.times, self.speeds)
        chi = jnp.interp(t, self.times, self.directions)
        return jnp.stack([V * jnp.cos(chi), V * jnp.sin(chi), 0.0 * V])

    def breakpoints(self):
        return self.times

    def coverage(self):
        xp = _xp(self.times)
        times = xp.asarray(self.times)
        return times[..., 0], xp.full(times.shape[:-1], xp.inf)


class TabulatedWind(AbstractWind):
    """A measured wind: earth-axes velocities (n, 3) at ``times`` (n,), interpolated linearly
    per component (thesis §5.8 uses such a series). A run must lie inside the table:
    ``simulate`` refuses one that starts before its first time or ends after its last
    (``coverage``) rather than hold the end values."""

    times: jnp.ndarray = eqx.field(converter=as_float)
    velocities: jnp.ndarray = eqx.field(converter=as_float)

    def __check_init__(self):
        if self.times.ndim != 1 or self.velocities.shape != (self.times.shape[0], 3):
            raise InputError("velocities", f"TabulatedWind needs times (n,) and velocities (n, 3), got shapes "
                                           f"{self.times.shape} and {self.velocities.shape}")

    def __call__(self, t):
        return jnp.stack([jnp.interp(t, self.times, self.velocities[:, k]) for k in range(3)])

    def breakpoints(self):
        return self.times

    def coverage(self):
        times = _xp(self.times).asarray(self.times)
        return times[..., 0], times[..., -1]


class StepWind(AbstractWind):
    """A sudden change: ``velocity`` (3,) added from ``time`` (s) on."""

    time: jnp.ndarray = eqx.field(converter=as_float)
    velocity: jnp.ndarray = eqx.field(converter=as_float)

    def __call__(self, t):
        return jnp.where(t >= self.time, 1.0, 0.0) * self.velocity

    def breakpoints(self):
        return jnp.atleast_1d(self.time)


class OneMinusCosineGust(AbstractWind):
    """The '1-cosine' gust of eq 5.28: Ug = Um/2 (1 - cos(2 pi (t - start)/Tg)) for
    start <= t <= start + Tg, zero outside, along the earth-axes unit vector ``axis``.

    amplitude Um (m/s), duration Tg (s). An upward gust has axis (0, 0, -1) (z is down)."""

    start: jnp.ndarray = eqx.field(converter=as_float)
    duration: jnp.ndarray = eqx.field(converter=as_float)
    amplitude: jnp.ndarray = eqx.field(converter=as_float)
    axis: jnp.ndarray = eqx.field(converter=as_float)

    def __call__(self, t):
        s = (t - self.start) / self.duration
        inside = (s >= 0.0) & (s <= 1.0)
        Ug = 0.5 * self.amplitude * (1.0 - jnp.cos(2.0 * jnp.pi * jnp.where(inside, s, 0.0)))
        return jnp.where(inside, Ug, 0.0) * self.axis

    def breakpoints(self):
        return jnp.stack([self.start, self.start + self.duration])


class DrydenTurbulence(AbstractWind):
    """Stochastic turbulence as a sum of sinusoids whose amplitudes follow the Dryden
    longitudinal, lateral and vertical spectra (MIL-F-8785C form, frozen field carried past
    at the mean speed ``mean_speed``), with random phases drawn from ``key``.

    The field is smooth in time (so the adaptive solvers stay efficient) and deterministic
    given the seed. sigma (3,) are the intensities (m/s) and scale (3,) the scale lengths (m)
    along earth x, y, z; frequencies are log-spaced over [omega_min, omega_max] (rad/s)."""

    omegas: jnp.ndarray = eqx.field(converter=as_float)
    amplitudes: jnp.ndarray = eqx.field(converter=as_float)  # (3, K)
    phases: jnp.ndarray = eqx.field(converter=as_float)  # (3, K)
    start: jnp.ndarray = eqx.field(converter=as_float, default=0.0)

    @classmethod
    def from_seed(cls, key, *, sigma=(1.0, 1.0, 0.7), scale=(200.0, 200.0, 50.0), mean_speed=10.0,
                  components=64, omega_min=0.005, omega_max=2.0, start=0.0):
        """Draw the phases from ``key`` (a jax PRNG key or an int seed)."""
        if isinstance(key, int):
            key = jax.random.PRNGKey(key)
        edges = jnp.geomspace(omega_min, omega_max, components + 1)
        omegas = jnp.sqrt(edges[1:] * edges[:-1])
        dw = jnp.diff(edges)
        sigma = jnp.asarray(sigma, float)[:, None]
        L = jnp.asarray(scale, float)[:, None]
        V = jnp.asarray(mean_speed, float)
        Om = omegas[None, :] / V  # spatial frequency, rad/m
        # One-sided Dryden PSDs in temporal frequency (m^2/s^2 per rad/s).
        long = sigma[0] ** 2 * 2.0 * L[0] / jnp.pi / (1.0 + (L[0] * Om[0]) ** 2) / V
        def lat(s, l):
            return s**2 * l / jnp.pi * (1.0 + 3.0 * (l * Om[0]) ** 2) / (1.0 + (l * Om[0]) ** 2) ** 2 / V
        psd = jnp.stack([long, lat(sigma[1, 0], L[1, 0]), lat(sigma[2, 0], L[2, 0])])
        amplitudes = jnp.sqrt(2.0 * psd * dw[None, :])
        phases = jax.random.uniform(key, (3, components), minval=0.0, maxval=2.0 * jnp.pi)
        return cls(omegas=omegas, amplitudes=amplitudes, phases=phases, start=start)

    def __call__(self, t):
        tau = jnp.maximum(t - self.start, 0.0)
        # A smooth fade-in over 20 s so the field starts at zero without a jump.
        fade = jnp.where(tau < 20.0, 0.5 * (1.0 - jnp.cos(jnp.pi * jnp.minimum(tau, 20.0) / 20.0)), 1.0)
        w = jnp.sum(self.amplitudes * jnp.cos(self.omegas[None, :] * tau + self.phases), axis=1)
        return fade * w


# ----------------------------------------------------------------------------------------
# The thesis's scenarios (section 5.7)
# ----------------------------------------------------------------------------------------

SCENARIOS = ("thesis-sim1", "thesis-sim2", "thesis-sim3", "thesis-sim4", "thesis-sim5", "thesis-sim6")
GUST_START_S = 170.0
GUST_DURATION_S = 50.0
GUST_AXES = {"x": (1.0, 0.0, 0.0), "up": (0.0, 0.0, -1.0), "y": (0.0, 1.0, 0.0)}
"""Gust directions (earth axes, z down): along the wind (thesis simulation 4), upward (5),
sideways (6)."""


def ramp(t0, t1, v0, v1, direction_deg=0.0):
    """A horizontal wind ramping linearly from v0 to v1 (m/s) between t0 and t1 (s): v0
    before t0 (from 0 s: a knot at 0 s is added when t0 > 0), v1 after t1."""
    chi = math.radians(direction_deg)
    if isinstance(t0, (int, float)) and t0 > 0:
        return HorizontalWind(times=[0.0, t0, t1], speeds=[v0, v0, v1], directions=[chi, chi, chi])
    return HorizontalWind(times=[t0, t1], speeds=[v0, v1], directions=[chi, chi])


def thesis_wind(scenario, gust_amplitude=10.0):
    """The wind of one of the thesis's simulations 1-6 (§5.7.1-5.7.6).

    sim1: 0 -> 10 m/s over 0-10 s at 0 deg, then steady. sim2: as sim1, then 10 -> 20 m/s
    over 170-180 s. sim3: 0 -> 10 m/s over 0-10 s at 15 deg; over 170-180 s the wind turns
    to -15 deg while rising to 20 m/s. sim4-6: sim1 plus a Tg = 50 s 1-cosine gust
    (eq 5.28) of amplitude ``gust_amplitude`` Um (m/s) from 170 s, along x (4), upward (5)
    and along +y (6).
    """
    if scenario not in SCENARIOS:
        raise InputError("scenario", f"must be one of {', '.join(SCENARIOS)}, got {scenario!r}")
    k = SCENARIOS.index(scenario) + 1
    # Every scenario has the same pytree structure (a 4-knot horizontal profile plus one
    # gust, of zero amplitude in simulations 1-3), so one compiled solve serves all six
    # and a batch may mix them.
    d = math.radians(15.0) if k == 3 else 0.0
    final_direction = -d
    final_speed = 20.0 if k in (2, 3) else 10.0
    base = HorizontalWind(times=[0.0, 10.0, GUST_START_S, 180.0], speeds=[0.0, 10.0, 10.0, final_speed],
                          directions=[d, d, d, final_direction])
    axis = GUST_AXES[{4: "x", 5: "up", 6: "y"}.get(k, "x")]
    amplitude = gust_amplitude * (1.0 if k >= 4 else 0.0)  # host numbers stay host numbers (as_float)
    return WindSum((base, OneMinusCosineGust(start=GUST_START_S, duration=GUST_DURATION_S, amplitude=amplitude,
                                             axis=axis)))


def read_wind_csv(path):
    """A TabulatedWind from a CSV with columns t_s and either speed_ms[, direction_deg] or
    wx_ms, wy_ms[, wz_ms] (earth axes, z down)."""
    import csv

    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise InputError("path", f"cannot read {path} ({e.strerror})") from None
    if not rows or "t_s" not in rows[0]:
        raise InputError("path", f"{path}: need a header with t_s and speed_ms or wx_ms, wy_ms")
    try:
        t = np.array([float(r["t_s"]) for r in rows])
        if "speed_ms" in rows[0]:
            V = np.array([float(r["speed_ms"]) for r in rows])
            chi = np.deg2rad([float(r.get("direction_deg") or 0.0) for r in rows])
            vel = np.stack([V * np.cos(chi), V * np.sin(chi), np.zeros_like(V)], axis=1)
        else:
            vel = np.stack([[float(r.get(k) or 0.0) for k in ("wx_ms", "wy_ms", "wz_ms")] for r in rows])
    except (KeyError, ValueError):
        raise InputError("path", f"{path}: every row needs numbers in the wind columns") from None
    if t.size < 2 or np.any(np.diff(t) <= 0) or not np.all(np.isfinite(vel)):
        raise InputError("path", f"{path}: t_s must increase and the values must be finite")
    return TabulatedWind(times=t, velocities=vel)
