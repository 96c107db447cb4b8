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
:mod:`synth.methods.graphcut.guidance`
    Guided graph-cut synthesis and graph-cut texture transfer.

Every method takes a float32 exemplar (H, W[, C]) in [0, 1] and returns a
:class:`SynthesisResult` with the image, its provenance map, diagnostics and
failure flags. :func:`make_tileable` keeps a photo and rebuilds a band along
its wrap borders so that it tiles (hole filling with toroidal neighbourhoods).
Each method's parameters are specified once in
:mod:`synth.spec`; every method runs through one skeleton (``synth._method``).
:mod:`synth.metrics` measures quality, :mod:`synth.detect` flags failures and
:mod:`synth.methods.quilting.boundary_cut` holds quilting's minimum error boundary cut.
"""
from __future__ import annotations

from . import spec
from ._lazy import lazy_attributes
from .result import SynthesisResult
from .spec import SPECS

#: Method names accepted by :func:`synthesize` and the CLI (the specs' names).
METHODS = tuple(SPECS)

# The methods and modules load on first use, so ``texsynth --help`` (which reads
# the specs) stays fast. No function shares a name with a module.
_LAZY = {
    **{s.function_name: tuple(s.function.replace("synth.", ".", 1).split(":"))
       for s in (*SPECS.values(), spec.TRANSFER)},
    "metrics": (".metrics", None),
    "detect": (".detect", None),
    "mincut": (".methods.graphcut.mincut", None),
    "boundary_cut": (".methods.quilting.boundary_cut", None),
    "apply_provenance": (".compose.provenance", "apply_provenance"),
    "synthesize_material": (".compose.material", "synthesize_material"),
    "MaterialResult": (".compose.material", "MaterialResult"),
    "synthesize_exemplars": (".compose.exemplars", "synthesize_exemplars"),
    "make_tileable": (".compose.seamless", "make_tileable"),
    "wang_tiles": (".compose.wang", "wang_tiles"),
}


__getattr__ = lazy_attributes(__name__, _LAZY)


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "SynthesisResult", "METHODS", "SPECS", "synthesize", "method_function", "efros_leung", "pixel_fast", "quilt",
    "transfer", "graphcut", "metrics", "detect", "mincut", "spec", "boundary_cut",
    "apply_provenance", "synthesize_material", "MaterialResult", "synthesize_exemplars",
    "make_tileable", "wang_tiles",
]


def synthesize(exemplar, size, *, method: str = "graphcut", exemplars=None, **params) -> SynthesisResult:
    """Run the synthesis method named ``method`` (one of :data:`METHODS`).

    A thin dispatcher for the CLI, benchmarks and reports; ``params`` go to the
    method's own function unchanged. ``exemplars=[a, b, ...]`` (with
    ``exemplar=None``) draws from several exemplars
    (:func:`synth.compose.exemplars.synthesize_exemplars`).

    Examples
    --------
    >>> import numpy as np, synth
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> synth.synthesize(ex, (48, 48), method="quilting", block=16).image.shape
    (48, 48, 3)
    """
    if method not in SPECS:
        from texcore.params import ParameterError

        raise ParameterError("method", f"unknown {{method}} {method!r}; choose one of "
                             f"{', '.join(METHODS)}")
    if exemplars is not None:
        if exemplar is not None:
            raise ValueError("give either exemplar or exemplars=[...], not both")
        return __getattr__("synthesize_exemplars")(exemplars, size, method=method, **params)
    return method_function(method)(exemplar, size, **params)


def method_function(method: str):
    """The public function of the method named ``method`` (a name of :data:`METHODS`).

    >>> import synth
    >>> synth.method_function("quilting") is synth.quilt
    True
    """
    name = SPECS[method].function_name
    return globals()[name] if name in globals() else __getattr__(name)
