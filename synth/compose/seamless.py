"""Make an existing photo tile: rebuild a band along its wrap borders.

The photo is rolled by half its size, so its left/right and top/bottom wrap
borders become a cross through the middle, and the rolled image's own borders
are interior lines of the photo (they continue across the wrap). The cross band
is then filled as a hole from the rest of the photo by a *tileable* hole-filling
synthesis (toroidal neighbourhoods: the cross's arms run off the rolled image's
edges and must continue across them), and the result is rolled back. Pixels
outside the band are the photo's own, bit for bit; the wrap borders now run
through synthesized texture that joins both sides.
"""
from __future__ import annotations

import time
from numbers import Integral

import numpy as np

from texcore.arrays import as_image, restore_layout
from texcore.params import InputWarning, ParameterError, clamp_to_data, warn
from texcore.seeds import seed_record

from .._method import check_pixel_mask
from ..metrics import wrap_seam_ratio
from ..result import SynthesisResult
from ..steps.period import find_lattice
from ..steps.seams import seam_costs_from_source

__all__ = ["check_band", "make_tileable", "seamless_band_mask"]

#: Methods that can fill a hole toroidally, by the name of :data:`synth.METHODS`.
SEAMLESS_METHODS = ("pixel-fast", "quilting", "efros-leung", "graphcut")


def _check_whole_periods(img: np.ndarray) -> None:
    """A regular photo (brick courses, blocks) that holds no whole number of its periods cannot keep
    them across its wrap, whatever fills the band: one :class:`InputWarning` naming the largest crop
    that can (the methods keep the period in the band only where the photo holds whole periods)."""
    lattice = find_lattice(img)
    if lattice is None or lattice.b2 is None:
        return
    H, W = img.shape[:2]
    if lattice.wraps(H, W):
        return
    h, w = lattice.whole_length(H, 0, at_most=True), lattice.whole_length(W, 1, at_most=True)
    hint = f"a crop to {w}x{h} can" if h and w else "no crop of it can"
    warn(InputWarning("image", f"the {W}x{H} photo holds no whole number of its periods: the band cannot keep "
                               f"its courses across the wrap; {hint}"))


