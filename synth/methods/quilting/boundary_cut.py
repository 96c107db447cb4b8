"""The minimum error boundary cut of image quilting (Efros & Freeman 2001, section 2.1).

A block that overlaps earlier work is stitched in along a minimum-error path
through the overlap, found by dynamic programming, so every output pixel is a
verbatim copy of one exemplar pixel.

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

import numpy as np

__all__ = ["min_error_cut", "min_cut_costs", "strip_cut_costs", "boundary_mask", "SIDES"]

#: Sides of a block, in the clockwise order in which the cut runs around it.
SIDES = ("left", "top", "right", "bottom")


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
    if not np.isfinite(e).all():
        # Every row needs a finite entry its neighbours' can reach, or the backtrack has nowhere to go:
        # a barrier is a large finite cost, which the cut crosses only where it must.
        raise ValueError("errors must be finite (use a large finite cost for pixels the cut must avoid)")
    cuts, cost = _chain_cuts([e], [False], [False], None)
    return cuts[0], cost


def min_cut_costs(errors: np.ndarray) -> np.ndarray:
    """Costs of the minimum-error vertical cuts of a batch of strips, at once.

    The cost of :func:`min_error_cut` for every strip of ``errors`` (K, rows,
    width), by the same dynamic programme run over all K strips together (no
    backtracking): ranking many candidate blocks by their cut costs then takes a
    few NumPy operations per row rather than one Python-level programme per block.

    Examples
    --------
    >>> import numpy as np
    >>> e = np.random.default_rng(0).random((3, 6, 4))
    >>> bool(np.allclose(min_cut_costs(e), [min_error_cut(s)[1] for s in e]))
    True
    """
    e = np.asarray(errors, dtype=np.float64)
    if e.ndim != 3 or 0 in e.shape:
        raise ValueError(f"errors must be a non-empty (K, rows, width) array, got shape {e.shape}")
    K, L, w = e.shape
    Dp = np.full((K, w + 2), np.inf)
    Dp[:, 1:-1] = e[:, 0]
    for t in range(1, L):
        best = np.minimum(np.minimum(Dp[:, :-2], Dp[:, 1:-1]), Dp[:, 2:])
        Dp[:, 1:-1] = best + e[:, t]
    return Dp[:, 1:-1].min(axis=1)


def strip_cut_costs(errors: np.ndarray, **widths: int) -> np.ndarray:
    """Sum over the present sides of each block's independent strip cut costs.

    ``errors`` is (K, n, n), one overlap error map per candidate block; ``widths``
    the strip widths as for :func:`boundary_mask` (``left=``, ``top=``, ``right=``,
    ``bottom=``). Each strip is cut on its own over its whole length (corners are
    counted in both strips that share them, and the cuts are not joined), which
    approximates the cost of :func:`boundary_mask`'s joined cut at a small
    fraction of its price (one batched programme per side instead of one
    programme per block, eight for a four-sided block): enough to rank candidate
    blocks.

    Examples
    --------
    >>> import numpy as np
    >>> e = np.random.default_rng(0).random((2, 8, 8))
    >>> c = strip_cut_costs(e, left=2, top=3)
    >>> bool(np.allclose(c, [min_error_cut(s[:, :2])[1] + min_error_cut(s[:3].T)[1] for s in e]))
    True
    """
    e = np.asarray(errors, dtype=np.float64)
    total = np.zeros(e.shape[0])
    for side in SIDES:
        w = int(widths.get(side, 0))
        if w <= 0:
            continue
        strip = {"left": e[:, :, :w], "right": e[:, :, -w:],
                 "top": e[:, :w, :].transpose(0, 2, 1), "bottom": e[:, -w:, :].transpose(0, 2, 1)}[side]
        total += min_cut_costs(strip)
    return total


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


#: Strips at most this wide run the programme's rows as Python floats
#: (:func:`_narrow_rows`): a default 5 px overlap costs a few numpy calls per
#: row otherwise, a tenth of a block's time.
_NARROW = 12


def _narrow_rows(Dp, cc, t0, n_entry, prev_tab, entered) -> None:
    """The row loop of :func:`_chain_cuts` on Python floats, in place on ``Dp``.

    The same float64 operations as the vectorised loop (minimum of the three
    predecessors, plus the cell's cost; entering from the previous strip on
    ties), so the table is the same bit for bit.
    """
    L, w = cc.shape
    rows = Dp.tolist()
    ccl = cc.tolist()
    Lp = prev_tab.shape[0] if prev_tab is not None else 0
    for t in range(t0 + 1, L):
        p, c, r = rows[t - 1], ccl[t], rows[t]
        for a in range(w):
            m = p[a] if p[a] < p[a + 1] else p[a + 1]
            if p[a + 2] < m:
                m = p[a + 2]
            r[a + 1] = m + c[a]
        if t < n_entry:
            enter = float(prev_tab[Lp - 1 - t, t])
            if enter <= r[t + 1]:
                r[t + 1] = enter
                entered.append(t)
    Dp[:] = rows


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
        if w <= _NARROW:
            _narrow_rows(Dp, cc, t0, n_entry, prev_tab, entered)
        else:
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
