"""Input validation shared by every synthesis method.

Every public function validates at the top, with these helpers, so that bad input
raises a ``ValueError`` that says what is wrong before any work starts.
"""
from __future__ import annotations

import os
from numbers import Integral

import numpy as np

__all__ = [
    "as_image",
    "restore_layout",
    "parse_size",
    "check_odd_window",
    "check_memory",
    "make_rng",
    "MAX_SIDE",
]

#: Largest output side accepted at all (memory is checked separately).
MAX_SIDE = 1 << 15


def as_image(image, *, name: str = "exemplar", channel_axis: int | None = -1):
    """Return ``image`` as a C-contiguous float32 array of shape (H, W, C).

    Accepts 2-D grayscale (``channel_axis=None`` or a 2-D array), or 3-D arrays
    with the channels on ``channel_axis``. Integer input is scaled by its dtype's
    maximum (uint8 / 255, uint16 / 65535), bool to {0, 1}; other integer types
    raise (their range is ambiguous); floats must lie in [0, 1]. Non-contiguous
    views are copied.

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
        raise ValueError(f"{name} must be a numeric array, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise ValueError(f"{name} must be real, got dtype {arr.dtype}")
    was_2d = arr.ndim == 2 or channel_axis is None
    if channel_axis is None:
        if arr.ndim != 2:
            raise ValueError(
                f"{name} must be 2-D when channel_axis=None, got shape {arr.shape}"
            )
        arr = arr[..., None]
    elif arr.ndim == 2:
        arr = arr[..., None]
    elif arr.ndim == 3:
        arr = np.moveaxis(arr, channel_axis, -1)
    else:
        raise ValueError(
            f"{name} must be 2-D (H, W) or 3-D (H, W, C), got shape {arr.shape}"
        )
    if arr.size == 0 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape[:2]})")
    if arr.shape[2] > 16:
        raise ValueError(
            f"{name} has {arr.shape[2]} channels; expected at most 16 "
            "(is the channel axis right?)"
        )
    if arr.dtype == bool:
        out = arr.astype(np.float32)
    elif arr.dtype in (np.uint8, np.uint16):
        out = arr.astype(np.float32) / np.float32(np.iinfo(arr.dtype).max)
    elif np.issubdtype(arr.dtype, np.integer):
        # Other integer types have no agreed range (dividing an int64 by its
        # maximum would silently give a black image).
        raise ValueError(
            f"{name} has dtype {arr.dtype}; pass uint8 or uint16 images, or floats in [0, 1]"
        )
    else:
        out = arr.astype(np.float32, copy=False)
        if not np.isfinite(out).all():
            raise ValueError(f"{name} contains NaN or infinity")
        lo, hi = float(out.min()), float(out.max())
        if lo < -1e-6 or hi > 1 + 1e-6:
            raise ValueError(
                f"{name} values must lie in [0, 1] for float input, got [{lo:.4g}, {hi:.4g}]"
            )
        out = np.clip(out, 0.0, 1.0)
    return np.ascontiguousarray(out, dtype=np.float32), was_2d


def restore_layout(img: np.ndarray, was_2d: bool) -> np.ndarray:
    """Undo :func:`as_image`'s added channel axis for 2-D input."""
    return img[..., 0] if was_2d else img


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
        raise ValueError(
            f"{name} must be an int or a (height, width) pair of ints, got {size!r}"
        )
    if h < 1 or w < 1:
        raise ValueError(f"{name} must be at least 1x1, got height={h}, width={w}")
    if h > MAX_SIDE or w > MAX_SIDE:
        raise ValueError(
            f"{name} of height {h} and width {w} is absurd: each side must be at most {MAX_SIDE} pixels"
        )
    return h, w


def check_odd_window(window, *, limit: int | None = None, name: str = "window") -> int:
    """Validate an odd window side, at most ``limit`` when given."""
    if not isinstance(window, Integral) or isinstance(window, bool):
        raise ValueError(f"{name} must be an odd int, got {window!r}")
    window = int(window)
    if window < 1 or window % 2 == 0:
        raise ValueError(f"{name} must be an odd int >= 1, got {window}")
    if limit is not None and window > limit:
        raise ValueError(f"{name}={window} is larger than the exemplar allows ({limit})")
    return window


def _available_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 << 30


def check_memory(nbytes: int, *, what: str, allow_large: bool = False) -> None:
    """Refuse work that would need more than half of the free memory.

    Parameters
    ----------
    nbytes : int
        Estimated peak bytes of the work.
    what : str
        Description used in the message, e.g. ``"a 20000x20000 graph-cut output"``.
    allow_large : bool
        Skip the check (the caller takes the risk).
    """
    if allow_large:
        return
    avail = _available_memory()
    if nbytes > avail // 2:
        raise ValueError(
            f"{what} would need about {nbytes / 2**30:.1f} GiB of memory, "
            f"more than half of the {avail / 2**30:.1f} GiB free; "
            "use a smaller size or allow_large=True (--allow-large)"
        )


def make_rng(seed) -> np.random.Generator:
    """A NumPy Generator from an int seed, None, or an existing Generator."""
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is not None and (not isinstance(seed, Integral) or isinstance(seed, bool) or seed < 0):
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return np.random.default_rng(seed)
