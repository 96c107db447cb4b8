"""Procedural textures: checkerboard, gradient (Perlin) noise, fBm, solid textures.

Signatures (stable, used by render/ and mapping.tiling)
-------------------------------------------------------
- ``checkerboard(u, v, n=8) -> ndarray`` float64 in {0, 1}
- ``checkerboard_image(size, n=8) -> float32 (H, W)`` (texel centres, v = 0 at the bottom)
- ``perlin2(x, y, seed=0, period=None) -> ndarray`` float64, about [-1, 1]
- ``perlin3(x, y, z, seed=0, period=None) -> ndarray``
- ``fbm(x, y, z=None, *, octaves=5, lacunarity=2, gain=0.5, seed=0, period=None,
  turbulence=False) -> ndarray`` (2-D when z is None, else 3-D)
- ``turbulence(x, y, z=None, **kw)`` = fbm of |noise|
- ``periodic_noise(size, *, period=4, octaves=4, seed=0, channels=1) -> float32 image``
  tileable by construction (integer lattice periods)
- ``marble(points, *, scale=2.0, veins=4.0, seed=0) -> (..., 3)``,
  ``wood(points, *, rings=6.0, seed=0) -> (..., 3)``,
  ``stucco(points, *, scale=12.0, seed=0) -> (..., 3)``, ``stucco_height(points, ...) -> (...)``:
  solid textures of 3-D points (``(..., 3)``), RGB float64 in [0, 1]; evaluated at
  the surface point itself they have no seam and no pole pinching on any object.

References
----------
K. Perlin, "An image synthesizer", SIGGRAPH 1985 (noise, turbulence, marble, solid textures).
K. Perlin, "Improving noise", SIGGRAPH 2002 (quintic fade, gradient set).
D. S. Ebert, F. K. Musgrave, D. Peachey, K. Perlin, S. Worley, "Texturing and
Modeling: A Procedural Approach", 3rd ed., 2003 (fBm, wood, stucco).
"""
from __future__ import annotations

from functools import lru_cache
from numbers import Integral

import numpy as np

from ._arrays import as_points

__all__ = [
    "checkerboard",
    "checkerboard_image",
    "perlin2",
    "perlin3",
    "fbm",
    "turbulence",
    "periodic_noise",
    "marble",
    "wood",
    "stucco",
    "stucco_height",
]

# Unit gradients at 8 directions: with unit gradients the 2-D noise is bounded by
# sqrt(2)/2, so the output is scaled by sqrt(2) to about [-1, 1].
_G2 = np.stack([np.cos(np.arange(8) * np.pi / 4), np.sin(np.arange(8) * np.pi / 4)], axis=1)
# Perlin's (2002) 12 cube-edge gradients, padded to 16 with 4 repeats for a cheap h & 15.
_G3 = np.array(
    [[1, 1, 0], [-1, 1, 0], [1, -1, 0], [-1, -1, 0], [1, 0, 1], [-1, 0, 1], [1, 0, -1],
     [-1, 0, -1], [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1], [1, 1, 0], [-1, 1, 0],
     [0, -1, 1], [0, -1, -1]], dtype=np.float64)


def checkerboard(u, v, n: int = 8) -> np.ndarray:
    """The lecture's checkerboard g(u, v): 1 where floor(n u) + floor(n v) is even, else 0.

    n x n squares over the unit texture square; the square at the origin
    (u, v in [0, 1/n)) is 1. Periodic with period 1 in u and v.

    Examples
    --------
    >>> checkerboard([0.01, 0.13, 0.13], [0.01, 0.01, 0.13]).tolist()
    [1.0, 0.0, 1.0]
    """
    if not isinstance(n, Integral) or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    s = np.floor(n * u) + np.floor(n * v)
    return (np.mod(s, 2) == 0).astype(np.float64)


def checkerboard_image(size, n: int = 8) -> np.ndarray:
    """The checkerboard rasterised at texel centres, float32 (H, W), v = 0 at the bottom row.

    Examples
    --------
    >>> checkerboard_image(4, n=2).tolist()
    [[0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0], [1.0, 1.0, 0.0, 0.0], [1.0, 1.0, 0.0, 0.0]]
    """
    from texcore.arrays import parse_size

    h, w = parse_size(size)
    v = (h - np.arange(h) - 0.5) / h
    u = (np.arange(w) + 0.5) / w
    return checkerboard(u[None, :], v[:, None], n).astype(np.float32)


