"""Material sets: colour, normal, height, roughness ... synthesized as one.

A material is several maps aligned pixel for pixel. Synthesizing each map on
its own would break the alignment; here the method runs once, on a *weighted
stack* of the maps (their channels side by side, map ``i`` scaled by
``sqrt(w_i / max w)``, so a squared-difference matching cost weighs it by
``w_i``), and every map is then read through the one provenance
(:func:`synth.compose.provenance.apply_provenance`): each output pixel of every map is
that map's pixel at the recorded source, bit for bit, in the map's own dtype.

Blended pixels (``source == -1``: graph-cut ``feather`` and other seam
blending) get the blended value of the stack with the weight undone, for every
map in the stack; maps with weight 0 take no part in matching and are not in
the stack, so they are copied from the cut there (see
:func:`synth.compose.provenance.sourced_coordinates`). A blended normal map is
renormalised: ``n = 2 rgb - 1``, ``n / |n|``, re-encoded ``(n + 1) / 2``.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Real

import numpy as np

from texcore.arrays import as_image
from .provenance import apply_provenance
from ..result import SynthesisResult
from ..spec import SPECS

__all__ = [
    "MAX_STACK_CHANNELS",
    "MaterialResult",
    "check_weights",
    "material_stack",
    "renormalize_normals",
    "synthesize_material",
]

#: The methods accept 1..16 channels; the stack must fit.
MAX_STACK_CHANNELS = 16


@dataclass
class MaterialResult:
    """A synthesized material set.

    Attributes
    ----------
    maps : dict of str to ndarray
        The synthesized maps, in the input's order, dtypes and layouts.
    result : SynthesisResult
        The run on the weighted stack (its ``image`` is the stack); its
        ``source`` (and ``source_exemplar``) is every map's provenance.
    weights : dict of str to float
        The weights used (all maps, zeros included).
    normal_maps : list of str
        Maps treated as normal maps (renormalised where blended).
    """

    maps: dict
    result: SynthesisResult
    weights: dict = field(default_factory=dict)
    normal_maps: list = field(default_factory=list)


def check_weights(names: Sequence[str], weights: Mapping[str, float] | None, primary: str) -> dict:
    """Weights for every map: the given ones; the primary 1 and the rest 0 unless given.

    Raises
    ------
    ValueError
        A weight for an unknown map, a negative or non-finite weight, or all
        weights zero.
    """
    out = {n: 0.0 for n in names}
    out[primary] = 1.0
    for name, w in dict(weights or {}).items():
        if name not in out:
            raise ValueError(f"weight for {name!r}, which is not a map of the set ({', '.join(names)})")
        if not isinstance(w, Real) or isinstance(w, bool) or not math.isfinite(w) or w < 0:
            raise ValueError(f"weight of {name!r} must be a finite number >= 0, got {w!r}")
        out[name] = float(w)
    if not any(w > 0 for w in out.values()):
        raise ValueError("all weights are zero; at least one map must take part in matching")
    return out


def _layers(value):
    # One map per exemplar: a list or tuple of arrays; else one array.
    if isinstance(value, (list, tuple)) and value and all(hasattr(v, "shape") for v in value):
        return list(value), True
    return [value], False


def material_stack(maps: Mapping[str, list], weights: Mapping[str, float], channel_axis=-1):
    """The weighted stack of every exemplar: float32 (h, w, sum of channels).

    Returns
    -------
    stacks : list of ndarray, one per exemplar
    slices : dict of str to (slice, scale)
        Where each weighted map sits in the stack and the factor it was scaled by.
    """
    wmax = max(weights.values())
    slices, at = {}, 0
    n_ex = len(next(iter(maps.values())))
    parts = [[] for _ in range(n_ex)]
    for name, layers in maps.items():
        if weights[name] <= 0:
            continue
        scale = math.sqrt(weights[name] / wmax)
        c = None
        for i, m in enumerate(layers):
            img, _ = as_image(m, name=f"map {name!r}", channel_axis=channel_axis)
            c = img.shape[2]
            parts[i].append(img * np.float32(scale))
        slices[name] = (slice(at, at + c), scale)
        at += c
    if at > MAX_STACK_CHANNELS:
        raise ValueError(
            f"the weighted maps have {at} channels together; the methods take at most "
            f"{MAX_STACK_CHANNELS} (give fewer maps a weight)"
        )
    return [np.ascontiguousarray(np.concatenate(p, axis=-1)) for p in parts], slices


def renormalize_normals(values: np.ndarray) -> np.ndarray:
    """Renormalise encoded normals: RGB = (n + 1) / 2 in [0, 1], ``n`` to unit length.

    Channels past the third (an alpha) are kept. A zero vector, which has no
    direction, becomes (0, 0, 1), the unperturbed tangent-space normal.

    Examples
    --------
    >>> renormalize_normals(np.array([[0.5, 0.5, 0.75]], np.float32))
    array([[0.5, 0.5, 1. ]], dtype=float32)
    """
    v = np.array(values, np.float32, copy=True)
    n = 2.0 * v[..., :3].astype(np.float64) - 1.0
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    flat = length[..., 0] < 1e-12
    n = np.where(flat[..., None], np.array([0.0, 0.0, 1.0]), n / np.where(flat[..., None], 1.0, length))
    v[..., :3] = np.clip((n + 1.0) / 2.0, 0.0, 1.0)
    return v


def _encode(values: np.ndarray, like: np.ndarray) -> np.ndarray:
    """Float [0, 1] values in the dtype of ``like``."""
    if np.issubdtype(like.dtype, np.integer):
        top = np.iinfo(like.dtype).max
        return np.round(np.clip(values, 0.0, 1.0) * top).astype(like.dtype)
    if like.dtype == bool:
        return values >= 0.5
    return values.astype(like.dtype)


def synthesize_material(maps: Mapping, size, *, method: str = "graphcut", weights=None,
                        primary: str | None = None, normal_maps: Sequence[str] | None = None,
                        channel_axis: int | None = -1, **params) -> MaterialResult:
    """Synthesize a material set (colour, normal, height, ...) with one provenance.

    Parameters
    ----------
    maps : mapping of str to array_like
        The maps, aligned pixel for pixel: the same height and width, any
        channel counts (1..16 in total for the weighted ones), float in [0, 1]
        or uint8/uint16. With several exemplars each value is a list holding
        one map per exemplar (see :func:`synth.compose.exemplars.synthesize_exemplars`).
    size : int or (int, int)
        Output (height, width).
    method : str
        One of :data:`synth.METHODS`.
    weights : mapping of str to float, optional
        Weight of each map in matching and cuts, >= 0. Maps not given keep the
        default: 1 for the primary map, 0 for the others (so by default colour
        alone is matched; ``{"color": 0, "height": 1}`` matches height alone).
        Only ratios matter; scaled so the largest is 1.
    primary : str, optional
        The colour map; default the first key of ``maps``.
    normal_maps : sequence of str, optional
        Maps holding tangent-space normals RGB = (n + 1) / 2, renormalised
        where blended. Default: every map whose name contains ``"normal"``.
    channel_axis : int or None
    **params
        Passed to the method (``seed``, ``feather``, ``exemplar_mask`` ... an
        exemplar mask or an alpha channel of a map thus applies to the set).

    Returns
    -------
    MaterialResult

    Raises
    ------
    ValueError
        An empty set, maps of different sizes, a bad weight (see
        :func:`check_weights`), a normal map with fewer than 3 channels, more
        than 16 weighted channels, or the method's own errors.

    References
    ----------
    Kwatra et al., Graphcut Textures, SIGGRAPH 2003; Hertzmann et al., Image
    Analogies, SIGGRAPH 2001 (matching on feature stacks); the
    ``texture-synthesis`` crate's guides and ``transform``.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> colour = rng.random((32, 32, 3), dtype=np.float32)
    >>> height = (rng.random((32, 32)) * 65535).astype(np.uint16)
    >>> m = synthesize_material({"color": colour, "height": height}, (48, 48), patch=16, refine=0)
    >>> src = m.result.source
    >>> m.maps["height"].dtype, bool((m.maps["height"] == height[src[..., 0], src[..., 1]]).all())
    (dtype('uint16'), True)
    """
    from .. import synthesize
    from .exemplars import synthesize_exemplars

    if not isinstance(maps, Mapping) or not maps:
        raise ValueError("maps must be a non-empty mapping of name to image")
    names = list(maps)
    primary = names[0] if primary is None else primary
    if primary not in maps:
        raise ValueError(f"primary map {primary!r} is not in the set ({', '.join(names)})")
    layered = {n: _layers(v) for n, v in maps.items()}
    multi = {flag for _, flag in layered.values()}
    layers = {n: [np.asarray(a) for a in v] for n, (v, _) in layered.items()}
    counts = {len(v) for v in layers.values()}
    if len(counts) != 1 or len(multi) != 1:
        raise ValueError("with several exemplars every map must be a list with one image per exemplar")
    several = multi.pop()
    if channel_axis not in (-1, None):
        layers = {n: [np.moveaxis(a, channel_axis, -1) if a.ndim == 3 else a for a in v]
                  for n, v in layers.items()}
    for i in range(counts.pop()):
        rh, rw = layers[primary][i].shape[:2]
        for n, v in layers.items():
            if v[i].ndim not in (2, 3):
                raise ValueError(f"map {n!r} must be (H, W) or (H, W, C), got shape {v[i].shape}")
            if v[i].shape[:2] != (rh, rw):
                raise ValueError(
                    f"map {n!r} is {v[i].shape[1]}x{v[i].shape[0]} but {primary!r} is {rw}x{rh}; "
                    "every map of a material must have the exemplar's size"
                )
    normals = [n for n in names if "normal" in n.lower()] if normal_maps is None else list(normal_maps)
    for n in normals:
        if n not in layers:
            raise ValueError(f"normal map {n!r} is not in the set ({', '.join(names)})")
        if any(a.ndim != 3 or a.shape[2] < 3 for a in layers[n]):
            raise ValueError(f"normal map {n!r} must have at least 3 channels (RGB = (n + 1) / 2)")
    w = check_weights(names, weights, primary)
    stacks, slices = material_stack(layers, w, channel_axis=-1)
    if method in SPECS and "blend" in SPECS[method].defaults():
        # Every map an exact copy unless blending is asked for ("auto" blends
        # hole fills, and graph cut's may leave no pixel sourced on a small set).
        params.setdefault("blend", "none")
    if several:
        res = synthesize_exemplars(stacks, size, method=method, **params)
    else:
        res = synthesize(stacks[0], size, method=method, **params)
    stack_img = res.image if res.image.ndim == 3 else res.image[..., None]
    blended = np.any(np.asarray(res.source) < 0, axis=-1)

    out = {}
    for n in names:
        ref = layers[n][0]
        m = apply_provenance(res, layers[n] if several else ref)
        if blended.any() and n in slices:
            sl, scale = slices[n]
            val = stack_img[..., sl][blended].astype(np.float64) / scale
            if n in normals:
                val = renormalize_normals(val)
            val = _encode(val, ref)
            m[blended] = val if m.ndim == 3 else val[..., 0]
        out[n] = m
    return MaterialResult(maps=out, result=res, weights=w, normal_maps=normals)
