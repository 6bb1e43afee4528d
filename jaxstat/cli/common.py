"""What every command of the CLI layer shares (``jaxstat`` and ``jaxstat-optimize``):
argument parsing, ranges, vehicle options, output, atomic writes, and the one error report.

Public within the CLI layer: ``jaxstat.cli.*`` and ``optimize/cli.py`` use it. Parsing a
string into a number is the CLI's job and happens here; checking the number's range is the
library's where the library checks it (``jaxstat.errors.InputError``), and the CLI maps the
library's argument name to its flag (``jaxstat.cli._flags``) when it reports the error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np

from ..errors import InputError, SolveError
from ._flags import flag_for


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit status 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


# --- parsing strings into numbers -------------------------------------------------------
def parse_range(text, flag, *, minimum=None, maximum=None, exclusive_max=False):
    """'start:stop:step' (stop included) or 'a,b,c' or one number -> 1-D numpy array.

    ``flag`` is the command-line flag the text came from (``"--speed"``): errors name it."""
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
        else:
            parts = None
            values = np.array([float(p) for p in text.split(",")])
    except ValueError:
        raise InputError(flag, f"{text!r} is not a number, a comma list or start:stop:step") from None
    if parts is not None:
        start, stop, step = parts
        if not (step > 0 and stop >= start):
            raise InputError(flag, f"{text}: need start <= stop and step > 0 in start:stop:step")
        n = int(math.floor((stop - start) / step + 1e-9)) + 1
        values = start + step * np.arange(n)
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise InputError(flag, f"{text!r}: no finite values")
    if minimum is not None and np.any(values < minimum):
        raise InputError(flag, f"{text}: values must be >= {minimum}")
    if maximum is not None and (np.any(values >= maximum) if exclusive_max else np.any(values > maximum)):
        raise InputError(flag, f"{text}: values must be {'<' if exclusive_max else '<='} {maximum}")
    return values


def parse_float(text, flag, *, minimum=None, maximum=None):
    """One finite number from ``text`` (a string or a number); errors name ``flag``."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(flag, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(flag, f"{text!r}: must be finite")
    if minimum is not None and value < minimum:
        raise InputError(flag, f"{value:g}: must be >= {minimum:g}")
    if maximum is not None and value > maximum:
        raise InputError(flag, f"{value:g}: must be <= {maximum:g}")
    return value


def parse_int(text, flag, *, minimum=None):
    """One integer from ``text`` ('100', not '100.0'); errors name ``flag``."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise InputError(flag, f"{text!r} is not an integer") from None
    if minimum is not None and value < minimum:
        raise InputError(flag, f"{value}: must be an integer >= {minimum}")
    return value


def parse_angle_deg(text, flag):
    """Angles of attack in degrees (a range as ``parse_range``), each below 90 deg in size."""
    values = parse_range(text, flag)
    if np.any(np.abs(values) >= 90.0):
        raise InputError(flag, f"{text}: |alpha| must be below 90 deg")
    return values


def key_values(items, flag):
    """['KEY=VALUE', ...] -> {KEY: float(VALUE)}."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(flag, f"{item!r}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise InputError(flag, f"{item!r}: the value must be a number") from None
    return out


# --- options every command shares -------------------------------------------------------
def add_vehicle_options(p, default="test-aerostat"):
    p.add_argument("--vehicle", default=default, help="built-in vehicle name or TOML path")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="set a vehicle value (repeatable)")
    p.add_argument("--scale", action="append", metavar="KEY=FACTOR", help="scale a vehicle value (repeatable)")


def add_output_options(p, plot=True):
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    if plot:
        p.add_argument("--plot", metavar="FILE.png", help="write a figure")


def vehicle_options(args):
    """The keyword arguments of ``load_vehicle`` from --set/--scale."""
    return {"set": key_values(args.set, "--set"), "scale": key_values(args.scale, "--scale")}


def vehicle_from_args(args, **kwargs):
    """``load_vehicle(--vehicle, set=--set, scale=--scale, **kwargs)``."""
    from ..vehicle import load_vehicle

    return load_vehicle(args.vehicle, **vehicle_options(args), **kwargs)


# --- output -----------------------------------------------------------------------------
def tolist(x):
    """Arrays -> JSON-ready lists; non-finite floats -> None (JSON has no inf/NaN)."""
    arr = np.asarray(x)
    if arr.dtype == bool:
        return arr.tolist()
    arr = arr.astype(float)
    out = arr.tolist()

    def clean(v):
        if isinstance(v, list):
            return [clean(u) for u in v]
        return v if math.isfinite(v) else None

    return clean(out)


def emit(args, payload, text_lines=None):
    """Print the JSON document (--json) or a human-readable summary."""
    if getattr(args, "json", False):
        sys.stdout.write(json.dumps(payload) + "\n")
    else:
        for line in text_lines or [json.dumps(payload, indent=1)]:
            print(line)


def note(prog, text):
    """A one-line note on stderr (the run goes on)."""
    sys.stderr.write(f"{prog}: note: {text}\n")


def atomic_write(path, write_fn, suffix=None, flag="output"):
    """Write a file whole or not at all: write_fn(tmp_path), then rename over ``path``."""
    directory = os.path.dirname(os.path.abspath(path)) or "."
    if not os.path.isdir(directory):
        raise InputError(flag, f"{path}: directory {directory} does not exist")
    suffix = suffix if suffix is not None else os.path.splitext(path)[1]
    fd, tmp = tempfile.mkstemp(dir=directory, suffix=suffix, prefix=".tmp-")
    os.close(fd)
    try:
        write_fn(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def check_figure_path(path, flag="--plot"):
    """Before the work: the figure file must end in .png and its directory exist."""
    if not path.lower().endswith(".png"):
        raise InputError(flag, f"{path}: the figure file must end in .png")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(flag, f"{path}: directory {folder} does not exist")


def load_plotting():
    """``jaxstat.plotting``, with matplotlib's non-interactive Agg backend selected first
    (once: the CLI only writes files)."""
    import matplotlib

    if matplotlib.get_backend().lower() != "agg":
        matplotlib.use("Agg")
    from .. import plotting as module

    return module


def save_figure(fig, path, flag="--plot"):
    if not path.lower().endswith(".png"):
        raise InputError(flag, f"{path}: the figure file must end in .png")
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"), suffix=".png", flag=flag)
    import matplotlib.pyplot as plt

    plt.close(fig)


# --- the one error report ---------------------------------------------------------------
def run_command(prog, command, func, *args):
    """Run a subcommand's handler; report bad input and failed solves BY TYPE, one line,
    exit status 2: ``PROG CMD: error: <flag>: <message>`` for ``InputError`` (its library
    argument name mapped to the command's flag), ``PROG CMD: error: <what>: <message>`` for
    ``SolveError``. Anything else is a bug and keeps its traceback."""
    try:
        func(*args)
    except InputError as e:
        sys.stderr.write(f"{prog} {command}: error: {flag_for(command, e.argument)}: {e.message}\n")
        return 2
    except SolveError as e:
        sys.stderr.write(f"{prog} {command}: error: {e.what}: {e.message}\n")
        return 2
    return 0


__all__ = [
    "Parser", "add_output_options", "add_vehicle_options", "atomic_write", "check_figure_path", "emit",
    "key_values", "load_plotting", "note", "parse_angle_deg", "parse_float", "parse_int", "parse_range",
    "run_command", "save_figure", "tolist", "vehicle_from_args", "vehicle_options",
]
