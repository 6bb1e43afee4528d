"""Linear dynamic stability (thesis chapter 4): matrices AG, AT, eigen-analysis, responses,
eigenvalue gradients. Reference values: Tables 4.3 and 4.5 (tests/data CSVs), the 14.4 m/s
split of §4.9.1, Tables 4.7-4.8 (disturbance cases)."""

import functools
import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxstat
from jaxstat import linear as L
from jaxstat.linear import model as M
from jaxstat.errors import succeeded
from jaxstat.operating import OperatingPointResults, operating_point
from jaxstat.tether import cable_derivatives, tau

from .helpers import central_fd, host_checked, read_csv

SPEED = 5.0  # Tables 4.3, 4.5 and the disturbance responses

# jitted entry points, their failures raised on the host (helpers.host_checked: no host callback,
# so the programs are cached)
_operating_point = host_checked(operating_point, "operating point")
_system_matrices = eqx.filter_jit(functools.partial(L.system_matrices, throw=False))


def _matrices(vehicle, speed):
    """(AG, AT) at a speed whose operating point is checked on the host."""
    _operating_point(vehicle, speed)
    return _system_matrices(vehicle, speed)


_modal = jax.jit(L.modal_response)
_expm = jax.jit(L.expm_response)


@pytest.fixture(scope="module")
def modes_5(test_aerostat):
    return {
        "physical": L.modes(test_aerostat, SPEED),
        "quirk": L.modes(test_aerostat, SPEED, thesis_lateral_quirk=True),
    }


def _table(name):
    t = read_csv(name)
    out = []
    for mode in (1, 2, 3):
        sel = t["mode"] == mode
        lam = t["eig_re"][sel][0] + 1j * t["eig_im"][sel][0]
        vec = t["vec_re"][sel] + 1j * t["vec_im"][sel]
        out.append((mode, lam, vec))
    return out


def _match(modes, lam_thesis):
    lam = np.asarray(modes.eigenvalues)
    j = int(np.argmin(np.abs(lam - lam_thesis)))
    return lam[j], np.asarray(modes.eigenvectors[:, j])


def _check_table(modes, table, family, rel=2e-3, vec_tol=1e-3):
    for mode, lam_t, vec_t in table:
        lam, vec = _match(modes, lam_t)
        j = int(np.argmin(np.abs(np.asarray(modes.eigenvalues) - lam_t)))
        assert L.THESIS_MODE_NUMBERS[family][j] == mode  # the canonical order's mode numbers
        # 0.2% of |lambda|, and each part within 0.2% or half a unit of the 4th printed decimal
        assert abs(lam - lam_t) <= rel * abs(lam_t), (mode, lam, lam_t)
        for part in (np.real, np.imag):
            assert abs(part(lam) - part(lam_t)) <= max(rel * abs(part(lam_t)), 5e-5), (mode, lam, lam_t)
        # the thesis prints the largest component real, of either sign
        sign = np.sign(np.real(vec_t[np.argmax(np.abs(vec_t))]))
        np.testing.assert_allclose(sign * vec, vec_t, atol=vec_tol, rtol=0, err_msg=f"mode {mode}")


# --- the reference tables -----------------------------------------------------------------
def test_table_4_3_longitudinal(modes_5):
    _check_table(modes_5["physical"]["longitudinal"], _table("eigen_table_4_3_longitudinal_5ms.csv"), "longitudinal")


def test_table_4_5_lateral_with_thesis_quirk(modes_5):
    """alpha = 0.05 rad and Ixzb = 0 in every lateral term (ERRATA): the sharp check."""
    _check_table(modes_5["quirk"]["lateral"], _table("eigen_table_4_5_lateral_5ms.csv"), "lateral")


def test_table_4_5_lateral_physical_difference(modes_5):
    """Built physically (trim alpha = 0.76 deg, Ixzb kept) the lateral eigenvalues differ from
    Table 4.5 by about 1% (measured 1.2%, 0.7%, 1.3% for modes 1-3)."""
    diffs = []
    for mode, lam_t, _ in _table("eigen_table_4_5_lateral_5ms.csv"):
        lam, _ = _match(modes_5["physical"]["lateral"], lam_t)
        diffs.append(abs(lam - lam_t) / abs(lam_t))
    assert max(diffs) < 0.03
    assert max(diffs) > 0.005  # the quirk is not a rounding-level effect


