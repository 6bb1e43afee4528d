"""The deterministic split of a study into chunks and of the chunks over processes.

A run's inputs depend only on its index (and the study's seed), never on the chunk size or
the number of processes: the chunks are consecutive index ranges, and the chunks still to
do are dealt round-robin over the processes.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError


def chunk_ranges(runs, chunk):
    """[(start, stop), ...]: consecutive ranges of ``chunk`` run indices (the last may be
    shorter) covering 0 .. runs-1."""
    runs, chunk = int(runs), int(chunk)
    if runs < 1:
        raise InputError("runs", f"must be at least 1, got {runs}")
    if chunk < 1:
        raise InputError("chunk", f"must be at least 1, got {chunk}")
    return [(start, min(start + chunk, runs)) for start in range(0, runs, chunk)]


def assign_chunks(pending, num_processes, process_id):
    """The chunks of ``pending`` (sorted chunk indices) that process ``process_id`` of
    ``num_processes`` runs: every num_processes-th, starting at its id."""
    pending = np.sort(np.asarray(pending, dtype=np.int64))
    return [int(c) for c in pending[int(process_id)::int(num_processes)]]
