"""Colour conventions for every package: luminance (ITU-R BT.709 weights), flat-colour images."""
from __future__ import annotations

import numpy as np

__all__ = ["REC709", "luminance", "flat_colours", "FLAT_EQUAL", "FLAT_SOFT"]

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


#: :func:`flat_colours`: at least this share of neighbour pairs equal ...
FLAT_EQUAL = 0.5
#: ... and at most this share of the unequal ones within 2 % of each other (soft gradients).
FLAT_SOFT = 0.2


def flat_colours(img: np.ndarray, ignore: np.ndarray | None = None) -> bool:
    """Whether an image is made of flat colours with hard edges: cartoon and flat-shaded art,
    pixel art, masks and ID maps.

    Along each axis most 4-neighbour pairs are exactly equal (``FLAT_EQUAL``), and of the pairs
    that differ few differ by less than 2 % in every channel (``FLAT_SOFT``): no soft gradient. A
    gradient-domain blend makes colours such an image does not have (smears across its edges), so
    the methods' ``blend="auto"`` leaves it unblended. Photographs (grain: few equal pairs) and
    smooth 8-bit content (sky, height maps: equal pairs, but their steps are one or two levels) are
    not flat; nor is a flat-colour image saved as a JPEG (its ringing is soft). Read on every fourth
    row pair; ``ignore`` (bool, (H, W)): pixels whose pairs are not counted (a hole's paint).

    Examples
    --------
    >>> import numpy as np
    >>> flat_colours(np.kron(np.eye(4, dtype=np.float32), np.ones((8, 8), np.float32)))
    True
    >>> flat_colours(np.linspace(0, 1, 64 * 64, dtype=np.float32).reshape(64, 64))
    False
    """
    a = np.asarray(img)
    if a.ndim == 2:
        a = a[..., None]
    n = (a.shape[0] - 1) // 4 * 4
    # Horizontal pairs of every fourth row, and vertical pairs starting on every fourth row.
    cuts = ((np.s_[::4, 1:], np.s_[::4, :-1]), (np.s_[1:n + 1:4], np.s_[0:n:4]))
    steps = [np.abs(a[p].astype(np.float32) - a[q]).max(axis=-1).ravel() for p, q in cuts]
    if ignore is not None:
        steps = [s[~(ignore[p] | ignore[q]).ravel()] for s, (p, q) in zip(steps, cuts)]
    if not all(s.size for s in steps):
        return False
    # Equal along each axis: a smooth ramp across stripes is equal along them only.
    equal = min(float((d == 0).mean()) for d in steps)
    s = np.concatenate(steps)
    unequal = s > 0
    return bool(equal >= FLAT_EQUAL and (unequal & (s < 0.02)).sum() <= FLAT_SOFT * max(1, int(unequal.sum())))
