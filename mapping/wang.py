"""Lay out Wang (edge) and corner tile sets on a plane, compose any region, check every adjacency.

Layout
------
Tiles sit on the integer lattice: tile (i, j) covers pixel rows ``i*T .. i*T+T-1``
and columns ``j*T ..``. Colours are a hash of lattice coordinates, as game
engines do, so any tile of the infinite plane is computed on its own and the
same coordinate gives the same tile whatever region is composed:

* edge tiles: a hash per edge (the horizontal edge above tile (i, j), the
  vertical edge left of it); tile (i, j) has N = h(i, j), S = h(i + 1, j),
  W = v(i, j), E = v(i, j + 1), so neighbours share the colour of the edge
  between them by construction;
* corner tiles: a hash per lattice corner; NW = k(i, j), NE = k(i, j + 1),
  SE = k(i + 1, j + 1), SW = k(i + 1, j).

With ``period=(P, Q)`` the hashed coordinates wrap, so a composed P x Q block
of tiles itself tiles (for texturing a closed object).

Tile k of a set has the colours given by the base-``colors`` digits of k,
most significant first (N, E, S, W or NW, NE, SE, SW), as
:func:`synth.compose.wang.tile_codes` numbers them; :func:`tile_codes` here is
the same table.

Check
-----
Every legal pair (A left of B with A's east colour(s) equal to B's west, A
above B likewise) is placed side by side and the jump across the shared edge
is scored against the jumps between the pair's other neighbouring columns
(rows) by the wrap-border rule of :mod:`mapping.tiling`
(:func:`~mapping.tiling.visible_seam`): it fails when, at some scale, z > ``Z_LIMIT``,
the jump exceeds every interior jump and is more than ``RATIO_LIMIT`` times their median.

References
----------
M. F. Cohen, J. Shade, S. Hiller, O. Deussen, "Wang Tiles for Image and Texture
Generation", SIGGRAPH 2003. A. Lagae, P. Dutré, "An Alternative for Wang Tiles:
Colored Edges versus Colored Corners", ACM TOG 25(4), 2006 (and "A Procedural
Object Distribution Function", 2005, for hashed tilings).
"""
from __future__ import annotations

import itertools

import numpy as np

from .tiling import MIN_PAIRS, Z_LIMIT, _pair_stats_many, visible_seam

__all__ = ["KINDS", "tile_codes", "tile_index", "edge_colours", "layout", "compose", "compose_bands",
           "legal_pairs", "check_set", "repeat_score"]

KINDS = ("edge", "corner")
_SALT = {"h": 0x9E3779B97F4A7C15, "v": 0xC2B2AE3D27D4EB4F, "k": 0x165667B19E3779F9}
_M64 = 0xFFFFFFFFFFFFFFFF


def _check_kind(kind, colors):
    if kind not in KINDS:
        raise ValueError(f"unknown tile-set kind {kind!r}; choose one of {', '.join(KINDS)}")
    if int(colors) < 2:
        raise ValueError(f"a tile set needs at least 2 colours, got {colors}")


def tile_codes(colors: int) -> np.ndarray:
    """Colours of every tile, (colors**4, 4): tile k's base-``colors`` digits.

    >>> tile_codes(2)[6].tolist()
    [0, 1, 1, 0]
    """
    return np.array(list(itertools.product(range(colors), repeat=4)), dtype=np.int64).reshape(-1, 4)


def tile_index(codes, colors: int) -> np.ndarray:
    """Tile numbers of colour quadruples (..., 4).

    >>> int(tile_index([0, 1, 1, 0], 2))
    6
    """
    c = np.asarray(codes, dtype=np.int64)
    return ((c[..., 0] * colors + c[..., 1]) * colors + c[..., 2]) * colors + c[..., 3]


