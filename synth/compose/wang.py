"""Wang tile sets (coloured edges) and corner tile sets (coloured corners) cut from an exemplar.

Construction
------------
Every tile is a T x T label map over a few *sources*, exemplar windows placed
so that tile pixel (y, x) of source L is exemplar pixel ``offset[L] + (y, x)``:

* **edge tiles** (Cohen et al. 2003): one source per edge colour and direction.
  A horizontal edge of colour c is the same exemplar window in the tile above
  it (its south source) and in the tile below (its north source), offset by
  one tile height, so the rows on either side of the edge are neighbouring
  exemplar rows: any two tiles whose shared edge has the same colour meet
  seamlessly (the diamond samples of the paper). The edge source is forced on
  a band of depth ``h`` along its edge, tapering to nothing at the tile's
  corners, so along an edge only the two corner pixels may differ: the four
  tiles at a lattice corner bring four sources together there (the corner
  artefact of edge tiles).
* **corner tiles** (Lagae & Dutré 2006): one source per corner colour,
  centred on the lattice corner. Along an edge the two corner sources meet
  in a cut that is computed once per (colour, colour, direction) in a band
  straddling the edge and shared by both tiles on either side of it, so the
  tiles match along whole edges, corners included.
* Each tile also has its own centre source (forced from T/8 inside its
  sides), the exemplar window that best fits the shared sources around it
  away from the centres already used, so no two tiles repeat an interior.
* A regular exemplar (brick courses, blocks: :func:`synth.steps.period.find_lattice`)
  keeps its period: every source window is placed at a lattice translation of
  the first, and the tile a whole number of periods, so every cut, inside a
  tile and between tiles, joins copies in phase and no course jogs.

The free pixels between the forced regions take the labels of minimum seam
cost: ``method="graphcut"`` by alpha-expansion moves (Boykov, Veksler, Zabih
2001) over the matching cost of Kwatra et al. 2003, each move one minimum cut
(:func:`synth.mincut.min_cut`); ``method="quilting"`` by minimum error boundary
cuts (:func:`synth.boundary_cut.min_error_cut`, Efros & Freeman 2001), one
through a band along each side. Every output pixel is a copy of one exemplar
pixel (``source`` holds its coordinates); nothing is blended.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field

import numpy as np

import synth
from synth.result import SynthesisResult
from texcore.arrays import as_image, restore_layout
from texcore.params import InputWarning, ParameterError, check_choice, check_int, warn
from texcore.progress import progress_bar
from texcore.seeds import make_rng, seed_record

from ..steps.period import find_lattice, lattice_record

__all__ = ["WangTiles", "wang_tiles", "KINDS", "METHODS", "SIDES", "tile_codes", "required_side"]

#: Kinds of tile set: coloured edges (Wang tiles) or coloured corners.
KINDS = ("edge", "corner")
#: How the seams inside a tile are found.
METHODS = ("graphcut", "quilting")
#: The colour slots of a tile, in the order of :attr:`WangTiles.codes`.
SIDES = {"edge": ("n", "e", "s", "w"), "corner": ("nw", "ne", "se", "sw")}
MIN_TILE = 16
MAX_COLORS = 4
#: The default tile side.
TILE = 128
#: The default colours per edge (corner), where the exemplar holds their source windows (else 2).
#: At two (16 tiles) the tile grid shows on most photographs and materials shrunk (gravel, grass,
#: concrete, flesh: each shared source recurs at half the edges of its kind); at three (81 tiles,
#: about four times the build time) mostly not.
COLORS = 3
_CENTRE = 4  # label of a tile's own source; 0..3 follow SIDES
#: Cost of crossing a forced pixel in a quilting cut: above any path's error (each pixel's is at
#: most the channel count, a path a tile side long).
_FORCED_COST = 2.0 ** 24
#: Centre windows within this share of the best match are equally good.
CENTRE_TOLERANCE = 0.1


def tile_codes(colors: int) -> np.ndarray:
    """Every colouring of the four slots, (colors**4, 4); row k is tile k.

    Tile k's codes are the base-``colors`` digits of k, most significant first,
    so ``k = ((a * c + b) * c + d) * c + e`` (the same numbering as
    :func:`mapping.wang.tile_index`).

    Examples
    --------
    >>> tile_codes(2)[[0, 1, 15]].tolist()
    [[0, 0, 0, 0], [0, 0, 0, 1], [1, 1, 1, 1]]
    """
    return np.array(list(itertools.product(range(colors), repeat=4)), dtype=np.int64).reshape(-1, 4)


def _geometry(tile: int) -> dict:
    # m: how far past the half tile a shared source may reach, room for the cut
    # between the two corner sources along an edge. Each side of a tile has a
    # random smooth depth profile p(t) in [lo, hi]: the side's shared source is
    # forced where the depth from the side is below p, the centre source where
    # it is at least p + w on every side, and the cuts run through the band of
    # width w between. The band follows the profile, so the cuts wander: forced
    # regions with straight edges (the centre forced from T/8, the shared ones
    # to T/32) let the shortest cuts run straight along them, and on concrete
    # those lines drew the lattice when the surface was seen shrunk. The shared
    # sources recur wherever their colour does, so their band is kept narrow
    # (grass, 128 px tiles: the centre forced from T/4 left an autocorrelation
    # of 0.34 at the tile period, from T/8 0.23).
    return {"m": tile // 4, "lo": max(1, tile // 64), "hi": max(2, tile // 8), "w": max(2, tile // 16),
            "half": tile // 4}


def _profiles(rng, tile: int) -> np.ndarray:
    """(4, T) forced depths of the shared sources along the N, E, S, W sides (see :func:`_geometry`)."""
    g = _geometry(tile)
    t = np.arange(tile) / tile
    out = []
    for _ in range(4):
        amp = rng.uniform(0.5, 1.0, 3) / np.arange(1, 4)
        phase = rng.uniform(0, 2 * np.pi, 3)
        f = sum(a * np.sin(2 * np.pi * (k + 1) * t + ph) for k, (a, ph) in enumerate(zip(amp, phase)))
        f = (f - f.min()) / max(float(f.max() - f.min()), 1e-12)
        out.append(np.rint(g["lo"] + (g["hi"] - g["lo"]) * f).astype(np.int64))
    return np.stack(out)


def _side_depths(tile: int, prof: np.ndarray):
    """Depth of every pixel from each side (4, T, T) and each side's profile there (4, T, T)."""
    T = tile
    yy, xx = np.mgrid[0:T, 0:T]
    depth = np.stack([yy, T - 1 - xx, T - 1 - yy, xx])
    along = np.stack([xx, yy, xx, yy])
    return depth, np.stack([prof[s][along[s]] for s in range(4)])


