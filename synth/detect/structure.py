"""Coarse-scale structure scores: is the exemplar's structure kept, broken or dissolved?

The failure detectors' patch score (``garbage``) compares 7x7 patches: a
quilt whose seams were routed through matching pixels, or a pixel method
that rebuilt the exemplar's grain but not its bricks, passes it, because
every small patch of such an output does occur in the exemplar. What the eye
sees there is structure at the scale of whole texture elements: mortar lines
that stop, bars that break, shapes that dissolve into grain. This module
compares output and exemplar at that scale.

Coarse patches
--------------
At scale ``s`` (2 and 4) an image is box-filtered over s x s pixels and a
patch is the ``p x p`` samples taken ``s`` pixels apart (a dilated patch,
covering ``p * s`` pixels): the patch of the image downscaled by ``s``, but
at every pixel position, so that content copied at any offset finds its
own phase in the database. (Downscaling once, on one grid, would let every
periodic exemplar's copies at the "wrong" phase look like new content.)

Scores
------
coarse coherence (broken structure)
    The RMS distance from a sample of output coarse patches to the nearest
    exemplar coarse patch (Simakov et al.'s coherence term at scale ``s``),
    over the exemplar's held-out distance at the same scale: each half of
    the exemplar against the other half, for the split into rows and into
    columns, the worse split counting. A new sample of the texture scores
    about 1 or less; structure broken along seams leaves coarse patches
    (line ends, offset junctions) that nothing in the exemplar explains. The
    mean and the 97th percentile are kept: seams cover a part of the output
    only, so a failure shows first in the tail.
coarse completeness (missing structure)
    The same from a sample of exemplar coarse patches to the nearest coarse
    patch of an exemplar-sized window of the output (Simakov et al.'s
    completeness term): coarse content of the exemplar that the output lacks.
coarse contrast (dissolved structure)
    The standard deviation of the box-filtered output over that of the
    box-filtered exemplar: a texture rebuilt as fine grain keeps its
    full-resolution contrast but loses the contrast of its large shapes.
exemplar nonstationarity
    The exemplar's held-out distance over its random-pair distance
    (:func:`nonstationarity`): under 1 for any stationary texture, above 1
    when one half differs from the other more than random patches do (a
    ramp, a face), whose layout no stationary synthesis keeps.
structure content
    The same box-filtered contrast of the exemplar over its own
    full-resolution contrast: about ``1 / s`` for white noise (box-filtering
    ``s x s`` independent pixels divides their standard deviation by ``s``),
    near 1 for a photograph or a ramp. An exemplar without coarse contrast has
    no structure to break or lose.

Matched size
------------
An exemplar whose shorter side exceeds ``MATCHED_SIDE`` (128 px) is judged
with it and the output both area-downscaled by ``ceil(side / 128)``
(:func:`matched_factor`; 4 for a 512 px photo, 2 for 256 px). The held-out
reference searches half the exemplar, the output the whole of it, under one
database cap, so the two distances are only comparable at the size the
thresholds were derived on, where every position is searched (the database
cap covers a 128 px exemplar): at full size a 512 px photo was searched every
7th position, and at the 2 px scale that phase error, not the content, set
every distance (good grass and gravel outputs scored 0.9-1.0 there and were
all flagged). Downscaled, the patches also span a 512 px photo's texture
elements (its bricks), as they span a 64 px exemplar's.

Cost: ``QUERIES`` output patches against at most ``MAX_DATABASE`` exemplar
positions per scale, read from ``WINDOWS`` windows of ``WINDOW`` px at the
matched size (each read and downscaled on its own), so it does not grow with
the output.

References
----------
Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
Bidirectional Similarity. CVPR 2008 (coherence and completeness).
Wei, Levoy. Fast Texture Synthesis using Tree-structured Vector
Quantization. SIGGRAPH 2000 (texture structure lives at coarse levels).
"""
from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from texcore.blas import single_thread_blas
from texcore.cache import BoundedCache, content_key
from texcore.resample import area_resize

from .._nearest import nearest_rows

__all__ = ["COARSE_PATCH", "MATCHED_SIDE", "SCALES", "WINDOW", "WINDOWS", "downscale", "exemplar_structure",
           "fill_reference", "fill_structure_scores", "holds_a_half", "matched_factor", "nonstationarity",
           "sample_windows", "structure_scores"]

