"""Wind-speed and air-density profiles with altitude, for the tether models.

A profile is a callable Module of the altitude above mean sea level (m). The cable scans
call it once per element, with the element's altitude.

Wind profiles that grow from the ground (power law, log law, a table) are written in the
height above the anchor, h = altitude - anchor_altitude. The power and log laws are
normalised at the confluence point: ``speed`` is the wind there (the speed the aerostat's
boundary condition uses) and ``reference_height`` is the confluence point's height above
the anchor. Both of those depend on the tether's solution, so such a profile is
*anchored* by the cable solver (``anchored(anchor_altitude, top_height)``), which solves
for the consistent height (see ``polygonal.cable``). Profiles that do not depend on the
anchor return themselves.
"""

from __future__ import annotations

import abc
import csv
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..atmosphere import air_density
from ..errors import InputError

from ..arrays import as_float


class AbstractProfile(eqx.Module):
    """value(altitude_msl_m)."""

    @abc.abstractmethod
    def __call__(self, altitude_m):
        ...

    # Profiles tied to the ground override both (True, and a copy with new fields).
    @property
    def needs_anchor(self) -> bool:
        return False

    def anchored(self, anchor_altitude, top_height):
        """The profile with the anchor at ``anchor_altitude`` (m MSL) and the confluence point
        ``top_height`` (m) above it."""
        return self

    def covers(self, altitude_m):
        """True where the profile is defined at ``altitude_m`` (m MSL) without extrapolation
        (elementwise, traceable). The tether solves refuse a tether that reaches beyond it."""
        return jnp.ones(jnp.shape(altitude_m), bool)


class ConstantProfile(AbstractProfile):
    """The same value at every altitude (uniform wind, constant density)."""

    value: jnp.ndarray = eqx.field(converter=as_float)

    def __call__(self, altitude_m):
        return self.value + 0.0 * altitude_m


class ISADensityProfile(AbstractProfile):
    """ISA + delta_T air density (kg/m^3) at each altitude (eqs 1.4, 1.5, 1.7)."""

    delta_T: jnp.ndarray = eqx.field(converter=as_float)

    def __call__(self, altitude_m):
        return air_density(altitude_m, self.delta_T)


def _positive_height(altitude_m, anchor_altitude):
    """Height above the anchor and a mask h > 0, safe for powers and logs (double where)."""
    h = altitude_m - anchor_altitude
    positive = h > 0.0
    return jnp.where(positive, h, 1.0), positive


class PowerLawProfile(AbstractProfile):
    """V(h) = speed (h / reference_height)^exponent, h the height above the anchor; 0 at and
    below the anchor. ``speed`` (m/s) is the wind at ``reference_height`` (m)."""

    speed: jnp.ndarray = eqx.field(converter=as_float)
    exponent: jnp.ndarray = eqx.field(converter=as_float)
    reference_height: jnp.ndarray = eqx.field(converter=as_float, default=1.0)
    anchor_altitude: jnp.ndarray = eqx.field(converter=as_float, default=0.0)

    def __call__(self, altitude_m):
        h, positive = _positive_height(altitude_m, self.anchor_altitude)
        return jnp.where(positive, self.speed * (h / self.reference_height) ** self.exponent, 0.0)

    @property
    def needs_anchor(self):
        return True

    def anchored(self, anchor_altitude, top_height):
        return PowerLawProfile(self.speed, self.exponent, top_height, anchor_altitude)


class LogLawProfile(AbstractProfile):
    """V(h) = speed ln(h/z0) / ln(reference_height/z0) above the roughness length z0 (m),
    0 below it; h the height above the anchor."""

    speed: jnp.ndarray = eqx.field(converter=as_float)
    roughness_length: jnp.ndarray = eqx.field(converter=as_float)
    reference_height: jnp.ndarray = eqx.field(converter=as_float, default=10.0)
    anchor_altitude: jnp.ndarray = eqx.field(converter=as_float, default=0.0)

    def __call__(self, altitude_m):
        z0 = self.roughness_length
        h = altitude_m - self.anchor_altitude
        above = h > z0
        h_safe = jnp.where(above, h, 2.0 * z0)
        return jnp.where(above, self.speed * jnp.log(h_safe / z0) / jnp.log(self.reference_height / z0), 0.0)

    @property
    def needs_anchor(self):
        return True

    def anchored(self, anchor_altitude, top_height):
        return LogLawProfile(self.speed, self.roughness_length, top_height, anchor_altitude)


