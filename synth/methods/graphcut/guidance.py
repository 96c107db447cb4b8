"""Guided graph-cut synthesis and graph-cut texture transfer.

A guide pairs a map of the exemplar (``source``, h x w) with a map of the
output (``target``, H x W) in the same units: luminance for texture transfer,
any label or feature map for guided synthesis (Hertzmann et al.'s image
analogies A : A' :: B : B', here A = the exemplar's guide, A' the exemplar, B
the target guide). The graph-cut placement cost of copying exemplar block
``e`` into output window ``q`` becomes

    C(e) = alpha * C_overlap(e) + (1 - alpha) * C_guide(e),
    C_guide(e) = mean over the window of ||target(q + p) - source(e + p)||^2,

the block error of Efros & Freeman's transfer with Kwatra's placement rule
``P ~ exp(-C / (k sigma^2))``; the seams are still cut on colour alone.
"""
from __future__ import annotations

import numpy as np

from texcore.arrays import as_image, parse_size
from texcore.colour import luminance
from texcore.params import check_float

from ...steps.placement import masked_ssd
from ...result import SynthesisResult

__all__ = ["PlacementGuide", "graphcut_transfer", "guided_graphcut", "make_guide", "match_statistics"]


def _check_alpha(alpha) -> float:
    return check_float(alpha, "alpha", low=0.0, high=1.0)