#: Box-filter widths at which structure is compared.
SCALES = (2, 4)
#: Side of a coarse patch in samples (it covers COARSE_PATCH * s pixels).
COARSE_PATCH = 5
#: Output coarse patches sampled per scale (coherence): enough that the tail
#: (TAIL_PERCENTILE) rests on some 46 patches.
QUERIES = 1536
#: Percentile of the output's coarse distances kept as the tail: structure broken along a
#: few cuts (courses offset at three seams) covers under a tenth of the coarse patches,
#: so it shows above the 90th percentile only. (The 90th for a periodic exemplar, whose
#: reference is floored: see structure_scores.)
TAIL_PERCENTILE = 97
#: Exemplar coarse patches sampled per scale (completeness, held-out reference).
REFERENCE_QUERIES = 192
#: Most exemplar positions searched per scale (a regular stride beyond that): every
#: position of an exemplar at the matched size (128 px: 120^2 at the 2 px scale), so the
#: output and the held-out halves are both searched completely, as on a 64 px exemplar.
MAX_DATABASE = 16384
#: Side of the output windows the scores read, and how many: the cost stays that of
#: a few 384 px windows however large the output (a uniform texture is judged from a
#: sample of it, as the garbage score samples its patches).
WINDOW = 384
WINDOWS = 4
#: Floor of the held-out reference, as a share of the random-pair distance at the
#: same scale: a periodic exemplar's halves explain each other exactly, and one
#: phase break of a few pixels must not count as broken structure.
REFERENCE_FLOOR = 0.25
#: Exemplars larger than this (shorter side, px) are judged with exemplar and output
#: both downscaled by ``ceil(side / MATCHED_SIDE)`` (area averaging): see
#: :func:`matched_factor`.
MATCHED_SIDE = 128

_LEVEL = 1.0 / 255.0
_CACHE = BoundedCache()


def _valid_part(flat: np.ndarray, shape, s: int) -> np.ndarray:
    """The valid part (the top-left ``h - s + 1`` by ``w - s + 1``) of the C-order image
    ``flat`` of ``shape``, moved to the front of its own buffer, a band of rows at a time: a
    contiguous array without a full copy (its standard deviation's copy was 12 MB for a
    1024 px RGB exemplar)."""
    h, w, c = shape
    vh, vw = h - s + 1, w - s + 1
    image = flat.reshape(h, w, c)
    out = flat[:vh * vw * c].reshape(vh, vw, c)
    # A band lands before its own rows' start and never on a later band's: NumPy buffers
    # the overlap within a band (a band's size), so the bands go in order.
    for y0 in range(0, vh, 64):
        y1 = min(y0 + 64, vh)
        out[y0:y1] = image[y0:y1, :vw]
    return out


def _box(img: np.ndarray, s: int) -> np.ndarray:
    """Mean over the s x s window whose top-left corner is each pixel (valid part)."""
    if s == 1:
        return img
    import cv2

    if img.shape[2] <= 4:
        # All channels in one call: the same sums per channel (bit for bit), without the
        # per-channel copies and the stack (a third of the time on the output windows).
        box = cv2.blur(np.ascontiguousarray(img), (s, s), anchor=(0, 0), borderType=cv2.BORDER_REPLICATE)
        if s > min(img.shape[:2]):  # no valid part (tiny images): as sliced before
            return box.reshape(img.shape)[:img.shape[0] - s + 1, :img.shape[1] - s + 1]
        return _valid_part(box.reshape(-1), img.shape, s)
    chans = [cv2.blur(np.ascontiguousarray(img[..., c]), (s, s), anchor=(0, 0),
                      borderType=cv2.BORDER_REPLICATE) for c in range(img.shape[2])]
    return np.stack(chans, axis=-1)[:img.shape[0] - s + 1, :img.shape[1] - s + 1]


def _box_shape(shape, s: int) -> tuple:
    """The shape :func:`_box` gives, without filtering."""
    return (shape[0] - s + 1, shape[1] - s + 1) if s > 1 else tuple(shape[:2])


