"""The last step every synthesis method shares."""
from __future__ import annotations

import dataclasses
import time

from texcore.memory import release_freed
from texcore.progress import progress_bar

from . import detect
from .result import SynthesisResult


def finish(result: SynthesisResult, exemplar, started: float, *, judged_source=None,
           progress: bool = False) -> SynthesisResult:
    """Attach the failure flags and the wall time since ``started`` (perf_counter).

    ``judged_source`` replaces ``result.source`` for the detectors: the cut's
    provenance before a seam blend (Poisson or feathering), whose blended pixels
    have no single source; the seams are then judged on the blended image along
    that cut (``detect_failures(..., blended=True)``). ``progress``: a bar of its
    own (seconds at 4096x4096), shown once the detectors have taken a second.
    """
    t = time.perf_counter()
    if not detect.detectors_on():
        result.flags = {}
        result.diagnostics["detect_seconds"] = 0.0
        result.elapsed = t - started
        return result
    judged = result if judged_source is None else dataclasses.replace(result, source=judged_source)
    release_freed()  # the synthesis' freed temporaries, before the detectors' own
    with progress_bar(detect.SCORE_STEPS, "checking for failures", progress, delay=1.0) as bar:
        result.flags = detect.detect_failures(judged, exemplar, blended=judged_source is not None,
                                              progress=bar)
    result.diagnostics["detect_seconds"] = time.perf_counter() - t
    result.elapsed = time.perf_counter() - started
    return result
