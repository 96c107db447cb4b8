"""The unit cylinder x = cos 2πu, y = sin 2πu, z = v (radius 1, height 1).

Convention
----------
``forward(u, v) = (cos 2πu, sin 2πu, v)`` for u, v in [0, 1]: u is the angle
around the z axis as a fraction of a turn (counter-clockwise seen from +z, u = 0
on the +x axis), v the height. The outward normal is ``(cos 2πu, sin 2πu, 0)``,
which is P_u x P_v normalised.

Seam: ``inverse`` returns u in [0, 1): the half-line y = 0, x > 0 (u = 0 = 1) maps
to u = 0, never 1 (a value that rounds up to 1.0 is returned as 0.0, and -0.0 as
+0.0). On the axis x = y = 0, where the angle is undefined, u := 0. Points off the
surface are projected radially (u from their angle, v = z).

The lecture's closed form ``lecture_inverse`` is *not* the inverse of
``forward``; see its docstring for what it is.

Signatures (stable, used by render/)
------------------------------------
- ``forward(u, v) -> ndarray (..., 3)``
- ``inverse(points) -> (u, v)``
- ``tangents(u, v) -> (P_u, P_v)``: ``P_u = 2π(-sin 2πu, cos 2πu, 0)``, ``P_v = (0, 0, 1)``
- ``normal(u, v) -> ndarray (..., 3)``
- ``lecture_inverse(points) -> (u, v)``: the lecture's formula, kept for comparison

References
----------
J. F. Blinn and M. E. Newell, "Texture and reflection in computer generated
images", Communications of the ACM 19(10), 1976.
"""
from __future__ import annotations

import numpy as np

from ._arrays import TWO_PI, as_points, as_uv

__all__ = ["forward", "inverse", "tangents", "normal", "lecture_inverse", "angle_to_u"]

def angle_to_u(x, y) -> np.ndarray:
    """u = atan2(y, x) / 2π in [0, 1), with u := 0 where x = y = 0.

    Shared by the cylinder and the sphere so that both seams behave alike.

    Examples
    --------
    >>> float(angle_to_u(0.0, 1.0))
    0.25
    >>> float(angle_to_u(1.0, -0.0))
    0.0
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    u = np.arctan2(y, x) / TWO_PI
    u = np.where(u < 0.0, u + 1.0, u)
    # A tiny negative angle gives -1e-18 + 1 == 1.0: the seam belongs to u = 0.
    u = np.where(u >= 1.0, 0.0, u)
    # atan2(0, -0) = π: the axis has no angle, so pin it (and -0.0) to +0.
    u = np.where((x == 0.0) & (y == 0.0), 0.0, u)
    return u + 0.0


def forward(u, v) -> np.ndarray:
    """Point of the cylinder at (u, v): ``(cos 2πu, sin 2πu, v)``.

    Examples
    --------
    >>> np.round(forward(0.25, 0.5), 12)
    array([0. , 1. , 0.5])
    """
    u, v = as_uv(u, v)
    a = TWO_PI * u
    return np.stack([np.cos(a), np.sin(a), v], axis=-1)


def inverse(points) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of points on the cylinder: ``u = atan2(y, x) / 2π`` in [0, 1), ``v = z``.

    Examples
    --------
    >>> u, v = inverse([0.0, -1.0, 0.3]); float(u), float(v)
    (0.75, 0.3)
    """
    p = as_points(points)
    return angle_to_u(p[..., 0], p[..., 1]), p[..., 2].copy()


def tangents(u, v) -> tuple[np.ndarray, np.ndarray]:
    """Partial derivatives of ``forward``: ``P_u = 2π(-sin 2πu, cos 2πu, 0)``, ``P_v = (0, 0, 1)``.

    Examples
    --------
    >>> pu, pv = tangents(0.0, 0.0); np.round(pu / (2 * np.pi), 12) + 0.0, pv
    (array([0., 1., 0.]), array([0., 0., 1.]))
    """
    u, v = as_uv(u, v)
    a = TWO_PI * u
    pu = np.stack([-TWO_PI * np.sin(a), TWO_PI * np.cos(a), np.zeros_like(a)], axis=-1)
    pv = np.zeros_like(pu)
    pv[..., 2] = 1.0
    return pu, pv


def normal(u, v) -> np.ndarray:
    """Unit outward normal ``(cos 2πu, sin 2πu, 0)``.

    Examples
    --------
    >>> np.round(normal(0.5, 0.0), 12)
    array([-1.,  0.,  0.])
    """
    u, v = as_uv(u, v)
    a = TWO_PI * u
    return np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=-1)


def lecture_inverse(points) -> tuple[np.ndarray, np.ndarray]:
    """The lecture's formula ``(u, v) = ((sqrt(x² + y²) - |y|) / x, z)``, literally.

    Notes
    -----
    What it really is: it does **not** invert :func:`forward`. On the unit circle write
    ``x = sin ψ``, ``|y| = cos ψ`` with ψ in [-π/2, π/2] the signed angle of the
    point from the nearer of the two y half-axes (0, ±1). Then

        u = (1 - cos ψ) / sin ψ = tan(ψ / 2) = x / (1 + ``|y|``),

    the half-angle (Weierstrass) substitution, i.e. the inverse of the rational
    parameterisation of the circle x = 2t/(1+t²), ``|y|`` = (1-t²)/(1+t²), or
    equivalently the 1-D stereographic projection of the circle from the point
    (0, -sign y) onto the x axis. Because of ``|y|`` the lower half circle is folded
    onto the upper one, so the map is 2-to-1 with range [-1, 1] (u = ±1 on the x
    axis, u = 0 at (0, ±1)) instead of the angle fraction in [0, 1). Compared with
    the true u = φ / 2π it is off by up to 1.5 (at u = ½, where it gives -1) and by
    0.67 on average around the circle (measured on 10⁵ points; the tests check
    > 0.9), and it is not even monotonic; it is not offered as a projection because a
    2-to-1, non-periodic u is useless for wrapping a texture.

    At x = 0 the formula is 0/0; the limit along the circle (u = 0) is returned there.

    Examples
    --------
    >>> u, v = lecture_inverse([1.0, 0.0, 0.5]); float(u), float(v)
    (1.0, 0.5)
    """
    p = as_points(points)
    x, y = p[..., 0], p[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (np.sqrt(x * x + y * y) - np.abs(y)) / x
    u = np.where(x == 0.0, 0.0, u)
    return u, p[..., 2].copy()
