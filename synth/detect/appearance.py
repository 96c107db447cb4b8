"""The appearance distance of the garbage flag: local orientation and anisotropy statistics against the exemplar's.

The garbage ratio compares small patches, and content of another texture with
the exemplar's colours and grain (gravel judged against grass) can match those
patches as well as the exemplar's own halves do. What differs is how the
content is organised: blades run one way, stones are round. The structure
tensor (Bigun and Granlund 1987) measures that at every pixel, at full and half
resolution: the dominant orientation, and the coherence (0 isotropic, 1 one
direction). The output's histograms of both (orientation weighted by edge
energy x coherence, 16 bins; coherence, 10 bins) are compared with the
exemplar's by their L1 distance, in units of the same distance between the
exemplar's own halves (the worse of the two splits):

    appearance_ratio = sum_scales L1(output, exemplar) / sum_scales L1(half, other half)

A texture synthesized from the exemplar stays near 1 (it is made of the
exemplar's own content, and the output is larger than a half); content from
elsewhere lands well above it.

References
----------
Bigun, Granlund. Optimal orientation detection of linear symmetry. ICCV 1987.
Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999 (garbage).
"""
from __future__ import annotations

import cv2
import numpy as np
from texcore import make_rng
from texcore.cache import BoundedCache, content_key

from .structure import WINDOW, WINDOWS, sample_windows

__all__ = ["appearance_scores", "appearance_histograms", "exemplar_appearance"]

#: Resolutions (box-filter factors) of the histograms: 1 and 2 (coarser ones alias fine grids).
SCALES = (1, 2)
#: Side of the structure tensor's averaging window (pixels at each scale).
TENSOR = 4
ORIENTATION_BINS = 16
COHERENCE_BINS = 10

_CACHE = BoundedCache()


def _gray(img: np.ndarray) -> np.ndarray:
    img = np.asarray(img, np.float32)
    if img.ndim == 2:
        return img
    if img.shape[-1] > 8:
        return img.mean(axis=-1)
    # The channel mean as NumPy's mean takes it (a running sum: pairwise only from 8 terms), bit for
    # bit, without its strided reduction over a 3-long axis (14x the time).
    total = img[..., 0].copy()
    for c in range(1, img.shape[-1]):
        total += img[..., c]
    return total / np.float32(img.shape[-1])


