"""Graph-cut textures (Kwatra, Schoedl, Essa, Turk, Bobick, SIGGRAPH 2003).

Each exemplar block ("patch") is merged with the output by a minimum cut
over its overlap with covered pixels (:mod:`.canvas`); the cells of highest
seam cost are then re-patched (:mod:`.refine`).

Placement: ``"random"`` (uniform exemplar block), ``"entire"`` (entire-patch
matching: cost C = mean squared difference over the overlap, block drawn with
probability ~ exp(-C / (k sigma^2))) and ``"subpatch"`` (only a sub-patch of
the overlap is matched). The covering pass places windows on a regular grid
with the requested overlap; refinement passes then re-patch the cells of
highest seam cost, matched on the sub-patch around the error. Costs for all exemplar positions
are computed at once by masked cross-correlation (:mod:`synth.steps.placement`), over
a window of the output around the region being filled, so the work per patch
does not depend on the output size.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from texcore.colour import flat_colours
from texcore.memory import check_memory
from texcore.params import ParameterError
from texcore.progress import progress_bar

from ..._method import Job, Output, run_method
from ...steps.bands import banded
from ...steps.blend import blend_seams
from ...steps.masks import smooth_fill
from ...steps.period import find_lattice, lattice_record, wrapping_lattice
from ...steps.placement import (ExemplarGroups, FixedSpectra, block_origins, choose_offset, masked_ssd,
                                valid_block_costs)
from ...result import SynthesisResult
from ...steps.seams import copy_breaks
from ...spec import GRAPHCUT, PLACEMENTS
from .canvas import _Canvas
from .refine import _feather, _refine_targets
from .wholepatch import SPREAD_MIN_SIDE, WholePatchFill

__all__ = ["graphcut", "PLACEMENTS"]

_REFINE_SHARE = 0.25  # share of the patch-sized cells (whole-exemplar patch: of the area) re-patched per pass
#: Refinement stops after a pass that lowers the total seam cost by less than this
#: share (issue 24: gravel 400 -> 1024, 0.45 % and 0.5 % for its two passes).
REFINE_MIN_GAIN = 0.01
#: Exemplars whose short side is below this get a fixed patch of half their
#: side by default instead of the whole exemplar (see ``_resolve_sizes``).
WHOLE_MIN_SIDE = 160
#: Most pixels of covered output matched and open to the cut on each side of a
#: whole-exemplar claim (the default margin, half the claim, capped): the cut's
#: graph is this band, so without a cap its nodes grow with the exemplar's area
#: (issue 24: a 1024 px exemplar's 170 px margins made 300k-node fill cuts of
#: 3 s each). 85 is the margin of a 512 px exemplar, so up to 514 px nothing changes.
WHOLE_MAX_MARGIN = 85
#: Largest side of a whole-exemplar refinement window (and of the cells whose seam
#: cost ranks them): a 1024 px exemplar's 681 px window was a 465k-node cut and
#: PyMaxflow's 140 MB graph; a 512 px exemplar's is 341, so up to 514 px
#: nothing changes (Kwatra et al. 2003, section 3.2, refine the region of highest
#: seam error; it need not be the exemplar's size).
REFINE_MAX_SIDE = 342
#: Several exemplars: the largest share of an exemplar's short side one
#: whole-exemplar placement claims (four views in a 2x2 atlas claim 0.69).
GROUP_CLAIM_SHARE = 0.7
#: Several exemplars: the fewest whole-exemplar claims the output holds per exemplar.
GROUP_PLACEMENTS = 4
#: Hole fills: the default patch is a quarter of the image's short side, within
#: these bounds (and at most half the side). The upper one makes fewer, larger
#: placements on photos of 400 px and more (issue 24: a 400 px fill 1.3x
#: faster, its border step 1.15 -> 1.22 and contrast 0.79 -> 0.85 on average over
#: 24 fills); below 256 px the patch stays 64 (a 200 px photo's border step
#: rose 1.07 -> 1.17 with 96), and so for seamless tiles' bands (a 400 px brick
#: tile's band smeared with 96: contrast 1.15 -> 0.71).
FILL_PATCH = (64, 96)


def graphcut(
    exemplar: np.ndarray,
    size,
    *,
    patch=None,
    overlap: int | None = None,
    placement: str = "entire",
    k: float = 0.1,
    refine: int = 2,
    tileable: bool = False,
    gradient_cost: bool = False,
    period: bool = True,
    feather: int = 0,
    blend: str = "auto",
    blend_scale: float = 8.0,
    mask=None,
    exemplar_mask=None,
    backend: str = "pymaxflow",
    seed=0,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
    guide=None,
    exemplar_groups=None,
) -> SynthesisResult:
    """Synthesize a texture with graph-cut patch merging.

    Parameters
    ----------
    exemplar : ndarray, (h, w) or (h, w, C)
        Example texture, float in [0, 1] (integer dtypes are scaled).
    size : int or (int, int)
        Output (height, width); an int means square.
    patch : int or (int, int), optional
        Fixed patch (window) size. Default: the whole exemplar is the patch
        (:mod:`synth.methods.graphcut.wholepatch`, Kwatra et al. sections 3-4), translated
        anywhere, a third of its side claimed per placement; for an exemplar
        whose short side is under ``WHOLE_MIN_SIDE`` (160) px a fixed patch of
        half its side (measured: lower seam cost and better coherence on the
        bundled pebbles and 10 small ../shared textures); with a guide the
        former default ``min(64, half the exemplar side)``, and so for a
        tileable hole fill (seamless tiles); for other hole filling (``mask``),
        where a patch is matched against the known pixels around the hole, a
        quarter of the image's short side within ``FILL_PATCH`` (64-96 px, at
        most half the side). A patch larger than the exemplar is
        clamped to it with a :class:`~texcore.params.ClampWarning` (recorded in
        ``diagnostics["clamped"]``); one larger than the output is cropped to it
        (tileable: output side - 1).
    overlap : int, optional
        Minimum overlap of neighbouring patches in the covering pass, where the
        seams are cut. Default a third of the patch side; an overlap at least as
        large as the patch is an error (the step would be 0).
    placement : {"entire", "random", "subpatch"}
        ``"random"``: uniform exemplar block. ``"entire"``: entire-patch
        matching, block drawn with probability ~ ``exp(-C / (k sigma^2))``,
        C the mean squared difference over the whole overlap of the window
        (partial overlaps included). ``"subpatch"``: the same rule on a
        sub-patch only: the window's top-left quadrant, where the overlap
        strips meet. Refinement patches of both matching strategies are
        matched on the half-size sub-patch around the error centre: matching
        a fully covered window as a whole favours blocks that agree with the
        copy already dominating it, and their cut keeps the old output.
        Refinement patches never re-place the copy already at the centre.
    k : float
        Temperature of the placement rule, in units of the exemplar's pixel
        variance sigma^2 (paper: 0.001 .. 1). Smaller is greedier.
    refine : int
        Maximum number of refinement passes after the output is covered. Each
        pass re-patches the worst quarter of the patch-sized cells (window
        centred on their seam-cost centroid); stops early when the total seam
        cost stops falling. With the whole-exemplar patch (the default), a pass
        re-patches the worst cells that make a quarter of the output's area, and
        refinement stops after a pass that lowers the total seam cost by less
        than ``REFINE_MIN_GAIN`` (1 %).
    tileable : bool
        Patch offsets live on a torus and the graph has wrap-around edges, so
        the output tiles seamlessly (needs each output side >= 2).
    gradient_cost : bool
        Optimise the gradient-normalised cost of eq. 5,
        M / (||G_A(s)|| + ||G_A(t)|| + ||G_B(s)|| + ||G_B(t)||). It is not a
        metric, so the seam-node cut is then no longer guaranteed optimal with
        old seams. ``seam_cost`` always records the plain M.
    period : bool
        Keep a regular exemplar's period: when its autocorrelation has a
        lattice of peaks (:func:`synth.steps.period.find_lattice`: brick
        courses, tiles, blocks), every patch is placed at an offset that
        differs from the first copy's by a lattice vector (within
        ``Lattice.tol`` pixels, where the matching decides), so courses and
        mortar lines stay aligned across every cut. An exemplar without a
        significant period (grass, gravel, bark, smoke) is placed as with
        False, with the same bytes. A refinement patch with no in-phase block
        is not placed. A tileable output whose size holds no whole number of
        periods still jogs at the wrap: an ``InputWarning`` names the
        nearest size that does (``diagnostics["period_size"]``). A seamless
        band keeps the period only where the image holds whole periods.
        ``diagnostics["lattice"]``: the lattice used (None: none).
    feather : int
        Radius of a blend across seams (0: off). Blended pixels get
        ``source = -1``; ``seam_cost`` then describes the cut before blending.
    blend : {"auto", "none", "poisson"}
        Gradient-domain blending along the cuts (:mod:`synth.steps.blend`, Perez et
        al. 2003), which hides the low-frequency step a cut leaves on soft
        content. ``"auto"``: never on an image of flat colours
        (:func:`texcore.colour.flat_colours`: cartoon, pixel art, masks), whose edges a blend
        smears into colours it lacks (``diagnostics["flat_colours"]``); otherwise a hole fill
        (``mask``) always, since the known
        pixels cannot move to meet it, and other output only when the cut's seam ratio exceeds the
        detectors' ``seams`` threshold and the copies are on average at least
        ``2 * blend_scale`` wide (``diagnostics["copy_side"]``; a finer mosaic
        would be changed throughout, washed out but still blocky) (measured: on brick/grass/gravel the
        cut's steps are already the texture's own and blending only perturbs
        most pixels; on upscaled sky it cuts the step across seams 4x).
        Blended pixels get ``source = -1``; the detectors find the seams from
        the cut's provenance and judge the blended image along them
        (:mod:`synth.steps.seams`, ``M_vis``).
    blend_scale : float
        Pixels over which a seam's step is spread (default 8: the best
        coherence at full and 1/4 resolution of 8, 32, 128).
    mask : ndarray of bool, (h, w), optional
        Hole filling: True where the exemplar (then the image to repair) is
        synthesized from its known part; the output has its size, known
        pixels are bit-identical hard constraints of every cut and point at
        themselves in ``source``; hole pixels are never copied. With
        ``tileable`` the image is a torus (:func:`synth.make_tileable`).
    exemplar_mask : ndarray of bool, (h, w), optional
        Exemplar pixels never copied: excluded from the claim of every patch
        and hard constraints of every cut.
    backend : {"pymaxflow", "networkx"}
        Min-cut solver (networkx is a slow reference).
    seed : int or numpy.random.Generator
    channel_axis : int or None
        Axis of the channels in a 3-D exemplar; None for 2-D.
    progress : bool
        Progress bar on stderr.
    allow_large : bool
        Skip the memory check.
    guide : synth.methods.graphcut.guidance.PlacementGuide, optional
        A guide term added to the placement cost (guided synthesis and texture
        transfer, :mod:`synth.methods.graphcut.guidance`); needs matched placement.
    exemplar_groups : ndarray of int, (h, w), optional
        Several exemplars packed into one atlas
        (:func:`synth.compose.exemplars.synthesize_exemplars` passes it): the
        exemplar each pixel belongs to, -1 for none (each one's pixels fill its
        bounding box). Each placement copies from one exemplar, drawn in
        proportion to how far its share of the output lags its share of the
        atlas, and is matched within it
        (:class:`synth.steps.placement.ExemplarGroups`). The whole-exemplar
        patch is sized from the atlas, its claim capped to fit inside each
        exemplar and so that the output holds four claims per exemplar.

    Returns
    -------
    SynthesisResult
        ``method="graphcut"``; ``source`` is exact (every pixel equals the
        exemplar at its source unless feathered); ``seam_cost`` (H, W, 2) as in
        :mod:`synth.result`; diagnostics ``patches``, ``fill_patches``,
        ``refine_patches``, ``refine_passes``, ``seam_cost_total``,
        ``seam_cost_history`` (after covering, then after each pass),
        ``seam_edges``, ``mean_seam_cost``, ``patch``, ``overlap``, ``sigma``.

    Raises
    ------
    ValueError
        Bad exemplar (NaN, out of range, empty), size < 1, unknown placement or
        backend, k <= 0 or not finite, negative refine/overlap, bad patch,
        overlap >= patch, tileable output with a side below 2, or not enough
        memory (all :class:`~texcore.params.ParameterError`).

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. ACM SIGGRAPH 2003 (TOG 22(3)), 277-286.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> r = graphcut(ex, (48, 64), patch=16, refine=1)
    >>> r.image.shape, r.source.shape
    ((48, 64, 3), (48, 64, 2))
    >>> bool((ex[r.source[..., 0], r.source[..., 1]] == r.image).all())
    True
    """
    return run_method(
        GRAPHCUT, _core, exemplar, size, seed=seed, tileable=tileable, channel_axis=channel_axis,
        progress=progress, allow_large=allow_large,
        mask=mask, exemplar_mask=exemplar_mask,
        params=GRAPHCUT.arguments(locals()),
    )


def _resolve_sizes(job: Job, whole: bool = True):
    """Window side and overlap: the patch clamped to the data (with a warning), the
    overlap checked against it (an overlap >= the patch is an error)."""
    ex = job.exemplar
    h, w = ex.shape[:2]
    H, W = job.size
    patch, overlap = job.params["patch"], job.params["overlap"]
    tileable = job.tileable
    if patch is None and whole and job.exemplar_mask is not None:
        # The pixels a masked exemplar may copy size its default patch, as a crop to them would:
        # claims of a third of the whole exemplar left no placement on the strip a mask leaves
        # (60 px of a 256 px map: "the exemplar mask leaves no pixel that can fill the output").
        keep = ~job.exemplar_mask
        rows, cols = np.flatnonzero(keep.any(1)), np.flatnonzero(keep.any(0))
        h, w = int(rows[-1] - rows[0] + 1), int(cols[-1] - cols[0] + 1)
    if patch is None and whole and min(h, w) < WHOLE_MIN_SIDE:
        # Measured on small exemplars (benchmarks/bench_graphcut.py --small):
        # a third of a small side claims too little for the cut to route
        # through, so seams cost more and blending then touches every pixel.
        patch = (max(1, h // 2), max(1, w // 2))
        side = min(patch[0], patch[1], job.size[0] - job.tileable, job.size[1] - job.tileable)
        if overlap is not None and side > 1:
            # The patch is the default's, not the user's: an overlap it cannot
            # hold is clamped (the one rule), as the whole exemplar's margin is,
            # to half the patch: patch - 1 would advance one pixel per patch
            # (issue 24: 41 s for a 128 px output against 1.4 s).
            overlap = job.clamp("overlap", int(overlap), side // 2,
                                f"half the {side}-pixel default patch of the {job.shape_text} exemplar")
    if patch is None and whole:
        # The whole exemplar is the patch (synth.methods.graphcut.wholepatch): a third of its
        # side is claimed per placement, so no copy is a recognisable quarter
        # of the exemplar; the margin (overlap) is where the cut works.
        c = max(1, round(min(h, w) / 3))
        if job.params.get("exemplar_groups") is not None:
            # Several exemplars in an atlas: sized from the atlas as for one
            # exemplar (large copies, few seams), but a claim must fit inside
            # each exemplar, since each placement copies from one of them, and
            # the output must hold GROUP_PLACEMENTS claims per exemplar, or the
            # shares cannot be balanced.
            boxes = [b for b in ExemplarGroups(job.params["exemplar_groups"]).boxes if b[2] > b[0]]
            side = min(min(b[2] - b[0], b[3] - b[1]) for b in boxes)
            c = min(c, max(1, int(GROUP_CLAIM_SHARE * side)),
                    max(1, int(math.sqrt(H * W / (GROUP_PLACEMENTS * len(boxes))))))
        cy, cx = min(c, h), min(c, w)
        if overlap is None:
            my = min(cy // 2, WHOLE_MAX_MARGIN)
        else:
            # The margin around the claim cannot exceed what the exemplar holds
            # (the one rule: larger than the data allows -> clamped, one warning).
            my = job.clamp("overlap", int(overlap), max(0, (min(h, w) - c) // 2),
                           f"the margin the {job.shape_text} exemplar leaves around a {c}-pixel claim")
        mx = my
        lim_h, lim_w = (H - 1, W - 1) if tileable else (H, W)
        wh, ww = min(cy + 2 * my, h, lim_h), min(cx + 2 * mx, w, lim_w)
        return wh, ww, my, mx, (cy, cx)
    elif patch is None:
        # Guided synthesis and seamless tiles' bands: min(64, half the side);
        # other hole fills: FILL_PATCH.
        lo, hi = FILL_PATCH if job.mask is not None and not tileable else (64, 64)
        side = min(hi, max(lo, min(h, w) // 4))
        ph = min(side, max(1, h // 2)) if h > 2 else h
        pw = min(side, max(1, w // 2)) if w > 2 else w
        ph, pw = min(ph, h), min(pw, w)
    else:
        used = job.clamp("patch", patch, (h, w), f"the {job.shape_text} exemplar")
        ph, pw = (used, used) if isinstance(used, int) else used
    asked = patch if patch is not None else (ph, pw)
    asked = min(asked) if isinstance(asked, (tuple, list)) else asked
    lim_h, lim_w = (H - 1, W - 1) if tileable else (H, W)
    wh, ww = min(ph, lim_h), min(pw, lim_w)
    if overlap is None:
        ov_y, ov_x = wh // 3, ww // 3
        ov_y, ov_x = min(ov_y, max(wh - 1, 0)), min(ov_x, max(ww - 1, 0))
    else:
        side = min(wh, ww)
        default = job.params["patch"] is None
        if (default or overlap < asked and side < asked) and overlap > side // 2 and side > 1:
            # The patch was cut down by the data (exemplar or output) or is the
            # default: the overlap the user sized for a larger one is clamped to
            # half of it, not to patch - 1, which would advance one pixel per patch.
            overlap = job.clamp("overlap", int(overlap), side // 2,
                                f"half the {side}-pixel patch the data allows")
        if overlap >= side and side > 1:
            raise ParameterError(
                "overlap", f"{{overlap=}} must be smaller than the {side}-pixel {{patch}} "
                "(each new patch must reach past the last one); use a smaller {overlap} or a "
                "larger {patch}", {"overlap": overlap})
        ov_y = ov_x = min(overlap, max(side - 1, 0))
    return wh, ww, ov_y, ov_x, None


def _core(job: Job) -> Output:
    p = job.params
    guide = p["guide"]  # synth.methods.graphcut.guidance: guided synthesis / transfer
    placement, k, refine, feather, backend = (p["placement"], p["k"], p["refine"], p["feather"],
                                              p["backend"])
    gradient_cost, tileable = p["gradient_cost"], job.tileable
    ex = job.exemplar
    H, W = job.size
    if tileable and min(H, W) < 2:
        raise ParameterError("tileable", f"{{tileable}} output needs each side >= 2, got {H}x{W}")
    rng = job.rng
    h, w, C = ex.shape
    # Peak: the canvas, plus synth.steps.seams' full-size temporaries when seam costs
    # are recomputed (about 800 MB at 2048x2048 RGB, measured).
    check_memory(H * W * (32 * C + 100) + (H * W * 8 * (2 * feather + 1) ** 2 if feather else 0),
                 what=f"a {W}x{H} graph-cut output", allow_large=job.allow_large)
    # A hole fill matches a patch against the known pixels around it, so it needs a
    # patch local to the hole's border: a whole-image translation is matched over
    # the whole image and cut along the hole's border (bench_holes.py: a border
    # jump 4.4-8.5x the photo's own steps, against 1.5-2.7x with 64 px patches).
    wh, ww, ov_y, ov_x, claim = _resolve_sizes(job, whole=guide is None and job.mask is None)
    whole = claim is not None
    blend, blend_scale = p["blend"], p["blend_scale"]
    hole = job.mask
    if hole is not None and not hole.any():  # warned by the skeleton: the input unchanged
        yy, xx = np.mgrid[0:H, 0:W].astype(np.int32)
        return Output(image=ex.copy(), source=np.stack([yy, xx], -1),
                      seam_cost=np.zeros((H, W, 2), np.float32),
                      params={"patch": None, "blend": blend, "guide": False}, diagnostics={"patches": 0})
    # Exemplar pixels that may be copied: never the hole (hole filling copies
    # from the known part of the image itself), never the exemplar mask.
    valid = None if hole is None else ~hole
    if job.exemplar_mask is not None:
        valid = ~job.exemplar_mask if valid is None else valid & ~job.exemplar_mask
        if not valid.any():
            raise ParameterError("exemplar_mask", "the {exemplar_mask} and the {mask} hide every "
                                 "pixel: nothing is left to copy")
    sigma = float(ex.std() if valid is None else ex[valid].std())
    if valid is not None:
        # Seam costs read a copy's continuation, which can run into the hole or
        # hidden pixels: they see a smooth continuation of the readable pixels,
        # never what the hole held (nothing is copied from there either way).
        ex = smooth_fill(ex, valid)
    sigma2 = sigma * sigma

    @functools.cache
    def ex_sq():
        # Made when first read (the refinement's search, masks): the covering pass of an
        # unmasked exemplar reads none, and its cuts are the run's peak (4 MB at 1024 px).
        return np.ascontiguousarray((ex.astype(np.float32) ** 2).sum(-1))

    canvas = _Canvas(ex, H, W, tileable, gradient_cost, valid=valid)
    groups = p.get("exemplar_groups")
    if groups is not None:
        if np.shape(groups) != (h, w):
            raise ParameterError("exemplar_groups", f"{{exemplar_groups}} must have the exemplar's shape "
                                 f"{(h, w)}, got {np.shape(groups)}")
        if hole is not None or guide is not None:
            raise ParameterError("exemplar_groups", "{exemplar_groups} does not combine with a {mask} "
                                 "or a {guide}")
        canvas.groups = groups = ExemplarGroups(groups, valid)
    # A regular exemplar's period (synth.steps.period): placements keep the first
    # copy's phase, so courses do not jog at the cuts. Guided synthesis follows
    # its guide instead, and an atlas of several exemplars has no one period.
    if not p["period"] or guide is not None or groups is not None:
        lattice = None
    elif hole is not None and tileable:
        # A seamless band's hole holds the image's own wrap: its period is read from the image
        # as given (the smooth continuation of a wide band hides it), and kept only where the
        # image is a whole number of periods (synth.methods.pixel_fast does the same).
        lattice = wrapping_lattice(job.exemplar, (H, W))
    elif hole is not None:
        lattice = find_lattice(job.exemplar, known=~hole)  # the known pixels' period, whatever the hole holds
    else:
        lattice = find_lattice(ex)
        job.check_wrap(lattice)
    canvas.lattice = lattice
    if hole is not None:
        known = ~hole
        # Known pixels are their own sources (no position grids: 24 MB at 1024, held to the end).
        canvas.src[..., 0] = np.where(known, np.arange(H, dtype=np.int32)[:, None], -1)
        canvas.src[..., 1] = np.where(known, np.arange(W, dtype=np.int32)[None, :], -1)
        canvas.covered[:] = known
        canvas.locked = known
    cand = (h - wh + 1, w - ww + 1)
    match = placement != "random"
    if valid is not None:
        vf = valid.astype(np.float32)
        ev, esq = np.ascontiguousarray(ex * vf[..., None]), np.ascontiguousarray(ex_sq() * vf)

    @functools.cache
    def fill_spectra():
        # A fill's refinement matches windows against the same image each time; made on first
        # use, as its coarse search mostly serves it (33 MB of DFTs for a 1024 px image).
        return FixedSpectra.of_valid(ev, esq, vf, (wh, ww)) if hole is not None and match else None

    placer = None  # the claim-driven covering pass (WholePatchFill), once made

    def pick(q, mask, exclude=None, phase_only=False):
        """The block to place at ``q``; None when ``phase_only`` and no block keeps the period."""
        if groups is not None:
            # Several exemplars: the exemplar first, by its share's deficit
            # (ExemplarGroups.draw), then the block matched within its box,
            # among those where the whole block fits.
            fits = [b[2] - b[0] >= wh and b[3] - b[1] >= ww for b in groups.boxes]
            g = groups.draw(int((~mask).sum()) or wh * ww // 4, rng, fits)
            if g is not None:
                y0, x0, y1, x1 = groups.boxes[g]
                sub = (slice(y0, y1), slice(x0, x1))
                win = canvas.values(canvas.window(q, (wh, ww)))
                if not match:
                    cost = None
                elif valid is None:
                    cost = masked_ssd(np.ascontiguousarray(ex[sub]), np.ascontiguousarray(ex_sq()[sub]), win, mask)
                else:
                    cost, _ = valid_block_costs(np.ascontiguousarray(ev[sub]), np.ascontiguousarray(esq[sub]),
                                                np.ascontiguousarray(vf[sub]), win, mask)
                shift = None if exclude is None else (exclude[0] - y0, exclude[1] - x0)
                ey, exx = choose_offset(cost, (y1 - y0 - wh + 1, x1 - x0 - ww + 1), strategy=placement,
                                        k=float(k), sigma2=sigma2, rng=rng, exclude=shift)
                return ey + y0, exx + x0
        cost = None
        if match:
            win = canvas.values(canvas.window(q, (wh, ww)))
            if valid is None:
                cost = masked_ssd(ex, ex_sq(), win, mask)
            elif hole is not None and placer is not None and placer.coarse is not None:
                # A fill's refinement searches as its placements did (coarse to fine, or a
                # periodic image's in-phase candidates): the full-resolution search was 16 %
                # of a 1024 px fill and a fifth of a 2048 px brick wall's.
                if lattice is None:
                    drawn = placer.coarse.draw(win, mask, k=float(k), sigma2=sigma2, rng=rng, exclude=exclude)
                else:
                    drawn = placer.lattice_draw(win, mask, q, k=float(k), sigma2=sigma2, rng=rng, exclude=exclude)
                if drawn is not None:
                    return drawn
            if cost is None and valid is not None:
                cost, _ = valid_block_costs(ev, esq, vf, win, mask, spectra=fill_spectra())
        if guide is not None:  # synth.methods.graphcut.guidance: guided synthesis / transfer
            cost = guide.reuse_cost(guide.cost(cost, q, (wh, ww)), float(k) * sigma2)
        strategy = placement
        if lattice is not None and canvas.covered.any():
            oy, ox = canvas.anchor()
            keep = lattice.allows_grid(-q[0] - oy, -q[1] - ox, cand)
            if exclude is not None and 0 <= exclude[0] < cand[0] and 0 <= exclude[1] < cand[1]:
                keep[exclude] = False
            if keep.any():
                # Off-lattice blocks are not candidates (uniformly among the rest for "random").
                cost = np.where(keep, np.zeros(cand) if cost is None else cost, np.inf)
                strategy = "entire" if placement == "random" else placement
            elif phase_only:
                return None
        off = choose_offset(cost, cand, strategy=strategy, k=float(k), sigma2=sigma2, rng=rng, exclude=exclude)
        if guide is not None:
            guide.picked(off, (wh, ww))
        return off

    # Several exemplars with a fixed patch that fits each whole and unmasked: the
    # regular grid of windows, each drawn from one exemplar's box (see pick).
    grid_groups = claim is None and groups is not None and all(
        b[2] - b[0] >= wh and b[3] - b[1] >= ww and (valid is None or valid[b[0]:b[2], b[1]:b[3]].all())
        for b in groups.boxes)
    if claim is not None or (valid is not None and not grid_groups):
        if claim is None:  # a fixed patch with masks: claim the window less its overlaps
            # At least a third of the window (what the default overlap leaves), so
            # a wide overlap cannot make each placement claim a pixel or two.
            claim = (max(1, wh - 2 * ov_y, wh // 3), max(1, ww - 2 * ov_x, ww // 3))
        bar = progress_bar(int((~canvas.covered).sum()), "graphcut", job.progress)
        if guide is not None:
            raise ParameterError("exemplar_mask", "guided synthesis does not take an {exemplar_mask} "
                                 "or a {mask} yet")
        # Whole-exemplar copies from a large exemplar are spread over it (wholepatch.SPREAD_MIN_SIDE).
        spread = whole and groups is None and min(h, w) >= SPREAD_MIN_SIDE
        placer = WholePatchFill(canvas, claim, (ov_y, ov_x), k=float(k), sigma2=sigma2, match=match,
                                rng=rng, groups=groups, spread=spread, ex_sq=ex_sq,
                                masked=None if valid is None else (ev, esq, vf))
        placer.run(backend, bar)
        if hole is None:  # only a fill's refinement draws from it: its use counts go (4 MB at 1024)
            placer = None
    else:
        ys = block_origins(H, wh, wh - ov_y, tileable=tileable, inside=True)
        xs = block_origins(W, ww, ww - ov_x, tileable=tileable, inside=True)
        bar = progress_bar(len(ys) * len(xs), "graphcut", job.progress)
        for qy in ys:
            for qx in xs:
                q = (qy, qx)
                mask = canvas.covered[canvas.window(q, (wh, ww))]
                if placement == "subpatch":
                    # Sub-patch matching: only the window's top-left quadrant,
                    # where the overlap strips of earlier patches meet, is matched.
                    sub = np.zeros_like(mask)
                    sub[:max(1, wh // 2), :max(1, ww // 2)] = True
                    if (mask & sub).any():
                        mask = mask & sub
                canvas.place(q, (wh, ww), pick(q, mask), backend)
                bar.update(1)
    fill_patches = canvas.patches

    history = [float(canvas.recompute_seams().sum(dtype=np.float64))]
    # The whole-exemplar default (issue 24) re-patches a quarter of the output's area
    # per pass and stops at a pass that gains less than REFINE_MIN_GAIN; fixed
    # patches, fills, guides and several exemplars keep the former rules (and bytes).
    whole_rules = whole and groups is None and hole is None and guide is None
    min_gain = REFINE_MIN_GAIN if whole_rules else 1e-6
    patch_size = (wh, ww)
    if whole_rules and max(wh, ww) > REFINE_MAX_SIDE:
        # pick() reads these: the refinement's windows and their candidates.
        wh, ww = min(wh, REFINE_MAX_SIDE), min(ww, REFINE_MAX_SIDE)
        cand = (h - wh + 1, w - ww + 1)
    passes = 0
    stale: dict = {}
    for _ in range(refine):
        targets = _refine_targets(canvas.seam, (wh, ww), _REFINE_SHARE, stale, by_area=whole_rules)
        if not targets:
            break
        bar.total = (bar.total or 0) + len(targets)
        for cell, err, (cy, cx) in targets:
            qy, qx = cy - wh // 2, cx - ww // 2
            if tileable:
                qy, qx = qy % H, qx % W
            else:
                qy, qx = min(max(qy, 0), H - wh), min(max(qx, 0), W - ww)
            ly, lx = (cy - qy) % H, (cx - qx) % W  # centre in window coordinates
            ly, lx = min(ly, wh - 1), min(lx, ww - 1)
            # Matched on the half-size sub-patch around the error centre, for
            # "entire" too: matching the whole (fully covered) window favours
            # blocks that agree with the copy already dominating it, whose cut
            # then keeps the old output (measured: no pixel changed).
            mask = np.zeros((wh, ww), bool)
            ry, rx = max(1, wh // 4), max(1, ww // 4)
            mask[max(0, ly - ry):ly + ry + 1, max(0, lx - rx):lx + rx + 1] = True
            mask &= canvas.covered[canvas.window((qy, qx), (wh, ww))]
            sy, sx = canvas.src[cy % H, cx % W]
            exclude = (int(sy) - ly, int(sx) - lx)
            # A refinement patch out of phase would jog the courses it is meant to mend:
            # with a period, none is placed where no in-phase block exists.
            e = pick((qy, qx), mask, exclude, phase_only=True)
            _, n_new = (0, 0) if e is None else canvas.place((qy, qx), (wh, ww), e, backend)
            if n_new == 0:
                stale[cell] = err
            bar.update(1)
        passes += 1
        history.append(float(canvas.recompute_seams().sum(dtype=np.float64)))
        if history[-1] >= history[-2] * (1 - min_gain):
            break
    # The blend of a large output takes a while: one more step, named, so the
    # bar does not sit at 100 % or vanish meanwhile.
    bar.total = (bar.total or 0) + 1
    bar.set_postfix_str("blend", refresh=True)

    seam = canvas.seam
    ratio = None
    n_edges = int(banded(copy_breaks, canvas.src, tileable=tileable,
                         out=np.empty((H, W, 2), bool)).sum())
    # A grid of c x c copies has 2 / c seam edges per pixel: the mean copy side.
    copy_side = 2.0 * H * W / n_edges if n_edges else float("inf")
    # Guided output keeps its labels along the cut. A hole fill is blended by the method
    # skeleton, as every method's is (synth._method).
    fill = canvas.locked is not None
    # A blend makes colours a flat-colour exemplar lacks (texcore.colour.flat_colours).
    flat = blend == "auto" and not fill and flat_colours(ex)
    if blend == "auto" and not feather and guide is None and not fill and not flat:
        from ...detect import THRESHOLDS
        from ...metrics import seam_visibility

        ratio = float(seam_visibility(canvas.src, ex, tileable=tileable)["ratio"])
    # The output gathered from its sources after that measure's temporaries are gone.
    img, src, blended = canvas.img, canvas.src, 0
    if feather:
        img, src, blended = _feather(canvas, int(feather))
    if fill and job.exemplar_mask is not None:
        # Known pixels hidden from copying are their own sources too, but the canvas reads
        # its smooth continuation there: the input's own values are kept.
        kept = canvas.locked & job.exemplar_mask
        img[kept] = job.exemplar[kept]
    # The correction reaches blend_scale from each seam: copies narrower than
    # twice that are changed throughout (washed out, still blocky: measured on
    # 6 px patches of brick), so "auto" leaves such a mosaic as the cut made it.
    auto = ratio is not None and ratio > THRESHOLDS["seams"] and copy_side >= 2 * float(blend_scale)
    if not feather and not fill and (blend == "poisson" or auto):
        img, src, blended = blend_seams(img, canvas.src, ex, scale=float(blend_scale),
                                        tileable=tileable, valid=valid)
    bar.update(1)
    bar.close()
    was_blended = bool(feather or blended)
    total = float(seam.sum(dtype=np.float64))
    return Output(
        image=img,
        source=src,
        seam_cost=seam,
        params={
            "patch": "whole" if whole else [int(patch_size[0]), int(patch_size[1])],
            "overlap": [int(ov_y), int(ov_x)],
            "placement": placement,
            "k": float(k),
            "refine": int(refine),
            "gradient_cost": bool(gradient_cost),
            "period": bool(p["period"]),
            "feather": int(feather),
            "blend": blend,
            "blend_scale": float(blend_scale),
            "backend": backend,
            "guide": guide is not None,
            "exemplar_groups": groups is not None,
        },
        diagnostics={
            "patches": int(canvas.patches),
            "fill_patches": int(fill_patches),
            "refine_patches": int(canvas.patches - fill_patches),
            "refine_passes": int(passes),
            "seam_cost_history": history,
            "seam_edges": n_edges,
            "mean_seam_cost": total / n_edges if n_edges else 0.0,
            "patch": [int(patch_size[0]), int(patch_size[1])],
            "refine_window": [int(wh), int(ww)],
            "overlap": [int(ov_y), int(ov_x)],
            "sigma": sigma,
            "feathered_pixels": int(blended) if feather else 0,
            "blended_pixels": int(blended),
            "cut_seam_ratio": ratio,
            "flat_colours": bool(flat),
            "copy_side": copy_side,
            **({"group_draws": groups.draws} if groups is not None else {}),
            "lattice": lattice_record(lattice),
        },
        # Blended seam pixels have source -1: the detectors locate the seams from
        # the cut's provenance and judge the blended image along them.
        judged_source=canvas.src if was_blended else None,
    )
