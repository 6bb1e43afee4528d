"""Eigen-analysis of AG and AT: modes, damping and frequency, sweeps over wind speed,
mode tracking, the speed where a complex pair splits, eigenvalue gradients and a smooth
stability margin (thesis §4.6, §4.9.1-4.9.2, Tables 4.3-4.6, Figs 4.7-4.12).

Eigenvalues are differentiable through ``eigenvalues`` (a ``jax.custom_jvp`` with the
first-order perturbation formula d(lambda_i) = (w_i^H dA v_i)/(w_i^H v_i), the left
eigenvectors w_i^H being the rows of V^-1); eigenvectors are returned without derivative.
"""

from __future__ import annotations

import itertools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..arrays import is_concrete as _concrete
from ..arrays import pad_sweep, unpad_sweep
from ..cache import LOOP_EMITTERS, cached, loop_emitters_jit
from ..errors import InputError, checked, raise_if_failed
from ..numerics import smooth_max
from ..operating import OperatingPointResults, check_operating_condition, operating_point
from ..statics import apply_parameters
from .model import CABLE_ELEMENTS, FAMILIES, MIN_SPEED, lateral_matrix, longitudinal_matrix, select_family

# Thesis mode numbers of the canonical order (|Im| descending, +Im first) while all three
# pairs are oscillatory (below the longitudinal split, e.g. 1-14 m/s for the test aerostat):
# longitudinal: the fast pitch-heave pair is mode 2, the slow one mode 1, the surge
# pendulum mode 3 (Table 4.3); lateral: roll-sway 1, yaw-sway 2, sway pendulum 3 (Table 4.5).
THESIS_MODE_NUMBERS = {"longitudinal": (2, 2, 1, 1, 3, 3), "lateral": (1, 1, 2, 2, 3, 3)}

_PERMUTATIONS = np.array(list(itertools.permutations(range(6))), dtype=np.int32)


# ----------------------------------------------------------------------------------------
# Differentiable eigenvalues
# ----------------------------------------------------------------------------------------
@jax.custom_jvp
def eigenvalues(A):
    """Eigenvalues of a real square matrix (complex, LAPACK order), differentiable."""
    return jnp.linalg.eig(A)[0]


@eigenvalues.defjvp
def _eigenvalues_jvp(primals, tangents):
    (A,), (dA,) = primals, tangents
    lam, V = jnp.linalg.eig(A)
    # diag(V^-1 dA V): the left eigenvectors are the rows of V^-1, normalised so w^H v = 1
    dlam = jnp.diagonal(jnp.linalg.solve(V, dA.astype(V.dtype) @ V))
    return lam, dlam


def canonical_order(lam):
    """Indices sorting eigenvalues by |Im| descending, then +Im first, then Re descending:
    conjugate pairs sit together, oscillatory modes first, real roots last."""
    return jnp.lexsort((-lam.real, -lam.imag, -jnp.abs(lam.imag)))


def normalise_eigenvectors(V):
    """Columns scaled to unit 2-norm and rotated so that the largest-magnitude component
    is real and positive (the thesis's tables print it real, of either sign)."""
    V = V / jnp.linalg.norm(V, axis=0, keepdims=True)
    i = jnp.argmax(jnp.abs(V), axis=0)
    pivot = V[i, jnp.arange(V.shape[1])]
    return V * (jnp.abs(pivot) / pivot)[None, :]


def eigensystem(A):
    """(lambda, V) in canonical order, V normalised (``normalise_eigenvectors``); the
    eigenvalues carry derivatives, the eigenvectors do not."""
    lam = eigenvalues(A)
    _, V = jnp.linalg.eig(jax.lax.stop_gradient(A))
    lam_nd = jax.lax.stop_gradient(lam)
    # match V's columns to lam (same LAPACK call order, but be explicit about it)
    order = canonical_order(lam_nd)
    return lam[order], normalise_eigenvectors(V[:, order])


