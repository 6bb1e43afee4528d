"""Hot executables without host callbacks (issue 14): an executable that holds a host callback
(``equinox.error_if``, ``jax.debug.callback``, ``jax.pure_callback``) is never written to JAX's
persistent compilation cache and cannot be ``jax.export``-ed.

Every solve on the CLI's and the library's eager paths is lowered here -- with ``throw=False``
and as the jitted core an eager ``throw=True`` call runs -- and its StableHLO must hold no
callback (optimistix's and lineax's included). Failures stay loud: an eager ``throw=True`` call
raises ``SolveError`` on the host with the result's message (``jaxstat.errors.checked``).
"""

import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxstat
from jaxstat import linear, operating, statics, tether
from jaxstat.errors import InputError, SolveError
from jaxstat.linear import eigen, response
from jaxstat.statics import _equilibrium, _sensitivity
from jaxstat.tether import CableResults, ConstantProfile, ISADensityProfile, PowerLawProfile

# StableHLO spells a custom call ``stablehlo.custom_call @target(...)`` (older text:
# ``custom_call_target = "target"``); the host callbacks' targets contain "callback"
_CALLBACK = re.compile(r'custom_call(?: |_target\s*=\s*")@?([A-Za-z0-9_.]*callback[A-Za-z0-9_.]*)')


def host_callbacks(f, *args):
    """The host-callback custom calls in the lowered text of ``jax.jit(f)(*args)``."""
    return sorted(set(_CALLBACK.findall(jax.jit(f).lower(*args).as_text())))


@pytest.fixture(scope="module")
def v():
    return jaxstat.load_vehicle("test-aerostat")


@pytest.fixture(scope="module")
def no_trim():
    return jaxstat.load_vehicle("test-aerostat", scale={"XG": 1.5})


def _line(v):
    t = v.tether
    return dict(unit_weight=t.unit_weight, diameter=t.diameter, drag_coefficient=t.drag_coefficient)


def _tether_kw(v, wind=None, density=None):
    return dict(**_line(v), wind=ConstantProfile(20.0) if wind is None else wind,
                density=ISADensityProfile(15.0) if density is None else density)


SPEEDS = jnp.array([5.0, 20.0])


def _entry_points(v):
    """name -> (function, arguments): the solves of trim, trim_sweep, sensitivity, perturbed
    trims, moments, tension, cable (pa1, pa2, neumark, the anchored root, hold height),
    operating point, eigen sweeps, modes, stability margin, eigenvalue gradients, split
    speed and response."""
    T1, g1 = statics.tension(v, 0.05, 20.0, v.air_density())
    kw = dict(length=v.tether.length, top_altitude=1000.0, **_tether_kw(v))
    hold_kw = dict(height=900.0, nominal_length=v.tether.length, top_altitude=1000.0, elements=20)
    power = PowerLawProfile(speed=20.0, exponent=0.14, reference_height=1000.0)
    return {
        "trim": (lambda s: statics.trim(v, s, throw=False), (5.0,)),
        "trim core (throw=True, eager)": (lambda s, r: _equilibrium._trim(v, s, r, True), (5.0, 1.1)),
        "trim gradient": (jax.grad(lambda s: statics.trim(v, s, throw=False).alpha), (5.0,)),
        "trim_sweep": (lambda s, d: _equilibrium._trim_sweep(v, s, d), (SPEEDS, jnp.array([0.0, 15.0]))),
        "sensitivities core": (lambda s: _sensitivity._sensitivities(v, s), (SPEEDS,)),
        "moment": (lambda a, s: statics.moment_about_cg(v, a, s, 1.1), (0.1, 5.0)),
        "tension": (lambda a, s: statics.tension(v, a, s, 1.1), (0.1, 5.0)),
        "pa2": (lambda T, g: tether.pa2(T, g, throw=False, **kw), (T1, g1)),
        "pa1": (lambda T, g: tether.pa1(T, g, elements=20, throw=False, **kw), (T1, g1)),
        "neumark": (lambda T, g: tether.neumark(T, g, length=v.tether.length, wind_speed=20.0, density=1.1,
                                                elements=20, throw=False, **_line(v)), (T1, g1)),
        "cable, power-law wind (anchored root)": (
            lambda T, g: tether.cable(T, g, throw=False, **{**kw, "wind": power}), (T1, g1)),
        "cable gradient, anchored root": (
            jax.grad(lambda T: tether.cable(T, g1, throw=False, **{**kw, "wind": power}).height), (T1,)),
        "hold_height pa2": (lambda T, g: tether.hold_height(T, g, method="pa2", throw=False, **hold_kw,
                                                            **_tether_kw(v)), (T1, g1)),
        "hold_height neumark, gradient": (
            jax.grad(lambda T: tether.hold_height(T, g1, method="neumark", throw=False, **hold_kw,
                                                  **_tether_kw(v, density=ConstantProfile(1.1))).length), (T1,)),
        "operating_point": (lambda s: operating.operating_point(v, s, throw=False), (5.0,)),
        "operating_point core (throw=True, eager)": (
            lambda s: operating._operating_point(v, s, v.operating.delta_T, v.operating.height_m, None, None, 100),
            (5.0,)),
        "eigenvalue_sweep core": (lambda s: eigen._eigenvalue_sweep(v, s), (SPEEDS,)),
        "eigenvalue_sweep": (lambda vv: linear.eigenvalue_sweep(vv, SPEEDS, throw=False), (v,)),
        "modes core": (lambda s: eigen._modes(v, s), (5.0,)),
        "stability_margin and its gradient": (
            jax.value_and_grad(lambda vv: linear.stability_margin(vv, SPEEDS, throw=False)), (v,)),
        "eigenvalues_for core": (lambda s: eigen._eigenvalues_for(v, s, {}, delta_T=None, elements=100,
                                                                  thesis_lateral_quirk=True), (5.0,)),
        "eigenvalue_gradients core": (lambda s: eigen._eigenvalue_gradients(v, s, delta_T=None, elements=100),
                                      (5.0,)),
        "split_speed core": (lambda lo, hi: eigen._split_speed(v, lo, hi, family="longitudinal", delta_T=None,
                                                               points=9, iterations=8, elements=100), (1.0, 25.0)),
        "response core": (lambda s: response._response(v, s, jnp.ones(6), jnp.asarray(10.0), 11, "longitudinal",
                                                       "modal", None, False), (5.0,)),
        "envelope volume gradient": (
            jax.grad(lambda p: jaxstat.atmosphere.envelope_volume_for_payload(p, 1000.0, 15.0, throw=False)[0]),
            (300.0,)),
    }


