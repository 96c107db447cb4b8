"""Quality metrics for synthesized textures.

One distance is used everywhere a patch is compared with a patch: the
root-mean-square difference per pixel-channel over the patch,

    d(P, Q) = sqrt( sum_i (P_i - Q_i)^2 / (p * p * C) ),

so for images in [0, 1] it lies in [0, 1] and is comparable across patch sizes
and channel counts.

Metrics
-------
patch_coherence
    Output patch -> nearest exemplar patch (Simakov et al.'s coherence term;
    Kwatra et al.'s texture energy): garbage and seams raise it.
patch_completeness
    Exemplar patch -> nearest output patch (Simakov et al.'s completeness term):
    missing content and low variety raise it. Coherence alone rewards verbatim
    copying, so report both.
copy_statistics
    From the provenance map: coverage of the exemplar, the largest verbatim copy,
    the share of neighbours that continue the same copy.
seam_visibility
    Mean Kwatra seam cost per seam edge against the exemplar's own neighbour
    differences measured with the same formula.
wrap_seam_ratio
    Jump across the wrap-around border against interior jumps (tileability).
histogram_distance, lbp_distance, glcm_properties, glcm_distance
    First- and second-order statistics (colour histograms, local binary patterns,
    grey-level co-occurrence).
evaluate
    All of the above as one flat, JSON-friendly dict.

Nearest-patch search is exhaustive over the database (matrix products in float32
blocks, ``||a||^2 - 2 a.b + ||b||^2``, with the best candidate of every block
re-measured directly in float64 and exact duplicates found by hashing), so an
exact copy scores exactly 0. What is subsampled, by default, is the set of
*query* patches: a seeded random subset of ``max_queries`` (each evaluated
exactly), which keeps a 1024x1024 output against a 128x128 exemplar to a few
seconds of CPU time (coherence ~3.5 s, completeness ~6 s on two cores).
Pass ``max_queries=None`` for every patch. The cost grows with queries x
exemplar patches, so a large exemplar (512x512) is ~16x slower than 128x128.
"""
from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from texcore import as_image, make_rng
from texcore.colour import luminance as _luminance
from .seams import seam_costs_from_source

__all__ = [
    "patch_coherence",
    "patch_completeness",
    "copy_statistics",
    "copy_components",
    "seam_visibility",
    "wrap_seam_ratio",
    "histogram_distance",
    "lbp_distance",
    "glcm_properties",
    "glcm_distance",
    "evaluate",
    "luminance",
]

#: Default number of output patches evaluated by :func:`patch_coherence`.
COHERENCE_QUERIES = 1 << 15
#: Default number of exemplar patches evaluated by :func:`patch_completeness`.
COMPLETENESS_QUERIES = 1 << 9

# Blocks of the distance matrix (1024 x 8192 float32 = 32 MiB): large enough for
# threaded BLAS to pay off, small enough to stay in the last-level cache.
_QBLOCK = 1024
_DBLOCK = 8192
# Queries are gathered this many at a time (65536 x 147 float32 = 38 MiB).
_QSUPER = 1 << 16
# Database patches are cached across query blocks up to this many bytes.
_DB_CACHE_BYTES = 256 << 20


# --------------------------------------------------------------------------- #
# Argument checks
# --------------------------------------------------------------------------- #
def _pos_int(value, name: str, *, allow_none: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a positive int{' or None' if allow_none else ''}, got {value!r}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)


def _pair(output, exemplar):
    out, _ = as_image(output, name="output")
    ex, _ = as_image(exemplar, name="exemplar")
    if out.shape[2] != ex.shape[2]:
        raise ValueError(
            f"output has {out.shape[2]} channels but exemplar has {ex.shape[2]}; they must match"
        )
    return out, ex


def _effective_patch(patch: int, *images_and_wraps) -> int:
    """Clamp the patch side to the smallest non-wrapping image side."""
    p = _pos_int(patch, "patch")
    for img, wrap in images_and_wraps:
        if not wrap:
            p = min(p, img.shape[0], img.shape[1])
    return max(p, 1)