def required_side(tile: int) -> int:
    """Smallest exemplar side that holds a shared source window for ``tile`` (1.5 tile + 2).

    >>> required_side(256)
    386
    """
    return tile + 2 * _geometry(tile)["m"] + 2


@dataclass
class WangTiles:
    """A tile set: one :class:`~synth.result.SynthesisResult` per colouring.

    Attributes
    ----------
    kind : {"edge", "corner"}
    colors : int
        Colours per slot; the set has ``colors ** 4`` tiles.
    tile : int
        Tile side in pixels.
    codes : ndarray of int, (K, 4)
        Colours of tile k: N, E, S, W edges (``kind="edge"``) or NW, NE, SE, SW
        corners (``kind="corner"``); see :data:`SIDES`.
    tiles : list of SynthesisResult
        Tile k's image, provenance (``source``: every pixel an exemplar pixel),
        seam-cost map and diagnostics (``seam_cost`` total, its sources).
    method : str
    params : dict
    diagnostics : dict
    elapsed : float
    """

    kind: str
    colors: int
    tile: int
    codes: np.ndarray
    tiles: list
    method: str
    params: dict = field(default_factory=dict)
    diagnostics: dict = field(default_factory=dict)
    elapsed: float = 0.0

    def images(self) -> np.ndarray:
        """The tiles stacked, (K, T, T[, C]) float32."""
        return np.stack([t.image for t in self.tiles])

    def sources(self) -> np.ndarray:
        """The provenance maps stacked, (K, T, T, 2) int32."""
        return np.stack([t.source for t in self.tiles])

    def apply(self, other_map) -> np.ndarray:
        """Any map aligned with the exemplar (normal, height ...) cut into the same tiles.

        Returns (K, T, T[, C]) in the map's own dtype, via
        :func:`synth.provenance.apply_provenance`.
        """
        return np.stack([synth.apply_provenance(t, other_map) for t in self.tiles])


# -- sources -------------------------------------------------------------------------------


def _blandness(ex, tile) -> np.ndarray:
    """Per pixel: how far the exemplar's large-scale content there is from its average.

    Squared distance of the exemplar blurred at a sixteenth of a tile from its
    mean colour, in units of the blurred image's variance. A shared source
    recurs wherever its colour does, so a distinctive blob in it (a moss patch
    on concrete) would mark the lattice; sources are taken where this is low.
    """
    from scipy import ndimage

    sigma = max(1.0, tile / 16)
    blur = np.stack([ndimage.gaussian_filter(ex[..., c].astype(np.float64), sigma)
                     for c in range(ex.shape[2])], -1)
    dev = ((blur - blur.reshape(-1, ex.shape[2]).mean(0)) ** 2).sum(-1)
    return dev / max(float(dev.mean()), 1e-12)


