"""Texture lookup: wrap modes, nearest, bilinear, mipmaps (trilinear), ripmaps, supersampling.

Orientation convention (render/ follows it)
-------------------------------------------
``texture[row, col]`` is an image as stored (row 0 at the top). **u runs across the
columns, left to right, and v across the rows, bottom to top: v = 0 is the bottom
edge of the bottom row, v = 1 the top edge of the top row** (OpenGL's convention),
so that an image is upright on the cylinder (z = v) and the sphere (v = 1 is the
north pole). Texel (row i, col j) covers u in [j/W, (j+1)/W) and
v in [(H-1-i)/H, (H-i)/H); its centre is ``u = (j + ½)/W``, ``v = (H - i - ½)/H``.
Texture coordinates outside [0, 1] are resolved by the wrap mode:

- ``"repeat"``: periodic (u = 1 is u = 0);
- ``"clamp"``: clamp to the edge texels;
- ``"mirror"``: mirrored repeat (GL_MIRRORED_REPEAT): the texture, then its mirror image, ...

Derivatives
-----------
``dudx, dvdx, dudy, dvdy`` are the screen-space derivatives of u and v **in
texture-coordinate units (the same units as u and v, i.e. 1 = the whole texture)
per screen pixel**, x to the right and y down the screen (the sign convention
of y does not matter). They define the pixel footprint, the parallelogram spanned
by (dudx, dvdx) and (dudy, dvdy) around (u, v). Mipmaps choose the level
λ = log2 ρ with ρ = max(|(dudx·W, dvdx·H)|, |(dudy·W, dvdy·H)|) (the OpenGL
formula; ρ is the footprint's longer side in base-level texels) and blend the
two nearest levels linearly (trilinear filtering). Ripmaps choose separate levels
λ_u = log2(W·|(dudx, dudy)|) and λ_v = log2(H·|(dvdx, dvdy)|) (the footprint's
extent along u and along v, in texels) and blend the four nearest levels
bilinearly in (λ_u, λ_v), each sampled bilinearly.

Signatures (stable, used by render/)
------------------------------------
- ``sample(texture, u, v, *, filter="bilinear", wrap="repeat", dudx=None, dvdx=None,
  dudy=None, dvdy=None) -> ndarray`` of float32, shape ``u.shape`` for a 2-D
  texture, ``u.shape + (C,)`` for (H, W, C). Non-finite (u, v) give NaN; a
  non-finite footprint falls back to the base level (NaN) or the coarsest (inf). ``texture`` may also be a
  :class:`MipMap` or :class:`RipMap` (prebuilt once per texture), or any array
  (a pyramid built by ``sample`` is cached by content, see :func:`pyramid`).
- ``MipMap(texture)``, ``.sample(u, v, *, dudx, dvdx, dudy, dvdy, wrap="repeat")``,
  ``.lod(dudx, dvdx, dudy, dvdy)``, ``.levels``
- ``RipMap(texture)``, ``.sample(...)`` as MipMap, ``.lod(...) -> (λu, λv)``, ``.levels[a][b]``
- ``pyramid(texture, kind="mipmap"|"ripmap") -> MipMap | RipMap`` (cached)
- ``supersample_reference(texture, u, v, *, dudx, dvdx, dudy, dvdy, n=8, density=2.0,
  max_n=64, wrap="repeat", resolution=None) -> ndarray`` (texture may be a callable g(u, v))
- ``supersample_screen(texture, uv_fn, shape, *, n=8, wrap="repeat") -> (image, coverage)``
- ``filter_errors(texture, u, v, *, dudx, dvdx, dudy, dvdy, wrap="repeat", filters=FILTERS,
  n=8) -> dict``: RMSE of each filter against the reference, times and speed-ups

References
----------
L. Williams, "Pyramidal parametrics", SIGGRAPH 1983 (mipmaps, trilinear filtering).
P. S. Heckbert, "Survey of texture mapping", IEEE CG&A 6(11), 1986 (ripmaps,
footprints, supersampling).
M. Segal and K. Akeley, "The OpenGL Graphics System: A Specification", version 4.6,
section 8.14 (level of detail, wrap modes).
"""
from __future__ import annotations

