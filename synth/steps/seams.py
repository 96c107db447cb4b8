"""Seam costs recomputed from a provenance map.

The cost of the seam edge between neighbouring output pixels s and t, copied from
two different places of the exemplar, is Kwatra et al.'s matching quality cost

    M(s, t, A, B) = ||A(s) - B(s)|| + ||A(t) - B(t)||,

where A is the copy that put s in the output and B the copy that put t: A(t) is
the pixel that A's copy would have placed at t, that is the exemplar at
``source[s] + (t - s)``. The norm is the Euclidean norm over channels. This works
for any method that records provenance, so graph-cut seams, quilting seams and
pixel-synthesis discontinuities are measured on one scale.

Given the final image O (after a seam blend, whose pixels are no longer copies),
the cost of the same edge is M generalised to what is visible: how far the
output's step across the edge is from the step either copy would have made,

    M_vis(s, t) = ||(O(t) - O(s)) - (A(t) - A(s))|| + ||(O(t) - O(s)) - (B(t) - B(s))||.

For an unblended output (O(s) = A(s), O(t) = B(t)) the two terms are
||B(t) - A(t)|| and ||B(s) - A(s)||: M_vis is M. A blend that removes a smooth
offset between the copies makes the step the copies' own (small M_vis); a
high-frequency mismatch cannot be blended away and still costs what it did.
"""
from __future__ import annotations

import numpy as np
from texcore.arrays import channel_norm, pixels_at

__all__ = ["seam_costs_from_source", "copy_breaks"]

#: Edge directions: ``[..., 0]`` to the right neighbour, ``[..., 1]`` to the lower one.
_DIRS = ((0, 1), (1, 0))
#: Output pixels per band of :func:`seam_costs_from_source`.
_BAND_PIXELS = 1 << 18


def copy_breaks(source: np.ndarray, *, tileable: bool = False) -> np.ndarray:
    """Where a neighbour does not continue a pixel's copy: the seam edges.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
        Exemplar (row, col) of each output pixel.
    tileable : bool
        Also judge the wrap-around edges (last column to first, last row to first).

    Returns
    -------
    breaks : ndarray of bool, (H, W, 2)
        ``[..., 0]``: the right neighbour's source is not ``source + (0, 1)``;
        ``[..., 1]``: the lower neighbour's is not ``source + (1, 0)``. Border
        edges are False unless ``tileable``.

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:2, 0:4]
    >>> src = np.stack([yy, xx % 2], axis=-1)      # two copies side by side
    >>> copy_breaks(src)[..., 0].astype(int).tolist()
    [[0, 1, 0, 0], [0, 1, 0, 0]]
    """
    src = np.asarray(source)
    if not np.issubdtype(src.dtype, np.signedinteger) or src.dtype.itemsize < 4:
        src = src.astype(np.int64)
    out = np.zeros(src.shape[:2] + (2,), bool)
    # Each neighbour is a shifted slice (no rolled copy of the map): the right
    # neighbour of column j is column j + 1, the wrap edge column 0.
    y, x = src[..., 0], src[..., 1]
    right = out[:, :-1, 0]
    np.not_equal(y[:, 1:], y[:, :-1], out=right)
    right |= (x[:, 1:] - x[:, :-1]) != 1
    down = out[:-1, :, 1]
    np.not_equal(x[1:], x[:-1], out=down)
    down |= (y[1:] - y[:-1]) != 1
    if tileable:
        out[:, -1, 0] = (y[:, 0] != y[:, -1]) | (x[:, 0] - x[:, -1] != 1)
        out[-1, :, 1] = (x[0] != x[-1]) | (y[0] - y[-1] != 1)
    return out


def _lookup(exemplar, rows, cols, wrap):
    h, w = exemplar.shape[:2]
    if wrap:
        rows, cols = rows % h, cols % w
    else:
        # A shifted coordinate can fall off the exemplar when the copy did not
        # reach the neighbour; its nearest available pixel is the best stand-in.
        rows, cols = np.clip(rows, 0, h - 1), np.clip(cols, 0, w - 1)
    return pixels_at(exemplar, rows, cols)


