"""Exemplar masks and hole filling for image quilting.

* *Exemplar masks*: a block holding a hidden pixel is never a candidate
  (:func:`fit_block` gives the valid block positions).
* *Hole filling* (the image is its own exemplar): blocks lie on a grid over the
  hole's bounding box plus one overlap of known context (:func:`hole_positions`;
  the whole image, toroidally, for tileable output), blocks without a hole pixel
  are skipped, each block is matched against the known and already filled
  pixels of its window (:func:`hole_canvas`), candidates are the blocks lying
  wholly in the known pixels, and only hole pixels take the new block, the
  minimum-error cut kept off the known pixels (:func:`hole_cut`).
"""
from __future__ import annotations

import math

import numpy as np

from texcore.params import ParameterError

from .boundary_cut import boundary_mask
from ...steps.masks import valid_sources, valid_windows

__all__ = ["fit_block", "hole_canvas", "hole_cut", "hole_positions"]

#: Cut cost added at known pixels: far above any real error sum (at most 16
#: channels x 4 strips x block side), a power of two so it is removed exactly.
_KNOWN_COST = 2.0 ** 24


def fit_block(job, block: int, overlap: int, auto_block: bool, auto_overlap: bool,
              exemplar_tileable: bool):
    """(block, overlap, valid positions) with a block that fits the pixels that may be
    copied; the default block shrinks by 3/4 steps (down to 4) until one does."""
    h, w = job.exemplar.shape[:2]
    valid = valid_sources((h, w), job.mask, job.exemplar_mask)
    first = block
    while True:
        pos = valid_windows(valid, block, wrap=exemplar_tileable)
        if pos.any():
            if block < first and not auto_overlap:
                from .core import clamp_overlap  # noqa: PLC0415 (core imports this module)

                overlap = clamp_overlap(job, overlap, block)
            return block, overlap, pos
        if not auto_block or block <= 4:
            where = ("the known pixels outside the {exemplar_mask}"
                     if job.mask is not None and job.exemplar_mask is not None
                     else "the known pixels" if job.mask is not None
                     else "the pixels the {exemplar_mask} leaves")
            raise ParameterError(
                "block", f"no {block}x{block} block lies wholly in {where}; use a smaller {{block}}")
        block = max(4, block * 3 // 4)
        if auto_overlap:
            overlap = max(1, block // 6)


def hole_canvas(ex, known):
    """Canvas, provenance and filled map of hole filling: known pixels are themselves.

    Written into the arrays returned (a float64 canvas and int64 coordinate grids were
    64 MB of transients at 1024 px, a fill's peak)."""
    H, W = known.shape
    out = np.zeros(ex.shape, np.float32)
    np.copyto(out, ex, where=known[..., None])
    src = np.empty((H, W, 2), np.int32)
    src[..., 0] = np.arange(H, dtype=np.int32)[:, None]
    src[..., 1] = np.arange(W, dtype=np.int32)[None, :]
    return out, src, known.copy()


def hole_cut(e, free, widths):
    """Boundary cut of a hole-filling block, kept off the known pixels.

    A pixel on a cut takes the new block, which a known pixel cannot, so known
    pixels cost ``_KNOWN_COST`` and the cut runs through hole pixels wherever a
    strip has any; the returned cost leaves that surcharge out.
    """
    cost = np.where(free, e, e + _KNOWN_COST)
    new, total = boundary_mask(cost, **widths)
    return new, math.fmod(total, _KNOWN_COST)


def _axis_positions(lo: int, hi: int, extent: int, block: int, step: int) -> list[int]:
    lo = max(0, lo - (block - step))
    hi = min(extent, hi + (block - step))
    n = 1 if hi - lo <= block else math.ceil((hi - lo - block) / step) + 1
    return sorted({min(lo + i * step, extent - block) for i in range(n)})


def hole_positions(hole: np.ndarray, block: int, step: int):
    """Block origins (rows, columns) covering the hole's bounding box plus one
    overlap of known context on each side, clipped to the image."""
    H, W = hole.shape
    rows, cols = np.flatnonzero(hole.any(axis=1)), np.flatnonzero(hole.any(axis=0))
    if not len(rows):
        return [0], [0]
    return (_axis_positions(int(rows[0]), int(rows[-1]) + 1, H, block, step),
            _axis_positions(int(cols[0]), int(cols[-1]) + 1, W, block, step))