def _pchip_slopes(x, y):
    """Fritsch-Carlson slopes of the monotone cubic (PCHIP) through (x, y) (numpy)."""
    h = np.diff(x)
    delta = np.diff(y) / h
    n = x.size
    d = np.zeros(n)
    if n == 2:
        d[:] = delta[0]
        return d
    for k in range(1, n - 1):
        if delta[k - 1] * delta[k] > 0.0:
            w1 = 2.0 * h[k] + h[k - 1]
            w2 = h[k] + 2.0 * h[k - 1]
            d[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k])
    for k, (h0, h1, d0, d1) in ((0, (h[0], h[1], delta[0], delta[1])), (n - 1, (h[-1], h[-2], delta[-1], delta[-2]))):
        s = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
        if np.sign(s) != np.sign(d0):
            s = 0.0
        elif np.sign(d0) != np.sign(d1) and abs(s) > abs(3.0 * d0):
            s = 3.0 * d0
        d[k] = s
    return d


COVER_TOLERANCE_M = 1e-6
"""How far (m) beyond its first and last heights a wind table still counts as covering a node
(the self-consistent anchor is found to about 1e-9 m)."""


class TabulatedProfile(AbstractProfile):
    """Wind speed (m/s) tabulated against the height above the anchor (m), interpolated by a
    monotone piecewise cubic (PCHIP: continuous slope, no overshoot). The speeds are used as
    given (not rescaled to the aerostat's speed). Called outside the table it holds the end
    values, but a table is not extrapolated over a tether: ``covers`` is False there (within
    ``COVER_TOLERANCE_M``) and the tether solves report it (``CableResults.outside_profile``;
    InputError on the host, naming the table's and the tether's height ranges)."""

    heights: jnp.ndarray = eqx.field(converter=as_float)
    speeds: jnp.ndarray = eqx.field(converter=as_float)
    slopes: jnp.ndarray = eqx.field(converter=as_float)
    anchor_altitude: jnp.ndarray = eqx.field(converter=as_float, default=0.0)

    @classmethod
    def from_points(cls, heights, speeds, anchor_altitude=0.0):
        heights = np.asarray(heights, dtype=float)
        speeds = np.asarray(speeds, dtype=float)
        if heights.ndim != 1 or heights.shape != speeds.shape or heights.size < 2:
            raise InputError("heights", "a wind table needs at least two (height, speed) points, heights and speeds "
                             f"of one length, got {heights.size} heights and {speeds.size} speeds")
        bad = np.nonzero(np.diff(heights) <= 0.0)[0]
        if bad.size:
            i = int(bad[0])
            raise InputError(
                "heights", f"the heights of a wind table must increase strictly: point {i + 2} ({heights[i + 1]:g} m) "
                f"follows {heights[i]:g} m"
            )
        if not (np.all(np.isfinite(heights)) and np.all(np.isfinite(speeds))):
            raise InputError("heights", "the heights and speeds of a wind table must be finite numbers")
        if np.any(speeds < 0.0):
            raise InputError("wind_speeds", f"the speeds of a wind table must be >= 0 m/s, got {float(speeds.min()):g}")
        return cls(heights, speeds, _pchip_slopes(heights, speeds), anchor_altitude)

    def __call__(self, altitude_m):
        x, y, d = self.heights, self.speeds, self.slopes
        h = jnp.clip(altitude_m - self.anchor_altitude, x[0], x[-1])
        k = jnp.clip(jnp.searchsorted(x, h, side="right") - 1, 0, x.size - 2)
        x0, x1 = x[k], x[k + 1]
        dx = x1 - x0
        t = (h - x0) / dx
        h00 = (1 + 2 * t) * (1 - t) ** 2
        h10 = t * (1 - t) ** 2
        h01 = t**2 * (3 - 2 * t)
        h11 = t**2 * (t - 1)
        return h00 * y[k] + h10 * dx * d[k] + h01 * y[k + 1] + h11 * dx * d[k + 1]

    def covers(self, altitude_m):
        h = altitude_m - self.anchor_altitude
        return (h >= self.heights[0] - COVER_TOLERANCE_M) & (h <= self.heights[-1] + COVER_TOLERANCE_M)

    @property
    def needs_anchor(self):
        return True

    def anchored(self, anchor_altitude, top_height):
        return TabulatedProfile(self.heights, self.speeds, self.slopes, anchor_altitude)


