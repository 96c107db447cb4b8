"""The images of the reports: 2x2 tilings, provenance and seam maps, renders on objects."""
from __future__ import annotations

import numpy as np

from synth.steps.seams import seam_costs_from_source

__all__ = ["as_rgb", "tile2x2", "provenance_image", "provenance_key", "seam_strength", "seam_image",
           "render_views"]


def as_rgb(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image, np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] == 1:
        return np.repeat(img, 3, axis=2)
    if img.shape[2] == 2:  # grey + alpha
        return np.repeat(img[..., :1], 3, axis=2)
    return img[..., :3]


def tile2x2(image: np.ndarray) -> np.ndarray:
    """The image repeated twice in each direction: seams at the wrap become visible.

    Examples
    --------
    >>> tile2x2(np.zeros((3, 5), np.float32)).shape
    (6, 10)
    """
    img = np.asarray(image)
    return np.tile(img, (2, 2) + (1,) * (img.ndim - 2))


def provenance_image(source: np.ndarray, exemplar_shape) -> np.ndarray:
    """Visualise a provenance map: source row -> red, source column -> green.

    Pixels not copied from the exemplar (``-1``) are blue. Smooth colour ramps
    are verbatim copies; a confetti of colours is pixel-by-pixel synthesis.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
    exemplar_shape : tuple
        The exemplar's shape (only its first two entries are used).

    Returns
    -------
    ndarray of float32, (H, W, 3)

    Examples
    --------
    >>> src = np.zeros((2, 2, 2), np.int32); src[1, 1] = (9, 9)
    >>> provenance_image(src, (10, 10))[1, 1].tolist()
    [1.0, 1.0, 0.0]
    """
    src = np.asarray(source)
    eh, ew = exemplar_shape[:2]
    out = np.zeros(src.shape[:2] + (3,), np.float32)
    out[..., 0] = src[..., 0] / max(eh - 1, 1)
    out[..., 1] = src[..., 1] / max(ew - 1, 1)
    missing = (src[..., 0] < 0) | (src[..., 1] < 0)
    out[missing] = (0.0, 0.0, 1.0)
    return np.clip(out, 0, 1)


def provenance_key(exemplar_shape) -> np.ndarray:
    """The colour every exemplar pixel gives in :func:`provenance_image`.

    Examples
    --------
    >>> provenance_key((3, 3))[2, 0].tolist()
    [1.0, 0.0, 0.0]
    """
    eh, ew = exemplar_shape[:2]
    rows, cols = np.mgrid[0:eh, 0:ew]
    return provenance_image(np.dstack([rows, cols]), exemplar_shape)


def seam_strength(result, exemplar) -> np.ndarray | None:
    if result is None or result.source is None:
        return None
    cost = result.seam_cost
    if cost is None:
        tileable = bool((result.params or {}).get("tileable", False))
        cost = seam_costs_from_source(result.source, exemplar, tileable=tileable)
    cost = np.asarray(cost, np.float32)
    # A pixel shows the costlier of its edges, including those to its left/upper neighbours.
    right, down = cost[..., 0], cost[..., 1]
    strength = np.maximum(right, down)
    strength[:, 1:] = np.maximum(strength[:, 1:], right[:, :-1])
    strength[1:, :] = np.maximum(strength[1:, :], down[:-1, :])
    return strength


def seam_image(strength: np.ndarray, texture: np.ndarray, *, scale: float) -> np.ndarray:
    """Seam map: the texture dimmed, seam edges painted by cost (inferno colour map).

    Parameters
    ----------
    strength : ndarray (H, W)
        Seam cost per pixel (0 where the pixel continues its neighbours' copy).
    texture : ndarray
        The output, drawn faintly underneath for orientation.
    scale : float
        The cost drawn at full brightness (shared by all methods of an exemplar
        so that the maps compare).

    Returns
    -------
    ndarray of float32, (H, W, 3)

    References
    ----------
    Kwatra et al., Graphcut Textures, SIGGRAPH 2003 (the seam cost).

    Examples
    --------
    >>> seam_image(np.zeros((4, 4), np.float32), np.ones((4, 4), np.float32), scale=1.0).shape
    (4, 4, 3)
    """
    from matplotlib import colormaps

    base = 0.18 * as_rgb(texture).mean(axis=2, keepdims=True).repeat(3, axis=2)
    s = np.clip(np.asarray(strength, np.float32) / max(scale, 1e-6), 0, 1)
    colours = colormaps["inferno"](0.25 + 0.75 * s)[..., :3].astype(np.float32)
    seam = strength > 0
    base[seam] = colours[seam]
    return base


def render_views(texture: np.ndarray, *, size: int = 160) -> dict[str, np.ndarray] | str:
    """The texture on a sphere and a cylinder, via ``render.scene.render``.

    Returns
    -------
    dict or str
        ``{"sphere": image, "cylinder": image}``, or a note saying why there are none.

    References
    ----------
    Blinn, "Models of light reflection for computer synthesized pictures", SIGGRAPH 1977
    (the shading :mod:`render.scene` uses).

    Examples
    --------
    >>> views = render_views(np.full((8, 8), 0.5, np.float32), size=16)   # doctest: +SKIP
    >>> sorted(views)                                                    # doctest: +SKIP
    ['cylinder', 'sphere']
    """
    try:
        from render.scene import render
    except ImportError as exc:
        return f"3-D views omitted: render.scene is not available ({exc})."
    views = {}
    try:
        for shape in ("sphere", "cylinder"):
            views[shape] = np.asarray(render(texture, shape=shape, size=size), np.float32)
    except ValueError as exc:  # a texture the renderer refuses must not cost the report
        return f"3-D views omitted: render.scene.render failed ({type(exc).__name__}: {exc})."
    return views
