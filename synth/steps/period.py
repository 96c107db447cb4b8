"""The exemplar's period: the lattice of its autocorrelation peaks, and the translations that keep it.

A regular texture (brick courses, tiles, blocks) repeats along two lattice
vectors ``b1``, ``b2``: its autocorrelation has peaks at every ``i b1 + j b2``.
A patch method that copies the exemplar at an offset (exemplar position minus
output position) which differs from its neighbour's by something else than a
lattice vector puts the two copies out of phase, and the mortar lines jog at
the cut between them: half a brick sideways, a course up. Restricting the
offsets to ``o0 + lattice`` (within the drift of the exemplar's own peaks,
where the matching cost decides) keeps every course aligned (Liu, Lin and
Hays, "Near-regular texture analysis and manipulation", SIGGRAPH 2004, find
the lattice the same way, from the autocorrelation's peaks).

Stripes straight across (formwork joints, boards) have a ridge in their
autocorrelation rather than peaks: their lattice is ``(P, 0)``, ``(0, 1)``,
multiples of the period across and any shift along (:attr:`Lattice.stripes`).
:func:`find_lattice` returns None when the exemplar has no significant period
(grass, gravel, bark, smoke, stone): the methods then place as before, with
the same bytes.
"""
from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np
from texcore.cache import BoundedCache, content_key

__all__ = ["Lattice", "PhaseTable", "find_lattice", "wrapping_lattice", "autocorrelation", "phase_jogs",
           "lattice_record"]

#: A peak counts when it rises this far above the lowest autocorrelation on the
#: straight line from the origin to it (a dip, then a repeat) ...
PROMINENCE = 0.2
#: ... and the lattice is kept when its points (``b1``, ``b2``, ``b1 + b2``, ``b1 - b2``)
#: correlate this much on average (1 at the origin).
MIN_PEAK = 0.2
#: A 2-D lattice's basis points must rise this far above the ridge of stripes at their lag across
#: (:func:`find_lattice`): the walls of ../shared/materials rise 0.18-0.40 above their courses' ridge,
#: the false lattice along concrete_stained's ridge that a fill's masked autocorrelation showed 0.01-0.03.
OVER_RIDGE = 0.1
#: :func:`find_lattice` of whole exemplars, by content.
_CACHE = BoundedCache(8)
#: Shortest period (pixels): below it the cut's own matching keeps the phase.
MIN_PERIOD = 6
#: Of the lattices whose points correlate within this share of the best one, the finest is kept.
_NEAR_BEST = 0.9


