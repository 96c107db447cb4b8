"""Quilting's block search: the overlap error of every exemplar block, by FFT on a cached spectrum.

The overlap error of the block at ``t`` is the masked SSD
``sum_m T^2 - 2 sum_c (m T_c * E_c)(t) + (m * sum_c E_c^2)(t)`` (``*`` is
cross-correlation). ``cv2.matchTemplate`` transforms the exemplar again on
every call, and its multi-channel path is about 3x slower than its
single-channel one; here the exemplar's spectrum (each channel, and of
``sum_c E_c^2``) is computed once, so a block costs one transform of the
zero-padded template per channel, the spectral products and one inverse
transform. The energy term depends only on the mask, which repeats from block
to block (a few shapes: first row, first column, the L of the interior), so
its map is cached per mask.

:meth:`BlockSearch.pick` applies the paper's rule exactly at about a third of
that cost on colour exemplars: the SSD is the same in any orthonormal colour
basis, and in the exemplar's principal colour axes the first one or two
channels carry nearly all of it, so their SSD is a lower bound that only a few
positions pass; those get the exact error (float64, directly), and the
candidates are those within ``1 + tolerance`` of the exact best.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from ...steps.placement import BandedSpectra, FixedSpectra, draw_weighted, fixed_spectra

#: Most positions :meth:`BlockSearch.pick` evaluates exactly; when more pass the
#: bound (a flat exemplar: everything matches), it correlates every channel instead.
EXACT_CAP = 4096
#: Few allowed blocks are evaluated exactly, without the bound's correlation, while their
#: overlap pixels number at most this many per block position of the exemplar (the
#: correlation's cost): a brick wall's phase allows one position in 2048 (exact), a
#: stripe's in 128 (a 512 px board map with 300-pixel overlaps: 2.6 ms a block exactly,
#: 1 ms by the bound).
EXACT_WORK = 1.0

#: The colour channels the bound keeps leave at most this share of the
#: exemplar's colour variance out.
BOUND_RESIDUAL = 0.03

#: Relative error of a float32 DFT correlation (measured about 1e-6 of
#: ``const + energy``); the bound subtracts 20x that, so it stays a bound.
_DFT_REL = 2e-5

#: Coarse positions :meth:`BlockSearch.pick_coarse` refines at full resolution
#: (each with its 3x3 neighbourhood).
COARSE_CANDIDATES = 128

#: Energy maps kept (one per distinct overlap mask; a plain output has four,
#: a tileable one a few more, a hole fill many).
ENERGY_CACHE = 6


def weighted_draw(cand: np.ndarray, rng, weights=None) -> int:
    """Index into ``cand`` drawn uniformly, or in proportion to ``weights(cand)``
    (uniformly when those are all 0)."""
    return int(rng.integers(len(cand))) if weights is None else draw_weighted(weights(cand), rng)


def _smallest(a: np.ndarray, k: int) -> np.ndarray:
    """Flat indices of the ``k`` smallest values of ``a`` (any order; ties broken
    deterministically).

    A full ``argpartition`` of an exemplar-sized map per block costs as much as
    the coarse correlation itself; a threshold from a 1/16 sample keeps a few
    times ``k`` values, and only those are partitioned.
    """
    flat = a.ravel()
    if k >= flat.size:
        return np.arange(flat.size)
    sample = flat[::16]
    j = min(sample.size - 1, 4 * k // 16 + 8)
    thr = np.partition(sample, j)[j]
    near = np.flatnonzero(flat <= thr)
    if near.size < k:  # the sample missed (a map with many ties): all of it
        return np.argpartition(flat, k - 1)[:k]
    return near[np.argpartition(flat[near], k - 1)[:k]]


def _scatter(x: np.ndarray) -> np.ndarray:
    """``(x - mean).T @ (x - mean)`` in float64 for (n, C) float32 rows, a band of rows at a time:
    the float64 copy and its centred copy of a 1024 px exemplar were 48 MB at once."""
    mean = x.mean(axis=0, dtype=np.float64)  # NumPy casts in buffers: no full float64 copy
    out = np.zeros((x.shape[1], x.shape[1]))
    step = 1 << 16
    for i in range(0, x.shape[0], step):
        d = x[i:i + step].astype(np.float64) - mean
        out += d.T @ d
    return out


class BlockSearch:
    """Masked SSD of a block template against every block position of an exemplar.

    Parameters
    ----------
    ex_pad : ndarray of float32, (h, w, C)
        The exemplar (wrap-padded by ``block - 1`` when it tiles).
    n_pos : (int, int)
        Block positions along each axis (``h - block + 1``, or the exemplar's own
        size when it tiles); ``n_pos + block - 1 <= (h, w)``.
    block : int
        The template's side.

    Notes
    -----
    The transforms are real DFTs (``cv2.dft``, CCS-packed) of sizes at least
    ``(h, w)`` (``cv2.getOptimalDFTSize``), zero-padded: the circular correlation
    equals the linear one at every position in ``n_pos``. Values agree with
    :func:`synth.steps.placement.masked_ssd_sum` to float32 DFT rounding (the
    same expanded form, clamped at 0).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ex = rng.random((40, 40, 3), dtype=np.float32)
    >>> s = BlockSearch(ex, (33, 33), 8)
    >>> m = np.zeros((8, 8), bool); m[:2] = True; m[:, :2] = True
    >>> err = s.ssd(ex[5:13, 7:15], m)
    >>> tuple(int(i) for i in np.unravel_index(np.argmin(err), err.shape)), float(err.min()) < 1e-4
    ((5, 7), True)
    """

    def __init__(self, ex_pad: np.ndarray, n_pos: tuple[int, int], block: int, *, colour_bound: bool = True):
        h, w, C = ex_pad.shape
        self.ex = ex_pad
        self.n_pos = (int(n_pos[0]), int(n_pos[1]))
        self.block = int(block)
        self._energy: OrderedDict[bytes, np.ndarray] = OrderedDict()
        # The bound's colour basis: the leading principal axes of the exemplar's
        # colours (all of them for grey, or when the colours spread evenly).
        self.axes = None
        if C > 1 and colour_bound:
            var, axes = np.linalg.eigh(_scatter(ex_pad.reshape(-1, C)))
            var, axes = var[::-1], axes[:, ::-1]
            left = 1.0 - np.cumsum(var) / max(float(var.sum()), 1e-300)
            k = int(np.argmax(left <= BOUND_RESIDUAL)) + 1 if (left <= BOUND_RESIDUAL).any() else C
            if k < C:
                self.axes = np.ascontiguousarray(axes[:, :k], np.float32)
        # Images 0..C-1: the channels, C: their squares' sum; then the bound's
        # channels and their squares' sum (their spectra: :attr:`fs`).
        k = 0 if self.axes is None else self.axes.shape[1]
        self._channels, self._sq = list(range(C)), C
        self._bound_channels_idx, self._bound_sq = list(range(C + 1, C + 1 + k)), C + 1 + k if k else C
        self._fs = None
        self._bound_energy: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._coarse = None
        self._energy_max: dict[int, float] = {}
        self._invalid = None
        self._few = (None, None)  # (valid, its flat indices when they are few)
        self._coarse_bad = None  # (valid, factor, the coarse translations it leaves none of)
        self._masked: dict[int, tuple] = {}  # id(coarse energy map) -> (map, valid, map + inf mask)
        self._flat = np.ascontiguousarray(ex_pad).reshape(h * w, C)

    @property
    def fs(self) -> FixedSpectra:
        """The images' spectra, made on first use: a large exemplar's coarse search
        (:meth:`pick_coarse`) never reads them, and they are up to eight exemplar-sized arrays."""
        if self._fs is None:
            ex = self.ex
            h, w, C = ex.shape
            images = [ex[..., c] for c in range(C)] + [(ex.astype(np.float32) ** 2).sum(axis=-1)]
            if self.axes is not None:
                rot = (ex.reshape(-1, C) @ self.axes).reshape(h, w, -1)
                images += [rot[..., j] for j in range(rot.shape[-1])] + [(rot * rot).sum(axis=-1)]
            images = [np.ascontiguousarray(a, np.float32) for a in images]
            # Bands (large exemplars, synth.steps.placement.fixed_spectra) give the whole
            # output: only where that is the block grid.
            whole = self.n_pos == (h - self.block + 1, w - self.block + 1)
            self._fs = (fixed_spectra if whole else FixedSpectra)(images, (self.block, self.block))
        return self._fs

    def _bound_channels(self, a: np.ndarray) -> np.ndarray:
        return a if self.axes is None else a @ self.axes

    def pick_coarse(self, window, mask, tolerance: float, margin: float, rng, factor: int = 2,
                    valid=None, weights=None, candidates: int | None = None, screen: int | None = None):
        """:meth:`pick` among the blocks near the ``COARSE_CANDIDATES`` best of a coarse level.

        The exemplar's bound channels and the template are area-downscaled by
        ``factor`` (the template's cells weighted by their share of covered
        pixels); the cheapest coarse translations, each with the full-resolution
        translations within one pixel of it, get their exact error, and the
        paper's rule draws among those within ``1 + tolerance`` of the best of them.
        An approximation of :meth:`pick` (the true best may be missed); quilting
        uses it for exemplars with ``synth.methods.quilting.core.COARSE_SIDE``
        block positions or more along each axis, where the coarse transform
        costs a quarter of the full one, and for several exemplars' atlases of
        ``GROUP_COARSE_POSITIONS`` or more. ``valid`` and ``weights`` as in
        :meth:`pick`: a coarse translation is ranked when one of its
        full-resolution neighbours is allowed, and only allowed ones are refined.
        ``candidates``: coarse translations refined (default ``COARSE_CANDIDATES``);
        ``screen``: when larger, that many coarse translations are ranked again by
        the bound channels' SSD at their own (even) full-resolution translation
        and the best ``candidates`` of them refined.
        """
        from texcore.resample import area_resize

        f = int(factor)
        b = self.block
        bc = b // f
        if self._coarse is None or self._coarse[0] != f:
            rot = np.ascontiguousarray(self._bound_channels(self.ex), np.float32)
            h, w = rot.shape[:2]
            small = area_resize(rot[: h // f * f, : w // f * f], h // f, w // f)
            n_c = (min(self.n_pos[0] // f, h // f - bc + 1), min(self.n_pos[1] // f, w // f - bc + 1))
            self._coarse = (f, BlockSearch(np.ascontiguousarray(small), n_c, bc, colour_bound=False),
                            rot.reshape(h * w, -1))
        coarse, flat_rot = self._coarse[1], self._coarse[2]
        mask = np.asarray(mask, bool)
        m = mask[: bc * f, : bc * f].astype(np.float32)
        win = self._bound_channels(window[: bc * f, : bc * f]).astype(np.float32)
        mc = area_resize(m[..., None], bc, bc)[..., 0]
        wc = area_resize(win * m[..., None], bc, bc) / np.maximum(mc, 1e-12)[..., None]
        # Only the ranking matters here: the constant ``sum m T^2`` is left out and
        # the map stays the transform's float32, in place (no exemplar-sized
        # float64 copies per block).
        mc = np.ascontiguousarray(mc, np.float32)
        # The -2 of the cross term goes into the template: a power of two scales every
        # step of the transform exactly, so the map is the same bit for bit.
        wmc = np.ascontiguousarray(wc * mc[..., None], np.float32) * np.float32(-2.0)
        cost = coarse._correlate((i, wmc[..., c]) for c, i in enumerate(coarse._channels))
        energy = coarse.energy(mc)
        if valid is not None:  # +inf where no refined neighbour is allowed, folded into the energy
            energy = self._masked_energy(energy, valid, f, coarse.n_pos)
        cost += energy
        k = COARSE_CANDIDATES if candidates is None else int(candidates)
        if screen and screen > k:
            # Screened: the best ``screen`` coarse translations ranked again by the bound
            # channels' SSD at full resolution on their own (even) translation, the best
            # ``k`` of those refined.
            top = _smallest(cost, int(screen))
            cy, cx = np.divmod(top, coarse.n_pos[1])
            at = (np.minimum(f * cy, self.n_pos[0] - 1) * self.n_pos[1] + np.minimum(f * cx, self.n_pos[1] - 1))
            win_b = self._bound_channels(window).astype(np.float32)
            top = top[_smallest(self._gather_ssd(flat_rot, at, win_b, mask, np.float32), k)]
        else:
            top = _smallest(cost, k)
        cy, cx = np.divmod(top, coarse.n_pos[1])
        d = np.arange(-1, 2)
        fy = np.clip(f * cy[:, None, None] + d[None, :, None], 0, self.n_pos[0] - 1)
        fx = np.clip(f * cx[:, None, None] + d[None, None, :], 0, self.n_pos[1] - 1)
        idx = np.unique((fy * self.n_pos[1] + fx).ravel())
        if valid is not None:
            idx = idx[np.asarray(valid, bool).ravel()[idx]]
        # Exact among these: the bound channels' SSD first (a float32 gather of
        # one or two channels), the full error where it passes.
        rot = self._bound_channels(window).astype(np.float32)
        nz = np.nonzero(mask)
        lb = self._gather_ssd(flat_rot, idx, rot, mask, np.float32, nz)
        lb -= _DFT_REL * (2.0 * float(np.square(rot[nz], dtype=np.float64).sum()) + lb.max())  # float32 rounding
        upper = float(self._gather_ssd(self._flat, idx[[int(np.argmin(lb))]], window, mask, np.float64, nz)[0])
        idx = idx[lb <= upper * (1.0 + tolerance) + margin]
        err = self._gather_ssd(self._flat, idx, window, mask, np.float64, nz)
        best = float(err.min())
        cand = idx[err <= best * (1.0 + tolerance) + margin]
        return int(cand[weighted_draw(cand, rng, weights)]), best, len(cand)

    def _masked_energy(self, energy, valid, f: int, n_c) -> np.ndarray:
        """``energy`` (a coarse map) with +inf where :meth:`_coarse_invalid`; cached per map."""
        hit = self._masked.get(id(energy))
        if hit is None or hit[0] is not energy or hit[1] is not valid:
            hit = (energy, valid, np.where(self._coarse_invalid(valid, f, n_c), np.float32(np.inf), energy))
            self._masked[id(energy)] = hit
            if len(self._masked) > ENERGY_CACHE:
                del self._masked[next(iter(self._masked))]
        return hit[2]

    def _coarse_invalid(self, valid, f: int, n_c) -> np.ndarray:
        """The coarse translations none of whose refined neighbours (``f * c + (-1..1)``
        per axis, clipped as :meth:`pick_coarse` clips them) is in ``valid``; cached per ``valid``."""
        hit = self._coarse_bad
        if hit is not None and hit[0] is valid and hit[1] == f:
            return hit[2]
        v = np.asarray(valid, bool)
        ok = np.zeros(n_c, bool)
        for dy in (-1, 0, 1):
            ry = np.clip(f * np.arange(n_c[0]) + dy, 0, self.n_pos[0] - 1)
            for dx in (-1, 0, 1):
                rx = np.clip(f * np.arange(n_c[1]) + dx, 0, self.n_pos[1] - 1)
                ok |= v[np.ix_(ry, rx)]
        self._coarse_bad = (valid, f, ~ok)
        return self._coarse_bad[2]

    def _correlate(self, terms, then=None) -> np.ndarray:
        """``sum (template * image)`` over (image index, template) terms at every block
        position: float32, a view of the inverse transform (or the bands' output).
        ``then(rows, first_row)``: applied in place to the map's rows (each band's on
        its own thread)."""
        fs = self.fs
        if isinstance(fs, BandedSpectra):
            return fs.correlate(terms, dtype=None, then=then)
        out = fs.correlate(list(terms), dtype=None)[: self.n_pos[0], : self.n_pos[1]]
        if then is not None:
            then(out, 0)
        return out

    def energy(self, mask: np.ndarray, bound: bool = False) -> np.ndarray:
        """``(m * sum_c E_c^2)(t)`` for every position (float32), cached per mask
        (``bound``: of the bound's colour channels)."""
        cache = self._bound_energy if bound else self._energy
        key = (np.packbits(mask) if mask.dtype == bool else mask).tobytes() + bytes(str(mask.shape), "ascii")
        e = cache.get(key)
        if e is None:
            e = self._correlate([(self._bound_sq if bound else self._sq, mask.astype(np.float32))]).copy()
            cache[key] = e
            self._energy_max[id(e)] = float(e.max())
            if len(cache) > ENERGY_CACHE:
                del self._energy_max[id(cache.popitem(last=False)[1])]
        else:
            cache.move_to_end(key)
        return e

    def exact(self, idx: np.ndarray, window: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """The masked SSD of the blocks at flat positions ``idx``, directly in float64."""
        return self._gather_ssd(self._flat, idx, window, mask, np.float64)

    def _gather_ssd(self, flat_ex, idx, window, mask, dtype, nz=None):
        """SSD over the mask of the blocks at ``idx``, from the flattened image ``flat_ex``
        (``nz``: ``np.nonzero(mask)`` when the caller has it)."""
        w = self.ex.shape[1]
        my, mx = np.nonzero(mask) if nz is None else nz
        ref = window[my, mx].astype(dtype)
        pix = my * w + mx
        ey, ex = np.divmod(np.asarray(idx, np.intp), self.n_pos[1])
        start = ey * w + ex
        out = np.empty(idx.size)
        for i in range(0, idx.size, 256):
            d = np.take(flat_ex, start[i:i + 256, None] + pix, axis=0).astype(dtype, copy=False)
            d -= ref
            out[i:i + 256] = np.einsum("kpc,kpc->k", d, d, dtype=np.float64)
        return out

    def lower_bound(self, window, mask, valid=None) -> tuple[np.ndarray, float]:
        """A lower bound of the overlap SSD at every block position (float32, +inf
        where not ``valid``) and the exact SSD at its minimum (an upper bound of
        the best): the first step of :meth:`pick`."""
        bound = self.axes is not None
        win = window @ self.axes if bound else window
        mw = (win * mask[..., None]).astype(np.float32)
        const = float((mw.astype(np.float64) * win).sum())
        energy = self.energy(mask, bound)
        shift = np.float32(const - _DFT_REL * (const + self._energy_max[id(energy)]))
        if valid is not None and (self._invalid is None or self._invalid[0] is not valid):
            self._invalid = (valid, ~np.asarray(valid, bool))
        invalid = None if valid is None else self._invalid[1]

        def finish(part, r0):
            # In float32, in place (an exemplar-sized map per block): its rounding is
            # far below the margin taken off, which keeps it a lower bound.
            rows = slice(r0, r0 + len(part))
            part *= np.float32(-2.0)
            part += shift
            part += energy[rows]
            if invalid is not None:
                part[invalid[rows]] = np.inf

        # Flat indices of lb are row-major.
        lb = self._correlate(((i, mw[..., c]) for c, i in
                              enumerate(self._bound_channels_idx if bound else self._channels)), finish)
        first = int(np.argmin(lb))
        return lb, float(self.exact(np.array([first]), window, mask)[0])

    def pick(self, window, mask, tolerance: float, margin: float, rng, valid=None, weights=None):
        """The paper's choice: a block drawn uniformly among those whose overlap SSD is at
        most ``best * (1 + tolerance) + margin``; returns (flat index, best, candidates).

        Exact: every block passing the lower bound (the SSD in the leading colour
        channels, minus the DFT's rounding) gets its exact error, and the true
        candidates all pass it. ``valid`` (bool, ``n_pos``): the blocks allowed.
        The random draw is the one :func:`synth.methods.quilting.core._pick` makes;
        ``weights(cand) -> w`` draws candidate ``i`` with probability proportional
        to ``w[i]`` instead (several exemplars: each candidate's view's deficit).
        """
        mask = np.asarray(mask, bool)
        if valid is not None and valid is not self._few[0]:
            allowed = np.flatnonzero(valid)
            self._few = (valid, allowed if allowed.size <= EXACT_CAP else None)
        if valid is not None and self._few[1] is not None and (
                self._few[1].size * int(mask.sum()) <= EXACT_WORK * self.n_pos[0] * self.n_pos[1]):
            # Few blocks allowed (a lattice's phase, a tight mask): their exact
            # errors directly, the same rule without the exemplar-wide bound, and the
            # same candidates (the bound passes every one of them).
            allowed = self._few[1]
            err = self.exact(allowed, window, mask)
            best = float(err.min())
            cand = allowed[err <= best * (1.0 + tolerance) + margin]
            return int(cand[weighted_draw(cand, rng, weights)]), best, len(cand)
        lb, upper = self.lower_bound(window, mask, valid)
        passed = np.flatnonzero(lb <= upper * (1.0 + tolerance) + margin)
        if passed.size > EXACT_CAP:  # the bound prunes too little: every channel, by DFT
            err = self.ssd(window, mask).ravel()
            if valid is not None:
                err[~np.asarray(valid, bool).ravel()] = np.inf
            best = float(err.min())
            cand = np.flatnonzero(err <= best * (1.0 + tolerance) + margin)
        else:
            err = self.exact(passed, window, mask)
            best = float(err.min())
            cand = passed[err <= best * (1.0 + tolerance) + margin]
        return int(cand[weighted_draw(cand, rng, weights)]), best, len(cand)

    def ssd(self, window: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Sum of squared differences over the ``mask`` pixels of ``window`` (block x block x C),
        for every block position: float64 of shape ``n_pos``, clamped at 0."""
        return self._ssd(window, np.asarray(mask, bool), self._channels, False)

    def _ssd(self, window, mask, channels, bound):
        # ``mask``: bool, or float weights (a coarse level's share of each cell).
        mw = (window * mask[..., None]).astype(np.float32)
        const = float((mw.astype(np.float64) * window).sum())
        cross = self._correlate((i, mw[..., c]) for c, i in enumerate(channels))
        ssd = cross.astype(np.float64)
        ssd *= -2.0
        ssd += const
        ssd += self.energy(mask, bound)
        return np.maximum(ssd, 0.0, out=ssd)


def pick_among(searches, window, mask, tolerance: float, margin: float, rng, weights=None):
    """:meth:`BlockSearch.pick` over the blocks of several searches at once (several
    exemplars: the views searched for one block).

    The tolerance rule applies to the best exact error over all of them: each
    search's lower bound keeps the blocks within ``1 + tolerance`` of the smallest
    upper bound, those get their exact error, and the candidates are those within
    ``1 + tolerance`` of the best (plus ``margin``). ``searches``: (search, valid)
    pairs (``valid`` as in :meth:`BlockSearch.pick`, or None); ``weights(s) -> w``
    weighs search ``s``'s candidates (uniform when None or all 0). Returns
    (search index, flat index in it, best error, candidates).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ex = rng.random((40, 40, 3), dtype=np.float32)
    >>> a, b = BlockSearch(ex[:, :20], (33, 13), 8), BlockSearch(ex[:, 20:], (33, 13), 8)
    >>> m = np.zeros((8, 8), bool); m[:2] = True
    >>> s, i, best, k = pick_among([(a, None), (b, None)], ex[5:13, 27:35], m, 0.0, 1e-6, rng)
    >>> s, divmod(i, 13), best < 1e-4
    (1, (5, 7), True)
    """
    mask = np.asarray(mask, bool)
    bounds = [s.lower_bound(window, mask, v) for s, v in searches]
    thr = min(u for _, u in bounds) * (1.0 + tolerance) + margin
    passed = [np.flatnonzero(lb <= thr) for lb, _ in bounds]
    if sum(p.size for p in passed) > EXACT_CAP:  # the bound prunes too little: every channel, by DFT
        errs = []
        for (s, v) in searches:
            e = s.ssd(window, mask).ravel()
            if v is not None:
                e[~np.asarray(v, bool).ravel()] = np.inf
            errs.append(e)
        passed = [np.arange(e.size) for e in errs]
    else:
        errs = [s.exact(p, window, mask) for (s, _), p in zip(searches, passed)]
    best = min(float(e.min()) for e in errs if e.size)
    keep = [p[e <= best * (1.0 + tolerance) + margin] for p, e in zip(passed, errs)]
    which = np.concatenate([np.full(k.size, i, np.intp) for i, k in enumerate(keep)])
    cand = np.concatenate(keep)
    j = weighted_draw(which, rng, None if weights is None else lambda w: np.asarray(weights(w), np.float64))
    return int(which[j]), int(cand[j]), best, len(cand)
