"""Whole-cell synthesis of cellular materials (cobbles, stones, tiles) from their height map:
copies of the exemplar placed as graph cut places patches, merged by a minimum cut over
whole stones instead of pixels (:func:`synthesize_cells`)."""
from __future__ import annotations

import time
from collections.abc import Mapping

import cv2
import numpy as np
from scipy import ndimage as ndi
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from texcore.arrays import pixels_at

from ..result import SynthesisResult

__all__ = ["stone_cells", "synthesize_cells"]

#: Deep mortar: below this share of the stone level (the groove between two stones).
_DEEP = 0.15
#: A gap pixel within this distance (px) of its stone takes that copy's rim.
_RIM = 2.0
#: Offsets drawn per accepted candidate before the separation rule is halved.
_DRAWS_PER_CANDIDATE = 20


def stone_cells(height: np.ndarray, *, level: float = 0.3, exemplar_tileable: bool = True):
    """The stones of a height map: connected regions above a level.

    Parameters
    ----------
    height : ndarray, (h, w)
        Height in [0, 1] (integer dtypes are scaled by their maximum).
    level : float
        Stones are the pixels above ``lo + level * (hi - lo)``, ``lo`` and
        ``hi`` the 1st and 99th percentiles (0 < level < 1).
    exemplar_tileable : bool
        The exemplar tiles: a stone crossing an edge continues on the other
        side. Otherwise stones touching an edge are partial and left out.

    Returns
    -------
    labels : ndarray of int32, (h, w)
        Stone index of each pixel, -1 for mortar (and for left-out stones).
    areas : ndarray of int64
        Pixels per stone.
    stone : ndarray of bool, (h, w)
        Above the level (left-out stones included): where mortar is not.

    Examples
    --------
    >>> import numpy as np
    >>> h = np.zeros((8, 8)); h[1:3, 1:3] = 1; h[5:7, 0:2] = 1; h[5:7, 7] = 1
    >>> labels, areas, _ = stone_cells(h)
    >>> areas.tolist()        # the second stone wraps around the right edge
    [4, 6]
    >>> stone_cells(h, exemplar_tileable=False)[1].tolist()
    [4]
    """
    h = np.asarray(height)
    if h.ndim == 3 and h.shape[2] == 1:
        h = h[..., 0]
    if h.ndim != 2:
        raise ValueError(f"height map must be (h, w), got shape {h.shape}")
    if not 0 < level < 1:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")
    stone = _level_set(h, level)
    lab, n = ndi.label(stone)
    # Stones joined across the exemplar's edges (it tiles), or those touching an edge
    # joined to the mortar, node 0 (it does not): the components of that graph.
    if exemplar_tileable:
        a = np.concatenate([lab[:, -1], lab[-1, :]])
        b = np.concatenate([lab[:, 0], lab[0, :]])
    else:
        a = np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]])
        b = np.zeros_like(a)
    keep = (a > 0) & ((b > 0) | (not exemplar_tileable))
    graph = coo_matrix((np.ones(int(keep.sum())), (a[keep], b[keep])), shape=(n + 1, n + 1))
    # Components numbered in order of their smallest label: the mortar's, 0, is component 0 (-1 here).
    _, comp = connected_components(graph, directed=False)
    labels = comp[lab].astype(np.int32) - 1
    areas = np.bincount(labels[labels >= 0], minlength=int(labels.max()) + 1 if labels.size else 0)
    return labels, areas.astype(np.int64), stone


def _without_slivers(labels, areas, min_width):
    """Stones at least ``min_width`` px across everywhere they are widest (twice the largest
    inscribed radius), renumbered; slivers become mortar. A row of thin Voronoi slivers is a
    real part of a drawn exemplar but reads as a smear of stone fragments once copied alone."""
    if min_width <= 1:
        return labels, areas
    inside = ndi.distance_transform_edt(np.pad(labels >= 0, 1, mode="wrap"))[1:-1, 1:-1]
    radius = ndi.maximum(inside, labels + 1, np.arange(1, areas.size + 1))
    keep = 2 * np.asarray(radius) >= min_width
    lut = np.full(areas.size + 1, -1, np.int32)
    lut[1:][keep] = np.arange(int(keep.sum()))
    return lut[labels + 1], areas[keep]


