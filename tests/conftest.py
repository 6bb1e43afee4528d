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


# --- distribution over pytest-xdist workers (``pytest -n auto``; pyproject's addopts give
# ``--dist loadgroup --no-loadscope-reorder``) -------------------------------------------
# Each test file is one work unit (an xdist_group), so its module-scoped fixtures and the
# programs its tests share are compiled once, in one worker, instead of once per worker.
# The files whose tests share nothing but a subprocess each (the notebooks) are spread test by
# test. Units start longest first (longest-processing-time scheduling), so the workers finish
# together: SECONDS holds each unit's time, measured on the 2-core machine (``--durations``),
# rounded; an unlisted file counts as short. Refresh it when a file's time changes a lot.
SPREAD = {"test_notebooks.py"}
SECONDS = {}


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.path.name not in SPREAD:
            item.add_marker(pytest.mark.xdist_group(item.path.name))

    def cost(item):
        return SECONDS.get(item.path.name if item.path.name not in SPREAD else item.name, 0.0)

    items.sort(key=lambda item: -cost(item))  # stable: a file's tests keep their order
