"""Pixel-fast's compact tables: float vectors stored as int8 codes with one scale
per column (scalar quantization), a quarter of float32's bytes."""
from __future__ import annotations

import cv2
import numpy as np


def as_float32(a: np.ndarray) -> np.ndarray:
    """``a`` in float32, converted exactly by OpenCV (SIMD; NumPy's ``astype`` is
    ten times slower on such rows, a tenth of a correction pass)."""
    if a.dtype == np.float32:
        return a
    if a.size == 0:
        return a.astype(np.float32)
    rows = np.ascontiguousarray(a).reshape(-1, a.shape[-1])
    return cv2.multiply(rows, 1.0, dtype=cv2.CV_32F).reshape(a.shape)


class Codes:
    """An (n, d) table of float rows kept as int8 codes, ``value = code * scale``
    per column (``scale``: (d,) float32; a column's values beyond
    ``127 * scale`` are clipped to it).

    A column's step is ``scale``, so a value's rounding error is at most
    ``scale / 2``: with the scale at 1/127 of twice a column's largest sampled
    magnitude, about 1/60 of its standard deviation for Gaussian-like columns,
    far below the variance the PCA truncation already drops.

    Examples
    --------
    >>> import numpy as np
    >>> c = Codes(3, 2, np.array([0.5, 0.1], np.float32))
    >>> c.put(0, np.array([[1.0, 0.26], [-1.2, 0.0], [200.0, -0.26]], np.float32))
    >>> [[round(float(v), 4) for v in r] for r in c.rows(np.array([0, 2]))]  # 200: clipped
    [[1.0, 0.3], [63.5, -0.3]]
    """

    def __init__(self, n: int, d: int, scale: np.ndarray):
        self.q = np.empty((n, d), np.int8)
        self.scale = np.ascontiguousarray(scale, np.float32)
        self._inv = (1.0 / self.scale).astype(np.float32)
        self._tiled = None

    def __len__(self) -> int:
        return len(self.q)

    @property
    def shape(self) -> tuple[int, int]:
        return self.q.shape

    def put(self, r0: int, rows: np.ndarray) -> None:
        """Rows ``r0 .. r0 + len(rows)`` from float ``rows`` (rounded to nearest)."""
        v = rows * self._inv
        np.clip(v, -127, 127, out=v)
        self.q[r0:r0 + len(rows)] = np.rint(v, out=v)

    def codes(self, idx, dims: int | None = None) -> np.ndarray:
        """The codes of rows ``idx`` (any index shape; rows keep the last axis), of
        their first ``dims`` columns (default all), in float32 (exact) and not yet
        scaled: a product with them can take the scales into its other factor."""
        return as_float32(np.take(self.q[:, :dims], idx, axis=0))

    def rows(self, idx, dims: int | None = None) -> np.ndarray:
        """The float32 values of rows ``idx`` (as :meth:`codes`, times the scales)."""
        raw = np.take(self.q[:, :dims], idx, axis=0)
        flat = np.ascontiguousarray(raw).reshape(-1, raw.shape[-1])
        if flat.size == 0:
            return raw.astype(np.float32)
        # Converted and scaled in one OpenCV pass against a block of repeated
        # scales (NumPy's multiply broadcasting a 24-long row costs four times as
        # much). Threads may share the block: it is only ever replaced, whole.
        tiled = self._tiled
        if tiled is None or len(tiled) < len(flat) or tiled.shape[1] != flat.shape[1]:
            shape = (max(len(flat), 1 << 12), flat.shape[1])
            tiled = self._tiled = np.ascontiguousarray(np.broadcast_to(self.scale[:dims], shape))
        return cv2.multiply(flat, tiled[:len(flat)], dtype=cv2.CV_32F).reshape(raw.shape)


def table_rows(table, idx, dims: int | None = None) -> np.ndarray:
    """Rows ``idx`` (first ``dims`` columns) of a float table or of :class:`Codes`, in float32."""
    if isinstance(table, Codes):
        return table.rows(idx, dims)
    return as_float32(np.take(table[:, :dims], idx, axis=0))


def quantized(a: np.ndarray, *, chunk: int = 1 << 16) -> Codes:
    """``a`` ((n, d) or (h, w, d) float) as :class:`Codes` with each column's scale
    at its largest magnitude / 127 (the values are all at hand, so none clips),
    converted ``chunk`` rows at a time (no full-size float temporary)."""
    flat = a.reshape(-1, a.shape[-1])
    peak = np.zeros(flat.shape[1], np.float32)
    for r0 in range(0, len(flat), chunk):
        np.maximum(peak, np.abs(flat[r0:r0 + chunk]).max(axis=0), out=peak)
    codes = Codes(len(flat), flat.shape[1], np.maximum(peak, 1e-30) / 127)
    for r0 in range(0, len(flat), chunk):
        codes.put(r0, np.asarray(flat[r0:r0 + chunk], np.float32))
    return codes
