"""The graph-cut canvas: one patch's placement, cut and paste, and the seam costs.

Each new patch B is merged with the current output by a minimum cut over the
bounding box of its overlap with already covered pixels (Kwatra et al. 2003):

* every 4-neighbour edge (s, t) costs Kwatra's matching quality
  M(s, t, A, B) = ||A(s) - B(s)|| + ||A(t) - B(t)|| (Euclidean norm over
  channels, the same M as :mod:`synth.steps.seams`), where A(t) is what copy A would
  have put at t (the exemplar at ``source[s] + (t - s)``);
* pixels the output does not cover yet are constrained to B, pixels of the
  window whose outside neighbour is covered are constrained to the old output
  (so seams never leave the graph); this is also how a patch surrounded by
  covered output (section 3.2) is handled during refinement;
* an edge that already is a seam between two old copies A_s and A_t gets a seam
  node (section 3.1) with arcs M(s, t, A_s, B), M(s, t, B, A_t) and, to the
  sink, the old seam cost M(s, t, A_s, A_t); cutting the latter keeps the old
  seam, so new patches can remove or replace earlier seams and the recorded
  seam costs stay exact.
"""
from __future__ import annotations

import numpy as np

from ...steps.bands import banded, row_bands, with_next_row
from ...steps.seams import seam_costs_from_source
from .mincut import banded_min_cut, min_cut_chunks

_DIRS = ((0, 1), (1, 0))  # seam_cost[..., 0]: right neighbour, [..., 1]: lower
_GRAD_EPS = 1e-3  # keeps the gradient-normalised cost finite in flat regions
_EDGE_CHUNK = 1 << 16  # graph edges whose costs are computed at once (bounded temporaries)
#: Cuts of graphs with at least this many pixel nodes would be banded
#: (:func:`synth.methods.graphcut.mincut.banded_min_cut`: a graph of cells of
#: ``BAND_CELL`` pixels first, then the pixels within ``BAND_RADIUS`` cells of its
#: cut). Off (None): measured 2.5x faster cuts but 1.5-8 % dearer seams, most of it
#: in the refinement (benchmarks/bench_production.py's ``graphcut-band`` runs it
#: on the fill's windows only).
BAND_MIN_NODES: int | None = None
BAND_CELL = 2
BAND_RADIUS = 3
BAND_COVERED = False  # also band the cuts of fully covered windows (refinement)
BAND_FILL = True  # band the cuts of windows with uncovered pixels (the covering pass)