ENTRY_POINTS = list(_entry_points(jaxstat.load_vehicle("test-aerostat")))


@pytest.mark.parametrize("name", ENTRY_POINTS)
def test_no_host_callback_in_the_compiled_solve(v, name):
    f, args = _entry_points(v)[name]
    assert host_callbacks(f, *args) == [], name


def test_the_optimiser_objective_and_gradient_hold_no_callback(v):
    from optimize.objectives import BlowBy, StabilityMargin, StabilitySlope, TrimTracking
    from optimize.problem import design_problem

    problem = design_problem(v, {"XC": (5.0, 25.0), "ZC": (6.0, 15.0)}, speeds=[5.0],
                             objective=TrimTracking(3.0) + StabilityMargin() + BlowBy() + StabilitySlope())
    u = problem.to_unit(problem.nominal())
    assert host_callbacks(jax.value_and_grad(problem.unit_value), u) == []


def test_throw_inside_the_callers_jit_is_the_one_place_left_for_a_callback(v):
    # the convention's fallback: only a throw=True solve traced by the caller's own jit checks in
    # the executable, once, at the end; the same solve with throw=False holds none
    assert host_callbacks(lambda s: statics.trim(v, s).alpha, 5.0) != []
    assert host_callbacks(lambda s: statics.trim(v, s, throw=False).alpha, 5.0) == []


def test_constant_speeds_of_the_stability_margin_need_no_check_in_the_callers_jit(v):
    # speeds given as constants are checked where they enter (InputError below MIN_SPEED), so a
    # jitted gradient of the margin holds no callback; traced speeds keep their one check
    def margin_of(XC):
        return linear.stability_margin(linear.with_design_parameters(v, {"XC": XC}), SPEEDS, temperature=1e-3)

    assert host_callbacks(jax.value_and_grad(margin_of), v.XC) == []
    assert host_callbacks(lambda s: linear.stability_margin(v, s), SPEEDS) != []


# --- failures stay loud: SolveError on the host -------------------------------------------
def test_eager_throw_raises_solve_error_on_the_host(v, no_trim):
    with pytest.raises(SolveError, match=r"no stable trim angle.*at 0 m/s") as e:
        statics.trim(no_trim, 0.0)
    assert e.value.what == "trim"
    with pytest.raises(SolveError, match=r"below 0\.5 m/s.*at 0\.2 m/s") as e:
        operating.operating_point(v, 0.2)
    assert e.value.what == "operating point"
    with pytest.raises(SolveError, match="no stable trim angle"):
        statics.sensitivities(no_trim, [5.0])
    # a cable with a non-positive top tension: refused where it enters (concrete), and as the
    # result code of the solve where it is traced
    T1, g1 = statics.tension(v, 0.05, 20.0, v.air_density())
    kw = dict(length=v.tether.length, top_altitude=1000.0, elements=20, **_tether_kw(v))
    with pytest.raises(InputError) as e:
        tether.cable(-1.0, g1, **kw)
    assert e.value.argument == "T1"
    traced = jax.jit(lambda T: tether.pa2(T, g1, throw=False, **kw).result)
    assert traced(-1.0) == CableResults.invalid_top_tension
    assert jax.jit(lambda g: tether.pa2(T1, g, throw=False, **kw).result)(-0.1) == CableResults.invalid_top_angle
    with pytest.raises(SolveError, match="no tether solution") as e:
        tether.cable(T1, g1, **{**kw, "length": 20000.0})
    assert e.value.what == "cable"


def test_linear_gradients_and_split_speed_refuse_failed_points(no_trim, v):
    for f in (lambda: linear.eigenvalues_for(no_trim, 5.0), lambda: linear.eigenvalue_gradients(no_trim, 5.0),
              lambda: linear.split_speed(no_trim, points=5, iterations=4)):
        with pytest.raises(SolveError, match="no stable trim angle"):
            f()
    lg, la = linear.eigenvalues_for(no_trim, 5.0, throw=False)  # the substitute state's, unchecked
    assert np.all(np.isfinite(np.asarray(lg)))
    with pytest.raises(InputError) as e:
        linear.eigenvalue_gradients(v, 0.2)
    assert e.value.argument == "speed"


def test_a_traced_speed_below_the_minimum_is_a_result_code(v):
    _, _, result = jax.jit(lambda s: linear.eigenvalue_sweep(v, s, throw=False))(jnp.array([0.2, 5.0]))
    assert list(np.asarray(result == operating.OperatingPointResults.below_min_speed)) == [True, False]
