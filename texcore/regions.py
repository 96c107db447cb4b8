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


def _band_labels(key: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, int]:
    """Labels (int32, 0 off ``valid``) of the 4-connected regions of equal ``key`` in one band,
    numbered 1.. in the raster order of their first pixel, and their count."""
    h, w = key.shape
    grid = np.zeros((2 * h - 1, 2 * w - 1), np.uint8)
    grid[::2, ::2] = valid
    grid[::2, 1::2] = (key[:, 1:] == key[:, :-1]) & valid[:, 1:] & valid[:, :-1]
    grid[1::2, ::2] = (key[1:] == key[:-1]) & valid[1:] & valid[:-1]
    n, lab = cv2.connectedComponents(grid, connectivity=4, ltype=cv2.CV_32S)
    return np.ascontiguousarray(lab[::2, ::2]), n - 1


def label_equal(key: np.ndarray, background) -> np.ndarray:
    """Label the 4-connected regions of equal value of a 2-D integer array.

    The labels of ``skimage.measure.label(key, background=background, connectivity=1)``:
    0 where ``key == background``, the regions numbered 1.. in the raster order of
    their first pixel (tested equal).

    Parameters
    ----------
    key : ndarray of int, (H, W)
    background : int
        The value that is no region.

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
    labels = np.zeros((H, W), np.int32)
    if not labels.size:
        return labels
    rows = max(1, BAND_PIXELS // max(W, 1))
    # Union-find over the bands' labels: a region crossing a band's top row is joined to the
    # one above it, each set under its smallest label (its first appearance).
    count = 0
    pairs = []
    for y0 in range(0, H, rows):
        y1 = min(H, y0 + rows)
        k = key[y0:y1]
        lab, n = _band_labels(k, k != background)
        lab[lab > 0] += count
        labels[y0:y1] = lab
        count += n
        if y0:
            above, below = labels[y0 - 1], labels[y0]
            join = (above > 0) & (key[y0 - 1] == key[y0])
            pairs.append(np.unique(np.stack([above[join], below[join]], 1), axis=0))
    if pairs:
        up = np.arange(count + 1)

        def find(a):
            while up[a] != a:
                up[a] = up[up[a]]
                a = up[a]
            return a

        for a, b in np.concatenate(pairs).tolist():
            ra, rb = find(a), find(b)
            if ra != rb:
                up[max(ra, rb)] = min(ra, rb)
        while True:  # every label straight to its set's root
            nxt = up[up]
            if np.array_equal(nxt, up):
                break
            up = nxt
        # Sets numbered in the order of their roots, which is that of their first pixels.
        rank = np.cumsum(up == np.arange(up.size)) - 1
        labels = rank[up][labels].astype(np.int32)
    return labels
