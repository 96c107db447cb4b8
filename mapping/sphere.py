"""The unit sphere, longitude 2πu and latitude θ = π(v - 1/2).

Convention
----------
``forward(u, v) = (cos θ cos 2πu, cos θ sin 2πu, sin θ)`` with θ = π(v - ½), so
z = sin(π(v - ½)): v = 0 is the south pole (0, 0, -1), v = ½ the equator, v = 1 the
north pole. u is the longitude as a fraction of a turn (u = 0 on the meridian
through +x, counter-clockwise seen from +z), exactly as on :mod:`mapping.cylinder`.

Why this latitude: the lecture's z = sin 2πv with v in [0, 1] sweeps the latitude
from the equator up to the north pole, down to the south pole and back (z goes
0 → 1 → 0 → -1 → 0), so every point is covered twice and each image row appears
twice, mirrored. θ = π(v - ½) runs from pole to pole once, monotonically, so the
map is one-to-one away from the seam and the poles, and with v = 0 at the bottom
row of the image (:mod:`mapping.filtering`) the texture is upright.

Seam and poles: ``inverse`` returns u in [0, 1) (u = 1 maps to 0, see
:func:`mapping.cylinder.angle_to_u`) and v in [0, 1]. At the poles (x = y = 0)
u := 0 and v is exactly 0 or 1. The latitude is computed as
atan2(z, sqrt(x² + y²)), which is accurate to the last bit near the poles where
asin(z) loses half the digits; points off the sphere are projected radially.
P_u vanishes at the poles (the parameterisation is singular there); ``normal``
is still defined (it is the point itself).

Signatures (stable, used by render/)
------------------------------------
- ``forward(u, v) -> ndarray (..., 3)``
- ``inverse(points) -> (u, v)``
- ``tangents(u, v) -> (P_u, P_v)``:
  ``P_u = 2π(-cos θ sin 2πu, cos θ cos 2πu, 0)``,
  ``P_v = π(-sin θ cos 2πu, -sin θ sin 2πu, cos θ)``
- ``normal(u, v) -> ndarray (..., 3)`` (unit, outward, = normalised P_u x P_v)
- ``lecture_inverse(points) -> (u, v)``: the lecture's formula, kept for comparison
- ``stereographic_inverse(points) -> (u, v, hemisphere)`` and
  ``stereographic_forward(u, v, hemisphere=1) -> points``: what the lecture's
  formula really is, offered as a named polar-cap projection

References
----------
J. F. Blinn and M. E. Newell, "Texture and reflection in computer generated
images", Communications of the ACM 19(10), 1976.
J. P. Snyder, "Map Projections: A Working Manual", USGS Professional Paper 1395,
1987 (stereographic projection, ch. 21).
"""
from __future__ import annotations

import numpy as np

from ._arrays import TWO_PI, as_points, as_uv

from .cylinder import angle_to_u

__all__ = [
    "forward",
    "inverse",
    "tangents",
    "normal",
    "latitude",
    "lecture_inverse",
    "stereographic_inverse",
    "stereographic_forward",
]

def latitude(v) -> np.ndarray:
    """θ = π(v - ½), in [-π/2, π/2] for v in [0, 1].

    Examples
    --------
    >>> float(latitude(1.0)) == np.pi / 2
    True
    """
    return np.pi * (np.asarray(v, dtype=np.float64) - 0.5)


def forward(u, v) -> np.ndarray:
    """Point of the sphere at (u, v).

    Examples
    --------
    >>> np.round(forward(0.0, 0.5), 12)
    array([1., 0., 0.])
    >>> np.round(forward(0.3, 1.0), 12) + 0.0
    array([0., 0., 1.])
    """
    u, v = as_uv(u, v)
    a, t = TWO_PI * u, latitude(v)
    c = np.cos(t)
    return np.stack([c * np.cos(a), c * np.sin(a), np.sin(t)], axis=-1)


def inverse(points) -> tuple[np.ndarray, np.ndarray]:
    """(u, v) of points on the sphere: u = atan2(y, x)/2π in [0, 1), v = atan2(z, ρ)/π + ½.

    ρ = sqrt(x² + y²). Poles give u = 0 and v in {0, 1}.

    Examples
    --------
    >>> u, v = inverse([0.0, 0.0, -1.0]); float(u), float(v)
    (0.0, 0.0)
    >>> u, v = inverse([-1.0, 0.0, 0.0]); float(u), float(v)
    (0.5, 0.5)
    """
    p = as_points(points)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    v = np.arctan2(z, np.hypot(x, y)) / np.pi + 0.5
    return angle_to_u(x, y), np.clip(v, 0.0, 1.0)


