"""Random generators from seeds, and a JSON-safe record of the seed used."""
from __future__ import annotations

from numbers import Integral

import numpy as np

from .params import ParameterError

__all__ = ["make_rng", "seed_record"]


def make_rng(seed) -> np.random.Generator:
    """A NumPy Generator from an int seed, None, or an existing Generator.

    >>> int(make_rng(0).integers(10)) == int(make_rng(0).integers(10))
    True
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (not isinstance(seed, Integral) or isinstance(seed, bool) or seed < 0):
        raise ParameterError("seed", f"{{seed}} must be a non-negative int, got {seed!r}")
    return np.random.default_rng(seed)


def seed_record(seed):
    """What a result's ``params["seed"]`` records: the int seed, else None (a
    Generator or no seed cannot be replayed from JSON).

    >>> seed_record(np.int64(3)), seed_record(None), seed_record(np.random.default_rng())
    (3, None, None)
    """
    if isinstance(seed, Integral) and not isinstance(seed, bool):
        return int(seed)
    return None
