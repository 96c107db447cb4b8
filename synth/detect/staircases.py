"""Straight edges turned into staircases: structure broken finer than the coarse scores see.

An exemplar of axis-aligned shapes (tiles, squares, panels, a checkerboard)
has edges that run straight for many pixels. A pixel method can rebuild such
edges as staircases, wavy or slanted lines of one- and two-pixel steps, where
a cut line runs through the squares: the corners go and the straight edges
wave. The coarse scores (:mod:`synth.detect.structure`) box-filter over 2 px and
more, where a staircase and a straight edge look alike, and every 7x7 patch
of a staircase occurs at some corner of the exemplar; the runs along the
edges tell.

Edge elements
-------------
A pixel step (the colour difference between 4-neighbours, Euclidean over the
channels) above the exemplar's ``EDGE_QUANTILE`` (80th) percentile of steps,
and above two 8-bit levels, is an edge element: a unit of edge between two
pixels, vertical for a step along x, horizontal for one along y. The same
threshold is used for the output, so an edge the output blurs away is not
counted (blur is the seam score's business).

Runs, stubs and staircases
--------------------------
Along a straight axis-aligned edge, edge elements follow each other in the
edge's own direction: a vertical edge element at ``(y, x)`` continues at
``(y + 1, x)``. A run is such a line of elements; a stub is an element of a
run of at most ``STUB_RUN`` (2) px, the step of a staircase. A staircase is
an 8-connected group of stubs of at least ``STAIRCASE`` (5) elements: two or
more steps in a row, a slanted or wavy edge, not the lone short run at a
corner or a junction.

Scores
------
``exemplar_stub_share`` is the share of the exemplar's edge elements that
are stubs: 0.00-0.02 for a checkerboard, stripes or the blue squares pattern,
0.07 for the brick photo at its matched size, 0.09 for a diamond plate, and
0.35-0.9 for stone, grass, fur, a photo crop or noise, whose edges are
curved, short or everywhere. Only an exemplar under ``STRAIGHT`` (1/4, at
least three quarters of its edge length in straight runs) is judged: its
edges are straight. ``staircase_ratio`` is the share of the output's edge
elements in staircases over the exemplar's stub share (floored at one edge
element of the exemplar): staircases are made of stubs, so an output with
the exemplar's edges has at most about its stub share in staircases, and a
ratio above 1 means more of the output's edge length lies in staircases
than the exemplar has in short steps of any kind. -1 when not judged.

The output is read as the structure scores read it: at the same matched
size (:func:`synth.detect.structure.matched_factor`) and from the same seeded
windows (:func:`synth.detect.structure.sample_windows`), so the cost stays that of
a few 384 px windows.

References
----------
Canny. A Computational Approach to Edge Detection. IEEE PAMI 1986 (edge
elements from thresholded steps; edges as connected runs).
Freeman. Computer Processing of Line-Drawing Images. ACM Computing Surveys
1974 (chain codes: a digital straight line is long runs of one direction,
a slanted one short runs, steps, of two).
"""
from __future__ import annotations

import cv2
import numpy as np

from texcore.cache import BoundedCache, content_key

from .structure import WINDOW, WINDOWS, downscale, matched_factor, sample_windows

__all__ = ["EDGE_QUANTILE", "STAIRCASE", "STRAIGHT", "STUB_RUN", "edge_runs", "exemplar_edges",
           "staircase_scores"]

#: Percentile (as a share) of the exemplar's pixel steps above which a step is an edge element.
EDGE_QUANTILE = 0.8
#: Runs of at most this many edge elements along the edge are stubs (the steps of a staircase).
STUB_RUN = 2
#: 8-connected stubs in a group of at least this many elements make a staircase.
STAIRCASE = 5
#: Exemplars with a stub share under this have straight edges, and only they are judged.
STRAIGHT = 0.25
#: Fewer exemplar edge elements than this: no edges to judge.
MIN_EDGES = 64

_LEVEL = 1.0 / 255.0
_CACHE = BoundedCache()


