"""Rows of a batch spread over threads, each block in one compiled call with the GIL released.

:func:`run_blocks` is how the visibility test, and any package built on the env that batches
rows of its own (the path sampler does), use more than one core: Python threads from one pool
per process, each calling a ``nogil`` numba kernel on a block of rows, rather than numba's
``prange`` (the same parallelism, without a ``parallel=True`` compile of the kernel).  The
batched env steps its worlds on workers of its own that are handed their blocks in compiled
code (:mod:`pursuit_env.step_workers`), and on :func:`run_blocks` where the platform has none.
The number of threads is numba's: ``numba.get_num_threads()`` (``numba.set_num_threads(1)`` or
``NUMBA_NUM_THREADS=1`` for one).  The kernels write only their own rows, so a batch gives the
same result, bit for bit, for any number of threads.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor, wait
from contextlib import contextmanager

import numba

__all__ = ["numba_threads", "run_blocks", "thread_count", "thread_pool"]

_POOL: tuple[int, ThreadPoolExecutor] | None = None  # (pid, pool): a forked child makes its own


def thread_pool() -> ThreadPoolExecutor:
    """The process's pool, ``NUMBA_NUM_THREADS`` threads (made on first use, and again in a
    forked child)."""
    global _POOL
    if _POOL is None or _POOL[0] != os.getpid():
        size = max(1, int(numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
        _POOL = (os.getpid(), ThreadPoolExecutor(size, thread_name_prefix="pursuit-rows"))
    return _POOL[1]


def thread_count() -> int:
    """``numba.get_num_threads()``, or 1 when numba's threading layer cannot be loaded (say
    ``NUMBA_THREADING_LAYER=tbb`` without TBB installed): the blocks need Python threads only,
    so a layer that numba cannot start costs the env its threads, not its steps."""
    try:
        return int(numba.get_num_threads())
    except ValueError:  # numba: "No threading layer could be loaded"
        return 1


@contextmanager
def numba_threads(threads: int | None) -> Iterator[int]:
    """numba's thread count set to ``threads`` (None: all of ``NUMBA_NUM_THREADS``; at most
    that) inside the block, which gets the count used; restored after it, also on an error."""
    before = numba.get_num_threads()
    most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    used = most if threads is None else min(threads, most)
    numba.set_num_threads(used)
    try:
        yield used
    finally:
        numba.set_num_threads(before)


def run_blocks(work: Callable[[int, int], None], n: int, block: int) -> None:
    """Call ``work(lo, hi)`` over ``[0, n)`` in blocks of ``block`` rows (the last one shorter)
    on up to :func:`thread_count` threads (the caller's among them), each taking the
    next block when it is done.

    With one thread (or ``n <= block``) it is the single call ``work(0, n)``, in the caller's
    thread.  ``work`` must write only rows ``lo:hi`` of its outputs.  The first exception a
    thread raises is raised here, after every thread has finished (the others go on taking
    blocks).
    """
    if block < 1:
        raise ValueError(f"block must be >= 1, got {block}")
    threads = min(thread_count(), -(-n // block))
    if threads <= 1:
        work(0, n)
        return
    blocks = iter(range(0, n, block))
    lock = threading.Lock()

    def take() -> None:
        while True:
            with lock:
                lo = next(blocks, -1)
            if lo < 0:
                return
            work(lo, min(lo + block, n))

    # the caller's thread takes blocks too: one pool thread fewer to wake, and none to wait for
    # while there is work left
    futures = [thread_pool().submit(take) for _ in range(threads - 1)]
    try:
        take()
    finally:
        wait(futures)
    for fut in futures:
        fut.result()
