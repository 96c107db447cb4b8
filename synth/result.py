"""The result every synthesis method returns."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["SynthesisResult"]


@dataclass
class SynthesisResult:
    """A synthesized texture with its provenance and diagnostics.

    Attributes
    ----------
    image : ndarray of float32, (H, W) or (H, W, C)
        The texture, in the layout of the exemplar (2-D in, 2-D out).
    source : ndarray of int32, (H, W, 2)
        Provenance: ``source[y, x] = (row, col)`` of the exemplar pixel copied to
        output pixel ``(y, x)``. For hole filling, coordinates refer to the input
        image itself (known pixels point at themselves). ``-1`` marks a pixel that
        was not copied from the exemplar (only with blending options such as
        feathering, which are off by default).
    method : str
        Name of the method, e.g. ``"efros-leung"``, ``"graphcut"``.
    params : dict
        The parameters used, after defaults were applied (JSON-serialisable).
    diagnostics : dict
        Method-specific numbers (JSON-serialisable), e.g. ``relaxations``,
        ``mean_error``, ``patches``, ``seam_cost``.
    seam_cost : ndarray of float32, (H, W, 2) or None
        Patch methods: the cost of the seam edge from each pixel to its right
        neighbour (``[..., 0]``) and to its lower neighbour (``[..., 1]``), zero
        where the two pixels come from the same copy. The last column/row holds the
        wrap-around edge for tileable output and zero otherwise.
    flags : dict
        Failure-detector flags (``garbage``, ``seams``, ``structure``, ``verbatim``,
        ``repetition``), filled by :func:`synth.detect.detect_failures`; ``{}`` when the
        detectors were off (:func:`synth.detect.detectors`).
    elapsed : float
        Wall time of the synthesis in seconds.
    source_exemplar : ndarray of int32, (H, W) or None
        Synthesis from several exemplars (:mod:`synth.compose.exemplars`): the index of
        the exemplar each output pixel was copied from (``source`` then holds
        coordinates inside that exemplar; ``-1`` where blended). None for one
        exemplar.
    """

    image: np.ndarray
    source: np.ndarray
    method: str
    params: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)
    seam_cost: np.ndarray | None = None
    flags: dict = field(default_factory=dict)
    elapsed: float = 0.0
    source_exemplar: np.ndarray | None = None