import hashlib
from collections import OrderedDict
from typing import Callable

import numpy as np

from texcore.arrays import as_image
from texcore.resample import area_resize

__all__ = [
    "FILTERS",
    "WRAPS",
    "sample",
    "wrap_index",
    "MipMap",
    "RipMap",
    "pyramid",
    "supersample_reference",
    "supersample_screen",
    "filter_errors",
]

FILTERS = ("nearest", "bilinear", "mipmap", "ripmap")
WRAPS = ("repeat", "clamp", "mirror")


# --------------------------------------------------------------------------- helpers

def _as_texture(texture, name: str = "texture") -> tuple[np.ndarray, bool]:
    """(H, W, C) float32 contiguous and whether the input was 2-D. No range check:
    height fields and normal maps may lie outside [0, 1]."""
    return as_image(texture, name=name, check_range=False)


def _check_wrap(wrap: str) -> str:
    if wrap not in WRAPS:
        raise ValueError(f"wrap must be one of {', '.join(WRAPS)}, got {wrap!r}")
    return wrap


def wrap_index(i, n: int, wrap: str = "repeat") -> np.ndarray:
    """Map integer texel indices to [0, n) by the wrap mode.

    Examples
    --------
    >>> wrap_index(np.array([-2, -1, 0, 3, 4, 5]), 4, "repeat")
    array([2, 3, 0, 3, 0, 1])
    >>> wrap_index(np.array([-2, -1, 0, 3, 4, 5]), 4, "mirror")
    array([1, 0, 0, 3, 3, 2])
    >>> wrap_index(np.array([-2, 5]), 4, "clamp")
    array([0, 3])
    """
    _check_wrap(wrap)
    i = np.asarray(i)
    if wrap == "repeat":
        return np.mod(i, n)
    if wrap == "clamp":
        return np.clip(i, 0, n - 1)
    m = np.mod(i, 2 * n)
    return np.where(m >= n, 2 * n - 1 - m, m)


def _flat_uv(u, v, *extra):
    arrs = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (u, v, *extra)))
    shape = arrs[0].shape
    return shape, [a.reshape(-1) for a in arrs]


def _valid(u: np.ndarray, v: np.ndarray):
    """Replace non-finite (u, v) (e.g. rays that missed) by 0; return the mask of them."""
    bad = ~(np.isfinite(u) & np.isfinite(v))
    if bad.any():
        u = np.where(bad, 0.0, u)
        v = np.where(bad, 0.0, v)
        return u, v, bad
    return u, v, None


def _finish(out: np.ndarray, shape, was_2d: bool, bad=None) -> np.ndarray:
    if bad is not None:
        out[bad] = np.nan
    out = out.reshape(shape + out.shape[1:])
    return out[..., 0] if was_2d else out


