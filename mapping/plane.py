"""The unit square in the plane z = 0, parameterised by (u, v).

Convention
----------
``forward(u, v) = (u, v, 0)``: u runs along +x, v along +y, and the outward
normal is +z = P_u x P_v. The texture square [0, 1]^2 is the unit square
[0, 1] x [0, 1] x {0}; (u, v) outside [0, 1] continue the plane linearly, so that a
texture can repeat across a large plane (the wrap mode of
:func:`mapping.filtering.sample` decides what is shown there). With the texture
orientation of :mod:`mapping.filtering` (v = 0 is the bottom row of the image),
an image appears upright when the plane is viewed from +z with +y up.

All functions are vectorised over any broadcastable shapes and compute in float64.

Signatures (stable, used by render/)
------------------------------------
- ``forward(u, v) -> ndarray (..., 3)``
- ``inverse(points) -> (u, v)``, each ndarray (...)
- ``tangents(u, v) -> (P_u, P_v)``, each ndarray (..., 3)
- ``normal(u, v) -> ndarray (..., 3)``, unit, outward (+z)

References
----------
J. F. Blinn and M. E. Newell, "Texture and reflection in computer generated
images", Communications of the ACM 19(10), 1976.
"""
from __future__ import annotations

import numpy as np

from ._arrays import as_points, as_uv

__all__ = ["forward", "inverse", "tangents", "normal"]


def forward(u, v) -> np.ndarray:
    """Point of the plane at (u, v): ``(u, v, 0)``.

    Parameters
    ----------
    u, v : array_like
        Texture coordinates (broadcast together), float64.

    Returns
    -------
    ndarray of float64, shape (..., 3)

    Examples
    --------
    >>> forward(0.25, 0.5)
    array([0.25, 0.5 , 0.  ])
    """
    u, v = as_uv(u, v)
    return np.stack([u, v, np.zeros_like(u)], axis=-1)


def inverse(points) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of points on (or orthogonally projected onto) the plane z = 0.

    No wrapping is applied: u = x and v = y exactly.

    Examples
    --------
    >>> inverse([[0.25, 0.5, 0.0]])
    (array([0.25]), array([0.5]))
    """
    p = as_points(points)
    return p[..., 0].copy(), p[..., 1].copy()


def tangents(u, v) -> tuple[np.ndarray, np.ndarray]:
    """Partial derivatives ``P_u = (1, 0, 0)`` and ``P_v = (0, 1, 0)``.

    Examples
    --------
    >>> tangents(0.5, 0.5)[0]
    array([1., 0., 0.])
    """
    u, v = as_uv(u, v)
    z = np.zeros(u.shape + (3,))
    pu, pv = z.copy(), z
    pu[..., 0] = 1.0
    pv[..., 1] = 1.0
    return pu, pv


def normal(u, v) -> np.ndarray:
    """Unit outward normal ``(0, 0, 1)`` (= P_u x P_v).

    Examples
    --------
    >>> normal(0.5, 0.5)
    array([0., 0., 1.])
    """
    u, v = as_uv(u, v)
    n = np.zeros(u.shape + (3,))
    n[..., 2] = 1.0
    return n