def test_longitudinal_unaffected_by_quirk(modes_5):
    np.testing.assert_allclose(modes_5["quirk"]["longitudinal"].eigenvalues,
                               modes_5["physical"]["longitudinal"].eigenvalues, rtol=1e-12)


def test_eigenvector_normalisation(modes_5, test_aerostat):
    for fam in L.FAMILIES:
        V = np.asarray(modes_5["physical"][fam].eigenvectors)
        np.testing.assert_allclose(np.linalg.norm(V, axis=0), 1.0, rtol=1e-12)
        i = np.argmax(np.abs(V), axis=0)
        pivots = V[i, np.arange(6)]
        np.testing.assert_allclose(pivots.imag, 0.0, atol=1e-14)
        assert np.all(pivots.real > 0)
        lam = np.asarray(modes_5["physical"][fam].eigenvalues)
        A = np.asarray(L.select_family(fam, *_matrices(test_aerostat, SPEED)))
        np.testing.assert_allclose(A @ V, V * lam[None, :], atol=1e-12)


# --- the model's own consistency ----------------------------------------------------------
@pytest.mark.parametrize("speed", [5.0, 20.0])
def test_trim_terms_of_eq_4_31_vanish(test_aerostat, speed):
    """The constant terms of eqs 4.31a, c, e are zero at the chapter-3 trim: checks the Cm
    transfer, xcs, zcs and MS2 against the independent trim of eq 3.14."""
    v = test_aerostat
    op = _operating_point(v, speed)
    a, rho, k = op.alpha, op.rho, op.stiffness
    S, c = v.envelope.reference_area, v.envelope.reference_length
    CL, CD, _ = v.aero.coefficients(a)
    qS = 0.5 * rho * speed**2 * S
    Cm, _ = M.moment_coefficient_about_cm(v, a, rho)
    XG, ZG = v.centre_of_mass(rho)
    xcs, zcs = M.stability_axes_offset(XG - v.XC, v.ZC - ZG, a)
    _, MS2 = M.static_moments(v, a, rho)
    T1s, T1c = k.T1 * jnp.sin(k.gamma1), k.T1 * jnp.cos(k.gamma1)
    scale = float(k.T1)
    assert abs(float(qS * CD - T1c)) < 1e-10 * scale
    assert abs(float(qS * CL + v.gross_lift(rho) - v.mass.structural_weight - T1s)) < 1e-10 * scale
    assert abs(float(-qS * c * Cm + xcs * T1s - zcs * T1c - MS2)) < 1e-10 * scale * c


def test_cm_alpha_is_exact_slope(test_aerostat):
    rho = test_aerostat.air_density()
    a0 = 0.03
    _, Cma = M.moment_coefficient_about_cm(test_aerostat, a0, rho)
    fd = central_fd(lambda a: M.moment_coefficient_about_cm(test_aerostat, a, rho)[0], a0)
    assert abs(float(Cma) - fd) < 1e-8


def test_stability_axes_transforms():
    I = jnp.array([31200.23, 186369.73, 187165.72, 2083.86])
    Ix, Iy, Iz, Ixz = M.stability_axes_inertia(I, 0.0)
    np.testing.assert_allclose([Ix, Iy, Iz, Ixz], I)
    a = 0.1
    Ix, Iy, Iz, Ixz = M.stability_axes_inertia(I, a)
    assert float(Ix + Iz) == pytest.approx(float(I[0] + I[2]), rel=1e-14)  # trace invariant
    assert float(Iy) == float(I[1])
    mx, my, mz = M.stability_axes_apparent_mass(jnp.array([234.86, 1750.74, 1750.74]), a)
    assert float(mx + mz) == pytest.approx(234.86 + 1750.74, rel=1e-14)


