"""Response of the linear model to initial disturbances (thesis §4.7, §4.9.3, Tables 4.7-4.8,
Figs 4.13-4.26): by modal superposition (eqs 4.41-4.45) and by the matrix exponential.

x(t) = sum_i c_i exp(lambda_i t) v_i with V c = x0 (modal superposition; the real form of
eq 4.45 is the real part of the complex one); x(t) = expm(A t) x0 (matrix exponential).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..cache import loop_emitters_jit
from ..errors import InputError, raise_if_failed
from ..operating import operating_point
from .model import (
    ANGULAR_STATES,
    LATERAL_STATES,
    MIN_SPEED,
    LONGITUDINAL_STATES,
    lateral_matrix,
    longitudinal_matrix,
    select_family,
)

# Tables 4.7 (longitudinal: us m/s, ws m/s, qs deg/s, xs m, zs m, theta_s deg) and 4.8
# (lateral: vs m/s, ps deg/s, rs deg/s, ys m, phi_s deg, psi_s deg): unit disturbances
# alone (cases 1-6) and all together (case 7). The thesis runs them at 5 m/s for 100 s.
DISTURBANCE_CASES = {
    **{f"LO{i + 1}": ("longitudinal", tuple(float(j == i) for j in range(6))) for i in range(6)},
    "LO7": ("longitudinal", (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)),
    **{f"LA{i + 1}": ("lateral", tuple(float(j == i) for j in range(6))) for i in range(6)},
    "LA7": ("lateral", (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)),
}
"""case -> (family, initial state in the table's units: m/s, m, deg/s, deg)."""

TABLE_UNITS = {
    "us": "m/s", "ws": "m/s", "qs": "deg/s", "xs": "m", "zs": "m", "theta_s": "deg",
    "vs": "m/s", "ps": "deg/s", "rs": "deg/s", "ys": "m", "phi_s": "deg", "psi_s": "deg",
}


def states_of(family):
    """The six state names of 'longitudinal' or 'lateral'."""
    return select_family(family, LONGITUDINAL_STATES, LATERAL_STATES)


def _degree_mask(family):
    return np.array([name in ANGULAR_STATES for name in states_of(family)])


def to_si(family, x_table):
    """Table units (deg, deg/s) -> SI state (rad, rad/s)."""
    x = jnp.asarray(x_table, dtype=float)
    return jnp.where(jnp.asarray(_degree_mask(family)), jnp.deg2rad(x), x)


def to_table_units(family, x_si):
    """SI state(s) (..., 6) -> table units (deg, deg/s for the angles and rates)."""
    x = jnp.asarray(x_si)
    return jnp.where(jnp.asarray(_degree_mask(family)), jnp.rad2deg(x), x)


def case_initial_state(case):
    """(family, x0 in SI units) of a Table 4.7/4.8 case ('LO1'..'LO7', 'LA1'..'LA7')."""
    if case not in DISTURBANCE_CASES:
        raise InputError("case", f"must be one of {', '.join(DISTURBANCE_CASES)} (Tables 4.7-4.8), got {case!r}")
    family, x0 = DISTURBANCE_CASES[case]
    return family, to_si(family, x0)


def modal_response(A, x0, t):
    """x(t) (len(t), n) by modal superposition: eigen-decomposition A V = V diag(lambda),
    modal amplitudes c = V^-1 x0, x(t) = Re(V (c exp(lambda t)))."""
    lam, V = jnp.linalg.eig(A)
    c = jnp.linalg.solve(V, x0.astype(V.dtype))
    t = jnp.asarray(t, dtype=float)
    return jnp.real((jnp.exp(lam[None, :] * t[:, None]) * c[None, :]) @ V.T)


def expm_response(A, x0, t):
    """x(t) (len(t), n) = expm(A t) x0 at every time t (s)."""
    t = jnp.asarray(t, dtype=float)
    return jax.vmap(lambda tk: jax.scipy.linalg.expm(A * tk) @ x0)(t)


def disturbance_response(vehicle, case, *, speed=5.0, duration=100.0, points=1001, method="modal",
                         delta_T=None, thesis_lateral_quirk=False):
    """Response to a Table 4.7/4.8 initial disturbance at wind speed ``speed`` (m/s) over
    [0, duration] s. method: 'modal' (the thesis's) or 'expm'.

    Returns (family, t (points,), x (points, 6) in table units: m, m/s, deg, deg/s).
    Raises InputError for an unknown case or method or a speed below MIN_SPEED, and
    ``jaxstat.errors.SolveError`` where the operating point fails (no trim, no net lift).
    """
    if method not in ("modal", "expm"):
        raise InputError("method", f"must be 'modal' or 'expm', got {method!r}")
    family, x0 = case_initial_state(case)
    if not float(speed) >= MIN_SPEED:
        raise InputError("speed", f"{float(speed):g} m/s is below {MIN_SPEED} m/s, the smallest speed at which the "
                         "linear cable model is defined")
    t, x, result = _response(vehicle, jnp.asarray(speed, float), x0, jnp.asarray(duration, float), points, family,
                             method, delta_T, thesis_lateral_quirk)
    raise_if_failed(result, "operating point", lambda i: f"at speed {float(speed):g} m/s")
    return family, t, x


@loop_emitters_jit
def _response(vehicle, speed, x0, duration, points, family, method, delta_T, thesis_lateral_quirk):
    op = operating_point(vehicle, speed, delta_T=delta_T, throw=False)
    lateral = lambda v, o: lateral_matrix(v, o, thesis_lateral_quirk=thesis_lateral_quirk)  # noqa: E731
    A = select_family(family, longitudinal_matrix, lateral)(vehicle, op)
    t = jnp.linspace(0.0, duration, points)
    x = (modal_response if method == "modal" else expm_response)(A, x0, t)
    return t, to_table_units(family, x), op.result
