"""Statistics of the provenance map: exemplar coverage, verbatim copies, seam visibility."""
from __future__ import annotations

import numpy as np

from texcore import as_image
from texcore.arrays import channel_norm
from texcore.cache import BoundedCache, content_key
from texcore.regions import label_equal

from ..steps.bands import row_bands, with_next_row
from ..steps.seams import copy_breaks, seam_costs_from_source

__all__ = ["copy_components", "copy_statistics", "neighbour_baselines", "seam_visibility"]


def _check_source(source, exemplar_shape, *, convert=True):
    src = np.asarray(source)
    if src.ndim != 3 or src.shape[2] != 2 or src.shape[0] == 0 or src.shape[1] == 0:
        raise ValueError(f"source must have shape (H, W, 2), got {src.shape}")
    if not np.issubdtype(src.dtype, np.integer):
        raise ValueError(f"source must be an integer array, got dtype {src.dtype}")
    shape = tuple(int(s) for s in tuple(exemplar_shape)[:2])
    if len(shape) != 2 or min(shape) < 1:
        raise ValueError(f"exemplar_shape must be (h, w[, C]) with h, w >= 1, got {exemplar_shape!r}")
    if not convert:  # the caller converts band by band (synth.steps.bands)
        return src, None, shape
    src = src.astype(np.int64)
    return src, _valid_source(src, shape), shape


def _valid_source(src, shape):
    h, w = shape
    return (src[..., 0] >= 0) & (src[..., 0] < h) & (src[..., 1] >= 0) & (src[..., 1] < w)