def test_tau_and_kyy_quadrature():
    """tau of eq 3.26 solves dT/T = 2p sin g/(sin^2 g + 2p cos g) dg (eqs 3.23-3.25), and
    the fixed-order Gauss-Legendre kyy integral is converged."""
    p = 3.7
    g = 0.9
    dlog = jax.grad(lambda x: jnp.log(tau(x, p)))(g)
    assert float(dlog) == pytest.approx(2 * p * np.sin(g) / (np.sin(g) ** 2 + 2 * p * np.cos(g)), rel=1e-12)
    from scipy.integrate import quad

    g0, g1, p = 1.2, 1.55, 40.0
    exact = quad(lambda x: float(np.sqrt(tau(x, p) / (np.sin(x) ** 2 + 2 * p * np.cos(x)))), g0, g1,
                 epsabs=1e-14, epsrel=1e-13)[0]
    k = cable_derivatives(7000.0, g1, 6000.0, g0, 300.0, 900.0, length=1000.0, unit_weight=2.943, nd=2.943 / (2 * p))
    kyy_exact = 2.943 / (2 * p) * np.sqrt(float(tau(g1, p)) * (np.sin(g1) ** 2 + 2 * p * np.cos(g1))) / exact
    assert float(k.kyy) == pytest.approx(kyy_exact, rel=1e-12)


# --- sweeps, tracking, split, stability ---------------------------------------------------
@pytest.fixture(scope="module")
def sweep_1_25(test_aerostat):
    return L.sweep(test_aerostat, np.linspace(1.0, 25.0, 49))


def test_all_modes_stable_1_to_25(sweep_1_25):
    assert np.all(succeeded(sweep_1_25.result))
    assert float(jnp.max(sweep_1_25.longitudinal.real)) < 0.0
    assert float(jnp.max(sweep_1_25.lateral.real)) < 0.0


def test_tracking_is_continuous(sweep_1_25, test_aerostat):
    speeds = np.asarray(sweep_1_25.speeds)
    raw = L.eigenvalue_sweep(test_aerostat, sweep_1_25.speeds)
    for i, fam in enumerate(L.FAMILIES):
        lam = np.asarray(getattr(sweep_1_25, fam))
        # conjugates never swap columns: the sign of Im is fixed in each column (0 allowed)
        for col in lam.T:
            assert np.all(col.imag >= -1e-12) or np.all(col.imag <= 1e-12), fam
        # above 7 m/s every column moves by less than 0.25/s per 0.5 m/s step; below, the
        # heave frequency grows fast as V falls (68 rad/s at 1 m/s, the cable's kzz), so the
        # check there is relative
        jumps = np.abs(np.diff(lam[speeds >= 7.0], axis=0))
        assert np.max(jumps) < 0.25, fam
        relative = np.abs(np.diff(lam, axis=0)) / (np.abs(lam[1:]) + np.abs(lam[:-1]))
        assert np.max(relative) < 0.5, fam
        # each tracked row is a permutation of the untracked eigenvalues
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(np.asarray(raw[i])), atol=1e-12)


def test_sweep_equals_single_speed(sweep_1_25, modes_5):
    i = int(np.argmin(np.abs(np.asarray(sweep_1_25.speeds) - SPEED)))
    for fam in L.FAMILIES:
        np.testing.assert_allclose(np.sort_complex(np.asarray(getattr(sweep_1_25, fam)[i])),
                                   np.sort_complex(np.asarray(modes_5["physical"][fam].eigenvalues)), atol=1e-12)


def test_track_modes_crossing():
    t = np.linspace(0, 1, 21)
    a = (1.0 - 2 * t) + 1j
    b = (-1.0 + 2 * t) + 1.1j
    rows = np.stack([a, b, -3 + 0 * t, -4 + 0 * t, -5 + 0 * t, -6 + 0 * t], axis=1)
    shuffled = rows.copy()
    shuffled[11:, [0, 1]] = shuffled[11:, [1, 0]]
    shuffled[5:, [2, 5]] = shuffled[5:, [5, 2]]
    np.testing.assert_allclose(L.track_modes(jnp.asarray(shuffled)), rows)


