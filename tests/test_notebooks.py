"""Every notebook (jupytext percent scripts in notebooks/) runs to the end.

One runs as a user meets it, a fresh Python process (its first cell is a notebook's first
cell: the imports and the cache set themselves up); the others run inside the test process,
so that they reuse what the tests have already compiled and imported there instead of
paying a new process's start, its imports and its first-time operations again (about 40 CPU
seconds of a cold suite, measured). Each runs from the repository root, as a notebook
kernel opened there, with matplotlib's Agg backend, and its figures are closed afterwards.
"""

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


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, monkeypatch):
    if path.stem == FRESH_PROCESS:
        env = {**os.environ, "MPLBACKEND": "Agg"}
        proc = subprocess.run([sys.executable, str(path)], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr[-3000:]
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(sys, "argv", [str(path)])
    try:
        runpy.run_path(str(path), run_name="__main__")
    finally:
        plt.close("all")


def test_the_fresh_process_notebook_exists():
    assert FRESH_PROCESS in [p.stem for p in NOTEBOOKS]