def _gather(tex: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """tex[rows, cols] through one flat take (faster than 2-D fancy indexing)."""
    h, w, c = tex.shape
    return np.take(tex.reshape(h * w, c), rows * w + cols, axis=0)


def _nearest(tex: np.ndarray, u: np.ndarray, v: np.ndarray, wrap: str) -> np.ndarray:
    h, w, _ = tex.shape
    j = wrap_index(np.floor(u * w).astype(np.int64), w, wrap)
    k = wrap_index(np.floor(v * h).astype(np.int64), h, wrap)  # counted from the bottom
    return _gather(tex, h - 1 - k, j)


def _bilinear_packed(flat: np.ndarray, off, h, w, u: np.ndarray, v: np.ndarray, wrap: str) -> np.ndarray:
    """Bilinear lookup in textures packed row-major into one (N, C) array.

    ``off``, ``h``, ``w`` (scalars or per-sample int arrays) give each sample's
    texture: its first texel in ``flat`` and its size, so every level of a
    pyramid is read in one vectorised pass instead of one pass per level.
    """
    s = u * w - 0.5
    t = v * h - 0.5  # bottom-up row coordinate, texel centres at integers
    j0 = np.floor(s)
    k0 = np.floor(t)
    fs = (s - j0).astype(np.float32)
    ft = (t - k0).astype(np.float32)
    j0 = j0.astype(np.int64)
    k0 = k0.astype(np.int64)
    ja, jb = wrap_index(j0, w, wrap), wrap_index(j0 + 1, w, wrap)
    ra = (h - 1 - wrap_index(k0, h, wrap)) * w + off
    rb = (h - 1 - wrap_index(k0 + 1, h, wrap)) * w + off
    w11 = fs * ft
    w01 = fs - w11           # fs (1 - ft)
    w10 = ft - w11           # (1 - fs) ft
    w00 = 1 - fs - w10       # (1 - fs)(1 - ft)
    # One flat take per corner and in-place accumulation: the temporaries, not
    # the arithmetic, dominate at a million lookups.
    out = np.take(flat, ra + ja, axis=0)
    out *= w00[:, None]
    for idx, wt in ((ra + jb, w01), (rb + ja, w10), (rb + jb, w11)):
        g = np.take(flat, idx, axis=0)
        g *= wt[:, None]
        out += g
    return out


def _bilinear(tex: np.ndarray, u: np.ndarray, v: np.ndarray, wrap: str) -> np.ndarray:
    h, w, c = tex.shape
    return _bilinear_packed(tex.reshape(h * w, c), 0, h, w, u, v, wrap)


def _pack(levels: list[np.ndarray]):
    """Concatenate textures into one (N, C) array with per-level offsets and sizes, and the
    levels again as views of it (one copy of the pyramid in memory, not two)."""
    sizes = [lv.shape[0] * lv.shape[1] for lv in levels]
    off = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    hs = np.array([lv.shape[0] for lv in levels], np.int64)
    ws = np.array([lv.shape[1] for lv in levels], np.int64)
    flat = np.concatenate([lv.reshape(-1, lv.shape[2]) for lv in levels], axis=0)
    views = [flat[o:o + n].reshape(lv.shape) for o, n, lv in zip(off, sizes, levels)]
    return (flat, off, hs, ws), views


def _derivs(dudx, dvdx, dudy, dvdy, what: str):
    if any(d is None for d in (dudx, dvdx, dudy, dvdy)):
        raise ValueError(
            f"filter={what!r} needs the screen-space derivatives dudx, dvdx, dudy, dvdy "
            "(texture units per pixel)"
        )
    return dudx, dvdx, dudy, dvdy


def _groups(key: np.ndarray):
    """Yield (value, indices) for each distinct value of an int array, without
    one full mask per value."""
    if key.size == 0:
        return
    order = np.argsort(key, kind="stable")
    ks = key[order]
    cuts = np.flatnonzero(np.diff(ks)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [ks.size]])
    for a, b in zip(starts, ends):
        yield int(ks[a]), order[a:b]


# --------------------------------------------------------------------------- pyramids

