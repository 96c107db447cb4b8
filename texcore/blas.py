"""Running small matrix products on one BLAS thread.

The pixel methods issue many thin matrix products (tens of rows). OpenBLAS
splits each over its threads, and waking them costs more than the product
itself: 1.5-10x the wall time of one thread on a loaded 2-core machine
(measured in ``benchmarks/bench_efros_leung.py`` and ``bench_pixel_fast.py``).
OpenBLAS's *thread-local* setting changes only the calling thread, so other
threads, and other libraries, keep their own. Results can depend on it:
OpenBLAS may pick another kernel split for a thin product on more threads,
which moves the last float32 bits, so a caller that needs the same bytes on
every machine runs such products on one thread always. Without NumPy's
bundled OpenBLAS these helpers do nothing.
"""
from __future__ import annotations

import contextlib
import contextvars
import ctypes
import glob
import os
from functools import lru_cache

import numpy as np

__all__ = ["run_split", "set_threads", "single_thread_blas", "threads_here", "use_one_blas_thread", "worker_pool",
           "worker_threads"]

#: Set by :func:`set_threads`; None: the ``TEXSYNTH_THREADS`` environment variable, else the cores.
_THREADS: int | None = None
#: Set by :func:`threads_here`: a cap for the work of this thread (or task) only.
_HERE: contextvars.ContextVar = contextvars.ContextVar("texcore_threads_here", default=None)


@lru_cache(maxsize=1)
def _set_threads_local():
    """``openblas_set_num_threads_local`` of NumPy's bundled OpenBLAS, or None."""
    libdir = os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs")
    for path in glob.glob(os.path.join(libdir, "*openblas*")):
        try:
            lib = ctypes.CDLL(path)
        except OSError:  # pragma: no cover - unusual NumPy builds
            continue
        if hasattr(lib, "openblas_set_num_threads_local"):
            fn = lib.openblas_set_num_threads_local
            fn.argtypes, fn.restype = [ctypes.c_int], ctypes.c_int
            return fn
    return None


def set_threads(n: int | None) -> None:
    """Threads every method may split its work over (the one setting; the output bytes never
    depend on it). ``None`` restores the default: the ``TEXSYNTH_THREADS`` environment variable
    when set, else the cores this process may use, at most each method's own cap (2 for
    pixel-fast's correction, 4 for exact Efros-Leung's matrix products).

    >>> set_threads(1); worker_threads(None, 4)
    1
    >>> set_threads(None)
    """
    global _THREADS
    _THREADS = None if n is None else max(1, int(n))


def worker_threads(requested: int | None, cap: int) -> int:
    """Threads to split a method's work over: ``requested`` when set, else the
    :func:`set_threads` setting, else the cores this process may use, at most ``cap``.

    >>> worker_threads(3, 2)
    3
    >>> 1 <= worker_threads(None, 2) <= 2
    True
    """
    here = _HERE.get()
    if requested is None:
        requested = _THREADS if _THREADS is not None else os.environ.get("TEXSYNTH_THREADS") or None
    if requested is not None:
        n = max(1, int(requested))
    else:
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        n = max(1, min(cap, cores))
    return n if here is None else min(n, here)


@contextlib.contextmanager
def threads_here(n: int):
    """Inside the block, work split by :func:`worker_threads` uses at most ``n`` threads, in this
    thread only (a context variable): background work that must not take the threads of the
    work in the foreground.

    >>> with threads_here(1):
    ...     worker_threads(3, 4)
    1
    """
    token = _HERE.set(max(1, int(n)))
    try:
        yield
    finally:
        _HERE.reset(token)


def use_one_blas_thread() -> None:
    """Make this thread's matrix products single-threaded (a thread-pool initializer)."""
    fn = _set_threads_local()
    if fn is not None:
        fn(1)


_POOLS: dict = {}


def worker_pool(n: int):
    """This process's pool of ``n`` threads, each on one BLAS thread (made on first use).

    Keyed by the process too: a forked child cannot use its parent's threads. The pool
    is shared, so a task must not wait on another task of it (both could be queued
    behind tasks that wait): callers run their first part themselves and submit the rest.
    """
    from concurrent.futures import ThreadPoolExecutor

    key = (int(n), os.getpid())
    if key not in _POOLS:
        _POOLS[key] = ThreadPoolExecutor(int(n), initializer=use_one_blas_thread)
    return _POOLS[key]


def run_split(calls, n: int) -> list:
    """``[c() for c in calls]``: the first call on this thread, the others meanwhile on
    the ``n``-thread :func:`worker_pool` (all on this thread, in order, when ``n`` is 1);
    the results in order.

    >>> run_split([lambda: 1, lambda: 2], 2)
    [1, 2]
    """
    calls = list(calls)
    if n <= 1 or len(calls) < 2:
        return [c() for c in calls]
    futures = [worker_pool(n).submit(c) for c in calls[1:]]
    first = calls[0]()
    return [first] + [f.result() for f in futures]


class single_thread_blas:
    """Context manager: this thread's matrix products run on one BLAS thread."""

    def __enter__(self):
        fn = _set_threads_local()
        self.prev = fn(1) if fn is not None else None
        return self

    def __exit__(self, *exc):
        if self.prev is not None:
            _set_threads_local()(self.prev)
        return False
