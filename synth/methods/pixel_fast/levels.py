"""Pixel-fast's exemplar levels: the Gaussian pyramid, the appearance-space vectors
compared at each level, and each level's search tables (:class:`_Level`; several
exemplars' views, :class:`_Views`)."""
from __future__ import annotations

import functools

import cv2
import numpy as np

from .appearance import appearance_space, projected_neighbourhoods
from .codes import Codes
from .search import _full_search, _similarity_sets

#: PCA dimensions used for the similarity-set search (a k-d tree is fast only in
#: few dimensions; the leading components carry most of the variance).
_SEARCH_DIMS = 8
#: Appearance-space dimensions (Lefebvre & Hoppe 2006: PCA of 5x5 colour
#: neighbourhoods); 0 compares raw colours.
_APP_DIMS = 8
#: A level whose float32 search tables (about 128 bytes per exemplar pixel) would
#: exceed both ``_COMPACT_MIN`` bytes and ``_COMPACT_TABLES`` bytes per output pixel
#: keeps its compared vectors and projected features as int8 codes (see
#: ``_compact_tables``): a 1024 px exemplar's finest level is 128 MB in float32,
#: as much as everything else of a 1024x1024 output.
_COMPACT_TABLES = 16
_COMPACT_MIN = 1 << 24
#: Floats per exemplar pixel of a level's projected features (``pca_dims``' default),
#: for ``_compact_tables``' size estimate.
_SEARCH_TABLE_DIMS = 24


def _pyramid(ex: np.ndarray, levels: int) -> list[np.ndarray]:
    """Gaussian pyramid, finest first (cv2.pyrDown, any channel count)."""
    pyr = [ex]
    for _ in range(levels - 1):
        cur = pyr[-1]
        down = np.stack(
            [cv2.pyrDown(np.ascontiguousarray(cur[..., c])) for c in range(cur.shape[2])],
            axis=-1,
        )
        pyr.append(down.astype(np.float32))
    return pyr


def _compact_tables(lh: int, lw: int, oh: int, ow: int) -> bool:
    """Whether a level with a ``lh x lw`` exemplar and an ``oh x ow`` output keeps
    its tables as int8 codes (``_COMPACT_TABLES``, ``_COMPACT_MIN``): for the
    default compared length, a 400 px or larger exemplar at up to 2.5x its side.
    Not where the level runs the full search (a tiny output), which reads the
    tables whole."""
    nbytes = lh * lw * 4 * (_SEARCH_TABLE_DIMS + (_APP_DIMS or 3))
    return nbytes > max(_COMPACT_MIN, _COMPACT_TABLES * oh * ow) and not _full_search(lh, lw, oh, ow)


