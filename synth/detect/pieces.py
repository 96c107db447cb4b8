"""Copy pieces against the exemplar's element size: structure cut finer than its elements.

A patch or pixel method builds its output from verbatim pieces of the
exemplar (the provenance map's copies: 4-connected regions of one offset).
When the pieces are smaller than the exemplar's texture elements, every
element of the output is assembled from parts of different elements: slats
of a parquet cut into 6 px pieces of grain, a 32 px brick corner rebuilt
from 16 px patches into a maze of shadow stubs. Each piece is a true copy
and each coarse patch looks like some part of the exemplar, so the patch
and coarse scores (:mod:`synth.detect.structure`) stay low; the sizes tell.

Piece size
----------
The mean Euclidean distance from a copied pixel to the nearest cut (a
pixel with a 4-neighbour from another copy), ``piece_distance``. For a
square piece of side ``a`` the mean distance to its edge is ``a / 6``, so
``6 * piece_distance`` is the side of the square pieces the output is cut
into (a strip of width ``a`` gives ``a / 4``: long thin pieces count as
about their width, which is what breaks an element across).

Element size
------------
The exemplar's correlation width: ``sqrt`` of the area of the central lobe
of its normalised autocorrelation above ``CORRELATION_LEVEL`` (1/4), the
lags over which a pixel still predicts its neighbour (the correlation length
of texture analysis, as an area so that a slat, correlated far along its
grain and little across, counts by its area). 1 px for white noise (the
origin alone), 3 px for a 128 px grass or gravel photo, 10-16 px for a
64 px brick wall, parquet or photo crop, 40-50 px for a ramp.

``piece_ratio = 6 * piece_distance / correlation_width``: under 1 the
output's pieces are smaller than the exemplar's elements. It only matters
where copies can be seen (a recognisable exemplar, :mod:`synth.detect.visibility`):
a maze of small copies of grain or noise looks like grain or noise.

References
----------
Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
SIGGRAPH 2001 (the block must be larger than the texture's elements).
Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures. SIGGRAPH 2003
(copies of the exemplar at offsets).
Haralick, Shanmugam, Dinstein. Textural Features for Image Classification.
IEEE SMC 1973 (second-order statistics; correlation over lags).
Borgefors. Distance Transformations in Digital Images. CVGIP 1986 (the 5x5
chamfer distance to the cuts).
"""
from __future__ import annotations

import numpy as np

from texcore.cache import BoundedCache, content_key

__all__ = ["CORRELATION_LEVEL", "correlation_width", "piece_distance"]

#: Autocorrelation above which a lag belongs to the exemplar's central lobe.
CORRELATION_LEVEL = 0.25
#: Share of the output that must carry provenance for the pieces to be measured
#: (graph cut's blend marks the pixels it changed as unknown).
MIN_VALID = 0.5

_CACHE = BoundedCache()


def correlation_width(ex: np.ndarray) -> float:
    """``sqrt`` of the area (px) of the central lobe where the exemplar's autocorrelation exceeds 1/4.

    The autocorrelation is that of the channel mean less its mean, at lags up
    to half the shorter side, each lag normalised by its overlap (unbiased) and
    the whole by the variance; the lobe is the 4-connected set of lags above
    :data:`CORRELATION_LEVEL` that holds lag 0. Cached by content.

    Parameters
    ----------
    ex : ndarray of float32, (h, w, C)

    Examples
    --------
    >>> import numpy as np
    >>> noise = np.random.default_rng(0).random((64, 64, 1), dtype=np.float32)
    >>> correlation_width(noise)
    1.0
    >>> yy, xx = np.mgrid[0:64, 0:64]
    >>> blocks = (((yy // 16) + (xx // 16)) % 2).astype(np.float32)[..., None]
    >>> 10 < correlation_width(blocks) < 16
    True
    """
    key = content_key(ex)
    if key in _CACHE:
        return _CACHE[key]
    import cv2

    g = ex.mean(axis=2, dtype=np.float64)
    g = g - g.mean()
    h, w = g.shape
    L = max(1, min(h, w) // 2)
    # Any transform size past h + L holds the lags up to L without wrapping; a fast one
    # (2^a 3^b 5^c) is several times quicker than h + L + 1 itself (a prime for 512 px).
    shape = (cv2.getOptimalDFTSize(h + L + 1), cv2.getOptimalDFTSize(w + L + 1))
    spec = np.fft.rfft2(g, s=shape)
    cov = np.fft.fftshift(np.fft.irfft2(spec * np.conj(spec), s=shape))
    cy, cx = shape[0] // 2, shape[1] // 2
    # The pixels each lag overlaps, exactly (the former transform of ones, rounded).
    lag = np.abs(np.arange(-L, L + 1))
    count = np.maximum((h - lag)[:, None] * (w - lag)[None, :], 1).astype(np.float64)
    cov = cov[cy - L:cy + L + 1, cx - L:cx + L + 1] / count
    if cov[L, L] <= 1e-12:
        width = 0.0  # constant: no elements
    else:
        # The lobe about lag 0: its 4-connected component (OpenCV's labelling, not SciPy's, so that
        # the references prepared during a synthesis do not load SciPy under the method's peak).
        _, lobe = cv2.connectedComponents((cov / cov[L, L] > CORRELATION_LEVEL).astype(np.uint8), connectivity=4)
        width = float(np.sqrt((lobe == lobe[L, L]).sum()))
    return _CACHE.put(key, width)


def piece_distance(labels: np.ndarray) -> float | None:
    """Mean distance (px) from a copied pixel to the nearest cut between copies; None if unmeasurable.

    Parameters
    ----------
    labels : ndarray of int, (H, W)
        Copy labels (:func:`synth.metrics.copy_components`), 0 where the
        source is unknown: such pixels are neither cuts nor counted.

    Returns
    -------
    float or None
        None when under :data:`MIN_VALID` of the output carries provenance;
        ``inf`` when it is one copy (no cut).

    Examples
    --------
    >>> import numpy as np
    >>> strips = np.repeat(np.arange(1, 9)[None, :], 8, 0).repeat(8, 1)  # eight 8 px wide strips
    >>> piece_distance(strips)   # inner strips 0-3-0 px from their cuts (1.5), the outer two 0-7 (3.5)
    2.0
    """
    import cv2

    valid = labels > 0
    share = valid.mean()
    if share < MIN_VALID:
        return None
    dx = labels[:, :-1] != labels[:, 1:]
    dy = labels[:-1] != labels[1:]
    if share < 1:
        dx &= valid[:, :-1] & valid[:, 1:]
        dy &= valid[:-1] & valid[1:]
    cut = np.zeros(labels.shape, bool)
    cut[:, :-1] |= dx
    cut[:, 1:] |= dx
    cut[:-1] |= dy
    cut[1:] |= dy
    if not cut.any():
        return float("inf")
    # The 5x5 chamfer distance (Borgefors 1986): within 2 % of the Euclidean one, a tenth of its cost.
    dist = cv2.distanceTransform((~cut).view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5)
    if share == 1:
        return float(dist.mean(dtype=np.float64))
    return float(dist[valid].mean(dtype=np.float64))