def _mix(x: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser, on uint64 arrays (wrapping arithmetic)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _hash_colour(i, j, salt: str, seed: int, colors: int, period) -> np.ndarray:
    i = np.asarray(i, np.int64)
    j = np.asarray(j, np.int64)
    if period is not None:
        i, j = np.mod(i, period[0]), np.mod(j, period[1])
    with np.errstate(over="ignore"):
        s = _mix(np.uint64((int(seed) * 0x2545F4914F6CDD1D + _SALT[salt]) & _M64))
        h = _mix(i.astype(np.uint64) ^ s)
        h = _mix(h ^ (j.astype(np.uint64) * np.uint64(0xD6E8FEB86659FD93)))
    return (h % np.uint64(colors)).astype(np.int64)


def edge_colours(kind: str, colors: int, rows, cols, *, seed: int = 0, period=None) -> np.ndarray:
    """Colours (..., 4) of the tiles at lattice coordinates ``rows``, ``cols`` (broadcast)."""
    _check_kind(kind, colors)
    i, j = np.broadcast_arrays(np.asarray(rows, np.int64), np.asarray(cols, np.int64))
    if kind == "edge":
        n = _hash_colour(i, j, "h", seed, colors, period)
        s = _hash_colour(i + 1, j, "h", seed, colors, period)
        w = _hash_colour(i, j, "v", seed, colors, period)
        e = _hash_colour(i, j + 1, "v", seed, colors, period)
        return np.stack([n, e, s, w], axis=-1)
    k = lambda a, b: _hash_colour(a, b, "k", seed, colors, period)  # noqa: E731
    return np.stack([k(i, j), k(i, j + 1), k(i + 1, j + 1), k(i + 1, j)], axis=-1)


def layout(kind: str, colors: int, shape, *, origin=(0, 0), seed: int = 0, period=None) -> np.ndarray:
    """Tile numbers of a block of the lattice, (rows, cols) int64.

    Parameters
    ----------
    kind : {"edge", "corner"}
    colors : int
    shape : (rows, cols)
        Tiles in the block.
    origin : (int, int)
        Lattice coordinates of the block's top-left tile (any integers).
    seed : int
        Selects the plane; the same seed and coordinate give the same tile.
    period : (int, int), optional
        Wrap the lattice every (P, Q) tiles.

    Examples
    --------
    >>> big = layout("edge", 2, (8, 8), seed=3)
    >>> bool((layout("edge", 2, (2, 3), origin=(5, 4), seed=3) == big[5:7, 4:7]).all())
    True
    """
    rows = origin[0] + np.arange(int(shape[0]))
    cols = origin[1] + np.arange(int(shape[1]))
    codes = edge_colours(kind, colors, rows[:, None], cols[None, :], seed=seed, period=period)
    return tile_index(codes, colors)


def _tiles_array(tiles) -> np.ndarray:
    t = np.asarray(tiles)
    if t.ndim not in (3, 4) or t.shape[1] != t.shape[2]:
        raise ValueError(f"tiles must be a (K, T, T[, C]) stack of square tiles, got shape {t.shape}")
    return t


def compose_bands(tiles, kind: str, colors: int, shape, *, origin=(0, 0), seed: int = 0, period=None,
                  band: int | None = None):
    """Yield ``(row0, block)`` bands of the region, for outputs too large to hold twice.

    ``band`` rows at a time (default: one tile row); each block is a fresh
    array of the tiles' dtype.
    """
    t = _tiles_array(tiles)
    _check_kind(kind, colors)
    if t.shape[0] != colors ** 4:
        raise ValueError(f"a {kind} set of {colors} colours has {colors ** 4} tiles, got {t.shape[0]}")
    T = t.shape[1]
    h, w = (int(s) for s in shape)
    y0, x0 = (int(o) for o in origin)
    band = T if band is None else max(1, int(band))
    j0 = x0 // T
    j1 = (x0 + w - 1) // T + 1
    for r0 in range(0, h, band):
        r1 = min(h, r0 + band)
        i0 = (y0 + r0) // T
        i1 = (y0 + r1 - 1) // T + 1
        ids = layout(kind, colors, (i1 - i0, j1 - j0), origin=(i0, j0), seed=seed, period=period)
        # Gather the block's tiles, then cut the exact pixel window out of them.
        block = t[ids]  # (ni, nj, T, T, ...)
        block = np.moveaxis(block, 2, 1).reshape((i1 - i0) * T, (j1 - j0) * T, *t.shape[3:])
        oy, ox = y0 + r0 - i0 * T, x0 - j0 * T
        yield r0, np.ascontiguousarray(block[oy:oy + (r1 - r0), ox:ox + w])


def compose(tiles, kind: str, colors: int, shape, *, origin=(0, 0), seed: int = 0, period=None,
            out: np.ndarray | None = None) -> np.ndarray:
    """The texture of a region of the tiled plane, any size.

    Parameters
    ----------
    tiles : array (K, T, T[, C])
        Tile k has the colours ``tile_codes(colors)[k]``.
    kind, colors : the set's
    shape : (height, width)
        Pixels of the region.
    origin : (y, x)
        Plane pixel of the region's top-left pixel (any integers).
    seed, period : see :func:`layout`
    out : ndarray, optional
        Written in place (e.g. a memory map), band by band.

    Examples
    --------
    >>> t = np.arange(16)[:, None, None] * np.ones((16, 4, 4))
    >>> a = compose(t, "corner", 2, (8, 12), seed=1)
    >>> b = compose(t, "corner", 2, (3, 5), origin=(2, 6), seed=1)
    >>> bool((a[2:5, 6:11] == b).all())
    True
    """
    t = _tiles_array(tiles)
    h, w = (int(s) for s in shape)
    if out is None:
        out = np.empty((h, w, *t.shape[3:]), t.dtype)
    for r0, block in compose_bands(t, kind, colors, (h, w), origin=origin, seed=seed, period=period):
        out[r0:r0 + block.shape[0]] = block
    return out


def legal_pairs(kind: str, colors: int) -> list[tuple[str, int, int]]:
    """Every legal adjacency ``(direction, a, b)``: "h" = a left of b, "v" = a above b."""
    _check_kind(kind, colors)
    codes = tile_codes(colors)
    if kind == "edge":
        h = codes[:, None, 1] == codes[None, :, 3]
        v = codes[:, None, 2] == codes[None, :, 0]
    else:
        h = (codes[:, None, 1] == codes[None, :, 0]) & (codes[:, None, 2] == codes[None, :, 3])
        v = (codes[:, None, 3] == codes[None, :, 0]) & (codes[:, None, 2] == codes[None, :, 1])
    out = [("h", int(a), int(b)) for a, b in zip(*np.nonzero(h))]
    return out + [("v", int(a), int(b)) for a, b in zip(*np.nonzero(v))]


def _tile_columns(t: np.ndarray, scales: int, chunk: int = 16) -> list:
    """Per scale, for a (K, T, n, C) stack: each tile's column jumps (K, n - 1) and its first and
    last columns; each next scale is the stack box-halved along the columns, while the halving
    keeps a whole number of columns and ``MIN_PAIRS`` jumps. A join's jumps are then its two tiles'
    and one more, so every tile's are computed once for all the joins it takes part in."""
    K, H, n, C = t.shape
    widths = [n]
    while len(widths) < scales and widths[-1] % 2 == 0 and widths[-1] - 1 >= MIN_PAIRS:
        widths.append(widths[-1] // 2)
    levels = [(np.empty((K, w - 1)), np.empty((K, H, C)), np.empty((K, H, C))) for w in widths]
    for k0 in range(0, K, chunk):  # a few tiles at a time: small temporaries, reused
        cur = t[k0:k0 + chunk].astype(np.float64)
        for i, (jumps, first, last) in enumerate(levels):
            d = np.diff(cur, axis=2)
            jumps[k0:k0 + chunk] = np.einsum("kinc,kinc->kn", d, d) / (H * C)
            first[k0:k0 + chunk], last[k0:k0 + chunk] = cur[:, :, 0], cur[:, :, -1]
            if i + 1 < len(levels):
                cur = 0.5 * (cur[:, :, 0::2] + cur[:, :, 1::2])  # the box halving of mapping.tiling's scales
    return levels


def _join_scores(levels: list, a: np.ndarray, b: np.ndarray, chunk: int = 512) -> list[dict]:
    """For each join, the jump where tile ``a``'s last column meets tile ``b``'s first against the
    columns' other jumps, at every scale of ``levels`` (:func:`_tile_columns`)."""
    out = [{"scales": []} for _ in range(len(a))]
    for k, (jumps, first, last) in enumerate(levels):
        for i in range(0, len(a), chunk):  # bounded temporaries for large sets of large tiles
            ia, ib = a[i:i + chunk], b[i:i + chunk]
            s = first[ib] - last[ia]
            stats = _pair_stats_many(np.concatenate([jumps[ia], jumps[ib]], axis=1), (s * s).mean(axis=(1, 2)))
            for row, st in zip(out[i:i + chunk], stats):
                st["scale"] = 2 ** k
                row["scales"].append(st)
    for row in out:
        row["worst_z"] = max(r["z"] for r in row["scales"])
        row["z"] = row["scales"][0]["z"]
    return out


def check_set(tiles, kind: str, colors: int, *, scales: int = 3, z_limit: float = Z_LIMIT) -> dict:
    """Score every legal adjacency of a set by the wrap-border rule of :mod:`mapping.tiling`.

    Returns
    -------
    dict
        ``pairs``: one row per adjacency (``direction``, ``a``, ``b``, ``z`` at
        scale 1, ``worst_z``, ``ok``); ``all_ok``; ``worst_z``; ``count``;
        ``thresholds``.

    Examples
    --------
    >>> ramp = np.tile(np.linspace(0, 1, 32), (16, 32, 1))  # every tile a ramp: a step at each edge
    >>> check_set(ramp, "edge", 2)["all_ok"]
    False
    """
    t = _tiles_array(tiles)
    if t.ndim == 3:
        t = t[..., None]
    t = np.asarray(t, np.float32)
    if t.shape[0] != colors ** 4:
        raise ValueError(f"a {kind} set of {colors} colours has {colors ** 4} tiles, got {t.shape[0]}")
    T = t.shape[1]
    # "v" joins (a above b) are "h" joins of the transposed tiles.
    levels = {"h": _tile_columns(t, scales), "v": _tile_columns(t.transpose(0, 2, 1, 3), scales)}
    pairs = legal_pairs(kind, colors)
    scores = {}
    for d in ("h", "v"):
        a, b = (np.array([p[i] for p in pairs if p[0] == d], np.int64) for i in (1, 2))
        scores[d] = iter(_join_scores(levels[d], a, b))
    rows = []
    for direction, a, b in pairs:
        s = next(scores[direction])
        bad = [r for r in s["scales"] if visible_seam(r, z_limit)]
        rows.append({"direction": direction, "a": a, "b": b, "z": s["z"], "worst_z": s["worst_z"],
                     "ratio": s["scales"][0]["ratio"], "ok": not bad})
    return {"kind": kind, "colors": colors, "tile": T, "count": len(rows), "pairs": rows,
            "all_ok": all(r["ok"] for r in rows), "worst_z": max(r["worst_z"] for r in rows),
            "thresholds": {"z": z_limit}}


def repeat_score(image, period: int) -> dict:
    """How strongly ``image`` repeats at ``period`` pixels: its autocorrelation there.

    The normalised autocorrelation r (1 at shift 0) of the luminance is read at
    shifts (0, P) and (P, 0) -- 1 for a texture that repeats exactly every P
    pixels -- and compared with its background: the 99th percentile of |r|
    over shifts between P/2 and 3P/2 away from the lattice points.

    Returns
    -------
    dict
        ``peak`` (mean r at the two shifts), ``background``, ``prominence``
        (peak - background).

    Examples
    --------
    >>> noise = np.random.default_rng(0).random((32, 32))
    >>> round(repeat_score(np.tile(noise, (4, 4)), 32)["peak"], 6)
    1.0
    """
    g = np.asarray(image, np.float64)
    if g.ndim == 3:
        g = g[..., :3].mean(axis=2)
    g = g - g.mean()
    var = float((g * g).mean())
    if var <= 0:
        return {"peak": 0.0, "background": 0.0, "prominence": 0.0}
    f = np.fft.rfft2(g)
    r = np.fft.irfft2(f * np.conj(f), s=g.shape) / (g.size * var)
    P = int(period)
    peak = 0.5 * (r[0, P % g.shape[1]] + r[P % g.shape[0], 0])
    dy = np.minimum(np.arange(g.shape[0]), g.shape[0] - np.arange(g.shape[0]))[:, None]
    dx = np.minimum(np.arange(g.shape[1]), g.shape[1] - np.arange(g.shape[1]))[None, :]
    dist = np.hypot(dy, dx)
    near_lattice = (np.abs(dy - P * np.round(dy / P)) < P / 8) & (np.abs(dx - P * np.round(dx / P)) < P / 8)
    ring = (dist >= P / 2) & (dist <= 1.5 * P) & ~near_lattice
    background = float(np.quantile(np.abs(r[ring]), 0.99)) if ring.any() else 0.0
    return {"peak": float(peak), "background": background, "prominence": float(peak - background)}
