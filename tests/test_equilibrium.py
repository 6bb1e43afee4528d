"""§3.3: trim, static stability, temperature cases and exact sensitivities."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxstat
from jaxstat import statics
from jaxstat.errors import SolveError, succeeded
from jaxstat.statics import TrimResults

from .helpers import central_fd, thesis_results

R = thesis_results()


def _trim_deg(v, V, dT=15.0):
    t = statics.trim(v, V, delta_T=dT)
    assert t.result == TrimResults.successful
    return float(np.rad2deg(t.alpha))


def test_trim_at_10_and_20_ms(test_aerostat):
    # Thesis §3.3.3 / §5.10: 2.095 deg at 10 m/s and 3.708 deg at 20 m/s, printed to 1e-3 deg.
    assert abs(_trim_deg(test_aerostat, 10.0) - R["trim_deg"]["ISA15"]["10"]) < 0.005
    assert abs(_trim_deg(test_aerostat, 20.0) - R["trim_deg"]["ISA15"]["20"]) < 0.005


def test_temperature_ranges(test_aerostat):
    # ISA, ISA+15, ISA+30: trim at 0 m/s spans -2.3..2.5 deg and at 25 m/s 3.6..4.5 (printed to
    # 0.1 deg: +-0.06). The CG moves with the gas weight (ERRATA).
    res = statics.trim_sweep(test_aerostat, jnp.array([0.0, 25.0]), jnp.array([0.0, 15.0, 30.0]))
    a = np.rad2deg(np.asarray(res.alpha))
    lo0, hi0 = R["trim_deg"]["range_over_ISA_ISA15_ISA30"]["V0"]
    lo25, hi25 = R["trim_deg"]["range_over_ISA_ISA15_ISA30"]["V25"]
    assert abs(a[:, 0].min() - lo0) < 0.06 and abs(a[:, 0].max() - hi0) < 0.06
    assert abs(a[:, 1].min() - lo25) < 0.06 and abs(a[:, 1].max() - hi25) < 0.06
    # trim rises with temperature
    assert np.all(np.diff(a[:, 0]) > 0) and np.all(np.diff(a[:, 1]) > 0)


def test_statically_stable_1_to_25(test_aerostat):
    res = statics.trim_sweep(test_aerostat, jnp.linspace(1.0, 25.0, 25), jnp.array([0.0, 15.0, 30.0]))
    assert np.all(succeeded(res.result))
    assert np.all(np.asarray(res.dCmg_dalpha) < 0) and np.all(np.asarray(res.stable))


def test_residual_is_zero_at_trim(test_aerostat):
    v = test_aerostat
    rho = v.air_density()
    t = statics.trim(v, 17.0)
    assert abs(float(statics.moment_about_cg(v, t.alpha, 17.0, rho))) < 1e-8


@pytest.mark.parametrize("V", [3.0, 10.0, 25.0])
def test_slope_autodiff_equals_closed_form_eq_3_18(test_aerostat, V):
    v = test_aerostat
    rho = v.air_density()
    for a in (-0.1, 0.03, 0.2):
        auto = jax.grad(lambda x: statics.moment_coefficient(v, x, V, rho))(a)
        closed = statics.moment_slope_closed_form(v, a, V, rho)
        assert float(auto) == pytest.approx(float(closed), rel=1e-10)


def test_approximate_expressions_close_to_full(test_aerostat):
    # Figs 3.18-3.19: the approximate expressions follow the full ones "with reasonable accuracy".
    speeds = jnp.linspace(0.0, 25.0, 6)
    full = statics.trim_sweep(test_aerostat, speeds, jnp.array([15.0]))
    approx = statics.trim_sweep(test_aerostat, speeds, jnp.array([15.0]), approximate=True)
    diff = np.abs(np.rad2deg(np.asarray(full.alpha - approx.alpha)))
    assert diff.max() < 1.0
    # eq 3.22 against autodiff of eq 3.21
    rho = test_aerostat.air_density()
    auto = jax.grad(lambda x: statics.moment_coefficient(test_aerostat, x, 12.0, rho, approximate=True))(0.05)
    assert float(auto) == pytest.approx(float(statics.moment_slope_approximate(test_aerostat, 0.05, 12.0, rho)),
                                        rel=1e-3)


def _range(v, names, V):
    rho = v.air_density()
    p0 = {k: float(x) for k, x in statics.nominal_parameters(v, rho).items()}
    out = []
    for f1 in (0.9, 1.1):
        for f2 in (0.9, 1.1):
            vv = statics.apply_parameters(v, {names[0]: f1 * p0[names[0]], names[1]: f2 * p0[names[1]]}, rho)
            out.append(_trim_deg(vv, V))
    return min(out), max(out)


def test_cg_sensitivity_ranges(test_aerostat):
    """XG, ZG x0.9/x1.1: -14.7..14.7 deg at 0 m/s and 1.4..6.6 at 25 m/s (printed to 0.1 deg).
    The 0 m/s range and the 25 m/s minimum are reproduced; the 25 m/s maximum comes out 6.68
    deg (XG x1.1, ZG x0.9), 0.08 deg above the printed 6.6 — recorded in docs/validation.md."""
    r = R["sensitivity_trim_deg"]["CG_XG_ZG_x0.9_x1.1"]
    lo, hi = _range(test_aerostat, ("XG", "ZG"), 0.0)
    assert abs(lo - r["V0"][0]) < 0.06 and abs(hi - r["V0"][1]) < 0.06
    lo, hi = _range(test_aerostat, ("XG", "ZG"), 25.0)
    assert abs(lo - r["V25"][0]) < 0.06
    assert hi == pytest.approx(6.68, abs=0.01)


def test_confluence_point_sensitivity_ranges(test_aerostat):
    r = R["sensitivity_trim_deg"]["CP_XC_ZC_x0.9_x1.1"]
    lo, hi = _range(test_aerostat, ("XC", "ZC"), 0.0)
    assert abs(lo - r["V0"][0]) < 0.06 and abs(hi - r["V0"][1]) < 0.06
    lo, hi = _range(test_aerostat, ("XC", "ZC"), 25.0)
    assert abs(lo - r["V25"][0]) < 0.06 and abs(hi - r["V25"][1]) < 0.06


def test_aero_sensitivity_range_is_not_the_thesis_one(test_aerostat):
    """The thesis's +-10% aerodynamic range at 25 m/s is 3.0..6.35 deg; scaling CL, CD, Cmn by
    0.9/1.1 (8 cases) gives about 3.04..6.78 deg (ERRATA: the thesis's scheme is unknown)."""
    thesis_hi = R["sensitivity_trim_deg"]["aero_CL_CD_Cmn_x0.9_x1.1"]["V25"][1]
    v, rho = test_aerostat, test_aerostat.air_density()
    vals = []
    for a in (0.9, 1.1):
        for b in (0.9, 1.1):
            for c in (0.9, 1.1):
                vals.append(_trim_deg(statics.apply_parameters(v, {"CL": a, "CD": b, "Cmn": c}, rho), 25.0))
    assert min(vals) == pytest.approx(3.04, abs=0.05)
    assert max(vals) == pytest.approx(6.78, abs=0.05)
    assert abs(max(vals) - thesis_hi) > 0.3  # documented difference, not a match


def test_spurious_root_is_excluded_by_the_bracket(test_aerostat):
    # with the CG moved forward a second root near -53 deg exists; trim finds the physical one
    v = jaxstat.load_vehicle("test-aerostat", scale={"XG": 0.9})
    t = statics.trim(v, 0.0)
    assert abs(float(np.rad2deg(t.alpha))) < 30.0 and t.result == TrimResults.successful


def test_no_trim_gives_a_result_under_vmap_and_an_error_eagerly():
    v = jaxstat.load_vehicle("test-aerostat", scale={"XG": 1.5})
    res = statics.trim_sweep(v, jnp.array([0.0, 5.0]), jnp.array([15.0]))
    assert np.all(np.asarray(res.result == TrimResults.no_trim))
    assert not np.any(succeeded(res.result))
    with pytest.raises(SolveError, match="no stable trim angle inside the bracket"):  # eagerly: on the host
        statics.trim(v, 0.0)
    with pytest.raises(eqx.EquinoxRuntimeError, match="no stable trim angle inside the bracket"):
        eqx.filter_jit(lambda vv: statics.trim(vv, 0.0).alpha)(v)


def test_trim_residual_scale_is_buoyancy_times_length(test_aerostat):
    v, rho = test_aerostat, test_aerostat.air_density()
    scale = statics.trim_residual_scale(v, rho)
    assert float(scale) == float(v.buoyancy(rho) * v.envelope.reference_length)
    t = statics.trim(v, 17.0)
    # the solve's residual Mg / (B c) is zero at trim to the solver's tolerance
    assert abs(float(statics.moment_about_cg(v, t.alpha, 17.0, rho) / scale)) < 1e-12


def test_perturbed_trims_are_the_trims_of_the_scaled_vehicles(test_aerostat):
    v = test_aerostat
    speeds = jnp.array([0.0, 25.0])
    out = statics.perturbed_trims(v, speeds, factor=0.1, delta_T=15.0)
    assert set(out) == set(statics.SENSITIVITY_PARAMETERS)
    rho = v.air_density(delta_T=15.0)
    p0 = {k: float(x) for k, x in statics.nominal_parameters(v, rho).items()}
    for name in ("XG", "Cmn", "WS"):
        lo, hi = out[name]
        for got, f in ((lo, 0.9), (hi, 1.1)):
            moved = statics.apply_parameters(v, {name: f * p0[name]}, rho)
            want = [float(statics.trim(moved, s, rho=rho).alpha) for s in speeds]
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    # the CG range of the thesis at 0 m/s (XG alone, x0.9/x1.1) brackets the nominal trim
    nominal = np.asarray(statics.trim_sweep(v, speeds, jnp.array([15.0])).alpha[0])
    lo, hi = out["XG"]
    assert np.all(np.minimum(lo, hi) < nominal) and np.all(nominal < np.maximum(lo, hi))
    only = statics.perturbed_trims(v, speeds, parameters=("ZC",))
    assert set(only) == {"ZC"}


@pytest.mark.parametrize("name", ["XC", "ZC", "XG", "ZG", "XB", "ZB", "CL", "CD", "Cmn", "Bg", "WS"])
def test_trim_gradient_equals_fd(test_aerostat, name):
    v, V = test_aerostat, 15.0
    rho = v.air_density()
    p0 = float(statics.nominal_parameters(v, rho)[name])
    f = lambda x: statics.trim(statics.apply_parameters(v, {name: x}, rho), V, rho=rho).alpha
    g = float(jax.grad(f)(p0))
    fd = central_fd(f, p0, rel_step=1e-5)
    assert g == pytest.approx(fd, rel=1e-5, abs=1e-12)


def test_sensitivities_match_single_gradients_and_fd_for_slope(test_aerostat):
    speeds = jnp.array([5.0, 25.0])
    da, ds = statics.sensitivities(test_aerostat, speeds)
    rho = test_aerostat.air_density()
    for name in ("XC", "Cmn"):
        p0 = float(statics.nominal_parameters(test_aerostat, rho)[name])
        for i, V in enumerate(speeds):
            f = lambda x: statics.trim(statics.apply_parameters(test_aerostat, {name: x}, rho), V, rho=rho)
            assert float(da[name][i]) == pytest.approx(central_fd(lambda x: f(x).alpha, p0, 1e-5), rel=1e-5)
            assert float(ds[name][i]) == pytest.approx(central_fd(lambda x: f(x).dCmg_dalpha, p0, 1e-5), rel=1e-4)


def test_gradient_wrt_speed(test_aerostat):
    f = lambda V: statics.trim(test_aerostat, V).alpha
    assert float(jax.grad(f)(12.0)) == pytest.approx(central_fd(f, 12.0), rel=1e-6)


def test_no_recompilation_when_values_change(test_aerostat):
    @eqx.filter_jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def f(v, speeds):
        return jax.vmap(lambda s: statics.trim(v, s, throw=False).alpha)(speeds)

    f(test_aerostat, jnp.linspace(0.0, 25.0, 11))
    other = jaxstat.load_vehicle("test-aerostat", set={"XC": 11.5, "ZG": 1.9})
    f(other, jnp.linspace(1.0, 20.0, 11))


def test_sweeps_of_other_lengths_share_one_program(test_aerostat, monkeypatch):
    """Concrete sweeps are padded (jaxstat.arrays.pad_sweep) to a multiple of 64 speeds (one
    speed stays one), so that the trim, sensitivity and eigenvalue sweeps of 3 and 25 speeds
    reach one program each (per number of temperatures); the padding is cut off again, and each
    point is the one the unpadded program gives. A traced sweep keeps its shape; a sweep of
    constants inside the caller's jit is padded and cut in the trace, with the store on or off."""
    from jaxstat import arrays, linear
    from jaxstat.linear import eigen
    from jaxstat.statics import _equilibrium, _sensitivity

    assert [arrays.sweep_length(n) for n in (1, 2, 64, 65)] == [1, 64, 64, 128]
    shapes = []  # (program, the shapes of its speeds and temperatures) per call

    def recording(name, program):
        def call(vehicle, speeds, *temperatures, **options):
            shapes.append((name, np.shape(speeds), np.shape(temperatures[0]) if temperatures else None))
            return program(vehicle, speeds, *temperatures, **options)
        return call

    programs = {"_trim_sweep": _equilibrium._trim_sweep, "_sensitivities": _sensitivity._sensitivities,
                "_eigenvalue_sweep": eigen._eigenvalue_sweep}
    for module, name in ((_equilibrium, "_trim_sweep"), (_sensitivity, "_sensitivities"), (eigen, "_eigenvalue_sweep")):
        monkeypatch.setattr(module, name, recording(name, programs[name]))
    speeds = np.linspace(1.0, 25.0, 25)
    close = dict(rtol=1e-12, atol=1e-15)  # one program against another (a batch of other size)
    short = statics.trim_sweep(test_aerostat, speeds[:3], np.array([15.0]))
    full = statics.trim_sweep(test_aerostat, speeds, np.array([0.0, 15.0, 30.0]))
    assert short.alpha.shape == (1, 3) and full.alpha.shape == full.result._value.shape == (3, 25)
    unpadded = programs["_trim_sweep"](test_aerostat, speeds[:3], np.array([15.0]))
    np.testing.assert_allclose(np.asarray(short.alpha), np.asarray(unpadded.alpha), **close)
    np.testing.assert_allclose(np.asarray(full.alpha[1, :3]), np.asarray(unpadded.alpha[0]), **close)
    ds = statics.sensitivities(test_aerostat, speeds[:3])
    unpadded = programs["_sensitivities"](test_aerostat, speeds[:3])
    for p in ds.dalpha:
        np.testing.assert_allclose(np.asarray(ds.dalpha[p]), np.asarray(unpadded.dalpha[p]), **close)
    statics.sensitivities(test_aerostat, speeds)
    lg, _, result = linear.eigenvalue_sweep(test_aerostat, speeds[2:5])
    assert lg.shape == (3, 6) and result._value.shape == (3,)
    unpadded = programs["_eigenvalue_sweep"](test_aerostat, jnp.asarray(speeds[2:5]))[0]
    np.testing.assert_allclose(np.asarray(lg), np.asarray(unpadded), **close)
    linear.eigenvalue_sweep(test_aerostat, speeds)
    assert shapes == [("_trim_sweep", (64,), (1,)), ("_trim_sweep", (64,), (3,))] + [("_sensitivities", (64,), None)] * 2 \
        + [("_eigenvalue_sweep", (64,), None)] * 2
    traced = jax.jit(lambda s: statics.trim_sweep(test_aerostat, s, jnp.array([15.0])).alpha)(jnp.asarray(speeds[:3]))
    np.testing.assert_allclose(np.asarray(traced), np.asarray(short.alpha), **close)
    assert shapes[-1] == ("_trim_sweep", (3,), (1,))
    for store in ("on", "off"):  # constants inside the caller's jit: outputs traced, cut in the trace
        monkeypatch.setenv("JAXSTAT_CACHE", store)
        alpha, dalpha, lg_in = jax.jit(lambda: (
            statics.trim_sweep(test_aerostat, speeds[:3], np.array([15.0])).alpha,
            statics.sensitivities(test_aerostat, speeds[:3], throw=False).dalpha,
            linear.eigenvalue_sweep(test_aerostat, speeds[2:5], throw=False)[0]))()
        np.testing.assert_allclose(np.asarray(alpha), np.asarray(short.alpha), **close)
        for p in ds.dalpha:
            np.testing.assert_allclose(np.asarray(dalpha[p]), np.asarray(ds.dalpha[p]), **close)
        np.testing.assert_allclose(np.asarray(lg_in), np.asarray(lg), **close)


def test_vmap_over_stacked_vehicles_equals_loop():
    vehicles = [jaxstat.load_vehicle("test-aerostat", set={"XC": x}) for x in (10.5, 11.2, 12.0)]
    stacked = jax.tree.map(lambda *xs: jnp.stack(xs), *vehicles)
    batched = eqx.filter_vmap(lambda v: statics.trim(v, 20.0, throw=False).alpha)(stacked)
    loop = [float(statics.trim(v, 20.0).alpha) for v in vehicles]
    np.testing.assert_allclose(batched, loop, rtol=1e-12)
