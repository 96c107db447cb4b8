"""Argument coercion shared by the surface and solid-texture modules."""
from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def as_uv(u, v):
    """``u, v`` as broadcast float64 arrays."""
    return np.broadcast_arrays(np.asarray(u, dtype=np.float64), np.asarray(v, dtype=np.float64))


def as_points(points) -> np.ndarray:
    """``points`` as a float64 array of shape (..., 3), or a ValueError."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim < 1 or p.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {p.shape}")
    return p