def damping_and_frequency(lam):
    """Damping parameter eta = Re(lambda) (1/s), circular frequency omega = |Im(lambda)|
    (rad/s) and damping ratio zeta = -eta/|lambda| of each eigenvalue (Figs 4.7-4.8)."""
    mag = jnp.abs(lam)
    zeta = -lam.real / jnp.where(mag > 0.0, mag, 1.0)
    return lam.real, jnp.abs(lam.imag), jnp.where(mag > 0.0, zeta, 1.0)


# ----------------------------------------------------------------------------------------
# One speed, and sweeps
# ----------------------------------------------------------------------------------------
class Modes(eqx.Module):
    """Eigen-analysis of one family at one speed: eigenvalues (6, complex, 1/s) in
    canonical order and the eigenvectors (6x6, columns, unit norm, largest entry real)."""

    eigenvalues: jnp.ndarray
    eigenvectors: jnp.ndarray




def _describe(speeds, delta_T):
    """The condition of the i-th failed speed, for ``raise_if_failed`` (read only on the host)."""
    def describe(i):
        v = np.atleast_1d(np.asarray(speeds, dtype=float))
        isa = "" if delta_T is None or not _concrete(delta_T) else f", ISA{float(delta_T):+g} K"
        return f"at speed {v[i]:g} m/s{isa}: no linear model"

    return describe


def _array(value):
    """A float array (None stays None): what the jitted cores take, so that a new value is not a
    new trace (``eqx.filter_jit`` holds Python numbers static)."""
    return None if value is None else jnp.asarray(value, dtype=float)


def _first_failure(results):
    """The first of a batch of ``OperatingPointResults`` that is not successful (or successful)."""
    R = OperatingPointResults
    bad = jnp.ravel(results != R.successful)
    first = jax.tree.map(lambda v: jnp.ravel(v)[jnp.argmax(bad)], results)
    return R.where(jnp.any(bad), first, R.successful)


def _check_linear_speeds(vehicle, speeds, delta_T, argument):
    """Concrete speeds of the linear model: at least MIN_SPEED, and the condition as
    ``check_operating_condition`` checks it (InputError naming ``argument``, ``delta_T``)."""
    if _concrete(speeds):
        v = np.atleast_1d(np.asarray(speeds, dtype=float))
        low = v[~(v >= MIN_SPEED)]
        if low.size and np.all(np.isfinite(low)):
            raise InputError(argument, f"{low[0]:g} m/s is below {MIN_SPEED} m/s, the smallest speed at which the "
                             "linear cable model is defined")
    check_operating_condition(vehicle, speeds, delta_T=delta_T, speed_name=argument)


def modes(vehicle, speed, *, delta_T=None, elements=CABLE_ELEMENTS, thesis_lateral_quirk=False, throw=True):
    """{"longitudinal": Modes, "lateral": Modes} at wind speed ``speed`` (m/s).

    Concrete input is checked (``InputError``). With ``throw`` (the default) a speed whose
    operating point failed (no trim, no net lift, below MIN_SPEED, ...) raises ``SolveError``
    on the host (inside jit, an error with the result's message): no eigenvalue is returned for
    it. With ``throw=False`` the modes of the substitute state come back unchecked (use
    ``eigenvalue_sweep``, which returns the result beside them)."""
    _check_linear_speeds(vehicle, speed, delta_T, "speed")
    out, result = _modes(vehicle, jnp.asarray(speed, dtype=float), delta_T=_array(delta_T), elements=elements,
                         thesis_lateral_quirk=thesis_lateral_quirk)
    return checked(out, result, "operating point", throw=throw, describe=_describe(speed, delta_T))


@loop_emitters_jit
def _modes(vehicle, speed, *, delta_T=None, elements=CABLE_ELEMENTS, thesis_lateral_quirk=False):
    op = operating_point(vehicle, speed, delta_T=delta_T, elements=elements, throw=False)
    AG = longitudinal_matrix(vehicle, op)
    AT = lateral_matrix(vehicle, op, thesis_lateral_quirk=thesis_lateral_quirk)
    return {name: Modes(*eigensystem(A)) for name, A in zip(FAMILIES, (AG, AT))}, op.result


