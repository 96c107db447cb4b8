"""Repeat a synthesis on another image: gather any map through a result's provenance.

Every method records, for each output pixel, the exemplar pixel it copied
(``result.source``). Any other image aligned with the exemplar pixel for pixel
(a normal, height or roughness map, a label map, a coordinate map) is
synthesized *the same way* by reading it at those coordinates: the Rust peer's
"repeat transform", here exact by construction because no pixel of the output
is invented.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from texcore.arrays import pixels_at

from ..result import SynthesisResult

__all__ = ["UNSOURCED", "apply_provenance", "sourced_coordinates"]

#: Accepted values of ``unsourced`` in :func:`apply_provenance`.
UNSOURCED = ("nearest", "error")


def _source_of(result) -> tuple[np.ndarray, np.ndarray | None]:
    if isinstance(result, SynthesisResult):
        return np.asarray(result.source), getattr(result, "source_exemplar", None)
    src = np.asarray(result)
    return src, None


def sourced_coordinates(source: np.ndarray, source_exemplar: np.ndarray | None = None):
    """Fill the unsourced pixels (``-1``) of a provenance map with a copy from the cut.

    Each unsourced pixel takes the copy of its nearest sourced pixel q (Euclidean
    distance; ties broken by scan order, so the result is deterministic),
    continued to it: ``source[q] + (p - q)``. Near a feathered seam the nearest
    sourced pixel lies on the same side of the seam, so this is the copy the
    cut chose there, before blending.

    Returns
    -------
    source : ndarray of int64, (H, W, 2)
        Coordinates, not yet clamped to the exemplar.
    source_exemplar : ndarray of int64 (H, W) or None
    """
    src = np.asarray(source).astype(np.int64)
    missing = np.any(src < 0, axis=-1)
    if not missing.any():
        return src, None if source_exemplar is None else np.asarray(source_exemplar, np.int64)
    if missing.all():
        raise ValueError("the provenance map has no sourced pixel at all (every source is -1)")
    from scipy import ndimage  # here: importing SciPy costs every CLI run ~25 MB of RSS

    _, (iy, ix) = ndimage.distance_transform_edt(missing, return_indices=True)
    yy, xx = np.mgrid[0:src.shape[0], 0:src.shape[1]]
    cont = src[iy, ix] + np.stack([yy - iy, xx - ix], axis=-1)
    out = np.where(missing[..., None], cont, src)
    ex_idx = None
    if source_exemplar is not None:
        se = np.asarray(source_exemplar, np.int64)
        ex_idx = np.where(missing, se[iy, ix], se)
    return out, ex_idx


def _check_map(m, shape, name):
    arr = np.asarray(m)
    if arr.ndim not in (2, 3) or arr.dtype == object:
        raise ValueError(f"{name} must be an (H, W) or (H, W, C) array, got shape {arr.shape}")
    if shape is not None and arr.shape[:2] != tuple(shape):
        raise ValueError(
            f"{name} is {arr.shape[1]}x{arr.shape[0]} but the provenance points into a "
            f"{shape[1]}x{shape[0]} exemplar; every map must have the exemplar's size"
        )
    return arr


def apply_provenance(result, other_map, *, unsourced: str = "nearest", exemplar_shape=None) -> np.ndarray:
    """Synthesize ``other_map`` exactly as ``result`` synthesized its exemplar.

    Output pixel ``(y, x)`` is ``other_map[result.source[y, x]]``: the pixel of
    the other map at the recorded source, bit for bit, in the other map's own
    dtype and channel count (uint8 and uint16 stay integer, any number of
    channels). With several exemplars (``result.source_exemplar`` set, see
    :func:`synth.compose.exemplars.synthesize_exemplars`) ``other_map`` is a sequence
    holding one map per exemplar.

    Parameters
    ----------
    result : SynthesisResult or ndarray of int, (H, W, 2)
        A result of any method, or its provenance map.
    other_map : ndarray (h, w) or (h, w, C), any dtype; or a sequence of them
        Aligned with the exemplar pixel for pixel (same height and width).
    unsourced : {"nearest", "error"}
        Pixels with source ``-1`` (blended, e.g. graph-cut ``feather``) have no
        single source. ``"nearest"`` (default) gives them the copy of the
        nearest sourced pixel continued to them (see
        :func:`sourced_coordinates`; clamped to the exemplar), i.e. the map as
        the cut left it before blending; ``"error"`` raises. To blend the other
        maps as well, synthesize them together as a material set
        (:func:`synth.compose.material.synthesize_material`).
    exemplar_shape : (int, int), optional
        Only with a bare provenance map: the exemplar size it points into
        (checked against ``other_map``; by default ``other_map``'s own size).

    Returns
    -------
    ndarray, (H, W) or (H, W, C)
        Same dtype and channel layout as ``other_map``.

    Raises
    ------
    ValueError
        A map of another size than the exemplar, a source outside the map,
        unsourced pixels with ``unsourced="error"``, or a missing map for an
        exemplar.

    References
    ----------
    Ashikhmin, "Synthesizing natural textures", I3D 2001 (coordinates as the
    synthesis state); the ``texture-synthesis`` crate's ``transform``.

    Examples
    --------
    >>> import numpy as np, synth
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> res = synth.graphcut(ex, (48, 48), patch=16, refine=0)
    >>> label = np.arange(32 * 32, dtype=np.uint16).reshape(32, 32)
    >>> out = synth.apply_provenance(res, label)
    >>> out.dtype, bool((out == label[res.source[..., 0], res.source[..., 1]]).all())
    (dtype('uint16'), True)
    """
    if unsourced not in UNSOURCED:
        raise ValueError(f"unsourced must be one of {', '.join(UNSOURCED)}, got {unsourced!r}")
    src, src_ex = _source_of(result)
    if src.ndim != 3 or src.shape[2] != 2 or not np.issubdtype(src.dtype, np.integer):
        raise ValueError(f"provenance must be an integer (H, W, 2) array, got {src.dtype} {src.shape}")
    if unsourced == "error" and np.any(src < 0):
        n = int(np.any(src < 0, axis=-1).sum())
        raise ValueError(f"{n} output pixel(s) were blended (source -1) and have no single source")
    coords, ex_idx = sourced_coordinates(src, src_ex)
    sourced = np.all(src >= 0, axis=-1)

    if ex_idx is None:
        if isinstance(other_map, Sequence) and not isinstance(other_map, np.ndarray):
            if len(other_map) != 1:
                raise ValueError(f"the result comes from one exemplar but {len(other_map)} maps were given")
            other_map = other_map[0]
        m = _check_map(other_map, exemplar_shape, "map")
        return _gather(m, coords, sourced)

    maps = list(other_map) if isinstance(other_map, Sequence) and not isinstance(other_map, np.ndarray) \
        else [other_map]
    n_ex = int(ex_idx.max()) + 1
    if len(maps) < n_ex:
        raise ValueError(f"the result draws from {n_ex} exemplars but {len(maps)} map(s) were given")
    maps = [_check_map(m, None, f"map {i}") for i, m in enumerate(maps)]
    tail = {(m.shape[2:], m.dtype) for m in maps}
    if len(tail) != 1:
        raise ValueError("the maps of several exemplars must share their channel count and dtype")
    first = maps[0]
    out = np.empty(src.shape[:2] + first.shape[2:], first.dtype)
    for i, m in enumerate(maps):
        sel = ex_idx == i
        if sel.any():
            out[sel] = _gather(m, coords[sel][None], sourced[sel][None])[0]
    return out


def _gather(m: np.ndarray, coords: np.ndarray, sourced: np.ndarray) -> np.ndarray:
    h, w = m.shape[:2]
    r, c = coords[..., 0], coords[..., 1]
    if sourced.any():
        rmax, cmax = int(r[sourced].max()), int(c[sourced].max())
        if rmax >= h or cmax >= w:
            raise ValueError(
                f"the provenance points outside a {w}x{h} map (up to row {rmax}, column {cmax}); "
                "every map must have the exemplar's size"
            )
    # Coordinates of copied pixels are inside the exemplar; only pixels filled
    # from a continued copy can step off it, and take its nearest pixel (as
    # synth.steps.seams does).
    return pixels_at(m, np.clip(r, 0, h - 1), np.clip(c, 0, w - 1))
