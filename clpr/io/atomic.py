"""Atomic writes: a reader sees either the old file or the complete new one, never a torn one.

Every file clpr writes (artifacts, checkpoints, results) goes through ``atomic_write`` or a
``staging_dir``: write into a temporary sibling, fsync, then ``os.replace``.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from clpr.errors import ClprError


def write_error(path: Path, exc: OSError, kept: str) -> ClprError:
    """One line for a failed write: the path, the system's reason (no space, permission
    denied, read-only file system, ...) and what was kept."""
    reason = exc.strerror or type(exc).__name__
    return ClprError(f"{path}: cannot write ({reason}); {kept}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system allows fsync on a directory
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_write(path: str | Path, mode: str = "wb", kept: str | None = None) -> Iterator:
    """Open a temporary file beside ``path``; on clean exit fsync it and rename it onto ``path``.
    An ``OSError`` (no space, permission denied, read-only) becomes one ``ClprError`` line naming
    the path and ``kept`` (what survives; default: the previous file or nothing)."""
    path = Path(path)
    if kept is None:
        kept = "the previous file is kept" if path.exists() else "nothing was written"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise write_error(path, exc, kept) from None
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results should read like any file
    try:
        with os.fdopen(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):  # full disk, permissions: one line, no temp file left
            raise write_error(path, exc, kept) from None
        raise


def write_json(path: str | Path, obj: object) -> None:
    with atomic_write(path, "w") as handle:
        json.dump(obj, handle, indent=2, sort_keys=False)
        handle.write("\n")


def write_text(path: str | Path, text: str) -> None:
    with atomic_write(path, "w") as handle:
        handle.write(text)


def write_bytes(path: str | Path, data: bytes) -> None:
    with atomic_write(path, "wb") as handle:
        handle.write(data)


def refuse_existing(path: Path, force: bool) -> None:
    """Never overwrite what a user made unless they asked with ``--force``."""
    if path.exists() and not force:
        raise ClprError(f"{path} already exists; pass --force to replace it")


@contextlib.contextmanager
def staging_dir(final: str | Path, force: bool = False) -> Iterator[Path]:
    """Build a folder under a temporary name and move it into place only when complete.

    On any error the partial folder is deleted, so a failed command leaves no output behind.
    With ``force`` an existing ``final`` is replaced only after the new one is complete.
    """
    final = Path(final)
    refuse_existing(final, force)
    kept = "the existing folder is kept" if final.exists() else "nothing was written"
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
    except OSError as exc:
        raise write_error(final, exc, kept) from None
    os.chmod(tmp, 0o777 & ~_umask())
    try:
        yield tmp
        if final.exists():
            old = final.with_name(f".{final.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
        _fsync_dir(final.parent)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError):
            raise write_error(final, exc, kept + " (the partial folder was removed)") from None
        raise
