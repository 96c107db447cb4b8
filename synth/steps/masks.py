"""Exemplar masks and hole masks, shared by every synthesis method.

Two kinds of mask, both (H, W) bool:

* an **exemplar mask** (``exemplar_mask=``) marks exemplar pixels that must never
  be copied (True = hidden; e.g. alpha 0 of an RGBA photo). ``source`` never
  points at a hidden pixel;
* a **hole mask** (``mask=``) marks the pixels of an image to synthesize from the
  rest of the same image (True = hole). The output has the image's size, the
  known pixels are kept bit for bit and their ``source`` is themselves.

For hole filling the image is its own exemplar, so the pixels that may be copied
are the known ones that the exemplar mask does not hide (:func:`valid_sources`).
The masks themselves are validated once, by the method skeleton
(:func:`synth._method.check_pixel_mask`).
"""
from __future__ import annotations

import cv2
import numpy as np

__all__ = [
    "shrink_valid",
    "smooth_fill",
    "valid_sources",
    "valid_windows",
]


def valid_sources(shape, hole=None, exemplar_mask=None) -> np.ndarray:
    """(H, W) bool: the pixels that may be copied (not in the hole, not hidden)."""
    ok = np.ones(shape, bool)
    if hole is not None:
        ok &= ~hole
    if exemplar_mask is not None:
        ok &= ~exemplar_mask
    return ok


def valid_windows(valid: np.ndarray, bh: int, bw: int | None = None, *, wrap: bool = False) -> np.ndarray:
    """Top-left positions whose ``bh x bw`` window lies wholly in ``valid``.

    Shape ``(H - bh + 1, W - bw + 1)``, or ``(H, W)`` with ``wrap`` (windows
    wrap around the image), from an integral image of the invalid pixels.

    Examples
    --------
    >>> v = np.ones((4, 5), bool); v[1, 2] = False
    >>> valid_windows(v, 2).astype(int).tolist()
    [[1, 0, 0, 1], [1, 0, 0, 1], [1, 1, 1, 1]]
    """
    bw = bh if bw is None else bw
    bad = (~valid).astype(np.int64)
    if wrap:
        bad = np.pad(bad, ((0, bh - 1), (0, bw - 1)), mode="wrap")
    ii = np.zeros((bad.shape[0] + 1, bad.shape[1] + 1), np.int64)
    ii[1:, 1:] = bad.cumsum(0).cumsum(1)
    sums = ii[bh:, bw:] - ii[:-bh, bw:] - ii[bh:, :-bw] + ii[:-bh, :-bw]
    return sums == 0


def shrink_valid(valid: np.ndarray, shape) -> np.ndarray:
    """Validity one pyramid level down: a coarse pixel is valid when all of its
    (in-range) 2x2 children are, so that upsampling a valid coarse coordinate
    ``2 s + (dy, dx)`` always lands on a valid fine pixel."""
    h, w = valid.shape
    ch, cw = shape
    pad = np.ones((2 * ch, 2 * cw), bool)
    pad[:h, :w] = valid
    # Out-of-range children are clamped back onto the in-range child on upsampling.
    if 2 * ch > h:
        pad[h:, :w] = valid[h - 1:h, :]
    if 2 * cw > w:
        pad[:, w:] = pad[:, w - 1:w]
    return pad.reshape(ch, 2, cw, 2).all(axis=(1, 3))


def smooth_fill(image: np.ndarray, known: np.ndarray) -> np.ndarray:
    """``image`` with the unknown pixels replaced by a smooth continuation of the
    known ones (normalised convolution, finest scale that reaches each pixel).

    The values only feed neighbourhood features and pyramid filtering (blur must
    not smear arbitrary hole contents into known pixels); nothing is copied from
    them.
    """
    if known.all():
        return image
    out = image.copy()
    w = known.astype(np.float32)
    todo = ~known
    sigma = 1.0
    biggest = max(image.shape[:2])
    while todo.any():
        if sigma > biggest:
            out[todo] = (image * w[..., None]).sum((0, 1)) / max(float(w.sum()), 1e-12)
            break
        ws = _smooth_blur(w, sigma)
        reach = todo & (ws > 1e-3)
        if reach.any():
            # A channel at a time: a fill's image-sized weighted copy and its blurred stack
            # were 200 MB at once at 2048 px (the same values: each channel on its own).
            wr = ws[reach]
            for c in range(image.shape[2]):
                out[..., c][reach] = _smooth_blur(image[..., c] * w, sigma)[reach] / wr
            todo &= ~reach
        sigma *= 2.0
    return np.clip(out, 0.0, 1.0).astype(np.float32)


#: From this sigma on, :func:`smooth_fill` blurs on a grid reduced to ``PYRAMID_SIGMA / 2`` px of
#: sigma and interpolates back: the full-resolution kernels (6 sigma wide) that reach a wide
#: hole's centre were 12-20 s of a 2048 px blob fill (now 1.5 s; the filled values within a
#: third of an 8-bit level at 99.9 % of the hole).
PYRAMID_SIGMA = 64.0


def _smooth_blur(a: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of a 2-D float32 array (reflected border); at ``PYRAMID_SIGMA`` and over, on an
    area-reduced grid, bilinearly enlarged (what it smooths is far smoother than the grid)."""
    f = 1 if sigma < PYRAMID_SIGMA else int(2 * sigma // PYRAMID_SIGMA)
    h, w = a.shape
    small = a if f == 1 else cv2.resize(a, (max(1, w // f), max(1, h // f)), interpolation=cv2.INTER_AREA)
    s = sigma / f
    k = int(2 * round(3 * s) + 1)
    b = cv2.GaussianBlur(small, (k, k), s, borderType=cv2.BORDER_REFLECT)
    return b if f == 1 else cv2.resize(b, (w, h), interpolation=cv2.INTER_LINEAR)
