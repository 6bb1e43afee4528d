import os
import pathlib

import jax

jax.config.update("jax_enable_x64", True)

import pytest  # noqa: E402

DATA = pathlib.Path(__file__).parent / "data"


@pytest.fixture(scope="session")
def data_dir():
    return DATA


@pytest.fixture(scope="session")
def test_aerostat():
    import jaxstat

    return jaxstat.load_vehicle("test-aerostat")


@pytest.fixture(scope="session")
def small_aerostat():
    import jaxstat

    return jaxstat.load_vehicle("small-aerostat")


os.environ.setdefault("MPLBACKEND", "Agg")