def _shared_windows(ex, tile, count, rng, lattice=None, shifts=None):
    """``count`` distinct square windows of :func:`required_side`, a quarter tile apart at least,
    drawn at random among the blandest (see :func:`_blandness`).

    With a ``lattice``, every window after the first is drawn among the corners whose anchor (the
    corner plus its ``shifts`` entry) is a lattice translation of the first window's, a quarter
    tile from the others where one is (a small exemplar may hold a single phase: windows then
    coincide, and the set keeps the period with fewer sources); None when a window has none.
    """
    from scipy import ndimage

    H, W = ex.shape[:2]
    win = required_side(tile)
    step = max(1, tile // 4)
    # Scored on the cross a shared source shows along its edges (a band of an
    # eighth of a tile either side of the window's middle row and column): a
    # dark streak there drew a line along every edge of a concrete surface.
    dev = _blandness(ex, tile)
    band = max(1, tile // 4)
    score = (ndimage.uniform_filter(dev, size=(band, tile), mode="nearest")
             + ndimage.uniform_filter(dev, size=(tile, band), mode="nearest"))
    ys = np.arange(0, H - win + 1, step)
    xs = np.arange(0, W - win + 1, step)
    grid = [(int(y), int(x)) for y in ys for x in xs]
    cost = np.array([score[y + win // 2, x + win // 2] for y, x in grid])
    # Random among the blandest half, so the seed still varies the set.
    cost = cost * (1.0 + rng.random(len(grid)))
    picks = np.argsort(cost, kind="stable")[:count if lattice is None else 1]
    out = []
    for i in picks:
        y, x = grid[int(i)]
        # Off-grid jitter so the sources do not sit on a lattice of the exemplar.
        jy, jx = rng.integers(0, step, size=2)
        out.append((int(min(y + jy, H - win)), int(min(x + jx, W - win))))
    if lattice is None:
        return out
    cy, cx = (a.ravel() for a in np.mgrid[0:H - win + 1, 0:W - win + 1])
    ref = np.add(out[0], shifts[0])
    for sy, sx in shifts[1:]:
        ok = lattice.allows(cy + sy - ref[0], cx + sx - ref[1])
        if not ok.any():
            return None
        far = ok.copy()
        for py, px in out:
            far &= np.maximum(np.abs(cy - py), np.abs(cx - px)) >= step
        pick = np.flatnonzero(far if far.any() else ok)
        c = score[cy[pick] + win // 2, cx[pick] + win // 2] * (1.0 + rng.random(pick.size))
        i = pick[int(np.argmin(c))]
        out.append((int(cy[i]), int(cx[i])))
    return out


def _set_lattice(ex, tile: int, period: bool):
    """The exemplar's lattice when the set keeps its period (None: no lattice, or ``period`` off).

    Tiles are laid a tile apart, so the lattice must hold ``(tile, 0)`` and ``(0, tile)``; where
    it does not, the period cannot be kept across tiles and a warning names the tiles that can.
    """
    lattice = find_lattice(ex) if period else None
    if lattice is None or lattice.b2 is None:
        return None
    if lattice.wraps(tile, tile):
        return lattice
    largest = (min(ex.shape[:2]) - 2) * 2 // 3
    fits = [t for t in range(MIN_TILE, largest + 1, 4) if lattice.wraps(t, t)]
    hint = (f"a {{tile}} of {min(fits, key=lambda t: (abs(t - tile), t))} keeps them" if fits
            else "no {tile} this exemplar allows keeps them")
    warn(InputWarning("tile", f"{{tile=}} holds no whole number of the exemplar's periods: its courses jog at "
                              f"the tile edges; {hint}", {"tile": tile}))
    return None


def _window_count(shape, tile) -> int:
    win = required_side(tile)
    step = max(1, tile // 4)
    if shape[0] < win or shape[1] < win:
        return 0
    return ((shape[0] - win) // step + 1) * ((shape[1] - win) // step + 1)


def _offsets(kind, code, anchors, tile) -> np.ndarray:
    """Exemplar coordinates of tile pixel (0, 0) for each of the four slot sources."""
    T = tile
    if kind == "edge":
        hz, vt = anchors["h"], anchors["v"]
        n, e, s, w = code
        return np.array([hz[n], (vt[e][0], vt[e][1] - T), (hz[s][0] - T, hz[s][1]), vt[w]], np.int64)
    k = anchors["k"]
    nw, ne, se, sw = code
    return np.array([k[nw], (k[ne][0], k[ne][1] - T), (k[se][0] - T, k[se][1] - T),
                     (k[sw][0] - T, k[sw][1])], np.int64)


def _domains(kind, tile) -> np.ndarray:
    """(4, T, T) where each slot source may be used (its half or quadrant, plus m)."""
    T, m = tile, _geometry(tile)["m"]
    yy, xx = np.mgrid[0:T, 0:T]
    top, bottom = yy < T // 2 + m, yy >= T // 2 - m
    left, right = xx < T // 2 + m, xx >= T // 2 - m
    if kind == "edge":
        return np.stack([top, right, bottom, left])
    return np.stack([top & left, top & right, bottom & right, bottom & left])


def _edge_ramps(tile, depth, limit) -> np.ndarray:
    """Forced region of each edge source (4, T, T): below its profile, tapering to the corners."""
    T = tile
    yy, xx = np.mgrid[0:T, 0:T]
    taper_x = np.minimum((xx + 1) // 2, (T - xx) // 2)
    taper_y = np.minimum((yy + 1) // 2, (T - yy) // 2)
    taper = np.stack([taper_x, taper_y, taper_x, taper_y])
    return depth < np.minimum(limit, taper)


# -- cuts ------------------------------------------------------------------------------------


def _gather(ex, offsets, shape) -> np.ndarray:
    """(L, h, w, C) images of each source over a grid of ``shape`` (clamped at the exemplar)."""
    H, W = ex.shape[:2]
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    r = np.clip(offsets[:, 0, None, None] + yy, 0, H - 1)
    c = np.clip(offsets[:, 1, None, None] + xx, 0, W - 1)
    return ex[r, c]


def _label_distances(imgs) -> np.ndarray:
    """``D[a, b, y, x]`` = |I_a - I_b| at every pixel (L2 over channels; float32, symmetric, 0 on
    the diagonal): the seam costs gather from it."""
    L = imgs.shape[0]
    D = np.zeros((L, L) + imgs.shape[1:3], np.float32)
    for a in range(L):
        for b in range(a + 1, L):
            d = imgs[a] - imgs[b]
            D[a, b] = D[b, a] = np.sqrt((d * d).sum(axis=-1))
    return D


def _edges(shape):
    h, w = shape
    yy, xx = np.mgrid[0:h, 0:w]
    right = (yy[:, :-1].ravel(), xx[:, :-1].ravel(), yy[:, 1:].ravel(), xx[:, 1:].ravel())
    down = (yy[:-1, :].ravel(), xx[:-1, :].ravel(), yy[1:, :].ravel(), xx[1:, :].ravel())
    return [np.concatenate(a) for a in zip(right, down)]


def _seam_energy(imgs, labels, edges) -> np.ndarray:
    """Kwatra's cost M(p, q) of every neighbour edge, 0 where both share a label."""
    py, px, qy, qx = edges
    lp, lq = labels[py, px], labels[qy, qx]
    D = _label_distances(imgs)
    cost = D[lp, lq, py, px] + D[lp, lq, qy, qx]
    return np.where(lp == lq, 0.0, cost)


def _alpha_expansion(imgs, allowed, labels, order, cycles=2) -> np.ndarray:
    """Minimise the total seam cost over the labelings that keep to ``allowed``.

    Each move lets every pixel that may take label alpha switch to it, by one
    minimum cut; the cost is a metric (sum of two norms), so each move's graph
    is representable and the energy never increases.
    """
    labels = labels.copy()
    h, w = labels.shape
    edges = _edges((h, w))
    py, px, qy, qx = edges
    # Every pair of labels' colour distance per pixel, once: each move gathers its costs from it
    # instead of gathering and differencing the label images again (7 of a 3-colour set's 11 s).
    D = _label_distances(imgs)
    for _ in range(cycles):
        changed = False
        for alpha in order:
            var = allowed[alpha] & (labels != alpha)
            if not var.any():
                continue
            # Only the edges with a pixel free to switch enter the move (in their order).
            vp, vq = var[py, px], var[qy, qx]
            rel = vp | vq
            vp, vq = vp[rel], vq[rel]
            ey, ex_, fy, fx = py[rel], px[rel], qy[rel], qx[rel]
            lp, lq = labels[ey, ex_], labels[fy, fx]
            a = np.where(lp == lq, 0.0, D[lp, lq, ey, ex_] + D[lp, lq, fy, fx])
            b = D[lp, alpha, ey, ex_] + D[lp, alpha, fy, fx]  # p keeps, q -> alpha
            c = D[alpha, lq, ey, ex_] + D[alpha, lq, fy, fx]  # p -> alpha, q keeps
            b = np.where(lp == alpha, 0.0, b)
            c = np.where(lq == alpha, 0.0, c)
            ids = np.full((h, w), -1, np.int64)
            ids[var] = np.arange(int(var.sum()))
            u1 = np.zeros(int(var.sum()))
            both = vp & vq
            # E(xp, xq) = A + (C - A) xp - C xq + (B + C - A) (1 - xp) xq (with D = 0).
            np.add.at(u1, ids[ey[both], ex_[both]], (c - a)[both])
            np.add.at(u1, ids[fy[both], fx[both]], -c[both])
            only_p = vp & ~vq
            np.add.at(u1, ids[ey[only_p], ex_[only_p]], (c - a)[only_p])
            only_q = vq & ~vp
            np.add.at(u1, ids[fy[only_q], fx[only_q]], (b - a)[only_q])
            pair = np.maximum(b + c - a, 0.0)[both]
            cut = synth.mincut.min_cut(
                u1.size, ids[ey[both], ex_[both]], ids[fy[both], fx[both]], pair, np.zeros_like(pair),
                np.maximum(u1, 0.0), np.maximum(-u1, 0.0))
            switch = cut.labels.astype(bool)
            if switch.any():
                ys, xs = np.nonzero(var)
                labels[ys[switch], xs[switch]] = alpha
                changed = True
        if not changed:
            break
    return labels


def _quilt_band(imgs, labels, new, forced, band, side) -> np.ndarray:
    """One quilting step: ``new`` (label map) replaces ``labels`` on its side of a boundary cut.

    ``band`` is the number of rows (columns) from the ``side`` ("top", "bottom",
    "left", "right") that the cut runs through. Pixels forced to the new label
    end on the new side, pixels forced to the old one on the old side.
    """
    flip = {"top": lambda a: a, "bottom": lambda a: a[::-1], "left": lambda a: np.swapaxes(a, 0, 1),
            "right": lambda a: np.swapaxes(a, 0, 1)[::-1]}[side]
    lab = flip(labels)[:band]
    nw = flip(new)[:band]
    fo = flip(forced)[:band]
    im = np.moveaxis(flip(np.moveaxis(imgs, 0, 2)), 2, 0)[:, :band]  # (L, band, n, C) in the flipped frame
    rows, cols = np.mgrid[0:band, 0:lab.shape[1]]
    d = im[nw, rows, cols] - im[lab, rows, cols]
    err = (d * d).sum(axis=-1).astype(np.float64)
    need_new = (fo >= 0) & (fo == nw) & (fo != lab)
    need_old = (fo >= 0) & (fo == lab) & (fo != nw)
    lo = np.where(need_new.any(axis=0), band - 1 - np.argmax(need_new[::-1], axis=0), 0)
    hi = np.where(need_old.any(axis=0), np.argmax(need_old, axis=0) - 1, band - 1)
    bad = (rows < lo) | (rows > hi)
    # A surcharge, not +inf: where the forced pixels leave no path (lo above hi in a column, or
    # steeper than one row per column) the cut still exists, through the fewest of them, and they
    # win afterwards (_quilt_tile). An infinite cost left the cut's table without a finite entry
    # and its backtrack off the band: a traceback for every corner set cut by quilting from a
    # 512 px photo.
    err[bad] += _FORCED_COST
    path, _ = synth.boundary_cut.min_error_cut(err.T)
    take = rows <= path[None, :]
    out = flip(labels.copy())
    out[:band][take] = nw[take]
    # flip is its own inverse for top/bottom, not for left/right: undo explicitly.
    if side == "left":
        return np.swapaxes(out, 0, 1)
    if side == "right":
        return np.swapaxes(out[::-1], 0, 1)
    return out if side == "top" else out[::-1]


# -- shared strips of corner tiles ------------------------------------------------------------


def _corner_strip(ex, ka, kb, tile, half, method, vertical: bool) -> np.ndarray:
    """The labels (0 = corner a, 1 = corner b) of the band of half-width ``half`` straddling one edge.

    Horizontal edge: rows -half..half-1 around the edge, columns 0..T-1 from
    corner a (x = 0) to corner b (x = T); vertical: the transpose. Both tiles
    that share the edge read their half of it, so they agree pixel for pixel.
    """
    T, m = tile, _geometry(tile)["m"]
    if vertical:
        offs = np.array([(ka[0], ka[1] - half), (kb[0] - T, kb[1] - half)], np.int64)
        imgs = _gather(ex, offs, (T, 2 * half))
        along = np.mgrid[0:T, 0:2 * half][0]
    else:
        offs = np.array([(ka[0] - half, ka[1]), (kb[0] - half, kb[1] - T)], np.int64)
        imgs = _gather(ex, offs, (2 * half, T))
        along = np.mgrid[0:2 * half, 0:T][1]
    lo, hi = T // 2 - m, T // 2 + m
    if method == "graphcut":
        allowed = np.stack([along < hi, along >= lo])
        init = (along >= T // 2).astype(np.int64)
        return _alpha_expansion(imgs, allowed, init, [1, 0], cycles=1)
    d = imgs[0] - imgs[1]
    err = (d * d).sum(axis=-1).astype(np.float64)
    if vertical:
        err = err.T
    path, _ = synth.boundary_cut.min_error_cut(err[:, lo:hi])
    cols = np.arange(T)[None, :]
    lab = (cols >= (path + lo)[:, None]).astype(np.int64)
    return lab.T if vertical else lab


# -- the set ---------------------------------------------------------------------------------


def _check(ex_shape, tile, colors, kind, method):
    kind = check_choice(kind, "kind", KINDS)
    method = check_choice(method, "method", METHODS)
    tile = check_int(tile, "tile", low=MIN_TILE)
    if tile % 4:
        raise ParameterError("tile", f"{{tile}} must be a multiple of 4, got {tile}")
    have = _window_count(ex_shape, tile)
    per_colour = 2 if kind == "edge" else 1
    if colors is None:  # the default: COLORS where the exemplar holds their windows, else two
        colors = COLORS if have >= per_colour * COLORS else 2
    colors = check_int(colors, "colors", low=2, high=MAX_COLORS)
    H, W = ex_shape
    need = required_side(tile)
    if min(H, W) < required_side(MIN_TILE) + MIN_TILE // 4:
        raise ParameterError(
            "exemplar", f"the exemplar is {W}x{H}, too small for a tile set: it needs at least "
                        f"{required_side(MIN_TILE) + MIN_TILE // 4} px per side")
    if min(H, W) < need:
        largest = max(MIN_TILE, ((min(H, W) - 2) * 2 // 3) // 4 * 4)
        raise ParameterError(
            "tile", f"{{tile=}} is larger than a {W}x{H} exemplar allows: each shared source is a "
                    f"{need}x{need} window (1.5 tiles + 2 px); use a {{tile}} of {largest} or less",
            {"tile": tile})
    shared = per_colour * colors
    if have < shared:
        raise ParameterError(
            "exemplar", f"the {W}x{H} exemplar is too small for {'an' if kind == 'edge' else 'a'} {kind} set of "
                        f"{colors} colours with "
                        f"{tile} px tiles: it holds {have} distinct {need}x{need} source windows (a quarter "
                        f"tile apart) and the set needs {shared}; use a larger exemplar, a smaller tile or "
                        "fewer colours")
    return tile, colors, kind, method


def wang_tiles(exemplar, tile: int = TILE, *, colors: int | None = None, kind: str = "corner", method: str = "graphcut",
               period: bool = True, seed=None, channel_axis: int | None = -1,
               progress: bool = False) -> WangTiles:
    """Build a complete Wang (edge) or corner tile set from an exemplar.

    Parameters
    ----------
    exemplar : ndarray (H, W) or (H, W, C), float in [0, 1]
        At least :func:`required_side` (1.5 ``tile`` + 2) pixels per side.
    tile : int
        Tile side in pixels, a multiple of 4, at least 16.
    colors : int, optional
        Colours per edge (corner), 2 to 4; the set has ``colors ** 4`` tiles
        (every colouring), so any layout of colours has its tile. By default
        three (81 tiles; at two, 16, the tile grid shows on most exemplars
        shrunk), or two where the exemplar holds too few distinct source
        windows for three (a 256 px exemplar's edge set of 128 px tiles).
    kind : {"corner", "edge"}
        Coloured corners (Lagae & Dutré; the default), which match along
        whole edges, corners included, or coloured edges (Cohen et al.), whose
        four tiles at a lattice corner bring four sources together there.
    method : {"graphcut", "quilting"}
        Seams inside a tile: alpha-expansion graph cuts or minimum error
        boundary cuts.
    period : bool
        Keep a regular exemplar's period (brick courses, blocks): when its
        autocorrelation has a lattice (:func:`synth.steps.period.find_lattice`)
        that holds the tile, every source is placed at a lattice translation of
        the others, so no cut jogs the courses; a tile that is no whole number of
        periods gets a warning naming one that is. An exemplar without a period
        (grass, gravel, bark) gives the same set either way.
    seed : int, Generator or None
        Source windows and centre candidates.
    channel_axis : int or None
    progress : bool
        A progress bar on stderr (only when it is a terminal).

    Returns
    -------
    WangTiles
        ``codes`` (K, 4) and one :class:`SynthesisResult` per tile, whose
        ``source`` holds the exemplar pixel of every tile pixel; tiles sharing
        an edge colour have identical pixels along that edge's source.

    Raises
    ------
    ParameterError
        ``colors`` < 2, a tile larger than the exemplar allows, an exemplar
        too small for the set's distinct sources.

    References
    ----------
    M. F. Cohen, J. Shade, S. Hiller, O. Deussen, "Wang Tiles for Image and
    Texture Generation", SIGGRAPH 2003. A. Lagae, P. Dutré, "An Alternative for
    Wang Tiles: Colored Edges versus Colored Corners", ACM TOG 25(4), 2006.
    V. Kwatra et al., "Graphcut Textures", SIGGRAPH 2003. A. A. Efros,
    W. T. Freeman, "Image Quilting for Texture Synthesis and Transfer",
    SIGGRAPH 2001.

    Examples
    --------
    >>> import numpy as np, synth
    >>> ex = np.random.default_rng(0).random((64, 64), dtype=np.float32)
    >>> ts = synth.wang_tiles(ex, tile=16, kind="corner", seed=0)
    >>> len(ts.tiles), ts.tiles[0].image.shape, int((ts.sources() < 0).sum())
    (81, (16, 16), 0)
    """
    t0 = time.perf_counter()
    ex, was_2d = as_image(exemplar, channel_axis=channel_axis)
    T, colors, kind, method = _check(ex.shape[:2], tile, colors, kind, method)
    rng = make_rng(seed)
    geo = _geometry(T)
    m = geo["m"]
    win = required_side(T)
    anchor = 1 + T // 2 + m  # from a window's corner to the edge line / lattice corner inside it
    lattice = _set_lattice(ex, T, period)
    side_off = 1 + m  # edge tiles: the T columns (rows) of an edge source, centred in its window
    shifts = ([(anchor, side_off)] * colors + [(side_off, anchor)] * colors if kind == "edge"
              else [(anchor, anchor)] * colors)
    count = (2 if kind == "edge" else 1) * colors
    windows = _shared_windows(ex, T, count, rng, lattice, shifts)
    if windows is None:
        warn(InputWarning("exemplar", f"the exemplar is too small to place every shared source in phase "
                                      f"with its period {lattice.b1}, {lattice.b2}: its courses may jog "
                                      "at the tile edges; try a smaller {tile}"))
        lattice = None
        windows = _shared_windows(ex, T, count, rng)
    if kind == "edge":
        anchors = {"h": [(y + anchor, x + side_off) for y, x in windows[:colors]],
                   "v": [(y + side_off, x + anchor) for y, x in windows[colors:]]}
    else:
        anchors = {"k": [(y + anchor, x + anchor) for y, x in windows]}
    codes = tile_codes(colors)
    domains = _domains(kind, T)
    yy, xx = np.mgrid[0:T, 0:T]

    strips = {}
    if kind == "corner":
        half = geo["half"]
        for a, b in itertools.product(range(colors), repeat=2):
            ka, kb = anchors["k"][a], anchors["k"][b]
            # A horizontal edge runs from its west corner a to its east corner b, a
            # vertical one from its north corner a to its south corner b.
            strips["h", a, b] = _corner_strip(ex, ka, kb, T, half, method, vertical=False)
            strips["v", a, b] = _corner_strip(ex, ka, kb, T, half, method, vertical=True)

    tiles = []
    used_centres: list[tuple[int, int]] = []
    bar = progress_bar(len(codes), f"wang {kind} tiles", progress)
    try:
        for code in codes:
            offs = _offsets(kind, code, anchors, T)
            depth, limit = _side_depths(T, _profiles(rng, T))
            centre = (depth >= limit + geo["w"]).all(axis=0)
            band = int(limit.max()) + geo["w"]
            forced = np.full((T, T), -1, np.int64)
            deep = None  # quilting: the shared labels through the whole cut band
            if kind == "edge":
                for s, ramp in enumerate(_edge_ramps(T, depth, limit)):
                    forced[ramp] = s
                init = np.argmin(depth, axis=0)
            else:
                nw, ne, se, sw = (int(c) for c in code)
                full = _corner_ring(strips, nw, ne, se, sw, T)
                ring = (depth < limit).any(axis=0)
                forced[ring] = full[ring]
                deep = full
                init = np.where(yy < T // 2, np.where(xx < T // 2, 0, 1), np.where(xx < T // 2, 3, 2))
                init = np.where(full >= 0, full, init)
            init = np.where(forced >= 0, forced, init)
            cpos = _pick_centre(ex, offs, init, centre, forced, T, rng, used_centres, lattice)
            used_centres.append(cpos)
            offs = np.vstack([offs, np.array([cpos], np.int64)])
            forced[centre] = _CENTRE
            imgs = _gather(ex, offs, (T, T))
            if method == "graphcut":
                allowed = np.concatenate([domains, np.ones((1, T, T), bool)])
                allowed[:, forced >= 0] = False
                fy, fx = np.nonzero(forced >= 0)
                allowed[forced[fy, fx], fy, fx] = True
                labels = np.where(forced >= 0, forced, init)
                order = list(rng.permutation(5))
                # No unary pull towards the centre source: one (a quarter of the median
                # colour distance per shared pixel) lowered the lattice peak (concrete,
                # 256 px tiles: 0.19 -> 0.13) but straightened the cuts along the forced
                # band into a grid that shows at 1:1.
                labels = _alpha_expansion(imgs, allowed, labels, order)
            else:
                labels = _quilt_tile(imgs, forced, kind, deep, band, T)
            tiles.append(_tile_result(ex, was_2d, channel_axis, imgs, offs, labels, kind, code,
                                      method, T, colors, seed))
            bar.update(1)
    finally:
        bar.close()
    total = float(sum(t.diagnostics["seam_cost"] for t in tiles))
    params = {"tile": T, "colors": colors, "kind": kind, "method": method, "period": bool(period),
              "seed": seed_record(seed)}
    diag = {"windows": [list(w) for w in windows], "window_side": win, "lattice": lattice_record(lattice),
            "anchors": {key: [list(a) for a in v] for key, v in anchors.items()},
            "centres": [list(c) for c in used_centres], "seam_cost": total,
            "forced_depth": [geo["lo"], geo["hi"]], "cut_band": geo["w"], "margin": m, "blended": 0}
    return WangTiles(kind, colors, T, codes, tiles, method, params, diag, time.perf_counter() - t0)


def _corner_ring(strips, nw, ne, se, sw, T) -> np.ndarray:
    """Labels a tile takes from its four shared strips (-1 outside them)."""
    full = np.full((T, T), -1, np.int64)
    top = strips["h", nw, ne]
    half = top.shape[0] // 2
    full[:half] = np.where(strips["h", nw, ne][half:] == 0, 0, 1)
    full[T - half:] = np.where(strips["h", sw, se][:half] == 0, 3, 2)
    left = np.where(strips["v", nw, sw][:, half:] == 0, 0, 3)
    right = np.where(strips["v", ne, se][:, :half] == 0, 1, 2)
    for cols, lab in ((slice(0, half), left), (slice(T - half, T), right)):
        block = full[:, cols]
        # In the corner squares both strips are their corner's source alone.
        block[:] = np.where(block >= 0, block, lab)
    return full


def _pick_centre(ex, offs, init, centre, forced, T, rng, used, lattice=None) -> tuple[int, int]:
    """The centre window that best continues the shared sources around it.

    Masked SSD against every exemplar window (Kwatra et al.'s matching, by
    correlations), over the free ring where the centre meets the shared
    sources; one at random among those within ``1 + CENTRE_TOLERANCE`` of the
    best (the error tolerance of Efros & Freeman), away from centres already
    used so that no two tiles repeat an interior. Brick, 256 px tiles: 24
    random candidates left broken courses at most cuts; the search aligns them.
    With a ``lattice``, only windows in phase with the shared sources are candidates.
    """
    from ..steps.placement import masked_ssd_sum

    gy, gx = np.mgrid[0:T, 0:T]
    ref = _gather(ex, offs, (T, T))[np.clip(init, 0, 3), gy, gx].astype(np.float32)
    mask = (~centre & (forced < 0)).astype(np.float32)
    e32 = np.ascontiguousarray(ex, np.float32)
    cost = masked_ssd_sum(e32, np.ascontiguousarray((e32 * e32).sum(-1)), ref, mask)
    phase = None if lattice is None else lattice.allows_grid(-int(offs[0, 0]), -int(offs[0, 1]), cost.shape)
    if phase is not None:
        cost[~phase] = np.inf
    for uy, ux in used:
        cost[max(0, uy - T // 4):uy + T // 4, max(0, ux - T // 4):ux + T // 4] = np.inf
    if not np.isfinite(cost).any():  # a small exemplar: every window near a used one
        cost = np.nan_to_num(cost, posinf=0.0)
        if phase is not None:
            cost[~phase] = np.inf
    best = float(cost.min())
    ys, xs = np.nonzero(cost <= best * (1 + CENTRE_TOLERANCE) + 1e-9)
    i = int(rng.integers(len(ys)))
    return int(ys[i]), int(xs[i])


def _quilt_tile(imgs, forced, kind, deep, band, T) -> np.ndarray:
    """Quilting: the centre source everywhere, then each side's sources cut in along that side."""
    labels = np.full((T, T), _CENTRE, np.int64)
    if kind == "edge":
        news = [np.full((T, T), s, np.int64) for s in range(4)]
    else:
        news = [np.where(deep >= 0, deep, _CENTRE)] * 4
    for s, side in zip((0, 2, 3, 1), ("top", "bottom", "left", "right")):
        labels = _quilt_band(imgs, labels, news[s], forced, band, side)
    # A cut with no finite path cannot honour every forced pixel; they win.
    return np.where(forced >= 0, forced, labels)


def _tile_result(ex, was_2d, channel_axis, imgs, offs, labels, kind, code, method, T, colors, seed):
    ys, xs = np.mgrid[0:T, 0:T]
    image = imgs[labels, ys, xs]
    src = (offs[labels] + np.stack([ys, xs], -1)).astype(np.int32)
    seam = np.zeros((T, T, 2), np.float32)
    edges = _edges((T, T))
    cost = _seam_energy(imgs, labels, edges).astype(np.float32)
    n_right = T * (T - 1)
    seam[:, :-1, 0] = cost[:n_right].reshape(T, T - 1)
    seam[:-1, :, 1] = cost[n_right:].reshape(T - 1, T)
    names = [*SIDES[kind], "centre"]
    used = np.bincount(labels.ravel(), minlength=5)
    diag = {
        "colors": dict(zip(SIDES[kind], (int(c) for c in code))),
        "seam_cost": float(cost.sum()),
        "sources": {names[i]: [int(offs[i, 0]), int(offs[i, 1])] for i in range(5)},
        "share": {names[i]: float(used[i] / labels.size) for i in range(5)},
        "blended": 0,
    }
    params = {"tile": T, "colors": colors, "kind": kind, "method": method, "seed": seed_record(seed)}
    return SynthesisResult(restore_layout(image.astype(np.float32), was_2d, channel_axis), src,
                           f"wang-{kind}-{method}", params, diag, seam)
