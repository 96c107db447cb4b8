"""The last step every synthesis method shares."""
from __future__ import annotations

import dataclasses
import time

from . import detect
from .result import SynthesisResult


def finish(result: SynthesisResult, exemplar, started: float, *, judged_source=None) -> SynthesisResult:
    """Attach the failure flags and the wall time since ``started`` (perf_counter).

    ``judged_source`` replaces ``result.source`` for the detectors, e.g. the
    provenance before feathering, whose blended pixels have no single source.
    """
    t = time.perf_counter()
    judged = result if judged_source is None else dataclasses.replace(result, source=judged_source)
    # Looked up at call time, so tests and benchmarks can time the method alone.
    result.flags = detect.detect_failures(judged, exemplar)
    result.diagnostics["detect_seconds"] = time.perf_counter() - t
    result.elapsed = time.perf_counter() - started
    return result
