"""Texture synthesis from an example image.

Methods
-------
efros_leung
    Non-parametric pixel synthesis (Efros & Leung 1999), exact; also hole filling.
pixel_fast
    Multiresolution (k-)coherence pixel synthesis, for large outputs.
quilt
    Image quilting (Efros & Freeman 2001).
transfer
    Texture transfer by quilting (Efros & Freeman 2001, section 3).
graphcut
    Graph-cut textures (Kwatra et al. 2003).

Every method takes a float32 exemplar (H, W[, C]) in [0, 1] and returns a
:class:`SynthesisResult` with the image, its provenance map, diagnostics and
failure flags. :mod:`synth.metrics` measures quality, :mod:`synth.detect` flags
failures.
"""
from __future__ import annotations

# Imported eagerly: the function names equal their modules' names, and a lazy
# attribute would be replaced by the module the first time someone imports
# e.g. ``synth.graphcut`` as a module.
from . import detect, metrics, mincut
from .efros_leung import efros_leung, efros_leung_reference
from .graphcut import graphcut
from .pixel_fast import pixel_fast
from .quilting import quilt, transfer
from .result import SynthesisResult

#: Method names accepted by :func:`synthesize` and the CLI.
METHODS = ("efros-leung", "pixel-fast", "quilting", "graphcut")

_FUNCTIONS = {
    "efros-leung": efros_leung,
    "pixel-fast": pixel_fast,
    "quilting": quilt,
    "graphcut": graphcut,
}

__all__ = [
    "SynthesisResult", "METHODS", "synthesize", "efros_leung", "efros_leung_reference",
    "pixel_fast", "quilt", "transfer", "graphcut", "metrics", "detect", "mincut",
]


def synthesize(exemplar, size, *, method: str = "graphcut", **params) -> SynthesisResult:
    """Run the synthesis method named ``method`` (one of :data:`METHODS`).

    A thin dispatcher for the CLI, benchmarks and reports; ``params`` go to the
    method's own function unchanged.

    Examples
    --------
    >>> import numpy as np, synth
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> synth.synthesize(ex, (48, 48), method="quilting", block=16).image.shape
    (48, 48, 3)
    """
    if method not in _FUNCTIONS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    return _FUNCTIONS[method](exemplar, size, **params)