def _steps(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Colour steps along x, (H, W-1), and along y, (H-1, W)."""
    a = np.asarray(img, np.float32)
    sx = np.sqrt(np.square(a[:, 1:] - a[:, :-1]).sum(axis=2))
    sy = np.sqrt(np.square(a[1:] - a[:-1]).sum(axis=2))
    return sx, sy


def _stubs(edges: np.ndarray) -> np.ndarray:
    """Edge elements in runs of at most STUB_RUN along axis 0."""
    h, w = edges.shape
    # Each column with a False after it, read in order: a run's id is the count of run starts so far.
    cols = np.zeros((w, h + 1), bool)
    cols[:, :h] = edges.T
    flat = cols.ravel()
    start = flat.copy()
    start[1:] &= ~flat[:-1]
    run = np.cumsum(start) * flat
    length = np.bincount(run, minlength=1)
    length[0] = STUB_RUN + 1
    return (length[run] <= STUB_RUN).reshape(w, h + 1)[:, :h].T


def edge_runs(img: np.ndarray, threshold: float) -> tuple[int, int, int]:
    """Edge elements, stubs and staircase elements of an image: ``(edges, stubs, staircase)``.

    Parameters
    ----------
    img : ndarray of float32, (H, W, C)
    threshold : float
        A step above this is an edge element.

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:32, 0:32]
    >>> edge_runs(((xx // 8) % 2).astype(np.float32)[..., None], 0.5)   # straight stripes: no stubs
    (96, 0, 0)
    >>> edge_runs((xx > yy).astype(np.float32)[..., None], 0.5)         # a 45-degree edge: all staircase
    (62, 62, 62)
    """
    sx, sy = _steps(img)
    ex, ey = sx > threshold, sy > threshold
    # Vertical edge elements run along y, horizontal ones along x.
    stub_x, stub_y = _stubs(ex), _stubs(ey.T).T
    H, W = img.shape[:2]
    count = np.zeros((H, W), np.int32)
    count[:, :-1] += stub_x
    count[:-1, :] += stub_y
    stairs = 0
    if count.any():
        _, lab = cv2.connectedComponents((count > 0).astype(np.uint8), connectivity=8)
        size = np.bincount(lab.ravel(), weights=count.ravel())
        size[0] = 0
        stairs = int(count[size[lab] >= STAIRCASE].sum())
    return int(ex.sum() + ey.sum()), int(stub_x.sum() + stub_y.sum()), stairs


def exemplar_edges(ex: np.ndarray) -> dict:
    """The exemplar's edge threshold, edge element count and stub share (at the size given). Cached."""
    key = content_key(ex)
    if key in _CACHE:
        return _CACHE[key]
    sx, sy = _steps(ex)
    steps = np.concatenate([sx.ravel(), sy.ravel()])
    t = max(float(np.quantile(steps, EDGE_QUANTILE)) if steps.size else 0.0, 2 * _LEVEL)
    edges, stubs, _ = edge_runs(ex, t)
    info = {"threshold": t, "edges": edges, "stub_share": stubs / edges if edges else 1.0}
    return _CACHE.put(key, info)


def staircase_scores(out: np.ndarray, ex: np.ndarray, *, seed: int = 0) -> dict:
    """Staircases in the output's edges, for an exemplar whose edges are straight.

    Parameters
    ----------
    out, ex : ndarray of float32, (H, W, C) and (h, w, C)
        Output and exemplar, same channel count, values in [0, 1].
    seed : int
        Chooses the windows read (the structure scores' windows for the same seed).

    Returns
    -------
    dict
        ``exemplar_stub_share`` (at the matched size), ``staircase_share``
        (the output's edge elements in staircases) and ``staircase_ratio``
        (that over the exemplar's stub share); the last two -1 when the
        exemplar's edges are not straight (stub share >= :data:`STRAIGHT`) or
        it has fewer than ``MIN_EDGES`` edge elements.

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:64, 0:64]
    >>> checker = (((yy // 8) + (xx // 8)) % 2).astype(np.float32)[..., None]
    >>> staircase_scores(checker, checker)["staircase_ratio"]
    0.0
    >>> wavy = ((((yy + 3 * np.sin(xx / 3)) // 8) + (xx // 8)) % 2).astype(np.float32)[..., None]
    >>> staircase_scores(wavy, checker)["staircase_ratio"] > 1
    True
    """
    f = matched_factor(ex.shape)
    info = exemplar_edges(downscale(ex, f))
    scores = {"exemplar_stub_share": float(info["stub_share"]), "staircase_share": -1.0,
              "staircase_ratio": -1.0}
    if info["stub_share"] >= STRAIGHT or info["edges"] < MIN_EDGES:
        return scores
    edges = stairs = 0
    rng = np.random.default_rng(seed)
    for y, x, h, w in sample_windows(out.shape, WINDOW * f, WINDOWS, rng):
        e, _, s = edge_runs(downscale(out[y:y + h, x:x + w], f), info["threshold"])
        edges, stairs = edges + e, stairs + s
    share = stairs / edges if edges else 0.0
    scores["staircase_share"] = share
    scores["staircase_ratio"] = share / max(info["stub_share"], 1.0 / info["edges"])
    return scores
