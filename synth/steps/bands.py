"""Whole-output provenance passes computed a band of rows at a time.

The passes over a provenance map (seam costs, copy breaks, seam residuals,
seam visibility) read each pixel with its right and lower neighbours only.
Run on the whole output at once, their int64 coordinates and per-channel
lookups cost 100-200 bytes per output pixel in temporaries, several times the
output itself (about 3 GB for one pass over a 4096x4096 colour output). Run on
bands of rows, each with the row below it (row 0 below the last row when the
output wraps), the temporaries are those of one band, ``BAND_PIXELS`` pixels,
whatever the output size, and every value is computed from the same pixels
by the same element-wise operations, so the result is bit-identical.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np

__all__ = ["BAND_PIXELS", "row_bands", "with_next_row", "banded"]

#: Pixels per band: temporaries of about 10 MB for a pass needing 150 B/px,
#: and few enough bands that the per-band overhead stays under a percent.
BAND_PIXELS = 1 << 16


def row_bands(H: int, W: int, pixels: int | None = None) -> Iterator[tuple[int, int]]:
    """``(y0, y1)`` row ranges of about ``pixels`` (default :data:`BAND_PIXELS`) pixels covering ``[0, H)``.

    Examples
    --------
    >>> list(row_bands(5, 40000))
    [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]
    >>> list(row_bands(300, 256))
    [(0, 256), (256, 300)]
    """
    rows = max(1, int(BAND_PIXELS if pixels is None else pixels) // max(1, int(W)))
    for y0 in range(0, H, rows):
        yield y0, min(H, y0 + rows)


def with_next_row(a: np.ndarray, y0: int, y1: int, tileable: bool) -> np.ndarray:
    """Rows ``y0:y1`` of ``a`` and the row below them: row 0 below the last row
    when ``tileable``, none below it otherwise.

    Examples
    --------
    >>> a = np.arange(4)[:, None]
    >>> with_next_row(a, 1, 3, False).ravel().tolist(), with_next_row(a, 2, 4, True).ravel().tolist()
    ([1, 2, 3], [2, 3, 0])
    """
    H = a.shape[0]
    if y1 < H:
        return a[y0:y1 + 1]
    if tileable:
        return np.concatenate([a[y0:H], a[:1]])
    return a[y0:H]


def banded(fn: Callable[..., np.ndarray], source: np.ndarray, *, tileable: bool, out: np.ndarray,
           pixels: int | None = None, **kwargs) -> np.ndarray:
    """``out = fn(source, tileable=tileable, **kwargs)``, one band of rows at a time.

    ``fn`` maps an (h, W, ...) provenance map to an (h, W, ...) array whose row
    ``y`` depends on rows ``y`` and ``y + 1`` only (wrapping when
    ``tileable``), as :func:`synth.steps.seams.seam_costs_from_source` and
    :func:`synth.steps.seams.copy_breaks` do. Each band is passed with the row below
    it; the extra row's own result (whose lower neighbour is wrong) is dropped.

    Examples
    --------
    >>> from synth.steps.seams import copy_breaks
    >>> src = np.random.default_rng(0).integers(0, 3, (7, 5, 2))
    >>> out = banded(copy_breaks, src, tileable=True, out=np.empty((7, 5, 2), bool), pixels=10)
    >>> bool((out == copy_breaks(src, tileable=True)).all())
    True
    """
    H, W = source.shape[:2]
    for y0, y1 in row_bands(H, W, pixels):
        out[y0:y1] = fn(with_next_row(source, y0, y1, tileable), tileable=tileable, **kwargs)[:y1 - y0]
    return out
