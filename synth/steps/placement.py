"""Patch placement for graph-cut textures: matching costs and sampling.

For a window ``O`` of the output (shape (ph, pw, C)) with a mask ``m`` of the
pixels that count (covered output pixels, optionally restricted to a sub-patch),
the cost of copying the exemplar block at ``e`` into the window is the mean
squared difference over the masked pixels,

    C(e) = sum_m (O - E_e)^2 / (|m| C)
         = (sum m O^2 - 2 (mO * E)(e) + (m * sum_c E^2)(e)) / (|m| C),

where ``*`` is cross-correlation. The three terms are computed for every
exemplar position at once with ``cv2.matchTemplate`` (TM_CCORR, DFT based for
large templates), so partial overlaps of any shape cost the same as full ones.
Only the window around the region being filled is read, which keeps the work
per patch independent of the output size.
"""
from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.lib.stride_tricks import as_strided

__all__ = ["masked_ssd", "masked_ssd_sum", "valid_block_costs", "sample_log_weights", "draw_weighted",
           "choose_offset", "CoarseToFine", "block_origins", "ExemplarGroups", "FixedSpectra"]


def block_origins(extent: int, block: int, step: int, *, tileable: bool = False,
                  inside: bool = False) -> list[int]:
    """Origins of blocks of side ``block``, at most ``step`` apart, covering [0, extent).

    ``tileable``: on a torus of circumference ``extent``, ``max(2, ceil(extent / step))``
    origins spread evenly (``i * extent // n``), so every overlap, the wrap-around one
    included, is at least ``block - step``. Otherwise origins ``0, step, 2 step, ...``
    until a block reaches ``extent`` (the last may run past it: the caller crops, as
    quilting does), or with ``inside`` spread evenly over ``[0, extent - block]`` so
    every block lies inside (graph cut's windows).

    Examples
    --------
    >>> block_origins(100, 32, 26), block_origins(100, 32, 26, inside=True)
    ([0, 26, 52, 78], [0, 23, 45, 68])
    >>> block_origins(100, 32, 26, tileable=True)
    [0, 25, 50, 75]
    """
    if tileable:
        n = max(2, math.ceil(extent / step))
        return [(i * extent) // n for i in range(n)]
    if extent <= block:
        return [0]
    n = math.ceil((extent - block) / step) + 1
    if not inside:
        return [i * step for i in range(n)]
    return [int(round(i * (extent - block) / (n - 1))) for i in range(n)]


class ExemplarGroups:
    """Several exemplars in one atlas: each placement draws from one of them, the
    one drawn in proportion to how far its share of the output lags its target.

    With several views of one material the best match over the whole atlas keeps
    returning to the same few views (issue 24: one of four 256 px views took 0 %
    of a graph-cut output), while the peer and Kwatra et al.'s random placement
    sample every example. Here the exemplar is drawn first, with probability
    proportional to its *deficit* ``max(0, t_g (N + n) - u_g)`` (``t_g`` its share
    of the copyable pixels, ``u_g`` the output pixels it holds, ``N`` their sum,
    ``n`` the pixels the placement will take): the deficits sum to ``n``, so one
    is always positive, and a share that runs ahead gets no placements until the
    others catch up. The match is then made within that exemplar only, which also
    divides the search by the number of exemplars.

    Parameters
    ----------
    groups : ndarray of int, (h, w)
        The exemplar each atlas pixel belongs to (``-1``: none); each group's
        pixels should fill its bounding box (the atlas's rectangles), since a
        placement in group ``g`` searches that box.
    valid : ndarray of bool, (h, w), optional
        Atlas pixels that may be copied; a group's target share is its valid area.

    Examples
    --------
    >>> g = np.repeat(np.arange(2), 4)[None].repeat(3, 0)  # two 3x4 exemplars side by side
    >>> eg = ExemplarGroups(g)
    >>> eg.boxes, eg.target.tolist()
    ([(0, 0, 3, 4), (0, 4, 3, 8)], [0.5, 0.5])
    >>> eg.usage[:] = [10, 0]
    >>> eg.draw(4, np.random.default_rng(0))  # group 0 is 7 pixels ahead: group 1
    1
    """

    def __init__(self, groups: np.ndarray, valid: np.ndarray | None = None):
        g = np.asarray(groups)
        if g.ndim != 2 or not np.issubdtype(g.dtype, np.integer):
            raise ValueError(f"exemplar_groups must be a 2-D integer array, got {g.dtype} {g.shape}")
        self.groups = np.ascontiguousarray(g, np.int32)
        n = int(g.max()) + 1 if g.size else 0
        self.n = n
        ok = g >= 0 if valid is None else (g >= 0) & np.asarray(valid, bool)
        area = np.bincount(g[ok], minlength=n).astype(np.float64)
        self.target = area / max(area.sum(), 1.0)
        self.boxes = []
        for i in range(n):
            ys, xs = np.nonzero(g == i)
            self.boxes.append((int(ys.min()), int(xs.min()), int(ys.max()) + 1, int(xs.max()) + 1)
                              if ys.size else (0, 0, 0, 0))
        self.usage = np.zeros(n, np.int64)
        self.draws = [0] * n  # placements drawn from each group

    def shares(self) -> np.ndarray:
        """Each group's share of the output pixels counted so far."""
        return self.usage / max(int(self.usage.sum()), 1)

    def count(self, src: np.ndarray, sign: int = 1) -> None:
        """Add (``sign=-1``: remove) output pixels copied from atlas coordinates ``src`` (n, 2)."""
        if src.size:
            k = self.groups[src[:, 0], src[:, 1]]
            self.usage += sign * np.bincount(k[k >= 0], minlength=self.n)

    def deficits(self, n_new: int, allowed=None) -> np.ndarray | None:
        """Each group's weight for the next placement of ``n_new`` pixels: its deficit
        (the target share where every allowed group is ahead); None when no group is allowed."""
        ok = self.target > 0
        if allowed is not None:
            ok &= np.asarray(allowed, bool)
        if not ok.any():
            return None
        total = float(self.usage.sum()) + max(int(n_new), 1)
        deficit = np.where(ok, np.maximum(self.target * total - self.usage, 0.0), 0.0)
        if deficit.sum() <= 0:  # every allowed group is ahead: by target share
            deficit = np.where(ok, self.target, 0.0)
        return deficit

    def draw(self, n_new: int, rng: np.random.Generator, allowed=None) -> int | None:
        """The group of the next placement (None when no group is allowed)."""
        deficit = self.deficits(n_new, allowed)
        if deficit is None:
            return None
        g = draw_weighted(deficit, rng)
        self.draws[g] += 1
        return g


def masked_ssd_sum(
    exemplar: np.ndarray,
    exemplar_sq: np.ndarray,
    window: np.ndarray,
    mask: np.ndarray,
) -> np.ndarray:
    """Sum of squared differences over the masked window pixels, for every exemplar block.

    The expanded form sum(M E^2) - 2 sum(M T E) + sum(M T^2): plain
    correlations (cv2.matchTemplate picks direct or DFT), about twice as fast
    as cv2's masked TM_SQDIFF. Clamped at 0, where DFT round-off dips below
    it. Shapes as in :func:`masked_ssd`; float64.
    """
    m = np.ascontiguousarray(mask, dtype=np.float32)
    mw = np.ascontiguousarray(window * m[..., None], dtype=np.float32)
    const = float((mw.astype(np.float64) * window).sum())
    # The cross term a channel at a time, summed in float64: OpenCV's multi-channel
    # correlation holds every channel's double-precision DFT at once (38 MB for a 342 px
    # window on a 1024 px RGB exemplar, the peak of a graph cut refinement; 18 MB so, and
    # up to 2x faster). Its sum rounds unlike OpenCV's in the last float32 bits.
    ssd = np.zeros((exemplar.shape[0] - m.shape[0] + 1, exemplar.shape[1] - m.shape[1] + 1))
    for c in range(exemplar.shape[2]):
        ssd -= cv2.matchTemplate(np.ascontiguousarray(exemplar[..., c]), np.ascontiguousarray(mw[..., c]),
                                 cv2.TM_CCORR)
    ssd *= 2.0
    ssd += const
    ssd += cv2.matchTemplate(exemplar_sq, m, cv2.TM_CCORR)
    return np.maximum(ssd, 0.0, out=ssd)


class FixedSpectra:
    """Correlations of fixed images with changing templates, the images' DFTs computed once.

    ``cv2.matchTemplate`` transforms the image at every call; a hole fill
    correlates the same image (its known pixels) with a new window at every
    placement, so here each image is transformed once, a call transforms the
    templates only, and a weighted sum of correlations is one inverse
    transform (correlation is linear). Values are those of
    ``cv2.matchTemplate(..., TM_CCORR)`` up to float32 DFT round-off.

    Parameters
    ----------
    images : sequence of ndarray, (h, w) each
        The fixed images (float32).
    max_template : (int, int)
        The largest template the calls pass.
    max_pad : int
        The most the image is padded with zeros on any side (see :meth:`correlate`).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a, t = rng.random((40, 50), dtype=np.float32), rng.random((8, 6), dtype=np.float32)
    >>> fs = FixedSpectra([a], (8, 6))
    >>> got = fs.correlate([(0, t)])
    >>> bool(np.allclose(got, cv2.matchTemplate(a, t, cv2.TM_CCORR), atol=1e-3))
    True
    """

    def __init__(self, images, max_template, max_pad: int = 0):
        h, w = images[0].shape[:2]
        self.shape = (h, w)
        self.max_pad = int(max_pad)
        # Circular correlation equals the zero-padded one when the transform
        # holds the image plus the padding on both sides.
        self.n = (cv2.getOptimalDFTSize(max(h + 2 * self.max_pad, int(max_template[0]))),
                  cv2.getOptimalDFTSize(max(w + 2 * self.max_pad, int(max_template[1]))))
        self._buf = np.zeros(self.n, np.float32)  # one zero-padded input for every transform
        self.spectra = [self._dft(a) for a in images]

    def fits(self, pad) -> bool:
        """Whether :meth:`correlate` takes this ``pad`` (top, bottom, left, right)."""
        return max(int(p) for p in pad) <= self.max_pad

    @classmethod
    def of_valid(cls, exemplar_valid, exemplar_sq_valid, valid, max_template, max_pad: int = 0):
        """The spectra :func:`valid_block_costs` reads (its first three arguments)."""
        ev = exemplar_valid if exemplar_valid.ndim == 3 else exemplar_valid[..., None]
        images = [np.ascontiguousarray(ev[..., c], np.float32) for c in range(ev.shape[-1])]
        return cls(images + [np.ascontiguousarray(exemplar_sq_valid, np.float32),
                             np.ascontiguousarray(valid, np.float32)], max_template, max_pad)

    def _dft(self, a):
        buf, (h, w) = self._buf, a.shape[:2]
        buf[:h, :w] = a
        out = cv2.dft(buf, nonzeroRows=h)
        buf[:h, :w] = 0.0
        return out

    def correlate(self, terms, pad=(0, 0, 0, 0), cache: dict | None = None, dtype=np.float64):
        """``sum_k weight_k * matchTemplate(pad(images[i_k]), template_k, TM_CCORR)``.

        ``terms``: (image index, template) pairs, or (image index, template,
        weight); ``pad`` (top, bottom, left, right): zeros around the image, at
        most ``max_pad``; ``cache``: a dict shared by calls with the same
        templates (each is transformed once; keyed by the array's ``id``).
        Shape ``(h + top + bottom - th + 1, w + left + right - tw + 1)``, as
        ``dtype`` (None: the transform's float32, a view of it without ``pad``).
        """
        top, bottom, left, right = (int(p) for p in pad)
        if not self.fits(pad):
            raise ValueError(f"pad {pad} exceeds max_pad={self.max_pad}")
        th, tw = terms[0][1].shape[:2]
        acc = None
        seen: dict = {} if cache is None else cache  # a template given twice is transformed once
        for term in terms:
            i, t = term[0], term[1]
            hit = seen.get(id(t))
            if hit is None or hit[0] is not t:  # the object itself, not a reused id
                hit = seen[id(t)] = (t, self._dft(np.asarray(t, np.float32)))
            prod = cv2.mulSpectrums(self.spectra[i], hit[1], 0, conjB=True)
            if len(term) > 2 and term[2] != 1:
                prod *= np.float32(term[2])
            acc = prod if acc is None else cv2.add(acc, prod)
        full = cv2.idft(acc, flags=cv2.DFT_REAL_OUTPUT | cv2.DFT_SCALE)
        ny, nx = self.shape[0] + top + bottom - th + 1, self.shape[1] + left + right - tw + 1
        # Circular correlation: offset -top is row n - top, which holds the zeros
        # of the padding as long as n >= h + pad.
        if not (top or left):
            out = full[:ny, :nx]
            return out if dtype is None else out.astype(dtype)
        # Rows -top..ny-top-1 (mod n) are two slices, as are the columns: copied
        # (and cast) by slices, a fifth of the time of the equivalent fancy index.
        out = np.empty((ny, nx), full.dtype if dtype is None else dtype)
        n0, n1 = self.n
        ry = [(slice(0, top), slice(n0 - top, n0))] if top else []
        rx = [(slice(0, left), slice(n1 - left, n1))] if left else []
        ry.append((slice(top, ny), slice(0, ny - top)))
        rx.append((slice(left, nx), slice(0, nx - left)))
        for oy, fy in ry:
            for ox, fx in rx:
                out[oy, ox] = full[fy, fx]
        return out


#: Images of at least this many pixels are correlated in two bands of rows on two threads
#: (:func:`fixed_spectra`): a correlation with a 528 px image 0.99 -> 0.58 ms, 1024 px
#: 4.5 -> 2.6 ms, 512 px with a 48 px template 0.87 -> 0.68 ms, but 256 px 0.22 -> 0.24 ms.
BAND_MIN_PIXELS = 384 * 384
#: Gathered float32 sample values per chunk of :class:`CoarseToFine`'s refined candidates.
_GATHER_ELEMENTS = 1 << 18


def fixed_spectra(images, max_template, max_pad: int = 0):
    """:class:`BandedSpectra` of ``images`` where they are large enough for two bands to pay
    (``BAND_MIN_PIXELS``, at least twice the template's height), else :class:`FixedSpectra`."""
    h, w = images[0].shape[:2]
    banded = h * w >= BAND_MIN_PIXELS and h >= 2 * int(max_template[0])
    return (BandedSpectra if banded else FixedSpectra)(images, max_template, max_pad)


class BandedSpectra:
    """:class:`FixedSpectra` of two bands of the images' rows, correlated on two threads.

    One template's correlation with a 512 px image is about a millisecond of
    transforms, and a search waits for it with the second core idle. The image's
    top half (with ``max_template[0] - 1`` rows of the bottom one) gives the first
    output rows and its bottom half the rest, on two threads (OpenCV releases the
    GIL): the same correlation, up to float32 DFT rounding, in 0.6x the wall time
    on two cores for a 528 px image. Each band transforms the templates itself;
    the top band takes the top padding, the bottom band the bottom padding. The
    bands are the same whatever the thread count
    (:func:`texcore.blas.worker_threads`), and so are the values.

    Parameters
    ----------
    images, max_template, max_pad
        As for :class:`FixedSpectra` (at least ``2 * max_template[0]`` rows).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a, t = rng.random((60, 50), dtype=np.float32), rng.random((8, 6), dtype=np.float32)
    >>> banded = BandedSpectra([a], (8, 6), max_pad=3)
    >>> got = banded.correlate([(0, t)], (3, 2, 0, 1))
    >>> want = cv2.matchTemplate(cv2.copyMakeBorder(a, 3, 2, 0, 1, cv2.BORDER_CONSTANT), t, cv2.TM_CCORR)
    >>> bool(np.allclose(got, want, atol=1e-3))
    True
    """

    def __init__(self, images, max_template, max_pad: int = 0):
        h = images[0].shape[0]
        self.shape = images[0].shape[:2]
        self.max_pad = int(max_pad)
        self.split = h // 2  # the bottom band's first image row
        rows = self.split + int(max_template[0]) - 1
        self.bands = [FixedSpectra([a[:rows] for a in images], max_template, max_pad),
                      FixedSpectra([a[self.split:] for a in images], max_template, max_pad)]

    def fits(self, pad) -> bool:
        """Whether :meth:`correlate` takes this ``pad`` (top, bottom, left, right)."""
        return max(int(p) for p in pad) <= self.max_pad

    def correlate(self, terms, pad=(0, 0, 0, 0), cache: dict | None = None, dtype=np.float64,
                  then=None) -> np.ndarray:
        """:meth:`FixedSpectra.correlate` (``dtype`` None: float32); ``then(rows, first_row)``
        is applied in place to each band's rows of the output, on its thread."""
        from texcore.blas import run_split, worker_threads

        terms = list(terms)
        top, bottom, left, right = (int(p) for p in pad)
        th, tw = terms[0][1].shape[:2]
        h, w = self.shape
        out = np.empty((h + top + bottom - th + 1, w + left + right - tw + 1),
                       np.float32 if dtype is None else dtype)
        # Output row o reads image rows o - top ..: the top band's rows hold every row before
        # top + split, the bottom band's output row 0 is the output's row top + split.
        cut = top + self.split
        parts = ((out[:cut], 0, (top, 0, left, right)), (out[cut:], cut, (0, bottom, left, right)))
        caches = (None, None) if cache is None else (cache.setdefault("top", {}), cache.setdefault("bottom", {}))

        def band(i):
            rows, r0, p = parts[i]
            rows[...] = self.bands[i].correlate(terms, p, caches[i], dtype=None)[:len(rows)]
            if then is not None:
                then(rows, r0)

        run_split([lambda: band(0), lambda: band(1)], worker_threads(None, 2))
        return out


def masked_ssd(
    exemplar: np.ndarray,
    exemplar_sq: np.ndarray,
    window: np.ndarray,
    mask: np.ndarray,
) -> np.ndarray:
    """Mean squared difference between a masked window and every exemplar block.

    Parameters
    ----------
    exemplar : ndarray of float32, (h, w, C)
    exemplar_sq : ndarray of float32, (h, w)
        ``(exemplar ** 2).sum(-1)``, precomputed once.
    window : ndarray of float32, (ph, pw, C)
        Output pixels (any value where ``mask`` is 0).
    mask : ndarray, (ph, pw)
        1 where the pixel counts.

    Returns
    -------
    cost : ndarray of float64, (h - ph + 1, w - pw + 1)
        ``C(e)`` for each top-left exemplar position ``e``; zeros when the mask
        is empty (every placement is then equally good).

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003, sections 4 and 5 (FFT-based
    matching with partial overlaps).

    Examples
    --------
    >>> ex = np.random.default_rng(0).random((8, 8, 3), dtype=np.float32)
    >>> c = masked_ssd(ex, (ex ** 2).sum(-1), ex[2:6, 1:5], np.ones((4, 4), np.float32))
    >>> tuple(int(i) for i in np.unravel_index(np.argmin(c), c.shape))
    (2, 1)
    """
    h, w = exemplar.shape[:2]
    ph, pw = mask.shape
    m = mask.astype(np.float32)
    n = float(m.sum())
    out_shape = (h - ph + 1, w - pw + 1)
    if n == 0:
        return np.zeros(out_shape)
    ssd = masked_ssd_sum(exemplar, exemplar_sq, window, m)
    ssd /= n * exemplar.shape[2]
    return ssd


def draw_weighted(weights, rng: np.random.Generator) -> int:
    """A flat index drawn with probability proportional to the non-negative
    ``weights`` (one ``rng.random()``), uniformly when they are all 0.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> draw_weighted([0.0, 3.0, 0.0], rng)
    1
    >>> sorted({draw_weighted([0.0, 0.0], rng) for _ in range(50)})
    [0, 1]
    """
    c = np.cumsum(np.asarray(weights, np.float64).ravel())
    if c.size and c[-1] > 0:
        return int(min(np.searchsorted(c, rng.random() * c[-1], side="right"), c.size - 1))
    return int(rng.integers(c.size))


def sample_log_weights(logw: np.ndarray, rng: np.random.Generator) -> int:
    """Draw a flat index with probability proportional to ``exp(logw)``.

    Entries equal to ``-inf`` are never drawn (unless all are, then uniform).
    Works in the log domain: subtracting the maximum first means nothing
    underflows to an all-zero distribution, however small ``k`` is.
    """
    flat = np.asarray(logw, np.float64).ravel()
    top = flat.max()
    if not np.isfinite(top):
        return int(rng.integers(flat.size))
    return draw_weighted(np.exp(flat - top), rng)


def choose_offset(
    cost: np.ndarray | None,
    shape: tuple[int, int],
    *,
    strategy: str,
    k: float,
    sigma2: float,
    rng: np.random.Generator,
    exclude: tuple[int, int] | None = None,
) -> tuple[int, int]:
    """Pick an exemplar block position from matching costs.

    ``strategy="random"`` ignores ``cost`` (uniform). Otherwise the position is
    drawn with probability proportional to ``exp(-C / (k sigma^2))``, Kwatra et
    al.'s rule. ``exclude`` (a position) is never drawn when other positions
    exist: re-placing the copy already at the target cannot improve the seams.
    """
    ny, nx = shape
    if strategy == "random" or cost is None:
        logw = np.zeros(shape)
    elif sigma2 <= 0:
        logw = np.zeros(shape)  # constant exemplar: every block is the same
    else:
        logw = -cost / (k * sigma2)
    if exclude is not None and ny * nx > 1:
        ey, ex = exclude
        if 0 <= ey < ny and 0 <= ex < nx:
            logw = np.array(logw, dtype=np.float64, copy=True)
            logw[ey, ex] = -np.inf
    idx = sample_log_weights(logw, rng)
    return divmod(idx, nx)


def valid_block_costs(
    exemplar_valid: np.ndarray,
    exemplar_sq_valid: np.ndarray,
    valid: np.ndarray,
    window: np.ndarray,
    mask: np.ndarray,
    pad: tuple[int, int, int, int] = (0, 0, 0, 0),
    spectra: FixedSpectra | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean squared difference over the pixels that count on both sides, for every block.

    Like :func:`masked_ssd`, but exemplar pixels with ``valid`` False (an
    exemplar mask, the hole of a hole-filling input) and, with ``pad``, block
    pixels hanging off the exemplar do not count either: the cost of block
    ``e`` is ``sum m v_e (O - E_e)^2 / (C sum m v_e)``. The four sums are plain
    correlations (cv2.matchTemplate).

    Parameters
    ----------
    exemplar_valid : ndarray of float32, (h, w, C)
        The exemplar times ``valid`` (masked pixels zero).
    exemplar_sq_valid : ndarray of float32, (h, w)
        ``(exemplar ** 2).sum(-1) * valid``.
    valid : ndarray of float32, (h, w)
        1 where an exemplar pixel may be copied.
    window, mask : as in :func:`masked_ssd`
    pad : (top, bottom, left, right)
        How far a block may hang off the exemplar on each side.
    spectra : FixedSpectra, optional
        The DFTs of ``exemplar_valid``'s channels, ``exemplar_sq_valid`` and
        ``valid``, in that order (:meth:`FixedSpectra.of_valid`): the same
        costs from two inverse transforms, the exemplar not transformed again
        (ignored where ``pad`` exceeds its ``max_pad``).

    Returns
    -------
    cost : ndarray of float64, (h + top + bottom - ph + 1, w + left + right - pw + 1)
        Index ``i`` is the block whose top-left is at ``i - (top, left)``;
        ``inf`` where no pixel counts.
    count : ndarray of float64, same shape
        The number of pixels that count for each block.

    Examples
    --------
    >>> ex = np.random.default_rng(0).random((8, 8, 3), dtype=np.float32)
    >>> v = np.ones((8, 8), np.float32)
    >>> c, n = valid_block_costs(ex, (ex ** 2).sum(-1), v, ex[2:6, 1:5], np.ones((4, 4)))
    >>> tuple(int(i) for i in np.unravel_index(np.argmin(c), c.shape)), float(n.max())
    ((2, 1), 16.0)
    """
    top, bottom, left, right = (int(p) for p in pad)
    if spectra is not None and spectra.fits((top, bottom, left, right)):
        return _spectral_block_costs(spectra, window, mask, (top, bottom, left, right))

    def padded(a):
        if not (top or bottom or left or right):
            return np.ascontiguousarray(a, dtype=np.float32)
        return cv2.copyMakeBorder(np.ascontiguousarray(a, dtype=np.float32), top, bottom, left, right,
                                  cv2.BORDER_CONSTANT, value=0)

    ev, esq, v = padded(exemplar_valid), padded(exemplar_sq_valid), padded(valid)
    if ev.ndim == 2:
        ev = ev[..., None]
    m = np.ascontiguousarray(mask, dtype=np.float32)
    mw = np.ascontiguousarray(window * m[..., None], dtype=np.float32)
    msq = np.ascontiguousarray((mw.astype(np.float32) * window).sum(-1), dtype=np.float32)
    # In place, in the order of ``max(const - 2 cross + energy, 0) / (count C)``
    # (the same values): these maps are exemplar-sized, a large part of the
    # peak memory of a whole-exemplar placement.
    ssd = cv2.matchTemplate(ev, mw, cv2.TM_CCORR).astype(np.float64)
    ssd *= 2.0
    np.subtract(cv2.matchTemplate(v, msq, cv2.TM_CCORR).astype(np.float64), ssd, out=ssd)
    ssd += cv2.matchTemplate(esq, m, cv2.TM_CCORR).astype(np.float64)
    np.maximum(ssd, 0.0, out=ssd)
    count = cv2.matchTemplate(v, m, cv2.TM_CCORR).astype(np.float64)
    np.rint(count, out=count)  # sums of 0/1 products: integers up to DFT round-off
    den = np.maximum(count, 1)
    den *= window.shape[-1]
    ssd /= den
    del den
    ssd[~(count > 0)] = np.inf
    return ssd, count


def _spectral_block_costs(spectra, window, mask, pad):
    """:func:`valid_block_costs` from precomputed DFTs (same sums, two inverse DFTs)."""
    win = window if window.ndim == 3 else window[..., None]
    C = win.shape[-1]
    m = np.ascontiguousarray(mask, dtype=np.float32)
    mw = win * m[..., None]
    msq = (mw * win).sum(-1)
    cache: dict = {}
    ssd = spectra.correlate([(c, mw[..., c], -2.0) for c in range(C)] + [(C, m), (C + 1, msq)], pad, cache)
    np.maximum(ssd, 0.0, out=ssd)
    count = spectra.correlate([(C + 1, m)], pad, cache)
    np.rint(count, out=count)
    den = np.maximum(count, 1)
    den *= C
    ssd /= den
    ssd[~(count > 0)] = np.inf
    return ssd, count


def _zero_crop(a: np.ndarray, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
    """``a[y0:y1, x0:x1]`` with zeros where the range leaves ``a`` (float32, contiguous)."""
    h, w = a.shape[:2]
    out = np.zeros((y1 - y0, x1 - x0) + a.shape[2:], np.float32)
    sy0, sy1, sx0, sx1 = max(y0, 0), min(y1, h), max(x0, 0), min(x1, w)
    if sy0 < sy1 and sx0 < sx1:
        out[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0] = a[sy0:sy1, sx0:sx1]
    return out


class CoarseToFine:
    """Coarse-to-fine translation search for :func:`valid_block_costs` (Kwatra et al. 2003, sec. 4).

    The exhaustive search correlates the whole window with the whole exemplar at
    every placement: its cost grows with the exemplar's area. Here the costs of
    every translation that is a multiple of ``factor`` are computed once on the
    exemplar and the window box-filtered by ``factor`` (valid pixels and covered
    pixels weighted by their share of each cell), the ``n_best`` cheapest
    distinct ones are kept, and the full-resolution cost is computed for every
    translation within half a coarse cell of each, over a fixed regular subset
    of at most ``samples`` covered pixels (exact when the overlap has fewer):
    a cost per placement that depends neither on the exemplar's area nor on the
    window's. The caller samples among those refined candidates.

    Parameters
    ----------
    exemplar_valid, exemplar_sq_valid, valid : as in :func:`valid_block_costs`
        (``exemplar_sq_valid`` None: made from ``exemplar_valid`` if a search reads it)
    factor : int
        Downscaling of the coarse level (>= 2).
    n_best : int
        Coarse candidates refined at full resolution.
    samples : int
        Covered pixels the full-resolution costs compare (a regular subset).
    max_window, max_pad : int, optional
        The largest window side and pad (default ``max_window``) the calls
        pass: the coarse level's DFTs are then computed once (:class:`FixedSpectra`).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> ex = rng.random((64, 64, 3), dtype=np.float32)
    >>> v = np.ones((64, 64), np.float32)
    >>> ctf = CoarseToFine(ex, (ex ** 2).sum(-1), v, factor=2, n_best=4)
    >>> idx, cost, count = ctf.costs(ex[21:45, 9:33], np.ones((24, 24)), (0, 0, 0, 0))
    >>> [int(i) for i in np.unravel_index(idx[np.argmin(cost)], (41, 41))], float(cost.min()) < 1e-6
    ([21, 9], True)
    """

    def __init__(self, exemplar_valid, exemplar_sq_valid, valid, *, factor: int, n_best: int = 8,
                 samples: int = 2048, max_window: int | None = None, max_pad: int | None = None):
        from texcore.resample import area_resize

        self.f = f = int(factor)
        self.n_best = int(n_best)
        self.samples = int(samples)
        ev = np.asarray(exemplar_valid, np.float32)
        if ev.ndim == 2:
            ev = ev[..., None]
        self.ev = np.ascontiguousarray(ev)
        self._esq = None if exemplar_sq_valid is None else np.ascontiguousarray(exemplar_sq_valid, np.float32)
        v = np.asarray(valid, np.float32)
        # A broadcast map of ones (nothing masked) stays a view: every read below copies or crops.
        self.v = v if v.strides == (0, 0) else np.ascontiguousarray(v)
        self.all_valid = bool((self.v == 1).all())
        h, w = self.v.shape
        hc, wc = -(-h // f), -(-w // f)
        # Padded with invalid pixels to whole cells: a partial cell counts its
        # valid share only.
        vp = _zero_crop(self.v, 0, hc * f, 0, wc * f)
        evp = _zero_crop(self.ev, 0, hc * f, 0, wc * f)
        vc = area_resize(vp[..., None], hc, wc)[..., 0]
        # The mean of the valid pixels of each cell, weighted by their share.
        mean = area_resize(evp, hc, wc) / np.maximum(vc, 1e-12)[..., None]
        self.c_v = np.ascontiguousarray(vc)
        self.c_ev = np.ascontiguousarray(mean * vc[..., None], np.float32)
        self.c_esq = np.ascontiguousarray((mean * mean).sum(-1) * vc, np.float32)
        # max_window (windows and pads at most this side): the coarse level's DFTs
        # are computed once (FixedSpectra) instead of at every placement.
        self.c_spectra = None
        if max_window is not None:
            side = -(-int(max_window) // f) + 1
            pad = side if max_pad is None else -(-int(max_pad) // f) + 1
            self.c_spectra = FixedSpectra.of_valid(self.c_ev, self.c_esq, self.c_v, (side, side), pad)

    @property
    def esq(self):
        """``exemplar_sq_valid``; when given as None, ``(exemplar_valid ** 2).sum(-1)``, made when
        first read (the same numbers for a validity of 0 and 1)."""
        if self._esq is None:
            self._esq = np.ascontiguousarray((self.ev ** 2).sum(-1), np.float32)
        return self._esq

    def costs(self, window, mask, pad, ok=None):
        """Refined candidates: flat indices into the grid of :func:`valid_block_costs`
        with this ``pad``, their exact costs and counts. ``ok`` (bool, that grid):
        the translations allowed (None: all). Empty arrays when the coarse level
        sees no overlap (the caller then searches exhaustively)."""
        from texcore.resample import area_resize

        f = self.f
        top, bottom, left, right = (int(p) for p in pad)
        h, w = self.v.shape
        ph, pw = mask.shape
        ny, nx = h + top + bottom - ph + 1, w + left + right - pw + 1
        empty = (np.zeros(0, np.intp), np.zeros(0), np.zeros(0))
        phc, pwc = ph // f, pw // f
        if phc < 1 or pwc < 1:
            return empty
        m = np.ascontiguousarray(mask[:phc * f, :pwc * f], np.float32)
        win = np.asarray(window, np.float32)[:phc * f, :pwc * f]
        if win.ndim == 2:
            win = win[..., None]
        mc = area_resize(m[..., None], phc, pwc)[..., 0]
        if not (mc > 0).any():
            return empty
        wc = area_resize(win * m[..., None], phc, pwc) / np.maximum(mc, 1e-12)[..., None]
        # Block top-left t = f T; grid index i = t + top. Coarse pads reach every
        # translation the fine grid offers.
        ct, cl = -(-top // f), -(-left // f)
        cb, cr = -(-bottom // f) + 1, -(-right // f) + 1
        cost, count = valid_block_costs(self.c_ev, self.c_esq, self.c_v, wc, mc, (ct, cb, cl, cr),
                                        spectra=self.c_spectra)
        iy = f * (np.arange(cost.shape[0]) - ct) + top
        ix = f * (np.arange(cost.shape[1]) - cl) + left
        inside = ((iy >= 0) & (iy < ny))[:, None] & ((ix >= 0) & (ix < nx))[None, :]
        if ok is not None:
            # The coarse rows and columns inside the grid are one range each, the
            # fine ones they stand for every f-th: a strided slice of ``ok``.
            allowed = np.zeros_like(inside)
            ry = np.flatnonzero((iy >= 0) & (iy < ny))
            rx = np.flatnonzero((ix >= 0) & (ix < nx))
            if ry.size and rx.size:
                allowed[ry[0]:ry[-1] + 1, rx[0]:rx[-1] + 1] = \
                    ok[iy[ry[0]]:iy[ry[-1]] + 1:f, ix[rx[0]]:ix[rx[-1]] + 1:f]
            inside = allowed
        good = inside & np.isfinite(cost)
        if not good.any():
            return empty
        # Mostly off the overlap: a mean over a few cells is a noisy winner.
        good &= count >= 0.5 * count[good].max()
        flat = np.flatnonzero(good)
        vals = cost.ravel()[flat]
        # Each pick suppresses at most its 8 neighbours: the 9 n_best cheapest hold n_best picks.
        top_n = min(flat.size, 9 * self.n_best)
        if top_n < flat.size:
            part = np.argpartition(vals, top_n - 1)[:top_n]
            flat, vals = flat[part], vals[part]
        order = flat[np.lexsort((flat, vals))]
        picked: list[tuple[int, int]] = []
        for o in order:
            cy, cx = divmod(int(o), cost.shape[1])
            if all(abs(cy - py) > 1 or abs(cx - px) > 1 for py, px in picked):
                picked.append((cy, cx))
                if len(picked) == self.n_best:
                    break
        # Every translation within half a coarse cell (rounded up) of each: the
        # picks are at least 2 cells apart on one axis, so the windows are disjoint.
        r = (f + 1) // 2
        offs, rects = [], []
        for cy, cx in picked:
            gy = np.arange(max(0, iy[cy] - r), min(ny, iy[cy] + r + 1))
            gx = np.arange(max(0, ix[cx] - r), min(nx, ix[cx] + r + 1))
            offs.append((gy[:, None] * nx + gx[None, :]).ravel())
            rects.append((gy, gx))
        if self.c_spectra is not None:
            return self._window_costs(window, mask, offs, rects, top, left)
        idx = np.concatenate(offs)
        cst, cnt = self._sampled_costs(window, mask, idx, nx, top, left)
        return idx, cst, cnt

    def draw(self, window, mask, *, k: float, sigma2: float, rng, exclude=None):
        """A block position (top-left) drawn among :meth:`costs`' refined candidates (no pad,
        every translation allowed) with probability ``exp(-C / (k sigma^2))``, as
        :func:`choose_offset` draws on the whole grid; ``exclude`` is never drawn. None when
        the coarse level sees no overlap or every candidate is excluded."""
        ny, nx = self.v.shape[0] - mask.shape[0] + 1, self.v.shape[1] - mask.shape[1] + 1
        idx, cost, _ = self.costs(window, mask, (0, 0, 0, 0))
        if not idx.size:
            return None
        logw = -cost / (k * sigma2) if sigma2 > 0 else np.where(np.isfinite(cost), 0.0, -np.inf)
        if exclude is not None and 0 <= exclude[0] < ny and 0 <= exclude[1] < nx:
            logw[idx == exclude[0] * nx + exclude[1]] = -np.inf
        if not np.isfinite(logw).any():
            return None
        return divmod(int(idx[sample_log_weights(logw, rng)]), nx)

    def _window_costs(self, window, mask, offs, rects, top, left):
        """What :meth:`_sampled_costs` returns for the translations ``offs`` (one
        rectangle of flat grid indices per pick, raster order; ``rects``: its rows
        and columns), from one product per pick over the exemplar crop the
        rectangle reads (the sums of :func:`valid_block_costs` on the same sampled
        pixels, in float32 instead of float64)."""
        py, px = np.nonzero(np.asarray(mask) > 0)
        m = np.zeros(mask.shape, np.float32)
        if py.size > self.samples:
            keep = np.linspace(0, py.size - 1, self.samples).round().astype(np.intp)
            py, px = py[keep], px[keep]
        m[py, px] = 1.0
        ph, pw = mask.shape
        win = np.asarray(window, np.float32)
        win = win if win.ndim == 3 else win[..., None]
        C = win.shape[-1]
        mw = win * m[..., None]
        templ = np.concatenate([-2.0 * mw, m[..., None], (mw * win).sum(-1)[..., None]], -1)
        cost, count = [], []
        for gy, gx in rects:
            y0, y1, x0, x1 = int(gy[0]) - top, int(gy[-1]) - top + ph, int(gx[0]) - left, int(gx[-1]) - left + pw
            # One (.., .., C + 2) crop: the three sums of the cost are one product. Stacked
            # for the crop alone (the whole exemplar's stack was 80 MB for a 2048 px fill).
            a = np.concatenate([_zero_crop(self.ev, y0, y1, x0, x1), _zero_crop(self.esq[..., None], y0, y1, x0, x1),
                                _zero_crop(self.v[..., None], y0, y1, x0, x1)], -1)
            # sliding_window_view's view of the (ph, pw) windows, built directly:
            # the same array, without its Python overhead (900 calls per fill).
            s0, s1, s2 = a.strides
            crop = as_strided(a, (len(gy), len(gx), C + 2, ph, pw), (s0, s1, s2, s0, s1), writeable=False)
            ssd = np.einsum("ijcyx,yxc->ij", crop, templ).astype(np.float64)
            n = np.rint(np.einsum("ijyx,yx->ij", crop[:, :, C + 1], m).astype(np.float64))
            np.maximum(ssd, 0.0, out=ssd)
            ssd /= np.maximum(n, 1) * C
            ssd[~(n > 0)] = np.inf
            cost.append(ssd.ravel())     # the rectangle in raster order, as offs
            count.append(n.ravel())
        return np.concatenate(offs), np.concatenate(cost), np.concatenate(count)

    def _sampled_costs(self, window, mask, idx, nx, top, left):
        """Exact mean squared difference of each translation in ``idx`` over a fixed,
        regular subset of at most ``samples`` covered pixels (all of them when fewer):
        the full-resolution comparison, at a cost independent of the window."""
        py, px = np.nonzero(np.asarray(mask) > 0)
        if py.size > self.samples:
            keep = np.linspace(0, py.size - 1, self.samples).round().astype(np.intp)
            py, px = py[keep], px[keep]
        win = np.asarray(window, np.float32)
        if win.ndim == 2:
            win = win[..., None]
        o = win[py, px]  # (S, C)
        h, w = self.v.shape
        ty, tx = np.divmod(idx, nx)
        ty, tx = ty - top, tx - left  # block top-left on the exemplar
        # Blocks whose samples all lie on the exemplar (most): one flat gather.
        inside = ((ty + py.min() >= 0) & (ty + py.max() < h)
                  & (tx + px.min() >= 0) & (tx + px.max() < w))
        cost = np.empty(idx.size)
        count = np.empty(idx.size)
        ev = self.ev.reshape(h * w, -1)
        vf = None if self.all_valid else self.v.ravel()
        pf = py * w + px
        # A chunk of candidates at a time: their gathered samples were 50 MB at once for a
        # 1024 px RGB exemplar's placement (the peak of its synthesis); row by row the same sums.
        rows = max(1, _GATHER_ELEMENTS // max(1, pf.size * ev.shape[1]))
        for sel, off in ((inside, False), (~inside, True)):
            chosen = np.flatnonzero(sel)
            for i in range(0, chosen.size, rows):
                k = chosen[i:i + rows]
                if not off:
                    flat = (ty[k] * w + tx[k])[:, None] + pf[None, :]
                    if self.all_valid:  # every sample counts: the plain squared difference
                        d = np.take(ev, flat, axis=0)
                        d -= o[None]
                        err = np.einsum("ksc,ksc->ks", d, d)
                        count[k] = pf.size
                        cost[k] = err.sum(1, dtype=np.float64) / (pf.size * o.shape[1])
                        continue
                    wgt = np.take(vf, flat)
                else:  # hanging off: pixels beyond the exemplar do not count
                    ry, rx = ty[k][:, None] + py[None, :], tx[k][:, None] + px[None, :]
                    on = (ry >= 0) & (ry < h) & (rx >= 0) & (rx < w)
                    flat = np.clip(ry, 0, h - 1) * w + np.clip(rx, 0, w - 1)
                    wgt = on.astype(np.float32) if vf is None else vf[flat] * on
                # ev is ex * v: for v in {0, 1}, ev - v O = v (E - O). np.take, not ev[flat]:
                # the same rows in a thirteenth of the time (fancy indexing of a 2-D array is
                # a per-row loop; 60 % of a 2048 px periodic fill's lattice costs).
                d = np.take(ev, flat, axis=0)
                d -= o[None] * wgt[..., None]
                err = np.einsum("ksc,ksc->ks", d, d) * wgt
                count[k] = wgt.sum(1, dtype=np.float64)
                cost[k] = err.sum(1, dtype=np.float64) / (np.maximum(count[k], 1) * o.shape[1])
        cost[~(count > 0)] = np.inf
        return cost, count
