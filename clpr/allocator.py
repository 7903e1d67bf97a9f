"""The C allocator's settings for a clpr process (the CLI and sweep workers; not on import).

glibc's defaults give every large freed block back to the system (``mmap`` above a threshold,
trimming the heap's top), so the sparse backbones' per-batch temporaries, tens of MB each and
of a new size every batch, fault their pages in afresh on every batch: on the AMD EPYC a
MinkLoc3D step spent 2.5-4 s of system time per 8 batches of 64, and ran 1.34x faster with the
settings below (docs/benchmarks.md, "The allocator"). They only keep freed memory for reuse;
numbers are unchanged. ``CLPR_MALLOC=default`` leaves the allocator as it is.
"""

from __future__ import annotations

import ctypes
import os
import sys

_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3  # glibc's malloc.h
SETTINGS = (
    (_M_MMAP_THRESHOLD, 32 << 20),  # blocks up to 32 MiB (glibc's maximum) from the heap
    (_M_TRIM_THRESHOLD, 2**31 - 1),  # never trim the heap's free top
    (_M_TOP_PAD, 1 << 30),  # grow the heap 1 GiB at a time
)

_state = "default"


def tune() -> str:
    """Apply ``SETTINGS`` where the C library is glibc; returns ``state()``."""
    global _state
    if os.environ.get("CLPR_MALLOC", "").lower() == "default" or not sys.platform.startswith(
        "linux"
    ):
        return _state
    try:
        libc = ctypes.CDLL("libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and other C libraries: nothing to tune
        return _state
    if all(mallopt(option, value) == 1 for option, value in SETTINGS):
        _state = "glibc, freed memory kept"
    return _state


def state() -> str:
    """What ``tune`` did in this process: ``default`` or ``glibc, freed memory kept``."""
    return _state