class Sweep(eqx.Module):
    """Eigenvalues over a speed sweep. speeds (n,); longitudinal, lateral (n, 6) complex,
    each column one mode followed continuously from the first speed (``track_modes``);
    result: the operating points' ``OperatingPointResults`` (n,)."""

    speeds: jnp.ndarray
    longitudinal: jnp.ndarray
    lateral: jnp.ndarray
    result: OperatingPointResults


def _eigenvalues_at(vehicle, speed, delta_T, elements, thesis_lateral_quirk):
    op = operating_point(vehicle, speed, delta_T=delta_T, elements=elements, throw=False)
    AG = longitudinal_matrix(vehicle, op)
    AT = lateral_matrix(vehicle, op, thesis_lateral_quirk=thesis_lateral_quirk)
    lg, la = eigenvalues(AG), eigenvalues(AT)
    return lg[canonical_order(lg)], la[canonical_order(la)], op.result


def eigenvalue_sweep(vehicle, speeds, *, delta_T=None, elements=CABLE_ELEMENTS, thesis_lateral_quirk=False,
                     throw=True):
    """Canonically ordered eigenvalues of AG and AT at every speed, one vmapped call.

    Returns (longitudinal (n, 6), lateral (n, 6), result (n,) ``OperatingPointResults``).
    Concrete input is checked first (``InputError``: speeds below MIN_SPEED or outside
    [0, MAX_SPEED], delta_T, the lift). With ``throw`` (the default) a speed without an
    operating point (no trim, no net lift) raises ``SolveError`` on the host (and inside the
    caller's jit): no eigenvalue is returned for it. With ``throw=False`` such a row carries a
    result that is not successful (and substitute eigenvalues: mask them); a traced speed below
    MIN_SPEED is the result ``below_min_speed``. A concrete sweep runs padded to a multiple
    of 64 speeds (``jaxstat.arrays.pad_sweep``), so that sweeps of other lengths share its
    compiled program; the result has the caller's length.
    """
    _check_linear_speeds(vehicle, speeds, delta_T, "speeds")
    swept, n = pad_sweep(speeds, vehicle, delta_T)  # sweeps of other lengths share its program
    lg, la, result = unpad_sweep(_eigenvalue_sweep(vehicle, jnp.asarray(swept, dtype=float), delta_T=_array(delta_T),
                                                   elements=elements, thesis_lateral_quirk=thesis_lateral_quirk), n)
    lg, la = checked((lg, la), result, "operating point", throw=throw, describe=_describe(speeds, delta_T))
    return lg, la, result


@cached(name="eigenvalue_sweep", notice="stability", compiler_options=LOOP_EMITTERS)
def _eigenvalue_sweep(vehicle, speeds, *, delta_T=None, elements=CABLE_ELEMENTS, thesis_lateral_quirk=False):
    return jax.vmap(lambda V: _eigenvalues_at(vehicle, V, delta_T, elements, thesis_lateral_quirk))(speeds)


def track_modes(eigs):
    """Reorder each row of eigs (n, 6) so that every column varies continuously.

    Row k takes the permutation (of all 720) closest to row k-1 in the relative distance
    |a - b| / (|a| + |b| + 1e-3 max|row|), which follows a stiff mode whose frequency
    changes by a large factor between speeds (the heave mode at low wind) without
    swapping it with its conjugate; the first row keeps its order. lax.scan.
    """
    perms = jnp.asarray(_PERMUTATIONS)

    def step(prev, row):
        floor = 1e-3 * jnp.max(jnp.abs(row))
        cand = row[perms]
        cost = jnp.sum(jnp.abs(cand - prev[None, :]) / (jnp.abs(cand) + jnp.abs(prev)[None, :] + floor), axis=1)
        best = cand[jnp.argmin(cost)]
        return best, best

    _, out = jax.lax.scan(step, eigs[0], eigs[1:])
    return jnp.concatenate([eigs[:1], out], axis=0)


