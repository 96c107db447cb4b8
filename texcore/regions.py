"""Connected regions of equal value by OpenCV's labelling, in bands of rows.

The detectors label a provenance map's copies (regions of one offset) at the end
of every synthesis. scikit-image's labelling would import ``scipy.ndimage``
there, about 0.12 s of a command-line run; OpenCV's labels binary images only,
so regions of equal value are labelled on a grid of twice the resolution whose
odd pixels join equal neighbours. Bands of rows keep that grid and its labels
small at any size.
"""
from __future__ import annotations

import cv2
import numpy as np

__all__ = ["label_equal"]

#: Output pixels per band (its labelling grid holds four times as many).
BAND_PIXELS = 1 << 18


def _band_labels(key: np.ndarray, valid: np.ndarray, grid: np.ndarray, out: np.ndarray) -> int:
    """Label (in ``out``, 0 off ``valid``) the 4-connected regions of equal ``key`` in one band,
    numbered 1.. in the raster order of their first pixel; returns their count. ``grid`` (uint8)
    and ``out`` (int32) are ``(2 h - 1, 2 w - 1)`` buffers, ``grid`` 0 at its odd-odd pixels;
    the band's labels are ``out[::2, ::2]``."""
    grid[::2, ::2] = valid
    np.logical_and(key[:, 1:] == key[:, :-1], valid[:, 1:] & valid[:, :-1], out=grid[::2, 1::2])
    np.logical_and(key[1:] == key[:-1], valid[1:] & valid[:-1], out=grid[1::2, ::2])
    n, lab = cv2.connectedComponents(grid, labels=out, connectivity=4, ltype=cv2.CV_32S)
    if lab is not out:  # OpenCV wrote elsewhere (it reuses a buffer of the right size and type)
        out[...] = lab
    return n - 1


def label_equal(key: np.ndarray, background, out: np.ndarray | None = None) -> np.ndarray:
    """Label the 4-connected regions of equal value of a 2-D integer array.

    The labels of ``skimage.measure.label(key, background=background, connectivity=1)``:
    0 where ``key == background``, the regions numbered 1.. in the raster order of
    their first pixel (tested equal).

    Parameters
    ----------
    key : ndarray of int, (H, W)
    background : int
        The value that is no region.
    out : ndarray of int32, (H, W), optional
        Where to write the labels; ``key`` itself may be given (an int32 key the caller
        has no further use for: no second map-sized array).

    Returns
    -------
    ndarray of int32, (H, W)

    Examples
    --------
    >>> import numpy as np
    >>> label_equal(np.array([[1, 1, 2], [3, 1, 2], [-1, 3, 3]]), -1).tolist()
    [[1, 1, 2], [3, 1, 2], [0, 4, 4]]
    """
    key = np.asarray(key)
    H, W = key.shape
    if out is None:
        labels = np.empty((H, W), np.int32)
    elif out.shape != key.shape or out.dtype != np.int32:
        raise ValueError(f"out must be int32 of shape {key.shape}, got {out.dtype} {out.shape}")
    else:
        labels = out
    if not labels.size:
        return labels
    rows = max(1, BAND_PIXELS // max(W, 1))
    # One grid and one label buffer for every band, and the final numbering written band by
    # band in place: fresh band-sized and map-sized temporaries, each paged in anew after the
    # detectors hand memory back (texcore.memory.release_freed), were most of a 2048 px map's
    # labelling.
    g_rows = 2 * min(rows, H) - 1
    grid = np.zeros((g_rows, 2 * W - 1), np.uint8)
    buf = np.empty((g_rows, 2 * W - 1), np.int32)
    # Union-find over the bands' labels: a region crossing a band's top row is joined to the
    # one above it, each set under its smallest label (its first appearance). Each pair is one
    # int64 (above << 32 | below): unique on them is a sort of numbers, not of rows.
    count = 0
    pairs = []
    above_key = None  # the key of the row above the band (``labels`` may have overwritten it)
    for y0 in range(0, H, rows):
        y1 = min(H, y0 + rows)
        k = key[y0:y1]
        g = 2 * (y1 - y0) - 1
        n = _band_labels(k, k != background, grid[:g], buf[:g])
        first_key, last_key = k[0].copy(), k[-1].copy()
        band = labels[y0:y1]
        band[...] = buf[:g:2, ::2]
        np.add(band, count, out=band, where=band > 0)
        count += n
        if y0:
            above, below = labels[y0 - 1], labels[y0]
            join = (above > 0) & (above_key == first_key)
            pairs.append(np.unique((above[join].astype(np.int64) << 32) | below[join]))
        above_key = last_key
    del grid, buf
    if pairs:
        up = np.arange(count + 1)

        def find(a):
            while up[a] != a:
                up[a] = up[up[a]]
                a = up[a]
            return a

        joined = np.concatenate(pairs)
        for a, b in zip((joined >> 32).tolist(), (joined & 0xFFFFFFFF).tolist()):
            ra, rb = find(a), find(b)
            if ra != rb:
                up[max(ra, rb)] = min(ra, rb)
        while True:  # every label straight to its set's root
            nxt = up[up]
            if np.array_equal(nxt, up):
                break
            up = nxt
        # Sets numbered in the order of their roots, which is that of their first pixels.
        rank = (np.cumsum(up == np.arange(up.size)) - 1).astype(np.int32)[up]
        for y0 in range(0, H, rows):
            labels[y0:y0 + rows] = rank[labels[y0:y0 + rows]]
    return labels