@lru_cache(maxsize=32)
def _perm_cached(seed: int) -> np.ndarray:
    p = np.random.default_rng(seed).permutation(256)
    out = np.concatenate([p, p]).astype(np.int64)
    out.setflags(write=False)
    return out


def _perm(seed) -> np.ndarray:
    if isinstance(seed, np.random.Generator):
        p = seed.permutation(256)
        return np.concatenate([p, p]).astype(np.int64)
    if not isinstance(seed, Integral) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative int or a numpy Generator, got {seed!r}")
    return _perm_cached(int(seed))


def _periods(period, dims: int):
    if period is None:
        return None
    if isinstance(period, Integral):
        period = (period,) * dims
    period = tuple(period)
    if len(period) != dims or not all(isinstance(p, Integral) and p >= 1 for p in period):
        raise ValueError(f"period must be an int >= 1 or {dims} ints >= 1, got {period!r}")
    return tuple(int(p) for p in period)


def _fade(t):
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def _lattice(c, period_k):
    i = np.floor(c)
    f = c - i
    i = i.astype(np.int64)
    if period_k is None:
        return i & 255, (i + 1) & 255, f
    return (i % period_k) & 255, ((i + 1) % period_k) & 255, f


def perlin2(x, y, seed=0, period=None) -> np.ndarray:
    """2-D gradient noise (Perlin), zero at integer lattice points, C² (quintic fade).

    Parameters
    ----------
    x, y : array_like
        Coordinates in lattice units (broadcast together).
    seed : int or Generator
        Selects the permutation table; same seed, same noise.
    period : int or (px, py), optional
        Make the noise periodic with these integer periods (tileable). Without it
        the noise repeats every 256 lattice cells.

    Returns
    -------
    ndarray of float64, about [-1, 1]

    Examples
    --------
    >>> float(perlin2(3.0, 5.0))
    0.0
    >>> bool(np.isclose(perlin2(0.3, 0.6, period=4), perlin2(4.3, 8.6, period=4)))
    True

    References
    ----------
    K. Perlin, "Improving noise", SIGGRAPH 2002.
    """
    perm = _perm(seed)
    per = _periods(period, 2)
    x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    x0, x1, fx = _lattice(x, per and per[0])
    y0, y1, fy = _lattice(y, per and per[1])

    def grad(xi, yi, dx, dy):
        g = _G2[perm[perm[xi] + yi] & 7]
        return g[..., 0] * dx + g[..., 1] * dy

    n00 = grad(x0, y0, fx, fy)
    n10 = grad(x1, y0, fx - 1, fy)
    n01 = grad(x0, y1, fx, fy - 1)
    n11 = grad(x1, y1, fx - 1, fy - 1)
    sx, sy = _fade(fx), _fade(fy)
    a = n00 + sx * (n10 - n00)
    b = n01 + sx * (n11 - n01)
    return np.sqrt(2.0) * (a + sy * (b - a))


def perlin3(x, y, z, seed=0, period=None) -> np.ndarray:
    """3-D gradient noise (Perlin 2002), zero at integer lattice points.

    Parameters as :func:`perlin2`, with ``period`` an int or (px, py, pz).

    Examples
    --------
    >>> float(perlin3(1.0, 2.0, 3.0))
    0.0

    References
    ----------
    K. Perlin, "Improving noise", SIGGRAPH 2002.
    """
    perm = _perm(seed)
    per = _periods(period, 3)
    x, y, z = np.broadcast_arrays(*(np.asarray(c, np.float64) for c in (x, y, z)))
    x0, x1, fx = _lattice(x, per and per[0])
    y0, y1, fy = _lattice(y, per and per[1])
    z0, z1, fz = _lattice(z, per and per[2])

    def grad(xi, yi, zi, dx, dy, dz):
        g = _G3[perm[perm[perm[xi] + yi] + zi] & 15]
        return g[..., 0] * dx + g[..., 1] * dy + g[..., 2] * dz

    sx, sy, sz = _fade(fx), _fade(fy), _fade(fz)

    def lerp(t, a, b):
        return a + t * (b - a)

    c00 = lerp(sx, grad(x0, y0, z0, fx, fy, fz), grad(x1, y0, z0, fx - 1, fy, fz))
    c10 = lerp(sx, grad(x0, y1, z0, fx, fy - 1, fz), grad(x1, y1, z0, fx - 1, fy - 1, fz))
    c01 = lerp(sx, grad(x0, y0, z1, fx, fy, fz - 1), grad(x1, y0, z1, fx - 1, fy, fz - 1))
    c11 = lerp(sx, grad(x0, y1, z1, fx, fy - 1, fz - 1), grad(x1, y1, z1, fx - 1, fy - 1, fz - 1))
    return lerp(sz, lerp(sy, c00, c10), lerp(sy, c01, c11))


