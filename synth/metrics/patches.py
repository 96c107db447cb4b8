"""Exact nearest-patch search, and the patch coherence and completeness built on it.

Nearest-patch search is exhaustive over the database (matrix products in float32
blocks, ``||a||^2 - 2 a.b + ||b||^2``, with the best candidate of every block
re-measured directly in float64 and exact duplicates found by hashing), so an
exact copy scores exactly 0. What is subsampled, by default, is the set of
*query* patches: a seeded random subset of ``max_queries`` (each evaluated
exactly). See :mod:`synth.metrics`.
"""
from __future__ import annotations

import numpy as np

from texcore import make_rng

from .._nearest import grid, nearest_ssd, patch_view
from ._checks import _effective_patch, _pair, _pos_int

__all__ = ["patch_coherence", "patch_completeness", "COHERENCE_QUERIES", "COMPLETENESS_QUERIES"]

#: Default number of output patches evaluated by :func:`patch_coherence`.
COHERENCE_QUERIES = 1 << 15
#: Default number of exemplar patches evaluated by :func:`patch_completeness`.
COMPLETENESS_QUERIES = 1 << 9


def _sample_positions(ny, nx, stride, max_queries, seed):
    """Query positions: the strided grid, then a seeded random subset of it."""
    ys, xs = grid(ny, nx, stride)
    if max_queries is not None and ys.size > max_queries:
        pick = np.sort(make_rng(seed).choice(ys.size, size=max_queries, replace=False))
        ys, xs = ys[pick], xs[pick]
    return ys, xs


def _nearest_rms(query_img, db_img, p, *, q_wrap=False, db_wrap=False, q_pos=None,
                 db_pos=None) -> np.ndarray:
    """RMS patch distance (per pixel-channel) from query patches to their nearest database patch."""
    qv = patch_view(query_img, p, q_wrap)
    dv = patch_view(db_img, p, db_wrap)
    qy, qx = q_pos if q_pos is not None else grid(*qv.shape[:2])
    dy, dx = db_pos if db_pos is not None else grid(*dv.shape[:2])
    ssd = nearest_ssd(qv, qy, qx, dv, dy, dx)
    dim = p * p * query_img.shape[2]
    return np.sqrt(np.maximum(ssd, 0.0) / dim)


def _summary(dist: np.ndarray) -> dict:
    if dist.size == 0:
        return {"mean": 0.0, "p95": 0.0}
    return {"mean": float(dist.mean()), "p95": float(np.percentile(dist, 95))}


def patch_coherence(
    output,
    exemplar,
    *,
    patch: int = 7,
    stride: int = 1,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    max_queries: int | None = COHERENCE_QUERIES,
    seed=0,
    per_patch: bool = False,
) -> dict:
    """Distance from each output patch to its nearest exemplar patch.

    The coherence term of Simakov et al.'s bidirectional similarity, and the
    texture energy Kwatra et al. minimise: low when every part of the output
    looks like some part of the exemplar. Garbage and visible seams raise it.
    A verbatim copy scores exactly 0, so read it together with
    :func:`patch_completeness`.

    Parameters
    ----------
    output, exemplar : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count.
    patch : int
        Patch side (default 7); clamped to the smallest image side.
    stride : int
        Step of the grid of output patches evaluated (1 = every patch).
    tileable : bool
        The output wraps around: its patches may cross the border.
    exemplar_tileable : bool
        The exemplar wraps around: one database patch per exemplar pixel.
    max_queries : int or None
        Evaluate a seeded random subset of this many output patches (of the
        strided grid); each is still compared with *every* exemplar patch. The
        default, 32768, estimates the mean to well under 1% of its spread and
        keeps a 1024x1024 output against a 128x128 exemplar RGB to about 3.5 s of
        CPU time (measured on this project's 2-core machine; 131072 queries took
        13 s, so every one of the million patches, None, would take about 100 s).
    seed : int or numpy.random.Generator
        Chooses the subset.
    per_patch : bool
        Also return each evaluated patch's distance and position, to split the
        mean by what the patches hold.

    Returns
    -------
    dict
        ``mean`` and ``p95`` (95th percentile) of the RMS distance per
        pixel-channel, in [0, 1]; with ``per_patch``, ``distances`` (n,) and
        ``corners`` ((n,) rows, (n,) columns: each patch's top-left pixel).

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008.
    Kwatra, Essa, Bobick, Kwatra. Texture Optimization for Example-based
    Synthesis. SIGGRAPH 2005.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> patch_coherence(ex[4:20, 6:30], ex)["mean"]
    0.0
    """
    out, ex = _pair(output, exemplar)
    stride = _pos_int(stride, "stride")
    max_queries = _pos_int(max_queries, "max_queries", allow_none=True)
    p = _effective_patch(patch, (out, tileable), (ex, exemplar_tileable))
    qv_shape = patch_view(out, p, tileable).shape
    q_pos = _sample_positions(qv_shape[0], qv_shape[1], stride, max_queries, seed)
    dist = _nearest_rms(out, ex, p, q_wrap=tileable, db_wrap=exemplar_tileable, q_pos=q_pos)
    if per_patch:
        return dict(_summary(dist), distances=dist, corners=q_pos)
    return _summary(dist)


def patch_completeness(
    output,
    exemplar,
    *,
    patch: int = 7,
    stride: int = 1,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    max_queries: int | None = COMPLETENESS_QUERIES,
    seed=0,
) -> dict:
    """Distance from each exemplar patch to its nearest output patch.

    The completeness term of Simakov et al.'s bidirectional similarity: low
    when everything in the exemplar appears somewhere in the output. Verbatim
    crops of part of the exemplar and outputs with little variety score badly.

    Parameters
    ----------
    output, exemplar : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count.
    patch : int
        Patch side (default 7); clamped to the smallest image side.
    stride : int
        Step of the grid of exemplar patches evaluated.
    tileable, exemplar_tileable : bool
        Output / exemplar wrap around.
    max_queries : int or None
        Evaluate a seeded random subset of this many exemplar patches; each is
        compared with *every* output patch, which is where the work is (the
        output may have a million patches). The default, 512, estimates the
        mean to about 5% of its spread and takes about 6 s of CPU time for a
        1024x1024 RGB output (patch 7; 1024 queries took 8.6 s, the rest is
        gathering the million output patches); None evaluates every exemplar
        patch (about 15x the 1024-query time for a 128x128 exemplar).
    seed : int or numpy.random.Generator
        Chooses the subset.

    Returns
    -------
    dict
        ``mean`` and ``p95`` of the RMS distance per pixel-channel, in [0, 1].

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> patch_completeness(np.tile(ex, (2, 2, 1)), ex)["mean"]
    0.0
    """
    out, ex = _pair(output, exemplar)
    stride = _pos_int(stride, "stride")
    max_queries = _pos_int(max_queries, "max_queries", allow_none=True)
    p = _effective_patch(patch, (out, tileable), (ex, exemplar_tileable))
    qv_shape = patch_view(ex, p, exemplar_tileable).shape
    q_pos = _sample_positions(qv_shape[0], qv_shape[1], stride, max_queries, seed)
    dist = _nearest_rms(ex, out, p, q_wrap=exemplar_tileable, db_wrap=tileable, q_pos=q_pos)
    return _summary(dist)
