"""Pixel-fast's best-match search: similarity sets, the coherent candidates of a
pixel, the chunked scoring of a sub-pass over threads, the full search of the
coarse levels and the occurrence penalty."""
from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np

from texcore.blas import worker_pool, worker_threads

from .codes import Codes, table_rows

if TYPE_CHECKING:
    from .levels import _Level

#: Pixels scored per vectorised step; bounds the candidate-feature buffer (and so
#: the peak memory: 1 << 15 held 380 B per output pixel at 1024, 1 << 12 230, at
#: the same speed).
_CHUNK = 1 << 12
#: Pixels whose candidates are scored at once within a chunk (see ``_chunk_best``;
#: row by row the same numbers at any value, 1 << 12 held 4 MB more per thread).
_ROWS = 1 << 10
#: Pixels whose neighbourhoods are gathered and projected at once within a chunk
#: at a compact level (``_Level.compact``): its codes are decoded to float32 a
#: block at a time, so neither copy is chunk-sized.
_PROJ_ROWS = 1 << 10
#: Fewest pixels of a sub-pass worth splitting over threads.
_SPLIT_MIN = 4096
#: Levels where (exemplar pixels x output pixels) is at most this many pairs
#: search every exemplar location for every pixel, not only the coherent
#: candidates; see ``_exhaustive_best``. 0 turns it off. At 2**26 pairs a
#: pass costs about as much as a coherence pass at the finest level.
_EXHAUSTIVE_PAIRS = 1 << 26
#: Coherence bias of the full search's alternatives: their distance is
#: multiplied by ``1 + _FULL_BIAS`` (Hertzmann's kappa), so a coherent candidate
#: wins unless the best location elsewhere is that many times closer.
_FULL_BIAS = 2.0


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


def _gather_nb(lin_flat: np.ndarray, base: np.ndarray, lev: _Level, pw: int,
               table: np.ndarray | None = None) -> np.ndarray:
    """(m, window*window*D) output neighbourhoods, (dy, dx, channel) order, of the
    pixels at flat padded positions ``base``: rows of ``table`` (default the
    level's compared vectors ``lev.flat``) at the sources around each pixel.
    Codes (a compact level's ``lev.flat``) come undecoded: ``lev.nb_axes``
    projects them with their scales."""
    # int32 positions where the padded map's size allows (half the index buffer).
    it = np.int32 if len(lin_flat) < 2**31 else np.int64
    offs = np.array([dy * pw + dx for dy, dx in lev.offsets], it)
    idx = np.take(lin_flat, base.astype(it)[:, None] + offs[None, :])
    table = lev.flat if table is None else table
    if isinstance(table, Codes):
        return table.codes(idx).reshape(len(base), -1)
    return np.take(table, idx, axis=0).reshape(len(base), -1)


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
    pool = worker_pool(parts)
    for sl, f in [(sl, pool.submit(work, sl)) for sl in chunks]:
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
    the chunk's; the full search keeps the whole chunk (its products too). A
    compact level (``lev.compact``) gathers and projects ``_PROJ_ROWS`` pixels at
    a time instead (so its bytes are those of these blocks)."""
    if lev.compact:
        fc_all = np.empty((sl.stop - sl.start, lev.axes.shape[1]), np.float32)
        for b0 in range(0, len(fc_all), _PROJ_ROWS):
            nb = _gather_nb(lin_flat, base[sl][b0:b0 + _PROJ_ROWS], lev, pw)
            np.subtract(nb @ lev.nb_axes, lev.mu_proj, out=fc_all[b0:b0 + len(nb)])
            del nb
    else:
        fc_all = _gather_nb(lin_flat, base[sl], lev, pw) @ lev.axes - lev.mu_proj
    rows = len(fc_all) if exhaustive else _ROWS
    for r0 in range(0, len(fc_all), rows):
        fc = fc_all[r0:r0 + rows]
        sub = slice(sl.start + r0, sl.start + r0 + len(fc))
        c0 = sub.start
        cs, off_s = _coherent(base[sub], lin_flat, alias_pad, lev, shifts)
        m = len(cs)
        cand = cs if lev.sets is None else np.take(lev.sets, cs, axis=0).reshape(m, 9 * k)
        fs = table_rows(lev.set_feat, cs).reshape(m, 9 * k, -1)
        if lev.set_norm is None:
            # Decoded rows (a compact level): |F - f|^2 directly, no stored norms.
            fs -= fc[:, None, :]
            dist = np.einsum("nkd,nkd->nk", fs, fs)
        else:
            # |F - f|^2 = |F|^2 - 2 F.f + |f|^2.
            dist = np.take(lev.set_norm, cs, axis=0).reshape(m, 9 * k)
            dist -= 2 * np.einsum("nkd,nd->nk", fs, fc)
            dist += np.einsum("nd,nd->n", fc, fc)[:, None]
            np.maximum(dist, 0, out=dist)
        del fs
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