def test_mode_one_split_speed(test_aerostat):
    """§4.9.1: the longitudinal mode-1 pair becomes two real roots at 14.4 m/s."""
    Vs = float(L.split_speed(test_aerostat))
    assert Vs == pytest.approx(14.4, abs=0.15)
    p0 = L.nominal_design_parameters(test_aerostat)
    below = L.eigenvalues_for(test_aerostat, Vs - 0.05, p0)[0]
    above = L.eigenvalues_for(test_aerostat, Vs + 0.05, p0)[0]
    assert int(np.sum(np.abs(np.asarray(below).imag) < 1e-12)) == 0
    assert int(np.sum(np.abs(np.asarray(above).imag) < 1e-12)) == 2


def test_damping_and_frequency():
    eta, omega, zeta = L.damping_and_frequency(jnp.array([-0.1 + 0.5j, -0.1 - 0.5j, -2.0 + 0j]))
    np.testing.assert_allclose(eta, [-0.1, -0.1, -2.0])
    np.testing.assert_allclose(omega, [0.5, 0.5, 0.0])
    np.testing.assert_allclose(zeta, [0.1 / np.hypot(0.1, 0.5)] * 2 + [1.0])


# --- responses ----------------------------------------------------------------------------
def test_disturbance_cases_transcribed():
    assert len(L.DISTURBANCE_CASES) == 14
    for i in range(6):
        assert L.DISTURBANCE_CASES[f"LO{i + 1}"][1] == tuple(float(j == i) for j in range(6))
        assert L.DISTURBANCE_CASES[f"LA{i + 1}"][1] == tuple(float(j == i) for j in range(6))
    assert L.DISTURBANCE_CASES["LO7"] == ("longitudinal", (1.0,) * 6)
    assert L.DISTURBANCE_CASES["LA7"] == ("lateral", (1.0,) * 6)
    fam, x0 = L.case_initial_state("LO3")
    np.testing.assert_allclose(x0, [0, 0, np.deg2rad(1.0), 0, 0, 0])


def test_modal_equals_expm(test_aerostat):
    """Every case of Tables 4.7-4.8 at 5 m/s over 100 s: modal superposition (eq 4.45)
    against the matrix exponential."""
    t = jnp.linspace(0.0, 100.0, 401)
    AG, AT = _matrices(test_aerostat, SPEED)
    for case, (fam, x0_table) in L.DISTURBANCE_CASES.items():
        _, x0 = L.case_initial_state(case)
        A = L.select_family(fam, AG, AT)
        xm, xe = np.asarray(_modal(A, x0, t)), np.asarray(_expm(A, x0, t))
        np.testing.assert_allclose(xm, xe, rtol=0, atol=1e-10 * max(1.0, float(np.max(np.abs(xe)))), err_msg=case)
        np.testing.assert_allclose(xm[0], x0, atol=1e-13)
        # all modes decay: the state shrinks over the last pendulum periods
        assert np.linalg.norm(xe[-1]) < np.linalg.norm(xe[:40].max(axis=0)) * 1.5


def test_disturbance_response_units(test_aerostat):
    fam, t, x = L.disturbance_response(test_aerostat, "LO7", points=201)
    assert fam == "longitudinal" and float(t[-1]) == 100.0
    np.testing.assert_allclose(x[0], 1.0, atol=1e-12)  # deg, deg/s back in table units
    AG, _ = _matrices(test_aerostat, SPEED)
    xe = L.to_table_units("longitudinal", _expm(AG, L.case_initial_state("LO7")[1], t))
    np.testing.assert_allclose(x, xe, atol=1e-9)


def test_bad_case():
    with pytest.raises(jaxstat.InputError, match="LO1"):
        L.case_initial_state("LO8")


