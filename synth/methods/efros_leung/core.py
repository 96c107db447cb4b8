"""Efros-Leung non-parametric pixel synthesis, exact, with a batched fast path.

:func:`efros_leung_reference` visits the pixels one at a time, as the authors'
pseudo-code does (slow, obviously correct; a test oracle, private);
:func:`efros_leung` gives the same bytes for the same seed, but processes many
pixels per step and screens all candidate windows for them with one float32
matrix product, a rigorous rounding bound (Higham's gamma_n) keeping every
window that could be a candidate. How the batching keeps the visit order, the
random draws and the arithmetic identical, the speed design and the error
definition are in ``docs/efros_leung.md``.
"""
from __future__ import annotations

import math
import time

import numpy as np

from texcore.blas import single_thread_blas, use_one_blas_thread, worker_threads
from texcore.memory import check_memory
from texcore.params import InputWarning, ParameterError, largest_odd, warn
from texcore.progress import progress_bar

from ..._method import Job, Output, run_method
from ..._nearest import row_hash
from ...result import SynthesisResult
from ...steps.seams import seam_costs_from_source
from ...spec import EFROS_LEUNG

__all__ = ["efros_leung", "efros_leung_reference"]

_U32 = 2.0 ** -24          # unit roundoff of float32
_MAX_BATCH = 2048          # rows of one matrix product
_PAIR_ELEMS = 1 << 20      # float64 elements per exact-distance chunk
_CORE_MIN = 9              # smallest window screened in two stages (module docstring)
_CORE_MARGIN = 4           # the core is the central (window - _CORE_MARGIN)^2 positions
_DEDUPE = 8                # shortlisted windows per pixel from which equal windows are measured once
#: Multiply-adds a second of the window products on two cores (a 512 px grey exemplar to 256 px
#: and a 64 px colour one: 2.8e10 either way), for the estimate of a long run's time.
_RATE = 2.5e10
#: A run estimated longer than this (seconds on two cores) warns before it starts.
_LONG_RUN = 120.0


# ------------------------------------------------------------------- threads
# The fast path's matrix products split over up to 4 threads (texcore.blas.set_threads).
#: Window-matrix size (M x K) below which one thread does all the work.
_SPLIT_MIN = 1 << 18
#: Batches timed each way (alternately) at the start of every _PROBE_EVERY.
_PROBE, _PROBE_EVERY = 24, 400


# --------------------------------------------------------------------------- setup
class _State:
    """Everything both implementations share: validated inputs, canvas, candidates."""


def _gaussian(window, sigma):
    r = np.arange(window, dtype=np.float64) - window // 2
    g1 = np.exp(-(r * r) / (2.0 * sigma * sigma))
    return np.outer(g1, g1).ravel()


def _windows(img, window, wrap):
    """All windows of ``img`` (h, w, C): patches (M, L, C) and centres (M, 2)."""
    h, w, c = img.shape
    half = window // 2
    if wrap:
        rows = (np.arange(h)[:, None] + np.arange(-half, half + 1)[None, :]) % h
        cols = (np.arange(w)[:, None] + np.arange(-half, half + 1)[None, :]) % w
        centres_r, centres_c = np.arange(h), np.arange(w)
    else:
        nh, nw = h - window + 1, w - window + 1
        rows = np.arange(nh)[:, None] + np.arange(window)[None, :]
        cols = np.arange(nw)[:, None] + np.arange(window)[None, :]
        centres_r, centres_c = np.arange(nh) + half, np.arange(nw) + half
    return rows, cols, centres_r, centres_c


