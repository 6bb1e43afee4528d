"""Studies of many runs -- Monte Carlo peak tensions, design sweeps -- split into chunks that
run on one process or on many (``jax.distributed`` on CPU, one machine or several), each
chunk stored as it finishes so a killed study resumes where it stopped.

- ``chunk_ranges``, ``assign_chunks``: the deterministic split (a run depends only on its index).
- ``ResultsStore``: the append-only results directory (a manifest, one npz per chunk).
- ``Runtime``: one process's membership of a study on jax.distributed (barriers, gathers).
- ``run_chunks``: the chunk loop of every study.
- ``MonteCarlo``, ``summarize``: the peak-tension study; ``Sweep``: the design-grid study.

This package sits above ``jaxstat.batch``; importing it starts no JAX backend.
"""

from ._driver import run_chunks
from ._montecarlo import NON_FINITE_PEAK, SAVE_EVERY_S, MonteCarlo, failure_messages, model_digest, summarize
from ._runtime import END_BARRIER_TIMEOUT_S, Runtime, check_port_free, free_port, split_address, wait_reachable
from ._split import assign_chunks, chunk_ranges
from ._store import MANIFEST, ResultsStore
from ._sweep import QUANTITIES, Sweep

__all__ = [
    "END_BARRIER_TIMEOUT_S", "MANIFEST", "NON_FINITE_PEAK", "QUANTITIES", "SAVE_EVERY_S", "MonteCarlo", "ResultsStore",
    "Runtime", "Sweep",
    "assign_chunks", "check_port_free", "chunk_ranges", "failure_messages", "free_port", "model_digest",
    "run_chunks", "split_address", "summarize", "wait_reachable",
]
