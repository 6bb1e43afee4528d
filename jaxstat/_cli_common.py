"""Shared pieces of the command-line tools: argument parsing, ranges, vehicles, output.

Subcommand modules (``jaxstat/*/command.py``) use these helpers so every command takes the
same --vehicle/--set/--scale/--json/--plot options and reports bad input the same way.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile

import numpy as np

from .errors import InputError


class Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit status 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def parse_range(text, name, *, minimum=None, maximum=None, exclusive_max=False):
    """'start:stop:step' (stop included) or 'a,b,c' or one number -> 1-D numpy array."""
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if step <= 0 or stop < start:
                raise InputError(f"--{name} {text}: need start <= stop and step > 0 in start:stop:step")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = start + step * np.arange(n)
        else:
            values = np.array([float(p) for p in text.split(",")])
    except ValueError:
        raise InputError(f"--{name} {text!r}: not a number, a comma list or start:stop:step") from None
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise InputError(f"--{name} {text!r}: no finite values")
    if minimum is not None and np.any(values < minimum):
        raise InputError(f"--{name} {text}: values must be >= {minimum}")
    if maximum is not None and (np.any(values >= maximum) if exclusive_max else np.any(values > maximum)):
        raise InputError(f"--{name} {text}: values must be {'<' if exclusive_max else '<='} {maximum}")
    return values


def parse_float(text, name, *, minimum=None, maximum=None):
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"--{name} {text!r}: not a number") from None
    if not math.isfinite(value):
        raise InputError(f"--{name} {text!r}: must be finite")
    if minimum is not None and value < minimum:
        raise InputError(f"--{name} {value}: must be >= {minimum}")
    if maximum is not None and value > maximum:
        raise InputError(f"--{name} {value}: must be <= {maximum}")
    return value


def parse_angle_deg(text, name):
    values = parse_range(text, name)
    if np.any(np.abs(values) >= 90.0):
        raise InputError(f"--{name} {text}: |alpha| must be below 90 deg")
    return values


def _key_values(items, flag):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"{flag} {item!r}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise InputError(f"{flag} {item!r}: the value must be a number") from None
    return out


def add_vehicle_options(p, default="test-aerostat"):
    p.add_argument("--vehicle", default=default, help="built-in vehicle name or TOML path")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="set a vehicle value (repeatable)")
    p.add_argument("--scale", action="append", metavar="KEY=FACTOR", help="scale a vehicle value (repeatable)")


def add_output_options(p, plot=True):
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    if plot:
        p.add_argument("--plot", metavar="FILE.png", help="write a figure")


def vehicle_from_args(args):
    from .vehicle import load_vehicle

    return load_vehicle(args.vehicle, set=_key_values(args.set, "--set"), scale=_key_values(args.scale, "--scale"))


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


def atomic_write(path, write_fn, suffix=None):
    """Write a file whole or not at all: write_fn(tmp_path), then rename over ``path``."""
    directory = os.path.dirname(os.path.abspath(path)) or "."
    if not os.path.isdir(directory):
        raise InputError(f"output {path}: directory {directory} does not exist")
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


def save_figure(fig, path):
    if not path.lower().endswith(".png"):
        raise InputError(f"--plot {path}: the figure file must end in .png")
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"), suffix=".png")
