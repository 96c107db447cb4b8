"""Whole-input patches for graph-cut textures (Kwatra et al. 2003, sections 3-4).

Kwatra et al. do not fix a patch size: the patch is the entire input at some
translation, and the minimum cut decides which part of it is used. Here every
placement offers the whole exemplar, at any translation that puts an exemplar
region under the next uncovered part of the output (scanline order), and the
translation is chosen by entire-patch matching: the mean squared difference
between the exemplar and the covered output over the *window* around that
region, for every translation at once (:func:`synth.steps.placement.valid_block_costs`,
partial windows hanging off the exemplar included), drawn with probability
``~ exp(-C / (k sigma^2))``. On exemplars of at least 2 ``COARSE_SIDE`` pixels
the translations are searched coarse-to-fine instead
(:class:`synth.steps.placement.CoarseToFine`: a box-filtered level, the best few
refined at full resolution, the draw among those), so the cost of a placement
does not grow with the exemplar's area (docs/speed.md).

Two sizes shape the result:

* the *claim* ``c`` (default a third of the exemplar side): the uncovered
  pixels a placement must take. It bounds how much of the output one copy
  takes before later cuts trim it, so no copy covers more than about a quarter
  of the exemplar, the size at which a repeated copy is recognisable (the
  ``repetition`` detector's limit). Claiming the whole footprint, as the paper
  does for 2x outputs, turns a 4x-area output into a grid of the same photo.
* the *margin* (default ``c / 2``) of covered output around the claim that is
  matched and that the cut may replace: the overlap in which the seam is
  routed, so seams run where the copies agree.

Exemplar pixels that must not be copied (``valid`` False: an exemplar mask, the
hole of a hole-filling input) never count in the matching, never lie under the
claim when any translation avoids them, and are hard constraints of the cut
(:class:`synth.methods.graphcut.canvas._Canvas`).
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ...steps.placement import CoarseToFine, FixedSpectra, fixed_spectra, sample_log_weights, valid_block_costs

__all__ = ["WholePatchFill", "first_uncovered"]

# Translations whose window overlaps much less covered output than the best
# are not compared with them: a mean over a few pixels is a noisy winner.
_MIN_OVERLAP_SHARE = 0.5
#: Exemplar side per coarse-level pixel of the placement search (the factor is
#: ``side // COARSE_SIDE``; below 2, the exhaustive search).
COARSE_SIDE = 128
#: Coarse candidates refined at full resolution.
COARSE_CANDIDATES = 6
#: Seamless bands (tileable fills) of images of more than this many pixels are searched coarse to
#: fine: the exhaustive search correlates every window with the whole image, 470 s for the band of
#: a 2048 px photo (the peer: 80 s). Smaller images keep it and their bytes (a 400 px brick crop's
#: wrap seam ratio was 0.56-0.58 exhaustive, 1.97 coarse with the fills' settings).
BAND_EXHAUSTIVE_PIXELS = 512 * 512
#: Their coarse picks: a band's window is matched on both sides of the cross, and 6 picks left
#: straight seams and broken mortar in a 1024 px brick photo's band (band edge ratio 3.6 and 5.9
#: on seeds 1-2, exhaustive 2.7 and 1.2); 24 keep it (3.0, 2.5) for the same time.
BAND_CANDIDATES = 24
#: Their smallest window side at the coarse level: 16 px searches a 2048 px photo's band on a level
#: half as fine as FILL_COARSE_WINDOW does, 2.2-2.5x faster, the band's edge ratio the same or
#: lower (gravel 1.99 -> 1.84, bark 2.42 -> 2.18, brick 1.38 -> 1.37); 11 px broke mortar (10.5).
BAND_COARSE_WINDOW = 16
#: Hole fills: the smallest window side at the coarse level of the search.
FILL_COARSE_WINDOW = 32
#: Hole fills: bytes per image pixel of the claim-validity maps kept for reuse
#: (``WholePatchFill._claim_ok``), at least one map.
CLAIM_CACHE_BYTES_PER_PIXEL = 16
#: Hole fills: the most bytes those maps take (at 2048 px, 16 per pixel were 46 MB of the fill's
#: peak; 16 MB serve nearly the same reuse: 1355 of 1489 placements against 1357).
CLAIM_CACHE_MAX_BYTES = 16 << 20
#: Spread placements (``spread=True``): a candidate's claim box may hold at most
#: this many more earlier copies per pixel, on its mean, than the least-used box
#: of the exemplar (see ``WholePatchFill``). concrete1024u, seeds 1-3: 0.5 used 0.95
#: of the exemplar at 2048 tileable for 33 % more CPU than no spread (more seams to
#: refine); 2.0 uses 0.92 for 3 % (``benchmarks/bench_graphcut_large.py``, ``slack2``).
REUSE_SLACK = 2.0
#: Exemplars whose short side is at least this spread their copies by default
#: (``synth.methods.graphcut``; smaller ones keep their bytes).
SPREAD_MIN_SIDE = 515
#: Most lattice points costed one by one (a periodic exemplar's placements,
#: synth.steps.period); a finer period is left to the coarse search.
_LATTICE_POINTS = 4096


def first_uncovered(covered: np.ndarray, start: int = 0) -> int | None:
    """Flat index of the first uncovered pixel at or after ``start`` (scanline), or None."""
    flat = covered.ravel()
    for lo in range(start, flat.size, 65536):
        chunk = flat[lo:lo + 65536]
        if not chunk.all():
            return lo + int(np.argmin(chunk))
    return None


class WholePatchFill:
    """Cover a graph-cut canvas with translated copies of the whole exemplar.

    Parameters
    ----------
    canvas : synth.methods.graphcut.canvas._Canvas
        The output being built (its ``valid`` and ``locked`` masks are honoured).
    claim : (int, int)
        Rows and columns of uncovered output one placement takes.
    margin : (int, int)
        Covered output matched and open to the cut on each side of the claim.
    k, sigma2 : float
        Placement temperature and the exemplar's variance.
    match : bool
        Entire-patch matching (True) or uniform random translations.
    groups : synth.steps.placement.ExemplarGroups, optional
        Several exemplars in one atlas: each placement first draws an exemplar,
        in proportion to how far its share of the output lags its target
        (:meth:`~synth.steps.placement.ExemplarGroups.draw`), then translates
        that exemplar only: its box of the atlas is the placement's exemplar, so
        no copy straddles two of them.
    spread : bool
        Spread the copies over the exemplar: only translations whose claim box
        on the exemplar has been copied at most ``REUSE_SLACK`` times per pixel
        more (its mean) than the least-copied box are candidates. Matching
        with a low temperature otherwise feeds on itself: a placement's best
        match is the region its neighbours came from, shifted past the
        continuation exclusion, so a large exemplar's output is built from
        one part of it (issue 24: a 1024 px concrete map at 1024, a third of
        its rows never copied). Efros and Freeman (2001) and Kwatra et al.
        (2003) draw among good matches for the same reason.
    """

    def __init__(self, canvas, claim, margin, *, k, sigma2, match, rng, groups=None, spread=False,
                 ex_sq=None, masked=None):
        self.cv = canvas
        self.claim = claim
        self.margin = margin
        self.k, self.sigma2, self.match, self.rng = k, sigma2, match, rng
        self.exclusion = (claim[0] // 2, claim[1] // 2)
        ex = canvas.ex
        fill = canvas.locked is not None
        # ``ex_sq``: a function giving the caller's ``(ex ** 2).sum(-1)``; ``masked``: its
        # ``(ex * v, ex_sq * v, v)`` for a canvas with a validity map ``v``. The same numbers, with no
        # exemplar-sized copies (four of them for a 1024 px fill).
        if ex_sq is None:
            def ex_sq():
                return (ex.astype(np.float32) ** 2).sum(-1)
        self._esq = None
        if canvas.valid is None:  # nothing masked: no masked copies (x * 1 == x), no map of ones
            v = np.broadcast_to(np.float32(1.0), ex.shape[:2])
            self.ev = np.ascontiguousarray(ex, dtype=np.float32)
            # Read only by the exhaustive search (small exemplars, or no coarse match): made then.
            self._make_esq = lambda: np.ascontiguousarray(ex_sq(), dtype=np.float32)
        elif masked is not None:
            self.ev, self._esq, v = masked
        else:
            v = canvas.valid.astype(np.float32)
            self.ev = np.ascontiguousarray(ex * v[..., None], dtype=np.float32)
            self._esq = np.ascontiguousarray(ex_sq() * v, dtype=np.float32)
        self.v = v
        # Coarse-to-fine search (synth.steps.placement.CoarseToFine) on exemplars
        # of at least 2 COARSE_SIDE pixels: the exhaustive one correlates the
        # window with the whole exemplar at every placement.
        f = min(min(ex.shape[:2]) // COARSE_SIDE, min(claim) // 16)
        side = max(claim) + 2 * max(margin)  # the largest window
        # A seamless tile's band (a tileable fill): exhaustive on a small image (BAND_EXHAUSTIVE_PIXELS).
        band = fill and canvas.tileable
        large_band = band and ex.shape[0] * ex.shape[1] > BAND_EXHAUSTIVE_PIXELS
        if fill:
            # A hole fill (issue 24): the image is the exemplar, and its fixed
            # patch claims too little for the rule above; the window is matched on
            # a level of at least FILL_COARSE_WINDOW px instead, and the
            # exemplar's DFTs are computed once (FixedSpectra), not per placement.
            f = min(min(ex.shape[:2]) // COARSE_SIDE,
                    side // (BAND_COARSE_WINDOW if large_band else FILL_COARSE_WINDOW))
        # Read by the claim test of masked exemplars and fills only (_claim_ok); a fill's
        # hole transformed once, as the searches' exemplar is.
        self.invalid = None
        if canvas.valid is not None:
            self.invalid = InvalidBox(1.0 - v, max_claim=claim if fill else None)
        self.coarse = None
        if match and (canvas.valid is None or (fill and (large_band or not band))) and f >= 2:
            self.coarse = CoarseToFine(self.ev, self._esq, self.v, factor=f,
                                       n_best=BAND_CANDIDATES if band else COARSE_CANDIDATES,
                                       max_window=side if fill else None, max_pad=max(margin))
        self.full = None
        if fill and match and self.coarse is None:
            self.full = FixedSpectra.of_valid(self.ev, self.esq, self.v, (side, side), max(margin))
        # The exemplar a placement searches: the whole one, or one group's box.
        self.off, self.shape, self.valid = (0, 0), (canvas.h, canvas.w), canvas.valid
        self.groups, self.sources = groups, None
        if groups is not None:
            self.sources = [self._source(box, g) for g, box in enumerate(groups.boxes)]
        self._ok_cache: OrderedDict = OrderedDict()
        self._ok_bytes = 0
        # Output pixels copied from each exemplar pixel so far (spread only).
        self.uses = np.zeros(ex.shape[:2], np.float32) if spread and groups is None else None

    @property
    def esq(self):
        """``(ex ** 2).sum(-1)`` of the exemplar searched (times its validity)."""
        if self._esq is None:
            self._esq = self._make_esq()
        return self._esq

    @esq.setter
    def esq(self, value):
        self._esq = value

    def _source(self, box, g):
        """The arrays a placement from group ``g`` searches: its box of the atlas."""
        cv = self.cv
        y0, x0, y1, x1 = box
        ex = cv.ex[y0:y1, x0:x1]
        valid = self.groups.groups[y0:y1, x0:x1] == g
        if cv.valid is not None:
            valid &= cv.valid[y0:y1, x0:x1]
        v = valid.astype(np.float32)
        esq = (ex.astype(np.float32) ** 2).sum(-1)
        valid = None if valid.all() else valid
        src = dict(off=(y0, x0), shape=ex.shape[:2], valid=valid, v=v,
                   ev=np.ascontiguousarray(ex * v[..., None], dtype=np.float32),
                   esq=np.ascontiguousarray(esq * v, dtype=np.float32),
                   invalid=InvalidBox(1.0 - v), coarse=None)
        f = min(min(ex.shape[:2]) // COARSE_SIDE, min(self.claim) // 16)
        if self.match and valid is None and f >= 2:
            src["coarse"] = CoarseToFine(src["ev"], src["esq"], v, factor=f, n_best=COARSE_CANDIDATES)
        return src

    def _use(self, src):
        self.off, self.shape, self.valid = src["off"], src["shape"], src["valid"]
        self.v, self.ev, self.esq, self.invalid = src["v"], src["ev"], src["esq"], src["invalid"]
        self.coarse, self.full = src["coarse"], None

    def _span(self, u, c, m, n_out, centred=False):
        """Window start, size and claim start within it along one axis.

        The claim starts at ``u`` (rows: the scanline's first uncovered row),
        or is centred on it (columns of a hole: the hole may extend left of
        the first uncovered pixel in the rows below).
        """
        if self.cv.tileable:
            size = min(c + 2 * m, n_out - 1) if n_out > 1 else 1
            c = min(c, size)
            lo = max(0, (size - c) // 2)
            return (u - lo) % n_out, size, lo, c
        c0 = max(0, u - c // 2) if centred else u
        c0 = min(c0, max(0, n_out - c))
        c = min(c, n_out - c0)
        start = max(0, c0 - m)
        stop = min(n_out, c0 + c + m)
        return start, stop - start, c0 - start, c

    def place_next(self, u, backend):
        """Place one patch whose claim starts at output pixel ``u``; return pixels taken."""
        cv = self.cv
        if self.groups is not None:
            self._use(self.sources[self.groups.draw(self.claim[0] * self.claim[1], self.rng)])
        h, w = self.shape
        qy, wh, ly, cy = self._span(u[0], min(self.claim[0], h), self.margin[0], cv.H)
        qx, ww, lx, cx = self._span(u[1], min(self.claim[1], w), self.margin[1], cv.W,
                                    centred=cv.locked is not None)
        # Blocks may hang off the exemplar by the window parts beside the claim,
        # never under it: the claim always lies on exemplar pixels.
        pad = (ly, wh - ly - cy, lx, ww - lx - cx)
        R = cv.window((qy, qx), (wh, ww))
        cov = cv.covered[R]
        claim = np.zeros((wh, ww), bool)
        claim[ly:ly + cy, lx:lx + cx] = True
        claim &= ~cov
        idx, logw, nx = self._log_weights(u, qy, qx, R, cov, claim, pad)
        i = sample_log_weights(logw, self.rng)
        ey, ex_ = divmod(i if idx is None else int(idx[i]), nx)
        del logw  # exemplar-sized, not needed during the cut
        ey, ex_ = ey - pad[0], ex_ - pad[2]
        # Clip the window to the block's footprint on the exemplar.
        y0, y1 = max(0, -ey), min(wh, h - ey)
        x0, x1 = max(0, -ex_), min(ww, w - ex_)
        q = ((qy + y0) % cv.H, (qx + x0) % cv.W) if cv.tileable else (qy + y0, qx + x0)
        e = (ey + y0 + self.off[0], ex_ + x0 + self.off[1])
        if self.uses is not None:
            self._count(R, -1.0)
        _, n = cv.place(q, (y1 - y0, x1 - x0), e, backend, claim=claim[y0:y1, x0:x1])
        if self.uses is not None:
            self._count(R, 1.0)
        return n

    def _count(self, R, sign):
        """Add ``sign`` to ``uses`` at the sources of the window's covered pixels
        (the cut rewrites only pixels inside the window)."""
        cov = self.cv.covered[R]
        src = self.cv.src[R][cov]
        # Unbuffered adds into the flat view: the same whole counts as a bincount, without
        # its two exemplar-sized arrays (the peak of a 1024 px exemplar's run) and faster.
        np.add.at(self.uses.reshape(-1), src[:, 0].astype(np.int64) * self.uses.shape[1] + src[:, 1],
                  np.float32(sign))

    def _least_used(self, claim, pad, ok):
        """``ok`` less the translations whose claim box is much more copied than
        the least-copied one's (``REUSE_SLACK``). Grid index (i, j) puts the
        block's top-left on exemplar pixel (i - pad top, j - pad left), so the
        claimed pixels' box means are one box filter."""
        import cv2

        ys, xs = np.flatnonzero(claim.any(1)), np.flatnonzero(claim.any(0))
        if not ys.size:
            return ok
        cy, cx = ys[-1] - ys[0] + 1, xs[-1] - xs[0] + 1
        S = cv2.integral(self.uses, sdepth=cv2.CV_64F)
        ny, nx = ok.shape
        y0 = np.clip(np.arange(ny) - pad[0] + ys[0], 0, S.shape[0] - 1)
        x0 = np.clip(np.arange(nx) - pad[2] + xs[0], 0, S.shape[1] - 1)
        y1, x1 = np.minimum(y0 + cy, S.shape[0] - 1), np.minimum(x0 + cx, S.shape[1] - 1)
        r = (S[y1][:, x1] - S[y0][:, x1] - S[y1][:, x0] + S[y0][:, x0]) / float(cy * cx)
        if not ok.any():
            return ok
        return ok & (r <= r[ok].min() + REUSE_SLACK)

    def _log_weights(self, u, qy, qx, R, cov, claim, pad):
        """(indices, log weights, grid width): the log sampling weight of the
        candidate translations (-inf: not a candidate), flat indices into the
        grid of :func:`valid_block_costs` (None: every translation, in order)."""
        cv = self.cv
        # Claimed pixels that would be copied from masked exemplar pixels (or
        # from beyond it): only translations without any are candidates.
        if self.valid is None:
            ok = _claim_inside(claim, pad, self.shape)
        else:
            ok = self._claim_ok(claim, pad)
        if not ok.any():
            # No translation keeps the whole claim clear: take what is clear,
            # but at least the first uncovered pixel itself.
            uy, ux = (u[0] - qy) % cv.H, (u[1] - qx) % cv.W
            vpad = np.pad(self.v, ((pad[0], pad[1]), (pad[2], pad[3])))
            ok = vpad[uy:uy + ok.shape[0], ux:ux + ok.shape[1]] > 0.5
            if not ok.any():
                raise ValueError("the exemplar mask leaves no pixel that can fill the output")
        fresh = ok & ~self._continuations(R, cov, pad, ok.shape)
        phased = None
        if cv.lattice is not None and cov.any():
            phased = self._in_phase(qy, qx, pad, ok.shape)
            # The phase matters more than avoiding a continuation: a few lattice
            # translations on a small exemplar may all continue a neighbour.
            if (fresh & phased).any():
                fresh = fresh & phased
            elif (ok & phased).any():
                fresh = ok & phased
            else:
                phased = None
        if fresh.any():  # else (small or mostly masked exemplars) allow them
            ok = fresh
        if self.uses is not None and cov.any():
            ok = self._least_used(claim, pad, ok)
        nx = ok.shape[1]
        if self.match and cov.any() and self.sigma2 > 0:
            win = cv.values(R)  # gathered once for whichever search below takes it
            if self.coarse is not None and phased is not None:
                found = self._lattice_costs(win, cov, qy, qx, pad, ok)
                if found is not None:
                    idx, cost, count = found
                    enough = count >= _MIN_OVERLAP_SHARE * count.max()
                    return idx, np.where(enough, -cost / (self.k * self.sigma2), -np.inf), nx
            if self.coarse is not None:
                idx, cost, count = self.coarse.costs(win, cov, pad, ok)
                if idx.size:
                    # The refined neighbours of a coarse pick need not be candidates (a
                    # claim off the exemplar or in a fill's hole, a continuation).
                    enough = (count >= _MIN_OVERLAP_SHARE * count.max()) & ok.ravel()[idx]
                    if enough.any():
                        return idx, np.where(enough, -cost / (self.k * self.sigma2), -np.inf), nx
            cost, count = valid_block_costs(self.ev, self.esq, self.v, win, cov, pad, spectra=self.full)
            enough = ok & (count >= _MIN_OVERLAP_SHARE * count[ok].max())
            if enough.any():
                return None, np.where(enough, -cost / (self.k * self.sigma2), -np.inf), nx
        # Built only here: an image-sized map per placement (6 % of a 1024 px fill) that the
        # searches above replace.
        return None, np.where(ok, 0.0, -np.inf), nx

    def _claim_ok(self, claim, pad):
        """Translations whose claimed pixels all lie on valid exemplar pixels.

        A correlation with the invalid pixels (:class:`InvalidBox`), which depends
        on the claim's shape and the pad alone: in a hole fill, successive placements
        often claim the same shape (a whole claim box inside the hole, the same rows
        left of a stroke's edge), so the last maps are kept, as bits, up to
        ``CLAIM_CACHE_BYTES_PER_PIXEL`` per image pixel and ``CLAIM_CACHE_MAX_BYTES`` (issue 24, 400 px
        photo: 103 of the 150 placements of an 18 % Z-shaped stroke and 59 of
        the 123 of a blob reuse one).
        Several exemplars switch the masks per placement: no reuse there.
        """
        if self.groups is not None:
            return self.invalid.allowed(claim, pad, self.shape)
        key = (claim.shape, tuple(int(p) for p in pad), np.packbits(claim).tobytes())
        hit = self._ok_cache.get(key)
        if hit is not None:
            self._ok_cache.move_to_end(key)
            bits, shape = hit
            return np.unpackbits(bits, count=shape[0] * shape[1]).reshape(shape).view(bool)
        ok = self.invalid.allowed(claim, pad, self.shape)
        # Kept as bits: a blob's border claims many shapes (a 400 px fill: all
        # its maps in 2.5 MB packed, against 17 of them unpacked).
        bits = np.packbits(ok)
        self._ok_cache[key] = (bits, ok.shape)
        self._ok_bytes += bits.nbytes
        budget = min(CLAIM_CACHE_BYTES_PER_PIXEL * self.cv.H * self.cv.W, CLAIM_CACHE_MAX_BYTES)
        while self._ok_bytes > budget and len(self._ok_cache) > 1:
            self._ok_bytes -= self._ok_cache.popitem(last=False)[1][0].nbytes
        return ok

    def _in_phase(self, qy, qx, pad, shape):
        """Translations (the grid of :func:`valid_block_costs`) whose offset keeps the
        period: it differs from the canvas's anchor by a lattice vector, within its tolerance."""
        oy, ox = self.cv.anchor()
        return self.cv.lattice.allows_grid(-pad[0] - qy - oy, -pad[2] - qx - ox, shape)

    def _lattice_costs(self, window, cov, qy, qx, pad, ok):
        """Exact (sampled) costs of the in-phase candidates: first at the lattice
        points themselves, then within the tolerance around the best few. Like
        the coarse-to-fine search, the work does not grow with the exemplar's
        area beyond one cost per lattice point. None when there are too many
        lattice points (a period of a few pixels: the coarse search keeps the phase)."""
        lat = self.cv.lattice
        oy, ox = self.cv.anchor()
        shape = ok.shape
        exact = ok & lat.allows_grid(-pad[0] - qy - oy, -pad[2] - qx - ox, shape, exact=True)
        pts = np.flatnonzero(exact)
        if pts.size == 0 or pts.size > _LATTICE_POINTS:
            return None
        top, left = pad[0], pad[2]
        c = self.coarse
        cost, _ = c._sampled_costs(window, cov, pts, shape[1], top, left)
        best = pts[np.argsort(cost, kind="stable")[:COARSE_CANDIDATES]]
        r = lat.tol
        offs = []
        for b in best:
            by, bx = divmod(int(b), shape[1])
            gy = np.arange(max(0, by - r), min(shape[0], by + r + 1))
            gx = np.arange(max(0, bx - r), min(shape[1], bx + r + 1))
            offs.append((gy[:, None] * shape[1] + gx[None, :]).ravel())
        idx = np.unique(np.concatenate(offs))
        idx = idx[ok.ravel()[idx]]
        cst, cnt = c._sampled_costs(window, cov, idx, shape[1], top, left)
        return idx, cst, cnt

    def lattice_draw(self, window, mask, q, *, k: float, sigma2: float, rng, exclude=None):
        """A refinement block (top-left, no pad) of a fill with a lattice, drawn as
        :meth:`CoarseToFine.draw` draws for the other fills: among the in-phase candidates
        :meth:`_lattice_costs` refines, by ``exp(-C / (k sigma^2))``; ``exclude`` never.
        None when it finds none (then the exhaustive search decides): the exhaustive one
        correlated the window with the whole image, 107 ms a pick for a 2048 px fill."""
        if self.coarse is None or self.cv.lattice is None or sigma2 <= 0:
            return None
        ny, nx = self.v.shape[0] - mask.shape[0] + 1, self.v.shape[1] - mask.shape[1] + 1
        ok = np.ones((ny, nx), bool)
        if exclude is not None and 0 <= exclude[0] < ny and 0 <= exclude[1] < nx:
            ok[exclude] = False
        found = self._lattice_costs(window, mask, int(q[0]), int(q[1]), (0, 0, 0, 0), ok)
        if found is None or not found[0].size:
            return None
        idx, cost, count = found
        logw = np.where(count >= _MIN_OVERLAP_SHARE * count.max(), -cost / (k * sigma2), -np.inf)
        if not np.isfinite(logw).any():
            return None
        return divmod(int(idx[sample_log_weights(logw, rng)]), nx)

    def _continuations(self, R, cov, pad, shape):
        """Candidates within ``exclusion`` of continuing a copy already in the window.

        The continuation of a neighbouring copy matches its overlap exactly, so
        matching would always pick it and grow one verbatim copy of the whole
        exemplar; a translation a few pixels off repeats the same content
        shifted. Both are excluded.
        """
        near = np.zeros(shape, bool)
        if not cov.any() or min(self.exclusion) <= 0:
            return near
        src = self.cv.src[R]
        # One int64 key per offset: a 1-D unique is far cheaper than rows.
        span = 4 * (self.cv.W + self.cv.w + 1)
        key = ((src[..., 0] - self.off[0]).astype(np.int64) - np.arange(cov.shape[0])[:, None]) * span
        key += (src[..., 1] - self.off[1]).astype(np.int64) - np.arange(cov.shape[1]) + span // 2
        # A copy's pixels come in runs along the rows: the first covered pixel of each
        # run holds every key there is (the same set, a few hundred pixels, not the window).
        first = cov.copy()
        first[:, 1:] &= ~cov[:, :-1] | (key[:, 1:] != key[:, :-1])
        keys = np.unique(key[first])
        off = np.stack([keys // span, keys % span - span // 2], -1)
        ry, rx = self.exclusion
        for oy, ox in off + np.array([pad[0], pad[2]]):
            near[max(0, oy - ry):max(0, oy + ry + 1), max(0, ox - rx):max(0, ox + rx + 1)] = True
        return near

    def run(self, backend, bar=None):
        """Place patches until the canvas is covered; return the number placed."""
        cv = self.cv
        placed, start = 0, 0
        while True:
            idx = first_uncovered(cv.covered, start)
            if idx is None:
                return placed
            start = idx
            before = cv.newly_covered
            n = self.place_next(divmod(idx, cv.W), backend)
            if n == 0:
                raise ValueError("the exemplar mask leaves no pixel that can fill the output")
            placed += 1
            if bar is not None:  # its total is the uncovered pixels: count those covered now
                bar.update(cv.newly_covered - before)


def _claim_inside(claim, pad, shape):
    """Translations (the grid of :func:`_correlate`) that keep every claimed pixel on
    the exemplar: its bounding box decides, since the exemplar is a rectangle."""
    top, bottom, left, right = pad
    h, w = shape
    ph, pw = claim.shape
    ny, nx = h + top + bottom - ph + 1, w + left + right - pw + 1
    ys, xs = np.flatnonzero(claim.any(1)), np.flatnonzero(claim.any(0))
    if not ys.size:
        return np.ones((ny, nx), bool)
    # Block top-left t = i - top; claimed rows t + ys[0] .. t + ys[-1] within [0, h).
    iy = np.arange(ny) - top
    ix = np.arange(nx) - left
    oky = (iy + ys[0] >= 0) & (iy + ys[-1] <= h - 1)
    okx = (ix + xs[0] >= 0) & (ix + xs[-1] <= w - 1)
    return oky[:, None] & okx[None, :]


class InvalidBox:
    """An exemplar's invalid pixels (``1 - v``: masked, a fill's hole) cut to their
    bounding box, for the claim test (:meth:`WholePatchFill._claim_ok`).

    A translation whose claim misses the box keeps the claim on valid pixels
    whenever it keeps it on the exemplar (:func:`_claim_inside`), so only the
    translations that meet the box are correlated: a third of a 2048 px image
    for a blob-shaped hole (issue 24), where the whole image, padded with ones,
    was correlated before.

    Parameters
    ----------
    invalid : ndarray, (h, w)
        1 where a pixel must not be copied, else 0.
    max_claim : (int, int), optional
        The largest claim box: the box's DFT is then computed once
        (:func:`~synth.steps.placement.fixed_spectra`; a fill's placements all
        correlate the same hole), else ``cv2.matchTemplate`` transforms it per call.
    """

    def __init__(self, invalid: np.ndarray, max_claim=None):
        ys, xs = np.flatnonzero(invalid.any(1)), np.flatnonzero(invalid.any(0))
        self.origin, self.box, self.spectra = None, None, None
        if ys.size:
            self.origin = (int(ys[0]), int(xs[0]))
            self.box = np.ascontiguousarray(invalid[ys[0]:ys[-1] + 1, xs[0]:xs[-1] + 1], np.float32)
        self.max_claim = max_claim
        if self.box is not None and max_claim is not None:
            # The claim test's counts are whole numbers, so two bands' rounding (large
            # holes, on two threads) cannot change it.
            self.spectra = fixed_spectra([self.box], max_claim, max(max_claim) - 1)

    def allowed(self, claim: np.ndarray, pad, shape) -> np.ndarray:
        """Translations (the grid of :func:`_claim_inside` for an exemplar of ``shape``) that
        keep every claimed pixel on a valid one."""
        import cv2

        ok = _claim_inside(claim, pad, shape)
        ys, xs = np.flatnonzero(claim.any(1)), np.flatnonzero(claim.any(0))
        if self.box is None or not ys.size:
            return ok
        c = np.ascontiguousarray(claim[ys[0]:ys[-1] + 1, xs[0]:xs[-1] + 1], np.float32)
        ch, cw = c.shape
        around = (ch - 1, ch - 1, cw - 1, cw - 1)  # every overlap of the claim box with the box
        mc = self.max_claim
        if self.spectra is not None and ch <= mc[0] and cw <= mc[1]:
            hits = self.spectra.correlate([(0, c)], around, dtype=None)
        else:
            hits = cv2.matchTemplate(cv2.copyMakeBorder(self.box, *around, cv2.BORDER_CONSTANT, value=0.0),
                                     c, cv2.TM_CCORR)
        # hits[a, b]: the claim box at row a - (ch - 1) of the box, i.e. the window
        # (claim box at its row ys[0]) at grid row origin - (ch - 1) - ys[0] + top.
        i0 = self.origin[0] - (ch - 1) - int(ys[0]) + int(pad[0])
        j0 = self.origin[1] - (cw - 1) - int(xs[0]) + int(pad[2])
        a0, b0 = max(0, -i0), max(0, -j0)
        a1, b1 = min(hits.shape[0], ok.shape[0] - i0), min(hits.shape[1], ok.shape[1] - j0)
        if a1 > a0 and b1 > b0:
            ok[i0 + a0:i0 + a1, j0 + b0:j0 + b1] &= hits[a0:a1, b0:b1] < 0.5
        return ok
