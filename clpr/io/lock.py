"""One writer per folder: an exclusive lock held for the writer's lifetime.

``FolderLock(folder)`` takes ``flock`` on ``folder/.clpr.lock`` and writes its pid there. A
second writer (another ``clpr train --resume``, a sweep worker and a hand-started command) is
refused in one line naming the holder's pid. The operating system releases the lock when its
process dies however it dies (kill -9 included), so a stale lock of a dead process is simply
taken over; the file itself stays (removing it would let two writers lock two different
files). Where ``fcntl`` does not exist (Windows) no lock is taken.
"""

from __future__ import annotations

import os
from pathlib import Path

from clpr.errors import ClprError

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None

LOCK_FILE = ".clpr.lock"


class FolderLock:
    def __init__(self, folder: Path, what: str = "run folder") -> None:
        self.folder, self.what = Path(folder), what
        self.handle = None

    def __enter__(self) -> "FolderLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def acquire(self) -> None:
        if fcntl is None:
            return
        path = self.folder / LOCK_FILE
        handle = open(path, "a+")
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            handle.close()
            raise ClprError(
                f"{self.folder}: {self.what} in use by another clpr process (pid {holder}); "
                "wait for it to finish or stop it"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        self.handle = handle

    def release(self) -> None:
        if self.handle is not None:
            fcntl.flock(self.handle.fileno(), fcntl.LOCK_UN)
            self.handle.close()
            self.handle = None


def refuse_if_locked(folder: Path, what: str = "run folder") -> None:
    """Refused while a writer holds the folder (before replacing it with ``--force``, before
    extending a run). Only looks: the lock file is opened read-only, nothing is written."""
    path = Path(folder) / LOCK_FILE
    if fcntl is None or not path.is_file():
        return
    with open(path) as handle:
        try:
            fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = handle.read().strip() or "unknown"
            raise ClprError(
                f"{folder}: {what} in use by another clpr process (pid {holder}); "
                "wait for it to finish or stop it"
            ) from None
        fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
