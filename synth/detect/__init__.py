"""Failure detectors: garbage, visible seams, broken structure, verbatim copying and repetition.

Every synthesis method ends with ``result.flags = detect_failures(result, exemplar)``.
The detectors read the result's provenance map and bounded samples of its
patches; above about 0.6 Mpx the seam and structure scores read a few sample
windows instead of the whole output, so what grows with the output is the
copy labelling only (about 6 s for 2048x2048 in all, on the project's shared
2-core machine; see benchmarks/bench_detect.py).

Each score, its threshold and how the thresholds were set: ``docs/failures.md`` (Scores and
thresholds) and ``docs/verdicts.md`` (the labelled set they were calibrated on).
"""
from __future__ import annotations

import math

import numpy as np
from texcore import as_image, make_rng
from texcore.background import beside
from texcore.blas import single_thread_blas
from texcore.cache import BoundedCache, content_key, unchanged
from texcore.memory import release_freed

from .. import metrics as _m
from .._nearest import gather, grid, nearest_ssd, patch_view
from ..metrics.provenance import neighbour_baselines
from ..steps.bands import row_bands
from .appearance import SCALES as APPEARANCE_SCALES
from .appearance import appearance_scores, exemplar_appearance
from .detail import fine_contrast, has_stripes, phase_scores
from .pieces import correlation_width, piece_distance
from .staircases import exemplar_edges, staircase_scores
from .switch import detectors, detectors_on  # noqa: F401 (public: synth.detect.detectors)
from .structure import (WINDOW, WINDOWS, downscale, exemplar_structure, fill_reference, holds_a_half,
                        matched_factor, sample_windows, structure_scores)
from .visibility import LATTICE_SEEN, large_copy_share, recognisability, visibility_factor

__all__ = ["FLAGS", "THRESHOLDS", "describe_flags", "detect_failures", "explain_flags", "failure_scores",
           "flags_from_scores", "prepare_references", "result_warnings", "warning_context", "warning_lines"]

#: Every flag the detectors raise, in the order of the warning line.
FLAGS = ("garbage", "seams", "structure", "verbatim", "repetition")

#: Score above which each flag is raised (see the module docstring for why).
THRESHOLDS = {
    "garbage": 2.0,       # garbage_ratio
    "seams": 1.5,         # seam_ratio
    "verbatim": 0.8,      # verbatim_visible (0.5 before it)
    "repetition": 0.5,    # repeated_share (large = recognisable copies only)
    "structure": 1.0,     # structure_ratio (coarse coherence / completeness)
}
#: Tail (97th percentile, synth.detect.structure.TAIL_PERCENTILE) of the coarse coherence, over
#: the held-out mean, above which structure is broken.
#: Set on the calibration half of benchmarks/bench_verdicts.py (1024 px outputs of 256-512 px
#: exemplars): clean outputs reach 1.30 (graph cut on a brick-wall material), broken ones start at
#: 1.41 (blocks of that wall, stone blocks cut into slivers); 1.25 before, from 128 px cases.
STRUCTURE_TAIL = 1.35
#: The tail counts only where the tail at the coarsest scale (whole elements) is above this too
#: (1: the worst output patches fit worse than the exemplar's own halves typically do). Clean
#: outputs of a regular wall with its period kept (stone_blocks 1024t, calibration half) reach the
#: tail at 2 px only (1.39-1.43; 4 px 0.98-0.99); the calibration failures the tail catches have 1.02
#: or more at the coarsest scale, and a diamond lattice broken along a few seams (failure suite)
#: shows at 4 px only (2.2; 2 px 0.2-0.3).
STRUCTURE_TAIL_COARSEST = 1.0
#: The tail is judged only for an exemplar whose elements are at least this wide (its correlation width
#: at the matched size, synth.detect.pieces.correlation_width, px). Narrower ones (a fine crack network,
#: grass blades, gravel grain) put several elements in each coarse patch (10 px at the 2 px scale), so any
#: new arrangement of them, which every synthesis makes, leaves coarse patches the exemplar lacks: their
#: tail measures a new arrangement, not broken elements. Set on the calibration half of
#: benchmarks/bench_verdicts.py, in the middle of its gap: the clean pixel-fast ground1 1024t (4.36) raised
#: the tail, the failures it catches start at 5.57 (brick_red). Not for a periodic exemplar (self_similarity
#: under PERIODIC): a small lattice broken along a few seams (the failure suite's 8 px metal grid and
#: diamond plate, 3.0-3.6 px) shows in the tail only.
STRUCTURE_TAIL_MIN_WIDTH = 4.95
#: Hole filling: mean coarse coherence ratio above which the fill's structure is
#: broken. A fill is judged against unseen known content (the true hidden pixels
#: score 0.5-1.05 on brick, grass and gravel), not against the copies a synthesis
#: is made of, so its mean sits higher than a synthesis's; see fill_structure_scores.
FILL_STRUCTURE = 1.25
#: Exemplar nonstationarity (held-out over random-pair coarse distance, synth.detect.structure.nonstationarity)
#: above which its halves differ more than random patches of it: a layout (a ramp), not a texture.
#: 1 from the definition (a nearest distance below an average one for any stationary texture).
NONSTATIONARY = 1.0
#: piece_ratio (side of the output's copy pieces over the exemplar's correlation width,
#: synth.detect.pieces) below which its elements are assembled from pieces of different elements.
#: 1 from the definition (pieces smaller than an element); judged for recognisable
#: exemplars only (recognisability >= PIECES_SEEN): small copies of grain look like grain.
PIECES = 1.0
#: staircase_ratio (the output's edge length in staircases over the exemplar's in short steps of
#: any kind, synth.detect.staircases) above which straight edges turned wavy; judged only for an exemplar
#: whose edges are straight. 1 from the definition (staircases are made of short steps).
STAIRCASES = 1.0
#: Recognisability from which pieces smaller than an element are seen as broken elements
#: (the piece rule of ``structure``): above soft content such as smoke (0.20, whose blobs cut
#: along good seams still read as smoke at 1024) and grain, below the parquet slats (0.38), a brick
#: corner (0.43) and a photo crop (0.53). Set on the calibration half of benchmarks/bench_verdicts.py.
PIECES_SEEN = 0.3
#: Coarse contrast of the output below this share of the exemplar's: structure dissolved.
#: Set on the calibration half of benchmarks/bench_verdicts.py: blurred (washed-out) 1024 px outputs
#: of gravel and bark keep 0.52-0.53, clean outputs of a material whose one rare bright plank they
#: leave out (flesh) 0.68-0.72; 0.75 before, from 128 px cases.
COARSE_CONTRAST = 0.6
#: Exemplars whose coarse contrast is under this share of their contrast have no
#: structure to break (white noise: 1/4 at the 4 px scale).
STRUCTURE_CONTENT = 0.4
#: Output patches sampled for the garbage score.
DETECT_QUERIES = 512
#: Exemplar patches sampled from each half for the garbage reference.
REFERENCE_QUERIES = 256
#: Most exemplar patch positions searched (a regular stride beyond that).
MAX_DATABASE = 16384
#: Patch side of the garbage score (clamped to small images).
DETECT_PATCH = 7
#: A copy smaller than this (a 4x4 region) is not a recognisable copy.
MIN_COPY_PIXELS = 16
#: Large copies, for repetition: at least this share of the exemplar area.
LARGE_COPY = 0.25
#: Fewer seam edges than this do not make a visible seam.
MIN_SEAM_EDGES = 8
#: Held-out / random-pair patch distance below which the exemplar is periodic.
PERIODIC = 0.1
#: verbatim_share from which one copy is the whole exemplar (the region used) unchanged: a verbatim copy
#: for any content recognisable at synth.detect.visibility.LATTICE_SEEN or more, however far under SEEN.
#: Set on the calibration half of benchmarks/bench_verdicts.py: clean outputs keep copies of up to
#: 0.76 of it, n x n repeats of a 256 px soft concrete crop and stone-block material (0.15-0.17) 1.0.
WHOLE_COPY = 0.95
#: appearance_ratio (synth.detect.appearance: local orientation and anisotropy histograms against the
#: exemplar's, in units of its halves' difference) above which the content is of another kind: garbage.
#: Judged when the output's large shapes survive (coarse_contrast >= COARSE_CONTRAST: a washed-out
#: output is a loss, not foreign content).
#: Set on the calibration half of benchmarks/bench_verdicts.py, in the middle of its gap: clean outputs
#: reach 1.50 (quilting on a brick wall), gravel histogram-matched to the colours of four other
#: exemplars (content of another kind in the right colours) starts at 2.03.
APPEARANCE = 1.75
#: Smallest exemplar side the appearance rule judges: the halves of a smaller one are too few
#: pixels for their difference to be the yardstick (a 48 px checkerboard tiled at another phase
#: of the half-resolution grid scores 4-5). Of the verdict set's exemplars, parque1 (64 px), ground1 and rock
#: (100 and 80 px) are under it; none of their flags depends on it (docs/verdicts.md).
APPEARANCE_MIN_SIDE = 128
#: fine_contrast (synth.detect.detail: the output's fine detail, what a 1 px blur removes, over the
#: exemplar's) below which the output is washed out: structure. Half the grain gone, in a person's words.
#: Set on the calibration half of benchmarks/bench_verdicts.py, in its gap: blurred outputs (sigma 6 px) keep
#: 0.01-0.19 (smoke 0.19, whose large shapes survive, so the coarse contrast misses it at 0.81); every
#: other calibration output 0.53 or more (quilting's broken cracks; its clean outputs 0.91 or more), and
#: the new user's trial's clean outputs 0.92-1.32.
FINE_CONTRAST = 0.5
#: phase_jog_share (synth.detect.detail: cut edges whose copies are out of the exemplar's period) above
#: which the pattern of a periodic exemplar (self_similarity under PERIODIC, with a lattice) jogs at its
#: cuts: structure. Judged whatever the coarse content (STRUCTURE_CONTENT): the provenance says it directly.
#: Clean outputs of periodic exemplars keep the period at every cut (0-0.002: floor_holes and stone_blocks
#: with the period kept, the trial's 32 px plate), quilting's block 32 on that plate cuts out of phase at
#: every cut (1.0); a quarter of the cuts is plain at 1:1. Stripes straight across are judged too
#: (concrete_stained's formwork joints at 1024: 0 with the period kept, 0.81 for quilting without it).
PHASE_JOGS = 0.25

