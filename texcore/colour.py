"""Luminance: one formula for every package (ITU-R BT.709 weights)."""
from __future__ import annotations

import numpy as np

__all__ = ["REC709", "luminance"]

#: Rec. 709 luma weights of linear R, G, B (sRGB primaries).
REC709 = (0.2126, 0.7152, 0.0722)


def luminance(img: np.ndarray) -> np.ndarray:
    """Luminance (H, W) of an (H, W) or (H, W, C) float image in [0, 1].

    Three channels or more: the Rec. 709 weighted sum of the first three (alpha
    and extra channels ignored); one or two (gray, gray + alpha): the first
    channel. float64 input stays float64, anything else becomes float32.

    Examples
    --------
    >>> import numpy as np
    >>> float(luminance(np.ones((2, 2, 3), np.float32))[0, 0])
    1.0
    >>> round(float(luminance(np.array([[[1.0, 0.0, 0.0, 0.5]]], np.float32))[0, 0]), 4)
    0.2126
    """
    a = np.asarray(img)
    dt = np.float64 if a.dtype == np.float64 else np.float32
    a = a.astype(dt, copy=False)
    if a.ndim == 2:
        return a
    if a.ndim != 3:
        raise ValueError(f"image must be (H, W) or (H, W, C), got shape {a.shape}")
    if a.shape[-1] < 3:
        return np.ascontiguousarray(a[..., 0])
    r, g, b = (dt(w) for w in REC709)
    lum = a[..., 0] * r + a[..., 1] * g + a[..., 2] * b
    return np.ascontiguousarray(np.clip(lum, 0.0, 1.0), dtype=dt)