class _Canvas:
    """The growing output with its provenance, coverage and seam costs."""

    #: Every edge's cost from looked-up values (:meth:`pair_cost`) even without the
    #: gradient term: the reference the per-pixel costs are tested against.
    lookup_edges = False

    def __init__(self, ex, H, W, tileable, gradient_cost, valid=None):
        self.ex = ex
        # Exemplar pixels that may be copied (None: all). Masked pixels are
        # hard constraints: a covered pixel whose new value would be masked
        # keeps the old one, an uncovered one is not taken by that patch.
        self.valid = valid
        # Output pixels no cut may change (hole filling: the known pixels).
        self.locked = None
        self.h, self.w, self.c = ex.shape
        self.H, self.W = H, W
        self.tileable = tileable
        self.src = np.full((H, W, 2), -1, np.int32)
        self.covered = np.zeros((H, W), bool)
        self.seam = None  # set by recompute_seams once the output is covered
        self._dirty = None  # rows pasted into since the last recompute_seams
        self.lattice = None  # the exemplar's period (synth.steps.period), when placements keep it
        self._anchor = None
        self.patches = 0
        # Several exemplars (synth.steps.placement.ExemplarGroups): output pixels per exemplar.
        self.groups = None
        self.newly_covered = 0  # pixels covered by the patches so far (progress)
        self._flat = np.ascontiguousarray(ex).reshape(-1, self.c)
        self._pw = self.w + 2
        self.grad = None
        if gradient_cost:
            # Gradient magnitude of the exemplar along x (horizontal edges) and
            # along y (vertical edges), for eq. 5.
            gy, gx = np.gradient(ex, axis=(0, 1))
            self.grad = tuple(
                np.pad(np.linalg.norm(g, axis=-1), 1, mode="edge").ravel().astype(np.float32)
                for g in (gx, gy)
            )

    # -- the output -------------------------------------------------------
    # It is not stored: every covered pixel is the exemplar's at its source (12 MB fewer for a
    # 1024 px RGB output); a window's values are gathered when read.
    def values(self, R) -> np.ndarray:
        """The output in the window ``R`` (:meth:`window`'s index), 0 where uncovered."""
        return self._gather(self.src[R], self.covered[R])

    @property
    def img(self) -> np.ndarray:
        """The whole output (H, W, C), 0 where uncovered (a new array)."""
        return self._gather(self.src, self.covered)

    def _gather(self, src, cov):
        """The exemplar at ``src`` ((..., 2), any leading shape ``cov.shape``), 0 where ``cov`` is
        False, gathered in bands of the first axis (bounded index temporaries)."""
        out = np.empty(cov.shape + (self.c,), self._flat.dtype)
        rows = max(1, _EDGE_CHUNK // max(1, int(np.prod(cov.shape[1:]))))
        for a in range(0, cov.shape[0], rows):
            c = cov[a:a + rows].reshape(-1)
            sb = src[a:a + rows].reshape(-1, 2)
            idx = sb[:, 0].astype(np.intp)
            idx *= self.w
            idx += sb[:, 1]
            idx[~c] = 0
            o = out[a:a + rows].reshape(-1, self.c)
            self._flat.take(idx, axis=0, out=o)
            o[~c] = 0
        return out

    # -- lookups ---------------------------------------------------------
    def _index(self, coords):
        return (coords[..., 0] + 1) * self._pw + (coords[..., 1] + 1)

    def ex_at(self, coords):
        """Exemplar at (..., 2) coordinates at most one step outside it: off the
        exemplar, its nearest pixel, exactly as synth.steps.seams clamps."""
        rows = np.clip(coords[..., 0], 0, self.h - 1).astype(np.intp)
        cols = np.clip(coords[..., 1], 0, self.w - 1)
        return np.take(self._flat, rows * self.w + cols, axis=0)  # not [..]: a per-row loop

    def grad_at(self, axis, coords):
        return self.grad[axis][self._index(coords)]

    def window(self, q, size):
        """Index of the window: slices when it does not wrap, else np.ix_."""
        (qy, qx), (wh, ww) = q, size
        if qy + wh <= self.H and qx + ww <= self.W:
            return (slice(qy, qy + wh), slice(qx, qx + ww))
        rows = (qy + np.arange(wh)) % self.H
        cols = (qx + np.arange(ww)) % self.W
        return np.ix_(rows, cols)

    def pinned(self, q, size):
        """Window pixels whose neighbour outside the window is covered output."""
        (qy, qx), (wh, ww) = q, size
        H, W = self.H, self.W
        cols = (qx + np.arange(ww)) % W
        rows = (qy + np.arange(wh)) % H
        pin = np.zeros((wh, ww), bool)
        for v, lim, sl, line in ((qy - 1, H, (0, slice(None)), "r"),
                                 (qy + wh, H, (-1, slice(None)), "r"),
                                 (qx - 1, W, (slice(None), 0), "c"),
                                 (qx + ww, W, (slice(None), -1), "c")):
            if not self.tileable and not 0 <= v < lim:
                continue
            v %= lim
            pin[sl] |= self.covered[v, cols] if line == "r" else self.covered[rows, v]
        return pin

    def anchor(self):
        """Offset (source - position) of the first covered pixel in scanline order:
        the phase every placement keeps when the exemplar is periodic (a hole fill's
        known pixels point at themselves: 0)."""
        if self._anchor is None:
            i = int(np.argmax(self.covered.ravel()))
            y, x = divmod(i, self.W)
            self._anchor = (int(self.src[y, x, 0]) - y, int(self.src[y, x, 1]) - x)
        return self._anchor

    # -- costs -----------------------------------------------------------
    def pair_cost(self, axis, xs, xt, ys, yt, cxs=None, cxt=None, cys=None, cyt=None):
        """M(s, t, X, Y) from the values X(s), X(t), Y(s), Y(t); gradient
        normalised when enabled (then the exemplar coordinates c.. are used)."""
        d1, d2 = xs - ys, xt - yt
        m = (np.sqrt(np.einsum("...c,...c->...", d1, d1))
             + np.sqrt(np.einsum("...c,...c->...", d2, d2)))
        if self.grad is not None:
            den = (self.grad_at(axis, cxs) + self.grad_at(axis, cxt)
                   + self.grad_at(axis, cys) + self.grad_at(axis, cyt))
            m = m / (den + _GRAD_EPS)
        # float32: exact in the float64 the solver reads (synth.methods.graphcut.mincut), at half the memory.
        return m

    # -- one patch -------------------------------------------------------
    def place(self, q, size, e, backend, claim=None):
        """Merge the exemplar block at ``e`` into the window at ``q`` by min-cut.

        ``claim`` (window-shaped bool, default all) limits which uncovered
        pixels the patch takes; uncovered pixels outside it stay uncovered
        and take no part in the cut. Returns the cut value (seam cost of the
        chosen labeling over the graph's edges and constrained neighbours)
        and the number of pixels taken. ``self.seam`` is not updated here:
        see :meth:`recompute_seams`.
        """
        wh, ww = size
        R = self.window(q, size)
        cov = self.covered[R]
        ey, ex_ = e
        bval = self.ex[ey:ey + wh, ex_:ex_ + ww]
        take = ~cov if claim is None else ~cov & claim
        fixed = None
        if self.valid is not None:
            bvalid = self.valid[ey:ey + wh, ex_:ex_ + ww]
            take &= bvalid
            fixed = cov & ~bvalid
        if self.locked is not None:
            lk = self.locked[R] & cov
            fixed = lk if fixed is None else fixed | lk
        new = take
        cut = 0.0
        # The block's sources are read by the gradient term only, until the paste.
        bsrc = _block_source(e, size) if self.grad is not None else None
        if cov.any():
            pin = self.pinned(q, size)
            if fixed is not None:
                pin |= fixed
            new, cut = self._cut(self.src[R], cov, take, pin, bval, bsrc, backend)
        self.newly_covered += int(np.count_nonzero(new & ~cov))
        self._paste(R, new, bval, _block_source(e, size) if bsrc is None else bsrc)
        return cut, int(new.sum())

    def _cut(self, src, cov, take, pin, bval, bsrc, backend):
        wh, ww = cov.shape
        ys = np.flatnonzero(cov.any(1))
        xs = np.flatnonzero(cov.any(0))
        # The overlap's bounding box plus a one-pixel ring (within the window)
        # of uncovered neighbours, which are fixed to the new patch.
        y0, y1 = max(ys[0] - 1, 0), min(ys[-1] + 2, wh)
        x0, x1 = max(xs[0] - 1, 0), min(xs[-1] + 2, ww)
        bb = (slice(y0, y1), slice(x0, x1))
        src, cv, B, tk = src[bb], cov[bb], bval[bb], take[bb]
        n_pix = int(cv.sum())
        ids = np.full(cv.shape, -1, np.int32 if n_pix < 2**31 else np.int64)
        ids[cv] = np.arange(n_pix)
        src_cap = np.zeros(n_pix)
        snk_cap = np.zeros(n_pix)
        g = self.grad is not None
        us, vs, cuv, cvu = [], [], [], []
        seam_s, seam_t, seam_a, seam_b, seam_old = [], [], [], [], []
        bh, bw = cv.shape
        src_f = src.reshape(-1, 2)
        img_f = self._gather(src_f, cv.ravel())  # the old output's values in the box
        B_f, ids_f = B.reshape(-1, B.shape[-1]), ids.ravel()
        Bs_f = bsrc[bb].reshape(-1, 2) if g else None
        per_pixel = not g and not self.lookup_edges
        if per_pixel:
            # Without the gradient term an edge's cost is a sum of two per-pixel
            # terms, and where both ends are one old copy (A_s(t) = A(t), A_t(s) =
            # A(s)) both terms are ||A - B|| at its ends: computed once per pixel
            # for both axes. Only seam and boundary edges look up continuations.
            diff = img_f - B_f
            d0 = _norm(diff)
            del diff
            # One int64 key per pixel for its copy's offset (source - position):
            # an edge joins one copy where the keys of its ends agree.
            py, px = np.divmod(np.arange(bh * bw, dtype=np.int64), bw)
            key = (src_f[:, 0] - py) * (4 * (bw + self.w + 1)) + (src_f[:, 1] - px)
            del py, px
        for axis, (dy, dx) in enumerate(_DIRS):
            S = (slice(0, bh - dy), slice(0, bw - dx))
            T = (slice(dy, bh), slice(dx, bw))
            d = np.array([dy, dx], np.int32)
            cs, ct = cv[S], cv[T]
            # One side uncovered: it takes B, so keeping the other side old
            # costs the seam between that old copy and B.
            only_s, only_t = cs & tk[T], ct & tk[S]
            both = cs & ct
            # Costs of the edges that enter the graph only, a chunk of them at a
            # time: with a whole-exemplar patch the box is mostly claim, and
            # full-box lookups were the peak memory of the synthesis. The costs
            # are element-wise and the arrays keep the edges' order, so the graph
            # is the same.
            edges = np.flatnonzero(only_s | only_t | both)
            sink_s, sink_t = [], []
            for k in range(0, edges.size, _EDGE_CHUNK):
                e = edges[k:k + _EDGE_CHUNK]
                # Flat indices into the box: one take per array instead of a 2-D
                # fancy index (same elements, same order: the same graph).
                ks = e + (e // (bw - dx)) * dx
                kt = ks + (dy * bw + dx)
                os_, ot_, bo = only_s.take(e), only_t.take(e), both.take(e)
                ids_s, ids_t = ids_f.take(ks), ids_f.take(kt)
                if per_pixel:
                    self._edge_costs(axis, d, ks, kt, os_, ot_, bo, d0, key, src_f, img_f, B_f, ids_s, ids_t,
                                     sink_s, sink_t, us, vs, cuv, cvu, seam_s, seam_t, seam_a, seam_b, seam_old)
                    continue
                src_s, src_t = src_f.take(ks, 0), src_f.take(kt, 0)
                a_ss, a_tt = img_f.take(ks, 0), img_f.take(kt, 0)  # A_s(s), A_t(t)
                a_st = self.ex_at(src_s + d)          # A_s(t): copy at s continued to t
                a_ts = self.ex_at(src_t - d)          # A_t(s)
                b_s, b_t = B_f.take(ks, 0), B_f.take(kt, 0)
                bs_s, bs_t = (Bs_f.take(ks, 0), Bs_f.take(kt, 0)) if g else (None, None)
                m_sb = self.pair_cost(axis, a_ss, a_st, b_s, b_t,
                                      *((src_s, src_s + d, bs_s, bs_t) if g else ()))
                m_bt = self.pair_cost(axis, b_s, b_t, a_ts, a_tt,
                                      *((bs_s, bs_t, src_t - d, src_t) if g else ()))
                sink_s.append((ids_s[os_], m_sb[os_]))
                sink_t.append((ids_t[ot_], m_bt[ot_]))
                same = bo & np.all(src_t - src_s == d, axis=-1)
                seam = bo & ~same
                us.append(ids_s[same])
                vs.append(ids_t[same])
                cuv.append(m_sb[same])
                cvu.append(m_bt[same])
                if seam.any():
                    sa, sb_ = src_s[seam], src_t[seam]
                    seam_old.append(self.pair_cost(axis, a_ss[seam], a_st[seam], a_ts[seam], a_tt[seam],
                                                   *((sa, sa + d, sb_ - d, sb_) if g else ())))
                    seam_s.append(ids_s[seam])
                    seam_t.append(ids_t[seam])
                    seam_a.append(m_sb[seam])
                    seam_b.append(m_bt[seam])
            # All s-side terms of the axis first, then the t-side ones, as sums
            # in that order (a node can get one of each).
            for part in (sink_s, sink_t):
                if part:
                    snk_cap[np.concatenate([i for i, _ in part])] += np.concatenate([m for _, m in part])
        # Window pixels next to covered output outside the window stay old, so
        # every seam the cut creates lies inside the graph.
        src_cap[ids[pin[bb] & cv]] = np.inf
        # The edge costs' inputs go before the graph is built and solved (the peak):
        # the flat copies of the box (13-21 MB for a 1024 px exemplar's placement).
        src_f = img_f = B_f = Bs_f = ids_f = d0 = key = ids = edges = only_s = only_t = both = None
        n_seam = int(sum(a.size for a in seam_s))
        if n_seam:
            nodes = n_pix + np.arange(n_seam)
            ca, cb = _joined(seam_a, np.float32), _joined(seam_b, np.float32)
            us += [_joined(seam_s, np.int64), nodes]
            vs += [nodes, _joined(seam_t, np.int64)]
            cuv += [ca, cb]
            cvu += [ca, cb]
            del nodes, ca, cb
            src_cap = np.concatenate([src_cap, np.zeros(n_seam)])
            snk_cap = np.concatenate([snk_cap, _joined(seam_old, np.float64)])
        if BAND_MIN_NODES is not None and n_pix >= BAND_MIN_NODES and (BAND_COVERED if cov.all() else BAND_FILL):
            # Coarse to fine: the full graph's flow is most of a large placement's time.
            u, v = _joined(us, np.int64), _joined(vs, np.int64)
            c_uv, c_vu = _joined(cuv, np.float64), _joined(cvu, np.float64)
            py, px = np.nonzero(cv)
            ncx = -(-bw // BAND_CELL)
            cells = (py // BAND_CELL) * ncx + px // BAND_CELL
            if n_seam:  # a seam node lies in the cell of its edge's first pixel
                cells = np.concatenate([cells, cells[u[u.size - 2 * n_seam:u.size - n_seam]]])
            res = banded_min_cut(n_pix + n_seam, u, v, c_uv, c_vu, src_cap, snk_cap, cells,
                                 (-(-bh // BAND_CELL), ncx), radius=BAND_RADIUS, backend=backend)
            del u, v, c_uv, c_vu
        else:
            # The edge chunks go to the solver as they are, dropped as they enter its graph:
            # no joined copy of them beside the graph while it is solved (the peak memory
            # of a whole-exemplar placement).
            res = min_cut_chunks(n_pix + n_seam, us, vs, cuv, cvu, src_cap, snk_cap, backend=backend)
        new = take.copy()
        sub = new[bb]
        sub[cv] = res.labels[:n_pix].astype(bool)
        return new, res.value

    def _edge_costs(self, axis, d, ks, kt, os_, ot_, bo, d0, key, src_f, img_f, B_f, ids_s, ids_t,
                    sink_s, sink_t, us, vs, cuv, cvu, seam_s, seam_t, seam_a, seam_b, seam_old):
        """One chunk of :meth:`_cut`'s edges without the gradient term, from the
        per-pixel ``||A - B||`` (``d0``): the same costs, in the same order, as
        :meth:`pair_cost` of the looked-up values."""
        same = bo & (key.take(ks) == key.take(kt))
        seam = bo & ~same
        d_s, d_t = d0.take(ks), d0.take(kt)
        m = d_s + d_t  # M(s, t, A, B) of an edge inside one old copy A, both ways
        # M(s, t, A_s, B) = ||A_s(s) - B(s)|| + ||A_s(t) - B(t)||: A_s(t) looked up
        # where t is not A_s (uncovered, or an old seam).
        m_sb, m_bt = m.copy(), m
        st = os_ | seam
        if st.any():
            a_st = self.ex_at(src_f.take(ks[st], 0) + d)
            m_sb[st] = d_s[st] + _norm(a_st - B_f.take(kt[st], 0))
        ts = ot_ | seam
        if ts.any():
            a_ts = self.ex_at(src_f.take(kt[ts], 0) - d)
            m_bt[ts] = _norm(B_f.take(ks[ts], 0) - a_ts) + d_t[ts]
        sink_s.append((ids_s[os_], m_sb[os_]))
        sink_t.append((ids_t[ot_], m_bt[ot_]))
        us.append(ids_s[same])
        vs.append(ids_t[same])
        cuv.append(m_sb[same])
        cvu.append(m_bt[same])
        if seam.any():
            # The old seam M(s, t, A_s, A_t), from the continuations of both copies.
            a_st_s, a_ts_s = (self.ex_at(src_f.take(ks[seam], 0) + d), self.ex_at(src_f.take(kt[seam], 0) - d))
            seam_old.append(_norm(img_f.take(ks[seam], 0) - a_ts_s) + _norm(a_st_s - img_f.take(kt[seam], 0)))
            seam_s.append(ids_s[seam])
            seam_t.append(ids_t[seam])
            seam_a.append(m_sb[seam])
            seam_b.append(m_bt[seam])

    def _paste(self, R, new, bval, bsrc):
        if self.groups is not None:
            self.groups.count(self.src[R][new & self.covered[R]], -1)
            self.groups.count(bsrc[new])
        views = isinstance(R[0], slice)
        if self._dirty is not None:  # rows whose seam costs recompute_seams must redo
            rows = np.arange(self.H)[R[0]] if views else R[0].ravel()
            self._dirty[rows[new.any(1)]] = True
        # A provenance pair of int32 is one int64: one masked copy per pixel instead
        # of two (the same bytes), which was most of a paste.
        src, bs = self.src, bsrc
        if src.flags.c_contiguous and bs.flags.c_contiguous and bs.dtype == src.dtype == np.int32:
            src, bs = src.view(np.int64), bs.view(np.int64)
        # A window that wraps (tileable) is pasted as its up to four rectangles, in
        # place, instead of gathered and scattered back.
        rows = [(0, new.shape[0], R[0])] if views else _runs(R[0].ravel())
        cols = [(0, new.shape[1], R[1])] if views else _runs(R[1].ravel())
        for a, b, rs in rows:
            for c, d, cs in cols:
                m = new[a:b, c:d]
                for arr, val in ((src, bs), (self.covered, True)):
                    sub = arr[rs, cs]
                    np.copyto(sub, val if val is True else val[a:b, c:d], where=m[..., None] if sub.ndim == 3 else m)
        self.patches += 1

    def recompute_seams(self):
        """Seam costs of the whole output from its provenance (synth.steps.seams).

        After the first call only the rows pasted into since, and the row above
        each (its lower edges), are computed again: a row's costs depend on it and
        the row below only, so the map is the same as a full pass's.
        """
        if self.seam is None:
            # In bands of rows: the full-size pass's temporaries would be the peak
            # memory of the whole synthesis (synth.steps.bands).
            self.seam = banded(seam_costs_from_source, self.src, tileable=self.tileable,
                               out=np.empty((self.H, self.W, 2), np.float32), exemplar=self.ex)
        else:
            dirty = self._dirty | np.roll(self._dirty, -1)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], dirty.astype(np.int8), [0]])))
            for y0, y1 in zip(edges[::2], edges[1::2]):
                for a, b in row_bands(int(y1 - y0), self.W):
                    a, b = a + int(y0), b + int(y0)
                    part = with_next_row(self.src, a, b, self.tileable)
                    self.seam[a:b] = seam_costs_from_source(part, self.ex, tileable=self.tileable)[:b - a]
        self._dirty = np.zeros(self.H, bool)
        return self.seam


def _block_source(e, size) -> np.ndarray:
    """(h, w, 2) int32 exemplar coordinates of the block of ``size`` at ``e``."""
    (ey, ex_), (wh, ww) = e, size
    out = np.empty((wh, ww, 2), np.int32)
    out[..., 0] = np.arange(ey, ey + wh, dtype=np.int32)[:, None]
    out[..., 1] = np.arange(ex_, ex_ + ww, dtype=np.int32)
    return out


def _runs(idx: np.ndarray) -> list:
    """(start, stop, output slice) of each run of consecutive output indices in ``idx``
    (a wrapped window's rows or columns: one run, or two across the wrap)."""
    cut = np.flatnonzero(np.diff(idx) != 1) + 1
    bounds = [0, *cut.tolist(), idx.size]
    return [(a, b, slice(int(idx[a]), int(idx[a]) + b - a)) for a, b in zip(bounds[:-1], bounds[1:])]


def _norm(d: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis, as :meth:`_Canvas.pair_cost` computes it."""
    return np.sqrt(np.einsum("...c,...c->...", d, d))


def _joined(parts: list, dtype) -> np.ndarray:
    """The parts concatenated in ``dtype`` (empty when there are none); the list is emptied."""
    out = np.concatenate(parts, dtype=dtype) if parts else np.zeros(0, dtype)
    parts.clear()
    return out
