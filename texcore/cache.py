"""Small caches of what is computed from an exemplar's content (its detector references).

The detectors judge many outputs of one exemplar (a sweep, a benchmark, the
seeds of a run); what depends on the exemplar alone is kept, keyed by its
bytes, for the few exemplars last seen.
"""
from __future__ import annotations

import contextlib
import contextvars
import hashlib
import threading

import numpy as np

__all__ = ["BoundedCache", "content_key", "unchanged"]


_UNCHANGED: contextvars.ContextVar = contextvars.ContextVar("texcore_unchanged", default=None)


def _layout(a: np.ndarray) -> tuple:
    """Where an array's elements lie: two arrays with one layout (a view and its base) hold the same bytes."""
    return (a.__array_interface__["data"][0], a.shape, a.strides, a.dtype.str)


def content_key(a: np.ndarray, *extra) -> tuple:
    """A hashable key of an array's bytes and shape, and of ``extra``.

    Inside :func:`unchanged` the digest of an array it names (or of a view with the same
    layout) is computed once.

    >>> import numpy as np
    >>> content_key(np.zeros((2, 2))) == content_key(np.zeros((2, 2)))
    True
    """
    memo = _UNCHANGED.get()
    at = None
    if memo is not None:
        at = _layout(a)
        digest = memo.get(at)
        if digest is not None:
            return (digest, a.shape) + extra
    # The array's own buffer, not a bytes copy of it (the same digest; a 1024 px RGB exemplar's
    # copy is 12 MiB on top of the detectors' peak).
    digest = hashlib.blake2b(np.ascontiguousarray(a).reshape(-1).view(np.uint8), digest_size=16).digest()
    if at is not None and at in memo:
        memo[at] = digest
    return (digest, a.shape) + extra


@contextlib.contextmanager
def unchanged(*arrays: np.ndarray):
    """Promise that ``arrays`` do not change inside the block: their :func:`content_key` digests are kept.

    The detectors look up several caches by the exemplar's content in one judgement; hashing a
    1024 px RGB exemplar takes about 16 ms each time. The arrays are referenced until the block
    ends, so no other array can take their memory (and layout) meanwhile.

    >>> import numpy as np
    >>> a = np.arange(6.0)
    >>> with unchanged(a):
    ...     content_key(a) == content_key(a[:])
    True
    """
    memo = dict(_UNCHANGED.get() or {})
    memo.update({_layout(a): None for a in arrays if isinstance(a, np.ndarray)})
    token = _UNCHANGED.set(memo)
    try:
        yield
    finally:
        _UNCHANGED.reset(token)


class BoundedCache(dict):
    """A dict that keeps its ``limit`` newest entries (the oldest goes first).

    >>> c = BoundedCache(limit=2)
    >>> for k in "abc":
    ...     _ = c.put(k, k.upper())
    >>> sorted(c)
    ['b', 'c']
    """

    def __init__(self, limit: int = 16):
        super().__init__()
        self.limit = int(limit)
        # The detectors' references are computed in a background thread while a method
        # may fill the same caches (synth._finish.start_references): eviction iterates.
        self._lock = threading.Lock()

    def put(self, key, value):
        """Store ``value`` under ``key`` and return it."""
        with self._lock:
            if key not in self and len(self) >= self.limit:
                self.pop(next(iter(self)))
            self[key] = value
        return value
