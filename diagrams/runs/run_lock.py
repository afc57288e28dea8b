"""One writer per output directory: a run holds ``.palmgrasp.lock`` in its directory while it
writes there, so a second eval or build into the same ``--out`` is refused, naming the
process that holds it, instead of recording every grasp twice.

The lock is an exclusive ``flock`` on the file, which holds the owner's pid: the kernel drops
it when the owner ends, however it ends, so a lock left by a dead process (``kill -9``, a
crash, a lost machine) is simply taken over. The file is removed when the lock is released.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path

LOCK_FILE = ".palmgrasp.lock"


@contextlib.contextmanager
def directory_lock(directory: Path):
    """Holds the lock of ``directory`` (which must exist) for the block; a ValueError naming
    the holder's pid when another process holds it."""
    path = Path(directory) / LOCK_FILE
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise ValueError(f"output directory '{directory}' is in use by process {holder} (it holds "
                             f"'{path}'); wait for that run to end, or stop it") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the file was removed by its previous holder after we opened it: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)  # removed while held, so nobody locks a file that is gone
        os.close(fd)
