"""Texture synthesis from an example image.

Methods
-------
efros_leung
    Non-parametric pixel synthesis (Efros & Leung 1999), exact.
pixel_fast
    Multiresolution k-coherence pixel synthesis, for large outputs.
quilt
    Image quilting (Efros & Freeman 2001).
transfer
    Texture transfer by quilting (Efros & Freeman 2001, section 3).
graphcut
    Graph-cut textures (Kwatra et al. 2003).

Every method takes a float32 exemplar (H, W[, C]) in [0, 1] and returns a
:class:`SynthesisResult` with the image, its provenance map and diagnostics.
"""
from __future__ import annotations

import importlib

from .result import SynthesisResult

# Lazy loading (as scikit-image does) keeps `import synth` cheap and lets each
# method's module import only what it needs.
_LAZY = {
    "efros_leung": "efros_leung",
    "efros_leung_reference": "efros_leung",
    "pixel_fast": "pixel_fast",
    "quilt": "quilting",
    "transfer": "quilting",
    "graphcut": "graphcut",
    "metrics": None,
    "detect": None,
    "mincut": None,
}

METHODS = ("efros-leung", "pixel-fast", "quilting", "graphcut")

__all__ = ["SynthesisResult", "METHODS", "synthesize", *list(_LAZY)]


def __getattr__(name):
    if name in _LAZY:
        mod = importlib.import_module(f".{_LAZY[name] or name}", __name__)
        value = mod if _LAZY[name] is None else getattr(mod, name)
        # Importing submodule synth.graphcut binds the *module* to synth.graphcut;
        # rebind the function so the public name stays callable.
        globals()[name] = value
        return value
    raise AttributeError(f"module 'synth' has no attribute {name!r}")


def __dir__():
    return __all__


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
    funcs = {
        "efros-leung": "efros_leung",
        "pixel-fast": "pixel_fast",
        "quilting": "quilt",
        "graphcut": "graphcut",
    }
    if method not in funcs:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    return __getattr__(funcs[method])(exemplar, size, **params)