def sweep(vehicle, speeds, *, delta_T=None, elements=CABLE_ELEMENTS, thesis_lateral_quirk=False, throw=True):
    """``Sweep`` over ``speeds`` (m/s, increasing): eigenvalues, modes tracked by
    continuity from the first speed, the operating points' results (``throw`` as
    ``eigenvalue_sweep``)."""
    lg, la, result = eigenvalue_sweep(vehicle, speeds, delta_T=delta_T, elements=elements,
                                      thesis_lateral_quirk=thesis_lateral_quirk, throw=throw)
    speeds = jnp.asarray(speeds, dtype=float)
    return Sweep(speeds=speeds, longitudinal=track_modes(lg), lateral=track_modes(la), result=result)


def _real_root_count(lam, rtol=1e-9):
    scale = jnp.max(jnp.abs(lam))
    return jnp.sum(jnp.abs(lam.imag) <= rtol * scale)


def split_speed(vehicle, lower=1.0, upper=25.0, *, family="longitudinal", delta_T=None, points=49,
                iterations=48, elements=CABLE_ELEMENTS, throw=True):
    """The lowest wind speed (m/s) in [lower, upper] where a complex pair of ``family``
    becomes two real roots (the longitudinal mode 1 split of Fig 4.7, thesis 14.4 m/s).

    A ``points``-speed vmapped sweep brackets the first change in the number of real
    roots; bisection (``iterations`` halvings) refines it. Returns NaN without a split.
    Concrete input is checked (``InputError``: lower, upper at least MIN_SPEED, delta_T, the
    lift). With ``throw`` (the default) an operating point that fails at a grid or bisection
    speed (no trim, no net lift, ...) raises ``SolveError`` (``jaxstat.errors.checked``): its
    roots are the substitute state's, so no split speed is returned; with ``throw=False`` the
    speed comes back regardless.
    """
    _check_linear_speeds(vehicle, jnp.asarray([lower, upper], dtype=float), delta_T, "lower")
    Vs, result = _split_speed(vehicle, _array(lower), _array(upper), family=family, delta_T=_array(delta_T),
                              points=points, iterations=iterations, elements=elements)
    return checked(Vs, result, "operating point", throw=throw,
                   describe=lambda i: f"between {float(lower):g} and {float(upper):g} m/s: no split speed")


@loop_emitters_jit
def _split_speed(vehicle, lower, upper, *, family, delta_T, points, iterations, elements):
    matrix = select_family(family, longitudinal_matrix, lateral_matrix)
    R = OperatingPointResults

    def count(V):
        op = operating_point(vehicle, V, delta_T=delta_T, elements=elements, throw=False)
        return _real_root_count(eigenvalues(matrix(vehicle, op))), op.result

    grid = jnp.linspace(lower, upper, points)
    counts, results = jax.vmap(count)(grid)
    changed = counts > counts[0]
    i = jnp.argmax(changed)
    found = jnp.any(changed)
    i = jnp.maximum(i, 1)

    def bisect(_, carry):
        lo, hi, result = carry
        mid = 0.5 * (lo + hi)
        n, r = count(mid)
        up = n > counts[0]
        return jnp.where(up, lo, mid), jnp.where(up, mid, hi), R.where(result == R.successful, r, result)

    lo, hi, result = jax.lax.fori_loop(0, iterations, bisect, (grid[i - 1], grid[i], _first_failure(results)))
    return jnp.where(found, 0.5 * (lo + hi), jnp.nan), result


# ----------------------------------------------------------------------------------------
# Design parameters, gradients, stability margin
# ----------------------------------------------------------------------------------------
GEOMETRY_PARAMETERS = ("XC", "ZC", "XG", "ZG")
DERIVATIVE_PARAMETERS = ("CLq", "Cmq", "CYbeta", "Clbeta", "Cnbeta", "CYp", "Clp", "Cnp", "CYr", "Clr", "Cnr")
DESIGN_PARAMETERS = GEOMETRY_PARAMETERS + DERIVATIVE_PARAMETERS + ("dc",)
"""Parameters of ``with_design_parameters``: confluence point XC, ZC and combined CM XG,
ZG (m), the fin-derived derivatives of Table 4.2 (per rad) and the tether diameter dc (m)."""


