"""Patch placement for graph-cut textures: matching costs and sampling.

For a window ``O`` of the output (shape (ph, pw, C)) with a mask ``m`` of the
pixels that count (covered output pixels, optionally restricted to a sub-patch),
the cost of copying the exemplar block at ``e`` into the window is the mean
squared difference over the masked pixels,

    C(e) = sum_m (O - E_e)^2 / (|m| C)
         = (sum m O^2 - 2 (mO * E)(e) + (m * sum_c E^2)(e)) / (|m| C),

where ``*`` is cross-correlation. The three terms are computed for every
exemplar position at once with ``cv2.matchTemplate`` (TM_CCORR, DFT based for
large templates), so partial overlaps of any shape cost the same as full ones.
Only the window around the region being filled is read, which keeps the work
per patch independent of the output size.
"""
from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["masked_ssd", "masked_ssd_sum", "valid_block_costs", "sample_log_weights", "choose_offset",
           "block_origins"]


def block_origins(extent: int, block: int, step: int, *, tileable: bool = False,
                  inside: bool = False) -> list[int]:
    """Origins of blocks of side ``block``, at most ``step`` apart, covering [0, extent).

    ``tileable``: on a torus of circumference ``extent``, ``max(2, ceil(extent / step))``
    origins spread evenly (``i * extent // n``), so every overlap, the wrap-around one
    included, is at least ``block - step``. Otherwise origins ``0, step, 2 step, ...``
    until a block reaches ``extent`` (the last may run past it: the caller crops, as
    quilting does), or with ``inside`` spread evenly over ``[0, extent - block]`` so
    every block lies inside (graph cut's windows).

    Examples
    --------
    >>> block_origins(100, 32, 26), block_origins(100, 32, 26, inside=True)
    ([0, 26, 52, 78], [0, 23, 45, 68])
    >>> block_origins(100, 32, 26, tileable=True)
    [0, 25, 50, 75]
    """
    if tileable:
        n = max(2, math.ceil(extent / step))
        return [(i * extent) // n for i in range(n)]
    if extent <= block:
        return [0]
    n = math.ceil((extent - block) / step) + 1
    if not inside:
        return [i * step for i in range(n)]
    return [int(round(i * (extent - block) / (n - 1))) for i in range(n)]


def masked_ssd_sum(
    exemplar: np.ndarray,
    exemplar_sq: np.ndarray,
    window: np.ndarray,
    mask: np.ndarray,
) -> np.ndarray:
    """Sum of squared differences over the masked window pixels, for every exemplar block.

    The expanded form sum(M E^2) - 2 sum(M T E) + sum(M T^2): two plain
    correlations (cv2.matchTemplate picks direct or DFT, any channel count),
    about twice as fast as cv2's masked TM_SQDIFF. Clamped at 0, where DFT
    round-off dips below it. Shapes as in :func:`masked_ssd`; float64.
    """
    m = np.ascontiguousarray(mask, dtype=np.float32)
    mw = np.ascontiguousarray(window * m[..., None], dtype=np.float32)
    const = float((mw.astype(np.float64) * window).sum())
    cross = cv2.matchTemplate(exemplar, mw, cv2.TM_CCORR).astype(np.float64)
    energy = cv2.matchTemplate(exemplar_sq, m, cv2.TM_CCORR).astype(np.float64)
    ssd = const - 2.0 * cross + energy
    return np.maximum(ssd, 0.0, out=ssd)


def masked_ssd(
    exemplar: np.ndarray,
    exemplar_sq: np.ndarray,
    window: np.ndarray,
    mask: np.ndarray,
) -> np.ndarray:
    """Mean squared difference between a masked window and every exemplar block.

    Parameters
    ----------
    exemplar : ndarray of float32, (h, w, C)
    exemplar_sq : ndarray of float32, (h, w)
        ``(exemplar ** 2).sum(-1)``, precomputed once.
    window : ndarray of float32, (ph, pw, C)
        Output pixels (any value where ``mask`` is 0).
    mask : ndarray, (ph, pw)
        1 where the pixel counts.

    Returns
    -------
    cost : ndarray of float64, (h - ph + 1, w - pw + 1)
        ``C(e)`` for each top-left exemplar position ``e``; zeros when the mask
        is empty (every placement is then equally good).

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003, sections 4 and 5 (FFT-based
    matching with partial overlaps).

    Examples
    --------
    >>> ex = np.random.default_rng(0).random((8, 8, 3), dtype=np.float32)
    >>> c = masked_ssd(ex, (ex ** 2).sum(-1), ex[2:6, 1:5], np.ones((4, 4), np.float32))
    >>> tuple(int(i) for i in np.unravel_index(np.argmin(c), c.shape))
    (2, 1)
    """
    h, w = exemplar.shape[:2]
    ph, pw = mask.shape
    m = mask.astype(np.float32)
    n = float(m.sum())
    out_shape = (h - ph + 1, w - pw + 1)
    if n == 0:
        return np.zeros(out_shape)
    return masked_ssd_sum(exemplar, exemplar_sq, window, m) / (n * exemplar.shape[2])


def sample_log_weights(logw: np.ndarray, rng: np.random.Generator) -> int:
    """Draw a flat index with probability proportional to ``exp(logw)``.

    Entries equal to ``-inf`` are never drawn (unless all are, then uniform).
    Works in the log domain: subtracting the maximum first means nothing
    underflows to an all-zero distribution, however small ``k`` is.
    """
    flat = np.asarray(logw, np.float64).ravel()
    top = flat.max()
    if not np.isfinite(top):
        return int(rng.integers(flat.size))
    p = np.exp(flat - top)
    c = np.cumsum(p)
    return int(min(np.searchsorted(c, rng.random() * c[-1], side="right"), flat.size - 1))


def choose_offset(
    cost: np.ndarray | None,
    shape: tuple[int, int],
    *,
    strategy: str,
    k: float,
    sigma2: float,
    rng: np.random.Generator,
    exclude: tuple[int, int] | None = None,
) -> tuple[int, int]:
    """Pick an exemplar block position from matching costs.

    ``strategy="random"`` ignores ``cost`` (uniform). Otherwise the position is
    drawn with probability proportional to ``exp(-C / (k sigma^2))``, Kwatra et
    al.'s rule. ``exclude`` (a position) is never drawn when other positions
    exist: re-placing the copy already at the target cannot improve the seams.
    """
    ny, nx = shape
    if strategy == "random" or cost is None:
        logw = np.zeros(shape)
    elif sigma2 <= 0:
        logw = np.zeros(shape)  # constant exemplar: every block is the same
    else:
        logw = -cost / (k * sigma2)
    if exclude is not None and ny * nx > 1:
        ey, ex = exclude
        if 0 <= ey < ny and 0 <= ex < nx:
            logw = np.array(logw, dtype=np.float64, copy=True)
            logw[ey, ex] = -np.inf
    idx = sample_log_weights(logw, rng)
    return divmod(idx, nx)


def valid_block_costs(
    exemplar_valid: np.ndarray,
    exemplar_sq_valid: np.ndarray,
    valid: np.ndarray,
    window: np.ndarray,
    mask: np.ndarray,
    pad: tuple[int, int, int, int] = (0, 0, 0, 0),
) -> tuple[np.ndarray, np.ndarray]:
    """Mean squared difference over the pixels that count on both sides, for every block.

    Like :func:`masked_ssd`, but exemplar pixels with ``valid`` False (an
    exemplar mask, the hole of a hole-filling input) and, with ``pad``, block
    pixels hanging off the exemplar do not count either: the cost of block
    ``e`` is ``sum m v_e (O - E_e)^2 / (C sum m v_e)``. The four sums are plain
    correlations (cv2.matchTemplate).

    Parameters
    ----------
    exemplar_valid : ndarray of float32, (h, w, C)
        The exemplar times ``valid`` (masked pixels zero).
    exemplar_sq_valid : ndarray of float32, (h, w)
        ``(exemplar ** 2).sum(-1) * valid``.
    valid : ndarray of float32, (h, w)
        1 where an exemplar pixel may be copied.
    window, mask : as in :func:`masked_ssd`
    pad : (top, bottom, left, right)
        How far a block may hang off the exemplar on each side.

    Returns
    -------
    cost : ndarray of float64, (h + top + bottom - ph + 1, w + left + right - pw + 1)
        Index ``i`` is the block whose top-left is at ``i - (top, left)``;
        ``inf`` where no pixel counts.
    count : ndarray of float64, same shape
        The number of pixels that count for each block.

    Examples
    --------
    >>> ex = np.random.default_rng(0).random((8, 8, 3), dtype=np.float32)
    >>> v = np.ones((8, 8), np.float32)
    >>> c, n = valid_block_costs(ex, (ex ** 2).sum(-1), v, ex[2:6, 1:5], np.ones((4, 4)))
    >>> tuple(int(i) for i in np.unravel_index(np.argmin(c), c.shape)), float(n.max())
    ((2, 1), 16.0)
    """
    top, bottom, left, right = (int(p) for p in pad)

    def padded(a):
        if not (top or bottom or left or right):
            return np.ascontiguousarray(a, dtype=np.float32)
        return cv2.copyMakeBorder(np.ascontiguousarray(a, dtype=np.float32), top, bottom, left, right,
                                  cv2.BORDER_CONSTANT, value=0)

    ev, esq, v = padded(exemplar_valid), padded(exemplar_sq_valid), padded(valid)
    if ev.ndim == 2:
        ev = ev[..., None]
    m = np.ascontiguousarray(mask, dtype=np.float32)
    mw = np.ascontiguousarray(window * m[..., None], dtype=np.float32)
    msq = np.ascontiguousarray((mw.astype(np.float32) * window).sum(-1), dtype=np.float32)
    # In place, in the order of ``max(const - 2 cross + energy, 0) / (count C)``
    # (the same values): these maps are exemplar-sized, a large part of the
    # peak memory of a whole-exemplar placement.
    ssd = cv2.matchTemplate(ev, mw, cv2.TM_CCORR).astype(np.float64)
    ssd *= 2.0
    np.subtract(cv2.matchTemplate(v, msq, cv2.TM_CCORR).astype(np.float64), ssd, out=ssd)
    ssd += cv2.matchTemplate(esq, m, cv2.TM_CCORR).astype(np.float64)
    np.maximum(ssd, 0.0, out=ssd)
    count = cv2.matchTemplate(v, m, cv2.TM_CCORR).astype(np.float64)
    np.rint(count, out=count)  # sums of 0/1 products: integers up to DFT round-off
    den = np.maximum(count, 1)
    den *= window.shape[-1]
    ssd /= den
    del den
    ssd[~(count > 0)] = np.inf
    return ssd, count
