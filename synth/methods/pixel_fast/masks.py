"""Exemplar masks and hole filling for pixel-fast synthesis.

Pixel-fast keeps a map of exemplar coordinates per pyramid level. Masks enter it
at four places, all here so the method's core stays one job:

* *validity per level*: a coarse exemplar pixel may be a source only when all of
  its 2x2 children may (:func:`synth.steps.masks.shrink_valid`), so upsampling a valid
  coordinate lands on valid pixels; candidates (coherent shifts, similarity
  sets) that point at an invalid pixel are dropped, and jitter that would move a
  coordinate onto one is undone;
* *the coarsest level*: random coordinates are drawn among the valid pixels;
  for hole filling the hole is filled there by exact Efros-Leung from the known
  pixels (a few hundred pixels), because coherence from a known neighbour
  points at the hole pixel itself (the image is its own exemplar) and random
  coordinates would give the hole nothing to grow from;
* *fixed pixels*: in hole filling, known pixels are their own coordinates at
  every level, and only hole pixels are corrected;
* *features*: hidden and hole pixels get a smooth continuation of their
  surroundings (:func:`synth.steps.masks.smooth_fill`) before the pyramid is built,
  so neither blurring nor neighbourhood features see their contents.
"""
from __future__ import annotations

import numpy as np

from ...steps.masks import shrink_valid

__all__ = ["PixelConstraints", "hole_levels"]

#: The hole's depth (largest distance to a known pixel) kept at the coarsest level.
_HOLE_DEPTH = 6
#: Most comparisons (hole pixels x known pixels at the coarsest level) of the
#: exact fill there before a long, thin hole starts one level coarser.
_EXACT_WORK = 1e8


def hole_levels(hole: np.ndarray) -> int:
    """Most pyramid levels at which the hole stays ``_HOLE_DEPTH`` pixels deep (>= 1),
    or half that where the exact fill of the coarsest level would be large.

    The coarsest level is filled exactly and only refined above it: a start
    where the hole is a few pixels deep leaves the structure to the exact fill
    and the known pixels. On 400 px photos this chose 4 levels for an 18 % blob
    and 3 for a 50 px seamless band, better joined than one level more or less.

    The exact fill compares every hole pixel of the coarsest level with every
    known one, so a long, thin hole (shallow, yet as many pixels as a blob)
    made it most of the fill's time: issue 24's 18 % Z-shaped stroke on a
    400 px photo (23 px deep at its corners) started at 200 px, 7200 hole
    pixels against 33,000 known (1.1 of 3.2 CPU seconds). While that product
    exceeds ``_EXACT_WORK`` and the hole stays ``_HOLE_DEPTH / 2`` deep, one
    more level is added (the stroke then starts at 100 px, 5.8 px deep). On
    that stroke (benchmarks/bench_holes.py --quick, docs/holes.md) the bark's
    cracks then run through the fill instead of a smeared band along it
    (contrast 0.77 -> 0.86, edge ratio 0.95 -> 1.11; the peer 0.86 / 1.73).
    The blob and the band above stay below the budget (about 1e6 and 2e7;
    the default band, an eighth of the side, about 5e7 at any size) and keep
    their levels; thinner bands start one level coarser (16 px on 400 px:
    10.9 -> 2.2 CPU s, wrap seam ratio 1.38 -> 0.96).
    """
    import cv2

    depth = float(cv2.distanceTransform(hole.astype(np.uint8), cv2.DIST_L2, 5).max())
    levels = 1
    while depth / 2 ** levels >= _HOLE_DEPTH:
        levels += 1
    n_hole = float(np.count_nonzero(hole))
    work = n_hole * (hole.size - n_hole)  # at the finest level; / 16 per level
    while work / 16.0 ** (levels - 1) > _EXACT_WORK and depth / 2 ** levels >= _HOLE_DEPTH / 2:
        levels += 1
    return levels


#: Valid rows per k-d tree of :meth:`PixelConstraints.alias`.
_ALIAS_BLOCK = 1 << 18