def seam_costs_from_source(
    source: np.ndarray,
    exemplar: np.ndarray,
    *,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    image: np.ndarray | None = None,
    breaks: np.ndarray | None = None,
) -> np.ndarray:
    """Cost of every seam edge implied by a provenance map.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
        Exemplar (row, col) of each output pixel.
    exemplar : ndarray, (h, w) or (h, w, C)
        The exemplar (float, [0, 1]).
    tileable : bool
        Also score the wrap-around edges of the output (last column to first,
        last row to first).
    exemplar_tileable : bool
        Shifted exemplar coordinates wrap instead of clamping.
    image : ndarray, (H, W) or (H, W, C), optional
        The final output O (e.g. blended along the seams): the cost is then
        ``M_vis`` (module docstring), the visible step's distance from either
        copy's own step; without it, or for an image whose pixels are the
        copies, Kwatra's M.
    breaks : ndarray of bool, (H, W, 2), optional
        Only these edges are costed (the rest are 0): some of the copy breaks (default: all of
        them, :func:`copy_breaks`), for a caller that already knows which edges it reads.

    Returns
    -------
    cost : ndarray of float32, (H, W, 2)
        ``cost[..., 0]``: edge to the right neighbour, ``cost[..., 1]``: edge to the
        lower neighbour; zero where both pixels continue the same copy (equal
        offsets ``source - position``). The last column (row) is the wrap-around
        edge when ``tileable`` and zero otherwise.

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003, section 3.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8)
    >>> yy, xx = np.mgrid[0:8, 0:8]
    >>> src = np.stack([yy, np.where(xx < 4, xx, xx - 2)], -1)   # a seam after column 3
    >>> cut = ex[src[..., 0], src[..., 1]]
    >>> m = seam_costs_from_source(src, ex)
    >>> bool(np.allclose(m, seam_costs_from_source(src, ex, image=cut)))
    True
    >>> shifted = cut + np.where(xx < 4, 0.0, 2 / 63)   # removes the step's offset
    >>> float(seam_costs_from_source(src, ex, image=shifted)[0, 3, 0]) < 1e-6 < float(m[0, 3, 0])
    True
    """
    ex = np.asarray(exemplar, dtype=np.float32)
    if ex.ndim == 2:
        ex = ex[..., None]
    src = np.asarray(source)
    H, W = src.shape[:2]
    img = None
    if image is not None:
        img = np.asarray(image, dtype=np.float32)
        if img.ndim == 2:
            img = img[..., None]
        if img.shape != (H, W, ex.shape[2]):
            raise ValueError(f"image shape {img.shape} does not match source {src.shape[:2]} "
                             f"and exemplar channels {ex.shape[2]}")
    out = np.zeros((H, W, 2), np.float32)
    if breaks is None:
        breaks = copy_breaks(src, tileable=tileable)
    # Only the seam edges are costed (every other edge costs 0 by definition): a
    # few percent of the edges for a patch method, so the lookups shrink with
    # them. Bands of rows keep the temporaries (the break positions, four
    # exemplar lookups, int64 coordinates) bounded at any output size.
    band = max(1, _BAND_PIXELS // max(W, 1))
    for axis, (dy, dx) in enumerate(_DIRS):
        for r0 in range(0, H, band):
            r1 = min(r0 + band, H)
            ry, cx = np.nonzero(breaks[r0:r1, :, axis])
            if ry.size == 0:
                continue
            ry += r0
            ty, tx = (ry + dy) % H, (cx + dx) % W  # the neighbour t of each seam pixel s
            s = src[ry, cx].astype(np.int64)
            t = src[ty, tx].astype(np.int64)  # neighbour's source
            # A(s), B(t) are the output values; A(t) = ex[s + d], B(s) = ex[t - d].
            a_s = _lookup(ex, s[..., 0], s[..., 1], exemplar_tileable)
            b_t = _lookup(ex, t[..., 0], t[..., 1], exemplar_tileable)
            a_t = _lookup(ex, s[..., 0] + dy, s[..., 1] + dx, exemplar_tileable)
            b_s = _lookup(ex, t[..., 0] - dy, t[..., 1] - dx, exemplar_tileable)
            if img is None:
                cost = channel_norm(a_s - b_s) + channel_norm(a_t - b_t)
            else:
                step = img[ty, tx] - img[ry, cx]  # O(t) - O(s)
                cost = channel_norm(step - (a_t - a_s)) + channel_norm(step - (b_t - b_s))
            out[ry, cx, axis] = cost
    return out
