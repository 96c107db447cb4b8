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

Materials, several exemplars, guidance
--------------------------------------
apply_provenance
    Synthesize any aligned map the way a result synthesized its exemplar.
synthesize_material
    A material set (colour, normal, height, ...) with one provenance.
synthesize_exemplars
    One texture drawing from several exemplars.
wang_tiles
    Wang (edge) and corner tile sets (Cohen et al. 2003; Lagae & Dutré 2006)
    for surfaces of any size without a visible repeat (laid out by :mod:`mapping.wang`).
:mod:`synth.guidance`
    Guided graph-cut synthesis and graph-cut texture transfer.

Every method takes a float32 exemplar (H, W[, C]) in [0, 1] and returns a
:class:`SynthesisResult` with the image, its provenance map, diagnostics and
failure flags. :func:`make_tileable` keeps a photo and rebuilds a band along
its wrap borders so that it tiles (hole filling with toroidal neighbourhoods).
Each method's parameters are specified once in
:mod:`synth.spec`; every method runs through one skeleton (``synth._method``).
:mod:`synth.metrics` measures quality, :mod:`synth.detect` flags failures and
:mod:`synth.boundary_cut` holds quilting's minimum error boundary cut.
"""
from __future__ import annotations

import importlib

from . import spec
from .result import SynthesisResult
from .spec import SPECS

#: Method names accepted by :func:`synthesize` and the CLI.
METHODS = ("efros-leung", "pixel-fast", "quilting", "graphcut")
assert set(SPECS) == set(METHODS)

# The methods and modules load on first use, so ``texsynth --help`` (which reads
# the specs) stays fast. No function shares a name with a module.
_LAZY = {
    "efros_leung": ("._efros_leung", "efros_leung"),
    "pixel_fast": ("._pixel_fast", "pixel_fast"),
    "quilt": ("._quilting", "quilt"),
    "transfer": ("._transfer", "transfer"),
    "graphcut": ("._graphcut", "graphcut"),
    "metrics": (".metrics", None),
    "detect": (".detect", None),
    "mincut": (".mincut", None),
    "boundary_cut": (".boundary_cut", None),
    "apply_provenance": (".provenance", "apply_provenance"),
    "synthesize_material": (".material", "synthesize_material"),
    "MaterialResult": (".material", "MaterialResult"),
    "synthesize_exemplars": (".exemplars", "synthesize_exemplars"),
    "make_tileable": (".seamless", "make_tileable"),
    "wang_tiles": (".compose.wang", "wang_tiles"),
}
_FUNCTIONS = {"efros-leung": "efros_leung", "pixel-fast": "pixel_fast", "quilting": "quilt",
              "graphcut": "graphcut"}


def __getattr__(name):
    if name in _LAZY:
        module, attr = _LAZY[name]
        mod = importlib.import_module(module, __name__)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "SynthesisResult", "METHODS", "SPECS", "synthesize", "efros_leung", "pixel_fast", "quilt",
    "transfer", "graphcut", "metrics", "detect", "mincut", "spec", "boundary_cut",
    "apply_provenance", "synthesize_material", "MaterialResult", "synthesize_exemplars",
    "make_tileable", "wang_tiles",
]


def synthesize(exemplar, size, *, method: str = "graphcut", exemplars=None, **params) -> SynthesisResult:
    """Run the synthesis method named ``method`` (one of :data:`METHODS`).

    A thin dispatcher for the CLI, benchmarks and reports; ``params`` go to the
    method's own function unchanged. ``exemplars=[a, b, ...]`` (with
    ``exemplar=None``) draws from several exemplars
    (:func:`synth.exemplars.synthesize_exemplars`).

    Examples
    --------
    >>> import numpy as np, synth
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> synth.synthesize(ex, (48, 48), method="quilting", block=16).image.shape
    (48, 48, 3)
    """
    if method not in _FUNCTIONS:
        from texcore.params import ParameterError

        raise ParameterError("method", f"unknown {{method}} {method!r}; choose one of "
                             f"{', '.join(METHODS)}")
    if exemplars is not None:
        if exemplar is not None:
            raise ValueError("give either exemplar or exemplars=[...], not both")
        return __getattr__("synthesize_exemplars")(exemplars, size, method=method, **params)
    name = _FUNCTIONS[method]
    function = globals()[name] if name in globals() else __getattr__(name)
    return function(exemplar, size, **params)