def _level_set(height, level):
    h = height.astype(np.float64) / (np.iinfo(height.dtype).max if height.dtype.kind in "ui" else 1.0)
    lo, hi = np.percentile(h, [1, 99])
    return h > lo + level * (hi - lo)


def _independent_set(wa, wb, pairs, fixed_a):
    """Maximum-weight independent set of a bipartite conflict graph, by min cut.

    The minimum cut of source -> a (capacity w_a), a -> b (infinite, each
    conflict), b -> sink (w_b) is a minimum-weight vertex cover; its
    complement keeps the most area with no conflicting pair.
    """
    from ..methods.graphcut.mincut import min_cut

    na, nb = len(wa), len(wb)
    inf = np.full(len(pairs), np.inf)
    side = min_cut(na + nb, pairs[:, 0], na + pairs[:, 1], inf, np.zeros(len(pairs)),
                   np.concatenate([np.where(fixed_a, np.inf, wa), np.zeros(nb)]),
                   np.concatenate([np.zeros(na), wb])).labels.astype(bool)  # True: sink side
    return ~side[:na], side[na:]


def _torus_sep(a, b, shape):
    dy = abs(a[0] - b[0]) % shape[0]
    dx = abs(a[1] - b[1]) % shape[1]
    return min(dy, shape[0] - dy) ** 2 + min(dx, shape[1] - dx) ** 2


