"""The flight-trial configuration (thesis §5.8-5.9, Table 5.2) as the built-in vehicle ``flight-trial``.

Tolerances are the thesis's print precision: half a unit of the last printed digit (rho_a 1.0662:
5e-5; B 22038 N: 0.5 N; mb 1372.6 kg: 0.05 kg; XG, ZG to 0.01 m: 0.005 m; the pitch angles of
§5.9, printed to 0.1 deg: 0.05 deg).
"""

import math

import jax
import numpy as np
import pytest

import jaxstat
from jaxstat import statics
from jaxstat.constants import G
from jaxstat.vehicle import with_combined_cg

from .helpers import central_fd, thesis_results, thesis_tables

T52 = thesis_tables()["table_5_2_flight_trial_ISA12"]
REF = thesis_results()["nonlinear"]["flight_trial_comparison"]
PITCH_TOL = math.radians(0.05)
ENDS = (2.5, 4.6)  # the minimum and maximum wind speed of the 150 s record (§5.9)


@pytest.fixture(scope="module")
def flight():
    return jaxstat.load_vehicle("flight-trial")


def _trims(vehicle, speeds=ENDS):
    return np.array([float(statics.trim(vehicle, s).alpha) for s in speeds])


def test_flight_trial_is_a_built_in_vehicle(flight):
    assert "flight-trial" in jaxstat.vehicle_names()
    assert flight.name == "flight-trial"
    assert float(flight.operating.delta_T) == 12.0 and float(flight.operating.height_m) == 1000.0


def test_table_5_2_to_print_precision(flight):
    rho = flight.air_density()
    assert abs(float(rho) - T52["rho_a_kgm3"]) <= 5e-5
    # B is the total buoyancy Vg rho_a g: exact at the printed density, and within the printed
    # density's rounding (5e-5 of 1.0662) at the unrounded one
    assert abs(float(flight.buoyancy(T52["rho_a_kgm3"])) - T52["B_N"]) <= 0.5
    assert abs(float(flight.buoyancy(rho)) - T52["B_N"]) <= 0.5 + T52["B_N"] * 5e-5 / T52["rho_a_kgm3"]
    assert abs(float(flight.total_mass(rho)) - T52["mb_kg"]) <= 0.05
    XG, ZG = (float(x) for x in flight.centre_of_mass(rho))
    assert abs(XG - T52["XG_m"]) <= 0.005
    assert abs(ZG - T52["ZG_m"]) <= 0.005
    assert float(flight.XC) == T52["XC_m"]


def test_structure_behind_the_combined_cm_sits_at_table_4_1_height(flight):
    """Reading Table 5.2's (mb, XG, ZG) as structure plus helium puts the structure's CM at the
    height Table 4.1 gives for the test aerostat's structure (ZS = 2.4 m, printed to 0.1 m)."""
    assert abs(float(flight.mass.ZS) - thesis_tables()["table_4_1_test_aerostat"]["ZS_m"]) <= 0.05


def test_zero_wind_trim_is_the_static_balance_about_the_confluence_point(flight):
    """At zero wind the net-lift centre (B r_B - W r_G) / (B - W) lies straight above the
    confluence point: tan(theta) = (XL - XC) / (ZL - ZC) (X aft, Z down, nose-up positive)."""
    rho = flight.air_density()
    B, W = float(flight.buoyancy(rho)), float(flight.total_weight(rho))
    XG, ZG = (float(x) for x in flight.centre_of_mass(rho))
    XL = (B * float(flight.mass.XB) - W * XG) / (B - W)
    ZL = (B * float(flight.mass.ZB) - W * ZG) / (B - W)
    expected = math.atan((XL - float(flight.XC)) / (ZL - float(flight.ZC)))
    assert float(statics.trim(flight, 0.0).alpha) == pytest.approx(expected, abs=1e-10)


def test_tether_weight_at_the_confluence_point_does_not_move_the_trim(flight):
    """A weight hung at the confluence point has no moment about it: including the tether's
    weight there (one reading of 'combined mass') leaves the trim unchanged."""
    WS, XS, ZS = (float(x) for x in (flight.mass.structural_weight, flight.mass.XS, flight.mass.ZS))
    Wt = float(flight.tether.unit_weight * flight.tether.length)
    XC, ZC = float(flight.XC), float(flight.ZC)
    heavier = jaxstat.load_vehicle("flight-trial", set={"WS": WS + Wt, "XS": (WS * XS + Wt * XC) / (WS + Wt),
                                                        "ZS": (WS * ZS + Wt * ZC) / (WS + Wt)})
    np.testing.assert_allclose(_trims(heavier), _trims(flight), atol=1e-10)


def test_helium_purity_does_not_move_the_trim_at_the_table_s_mass_and_cm(flight):
    """Only B, the total weight and the combined CM enter the balance (eq 3.14 with Bg - WS = B - W)."""
    rho = flight.air_density()

    def at_table(purity):
        gas = jaxstat.load_vehicle("flight-trial", set={"gas.purity": purity}).gas_weight(rho)
        v = jaxstat.load_vehicle("flight-trial", set={"gas.purity": purity, "WS": T52["mb_kg"] * G - float(gas),
                                                      "XG": T52["XG_m"], "ZG": T52["ZG_m"]})
        assert float(v.total_mass(rho)) == pytest.approx(T52["mb_kg"], abs=1e-9)
        return _trims(v)

    np.testing.assert_allclose(at_table(1.0), at_table(float(flight.purity)), atol=1e-10)


def test_pitch_rises_with_the_wind(flight):
    """§5.8: 'increasing the wind speed increases the pitch angle' (2.5 to 4.6 m/s)."""
    assert np.all(np.diff(_trims(flight, (2.5, 3.0, 3.5, 4.0, 4.6))) > 0.0)


@pytest.mark.xfail(strict=True, reason=(
    "§5.9's equilibrium pitch (-8.5 deg at 2.5 m/s, -7.3 deg at 4.6 m/s) is not reproduced by any "
    "defensible reading of Table 5.2: the adopted one (mb and (XG, ZG) of structure plus helium, B the "
    "total buoyancy) gives -7.27 and -6.17 deg; see docs/validation.md §5.8-5.9"))
def test_thesis_equilibrium_pitch_range(flight):
    lo, hi = REF["equilibrium_pitch_range_deg_for_2.5_to_4.6ms"]
    np.testing.assert_allclose(_trims(flight), np.radians([lo, hi]), atol=PITCH_TOL)


def test_xg_one_digit_misprint_reproduces_the_thesis_pitch_range(flight):
    """The hypothesis the validation notes give: with XG = 18.19 m (Table 5.2's 18.39 with one
    digit changed) the trim matches both printed ends of §5.9's range."""
    lo, hi = REF["equilibrium_pitch_range_deg_for_2.5_to_4.6ms"]
    moved = with_combined_cg(flight, 18.19, T52["ZG_m"])
    np.testing.assert_allclose(_trims(moved), np.radians([lo, hi]), atol=PITCH_TOL)


def test_trim_gradient_in_the_combined_xg(flight):
    ZG = T52["ZG_m"]

    def theta(XG):
        return statics.trim(with_combined_cg(flight, XG, ZG), 2.5).alpha

    grad = float(jax.grad(theta)(T52["XG_m"]))
    assert grad == pytest.approx(central_fd(theta, T52["XG_m"]), rel=1e-6)
    assert grad > 0.0  # the CM further aft raises the nose
