"""Argument checks shared by the metrics."""
from __future__ import annotations

import numpy as np

from texcore import as_image


def _pos_int(value, name: str, *, allow_none: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a positive int{' or None' if allow_none else ''}, got {value!r}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)


def _pair(output, exemplar):
    out, _ = as_image(output, name="output")
    ex, _ = as_image(exemplar, name="exemplar")
    if out.shape[2] != ex.shape[2]:
        raise ValueError(
            f"output has {out.shape[2]} channels but exemplar has {ex.shape[2]}; they must match"
        )
    return out, ex


def _effective_patch(patch: int, *images_and_wraps) -> int:
    """Clamp the patch side to the smallest non-wrapping image side."""
    p = _pos_int(patch, "patch")
    for img, wrap in images_and_wraps:
        if not wrap:
            p = min(p, img.shape[0], img.shape[1])
    return max(p, 1)