def _prepare(job: Job):
    st = _State()
    p = job.params
    ex = job.exemplar
    h, w, C = ex.shape
    window = p["window"]
    st.tileable, st.exemplar_tileable = job.tileable, p["exemplar_tileable"]
    if not st.exemplar_tileable:
        # Candidate windows must lie wholly inside the exemplar.
        window = job.clamp("window", window, largest_odd(min(h, w)),
                           f"the {job.shape_text} exemplar (windows lie inside it unless "
                           "{exemplar_tileable=})", values={"exemplar_tileable": True})
    st.err_threshold = p["err_threshold"]
    st.max_err_threshold0 = p["max_err_threshold"]
    st.sigma = window / 6.4 if p["sigma"] is None else p["sigma"]
    st.rng = job.rng
    st.window, st.half, st.C = window, window // 2, C
    st.L = window * window
    st.g = _gaussian(window, st.sigma)
    st.hole = job.mask is not None
    H, W = job.size
    known = ~job.mask if st.hole else None
    hidden = job.exemplar_mask
    if hidden is not None and not hidden.any():
        hidden = None   # hiding nothing: the same bytes as without a mask
    blocked = None
    if known is not None or hidden is not None:
        blocked = np.zeros((h, w), bool)
        if known is not None:
            blocked |= ~known
        if hidden is not None:
            blocked |= hidden

    # Candidate windows: wholly inside the exemplar (or wrapped), and for hole
    # filling wholly inside the known region.
    rows, cols, cr, cc = _windows(ex, window, st.exemplar_tileable)
    rr = np.repeat(np.arange(len(cr)), len(cc))
    ci = np.tile(np.arange(len(cc)), len(cr))
    if blocked is not None:
        # Unknown or hidden pixels per window from an integral image, in the
        # same raster order as (rr, ci).
        unk = blocked.astype(np.int64)
        if st.exemplar_tileable:
            unk = np.pad(unk, window // 2, mode="wrap")
        ii = np.zeros((unk.shape[0] + 1, unk.shape[1] + 1), np.int64)
        ii[1:, 1:] = unk.cumsum(0).cumsum(1)
        k = window
        sums = ii[k:, k:] - ii[:-k, k:] - ii[k:, :-k] + ii[:-k, :-k]
        inside = (sums == 0).ravel()
        rr, ci = rr[inside], ci[inside]
    M = len(rr)
    if M == 0:
        raise ParameterError(
            "window", f"no candidate window: no {window}x{window} window lies wholly in the known "
            "(unmasked, not hidden) pixels; use a smaller {window} or a smaller {mask}")
    D = st.L * C
    est = M * D * 4 * 2 + M * (D + st.L) * 4 + min(_MAX_BATCH, H * W) * M * 4 * 3 \
        + (H + window) * (W + window) * (C * 4 + 8) + _PAIR_ELEMS * 8 * 6
    check_memory(est, what=f"Efros-Leung synthesis with {M} candidate windows of "
                 f"{window}x{window}x{C}", allow_large=job.allow_large)
    st.patches = np.ascontiguousarray(
        ex[rows[rr][:, :, None], cols[ci][:, None, :]].reshape(M, st.L, C))
    st.cand_src = np.stack([cr[rr], cc[ci]], axis=1).astype(np.int32)
    st.cand_val = np.ascontiguousarray(st.patches[:, st.L // 2, :])
    st.M, st.D, st.H, st.W = M, D, H, W
    st.ex = ex

    # Padded canvas: the border is never written, so it reads as unknown.
    hp = st.half
    st.canvas = np.zeros((H + 2 * hp, W + 2 * hp, C), np.float32)
    st.filled = np.zeros((H + 2 * hp, W + 2 * hp), bool)
    st.source = np.full((H, W, 2), -1, np.int32)
    inner = (slice(hp, hp + H), slice(hp, hp + W))
    if st.hole:
        st.canvas[inner] = np.where(known[..., None], ex, 0.0)
        st.filled[inner] = known
        yy, xx = np.nonzero(known)
        st.source[yy, xx, 0], st.source[yy, xx, 1] = yy, xx
    else:
        # The 3x3 seed from a random place of the exemplar, at the output centre.
        # On a torus every place is the centre; there the seed straddles the
        # wrap-around corner, so the line where the growth fronts finally meet
        # (opposite the seed) runs through the middle of the image and the
        # wrap-around seam lies in the earliest, best-constrained growth.
        sh, sw = min(3, h, H), min(3, w, W)
        if hidden is None:
            r0 = int(st.rng.integers(0, h - sh + 1))
            c0 = int(st.rng.integers(0, w - sw + 1))
        else:
            # The seed comes from the centre of a random candidate window, which
            # holds no hidden pixel (a 1x1 seed for windows below 3).
            if window < 3:
                sh = sw = 1
            cy, cx = (int(v) for v in st.cand_src[int(st.rng.integers(0, M))])
            r0, c0 = (cy - sh // 2) % h, (cx - sw // 2) % w
        if st.tileable:
            y0, x0 = -(sh // 2), -(sw // 2)
        else:
            y0, x0 = (H - sh) // 2, (W - sw) // 2
        gy, gx = np.mgrid[0:sh, 0:sw]
        oy, ox = (y0 + gy) % H, (x0 + gx) % W
        ry, rx = (r0 + gy) % h, (c0 + gx) % w
        st.canvas[hp + oy, hp + ox] = ex[ry, rx]
        st.filled[hp + oy, hp + ox] = True
        st.source[oy, ox, 0] = ry
        st.source[oy, ox, 1] = rx
    st.inner = inner
    st.canvas_flat = st.canvas.reshape(-1, C)      # views: writes go to both
    st.filled_flat = st.filled.reshape(-1)
    wp = W + 2 * hp
    st.flat_offsets = (np.arange(window)[:, None] * wp + np.arange(window)[None, :]).ravel()
    st.to_fill = int(H * W - st.filled[inner].sum())
    seconds = st.to_fill * M * D / _RATE
    if seconds > _LONG_RUN:
        # Every pixel is compared with every window: a production size takes hours, silently.
        took = f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.0f} h"
        warn(InputWarning("size", f"Efros-Leung compares {st.to_fill} pixels with {M} windows each (about {took} "
                          "on 2 cores): try {method=} or a smaller {size}", {"method": "pixel-fast"}))
    st.max_err = st.max_err_threshold0
    st.relaxations = 0
    st.passes = 0
    st.errors = []
    st.params = {
        "window": window, "err_threshold": st.err_threshold,
        "max_err_threshold": st.max_err_threshold0, "sigma": st.sigma,
        "exemplar_tileable": st.exemplar_tileable,
    }
    return st


# ------------------------------------------------------------------ shared pieces
def _pass_list(st):
    """This pass's pixels in visit order and their uniform draws (uses the rng)."""
    f = st.filled[st.inner]
    count = np.zeros(f.shape, np.int8)
    fi = f.astype(np.int8)
    H, W = f.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy == 0 and dx == 0:
                continue
            if st.tileable:
                count += np.roll(fi, (dy, dx), axis=(0, 1))
            else:
                sy = slice(max(dy, 0), H + min(dy, 0))
                sx = slice(max(dx, 0), W + min(dx, 0))
                ty = slice(max(-dy, 0), H + min(-dy, 0))
                tx = slice(max(-dx, 0), W + min(-dx, 0))
                count[sy, sx] += fi[ty, tx]
    ys, xs = np.nonzero(~f & (count > 0))
    perm = st.rng.permutation(len(ys))
    order = perm[np.argsort(-count[ys[perm], xs[perm]], kind="stable")]
    u = st.rng.random(len(ys))
    return ys[order], xs[order], u


def _window_index(st, ys, xs):
    """Flat indices (N, L) into the padded canvas of the pixels' windows."""
    wp = st.W + 2 * st.half
    if not st.tileable:
        return (ys * wp + xs)[:, None] + st.flat_offsets[None, :]
    off = np.arange(-st.half, st.half + 1)
    r = (ys[:, None] + off[None, :]) % st.H + st.half
    c = (xs[:, None] + off[None, :]) % st.W + st.half
    return (r[:, :, None] * wp + c[:, None, :]).reshape(len(ys), st.L)


def _templates(st, ys, xs):
    """Neighbourhoods (N, L, C) float32, weights m*g (N, L) float64, W*C (N,)."""
    idx = _window_index(st, ys, xs)
    tmpl = st.canvas_flat[idx]
    weight = st.filled_flat[idx] * st.g[None, :]
    wc = np.cumsum(weight, axis=1)[:, -1] * st.C
    return tmpl, weight, wc


def _equal_windows(patches):
    """For each window, the index of the first window equal to it bit for bit (hashed, verified)."""
    M = len(patches)
    rows = patches.reshape(M, -1)
    h = np.concatenate([row_hash(rows[j:j + 4096]) for j in range(0, M, 4096)])
    order = np.argsort(h, kind="stable")
    runs = np.r_[True, h[order][1:] != h[order][:-1]]
    ids = np.empty(M, np.int64)
    ids[order] = order[np.flatnonzero(runs)[np.cumsum(runs) - 1]]  # a run's first is its lowest index
    dup = np.flatnonzero(ids != np.arange(M))
    for j in range(0, dup.size, 4096):
        part = dup[j:j + 4096]
        other = part[~(rows[part] == rows[ids[part]]).all(axis=1)]  # a hash collision
        ids[other] = other
    return ids


def _exact_distances(tmpl, weight, wc, patches):
    """Normalised masked SSD of paired rows, float64, independent of the other rows.

    ``tmpl`` (K or 1, L, C), ``weight`` (K or 1, L), ``wc`` (K or 1,) and
    ``patches`` (K, L, C) are paired row by row (size-1 rows broadcast). Only
    elementwise operations and sequential accumulations (explicit channel sum,
    ``cumsum``) are used, so a pair's value is the same bit for bit whatever else
    is in the call: the reference and the fast path decide on identical numbers.
    """
    diff = tmpl.astype(np.float64) - patches.astype(np.float64)
    diff *= diff
    sq = diff[..., 0] * weight if diff.shape[2] == 1 else diff[..., 0] + diff[..., 1]
    for ch in range(2, diff.shape[2]):
        sq += diff[..., ch]
    if diff.shape[2] > 1:
        sq *= weight
    ssd = np.cumsum(sq, axis=1)[:, -1]
    with np.errstate(invalid="ignore", divide="ignore"):
        d = ssd / wc
    return np.where(wc > 0, d, 0.0)


def _pick(d, u, err_threshold):
    """Index into ``d`` of the window picked by draw ``u`` among the candidates."""
    best = d.min()
    cands = np.flatnonzero(d <= best * (1.0 + err_threshold))
    n = len(cands)
    return int(cands[min(int(u * n), n - 1)])


def _output(st, extra) -> Output:
    """The core's output, with diagnostics and seam costs."""
    image = st.canvas[st.inner].copy()
    errors = np.concatenate(st.errors) if st.errors else np.zeros(0)
    diag = {
        "relaxations": int(st.relaxations),
        "max_err_threshold": float(st.max_err),
        "mean_error": float(np.mean(errors)) if len(errors) else 0.0,
        "passes": int(st.passes),
        "pixels_synthesized": int(len(errors)),
        "candidate_windows": int(st.M),
    }
    diag.update(extra)
    seam_ex = image if st.hole else st.ex
    seam = seam_costs_from_source(st.source, seam_ex, tileable=st.tileable,
                                  exemplar_tileable=st.exemplar_tileable or (st.hole and st.tileable))
    return Output(image=image, source=st.source, seam_cost=seam, diagnostics=diag,
                  params=dict(st.params))


def _write(st, ys, xs, cand):
    hp = st.half
    st.canvas[ys + hp, xs + hp] = st.cand_val[cand]
    st.filled[ys + hp, xs + hp] = True
    st.source[ys, xs] = st.cand_src[cand]


# ---------------------------------------------------------------------- reference
def efros_leung_reference(exemplar, size, *, window: int = 11, err_threshold: float = 0.1,
                          max_err_threshold: float = 0.3, sigma: float | None = None,
                          seed=0, tileable: bool = False, exemplar_tileable: bool = False,
                          blend: str = "auto", mask=None, exemplar_mask=None, channel_axis: int | None = -1,
                          progress: bool = False, allow_large: bool = False) -> SynthesisResult:
    """Efros-Leung synthesis one pixel at a time (slow, obviously correct).

    Same parameters and same output bytes as :func:`efros_leung`; kept to check
    the fast path. Each visited pixel is compared with every candidate window.

    References
    ----------
    Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(1).random((12, 12), dtype=np.float32)
    >>> efros_leung_reference(ex, 8, window=5).image.shape
    (8, 8)
    """
    return _run(_reference_core, exemplar, size, **_own_args(locals()))


def _own_args(args: dict) -> dict:
    """The keyword arguments of a public function (both share one signature)."""
    return {k: v for k, v in args.items() if k not in ("exemplar", "size")}


def _run(core, exemplar, size, *, window, err_threshold, max_err_threshold, sigma, seed, tileable,
         exemplar_tileable, blend, mask, exemplar_mask, channel_axis, progress, allow_large):
    return run_method(
        EFROS_LEUNG, core, exemplar, size, seed=seed, tileable=tileable,
        channel_axis=channel_axis, progress=progress, allow_large=allow_large, mask=mask,
        exemplar_mask=exemplar_mask,
        params=EFROS_LEUNG.arguments(locals()),
    )


def _reference_core(job: Job) -> Output:
    st = _prepare(job)
    patches64 = st.patches.astype(np.float64)
    with progress_bar(st.to_fill, "efros-leung (reference)", job.progress) as bar:
        remaining = st.to_fill
        while remaining:
            ys, xs, u = _pass_list(st)
            st.passes += 1
            errs, filled_now = [], 0
            for i in range(len(ys)):
                y, x = ys[i:i + 1], xs[i:i + 1]
                tmpl, weight, wc = _templates(st, y, x)
                d = _exact_distances(tmpl, weight, wc, patches64)
                j = _pick(d, u[i], st.err_threshold)
                if d[j] < st.max_err:
                    _write(st, y, x, np.array([j]))
                    errs.append(d[j])
                    filled_now += 1
            st.errors.append(np.array(errs, np.float64))
            remaining -= filled_now
            bar.update(filled_now)
            if filled_now == 0:
                st.max_err *= 1.1
                st.relaxations += 1
    return _output(st, {})


# ---------------------------------------------------------------------- fast path
def _segment_starts(keys):
    """Start of each run of equal values in a sorted 1-D array."""
    flags = np.empty(len(keys), bool)
    flags[:1] = True
    np.not_equal(keys[1:], keys[:-1], out=flags[1:])
    return np.flatnonzero(flags)


def _levels(st, ys, xs):
    """Batch level of each pixel: 1 + max level of the earlier pixels in its window.

    The pairs (pixel, earlier pixel of the pass in its window) come from one
    gather of a rank map; the longest-chain levels then follow by relaxing all
    pairs at once until nothing changes (as many sweeps as the chain is long).
    """
    n = len(ys)
    hp = st.half
    rank = np.full(st.filled.shape, -1, np.int64)
    rank[ys + hp, xs + hp] = np.arange(n)
    nb = rank.reshape(-1)[_window_index(st, ys, xs)]
    later, earlier = np.nonzero((nb >= 0) & (nb < np.arange(n)[:, None]))
    earlier = nb[later, earlier]
    lev = np.ones(n, np.int64)
    if len(later) == 0:
        return lev
    starts = _segment_starts(later)
    rows = later[starts]
    while True:
        new = np.maximum.reduceat(lev[earlier], starts) + 1
        if np.array_equal(new, lev[rows]):
            return lev
        lev[rows] = new


class _Matcher:
    """Float32 matrix-product screening of all windows, then exact distances."""

    def __init__(self, st):
        self.st = st
        M, L, C, D = st.M, st.L, st.C, st.D
        # Centring both sides on the exemplar mean leaves the SSD unchanged and
        # shrinks the magnitudes that the float32 error bound scales with.
        self.mu = st.patches.reshape(-1, C).mean(axis=0, dtype=np.float64).astype(np.float32)
        pc = st.patches - self.mu
        p2 = np.einsum("mlc,mlc->ml", pc, pc)
        # Rows: the cross term's patch values, the energy term's |P|^2 per window
        # position (shared by the channels: D + L rows, not 2D), and ones that add
        # the template's own energy.
        self.bt = np.empty((D + L + 1, M), np.float32)
        self.bt[:D] = pc.reshape(M, D).T
        self.bt[D:D + L] = p2.T
        self.bt[D + L] = 1.0
        self.maxp2 = float(p2.max(initial=0.0)) * (1 + 1e-5) + 1e-30
        n = D + 2 * L + C + 16
        self.gamma = n * _U32 / (1 - n * _U32)
        # Two-stage screening (windows >= _CORE_MIN): a product over the central
        # (window - 4)^2 positions only gives a lower bound of every window's error
        # (the weighted SSD of a subset of the known pixels, over the same total
        # weight); the full product, plus its rounding bound, of the window with
        # the row's best lower bound is an upper bound U of the minimum. Only the
        # windows whose lower bound (less its rounding bound) is within
        # (1 + err_threshold) U can be candidates; the full product is taken on
        # their union only. The core holds most of the Gaussian weight, so the
        # bound is tight (about 20 windows of 2916 survive per pixel at window 11),
        # and its window matrix (40 % of the full one) fits a core's L2 cache.
        w = st.window
        self.core = w >= _CORE_MIN
        if self.core:
            r = np.abs(np.arange(w) - w // 2)
            inner = (np.maximum(r[:, None], r[None, :]) <= (w - _CORE_MARGIN) // 2).ravel()
            self.core_pos = np.flatnonzero(inner)
            cross = (self.core_pos[:, None] * C + np.arange(C)[None, :]).ravel()
            self.core_cols = np.concatenate([cross, D + self.core_pos, [D + L]])
            screen = np.ascontiguousarray(self.bt[self.core_cols])
            # The rest of the product (the other positions and their energy) for
            # the survivors, gathered by window: (M, K_outer).
            self.outer_pos = np.flatnonzero(~inner)
            cross = (self.outer_pos[:, None] * C + np.arange(C)[None, :]).ravel()
            self.outer_cols = np.concatenate([cross, D + self.outer_pos, [D + L]])
            self.outer = np.ascontiguousarray(self.bt[self.outer_cols].T)
        else:
            screen = self.bt
        self.shortlisted = 0
        # The first window equal to each (None: not looked for yet; False: all differ).
        self.window_ids = None
        self.gemm_seconds = 0.0
        self.split_batches = 0
        # The batches are too small for OpenBLAS's own threads (see
        # single_thread_blas); the windows are split between our threads instead,
        # each multiplying its column block on one BLAS thread.
        # On a busy machine the threads mostly wait for each other, so both ways
        # are timed on the first batches of every _PROBE_EVERY and the faster
        # one is used until the next probe. The choice never changes the result.
        parts = worker_threads(None, 4) if M * screen.shape[0] >= _SPLIT_MIN else 1
        cuts = np.linspace(0, M, parts + 1).astype(int)
        self.whole = [(0, screen)]
        self.blocks = [(int(lo), screen[:, lo:hi]) for lo, hi in zip(cuts[:-1], cuts[1:])]
        self.pool = None
        self.batch_no = 0
        self.split = False
        self.probe = {False: [0.0, 0], True: [0.0, 0]}
        if parts > 1:
            from concurrent.futures import ThreadPoolExecutor
            self.pool = ThreadPoolExecutor(parts - 1, initializer=use_one_blas_thread)

    def _choose(self):
        """Split over threads for this batch? (Probing alternates both ways.)"""
        if self.pool is None:
            return False
        k = self.batch_no % _PROBE_EVERY
        self.batch_no += 1
        if k == 0:
            self.probe = {False: [0.0, 0], True: [0.0, 0]}
        if k < _PROBE:
            return bool(k % 2)
        if k == _PROBE:
            (t1, n1), (t2, n2) = self.probe[False], self.probe[True]
            self.split = t2 / max(n2, 1) < t1 / max(n1, 1)
        return self.split

    def close(self):
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None

    @staticmethod
    def _block(a, bt, out):
        np.matmul(a, bt, out=out)

    def _product(self, a):
        """``a @ screen`` (split over threads when that is faster) and its time."""
        split = self._choose()
        blocks = self.blocks if split else self.whole
        g = np.empty((len(a), self.st.M), np.float32)
        t = time.perf_counter()
        futures = [self.pool.submit(self._block, a, bt, g[:, lo:lo + bt.shape[1]])
                   for lo, bt in blocks[1:]]
        lo, bt = blocks[0]
        self._block(a, bt, g[:, lo:lo + bt.shape[1]])
        for f in futures:
            f.result()
        dt = time.perf_counter() - t
        self.gemm_seconds += dt
        self.probe[split][0] += dt
        self.probe[split][1] += len(a)
        self.split_batches += split
        return g

    def _tol(self, es):
        """Bound of |computed - exact| of a row's products (see match)."""
        es64 = np.maximum(es.astype(np.float64), 0.0)
        return 3.0 * self.gamma * (np.sqrt(es64) + math.sqrt(self.maxp2 / self.st.C)) ** 2 \
            * 1.01 + 1e-12

    def _exact(self, tmpl, weight, wc, pix, cand):
        """:func:`_exact_distances` of the shortlisted (pixel, window) pairs, a chunk at a time.

        Where a flat region ties every window the shortlist is the whole exemplar per pixel:
        equal windows then give the same distance bit for bit, so each is measured once
        (pixel-fast's seamless band of a flat 512 px image: 20 s, nearly all of it here).
        """
        st, inv = self.st, None
        if len(pix) > _DEDUPE * max(1, len(tmpl)) and self.window_ids is not False:
            if self.window_ids is None:
                ids = _equal_windows(st.patches)
                self.window_ids = False if (ids == np.arange(st.M)).all() else ids
            if self.window_ids is not False:
                key = pix.astype(np.int64) * st.M + self.window_ids[cand]
                _, keep, inv = np.unique(key, return_index=True, return_inverse=True)
                pix, cand = pix[keep], cand[keep]
        d = np.empty(len(pix), np.float64)
        step = max(1, _PAIR_ELEMS // max(1, st.D))
        for a0 in range(0, len(pix), step):
            p, c = pix[a0:a0 + step], cand[a0:a0 + step]
            d[a0:a0 + step] = _exact_distances(tmpl[p], weight[p], wc[p], st.patches[c])
        return d if inv is None else d[inv]

    def match(self, tmpl, weight, wc, u):
        """Picked candidate index and its error for each row."""
        st = self.st
        n, L, D = len(tmpl), st.L, st.D
        tc = tmpl - self.mu
        s = np.divide(1.0, wc, out=np.zeros_like(wc), where=wc > 0)
        sw = (weight * s[:, None]).astype(np.float32)
        a = np.empty((n, D + L + 1), np.float32)
        a[:, :D] = (tc * (-2.0 * sw)[:, :, None]).reshape(n, D)
        a[:, D:D + L] = sw
        e_pos = np.einsum("nlc,nlc->nl", tc, tc) * sw
        es = e_pos.sum(axis=1)
        a[:, D + L] = es
        # Normalised SSD = s * (E_T - 2 T.P + m.P^2), for every window at once.
        # |g - exact| <= tol: gamma_n times the sum of the magnitudes of the terms,
        # which Cauchy-Schwarz bounds by s (sqrt(E_T) + sqrt(W max|P|^2))^2 (W s = 1/C);
        # tripled to cover the rounding of the inputs, centring and E_T itself.
        # (The same bound holds for the core's products: a subset of the terms.)
        tol = self._tol(es)
        if self.core:
            a1 = a[:, self.core_cols]
            es1 = e_pos[:, self.core_pos].sum(axis=1)
            a1[:, -1] = es1
            g1 = self._product(a1)
            # g1 ~ a lower bound of each window's error (within tol1); the full
            # product of the row's best lower bound (within tol of that window's
            # error) bounds the minimum error from above. A full product is the
            # core part (g1) plus the outer part: one more rounding, well inside
            # tol's margin (its n counts far more terms than a row has).
            a2 = a[:, self.outer_cols]
            a2[:, -1] = e_pos[:, self.outer_pos].sum(axis=1)
            j0 = g1.argmin(axis=1)
            top = g1[np.arange(n), j0] + np.einsum("nk,nk->n", a2, self.outer[j0])
            top = np.maximum(top.astype(np.float64), 0.0) + tol
            bound1 = ((1.0 + st.err_threshold) * top + self._tol(es1)) * (1 + 4 * _U32)
            keep = g1 <= bound1.astype(np.float32)[:, None]
            # The survivors hold the window of the minimum and every candidate: the
            # full product on their union (sorted: raster order kept) shortlists them.
            cols = np.flatnonzero(keep.any(axis=0))
            t = time.perf_counter()
            g = self.outer[cols] @ np.ascontiguousarray(a2.T)  # (2x faster than a2.T)
            g += g1[:, cols].T
            self.gemm_seconds += time.perf_counter() - t
            # The minimum over the union is no smaller than the true one, so the
            # bound below still admits every candidate.
            best = np.maximum(g.min(axis=0).astype(np.float64), 0.0)
            bound = ((1.0 + st.err_threshold) * (best + tol) + tol) * (1 + 4 * _U32)
            pix, c = np.divmod(np.flatnonzero(g.T <= bound.astype(np.float32)[:, None]),
                               len(cols))
            cand = cols[c]
        else:
            g = self._product(a)
            # The SSD is clamped at 0 (the expanded form can dip below it); clamping
            # the row minimum is the same as clamping every entry for what follows.
            best = np.maximum(g.min(axis=1).astype(np.float64), 0.0)
            bound = ((1.0 + st.err_threshold) * (best + tol) + tol) * (1 + 4 * _U32)
            bound = bound.astype(np.float32)[:, None]
            # (flatnonzero + divmod: ten times faster than a 2-D nonzero here.)
            pix, cand = np.divmod(np.flatnonzero(g <= bound), st.M)
        self.shortlisted += len(pix)
        d = self._exact(tmpl, weight, wc, pix, cand)
        # Segmented version of _pick: the shortlist is sorted by (pixel, window).
        if len(pix) == n:                     # one shortlisted window per pixel
            return cand, d
        starts = _segment_starts(pix)
        best = np.minimum.reduceat(d, starts)
        ok = d <= (best * (1.0 + st.err_threshold))[pix]
        counts = np.add.reduceat(ok.astype(np.int64), starts)
        okpos = np.flatnonzero(ok)
        first = np.cumsum(counts) - counts
        k = np.minimum((u * counts).astype(np.int64), counts - 1)
        chosen = okpos[first + k]
        return cand[chosen], d[chosen]


def _grow(st, matcher, progress):
    """The growth passes of the fast path; returns the number of batches."""
    batches = 0
    cap = max(1, min(_MAX_BATCH, (64 << 20) // (4 * st.M)))
    with progress_bar(st.to_fill, "efros-leung", progress) as bar, single_thread_blas():
        remaining = st.to_fill
        while remaining:
            ys, xs, u = _pass_list(st)
            st.passes += 1
            n = len(ys)
            lev = _levels(st, ys, xs)
            err = np.full(n, np.nan)
            by_level = np.argsort(lev, kind="stable")
            bounds = np.flatnonzero(np.diff(lev[by_level])) + 1
            for group in np.split(by_level, bounds):
                for b0 in range(0, len(group), cap):
                    idx = group[b0:b0 + cap]
                    by, bx = ys[idx], xs[idx]
                    tmpl, weight, wc = _templates(st, by, bx)
                    cand, d = matcher.match(tmpl, weight, wc, u[idx])
                    acc = d < st.max_err
                    if acc.all():
                        _write(st, by, bx, cand)
                        err[idx] = d
                    else:
                        _write(st, by[acc], bx[acc], cand[acc])
                        err[idx[acc]] = d[acc]
                    batches += 1
            done = ~np.isnan(err)
            st.errors.append(err[done])
            filled_now = int(done.sum())
            remaining -= filled_now
            bar.update(filled_now)
            if filled_now == 0:
                st.max_err *= 1.1
                st.relaxations += 1
    return batches


def efros_leung(exemplar, size, *, window: int = 11, err_threshold: float = 0.1,
                max_err_threshold: float = 0.3, sigma: float | None = None, seed=0,
                tileable: bool = False, exemplar_tileable: bool = False, blend: str = "auto",
                mask=None, exemplar_mask=None, channel_axis: int | None = -1, progress: bool = False,
                allow_large: bool = False) -> SynthesisResult:
    """Texture synthesis by non-parametric sampling (Efros & Leung), exact and batched.

    Grows the output from a 3x3 seed taken at a random place of the exemplar,
    layer by layer: each pass lists the unfilled pixels that touch filled ones
    (8-neighbourhood), permutes them randomly, then stable-sorts them by decreasing
    number of filled neighbours. Each pixel takes the centre of a window picked
    uniformly among those whose error (Gaussian-weighted SSD over the known pixels
    of its neighbourhood, see the module docstring) is within
    ``(1 + err_threshold)`` of the best. Gives the same bytes as
    :func:`efros_leung_reference` for the same seed, many pixels per matrix product.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        The example texture, float in [0, 1] (or integers, scaled); any C in 1..16
        (alpha is synthesized like colour). With ``mask`` it is the image to repair.
        A 1x1 exemplar works with ``window=1`` or ``exemplar_tileable``.
    size : int or (height, width)
        Output size. With ``mask``: None or the exemplar's own (h, w).
    window : int
        Odd neighbourhood side (default 11). Without ``exemplar_tileable`` a
        window larger than the exemplar is clamped to the largest odd side that
        fits, with a :class:`~texcore.params.ClampWarning` (recorded in
        ``diagnostics["clamped"]``); a window as large as the exemplar leaves
        one candidate (per axis).
    err_threshold : float
        Candidates are the windows with error <= (1 + err_threshold) x the best.
    max_err_threshold : float
        A pixel is filled only when its picked window's error (module docstring:
        a weighted mean squared difference per channel) is below this; when a
        whole pass fills nothing it grows by 10 % (``diagnostics["relaxations"]``).
        At least 1e-6.
    sigma : float or None
        Gaussian weight's standard deviation in pixels; None: ``window / 6.4``.
    seed : int or numpy.random.Generator
        Same input, parameters and seed give the same bytes.
    tileable : bool
        Toroidal neighbourhoods on the output, so it tiles seamlessly.
    exemplar_tileable : bool
        Candidate windows wrap around the exemplar (all h x w centres).
    blend : {"auto", "none", "poisson"}
        Gradient-domain blending of the seams (:mod:`synth.steps.blend`): ``"auto"`` a hole
        fill's, whose known pixels (kept bit-identical) cannot move to meet it, unless the
        image is of flat colours (:func:`texcore.colour.flat_colours`: a blend would smear its
        edges); ``"poisson"`` every output's; blended pixels get ``source = -1``.
    mask : array_like of bool, (h, w), optional
        Hole filling: True marks the pixels of ``exemplar`` to synthesize, from the
        windows lying wholly in its unmasked pixels (ValueError when there are
        none). Unmasked pixels come out bit-identical; their ``source`` is
        themselves. A mask selecting no pixel returns the input unchanged, with
        an :class:`~texcore.params.InputWarning`.
    exemplar_mask : array_like of bool, (h, w), optional
        True marks exemplar pixels that must never be copied: candidate windows
        avoid them. A mask hiding every pixel is an error.
    channel_axis : int or None
        Axis of the channels of a 3-D exemplar; None for 2-D.
    progress : bool
        Show a progress bar on stderr (only on a terminal).
    allow_large : bool
        Skip the memory check.

    Returns
    -------
    SynthesisResult
        ``image`` (layout of the exemplar), ``source`` (exemplar (row, col) of every
        pixel: ``image[y, x] == exemplar[source[y, x]]``), ``diagnostics`` with
        ``relaxations`` (times ``max_err_threshold`` grew), ``max_err_threshold``
        (final), ``mean_error`` (mean error of the picked windows of the synthesized
        pixels), ``passes``, ``pixels_synthesized``, ``candidate_windows`` (M),
        ``batches``, ``mean_batch``, ``mean_shortlist`` (windows per pixel given an
        exact distance), ``gemm_seconds``, ``threaded_batches``, ``detect_seconds``.
        ``seam_cost`` from :func:`synth.steps.seams.seam_costs_from_source`; ``flags`` from
        :func:`synth.detect.detect_failures`.

    Raises
    ------
    ValueError
        Even window, size < 1, non-finite input, bad thresholds, a mask of the
        wrong shape or without any candidate window (:class:`~texcore.params.ParameterError`).

    Warns
    -----
    InputWarning
        When the run would take more than about two minutes on two cores (every pixel is
        compared with every window: a 512 px exemplar to 1024 px is some 20 minutes), naming
        ``method="pixel-fast"``, its fast counterpart.

    References
    ----------
    Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999; and the
    authors' pseudo-code (https://people.eecs.berkeley.edu/~efros/research/NPS/alg.html).
    Higham. Accuracy and Stability of Numerical Algorithms, 2nd ed., 2002, ch. 3
    (the dot-product error bound used to screen windows safely).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(1).random((24, 24, 3), dtype=np.float32)
    >>> res = efros_leung(ex, (16, 20), window=7, seed=3)
    >>> res.image.shape, res.source.shape
    ((16, 20, 3), (16, 20, 2))
    >>> bool((res.image == ex[res.source[..., 0], res.source[..., 1]]).all())
    True
    """
    return _run(_core, exemplar, size, **_own_args(locals()))


def _core(job: Job) -> Output:
    st = _prepare(job)
    matcher = _Matcher(st) if st.to_fill else None
    try:
        batches = _grow(st, matcher, job.progress)
    finally:
        if matcher is not None:
            matcher.close()
    synthesized = sum(len(e) for e in st.errors)
    extra = {
        "batches": int(batches),
        "mean_batch": float(synthesized / batches) if batches else 0.0,
        "mean_shortlist": float(matcher.shortlisted / max(1, synthesized)) if matcher else 0.0,
        "gemm_seconds": float(matcher.gemm_seconds) if matcher else 0.0,
        "threaded_batches": int(matcher.split_batches) if matcher else 0,
    }
    return _output(st, extra)
