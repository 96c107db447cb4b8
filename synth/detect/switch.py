"""Turning the failure detectors off for a block of code: to time a method alone, or in tests
of a method's other behaviour. A context variable, so threads and asyncio tasks keep their own."""
from __future__ import annotations

import contextlib
import contextvars

__all__ = ["detectors", "detectors_on"]

_ON = contextvars.ContextVar("texsynth_detectors_on", default=True)


@contextlib.contextmanager
def detectors(on: bool):
    """Run the failure detectors (``on=True``, the default everywhere) or not, inside the block.

    With them off a result's ``flags`` are ``{}`` and ``diagnostics["detect_seconds"]`` is 0.

    Examples
    --------
    >>> import numpy as np, synth
    >>> ex = np.random.default_rng(0).random((24, 24, 3), dtype=np.float32)
    >>> with synth.detect.detectors(False):
    ...     synth.quilt(ex, 32, block=8).flags
    {}
    """
    token = _ON.set(bool(on))
    try:
        yield
    finally:
        _ON.reset(token)


def detectors_on() -> bool:
    """Whether the failure detectors run here (see :func:`detectors`)."""
    return _ON.get()