def sample_windows(shape, side: int, k: int, rng):
    """``(y, x, h, w)`` of k seeded side x side windows of an image: the central one first.

    The whole image, once, when it fits in one window. The detectors judge a
    large output from these windows, as the garbage score judges it from a
    sample of its patches, so their cost does not grow with the output.
    """
    H, W = shape[:2]
    if H <= side and W <= side:
        return [(0, 0, H, W)]
    h, w = min(H, side), min(W, side)
    first = ((H - h) // 2, (W - w) // 2)
    rest = [(int(rng.integers(0, H - h + 1)), int(rng.integers(0, W - w + 1))) for _ in range(k - 1)]
    return [(y, x, h, w) for y, x in [first, *rest]]


def _patch_fits(shape, s: int, p: int) -> bool:
    return shape[0] - s * (p - 1) >= 1 and shape[1] - s * (p - 1) >= 1


def _positions(shape, s, p, *, cap=None, n=None, rng=None):
    """Top-left corners of dilated patches of a box-filtered image: a capped strided grid or n random ones."""
    ny, nx = shape[0] - s * (p - 1), shape[1] - s * (p - 1)
    if ny < 1 or nx < 1:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    if n is not None:
        k = np.sort(rng.choice(ny * nx, min(n, ny * nx), replace=False))
        return k // nx, k % nx
    step = max(1, math.ceil(math.sqrt(ny * nx / cap)))
    yy, xx = np.mgrid[0:ny:step, 0:nx:step]
    return yy.ravel(), xx.ravel()


def _describe(box: np.ndarray, s: int, p: int, ys, xs) -> np.ndarray:
    off = np.arange(p) * s
    rows = ys[:, None, None] + off[None, :, None]
    cols = xs[:, None, None] + off[None, None, :]
    return box[rows, cols].reshape(len(ys), -1)


def _describe_grid(box: np.ndarray, s: int, p: int) -> np.ndarray:
    """``_describe`` at the capped strided grid of ``_positions(box.shape, s, p, cap=MAX_DATABASE)``.

    The same rows, copied from a strided view of the patches instead of gathered
    by index: about half the time of the gather for a database.
    """
    ny, nx = box.shape[0] - s * (p - 1), box.shape[1] - s * (p - 1)
    if ny < 1 or nx < 1:
        return np.zeros((0, p * p * box.shape[2]), box.dtype)
    step = max(1, math.ceil(math.sqrt(ny * nx / MAX_DATABASE)))
    span = s * (p - 1) + 1
    view = sliding_window_view(box, (span, span), axis=(0, 1))[0:ny:step, 0:nx:step, :, ::s, ::s]
    return np.ascontiguousarray(view.transpose(0, 1, 3, 4, 2)).reshape(-1, p * p * box.shape[2])


def _patch_side(shape, s: int) -> int | None:
    """COARSE_PATCH, or less so that a patch fits each half of the exemplar; None if even 2 does not."""
    half = (shape[0] // 2, shape[1])
    other = (shape[0], shape[1] // 2)
    for p in range(COARSE_PATCH, 1, -1):
        if _patch_fits(half, s, p) and _patch_fits(other, s, p):
            return p
    return None


def _std(img: np.ndarray) -> float:
    """The root of the channels' mean variance (population), accumulated in float64."""
    if not img.size:
        return 0.0
    flat = img.reshape(-1, img.shape[-1])
    if flat.shape[1] <= 4:
        # OpenCV's one pass in float64: 50x faster than NumPy's float32 variance of the pooled
        # output boxes, and nearer the exact value (NumPy's float32 sums moved its 5th digit).
        _, sd = cv2.meanStdDev(np.ascontiguousarray(flat, np.float32).reshape(-1, 1, flat.shape[1]))
        return float(np.sqrt((sd.ravel() ** 2).mean()))
    return float(np.sqrt(flat.var(axis=0, dtype=np.float64).mean()))


def exemplar_structure(ex: np.ndarray, *, largest_only: bool = False) -> dict:
    """Per-scale numbers of the exemplar alone (cached by content).

    Parameters
    ----------
    ex : ndarray of float32, (h, w, C)
    largest_only : bool
        Measure the largest scale that fits only (what the recognisability reads, on
        the full-size exemplar: half the work). The same numbers as the full call
        for that scale: the other scales' random draws are still made.

    Returns
    -------
    dict
        ``{s: {"p", "heldout", "heldout_tail", "random_pairs", "contrast", "content", "box"}}``
        for each scale of :data:`SCALES` at which a patch fits, and
        ``"contrast"`` (the full-resolution standard deviation) and
        ``"random_pairs"`` (the full-resolution random-pair distance,
        ``sqrt(2)`` times it). ``heldout`` is the worse split's held-out
        coarse patch distance (``heldout_tail`` its 90th percentile), ``content`` the
        coarse contrast share, ``box`` the exemplar pooled at the scale, whose patches the
        coherence searches (None with ``largest_only``).
    """
    key = content_key(ex)
    if key in _CACHE:
        return _CACHE[key]
    fitting = [s for s in SCALES if _patch_side(ex.shape, s) is not None]
    if largest_only and fitting:
        part_key = ("largest",) + key
        if part_key in _CACHE:
            return _CACHE[part_key]
    sd = _std(ex)
    info: dict = {"contrast": sd, "random_pairs": math.sqrt(2.0) * sd}
    rng = np.random.default_rng(0)
    for s in SCALES:
        p = _patch_side(ex.shape, s)
        if p is None:
            continue
        measure = not largest_only or s == fitting[-1]
        box = _box(ex, s) if measure else None
        shape = box.shape if measure else _box_shape(ex.shape, s)
        held = []
        for axis in (0, 1):
            n = shape[axis] // 2
            a_shape = (n, shape[1]) if axis == 0 else (shape[0], n)
            b_shape = (shape[0] - n, shape[1]) if axis == 0 else (shape[0], shape[1] - n)
            d = []
            for (qa_shape, qb_shape), half in (((a_shape, b_shape), 0), ((b_shape, a_shape), 1)):
                if not (_patch_fits(qa_shape, s, p) and _patch_fits(qb_shape, s, p)):
                    continue
                qy, qx = _positions(qa_shape, s, p, n=REFERENCE_QUERIES, rng=rng)
                if not measure:
                    continue  # the draw is made all the same: the next scale's draws follow it
                a = box[:n] if axis == 0 else box[:, :n]
                b = box[n:] if axis == 0 else box[:, n:]
                qa, qb = (a, b) if half == 0 else (b, a)
                d.append(nearest_rows(_describe(qa, s, p, qy, qx), _describe_grid(qb, s, p)))
            if d:
                d = np.concatenate(d)
                held.append((float(d.mean()), float(np.percentile(d, 90))))
        ay, ax = _positions(shape, s, p, n=REFERENCE_QUERIES, rng=rng)
        by, bx = _positions(shape, s, p, n=REFERENCE_QUERIES, rng=rng)
        by, bx = by[rng.permutation(by.size)], bx[rng.permutation(bx.size)]
        if not measure:
            continue
        m = min(ay.size, by.size)
        diff = _describe(box, s, p, ay[:m], ax[:m]) - _describe(box, s, p, by[:m], bx[:m])
        random_pairs = float(np.sqrt((diff.astype(np.float64) ** 2).mean(axis=1)).mean()) if m else 0.0
        coarse_sd = _std(box)
        info[s] = {
            "p": p,
            "heldout": max((m for m, _ in held), default=0.0),
            "heldout_tail": max((t for _, t in held), default=0.0),
            "random_pairs": random_pairs,
            "contrast": coarse_sd,
            "content": coarse_sd / sd if sd > 0 else 0.0,
            # What the coherence database is made from (``_describe_grid``, by the
            # structure scores; the recognisability does not read it). The box, not its
            # patches, is kept: 0.75 of the 7.5 MB that a 1024 px exemplar's patches
            # held from the references' preparation to the judgement.
            "box": None if largest_only else box,
        }
    if largest_only and fitting:
        return _CACHE.put(part_key, info)
    return _CACHE.put(key, info)


def nonstationarity(scale_info: dict) -> float:
    """Held-out coarse distance over the random-pair distance at one scale (:func:`exemplar_structure`).

    For a stationary exemplar each half holds content like the other's, so
    the nearest patch of the other half is closer than a random patch of the
    exemplar, and the ratio is below 1 whatever the texture (it is a minimum
    over the other half's patches against an average over the exemplar's;
    white noise, which has nothing to share, scores 0.6-0.9 at 32-128 px).
    Above 1 the halves are farther apart than random pairs: their content
    differs systematically (a ramp scores 1.1-1.6, its left half darker than
    anything in its right half), so the exemplar's large-scale layout is
    not a texture, and a stationary synthesis cannot keep it.
    """
    rp = scale_info["random_pairs"]
    return float(scale_info["heldout"]) / rp if rp > 2 * _LEVEL else 0.0


def matched_factor(shape) -> int:
    """Downscaling factor at which an exemplar of ``shape`` is judged: ``ceil(side / MATCHED_SIDE)``.

    Nearest-patch distances shrink as the database grows, and at a fixed
    database cap a large exemplar is searched on a coarse grid of positions
    whose phase error, not the content, then sets the distance (a 512 px photo
    at the 2 px scale: every 7th position). Judged at about the size the
    thresholds were derived on (64-128 px exemplars), the database holds the
    same number of patches per exemplar, each scale spans the same share of a
    texture element, and a 512 px photo's bricks are compared at the scale
    where a person sees them break, not its grain.
    """
    return max(1, math.ceil(min(shape[0], shape[1]) / MATCHED_SIDE))


def downscale(img: np.ndarray, f: int) -> np.ndarray:
    """Area-average ``f x f`` blocks (the trailing partial block dropped); ``img`` itself for f = 1."""
    if f == 1:
        return img
    h, w = img.shape[0] // f, img.shape[1] // f
    if img.shape[2] <= 4:
        # OpenCV's area filter at a whole factor is the block mean too, about 10x faster
        # than NumPy's strided mean on a 1024 px output (a second of the detectors' time).
        small = cv2.resize(np.ascontiguousarray(img[:h * f, :w * f]), (w, h), interpolation=cv2.INTER_AREA)
        return small.reshape(h, w, img.shape[2]).astype(np.float32, copy=False)
    return area_resize(img[:h * f, :w * f], h, w)


def downscale_mask(mask: np.ndarray, f: int) -> np.ndarray:
    """A block is True when any of its pixels is (a synthesized pixel keeps its patches sampled)."""
    if f == 1:
        return mask
    h, w = mask.shape[0] // f, mask.shape[1] // f
    return mask[:h * f, :w * f].reshape(h, f, w, f).any(axis=(1, 3))


def holds_a_half(shape, ex_shape) -> bool:
    """An image of ``shape`` has at least half the pixels of one of ``ex_shape``: the size of the
    exemplar's halves, whose difference is the yardstick of the structure and appearance scores. A
    smaller swatch is a sample too small to hold against them (a verbatim 64 px crop of the 512 px
    grass photo scored appearance 4.1 and completeness 1.5: flagged garbage and structure)."""
    return 2 * shape[0] * shape[1] >= ex_shape[0] * ex_shape[1]


def structure_scores(out: np.ndarray, ex: np.ndarray, *, query_mask=None, known=None, seed: int = 0,
                     source=None) -> dict:
    """Coarse coherence, completeness and contrast of an output against its exemplar.

    Parameters
    ----------
    out, ex : ndarray of float32, (H, W, C) and (h, w, C)
        Output and exemplar, same channel count, values in [0, 1].
    query_mask : ndarray of bool, (H, W), optional
        Only output patches whose centre is True are sampled (the
        synthesized pixels).
    known : ndarray of bool, (H, W), optional
        Hole filling: ``ex`` is the input image (``out``'s shape) and these
        are its known pixels, the rest the hole. The scores are then those of
        :func:`fill_structure_scores` (``query_mask`` defaults to ``~known``).
    seed : int
        Chooses the sampled patches.
    source : ndarray of int, (H, W, 2), optional
        The output's provenance: a coarse patch equal to the exemplar's at its source is a
        verbatim copy, distance 0 without a search (the same numbers; see :func:`_copied_rows`).

    Returns
    -------
    dict
        For each scale ``s`` that fits: ``structure_coherence_s{s}`` (mean
        coarse coherence over the held-out reference), ``structure_tail_s{s}``
        (its :data:`TAIL_PERCENTILE` (97th) percentile over the same), ``structure_completeness_s{s}``,
        ``coarse_contrast_s{s}``; and ``structure_ratio`` (the largest
        coherence or completeness ratio), ``structure_tail`` (the largest tail
        ratio), ``coarse_contrast`` (the smallest contrast ratio) and
        ``structure_content`` (the exemplar's coarse contrast share at the
        largest scale; 0 when no scale fits) and ``exemplar_nonstationarity``
        (the largest :func:`nonstationarity` over the scales: above 1, the
        exemplar's halves differ more than random patches of it do).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> ex = np.repeat(np.linspace(0, 1, 48, dtype=np.float32)[None, :, None], 48, 0)
    >>> s = structure_scores(ex, ex)
    >>> s["structure_ratio"] < 0.5, round(s["coarse_contrast"], 2)
    (True, 1.0)
    """
    if known is not None:
        # A fill's nearest-row searches are thin products (192 queries against a
        # known half): on several BLAS threads waking them costs more than the
        # work (a 400 px photo: 3.4 s against 1.2 s on one thread, loaded 2-core
        # machine; the values do not depend on it, texcore.blas).
        with single_thread_blas():
            return fill_structure_scores(out, ex, known, filled=query_mask, seed=seed)
    f = matched_factor(ex.shape)
    ex = downscale(ex, f)
    info = exemplar_structure(ex)
    rng = np.random.default_rng(seed)
    scores = {"structure_ratio": 0.0, "structure_tail": 0.0, "structure_tail_ref": 0.0,
              "coarse_contrast": 1.0, "structure_content": 0.0, "structure_factor": f,
              "exemplar_nonstationarity": 0.0}
    # Windows of WINDOW px at the matched scale, read from the full-size output and
    # downscaled one at a time (the cost and memory stay those of a few windows). An output
    # narrower than the factor has none: it is not judged (a 1x300 output from a 256 px
    # exemplar crashed OpenCV's resize with an empty size).
    windows = [(downscale(out[y:y + hh, x:x + ww], f),
                None if query_mask is None else downscale_mask(query_mask[y:y + hh, x:x + ww], f), (y, x))
               for y, x, hh, ww in sample_windows(out.shape, WINDOW * f, WINDOWS, rng) if min(hh, ww) >= f]
    h, w = ex.shape[:2]
    for s in SCALES:
        if s not in info:
            continue
        e = info[s]
        p = e["p"]
        scores["structure_content"] = e["content"]
        scores["exemplar_nonstationarity"] = max(scores["exemplar_nonstationarity"], nonstationarity(e))
        boxes = [(_box(win, s), m, at) for win, m, at in windows]
        boxes = [(b, m, at) for b, m, at in boxes if _patch_fits(b.shape, s, p)]
        if not boxes:
            continue
        floor = max(REFERENCE_FLOOR * e["random_pairs"], 2 * _LEVEL)
        ref = max(e["heldout"], floor)
        ref_tail = max(e["heldout_tail"], floor)
        queries, copied = [], []
        db = _describe_grid(e["box"], s, p)
        for box, mask, at in boxes:
            qy, qx = _sample(box.shape, s, p, rng, mask, -(-QUERIES // len(boxes)))
            queries.append(_describe(box, s, p, qy, qx))
            if source is not None:
                copied.append(_copied_rows(queries[-1], source, at, qy, qx, f, (h, w), s, p, db))
        queries = np.concatenate(queries)
        if copied:
            copied = np.concatenate(copied)
            coh = np.zeros(len(queries))
            coh[~copied] = nearest_rows(queries[~copied], db)
        else:
            coh = nearest_rows(queries, db)
        del db
        # Completeness against an exemplar-sized part of the first (central) window:
        # a good output explains the exemplar there as well as the other half does.
        box0 = boxes[0][0]
        y0, x0 = max(0, (box0.shape[0] - h) // 2), max(0, (box0.shape[1] - w) // 2)
        win = box0[y0:y0 + h, x0:x0 + w]
        comp = np.zeros(0)
        # A window under half the exemplar (a small output) cannot hold what the other half holds.
        if _patch_fits(win.shape, s, p) and holds_a_half(win.shape, (h, w)):
            ebox = _box(ex, s)
            ey, ex_ = _positions(ebox.shape, s, p, n=REFERENCE_QUERIES, rng=rng)
            rows, wdb = _describe(ebox, s, p, ey, ex_), _describe_grid(win, s, p)
            if source is None:
                comp = nearest_rows(rows, wdb)
            else:
                at = boxes[0][2]
                copied = _copied_in_window(rows, ey, ex_, source, (at[0] + f * y0, at[1] + f * x0), f,
                                           win.shape, ebox.shape, s, p, wdb)
                comp = np.zeros(len(rows))
                comp[~copied] = nearest_rows(rows[~copied], wdb)
        c_mean = float(coh.mean()) / ref if coh.size else 0.0
        # A periodic exemplar's halves explain each other exactly (the floor holds): there
        # one phase break of a few pixels, a few percent of the patches, is no broken
        # structure, so its tail stays the 90th percentile.
        pct = TAIL_PERCENTILE if e["heldout"] > floor else 90
        c_hi = float(np.percentile(coh, pct)) if coh.size else 0.0
        c_tail = c_hi / ref
        c_tail_ref = (float(np.percentile(coh, 90)) if coh.size else 0.0) / ref_tail
        k_mean = float(comp.mean()) / ref if comp.size else 0.0
        # Every other row and column: a box-filtered image is smooth at that step.
        pooled = np.concatenate([b[::2, ::2].reshape(-1, b.shape[-1]) for b, _, _ in boxes])
        contrast = _std(pooled) / e["contrast"] if e["contrast"] > 2 * _LEVEL else 1.0
        scores.update({f"structure_coherence_s{s}": c_mean, f"structure_tail_s{s}": c_tail,
                       f"structure_tail_ref_s{s}": c_tail_ref,
                       f"structure_completeness_s{s}": k_mean, f"coarse_contrast_s{s}": contrast})
        scores["structure_ratio"] = max(scores["structure_ratio"], c_mean, k_mean)
        scores["structure_tail"] = max(scores["structure_tail"], c_tail)
        scores["structure_tail_ref"] = max(scores["structure_tail_ref"], c_tail_ref)
        scores["coarse_contrast"] = min(scores["coarse_contrast"], contrast)
    return scores


def _copied_rows(rows, source, at, qy, qx, f, shape, s, p, db) -> np.ndarray:
    """Which coarse patches ``rows`` (at ``qy, qx`` of a window whose top-left output pixel is ``at``)
    equal, value for value, the database row of the exemplar position their top-left pixel was copied from.

    Their nearest distance is exactly 0, what the search gives them: a patch method's output is
    mostly copies. The candidate is read from the provenance (``f``: the matched size's factor, so
    the source must lie on the exemplar's ``f``-pixel grid; ``shape``: the exemplar at that size);
    the comparison decides, so a blended or wrong map only leaves more rows to the search.
    """
    ny, nx = shape[0] - s + 1 - s * (p - 1), shape[1] - s + 1 - s * (p - 1)
    step = max(1, math.ceil(math.sqrt(ny * nx / MAX_DATABASE)))
    src = np.asarray(source)[at[0] + f * qy, at[1] + f * qx].astype(np.int64)
    a, b = src[:, 0], src[:, 1]
    ok = (a >= 0) & (b >= 0) & (a % (f * step) == 0) & (b % (f * step) == 0)
    a, b = a // f, b // f
    ok &= (a < ny) & (b < nx)
    hit = np.zeros(len(rows), bool)
    if ok.any():
        k = np.flatnonzero(ok)
        index = (a[k] // step) * len(range(0, nx, step)) + b[k] // step
        hit[k] = (rows[k] == db[index]).all(axis=1)
    return hit


def _copied_in_window(rows, ey, ex_, source, at, f, win_shape, ebox_shape, s, p, db) -> np.ndarray:
    """Which exemplar coarse patches ``rows`` (at ``ey, ex_``) equal a row of the window's database
    ``db`` copied from their position, by the provenance (the window's top-left output pixel ``at``).

    The completeness counterpart of :func:`_copied_rows`: each database position proposes the
    exemplar position its top-left pixel was copied from, and the comparison decides.
    """
    ny, nx = win_shape[0] - s * (p - 1), win_shape[1] - s * (p - 1)
    step = max(1, math.ceil(math.sqrt(ny * nx / MAX_DATABASE)))
    gy, gx = np.mgrid[0:ny:step, 0:nx:step]
    src = np.asarray(source)[at[0] + f * gy.ravel(), at[1] + f * gx.ravel()].astype(np.int64)
    a, b = src[:, 0], src[:, 1]
    ok = (a >= 0) & (b >= 0) & (a % f == 0) & (b % f == 0)
    a, b = a // f, b // f
    ok &= (a < ebox_shape[0]) & (b < ebox_shape[1])
    found = np.full(ebox_shape[:2], -1, np.intp)
    found[a[ok], b[ok]] = np.flatnonzero(ok)
    cand = found[ey, ex_]
    hit = np.zeros(len(rows), bool)
    k = np.flatnonzero(cand >= 0)
    if k.size:
        hit[k] = (rows[k] == db[cand[k]]).all(axis=1)
    return hit


def _sample(shape, s, p, rng, mask, n):
    ys, xs = _positions(shape, s, p, n=n * 8 if mask is not None else n, rng=rng)
    if mask is not None:
        c = (p - 1) * s // 2 + s // 2
        keep = mask[np.minimum(ys + c, mask.shape[0] - 1), np.minimum(xs + c, mask.shape[1] - 1)]
        if keep.any():
            ys, xs = ys[keep][:n], xs[keep][:n]
        else:
            ys, xs = ys[:n], xs[:n]
    return ys, xs


#: Hole filling: the known pixels within this many pixels of the hole are the
#: surroundings whose coarse contrast the fill must keep (two patch spans at the
#: largest scale: near enough to share the fill's lighting in a photo).
FILL_RING = 2 * COARSE_PATCH * max(SCALES)
#: Hole filling: most known positions searched per scale. Denser than
#: MAX_DATABASE: a fill's patches are new content at every phase, and a coarse
#: database grid turns phase error into distance (a 400 px photo gets step 2).
FILL_DATABASE = 4 * MAX_DATABASE


def _window_sums(mask: np.ndarray, side: int) -> np.ndarray:
    """Count of True pixels in each side x side window (top-left corners, valid part)."""
    # OpenCV's int32 integral image and the differences in place: the same counts without
    # NumPy's int64 cumulative sums (five image-sized int64 arrays at once at 1024).
    ii = cv2.integral(np.ascontiguousarray(mask, np.uint8), sdepth=cv2.CV_32S)
    out = ii[side:, side:].copy()
    out -= ii[:-side, side:]
    out -= ii[side:, :-side]
    out += ii[:-side, :-side]
    return out


def _grid_of(ok: np.ndarray, step: int):
    sub = np.zeros_like(ok)
    sub[::step, ::step] = ok[::step, ::step]
    return np.nonzero(sub)


def _pick(ok: np.ndarray, n: int, rng):
    ys, xs = np.nonzero(ok)
    if ys.size > n:
        k = np.sort(rng.choice(ys.size, n, replace=False))
        ys, xs = ys[k], xs[k]
    return ys, xs


def fill_reference(image: np.ndarray, known: np.ndarray, filled: np.ndarray, *, seed: int = 0) -> dict:
    """What :func:`fill_structure_scores` reads from the input image and its masks alone (cached by
    content): per scale, the clean patches' database positions, the fill's query positions, the held-out
    reference (mean and tail) and the coarse contrast share of the known part.

    The random draws are those of one pass over the scales (queries, held-out halves, random pairs),
    so the scores are the same whether this was computed ahead (during the fill) or in line.
    """
    key = ("fill", seed) + content_key(image) + content_key(known) + content_key(filled)
    if key in _CACHE:
        return _CACHE[key]
    hole = ~known
    rng = np.random.default_rng(seed)
    sd_known = _std(image[known][None])
    info: dict = {}
    for s in SCALES:
        p = _patch_side(image.shape, s)
        if p is None:
            continue
        span = s * p
        box_ex = _box(image, s)
        # Dilated patches whose pixels are all known (the reference database), and
        # those centred on a filled pixel (the queries).
        clean = _window_sums(hole, span) == 0
        c = (p - 1) * s // 2 + s // 2
        ny, nx = clean.shape
        centred = filled[c:c + ny, c:c + nx]
        if not clean.any() or not centred.any():
            continue
        step = max(1, math.ceil(math.sqrt(int(clean.sum()) / FILL_DATABASE)))
        # The database's positions, not its patches: they are gathered again for the judgement,
        # so the reference prepared during a fill holds no 28 MB of patches through it.
        db_at = _grid_of(clean, step)
        queries = _pick(centred, QUERIES, rng)
        held = []
        for axis in (0, 1):
            n = image.shape[axis] // 2
            idx = np.arange(clean.shape[axis])[:, None] if axis == 0 else np.arange(clean.shape[axis])[None]
            halves = (clean & (idx + span <= n), clean & (idx >= n))
            d = []
            for qa, qb in (halves, halves[::-1]):
                if qa.any() and qb.any():
                    q = _describe(box_ex, s, p, *_pick(qa, REFERENCE_QUERIES, rng))
                    d.append(nearest_rows(q, _describe(box_ex, s, p, *_grid_of(qb, step))))
            if d:
                d = np.concatenate(d)
                held.append((float(d.mean()), float(np.percentile(d, 90))))
        ay, ax = _pick(clean, REFERENCE_QUERIES, rng)
        perm = rng.permutation(ay.size)
        diff = _describe(box_ex, s, p, ay, ax) - _describe(box_ex, s, p, ay[perm], ax[perm])
        random_pairs = float(np.sqrt((diff.astype(np.float64) ** 2).mean(axis=1)).mean())
        floor = max(REFERENCE_FLOOR * random_pairs, 2 * _LEVEL)
        bh, bw = box_ex.shape[:2]
        coarse_known = _std(box_ex[(_window_sums(known, s) == s * s)[:bh, :bw]][None])
        info[s] = {"p": p, "db_at": db_at, "queries": queries,
                   "ref": max(max((m for m, _ in held), default=0.0), floor),
                   "ref_tail": max(max((t for _, t in held), default=0.0), floor),
                   "content": coarse_known / sd_known if sd_known > 0 else 0.0}
    return _CACHE.put(key, info)


def fill_structure_scores(out: np.ndarray, image: np.ndarray, known: np.ndarray, *, filled=None,
                          seed: int = 0) -> dict:
    """Coarse coherence and contrast of a hole fill against the known part of its image.

    What :func:`structure_scores` measures for a synthesis, restated for a fill:
    the exemplar is the known part of the image only (whatever the hole held
    in the input is no reference), and the known part of the output is the
    input by construction, so completeness is not scored.

    * coherence: coarse patches centred in the fill against the coarse
      patches of ``image`` whose footprint (``p * s`` pixels) touches no hole
      pixel, over the held-out distance of the known part: the clean patches
      of each half of the image (top/bottom, left/right) against those of
      the other half, the worse split counting. Reference and fill are
      searched on the same strided grid, so both pay the same phase error.
    * contrast: the standard deviation of the box-filtered fill over that of
      the box-filtered known pixels within :data:`FILL_RING` px of the hole
      (its surroundings: in a photo the lighting varies across the image),
      both after subtracting the output's local mean over
      ``2 * FILL_RING + 1`` px (a gradient across the ring is no structure).
    * content: the known part's coarse contrast share, as ``structure_content``.

    Parameters
    ----------
    out, image : ndarray of float32, (H, W, C)
        The result and the input image (the detectors' "exemplar").
    known : ndarray of bool, (H, W)
        The pixels kept from the input (the rest was filled).
    filled : ndarray of bool, (H, W), optional
        Where coherence queries are centred; default ``~known``.
    seed : int
        Chooses the sampled patches.

    Returns
    -------
    dict
        The keys of :func:`structure_scores` except the completeness terms,
        and ``structure_fill`` = 1.

    References
    ----------
    Simakov, Caspi, Shechtman, Irani. Summarizing Visual Data Using
    Bidirectional Similarity. CVPR 2008 (coherence).
    Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999 (hole filling).

    Examples
    --------
    >>> import numpy as np
    >>> stripes = 0.5 + 0.4 * np.sin(2 * np.pi * np.arange(64, dtype=np.float32) / 12)
    >>> img = np.repeat(stripes[None, :, None], 64, 0).astype(np.float32)
    >>> known = np.ones((64, 64), bool)
    >>> known[24:40, 24:40] = False
    >>> s = fill_structure_scores(img, img, known)        # the stripes continued
    >>> s["structure_ratio"] < 0.5, round(s["coarse_contrast"], 1)
    (True, 1.0)
    >>> flat = img.copy()
    >>> flat[24:40, 24:40] = 0.5                          # a flat patch: contrast gone
    >>> fill_structure_scores(flat, img, known)["coarse_contrast"] < 0.75
    True
    """
    known = np.asarray(known, bool)
    hole = ~known
    filled = hole if filled is None else np.asarray(filled, bool)
    scores = {"structure_ratio": 0.0, "structure_tail": 0.0, "coarse_contrast": 1.0,
              "structure_content": 0.0, "structure_fill": 1}
    if not filled.any() or not known.any():
        return scores
    import cv2

    info = fill_reference(image, known, filled, seed=seed)
    near = cv2.dilate(hole.astype(np.uint8), np.ones((3, 3), np.uint8), iterations=FILL_RING) > 0
    ring = near & known
    wide = 2 * FILL_RING + 1
    detrended = np.empty_like(out)  # a channel at a time: no stack of the blurs beside it
    for c in range(out.shape[2]):
        np.subtract(out[..., c], cv2.blur(np.ascontiguousarray(out[..., c]), (wide, wide),
                                          borderType=cv2.BORDER_REFLECT), out=detrended[..., c])
    for s in SCALES:
        if s not in info:
            continue
        e = info[s]
        coh = nearest_rows(_describe(_box(out, s), s, e["p"], *e["queries"]),
                           _describe(_box(image, s), s, e["p"], *e["db_at"]))
        # Box samples lying wholly in the fill, against those wholly in its surroundings,
        # both of the output less its wide local mean (the ring is wider than a thin
        # hole: a lighting gradient across it is no structure the fill lacks).
        box_hp = _box(detrended, s)
        in_fill = _window_sums(filled, s) == s * s
        in_ring = _window_sums(ring, s) == s * s
        coarse_ring = _std(box_hp[in_ring][None])
        contrast = (_std(box_hp[in_fill][None]) / coarse_ring
                    if coarse_ring > 2 * _LEVEL and in_fill.any() else 1.0)
        scores["structure_content"] = e["content"]
        # The tail against the reference's own tail: new content of a random texture
        # has a spread of nearest distances, which a fill inherits (a synthesis made
        # of verbatim copies has not, hence the mean there).
        c_mean, c_tail = float(coh.mean()) / e["ref"], float(np.percentile(coh, 90)) / e["ref_tail"]
        scores.update({f"structure_coherence_s{s}": c_mean, f"structure_tail_s{s}": c_tail,
                       f"coarse_contrast_s{s}": contrast})
        scores["structure_ratio"] = max(scores["structure_ratio"], c_mean)
        scores["structure_tail"] = max(scores["structure_tail"], c_tail)
        scores["coarse_contrast"] = min(scores["coarse_contrast"], contrast)
    return scores