def check_band(band, shape) -> int:
    """The band width, validated against the image ``shape`` (H, W).

    ``None`` picks ``max(2, min(H, W) // 8)``. The band must be an int in
    ``1 .. min(H, W) // 2`` (at least half of every row and column stays the
    photo's own).
    """
    limit = min(shape[:2]) // 2
    if band is None:
        return max(1, min(limit, max(2, min(shape[:2]) // 8)))
    if not isinstance(band, Integral) or isinstance(band, bool):
        raise ParameterError("band", f"{{band}} must be an int, got {band!r}")
    band = int(band)
    if band < 1:
        raise ParameterError("band", f"{{band}} must be at least 1 pixel, got {band}")
    # The one rule (texcore.params): valid, but wider than the image allows -> clamped.
    return clamp_to_data("band", band, max(1, limit), f"half the {shape[1]}x{shape[0]} image")


def seamless_band_mask(shape, band: int) -> np.ndarray:
    """(H, W) bool: the pixels within the band across the wrap borders, in the
    photo's own coordinates: the last ``ceil(band / 2)`` and first
    ``floor(band / 2)`` rows, and likewise columns.

    Examples
    --------
    >>> seamless_band_mask((6, 6), 2).astype(int)[0].tolist()
    [1, 1, 1, 1, 1, 1]
    >>> seamless_band_mask((6, 6), 2).astype(int)[2].tolist()
    [1, 0, 0, 0, 0, 1]
    """
    H, W = shape[:2]
    a = (band + 1) // 2
    rows = (np.arange(H) >= H - a) | (np.arange(H) < band - a)
    cols = (np.arange(W) >= W - a) | (np.arange(W) < band - a)
    return rows[:, None] | cols[None, :]


def make_tileable(
    image,
    band: int | None = None,
    *,
    method: str = "pixel-fast",
    seed=0,
    exemplar_mask=None,
    channel_axis: int | None = -1,
    progress: bool = False,
    **params,
) -> SynthesisResult:
    """Keep a photo and rebuild a band along its wrap borders so that it tiles.

    Parameters
    ----------
    image : array_like, (H, W) or (H, W, C)
        The photo (float in [0, 1], or integers scaled by their range).
    band : int, optional
        Width of the rebuilt band across each wrap border, in pixels:
        ``ceil(band / 2)`` pixels next to one border and ``floor(band / 2)`` next
        to the opposite one (:func:`seamless_band_mask`). 1 to ``min(H, W) // 2``;
        default ``max(2, min(H, W) // 8)``.
    method : str
        Hole-filling method: ``"pixel-fast"`` (default), ``"quilting"``,
        ``"graphcut"`` or ``"efros-leung"`` (slow).
    seed : int or numpy.random.Generator
        Same input, parameters and seed give the same bytes.
    exemplar_mask : array_like of bool, (H, W), optional
        Pixels of the photo never to copy into the band.
    channel_axis : int or None
        Axis of the channels (None: 2-D grayscale).
    progress : bool
        Progress bar on stderr.
    **params
        Passed to the method (e.g. ``block`` for quilting).

    Returns
    -------
    SynthesisResult
        ``method="seamless-<method>"``; ``image`` has the photo's size and equals
        it outside the band; ``source`` gives, for every pixel, the photo pixel
        copied there (outside the band: itself). Diagnostics: ``band``,
        ``band_fraction``, ``wrap_seam_before`` and ``wrap_seam_after``
        (:func:`synth.metrics.wrap_seam_ratio`), and the fill's own diagnostics
        under ``fill``; ``flags`` are the fill's, ``failure_scores`` its scores.

    Raises
    ------
    ValueError
        Bad image, band < 1 or wider than half the image, unknown method, or the
        method's own errors (e.g. a block too large for the image).

    References
    ----------
    Efros, Leung. Texture Synthesis by Non-parametric Sampling. ICCV 1999 (hole
    filling); Lefebvre, Hoppe. Parallel Controllable Texture Synthesis. SIGGRAPH
    2005 (toroidal synthesis).

    Examples
    --------
    >>> import numpy as np
    >>> photo = np.random.default_rng(0).random((64, 64), dtype=np.float32)
    >>> res = make_tileable(photo, band=8)
    >>> keep = ~seamless_band_mask(photo.shape, 8)
    >>> res.image.shape, bool((res.image[keep] == photo[keep]).all())
    ((64, 64), True)
    """
    import synth

    t0 = time.perf_counter()
    img, was_2d = as_image(image, name="image", channel_axis=channel_axis)
    H, W = img.shape[:2]
    band = check_band(band, (H, W))
    if method not in synth.SPECS:
        raise ParameterError("method", f"unknown {{method}} {method!r}; choose one of "
                             f"{', '.join(synth.METHODS)}")
    if not synth.SPECS[method].mask:
        with_mask = ", ".join(m for m in synth.METHODS if synth.SPECS[m].mask)
        raise ParameterError("method", f"{{method}} {method!r} cannot fill holes; use {with_mask}")
    fn = synth.method_function(method)
    hide = None if exemplar_mask is None else check_pixel_mask(exemplar_mask, (H, W), "exemplar_mask")
    hole = seamless_band_mask((H, W), band)
    sh, sw = H // 2, W // 2
    if params.get("period", True):
        _check_whole_periods(img)

    def roll(a):
        return np.roll(a, (sh, sw), axis=(0, 1))

    kw = dict(params)
    if hide is not None and hide.any():
        kw["exemplar_mask"] = roll(hide)
    fill = fn(roll(img), None, mask=roll(hole), tileable=True, seed=seed, progress=progress, **kw)
    out = np.roll(np.asarray(fill.image).reshape(H, W, -1), (-sh, -sw), axis=(0, 1))
    src = np.roll(fill.source, (-sh, -sw), axis=(0, 1))
    src = np.where(src < 0, -1,  # blended pixels have no source
                   np.stack([(src[..., 0] - sh) % H, (src[..., 1] - sw) % W], axis=-1)).astype(np.int32)
    out = np.ascontiguousarray(out, dtype=np.float32)
    # The fill's own seam costs describe its cut (before any blend, whose pixels
    # have no source); the fill wraps, so they roll back like its pixels.
    seam = (np.roll(fill.seam_cost, (-sh, -sw), axis=(0, 1)) if fill.seam_cost is not None
            else seam_costs_from_source(src, img, tileable=True))
    result = SynthesisResult(
        image=restore_layout(out, was_2d),
        source=np.ascontiguousarray(src),
        method=f"seamless-{method}",
        params=dict(band=band, method=method, seed=seed_record(seed),
                    exemplar_mask=hide is not None, **{k: v for k, v in params.items()
                                                       if isinstance(v, (int, float, str, bool))}),
        diagnostics=dict(
            band=band,
            band_fraction=float(hole.mean()),
            wrap_seam_before=wrap_seam_ratio(img)["ratio"],
            wrap_seam_after=wrap_seam_ratio(out)["ratio"],
            seam_cost=float(seam.sum()),
            fill=dict(fill.diagnostics),
            # What the flags (the fill's) were raised from, where every result keeps it.
            failure_scores=fill.diagnostics.get("failure_scores"),
        ),
        seam_cost=seam,
        flags=dict(fill.flags),
        elapsed=time.perf_counter() - t0,
    )
    return result
