"""Statistics of the provenance map: exemplar coverage, verbatim copies, seam visibility."""
from __future__ import annotations

import numpy as np

from texcore import as_image

from ..seams import seam_costs_from_source

__all__ = ["copy_components", "copy_statistics", "seam_visibility"]


def _check_source(source, exemplar_shape):
    src = np.asarray(source)
    if src.ndim != 3 or src.shape[2] != 2 or src.shape[0] == 0 or src.shape[1] == 0:
        raise ValueError(f"source must have shape (H, W, 2), got {src.shape}")
    if not np.issubdtype(src.dtype, np.integer):
        raise ValueError(f"source must be an integer array, got dtype {src.dtype}")
    shape = tuple(int(s) for s in tuple(exemplar_shape)[:2])
    if len(shape) != 2 or min(shape) < 1:
        raise ValueError(f"exemplar_shape must be (h, w[, C]) with h, w >= 1, got {exemplar_shape!r}")
    src = src.astype(np.int64)
    h, w = shape
    valid = (src[..., 0] >= 0) & (src[..., 0] < h) & (src[..., 1] >= 0) & (src[..., 1] < w)
    return src, valid, shape


def copy_components(source, exemplar_shape, *, exemplar_tileable: bool = False,
                    valid=None):
    """Label the verbatim copies of a provenance map.

    A copy is a 4-connected region of output pixels with one offset
    ``source - position`` (modulo the exemplar size when it wraps).

    Returns
    -------
    labels : ndarray of int, (H, W)
        Component label per pixel, 0 for pixels without a valid source.
    sizes : ndarray of int
        ``sizes[k]`` pixels carry label ``k`` (``sizes[0]`` counts invalid pixels).
    offsets : ndarray of int64, (H, W, 2)
        The offset of each pixel.

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003 (patches placed at offsets).

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:8, 0:8]
    >>> labels, sizes, _ = copy_components(np.stack([yy % 4, xx], -1), (4, 8))
    >>> sizes[1:].tolist()
    [32, 32]
    """
    from skimage.measure import label

    src, ok, (h, w) = _check_source(source, exemplar_shape)
    if valid is not None:
        ok = ok & valid
    H, W = src.shape[:2]
    yy, xx = np.mgrid[0:H, 0:W]
    off = np.stack([src[..., 0] - yy, src[..., 1] - xx], axis=-1)
    if exemplar_tileable:
        off[..., 0] %= h
        off[..., 1] %= w
    # One integer key per offset; invalid pixels get a key no offset can have.
    span = W + w + 1
    key = (off[..., 0] + H + h) * (2 * span) + (off[..., 1] + span)
    key = np.where(ok, key, -1)
    labels = label(key, background=-1, connectivity=1)
    sizes = np.bincount(labels.ravel())
    return labels, sizes, off


def copy_statistics(source, exemplar_shape, *, exemplar_tileable: bool = False) -> dict:
    """Coverage and verbatim copying from a provenance map.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
        Exemplar (row, col) of each output pixel; ``-1`` (or anything outside the
        exemplar) marks a pixel that was not copied.
    exemplar_shape : tuple
        ``(h, w)`` or ``(h, w, C)`` of the exemplar.
    exemplar_tileable : bool
        Offsets are compared modulo the exemplar size (copies that wrap around
        the exemplar stay one copy).

    Returns
    -------
    dict
        ``coverage``: fraction of exemplar pixels used at least once.
        ``largest_copy_share``: the largest 4-connected region of output pixels
        sharing one offset ``source - position``, as a share of the output.
        ``continuation``: share of the horizontally and vertically neighbouring
        output pixel pairs whose second pixel continues the first one's copy
        (1 for a verbatim crop; about 1 - 2/b for b x b blocks; near 0 for
        pixel-by-pixel synthesis that never continues a copy).

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003 (offsets of copied patches).

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:64, 0:64]
    >>> src = np.stack([yy % 32, xx % 32], axis=-1).astype(np.int32)   # 2x2 tiling
    >>> copy_statistics(src, (32, 32))["largest_copy_share"]
    0.25
    """
    src, ok, (h, w) = _check_source(source, exemplar_shape)
    H, W = src.shape[:2]
    used = np.zeros(h * w, bool)
    used[(src[..., 0] * w + src[..., 1])[ok]] = True
    labels, sizes, off = copy_components(src, (h, w), exemplar_tileable=exemplar_tileable)
    largest = int(sizes[1:].max()) if sizes.size > 1 else 0
    pairs = same = 0
    for axis in (0, 1):
        if src.shape[axis] < 2:
            continue
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(None, -1), slice(1, None)
        a, b = tuple(a), tuple(b)
        both = ok[a] & ok[b]
        eq = both & (off[a] == off[b]).all(axis=-1)
        pairs += both.size
        same += int(eq.sum())
    return {
        "coverage": float(used.mean()),
        "largest_copy_share": largest / float(H * W),
        "continuation": same / pairs if pairs else 0.0,
    }



_DIFF_FLOOR = 1.0 / 255.0


