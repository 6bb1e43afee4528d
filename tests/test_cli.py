"""The CLI layer's contract: one package, errors reported by type (never by scraping a
message), library argument names mapped to flags, one line and exit status 2, no traceback,
and ``jaxstat --help`` without diffrax or matplotlib."""

import io
import json
import pathlib
import re
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout

import pytest

from jaxstat import cli
from jaxstat.cli._flags import flag_for
from jaxstat.cli.common import parse_float, parse_int, parse_range, run_command
from jaxstat.errors import InputError, SolveError

ROOT = pathlib.Path(__file__).resolve().parents[1]


def run_cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            rc = cli.main(list(argv))
        except SystemExit as e:
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def one_line_error(rc, err, prefix):
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err and "JIT" not in err, err
    assert err.startswith(prefix), err


# --- the flag table -----------------------------------------------------------------------
@pytest.mark.parametrize("command, argument, flag", [
    ("trim", "speed", "--speed"),
    ("trim", "delta_T", "--delta-t"),
    ("cable", "elements", "--elements"),
    ("atmosphere", "height", "--height"),
    ("cable", "height", "--hold-height"),       # hold_height(height=...) is --hold-height
    ("cable", "hold_height", "--hold-height"),
    ("cable", "wind", "--wind-profile"),
    ("cable", "speeds", "--wind-profile"),      # a wind table's speeds column
    ("stability", "speeds", "--speed"),
    ("simulate", "duration", "--duration"),
    ("simulate", "save_every", "--save-every"),
    ("simulate", "solver", "--solver"),
    ("simulate", "wind_csv", "--wind-csv"),
    ("simulate", "tether_unit_mass", "--tether-unit-mass"),
    ("simulate", "nodes", "--nodes"),
    ("montecarlo", "mean_speed", "--mean-wind"),
    ("tension", "alpha", "--alpha"),
    ("atmosphere", "purity", "--purity"),
    ("hull", "diameter", "--diameter"),
    ("aero", "aero_source", "--method"),
    ("trim", "set", "--set"),
    ("trim", "vehicle", "--vehicle"),
    ("confluence", "bounds", "--bounds"),
    ("confluence", "speeds", "--speeds"),
    ("trim", "mass.XS_m", "mass.XS_m"),          # vehicle keys print as they are
    ("cable", "gamma1", "gamma1"),               # no flag: the library's name
    ("trim", "--speed", "--speed"),              # the CLI's own parsing names the flag
])
def test_flag_for(command, argument, flag):
    assert flag_for(command, argument) == flag


# --- errors by type -----------------------------------------------------------------------
def _report(func):
    err = io.StringIO()
    with redirect_stderr(err):
        rc = run_command("jaxstat", "trim", func)
    return rc, err.getvalue()


def test_input_error_names_the_flag():
    def func():
        raise InputError("delta_T", "must be within +-100 K of ISA, got 200")

    rc, err = _report(func)
    assert rc == 2 and err == "jaxstat trim: error: --delta-t: must be within +-100 K of ISA, got 200\n"


def test_solve_error_names_the_solve():
    def func():
        raise SolveError("trim", "the trim solve did not converge (at 5 m/s, ISA+15 K)")

    rc, err = _report(func)
    assert rc == 2 and err == "jaxstat trim: error: trim: the trim solve did not converge (at 5 m/s, ISA+15 K)\n"


def test_other_errors_are_not_scraped():
    """A RuntimeError (e.g. equinox.error_if inside jit) is a bug in the CLI's call (it must
    call with throw=False and check the result on the host): it is not turned into a message."""

    def func():
        raise RuntimeError("some message\n-------\nAbove is the stack outside of JIT")

    with pytest.raises(RuntimeError):
        _report(func)


# --- the CLI's own parsing (strings into numbers) -----------------------------------------
def test_parsing_errors_name_the_flag():
    with pytest.raises(InputError) as e:
        parse_range("5:1:1", "--speed")
    assert e.value.argument == "--speed" and "start <= stop" in e.value.message
    with pytest.raises(InputError) as e:
        parse_range("0:a:1", "--speed")
    assert e.value.argument == "--speed" and "not a number" in e.value.message
    with pytest.raises(InputError) as e:
        parse_float("x", "--duration")
    assert e.value.argument == "--duration"
    with pytest.raises(InputError) as e:
        parse_int("2.5", "--elements")
    assert e.value.argument == "--elements"
    assert parse_int(" 7 ", "--nodes") == 7


@pytest.mark.parametrize("argv, prefix, needle", [
    (["trim", "--speed", "5:1:1"], "jaxstat trim: error: --speed: ", "start <= stop"),
    (["trim", "--speed", "0:a:1"], "jaxstat trim: error: --speed: ", "not a number"),
    (["cable", "--elements", "ten"], "jaxstat cable: error: --elements: ", "not an integer"),
    (["trim", "--set", "XG"], "jaxstat trim: error: --set: ", "KEY=VALUE"),
    (["atmosphere", "--height", "20000"], "jaxstat atmosphere: error: --height: ", "11000"),
    (["tension", "--plot", "f.pdf"], "jaxstat tension: error: --plot: ", ".png"),
])
def test_cli_parse_errors_one_line(argv, prefix, needle):
    rc, out, err = run_cli(*argv)
    one_line_error(rc, err, prefix)
    assert needle in err and out == ""