def tangents(u, v) -> tuple[np.ndarray, np.ndarray]:
    """Partial derivatives (P_u, P_v) of :func:`forward`, each (..., 3).

    Examples
    --------
    >>> pu, pv = tangents(0.0, 0.5)
    >>> np.round(pu / (2 * np.pi), 12) + 0.0, np.round(pv / np.pi, 12) + 0.0
    (array([0., 1., 0.]), array([0., 0., 1.]))
    """
    u, v = as_uv(u, v)
    a, t = TWO_PI * u, latitude(v)
    ca, sa, ct, st = np.cos(a), np.sin(a), np.cos(t), np.sin(t)
    pu = np.stack([-TWO_PI * ct * sa, TWO_PI * ct * ca, np.zeros_like(a)], axis=-1)
    pv = np.stack([-np.pi * st * ca, -np.pi * st * sa, np.pi * ct], axis=-1)
    return pu, pv


def normal(u, v) -> np.ndarray:
    """Unit outward normal (the point itself, renormalised).

    Examples
    --------
    >>> np.round(normal(0.25, 0.5), 12)
    array([0., 1., 0.])
    """
    p = forward(u, v)
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def lecture_inverse(points) -> tuple[np.ndarray, np.ndarray]:
    """The lecture's formula ``(u, v) = ((1 - sqrt(1 - (x² + y²))) / (x² + y²)) · (x, y)``.

    Notes
    -----
    What it really is: it does **not** invert :func:`forward`. On the unit sphere
    sqrt(1 - x² - y²) = ``|z|``, and (1 - ``|z|``) / (1 - z²) = 1 / (1 + ``|z|``), so

        (u, v) = (x, y) / (1 + ``|z|``),

    which is the **stereographic projection** of the northern hemisphere from the
    south pole (0, 0, -1) onto the equatorial plane (and, because only ``|z|`` is
    seen, of the southern hemisphere from the north pole: the map is 2-to-1, both
    hemispheres land on the same unit disc u² + v² <= 1). It is conformal and has
    no pinching at the pole it is centred on (the pole maps to (0, 0)); its scale
    is ½ at the pole and 1 at the equator (area ratio 4 between rim and centre).
    Its values lie in the disc [-1, 1]², not the texture square [0, 1]²; against
    the true (u, v) of :func:`forward` the distance is up to 1.8 and 0.88 on
    average (measured on a 400 x 400 grid). For a usable version see
    :func:`stereographic_inverse`.

    The literal formula is 0/0 at the poles and loses digits near them
    (1 - sqrt(1 - r²) cancels), and near the equator, where 1 - r² recovers ``|z|``
    only to about eps/``|z|`` (errors up to ~1e-8 measured on a 61 x 61 grid); it
    is evaluated here as written, with the limit (0, 0) returned where x = y = 0.
    :func:`stereographic_inverse` uses the exact form with ``|z|``.

    Examples
    --------
    >>> u, v = lecture_inverse([1.0, 0.0, 0.0]); float(u), float(v)
    (1.0, 0.0)
    """
    p = as_points(points)
    x, y = p[..., 0], p[..., 1]
    r2 = x * x + y * y
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (1.0 - np.sqrt(np.maximum(1.0 - r2, 0.0))) / r2
    f = np.where(r2 == 0.0, 0.5, f)
    return f * x, f * y


def stereographic_inverse(points) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-hemisphere stereographic coordinates in the texture square.

    ``s = (x, y) / (1 + |z|)`` (the lecture's formula in a stable form), mapped
    to ``(u, v) = (s + 1) / 2`` so each hemisphere fills the disc inscribed in
    [0, 1]², with the pole at (½, ½). Useful as a polar-cap projection: unlike the
    latitude-longitude map it does not pinch at the pole.

    Returns
    -------
    u, v : ndarray (...), in [0, 1]
    hemisphere : ndarray of int8 (...), +1 for z >= 0, -1 for z < 0

    Examples
    --------
    >>> u, v, h = stereographic_inverse([0.0, 0.0, 1.0]); float(u), float(v), int(h)
    (0.5, 0.5, 1)
    """
    p = as_points(points)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    f = 1.0 / (1.0 + np.abs(z))
    hem = np.where(z >= 0.0, 1, -1).astype(np.int8)
    return 0.5 * (f * x + 1.0), 0.5 * (f * y + 1.0), hem


def stereographic_forward(u, v, hemisphere=1) -> np.ndarray:
    """Inverse of :func:`stereographic_inverse`: disc coordinates back to the sphere.

    With s = 2(u, v) - 1 and r² = ``|s|²``, the point is
    ``(2 s, ±(1 - r²)) / (1 + r²)``; points outside the disc (r > 1) continue onto
    the other hemisphere.

    Examples
    --------
    >>> np.round(stereographic_forward(1.0, 0.5), 12)
    array([1., 0., 0.])
    """
    u, v = as_uv(u, v)
    sx, sy = 2.0 * u - 1.0, 2.0 * v - 1.0
    r2 = sx * sx + sy * sy
    h = np.broadcast_to(np.asarray(hemisphere, dtype=np.float64), r2.shape)
    d = 1.0 + r2
    return np.stack([2.0 * sx / d, 2.0 * sy / d, np.sign(h) * (1.0 - r2) / d], axis=-1)
