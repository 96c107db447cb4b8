"""Resampling every package uses: area (box-filter) downscaling, and resizing either way."""
from __future__ import annotations

import cv2
import numpy as np

__all__ = ["area_resize", "resize"]


def area_resize(img: np.ndarray, h: int, w: int) -> np.ndarray:
    """Box-filter an (H, W, C) image to (h, w, C) float32 without aliasing.

    Where ``H`` and ``W`` are whole multiples of ``h`` and ``w`` every output
    pixel is the exact mean of its block; otherwise OpenCV's area interpolation
    weighs the partly covered pixels (it takes at most 4 channels a call, so
    wider stacks such as material maps go 4 at a time).

    Examples
    --------
    >>> import numpy as np
    >>> img = np.arange(16, dtype=np.float32).reshape(4, 4, 1)
    >>> area_resize(img, 2, 2)[..., 0]
    array([[ 2.5,  4.5],
           [10.5, 12.5]], dtype=float32)
    """
    H, W, C = img.shape
    if H % h == 0 and W % w == 0:
        return np.ascontiguousarray(
            img.reshape(h, H // h, w, W // w, C).mean(axis=(1, 3), dtype=np.float32))
    return _by_fours(img, h, w, cv2.INTER_AREA)


def _by_fours(img: np.ndarray, h: int, w: int, interpolation: int) -> np.ndarray:
    # OpenCV resizes at most 4 channels a call.
    parts = [cv2.resize(np.ascontiguousarray(img[..., c:c + 4]), (w, h), interpolation=interpolation)
             .reshape(h, w, -1) for c in range(0, img.shape[2], 4)]
    return np.ascontiguousarray(np.concatenate(parts, axis=-1), dtype=np.float32)


def resize(img: np.ndarray, h: int, w: int) -> np.ndarray:
    """An (H, W) or (H, W, C) image in [0, 1] resized to (h, w), float32: :func:`area_resize` where
    it shrinks on both axes (no aliasing), bicubic, clipped to [0, 1], where it grows on either.

    Examples
    --------
    >>> import numpy as np
    >>> resize(np.eye(4, dtype=np.float32), 2, 2)
    array([[0.5, 0. ],
           [0. , 0.5]], dtype=float32)
    >>> resize(np.zeros((3, 5, 6), np.float32), 7, 9).shape
    (7, 9, 6)
    """
    a = np.asarray(img if img.ndim == 3 else img[..., None], np.float32)
    if h <= a.shape[0] and w <= a.shape[1]:
        out = area_resize(a, h, w)
    else:
        out = np.clip(_by_fours(a, h, w, cv2.INTER_CUBIC), 0.0, 1.0)
    return out if img.ndim == 3 else np.ascontiguousarray(out[..., 0])