def nominal_design_parameters(vehicle, rho=None):
    """The vehicle's values of DESIGN_PARAMETERS (dict of arrays); XG, ZG at rho
    (default the operating density)."""
    rho = vehicle.air_density() if rho is None else rho
    XG, ZG = vehicle.centre_of_mass(rho)
    d = vehicle.aero.derivatives
    out = {"XC": vehicle.XC, "ZC": vehicle.ZC, "XG": XG, "ZG": ZG}
    out.update({k: getattr(d, k) for k in DERIVATIVE_PARAMETERS})
    out["dc"] = vehicle.tether.diameter
    # strongly typed float64 leaves, so that replacing one value does not retrace
    return {k: jnp.asarray(x, dtype=float) for k, x in out.items()}


def with_design_parameters(vehicle, params, rho=None):
    """A vehicle with any subset of DESIGN_PARAMETERS set (differentiable).

    XC, ZC, XG, ZG go through ``jaxstat.statics.apply_parameters`` (XG, ZG move the
    structural CM at rho so the combined CM lands there); the derivatives and dc replace
    the vehicle's values.
    """
    rho = vehicle.air_density() if rho is None else rho
    geometry = {k: params[k] for k in GEOMETRY_PARAMETERS if k in params}
    if geometry:
        vehicle = apply_parameters(vehicle, geometry, rho)
    for k in DERIVATIVE_PARAMETERS:
        if k in params:
            vehicle = eqx.tree_at(lambda v, k=k: getattr(v.aero.derivatives, k), vehicle,
                                  jnp.asarray(params[k], float))
    if "dc" in params:
        vehicle = eqx.tree_at(lambda v: v.tether.diameter, vehicle, jnp.asarray(params["dc"], float))
    unknown = set(params) - set(DESIGN_PARAMETERS)
    if unknown:
        raise InputError("params", f"unknown design parameters {sorted(unknown)}; allowed: "
                         f"{', '.join(DESIGN_PARAMETERS)}")
    return vehicle


def eigenvalues_for(vehicle, speed, params=None, *, delta_T=None, elements=CABLE_ELEMENTS,
                    thesis_lateral_quirk=False, throw=True):
    """(longitudinal, lateral) canonically ordered eigenvalues at ``speed`` (m/s) with the
    design parameters ``params`` (dict) applied: trim -> cable -> matrices -> eig.
    Concrete input is checked (``InputError``); with ``throw`` (the default) a failed operating
    point raises ``SolveError`` (``jaxstat.errors.checked``); with ``throw=False`` its
    eigenvalues are the substitute state's (read the result with ``eigenvalue_sweep``)."""
    _check_linear_speeds(vehicle, speed, delta_T, "speed")
    lg, la, result = _eigenvalues_for(vehicle, jnp.asarray(speed, dtype=float), params or {}, delta_T=_array(delta_T),
                                      elements=elements, thesis_lateral_quirk=thesis_lateral_quirk)
    return checked((lg, la), result, "operating point", throw=throw, describe=_describe(speed, delta_T))


@loop_emitters_jit
def _eigenvalues_for(vehicle, speed, params, *, delta_T, elements, thesis_lateral_quirk):
    return _eigenvalues_at(with_design_parameters(vehicle, params), speed, delta_T, elements, thesis_lateral_quirk)


def eigenvalue_gradients(vehicle, speed, *, delta_T=None, elements=CABLE_ELEMENTS, throw=True):
    """d Re(lambda_i)/dp at ``speed`` (m/s) for every p in DESIGN_PARAMETERS, by forward
    mode through trim (implicit differentiation), the PA-2 cable, the matrices and the
    eigenvalues. Returns {"longitudinal": {p: (6,)}, "lateral": {p: (6,)}}, eigenvalues in
    canonical order (units: 1/s per unit of p). Concrete input is checked (``InputError``);
    with ``throw`` (the default) a failed operating point raises ``SolveError``: no gradient
    of a substitute state is returned."""
    _check_linear_speeds(vehicle, speed, delta_T, "speed")
    jac, result = _eigenvalue_gradients(vehicle, jnp.asarray(speed, dtype=float), delta_T=_array(delta_T),
                                        elements=elements)
    return checked(jac, result, "operating point", throw=throw, describe=_describe(speed, delta_T))