def _first_far(tree, idx, queries, ys, xs, w: int, r: int, kq: int):
    """Per query pixel ``(ys, xs)``, the nearest of ``tree``'s points (the exemplar
    pixels ``idx``) outside its vicinity (Chebyshev distance > ``r``) among its
    ``kq`` nearest: (distance, pixel), inf where none is.

    The first far neighbour is usually among the nearest few: ask for more only
    where it is not (a 400 px photo's hole border: 1.9 s for every border pixel's
    kq = 122 neighbours at once)."""
    dist = np.full(len(ys), np.inf)
    pick = np.zeros(len(ys), np.int64)
    todo = np.arange(len(ys))
    k = min(kq, 8)
    while todo.size:
        d, nn = tree.query(queries[todo], k=k)
        d, nn = d.reshape(todo.size, k), nn.reshape(todo.size, k)
        cand = idx[np.minimum(nn, len(idx) - 1)]
        far = (np.isfinite(d) & ((np.abs(cand // w - ys[todo, None]) > r)
                                 | (np.abs(cand % w - xs[todo, None]) > r)))
        first = np.argmax(far, axis=1)
        rows = np.arange(todo.size)
        hit = far[rows, first]
        dist[todo[hit]] = d[rows, first][hit]
        pick[todo[hit]] = cand[rows, first][hit]
        if k == kq:
            break
        todo, k = todo[~hit], min(kq, 4 * k)
    return dist, pick


class PixelConstraints:
    """Per-level masks of a pixel-fast run, coarse to fine.

    Parameters
    ----------
    valid : ndarray of bool, (h, w)
        Finest-level pixels that may be copied.
    ex_shapes : list of (int, int)
        Exemplar level shapes, coarse to fine.
    known : ndarray of bool, (h, w), optional
        Hole filling: the known pixels (output and exemplar are the same image).
    """

    def __init__(self, valid, ex_shapes, known=None):
        self.valid = [valid]
        self.known = None if known is None else [known]
        for shape in ex_shapes[-2::-1]:
            self.valid.append(shrink_valid(self.valid[-1], shape))
            if self.known is not None:
                self.known.append(shrink_valid(self.known[-1], shape))
        self.valid.reverse()
        if self.known is not None:
            self.known.reverse()

    @staticmethod
    def usable_levels(valid, levels: int, minimum: int = 4) -> int:
        """The most levels (at most ``levels``) whose coarsest validity map keeps
        ``minimum`` valid pixels (fewer where the finest has fewer)."""
        need = min(minimum, int(valid.sum()))
        cur, n = valid, 1
        while n < levels:
            nxt = shrink_valid(cur, ((cur.shape[0] + 1) // 2, (cur.shape[1] + 1) // 2))
            if nxt.sum() < need:
                break
            cur, n = nxt, n + 1
        return n

    def valid_flat(self, li: int) -> np.ndarray:
        return self.valid[li].ravel()

    def free(self, li: int):
        """Output pixels a correction may change at level ``li`` (None: all)."""
        return None if self.known is None else ~self.known[li]

    def fix(self, li: int, S: np.ndarray) -> None:
        """Known pixels are their own coordinates (in place)."""
        if self.known is None:
            return
        known = self.known[li]
        # Broadcast rows and columns: no int64 index arrays of the known pixels (13 MB at 1024).
        np.copyto(S[..., 0], np.arange(known.shape[0])[:, None], where=known, casting="unsafe")
        np.copyto(S[..., 1], np.arange(known.shape[1])[None, :], where=known, casting="unsafe")

    def init(self, li, exl, oh, ow, window, tileable, rng) -> np.ndarray:
        """Coordinates of the coarsest level: random valid ones; hole filling
        fills the hole by exact Efros-Leung where a window fits the known pixels."""
        vy, vx = np.nonzero(self.valid[li])
        pick = rng.integers(0, len(vy), size=(oh, ow))
        S = np.stack([vy[pick], vx[pick]], axis=-1).astype(np.int32)
        if self.known is None:
            return S
        self.fix(li, S)
        known = self.known[li]
        if known.all():
            return S
        from ...detect import detectors
        from ..efros_leung.core import efros_leung

        hidden = known & ~self.valid[li]
        for w in range(min(window, 5) | 1, 0, -2):
            try:
                # Only its provenance is used: the detectors judge the finished
                # fill (on a 400 px photo they cost more than this whole level).
                with detectors(False):
                    res = efros_leung(
                        exl, None, mask=~known, exemplar_mask=hidden if hidden.any() else None,
                        window=w, seed=int(rng.integers(1 << 31)), tileable=tileable, blend="none",
                    )
            except ValueError:
                continue  # no window fits the known pixels at this size
            hole = ~known
            S[hole] = res.source[hole]
            break
        return S

    def in_phase(self, li: int, S: np.ndarray, lattice, tileable: bool) -> None:
        """Move each hole pixel's coordinate of the coarsest level to the nearest one whose offset
        (coordinate minus position) is a point of ``lattice`` (the level's, a
        :class:`~synth.steps.period.PhaseTable`'s): the known pixels' phase, whose offset is 0.

        The exact Efros-Leung start knows no period, and the level's correction keeps the phase
        only where a candidate has it: inside a hole most had none (stone_wall's 256 px map with
        a blob: 0.96 of the fill's cut edges out of phase). A pixel whose nearest in-phase
        coordinates are all outside the exemplar or hidden keeps its own; in place.
        """
        if self.known is None:
            return
        hole = ~self.known[li]
        if not hole.any():
            return
        valid = self.valid[li]
        h, w = valid.shape
        yy, xx = np.nonzero(hole)
        oy = S[yy, xx, 0].astype(np.float64) - yy
        ox = S[yy, xx, 1].astype(np.float64) - xx
        best = np.full(yy.size, np.inf)
        new = S[yy, xx].copy()
        for py, px in lattice.points_near(oy, ox):
            ty, tx = (yy + py).astype(np.int64), (xx + px).astype(np.int64)
            if tileable:
                ty, tx = ty % h, tx % w
            inside = (ty >= 0) & (ty < h) & (tx >= 0) & (tx < w)
            ok = inside.copy()
            ok[inside] = valid[ty[inside], tx[inside]]
            dist = (py - oy) ** 2 + (px - ox) ** 2
            take = ok & (dist < best)
            best[take] = dist[take]
            new[take, 0], new[take, 1] = ty[take], tx[take]
        S[yy, xx] = new

    def alias(self, li: int, feat, window: int):
        """Stand-in coordinates of the known pixels touching the hole, or None.

        A known pixel is its own coordinate, so the coherent candidate it offers
        its hole neighbour (``S[q] - d``) is the hole pixel itself, never valid:
        the hole's border would get candidates only from inside the hole. Each
        known pixel touching the hole therefore offers, instead, the valid pixel
        outside its own vicinity whose neighbourhood feature is nearest to its own
        (a k = 2 similarity set, searched for these pixels only). ``feat(idx)``:
        the level's search features of exemplar pixels ``idx``.
        """
        if self.known is None:
            return None
        import cv2
        from scipy.spatial import cKDTree

        known = self.known[li]
        hole = (~known).astype(np.uint8)
        ring = known & (cv2.dilate(hole, np.ones((3, 3), np.uint8)) > 0)
        if not ring.any():
            return None
        h, w = known.shape
        vidx = np.flatnonzero(self.valid[li])
        if len(vidx) < 2:
            return None
        ys, xs = np.nonzero(ring)
        r = max(window // 2, 1)
        kq = int(min(len(vidx), (2 * r + 1) ** 2 + 1))
        queries = np.asarray(feat(ys * w + xs), np.float64)
        # One k-d tree per block of valid rows, in the float64 the tree keeps: the
        # nearest far neighbour of all is the nearest of the blocks' own (ties go
        # to the earlier block). A tree of a whole 1024 px level and its points
        # were 77 MB of a fill's peak; a block's (256k rows) are about 24.
        best = np.full(len(ys), np.inf)
        pick = np.zeros(len(ys), np.int64)
        for b0 in range(0, len(vidx), _ALIAS_BLOCK):
            part = vidx[b0:b0 + _ALIAS_BLOCK]
            tree = cKDTree(np.asarray(feat(part), np.float64))
            d, c = _first_far(tree, part, queries, ys, xs, w, r, int(min(kq, len(part))))
            del tree
            closer = d < best
            best[closer], pick[closer] = d[closer], c[closer]
        ok = np.isfinite(best)
        coords = np.zeros((h, w, 2), np.int32)
        where = np.zeros((h, w), bool)
        coords[ys[ok], xs[ok], 0] = pick[ok] // w
        coords[ys[ok], xs[ok], 1] = pick[ok] % w
        where[ys[ok], xs[ok]] = True
        return coords, where

    def upsampled(self, li: int, up: np.ndarray, jittered: np.ndarray) -> np.ndarray:
        """``jittered`` with moves onto invalid pixels undone and known pixels fixed."""
        ok = self.valid[li][jittered[..., 0], jittered[..., 1]]
        out = np.where(ok[..., None], jittered, up).astype(np.int32, copy=False)
        self.fix(li, out)
        return out