_LEVEL = 1.0 / 255.0

#: Fills and outputs of at least this many times the exemplar's pixels split the detectors' work
#: over two threads (:func:`split_work`).
SPLIT_MIN_RATIO = 4


def split_work(out_shape, ex_shape, fill: bool) -> bool:
    """Whether the detectors work on a second thread: their part on the exemplar alone beside
    the synthesis (:func:`prepare_references`, started by ``synth._method``), and the structure
    scores beside the others in the judgement.

    For fills, and outputs of ``SPLIT_MIN_RATIO`` times the exemplar's pixels or more (a 512 px
    photo to 1024, 1024 px to 2048). From an exemplar about as large as the output, whose
    tables set the run's peak memory, the two threads' temporaries at once raise it (the
    references' about 25 B per exemplar pixel; the structure scores beside the others:
    quilting from a 1024 px exemplar to 1024, 147-151 MiB in line against 158-162 MiB, 3 %
    more wall time), so the work stays on the calling thread there.
    """
    return bool(fill) or out_shape[0] * out_shape[1] >= SPLIT_MIN_RATIO * ex_shape[0] * ex_shape[1]


# Exemplar references by content: sweeps call the detector on one exemplar many times.
_REFERENCE_CACHE = BoundedCache()


def _images(result, exemplar):
    out, _ = as_image(result.image, name="result.image")
    ex = np.asarray(exemplar)
    if ex.ndim == 3 and ex.shape[2] != out.shape[2] and ex.shape[0] == out.shape[2]:
        ex = np.moveaxis(ex, 0, -1)  # a channels-first exemplar from channel_axis=0
    ex, _ = as_image(ex, name="exemplar")
    if ex.shape[2] != out.shape[2]:
        raise ValueError(
            f"result has {out.shape[2]} channels but the exemplar has {ex.shape[2]}"
        )
    return out, ex


def _is_hole_filling(result) -> bool:
    params = getattr(result, "params", None) or {}
    diag = getattr(result, "diagnostics", None) or {}
    mask = params.get("mask", None)
    return bool(params.get("hole_filling") or diag.get("hole_filling")
                or (mask is not None and mask is not False))


def _halves(ex):
    """The exemplar's split along its longer side: ``(axis, first half, second half)``."""
    axis = 0 if ex.shape[0] >= ex.shape[1] else 1
    half = ex.shape[axis] // 2
    sl_a, sl_b = [slice(None)] * 2, [slice(None)] * 2
    sl_a[axis], sl_b[axis] = slice(0, half), slice(half, ex.shape[axis])
    return axis, ex[tuple(sl_a)], ex[tuple(sl_b)]


def _garbage_patch(out_shape, tileable, ex, ex_tileable) -> int:
    """The garbage score's patch side: DETECT_PATCH, clamped to the images that do not wrap."""
    _, ex_a, ex_b = _halves(ex)
    p = DETECT_PATCH
    for shape, wrap in ((out_shape, tileable), (ex.shape, ex_tileable), (ex_a.shape, False),
                        (ex_b.shape, False)):
        if not wrap:
            p = min(p, shape[0], shape[1])
    return p


def _database_step(ex_shape, p, wrap) -> int:
    """The stride of the searched exemplar patch positions (at most about MAX_DATABASE of them)."""
    ny, nx = (ex_shape[0], ex_shape[1]) if wrap else (ex_shape[0] - p + 1, ex_shape[1] - p + 1)
    return max(1, math.ceil(math.sqrt(ny * nx / MAX_DATABASE)))


def _garbage_reference(ex, p, ex_tileable) -> tuple[float, float, float | None]:
    """The exemplar's held-out patch distance (its halves against each other), random-pair
    distance and the other split's held-out distance (cached by content)."""
    axis, ex_a, ex_b = _halves(ex)
    step = _database_step(ex.shape, p, ex_tileable)
    ref_key = content_key(ex, p, step)
    if ref_key in _REFERENCE_CACHE:
        reference, random_pairs = _REFERENCE_CACHE[ref_key]
    else:
        # Its own generator: the reference depends on the exemplar alone.
        reference, random_pairs = _REFERENCE_CACHE.put(
            ref_key, _reference(ex_a, ex_b, p, step, p * p * ex.shape[2], make_rng(1)))
    return reference, random_pairs, _cross_reference(ex, 1 - axis, ref_key)


