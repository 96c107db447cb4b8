"""Fast multiresolution pixel synthesis with (k-)coherence, parallel and vectorised.

The output is a map of exemplar coordinates (the provenance map) refined coarse to fine over a
Gaussian pyramid (Lefebvre & Hoppe 2005): block start at the coarsest level, coordinate
upsampling, jitter, then correction passes in 2x2 sub-passes whose candidates are the neighbours'
coherent sources (Ashikhmin), their similarity sets (k-coherence, Tong et al.) and, at the coarse
levels, a full search, compared on PCA-reduced appearance-space neighbourhoods (Lefebvre & Hoppe
2006) with an occurrence penalty (Kaspar et al. 2015). Every output pixel is a bit-exact copy:
``image == exemplar[source]``. How each step works, why, and how the defaults were chosen:
``docs/pixel_fast.md``.
"""
from __future__ import annotations

import functools
import os

import cv2
import numpy as np

from texcore.blas import single_thread_blas, use_one_blas_thread, worker_threads
from texcore.memory import check_memory, release_freed
from texcore.params import ParameterError, largest_odd
from texcore.progress import progress_bar

from ..._method import Job, Output, run_method
from .masks import PixelConstraints, hole_levels
from .appearance import appearance_space, projected_neighbourhoods, window_view
from ...steps.masks import smooth_fill, valid_sources
from ...steps.period import PhaseTable, find_lattice, lattice_record
from ...result import SynthesisResult
from ...steps.seams import seam_costs_from_source
from ...spec import PIXEL_FAST

__all__ = ["pixel_fast"]

#: The coarsest exemplar level keeps at least this many pixels per side, so the
#: random initialisation has enough distinct neighbourhoods to organise.
_MIN_COARSE_SIDE = 12
#: Pixels scored per vectorised step; bounds the candidate-feature buffer (and so
#: the peak memory: 1 << 15 held 380 B per output pixel at 1024, 1 << 12 230, at
#: the same speed).
_CHUNK = 1 << 12
#: Pixels whose candidates are scored at once within a chunk (see ``_chunk_best``).
_ROWS = 1 << 12
#: Fewest pixels of a sub-pass worth splitting over threads.
_SPLIT_MIN = 4096
#: Interleaving of the parallel subpasses (2x2 subsets).
_SUB = 2
#: PCA dimensions used for the similarity-set search (a k-d tree is fast only in
#: few dimensions; the leading components carry most of the variance).
_SEARCH_DIMS = 8
#: Appearance-space dimensions (Lefebvre & Hoppe 2006: PCA of 5x5 colour
#: neighbourhoods); 0 compares raw colours.
_APP_DIMS = 8
#: Weight of the occurrence penalty at the coarse levels (relative distance
#: increase per unit of over-use); see ``_occurrence_penalty``.
_OCCURRENCE = 0.3
#: Side of the coarsest level's initial verbatim blocks, as a fraction of the
#: coarsest exemplar side; see ``_initial_map``.
_INIT_BLOCK = 0.25
#: Levels where (exemplar pixels x output pixels) is at most this many pairs
#: search every exemplar location for every pixel, not only the coherent
#: candidates; see ``_exhaustive_best``. 0 turns it off. At 2**26 pairs a
#: pass costs about as much as a coherence pass at the finest level.
_EXHAUSTIVE_PAIRS = 1 << 26
#: A level whose float32 search tables (about 128 bytes per exemplar pixel) would
#: exceed both ``_HALF_MIN`` bytes and ``_HALF_TABLES`` bytes per output pixel keeps
#: its projected features (96 of them) in float16 (see ``_half_tables``): a 1024 px
#: exemplar's finest level is 128 MB, as much as everything else of a 1024x1024
#: output.
_HALF_TABLES = 16
_HALF_MIN = 1 << 24
#: Floats per exemplar pixel of a level's projected features (``pca_dims``' default),
#: for ``_half_tables``' size estimate.
_SEARCH_TABLE_DIMS = 24
#: Coherence bias of the full search's alternatives: their distance is
#: multiplied by ``1 + _FULL_BIAS`` (Hertzmann's kappa), so a coherent candidate
#: wins unless the best location elsewhere is that many times closer.
_FULL_BIAS = 2.0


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


def _half_tables(lh: int, lw: int, oh: int, ow: int) -> bool:
    """Whether a level with a ``lh x lw`` exemplar and an ``oh x ow`` output keeps
    its tables in float16 (``_HALF_TABLES``, ``_HALF_MIN``): for the default
    compared length, a 400 px or larger exemplar at up to 2.5x its side. Not
    where the level runs the full search (a tiny output), which reads the
    tables whole."""
    nbytes = lh * lw * 4 * (_SEARCH_TABLE_DIMS + (_APP_DIMS or 3))
    return nbytes > max(_HALF_MIN, _HALF_TABLES * oh * ow) and not _full_search(lh, lw, oh, ow)


def _as_float32(a: np.ndarray) -> np.ndarray:
    """``a`` in float32: float16 tables' rows, converted exactly by OpenCV (SIMD;
    NumPy's ``astype`` is ten times slower here, a tenth of a pass)."""
    if a.dtype == np.float32:
        return a
    if a.size == 0:
        return a.astype(np.float32)
    rows = np.ascontiguousarray(a).reshape(-1, a.shape[-1])
    return cv2.multiply(rows, 1.0, dtype=cv2.CV_32F).reshape(a.shape)