@dataclass(frozen=True)
class Lattice:
    """A translation lattice ``{i b1 + j b2}`` (``b2`` None: periodic along ``b1`` only).

    Attributes
    ----------
    b1, b2 : (int, int)
        (dy, dx) lattice vectors, Lagrange-Gauss reduced (shortest first).
    strength : float
        Mean autocorrelation at the lattice points checked (1: exactly periodic).
    tol : int
        Pixels (per axis) around a lattice point that still count as on it:
        the drift of the autocorrelation's peaks from the lattice points
        (0 for an exact period; a photo's drifts), where the matching cost picks.
    """

    b1: tuple[int, int]
    b2: tuple[int, int] | None
    strength: float
    tol: int

    @property
    def stripes(self) -> bool:
        """Periodic across straight rows or columns only (:func:`find_lattice`'s ridge): one basis
        vector is a unit step along them."""
        return self.b2 is not None and 1 in (abs(self.b1[0]) + abs(self.b1[1]), abs(self.b2[0]) + abs(self.b2[1]))

    def residual(self, dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Chebyshev distance (pixels) of offsets ``(dy, dx)`` to the nearest lattice point."""
        dy = np.asarray(dy, np.float64)
        dx = np.asarray(dx, np.float64)
        b1 = np.asarray(self.b1, np.float64)
        if self.b2 is None:
            n = np.hypot(*b1)
            along = (dy * b1[0] + dx * b1[1]) / n
            return np.abs(along - np.round(along / n) * n)
        best = None
        for py, px in self.points_near(dy, dx):
            r = np.maximum(np.abs(dy - py), np.abs(dx - px))
            best = r if best is None else np.minimum(best, r)
        return best

    def points_near(self, dy: np.ndarray, dx: np.ndarray):
        """The nine lattice points ``(py, px)`` (float arrays like ``dy``) around offsets ``(dy, dx)``,
        among them the nearest: the rounded coordinates of a reduced basis, up to one step."""
        dy = np.asarray(dy, np.float64)
        dx = np.asarray(dx, np.float64)
        b1 = np.asarray(self.b1, np.float64)
        b2 = np.asarray(self.b2, np.float64)
        det = b1[0] * b2[1] - b1[1] * b2[0]
        ru = np.round((dy * b2[1] - dx * b2[0]) / det)
        rv = np.round((dx * b1[0] - dy * b1[1]) / det)
        for su in (-1, 0, 1):
            for sv in (-1, 0, 1):
                yield (ru + su) * b1[0] + (rv + sv) * b2[0], (ru + su) * b1[1] + (rv + sv) * b2[1]

    def whole_length(self, n: int, axis: int, *, at_most: bool = False) -> int:
        """The length nearest ``n`` (at most ``n`` with ``at_most``) along ``axis`` (0: rows, 1:
        columns) that holds a whole number of periods, ``(m, 0)`` or ``(0, m)`` a lattice vector;
        0 when none is within reach.

        >>> Lattice((8, 8), (0, 16), 1.0, 0).whole_length(100, 0), Lattice((8, 8), (0, 16), 1.0, 0).whole_length(
        ...     110, 1, at_most=True)
        (96, 96)
        """
        def holds(m):
            return m >= 1 and bool(self.allows(m, 0) if axis == 0 else self.allows(0, m))

        if at_most:
            return next((m for m in range(n, 0, -1) if holds(m)), 0)
        reach = 2 * (int(np.abs(np.array([self.b1, self.b2])).sum()) + 1)
        return next((m for d in range(reach) for m in (n - d, n + d) if holds(m)), 0)

    def allows(self, dy: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """Whether offsets ``(dy, dx)`` (relative to the anchor's) keep the period."""
        return self.residual(dy, dx) <= self.tol + 1e-9

    def wraps(self, h: int, w: int) -> bool:
        """Whether an ``h`` x ``w`` torus holds a whole number of periods along both axes
        (``(h, 0)`` and ``(0, w)`` are lattice vectors): only then can a tileable output, a tile
        laid a tile apart or a seamless band keep the period across its wrap.

        >>> Lattice((8, 8), (0, 16), 1.0, 0).wraps(32, 32), Lattice((8, 8), (0, 16), 1.0, 0).wraps(24, 32)
        (True, False)
        """
        return bool(self.allows(h, 0) and self.allows(0, w))

    def allows_grid(self, dy0: int, dx0: int, shape: tuple[int, int], *, exact: bool = False) -> np.ndarray:
        """``allows(dy0 + iy, dx0 + ix)`` for the row and column indices ``iy``, ``ix`` of ``shape``
        (``exact``: the lattice points only, tolerance 0), looked up in the lattice's
        :class:`PhaseTable` (the same booleans: the table is :meth:`allows`, periodic). A graph-cut
        fill tests every image position at every placement, where :meth:`residual`'s nine
        candidate points were most of a periodic image's fill. A lattice without a table (one
        axis, a trivial or too large one) takes :meth:`residual`.

        Examples
        --------
        >>> lat = Lattice((0, 12), (8, 6), 1.0, 1)
        >>> iy, ix = np.ogrid[0:40, 0:50]
        >>> bool((lat.allows_grid(-7, 3, (40, 50)) == lat.allows(iy - 7, ix + 3)).all())
        True
        """
        table = _table(self, exact)
        if table is None:
            iy, ix = np.ogrid[0:shape[0], 0:shape[1]]
            return self.residual(dy0 + iy, dx0 + ix) <= (0 if exact else self.tol) + 1e-9
        return _tiled(table, dy0, dx0, shape)


#: Largest phase table (entries) :meth:`PhaseTable.of` builds; a lattice whose
#: axis periods multiply to more is not tabled (the method then does not keep it).
MAX_TABLE = 1 << 22


@dataclass(frozen=True)
class PhaseTable:
    """Whether integer offsets keep a lattice's phase, by one table lookup.

    An integer lattice contains ``(ny, 0)`` and ``(0, nx)`` for some axis
    periods ``ny``, ``nx`` (divisors of its determinant), so
    :meth:`Lattice.allows` is periodic in ``dy`` modulo ``ny`` and in ``dx``
    modulo ``nx``: ``table[dy % ny, dx % nx]``. Pixel and block searches test
    every candidate of every pixel, where the lookup is much cheaper than
    :meth:`Lattice.residual`.

    Attributes
    ----------
    table : ndarray of bool, (ny, nx)
        ``table[dy % ny, dx % nx] == lattice.allows(dy, dx)``.
    lattice : Lattice
        The (scaled) lattice tabled.

    Examples
    --------
    >>> t = PhaseTable.of(Lattice((32, 32), (32, -32), 1.0, 0))
    >>> t.table.shape, bool(t.allows(64, 0)), bool(t.allows(32, 32)), bool(t.allows(0, 32))
    ((64, 64), True, True, False)
    >>> PhaseTable.of(Lattice((32, 32), (32, -32), 1.0, 0), scale=8).table.shape
    (8, 8)
    >>> PhaseTable.of(Lattice((32, 32), (32, -32), 1.0, 0), scale=64) is None  # not integral
    True
    """

    table: np.ndarray
    lattice: Lattice

    @classmethod
    def of(cls, lattice: Lattice | None, scale: int = 1) -> PhaseTable | None:
        """The table of ``lattice`` divided by ``scale`` (a pyramid level's), or None
        when there is none: no lattice, one axis only, vectors not integral at that
        scale, a trivial lattice (every offset in phase) or too large a table."""
        if lattice is None or lattice.b2 is None:
            return None
        b = np.array([lattice.b1, lattice.b2], np.int64)
        # Stripes' unit vector (any shift along them, :func:`_stripes`) holds at every scale.
        scaled = np.abs(b).sum(axis=1) > 1
        if (b[scaled] % scale).any():
            return None
        b[scaled] //= scale
        det = abs(int(b[0, 0] * b[1, 1] - b[0, 1] * b[1, 0]))
        tol = -(-lattice.tol // scale)
        if det < 2 or (2 * tol + 1) ** 2 >= det:
            return None
        ny = det // int(np.gcd.reduce([det, int(b[0, 1]), int(b[1, 1])]))
        nx = det // int(np.gcd.reduce([det, int(b[0, 0]), int(b[1, 0])]))
        if ny * nx > MAX_TABLE:
            return None
        lat = Lattice(tuple(int(v) for v in b[0]), tuple(int(v) for v in b[1]), lattice.strength, tol)
        dy, dx = np.mgrid[0:ny, 0:nx]
        return cls(lat.allows(dy, dx), lat)

    def allows(self, dy, dx) -> np.ndarray:
        """Whether offsets ``(dy, dx)`` (integers, relative to the anchor's) keep the period."""
        ny, nx = self.table.shape
        return self.table[np.mod(dy, ny), np.mod(dx, nx)]

    def allows_grid(self, dy0: int, dx0: int, shape: tuple[int, int]) -> np.ndarray:
        """``allows(dy0 + iy, dx0 + ix)`` for the row and column indices of ``shape``.

        >>> t = PhaseTable.of(Lattice((0, 12), (8, 6), 1.0, 1))
        >>> iy, ix = np.ogrid[0:40, 0:50]
        >>> bool((t.allows_grid(-7, 3, (40, 50)) == t.allows(iy - 7, ix + 3)).all())
        True
        """
        return _tiled(self.table, dy0, dx0, shape)

    def covers(self, hy: int, hx: int) -> bool:
        """Whether every ``hy`` x ``hx`` box of offsets holds one that keeps the phase.

        A block search over an ``hy`` x ``hx`` grid of exemplar positions finds
        an in-phase block for every output position only then; otherwise some
        blocks have none and fall back to any offset (the lattice breaks there).

        Examples
        --------
        >>> t = PhaseTable.of(Lattice((12, 12), (12, -12), 1.0, 0))   # a diamond lattice
        >>> t.covers(17, 17), t.covers(24, 24), t.covers(24, 12)
        (False, True, True)
        """
        ny, nx = self.table.shape
        if hy >= ny and hx >= nx:
            return True  # every residue is in the box
        if hy < 1 or hx < 1:
            return False
        # Circular box sums by cumulative sums along each axis (separable).
        t = self.table.astype(np.int32)
        hy, hx = min(hy, ny), min(hx, nx)
        c = np.concatenate([np.zeros((1, nx), np.int32), np.cumsum(np.vstack([t, t[:hy - 1]]), 0)])
        rows = c[hy:hy + ny] - c[:ny]
        c = np.concatenate([np.zeros((ny, 1), np.int32), np.cumsum(np.hstack([rows, rows[:, :hx - 1]]), 1)], 1)
        return bool(((c[:, hx:hx + nx] - c[:, :nx]) > 0).all())

    def anchor(self, dy: np.ndarray, dx: np.ndarray) -> tuple[int, int]:
        """The phase most of the offsets ``(dy, dx)`` keep: an offset ``a`` such that
        ``allows(dy - a[0], dx - a[1])`` holds for the most of them (the lowest
        such ``a`` modulo the axis periods; deterministic)."""
        ny, nx = self.table.shape
        hist = np.bincount((np.mod(dy, ny) * nx + np.mod(dx, nx)).ravel().astype(np.int64),
                           minlength=ny * nx).reshape(ny, nx).astype(np.float64)
        # count[a] = sum_c hist[c] table[c - a]: a circular correlation (exact
        # integers after rounding: the counts are far below 2**52).
        count = np.fft.irfft2(np.fft.rfft2(hist) * np.conj(np.fft.rfft2(self.table.astype(np.float64))),
                              s=(ny, nx))
        i = int(np.argmax(np.rint(count)))
        return divmod(i, nx)


def _tiled(table: np.ndarray, dy0: int, dx0: int, shape: tuple[int, int]) -> np.ndarray:
    """``table[(dy0 + iy) % ny, (dx0 + ix) % nx]`` over ``shape``: one period of the grid's rows
    and columns, then tiled (a copy, not a gather per position)."""
    H, W = int(shape[0]), int(shape[1])
    ny, nx = table.shape
    ry, rx = min(H, ny), min(W, nx)
    one = table[(dy0 + np.arange(ry)) % ny][:, (dx0 + np.arange(rx)) % nx]
    return np.tile(one, (-(-H // ry), -(-W // rx)))[:H, :W]


@functools.lru_cache(maxsize=8)
def _table(lattice: Lattice, exact: bool) -> np.ndarray | None:
    """:meth:`Lattice.allows_grid`'s table (tolerance 0 when ``exact``), or None."""
    t = PhaseTable.of(dataclasses.replace(lattice, tol=0) if exact else lattice)
    return None if t is None else t.table


def autocorrelation(gray: np.ndarray, known: np.ndarray | None = None) -> np.ndarray:
    """Normalised autocorrelation of a 2-D image, lags centred: ``a[h//2 + dy, w//2 + dx]``.

    Linear (zero-padded), each lag divided by its overlap's area, so a
    non-tileable exemplar's borders do not fake a peak; 1 at lag 0. With ``known``
    (bool, the image's shape: a fill's known pixels), only pairs of known pixels
    count, and each lag is the correlation coefficient of its pairs (their centred
    products over the root of the two sides' energies), so what the hole holds, and
    how many pairs a lag has, do not count.
    """
    g = np.asarray(gray, np.float64)
    h, w = g.shape
    if known is not None:
        known = np.asarray(known, bool)
        # In float32: in float64 these transforms set a 2048 px quilting fill's peak RSS (646 MiB,
        # against 512 before and 535 so), and a lattice's peaks need no more precision.
        x = np.where(known, g - g[known].mean(), 0.0).astype(np.float32)
        del g
        a = _sums(_rows(x, w), None, h, w)
        # The energies of each lag's two sides: sum x(p)^2 over the p whose p + d is known, and over
        # the p + d whose p is.
        x *= x
        rm = _rows(known.astype(np.float32), w)
        energy = _sums(_rows(x, w), rm, h, w)
        energy *= _sums(rm, _rows(x, w), h, w)
        del x, rm
        np.maximum(energy, 1e-30, out=energy)
        a /= np.sqrt(energy)
        a[energy <= 1e-30] = 0.0
        return a.astype(np.float64)
    R = _rows(g - g.mean(), w)
    del g
    a = _sums(R, None, h, w)
    del R
    dy = np.arange(-(h // 2), h - h // 2)
    dx = np.arange(-(w // 2), w - w // 2)
    # Each lag's overlap has (h - |dy|) (w - |dx|) pixels: the integers the
    # transform of a box of ones rounds to, without its two transforms.
    a /= np.maximum(np.outer(h - np.abs(dy), w - np.abs(dx)), 1).astype(np.float64)
    c = a[h // 2, w // 2]
    if not c > 0:
        return np.zeros_like(a)
    a /= c
    return a


def _rows(g: np.ndarray, w: int) -> np.ndarray:
    """rfft2's first pass of a zero-padded (2h, 2w) transform: each row, (h, w + 1) complex."""
    return np.fft.rfft(g, 2 * w, axis=1)


def _sums(R: np.ndarray, R2: np.ndarray | None, h: int, w: int) -> np.ndarray:
    """``sum_p a(p) b(p + d)`` for the lags within half a side, centred, from the rows' transforms
    ``R`` of ``a`` (overwritten) and ``R2`` of ``b`` (None: ``b = a``).

    rfft2 and irfft2 are 1-D transforms along one axis, then the other, each
    line on its own: done here in strips of lines, keeping only the lags within
    half a side (what fftshift and the crop keep), they give the same numbers
    as the whole-array transforms without their full-size (2h, w + 1) complex
    arrays and temporaries (96 -> 24 MiB traced at a 1024 px exemplar).
    """
    s = (2 * h, 2 * w)
    dy = np.arange(-(h // 2), h - h // 2)
    dx = np.arange(-(w // 2), w - w // 2)
    rows, cols = dy % s[0], dx % s[1]
    strip = 64
    for c0 in range(0, R.shape[1], strip):
        F = np.fft.fft(R[:, c0:c0 + strip], s[0], axis=0)
        # The power spectrum into the conjugate's buffer; in this operand order
        # NumPy rounds it as ``F * conj(F)``.
        power = np.conj(F)
        np.multiply(power, F if R2 is None else np.fft.fft(R2[:, c0:c0 + strip], s[0], axis=0), out=power)
        del F
        # irfft2's first pass, only the kept rows, in place of the columns read.
        R[:, c0:c0 + strip] = np.fft.ifft(power, s[0], axis=0)[rows]
        del power
    a = np.empty((h, w), R.real.dtype)
    for r0 in range(0, h, strip):
        a[r0:r0 + strip] = np.fft.irfft(R[r0:r0 + strip], s[1], axis=1)[:, cols]
    return a


def _line_min(a: np.ndarray, c: tuple[int, int], d: tuple[int, int]) -> float:
    n = int(max(abs(d[0]), abs(d[1])))
    t = np.linspace(0.0, 1.0, n + 1)
    ys = np.rint(c[0] + t * d[0]).astype(int)
    xs = np.rint(c[1] + t * d[1]).astype(int)
    return float(a[ys, xs].min())


def _reduce(b1, b2):
    """Lagrange-Gauss reduction of a 2-D integer basis (shortest vectors first)."""
    b1, b2 = np.array(b1, np.int64), np.array(b2, np.int64)
    if b1 @ b1 > b2 @ b2:
        b1, b2 = b2, b1
    while True:
        m = int(np.round((b1 @ b2) / (b1 @ b1)))
        if m == 0:
            break
        b2 = b2 - m * b1
        if b2 @ b2 >= b1 @ b1:
            break
        b1, b2 = b2, b1
    return b1, b2


def _lattice_score(a, c, b1, b2, lim):
    """Mean of ``a`` at the lattice points (origin excluded) within ``lim`` of ``c``."""
    n = int(max(lim) // max(1, min(np.hypot(*b1), np.hypot(*b2)))) + 2
    i, j = np.mgrid[-n:n + 1, -n:n + 1]
    py = i * b1[0] + j * b2[0]
    px = i * b1[1] + j * b2[1]
    keep = (np.abs(py) <= lim[0]) & (np.abs(px) <= lim[1]) & ((py != 0) | (px != 0))
    if keep.sum() < 4:
        return None
    return float(a[c[0] + py[keep], c[1] + px[keep]].mean())


def _drift(a, c, b1, b2, lim, r):
    """How far (pixels, Chebyshev) the autocorrelation's peaks lie from the lattice
    points in range: 0 for an exact period, more for a photo whose period drifts
    (perspective, uneven courses). The 3rd quartile over the points, at most ``r``."""
    h, w = a.shape
    n = int(max(lim) // max(1.0, np.hypot(*b1))) + 2
    pts = [np.multiply(i, b1) + (0 if b2 is None else np.multiply(j, b2))
           for i in range(-n, n + 1) for j in ((0,) if b2 is None else range(-n, n + 1))]
    drifts = []
    for p in pts:
        if (p == 0).all() or abs(p[0]) > lim[0] or abs(p[1]) > lim[1]:
            continue
        y, x = c[0] + int(p[0]), c[1] + int(p[1])
        y0, x0 = max(0, y - r), max(0, x - r)
        win = a[y0:y + r + 1, x0:x + r + 1]
        my, mx = np.unravel_index(int(np.argmax(win)), win.shape)
        drifts.append(max(abs(y0 + my - y), abs(x0 + mx - x)))
    if not drifts:
        return r
    return int(min(r, np.ceil(np.percentile(drifts, 75))))


def _canon(v):
    """The one of ``v`` and ``-v`` in the upper half-plane (dy > 0, or dy == 0 and dx > 0)."""
    y, x = int(v[0]), int(v[1])
    return (y, x) if (y > 0 or (y == 0 and x > 0)) else (-y, -x)


def _max_filter(a: np.ndarray, size: int) -> np.ndarray:
    """``scipy.ndimage.maximum_filter(a, size, mode="nearest")``, the same values
    (a maximum is exact; "nearest" is OpenCV's replicated border), from OpenCV:
    every method looks for a period first, and importing SciPy for it kept its
    ~27 MB of RSS resident through the whole synthesis."""
    import cv2

    return cv2.dilate(a, np.ones((size, size), np.uint8), borderType=cv2.BORDER_REPLICATE)


def find_lattice(exemplar: np.ndarray, *, channel_axis: int | None = -1,
                 known: np.ndarray | None = None) -> Lattice | None:
    """The exemplar's translation lattice from its autocorrelation peaks, or None.

    Peaks are local maxima (5x5) of the normalised autocorrelation of the
    exemplar's grey levels, at lags of at least ``MIN_PERIOD`` and at most a
    quarter of the exemplar side, of at least ``MIN_PEAK``, that rise
    ``PROMINENCE`` above the lowest value on the line from the origin. Of the
    pairs of the 12 strongest, the finest lattice whose points in range
    correlate on average within ``_NEAR_BEST`` (0.9) of the best pair's is kept (a coarser
    sub-lattice correlates as well, a wrong finer one does not), if that mean
    is at least ``MIN_PEAK``. ``tol`` is how far the peaks drift from its
    points (3rd quartile); when they drift as far as an eighth of the period,
    there is no lattice (a perspective photo, uneven slabs).

    Parameters
    ----------
    exemplar : ndarray, (h, w) or (h, w, C)
        Float image.
    channel_axis : int or None
        Axis of the channels (None: 2-D grey).
    known : ndarray of bool, (h, w), optional
        Read these pixels only (a fill's known part: whatever its hole holds, paint or
        a smooth continuation, is no part of the period).

    Returns
    -------
    Lattice or None
        None when no significant period is found (irregular textures); for stripes
        straight across, ``(P, 0)`` and ``(0, 1)`` (or the transposed pair).

    References
    ----------
    Liu, Lin, Hays. Near-regular texture analysis and manipulation. ACM
    SIGGRAPH 2004 (autocorrelation peaks as the lattice).

    Examples
    --------
    >>> yy, xx = np.mgrid[0:96, 0:96]
    >>> row = yy // 12
    >>> brick = ((yy % 12 < 2) | ((xx + 12 * (row % 2)) % 24 < 2)).astype(np.float32)
    >>> lat = find_lattice(brick, channel_axis=None)
    >>> lat.b1, lat.b2
    ((12, 12), (12, -12))
    >>> bool(lat.allows(36, 12)), bool(lat.allows(12, 0))
    (True, False)
    >>> find_lattice(np.random.default_rng(0).random((96, 96)), channel_axis=None) is None
    True
    """
    if known is None:
        # Cached by content: the method looks first, the detectors then read the same exemplar.
        key = content_key(np.asarray(exemplar), channel_axis, "lattice")
        if key in _CACHE:
            return _CACHE[key]
        return _CACHE.put(key, _find_lattice(exemplar, channel_axis, None))
    return _find_lattice(exemplar, channel_axis, known)


def _find_lattice(exemplar, channel_axis, known) -> Lattice | None:
    ex = np.asarray(exemplar)
    if channel_axis is not None and ex.ndim == 3:
        # The grey levels in float64 without a float64 copy of every channel.
        ex = np.moveaxis(ex, channel_axis, -1).mean(-1, dtype=np.float64)
    ex = np.asarray(ex, np.float64)
    h, w = ex.shape
    if min(h, w) < 4 * MIN_PERIOD or not (ex.std() if known is None else ex[known].std()) > 0:
        return None
    a = autocorrelation(ex, known)
    c, lim = (h // 2, w // 2), (h // 4, w // 4)
    grid, stripes = _grid(a, c, lim), _stripes(a, c, lim)
    if grid is not None and stripes is not None:
        # A 2-D lattice whose basis points stand no higher than the stripes' ridge at their lag
        # across is the ridge's noise (a fill's masked autocorrelation shows such peaks along it):
        # a wall's bricks and blocks stand well above their courses' ridge.
        axis = 0 if stripes.b2[0] else 1
        ridge = _ridge(a, c, lim, axis)
        if any(abs(v[axis]) <= lim[axis] and a[c[0] + v[0], c[1] + v[1]] - ridge[abs(v[axis])] < OVER_RIDGE
               for v in (grid.b1, grid.b2)):
            return stripes
    return grid or stripes


def _grid(a: np.ndarray, c: tuple[int, int], lim: tuple[int, int]) -> Lattice | None:
    """:func:`find_lattice`'s two-vector lattice of the autocorrelation ``a`` (origin ``c``), or None."""
    h, w = a.shape
    # Broadcast lags, not full-size coordinate planes (8 MiB each at 1024 px).
    dy, dx = np.arange(h)[:, None] - c[0], np.arange(w)[None, :] - c[1]
    upper = (dy > 0) | ((dy == 0) & (dx > 0))
    cheb = np.maximum(np.abs(dy), np.abs(dx))
    # Lags up to a quarter of each side: four repeats within the exemplar, and
    # the overlap each lag averages over is at least 9/16 of it.
    near = (np.abs(dy) <= h // 4) & (np.abs(dx) <= w // 4) & (cheb >= MIN_PERIOD)
    peak = (a == _max_filter(a, 5)) & upper & near & (a >= MIN_PEAK)
    cand = []
    for y, x in zip(*np.nonzero(peak)):
        d = (int(y - c[0]), int(x - c[1]))
        if a[y, x] - _line_min(a, c, d) >= PROMINENCE:
            cand.append((float(a[y, x]), d))
    if not cand:
        return None
    # The strongest peaks, then the pair of them whose lattice correlates best at
    # every one of its points in range; of nearly as good ones, the finest (a
    # coarser sub-lattice correlates as well, a too fine one does not).
    cand = sorted(cand, key=lambda vd: (-vd[0], vd[1]))[:12]
    loose = _max_filter(a, 3)  # a photo's period drifts by a pixel
    best = []
    for i, (_, p) in enumerate(cand):
        for _, q in cand[i + 1:]:
            if abs(p[0] * q[1] - p[1] * q[0]) <= 0.25 * np.hypot(*p) * np.hypot(*q):
                continue
            r1, r2 = _reduce(p, q)
            if min(np.abs(r1).max(), np.abs(r2).max()) < MIN_PERIOD:
                continue  # a ridge (stripes) or noise, not two periods
            score = _lattice_score(loose, c, r1, r2, lim)
            if score is not None:
                best.append((score, abs(int(r1[0] * r2[1] - r1[1] * r2[0])), _canon(r1), _canon(r2)))
    if not best:
        return None  # periodic along one direction at most (stripes: _stripes)
    top = max(s for s, *_ in best)
    strength, _, b1, b2 = min((b for b in best if b[0] >= _NEAR_BEST * top), key=lambda b: (b[1], -b[0]))
    periods = [np.hypot(*b1), np.hypot(*b2)]
    if strength < MIN_PEAK:
        return None
    cap = max(1, int(min(periods) // 8))
    tol = _drift(a, c, b1, b2, lim, cap)
    if tol >= cap:
        # The peaks wander as far as they were looked for: no lattice (a
        # perspective photo, slabs of uneven width).
        return None
    return Lattice(tuple(int(v) for v in b1), None if b2 is None else tuple(int(v) for v in b2),
                   strength, tol)


def _ridge(a: np.ndarray, c: tuple[int, int], lim: tuple[int, int], axis: int) -> np.ndarray:
    """``ridge[d]``: the least autocorrelation at lag ``d`` across ``axis`` (0: across the rows),
    over every lag along within a quarter side, for ``d`` from 0 to that quarter."""
    n, m = lim[axis], lim[1 - axis]
    win = a[c[0]:c[0] + n + 1, c[1] - m:c[1] + m + 1] if axis == 0 else a[c[0] - m:c[0] + m + 1, c[1]:c[1] + n + 1].T
    return win.min(axis=1)


def _stripes(a: np.ndarray, c: tuple[int, int], lim: tuple[int, int]) -> Lattice | None:
    """Stripes along the rows (or the columns): a period ``P`` across them, any shift along them.

    The autocorrelation then has a ridge: at the lag ``P`` across, at least ``MIN_PEAK`` for every
    lag along within a quarter side (its minimum over them, so a 2-D pattern's isolated peaks do
    not count), and ``PROMINENCE`` above the lowest ridge value between the origin and ``P``. As a
    lattice: ``(P, 0)`` and ``(0, 1)`` (or ``(0, P)`` and ``(1, 0)``), whose translations are the
    multiples of ``P`` across, any along, so the methods keep it as they keep a 2-D one. Of the
    ridges within ``_NEAR_BEST`` of the strongest, the finest period is kept; stripes both ways
    are a grid, which the 2-D search did not find: None.
    """
    found = []
    for axis in (0, 1):
        n = lim[axis]
        ridge = _ridge(a, c, lim, axis)
        lags = [d for d in range(MIN_PERIOD, n + 1)
                if ridge[d] >= MIN_PEAK and ridge[d] >= ridge[d - 1] and (d == n or ridge[d] >= ridge[d + 1])
                and ridge[d] - ridge[1:d + 1].min() >= PROMINENCE]
        if lags:
            top = max(ridge[d] for d in lags)
            P = min(d for d in lags if ridge[d] >= _NEAR_BEST * top)
            # How far the ridge's peaks at P, 2P, ... drift from them (as _drift, per axis).
            cap = max(1, P // 8)
            drifts = [int(np.argmax(ridge[k - cap:k + cap + 1])) - cap
                      for k in range(P, n - cap + 1, P)] or [0]
            tol = int(min(cap, np.ceil(np.percentile(np.abs(drifts), 75))))
            if tol < cap:
                found.append((axis, P, float(ridge[P]), tol))
    if len(found) != 1:
        return None
    axis, P, strength, tol = found[0]
    across, along = ((P, 0), (0, 1)) if axis == 0 else ((0, P), (1, 0))
    return Lattice(along, across, strength, tol)  # shortest first, as the 2-D search reduces them


def wrapping_lattice(image: np.ndarray, shape: tuple[int, int], known: np.ndarray | None = None) -> Lattice | None:
    """:func:`find_lattice` of ``image`` (its ``known`` pixels) when an ``shape`` torus holds it
    (:meth:`Lattice.wraps`), else None: the period a tileable fill of that size can keep across its wrap."""
    lattice = find_lattice(image, known=known)
    return lattice if lattice is not None and lattice.b2 is not None and lattice.wraps(*shape) else None


def lattice_record(lattice: Lattice | None) -> list | None:
    """The methods' ``diagnostics["lattice"]``: ``[b1, b2]`` as lists (None: no lattice)."""
    if lattice is None:
        return None
    return [list(lattice.b1), None if lattice.b2 is None else list(lattice.b2)]


def phase_jogs(source: np.ndarray, lattice: Lattice, *, tileable: bool = False, area: bool = True) -> dict:
    """How often the cuts of a patch-based output break the exemplar's period.

    At every 4-neighbour pair of output pixels copied from different copies
    (their sources do not continue each other), the two copies' offsets
    (source minus position) differ by a vector; the cut keeps the period when
    it is a lattice vector (within ``lattice.tol``), and jogs the courses
    otherwise.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
        Exemplar coordinates of each output pixel (-1: blended, skipped).
    lattice : Lattice
        The exemplar's lattice (:func:`find_lattice`).
    tileable : bool
        Count the wrap-around pairs too.
    area : bool
        Compute ``in_phase_area`` (a sort of every pixel's offset: most of the
        cost; the detectors read the edge counts only and pass False).

    Returns
    -------
    dict
        ``cut_edges`` (pairs across a cut), ``jog_edges`` (those out of
        phase), ``jog_share`` (their share, 0 when there is no cut) and
        ``in_phase_area`` (share of pixels whose offset is in phase with the
        most common offset's; absent with ``area=False``).

    Examples
    --------
    >>> lat = Lattice((0, 8), (8, 0), 1.0, 0)
    >>> yy, xx = np.mgrid[0:16, 0:16]
    >>> src = np.stack([yy, xx], -1)
    >>> src[:, 8:, 1] += 8   # a second copy a period away: in phase
    >>> phase_jogs(src, lat)["jog_share"]
    0.0
    >>> src[:, 8:, 0] += 4   # half a period down: every cut edge jogs
    >>> phase_jogs(src, lat)["jog_share"]
    1.0
    """
    src = np.asarray(source)
    H, W = src.shape[:2]
    good = (src >= 0).all(-1)
    # Offsets made in place in one int64 copy (a position grid beside it was 48 MB at 1024).
    off = src.astype(np.int64)
    off[..., 0] -= np.arange(H)[:, None]
    off[..., 1] -= np.arange(W)
    cut = jog = 0
    for axis in (0, 1):
        if tileable:
            o2, g2 = np.roll(off, -1, axis), np.roll(good, -1, axis)
            o1, g1 = off, good
            # Wrapping rows/columns: the neighbour's position is one circumference on.
            o2 = o2.copy()
            if axis == 0:
                o2[-1, :, 0] += H
            else:
                o2[:, -1, 1] += W
        else:
            sl1 = (slice(0, H - 1), slice(None)) if axis == 0 else (slice(None), slice(0, W - 1))
            sl2 = (slice(1, H), slice(None)) if axis == 0 else (slice(None), slice(1, W))
            o1, o2, g1, g2 = off[sl1], off[sl2], good[sl1], good[sl2]
        d = o2 - o1
        brk = g1 & g2 & (d != 0).any(-1)
        cut += int(brk.sum())
        db = d[brk]  # the lattice test on the cut edges only
        jog += int(np.count_nonzero(~lattice.allows(db[:, 0], db[:, 1])))
    if not area:
        return {"cut_edges": cut, "jog_edges": jog, "jog_share": jog / cut if cut else 0.0}
    flat = off[good]
    area = 0.0
    if flat.size:
        keys, counts = np.unique(flat, axis=0, return_counts=True)
        oy, ox = keys[int(np.argmax(counts))]
        area = float(lattice.allows(flat[:, 0] - oy, flat[:, 1] - ox).mean())
    return {"cut_edges": cut, "jog_edges": jog, "jog_share": jog / cut if cut else 0.0,
            "in_phase_area": area}
