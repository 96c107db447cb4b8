"""Appearance-space exemplar transform (Lefebvre & Hoppe 2006).

Synthesis that compares raw colours at a coarse pyramid level sees a blur: a
thin groove, a mortar line or a grid bar has vanished from the colours long
before the coarsest level. Lefebvre & Hoppe's remedy is to synthesize in an
*appearance space*: every exemplar pixel is replaced by a short vector, the PCA
projection of its (Gaussian-weighted) 5x5 colour neighbourhood, so a pixel's
vector already says "on a horizontal dark edge" or "inside a bright blob".
Neighbourhoods of such vectors then carry structure, not colour only, at a
fraction of the dimensions a larger raw window would need.

Optionally a *feature-distance* channel is appended to the colours before the
transform: the signed distance to the exemplar's salient dark or bright
features (grooves, lines, holes), clipped to a few pixels. It makes the position
relative to a line part of every neighbourhood, which keeps lines continuous
across seams.

The module holds the neighbourhood extraction and the PCA used by
:mod:`synth.pixel_fast` as well, so there is one implementation of each.
"""
from __future__ import annotations

import cv2
import numpy as np

from texcore.memory import release_freed

from .codes import Codes, as_float32

__all__ = ["appearance_space", "feature_distance", "neighbourhoods", "pca", "projected_neighbourhoods",
           "window_view"]


