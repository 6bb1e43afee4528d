"""Vehicle files, --set/--scale, and the CLI contract of chapters 2-3."""

import json
from importlib import resources

import numpy as np
import pytest
import tomllib
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jaxstat
from jaxstat.errors import InputError
from jaxstat.vehicle import build_vehicle, validate

from .helpers import error_lines, run_cli, thesis_tables

BUILTIN = {n: tomllib.loads(resources.files("jaxstat").joinpath("vehicles", f"{n}.toml").read_text())
           for n in jaxstat.vehicle_names()}




def test_builtin_vehicles_load():
    assert set(jaxstat.vehicle_names()) >= {"test-aerostat", "small-aerostat"}
    for name in jaxstat.vehicle_names():
        v = jaxstat.load_vehicle(name)
        assert float(v.envelope.reference_area) == pytest.approx(float(v.envelope.hull_volume) ** (2 / 3))


def test_set_xg_moves_structure_so_combined_cg_lands_there():
    v = jaxstat.load_vehicle("test-aerostat", set={"XG": 18.5, "ZG": 2.0})
    XG, ZG = v.centre_of_mass(v.air_density())
    assert float(XG) == pytest.approx(18.5, abs=1e-10) and float(ZG) == pytest.approx(2.0, abs=1e-10)


def test_scale_keys():
    v0 = jaxstat.load_vehicle("test-aerostat")
    v = jaxstat.load_vehicle("test-aerostat", scale={"XC": 1.1, "CL": 0.9, "mass.structural_weight_N": 1.05})
    assert float(v.XC) == pytest.approx(1.1 * float(v0.XC))
    assert float(v.aero.CL_scale) == pytest.approx(0.9)
    WS = thesis_tables()["table_3_2_test_aerostat_ISA15"]["WS_N"]
    assert float(v.mass.structural_weight) == pytest.approx(1.05 * WS)


@pytest.mark.parametrize("source,kind", [("fit", "PolynomialAero"), ("cfd", "TableAero"),
                                         ("wind-tunnel", "TableAero"), ("semi-empirical", "SemiEmpiricalAero")])
def test_aero_source_overrides_the_file_and_keeps_the_curve_scales(source, kind):
    v = jaxstat.load_vehicle("test-aerostat", aero_source=source, scale={"CL": 1.1})
    assert type(v.aero.static).__name__ == kind
    CL0 = v.aero.static.coefficients(0.1)[0]
    assert float(v.aero.coefficients(0.1)[0]) == pytest.approx(1.1 * float(CL0), rel=1e-15)
    # the rest of the vehicle is the file's
    assert float(v.XC) == float(jaxstat.load_vehicle("test-aerostat").XC)


def test_aero_source_errors_name_the_argument_or_the_missing_key():
    with pytest.raises(InputError) as e:
        jaxstat.load_vehicle("test-aerostat", aero_source="lookup")
    assert e.value.argument == "aero_source" and "semi-empirical" in e.value.message
    with pytest.raises(InputError) as e:  # the small aerostat has no [aero.semi_empirical] table
        jaxstat.load_vehicle("small-aerostat", aero_source="semi-empirical")
    assert e.value.argument.startswith("aero.semi_empirical.")


def test_set_scale_errors_name_set_or_scale():
    with pytest.raises(InputError, match="did you mean") as e:
        jaxstat.load_vehicle("test-aerostat", set={"XQ": 3.0})
    assert e.value.argument == "set"
    with pytest.raises(InputError) as e:
        jaxstat.load_vehicle("test-aerostat", scale={"XG": "big"})
    assert e.value.argument == "scale" and "XG" in e.value.message
    with pytest.raises(InputError) as e:
        jaxstat.load_vehicle("no-such-vehicle")
    assert e.value.argument == "vehicle"


@pytest.mark.parametrize(
    "mutation,match",
    [
        (("mass", "XS_mm", 1.0), "did you mean 'mass.XS_m'"),
        (("envelope", "gas_volume_m3", -5.0), "envelope.gas_volume_m3"),
        (("envelope", "max_diameter_m", "big"), "must be a number"),
        (("mass", "structural_weight_N", 1e6), "cannot fly"),
        (("gas", "purity", 1.5), None),
    ],
)
def test_loader_errors_name_the_field(tmp_path, mutation, match):
    data = json.loads(json.dumps(BUILTIN["test-aerostat"]))
    section, key, value = mutation
    data.setdefault(section, {})[key] = value
    if key == "purity":
        del data["gas"]["gross_lift_N"]
        match = "purity"
    with pytest.raises(InputError, match=match):
        build_vehicle(validate(data))


def test_missing_key():
    data = json.loads(json.dumps(BUILTIN["test-aerostat"]))
    del data["confluence"]["XC_m"]
    with pytest.raises(InputError, match="missing") as e:
        validate(data)
    assert e.value.argument == "confluence.XC_m"


