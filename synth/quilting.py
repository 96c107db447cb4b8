"""Image quilting (Efros & Freeman 2001): blocks stitched along minimum-error cuts.

The output is covered by square blocks in raster order on a grid with a fixed
overlap. Each new block is one of the exemplar blocks whose overlap error
(sum of squared differences with what is already in the output) lies within
``1 + tolerance`` of the best, chosen uniformly at random. It is then stitched in
along a minimum-error boundary cut through the overlap, found by dynamic
programming, so every output pixel is a verbatim copy of one exemplar pixel.

Boundary cuts
-------------
Each side of a block that overlaps earlier work (left, top, and for tileable
output also right and bottom) has a *strip* of overlap and one monotone cut
through it: an 8-connected path with one pixel per row (left / right strips) or
per column (top / bottom strips). Pixels on the block's side of the cut, and the
cut pixels themselves, take the new block; the rest keep the old output.

Where two strips meet (the corner of the L), the two cuts are joined into one
path by a single dynamic programme run around the block (see
:func:`boundary_mask`): the vertical cut is confined to the corner's lower-left
triangle (``x <= y``), the horizontal one to its upper-right triangle
(``y <= x``), and the path passes from one to the other on the diagonal, at the
diagonal pixel that minimises the summed cost of both cuts. Beyond the meeting
point each cut is extended straight to the strip's outer edge. A pixel is new
only when it is on the new side of *every* cut; because each cut lies on the new
side of the other, the cuts never cross, the new region is connected to the
block's interior and the old region to the overlap's outer edges. With four sides
(the last block of a tileable output) the path is a closed loop; it is found by
trying each meeting point of one corner.
"""
from __future__ import annotations

import math
import time
from numbers import Integral, Real

import cv2
import numpy as np

from ._finish import finish
from ._progress import progress_bar
from .placement import masked_ssd_sum
from ._validate import as_image, check_memory, make_rng, parse_size, restore_layout
from .result import SynthesisResult
from .seams import seam_costs_from_source

__all__ = ["quilt", "min_error_cut", "boundary_mask", "transfer"]

#: Sides of a block, in the clockwise order in which the cut runs around it.
SIDES = ("left", "top", "right", "bottom")

# Relative rounding of cv2.matchTemplate's expanded-form SSD in float32 (measured
# about 1e-7 of the summed energy, i.e. < 1 ulp); 64 ulps is a safe margin.
_SSD_REL_EPS = 64 * float(np.finfo(np.float32).eps)