def window_view(img: np.ndarray, window: int) -> np.ndarray:
    """(h, w, window, window, C) read-only view of every pixel's neighbourhood,
    ``img`` mirrored at its borders: :func:`neighbourhoods` without the copy, for
    callers that gather a few pixels' vectors many times."""
    prow, pcol = _padded_indices(img.shape[0], img.shape[1], window // 2)
    pad = img[prow[:, None], pcol[None, :]]
    view = np.lib.stride_tricks.sliding_window_view(pad, (window, window), axis=(0, 1))
    return view.transpose(0, 1, 3, 4, 2)  # (h, w, C, win, win) -> order (dy, dx, channel)


def _padded_indices(h: int, w: int, r: int) -> tuple[np.ndarray, np.ndarray]:
    """The image row (column) of each row (column) of the image mirrored by ``r`` px at its
    borders: mirroring is separable, so ``img[prow[:, None], pcol]`` is the padded image, and a
    few pixels' neighbourhoods or a strip of rows can be read without padding all of it."""
    mode = "reflect" if min(h, w) > r else "symmetric"
    return np.pad(np.arange(h), r, mode=mode), np.pad(np.arange(w), r, mode=mode)


def neighbourhoods(img: np.ndarray, window: int, rows: np.ndarray | None = None) -> np.ndarray:
    """(h*w, window*window*C) neighbourhood vectors, mirrored at the borders;
    with ``rows`` (linear pixel indices) only those pixels' vectors.

    Rows are in (dy, dx, channel) order. Mirroring (rather than replicating the
    edge) keeps a run of one repeated border column from matching the exemplar
    perfectly, so such streaks are not self-reinforcing in a synthesis.

    Examples
    --------
    >>> import numpy as np
    >>> neighbourhoods(np.zeros((4, 5, 3), np.float32), 3).shape
    (20, 27)
    """
    h, w, c = img.shape
    if rows is None:
        return np.ascontiguousarray(window_view(img, window).reshape(-1, window * window * c))
    prow, pcol = _padded_indices(h, w, window // 2)
    win = np.arange(window)
    return img[prow[(rows // w)[:, None, None] + win[None, :, None]],
               pcol[(rows % w)[:, None, None] + win[None, None, :]]].reshape(len(rows), -1)


def projected_neighbourhoods(img: np.ndarray, window: int, dims: int, *,
                             weights: np.ndarray | None = None, chunk: int = 1 << 14,
                             dtype=np.float32, scale: np.ndarray | None = None):
    """PCA (:func:`pca`) of ``img``'s neighbourhood vectors (times ``weights``
    per entry, if given) and every pixel's centred projection, (h*w, dims):
    ``(mu, axes, kept, feat)``. The same numbers as ``pca(neighbourhoods(img,
    window) * weights, dims)`` and the projection of all of them, without ever
    holding all h*w neighbourhoods (a 1000 px exemplar's 7x7 windows of 8-D
    vectors are 1.6 GB); they are built about ``chunk`` pixels (whole image rows)
    at a time, each strip of rows mirrored on its own (the same values as
    :func:`window_view`'s, without its padded copy of the whole image).
    ``dtype``: of ``feat`` (the projections are float32, rounded to it);
    ``np.int8`` gives :class:`~synth.methods.pixel_fast.codes.Codes`, each
    column's scale set from the projections of ``_PCA_ROWS`` pixels drawn at
    random (twice their largest magnitude, so that the rare pixels beyond the
    sample's range are seldom clipped). ``scale`` (per channel): ``img`` holds
    int8 codes of the values ``img * scale``
    (:func:`~synth.methods.pixel_fast.codes.quantized`).

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).random((20, 30, 3), dtype=np.float32)
    >>> mu, axes, kept, feat = projected_neighbourhoods(img, 5, 4)
    >>> nb = neighbourhoods(img, 5)
    >>> bool(np.allclose(feat, nb @ axes - mu @ axes, atol=1e-5))
    True
    """
    h, w, c = img.shape
    n = h * w
    dims = min(dims, window * window * c)
    r = window // 2
    # Strips of rows mirrored on their own: window_view's values without its padded
    # copy of the whole image (32 MB for a 1024 px level of 8-D vectors).
    prow, pcol = _padded_indices(h, w, r)
    # float32 (an int8 or float16 image's values, exactly; a float32 one's sample as it is).
    # One factor per neighbourhood entry: the codes' scale of its channel, times its weight.
    entry = None if scale is None else np.tile(np.asarray(scale, np.float32), window * window)
    if weights is not None:
        entry = weights if entry is None else entry * weights
    sub = as_float32(neighbourhoods(img, window, np.arange(0, n, max(1, n // _PCA_ROWS))))
    if entry is not None:
        sub = sub * entry
    mu, axes, kept = pca(sub, dims, max_rows=len(sub))
    del sub  # not held through the projection below (13 MB for 7x7 windows of 8-D vectors)
    if np.dtype(dtype) == np.int8:
        # The codes' scales from the projections of pixels drawn at random: the PCA's
        # evenly strided sample can alias with the exemplar's period (8 px stripes
        # seen at one phase) and miss the largest projections, which would then clip.
        probe = np.sort(np.random.default_rng(0).choice(n, min(n, _PCA_ROWS), replace=False))
        probe = as_float32(neighbourhoods(img, window, probe))
        if entry is not None:
            probe *= entry
        peak = np.abs((probe - mu) @ axes).max(axis=0)
        del probe
        feat = Codes(n, axes.shape[1], np.maximum(2 * peak, 1e-30) / 127)
    else:
        feat = np.empty((n, axes.shape[1]), dtype)
    release_freed()  # nor kept resident: the chunks below are larger blocks than it freed
    mu_proj = mu @ axes
    step = max(1, chunk // w)  # whole image rows: one copy of the view per chunk
    # One buffer for every chunk's copy: a new array per chunk was made while the
    # last was still held, two chunks at once (49 of the 122 MiB traced peak of
    # a 512 -> 1024 pixel-fast run). The rows multiplied are the same, so the
    # projections are the same numbers.
    buf = np.empty((min(step, h) * w, window * window * c), np.float32)
    for y0 in range(0, h, step):
        y1 = min(y0 + step, h)
        strip = img[prow[y0:y1 + 2 * r][:, None], pcol[None, :]]
        # Converted once per strip, exactly, by OpenCV: the window copy below
        # converting float16 or int8 itself took as long as the projection.
        strip = as_float32(strip)
        rows = np.lib.stride_tricks.sliding_window_view(
            strip, (window, window), axis=(0, 1)).transpose(0, 1, 3, 4, 2)
        nb = buf[:rows.shape[0] * w]
        np.copyto(nb.reshape(rows.shape), rows)
        del rows, strip
        if entry is not None:
            nb *= entry
        if isinstance(feat, Codes):
            proj = nb @ axes
            proj -= mu_proj
            feat.put(y0 * w, proj)
        else:
            np.subtract(nb @ axes, mu_proj, out=feat[y0 * w:y0 * w + len(nb)])
    del buf, nb
    release_freed()  # the buffer, before the caller's next tables are built on top
    return mu, axes, kept, feat


#: Rows the PCA's covariance is estimated on (an even subsample).
_PCA_ROWS = 8192


def pca(x: np.ndarray, dims: int, *, max_rows: int = _PCA_ROWS) -> tuple[np.ndarray, np.ndarray, float]:
    """Mean (D,), the top ``dims`` principal axes (D, dims) of the rows of ``x``,
    and the share of the total variance those axes keep.

    The covariance is estimated on an even subsample of at most ``max_rows``
    rows (the leading axes of a texture's neighbourhoods are stable long before
    that; the full product would cost D**2 per row). It is diagonalised exactly
    (through the rows' Gram matrix when they are fewer than D), so the result is
    deterministic; each axis' sign is fixed (largest entry positive).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.random.default_rng(0).random((100, 6), dtype=np.float32)
    >>> mu, axes, kept = pca(x, 2)
    >>> mu.shape, axes.shape, 0 < kept < 1
    ((6,), (6, 2), True)
    """
    sub = x[:: max(1, len(x) // max_rows)]
    mu = sub.mean(axis=0, dtype=np.float64)
    xc = sub - mu.astype(np.float32)
    n, d = xc.shape
    axes = None
    if dims < n < d:
        # Fewer rows than dimensions (a large window on a small exemplar): the
        # n x n Gram matrix has the covariance's nonzero eigenvalues, and its
        # eigenvectors map to the axes, at O(n^2 d) instead of O(d^3) (a 24 px
        # exemplar with window 23: 30 s -> well under a second).
        vals, u = np.linalg.eigh((xc @ xc.T).astype(np.float64) / n)
        order = np.argsort(vals)[::-1][:dims]
        lam = vals[order]
        if lam[-1] > 1e-9 * max(lam[0], 0.0):
            axes = (xc.T.astype(np.float64) @ u[:, order]) / np.sqrt(n * lam)
    if axes is None:
        vals, vecs = np.linalg.eigh((xc.T @ xc).astype(np.float64) / max(n, 1))
        order = np.argsort(vals)[::-1][:dims]
        axes = vecs[:, order]
    big = np.abs(axes).argmax(axis=0)
    axes *= np.sign(axes[big, np.arange(axes.shape[1])] + 1e-300)
    total = float(np.clip(vals, 0, None).sum())
    kept = float(np.clip(vals[order], 0, None).sum()) / total if total > 0 else 1.0
    return mu.astype(np.float32), np.ascontiguousarray(axes, dtype=np.float32), min(kept, 1.0)


def feature_distance(image: np.ndarray, *, radius: float = 4.0, contrast: float = 1.0) -> np.ndarray:
    """Signed, clipped distance to the salient thin features of ``image``, in [-1, 1].

    Features are pixels whose luminance departs from its local mean (Gaussian,
    sigma 3 px) by more than ``contrast`` standard deviations of that departure:
    grooves, mortar, bars, holes. The value is ``+d / radius`` outside them and
    ``-d / radius`` inside (``d`` the Euclidean distance to the nearest pixel of
    the other kind), clipped to [-1, 1]. A featureless exemplar gives all ones.

    Parameters
    ----------
    image : ndarray (h, w, C), float in [0, 1]
    radius : float
        Distance (pixels) at which the channel saturates.
    contrast : float
        Threshold of the feature mask, in standard deviations.

    Returns
    -------
    ndarray (h, w) float32

    References
    ----------
    Lefebvre, Hoppe. Appearance-Space Texture Synthesis. SIGGRAPH 2006, sec. 5
    (feature distance).

    Examples
    --------
    >>> import numpy as np
    >>> img = np.full((20, 20, 1), 0.8, np.float32); img[10] = 0.1
    >>> fd = feature_distance(img)
    >>> float(fd[10, 5]) < 0 < float(fd[2, 5])
    True
    """
    lum = image.mean(axis=2).astype(np.float32)
    high = lum - cv2.GaussianBlur(lum, (0, 0), 3.0, borderType=cv2.BORDER_REFLECT)
    sd = float(high.std())
    if sd < 1e-6:
        return np.ones(lum.shape, np.float32)
    mask = (np.abs(high) > contrast * sd).astype(np.uint8)
    if mask.all() or not mask.any():
        return np.ones(lum.shape, np.float32)
    outside = cv2.distanceTransform(1 - mask, cv2.DIST_L2, 5)
    inside = cv2.distanceTransform(mask, cv2.DIST_L2, 5)
    return np.clip((outside - inside) / radius, -1.0, 1.0).astype(np.float32)


def _gaussian_weights(window: int, c: int) -> np.ndarray:
    """Per-entry weights of a (dy, dx, channel) neighbourhood vector: a Gaussian
    of sigma window/4 per pixel, so the centre dominates as in the paper."""
    offs = np.arange(window) - window // 2
    g = np.exp(-(offs[:, None] ** 2 + offs[None, :] ** 2) / (2 * (window / 4.0) ** 2))
    return np.repeat(np.sqrt(g / g.max()).ravel(), c).astype(np.float32)


def appearance_space(
    exemplar: np.ndarray,
    *,
    window: int = 5,
    dims: int = 8,
    feature_weight: float = 0.0,
) -> np.ndarray:
    """The exemplar transformed to appearance space: (h, w, dims) float32.

    Each pixel becomes the PCA projection (centred) of its Gaussian-weighted
    ``window x window`` colour neighbourhood. With ``feature_weight > 0`` the
    signed feature distance (:func:`feature_distance`, times the weight) is
    appended to the colours first, as an extra channel.

    Parameters
    ----------
    exemplar : ndarray (h, w, C), float in [0, 1]
    window : int
        Odd neighbourhood side (5 in the paper).
    dims : int
        Appearance-space dimensions (8 in the paper); capped at the
        neighbourhood length.
    feature_weight : float
        Weight of the feature-distance channel relative to a colour channel;
        0 leaves it out.

    Returns
    -------
    ndarray (h, w, d) float32, ``d = min(dims, window**2 * channels)``.

    References
    ----------
    Lefebvre, Hoppe. Appearance-Space Texture Synthesis. SIGGRAPH 2006.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((16, 16, 3), dtype=np.float32)
    >>> appearance_space(ex).shape
    (16, 16, 8)
    """
    ex = exemplar if exemplar.ndim == 3 else exemplar[..., None]
    h, w, _ = ex.shape
    if feature_weight > 0:
        fd = feature_distance(ex) * np.float32(feature_weight)
        ex = np.concatenate([ex, fd[..., None]], axis=2)
    window = max(1, min(window, h if h % 2 else h - 1, w if w % 2 else w - 1))
    c = ex.shape[2]
    *_, feat = projected_neighbourhoods(np.ascontiguousarray(ex, dtype=np.float32), window, dims,
                                        weights=_gaussian_weights(window, c))
    return feat.reshape(h, w, -1)