class _Level:
    """Precomputed data of one exemplar level.

    ``ex`` holds the colours (what is copied and what the match error is
    measured on); ``app`` the per-pixel vectors whose neighbourhoods are
    compared, the appearance-space exemplar (default: the colours themselves).
    """

    def __init__(self, ex: np.ndarray, window: int, k: int, dims: int,
                 app: np.ndarray | Codes | None = None):
        app = ex if app is None else app
        self.ex = ex
        self.h, self.w, self.c = ex.shape
        self.window = window
        # Vectors given as int8 codes (:mod:`.codes`; k = 1 only) make a compact
        # level: its projected features are codes too, 32 of 128 bytes per
        # exemplar pixel; rows are decoded to float32 as they are gathered, so only
        # the stored values' rounding differs (a step of 1/127 of twice a column's
        # sampled range). The features are the projections of the decoded
        # vectors, the ones the output's neighbourhoods are gathered from.
        compact = isinstance(app, Codes)
        if compact and k != 1:
            raise ValueError("int8 vectors need k = 1")
        self.compact = compact
        if compact:
            self.flat = app
            self.mu, self.axes, self.kept, self.feat = projected_neighbourhoods(
                self.flat.q.reshape(self.h, self.w, -1), window, dims, dtype=np.int8,
                scale=self.flat.scale, chunk=1 << 12)
        else:
            self.flat = np.ascontiguousarray(app.reshape(self.h * self.w, -1), dtype=np.float32)
            self.mu, self.axes, self.kept, self.feat = projected_neighbourhoods(
                self.flat.reshape(self.h, self.w, -1), window, dims)
        self.mu_proj = self.mu @ self.axes
        # The output's neighbourhoods of codes are projected with the scales in the
        # axes (a multiply per gathered value fewer: a sixth of a pass).
        self.nb_axes = (np.tile(self.flat.scale, window * window)[:, None] * self.axes
                        if compact else self.axes)
        # k = 1: each set is the location itself, and a candidate is its own index
        # (no table: 8 bytes per exemplar pixel).
        self.sets = None if k == 1 else _similarity_sets(
            self.feat[:, :_SEARCH_DIMS], (self.h, self.w), k, max(window // 2, 1)
        )
        if compact:
            # A candidate's features are its own row of the codes, and its
            # distances are taken from the decoded rows (no norms: 4 bytes per
            # exemplar pixel).
            self.set_feat, self.set_norm = self.feat, None
        else:
            # (N, k, d); with k = 1 each set is the location itself, so a view, not a copy.
            self.set_feat = self.feat[:, None, :] if k == 1 else np.ascontiguousarray(self.feat[self.sets])
            self.set_norm = np.einsum("nkd,nkd->nk", self.set_feat, self.set_feat)
        # Similarity-set alternatives (not the shifted neighbour source itself).
        self.penal = np.tile((np.arange(k) > 0).astype(np.float32), 9)
        offs = np.arange(window) - window // 2
        self.offsets = [(int(dy), int(dx)) for dy in offs for dx in offs]
        self.k = 1 if self.sets is None else int(self.sets.shape[1])

    @functools.cached_property
    def feat_norm(self) -> np.ndarray:
        """Squared norms of ``feat``, for the full search (built where a level runs one)."""
        return np.einsum("nd,nd->n", self.feat, self.feat)

    def drop_tables(self) -> None:
        """Free the search tables (about 30 floats per exemplar pixel), keeping what
        the match error and the diagnostics read (colours, window, offsets)."""
        for name in ("flat", "feat", "sets", "feat_norm", "set_feat", "set_norm", "nb_axes"):
            setattr(self, name, None)


#: Several exemplars: the lowest factor on a lagging view's candidate distances
#: (see ``_Views.penalty``).
_VIEW_FLOOR = 0.25


class _Views:
    """Several exemplars packed into one atlas (``exemplar_groups``): the view of
    every exemplar location at every level, and each view's target share.

    Parameters
    ----------
    groups : ndarray of int, (h, w)
        The view of each finest-level atlas pixel (-1: none).
    ex_shapes : list of (int, int)
        Exemplar level shapes, coarse to fine.
    valid_levels : list of ndarray of bool, optional
        Per level, the locations that may be copied
        (:class:`~synth.methods.pixel_fast.masks.PixelConstraints`); a coarse
        location takes the view of its top-left finest pixel, which an allowed
        location shares with all of its pixels (the padding between views is
        hidden).
    """

    def __init__(self, groups: np.ndarray, ex_shapes, valid_levels=None):
        g0 = np.asarray(groups)
        h, w = g0.shape
        self.n = int(g0.max()) + 1 if g0.size else 0
        self.levels = []
        for li, (lh, lw) in enumerate(ex_shapes):
            s = 1 << (len(ex_shapes) - 1 - li)
            gl = g0[np.minimum(np.arange(lh) * s, h - 1)][:, np.minimum(np.arange(lw) * s, w - 1)]
            if valid_levels is not None:
                gl = np.where(valid_levels[li], gl, -1)
            self.levels.append(np.ascontiguousarray(gl, np.int32))
        fine = self.levels[-1]
        area = np.bincount(fine[fine >= 0], minlength=self.n).astype(np.float64)
        self.target = area / max(area.sum(), 1.0)

    def shares(self, S: np.ndarray, li: int) -> np.ndarray:
        """Each view's share of the output pixels of coordinate map ``S`` at level ``li``."""
        g = self.levels[li][S[..., 0], S[..., 1]]
        return np.bincount(g[g >= 0], minlength=self.n) / max(g.size, 1)

    def penalty(self, S: np.ndarray, li: int) -> np.ndarray:
        """(h*w,) term added to the occurrence penalty at level ``li``: a view holding
        the ratio ``r < 1`` of its target share has its locations' candidate
        distances scaled by ``max(r, _VIEW_FLOOR)``; views at or above their share
        are left as they are.

        The correction's candidates are coherent ones, so a view whose
        neighbourhoods match the others' a little worse loses every seam and
        shrinks pass after pass (issue 24: one of four 256 px concrete views kept
        2-5 % of a 512 px output). Favouring the lagging view in proportion to its
        lag, as graph cut and quilting draw placements by their views' deficits
        (:class:`synth.steps.placement.ExemplarGroups`), stops that: 17.8-22.5 %
        for that view on seeds 1-6, patch coherence within the seeds' spread
        (``benchmarks/bench_exemplars.py``). Measured and rejected there: half
        this strength (a view left at 5 %), a penalty on the views ahead (times
        ``1 + 3 (r - 1)`` still left one at 9 %), scaling both ways (balanced,
        coherence 6 % worse), and starting the coarsest level from verbatim
        blocks of views drawn in proportion (a view at 0 %: the correction, not
        the start, washes it out).
        """
        r = self.shares(S, li) / np.maximum(self.target, 1e-12)
        t = np.maximum(np.minimum(r, 1.0), _VIEW_FLOOR) - 1.0
        g = self.levels[li].ravel()
        return np.where(g >= 0, t[np.maximum(g, 0)], 0.0).astype(np.float32)


def _level_features(pyr: list[np.ndarray]) -> list[np.ndarray]:
    """Per level (same order as ``pyr``, coarse to fine), the vectors whose
    neighbourhoods the correction compares.

    The finest level's appearance-space transform, downsampled with the colour
    pyramid's filter: a coarse level then still sees fine structure (a thin
    groove, a grid bar) as a feature, where its own blurred colours have lost
    it. Transforming each level's own colours instead was measured worse on
    every structured exemplar of the benchmark (completeness up to 2x the
    peer's). ``_APP_DIMS == 0`` compares colours.
    """
    if _APP_DIMS <= 0:
        return list(pyr)
    out = [appearance_space(pyr[-1], dims=_APP_DIMS)]
    for p in pyr[-2::-1]:
        cur = out[-1]
        down = np.stack([cv2.pyrDown(np.ascontiguousarray(cur[..., c]))
                         for c in range(cur.shape[2])], axis=-1)
        out.append(np.ascontiguousarray(down[: p.shape[0], : p.shape[1]], dtype=np.float32))
    return out[::-1]


def _compared_len(window: int, C: int) -> int:
    """Length of a compared neighbourhood: window**2 appearance-space vectors."""
    return window * window * (min(_APP_DIMS, 25 * C) if _APP_DIMS > 0 else C)