def fbm(x, y, z=None, *, octaves: int = 5, lacunarity: float = 2.0, gain: float = 0.5,
        seed=0, period=None, turbulence: bool = False) -> np.ndarray:
    """Fractional Brownian motion: sum over octaves k of gain^k · noise(lacunarity^k · p).

    Normalised by the sum of the weights, so the result stays about in [-1, 1]
    ([0, 1] with ``turbulence=True``, which sums ``|noise|``, Perlin's turbulence).
    2-D noise when ``z`` is None, else 3-D. With ``period``, octave k gets the
    period ``period · lacunarity^k``, so ``lacunarity`` must be an integer.

    Examples
    --------
    >>> a = fbm(np.linspace(0, 3, 5), 0.5, octaves=3)
    >>> a.shape, bool(np.all(np.abs(a) <= 1))
    ((5,), True)

    References
    ----------
    K. Perlin, "An image synthesizer", SIGGRAPH 1985.
    F. K. Musgrave, in Ebert et al., "Texturing and Modeling", 2003, ch. 16.
    """
    if not isinstance(octaves, Integral) or not 1 <= octaves <= 24:
        raise ValueError(f"octaves must be an int in [1, 24], got {octaves!r}")
    dims = 2 if z is None else 3
    per = _periods(period, dims)
    if per is not None and float(lacunarity) != int(lacunarity):
        raise ValueError(f"a periodic fbm needs an integer lacunarity, got {lacunarity!r}")
    coords = [np.asarray(c, np.float64) for c in ((x, y) if z is None else (x, y, z))]
    noise = perlin2 if z is None else perlin3
    total, norm, amp, freq = 0.0, 0.0, 1.0, 1.0
    for k in range(octaves):
        pk = None if per is None else tuple(p * int(lacunarity) ** k for p in per)
        # Offset each octave so that the lattice zeros of one octave do not line up
        # with the next (a shift keeps the noise periodic).
        n = noise(*(c * freq + 17.31 * k for c in coords), seed=seed, period=pk)
        total = total + amp * (np.abs(n) if turbulence else n)
        norm += amp
        amp *= gain
        freq *= lacunarity
    return total / norm


def turbulence(x, y, z=None, **kw) -> np.ndarray:
    """Perlin's turbulence: :func:`fbm` of ``|noise|`` (in [0, 1]).

    Examples
    --------
    >>> bool(turbulence(0.5, 0.5, 0.5) >= 0)
    True
    """
    return fbm(x, y, z, turbulence=True, **kw)


def periodic_noise(size, *, period=4, octaves: int = 4, gain: float = 0.5, seed=0,
                   channels: int = 1, turbulence: bool = False) -> np.ndarray:
    """A tileable fBm noise image, float32 in [0, 1] (min-max normalised).

    Pixel (i, j) samples the noise at (j · px / W, i · py / H) with lattice periods
    (px, py) = ``period``, so column W would repeat column 0 exactly and the image
    tiles seamlessly in both directions. ``channels`` > 1 stacks independent
    seeds (seed, seed + 1, ...) into (H, W, C).

    Examples
    --------
    >>> img = periodic_noise((32, 48), period=(3, 2))
    >>> img.shape, img.dtype.name, float(img.min()), float(img.max())
    ((32, 48), 'float32', 0.0, 1.0)
    """
    from texcore.arrays import parse_size

    h, w = parse_size(size)
    per = _periods(period, 2)
    if not isinstance(channels, Integral) or not 1 <= channels <= 16:
        raise ValueError(f"channels must be an int in [1, 16], got {channels!r}")
    if not isinstance(seed, Integral):
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    x = np.arange(w)[None, :] * (per[0] / w)
    y = np.arange(h)[:, None] * (per[1] / h)
    out = []
    for c in range(channels):
        n = fbm(x, y, octaves=octaves, gain=gain, seed=seed + c, period=per, turbulence=turbulence)
        lo, hi = n.min(), n.max()
        out.append((n - lo) / (hi - lo) if hi > lo else np.zeros_like(n))
    img = np.stack(out, axis=-1).astype(np.float32)
    return img[..., 0] if channels == 1 else img