def _flat_items(data, prefix=""):
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _flat_items(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


_numeric_keys = [(k, v) for k, v in _flat_items(BUILTIN["test-aerostat"]) if isinstance(v, (int, float))]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(_numeric_keys),
    st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=4), st.booleans(), st.none()),
)
def test_hypothesis_mutations_give_input_error_or_a_valid_vehicle(item, value):
    """A random mutation of a built-in file either loads into a finite vehicle or raises
    InputError naming the mutated field (or the derived quantity it breaks) - never another error."""
    key, _ = item
    data = json.loads(json.dumps(BUILTIN["test-aerostat"]))
    parts = key.split(".")
    d = data
    for p in parts[:-1]:
        d = d[p]
    d[parts[-1]] = value
    try:
        v = build_vehicle(validate(data))
    except InputError as e:
        assert e.argument == key or key in e.message, (key, str(e))
        return
    rho = v.air_density()
    assert np.isfinite(float(v.gross_lift(rho)))


def test_cli_atmosphere_contract():
    rc, out, _ = run_cli("atmosphere", "--height", "1000", "--delta-t", "15", "--json")
    d = json.loads(out)
    assert rc == 0 and set(d) == {"density_kgm3", "temperature_K", "pressure_Pa", "helium_density_kgm3",
                                  "line_of_sight_km"}
    assert abs(d["density_kgm3"] - 1.0554) < 5e-5


def test_cli_hull_contract():
    rc, out, _ = run_cli("hull", "--diameter", "11.1", "--json")
    d = json.loads(out)
    assert rc == 0 and set(d) == {"volume_m3", "cb_from_nose_m", "surface_area_m2", "centre_of_surface_from_nose_m",
                                  "length_m", "fineness_ratio_equivalent"}


@pytest.mark.parametrize("method", ["semi-empirical", "cfd", "wind-tunnel", "fit"])
def test_cli_aero_contract(method):
    rc, out, _ = run_cli("aero", "--method", method, "--alpha=-20:20:2", "--json")
    d = json.loads(out)
    assert rc == 0 and set(d) == {"alpha_deg", "CL", "CD", "Cmn"} and len(d["CL"]) == 21


def test_cli_tension_contract():
    rc, out, _ = run_cli("tension", "--vehicle", "small-aerostat", "--alpha", "5", "--speed", "5:25:5", "--json")
    d = json.loads(out)
    assert rc == 0 and d["speed_ms"] == [5.0, 10.0, 15.0, 20.0, 25.0]
    assert d["T1_N"][-1] == pytest.approx(2870.59, rel=2e-4)


def test_cli_trim_sensitivity_moment_contracts(tmp_path):
    rc, out, _ = run_cli("trim", "--speed", "0:25:1", "--delta-t", "15", "--json", "--plot", str(tmp_path / "t.png"))
    d = json.loads(out)
    assert rc == 0 and set(d) == {"speed_ms", "alpha_trim_deg", "dCmg_dalpha_per_rad", "stable", "T1_N", "gamma1_deg"}
    assert len(d["speed_ms"]) == 26 and (tmp_path / "t.png").stat().st_size > 1000
    assert d["dCmg_dalpha_per_rad"][0] is None  # infinite at zero wind (JSON has no inf)
    rc, out, _ = run_cli("sensitivity", "--speed", "25", "--delta-t", "15", "--json")
    d = json.loads(out)
    for k in ("XC", "ZC", "XG", "ZG", "XB", "ZB", "CL", "CD", "Cmn", "Bg", "WS"):
        assert k in d["dalpha_trim_dparam"] and k in d["dslope_dparam"] and k in d["units"]
    assert d["units"]["XC"] == "rad/m"
    rc, out, _ = run_cli("moment", "--speed", "5", "--alpha=-10:10:0.5", "--delta-t", "15", "--json")
    d = json.loads(out)
    assert rc == 0 and len(d["alpha_deg"]) == 41 and len(d["Cmg"]) == 41


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["tension", "--vehicle", "no-such"], "built-in vehicle"),
        (["tension", "--speed=-5:5:1"], "--speed"),
        (["tension", "--alpha", "90"], "90"),
        (["trim", "--speed", "0:a:1"], "--speed"),
        (["trim", "--set", "XQ=3"], "did you mean"),
        (["trim", "--scale", "XG=1.5", "--speed", "0"], "error: trim: "),
        (["atmosphere", "--purity", "0"], "purity"),
        (["hull", "--diameter", "-1"], "diameter"),
    ],
)
def test_cli_bad_input_one_line_exit_2(argv, needle):
    rc, out, err = run_cli(*argv)
    assert rc == 2 and needle in err and len(error_lines(err)) == 1 and "Traceback" not in err


def test_plot_written_whole_or_not_at_all(tmp_path):
    rc, _, err = run_cli("tension", "--plot", str(tmp_path / "missing-dir" / "f.png"))
    assert rc == 2 and not (tmp_path / "missing-dir").exists()
    rc, _, _ = run_cli("aero", "--method", "cfd", "--plot", str(tmp_path / "a.png"))
    assert rc == 0 and (tmp_path / "a.png").exists() and not list(tmp_path.glob(".tmp-*"))


def test_atmosphere_and_hull_default_to_the_vehicle():
    rc, out, _ = run_cli("atmosphere", "--vehicle", "small-aerostat", "--json")
    assert rc == 0 and abs(json.loads(out)["density_kgm3"] - 1.1531) < 5e-5  # 100 m, ISA+15
    rc, out, _ = run_cli("hull", "--vehicle", "small-aerostat", "--json")
    assert rc == 0 and json.loads(out)["length_m"] == pytest.approx(3.05 * 5.55)
    rc, _, err = run_cli("atmosphere", "--height", "20000")
    assert rc == 2 and "--height" in err
