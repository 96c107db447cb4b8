"""The last step every synthesis method shares."""
from __future__ import annotations

import time

from . import detect
from .result import SynthesisResult


def finish(result: SynthesisResult, exemplar, started: float) -> SynthesisResult:
    """Attach the failure flags and the wall time since ``started`` (perf_counter)."""
    t = time.perf_counter()
    # Looked up at call time, so tests and benchmarks can time the method alone.
    result.flags = detect.detect_failures(result, exemplar)
    result.diagnostics["detect_seconds"] = time.perf_counter() - t
    result.elapsed = time.perf_counter() - started
    return result