# --- library errors through the CLI: the library's name, the user's flag ------------------
@pytest.mark.parametrize("argv, prefix, needle", [
    (["cable", "--elements", "0", "--alpha", "5"], "jaxstat cable: error: --elements: ", "1"),
    (["cable", "--hold-height", "-5", "--alpha", "5"], "jaxstat cable: error: --hold-height: ", "-5"),
    (["cable", "--method", "neumark", "--wind-profile", "power:0.14", "--alpha", "5"],
     "jaxstat cable: error: --wind-profile: ", "uniform"),
    (["simulate", "--duration", "-1"], "jaxstat simulate: error: --duration: ", "-1"),
    (["simulate", "--save-every", "0", "--duration", "10"], "jaxstat simulate: error: --save-every: ", "0"),
    (["simulate", "--solver", "euler", "--duration", "10"], "jaxstat simulate: error: --solver: ", "rodas4"),
    (["simulate", "--nodes", "0", "--duration", "10"], "jaxstat simulate: error: --nodes: ", "0"),
    (["simulate", "--tether-unit-mass", "-1", "--duration", "10"],
     "jaxstat simulate: error: --tether-unit-mass: ", "-1"),
    (["simulate", "--scenario", "csv", "--duration", "10"], "jaxstat simulate: error: --wind-csv: ", ""),
    (["simulate", "--wind-csv", "w.csv", "--duration", "10"], "jaxstat simulate: error: --wind-csv: ", "csv"),
    (["simulate", "--scenario", "thesis-sim9", "--duration", "10"], "jaxstat simulate: error: --scenario: ",
     "thesis-sim1"),
    (["response", "--case", "LO9"], "jaxstat response: error: --case: ", "LO1"),
    (["response", "--speed", "0.1"], "jaxstat response: error: --speed: ", "0.1"),
    (["stability", "--speed", "0.1"], "jaxstat stability: error: --speed: ", "0.1"),
])
def test_library_input_errors_name_the_flag(argv, prefix, needle):
    rc, out, err = run_cli(*argv)
    one_line_error(rc, err, prefix)
    assert needle in err and out == ""


def test_failed_trim_is_a_solve_error_in_one_line():
    rc, out, err = run_cli("trim", "--speed", "5", "--set", "WS=18000", "--json")
    one_line_error(rc, err, "jaxstat trim: error: trim: ")
    assert "no stable trim angle" in err and "(at 5 m/s, ISA+15 K)" in err and out == ""


def test_failed_cable_trim_says_how_to_go_on():
    rc, out, err = run_cli("cable", "--speed", "5", "--set", "WS=18000")
    one_line_error(rc, err, "jaxstat cable: error: trim: ")
    assert "--alpha" in err


def test_vehicle_key_errors_print_the_key():
    rc, out, err = run_cli("trim", "--set", "XQ=3")
    one_line_error(rc, err, "jaxstat trim: error: ")
    assert "did you mean" in err


# --- one package, light --help ------------------------------------------------------------
def _imported_by(*argv):
    """The top-level modules imported by ``python -X importtime -m jaxstat.cli ARGV``."""
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "jaxstat.cli", *argv], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    names = set()
    for line in r.stderr.splitlines():
        m = re.match(r"import time:\s+\d+ \|\s+\d+ \|\s*(\S+)", line)
        if m:
            names.add(m.group(1).strip())
    return r.stdout, names


@pytest.mark.parametrize("argv", [["--help"], ["simulate", "--help"]])
def test_help_imports_no_diffrax_optax_matplotlib(argv):
    out, names = _imported_by(*argv)
    assert "usage: jaxstat" in out
    assert "jaxstat.cli" in names
    for heavy in ("diffrax", "optax", "matplotlib", "jaxstat.dynamics", "jaxstat.plotting"):
        assert heavy not in names, heavy


def test_help_lists_every_subcommand():
    out, _ = _imported_by("--help")
    for name in ("atmosphere", "hull", "aero", "tension", "trim", "sensitivity", "moment", "cable", "stability",
                 "response", "simulate", "montecarlo"):
        assert name in out


def test_plotting_import_selects_no_backend():
    code = ("import sys, jaxstat.plotting as p; assert callable(p.trim_figure); "
            "print('matplotlib' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "False"


def test_only_the_cli_layer_imports_cli_and_plotting():
    pattern = re.compile(r"^\s*(from\s+(jaxstat\.|\.+)(cli|plotting)\b|import\s+jaxstat\.(cli|plotting)\b)", re.M)
    offenders = []
    for path in (ROOT / "jaxstat").rglob("*.py"):
        rel = path.relative_to(ROOT / "jaxstat").parts
        if rel[0] in ("cli", "plotting"):
            continue
        if pattern.search(path.read_text()):
            offenders.append(str(path))
    assert not offenders
    assert not (ROOT / "jaxstat" / "cli.py").exists()
    for old in ("_cli_common.py", "plotting.py", "tether/command.py", "linear/command.py", "dynamics/command.py",
                "dynamics/plotting.py"):
        assert not (ROOT / "jaxstat" / old).exists(), old


def test_json_contract_unchanged():
    rc, out, err = run_cli("atmosphere", "--height", "1000", "--delta-t", "15", "--json")
    assert rc == 0, err
    assert set(json.loads(out)) == {"density_kgm3", "temperature_K", "pressure_Pa", "helium_density_kgm3",
                                    "line_of_sight_km"}
