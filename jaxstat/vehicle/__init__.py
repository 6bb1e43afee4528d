"""The aerostat (``Aerostat`` and its parts, an ``eqx.Module`` pytree) and its TOML vehicle files."""

from ._files import (
    AERO_SOURCES,
    COMBINED_CG,
    CURVE_SCALES,
    SCHEMA,
    SYMBOLS,
    build_vehicle,
    save_vehicle,
    vehicle_toml,
    load_vehicle,
    read_vehicle_file,
    validate,
    vehicle_names,
)
from ._model import Aerostat, Envelope, MassProperties, Tether, with_combined_cg

__all__ = [
    "AERO_SOURCES",
    "Aerostat",
    "COMBINED_CG",
    "CURVE_SCALES",
    "Envelope",
    "MassProperties",
    "SCHEMA",
    "SYMBOLS",
    "Tether",
    "build_vehicle",
    "save_vehicle",
    "vehicle_toml",
    "load_vehicle",
    "read_vehicle_file",
    "validate",
    "vehicle_names",
    "with_combined_cg",
]
