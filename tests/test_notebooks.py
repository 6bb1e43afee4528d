"""Every notebook (jupytext percent scripts in notebooks/) runs to the end.

One runs as a user meets it, a fresh Python process (its first cell is a notebook's first
cell: the imports and the cache set themselves up); the others run inside the test process,
so that they reuse what the tests have already compiled and imported there instead of
paying a new process's start, its imports and its first-time operations again (about 40 CPU
seconds of a cold suite, measured). Each runs from the repository root, as a notebook
kernel opened there, with matplotlib's Agg backend; afterwards its figures are closed and
sys.path, sys.argv, the working directory and matplotlib's rcParams are as before. A notebook
still running after TIMEOUT_S ends the worker with every thread's traceback (as the
subprocess's timeout did), so a hang is a failure, not a wait. conftest.py runs the notebooks
after every other test.
"""

import faulthandler
import os
import pathlib
import runpy
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.py"))
FRESH_PROCESS = "01_inputs"
"""The notebook run in a fresh process (the cheapest: it compiles least)."""
TIMEOUT_S = 600


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch):
    if path.stem == FRESH_PROCESS:
        env = {**os.environ, "MPLBACKEND": "Agg"}
        proc = subprocess.run([sys.executable, str(path)], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=TIMEOUT_S)
        assert proc.returncode == 0, proc.stderr[-3000:]
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", [str(path)])
    monkeypatch.setattr(sys, "path", list(sys.path))
    faulthandler.dump_traceback_later(TIMEOUT_S, exit=True)
    try:
        with matplotlib.rc_context():
            runpy.run_path(str(path), run_name="__main__")
    finally:
        faulthandler.cancel_dump_traceback_later()
        plt.close("all")


def test_the_fresh_process_notebook_exists():
    assert FRESH_PROCESS in [p.stem for p in NOTEBOOKS]
