"""Quality metrics for synthesized textures.

One distance is used everywhere a patch is compared with a patch: the
root-mean-square difference per pixel-channel over the patch,

    d(P, Q) = sqrt( sum_i (P_i - Q_i)^2 / (p * p * C) ),

so for images in [0, 1] it lies in [0, 1] and is comparable across patch sizes
and channel counts.

Metrics
-------
patch_coherence
    Output patch -> nearest exemplar patch (Simakov et al.'s coherence term;
    Kwatra et al.'s texture energy): garbage and seams raise it.
patch_completeness
    Exemplar patch -> nearest output patch (Simakov et al.'s completeness term):
    missing content and low variety raise it. Coherence alone rewards verbatim
    copying, so report both.
copy_statistics
    From the provenance map: coverage of the exemplar, the largest verbatim copy,
    the share of neighbours that continue the same copy.
seam_visibility
    Mean Kwatra seam cost per seam edge against the exemplar's own neighbour
    differences measured with the same formula.
wrap_seam_ratio
    Jump across the wrap-around border against interior jumps (tileability).
histogram_distance, lbp_distance, glcm_properties, glcm_distance
    First- and second-order statistics (colour histograms, local binary patterns,
    grey-level co-occurrence).
evaluate
    All of the above as one flat, JSON-friendly dict.

The metrics live in modules by job: :mod:`synth.metrics.patches` (nearest-patch
search: coherence, completeness), :mod:`synth.metrics.provenance` (copy statistics,
seam visibility) and :mod:`synth.metrics.statistics` (histograms, LBP, GLCM, wrap
jumps); every name is also reachable here.

Nearest-patch search is exhaustive over the database (matrix products in float32
blocks, ``||a||^2 - 2 a.b + ||b||^2``, with the best candidate of every block
re-measured directly in float64 and exact duplicates found by hashing), so an
exact copy scores exactly 0. What is subsampled, by default, is the set of
*query* patches: a seeded random subset of ``max_queries`` (each evaluated
exactly), which keeps a 1024x1024 output against a 128x128 exemplar to a few
seconds of CPU time (coherence ~3.5 s, completeness ~6 s on two cores).
Pass ``max_queries=None`` for every patch. The cost grows with queries x
exemplar patches, so a large exemplar (512x512) is ~16x slower than 128x128.
"""
from __future__ import annotations

import numpy as np

from ._checks import _pair
from .patches import COHERENCE_QUERIES, COMPLETENESS_QUERIES, patch_coherence, patch_completeness
from .classes import class_matched_quality, content_classes
from .provenance import copy_components, copy_statistics, seam_visibility
from .statistics import (GLCM_PROPERTIES, glcm_distance, glcm_properties, histogram_distance,
                         lbp_distance, luminance, wrap_seam_ratio)

__all__ = [
    "patch_coherence",
    "patch_completeness",
    "class_matched_quality",
    "content_classes",
    "copy_statistics",
    "copy_components",
    "seam_visibility",
    "wrap_seam_ratio",
    "histogram_distance",
    "lbp_distance",
    "glcm_properties",
    "glcm_distance",
    "evaluate",
    "luminance",
    "COHERENCE_QUERIES",
    "COMPLETENESS_QUERIES",
    "GLCM_PROPERTIES",
]


def evaluate(
    result_or_image,
    exemplar,
    *,
    full: bool = True,
    source=None,
    tileable: bool | None = None,
    exemplar_tileable: bool | None = None,
    patch: int = 7,
    seed=0,
) -> dict:
    """All metrics as one flat dict of plain floats and ints (JSON-friendly).

    Parameters
    ----------
    result_or_image : SynthesisResult or ndarray
        A result (its image, source and ``params["tileable"]`` /
        ``params["exemplar_tileable"]`` are used) or an image.
    exemplar : ndarray
    full : bool
        True: everything. False: only the cheap metrics (copy statistics,
        seams, wrap ratio, colour histogram), skipping the patch searches, LBP
        and GLCM.
    source : ndarray of int, (H, W, 2), optional
        Provenance for an image (a result brings its own). Without it the copy
        and seam metrics are left out.
    tileable, exemplar_tileable : bool, optional
        Override what the result's params say (default False for images).
    patch : int
        Patch side of coherence and completeness.
    seed : int
        Seed of the query subsets.

    Returns
    -------
    dict
        Keys (when computed): ``coherence_mean``, ``coherence_p95``,
        ``completeness_mean``, ``completeness_p95``, ``coverage``,
        ``largest_copy_share``, ``continuation``, ``seam_mean_cost``,
        ``seam_exemplar_neighbour_diff``, ``seam_ratio``, ``seam_edges``,
        ``wrap_u``, ``wrap_v``, ``wrap_ratio``, ``histogram_distance``,
        ``lbp_distance``, ``glcm_distance``, ``glcm_contrast``,
        ``glcm_homogeneity``, ``glcm_energy``, ``glcm_correlation``.

    References
    ----------
    Simakov et al. 2008; Kwatra et al. 2003, 2005; Ojala et al. 2002;
    Haralick et al. 1973 (see the individual metrics).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> m = evaluate(ex[:16, :16], ex)        # a verbatim crop
    >>> m["coherence_mean"], m["completeness_mean"] > 0.1
    (0.0, True)
    """
    image = getattr(result_or_image, "image", result_or_image)
    params = getattr(result_or_image, "params", None) or {}
    if source is None:
        source = getattr(result_or_image, "source", None)
    if tileable is None:
        tileable = bool(params.get("tileable", False))
    if exemplar_tileable is None:
        exemplar_tileable = bool(params.get("exemplar_tileable", False))
    out, ex = _pair(image, exemplar)
    m: dict = {}
    if full:
        coh = patch_coherence(out, ex, patch=patch, tileable=tileable,
                              exemplar_tileable=exemplar_tileable, seed=seed)
        com = patch_completeness(out, ex, patch=patch, tileable=tileable,
                                 exemplar_tileable=exemplar_tileable, seed=seed)
        m.update(coherence_mean=coh["mean"], coherence_p95=coh["p95"],
                 completeness_mean=com["mean"], completeness_p95=com["p95"])
    if source is not None:
        cs = copy_statistics(source, ex.shape, exemplar_tileable=exemplar_tileable)
        sv = seam_visibility(source, ex, tileable=tileable, exemplar_tileable=exemplar_tileable)
        m.update(cs)
        m.update(seam_mean_cost=sv["mean_seam_cost"],
                 seam_exemplar_neighbour_diff=sv["exemplar_neighbour_diff"],
                 seam_ratio=sv["ratio"], seam_edges=sv["seam_edges"])
    wr = wrap_seam_ratio(out)
    m.update(wrap_u=wr["u"], wrap_v=wr["v"], wrap_ratio=wr["ratio"])
    m["histogram_distance"] = histogram_distance(out, ex)
    if full:
        m["lbp_distance"] = lbp_distance(out, ex)
        m["glcm_distance"] = glcm_distance(out, ex)
        for k, v in glcm_properties(out).items():
            m[f"glcm_{k}"] = v
    return {k: (int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else float(v))
            for k, v in m.items()}