def _ramp(t, stops, colours) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    colours = np.asarray(colours, dtype=np.float64)
    return np.stack([np.interp(t, stops, colours[:, c]) for c in range(3)], axis=-1)


def marble(points, *, scale: float = 2.0, veins: float = 4.0, distortion: float = 5.0,
           seed=0) -> np.ndarray:
    """Perlin's marble: sin(veins · x + distortion · turbulence(scale · p)) through a colour ramp.

    Parameters
    ----------
    points : array_like (..., 3)
        Object-space points (e.g. on the unit sphere).

    Returns
    -------
    ndarray of float64 (..., 3), RGB in [0, 1]

    Examples
    --------
    >>> marble(np.zeros((2, 3))).shape
    (2, 3)

    References
    ----------
    K. Perlin, "An image synthesizer", SIGGRAPH 1985.
    """
    p = as_points(points)
    t = turbulence(*(scale * p[..., k] for k in range(3)), octaves=5, seed=seed)
    s = 0.5 + 0.5 * np.sin(veins * p[..., 0] + distortion * t)
    return _ramp(s ** 0.7, [0.0, 0.25, 0.6, 1.0],
                 [[0.25, 0.22, 0.28], [0.55, 0.52, 0.55], [0.88, 0.86, 0.84], [0.97, 0.96, 0.94]])


def wood(points, *, rings: float = 6.0, distortion: float = 0.25, scale: float = 1.5,
         seed=0) -> np.ndarray:
    """Wood: concentric rings around the z axis, their radii perturbed by fBm.

    ring = frac(rings · sqrt(x² + y²) + distortion · fbm(scale · p)), shaped so
    that each ring has a light early-wood and a dark late-wood band.

    Returns
    -------
    ndarray of float64 (..., 3), RGB in [0, 1]

    Examples
    --------
    >>> wood([[0.5, 0.0, 0.0]]).shape
    (1, 3)

    References
    ----------
    D. Peachey, in Ebert et al., "Texturing and Modeling", 2003, ch. 2 (wood).
    """
    p = as_points(points)
    r = np.hypot(p[..., 0], p[..., 1])
    n = fbm(*(scale * p[..., k] for k in range(3)), octaves=4, seed=seed)
    ring = rings * r + distortion * rings * n
    t = ring - np.floor(ring)
    band = np.clip(t / 0.8, 0.0, 1.0) ** 3 * (t < 0.8) + (t >= 0.8) * (1.0 - (t - 0.8) / 0.2)
    return _ramp(band, [0.0, 1.0], [[0.78, 0.56, 0.33], [0.42, 0.24, 0.10]])


def stucco_height(points, *, scale: float = 12.0, seed=0) -> np.ndarray:
    """Stucco relief in [0, 1]: smoothstepped fBm blobs (a bump-mapping height field).

    Examples
    --------
    >>> h = stucco_height(np.random.default_rng(0).normal(size=(50, 3)))
    >>> bool(h.min() >= 0 and h.max() <= 1)
    True

    References
    ----------
    S. Worley, in Ebert et al., "Texturing and Modeling", 2003, ch. 6 (stucco).
    """
    p = as_points(points)
    n = fbm(*(scale * p[..., k] for k in range(3)), octaves=4, gain=0.55, seed=seed)
    t = np.clip((n + 0.15) / 0.5, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def stucco(points, *, scale: float = 12.0, seed=0) -> np.ndarray:
    """Stucco colour: an off-white plaster shaded darker in the hollows of :func:`stucco_height`.

    Returns
    -------
    ndarray of float64 (..., 3), RGB in [0, 1]

    Examples
    --------
    >>> stucco([[0.0, 0.0, 1.0]]).shape
    (1, 3)
    """
    h = stucco_height(points, scale=scale, seed=seed)
    fine = fbm(*(4.0 * scale * as_points(points)[..., k] for k in range(3)), octaves=2, seed=seed + 1)
    t = np.clip(0.75 * h + 0.25 * (0.5 + 0.5 * fine), 0.0, 1.0)
    return _ramp(t, [0.0, 1.0], [[0.62, 0.58, 0.52], [0.93, 0.91, 0.86]])
