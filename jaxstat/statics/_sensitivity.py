"""Sensitivities of the trim: exact derivatives in place of the thesis's +-10% studies, and the
+-10% studies themselves (thesis §3.3.4, Figs 3.10-3.17)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..arrays import pad_sweep, unpad_sweep
from ..atmosphere import purity_from_gross_lift
from ..cache import LOOP_EMITTERS, cached
from ..errors import checked
from ..vehicle import Aerostat, with_combined_cg
from ._equilibrium import TrimResult, check_trim_condition, trim, trim_sweep
from ._inputs import check_speed, concrete


SENSITIVITY_PARAMETERS = ("XC", "ZC", "XG", "ZG", "XB", "ZB", "CL", "CD", "Cmn", "Bg", "WS")
SENSITIVITY_UNITS = {
    "XC": "m", "ZC": "m", "XG": "m", "ZG": "m", "XB": "m", "ZB": "m",
    "CL": "1", "CD": "1", "Cmn": "1", "Bg": "N", "WS": "N",
}


def nominal_parameters(vehicle: Aerostat, rho):
    """The design parameters of SENSITIVITY_PARAMETERS at air density rho, as a dict of arrays.

    CL, CD, Cmn are the curve scale factors; Bg the gross lift (N) at rho; WS the structural
    weight (N). XG, ZG are the combined CM at rho.
    """
    XG, ZG = vehicle.centre_of_mass(rho)
    return {
        "XC": vehicle.XC, "ZC": vehicle.ZC, "XG": XG, "ZG": ZG, "XB": vehicle.mass.XB, "ZB": vehicle.mass.ZB,
        "CL": vehicle.aero.CL_scale, "CD": vehicle.aero.CD_scale, "Cmn": vehicle.aero.Cmn_scale,
        "Bg": vehicle.gross_lift(rho), "WS": vehicle.mass.structural_weight,
    }


def apply_parameters(vehicle: Aerostat, params, rho):
    """A vehicle with the given parameters (any subset of SENSITIVITY_PARAMETERS) set.

    Order matters and is fixed: weights and gas first, then the centre of buoyancy, then
    the combined CM (XG, ZG move the structural CM at rho, holding the combined CM).
    """
    nominal = nominal_parameters(vehicle, rho)
    p = {**nominal, **params}
    v = eqx.tree_at(lambda a: a.mass.structural_weight, vehicle, jnp.asarray(p["WS"], float))
    purity = purity_from_gross_lift(p["Bg"], v.envelope.gas_volume, rho)
    v = eqx.tree_at(lambda a: a.purity, v, jnp.asarray(purity, float))
    v = eqx.tree_at(lambda a: (a.mass.XB, a.mass.ZB, a.XC, a.ZC), v,
                    tuple(jnp.asarray(p[k], float) for k in ("XB", "ZB", "XC", "ZC")))
    v = eqx.tree_at(lambda a: (a.aero.CL_scale, a.aero.CD_scale, a.aero.Cmn_scale), v,
                    tuple(jnp.asarray(p[k], float) for k in ("CL", "CD", "Cmn")))
    return with_combined_cg(v, p["XG"], p["ZG"], rho)


class Sensitivities(eqx.Module):
    """The exact sensitivities of the trim over speeds and the trim they are taken at.

    dalpha: {p: d(alpha_t)/dp (n,)} (rad per unit of p); dslope: {p: d(dCmg/dalpha)/dp (n,)};
    trim: the ``TrimResult`` at each speed (n,): where ``trim.result`` is not
    ``TrimResults.successful`` there is no trim and the derivatives of that speed mean nothing.
    Unpacks as ``dalpha, dslope = sensitivities(...)`` (the trim is then checked: see
    ``sensitivities``)."""

    dalpha: dict
    dslope: dict
    trim: TrimResult

    def __iter__(self):
        return iter((self.dalpha, self.dslope))


def sensitivities(vehicle: Aerostat, speeds, *, delta_T=None, throw=True) -> Sensitivities:
    """d(alpha_t)/dp (rad per unit of p) and d(dCmg/dalpha)/dp for every parameter p of
    SENSITIVITY_PARAMETERS, at each speed (m/s), by reverse mode through the implicit trim.

    Returns ``Sensitivities`` (dalpha, dslope and the trim at each speed). Concrete input is
    checked as ``trim`` checks it (``InputError``: speeds, delta_T, the lift there). With
    ``throw`` (the default), a speed without trim raises ``SolveError`` on the host (with the
    speed and ISA offset) and inside jit; with ``throw=False`` read ``.trim.result``.
    A concrete sweep runs padded to a multiple of 64 speeds
    (``jaxstat.arrays.pad_sweep``), so that sweeps of other lengths share its compiled program;
    the result has the caller's length.
    """
    check_speed(speeds, "speeds")
    check_trim_condition(vehicle, 0.0, delta_T=delta_T)  # the atmosphere and the lift (InputError)
    # a host delta_T as an array: an input of the cached program, not a key of it
    dT = delta_T if delta_T is None or not concrete(delta_T) else np.asarray(delta_T, dtype=float)
    swept, n = pad_sweep(speeds, vehicle, delta_T)  # sweeps of other lengths share its program
    out = unpad_sweep(_sensitivities(vehicle, swept, delta_T=dT), n)

    def describe(i):
        v = np.atleast_1d(np.asarray(speeds, dtype=float))
        dT = float(vehicle.operating.delta_T if delta_T is None else delta_T)
        return f"at {v[i]:g} m/s, ISA{dT:+g} K: no sensitivities"

    return checked(out, out.trim.result, "trim", throw=throw, describe=describe)


@cached(name="sensitivities", notice="sensitivities", compiler_options=LOOP_EMITTERS)
def _sensitivities(vehicle: Aerostat, speeds, *, delta_T=None):
    speeds = jnp.asarray(speeds, dtype=float)
    rho = vehicle.air_density(delta_T=delta_T)
    p0 = nominal_parameters(vehicle, rho)

    def outputs(p, speed):
        v = apply_parameters(vehicle, p, rho)
        t = trim(v, speed, rho=rho, throw=False)
        return t.alpha, t.dCmg_dalpha

    def one(speed):
        da, ds = jax.jacrev(lambda p: outputs(p, speed))(p0)  # one trim solve for both derivatives
        t = trim(vehicle, speed, rho=rho, throw=False)
        return da, ds, t

    da, ds, t = jax.vmap(one)(speeds)
    return Sensitivities(dalpha=da, dslope=ds, trim=t)


def perturbed_trims(vehicle: Aerostat, speeds, *, factor=0.1, delta_T=None, parameters=SENSITIVITY_PARAMETERS):
    """The thesis's +-10% study (§3.3.4, Figs 3.10-3.17): for each parameter of
    ``parameters`` (default SENSITIVITY_PARAMETERS), the trim angle (rad) over ``speeds`` (m/s)
    with that parameter alone scaled by (1 - factor) and by (1 + factor), at ISA + ``delta_T``
    (K, default the vehicle's operating offset).

    Returns {name: (alpha at (1 - factor) p, alpha at (1 + factor) p)}, numpy arrays over
    ``speeds``. The parameters are moved as ``apply_parameters`` moves them (the combined CM
    held for XG, ZG) at the air density of ISA + ``delta_T``. Cases that do not trim carry
    the solver's last iterate (``trim_sweep``'s result says which).
    """
    speeds = jnp.asarray(speeds, dtype=float)
    dT = vehicle.operating.delta_T if delta_T is None else delta_T
    dTs = jnp.reshape(jnp.asarray(dT, dtype=float), (1,))
    rho = vehicle.air_density(delta_T=delta_T)
    p0 = {k: float(v) for k, v in nominal_parameters(vehicle, rho).items()}
    out = {}
    for name in parameters:
        alphas = []
        for sign in (-1, +1):
            value = p0[name] + sign * factor * p0[name]
            perturbed = apply_parameters(vehicle, {name: value}, rho)
            alphas.append(np.asarray(trim_sweep(perturbed, speeds, dTs).alpha[0]))
        out[name] = tuple(alphas)
    return out
