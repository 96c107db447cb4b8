"""The last step every synthesis method shares."""
from __future__ import annotations

import dataclasses
import time

from texcore.background import beside
from texcore.blas import threads_here
from texcore.memory import release_freed
from texcore.progress import progress_bar

from . import detect
from .result import SynthesisResult


def start_references(exemplar, size, *, tileable: bool, exemplar_tileable: bool, mask=None):
    """Start the detectors' work on the exemplar alone (:func:`synth.detect.prepare_references`)
    in a background thread, and return what :func:`finish` waits for: a function that joins it
    and gives its seconds (None when the detectors are off).

    It runs on one thread and one BLAS thread: on a core the method leaves idle (graph cut
    synthesizes on one), otherwise beside the method's own threads. The judgement reads its
    caches only once it has finished, so the scores are those computed in line; should it
    fail, the judgement computes them itself (and raises what they raise).
    """
    if not detect.detectors_on():
        return None

    def work() -> float:
        t = time.perf_counter()
        try:
            with threads_here(1):
                detect.prepare_references(exemplar, size, tileable=tileable,
                                          exemplar_tileable=exemplar_tileable, mask=mask)
        except Exception:  # noqa: BLE001 - a cache warm-up; the judgement computes and raises
            pass
        release_freed()  # its temporaries, not left in the resident size under the method's peak
        return time.perf_counter() - t

    return beside(work, one_blas_thread=True, name="texsynth-detector-references").result


def finish(result: SynthesisResult, exemplar, started: float, *, judged_source=None,
           progress: bool = False, references=None) -> SynthesisResult:
    """Attach the failure flags and the wall time since ``started`` (perf_counter).

    ``judged_source`` replaces ``result.source`` for the detectors: the cut's
    provenance before a seam blend (Poisson or feathering), whose blended pixels
    have no single source; the seams are then judged on the blended image along
    that cut (``detect_failures(..., blended=True)``). ``progress``: a bar of its
    own (seconds at 4096x4096), shown once the detectors have taken a second.
    ``references``: what :func:`start_references` returned, waited for first (its seconds
    are ``diagnostics["detect_reference_seconds"]``; ``detect_seconds`` counts the wait).
    """
    t = time.perf_counter()
    if references is not None:
        result.diagnostics["detect_reference_seconds"] = references()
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
