"""HDF5 files written atomically: a crash leaves no file or a whole one, never half of one."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import h5py


@contextlib.contextmanager
def written_atomically(path: Path):
    """An open h5py.File to fill; on leaving the block it is flushed, fsynced and renamed to
    ``path`` (a temporary file beside it until then, removed if the block raises)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(f".{path.name}.tmp")
    try:
        with h5py.File(temporary, "w") as f:
            yield f
            f.flush()
        with open(temporary, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)
