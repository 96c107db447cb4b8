"""Image arrays as every package sees them: float32 (H, W, C) in [0, 1], and back.

Public functions coerce their image arguments with :func:`as_image` at the top,
so bad input raises a :class:`~texcore.params.ParameterError` that says what is
wrong before any work starts, and hand results back with :func:`restore_layout`
in the caller's layout (2-D in, 2-D out; channels on the caller's axis, as
scikit-image does).
"""
from __future__ import annotations

from numbers import Integral

import numpy as np

from .params import ParameterError

__all__ = [
    "as_image",
    "restore_layout",
    "parse_size",
    "channel_norm",
    "pixels_at",
    "MAX_SIDE",
]

#: Largest output side accepted at all (memory is checked separately).
MAX_SIDE = 1 << 15


def as_image(image, *, name: str = "exemplar", channel_axis: int | None = -1,
             check_range: bool = True):
    """Return ``image`` as a C-contiguous float32 array of shape (H, W, C).

    Accepts 2-D grayscale (``channel_axis=None`` or a 2-D array), or 3-D arrays
    with the channels on ``channel_axis``. Integer input is scaled by its dtype's
    maximum (uint8 / 255, uint16 / 65535), bool to {0, 1}; other integer types
    raise (their range is ambiguous); floats must lie in [0, 1]. Non-contiguous
    views are copied; a C-contiguous float32 array in [0, 1] is returned as a
    read-only view of itself, not copied. ``check_range=False`` accepts any float values and any
    integer type (scaled by its maximum) for data that is not a colour image
    (height fields, normal maps), and any channel count.

    Returns
    -------
    img : ndarray of float32, shape (H, W, C)
    was_2d : bool
        True when the input had no channel axis, so results can be returned 2-D.

    Raises
    ------
    ValueError
        Empty image, wrong number of dimensions, non-finite or out-of-range values.
    """
    arr = np.asarray(image)
    if arr.dtype == object or not (
        np.issubdtype(arr.dtype, np.number) or arr.dtype == bool
    ):
        raise ParameterError(name, f"{{{name}}} must be a numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise ParameterError(name, f"{{{name}}} must be real, got dtype {arr.dtype}")
    was_2d = arr.ndim == 2 or channel_axis is None
    if channel_axis is None:
        if arr.ndim != 2:
            raise ParameterError(
                name, f"{{{name}}} must be 2-D when channel_axis=None, got shape {arr.shape}"
            )
        arr = arr[..., None]
    elif arr.ndim == 2:
        arr = arr[..., None]
    elif arr.ndim == 3:
        arr = np.moveaxis(arr, channel_axis, -1)
    else:
        raise ParameterError(
            name, f"{{{name}}} must be 2-D (H, W) or 3-D (H, W, C), got shape {arr.shape}"
        )
    if arr.size == 0 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ParameterError(name, f"{{{name}}} is empty (shape {arr.shape[:2]})")
    if arr.shape[2] > 16 and check_range:
        raise ParameterError(
            name, f"{{{name}}} has {arr.shape[2]} channels; expected at most 16 "
            "(is the channel axis right?)"
        )
    if arr.dtype == bool:
        out = arr.astype(np.float32)
    elif arr.dtype in (np.uint8, np.uint16):
        out = arr.astype(np.float32) / np.float32(np.iinfo(arr.dtype).max)
    elif np.issubdtype(arr.dtype, np.integer) and not check_range:
        out = arr.astype(np.float32) / np.float32(np.iinfo(arr.dtype).max)
    elif np.issubdtype(arr.dtype, np.integer):
        # Other integer types have no agreed range (dividing an int64 by its
        # maximum would silently give a black image).
        raise ParameterError(
            name, f"{{{name}}} has dtype {arr.dtype}; pass uint8 or uint16 images, or floats in [0, 1]"
        )
    elif not check_range:
        out = arr.astype(np.float32, copy=False)
    else:
        out = arr.astype(np.float32, copy=False)
        if not np.isfinite(out).all():
            raise ParameterError(name, f"{{{name}}} contains NaN or infinity")
        lo, hi = float(out.min()), float(out.max())
        if lo < -1e-6 or hi > 1 + 1e-6:
            raise ParameterError(
                name, f"{{{name}}} values must lie in [0, 1] for float input, got [{lo:.4g}, {hi:.4g}]"
            )
        if lo < 0 or hi > 1:
            out = np.clip(out, 0.0, 1.0)
    out = np.ascontiguousarray(out, dtype=np.float32)
    if check_range and np.may_share_memory(out, image):
        # The caller's own float32 array, not a copy (a 1024 px RGB exemplar is 12 MB,
        # and a synthesis validates it again in its detectors): read-only, so that
        # no method writes into the caller's data through it.
        out = out.view()
        out.flags.writeable = False
    return out, was_2d


def restore_layout(img: np.ndarray, was_2d: bool, channel_axis: int | None = -1) -> np.ndarray:
    """Undo :func:`as_image`: drop the added channel axis of 2-D input, or move the
    channels back to ``channel_axis``.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.zeros((3, 5, 7), np.uint8)          # channels first
    >>> img, was_2d = as_image(x, channel_axis=0)
    >>> img.shape, restore_layout(img, was_2d, channel_axis=0).shape
    ((5, 7, 3), (3, 5, 7))
    """
    if was_2d:
        return img[..., 0]
    if channel_axis is None or channel_axis in (-1, 2):
        return img
    return np.moveaxis(img, -1, channel_axis)


def channel_norm(a: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last (channel) axis: ``np.linalg.norm(a, axis=-1)``.

    A running sum of the squared channels, as NumPy's reduction takes it over fewer than 8
    terms, so the same values bit for bit, without its strided reduction over a short axis
    (10x the time for RGB). Eight channels or more are left to NumPy (pairwise sums).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.random.default_rng(0).random((4, 5, 3), dtype=np.float32)
    >>> bool(np.array_equal(channel_norm(x), np.linalg.norm(x, axis=-1)))
    True
    """
    a = np.asarray(a)
    if a.shape[-1] >= 8 or not np.issubdtype(a.dtype, np.floating):
        return np.linalg.norm(a, axis=-1)
    total = np.square(a[..., 0])
    for c in range(1, a.shape[-1]):
        total += np.square(a[..., c])
    return np.sqrt(total, out=total)


def parse_size(size, *, name: str = "size") -> tuple[int, int]:
    """Normalise an output size to ``(height, width)``.

    ``size`` is an int (square) or a pair ``(height, width)``, as a NumPy shape.
    """
    def is_int(x):
        return isinstance(x, Integral) and not isinstance(x, bool)

    if is_int(size):
        h = w = int(size)
    elif isinstance(size, (tuple, list, np.ndarray)) and len(size) == 2 and all(
        is_int(s) for s in size
    ):
        h, w = (int(s) for s in size)
    else:
        raise ParameterError(
            name, f"{{{name}}} must be an int or a (height, width) pair of ints, got {size!r}"
        )
    if h < 1 or w < 1:
        raise ParameterError(name, f"{{{name}}} must be at least 1x1, got height={h}, width={w}")
    if h > MAX_SIDE or w > MAX_SIDE:
        raise ParameterError(
            name, f"{{{name}}} of height {h} and width {w} is absurd: each side must be at most {MAX_SIDE} pixels"
        )
    return h, w


def pixels_at(image: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``image[rows, cols]`` for in-range integer coordinates of any (equal) shape.

    The same values, gathered as one ``np.take`` of flat indices: NumPy's
    indexing with two arrays copies pixel by pixel, 4-5x slower for a 3-channel
    image (a 2048 px output's pixels at their sources: 142 against 31 ms).
    Coordinates must lie in the image (no negative wrap-around).

    Examples
    --------
    >>> img = np.arange(24, dtype=np.float32).reshape(2, 4, 3)
    >>> rows, cols = np.array([[1, 0]]), np.array([[3, 2]])
    >>> bool(np.array_equal(pixels_at(img, rows, cols), img[rows, cols]))
    True
    """
    if not image.flags.c_contiguous:
        return image[rows, cols]
    h, w = image.shape[:2]
    idx = np.asarray(rows, np.intp) * w
    idx += cols
    return np.take(image.reshape((h * w,) + image.shape[2:]), idx, axis=0)