def _number(cell):
    try:
        value = float(cell)
    except ValueError:
        return None
    return value


def read_wind_table(path, anchor_altitude=0.0) -> TabulatedProfile:
    """A CSV of (height above the anchor in m, wind speed in m/s); an optional header row.

    Only a first row none of whose cells is a number is a header; any other row that is not
    two finite numbers (a first row with one number and one word included) is an InputError
    naming its row (the file's line number)."""
    try:
        with open(path, newline="") as f:
            reader = csv.reader(f)
            rows = [(reader.line_num, r) for r in reader if r and any(c.strip() for c in r)]
    except OSError as e:
        raise InputError("path", f"{path}: cannot read the file ({e.strerror})") from None
    except (csv.Error, UnicodeDecodeError) as e:
        raise InputError("path", f"{path}: not a CSV text file ({e})") from None
    heights, speeds = [], []
    for i, (line, row) in enumerate(rows):
        cells = [c.strip() for c in row]
        values = [_number(c) for c in cells]
        if i == 0 and all(v is None for v in values):
            continue  # a header: no cell is a number
        if len(cells) < 2 or values[0] is None or values[1] is None or any(c for c in cells[2:]):
            raise InputError("path", f"{path}: row {line} {row!r}: expected two numbers, height (m), speed (m/s)")
        h, s = values[0], values[1]
        if not (math.isfinite(h) and math.isfinite(s)):
            raise InputError("path", f"{path}: row {line}: values must be finite")
        heights.append(h)
        speeds.append(s)
    try:
        return TabulatedProfile.from_points(heights, speeds, anchor_altitude)
    except InputError as e:
        raise InputError("path", f"{path}: {e.message}") from None


def wind_profile(spec: str, speed) -> AbstractProfile:
    """The wind profile of ``spec``: ``uniform``, ``power:EXPONENT``, ``log:Z0`` (roughness
    length, m) or a CSV path (``read_wind_table``), with ``speed`` (m/s) at the confluence
    point for the first three. Errors name the argument ``wind`` (the profile it builds)."""
    spec = spec.strip()
    if spec == "uniform":
        return ConstantProfile(speed)
    for prefix, name in (("power:", "exponent"), ("log:", "roughness length")):
        if spec.startswith(prefix):
            try:
                value = float(spec[len(prefix):])
            except ValueError:
                raise InputError("wind", f"{spec!r}: the {name} must be a number") from None
            if prefix == "power:" and not (0.0 < value < 1.0):
                raise InputError("wind", f"{spec}: the power-law exponent must be in (0, 1)")
            if prefix == "log:" and not (value > 0.0 and math.isfinite(value)):
                raise InputError("wind", f"{spec}: the roughness length z0 must be > 0 m")
            return PowerLawProfile(speed, value) if prefix == "power:" else LogLawProfile(speed, value)
    if spec.lower().endswith(".csv"):
        try:
            return read_wind_table(spec)
        except InputError as e:
            raise InputError("wind", e.message) from None
    raise InputError("wind", f"{spec!r}: must be uniform, power:EXPONENT, log:Z0 or a FILE.csv of height (m), "
                     "speed (m/s)")