def copy_components(source, exemplar_shape, *, exemplar_tileable: bool = False,
                    valid=None, offsets: bool = True):
    """Label the verbatim copies of a provenance map.

    A copy is a 4-connected region of output pixels with one offset
    ``source - position`` (modulo the exemplar size when it wraps).

    Returns
    -------
    labels : ndarray of int, (H, W)
        Component label per pixel, 0 for pixels without a valid source.
    sizes : ndarray of int
        ``sizes[k]`` pixels carry label ``k`` (``sizes[0]`` counts invalid pixels).
    offsets : ndarray of int64, (H, W, 2), or None
        The offset of each pixel (None with ``offsets=False``, which saves
        16 bytes per output pixel for callers that need the labels only).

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
    src, _, (h, w) = _check_source(source, exemplar_shape, convert=False)
    H, W = src.shape[:2]
    span = W + w + 1
    # One integer key per offset; invalid pixels get a key no offset can have.
    # Computed a band of rows at a time (synth.steps.bands): only the key and the
    # labels are full size, not the int64 coordinates and offsets.
    # int32 keys where every key fits (labelling them takes about half the time of int64 keys).
    kt = np.int32 if (2 * h + H + 1) * 2 * span < 2**31 else np.int64
    key = np.empty((H, W), kt)
    # The offsets in the key's own type, in place: int64 offset stacks were half the labelling's
    # time (an invalid source's key may wrap around; it is replaced by -1).
    ys, xs = np.arange(H, dtype=kt)[:, None], np.arange(W, dtype=kt)[None, :]
    for y0, y1 in row_bands(H, W):
        band = src[y0:y1]
        oy = band[..., 0].astype(kt) - ys[y0:y1]
        ox = band[..., 1].astype(kt) - xs
        if exemplar_tileable:
            oy %= h
            ox %= w
        oy += H + h
        oy *= 2 * span
        oy += ox
        oy += span
        ok = _valid_source(band, (h, w))
        if valid is not None:
            ok &= valid[y0:y1]
        key[y0:y1] = np.where(ok, oy, -1)
    # scikit-image's labels without importing SciPy (texcore.regions), over the key when it is
    # int32 (no second map-sized array).
    labels = label_equal(key, -1, out=key if key.dtype == np.int32 else None)
    del key
    # Counted a band of rows at a time: bincount widens its input to int64, a map-sized copy.
    n = int(labels.max()) + 1 if labels.size else 1
    sizes = np.zeros(n, np.int64)
    for y0, y1 in row_bands(H, W):
        sizes += np.bincount(labels[y0:y1].ravel(), minlength=n)
    if not offsets:
        return labels, sizes, None
    off = np.empty((H, W, 2), np.int64)
    for y0, y1 in row_bands(H, W):
        off[y0:y1] = _offsets(src, y0, y1, (h, w), exemplar_tileable)
    return labels, sizes, off


def _offsets(src, y0, y1, shape, exemplar_tileable):
    """``source - position`` of rows ``y0:y1`` (modulo the exemplar when it wraps), int64."""
    s = src[y0:y1].astype(np.int64)
    off = np.stack([s[..., 0] - np.arange(y0, y1)[:, None], s[..., 1] - np.arange(src.shape[1])], axis=-1)
    if exemplar_tileable:
        off[..., 0] %= shape[0]
        off[..., 1] %= shape[1]
    return off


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
# Exemplar baselines of seam_visibility by content (see neighbour_baselines).
_NEIGHBOUR_CACHE = BoundedCache()


def neighbour_baselines(ex: np.ndarray) -> tuple[float, float]:
    """Mean Kwatra M of a one-pixel slip of the exemplar along x and along y (cached by content)."""
    # The detectors judge several windows of one output against one exemplar: its baselines are
    # computed once, not once per window (for a 1024 px exemplar, two passes over 12 MiB each time).
    key = content_key(ex)
    if key not in _NEIGHBOUR_CACHE:
        _NEIGHBOUR_CACHE.put(key, (_neighbour_m(ex, 1), _neighbour_m(ex, 0)))
    return _NEIGHBOUR_CACHE[key]


def _neighbour_m(ex: np.ndarray, axis: int) -> float:
    """Mean Kwatra M of a one-pixel slip of the exemplar along ``axis``."""
    n = ex.shape[axis]
    if n < 2:
        return 0.0
    H, W = ex.shape[:2]
    step = np.empty((H - 1, W) if axis == 0 else (H, W - 1), np.result_type(ex.dtype, np.float32))
    # ||E(a) - E(a + d)|| for every a, a band of rows at a time: the same values as one
    # full-size np.diff and norm (each element is its own channel sum), without their
    # full-size temporaries (3x the exemplar's size).
    for y0, y1 in row_bands(step.shape[0], W):
        part = np.diff(ex[y0:y1 + 1], axis=0) if axis == 0 else np.diff(ex[y0:y1], axis=1)
        step[y0:y1] = channel_norm(part)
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

    from :func:`synth.steps.seams.seam_costs_from_source` (with ``image``, its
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
    full, _, shape = _check_source(source, ex.shape, convert=False)
    if image is not None:
        image, _ = as_image(image, name="image")
    H, W = full.shape[:2]
    counts, sums = [0, 0], [0.0, 0.0]
    # A band of rows (with the row below it) at a time: the int64 copies and
    # lookups of a full-size pass would cost ~130 B per output pixel (synth.steps.bands).
    for y0, y1 in row_bands(H, W):
        src = with_next_row(full, y0, y1, tileable).astype(np.int64)
        n_rows = y1 - y0
        ok = _valid_source(src, shape)
        safe = np.where(ok[..., None], src, 0)
        img = None if image is None else with_next_row(image, y0, y1, tileable)
        # The copy breaks from shifted slices (synth.steps.seams.copy_breaks), not rolled copies of
        # the band: the same edges (the wrap edge in the last column and row when tileable).
        breaks = None if exemplar_tileable else copy_breaks(src, tileable=True)
        seams = np.zeros(src.shape[:2] + (2,), bool)
        for axis, (dy, dx) in enumerate(((0, 1), (1, 0))):
            t_ok = np.roll(ok, shift=(-dy, -dx), axis=(0, 1))
            edge = ok & t_ok
            if breaks is not None:
                seam = edge & breaks[..., axis]
            else:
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
                    seam[-1, :] = False  # the bottom row (only the last band has no row below)
            elif (W if axis == 0 else H) < 2:
                seam[:] = False  # a 1-pixel wrap edge joins a pixel to itself
            seams[:n_rows, :, axis] = seam[:n_rows]
        # Costed at these seam edges only (the same values as at every copy break).
        cost = seam_costs_from_source(safe, ex, tileable=tileable, exemplar_tileable=exemplar_tileable,
                                      image=img, breaks=seams)
        for axis in (0, 1):
            seam = seams[:n_rows, :, axis]
            counts[axis] += int(seam.sum())
            sums[axis] += float(cost[:n_rows, :, axis][seam].astype(np.float64).sum())
    n = sum(counts)
    # Horizontal edges (axis 0) slip along columns: exemplar axis 1.
    base_h, base_v = neighbour_baselines(ex)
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