def _scaled(gray: np.ndarray, s: int) -> np.ndarray:
    """The grey image at scale ``s``: its ``s x s`` block means (float32, contiguous)."""
    h, w = gray.shape[0] // s * s, gray.shape[1] // s * s
    # OpenCV's area filter at a whole factor is the block mean (50x faster than the strided one).
    g = (cv2.resize(np.ascontiguousarray(gray[:h, :w]), (w // s, h // s), interpolation=cv2.INTER_AREA)
         if s > 1 else gray)
    return np.ascontiguousarray(g, np.float32)


def _field_maps(g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One scale's maps of :func:`_fields`: orientation bin, orientation weight and coherence per pixel."""
    # OpenCV's Sobel and box filters, with scipy.ndimage's borders and window (reflected edge,
    # an even window reaching one pixel further back): the same maps up to float32 rounding
    # (scipy's sobel and uniform_filter, 10x the time), an ulp or so.
    gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REFLECT)
    gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REFLECT)
    jxx, jyy, jxy = (cv2.blur(a, (TENSOR, TENSOR), borderType=cv2.BORDER_REFLECT)
                     for a in (gx * gx, gy * gy, gx * gy))
    tr = jxx + jyy
    coh = np.sqrt((jxx - jyy) ** 2 + 4 * jxy ** 2) / np.maximum(tr, np.float32(1e-12))
    ang = 0.5 * np.arctan2(2 * jxy, jxx - jyy)
    b = ((ang + np.pi / 2) / np.pi * ORIENTATION_BINS).astype(np.int64).clip(0, ORIENTATION_BINS - 1)
    return b, tr * coh, coh


def _fields(gray: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per scale: each pixel's orientation bin, orientation weight (edge energy x coherence) and coherence."""
    return [_field_maps(_scaled(gray, s)) for s in SCALES]


#: Rows of one scale's image whose maps are made at a time for the exemplar's histograms, and the rows
#: read on either side of them: the Sobel reaches 1 row, the tensor window 2 back and 1 on (3 in all).
STRIP_ROWS = 128
_HALO = 4


def _part_histograms(fields_rows, r0: int, r1: int, row_split: int, col_split: int):
    """Unnormalised histograms of rows ``r0:r1`` of one scale's maps, whole and per half.

    Returns (5, ORIENTATION_BINS) orientation weights and (5, COHERENCE_BINS) counts for the whole,
    top (rows under ``row_split``), bottom, left (columns under ``col_split``) and right.
    """
    b, wgt, coh = fields_rows
    top = slice(0, max(0, min(r1, row_split) - r0))
    bottom = slice(max(0, row_split - r0), None)
    parts = ((slice(None), slice(None)), (top, slice(None)), (bottom, slice(None)),
             (slice(None), slice(0, col_split)), (slice(None), slice(col_split, None)))
    ori = np.zeros((len(parts), ORIENTATION_BINS))
    cnt = np.zeros((len(parts), COHERENCE_BINS))
    for k, sl in enumerate(parts):
        if b[sl].size:
            ori[k] = np.bincount(b[sl].ravel(), weights=wgt[sl].ravel().astype(np.float64),
                                 minlength=ORIENTATION_BINS)
            cnt[k] = np.histogram(coh[sl], bins=COHERENCE_BINS, range=(0.0, 1.0))[0]
    return ori, cnt


def _exemplar_histograms(gray: np.ndarray) -> list[list[np.ndarray]]:
    """:func:`_from_fields` of the whole image and of its top, bottom, left and right halves.

    The maps are made a strip of :data:`STRIP_ROWS` rows at a time (each read with ``_HALO`` rows
    either side, so its maps are those of the whole image but for a box filter's float32 rounding),
    and only histograms are kept: for a 1024 px exemplar the detectors' peak was the full-size maps
    (52 MiB), the strips' are a few MiB. The halves are ``_from_fields``' parts at each scale.
    """
    hists = [[] for _ in range(5)]
    for s in SCALES:
        for k, part in enumerate(_scale_histograms(gray, s)):
            hists[k] += part
    return hists


def _scale_histograms(gray: np.ndarray, s: int) -> list[list[np.ndarray]]:
    """:func:`_exemplar_histograms` at scale ``s`` alone: per part, its two normalised histograms."""
    h, w = gray.shape
    g = _scaled(gray, s)
    ori = np.zeros((5, ORIENTATION_BINS))
    cnt = np.zeros((5, COHERENCE_BINS))
    for r0 in range(0, g.shape[0], STRIP_ROWS):
        r1 = min(g.shape[0], r0 + STRIP_ROWS)
        a, z = max(0, r0 - _HALO), min(g.shape[0], r1 + _HALO)
        maps = tuple(m[r0 - a:r1 - a] for m in _field_maps(g[a:z]))
        o, c = _part_histograms(maps, r0, r1, (h // 2) // s, (w // 2) // s)
        ori += o
        cnt += c
    return [[ori[k] / ori[k].sum() if ori[k].sum() > 0 else ori[k], cnt[k] / max(1.0, cnt[k].sum())]
            for k in range(5)]


def _from_fields(fields, part=(slice(None), slice(None))) -> list[np.ndarray]:
    """The histograms of :func:`_fields`' maps, of the part ``(rows, cols)`` (full-resolution slices)."""
    out = []
    for s, (b, wgt, coh) in zip(SCALES, fields):
        sl = tuple(slice(None if p.start is None else p.start // s, None if p.stop is None else p.stop // s)
                   for p in part)
        ori = np.bincount(b[sl].ravel(), weights=wgt[sl].ravel().astype(np.float64), minlength=ORIENTATION_BINS)
        out.append(ori / ori.sum() if ori.sum() > 0 else ori)
        c = np.histogram(coh[sl], bins=COHERENCE_BINS, range=(0.0, 1.0))[0].astype(np.float64)
        out.append(c / max(1.0, c.sum()))
    return out


def _histograms(gray: np.ndarray) -> list[np.ndarray]:
    """Orientation and coherence histograms (each summing to 1) of one grey image, per scale."""
    return _from_fields(_fields(gray))


def appearance_histograms(img: np.ndarray, *, windows: bool = False) -> list[np.ndarray]:
    """The histograms of :func:`appearance_scores` for an image (HxW or HxWxC).

    ``windows``: above ``WINDOWS`` x ``WINDOW``^2 pixels, read ``WINDOWS`` sample windows
    of ``WINDOW`` px (:func:`synth.detect.structure.sample_windows`) instead of the whole image.
    """
    H, W = img.shape[:2]
    if not windows or H * W <= WINDOWS * WINDOW * WINDOW:
        return _histograms(_gray(img))
    # Each window is made grey on its own: the whole image never is (50 M floats at 4096 RGB).
    parts = [_histograms(_gray(img[y:y + h, x:x + w])) for y, x, h, w in sample_windows((H, W), WINDOW, WINDOWS,
                                                                                         make_rng(4))]
    return [np.mean([p[i] for p in parts], axis=0) for i in range(len(parts[0]))]


def _l1(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    return float(sum(np.abs(x - y).sum() for x, y in zip(a, b)))


def exemplar_appearance(ex: np.ndarray) -> tuple[list[np.ndarray], float]:
    """The exemplar's histograms and its halves' difference (the yardstick), cached by content."""
    key = content_key(ex, "appearance")
    if key in _CACHE:
        return _CACHE[key]
    # One pass over the exemplar: its halves' histograms are parts of its maps (a 4 px tensor window
    # reads across the split, which changes a few rows' worth of a half's counts).
    gray = _gray(ex)
    ref_h, top, bottom, left, right = _exemplar_histograms(gray)
    # The yardstick also spans the exemplar at the other phases of the coarser scales' grids: a
    # fine regular pattern aliases differently at each (floor_holes' 8 px holes, shifted a pixel,
    # moved 2.2x its halves' difference: garbage for a copy of itself), other content hardly at
    # all (a tenth of its halves' difference or less). Only the coarser scales: at scale 1 a
    # shift changes a border row.
    coarse = [i for i, s in enumerate(SCALES) if s > 1]
    ref_coarse = [x for i in coarse for x in ref_h[2 * i:2 * i + 2]]  # two histograms per scale
    phases = []
    for dy, dx in ((1, 0), (0, 1), (1, 1)):
        shifted = np.ascontiguousarray(gray[dy:, dx:])
        phases.append(_l1(ref_coarse, [x for i in coarse for x in _scale_histograms(shifted, SCALES[i])[0]]))
    return _CACHE.put(key, (ref_h, max(_l1(top, bottom), _l1(left, right), *phases)))


def appearance_scores(out: np.ndarray, ex: np.ndarray) -> dict:
    """``appearance_distance``, ``appearance_reference`` and their ratio ``appearance_ratio``.

    Parameters
    ----------
    out, ex : ndarray of float32, (H, W, C) and (h, w, C)
        The output and its exemplar.

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:96, 0:96]
    >>> rng = np.random.default_rng(0)
    >>> stripes = (np.sin(xx / 2.0) + 0.3 * rng.random((96, 96)))[..., None].astype(np.float32)
    >>> rings = (np.sin(np.hypot(yy - 48, xx - 48) / 2.0) + 0.3 * rng.random((96, 96)))[..., None]
    >>> appearance_scores(stripes, stripes)["appearance_ratio"] < 0.5
    True
    >>> appearance_scores(rings.astype(np.float32), stripes)["appearance_ratio"] > 2
    True
    """
    ref_h, ref = exemplar_appearance(ex)
    d = _l1(appearance_histograms(out, windows=True), ref_h)
    return {"appearance_distance": d, "appearance_reference": ref,
            "appearance_ratio": d / ref if ref > 0 else 0.0}