# --------------------------------------------------------------------------- cuts
def min_error_cut(errors: np.ndarray) -> tuple[np.ndarray, float]:
    """Minimum-error vertical cut through an overlap strip by dynamic programming.

    Parameters
    ----------
    errors : ndarray, (rows, width)
        Non-negative per-pixel error of the overlap (e.g. squared differences).

    Returns
    -------
    path : ndarray of int, (rows,)
        Column of the cut in each row; consecutive rows differ by at most 1
        (an 8-connected path). For a horizontal cut pass ``errors.T``.
    cost : float
        Sum of ``errors`` along the path, the minimum over all such paths.

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001, section 2.1.

    Examples
    --------
    >>> import numpy as np
    >>> e = np.array([[5, 0, 5], [5, 5, 0], [5, 0, 5]], float)
    >>> path, cost = min_error_cut(e)
    >>> path.tolist(), cost
    ([1, 2, 1], 0.0)
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 2 or e.size == 0:
        raise ValueError(f"errors must be a non-empty 2-D array, got shape {e.shape}")
    cuts, cost = _chain_cuts([e], [False], [False], None)
    return cuts[0], cost


def _segment_costs(errors: np.ndarray, side: str, width: int) -> np.ndarray:
    """A side's strip in canonical coordinates: (t along the cut, a across it).

    ``t`` runs clockwise around the block (left strip bottom to top, top strip left
    to right, right strip top to bottom, bottom strip right to left) and ``a = 0``
    is the strip's outer edge, so every side is the same problem.
    """
    if side == "left":
        return errors[::-1, :width]
    if side == "top":
        return errors[:width, :].T
    if side == "right":
        return errors[:, ::-1][:, :width]
    return errors[::-1, ::-1][:width, :].T


def _side_mask(cut: np.ndarray, side: str, n: int) -> np.ndarray:
    """Pixels (block coordinates) on the new side of ``cut`` (canonical t -> a)."""
    canon = np.arange(n)[None, :] >= cut[:, None]  # (t, a)
    if side == "left":
        return canon[::-1, :]
    if side == "top":
        return canon.T
    if side == "right":
        return canon[:, ::-1]
    return canon.T[::-1, ::-1]


def _chain_cuts(costs, has_pred, has_succ, start):
    """One dynamic programme along a chain of strips joined at corners.

    ``costs[k]`` is strip k in canonical (t, a) coordinates. Where strip k has a
    predecessor, its first ``w_{k-1}`` positions lie in the shared corner and the
    cut may only use ``a <= t`` there; where it has a successor its last ``w_{k+1}``
    positions need ``a <= L-1-t``. The path passes from strip k-1 to strip k on the
    corner diagonal, pixel ``(L-1-d, d)`` of k-1 being pixel ``(d, d)`` of k.
    ``start = d0`` forces the path to begin at ``(d0, d0)`` of strip 0 and to end
    on the same pixel of the last strip (a closed loop).

    Returns the per-strip cut positions (extended straight beyond where the path
    enters and leaves) and the path's total cost. The loop runs over positions
    along the cut, vectorised across the strip.
    """
    inf = np.inf
    tables, backs = [], []
    for k, c in enumerate(costs):
        L, w = c.shape
        allowed = np.ones((L, w), bool)
        t_idx = np.arange(L)[:, None]
        a_idx = np.arange(w)[None, :]
        if has_pred[k]:
            wp = costs[k - 1].shape[1]
            allowed &= ~((t_idx < wp) & (a_idx > t_idx))
        if has_succ[k]:
            ws = costs[(k + 1) % len(costs)].shape[1]
            allowed &= ~((t_idx >= L - ws) & (a_idx > L - 1 - t_idx))
        cc = np.where(allowed, c, inf)
        # D is stored with an inf column on each side so that the three
        # predecessors of every cell are plain shifted views.
        Dp = np.full((L, w + 2), inf)
        D = Dp[:, 1:-1]
        back = np.zeros((L, w), np.int8)  # -1/0/1: a offset of predecessor; 2 entry; 3 start
        prev_tab = tables[k - 1] if (has_pred[k] and k > 0) else None
        entered = []
        if k == 0 and start is not None:
            t0 = start
            D[t0, t0] = cc[t0, t0]
            starts = [(t0, t0)]
        elif prev_tab is not None:
            t0 = 0
            D[0, 0] = prev_tab[-1, 0]
            entered.append(0)
            starts = []
        else:
            t0 = 0
            D[0] = cc[0]
            starts = [(0, a) for a in range(w)]
        n_entry = min(w, costs[k - 1].shape[1]) if prev_tab is not None else 0
        Lp = prev_tab.shape[0] if prev_tab is not None else 0
        tmp = np.empty(w)
        for t in range(t0 + 1, L):
            np.minimum(Dp[t - 1, :-2], Dp[t - 1, 1:-1], out=tmp)
            np.minimum(tmp, Dp[t - 1, 2:], out=tmp)
            np.add(tmp, cc[t], out=D[t])
            if t < n_entry:
                enter = prev_tab[Lp - 1 - t, t]
                # Ties go to entering here: the later meeting point, so the two
                # cuts never touch twice on the diagonal.
                if enter <= D[t, t]:
                    D[t, t] = enter
                    entered.append(t)
        # Predecessors of all rows at once (any argmin is an optimal predecessor).
        if L > 1:
            trip = np.stack((Dp[:-1, :-2], Dp[:-1, 1:-1], Dp[:-1, 2:]))
            back[1:] = np.argmin(trip, axis=0) - 1
        for t in entered:
            back[t, t] = 2
        for t, a in starts:
            back[t, a] = 3
        tables.append(D)
        backs.append(back)

    # Backtrack from the end of the last strip.
    m = len(costs)
    k = m - 1
    L = costs[k].shape[0]
    if start is not None:
        t, a = L - 1 - start, start
        total = float(tables[k][t, a] - costs[0][start, start])
    else:
        t, a = L - 1, int(np.argmin(tables[k][-1]))
        total = float(tables[k][t, a])
    raw = [np.full(c.shape[0], -1, np.int64) for c in costs]
    while True:
        raw[k][t] = a
        b = int(backs[k][t, a])
        if b == 3:
            break
        if b == 2:
            k -= 1
            t, a = costs[k].shape[0] - 1 - t, a
            continue
        t, a = t - 1, a + b
    cuts = []
    for r in raw:
        on = np.flatnonzero(r >= 0)
        # Straight extension beyond the meeting points keeps the corner's outer
        # part on the old side without creating a seam of its own.
        r[: on[0]] = r[on[0]]
        r[on[-1] + 1:] = r[on[-1]]
        cuts.append(r)
    return cuts, total


def boundary_mask(
    errors: np.ndarray, *, left: int = 0, top: int = 0, right: int = 0, bottom: int = 0
) -> tuple[np.ndarray, float]:
    """Which pixels of a block take the new patch, from minimum-error cuts.

    Parameters
    ----------
    errors : ndarray, (n, n)
        Per-pixel overlap error between the new block and the output (only the
        strips are read).
    left, top, right, bottom : int
        Width of the overlap strip on each side (0: no overlap there).

    Returns
    -------
    new : ndarray of bool, (n, n)
        True where the new block is kept: on the new side of every cut.
    cost : float
        Total error along the cut(s).

    Notes
    -----
    Adjacent strips are joined at their corner by one dynamic programme (see the
    module docstring): the cut enters the corner on its diagonal, at the pixel that
    minimises the summed cost of both cuts, each cut confined to its triangle so
    they cannot cross. Opposite strips without a strip between them are cut
    independently. Four strips form a loop, solved by trying every meeting point of
    the bottom-left corner.

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001, section 2.1 (minimum error boundary cut).

    Examples
    --------
    >>> import numpy as np
    >>> e = np.random.default_rng(0).random((8, 8))
    >>> new, cost = boundary_mask(e, left=2, top=2)
    >>> bool(new[2:, 2:].all()), bool(new[0, 0])
    (True, False)
    """
    e = np.asarray(errors, dtype=np.float64)
    n = e.shape[0]
    widths = dict(left=left, top=top, right=right, bottom=bottom)
    present = [s for s in SIDES if widths[s] > 0]
    new = np.ones((n, n), bool)
    if not present:
        return new, 0.0

    def run_chain(chain, start=None, cyclic=False):
        costs = [_segment_costs(e, s, widths[s]) for s in chain]
        m = len(chain)
        pred = [cyclic or i > 0 for i in range(m)]
        succ = [cyclic or i < m - 1 for i in range(m)]
        return _chain_cuts(costs, pred, succ, start)

    total = 0.0
    if len(present) == 4:
        best = None
        n_diag = min(widths["bottom"], widths["left"])
        for d0 in range(n_diag):
            cuts, cost = run_chain(list(SIDES), start=d0, cyclic=True)
            if best is None or cost <= best[1]:
                best = (cuts, cost, d0)
        # If the loop passes the bottom-left diagonal twice (possible on ties, or
        # by float rounding between loops summed from different starts), start it
        # at the later pixel: the cost does not rise and the corner's old pixels
        # are not cut off.
        while True:
            cuts, cost, d0 = best
            twice = [d for d in range(d0 + 1, n_diag)
                     if cuts[0][d] == d and cuts[3][n - 1 - d] == d]
            if not twice:
                break
            d0 = twice[-1]
            best = (*run_chain(list(SIDES), start=d0, cyclic=True), d0)
        chains = [(list(SIDES), best[0])]
        total = best[1]
    else:
        chains = []
        for s in present:
            i = SIDES.index(s)
            if SIDES[i - 1] in present:
                continue  # not the start of a chain
            chain = [s]
            while SIDES[(SIDES.index(chain[-1]) + 1) % 4] in present:
                chain.append(SIDES[(SIDES.index(chain[-1]) + 1) % 4])
            cuts, cost = run_chain(chain)
            chains.append((chain, cuts))
            total += cost
    for chain, cuts in chains:
        for s, cut in zip(chain, cuts):
            new &= _side_mask(cut, s, n)
    return new, total


# ----------------------------------------------------------------------- matching
def _check_int(value, name, lo, hi):
    if not isinstance(value, Integral) or isinstance(value, bool):
        raise ValueError(f"{name} must be an int, got {value!r}")
    value = int(value)
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value}")
    return value


def _check_float(value, name, lo, hi=math.inf):
    if not isinstance(value, Real) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not lo <= value <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {value}")
    return float(value)


def _positions(extent: int, block: int, step: int, tileable: bool, name: str) -> list[int]:
    """Block origins along one axis, and the canvas extent they cover."""
    if not tileable:
        n = 1 if extent <= block else math.ceil((extent - block) / step) + 1
        return [i * step for i in range(n)]
    # On a torus the last block must overlap the first one, so the steps are
    # spread evenly (each <= step, hence overlaps >= the requested one).
    n = max(2, math.ceil(extent / step))
    pos = [(i * extent) // n for i in range(n)]
    steps = [pos[(i + 1) % n] - pos[i] if i < n - 1 else extent - pos[i] for i in range(n)]
    if min(steps) < 1 or steps[-1] + steps[-2] < block:
        raise ValueError(
            f"tileable {name} {extent} is too small for block={block} with overlap "
            f"{block - step}: the wrap-around overlaps would collide; use {name} >= "
            f"{2 * block}, a smaller block, or overlap <= block // 2"
        )
    return pos


def _overlap_ssd(ex_pad, ex_sq, template, mask, n_pos):
    """SSD of ``template`` over the masked pixels at each of the ``n_pos`` block positions."""
    return masked_ssd_sum(ex_pad, ex_sq, template, mask)[: n_pos[0], : n_pos[1]]


def _validate_common(exemplar, block, overlap, tolerance, seed, channel_axis):
    ex, was_2d = as_image(exemplar, name="exemplar", channel_axis=channel_axis)
    eh, ew = ex.shape[:2]
    side = min(eh, ew)
    if side < 2:
        raise ValueError(
            f"exemplar is {eh}x{ew}; quilting needs at least 2x2 pixels (blocks of at least 2)"
        )
    block = min(32, side) if block is None else _check_int(block, "block", 2, side)
    overlap = max(1, block // 6) if overlap is None else _check_int(overlap, "overlap", 1, block - 1)
    tolerance = _check_float(tolerance, "tolerance", 0.0)
    rng = make_rng(seed)
    return ex, was_2d, block, overlap, tolerance, rng


def _pick(err, tolerance, energy, rng):
    """Index of a candidate within (1 + tolerance) of the best error."""
    best = float(err.min())
    # When the best match is exact (best == 0) the relative rule alone would keep
    # only positions whose float32 rounding happened to give 0, so an absolute
    # margin of a few ulps of the summed energy is added.
    thr = best * (1.0 + tolerance) + _SSD_REL_EPS * energy
    cand = np.flatnonzero(err.ravel() <= thr)
    return int(cand[rng.integers(len(cand))]), best, len(cand)


# -------------------------------------------------------------------------- quilt
def _quilt_canvas(ex, ys, xs, Hc, Wc, *, block, tolerance, tileable, exemplar_tileable,
                  rng, progress, guide=None, desc="quilting"):
    """Cover a (Hc, Wc) canvas with blocks at origins ys x xs; returns (source, stats).

    ``guide(ex_pad, n_pos, win, mask, ov_err, energy) -> (err, energy)`` may
    replace the overlap error of every candidate (texture transfer); without it
    the error is the overlap SSD alone. ``energy`` scales the rounding margin.
    """
    eh, ew, C = ex.shape
    if exemplar_tileable:
        ex_pad = np.pad(ex, ((0, block - 1), (0, block - 1), (0, 0)), mode="wrap")
        n_pos = (eh, ew)
    else:
        ex_pad = ex
        n_pos = (eh - block + 1, ew - block + 1)

    ex_sq = np.ascontiguousarray((ex_pad * ex_pad).sum(axis=-1))
    out = np.zeros((Hc, Wc, C), np.float32)
    src = np.zeros((Hc, Wc, 2), np.int32)
    filled = np.zeros((Hc, Wc), bool)
    ar = np.arange(block)
    n_y, n_x = len(ys), len(xs)
    total_cut = 0.0
    err_sum, err_px, n_cand, n_matched, exact = 0.0, 0, 0, 0, 0
    bar = progress_bar(n_y * n_x, desc, progress)
    for by, y0 in enumerate(ys):
        rows = (y0 + ar) % Hc
        for bx, x0 in enumerate(xs):
            cols = (x0 + ar) % Wc
            widths = dict(
                left=(xs[bx - 1] + block - x0) if bx > 0 else 0,
                top=(ys[by - 1] + block - y0) if by > 0 else 0,
                right=(x0 + block - Wc) if tileable and bx == n_x - 1 else 0,
                bottom=(y0 + block - Hc) if tileable and by == n_y - 1 else 0,
            )
            if tileable:
                win = np.ix_(rows, cols)
            else:  # plain slices are views: no gather
                win = (slice(y0, y0 + block), slice(x0, x0 + block))
            cur = np.ascontiguousarray(out[win])
            mask = filled[win]
            if mask.any():
                m32 = mask.astype(np.float32)
                err = _overlap_ssd(ex_pad, ex_sq, cur, m32, n_pos)
                energy = 2.0 * float((cur * cur)[mask].sum())
            else:
                err = np.zeros(n_pos, np.float32)
                energy = 0.0
            if guide is not None:
                err, energy = guide(ex_pad, n_pos, win, mask, err, energy)
            idx, best, k = _pick(err, tolerance, energy, rng)
            sy, sx = divmod(idx, n_pos[1])
            patch = ex_pad[sy: sy + block, sx: sx + block]
            if mask.any():
                e = ((patch - cur) ** 2).sum(axis=-1)
                new, cut_cost = boundary_mask(e, **widths)
                new |= ~mask  # defensive: nothing unfilled may stay empty
                total_cut += cut_cost
                n_ov = int(mask.sum())
                err_sum += float(e[mask].sum())
                err_px += n_ov
                exact += best <= _SSD_REL_EPS * energy
                n_cand += k
                n_matched += 1
            else:
                new = np.ones((block, block), bool)
            ny, nx = np.nonzero(new)
            oy, ox = rows[ny], cols[nx]
            out[oy, ox] = patch[ny, nx]
            src[oy, ox, 0] = (sy + ny) % eh
            src[oy, ox, 1] = (sx + nx) % ew
            filled[win] = True
            bar.update(1)
    bar.close()

    stats = dict(
        blocks=n_y * n_x,
        grid=[n_y, n_x],
        mean_overlap_error=err_sum / err_px if err_px else 0.0,
        total_cut_cost=total_cut,
        mean_candidates=n_cand / n_matched if n_matched else 0.0,
        exact_matches=int(exact),
    )
    return src, stats


def quilt(
    exemplar,
    size,
    *,
    block: int | None = None,
    overlap: int | None = None,
    tolerance: float = 0.1,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    seed=0,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
) -> SynthesisResult:
    """Synthesize a texture by image quilting.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        The example texture (float in [0, 1], or integers scaled by their range).
    size : int or (int, int)
        Output (height, width); an int means square. Any size: the grid of blocks
        is synthesized larger and cropped.
    block : int, optional
        Block side, 2..min(h, w). Default ``min(32, h, w)``.
    overlap : int, optional
        Overlap between neighbouring blocks, 1..block-1. Default ``block // 6``
        (at least 1), as in the paper.
    tolerance : float
        Candidates are the exemplar blocks whose overlap error is at most
        ``best * (1 + tolerance) + eps``; one is chosen uniformly. ``eps`` is
        64 float32 ulps of the overlap's energy (``2 * sum(overlap**2)``), above
        the rounding of the float32 expanded-form SSD, so that when the best match
        is exact (``best == 0``, e.g. the exemplar's own continuation) every exact
        match is kept rather than only those whose rounding happened to give 0.
        Default 0.1 (the paper's value); must be finite and >= 0.
    tileable : bool
        Make the output tile seamlessly: the last column (row) of blocks also
        overlaps the first one across the wrap-around and is cut against it. The
        block steps are then spread evenly over the output size (overlaps are at
        least ``overlap``); each side must be large enough that the wrap overlaps
        do not collide (about ``2 * block``).
    exemplar_tileable : bool
        The exemplar itself tiles: blocks may wrap around its border.
    seed : int or numpy.random.Generator
        Randomness; same input, parameters and seed give the same bytes.
    channel_axis : int or None
        Axis of the channels (None: 2-D grayscale).
    progress : bool
        Show a progress bar on stderr (when it is a terminal).
    allow_large : bool
        Skip the memory guard.

    Returns
    -------
    SynthesisResult
        ``image == exemplar[source]`` exactly (no blending); ``seam_cost`` from
        :func:`synth.seams.seam_costs_from_source`; diagnostics ``blocks``,
        ``grid``, ``mean_overlap_error`` (mean squared error per overlap pixel of
        the chosen blocks, summed over channels), ``total_cut_cost`` (sum of the
        squared-difference error along all cuts), ``mean_candidates`` (per block
        with an overlap), ``exact_matches`` (blocks whose best overlap error was 0,
        typically the exemplar's own continuation), ``seam_cost`` (sum of
        ``seam_cost``).

    Raises
    ------
    ValueError
        Bad image, size or parameters (block, overlap out of range, negative or
        non-finite tolerance, tileable output too small for the block), or too much
        memory needed.

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((48, 48, 3), dtype=np.float32)
    >>> res = quilt(ex, (64, 80), block=16, seed=1)
    >>> res.image.shape, bool((res.image == ex[res.source[..., 0], res.source[..., 1]]).all())
    ((64, 80, 3), True)
    """
    t_start = time.perf_counter()
    ex, was_2d, block, overlap, tolerance, rng = _validate_common(
        exemplar, block, overlap, tolerance, seed, channel_axis
    )
    H, W = parse_size(size)
    tileable, exemplar_tileable = bool(tileable), bool(exemplar_tileable)
    eh, ew, C = ex.shape
    step = block - overlap
    ys = _positions(H, block, step, tileable, "height")
    xs = _positions(W, block, step, tileable, "width")
    Hc = H if tileable else ys[-1] + block
    Wc = W if tileable else xs[-1] + block
    check_memory(
        Hc * Wc * (24 * C + 64), what=f"a {H}x{W} quilted output", allow_large=allow_large
    )

    src, stats = _quilt_canvas(
        ex, ys, xs, Hc, Wc, block=block, tolerance=tolerance, tileable=tileable,
        exemplar_tileable=exemplar_tileable, rng=rng, progress=progress,
    )
    src = np.ascontiguousarray(src[:H, :W])
    image = ex[src[..., 0], src[..., 1]]  # exact provenance by construction
    seam = seam_costs_from_source(
        src, ex, tileable=tileable, exemplar_tileable=exemplar_tileable
    )
    result = SynthesisResult(
        image=restore_layout(image, was_2d),
        source=src,
        method="quilting",
        params=dict(
            size=[H, W], block=block, overlap=overlap, tolerance=tolerance,
            tileable=tileable, exemplar_tileable=exemplar_tileable,
            seed=int(seed) if isinstance(seed, Integral) else None,
        ),
        diagnostics=dict(**stats, seam_cost=float(seam.sum())),
        seam_cost=seam,
        elapsed=0.0,
    )
    return finish(result, ex, t_start)


# ----------------------------------------------------------------------- transfer
def _luminance(img: np.ndarray) -> np.ndarray:
    """Correspondence map: Rec. 601 luma of RGB(A), the first channel of gray(+alpha),
    the channel mean otherwise."""
    c = img.shape[2]
    if c >= 3 and c <= 4:
        lum = img[..., 0] * 0.299 + img[..., 1] * 0.587 + img[..., 2] * 0.114
    elif c <= 2:
        lum = img[..., 0]
    else:
        lum = img.mean(axis=-1)
    return np.ascontiguousarray(lum, dtype=np.float32)


def transfer(
    exemplar,
    target,
    *,
    block: int | None = None,
    overlap: int | None = None,
    alpha: float | None = None,
    iterations: int = 1,
    tolerance: float = 0.1,
    exemplar_tileable: bool = False,
    match_luminance: bool = True,
    seed=0,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
) -> SynthesisResult:
    """Texture transfer: render ``target`` in the texture of ``exemplar``.

    Quilting where each block's error is
    ``alpha * overlap_error + (1 - alpha) * correspondence_error``: the overlap
    error is the mean squared difference with the blocks already placed (and, from
    the second iteration on, with the previous iteration's result over the whole
    block); the correspondence error is the mean squared difference between the
    block's luminance and the target's luminance there. Each iteration redoes the
    whole image with blocks a third smaller.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        Source texture.
    target : array_like, (H, W) or (H, W, C')
        Image to reproduce; only its luminance is used. The output has its size.
    block : int, optional
        Block side of the first iteration, 2..min(h, w). Default ``min(16, h, w)``.
    overlap : int, optional
        Overlap; default ``block // 6`` (at least 1) at every iteration.
    alpha : float in [0, 1], optional
        Weight of the overlap error. Default: the paper's schedule
        ``alpha_i = 0.8 i / (N - 1) + 0.1`` for iterations ``i = 0..N-1``
        (0.1 for a single iteration).
    iterations : int
        Number of passes, >= 1 (the paper used 3 to 5).
    tolerance : float
        Candidate tolerance, as in :func:`quilt`.
    exemplar_tileable : bool
        Blocks may wrap around the exemplar.
    match_luminance : bool
        Remap the target's luminance to the exemplar's mean and standard deviation
        first, so the correspondence term compares like with like.
    seed, channel_axis, progress, allow_large
        As in :func:`quilt` (``channel_axis`` applies to both images).

    Returns
    -------
    SynthesisResult
        ``method="quilting-transfer"``; exact provenance and seam costs as in
        :func:`quilt`; diagnostics per iteration (``blocks``, ``block``,
        ``alpha``) and ``correspondence_error`` (mean squared luminance
        difference between the result and the (remapped) target).

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001, section 3.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((48, 48, 3), dtype=np.float32)
    >>> target = np.tile(np.linspace(0, 1, 40, dtype=np.float32), (30, 1))
    >>> transfer(ex, target, block=8).image.shape
    (30, 40, 3)
    """
    t_start = time.perf_counter()
    ex0, _, _, _, _, _ = _validate_common(exemplar, 2, None, 0.0, 0, channel_axis)
    side = min(ex0.shape[:2])
    if block is None:
        block = min(16, side)
    ex, was_2d, block, overlap0, tolerance, rng = _validate_common(
        exemplar, block, overlap, tolerance, seed, channel_axis
    )
    tgt, _ = as_image(target, name="target", channel_axis=channel_axis)
    iterations = _check_int(iterations, "iterations", 1, 16)
    if alpha is not None:
        alpha = _check_float(alpha, "alpha", 0.0, 1.0)
    H, W = tgt.shape[:2]
    eh, ew, C = ex.shape
    check_memory(
        (H + block) * (W + block) * (28 * C + 72), what=f"a {H}x{W} texture transfer",
        allow_large=allow_large,
    )
    ex_lum = _luminance(ex)
    t_lum = _luminance(tgt)
    if match_luminance:
        t_std = float(t_lum.std())
        scale = float(ex_lum.std()) / t_std if t_std > 1e-6 else 0.0
        t_lum = ((t_lum - float(t_lum.mean())) * scale + float(ex_lum.mean())).astype(np.float32)

    prev = None
    src = None
    per_iter = []
    for it in range(iterations):
        b = max(2, int(round(block * (2.0 / 3.0) ** it)))
        ov = overlap0 if overlap is None and it == 0 else (
            max(1, b // 6) if overlap is None else min(int(overlap), b - 1))
        a = alpha if alpha is not None else (
            0.8 * it / (iterations - 1) + 0.1 if iterations > 1 else 0.1)
        step = b - ov
        ys = _positions(H, b, step, False, "height")
        xs = _positions(W, b, step, False, "width")
        Hc, Wc = ys[-1] + b, xs[-1] + b
        pad = ((0, Hc - H), (0, Wc - W))
        lum_c = np.pad(t_lum, pad, mode="edge")
        prev_c = None if prev is None else np.pad(prev, (*pad, (0, 0)), mode="edge")
        ex_lum_pad = (np.pad(ex_lum, ((0, b - 1), (0, b - 1)), mode="wrap")
                      if exemplar_tileable else ex_lum)

        def guide(ex_pad, n_pos, win, mask, ov_err, energy, *, _a=a, _b=b, _lum=lum_c,
                  _prev=prev_c, _exl=ex_lum_pad):
            tl = np.ascontiguousarray(_lum[win])
            corr = cv2.matchTemplate(_exl, tl, cv2.TM_SQDIFF)[: n_pos[0], : n_pos[1]]
            corr = np.maximum(corr, 0.0) / (_b * _b)
            n_alpha = int(mask.sum()) * C
            ov = ov_err
            e_ov = energy
            if _prev is not None:
                pb = np.ascontiguousarray(_prev[win])
                # The expanded form: cv2's TM_SQDIFF takes at most 4 channels.
                ex_sq = np.ascontiguousarray((ex_pad * ex_pad).sum(axis=-1))
                ov = ov + _overlap_ssd(ex_pad, ex_sq, pb, np.ones(pb.shape[:2], np.float32), n_pos)
                n_alpha += _b * _b * C
                e_ov += 2.0 * float((pb * pb).sum())
            err = (1.0 - _a) * corr
            e_tot = (1.0 - _a) * 2.0 * float((tl * tl).sum()) / (_b * _b)
            if n_alpha:
                err = err + (_a / n_alpha) * ov
                e_tot += _a * e_ov / n_alpha
            return err, e_tot

        src, stats = _quilt_canvas(
            ex, ys, xs, Hc, Wc, block=b, tolerance=tolerance, tileable=False,
            exemplar_tileable=exemplar_tileable, rng=rng, progress=progress, guide=guide,
            desc=f"transfer {it + 1}/{iterations}",
        )
        src = np.ascontiguousarray(src[:H, :W])
        prev = ex[src[..., 0], src[..., 1]]
        per_iter.append(dict(block=b, overlap=ov, alpha=a, blocks=stats["blocks"],
                             total_cut_cost=stats["total_cut_cost"]))

    image = prev
    seam = seam_costs_from_source(src, ex, exemplar_tileable=exemplar_tileable)
    corr_err = float(((_luminance(image) - t_lum) ** 2).mean())
    result = SynthesisResult(
        image=restore_layout(image, was_2d),
        source=src,
        method="quilting-transfer",
        params=dict(
            size=[H, W], block=block, overlap=overlap, alpha=alpha, iterations=iterations,
            tolerance=tolerance, exemplar_tileable=bool(exemplar_tileable),
            match_luminance=bool(match_luminance),
            seed=int(seed) if isinstance(seed, Integral) else None,
        ),
        diagnostics=dict(
            iterations=per_iter,
            blocks=sum(d["blocks"] for d in per_iter),
            correspondence_error=corr_err,
            seam_cost=float(seam.sum()),
        ),
        seam_cost=seam,
    )
    return finish(result, ex, t_start)
