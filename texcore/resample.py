"""Area (box-filter) resampling, the one downscaler every package uses."""
from __future__ import annotations

import cv2
import numpy as np

__all__ = ["area_resize"]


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
    parts = [cv2.resize(np.ascontiguousarray(img[..., c:c + 4]), (w, h), interpolation=cv2.INTER_AREA)
             .reshape(h, w, -1) for c in range(0, C, 4)]
    return np.ascontiguousarray(np.concatenate(parts, axis=-1), dtype=np.float32)