def match_statistics(target: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``target`` remapped to the mean and standard deviation of ``reference`` (per channel)."""
    t = target.astype(np.float64)
    r = reference.astype(np.float64)
    ax = (0, 1)
    t_std = t.std(axis=ax)
    scale = np.where(t_std > 1e-6, r.std(axis=ax) / np.where(t_std > 1e-6, t_std, 1.0), 0.0)
    return ((t - t.mean(axis=ax)) * scale + r.mean(axis=ax)).astype(np.float32)


class PlacementGuide:
    """The guide term of the graph-cut placement cost (see the module docstring).

    Parameters
    ----------
    source : ndarray, (h, w) or (h, w, G)
        Guide of the exemplar (its size).
    target : ndarray, (H, W) or (h, w, G)
        Guide of the output (its size).
    alpha : float in [0, 1]
        Weight of the overlap (texture) term; ``1 - alpha`` weighs the guide.
    tileable : bool
        Windows wrap around the target.
    reuse : float
        Each earlier use of a block's content divides its odds in the placement's draw by
        ``e^reuse`` (:meth:`reuse_cost`; the picks are told by :meth:`picked`).
    """

    def __init__(self, source, target, *, alpha: float, tileable: bool = False, reuse: float = 0.0):
        s = np.asarray(source, np.float32)
        t = np.asarray(target, np.float32)
        s = s[..., None] if s.ndim == 2 else s
        t = t[..., None] if t.ndim == 2 else t
        if s.ndim != 3 or t.ndim != 3 or s.shape[2] != t.shape[2]:
            raise ValueError(f"guides must have the same channels, got {s.shape} and {t.shape}")
        if not (np.isfinite(s).all() and np.isfinite(t).all()):
            raise ValueError("guides contain NaN or infinity")
        self.source = np.ascontiguousarray(s)
        self.source_sq = np.ascontiguousarray((s * s).sum(-1))
        self.target = np.ascontiguousarray(t)
        self.alpha = _check_alpha(alpha)
        self.tileable = bool(tileable)
        self.reuse = check_float(reuse, "reuse", low=0.0)
        self.uses = None  # per block position of the current window size, once a block is picked

    def window(self, q, size) -> np.ndarray:
        (qy, qx), (wh, ww) = q, size
        H, W = self.target.shape[:2]
        if qy + wh <= H and qx + ww <= W:
            return self.target[qy:qy + wh, qx:qx + ww]
        return self.target[np.ix_((qy + np.arange(wh)) % H, (qx + np.arange(ww)) % W)]

    def cost(self, overlap_cost, q, size) -> np.ndarray:
        """Combined placement cost for every exemplar block (``overlap_cost`` may be None)."""
        win = np.ascontiguousarray(self.window(q, size))
        g = masked_ssd(self.source, self.source_sq, win, np.ones(win.shape[:2], np.float32))
        base = 0.0 if overlap_cost is None else overlap_cost
        return self.alpha * base + (1.0 - self.alpha) * g

    def reuse_cost(self, cost, unit: float):
        """``cost`` plus ``reuse`` x ``unit`` per earlier use of each block: with the placement's draw
        ``exp(-C / unit)`` (``unit = k sigma^2``) each use divides a block's odds by ``e^reuse``."""
        if self.uses is None or self.uses.shape != cost.shape:
            return cost
        return cost + (self.reuse * unit) * self.uses

    def picked(self, offset, size) -> None:
        """Count a placed block (its top-left exemplar position) and the positions within half a
        block of it, which share most of its pixels."""
        if self.reuse <= 0:
            return
        h, w = self.source.shape[0] - size[0] + 1, self.source.shape[1] - size[1] + 1
        if self.uses is None or self.uses.shape != (h, w):
            self.uses = np.zeros((h, w), np.float32)
        (y, x), r = offset, min(size) // 2
        self.uses[max(0, y - r):y + r + 1, max(0, x - r):x + r + 1] += 1.0


def make_guide(exemplar_shape, guide_exemplar, guide_target, *, alpha: float = 0.5, tileable: bool = False,
               channel_axis: int | None = -1, reuse: float = 0.0) -> PlacementGuide:
    """A :class:`PlacementGuide` from two guide images, checked against the exemplar's size.

    Raises
    ------
    ValueError
        An exemplar guide of another size than the exemplar, guides with
        different channel counts, a bad alpha.
    """
    ge, _ = as_image(guide_exemplar, name="guide_exemplar", channel_axis=channel_axis)
    gt, _ = as_image(guide_target, name="guide_target", channel_axis=channel_axis)
    h, w = exemplar_shape
    if ge.shape[:2] != (h, w):
        raise ValueError(
            f"guide_exemplar is {ge.shape[1]}x{ge.shape[0]} but the exemplar is {w}x{h}; they must match"
        )
    if ge.shape[2] != gt.shape[2]:
        raise ValueError(f"guide_exemplar has {ge.shape[2]} channel(s), guide_target {gt.shape[2]}; "
                         "they must match")
    parse_size(gt.shape[:2], name="guide_target size")
    return PlacementGuide(ge, gt, alpha=alpha, tileable=tileable, reuse=reuse)


def guided_graphcut(exemplar, guide_exemplar, guide_target, *, alpha: float = 0.5, tileable: bool = False,
                    channel_axis: int | None = -1, reuse: float = 0.0, **params) -> SynthesisResult:
    """Graph-cut synthesis steered by a pair of guide maps (image analogies, the peer's guided mode).

    Parameters
    ----------
    exemplar : array_like, (h, w[, C])
    guide_exemplar : array_like, (h, w[, G])
        What the exemplar shows, pixel for pixel (labels, luminance, a mask ...).
    guide_target : array_like, (H, W[, G])
        The same kind of map for the output; the output has its size.
    alpha : float in [0, 1]
        Weight of the overlap term; ``1 - alpha`` weighs the guide.
    tileable, channel_axis
        As in :func:`synth.graphcut`.
    reuse : float
        Each earlier use of a block's content divides its odds in the placement's draw
        (``exp(-C / (k sigma^2))``) by ``e^reuse``; 0, the default here, draws as Kwatra et al.
    **params
        Passed to :func:`synth.graphcut` (``placement`` must not be ``"random"``;
        ``k`` defaults to 0.01 here, greedier than plain synthesis).

    Returns
    -------
    SynthesisResult
        ``method="graphcut-guided"``; diagnostics add ``guide_error`` (mean
        squared difference between the target guide and the exemplar guide
        carried through the provenance).

    Raises
    ------
    ValueError
        Guides of the wrong size (the exemplar guide must have the exemplar's
        size), unequal guide channels, a bad alpha, random placement.

    References
    ----------
    Hertzmann, Jacobs, Oliver, Curless, Salesin. Image Analogies. SIGGRAPH 2001;
    Kwatra et al. Graphcut Textures. SIGGRAPH 2003.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> ex = rng.random((32, 32, 3), dtype=np.float32)
    >>> ge = np.repeat(np.linspace(0, 1, 32, dtype=np.float32)[None], 32, 0)
    >>> gt = np.repeat(np.linspace(0, 1, 48, dtype=np.float32)[None], 40, 0)
    >>> guided_graphcut(ex, ge, gt, patch=8, refine=0).image.shape
    (40, 48, 3)
    """
    from .core import graphcut
    from ...compose.provenance import apply_provenance

    ex, _ = as_image(exemplar, name="exemplar", channel_axis=channel_axis)
    if params.get("placement") == "random":
        raise ValueError("a guide needs matched placement (entire or subpatch), not random")
    guide = make_guide(ex.shape[:2], guide_exemplar, guide_target, alpha=alpha, tileable=tileable,
                       channel_axis=channel_axis, reuse=reuse)
    size = guide.target.shape[:2]
    # Greedier than plain synthesis: with k = 0.1 the draw ignored much of the
    # guide (luminance correlation 0.79 against 0.94 at k = 0.01, alpha 0.5,
    # pebbles -> a 160x128 disc-and-letter guide).
    params.setdefault("k", 0.01)
    res = graphcut(exemplar, size, guide=guide, tileable=tileable, channel_axis=channel_axis, **params)
    carried = apply_provenance(res, guide.source)
    res.method = "graphcut-guided"
    res.params["alpha"] = guide.alpha
    res.diagnostics["guide_error"] = float(((carried - guide.target) ** 2).mean())
    return res


def graphcut_transfer(style, target, *, alpha: float = 0.5, patch: int | None = None,
                      overlap: int | None = None, match_luminance: bool = True, reuse: float = 1.0,
                      channel_axis: int | None = -1, **params) -> SynthesisResult:
    """Texture transfer by graph cut: ``target``'s luminance rendered in ``style``'s texture.

    :func:`guided_graphcut` with the luminances as guides (the target's
    remapped to the style's mean and spread first, as in
    :func:`synth.transfer`), so Efros-Freeman's correspondence error enters
    the graph-cut placement cost.

    Parameters
    ----------
    style : array_like, (h, w[, C])
    target : array_like, (H, W[, C'])
        Only its luminance is used; the output has its size.
    alpha : float in [0, 1]
        Weight of the overlap term; ``1 - alpha`` weighs the correspondence.
    reuse : float
        As in :func:`guided_graphcut`, 1 by default: where the target is flat one block matches
        best everywhere and, without it, repeats on the patch grid (gravel onto the camera-man's
        coat: 33 % of the output from blocks used ten times as often as the average; 0.5 % at 1,
        for a 7 % lower correlation with the guide).
    patch : int, optional
        Patch side; default ``min(16, style side)`` (the guide is followed at
        the scale of a patch).
    overlap : int, optional
        Overlap of neighbouring patches; default a third of the patch.
    match_luminance : bool
    channel_axis, **params
        As in :func:`synth.graphcut`.

    Returns
    -------
    SynthesisResult
        ``method="graphcut-transfer"``; diagnostics ``correspondence_error``
        (mean squared luminance difference to the remapped target) and
        ``guide_error`` (the same, through the provenance).

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001, section 3; Kwatra et al. 2003.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> target = np.tile(np.linspace(0, 1, 40, dtype=np.float32), (30, 1))
    >>> graphcut_transfer(ex, target, patch=8, refine=0).image.shape
    (30, 40, 3)
    """
    st, _ = as_image(style, name="style", channel_axis=channel_axis)
    tg, _ = as_image(target, name="target", channel_axis=channel_axis)
    ls, lt = luminance(st), luminance(tg)
    if match_luminance:
        # Clipped to the range a guide has: a target whose remapped tones leave [0, 1] (a dark
        # brick map in grass's statistics) was refused as if the user had given a bad guide.
        lt = np.clip(match_statistics(lt[..., None], ls[..., None])[..., 0], 0.0, 1.0)
    if patch is None:
        patch = min(16, *st.shape[:2])
    res = guided_graphcut(style, ls, lt, alpha=alpha, patch=patch, overlap=overlap, reuse=reuse,
                          channel_axis=channel_axis, **params)
    res.method = "graphcut-transfer"
    res.params["match_luminance"] = bool(match_luminance)
    res.diagnostics["correspondence_error"] = float(((luminance(res.image) - lt) ** 2).mean())
    return res