@loop_emitters_jit
def _eigenvalue_gradients(vehicle, speed, *, delta_T, elements):
    def real_parts(p):
        lg, la, result = _eigenvalues_at(with_design_parameters(vehicle, p), speed, delta_T, elements, False)
        return {"longitudinal": lg.real, "lateral": la.real}, result

    return jax.jacfwd(real_parts, has_aux=True)(nominal_design_parameters(vehicle))


UNHELD_REAL_PART = 1.0
"""The real part (1/s) the stability margin counts at an operating point that does not exist
(no trim, or no net lift to hold the tether up: no equilibrium, no linear model)."""


def real_parts(vehicle, op, *, thesis_lateral_quirk=False):
    """The real parts (1/s) of the twelve eigenvalues of AG and AT about the operating point
    ``op`` (longitudinal first, each family in canonical order)."""
    lg = eigenvalues(longitudinal_matrix(vehicle, op))
    la = eigenvalues(lateral_matrix(vehicle, op, thesis_lateral_quirk=thesis_lateral_quirk))
    return jnp.concatenate([lg.real, la.real])


def margin_of_points(vehicle, ops, *, temperature=2e-4):
    """The smooth stability margin (1/s) over a batch of operating points ``ops`` (leaves with
    a leading axis, e.g. ``jax.vmap(operating_point)``): minus the smooth maximum
    (``jaxstat.numerics.smooth_max``, width ``temperature``) of the twelve real parts at each
    point. A point below MIN_SPEED is left out (the linear model is not defined there); a
    point without an equilibrium (no trim, no net lift) counts as Re = UNHELD_REAL_PART
    (unstable). Its eigenvalues come from the operating point's substitute state (double
    where), so gradients stay finite."""
    re = jax.vmap(lambda op: real_parts(vehicle, op))(ops)
    ok = ops.result == OperatingPointResults.successful
    linear = ops.speed >= MIN_SPEED
    re = jnp.where(ok[:, None], re, jnp.where(linear[:, None], UNHELD_REAL_PART, -jnp.inf))
    return -smooth_max(re.ravel(), temperature)


def stability_margin(vehicle, speeds, *, temperature=2e-4, delta_T=None, elements=CABLE_ELEMENTS, throw=True):
    """A smooth stability margin (1/s) of the trimmed vehicle over ``speeds`` (m/s):
    ``margin_of_points`` at the operating points there (speeds below MIN_SPEED raise).
    It is conservative: below the true margin -max Re by at most temperature * log(12 n)
    (1.4e-3/s for 100 speeds at the default 2e-4/s), so positive means every mode is stable;
    the slowest modes of the test aerostat have Re ~ -1.4e-3/s at 1 m/s, so keep
    temperature * log(12 n) well below the margin you need to resolve. Differentiable in every
    vehicle leaf. Concrete input is checked (``InputError``). Where the operating points are
    concrete (an eager call) and ``throw`` (the default), a speed without an operating point
    raises ``SolveError`` (no margin is returned for it); traced (under grad, jit, vmap of the
    vehicle) such a point counts as UNHELD_REAL_PART, as in ``margin_of_points``."""
    _check_linear_speeds(vehicle, speeds, delta_T, "speeds")
    checked_speeds = _concrete(speeds)  # before the conversion, which a caller's jit traces
    speeds = jnp.atleast_1d(jnp.asarray(speeds, dtype=float))
    ops = jax.vmap(lambda V: operating_point(vehicle, V, delta_T=delta_T, elements=elements, throw=False))(speeds)
    if throw and _concrete(ops.result):
        raise_if_failed(ops.result, "operating point", _describe(speeds, delta_T))
    margin = margin_of_points(vehicle, ops, temperature=temperature)
    if throw and not checked_speeds:  # traced speeds in the caller's jit: the one check left, at the very end
        margin = eqx.error_if(margin, jnp.any(speeds < MIN_SPEED),
                              f"speed below {MIN_SPEED} m/s, the smallest at which the linear cable model is defined")
    return margin
