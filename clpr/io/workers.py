"""Worker processes for per-scan work (simulating, preprocessing), one BLAS thread each.

With two workers each using two BLAS threads the 2 cores were oversubscribed and generation ran
at half speed (docs/benchmarks.md); one process (``workers <= 1``) runs in place under the same
one-thread limit, restored afterwards.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from typing import Callable, Iterable, Iterator

from threadpoolctl import threadpool_limits


def _one_thread_then(initializer: Callable, initargs: tuple) -> None:
    threadpool_limits(1)
    initializer(*initargs)


@contextlib.contextmanager
def worker_results(
    fn: Callable, items: Iterable, workers: int, initializer: Callable, initargs: tuple = (),
    chunksize: int = 4,
) -> Iterator[Iterator]:  # fmt: skip
    """``fn`` over ``items`` (in any order with several workers); ``initializer(*initargs)``
    runs once per process (in place too) and should set the globals ``fn`` reads."""
    limiter = pool = None
    try:
        if workers <= 1:
            limiter = threadpool_limits(1)
            initializer(*initargs)
            yield map(fn, items)
        else:
            pool = mp.get_context("fork").Pool(workers, _one_thread_then, (initializer, initargs))
            yield pool.imap_unordered(fn, items, chunksize=chunksize)
    finally:
        if pool is not None:
            pool.terminate()
        if limiter is not None:
            limiter.restore_original_limits()
