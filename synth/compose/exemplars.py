"""Synthesis from several exemplars: one atlas, one run, provenance per exemplar.

The exemplars are packed into one atlas image, each padded on every side by
``pad`` pixels of its own mirror image (``numpy.pad(mode="symmetric")``, whose
first ring repeats the border pixel, so a copy continued one step past an
exemplar's border reads its nearest pixel, as :mod:`synth.steps.seams` clamps).
Every atlas pixel therefore *belongs* to exactly one exemplar and equals one
of its pixels: a method run on the atlas copies only exemplar pixels, and its
provenance maps back to ``(exemplar, row, col)`` exactly, for any method.

The padding is handed to the method as ``exemplar_mask`` (True = never copy)
where the method's specification says it accepts one (``synth.spec``), so no
patch or pixel straddles two exemplars
or copies mirrored content. A method without ``exemplar_mask`` still gives
exact per-exemplar provenance, but a patch may then straddle the padding
(diagnostics ``padding_pixels`` counts the output pixels copied from it).

Graph cut and quilting also take ``exemplar_groups`` (the exemplar of each atlas
pixel): each placement draws its exemplar in proportion to how far that
exemplar's share of the output lags its share of the atlas, and is matched
within it (:class:`synth.steps.placement.ExemplarGroups`), so every view of a
set contributes (issue 24: four 256 px views -> 512, graph cut had left one at
0 %). Quilting searches every view for each block (from the atlas's DFTs,
computed once: :class:`synth.steps.placement.FixedSpectra`; a large atlas on
its half-resolution level first) and draws among the candidates within
tolerance by their views' deficits. Pixel-fast takes them too: at its coarse
levels a view that lags its share has its candidates' distances scaled by how
far it lags (one of four concrete views had kept 2-5 % of the output).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from texcore.arrays import as_image, parse_size
from texcore.params import check_int

from ..result import SynthesisResult

__all__ = ["Atlas", "map_to_exemplars", "pack_atlas", "synthesize_exemplars"]

#: Default padding: a pixel-fast 7x7 neighbourhood centred on an exemplar's
#: border pixel stays inside that exemplar's own (mirrored) content.
DEFAULT_PAD = 4


@dataclass
class Atlas:
    """Several exemplars packed into one image.

    Attributes
    ----------
    image : ndarray of float32, (H, W, C)
    mask : ndarray of bool, (H, W)
        True on padding (pixels that are not an exemplar's own), the
        ``exemplar_mask`` convention: never copy these.
    owner : ndarray of int32, (H, W)
        Index of the exemplar each atlas pixel belongs to.
    coords : ndarray of int32, (H, W, 2)
        The exemplar pixel each atlas pixel equals (its own position inside the
        exemplar, or the mirrored one on padding).
    offsets : list of (int, int)
        Atlas position of each exemplar's top-left pixel.
    shapes : list of (int, int)
        Each exemplar's (height, width).
    """

    image: np.ndarray
    mask: np.ndarray
    owner: np.ndarray
    coords: np.ndarray
    offsets: list
    shapes: list


def _mirror(i: np.ndarray, n: int) -> np.ndarray:
    # The index numpy.pad(mode="symmetric") reads at position i (any i).
    i = np.mod(i, 2 * n)
    return np.where(i < n, i, 2 * n - 1 - i)


def pack_atlas(exemplars, *, pad: int = DEFAULT_PAD, channel_axis: int | None = -1) -> Atlas:
    """Pack exemplars into one atlas, each surrounded by its own mirror padding.

    Cells are laid out on a grid of ``ceil(sqrt(n))`` columns, each row as tall
    as its tallest exemplar; a shorter or narrower exemplar's cell is filled
    with more of its mirror image, so the whole atlas is owned.

    Parameters
    ----------
    exemplars : sequence of array_like
        At least one image, all with the same number of channels.
    pad : int
        Padding around every exemplar in pixels (gaps between exemplars are
        ``2 * pad`` wide); 0 lays them side by side (what the failure detectors
        judge several exemplars' output against, :func:`synthesize_exemplars`).
    channel_axis : int or None

    Returns
    -------
    Atlas

    Examples
    --------
    >>> import numpy as np
    >>> a, b = np.zeros((8, 8)), np.ones((6, 10))
    >>> at = pack_atlas([a, b], pad=2)
    >>> at.image.shape, at.offsets, int(at.mask.sum()) == at.mask.size - 64 - 60
    ((12, 26, 1), [(2, 2), (2, 14)], True)
    """
    pad = check_int(pad, "pad", low=0)
    if isinstance(exemplars, np.ndarray) or not hasattr(exemplars, "__len__") or len(exemplars) == 0:
        raise ValueError("exemplars must be a non-empty sequence of images")
    imgs = [as_image(e, name=f"exemplar {i}", channel_axis=channel_axis)[0] for i, e in enumerate(exemplars)]
    chans = {im.shape[2] for im in imgs}
    if len(chans) != 1:
        raise ValueError(
            "all exemplars must have the same number of channels, got "
            + ", ".join(str(im.shape[2]) for im in imgs)
        )
    n = len(imgs)
    ncols = math.ceil(math.sqrt(n))
    rows = [list(range(i, min(i + ncols, n))) for i in range(0, n, ncols)]
    row_h = [max(imgs[i].shape[0] for i in r) + 2 * pad for r in rows]
    row_w = [sum(imgs[i].shape[1] + 2 * pad for i in r) for r in rows]
    H, W, C = sum(row_h), max(row_w), chans.pop()
    image = np.zeros((H, W, C), np.float32)
    owner = np.full((H, W), -1, np.int32)
    coords = np.zeros((H, W, 2), np.int32)
    mask = np.ones((H, W), bool)
    offsets, shapes = [None] * n, [None] * n
    y0 = 0
    for r, rh in zip(rows, row_h):
        x0 = 0
        for k, i in enumerate(r):
            h, w = imgs[i].shape[:2]
            cw = w + 2 * pad
            if k == len(r) - 1:
                cw = W - x0  # the last cell of a row takes the rest of the atlas width
            ry, rx = _mirror(np.arange(rh) - pad, h), _mirror(np.arange(cw) - pad, w)
            cell = (slice(y0, y0 + rh), slice(x0, x0 + cw))
            image[cell] = imgs[i][np.ix_(ry, rx)]
            owner[cell] = i
            coords[cell] = np.stack(np.meshgrid(ry, rx, indexing="ij"), axis=-1)
            mask[y0 + pad:y0 + pad + h, x0 + pad:x0 + pad + w] = False
            offsets[i], shapes[i] = (y0 + pad, x0 + pad), (h, w)
            x0 += cw
        y0 += rh
    return Atlas(image, mask, owner, coords, offsets, shapes)


def map_to_exemplars(source: np.ndarray, atlas: Atlas):
    """Atlas provenance -> (exemplar index, exemplar coordinates).

    Pixels with source ``-1`` (blended) stay ``-1`` in both.

    Returns
    -------
    source_exemplar : ndarray of int32, (H, W)
    source : ndarray of int32, (H, W, 2)
        Coordinates inside exemplar ``source_exemplar``.
    """
    src = np.asarray(source)
    ok = np.all(src >= 0, axis=-1)
    r, c = np.where(ok, src[..., 0], 0), np.where(ok, src[..., 1], 0)
    ex = np.where(ok, atlas.owner[r, c], -1).astype(np.int32)
    local = np.where(ok[..., None], atlas.coords[r, c], -1).astype(np.int32)
    return ex, local


def _accepts_exemplar_mask(method: str) -> bool:
    from ..spec import SPECS

    return method in SPECS and SPECS[method].exemplar_mask


def _accepts_groups(method: str) -> bool:
    from ..spec import SPECS

    return method in SPECS and any(p.name == "exemplar_groups" for p in SPECS[method].params)


def synthesize_exemplars(exemplars, size, *, method: str = "graphcut", pad: int = DEFAULT_PAD,
                         channel_axis: int | None = -1, **params) -> SynthesisResult:
    """One texture drawing from several exemplars.

    The exemplars are packed into an :class:`Atlas` and ``method`` runs once
    on it; its provenance is mapped back to the exemplars.

    Parameters
    ----------
    exemplars : sequence of array_like
        Two or more images (one works too) with equal channel counts, float in
        [0, 1] or uint8/uint16; sizes may differ.
    size : int or (int, int)
        Output (height, width).
    method : str
        One of :data:`synth.METHODS` (graph cut, quilting and pixel-fast are
        the methods this is tested with, and balance the exemplars' shares,
        see the module summary).
    pad : int
        Mirror padding around each exemplar in the atlas (see :func:`pack_atlas`).
    channel_axis : int or None
    **params
        Passed to the method (``seed``, ``patch``, ...). A user
        ``exemplar_mask`` is not supported here.

    Returns
    -------
    SynthesisResult
        ``image`` exactly ``exemplars[source_exemplar][source]`` at every
        sourced pixel; ``source`` holds coordinates *inside* exemplar
        ``source_exemplar[y, x]`` (``result.source_exemplar``, int32 (H, W);
        ``-1`` where blended); diagnostics gain ``exemplars`` (count),
        ``exemplar_shares`` (share of output pixels from each), ``atlas_shape``,
        ``exemplar_masked`` (whether the method honoured the padding mask) and
        ``padding_pixels`` (output pixels copied from padding; 0 when masked).
        ``seam_cost`` is that of the atlas run; the failure flags judge the output against
        the exemplars side by side (``pack_atlas(exemplars, pad=0)``), not the atlas.

    References
    ----------
    Kwatra et al. 2003 and the ``texture-synthesis`` crate (multiple example
    images); Lefebvre & Hoppe 2006 (texture atlases as exemplars).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> a, b = rng.random((24, 24, 3), dtype=np.float32), rng.random((24, 24, 3), dtype=np.float32)
    >>> r = synthesize_exemplars([a, b], (40, 40), method="graphcut", patch=12, refine=0)
    >>> r.source_exemplar.shape, sorted(set(r.source_exemplar.ravel().tolist())) <= [0, 1]
    ((40, 40), True)
    """
    from .. import detect, synthesize
    from .._finish import finish, start_references

    started = time.perf_counter()
    if "exemplar_mask" in params:
        raise ValueError("exemplar_mask is not supported with several exemplars (the padding is the mask)")
    imgs = [as_image(e, name=f"exemplar {i}", channel_axis=channel_axis) for i, e in enumerate(exemplars)]
    was_2d = all(w for _, w in imgs)
    atlas = pack_atlas([im for im, _ in imgs], pad=pad, channel_axis=-1)
    masked = _accepts_exemplar_mask(method)
    if method == "graphcut":
        params.setdefault("blend", "none")  # provenance into the atlas stays exact
    if masked:
        params["exemplar_mask"] = atlas.mask
    if _accepts_groups(method):
        # Each placement draws from one exemplar, the one whose share lags
        # (synth.steps.placement.ExemplarGroups): every view contributes.
        params.setdefault("exemplar_groups", np.where(atlas.mask, -1, atlas.owner).astype(np.int32))
    # The detectors judge the output against the exemplars side by side, not against the atlas:
    # its mirror padding, a content of its own, turned broken stone courses from four 128 px
    # views (benchmarks/bench_exemplars.py, stone_wall) into "garbage" for every method.
    views = pack_atlas([im for im, _ in imgs], pad=0, channel_axis=-1)
    references = start_references(views.image, parse_size(size), tileable=bool(params.get("tileable", False)),
                                  exemplar_tileable=False)
    with detect.detectors(False):
        res = synthesize(atlas.image, size, method=method, **params)
    src = np.asarray(res.source)
    ok = np.all(src >= 0, axis=-1)
    padding = int(atlas.mask[src[..., 0][ok], src[..., 1][ok]].sum())
    ex_idx, local = map_to_exemplars(src, atlas)
    counts = np.bincount(ex_idx[ex_idx >= 0], minlength=len(imgs))
    if detect.detectors_on():
        at = np.asarray(views.offsets, np.int32)[np.maximum(ex_idx, 0)]
        res.source = np.where(ok[..., None], local + at, -1).astype(np.int32)
        res = finish(res, views.image, started, progress=bool(params.get("progress", False)),
                     references=references)
    res.source = local
    res.source_exemplar = ex_idx
    if was_2d and res.image.ndim == 3:
        res.image = res.image[..., 0]
    res.params["exemplars"] = len(imgs)
    res.params["pad"] = int(pad)
    res.diagnostics.update(
        exemplars=len(imgs),
        exemplar_shares=[float(c) / max(int(ok.sum()), 1) for c in counts],
        atlas_shape=[int(atlas.image.shape[0]), int(atlas.image.shape[1])],
        exemplar_masked=bool(masked),
        padding_pixels=padding,
    )
    return res