def _similarity_sets(feat: np.ndarray, shape, k: int, exclude: int) -> np.ndarray:
    """(h*w, k) linear exemplar indices: each location itself, then its ``k - 1``
    nearest neighbourhoods in feature space lying outside its own vicinity
    (Chebyshev distance > ``exclude``). Where the exemplar is too small to offer
    enough such locations the set is padded with the location itself."""
    h, w = shape
    n = h * w
    sets = np.repeat(np.arange(n, dtype=np.int64)[:, None], k, axis=1)
    if k == 1 or n == 1:
        return sets
    vicinity = (2 * exclude + 1) ** 2
    kq = min(n, k - 1 + vicinity)
    # Exact search in the reduced space; the tree is deterministic. Imported here:
    # SciPy costs ~35 MB of RSS, and the default (k = 1) never needs it.
    from scipy.spatial import cKDTree

    _, nn = cKDTree(feat.astype(np.float64)).query(feat.astype(np.float64), k=kq)
    nn = nn.reshape(n, kq)
    own = np.arange(n)
    far = (np.abs(nn // w - (own // w)[:, None]) > exclude) | (
        np.abs(nn % w - (own % w)[:, None]) > exclude
    )
    # Stable sort keeps the distance order among the far neighbours.
    order = np.argsort(~far, axis=1, kind="stable")[:, : k - 1]
    picked = np.take_along_axis(nn, order, axis=1)
    ok = np.take_along_axis(far, order, axis=1)
    sets[:, 1:] = np.where(ok, picked, own[:, None])
    return sets


def _linear_sources(pad: np.ndarray, lev: _Level) -> np.ndarray:
    """The padded map's sources as flat exemplar indices, raveled: int32 where they
    fit (the same values at half the size of int64)."""
    lin = pad[..., 0].astype(np.int32 if lev.h * lev.w < 2**31 else np.int64)
    lin *= lev.w
    lin += pad[..., 1]
    return lin.ravel()


def _padded_coords(S: np.ndarray, R: int, shape, tileable: bool) -> np.ndarray:
    """Coordinate map padded by ``R`` pixels on each side.

    Toroidal output wraps. Otherwise the padding continues each border pixel's
    copy (its coordinate plus the offset past the edge, clamped to the
    exemplar), so border pixels are judged on a plausible, not an arbitrary,
    neighbourhood.
    """
    if tileable:
        return np.pad(S, ((R, R), (R, R), (0, 0)), mode="wrap")
    oh, ow = S.shape[:2]
    pad = np.pad(S, ((R, R), (R, R), (0, 0)), mode="edge")
    yy = np.arange(-R, oh + R)
    xx = np.arange(-R, ow + R)
    pad[..., 0] += (yy - np.clip(yy, 0, oh - 1))[:, None].astype(np.int32)
    pad[..., 1] += (xx - np.clip(xx, 0, ow - 1))[None, :].astype(np.int32)
    pad[..., 0] = np.clip(pad[..., 0], 0, shape[0] - 1)
    pad[..., 1] = np.clip(pad[..., 1], 0, shape[1] - 1)
    return pad


class _Level:
    """Precomputed data of one exemplar level.

    ``ex`` holds the colours (what is copied and what the match error is
    measured on); ``app`` the per-pixel vectors whose neighbourhoods are
    compared, the appearance-space exemplar (default: the colours themselves).
    """

    def __init__(self, ex: np.ndarray, window: int, k: int, dims: int,
                 app: np.ndarray | None = None, half: bool = False):
        app = ex if app is None else app
        self.ex = ex
        self.h, self.w, self.c = ex.shape
        self.window = window
        # ``half`` (k = 1 only): the projected features in float16, 48 of 128 bytes
        # per exemplar pixel fewer; rows are converted back exactly (_as_float32)
        # as they are gathered, so only the stored values' rounding differs (a
        # relative 2**-11). The compared vectors stay float32: converting their
        # gathered neighbourhoods (49 rows per pixel) cost a tenth of a pass.
        half = half and k == 1
        self.flat = np.ascontiguousarray(app.reshape(self.h * self.w, -1), dtype=np.float32)
        self.mu, self.axes, self.kept, self.feat = projected_neighbourhoods(
            np.ascontiguousarray(app, dtype=np.float32), window, dims,
            **({"dtype": np.float16, "chunk": 1 << 12} if half else {}))
        self.mu_proj = self.mu @ self.axes
        # k = 1: each set is the location itself, and a candidate is its own index
        # (no table: 8 bytes per exemplar pixel).
        self.sets = None if k == 1 else _similarity_sets(
            self.feat[:, :_SEARCH_DIMS], (self.h, self.w), k, max(window // 2, 1)
        )
        # (N, k, d); with k = 1 each set is the location itself, so a view, not a copy.
        self.set_feat = self.feat[:, None, :] if k == 1 else np.ascontiguousarray(self.feat[self.sets])
        if half:
            # The norms of the values the distances will see (converted rows).
            self.set_norm = np.empty((self.h * self.w, 1), np.float32)
            for r0 in range(0, len(self.feat), 1 << 16):
                f = _as_float32(self.feat[r0:r0 + (1 << 16)])
                self.set_norm[r0:r0 + len(f), 0] = np.einsum("nd,nd->n", f, f)
        else:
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
        for name in ("flat", "feat", "sets", "feat_norm", "set_feat", "set_norm"):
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


def _occurrence_penalty(S: np.ndarray, lev: _Level, weight: float) -> np.ndarray | None:
    """(h*w,) candidate penalty from how often the output uses each exemplar
    location (Kaspar et al.'s occurrence map); a candidate's distance is
    multiplied by ``1 + penalty``.

    Uses are counted over each location's window (a copied pixel brings its
    neighbourhood along), divided by the count a perfectly even use would give;
    the penalty is ``weight * ratio``, so an over-used location costs more than
    an under-used one and rare content is not washed out by the texture's
    dominant mode, while candidates that match exactly stay tied.
    """
    if weight <= 0:
        return None
    n = lev.h * lev.w
    counts = np.bincount((S[..., 0].astype(np.int64) * lev.w + S[..., 1]).ravel(),
                         minlength=n).astype(np.float32).reshape(lev.h, lev.w)
    win = lev.window
    counts = cv2.blur(counts, (win, win), borderType=cv2.BORDER_REFLECT)
    expected = S.shape[0] * S.shape[1] / n
    return (np.float32(weight / expected) * counts).ravel()


def _broken_map(pad: np.ndarray, R: int, window: int, sy: int = 0, sx: int = 0,
                step: int = 1) -> np.ndarray:
    """Bool map of the pixels ``(sy + step*i, sx + step*j)``: True where the
    pixel's window is not one verbatim copy.

    A window is one copy (S[p + d] == S[p] + d for every d in it) exactly when
    every horizontally and vertically adjacent pair inside it continues the copy,
    so counting broken pairs with box sums over the padded map decides it for all
    pixels at once. Unbroken pixels are fixed points of a correction pass (their
    source matches their neighbourhood exactly, at distance 0) and are skipped.
    """
    r = window // 2
    ph, pw = pad.shape[:2]

    def integral(horizontal):
        # bh[y+1, x+1]: pair (y, x)-(y, x+1) broken; bv[y+1, x+1]: pair (y, x)-(y+1, x).
        # Integral images in place, in int32: a sum past 2**31 (outputs over ~32k px a
        # side) wraps, but every box sum below is a small count and comes out exact
        # in the same modular arithmetic. One at a time: each is output-sized.
        ii = np.zeros((ph + 1, pw + 1), np.int32)
        if horizontal:
            ii[1:, 1:-1] = (pad[:, 1:, 0] != pad[:, :-1, 0]) | (pad[:, 1:, 1] != pad[:, :-1, 1] + 1)
        else:
            ii[1:-1, 1:] = (pad[1:, :, 0] != pad[:-1, :, 0] + 1) | (pad[1:, :, 1] != pad[:-1, :, 1])
        np.cumsum(ii, axis=0, out=ii)
        np.cumsum(ii, axis=1, out=ii)
        return ii

    oh, ow = ph - 2 * R, pw - 2 * R
    ny, nx = len(range(sy, oh, step)), len(range(sx, ow, step))

    def box(ii, y0, y1, x0, x1):  # pair-map sum over rows [y+y0, y+y1), cols [x+x0, x+x1)
        rows = lambda o: slice(R + sy + o, R + sy + o + step * ny, step)  # noqa: E731
        cols = lambda o: slice(R + sx + o, R + sx + o + step * nx, step)  # noqa: E731
        return (ii[rows(y1), cols(x1)] - ii[rows(y0), cols(x1)]
                - ii[rows(y1), cols(x0)] + ii[rows(y0), cols(x0)])

    # Horizontal pairs with left pixel at rows y-r..y+r, cols x-r..x+r-1.
    n = box(integral(True), -r, r + 1, -r, r)
    # Vertical pairs with top pixel at rows y-r..y+r-1, cols x-r..x+r.
    n += box(integral(False), -r, r, -r, r + 1)
    return n > 0


def _gather_nb(lin_flat: np.ndarray, base: np.ndarray, lev: _Level, pw: int,
               table: np.ndarray | None = None) -> np.ndarray:
    """(m, window*window*D) output neighbourhoods, (dy, dx, channel) order, of the
    pixels at flat padded positions ``base``: rows of ``table`` (default the
    level's compared vectors ``lev.flat``) at the sources around each pixel."""
    # int32 positions where the padded map's size allows (half the index buffer).
    it = np.int32 if len(lin_flat) < 2**31 else np.int64
    offs = np.array([dy * pw + dx for dy, dx in lev.offsets], it)
    idx = np.take(lin_flat, base.astype(it)[:, None] + offs[None, :])
    return np.take(lev.flat if table is None else table, idx, axis=0).reshape(len(base), -1)


def _full_search(lh: int, lw: int, oh: int, ow: int) -> bool:
    """Whether a level with a ``lh x lw`` exemplar and ``oh x ow`` output
    searches every exemplar location (``_EXHAUSTIVE_PAIRS``): the coarse levels,
    where the pairs are few; for a 128 px exemplar -> 512 the two coarsest, for
    400 -> 1024 the three coarsest."""
    return 0 < lh * lw * oh * ow <= _EXHAUSTIVE_PAIRS


def _exhaustive_best(fc: np.ndarray, lev: _Level, occ: np.ndarray | None,
                     dist: np.ndarray, cand: np.ndarray, phase=None) -> np.ndarray:
    """Best candidate among the coherent ones (``cand`` with distances ``dist``)
    and *every* exemplar location, for output features ``fc``; both pay the
    occurrence penalty ``occ`` (the coherent ones already in ``dist``). Returns
    linear exemplar indices.

    Coherent candidates can only continue a neighbour's copy, so where two
    copies meet with content that neither continues (a cut through a blob of a
    rare colour, the straight edge of a coarsest-level block), no candidate
    fixes the seam and it survives to the finest level. A full search finds the
    exemplar's own transition. Its alternatives pay the coherence bias
    ``1 + _FULL_BIAS`` so that continuing a copy wins unless the location
    elsewhere is clearly better (a weaker bias of 1 cost coherence on the
    structured exemplars of the benchmark: more, shorter copies).

    ``phase`` (a :class:`synth.steps.period.PhaseTable`, the anchor offset and
    the pixels' (y, x)): only the locations whose offset keeps the period are
    searched (``dist`` is already restricted to the in-phase coherent ones).
    """
    m = len(fc)
    allf = lev.feat
    norm = lev.feat_norm
    step = max(1, (1 << 22) // max(len(allf), 1))
    out = np.empty(m, np.int64)
    cols = None
    if phase is not None:
        table, (ay, ax), py, px = phase
        n_y, n_x = table.table.shape
        cls = ((py + ay) % n_y) * n_x + (px + ax) % n_x
        ey, ex = np.arange(lev.h), np.arange(lev.w)
        # The in-phase locations depend on the pixel's position modulo the axis
        # periods only: one (h, w) lookup per such class, and each class is
        # searched against its own locations (a 1/det share of the exemplar).
        cols = {int(c): np.flatnonzero(table.table[(ey - c // n_x) % n_y][:, (ex - c % n_x) % n_x])
                for c in np.unique(cls)}
    for c0 in range(0, m, step):
        sl = slice(c0, c0 + step)
        groups = [(slice(None), None)] if cols is None else [
            (np.flatnonzero(cls[sl] == c), cols[c]) for c in np.unique(cls[sl]).tolist()]
        a = np.empty(len(fc[sl]), np.int64)
        best_all = np.empty(len(fc[sl]), np.result_type(fc, allf))
        for rows, where in groups:
            f = fc[sl][rows]
            loc = allf if where is None else allf[where]
            d = f @ loc.T
            d *= -2
            d += (norm if where is None else norm[where])[None, :]
            d += np.einsum("nd,nd->n", f, f)[:, None]
            np.maximum(d, 0, out=d)
            d *= 1 + _FULL_BIAS
            if occ is not None:
                d *= 1 + (occ if where is None else occ[where])[None, :]
            arg = d.argmin(axis=1)
            best_all[rows] = d[np.arange(len(f)), arg]
            a[rows] = arg if where is None else where[arg]
        ac = dist[sl].argmin(axis=1)
        n = len(ac)
        best_coh = dist[sl][np.arange(n), ac]
        out[sl] = np.where(best_coh <= best_all, cand[sl][np.arange(n), ac], a)
    return out


_POOL: list = []




def _tick(bar, shown, done: int, n: int) -> None:
    """Advance ``bar`` to ``done / n`` of the current subset's units (``shown``, see :func:`_correct`)."""
    target = shown[0] + (shown[1] - shown[0]) * done // n
    if bar is not None and target > shown[2]:
        bar.update(target - shown[2])
        shown[2] = target


def _tick_chunk(bar, shown, n: int, sl: slice) -> None:
    _tick(bar, shown, sl.stop, n)


def _map_chunks(work, n: int, done=None) -> None:
    """``work(slice)`` over ``n`` pixels in chunks of at most ``_CHUNK``, split over
    threads (:func:`texcore.blas.set_threads`; up to 2, each on one BLAS thread). Every pixel's candidates
    read the coordinates as they were before the pass and each chunk writes its
    own slice, so the result does not depend on the split or the scheduling.
    ``done(slice)``: called in the calling thread after each chunk, in order
    (the progress bar)."""
    parts = worker_threads(None, 2) if n >= _SPLIT_MIN else 1
    size = min(_CHUNK, -(-n // parts))
    chunks = [slice(c0, min(c0 + size, n)) for c0 in range(0, n, size)]
    done = done or (lambda sl: None)
    if parts == 1 or len(chunks) == 1:
        for sl in chunks:
            work(sl)
            done(sl)
        return
    # One pool per process (a forked child cannot use its parent's threads).
    if not _POOL or _POOL[0][:2] != (parts, os.getpid()):
        from concurrent.futures import ThreadPoolExecutor

        _POOL[:] = [(parts, os.getpid(), ThreadPoolExecutor(parts, initializer=use_one_blas_thread))]
    for sl, f in [(sl, _POOL[0][2].submit(work, sl)) for sl in chunks]:
        f.result()
        done(sl)


def _coherent(base, lin_flat, alias_pad, lev, shifts):
    """Coherent candidates of the output pixels at padded linear positions
    ``base``: each 3x3 neighbour's source shifted back (linear exemplar index),
    and whether that shift leaves the exemplar (such a candidate has no source;
    clamping it instead would repeat the border column and grow streaks).
    ``lin_flat``: the padded map's linear sources (every one on the exemplar,
    so its row and column are exact)."""
    sh_off, sh_dy, sh_dx = shifts
    q = base[:, None] + sh_off[None, :]
    if alias_pad is None:
        qy, qx = np.divmod(np.take(lin_flat, q), lin_flat.dtype.type(lev.w))
    else:
        qy, qx = np.take(alias_pad[0], q), np.take(alias_pad[1], q)
    qy -= sh_dy
    qx -= sh_dx
    off = (qy < 0) | (qy >= lev.h) | (qx < 0) | (qx >= lev.w)
    coh = np.clip(qy, 0, lev.h - 1).astype(np.int64) * lev.w + np.clip(qx, 0, lev.w - 1)
    return coh, off


def _chunk_best(sl: slice, *, alias_pad, shifts, lin_flat, base, lev, pw, k, occ,
                valid, best, hits, S, yy, xx, kappa, exhaustive, phase=None) -> None:
    """Best candidate of the sub-pass pixels ``sl`` into ``best``, and into ``hits``
    (if given) whether it continues a neighbour's copy (the arrays of one sub-pass
    of :func:`_correct`; the candidates are built here, a chunk at a time, so
    their int64 buffers stay bounded at any output size).

    The neighbourhoods are projected for the whole chunk at once: BLAS rounds a
    row of a product differently with the number of rows, so the chunk sets the
    bytes of the output. The candidates are then scored ``_ROWS`` pixels at a
    time (row by row the same numbers), which bounds their buffers far below
    the chunk's; the full search keeps the whole chunk (its products too)."""
    fc_all = _gather_nb(lin_flat, base[sl], lev, pw) @ lev.axes - lev.mu_proj
    rows = len(fc_all) if exhaustive else _ROWS
    for r0 in range(0, len(fc_all), rows):
        fc = fc_all[r0:r0 + rows]
        sub = slice(sl.start + r0, sl.start + r0 + len(fc))
        c0 = sub.start
        cs, off_s = _coherent(base[sub], lin_flat, alias_pad, lev, shifts)
        m = len(cs)
        cand = cs if lev.sets is None else np.take(lev.sets, cs, axis=0).reshape(m, 9 * k)
        # |F - f|^2 = |F|^2 - 2 F.f + |f|^2.
        fs = _as_float32(np.take(lev.set_feat, cs, axis=0)).reshape(m, 9 * k, -1)
        dist = np.take(lev.set_norm, cs, axis=0).reshape(m, 9 * k)
        dist -= 2 * np.einsum("nkd,nd->nk", fs, fc)
        del fs
        dist += np.einsum("nd,nd->n", fc, fc)[:, None]
        np.maximum(dist, 0, out=dist)
        if kappa > 0 and k > 1:
            # Favour continuing a neighbour's copy (Hertzmann's kappa).
            dist *= 1 + kappa * lev.penal
        if occ is not None:
            dist *= 1 + np.take(occ, cand)
        dist[np.repeat(off_s, k, axis=1)] = np.inf
        if valid is not None:
            dist[~valid[cand]] = np.inf
        free_dist = None
        if phase is not None:
            # Candidates whose offset breaks the period are dropped; a pixel with
            # none in phase (a whole neighbourhood out of it) chooses as before.
            table, (ay, ax) = phase
            py, px = yy[sub, None] + ay, xx[sub, None] + ax
            free_dist = dist
            dist = np.where(table.allows(cand // lev.w - py, cand % lev.w - px), dist, np.inf)
        if exhaustive:
            best[sub] = _exhaustive_best(fc, lev, occ, dist, cand,
                                         None if phase is None else (table, (ay, ax), yy[sub], xx[sub]))
        else:
            arg = dist.argmin(axis=1)
            if free_dist is not None:
                none = np.isinf(dist[np.arange(m), arg])
                arg[none] = free_dist[none].argmin(axis=1)
            best[sub] = cand[np.arange(m), arg]
            if valid is not None:
                # No valid candidate: the pixel keeps its (valid) coordinate.
                stuck = c0 + np.flatnonzero(np.isinf(dist[np.arange(m), arg]))
                best[stuck] = S[yy[stuck], xx[stuck], 0].astype(np.int64) * lev.w \
                    + S[yy[stuck], xx[stuck], 1]
        if hits is not None:
            hits[sub] = ((cs == best[sub, None]) & ~off_s).any(axis=1)


def _correct(S, lev: _Level, tileable: bool, stats: dict | None, kappa: float,
             occurrence: float = 0.0, valid=None, free=None, alias=None,
             exhaustive: bool = False, phase=None, bar=None, view_occ=None):
    """One correction pass over all pixels, in 2x2 interleaved subsets (in place).

    ``occurrence`` weighs the occurrence penalty (:func:`_occurrence_penalty`).
    ``valid`` (bool per exemplar pixel, flat) drops candidates that point at
    pixels never to copy; ``free`` (bool output map) limits the pass to those
    pixels (hole filling); ``alias`` (a (coordinates, where) pair) replaces
    the coordinates that coherent candidates start from there. See
    :mod:`synth.methods.pixel_fast.masks`. ``exhaustive`` adds every exemplar location to
    the candidates (:func:`_exhaustive_best`). ``phase`` (a
    :class:`synth.steps.period.PhaseTable` and the anchor offset) keeps the
    candidates to the offsets in the anchor's phase. ``bar``: advanced by ``oh * ow``
    in all, as the subsets' chunks finish (a pass at 4096 takes many seconds).
    ``view_occ(S)``: a term added to the occurrence penalty, recomputed per subset
    (several exemplars, :meth:`_Views.penalty`).
    """
    oh, ow = S.shape[:2]
    R = max(lev.window // 2, 1)
    k = lev.k
    dirs = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    coherent_hits = 0.0
    shown = [0, 0, 0]  # the bar: this subset's first and end unit, units reported so far
    pw = ow + 2 * R
    shifts = (np.array([dy * pw + dx for dy, dx in dirs], np.int64),
              np.array([dy for dy, _ in dirs], np.int32), np.array([dx for _, dx in dirs], np.int32))
    for sy in range(_SUB):
        for sx in range(_SUB):
            pad = _padded_coords(S, R, (lev.h, lev.w), tileable)
            broken = _broken_map(pad, R, lev.window, sy, sx, _SUB)
            if free is not None:
                broken &= free[sy::_SUB, sx::_SUB]
            # Output pixels of this subset that need work, as (y, x).
            yy, xx = np.nonzero(broken)
            yy, xx = yy * _SUB + sy, xx * _SUB + sx
            coherent_hits += broken.size - len(yy)
            # The subset's share of the bar (the four subsets partition the
            # output), spread over the chunks that do its work.
            shown[0] = shown[1]
            shown[1] += broken.size
            if len(yy) == 0:
                _tick(bar, shown, 1, 1)
                del pad, broken
                continue
            occ = _occurrence_penalty(S, lev, occurrence)
            if view_occ is not None:
                t = view_occ(S)
                occ = t if occ is None else occ + t
            base = (yy + R).astype(np.int64) * pw + (xx + R)
            # The coherent candidates decode rows and columns from it (two
            # output-sized planes fewer).
            lin_flat = _linear_sources(pad, lev)
            del pad, broken
            alias_pad = None
            if alias is not None:
                apad = _padded_coords(np.where(alias[1][..., None], alias[0], S), R,
                                      (lev.h, lev.w), tileable)
                alias_pad = (apad[..., 0].ravel(), apad[..., 1].ravel())
            best = np.empty(len(yy), np.int64)
            hits = None if stats is None else np.empty(len(yy), bool)
            _map_chunks(functools.partial(
                _chunk_best, alias_pad=alias_pad, shifts=shifts,
                lin_flat=lin_flat, base=base, lev=lev, pw=pw, k=k, occ=occ, valid=valid, best=best,
                hits=hits, S=S, yy=yy, xx=xx, kappa=kappa, exhaustive=exhaustive, phase=phase), len(yy),
                done=None if bar is None else functools.partial(_tick_chunk, bar, shown, len(yy)))
            if hits is not None:
                coherent_hits += float(hits.sum())
            S[yy, xx, 0] = best // lev.w
            S[yy, xx, 1] = best % lev.w
            # Dropped before the next subset builds its own (output-sized, about
            # 20 MB at 1024: held across it, they stacked on its padded map).
            del lin_flat, alias_pad, base, best, hits, yy, xx, occ
    if stats is not None:
        stats["coherent_fraction"] = coherent_hits / (oh * ow)


def _match_error(S, lev: _Level, tileable: bool, bar=None) -> float:
    """Mean squared colour difference (per window pixel and channel) between each
    output neighbourhood and the exemplar neighbourhood of its source; pixels
    inside a verbatim copy contribute exactly 0 and are skipped. ``bar``:
    advanced by ``oh * ow`` in all, chunk by chunk."""
    R = max(lev.window // 2, 1)
    oh, ow = S.shape[:2]
    shown = [0, oh * ow, 0]
    pw = ow + 2 * R
    pad = _padded_coords(S, R, (lev.h, lev.w), tileable)
    yy, xx = np.nonzero(_broken_map(pad, R, lev.window))
    if len(yy) == 0:
        _tick(bar, shown, 1, 1)
        return 0.0
    lin_flat = _linear_sources(pad, lev)
    base = (yy + R).astype(np.int64) * pw + (xx + R)
    sy, sx = S[yy, xx, 0], S[yy, xx, 1]
    exemplar_nb = window_view(lev.ex, lev.window)  # padded once, gathered per chunk
    total = 0.0
    for c0 in range(0, len(base), _CHUNK):
        sl = slice(c0, c0 + _CHUNK)
        out = _gather_nb(lin_flat, base[sl], lev, pw, lev.ex.reshape(-1, lev.c))
        ref = exemplar_nb[sy[sl], sx[sl]].reshape(len(out), -1)
        total += float(np.square(out - ref, dtype=np.float64).sum())
        _tick(bar, shown, min(c0 + _CHUNK, len(base)), len(base))
    return total / (oh * ow * len(lev.offsets) * lev.c)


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


def _initial_map(oh: int, ow: int, lh: int, lw: int, rng, phase: PhaseTable | None = None) -> np.ndarray:
    """Coarsest-level coordinate map.

    ``_INIT_BLOCK == 0``: every pixel a uniformly random exemplar location.
    Otherwise the output is tiled by square blocks of side ``_INIT_BLOCK``
    times the exemplar side, each a verbatim copy from a random offset: the
    output then starts with the exemplar's own histogram and structure, where
    independent random pixels are pulled by the correction towards the
    texture's dominant mode (a rare colour washes out). With a ``phase`` (the
    exemplar's period at this level, :class:`synth.steps.period.PhaseTable`)
    each block's offset is moved to the nearest one in the first block's
    phase, so the blocks start with aligned courses.
    """
    if _INIT_BLOCK <= 0:
        return np.stack(
            [rng.integers(0, lh, size=(oh, ow)), rng.integers(0, lw, size=(oh, ow))], axis=-1,
        ).astype(np.int32)
    b = max(1, min(lh, lw, round(_INIT_BLOCK * min(lh, lw))))
    ny, nx = -(-oh // b), -(-ow // b)
    oy = rng.integers(0, lh - b + 1, size=(ny, nx))
    ox = rng.integers(0, lw - b + 1, size=(ny, nx))
    if phase is not None:
        py, px = np.mgrid[0:lh - b + 1, 0:lw - b + 1]
        for i in range(ny):
            for j in range(nx):
                ok = phase.allows(py - i * b - int(oy[0, 0]), px - j * b - int(ox[0, 0]))
                if ok.any():
                    d = np.maximum(np.abs(py - oy[i, j]), np.abs(px - ox[i, j]))
                    f = int(np.argmin(np.where(ok, d, d.max() + 1)))
                    oy[i, j], ox[i, j] = py.flat[f], px.flat[f]
    yy, xx = np.arange(oh), np.arange(ow)
    S = np.empty((oh, ow, 2), np.int32)
    S[..., 0] = oy[yy // b][:, xx // b] + (yy % b)[:, None]
    S[..., 1] = ox[yy // b][:, xx // b] + (xx % b)[None, :]
    return S


def _upsampled(S, oh, ow, lh, lw, jitter, rng, cons=None) -> np.ndarray:
    """The next finer level's coordinate map: child (2y + dy, 2x + dx) continues its
    parent's copy at 2 S + (dy, dx), a ``jitter`` share of the pixels moved by up
    to one pixel. ``cons``: (:class:`synth.methods.pixel_fast.masks.PixelConstraints`,
    level index)."""
    up = np.repeat(np.repeat(S, 2, axis=0), 2, axis=1)[:oh, :ow]
    up *= 2
    up[..., 0] += (np.arange(oh) % 2)[:, None].astype(np.int32)
    up[..., 1] += (np.arange(ow) % 2)[None, :].astype(np.int32)
    base = None if cons is None else np.stack(
        [np.clip(up[..., 0], 0, lh - 1), np.clip(up[..., 1], 0, lw - 1)], axis=-1)
    if jitter > 0:
        # The same draws as rng.random((oh, ow)) in one call (doubles come one
        # after another from the stream), without its float64 plane.
        moved = np.empty((oh, ow), bool)
        rows = max(1, (1 << 16) // max(ow, 1))
        for y0 in range(0, oh, rows):
            moved[y0:y0 + rows] = rng.random((min(rows, oh - y0), ow)) < jitter
        step = rng.integers(-1, 2, size=(oh, ow, 2))  # int64, in one call: the same draws
        step *= moved[..., None]
        del moved
        np.add(up, step, out=up, casting="unsafe")  # values -1..1: exact in int32
        del step
    up[..., 0] = np.clip(up[..., 0], 0, lh - 1)
    up[..., 1] = np.clip(up[..., 1], 0, lw - 1)
    if cons is not None:
        up = cons[0].upsampled(cons[1], base, up)
    return np.ascontiguousarray(up)


def _synthesize(pyr, shapes, window, k, passes, jitter, kappa, pca_dims, tileable, rng, bar,
                windows, level_passes, stats, cons=None, lattice=None, views=None):
    """The coarse-to-fine loop; returns the final coordinate map and finest level
    (its search tables dropped, :meth:`_Level.drop_tables`).

    ``cons`` (:class:`synth.methods.pixel_fast.masks.PixelConstraints`) carries exemplar
    masks and hole filling. ``lattice`` (:class:`synth.steps.period.Lattice`, of
    the finest level) keeps the exemplar's period at every level where it is
    whole pixels (the lattice divided by the level's scale is integral and not
    trivial): the coarsest level's blocks start in one phase, and each level's
    candidates keep the phase most of its pixels have (upsampling doubles an
    offset, so a phase kept at one level is kept at the next). ``views``
    (:class:`_Views`): several exemplars in one atlas, the lagging ones favoured
    at the coarse levels."""
    S = None
    lev = None
    # Float16 tables where they would be large (``_half_tables``); not with masks
    # or k > 1, which keep their own tables.
    halves = cons is None and k == 1
    feats = _level_features(pyr)
    for li, (exl, app, (oh, ow)) in enumerate(zip(pyr, feats, shapes)):
        lh, lw = exl.shape[:2]
        last = li == len(pyr) - 1
        # The coarser level's tables go before this level's are built: S carries
        # all it passes on, and its projection chunks would stack on them.
        lev = None
        fresh = S is None
        if not fresh:
            # Before this level's tables too: the upsampling's output-sized
            # temporaries were the peak of a 512 -> 1024 run on top of them.
            S = _upsampled(S, oh, ow, lh, lw, jitter, rng, None if cons is None else (cons, li))
            npass = passes
            release_freed()
        half = halves and _half_tables(lh, lw, oh, ow)
        lev = _Level(exl, largest_odd(min(window, lh, lw)), min(k, lh * lw), pca_dims, app, half)
        windows.append(lev.window)
        table = PhaseTable.of(lattice, 1 << (len(pyr) - 1 - li))
        if fresh and cons is not None:
            # Masks and holes start from their own valid coordinates.
            S = cons.init(li, exl, oh, ow, lev.window, tileable, rng)
            npass = passes + 2
        elif fresh:
            S = _initial_map(oh, ow, lh, lw, rng, table)
            npass = passes + 2
        level_passes.append(npass)
        valid = None if cons is None else cons.valid_flat(li)
        free = None if cons is None else cons.free(li)
        alias = None if cons is None else cons.alias(li, lev.feat[:, :_SEARCH_DIMS], lev.window)
        # The finest level only repairs seams between copies already placed;
        # balancing there cost coherence on the benchmark for no completeness.
        occ = 0.0 if last else _OCCURRENCE
        # Coarse levels also search the whole exemplar, where that is cheap
        # (masks keep their own candidate rules, synth.methods.pixel_fast.masks).
        full = cons is None and _full_search(lh, lw, oh, ow)
        phase = None
        if table is not None:
            yy, xx = np.ogrid[0:oh, 0:ow]
            phase = (table, table.anchor(S[..., 0] - yy, S[..., 1] - xx))
        # Several exemplars: the lagging views favoured where the occurrence
        # penalty applies (their shares are settled by the finest level).
        view_occ = None if views is None or last else functools.partial(views.penalty, li=li)
        for p in range(npass):
            _correct(S, lev, tileable, stats if (last and p == npass - 1) else None, kappa,
                     occurrence=occ, valid=valid, free=free, alias=alias, exhaustive=full, phase=phase,
                     bar=bar, view_occ=view_occ)
            release_freed()  # the pass's freed temporaries, before the next pass's
        feats[li] = None  # this level's vectors (held by ``app`` until the next level's)
    # The finest level's tables are the largest arrays of the run (a 1024 px
    # exemplar: 144 MB); the match error and the detectors that follow do not
    # read them.
    del feats, app, alias, valid
    lev.drop_tables()
    release_freed()
    return S, lev


def _verbatim_fraction(S, lev: _Level, tileable: bool) -> float:
    """Share of output pixels whose whole window is one verbatim copy."""
    R = max(lev.window // 2, 1)
    pad = _padded_coords(S, R, (lev.h, lev.w), tileable)
    return float(1.0 - _broken_map(pad, R, lev.window).mean())


def pixel_fast(
    exemplar,
    size,
    *,
    window: int = 7,
    candidates: int = 1,
    levels: int | None = None,
    passes: int = 2,
    jitter: float = 0.1,
    kappa: float = 1.0,
    pca_dims: int = 24,
    blend: str = "auto",
    tileable: bool = False,
    seed=0,
    mask=None,
    exemplar_mask=None,
    exemplar_groups=None,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
    period: bool = True,
) -> SynthesisResult:
    """Synthesize a texture quickly with parallel multiresolution (k-)coherence.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        Example texture, float in [0, 1] (or integer, scaled by its dtype), any
        channel count 1..16 (alpha is synthesized like colour).
    size : int or (int, int)
        Output ``(height, width)``; an int means square.
    window : int
        Odd side of the neighbourhood compared at every level (default 7). A
        window larger than the exemplar is clamped to the largest odd side that
        fits, with a :class:`~texcore.params.ClampWarning`; per level it is
        further clamped to the level (so a 1x1 or 2xN exemplar runs with
        ``window=1``, which is plain random sampling of pixels); the values used
        are in ``diagnostics["windows"]``.
    candidates : int
        ``k`` of k-coherence (renamed from ``k``, which graph cut uses for its
        temperature): the size of each exemplar location's similarity set,
        counting the location itself (Lefebvre & Hoppe's convention). ``1`` (default) is pure
        coherence (Ashikhmin): 9 candidates per pixel, the shifted sources of
        its 3x3 neighbours. ``k > 1`` adds each one's ``k - 1`` most similar
        exemplar locations (k-coherence, 9k candidates). On the benchmark
        textures ``k > 1`` cost 1.5-2.5x the time without lowering patch
        coherence error, hence the default. Clamped to the exemplar's pixel count.
    levels : int or None
        Pyramid levels. ``None`` picks the most levels whose coarsest exemplar
        keeps both sides >= 12 pixels (so 4 for 128x128, 3 for 48x48 and 64x64,
        1 for exemplars under 24 pixels a side; for hole filling >= 48 pixels and
        the hole at least 6 pixels deep there, or 3 where a long, thin hole would make the
        exact fill of that level large, :func:`synth.methods.pixel_fast.masks.hole_levels`;
        with masks, lowered until the coarsest level keeps pixels that may be
        copied); an explicit value is clamped so
        no level is below 1x1, with a :class:`~texcore.params.ClampWarning`.
        More levels give larger verbatim copies (lower patch coherence error but
        flagged as verbatim copying by :mod:`synth.detect`); fewer, smaller
        structures.
    passes : int
        Correction passes per level (default 2). The coarsest level, which
        starts from random coordinates, gets ``passes + 2``.
    jitter : float
        Fraction in [0, 1] of coordinates displaced by one exemplar pixel (in a
        random direction) after each upsampling, before the correction
        (default 0.1). It shortens verbatim copies and lets the correction move
        seams to where the copies agree (on the benchmark textures it lowered
        the seam visibility ratio from 1.3-2.5 to 1.1-1.3), at some cost
        in patch coherence.
    kappa : float
        Coherence bias for ``k > 1`` (Hertzmann et al.'s kappa): the distance of
        a similarity-set alternative is multiplied by ``1 + kappa``, so it wins
        only when clearly better than continuing a neighbour's copy. Default 1.
        No effect when ``k == 1``.
    pca_dims : int
        Dimensions of the PCA space in which neighbourhoods are compared
        (default 24; capped at ``window**2 * C``). The share of neighbourhood
        variance kept is ``diagnostics["pca_variance"]``.
    blend : {"auto", "none", "poisson"}
        Gradient-domain blending of the seams (:mod:`synth.steps.blend`): ``"auto"`` a hole
        fill's, whose known pixels (kept bit-identical) cannot move to meet it;
        ``"poisson"`` every output's; blended pixels get ``source = -1``.
    tileable : bool
        Toroidal output neighbourhoods, so the result wraps seamlessly
        (horizontally and vertically). The origin of the torus is then a
        random pixel, so the wrap is not a line of the synthesis grid, where
        seams gather.
    seed : int or numpy.random.Generator
        Randomness; same input, parameters and seed give the same bytes.
    channel_axis : int or None
        Channel axis of a 3-D exemplar; ``None`` for 2-D grayscale.
    progress : bool
        Show a progress bar (over the correction passes of every level, in pixels) on stderr when it is a
        terminal.
    allow_large : bool
        Skip the memory check.
    mask : array_like of bool, (h, w), optional
        Hole filling: True marks the pixels of ``exemplar`` to synthesize from its
        other pixels; ``size`` must be None or (h, w). Known pixels are fixed at
        every level as their own coordinates; the hole is filled at the coarsest
        level by exact Efros-Leung and refined with coherence at every finer
        level, where the known pixels touching the hole offer the coordinate of
        their best match elsewhere as candidate. Known pixels come out
        bit-identical, ``source`` pointing at themselves.
    exemplar_mask : array_like of bool, (h, w), optional
        Exemplar pixels never to copy (True = hidden, e.g. alpha 0): no
        coordinate points at one, at any level (a coarse pixel is a source only
        when all its children may be; jitter onto one is undone). An error when
        it hides every pixel.
    period : bool
        Keep a regular exemplar's period: when its autocorrelation has a
        lattice of peaks (:func:`synth.steps.period.find_lattice`: brick
        courses, tiles), the coarsest level's blocks start at offsets
        (exemplar position minus output position) that differ by lattice
        vectors, and at every level where the lattice is whole pixels the
        candidates (coherent and full-search) are limited to offsets in the
        phase most pixels have; a pixel with no such candidate chooses as
        without. So mortar lines run on where copies meet. An exemplar without
        a significant period (grass, gravel, smoke), and any fill or exemplar
        mask, is synthesized as with False, with the same bytes.
        ``diagnostics["lattice"]``: the lattice used (None: none).
    exemplar_groups : ndarray of int, (h, w), optional
        Several exemplars packed into one atlas
        (:func:`synth.compose.exemplars.synthesize_exemplars` passes it): the
        exemplar each pixel belongs to, -1 for none. At the coarse levels a
        view holding less than its share of the atlas's copyable area has its
        candidates' distances scaled by how far it lags (``_Views.penalty``),
        so every view contributes, as graph cut's and quilting's placements
        are drawn by their views' deficits. Not with ``mask``; the period is
        not kept (an atlas has no one period).

    Returns
    -------
    SynthesisResult
        ``method="pixel-fast"``; ``source`` is the final coordinate map and
        ``image == exemplar[source]`` exactly. Diagnostics:

        - ``levels``, ``passes`` (per level, coarse to fine), ``windows`` (per
          level), ``candidates`` (effective);
        - ``match_error``: mean squared colour difference per window pixel and
          channel between each output neighbourhood and its source's exemplar
          neighbourhood, at the finest level (0 for a verbatim copy);
        - ``coherent_fraction``: share of pixels whose choice in the last pass
          was a coherent candidate ``S[p + d] - d`` (1 when ``k == 1``);
        - ``verbatim_fraction``: share of pixels whose whole window is one
          verbatim copy of the exemplar;
        - ``pca_variance``: share of neighbourhood variance (of the
          appearance-space vectors) kept by the PCA space at the finest level;
        - ``origin``: ``[dy, dx]``, where the synthesis grid's origin lies in a
          tileable output (``[0, 0]`` otherwise); ``np.roll(image, (-dy, -dx),
          axis=(0, 1))`` is the output as synthesized.

        ``seam_cost`` holds the Kwatra seam costs implied by the provenance.

    Raises
    ------
    ValueError
        Bad exemplar (empty, NaN, out of range), size < 1, even or non-int
        window, ``candidates < 1``, ``levels < 1``, ``passes < 0``, ``jitter`` outside
        [0, 1], ``kappa < 0``, ``pca_dims < 1``, or too little memory.

    Notes
    -----
    Time is linear in the output area (the skipped verbatim interiors make it
    sub-linear in practice). Exemplar preprocessing (PCA per level; for
    ``k > 1`` the k-d tree search) is linear-ish in the exemplar area. A
    level whose search tables would be large beside the output (a 400 px or
    larger exemplar at up to 2.5x its side; ``k == 1``, no masks) keeps its
    projected features in float16 (96 -> 48 of 128 bytes per exemplar pixel);
    its distances see their values rounded to float16.

    References
    ----------
    Lefebvre, Hoppe. Parallel Controllable Texture Synthesis. SIGGRAPH 2005.
    Lefebvre, Hoppe. Appearance-Space Texture Synthesis. SIGGRAPH 2006.
    Kaspar, Neubert, Lischinski, Pauly, Kopf. Self Tuning Texture Optimization.
    Eurographics 2015 (occurrence penalty).
    Tong, Zhang, Liu, Wang, Guo, Shum. Synthesis of Bidirectional Texture
    Functions on Arbitrary Surfaces. SIGGRAPH 2002 (k-coherence search).
    Ashikhmin. Synthesizing Natural Textures. I3D 2001.
    Hertzmann, Jacobs, Oliver, Curless, Salesin. Image Analogies. SIGGRAPH 2001.

    Examples
    --------
    >>> import numpy as np
    >>> from synth import pixel_fast
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> res = pixel_fast(ex, (64, 48), seed=1)
    >>> res.image.shape, bool((res.image == ex[res.source[..., 0], res.source[..., 1]]).all())
    ((64, 48, 3), True)
    """
    return run_method(
        PIXEL_FAST, _core, exemplar, size, seed=seed, tileable=tileable,
        channel_axis=channel_axis, progress=progress, allow_large=allow_large,
        mask=mask, exemplar_mask=exemplar_mask,
        params=PIXEL_FAST.arguments(locals()),
    )


def _compared_len(window: int, C: int) -> int:
    """Length of a compared neighbourhood: window**2 appearance-space vectors."""
    return window * window * (min(_APP_DIMS, 25 * C) if _APP_DIMS > 0 else C)


def _memory(H, W, C, h, w, window, k, pca_dims) -> int:
    """Peak bytes above the bare process: coordinate maps and their padded and
    integral copies, the result (image, seam costs and their temporaries), per
    thread one chunk of neighbourhoods being projected (float32, and its int32
    positions) and one block of candidates being scored, the finest exemplar
    level's tables and one chunk of its neighbourhoods being projected (or
    its PCA's sample). ``D`` is the length of a compared neighbourhood: window**2
    appearance-space vectors. Compared with the peak RSS above the bare process
    that ``benchmarks/bench_memory.py`` measures (512 -> 1024 grey: 1.2x)."""
    D = _compared_len(window, C)
    d = min(pca_dims, D)
    chunk = min(_CHUNK, max(1, H * W // 8))  # a sub-pass is a quarter of the pixels, over two threads
    return (
        H * W * (80 + 24 * C)
        + 2 * chunk * (D * 4 + window * window * 8)
        + 2 * min(_ROWS, chunk) * 9 * k * (d * 4 + 24)
        + h * w * ((k + 1) * (d * 4 + 8) + 64)
        # A chunk of the level's neighbourhoods being projected, or the PCA's
        # sample of them (two copies and the centred one), whichever is larger.
        + max(min(h * w, max(w, 1 << 14)) * D * 4, min(h * w, 8192) * D * 12)
    )


def _random_origin(S: np.ndarray, rng) -> tuple[np.ndarray, tuple[int, int]]:
    """A toroidal coordinate map rolled so that its origin is a uniformly random pixel,
    and the roll ``(dy, dx)``: where the synthesis grid's origin lies in the output.

    The synthesis grid is anchored at the output's origin: the coarsest level's
    blocks start there and every level's pixel pairs that straddle two parents
    (and so two copies) lie on its lines, where the seams that survive to the
    finest level gather. Unrolled, the wrap is always such a line (on the 96 px
    pebbles -> 192 its jump ranked at percentile 54-65 among the interior jumps,
    per axis and scale, over 40 seeds, instead of 50, and the worst seeds failed
    :mod:`mapping.tiling`). On a torus every pixel is as good an origin as any
    other; a random one makes the wrap a random line of the texture,
    exchangeable with the interior ones, which is what a tileable output means.
    """
    dy, dx = (int(rng.integers(n)) for n in S.shape[:2])
    return np.roll(S, (dy, dx), axis=(0, 1)), (dy, dx)


def _core(job: Job) -> Output:
    p = job.params
    window, k, levels, passes = p["window"], p["candidates"], p["levels"], p["passes"]
    jitter, kappa, pca_dims, tileable = p["jitter"], p["kappa"], p["pca_dims"], job.tileable
    ex, rng = job.exemplar, job.rng
    H, W = job.size
    h, w, C = ex.shape
    # A window larger than the exemplar is clamped (and, per level, to each
    # smaller pyramid level: that is by design and not warned about).
    window = job.clamp("window", window, largest_odd(min(h, w)),
                       f"the {job.shape_text} exemplar")
    # Each pyrDown halves a side, rounding up: the most levels before 1x1.
    max_levels = 1 + int(np.ceil(np.log2(max(h, w)))) if max(h, w) > 1 else 1
    hole, hide = job.mask, job.exemplar_mask
    hide = hide if hide is not None and hide.any() else None   # hiding nothing: as without
    if levels is None:
        # Hole filling starts at a finer level: the known pixels carry the
        # structure and the coarsest level is filled exactly (synth.methods.pixel_fast.masks);
        # a 48 px level gave visibly better-aligned fills than 12 px on photos.
        coarse = _MIN_COARSE_SIDE * (4 if hole is not None else 1)
        levels = 1
        while min(h, w) >> levels >= coarse:
            levels += 1
        if hole is not None:
            # ... and where the hole is still a few pixels deep (a thin band is
            # filled better from a finer start: measured on seamless bands).
            levels = min(levels, hole_levels(hole))
    else:
        levels = job.clamp("levels", levels, max_levels,
                           f"the {max_levels} pyramid levels of the {job.shape_text} exemplar")
    k_eff = min(k, h * w)
    nbytes = _memory(H, W, C, h, w, window, k_eff, pca_dims)
    # Name the cause: the window (its exemplar tables) or the output size.
    small = _memory(H, W, C, h, w, min(window, 7), k_eff, pca_dims)
    if window > 7 and small * 2 < nbytes and not job.allow_large:
        check_memory(nbytes, what=f"pixel-fast with {{window=}} (a {window}x{window} "
                     f"neighbourhood of {_compared_len(window, C)} values per exemplar pixel)",
                     allow_large=job.allow_large, cause="window", values={"window": window})
    check_memory(nbytes, what=f"a {W}x{H} pixel-fast output", allow_large=job.allow_large)

    cons = None
    if hole is not None or hide is not None:
        valid = valid_sources((h, w), hole, hide)
        if not valid.any():
            raise ParameterError("exemplar_mask", "every known pixel is hidden by the "
                                 "{exemplar_mask}: nothing is left to copy")
        levels = PixelConstraints.usable_levels(valid, levels)
        pyr = _pyramid(smooth_fill(ex, valid), levels)[::-1]  # coarse to fine
        cons = PixelConstraints(valid, [q.shape[:2] for q in pyr],
                                None if hole is None else ~hole)
    else:
        pyr = _pyramid(ex, levels)[::-1]  # coarse to fine
    views = None
    groups = p.get("exemplar_groups")
    if groups is not None:
        if np.shape(groups) != (h, w):
            raise ParameterError("exemplar_groups", f"{{exemplar_groups}} must have the exemplar's shape "
                                 f"{(h, w)}, got {np.shape(groups)}")
        if hole is not None:
            raise ParameterError("exemplar_groups", "{exemplar_groups} does not combine with a {mask}")
        views = _Views(groups, [q.shape[:2] for q in pyr], None if cons is None else cons.valid)
    # A regular exemplar's period (synth.steps.period), as graph cut and quilting
    # keep it; masks and fills keep their own candidate rules.
    lattice = find_lattice(ex) if p["period"] and cons is None and views is None else None
    shapes = [(H, W)]
    for _ in range(levels - 1):
        ph, pw = shapes[-1]
        shapes.append(((ph + 1) // 2, (pw + 1) // 2))
    shapes = shapes[::-1]

    windows, level_passes = [], []
    stats: dict = {}
    # The bar counts pixel passes, so it moves within a level: the finest level
    # is three quarters of the work. The match error of the diagnostics is one
    # more finest-level step (at 4096 it took a tenth of the run with no update).
    work = sum(h * w * (passes + 2 if i == 0 else passes) for i, (h, w) in enumerate(shapes))
    bar = progress_bar(work + H * W, "pixel-fast", job.progress)
    try:
        with single_thread_blas():
            S, lev = _synthesize(pyr, shapes, window, k, passes, jitter, kappa, pca_dims,
                                 tileable, rng, bar, windows, level_passes, stats, cons, lattice, views)

        origin = (0, 0)
        if tileable and hole is None:
            S, origin = _random_origin(S, rng)
        source = np.ascontiguousarray(S, dtype=np.int32)
        image = ex[source[..., 0], source[..., 1]]
        diagnostics = {
            "levels": int(levels),
            "passes": [int(x) for x in level_passes],
            "windows": [int(x) for x in windows],
            "candidates": lev.k,
            "match_error": float(_match_error(S, lev, tileable, bar)),
            "coherent_fraction": float(stats.get("coherent_fraction", 1.0)),
            "verbatim_fraction": _verbatim_fraction(S, lev, tileable),
            "pca_variance": lev.kept,
            "origin": [int(o) for o in origin],
            "lattice": lattice_record(lattice),
        }
    finally:
        bar.close()
    params = {
        "window": int(window),
        "candidates": int(k),
        "levels": int(levels),
        "passes": int(passes),
        "jitter": float(jitter),
        "kappa": float(kappa),
        "pca_dims": int(pca_dims),
        "period": bool(p["period"]),
        "exemplar_groups": views is not None,
    }
    return Output(image=image, source=source, params=params, diagnostics=diagnostics,
                  seam_cost=seam_costs_from_source(source, ex, tileable=tileable))