# --------------------------------------------------------------------------- #
# Exact nearest-patch search
# --------------------------------------------------------------------------- #
def _patch_view(img: np.ndarray, p: int, wrap: bool) -> np.ndarray:
    """All p x p patches, (ny, nx, C, p, p), as a view (wrap: one per pixel)."""
    if wrap:
        img = np.pad(img, ((0, p - 1), (0, p - 1), (0, 0)), mode="wrap")
    return sliding_window_view(img, (p, p), axis=(0, 1))


def _grid(ny: int, nx: int, stride: int = 1):
    ys, xs = np.meshgrid(np.arange(0, ny, stride), np.arange(0, nx, stride), indexing="ij")
    return ys.ravel(), xs.ravel()


def _sample_positions(ny, nx, stride, max_queries, seed):
    """Query positions: the strided grid, then a seeded random subset of it."""
    ys, xs = _grid(ny, nx, stride)
    if max_queries is not None and ys.size > max_queries:
        pick = np.sort(make_rng(seed).choice(ys.size, size=max_queries, replace=False))
        ys, xs = ys[pick], xs[pick]
    return ys, xs


def _gather(view: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    # "+ 0" turns -0.0 into +0.0 so that equal values have equal bytes for hashing.
    return view[ys, xs].reshape(len(ys), -1) + np.float32(0.0)


_HASH_MULT = None


def _row_hash(rows: np.ndarray) -> np.ndarray:
    """A 64-bit hash of each float32 row's bytes (collisions are verified)."""
    global _HASH_MULT
    d = rows.shape[1]
    if _HASH_MULT is None or _HASH_MULT.size < d:
        rng = np.random.default_rng(0x5EED)
        _HASH_MULT = rng.integers(1, 2**63, size=max(d, 1024), dtype=np.uint64) | np.uint64(1)
    bits = rows.view(np.uint32).astype(np.uint64)
    with np.errstate(over="ignore"):
        return (bits * _HASH_MULT[:d]).sum(axis=1, dtype=np.uint64)


def _nearest_ssd(query_view, qy, qx, db_view, dy, dx) -> np.ndarray:
    """Exact smallest sum of squared differences from each query patch to the database.

    Each (query block, database block) pair is ranked with one float32 GEMM
    (``-2 q.b + ||b||^2``; ``||q||^2`` is constant per query); the block's best
    candidate is re-measured directly in float64, so the result is a true
    distance of a real database patch and exceeds the exact minimum by at most
    the float32 ranking error (about 1e-5 on the sum of squares of centred
    patches, below the gap between distinct 8-bit patches). Exact duplicates are
    then found by hashing, so a verbatim copy gives exactly 0.
    """
    nq, nd = qy.size, dy.size
    best = np.full(nq, np.inf)
    if nq == 0 or nd == 0:
        return best
    # Centring on the database mean shrinks the norms and so the GEMM's rounding.
    step = max(1, nd // 4096)
    mu = _gather(db_view, dy[::step], dx[::step]).mean(axis=0, dtype=np.float64).astype(np.float32)

    max_bn = 0.0

    def db_block(j0):
        nonlocal max_bn
        b = _gather(db_view, dy[j0:j0 + _DBLOCK], dx[j0:j0 + _DBLOCK])
        bc = b - mu
        bn = np.einsum("ij,ij->i", bc, bc)
        max_bn = max(max_bn, float(bn.max()))
        return b, bc, bn

    dim = mu.size
    # Gather queries in super-blocks of at most ~64 MiB (many channels, big patches).
    qsuper = max(_QBLOCK, min(_QSUPER, (64 << 20) // (4 * dim)) // _QBLOCK * _QBLOCK)
    cache = nd * dim * 8 <= _DB_CACHE_BYTES and nq > qsuper
    cached = {}
    qn = np.empty(nq)
    for s0 in range(0, nq, qsuper):
        q = _gather(query_view, qy[s0:s0 + qsuper], qx[s0:s0 + qsuper])
        qc = q - mu
        qn[s0:s0 + len(q)] = np.einsum("ij,ij->i", qc, qc)
        qm2 = -2.0 * qc
        del qc
        sbest = best[s0:s0 + len(q)]
        for j0 in range(0, nd, _DBLOCK):
            if cache:
                if j0 not in cached:
                    cached[j0] = db_block(j0)
                b, bc, bn = cached[j0]
            else:
                b, bc, bn = db_block(j0)
            bct = bc.T  # BLAS reads the transpose in place
            for i0 in range(0, len(q), _QBLOCK):
                d = qm2[i0:i0 + _QBLOCK] @ bct
                d += bn
                arg = np.argmin(d, axis=1)
                diff = q[i0:i0 + _QBLOCK].astype(np.float64) - b[arg]
                exact = np.einsum("ij,ij->i", diff, diff)
                np.minimum(sbest[i0:i0 + _QBLOCK], exact, out=sbest[i0:i0 + _QBLOCK])

    # Exact duplicates the float32 ranking may have missed among near-ties. A
    # missed duplicate leaves ``best`` within twice the GEMM's rounding bound
    # (Higham: |error| <= D u (||q||^2 + ||b||^2) for centred patches), so only
    # queries below that bound need the hash lookup.
    tol = 4.0 * dim * 2.0**-24 * (qn + max_bn) + 1e-12
    todo = np.flatnonzero((best > 0) & (best <= tol))
    if todo.size:
        hashes = np.concatenate([
            _row_hash(_gather(db_view, dy[j0:j0 + _DBLOCK], dx[j0:j0 + _DBLOCK]))
            for j0 in range(0, nd, _DBLOCK)])
        order = np.argsort(hashes, kind="stable")
        hashes = hashes[order]
        for i0 in range(0, todo.size, qsuper):
            idx = todo[i0:i0 + qsuper]
            q = _gather(query_view, qy[idx], qx[idx])
            h = _row_hash(q)
            at = np.minimum(np.searchsorted(hashes, h), hashes.size - 1)
            hit = hashes[at] == h
            if hit.any():
                cand = order[at[hit]]
                b = _gather(db_view, dy[cand], dx[cand])
                same = (b == q[hit]).all(axis=1)
                best[idx[hit][same]] = 0.0
    return best


def _nearest_rms(query_img, db_img, p, *, q_wrap=False, db_wrap=False, q_pos=None,
                 db_pos=None) -> np.ndarray:
    """RMS patch distance (per pixel-channel) from query patches to their nearest database patch."""
    qv = _patch_view(query_img, p, q_wrap)
    dv = _patch_view(db_img, p, db_wrap)
    qy, qx = q_pos if q_pos is not None else _grid(*qv.shape[:2])
    dy, dx = db_pos if db_pos is not None else _grid(*dv.shape[:2])
    ssd = _nearest_ssd(qv, qy, qx, dv, dy, dx)
    dim = p * p * query_img.shape[2]
    return np.sqrt(np.maximum(ssd, 0.0) / dim)


def _summary(dist: np.ndarray) -> dict:
    if dist.size == 0:
        return {"mean": 0.0, "p95": 0.0}
    return {"mean": float(dist.mean()), "p95": float(np.percentile(dist, 95))}


def patch_coherence(
    output,
    exemplar,
    *,
    patch: int = 7,
    stride: int = 1,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    max_queries: int | None = COHERENCE_QUERIES,
    seed=0,
) -> dict:
    """Distance from each output patch to its nearest exemplar patch.

    The coherence term of Simakov et al.'s bidirectional similarity, and the
    texture energy Kwatra et al. minimise: low when every part of the output
    looks like some part of the exemplar. Garbage and visible seams raise it.
    A verbatim copy scores exactly 0, so read it together with
    :func:`patch_completeness`.

    Parameters
    ----------
    output, exemplar : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count.
    patch : int
        Patch side (default 7); clamped to the smallest image side.
    stride : int
        Step of the grid of output patches evaluated (1 = every patch).
    tileable : bool
        The output wraps around: its patches may cross the border.
    exemplar_tileable : bool
        The exemplar wraps around: one database patch per exemplar pixel.
    max_queries : int or None
        Evaluate a seeded random subset of this many output patches (of the
        strided grid); each is still compared with *every* exemplar patch. The
        default, 32768, estimates the mean to well under 1% of its spread and
        keeps a 1024x1024 output against a 128x128 exemplar RGB to about 3.5 s of
        CPU time (measured on this project's 2-core machine; 131072 queries took
        13 s, so every one of the million patches, None, would take about 100 s).
    seed : int or numpy.random.Generator
        Chooses the subset.

    Returns
    -------
    dict
        ``mean`` and ``p95`` (95th percentile) of the RMS distance per
        pixel-channel, in [0, 1].

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008.
    Kwatra, Essa, Bobick, Kwatra. Texture Optimization for Example-based
    Synthesis. SIGGRAPH 2005.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> patch_coherence(ex[4:20, 6:30], ex)["mean"]
    0.0
    """
    out, ex = _pair(output, exemplar)
    stride = _pos_int(stride, "stride")
    max_queries = _pos_int(max_queries, "max_queries", allow_none=True)
    p = _effective_patch(patch, (out, tileable), (ex, exemplar_tileable))
    qv_shape = _patch_view(out, p, tileable).shape
    q_pos = _sample_positions(qv_shape[0], qv_shape[1], stride, max_queries, seed)
    dist = _nearest_rms(out, ex, p, q_wrap=tileable, db_wrap=exemplar_tileable, q_pos=q_pos)
    return _summary(dist)


def patch_completeness(
    output,
    exemplar,
    *,
    patch: int = 7,
    stride: int = 1,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    max_queries: int | None = COMPLETENESS_QUERIES,
    seed=0,
) -> dict:
    """Distance from each exemplar patch to its nearest output patch.

    The completeness term of Simakov et al.'s bidirectional similarity: low
    when everything in the exemplar appears somewhere in the output. Verbatim
    crops of part of the exemplar and outputs with little variety score badly.

    Parameters
    ----------
    output, exemplar : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count.
    patch : int
        Patch side (default 7); clamped to the smallest image side.
    stride : int
        Step of the grid of exemplar patches evaluated.
    tileable, exemplar_tileable : bool
        Output / exemplar wrap around.
    max_queries : int or None
        Evaluate a seeded random subset of this many exemplar patches; each is
        compared with *every* output patch, which is where the work is (the
        output may have a million patches). The default, 512, estimates the
        mean to about 5% of its spread and takes about 6 s of CPU time for a
        1024x1024 RGB output (patch 7; 1024 queries took 8.6 s, the rest is
        gathering the million output patches); None evaluates every exemplar
        patch (about 15x the 1024-query time for a 128x128 exemplar).
    seed : int or numpy.random.Generator
        Chooses the subset.

    Returns
    -------
    dict
        ``mean`` and ``p95`` of the RMS distance per pixel-channel, in [0, 1].

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> patch_completeness(np.tile(ex, (2, 2, 1)), ex)["mean"]
    0.0
    """
    out, ex = _pair(output, exemplar)
    stride = _pos_int(stride, "stride")
    max_queries = _pos_int(max_queries, "max_queries", allow_none=True)
    p = _effective_patch(patch, (out, tileable), (ex, exemplar_tileable))
    qv_shape = _patch_view(ex, p, exemplar_tileable).shape
    q_pos = _sample_positions(qv_shape[0], qv_shape[1], stride, max_queries, seed)
    dist = _nearest_rms(ex, out, p, q_wrap=exemplar_tileable, db_wrap=tileable, q_pos=q_pos)
    return _summary(dist)


# --------------------------------------------------------------------------- #
# Provenance
# --------------------------------------------------------------------------- #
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


# --------------------------------------------------------------------------- #
# Seams
# --------------------------------------------------------------------------- #
#: Floor of the exemplar's neighbour difference: one 8-bit level.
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
) -> dict:
    """Seam cost per seam edge against the exemplar's own neighbour differences.

    Every edge between neighbouring output pixels s, t whose copies differ
    (different offsets) is a seam edge; its cost is Kwatra et al.'s

        M(s, t, A, B) = ||A(s) - B(s)|| + ||A(t) - B(t)||

    from :func:`synth.seams.seam_costs_from_source`. The baseline is the same M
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
    cost = seam_costs_from_source(safe, ex, tileable=tileable, exemplar_tileable=exemplar_tileable)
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


# --------------------------------------------------------------------------- #
# Tiling
# --------------------------------------------------------------------------- #
_WRAP_EPS = 1e-10


def wrap_seam_ratio(image) -> dict:
    """How much larger the wrap-around jump is than the image's own neighbour jumps.

    ``u`` = mean over rows of ``||I[y, 0] - I[y, W-1]||^2`` divided by the mean
    of ``||I[y, x+1] - I[y, x]||^2`` over the interior (columns); ``v`` likewise
    for rows. A periodic texture continues across its border, so the wrap jump
    is an ordinary neighbour jump and the ratio is about 1; a photo crop has an
    unrelated pixel on the other side, which for neighbour correlation rho gives
    about 1 / (1 - rho) (10 or more for natural images). A single number meant
    for tables: mapping.tiling has the richer checks. "About 1" is a statement
    about averages: the border samples each phase of the pattern once per row,
    so a pattern that is periodic but constant along the border (vertical
    stripes) has its wrap jump equal to one phase's jump rather than the mean.

    Parameters
    ----------
    image : ndarray, (H, W) or (H, W, C), float in [0, 1]

    Returns
    -------
    dict
        ``u``, ``v`` and ``ratio`` = max(u, v) (the worse border decides). A
        tiny epsilon in numerator and denominator makes a constant image 1 and
        a side of one pixel (which wraps onto itself) 1.

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003 (tileable output, section 4).

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:32, 0:64]
    >>> stripes = (0.5 + 0.4 * np.sin(2 * np.pi * (xx + yy) / 16)).astype(np.float32)
    >>> round(wrap_seam_ratio(stripes)["ratio"], 3)
    1.0
    """
    img, _ = as_image(image, name="image")
    img = img.astype(np.float64)

    def one(axis):
        n = img.shape[axis]
        if n < 2:
            return 1.0
        interior = (np.diff(img, axis=axis) ** 2).sum(axis=-1).mean()
        first = np.take(img, 0, axis=axis)
        last = np.take(img, n - 1, axis=axis)
        border = ((first - last) ** 2).sum(axis=-1).mean()
        return float((border + _WRAP_EPS) / (interior + _WRAP_EPS))

    u, v = one(1), one(0)
    return {"u": u, "v": v, "ratio": max(u, v)}


# --------------------------------------------------------------------------- #
# Statistics
# --------------------------------------------------------------------------- #
def luminance(image) -> np.ndarray:
    """Luminance in [0, 1], (H, W): Rec. 709 weights of the first three channels.

    One channel is returned as is; two channels are read as grey + alpha and
    four or more as RGB + extra channels, whose extras are ignored.
    """
    img, _ = as_image(image, name="image")
    return _luminance(img)


def _chi_square(p: np.ndarray, q: np.ndarray) -> float:
    """Chi-square distance 0.5 * sum (p - q)^2 / (p + q) of two distributions, in [0, 1]."""
    s = p + q
    nz = s > 0
    return float(0.5 * (((p - q) ** 2)[nz] / s[nz]).sum())


def histogram_distance(a, b, *, bins: int = 32) -> float:
    """Chi-square distance of the per-channel colour histograms, averaged over channels.

    Each channel's values are binned into ``bins`` equal bins over [0, 1] and
    normalised to a distribution; the distance is ``0.5 * sum (p - q)^2 / (p + q)``,
    0 for equal histograms and 1 for disjoint ones.

    Parameters
    ----------
    a, b : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count; sizes may differ.
    bins : int
        Bins per channel (default 32).

    Returns
    -------
    float in [0, 1]

    References
    ----------
    Swain, Ballard. Color Indexing. IJCV 1991 (histogram comparison).
    Heeger, Bergen. Pyramid-Based Texture Analysis/Synthesis. SIGGRAPH 1995.

    Examples
    --------
    >>> import numpy as np
    >>> histogram_distance(np.zeros((8, 8)), np.ones((8, 8)))
    1.0
    """
    x, y = _pair(a, b)
    bins = _pos_int(bins, "bins")
    dists = []
    for c in range(x.shape[2]):
        p = np.histogram(x[..., c], bins=bins, range=(0.0, 1.0))[0].astype(np.float64)
        q = np.histogram(y[..., c], bins=bins, range=(0.0, 1.0))[0].astype(np.float64)
        dists.append(_chi_square(p / p.sum(), q / q.sum()))
    return float(np.mean(dists))


def _lbp_hist(image, points: int, radius: float) -> np.ndarray:
    from skimage.feature import local_binary_pattern

    lum = np.round(luminance(image) * 255.0).astype(np.uint8)
    codes = local_binary_pattern(lum, points, radius, method="uniform")
    hist = np.bincount(codes.astype(np.int64).ravel(), minlength=points + 2).astype(np.float64)
    return hist / hist.sum()


def lbp_distance(a, b, *, points: int = 8, radius: float = 1.0) -> float:
    """Chi-square distance of uniform local-binary-pattern histograms of the luminance.

    Rotation-invariant uniform LBP codes (``points + 2`` of them) summarise the
    micro-structure (edges, corners, spots, flat areas) independently of
    contrast; the histograms are compared as in :func:`histogram_distance`.

    Parameters
    ----------
    a, b : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Converted with :func:`luminance` and quantised to 8 bits.
    points, radius :
        LBP neighbours and radius (default 8, 1).

    Returns
    -------
    float in [0, 1]

    References
    ----------
    Ojala, Pietikainen, Maenpaa. Multiresolution Gray-Scale and Rotation
    Invariant Texture Classification with Local Binary Patterns. IEEE TPAMI
    24(7), 2002.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> lbp_distance(img, img)
    0.0
    """
    points = _pos_int(points, "points")
    return _chi_square(_lbp_hist(a, points, radius), _lbp_hist(b, points, radius))


GLCM_PROPERTIES = ("contrast", "homogeneity", "energy", "correlation")


def glcm_properties(image, *, levels: int = 32, distance: int = 1) -> dict:
    """Grey-level co-occurrence properties of the luminance, averaged over 4 directions.

    Parameters
    ----------
    image : ndarray, (H, W) or (H, W, C), float in [0, 1]
    levels : int
        Grey levels the luminance is quantised to (default 32).
    distance : int
        Pixel distance of the co-occurring pairs (default 1), at angles 0, 45,
        90 and 135 degrees, symmetric and normalised.

    Returns
    -------
    dict
        ``contrast`` (>= 0, in squared grey levels), ``homogeneity``, ``energy``
        (in [0, 1]) and ``correlation`` (in [-1, 1]; 1 for a constant image).

    References
    ----------
    Haralick, Shanmugam, Dinstein. Textural Features for Image Classification.
    IEEE Trans. SMC 3(6), 1973.

    Examples
    --------
    >>> import numpy as np
    >>> glcm_properties(np.full((8, 8), 0.5))["energy"]
    1.0
    """
    from skimage.feature import graycomatrix, graycoprops

    levels = _pos_int(levels, "levels")
    distance = _pos_int(distance, "distance")
    q = np.minimum((luminance(image) * levels).astype(np.int64), levels - 1).astype(np.uint8)
    glcm = graycomatrix(q, distances=[distance], angles=[0, np.pi / 4, np.pi / 2, 3 * np.pi / 4],
                        levels=levels, symmetric=True, normed=True)
    out = {}
    for name in GLCM_PROPERTIES:
        with np.errstate(invalid="ignore", divide="ignore"):
            vals = graycoprops(glcm, name)[0]
        # Directions with no pairs (an image thinner than the distance) give 0/0.
        if name == "correlation":
            vals = np.nan_to_num(vals, nan=1.0)
        vals = vals[np.isfinite(vals)]
        out[name] = float(vals.mean()) if vals.size else (1.0 if name == "correlation" else 0.0)
    return out


def glcm_distance(a, b, *, levels: int = 32) -> float:
    """Mean normalised difference of the four GLCM properties, in [0, 1].

    Contrast (unbounded) is compared relatively, ``|ca - cb| / (ca + cb)``;
    homogeneity and energy (in [0, 1]) by their absolute difference;
    correlation (in [-1, 1]) by half its absolute difference.

    Parameters
    ----------
    a, b : ndarray, (H, W) or (H, W, C), float in [0, 1]
    levels : int
        Grey levels (default 32).

    Returns
    -------
    float in [0, 1]

    References
    ----------
    Haralick, Shanmugam, Dinstein. Textural Features for Image Classification.
    IEEE Trans. SMC 3(6), 1973.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> glcm_distance(img, img)
    0.0
    """
    pa, pb = glcm_properties(a, levels=levels), glcm_properties(b, levels=levels)
    c = pa["contrast"] + pb["contrast"]
    terms = [
        abs(pa["contrast"] - pb["contrast"]) / c if c > 0 else 0.0,
        abs(pa["homogeneity"] - pb["homogeneity"]),
        abs(pa["energy"] - pb["energy"]),
        abs(pa["correlation"] - pb["correlation"]) / 2.0,
    ]
    return float(np.mean(terms))


# --------------------------------------------------------------------------- #
# Everything at once
# --------------------------------------------------------------------------- #
def evaluate(
    result_or_image,
    exemplar,
    *,
    full: bool = True,
    source=None,
    tileable: bool | None = None,
    exemplar_tileable: bool | None = None,
    patch: int = 7,
    seed=0,
) -> dict:
    """All metrics as one flat dict of plain floats and ints (JSON-friendly).

    Parameters
    ----------
    result_or_image : SynthesisResult or ndarray
        A result (its image, source and ``params["tileable"]`` /
        ``params["exemplar_tileable"]`` are used) or an image.
    exemplar : ndarray
    full : bool
        True: everything. False: only the cheap metrics (copy statistics,
        seams, wrap ratio, colour histogram), skipping the patch searches, LBP
        and GLCM.
    source : ndarray of int, (H, W, 2), optional
        Provenance for an image (a result brings its own). Without it the copy
        and seam metrics are left out.
    tileable, exemplar_tileable : bool, optional
        Override what the result's params say (default False for images).
    patch : int
        Patch side of coherence and completeness.
    seed : int
        Seed of the query subsets.

    Returns
    -------
    dict
        Keys (when computed): ``coherence_mean``, ``coherence_p95``,
        ``completeness_mean``, ``completeness_p95``, ``coverage``,
        ``largest_copy_share``, ``continuation``, ``seam_mean_cost``,
        ``seam_exemplar_neighbour_diff``, ``seam_ratio``, ``seam_edges``,
        ``wrap_u``, ``wrap_v``, ``wrap_ratio``, ``histogram_distance``,
        ``lbp_distance``, ``glcm_distance``, ``glcm_contrast``,
        ``glcm_homogeneity``, ``glcm_energy``, ``glcm_correlation``.

    References
    ----------
    Simakov et al. 2008; Kwatra et al. 2003, 2005; Ojala et al. 2002;
    Haralick et al. 1973 (see the individual metrics).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> m = evaluate(ex[:16, :16], ex)        # a verbatim crop
    >>> m["coherence_mean"], m["completeness_mean"] > 0.1
    (0.0, True)
    """
    image = getattr(result_or_image, "image", result_or_image)
    params = getattr(result_or_image, "params", None) or {}
    if source is None:
        source = getattr(result_or_image, "source", None)
    if tileable is None:
        tileable = bool(params.get("tileable", False))
    if exemplar_tileable is None:
        exemplar_tileable = bool(params.get("exemplar_tileable", False))
    out, ex = _pair(image, exemplar)
    m: dict = {}
    if full:
        coh = patch_coherence(out, ex, patch=patch, tileable=tileable,
                              exemplar_tileable=exemplar_tileable, seed=seed)
        com = patch_completeness(out, ex, patch=patch, tileable=tileable,
                                 exemplar_tileable=exemplar_tileable, seed=seed)
        m.update(coherence_mean=coh["mean"], coherence_p95=coh["p95"],
                 completeness_mean=com["mean"], completeness_p95=com["p95"])
    if source is not None:
        cs = copy_statistics(source, ex.shape, exemplar_tileable=exemplar_tileable)
        sv = seam_visibility(source, ex, tileable=tileable, exemplar_tileable=exemplar_tileable)
        m.update(cs)
        m.update(seam_mean_cost=sv["mean_seam_cost"],
                 seam_exemplar_neighbour_diff=sv["exemplar_neighbour_diff"],
                 seam_ratio=sv["ratio"], seam_edges=sv["seam_edges"])
    wr = wrap_seam_ratio(out)
    m.update(wrap_u=wr["u"], wrap_v=wr["v"], wrap_ratio=wr["ratio"])
    m["histogram_distance"] = histogram_distance(out, ex)
    if full:
        m["lbp_distance"] = lbp_distance(out, ex)
        m["glcm_distance"] = glcm_distance(out, ex)
        for k, v in glcm_properties(out).items():
            m[f"glcm_{k}"] = v
    return {k: (int(v) if isinstance(v, (int, np.integer)) and not isinstance(v, bool) else float(v))
            for k, v in m.items()}