# --- gradients ----------------------------------------------------------------------------
def test_eigenvalue_jvp_rule():
    A = jnp.array(np.random.default_rng(0).normal(size=(6, 6)))
    dA = jnp.array(np.random.default_rng(1).normal(size=(6, 6)))
    f = lambda s: jnp.sort_complex(L.eigenvalues(A + s * dA))  # noqa: E731
    _, tangent = jax.jvp(f, (0.0,), (1.0,))
    h = 1e-6
    fd = (np.asarray(f(h)) - np.asarray(f(-h))) / (2 * h)
    np.testing.assert_allclose(tangent, fd, rtol=1e-6, atol=1e-8)


def test_eigenvalue_gradients_vs_fd(test_aerostat):
    """d Re(lambda)/dp through trim -> cable -> AG, AT -> eigenvalues, for XC, ZC, XG, ZG,
    the fin-derived derivatives and the tether diameter, against central differences."""
    grads = L.eigenvalue_gradients(test_aerostat, SPEED)
    p0 = L.nominal_design_parameters(test_aerostat)
    f = lambda p: L.eigenvalues_for(test_aerostat, SPEED, p)  # noqa: E731
    for name in L.DESIGN_PARAMETERS:
        x = float(p0[name])
        h = max(abs(x) * 1e-5, 1e-7)
        up, down = f({**p0, name: jnp.asarray(x + h, dtype=float)}), f({**p0, name: jnp.asarray(x - h, dtype=float)})
        for i, fam in enumerate(L.FAMILIES):
            fd = (np.asarray(up[i].real) - np.asarray(down[i].real)) / (2 * h)
            ad = np.asarray(grads[fam][name])
            np.testing.assert_allclose(ad, fd, rtol=0, atol=1e-5 * np.max(np.abs(fd)) + 1e-8,
                                       err_msg=f"{fam} d Re(lambda)/d{name}")
    # the fins act where they should
    assert np.all(np.asarray(grads["lateral"]["Cmq"]) == 0.0)
    assert np.all(np.asarray(grads["longitudinal"]["Cnr"]) == 0.0)
    assert float(jnp.max(jnp.abs(grads["longitudinal"]["Cmq"]))) > 0.1
    assert float(jnp.max(jnp.abs(grads["lateral"]["Cnr"]))) > 0.1


def test_stability_margin_and_gradient(test_aerostat):
    speeds = jnp.array([5.0, 20.0])
    lg, la, _ = L.eigenvalue_sweep(test_aerostat, speeds)
    true_margin = -max(float(jnp.max(lg.real)), float(jnp.max(la.real)))
    tau = 1e-3
    m = float(L.stability_margin(test_aerostat, speeds, temperature=tau))
    assert 0.0 < m <= true_margin
    assert m >= true_margin - tau * np.log(24) - 1e-12

    def margin_of(XC):
        v = L.with_design_parameters(test_aerostat, {"XC": XC})
        return L.stability_margin(v, speeds, temperature=tau)

    value_and_grad = jax.jit(jax.value_and_grad(margin_of))
    m2, g = value_and_grad(test_aerostat.XC)
    assert float(m2) == pytest.approx(m, rel=1e-12)
    fd = central_fd(lambda x: value_and_grad(jnp.asarray(x, dtype=float))[0], float(test_aerostat.XC), rel_step=1e-5)
    assert float(g) == pytest.approx(fd, rel=1e-5, abs=1e-9)