def _garbage_scores(out, ex, *, tileable, ex_tileable, query_mask=None, source=None) -> dict:
    if max(ex.shape[:2]) < 2:
        return {"coherence_sample": 0.0, "coherence_reference": 0.0,
                "random_patch_distance": 0.0, "garbage_ratio": 0.0, "self_similarity": 1.0}
    p = _garbage_patch(out.shape, tileable, ex, ex_tileable)
    rng = make_rng(0)
    # Output patches against the whole exemplar.
    if query_mask is not None:
        qv = patch_view(out, p, tileable)
        qy, qx = grid(*qv.shape[:2])
        keep = query_mask[qy + p // 2, qx + p // 2] if not tileable else query_mask[
            (qy + p // 2) % out.shape[0], (qx + p // 2) % out.shape[1]]
        if keep.any():
            qy, qx = qy[keep], qx[keep]
        if qy.size > DETECT_QUERIES:
            pick = np.sort(rng.choice(qy.size, DETECT_QUERIES, replace=False))
            qy, qx = qy[pick], qx[pick]
    else:
        qv, qy, qx, at = _query_patches(out, p, tileable, rng)
    dv = patch_view(ex, p, ex_tileable)
    step = _database_step(ex.shape, p, ex_tileable)
    dy, dx = grid(*dv.shape[:2], step)
    dim = p * p * out.shape[2]
    ssd = np.zeros(qy.size)
    todo = np.arange(qy.size)
    if source is not None and query_mask is None:
        todo = np.flatnonzero(~_copied_patches(source, at, qv, qy, qx, dv, step))
    ssd[todo] = nearest_ssd(qv, qy[todo], qx[todo], dv, dy, dx)
    coh = np.sqrt(ssd / dim)

    reference, random_pairs, cross = _garbage_reference(ex, p, ex_tileable)
    scale = max(reference, 0.1 * random_pairs, 2 * _LEVEL)
    c = float(coh.mean()) if coh.size else 0.0
    held_out = max(reference, cross) if cross is not None else reference
    return {
        "coherence_sample": c,
        "coherence_reference": reference,
        "random_patch_distance": random_pairs,
        "garbage_ratio": c / scale,
        # Held-out error of the worse of the two splits (rows, columns) over the
        # random-pair distance: near 0 only if the exemplar repeats itself both ways.
        "self_similarity": held_out / random_pairs if random_pairs > 0 else 0.0,
    }


def _copied_patches(source, at, qv, qy, qx, dv, step):
    """Which query patches equal, value for value, the database patch at their top-left pixel's source.

    Their nearest distance is exactly 0 (what the search gives a verbatim copy), found from the
    provenance without searching: most of a patch method's output is copies. Any other patch, and
    any whose source is off the database grid, is left to the search. The provenance only
    proposes the candidate and the comparison decides, so a blended or wrong map costs nothing.
    ``at``: the queries' top-left pixels in the output (``qy, qx`` index ``qv``).
    """
    ny, nx = dv.shape[:2]
    src = np.asarray(source)[at[0], at[1]].astype(np.int64)
    a, b = src[:, 0], src[:, 1]
    ok = (a >= 0) & (a < ny) & (b >= 0) & (b < nx) & (a % step == 0) & (b % step == 0)
    hit = np.zeros(qy.size, bool)
    if ok.any():
        k = np.flatnonzero(ok)
        hit[k] = (gather(qv, qy[k], qx[k]) == gather(dv, a[k], b[k])).all(axis=1)
    return hit


def _query_patches(out, p, tileable, rng):
    """The garbage score's sampled output patches as ``(view, qy, qx, (y, x))`` for ``_nearest_ssd``
    (``y, x``: their top-left pixels in the output).

    The same draw as sampling the full grid of patch positions, without the
    grid (16 bytes per output pixel) or, when the output wraps, its padded
    copy: the drawn flat indices are turned into positions, and wrapped
    patches are gathered with modular indices into a (1, n, C, p, p) view.
    """
    H, W = out.shape[:2]
    ny, nx = (H, W) if tileable else (H - p + 1, W - p + 1)
    n = ny * nx
    pick = np.sort(rng.choice(n, DETECT_QUERIES, replace=False)) if n > DETECT_QUERIES else np.arange(n)
    qy, qx = pick // nx, pick % nx
    if not tileable:
        return patch_view(out, p, False), qy, qx, (qy, qx)
    rows = (qy[:, None] + np.arange(p)) % H
    cols = (qx[:, None] + np.arange(p)) % W
    patches = out[rows[:, :, None], cols[:, None, :]].transpose(0, 3, 1, 2)  # (n, C, p, p)
    return patches[None], np.zeros_like(qy), np.arange(qy.size), (qy, qx)


def _cross_reference(ex, axis, key):
    """Held-out error for the split along the other axis (None if it is too thin)."""
    n = ex.shape[axis]
    if n < 4:
        return None
    ck = ("cross",) + key
    if ck in _REFERENCE_CACHE:
        return _REFERENCE_CACHE[ck]
    half = n // 2
    a = ex[:half] if axis == 0 else ex[:, :half]
    b = ex[half:] if axis == 0 else ex[:, half:]
    p = min(DETECT_PATCH, *a.shape[:2], *b.shape[:2])
    step = _database_step(b.shape, p, False)
    return _REFERENCE_CACHE.put(ck, _reference(a, b, p, step, p * p * ex.shape[2], make_rng(2))[0])


def _reference(ex_a, ex_b, p, step, dim, rng):
    """Held-out reference: each half of the exemplar against the other."""
    ref, spread = [], []
    for qa, db in ((ex_a, ex_b), (ex_b, ex_a)):
        av, bv = patch_view(qa, p, False), patch_view(db, p, False)
        ay, ax = grid(*av.shape[:2])
        if ay.size > REFERENCE_QUERIES:
            pick = np.sort(rng.choice(ay.size, REFERENCE_QUERIES, replace=False))
            ay, ax = ay[pick], ax[pick]
        by, bx = grid(bv.shape[0], bv.shape[1], step)
        ref.append(np.sqrt(nearest_ssd(av, ay, ax, bv, by, bx) / dim))
        # Unrelated pairs: each sampled patch against a random other-half patch.
        j = rng.integers(0, by.size, size=ay.size)
        a = gather(av, ay, ax).astype(np.float64)
        b = gather(bv, by[j], bx[j]).astype(np.float64)
        spread.append(np.sqrt(((a - b) ** 2).sum(axis=1) / dim))
    return float(np.concatenate(ref).mean()), float(np.concatenate(spread).mean())


#: Output pixels per band of the copy scores' exemplar indices (at least the exemplar's: each
#: band's counts are exemplar-sized).
COPY_BAND_PIXELS = 1 << 20


def _copy_scores(src, ex_shape, *, ex_tileable, hole, large_share=LARGE_COPY) -> dict:
    h, w = ex_shape[:2]
    H, W = src.shape[:2]
    valid = None
    if hole:
        # Known pixels of a hole-filling result point at themselves by design.
        yy, xx = np.ogrid[0:H, 0:W]
        valid = ~((src[..., 0] == yy) & (src[..., 1] == xx))
    labels, sizes, _ = _m.copy_components(src, (h, w), exemplar_tileable=ex_tileable, valid=valid,
                                          offsets=False)
    n_valid = int(labels.size - sizes[0]) if sizes.size else 0
    if n_valid == 0:
        return {"largest_copy": 0, "verbatim_share": 0.0, "repeated_share": 0.0,
                "large_copies": 0, "coverage": 0.0, "output_fits": 0}
    # A fill's known pixels are no copies: its pieces are not judged (None).
    pieces = None if hole else piece_distance(labels)
    comp = sizes.copy()
    comp[0] = 0
    largest = int(comp.max())
    # What could be copied at most: the exemplar region the sources were drawn
    # from (its bounding box), not the whole exemplar. Efros-Leung with a
    # window k only has the (h - k + 1) x (w - k + 1) centres away from the
    # border to copy from, so complete lock-in covers just that region.
    copied = None if sizes[0] == 0 else labels > 0  # None: every pixel is copied
    if ex_tileable:
        region = (h, w)
    else:
        ys, xs = (src[..., 0], src[..., 1]) if copied is None else (src[..., 0][copied], src[..., 1][copied])
        region = (int(ys.max()) - int(ys.min()) + 1, int(xs.max()) - int(xs.min()) + 1)
    reachable = region[0] * region[1]
    verbatim = largest / float(max(1, min(n_valid, reachable)))
    # A copy counts as large (recognisable) from a size that depends on its
    # content (synth.detect.visibility.large_copy_share): a quarter of the exemplar
    # for a brick wall, a sixteenth for a photo, never for noise.
    large_min = max(MIN_COPY_PIXELS, large_share * h * w)
    is_large = comp >= large_min
    # Exemplar pixel index of each source (int32 where it fits: half the memory traffic), made a
    # band of rows at a time (synth.steps.bands) rather than kept: the map-sized index and its
    # gathers were most of a 2048 px output's copy scores.
    dt = (np.int32 if h * w < 2**31 and np.issubdtype(src.dtype, np.signedinteger) and src.dtype.itemsize <= 4
          else np.int64)

    def exemplar_index(y0, y1):
        band = src[y0:y1]
        return (band[..., 0].astype(dt, copy=False) % h) * w + (band[..., 1].astype(dt, copy=False) % w)

    # Bands of at least the exemplar's pixels: each band's counts are exemplar-sized.
    bands = list(row_bands(H, W, max(COPY_BAND_PIXELS, h * w)))
    used = np.zeros(h * w, bool)
    # How often each exemplar pixel is a large copy's source (None: no pixel lies in a large copy).
    uses = None
    any_large = bool(is_large.any())
    for y0, y1 in bands:
        idx = exemplar_index(y0, y1)
        used[idx if copied is None else idx[copied[y0:y1]]] = True
        if any_large:
            counts = np.bincount(idx[is_large[labels[y0:y1]]], minlength=h * w)
            uses = counts if uses is None else np.add(uses, counts, out=uses)
    # The large copies' pixels whose exemplar pixel they use twice or more: those uses, summed.
    repeated = 0 if uses is None else int(uses[uses >= 2].sum())
    return {
        "largest_copy": largest,
        "verbatim_share": min(1.0, float(verbatim)) if largest >= MIN_COPY_PIXELS else 0.0,
        "repeated_share": float(repeated) / n_valid,
        "large_copies": int(is_large.sum()),
        "large_copy_share": float(large_share),
        "coverage": float(used.mean()),
        "reachable_share": float(reachable) / (h * w),
        # A crop of the region is then a right answer, so a large copy is no failure.
        "output_fits": int(not hole and H <= region[0] and W <= region[1]),
        "piece_distance": -1.0 if pieces is None else min(float(pieces), 1e6),
    }


def _seam_scores(src, ex, *, tileable, ex_tileable, image=None) -> dict:
    """seam_visibility of the whole provenance map, or of sample windows of a large one.

    The seam cost is a mean over seam edges, so windows estimate it without
    bias; above the windows' area the full pass (about 8 s at 2048 x
    2048) is replaced by ``WINDOWS`` windows of ``WINDOW`` px, and the seam
    count is scaled to the whole output. ``image``: the blended output, judged
    along the cut ``src`` records (``M_vis``, :mod:`synth.steps.seams`).
    """
    H, W = src.shape[:2]
    if H * W <= WINDOWS * WINDOW * WINDOW:
        sv = _m.seam_visibility(src, ex, tileable=tileable, exemplar_tileable=ex_tileable, image=image)
        return {"seam_ratio": sv["ratio"], "seam_mean_cost": sv["mean_seam_cost"],
                "seam_edges": sv["seam_edges"], "exemplar_neighbour_diff": sv["exemplar_neighbour_diff"]}
    n = cost = base = 0.0
    area = 0
    for y, x, h, w in sample_windows((H, W), WINDOW, WINDOWS, make_rng(3)):
        sv = _m.seam_visibility(src[y:y + h, x:x + w], ex, exemplar_tileable=ex_tileable,
                                image=None if image is None else image[y:y + h, x:x + w])
        n += sv["seam_edges"]
        cost += sv["mean_seam_cost"] * sv["seam_edges"]
        base += sv["exemplar_neighbour_diff"] * sv["seam_edges"]
        area += h * w
    if n == 0:
        return {"seam_ratio": 0.0, "seam_mean_cost": 0.0, "seam_edges": 0,
                "exemplar_neighbour_diff": float(sv["exemplar_neighbour_diff"])}
    mean, base = cost / n, base / n
    return {"seam_ratio": mean / max(base, _LEVEL), "seam_mean_cost": mean,
            "seam_edges": int(round(n * H * W / area)), "exemplar_neighbour_diff": base}


def _piece_scores(distance: float, ex: np.ndarray) -> dict:
    """Copy pieces against the exemplar's correlation width, both at the structure scores' matched size.

    ``piece_ratio`` is ``6 * piece_distance / correlation_width`` (:mod:`synth.detect.pieces`), -1 when the
    pieces were not measured (no provenance, a fill, a blended output).
    """
    f = matched_factor(ex.shape)
    width = correlation_width(downscale(ex, f))
    if distance < 0:
        return {"correlation_width": width, "piece_ratio": -1.0}
    side = 6.0 * distance / f
    return {"correlation_width": width, "piece_ratio": min(1e6, side / width) if width > 0 else 1e6}


#: Steps :func:`failure_scores` reports to a progress bar: garbage, structure, seams, copies.
SCORE_STEPS = 4


def failure_scores(result, exemplar, *, blended: bool = False, progress=None) -> dict:
    """The numbers behind :func:`detect_failures` (JSON-friendly floats and ints).

    Parameters
    ----------
    result : SynthesisResult
        Its ``image``, ``source``, ``params["tileable"]``,
        ``params["exemplar_tileable"]`` and (for hole filling)
        ``params["mask"]`` / ``params["hole_filling"]`` are read.
    exemplar : ndarray, (h, w) or (h, w, C)
        The exemplar the result was made from (for hole filling, the input image).
    blended : bool
        ``result.image`` was blended along the cut ``result.source`` records
        (its pixels are no longer the copies): seams are scored on the image
        along the cut (``M_vis`` of :mod:`synth.steps.seams`), not on the copies.
    progress : tqdm-like, optional
        Its ``update(n)`` is called after each of the :data:`SCORE_STEPS` groups of scores.

    Returns
    -------
    dict
        ``garbage_ratio``, ``coherence_sample``, ``coherence_reference``,
        ``random_patch_distance``, ``seam_ratio``, ``seam_mean_cost``,
        ``seam_edges``, ``exemplar_neighbour_diff``, ``verbatim_share``,
        ``largest_copy``, ``repeated_share``, ``large_copies``, ``coverage``,
        ``exemplar_std``, ``self_similarity`` (periodicity test), ``reachable_share``
        (exemplar region the sources span), ``appearance_ratio`` (with ``appearance_distance`` and
        ``appearance_reference``: :mod:`synth.detect.appearance`, -1 for a fill or an exemplar under
        ``APPEARANCE_MIN_SIDE``), and
        ``method_mean_error`` when the method reported a ``mean_error`` diagnostic (recorded, not
        used: its units are the method's).

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008 (patch coherence).
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures. SIGGRAPH 2003 (seam cost).
    Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999
    (garbage and verbatim failure modes).

    Examples
    --------
    >>> import numpy as np
    >>> from synth.result import SynthesisResult
    >>> ex = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> yy, xx = np.mgrid[0:24, 0:24]
    >>> r = SynthesisResult(ex[:24, :24], np.stack([yy, xx], -1).astype(np.int32), "crop")
    >>> failure_scores(r, ex)["verbatim_share"]
    1.0
    """
    out, ex = _images(result, exemplar)
    # Several detectors look up their exemplar caches by its content: it is hashed once.
    with unchanged(ex):
        return _failure_scores(result, out, ex, blended=blended, progress=progress)


def prepare_references(exemplar, size, *, tileable: bool = False, exemplar_tileable: bool = False,
                       mask=None) -> None:
    """Compute what the detectors read from the exemplar alone into their caches, where
    :func:`failure_scores` of a ``size`` output finds it (the same numbers).

    About 40 % of a 1024 px judgement from a 512 px exemplar (the held-out references of the
    garbage and structure scores, the recognisability, the appearance, edge and seam baselines,
    the correlation width); a method computes them in a background thread while it synthesizes
    (``synth._finish.start_references``), so a user waits for the output's part only. For hole
    filling (``mask``: the hole), what is read from the input image and its hole alone: the
    garbage reference and the fill's structure reference
    (:func:`synth.detect.structure.fill_reference`), most of a fill's judgement.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.result import SynthesisResult
    >>> ex = np.random.default_rng(0).random((64, 64, 3), dtype=np.float32)
    >>> prepare_references(ex, (48, 48))
    >>> r = SynthesisResult(ex[:48, :48], np.stack(np.mgrid[0:48, 0:48], -1).astype(np.int32), "crop")
    >>> failure_scores(r, ex)["verbatim_share"]
    1.0
    """
    ex, _ = as_image(exemplar, name="exemplar")
    with unchanged(ex):
        if max(ex.shape[:2]) >= 2:
            _garbage_reference(ex, _garbage_patch(tuple(size), tileable, ex, exemplar_tileable),
                               exemplar_tileable)
        if mask is not None:
            hole = np.asarray(mask, bool)
            if hole.any() and not hole.all():
                with single_thread_blas():  # as structure_scores judges a fill
                    fill_reference(ex, ~hole, hole)
            return
        small = downscale(ex, matched_factor(ex.shape))
        exemplar_structure(small)
        exemplar_edges(small)
        correlation_width(small)
        recognisability(ex)
        if min(ex.shape[:2]) >= APPEARANCE_MIN_SIDE:
            exemplar_appearance(ex)
        neighbour_baselines(ex)


def _failure_scores(result, out, ex, *, blended, progress) -> dict:
    params = getattr(result, "params", None) or {}
    diag = getattr(result, "diagnostics", None) or {}
    tileable = bool(params.get("tileable", False))
    ex_tileable = bool(params.get("exemplar_tileable", False))
    hole = _is_hole_filling(result)
    src = getattr(result, "source", None)
    if src is not None:
        src = np.asarray(src)
        if src.shape != out.shape[:2] + (2,) or not np.issubdtype(src.dtype, np.integer):
            src = None

    filled = None
    if hole and src is not None:
        H, W = src.shape[:2]
        yy, xx = np.ogrid[0:H, 0:W]  # broadcast: no int64 grids of the output (16 MB each at 1024)
        filled = ~((src[..., 0] == yy) & (src[..., 1] == xx))
    step = progress.update if progress is not None else (lambda n: None)
    # A fill is judged against the known part of its image only (see fill_structure_scores).
    known = ~filled if filled is not None and ex.shape == out.shape else None
    # A fill made without looking for its image's period (period=False, Efros-Leung; where the
    # method looked, it kept the lattice it found or found none) is judged by the phase of its
    # cuts. Tileable fills wrap a band no method fills in phase: not judged.
    phase = known is not None and src is not None and not tileable and not params.get("period", False)
    # The structure scores, a third to a half of a judgement, run on a second thread
    # beside the others (each reads the images alone): the same numbers.
    if split_work(out.shape, ex.shape, filled is not None):
        structure = beside(_structure_part, out, ex, filled, known, src, phase,
                           name="texsynth-detectors").result
    else:
        part = _structure_part(out, ex, filled, known, src, phase)
        structure = lambda: part  # noqa: E731
    scores = _garbage_scores(out, ex, tileable=tileable, ex_tileable=ex_tileable,
                             query_mask=filled, source=src)
    # A fill is mostly the known image, whose detail is the exemplar's own: not judged.
    scores["fine_contrast"] = fine_contrast(out, ex) if filled is None else -1.0
    if (filled is None and min(ex.shape[:2]) >= APPEARANCE_MIN_SIDE and min(out.shape[:2]) >= max(APPEARANCE_SCALES)
            and holds_a_half(out.shape, ex.shape)):
        scores.update(appearance_scores(out, ex))
    else:  # a fill is mostly the known image: its histograms say little about the hole (nor a 1 px strip,
        # nor a swatch smaller than the exemplar's halves, the yardstick)
        scores.update(appearance_distance=-1.0, appearance_reference=-1.0, appearance_ratio=-1.0)
    # Each detector's temporaries are freed before the next: without the trims
    # their peaks add up in the resident size (texcore.memory.release_freed).
    release_freed()
    step(1)
    # What the hole held in the input is no texture (often paint or zeros): the
    # seam costs read exemplar pixels next to the sources, which may lie in the
    # hole, so they, the exemplar's neighbour steps and its recognisability are
    # read from the image as filled (known pixels are the input's).
    seen = ex if known is None else _as_filled(ex, out, known)
    rec = recognisability(seen)
    rest = {"recognisability": rec}
    # Joined before the seam and copy scores: their labels and distance maps beside the
    # structure scores' temporaries set a 1024 px run's peak where the threads met (from a
    # 256 px bark map, the largest of four runs 155-164 B/px for the three methods, 142 with
    # the join here), and the two threads' parts before it take about as long.
    part = structure()
    if src is not None:
        rest.update(_seam_scores(src, seen, tileable=tileable, ex_tileable=ex_tileable,
                                 image=out if blended else None))
        release_freed()
        rest.update(_copy_scores(src, ex.shape, ex_tileable=ex_tileable, hole=hole,
                                 large_share=large_copy_share(rec)))
        # Only a periodic exemplar's period, or stripes', is exact enough to judge a cut by (see
        # phase_scores; a fill's phase is judged in _structure_part).
        if not hole and (scores["self_similarity"] < PERIODIC or has_stripes(ex)):
            rest.update(phase_scores(src, ex, tileable=tileable))
    else:
        rest.update(seam_ratio=0.0, seam_mean_cost=0.0, seam_edges=0,
                    exemplar_neighbour_diff=0.0, largest_copy=0, verbatim_share=0.0,
                    repeated_share=0.0, large_copies=0, coverage=0.0, reachable_share=0.0,
                    output_fits=0, large_copy_share=large_copy_share(rec), piece_distance=-1.0)
    scores.update(part)  # in the order the scores were always listed
    step(2 if src is not None else 1)  # the structure scores' step, and the seam and copy scores'
    scores.update(rest)
    scores.setdefault("phase_jog_share", -1.0)
    scores["verbatim_visible"] = scores["verbatim_share"] * visibility_factor(rec)
    scores.update(_piece_scores(scores.get("piece_distance", -1.0), ex))
    step(1 if src is not None else 2)
    scores["exemplar_std"] = float(seen.std())
    # The last scores' temporaries (copy labels, distance map) are not left in the resident size
    # for what follows the judgement (the command line's encoding of the image, a report).
    release_freed()
    me = diag.get("mean_error")
    if isinstance(me, (int, float, np.floating, np.integer)) and not isinstance(me, bool):
        scores["method_mean_error"] = float(me)
    # A transfer or guided synthesis arranges the texture as its guide says: see flags_from_scores.
    scores["guided"] = int(bool(params.get("guide")) or str(getattr(result, "method", "")).endswith("-transfer"))
    return {k: (int(v) if isinstance(v, (int, np.integer)) else float(v)) for k, v in scores.items()}


def _as_filled(image, out, known):
    """The image as filled: ``image`` where ``known``, ``out`` elsewhere; ``out`` itself where
    its known pixels are the image's, as every method's fill keeps them (no image-sized copy:
    12 MB of a 1024 px fill's judgement)."""
    for y0, y1 in row_bands(*known.shape):
        k = known[y0:y1]
        if not np.array_equal(out[y0:y1][k], image[y0:y1][k]):
            return np.where(known[..., None], image, out)
    return out


def _structure_part(out, ex, filled, known, src, phase) -> dict:
    """The structure and staircase scores of :func:`failure_scores`, and (``phase``) a fill's
    phase."""
    scores = structure_scores(out, ex, query_mask=filled, known=known,
                              source=src if filled is None else None)
    release_freed()
    if known is None:
        scores.update(staircase_scores(out, ex))
    else:  # a fill's exemplar is its own image, hole included: not judged
        scores.update(exemplar_stub_share=-1.0, staircase_share=-1.0, staircase_ratio=-1.0)
        if phase:
            # The known pixels fix a fill's phase (their offset is 0), which the methods keep
            # when they look for the image's lattice; a fill made without it jogs a regular
            # image's courses where a person looks (1024 px brick and stone fills with
            # period=False: 0.90-1.00 of the cut edges, with the period 0-0.06). The lattice is
            # the filled image's (its known pixels are the input's).
            scores.update(phase_scores(src, out, tileable=False))
    return scores


def _pieces_too_small(scores: dict) -> bool:
    """Copies smaller than the exemplar's elements, of an exemplar whose elements are distinct."""
    ratio = scores.get("piece_ratio", -1.0)
    return bool(0.0 <= ratio < PIECES and scores.get("recognisability", 0.0) >= PIECES_SEEN)


def _foreign(scores: dict) -> bool:
    """Content of another kind than the exemplar's (appearance_ratio over APPEARANCE), not washed out."""
    return bool(scores.get("appearance_ratio", -1.0) > APPEARANCE
                and scores.get("coarse_contrast", 1.0) >= COARSE_CONTRAST and not _washed(scores))


def _washed(scores: dict) -> bool:
    """Fine detail blurred away: fine_contrast under FINE_CONTRAST (-1: not judged)."""
    return bool(0.0 <= scores.get("fine_contrast", -1.0) < FINE_CONTRAST)


def _out_of_phase(scores: dict) -> bool:
    """A periodic exemplar's pattern jogs at the cuts: phase_jog_share over PHASE_JOGS (-1: not judged)."""
    return bool(scores.get("phase_jog_share", -1.0) > PHASE_JOGS)


def _whole_copy(scores: dict) -> bool:
    """One unchanged copy of the whole exemplar, of content recognisable at LATTICE_SEEN or more."""
    return bool(scores.get("verbatim_share", 0.0) >= WHOLE_COPY
                and scores.get("recognisability", 0.0) >= LATTICE_SEEN)


def flags_from_scores(scores: dict) -> dict:
    """Apply :data:`THRESHOLDS` to :func:`failure_scores`' numbers."""
    # Below two 8-bit levels of contrast (the floor of the garbage scale too)
    # neither a seam nor a copy can be seen on a display.
    visible = scores.get("exemplar_std", 1.0) >= 2 * _LEVEL
    # A periodic exemplar already repeats itself: each half explains the other
    # almost exactly, for both splits (held-out error under PERIODIC x the
    # random-pair distance), so copying or repeating it is indistinguishable
    # from new content. Other unrecognisable content (noise) is handled by
    # the recognisability in verbatim_visible and the large-copy size.
    periodic = scores.get("self_similarity", 1.0) < PERIODIC
    copies_visible = visible and not periodic and not scores.get("output_fits", 0)
    has_structure = visible and scores.get("structure_content", 0.0) >= STRUCTURE_CONTENT
    structure_limit = FILL_STRUCTURE if scores.get("structure_fill", 0) else THRESHOLDS["structure"]
    # A transfer (or guided synthesis) puts the texture where its guide says: the coarse arrangement,
    # the orientation histograms and a large copy (of an exemplar-like guide) are the guide's, not
    # failures; its cuts, blur, small-patch garbage and repeats still are. Judged as a synthesis,
    # all 12 transfers of three styles onto two photos raised structure, 7 garbage too.
    guided = bool(scores.get("guided", 0))
    washed = visible and _washed(scores)
    return {
        "garbage": bool(scores.get("garbage_ratio", 0.0) > THRESHOLDS["garbage"]
                        or (not guided and _foreign(scores))),
        "seams": bool(visible and scores.get("seam_edges", 0) >= MIN_SEAM_EDGES
                      and scores.get("seam_ratio", 0.0) > THRESHOLDS["seams"]),
        "structure": bool(washed) if guided else bool(has_structure and (
            (scores.get("exemplar_nonstationarity", 0.0) > NONSTATIONARY and not scores.get("output_fits", 0))
            or scores.get("structure_ratio", 0.0) > structure_limit
            or _tail_broken(scores)
            or scores.get("coarse_contrast", 1.0) < COARSE_CONTRAST
            or _pieces_too_small(scores)
            or scores.get("staircase_ratio", -1.0) > STAIRCASES)
            or washed or (visible and _out_of_phase(scores))),
        "verbatim": bool(copies_visible and not guided
                         and (scores.get("verbatim_visible", 0.0) > THRESHOLDS["verbatim"] or _whole_copy(scores))),
        "repetition": bool(visible and not periodic
                           and scores.get("repeated_share", 0.0) > THRESHOLDS["repetition"]),
    }


def detect_failures(result, exemplar, *, blended: bool = False, progress=None) -> dict:
    """Flag garbage, visible seams, verbatim copying and repetition in a result.

    Cheap enough to run at the end of every synthesis: a fixed number of patch
    comparisons plus linear passes over the provenance map (well under a second
    for 512x512). The scores and thresholds are explained in :mod:`synth.detect`;
    :func:`failure_scores` returns the numbers.

    Parameters
    ----------
    result : SynthesisResult
    exemplar : ndarray, (h, w) or (h, w, C)
        The exemplar the result was made from, in the result's channel layout.
    blended : bool
        The image was blended along the cut ``result.source`` records (see
        :func:`failure_scores`).
    progress : tqdm-like, optional
        Advanced by one after each group of scores (:data:`SCORE_STEPS` in all).

    Returns
    -------
    dict of str to bool
        ``garbage``, ``seams``, ``verbatim``, ``repetition``. The numbers
        behind them (:func:`failure_scores`) are also stored in
        ``result.diagnostics["failure_scores"]``.

    References
    ----------
    Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999.
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures. SIGGRAPH 2003.
    Simakov, Caspi, Shechtman, Irani. Bidirectional Similarity. CVPR 2008.

    Examples
    --------
    >>> import numpy as np
    >>> from synth.result import SynthesisResult
    >>> ey, ex_ = np.mgrid[0:32, 0:32] / 31.0
    >>> ex = (ey * ex_).astype(np.float32)            # one shaded corner: recognisable
    >>> yy, xx = np.mgrid[0:128, 0:128]
    >>> tiled = SynthesisResult(np.tile(ex, (4, 4)), np.stack([yy % 32, xx % 32], -1), "tile")
    >>> detect_failures(tiled, ex)["repetition"]
    True
    >>> noise = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> detect_failures(SynthesisResult(np.tile(noise, (4, 4)), tiled.source, "tile"), noise)["repetition"]
    False
    """
    scores = failure_scores(result, exemplar, blended=blended, progress=progress)
    diag = getattr(result, "diagnostics", None)
    if isinstance(diag, dict):
        # Kept with the result so the CLI and report can explain a flag without
        # recomputing: describe_flags(result.flags, result.diagnostics["failure_scores"]).
        diag["failure_scores"] = scores
    return flags_from_scores(scores)


#: What to try for each flag, per method (``None``: any other method, the peer's included): the
#: verb and its alternatives, each in the method's own command-line options. An alternative that
#: asks for a larger ``--block``, ``--patch`` or ``--window`` is left out where the run's is already
#: the largest the exemplar allows (``at_largest``); :data:`FALLBACK` when none is left.
REMEDIES = {
    "garbage": {"efros-leung": ("try", "a larger --window"),
                "pixel-fast": ("try", "a larger --window", "--method graphcut"),
                "quilting": ("try", "a larger --block", "--method graphcut"),
                "graphcut": ("try", "a larger --patch"),
                # Texture transfer (texsynth transfer): both methods take --block; the guide sets the size.
                "quilting-transfer": ("try", "a larger --block", "--method graphcut"),
                "graphcut-transfer": ("try", "a larger --block"),
                None: ("try", "--method graphcut")},
    "seams": {"quilting": ("try", "--method graphcut", "a larger --block and --overlap"),
              "graphcut": ("try", "a larger --patch", "a larger --overlap"),
              "quilting-transfer": ("try", "--method graphcut", "a larger --block and --overlap"),
              "graphcut-transfer": ("try", "a larger --block", "a larger --overlap"),
              None: ("try", "--method graphcut")},
    "structure": {"pixel-fast": ("try", "--method quilting or graphcut with a whole-element --block or --patch"),
                  "efros-leung": ("try", "a larger --window", "--method graphcut"),
                  "quilting": ("try", "a --block of at least one whole element", "--method graphcut"),
                  "graphcut": ("try", "a --patch of at least one whole element"),
                  None: ("try", "--method graphcut with a --patch of at least one whole element")},
    "verbatim": {"efros-leung": ("try", "a smaller --window", "a larger exemplar"),
                 "pixel-fast": ("try", "a larger --jitter", "a larger exemplar"),
                 "quilting": ("try", "a smaller --block", "another --method", "a larger exemplar"),
                 "graphcut": ("try", "a smaller --patch", "another --method", "a larger exemplar"),
                 None: ("try", "another --method", "a larger exemplar")},
    # Jitter breaks pixel-fast's coherent copies (the bundled pebbles to 192: repetition raised at
    # jitter 0 and 0.1, not at 0.3; the verbatim share 0.31 -> 0.26 from 0 to 0.5).
    "repetition": {"pixel-fast": ("try", "a larger --jitter", "a larger exemplar", "a smaller --size"),
                   "quilting-transfer": ("use", "a larger exemplar"), "graphcut-transfer": ("use", "a larger exemplar"),
                   None: ("use", "a larger exemplar", "a smaller --size")},
}

#: What to try where a flag's remedies all ask for a larger option that is at its largest.
FALLBACK = ("use", "a larger exemplar")

#: What to try for any flag of a photo made to tile (``seamless-<method>``, ``texsynth seamless``,
#: whose options are the band, the method and the blend).
SEAMLESS_REMEDY = "try another --method or --band"

#: What each flag looks like, in a person's words (``structure`` has one per score that raises it).
SYMPTOMS = {
    "garbage": "parts of the output look like nothing in the exemplar",
    "seams": "visible block edges",
    "structure": "texture elements broken (cut off or misaligned)",
    "structure_lost": "washed out: large shapes dissolved into grain",
    "structure_layout": "the exemplar is not a uniform texture: its layout is lost",
    "structure_pieces": "elements pieced from parts of different ones",
    "structure_stairs": "straight edges turned jagged",
    "structure_blurred": "washed out: fine detail blurred away",
    "structure_phase": "the pattern's rows or cells jog out of line at cuts",
    "verbatim": "a large unchanged copy of the exemplar",
    "repetition": "the same part of the exemplar repeats visibly",
}


#: What to try for a symptom of its own (per method, as REMEDIES, where that matters).
KIND_REMEDIES = {
    "structure_layout": "crop a part of the exemplar whose halves look alike",
    # Cuts out of phase: a --block or --patch off the period, or --no-period (a fill).
    "structure_phase": {"efros-leung": "try --method graphcut (it keeps the period)",
                        "pixel-fast": "drop --no-period (the default keeps the period)",
                        "quilting": "drop --no-period; the default --block keeps the period",
                        "graphcut": "drop --no-period; the default --patch keeps the period",
                        None: "try --method graphcut (it keeps the period)"},
    # The same with the period kept: a --block or --patch too large for its positions, or a lattice
    # that drifts (a photo; stripes that leave few columns), whose copies graph cut places whole.
    "structure_phase_kept": {"quilting": "try the default --block or --method graphcut",
                             "graphcut": "try the default --patch or a larger --overlap",
                             None: "try --method graphcut (it keeps the period)"},
    "structure_blurred": {"graphcut": "try --method quilting (it copies pixels unchanged)",
                          "graphcut-transfer": "try --method quilting (it copies pixels unchanged)",
                          "quilting": "try --method graphcut (it copies pixels unchanged)",
                          None: "try --method graphcut or quilting (they copy pixels unchanged)"},
}


def _remedy(flag: str, method: str | None, at_largest=()) -> str:
    """The flag's remedy for the method as one phrase ("try A, B or C"), without the alternatives
    that grow an option already at its largest."""
    options = REMEDIES[flag]
    verb, *alternatives = options.get(method, options[None])
    grown = {f"larger --{name}" for name in at_largest} | {f"--{name} of at least" for name in at_largest}
    kept = [a for a in alternatives if not any(g in a for g in grown)]
    if not kept:
        verb, *kept = FALLBACK
    return f"{verb} {', '.join(kept[:-1])} or {kept[-1]}" if len(kept) > 1 else f"{verb} {kept[0]}"


def _tail_broken(s: dict) -> bool:
    """The coarse tail's rule: over STRUCTURE_TAIL at some scale, STRUCTURE_TAIL_COARSEST at the coarsest.

    Not for a non-periodic exemplar whose elements are narrower than STRUCTURE_TAIL_MIN_WIDTH (see there).
    """
    tails = {int(k[len("structure_tail_s"):]): v for k, v in s.items() if k.startswith("structure_tail_s")}
    coarsest = tails[max(tails)] if tails else np.inf
    # A periodic exemplar's arrangement is its lattice: there a new arrangement is a phase break.
    fine = (0.0 <= s.get("correlation_width", np.inf) < STRUCTURE_TAIL_MIN_WIDTH
            and s.get("self_similarity", 1.0) >= PERIODIC)
    return s.get("structure_tail", 0.0) > STRUCTURE_TAIL and coarsest > STRUCTURE_TAIL_COARSEST and not fine


def _structure_kind(s: dict) -> str:
    """Which of the structure scores raised the flag: the key of its symptom in SYMPTOMS."""
    ns = s.get("exemplar_nonstationarity")
    c = s.get("coarse_contrast")
    if ns is not None and ns > NONSTATIONARY and not s.get("output_fits", 0):
        return "structure_layout"
    if c is not None and c < COARSE_CONTRAST:
        return "structure_lost"
    if _out_of_phase(s):
        return "structure_phase"
    if _washed(s):
        return "structure_blurred"
    limit = FILL_STRUCTURE if s.get("structure_fill") else THRESHOLDS["structure"]
    if s.get("structure_ratio", 0.0) > limit or _tail_broken(s):
        return "structure"
    if _pieces_too_small(s):
        return "structure_pieces"
    if s.get("staircase_ratio", -1.0) > STAIRCASES:
        return "structure_stairs"
    return "structure"


def warning_lines(flags: dict, scores: dict | None = None, *, method: str | None = None,
                  at_largest=(), period_size=None, period: bool = False) -> list[str]:
    """One short line per raised flag: what is wrong, the flag's name, what to try.

    The lines are for people (at most about 140 characters, no numbers); the
    measurements behind them are :func:`explain_flags` (``texsynth synth -v``)
    and ``result.diagnostics["failure_scores"]`` (``--diagnostics``). What to
    try is in ``method``'s own options, never a larger one of ``at_largest``
    (the options already the largest the exemplar allows:
    ``result.diagnostics["at_largest"]``). ``period_size`` (``result.diagnostics["period_size"]``:
    a tileable output whose size holds no whole number of a regular exemplar's periods, whose courses
    jog at the wrap) makes the size the remedy of a broken structure. ``period``: the method was asked
    to keep the exemplar's period (``result.params["period"]``), so cuts that still jog call for
    another method, not for dropping ``--no-period``.

    Examples
    --------
    >>> warning_lines({"seams": True}, method="quilting")
    ['visible block edges (seams): try --method graphcut or a larger --block and --overlap']
    >>> warning_lines({"seams": True}, method="graphcut", at_largest=["patch"])
    ['visible block edges (seams): try a larger --overlap']
    >>> warning_lines({"structure": True}, method="graphcut", period_size=[1024, 1024])[0].split(": ")[1]
    'try a --size of 1024x1024, a whole number of periods'
    >>> warning_lines({"structure": True}, {"phase_jog_share": 0.4}, method="quilting", period=True)
    ["the pattern's rows or cells jog out of line at cuts (structure): try the default --block or --method graphcut"]
    >>> warning_lines({"garbage": False})
    []
    """
    s = scores or {}
    lines = []
    for flag in FLAGS:
        if not flags.get(flag):
            continue
        kind = _structure_kind(s) if flag == "structure" else flag
        key = "structure_phase_kept" if kind == "structure_phase" and period else kind
        remedy = SEAMLESS_REMEDY if (method or "").startswith("seamless-") else KIND_REMEDIES.get(key)
        if isinstance(remedy, dict):
            remedy = remedy.get(method, remedy[None])
        if flag == "structure" and period_size is not None:
            remedy = f"try a --size of {period_size[1]}x{period_size[0]}, a whole number of periods"
        remedy = remedy or _remedy(flag, method, at_largest)
        lines.append(f"{SYMPTOMS[kind]} ({flag}): {remedy}")
    return lines


def describe_flags(flags: dict, scores: dict | None = None, *, method: str | None = None,
                   at_largest=(), period_size=None, period: bool = False) -> str:
    """The warning lines of :func:`warning_lines` joined by ``"; "``: ``""`` when nothing is flagged.

    Examples
    --------
    >>> describe_flags({"repetition": True, "seams": False})
    'the same part of the exemplar repeats visibly (repetition): use a larger exemplar or a smaller --size'
    """
    return "; ".join(warning_lines(flags, scores, method=method, at_largest=at_largest, period_size=period_size,
                                   period=period))


def warning_context(result) -> dict:
    """What :func:`warning_lines` reads of a :class:`~synth.result.SynthesisResult` besides its flags
    and scores: its method, and what its parameters and diagnostics say about its options."""
    diagnostics = getattr(result, "diagnostics", None) or {}
    return dict(method=getattr(result, "method", None), at_largest=diagnostics.get("at_largest", ()),
                period_size=diagnostics.get("period_size"),
                period=bool((getattr(result, "params", None) or {}).get("period")))


def result_warnings(result) -> list[str]:
    """:func:`warning_lines` of a :class:`~synth.result.SynthesisResult` (:func:`warning_context`)."""
    diagnostics = getattr(result, "diagnostics", None) or {}
    return warning_lines(getattr(result, "flags", None) or {}, diagnostics.get("failure_scores"),
                         **warning_context(result))


def explain_flags(flags: dict, scores: dict | None = None) -> str:
    """The measurements behind each raised flag, against the exemplar itself; ``""`` when nothing is flagged.

    For ``texsynth synth -v`` and reports; the warning a person reads first is
    :func:`warning_lines`.

    One line per raised flag, ``flag: measurement``. Each measurement is
    stated against the exemplar itself (its own pixel steps, its own halves),
    the yardstick the thresholds use, and only when
    it is above the threshold, so the numbers read as "so many times worse".

    Examples
    --------
    >>> print(explain_flags({"garbage": False, "seams": True}, {"seam_ratio": 3.21}))
    seams: the steps across the cuts between copies are 3.2x the exemplar's own pixel-to-pixel steps
    >>> print(explain_flags({"structure": True}, {"coarse_contrast": 0.4}))
    structure: the large shapes keep 40% of the exemplar's contrast: they dissolved into fine grain
    >>> explain_flags({"garbage": False})
    ''
    """
    s = scores or {}
    parts = []

    def add(flag, what, detail):
        parts.append(f"{flag}: " + (detail or what))

    element = "at the size of whole texture elements"
    halves = "than one half of the exemplar matches the other"
    if flags.get("garbage"):
        r = s.get("garbage_ratio")
        if r is not None and r <= THRESHOLDS["garbage"] and _foreign(s):
            add("garbage", "garbage", f"the output's local orientations and their strength differ from the "
                f"exemplar's {s['appearance_ratio']:.1f}x more than its two halves differ: content of another kind")
        else:
            add("garbage", "garbage", f"small patches of the output are {r:.1f}x farther from anything in the "
                f"exemplar {halves}: content the exemplar does not have" if r is not None else "")
    if flags.get("seams"):
        r = s.get("seam_ratio")
        add("seams", "visible seams", f"the steps across the cuts between copies are {r:.1f}x the exemplar's "
            "own pixel-to-pixel steps" if r is not None else "")
    if flags.get("structure"):
        c, r, tail = s.get("coarse_contrast"), s.get("structure_ratio"), s.get("structure_tail")
        limit = FILL_STRUCTURE if s.get("structure_fill") else THRESHOLDS["structure"]
        ns = s.get("exemplar_nonstationarity")
        if ns is not None and ns > NONSTATIONARY:
            parts.append(f"structure: the exemplar is not stationary: one half of it matches the other "
                         f"{ns:.1f}x worse than random patches of it match, so its large-scale layout, a ramp or "
                         "a scene, is no texture to repeat")
        elif c is not None and c < COARSE_CONTRAST:
            add("structure", "structure lost", f"the large shapes keep {100 * c:.0f}% of the exemplar's "
                "contrast: they dissolved into fine grain")
        elif _out_of_phase(s):
            add("structure", "structure broken", f"{100 * s['phase_jog_share']:.0f}% of the cuts between copies "
                "put them out of the exemplar's period: its rows or cells jog there")
        elif _washed(s):
            add("structure", "structure lost", f"the output keeps {100 * s['fine_contrast']:.0f}% of the "
                "exemplar's fine detail: it is blurred")
        elif r is not None and r > limit:
            add("structure", "structure broken", f"{element}, the output matches the exemplar {r:.1f}x worse "
                f"{halves}: shapes cut off or misaligned")
        elif tail is not None and _tail_broken(s):
            add("structure", "structure broken", f"{element}, the worst 3% of the output matches the "
                f"exemplar {tail:.1f}x worse than one half of the exemplar typically matches the other: "
                "shapes cut off or misaligned at some seams")
        elif _pieces_too_small(s):
            f, width = s.get("structure_factor", 1), s.get("correlation_width", 0.0)
            add("structure", "structure broken", f"the output is cut into copies about "
                f"{s['piece_ratio'] * width * f:.0f} px across, smaller than the exemplar's elements (its "
                f"correlation width, {width * f:.0f} px): each element is pieced together from parts of "
                "different ones")
        elif s.get("staircase_ratio", -1.0) > STAIRCASES:
            add("structure", "structure broken", f"{100 * s['staircase_share']:.0f}% of the output's edges are "
                f"staircases, {s['staircase_ratio']:.1f}x the exemplar's short steps: its straight edges "
                "and corners turned wavy")
        else:
            add("structure", "structure broken", "")
    if flags.get("verbatim"):
        r = s.get("verbatim_share")
        add("verbatim", "verbatim copying", f"one unchanged piece of the exemplar covers {100 * r:.0f}% "
            "of the largest copy possible: the exemplar region used, or the output where that is smaller"
            if r is not None else "")
    if flags.get("repetition"):
        r = s.get("repeated_share")
        add("repetition", "repetition", f"{100 * r:.0f}% of the output shows the same recognisable part of "
            "the exemplar two or more times" if r is not None else "")
    return "\n".join(parts)