def _place_copies(labels, areas, H, W, rng, window, candidates, separation, margin):
    """Cover the output window by window with copies; keep whole stones only."""
    h, w = labels.shape
    own = np.full((H, W), -1, np.int64)  # placed stone of each output pixel, -1 mortar
    src = np.zeros((H, W, 2), np.int64)  # exemplar pixel of each stone pixel
    stones: list[tuple[int, int, int]] = []  # (exemplar stone, offset y, offset x)
    offsets: list[tuple[int, int]] = []
    # A window (with its margin ring) wider than the output would see rows twice.
    win_y, win_x = min(window, H - 2 * margin), min(window, W - 2 * margin)
    ny, nx = -(-H * 3 // (2 * win_y)), -(-W * 3 // (2 * win_x))
    m = margin
    for gy in range(ny):
        for gx in range(nx):
            qy, qx = (gy * H) // ny, (gx * W) // nx
            # The window with a margin ring: conflicts are judged there, new stones inside only.
            # Unwrapped coordinates for the copy (an output side need not be a multiple of
            # the exemplar's, so a copy continues across the output's wrap edge this way).
            rows = qy - m + np.arange(win_y + 2 * m)
            cols = qx - m + np.arange(win_x + 2 * m)
            R = np.ix_(rows % H, cols % W)
            o = own[R]
            a_ids = np.unique(o[o >= 0])
            a_area = np.array([areas[stones[s][0]] for s in a_ids], np.float64)
            seen = np.bincount(np.searchsorted(a_ids, o[o >= 0]), minlength=a_ids.size)
            fixed_a = seen < a_area  # stones reaching outside the window stay
            # The placed stone at each shift of up to `margin` px: a new stone over any of
            # them would touch it (a pixel may lie next to several).
            shifts = [np.roll(o, (dy, dx), (0, 1)) for dy in range(-m, m + 1) for dx in range(-m, m + 1)]
            inner = np.zeros(o.shape, bool)
            inner[m:m + win_y, m:m + win_x] = True
            best, accepted, drawn, sep = None, 0, 0, separation
            while accepted < candidates:
                off = (int(rng.integers(h)), int(rng.integers(w)))
                drawn += 1
                if drawn > _DRAWS_PER_CANDIDATE * candidates:
                    sep, drawn = sep // 2, 0
                # A copy in phase with one already placed would merge with it seamlessly:
                # the output would repeat the exemplar (a lattice of copies).
                if sep and any(_torus_sep(off, p, (h, w)) < sep * sep for p in offsets):
                    continue
                accepted += 1
                b = labels[(rows[:, None] - off[0]) % h, (cols[None, :] - off[1]) % w]
                inside = np.bincount(b[inner & (b >= 0)], minlength=areas.size) == areas
                bm = (b >= 0) & inside[np.maximum(b, 0)]
                b_ids = np.flatnonzero(inside)
                if not b_ids.size:
                    continue
                pa, pb = [], []
                for near in shifts:
                    clash = bm & (near >= 0)
                    pa.append(near[clash])
                    pb.append(b[clash])
                pa, pb = np.concatenate(pa), np.concatenate(pb)
                if pa.size:
                    key = np.unique(np.searchsorted(a_ids, pa) * b_ids.size + np.searchsorted(b_ids, pb))
                    pairs = np.stack(np.divmod(key, b_ids.size), 1)
                    keep_a, keep_b = _independent_set(a_area, areas[b_ids].astype(np.float64), pairs, fixed_a)
                else:
                    keep_a, keep_b = np.ones(a_ids.size, bool), np.ones(b_ids.size, bool)
                gain = float(areas[b_ids][keep_b].sum() - a_area[~keep_a].sum())
                if best is None or gain > best[0]:
                    best = (gain, off, b, b_ids[keep_b], a_ids[~keep_a])
            if best is None:
                continue
            _, off, b, keep, drop = best
            if drop.size:
                own[np.isin(own, drop)] = -1
            offsets.append(off)
            lut = np.full(areas.size, -1, np.int64)
            lut[keep] = len(stones) + np.arange(keep.size)
            stones += [(int(c), off[0], off[1]) for c in keep]
            new = lut[np.maximum(b, 0)]
            put = (b >= 0) & (new >= 0)
            own[R] = np.where(put, new, own[R])
            for k, (v, n, o_) in enumerate(((rows[:, None], h, off[0]), (cols[None, :], w, off[1]))):
                plane = src[..., k]
                plane[R] = np.where(put, (v - o_) % n, plane[R])
    return own, src, stones, offsets


def _fill_gaps(own, src, stones, labels, areas, rng, margin, min_area):
    """Put single stones, largest first, where one fits whole with its mortar margin."""
    H, W = own.shape
    h, w = labels.shape
    ker = np.ones((2 * margin + 1,) * 2, np.uint8)
    shapes = []
    for c in range(areas.size):
        ys, xs = np.nonzero(labels == c)
        for v, n in ((ys, h), (xs, w)):  # a stone across the exemplar's edge, made contiguous
            if v.max() - v.min() > n // 2:
                v[v < n // 2] += n
        y0, x0 = int(ys.min()), int(xs.min())
        foot = np.zeros((ys.max() - y0 + 1 + 2 * margin, xs.max() - x0 + 1 + 2 * margin), np.uint8)
        foot[ys - y0 + margin, xs - x0 + margin] = 1
        shapes.append((y0, x0, cv2.dilate(foot, ker), ys - y0, xs - x0))
    # A footprint as large as the output would meet itself across the wrap.
    order = [int(c) for c in np.argsort(-areas, kind="stable")
             if areas[c] >= min_area and shapes[c][2].shape[0] < H and shapes[c][2].shape[1] < W]
    if not order:
        return
    P = max(max(s[2].shape) for s in shapes)
    # One pass, largest stone first: each stone goes into every gap it still fits.
    for c in order:
        y0, x0, foot, sy, sx = shapes[c]
        fh, fw = foot.shape
        free = np.pad((own < 0).astype(np.uint8), ((0, P), (0, P)), mode="wrap")
        fit = cv2.erode(free, foot, anchor=(0, 0), borderType=cv2.BORDER_CONSTANT, borderValue=0)[:H, :W]
        while True:
            pos = np.flatnonzero(fit)
            if not pos.size:
                break
            ty, tx = divmod(int(pos[rng.integers(pos.size)]), W)
            at = ((ty + margin + sy) % H, (tx + margin + sx) % W)
            own[at] = len(stones)
            src[at] = np.stack([(y0 + sy) % h, (x0 + sx) % w], -1)
            stones.append((c, ty + margin - y0, tx + margin - x0))
            # Positions whose footprint could meet the new stone are no longer known free.
            fit[np.ix_((ty - fh + 1 + np.arange(2 * fh - 1)) % H, (tx - fw + 1 + np.arange(2 * fw - 1)) % W)] = 0


def _provenance(own, stone_src, stone_mask, deep):
    """Source of every output pixel: its stone's; mortar continues the copy of the nearest
    stone pixel, or, where that copy has stone, takes the nearest of the exemplar's deep mortar
    (``deep``)."""
    H, W = own.shape
    h, w = stone_mask.shape
    # Nearest stone pixel of each pixel, on the torus (a tiled distance transform), and the
    # step to it.
    dist, (iy, ix) = ndi.distance_transform_edt(np.tile(own < 0, (3, 3)), return_indices=True)
    dist = dist[H:2 * H, W:2 * W]
    yy, xx = np.mgrid[0:H, 0:W]
    dy, dx = iy[H:2 * H, W:2 * W] - (yy + H), ix[H:2 * H, W:2 * W] - (xx + W)
    near = stone_src[(yy + dy) % H, (xx + dx) % W]
    sy, sx = (near[..., 0] - dy) % h, (near[..., 1] - dx) % w
    # Deep mortar, not the stones' rims (below the stone level but stone-coloured): a gap
    # filled from rims shows streaks of stone colour.
    _, (my, mx) = ndi.distance_transform_edt(np.tile(~deep, (3, 3)), return_indices=True)
    my, mx = my[h:2 * h, w:2 * w] % h, mx[h:2 * h, w:2 * w] % w
    # Mortar over that copy's stone would be a fragment of it, and beyond the stone's own
    # rim that copy's rim is another stone's: deep mortar instead.
    bad = (own < 0) & (stone_mask[sy, sx] | ((dist > _RIM) & ~deep[sy, sx]))
    src = np.stack([np.where(bad, my[sy, sx], sy), np.where(bad, mx[sy, sx], sx)], -1).astype(np.int32)
    return src, int(bad.sum())


def synthesize_cells(
    maps: Mapping,
    size,
    *,
    height: str = "height",
    weights: Mapping[str, float] | None = None,
    level: float = 0.3,
    margin: int = 1,
    window: int = 96,
    candidates: int = 32,
    separation: int = 16,
    min_area: int = 30,
    min_width: int = 10,
    exemplar_tileable: bool = True,
    seed=0,
):
    """Synthesize a material of raised cells (stones, cobbles) keeping every stone whole.

    The output tiles (it is built on a torus). Every output stone is one
    exemplar stone, copied whole with at least ``margin`` px of mortar around
    it; mortar is copied from the exemplar's mortar (module docstring).

    Parameters
    ----------
    maps : mapping of str to ndarray
        The material set (colour first), aligned pixel for pixel, as for
        :func:`synth.compose.material.synthesize_material`.
    size : int or (int, int)
        Output (height, width).
    height : str
        The map the stones are found in.
    weights : mapping of str to float, optional
        Weights of the stack the failure detectors judge (as
        ``synthesize_material``'s; default colour 1).
    level : float
        Stone level between the height's 1st and 99th percentiles.
    margin : int
        Mortar kept between stones, in pixels (>= 1).
    window : int
        Side of a copy's window (a patch), in pixels.
    candidates : int
        Copies (offsets) tried per window; the one keeping the most stone area wins.
    separation : int
        Minimum torus distance, in exemplar pixels, between the offsets of any
        two copies: copies in phase would repeat the exemplar.
    min_area : int
        Smallest stone used to fill a gap.
    min_width : int
        Stones narrower than this everywhere (twice their largest inscribed
        radius, px) are not used: slivers, which read as fragments.
    exemplar_tileable : bool
        The exemplar tiles (stones continue across its edges); otherwise
        stones touching its edges are not used.
    seed : int or None

    Returns
    -------
    MaterialResult
        ``result.method`` is ``"cells"``; ``diagnostics``: ``stones`` (placed),
        ``exemplar_stones`` (used) and ``slivers`` (left out), ``copies``,
        ``copy_offsets`` (output = exemplar + offset), ``gap_stones``, ``mortar_share`` (output) and
        ``exemplar_mortar_share``, ``remapped_mortar`` (pixels whose copy had
        stone there).

    Raises
    ------
    ValueError
        No ``height`` map, maps of other sizes, a bad parameter, or no stone
        in the height map.

    Notes
    -----
    A pixel cut between two copies of an irregular cell pattern crosses
    cells: the copies' mortar networks meet at points, not along paths, so
    no seam of graph cut or quilting keeps every stone whole. Here the unit
    of a placement is a stone (a connected region of high height). Copies
    are placed window by window on the output torus; where a copy's stones
    meet the stones already placed, which stones of either side stay is a
    minimum cut: the maximum-weight independent set of the bipartite
    conflict graph (Koenig's theorem; weights the stones' areas). Gaps then
    take single stones where one fits whole; the rest is mortar.

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures, SIGGRAPH 2003
    (patch placement, min-cut merging); a cut over cells instead of pixels.

    Examples
    --------
    >>> import numpy as np
    >>> hgt = np.zeros((32, 32), np.float32); hgt[4:12, 4:14] = 1; hgt[18:28, 16:26] = 0.8
    >>> col = np.stack([hgt * 0.5 + 0.2] * 3, -1)
    >>> m = synthesize_cells({"color": col, "height": hgt}, 48, window=32, seed=1)
    >>> src = m.result.source
    >>> bool((m.maps["height"] == hgt[src[..., 0], src[..., 1]]).all())
    True
    """
    from texcore.arrays import parse_size
    from texcore.seeds import make_rng

    from .._finish import finish
    from ..steps.seams import seam_costs_from_source
    from .material import MaterialResult, check_weights, material_stack
    from .provenance import apply_provenance

    started = time.perf_counter()
    if not isinstance(maps, Mapping) or height not in maps:
        raise ValueError(f"the material set has no {height!r} map to find the stones in")
    names = list(maps)
    shape = np.asarray(maps[height]).shape[:2]
    for n in names:
        if np.asarray(maps[n]).shape[:2] != shape:
            raise ValueError(f"map {n!r} is not the size of the {height!r} map")
    for name, v, lo in (("margin", margin, 1), ("window", window, 8), ("candidates", candidates, 1),
                        ("separation", separation, 0), ("min_area", min_area, 1),
                        ("min_width", min_width, 1)):
        if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < lo:
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    H, W = parse_size(size)
    if min(H, W) < 8 + 2 * margin:
        raise ValueError(f"output must be at least {8 + 2 * margin} px on each side")
    labels, areas, stone_mask = stone_cells(maps[height], level=level, exemplar_tileable=exemplar_tileable)
    if not areas.size:
        raise ValueError(f"no stone in the {height!r} map at level {level}")
    n_found = areas.size
    labels, areas = _without_slivers(labels, areas, min_width)
    if not areas.size:
        raise ValueError(f"no stone in the {height!r} map is {min_width} px wide")
    rng = make_rng(seed)
    own, stone_src, stones, offsets = _place_copies(labels, areas, H, W, rng, window, candidates, separation,
                                                    margin)
    n_copied = len(stones)
    _fill_gaps(own, stone_src, stones, labels, areas, rng, margin, min_area)
    hmap = np.asarray(maps[height])
    deep = ~_level_set(hmap[..., 0] if hmap.ndim == 3 else hmap, level * _DEEP)
    src, remapped = _provenance(own, stone_src, stone_mask, deep)

    w = check_weights(names, weights, names[0])
    stack = material_stack({n: [np.asarray(maps[n])] for n in names}, w)[0][0]
    image = pixels_at(stack, src[..., 0], src[..., 1])
    res = SynthesisResult(
        image=image, source=src, method="cells",
        params={"level": level, "margin": margin, "window": window, "candidates": candidates,
                "separation": separation, "min_area": min_area, "min_width": min_width,
                "exemplar_tileable": exemplar_tileable,
                "seed": seed, "tileable": True},
        diagnostics={"stones": len(stones), "exemplar_stones": int(areas.size),
                     "slivers": int(n_found - areas.size), "copies": len(offsets),
                     "copy_offsets": [list(o) for o in offsets],
                     "gap_stones": len(stones) - n_copied,
                     "mortar_share": float((own < 0).mean()),
                     "exemplar_mortar_share": float(1 - stone_mask.mean()), "remapped_mortar": remapped},
        seam_cost=seam_costs_from_source(src, stack, tileable=True, exemplar_tileable=exemplar_tileable),
    )
    res = finish(res, stack, started)
    out = {n: apply_provenance(res, np.asarray(maps[n])) for n in names}
    return MaterialResult(maps=out, result=res, weights=w, normal_maps=[n for n in names if "normal" in n.lower()])