def _neighbour_m(ex: np.ndarray, axis: int) -> float:
    """Mean Kwatra M of a one-pixel slip of the exemplar along ``axis``."""
    n = ex.shape[axis]
    if n < 2:
        return 0.0
    diff = np.diff(ex, axis=axis)
    step = np.linalg.norm(diff, axis=-1)  # ||E(a) - E(a + d)|| for every a
    if n < 3:
        return float(2.0 * step.mean())
    first = [slice(None)] * 2
    second = [slice(None)] * 2
    first[axis], second[axis] = slice(None, -1), slice(1, None)
    return float((step[tuple(first)] + step[tuple(second)]).mean())


def seam_visibility(
    source,
    exemplar,
    *,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    image=None,
) -> dict:
    """Seam cost per seam edge against the exemplar's own neighbour differences.

    Every edge between neighbouring output pixels s, t whose copies differ
    (different offsets) is a seam edge; its cost is Kwatra et al.'s

        M(s, t, A, B) = ||A(s) - B(s)|| + ||A(t) - B(t)||

    from :func:`synth.seams.seam_costs_from_source` (with ``image``, its
    generalisation ``M_vis`` to the final image, which is M for an unblended
    output: the seams of the cut as they look after blending). The baseline is the same M
    for the smallest possible change of copy: B is A slipped by one pixel along
    the edge (B = A shifted by d = t - s). Then A(s) - B(s) and A(t) - B(t) are
    differences of adjacent exemplar pixels, so the baseline is the mean of
    ``||E(a) - E(a + d)|| + ||E(a + d) - E(a + 2d)||`` over the exemplar, about
    twice its mean neighbour difference, measured per edge direction and
    weighted by how many seam edges run in each direction.

    ``ratio`` = mean seam cost / baseline. A seam whose two sides agree as well
    as adjacent exemplar pixels do has ratio 1: it is as visible as an ordinary
    step inside the texture. For a texture with no spatial correlation (white
    noise) even random seams have ratio 1, correctly, since they cannot be
    seen; for a texture whose neighbours are correlated with coefficient rho,
    random seams have a ratio of about 1 / sqrt(1 - rho) (Gaussian model), so a
    block shuffle of a smooth or structured texture scores well above 1 while a
    good graph cut, which routes seams where the copies agree, stays near 1.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
        Provenance map; edges touching a pixel without a valid source are skipped.
    exemplar : ndarray, (h, w) or (h, w, C)
    tileable : bool
        Also score the output's wrap-around edges.
    exemplar_tileable : bool
        Shifted exemplar coordinates wrap instead of clamping.
    image : ndarray, (H, W) or (H, W, C), optional
        The final output, when it is not the copies themselves (blended along
        the seams ``source`` records).

    Returns
    -------
    dict
        ``mean_seam_cost`` (0 without seams), ``exemplar_neighbour_diff`` (the
        baseline), ``ratio`` (0 without seams; the baseline is floored at one
        8-bit level so constant exemplars do not divide by zero),
        ``seam_edges`` (count).

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003, section 3.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> yy, xx = np.mgrid[0:16, 0:16]
    >>> seam_visibility(np.stack([yy + 3, xx + 5], -1), ex)["seam_edges"]
    0
    """
    ex, _ = as_image(exemplar, name="exemplar")
    src, ok, _ = _check_source(source, ex.shape)
    safe = np.where(ok[..., None], src, 0)
    if image is not None:
        image, _ = as_image(image, name="image")
    cost = seam_costs_from_source(safe, ex, tileable=tileable, exemplar_tileable=exemplar_tileable,
                                  image=image)
    H, W = src.shape[:2]
    counts, sums = [], []
    for axis, (dy, dx) in enumerate(((0, 1), (1, 0))):
        t_ok = np.roll(ok, shift=(-dy, -dx), axis=(0, 1))
        edge = ok & t_ok
        t_src = np.roll(src, shift=(-dy, -dx), axis=(0, 1))
        seam = edge & ~((t_src[..., 0] - src[..., 0] == dy) & (t_src[..., 1] - src[..., 1] == dx))
        if exemplar_tileable:
            h, w = ex.shape[:2]
            seam &= ~(((t_src[..., 0] - src[..., 0] - dy) % h == 0)
                      & ((t_src[..., 1] - src[..., 1] - dx) % w == 0))
        if not tileable:
            if axis == 0:
                seam[:, -1] = False
            else:
                seam[-1, :] = False
        elif (W if axis == 0 else H) < 2:
            seam[:] = False  # a 1-pixel wrap edge joins a pixel to itself
        counts.append(int(seam.sum()))
        sums.append(float(cost[..., axis][seam].astype(np.float64).sum()))
    n = sum(counts)
    # Horizontal edges (axis 0) slip along columns: exemplar axis 1.
    base_h, base_v = _neighbour_m(ex, 1), _neighbour_m(ex, 0)
    if n:
        base = (counts[0] * base_h + counts[1] * base_v) / n
        mean_cost = sum(sums) / n
    else:
        wh = [ex.shape[1] > 1, ex.shape[0] > 1]
        base = (base_h * wh[0] + base_v * wh[1]) / max(1, sum(wh))
        mean_cost = 0.0
    ratio = mean_cost / max(base, _DIFF_FLOOR) if n else 0.0
    return {
        "mean_seam_cost": float(mean_cost),
        "exemplar_neighbour_diff": float(base),
        "ratio": float(ratio),
        "seam_edges": int(n),
    }
