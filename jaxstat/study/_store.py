"""The results store of a study: a directory of one manifest and one npz file per finished
chunk, each written whole or not at all (temporary file, fsync, rename), so a study killed
at any moment loses at most the chunks in flight.

``manifest.json`` holds the study's arguments; a store opened with other arguments is
refused (``InputError("results_dir", ...)``), so a rerun never mixes two studies.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import zipfile

import numpy as np

from ..errors import InputError
from ..files import write_whole

MANIFEST = "manifest.json"
_CHUNK = re.compile(r"^chunk-(\d{6,})\.npz$")


def _reason(error):
    return error.strerror or str(error) or type(error).__name__


def _write_whole(path, write):
    """write(file object) into a file written whole (``jaxstat.files.write_whole``), on disk
    before it takes path's name."""

    def fill(tmp):
        with open(tmp, "wb") as f:
            write(f)

    write_whole(path, fill, suffix=os.path.splitext(path)[1], fsync=True)


def _differences(ours, theirs):
    keys = sorted(set(ours) | set(theirs))
    return [f"{k}: {ours.get(k)!r} here, {theirs.get(k)!r} there" for k in keys if ours.get(k) != theirs.get(k)]


class ResultsStore:
    """The directory ``directory`` of the study described by ``manifest`` (a JSON-ready dict of
    its arguments). Opening creates the directory and the manifest if missing, checks that
    a new file can be written there, and refuses a directory that holds another study."""

    def __init__(self, directory, manifest):
        self.directory = os.path.abspath(str(directory))
        self.manifest = json.loads(json.dumps(manifest, allow_nan=False))  # JSON-ready, compared as read back
        where = self.directory
        if os.path.exists(where) and not os.path.isdir(where):
            raise InputError("results_dir", f"{where}: exists and is not a directory")
        try:
            os.makedirs(where, exist_ok=True)
            fd, probe = tempfile.mkstemp(dir=where, prefix=".tmp-")
            os.close(fd)
            os.unlink(probe)
        except OSError as e:
            raise InputError("results_dir", f"{where}: cannot write there ({_reason(e)})") from None
        path = os.path.join(where, MANIFEST)
        if os.path.exists(path):
            try:
                with open(path) as f:
                    theirs = json.load(f)
            except (OSError, ValueError) as e:
                raise InputError("results_dir", f"{path}: unreadable manifest ({e}); give another directory") from None
            diff = _differences(self.manifest, theirs)
            if diff:
                shown = "; ".join(diff[:4]) + ("; ..." if len(diff) > 4 else "")
                raise InputError("results_dir", f"{where} holds a study with other arguments ({shown}); rerun with "
                                                "the same arguments or give another directory")
        else:
            self._write(path, lambda f: f.write(json.dumps(self.manifest, indent=1, sort_keys=True).encode()),
                        "the manifest")

    def _write(self, path, write, what):
        try:
            _write_whole(path, write)
        except OSError as e:
            done = len(self.finished())
            raise InputError("results_dir", f"{self.directory}: could not write {what}: {_reason(e)} (the {done} "
                                            "finished chunk(s) there are kept; rerun to resume)") from None

    def path(self, index):
        return os.path.join(self.directory, f"chunk-{int(index):06d}.npz")

    def finished(self):
        """The indices of the chunks on disk (a set of int)."""
        try:
            names = os.listdir(self.directory)
        except OSError:
            return set()
        return {int(m.group(1)) for m in map(_CHUNK.match, names) if m}

    def write_chunk(self, index, record):
        """Write chunk ``index``: ``record`` a dict of numpy arrays (no object arrays)."""
        arrays = {k: np.asarray(v) for k, v in record.items()}
        self._write(self.path(index), lambda f: np.savez(f, **arrays), f"chunk {int(index)}")

    def read_chunk(self, index):
        """Chunk ``index`` as written (a dict of numpy arrays)."""
        path = self.path(index)
        try:
            with np.load(path, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, zipfile.BadZipFile) as e:
            raise InputError("results_dir", f"{path}: unreadable chunk ({e}); delete it and rerun to compute it "
                                            "again") from None


__all__ = ["MANIFEST", "ResultsStore"]
