"""Small caches of what is computed from an exemplar's content (its detector references).

The detectors judge many outputs of one exemplar (a sweep, a benchmark, the
seeds of a run); what depends on the exemplar alone is kept, keyed by its
bytes, for the few exemplars last seen.
"""
from __future__ import annotations

import hashlib

import numpy as np

__all__ = ["BoundedCache", "content_key"]


def content_key(a: np.ndarray, *extra) -> tuple:
    """A hashable key of an array's bytes and shape, and of ``extra``.

    >>> import numpy as np
    >>> content_key(np.zeros((2, 2))) == content_key(np.zeros((2, 2)))
    True
    """
    digest = hashlib.blake2b(np.ascontiguousarray(a).tobytes(), digest_size=16).digest()
    return (digest, a.shape) + extra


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

    def put(self, key, value):
        """Store ``value`` under ``key`` and return it."""
        if key not in self and len(self) >= self.limit:
            self.pop(next(iter(self)))
        self[key] = value
        return value