class MipMap:
    """A mipmap pyramid (Williams 1983), built once per texture.

    ``levels[0]`` is the texture, each next level halves both sides (box filter,
    sides rounded down, at least 1) down to 1x1.

    Parameters
    ----------
    texture : ndarray (H, W) or (H, W, C)

    Examples
    --------
    >>> m = MipMap(np.zeros((8, 4), np.float32))
    >>> [lv.shape[:2] for lv in m.levels]
    [(8, 4), (4, 2), (2, 1), (1, 1)]
    >>> m.sample(0.5, 0.5, dudx=0.5, dvdx=0.0, dudy=0.0, dvdy=0.5).shape
    ()

    References
    ----------
    L. Williams, "Pyramidal parametrics", SIGGRAPH 1983.
    """

    kind = "mipmap"

    def __init__(self, texture):
        tex, self.was_2d = _as_texture(texture)
        if not np.isfinite(tex).all():
            raise ValueError("texture contains NaN or infinity")
        levels = [tex]
        while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
            h, w = levels[-1].shape[:2]
            levels.append(area_resize(levels[-1], max(1, h // 2), max(1, w // 2)))
        self.shape = tex.shape[:2]
        self._packed, self.levels = _pack(levels)

    @property
    def n_levels(self) -> int:
        return len(self.levels)

    def lod(self, dudx, dvdx, dudy, dvdy) -> np.ndarray:
        """Level of detail λ = log2 ρ, clamped to [0, n_levels - 1] (float64)."""
        h, w = self.shape
        dudx, dvdx, dudy, dvdy = (np.asarray(d, dtype=np.float64) for d in (dudx, dvdx, dudy, dvdy))
        rho = np.maximum(np.hypot(dudx * w, dvdx * h), np.hypot(dudy * w, dvdy * h))
        # A NaN footprint (no neighbour hit) falls back to the base level, an
        # infinite one to the coarsest.
        rho = np.nan_to_num(rho, nan=0.0, posinf=1e300)
        lam = np.log2(np.maximum(rho, 1e-300))
        return np.clip(lam, 0.0, self.n_levels - 1)

    def sample(self, u, v, *, dudx, dvdx, dudy, dvdy, wrap: str = "repeat") -> np.ndarray:
        """Trilinear lookup; see :func:`sample`."""
        _check_wrap(wrap)
        shape, (u, v, a, b, c, d) = _flat_uv(u, v, dudx, dvdx, dudy, dvdy)
        u, v, bad = _valid(u, v)
        lam = self.lod(a, b, c, d)
        flat, off, hs, ws = self._packed
        l0 = np.floor(lam).astype(np.int64)
        l1 = np.minimum(l0 + 1, self.n_levels - 1)
        frac = (lam - l0).astype(np.float32)[:, None]
        out = _bilinear_packed(flat, off[l0], hs[l0], ws[l0], u, v, wrap)
        if np.any(frac > 0):
            hi = _bilinear_packed(flat, off[l1], hs[l1], ws[l1], u, v, wrap)
            hi -= out
            hi *= frac
            out += hi
        return _finish(out, shape, self.was_2d, bad)


class RipMap:
    """A ripmap: every combination of halvings in u and in v (anisotropic mipmap).

    ``levels[a][b]`` has width ``W >> a`` and height ``H >> b`` (at least 1), so
    a footprint that is long in v and short in u finds a level blurred only along
    v. Memory is about 4x the texture.

    Examples
    --------
    >>> r = RipMap(np.zeros((4, 8), np.float32))
    >>> r.levels[3][1].shape[:2]
    (2, 1)

    References
    ----------
    P. S. Heckbert, "Survey of texture mapping", IEEE CG&A 6(11), 1986.
    """

    kind = "ripmap"

    def __init__(self, texture):
        tex, self.was_2d = _as_texture(texture)
        if not np.isfinite(tex).all():
            raise ValueError("texture contains NaN or infinity")
        h, w = tex.shape[:2]
        row = [tex]  # halvings in u (width)
        while row[-1].shape[1] > 1:
            row.append(area_resize(row[-1], h, max(1, row[-1].shape[1] // 2)))
        levels = []
        for base in row:
            col = [base]  # halvings in v (height)
            while col[-1].shape[0] > 1:
                col.append(area_resize(col[-1], max(1, col[-1].shape[0] // 2), base.shape[1]))
            levels.append(col)
        self.shape = (h, w)
        # Level (a, b) is packed at index a * n_v + b.
        self._packed, views = _pack([lv for col in levels for lv in col])
        n_v = len(levels[0])
        self.levels = [views[a * n_v:(a + 1) * n_v] for a in range(len(levels))]

    @property
    def n_levels(self) -> tuple[int, int]:
        """(levels in u, levels in v)."""
        return len(self.levels), len(self.levels[0])

    def lod(self, dudx, dvdx, dudy, dvdy) -> tuple[np.ndarray, np.ndarray]:
        """(λu, λv): log2 of the footprint's extent along u and along v in texels, clamped."""
        h, w = self.shape
        dudx, dvdx, dudy, dvdy = (np.asarray(d, dtype=np.float64) for d in (dudx, dvdx, dudy, dvdy))
        eu = np.nan_to_num(w * np.hypot(dudx, dudy), nan=0.0, posinf=1e300)
        ev = np.nan_to_num(h * np.hypot(dvdx, dvdy), nan=0.0, posinf=1e300)
        lu = np.log2(np.maximum(eu, 1e-300))
        lv = np.log2(np.maximum(ev, 1e-300))
        nu, nv = self.n_levels
        return np.clip(lu, 0.0, nu - 1), np.clip(lv, 0.0, nv - 1)

    def sample(self, u, v, *, dudx, dvdx, dudy, dvdy, wrap: str = "repeat") -> np.ndarray:
        """Anisotropic lookup: bilinear in four ripmap levels, blended bilinearly in (λu, λv)."""
        _check_wrap(wrap)
        shape, (u, v, a, b, c, d) = _flat_uv(u, v, dudx, dvdx, dudy, dvdy)
        u, v, bad = _valid(u, v)
        lu, lv = self.lod(a, b, c, d)
        nu, nv = self.n_levels
        flat, off, hs, ws = self._packed
        a0 = np.floor(lu).astype(np.int64)
        b0 = np.floor(lv).astype(np.int64)
        a1 = np.minimum(a0 + 1, nu - 1)
        b1 = np.minimum(b0 + 1, nv - 1)
        fa = (lu - a0).astype(np.float32)[:, None]
        fb = (lv - b0).astype(np.float32)[:, None]

        def level(ia, ib):
            k = ia * nv + ib
            return _bilinear_packed(flat, off[k], hs[k], ws[k], u, v, wrap)

        def lerp(x, y, f):
            y -= x
            y *= f
            y += x
            return y

        lo = level(a0, b0)
        if np.any(fa > 0):
            lo = lerp(lo, level(a1, b0), fa)
        if np.any(fb > 0):
            hi = level(a0, b1)
            if np.any(fa > 0):
                hi = lerp(hi, level(a1, b1), fa)
            lo = lerp(lo, hi, fb)
        return _finish(lo, shape, self.was_2d, bad)


_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 4
#: Most bytes the kept pyramids hold (the newest is kept whatever its size): a batch's tiling
#: checks of new 1024 px outputs kept four pyramids, 130 MiB a worker never read again.
_CACHE_BYTES = 64 << 20


def pyramid(texture, kind: str = "mipmap"):
    """A :class:`MipMap` or :class:`RipMap` of ``texture``, cached by content.

    The key is a hash of the texture's bytes, so a texture modified in place gets
    a new pyramid; the last few pyramids are kept.

    Examples
    --------
    >>> t = np.zeros((4, 4), np.float32)
    >>> pyramid(t) is pyramid(t.copy())
    True
    """
    if kind not in ("mipmap", "ripmap"):
        raise ValueError(f"kind must be 'mipmap' or 'ripmap', got {kind!r}")
    if isinstance(texture, (MipMap, RipMap)):
        if texture.kind == kind:
            return texture
        texture = texture.levels[0] if kind == "ripmap" else texture.levels[0][0]
        texture = texture[..., 0] if texture.shape[2] == 1 else texture
    arr = np.ascontiguousarray(texture)
    key = (kind, arr.shape, arr.dtype.str, hashlib.blake2b(arr.view(np.uint8).reshape(-1), digest_size=16).digest())
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    pyr = MipMap(arr) if kind == "mipmap" else RipMap(arr)
    _CACHE[key] = pyr
    while len(_CACHE) > 1 and (len(_CACHE) > _CACHE_SIZE
                               or sum(p._packed[0].nbytes for p in _CACHE.values()) > _CACHE_BYTES):
        _CACHE.popitem(last=False)
    return pyr


def _base(texture) -> tuple[np.ndarray, bool]:
    if isinstance(texture, MipMap):
        return texture.levels[0], texture.was_2d
    if isinstance(texture, RipMap):
        return texture.levels[0][0], texture.was_2d
    return _as_texture(texture)


# --------------------------------------------------------------------------- public lookup

def sample(texture, u, v, *, filter: str = "bilinear", wrap: str = "repeat",
           dudx=None, dvdx=None, dudy=None, dvdy=None) -> np.ndarray:
    """Look a texture up at (u, v) with a filter and a wrap mode.

    Parameters
    ----------
    texture : ndarray (H, W) or (H, W, C), or MipMap / RipMap
        float32 preferred (integers are scaled by their maximum).
    u, v : array_like, any (broadcastable) shape
        Texture coordinates; u across columns (0 = left edge), v across rows
        (0 = bottom edge, 1 = top edge). See the module docstring.
    filter : {"nearest", "bilinear", "mipmap", "ripmap"}
    wrap : {"repeat", "clamp", "mirror"}
    dudx, dvdx, dudy, dvdy : array_like, optional
        Screen-space derivatives of u and v in texture units per pixel; required for
        "mipmap" and "ripmap", ignored otherwise. Broadcast with u.

    Returns
    -------
    ndarray of float32, ``u.shape`` (2-D texture) or ``u.shape + (C,)``

    Examples
    --------
    >>> tex = np.array([[0.0, 1.0], [2.0, 3.0]], np.float32)  # top row 0, 1
    >>> float(sample(tex, 0.25, 0.75, filter="nearest"))  # top-left texel
    0.0
    >>> float(sample(tex, 0.5, 0.5, wrap="clamp"))  # centre: mean of all four
    1.5

    References
    ----------
    P. S. Heckbert, "Survey of texture mapping", IEEE CG&A 6(11), 1986.
    L. Williams, "Pyramidal parametrics", SIGGRAPH 1983.
    """
    _check_wrap(wrap)
    if filter not in FILTERS:
        raise ValueError(f"filter must be one of {', '.join(FILTERS)}, got {filter!r}")
    if filter in ("mipmap", "ripmap"):
        dudx, dvdx, dudy, dvdy = _derivs(dudx, dvdx, dudy, dvdy, filter)
        pyr = pyramid(texture, filter)
        return pyr.sample(u, v, dudx=dudx, dvdx=dvdx, dudy=dudy, dvdy=dvdy, wrap=wrap)
    tex, was_2d = _base(texture)
    shape, (u, v) = _flat_uv(u, v)
    u, v, bad = _valid(u, v)
    fn = _nearest if filter == "nearest" else _bilinear
    return _finish(fn(tex, u, v, wrap).astype(np.float32, copy=False), shape, was_2d, bad)


# --------------------------------------------------------------------------- ground truth

def _offsets(n: int) -> np.ndarray:
    return (np.arange(n) + 0.5) / n - 0.5


def _eval(texture, uu, vv, wrap):
    if callable(texture):
        out = np.asarray(texture(uu, vv), dtype=np.float64)
        return out[:, None] if out.ndim == 1 else out
    return _bilinear(texture, uu, vv, wrap).astype(np.float64)


def supersample_reference(texture, u, v, *, dudx, dvdx, dudy, dvdy, n: int = 8,
                          density: float = 2.0, max_n: int = 64, wrap: str = "repeat",
                          resolution=None) -> np.ndarray:
    """Ground truth: the texture box-filtered over each pixel's footprint.

    The footprint of a pixel is the parallelogram ``(u, v) + a (dudx, dvdx) +
    b (dudy, dvdy)``, a, b in [-½, ½]. It is sampled on a regular na x nb grid
    of cell midpoints, where na (nb) is at least ``n`` and at least ``density``
    samples per texel along the footprint's x (y) edge, rounded up to a power of
    two and capped at ``max_n``; the samples (bilinear lookups of the base
    texture, so the reference is the box filter of the bilinearly reconstructed
    texture) are averaged with equal weights.

    Parameters
    ----------
    texture : ndarray (H, W[, C]) or callable ``g(u, v) -> (N,) or (N, C)``
        A callable (e.g. :func:`mapping.procedural.checkerboard`) is evaluated
        exactly at the sample points; ``resolution=(h, w)`` then sets what a
        "texel" means for ``density`` (default (256, 256)).
    u, v, dudx, dvdx, dudy, dvdy : array_like
        As for :func:`sample`.
    n, density, max_n : sampling density (see above)
    wrap : str
        Wrap mode for array textures.

    Returns
    -------
    ndarray of float32, ``u.shape`` or ``u.shape + (C,)``

    Examples
    --------
    >>> tex = np.array([[0.0, 1.0]], np.float32)
    >>> float(supersample_reference(tex, 0.5, 0.5, dudx=1.0, dvdx=0, dudy=0, dvdy=1.0, n=4))
    0.5

    References
    ----------
    P. S. Heckbert, "Survey of texture mapping", IEEE CG&A 6(11), 1986 (sec. 4).
    """
    _check_wrap(wrap)
    if not isinstance(n, (int, np.integer)) or n < 1 or max_n < n:
        raise ValueError(f"n must be an int >= 1 and <= max_n, got n={n!r}, max_n={max_n!r}")
    if callable(texture):
        tex, was_2d = texture, False
        h, w = resolution if resolution is not None else (256, 256)
    else:
        tex, was_2d = _base(texture)
        h, w = tex.shape[:2]
    shape, (u, v, a, b, c, d) = _flat_uv(u, v, dudx, dvdx, dudy, dvdy)

    def count(length):
        k = np.maximum(n, np.ceil(density * length))
        k = 2.0 ** np.ceil(np.log2(k))
        return np.clip(k, n, max_n).astype(np.int64)

    na, nb = count(np.hypot(a * w, b * h)), count(np.hypot(c * w, d * h))
    out = None
    for key, idx in _groups(na * (max_n + 1) + nb):
        ka, kb = divmod(key, max_n + 1)
        oa, ob = np.meshgrid(_offsets(ka), _offsets(kb), indexing="ij")
        oa, ob = oa.reshape(-1), ob.reshape(-1)
        m = oa.size
        step = max(1, (1 << 20) // m)
        for s0 in range(0, idx.size, step):
            ii = idx[s0:s0 + step]
            uu = (u[ii, None] + oa * a[ii, None] + ob * c[ii, None]).reshape(-1)
            vv = (v[ii, None] + oa * b[ii, None] + ob * d[ii, None]).reshape(-1)
            vals = _eval(tex, uu, vv, wrap)
            mean = vals.reshape(ii.size, m, -1).mean(axis=1)
            if out is None:
                out = np.zeros((u.size, mean.shape[1]), np.float64)
            out[ii] = mean
    if out is None:
        out = np.zeros((0, 1 if callable(tex) else tex.shape[2]))
    out = out.astype(np.float32)
    if callable(tex) and out.shape[1] == 1:
        was_2d = True
    return _finish(out, shape, was_2d)


def supersample_screen(texture, uv_fn: Callable, shape, *, n: int = 8,
                       wrap: str = "repeat") -> tuple[np.ndarray, np.ndarray]:
    """Ground truth for a whole view: average n x n samples inside every screen pixel.

    Exact for perspective (the footprint is not assumed to be a parallelogram):
    pixel (row i, col j) covers the screen square [j, j+1) x [i, i+1) in (x, y),
    and ``uv_fn(x, y) -> (u, v)`` maps screen points to texture coordinates,
    NaN where the ray misses the surface.

    Returns
    -------
    image : float32 (H, W[, C]), NaN where no sample hit
    coverage : float32 (H, W), fraction of samples that hit

    Examples
    --------
    >>> tex = np.array([[0.0, 1.0]], np.float32)
    >>> img, cov = supersample_screen(tex, lambda x, y: (x / 2, 0.5 + 0 * y), (1, 2), n=4)
    >>> np.round(img, 3).tolist(), cov.tolist()
    ([[0.25, 0.75]], [[1.0, 1.0]])
    """
    _check_wrap(wrap)
    h, w = (shape, shape) if isinstance(shape, (int, np.integer)) else tuple(shape)
    tex, was_2d = (texture, False) if callable(texture) else _base(texture)
    off = (np.arange(n) + 0.5) / n
    rows_per = max(1, (1 << 21) // max(1, w * n * n))
    img_parts, cov_parts = [], []
    for r0 in range(0, h, rows_per):
        r1 = min(h, r0 + rows_per)
        yy = (np.arange(r0, r1)[:, None] + off[None, :]).reshape(-1)
        xx = (np.arange(w)[:, None] + off[None, :]).reshape(-1)
        Y, X = np.meshgrid(yy, xx, indexing="ij")
        uu, vv = uv_fn(X, Y)
        uu = np.broadcast_to(np.asarray(uu, np.float64), X.shape).reshape(-1)
        vv = np.broadcast_to(np.asarray(vv, np.float64), X.shape).reshape(-1)
        ok = np.isfinite(uu) & np.isfinite(vv)
        vals = np.zeros((uu.size, 1 if callable(tex) else tex.shape[2]), np.float64)
        if ok.any():
            ev = _eval(tex, uu[ok], vv[ok], wrap)
            if vals.shape[1] != ev.shape[1]:
                vals = np.zeros((uu.size, ev.shape[1]))
            vals[ok] = ev
        nr = r1 - r0
        vals = vals.reshape(nr, n, w, n, -1)
        okr = ok.reshape(nr, n, w, n)
        cnt = okr.sum(axis=(1, 3))
        with np.errstate(invalid="ignore", divide="ignore"):
            img_parts.append(vals.sum(axis=(1, 3)) / cnt[..., None])
        cov_parts.append(cnt / (n * n))
    img = np.concatenate(img_parts).astype(np.float32)
    if callable(tex) and img.shape[-1] == 1:
        was_2d = True
    return (img[..., 0] if was_2d else img), np.concatenate(cov_parts).astype(np.float32)


def filter_errors(texture, u, v, *, dudx, dvdx, dudy, dvdy, wrap: str = "repeat",
                  filters=FILTERS, n: int = 8, reference=None) -> dict:
    """Accuracy and speed of each filter against :func:`supersample_reference`.

    The pyramids are built (and timed) separately from the lookups, as a
    renderer builds them once per texture.

    Returns
    -------
    dict
        ``{"reference_s": float, "filters": {name: {"rmse", "max_abs", "seconds",
        "build_s", "speedup"}}}`` where ``speedup`` = reference time / lookup time.
        Pass ``reference`` (an array from an earlier call) to skip recomputing it.

    Examples
    --------
    >>> t = np.random.default_rng(0).random((16, 16)).astype(np.float32)
    >>> u, v = np.meshgrid(np.linspace(0, 1, 8), np.linspace(0, 1, 8))
    >>> r = filter_errors(t, u, v, dudx=0.125, dvdx=0.0, dudy=0.0, dvdy=0.125)
    >>> sorted(r["filters"])
    ['bilinear', 'mipmap', 'nearest', 'ripmap']
    """
    import time

    d = dict(dudx=dudx, dvdx=dvdx, dudy=dudy, dvdy=dvdy)
    t0 = time.perf_counter()
    ref = reference if reference is not None else supersample_reference(texture, u, v, wrap=wrap, n=n, **d)
    t_ref = time.perf_counter() - t0
    out = {"reference_s": t_ref, "filters": {}}
    for f in filters:
        build = 0.0
        tex = texture
        if f in ("mipmap", "ripmap"):
            t0 = time.perf_counter()
            tex = MipMap(texture) if f == "mipmap" else RipMap(texture)
            build = time.perf_counter() - t0
        t0 = time.perf_counter()
        got = sample(tex, u, v, filter=f, wrap=wrap, **d)
        dt = time.perf_counter() - t0
        err = got.astype(np.float64) - ref
        out["filters"][f] = {
            "rmse": float(np.sqrt(np.mean(err ** 2))),
            "max_abs": float(np.max(np.abs(err))),
            "seconds": dt,
            "build_s": build,
            "speedup": float(t_ref / dt) if dt > 0 and reference is None else None,
        }
    return out