def test_operating_point_results_and_substitute(test_aerostat):
    """A point below MIN_SPEED or without net lift reports why. Below MIN_SPEED the state and
    the cable are the vehicle's own (``has_state``) and only the stiffnesses are the substitute;
    without net lift the state is the substitute too. Everything stays finite, with finite
    gradients, so a vmapped, differentiated caller can mask it."""
    R = OperatingPointResults
    v = test_aerostat
    at = eqx.filter_jit(lambda V, a: operating_point(v, V, alpha=a, throw=False))
    assert at(5.0, 0.01).result == R.successful
    low, unheld = at(0.2, 0.01), at(25.0, -0.6)  # -0.6 rad at 25 m/s: the lift pulls the tether down
    assert low.result == R.below_min_speed and unheld.result == R.no_net_lift
    assert bool(low.has_state) and not bool(unheld.has_state)
    assert float(low.speed) == 0.2 and float(low.alpha) == 0.01
    T1, gamma1 = jaxstat.statics.tension(v, 0.01, 0.2, v.air_density())
    np.testing.assert_allclose([float(low.T1), float(low.gamma1)], [float(T1), float(gamma1)], rtol=1e-15)
    assert float(unheld.speed) == 25.0 and float(unheld.alpha) == 0.0 and float(unheld.gamma1) == 0.25 * np.pi
    for op in (low, unheld):
        assert all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree.leaves(op.stiffness))
    real_parts = lambda a: L.eigenvalues(L.longitudinal_matrix(v, operating_point(v, 25.0, alpha=a, throw=False))).real  # noqa: E731
    assert np.all(np.isfinite(np.asarray(jax.jit(jax.jacfwd(real_parts))(-0.6))))
    trimmed = _operating_point(v, 5.0)
    imposed = _operating_point(v, 5.0, alpha=trimmed.alpha)  # the optimiser's path: T1, gamma1 by eqs 3.1-3.2
    np.testing.assert_array_equal(np.asarray(imposed.stiffness.kyy), np.asarray(trimmed.stiffness.kyy))
    with pytest.raises(Exception, match="net lift"):
        operating_point(v, 25.0, alpha=-0.6)


def test_select_family():
    assert L.select_family("longitudinal", 1, 2) == 1 and L.select_family("lateral", 1, 2) == 2
    with pytest.raises(jaxstat.InputError) as e:
        L.select_family("vertical", 1, 2)
    assert e.value.argument == "family"


# --- bad input and the CLI ----------------------------------------------------------------
def test_speed_below_minimum_raises(test_aerostat):
    with pytest.raises(Exception, match=r"0\.5 m/s"):
        operating_point(test_aerostat, 0.2)
    with pytest.raises(jaxstat.InputError, match=r"0\.5 m/s"):
        L.disturbance_response(test_aerostat, "LO1", speed=0.0)


def _cli(capsys, *argv):
    from jaxstat.cli import main

    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_cli_stability_json(capsys, modes_5):
    rc, out, _ = _cli(capsys, "stability", "--speed", "5,20", "--json")
    assert rc == 0
    doc = json.loads(out)
    assert set(doc) == {"speed_ms", "longitudinal", "lateral"}
    assert doc["speed_ms"] == [5.0, 20.0]
    for fam in L.FAMILIES:
        assert len(doc[fam]) == 2 and all(len(row) == 6 for row in doc[fam])
        assert all(set(e) == {"re", "im"} for row in doc[fam] for e in row)
        lam = np.array([e["re"] + 1j * e["im"] for e in doc[fam][0]])
        np.testing.assert_allclose(np.sort_complex(lam), np.sort_complex(np.conj(lam)), atol=1e-14)
        np.testing.assert_allclose(np.sort_complex(lam),
                                   np.sort_complex(np.asarray(modes_5["physical"][fam].eigenvalues)), atol=1e-12)


def test_cli_bad_speed_and_no_trim(capsys):
    rc, _, err = _cli(capsys, "stability", "--speed", "0,5")
    assert rc == 2 and "0.5 m/s" in err and "--speed" in err
    rc, _, err = _cli(capsys, "stability", "--speed", "5", "--set", "XC=25")
    assert rc == 2 and "no stable trim angle" in err


def test_cli_response_json(capsys, tmp_path):
    fig = tmp_path / "r.png"
    rc, out, _ = _cli(capsys, "response", "--case", "LA7", "--speed", "5", "--duration", "100", "--points", "11",
                      "--json", "--plot", str(fig))
    assert rc == 0
    doc = json.loads(out)
    assert list(doc) == ["t_s", "vs", "ps", "rs", "ys", "phi_s", "psi_s"]
    assert doc["t_s"][0] == 0.0 and doc["t_s"][-1] == 100.0 and len(doc["t_s"]) == 11
    assert all(doc[k][0] == pytest.approx(1.0) for k in doc if k != "t_s")  # deg, deg/s, m, m/s
    assert fig.stat().st_size > 0
