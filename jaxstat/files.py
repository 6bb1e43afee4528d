"""Files written whole or not at all: the one atomic writer behind the command lines' outputs,
the compilation cache's entries and a study's results (only the standard library)."""

from __future__ import annotations

import os
import tempfile

# the process's umask, read once at import (reading it means setting it, which a thread creating
# files at that moment would see)
_UMASK = os.umask(0)
os.umask(_UMASK)


def write_whole(path, write, *, suffix="", fsync=False):
    """``write(tmp)`` fills a temporary file in the directory of ``path``, which is then renamed
    over ``path`` (atomic on POSIX and Windows): a reader finds the previous file or the new one,
    never a part. The file gets the usual mode (0666 less the umask; ``mkstemp`` makes 0600).
    fsync: flush the data to disk before the rename (results that must outlive a crash). On any
    failure the temporary file is removed and the exception propagates; a previous file at
    ``path`` is left as it was."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, suffix=suffix, prefix=".tmp-")
    os.close(fd)
    try:
        write(tmp)
        if fsync:
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
        tmp = None
    finally:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)


__all__ = ["write_whole"]
