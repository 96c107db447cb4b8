"""Image quilting (Efros & Freeman 2001): blocks stitched along minimum-error cuts.

The output is covered by square blocks in raster order on a grid with a fixed
overlap. Each new block is one of the exemplar blocks whose overlap error
(sum of squared differences with what is already in the output) lies within
``1 + tolerance`` of the best, chosen uniformly at random. It is then stitched in
along a minimum-error boundary cut through the overlap, found by dynamic
programming, so every output pixel is a verbatim copy of one exemplar pixel.

The boundary cut itself lives in :mod:`synth.methods.quilting.boundary_cut`, texture transfer in
:mod:`synth.methods.quilting.texture_transfer`.
"""
from __future__ import annotations


import numpy as np

from texcore.arrays import pixels_at
from texcore.memory import check_memory
from texcore.params import InputWarning, ParameterError, warn
from texcore.progress import progress_bar

from ..._method import Job, Output, run_method
from .masks import fit_block, hole_canvas, hole_cut, hole_positions
from .boundary_cut import boundary_mask, strip_cut_costs
from .search import BlockSearch, pick_among, weighted_draw
from ...steps.period import PhaseTable, find_lattice, lattice_record
from ...steps.placement import ExemplarGroups, block_origins, masked_ssd_sum
from ...result import SynthesisResult
from ...steps.seams import seam_costs_from_source
from ...spec import QUILTING

__all__ = ["quilt"]

# Relative rounding of cv2.matchTemplate's expanded-form SSD in float32 (measured
# about 1e-7 of the summed energy, i.e. < 1 ulp); 64 ulps is a safe margin.
_SSD_REL_EPS = 64 * float(np.finfo(np.float32).eps)

#: Blocks under this side (an exemplar a few pixels thin), at least SLOW_BLOCKS of them, are warned
#: of: quilting then places about as many blocks as pixels (a 3 px wide strip to 512 px: 65k
#: blocks, 12 s; graph cut 0.7 s).
SMALL_BLOCK = 8
SLOW_BLOCKS = 1 << 14

#: The block search: ``"dft"`` (:mod:`synth.methods.quilting.search`, the
#: default) or ``"matchtemplate"``, the former one (a ``cv2.matchTemplate`` of the
#: whole template per block; same candidates up to float32 rounding), kept for
#: ``benchmarks/bench_production.py``'s before/after.
BLOCK_SEARCH = "dft"

#: Exemplars with at least this many block positions along each axis search a
#: coarse level first (:meth:`~synth.methods.quilting.search.BlockSearch.pick_coarse`):
#: the exact rule's transform grows with the exemplar's area, and at 1024 px it
#: made quilting slower than the peer (issue 24). Exemplars up to about 800 px
#: keep the exact rule (and their bytes). Measured in
#: ``benchmarks/bench_production.py`` (``quilting-exact``).
COARSE_SIDE = 768

#: Several exemplars: ``"all"`` searches every view for each block (the whole
#: atlas's transform) and draws among the candidates within tolerance by their
#: views' deficits; ``"few"`` searches only the ``GROUP_VIEWS`` views whose
#: shares lag most and the view most of the block's overlap was copied from,
#: each on its own spectra, with the same rule among their blocks; ``"one"``
#: draws the view first (its deficit) and searches it only. On four 256 px
#: concrete views -> 512 (seeds 1-6 in one run, ``benchmarks/bench_exemplars.py``):
#: coherence 0.0037 (0.0033-0.0039) with "all", 0.0042 (0.0037-0.0045, worse on
#: every seed) with "few" at 0.70x its CPU time (1.03x graph cut's), 0.0062 with
#: "one" (the coarse level: 0.0043): "all" stays. An atlas searched on its
#: coarse level (``GROUP_COARSE_POSITIONS``) is searched whole in either case.
GROUP_SEARCH = "all"

#: Views searched per block by their deficit (``GROUP_SEARCH`` "few"), besides
#: the view the block's overlap comes from (2: coherence 0.0041, 0.75x "all"'s CPU).
GROUP_VIEWS = 1

#: Several exemplars (``GROUP_SEARCH`` "all"): an atlas with at least as many
#: allowed block positions as one ``COARSE_SIDE`` exemplar searches a coarse level
#: first. Four 256 px views (about 200k) stay exact: there the coarse level saved
#: 24 % of the time and cost coherence (below), a bad trade at 1.7 s.
GROUP_COARSE_POSITIONS = COARSE_SIDE * COARSE_SIDE

#: Coarse translations refined per block there (``search.COARSE_CANDIDATES`` for
#: one large exemplar), chosen from the best ``GROUP_COARSE_SCREEN`` coarse ones by
#: their full-resolution bound at their own translation. On four 256 px concrete
#: views (seeds 1-6) the ``structure`` flag rose on 5 of 6 outputs with the 32 best
#: coarse refined unscreened (1 of 6 with the exact search), on none screened; the
#: price is coherence (seeds 1-3: 0.0036 exact, 0.0040 unscreened, 0.0044 screened).
GROUP_COARSE_CANDIDATES = 32
GROUP_COARSE_SCREEN = 256


def _positions(extent: int, block: int, step: int, tileable: bool, name: str) -> list[int]:
    """Block origins along one axis, and the canvas extent they cover."""
    pos = block_origins(extent, block, step, tileable=tileable)
    if not tileable:
        return pos
    # On a torus the last block must overlap the first one, so the steps are
    # spread evenly (each <= step, hence overlaps >= the requested one).
    n = len(pos)
    steps = [pos[(i + 1) % n] - pos[i] if i < n - 1 else extent - pos[i] for i in range(n)]
    if min(steps) < 1 or steps[-1] + steps[-2] < block:
        raise ParameterError(
            "size", f"a {{tileable}} output {name} of {extent} is too small for {{block=}} with overlap "
            f"{block - step}: the wrap-around overlaps would collide; use a {{size}} {name} >= "
            f"{2 * block}, a smaller {{block}}, or an {{overlap}} <= block // 2",
            {"block": block, "tileable": True})
    return pos


def _wrap_left_width(xs: list[int], block: int, Wc: int) -> int:
    """Width of the wrap-around strip at the left edge of a tileable row's first block.

    The last block of the row above reaches across the wrap into columns
    ``0 .. width-1`` of the rows the two rows share. Without a cut there, the first
    block of the next row would overwrite those pixels up to its straight left edge
    (column 0) and leave them facing that block's own pixels in column ``W - 1``:
    an unmatched straight seam on the u wrap, in every row overlap. The first
    block therefore gets a left strip as wide as that wrap overlap and is cut
    along it like any other block.
    """
    return xs[-1] + block - Wc


def _overlap_ssd(ex_pad, ex_sq, template, mask, n_pos):
    """SSD of ``template`` over the masked pixels at each of the ``n_pos`` block positions."""
    return masked_ssd_sum(ex_pad, ex_sq, template, mask)[: n_pos[0], : n_pos[1]]


def block_sizes(job: Job, block, overlap, default_block: int) -> tuple[int, int]:
    """Block and overlap under the one rule: a block larger than the exemplar is
    clamped (warning), an overlap >= the block is an error."""
    eh, ew = job.exemplar.shape[:2]
    side = min(eh, ew)
    if side < 2:
        raise ParameterError(
            "exemplar", f"the exemplar is {ew}x{eh}; quilting needs at least 2x2 pixels "
            "(blocks of at least 2)")
    asked = default_block if block is None else block
    if block is None:
        block = min(default_block, side)
    else:
        block = job.clamp("block", block, side, f"the {job.shape_text} exemplar")
    if overlap is None:
        overlap = max(1, block // 6)
    elif block < asked and overlap < asked:
        overlap = clamp_overlap(job, overlap, block)
    if overlap >= block:
        raise ParameterError(
            "overlap", f"{{overlap=}} must be smaller than the {block}-pixel {{block}}; use a "
            "smaller {overlap} or a larger {block}", {"overlap": overlap})
    H, W = job.size
    if block < SMALL_BLOCK and -(-H // (block - overlap)) * -(-W // (block - overlap)) >= SLOW_BLOCKS:
        # A strip or a thumbnail: a few pixels a block, so about as many blocks as pixels to place.
        warn(InputWarning("exemplar", f"the {job.shape_text} exemplar holds {block}-pixel blocks only: "
                          "quilting is slow and keeps no larger shapes; try {method=}", {"method": "graphcut"}))
    return block, overlap


def period_block(lattice, block: int, overlap: int, shape: tuple[int, int], free_overlap: bool) -> tuple[int, int]:
    """The default block and overlap, the block shrunk so that every block can keep the period.

    Blocks are searched over the ``(h - block + 1) x (w - block + 1)`` exemplar
    positions. On a small regular exemplar (a 48 px diamond plate: lattice
    (12, 12), (12, -12), 17 x 17 positions for 32 px blocks) some output
    positions then have no position in phase with the first block, and those
    blocks fell back to any offset: the lattice broke along their cuts. The
    largest smaller block whose positions hold an in-phase one for every output
    position (:meth:`~synth.steps.period.PhaseTable.covers`) is used instead;
    the overlap follows it when it is the default. Nothing changes when the
    positions already cover the lattice, without a lattice, or when no block
    larger than the overlap (and 1) covers it.

    Examples
    --------
    >>> from synth.steps.period import Lattice
    >>> period_block(Lattice((12, 12), (12, -12), 1.0, 0), 32, 5, (48, 48), True)
    (25, 4)
    >>> period_block(Lattice((12, 12), (12, -12), 1.0, 0), 32, 5, (96, 96), True)
    (32, 5)
    >>> period_block(None, 32, 5, (48, 48), True)
    (32, 5)
    """
    phase = PhaseTable.of(lattice)
    h, w = shape
    if phase is None or phase.covers(h - block + 1, w - block + 1):
        return block, overlap
    lo = 2 if free_overlap else max(2, overlap + 1)
    for b in range(block - 1, lo - 1, -1):
        if phase.covers(h - b + 1, w - b + 1):
            return b, (max(1, b // 6) if free_overlap else overlap)
    return block, overlap


def clamp_overlap(job: Job, overlap: int, block: int) -> int:
    """An overlap sized for a larger block than the data allows, clamped to half the
    block (one :class:`~texcore.params.ClampWarning`): ``block - 1`` would step one
    pixel per block (issue 24)."""
    return max(1, job.clamp("overlap", int(overlap), max(1, block // 2),
                            f"half the {block}-pixel block the data allows"))


def _views_to_search(deficit, groups, overlap_src, allowed) -> list[int]:
    """The views one block searches (``GROUP_SEARCH`` "few"), ascending: the
    ``GROUP_VIEWS`` allowed ones with the largest deficit (ties to the lower
    index) and the view most of the overlap's pixels ``overlap_src`` (atlas
    coordinates, (n, 2)) were copied from, so the block may continue it."""
    order = [int(v) for v in np.argsort(-np.asarray(deficit), kind="stable") if allowed[int(v)]]
    sel = set(order[:GROUP_VIEWS])
    if overlap_src.size:
        own = groups.groups[overlap_src[:, 0], overlap_src[:, 1]]
        own = own[own >= 0]
        if own.size:
            v = int(np.argmax(np.bincount(own, minlength=groups.n)))
            if allowed[v]:
                sel.add(v)
    if not sel:
        sel.add(order[0])
    return sorted(sel)


def _pick(err, tolerance, energy, rng, weights=None):
    """Index of a candidate within (1 + tolerance) of the best error (drawn by
    ``weights(cand)`` when given, :func:`~synth.methods.quilting.search.weighted_draw`)."""
    best = float(err.min())
    # When the best match is exact (best == 0) the relative rule alone would keep
    # only positions whose float32 rounding happened to give 0, so an absolute
    # margin of a few ulps of the summed energy is added.
    thr = best * (1.0 + tolerance) + _SSD_REL_EPS * energy
    cand = np.flatnonzero(err.ravel() <= thr)
    return int(cand[weighted_draw(cand, rng, weights)]), best, len(cand)


#: Fewest candidates a wrap-around block ranks by boundary-cut cost (16 and 64
#: measured worse on benchmarks/bench_tileable.py: fewer choices, or blocks whose
#: overlap error is too far from the best).
WRAP_CANDIDATES = 32


def _pick_wrap(err, ex_pad, cur, widths, n_pos, block):
    """Candidate for a block that closes the torus, by the cost of its boundary cuts.

    The last block of a row (column) of a tileable output is matched on three or
    four sides at once, so its best overlap error is larger than an interior
    block's, and a block drawn at random within tolerance of it leaves a wrap seam
    that stands out (it is what :mod:`mapping.tiling` measures). Of the
    ``WRAP_CANDIDATES`` lowest overlap errors the block whose minimum-error cuts
    are cheapest is taken instead: the error along the cut is what shows. The
    candidates are ranked by their strips cut one by one
    (:func:`synth.methods.quilting.boundary_cut.strip_cut_costs`, all in one batched programme); the
    chosen block then gets the joined cut. Deterministic (ties go to the lower
    overlap error, then the lower index).
    """
    flat = err.ravel()
    finite = np.flatnonzero(np.isfinite(flat))  # exemplar-masked blocks are +inf
    if finite.size == 0:
        finite = np.arange(flat.size)
    k = min(finite.size, WRAP_CANDIDATES)
    cand = finite[np.argpartition(flat[finite], k - 1)[:k]] if k < finite.size else finite
    cand = cand[np.lexsort((cand, flat[cand]))]
    sy, sx = np.divmod(cand, n_pos[1])
    ar = np.arange(block)
    patches = ex_pad[(sy[:, None] + ar)[:, :, None], (sx[:, None] + ar)[:, None, :]]
    costs = strip_cut_costs(((patches - cur) ** 2).sum(axis=-1), **widths)
    return int(cand[int(np.argmin(costs))]), float(flat.min()), len(cand)


#: With a regular exemplar's period kept, a block is not drawn within ``REPEAT_RADIUS`` x the block
#: side (both axes) of the exemplar position of one of the ``REPEAT_BACK`` blocks above or left of
#: it, where another in-phase position is left: the same block beside itself repeats its content a
#: step away. The period leaves one position in ``det`` (a stripes lattice: one column in its
#: period), and on a 256 px crop of scikit-image's brick wall (vertical mortar lines every 36 px)
#: the blocks copying down the exemplar stuck at its bottom edge and took the same bottom blocks
#: again and again: ladders of mortar rungs, half the blocks at 1024 beside a copy of themselves
#: (structure tail 2.5-2.8 over seeds 1-3; 1.1-1.5 over seeds 1-4 with the rule, no ladder seen).
#: A quarter block, or one block back, left ladders of two alternating blocks. Without a period the
#: rule is off: there (as a second draw away from the neighbours) it spread growing garbage
#: (flesh's cream label, a column of it on 2 of 6 seeds, became a triangle up to a third of the
#: output), while its gains were small (ground1's streaks a little weaker).
REPEAT_RADIUS = 0.5
REPEAT_BACK = 2


def _neighbour_picks(picks, by, bx):
    """The exemplar positions of the blocks above and left of block (by, bx) that are placed."""
    near = [(by - d, bx) for d in range(1, REPEAT_BACK + 1)] + [(by, bx - d) for d in range(1, REPEAT_BACK + 1)]
    return [picks[y, x] for y, x in near if y >= 0 and x >= 0 and picks[y, x, 0] >= 0]


def _away_from_neighbours(picks, by, bx, n_pos, block) -> np.ndarray:
    """The block positions (bool, ``n_pos``) farther than the repeat radius from every neighbour's pick."""
    r = int(REPEAT_RADIUS * block)
    away = np.ones(n_pos, bool)
    for py, px in _neighbour_picks(picks, by, bx):
        away[max(py - r, 0):py + r + 1, max(px - r, 0):px + r + 1] = False
    return away


# -------------------------------------------------------------------------- quilt
def _quilt_canvas(ex, ys, xs, Hc, Wc, *, block, tolerance, tileable, exemplar_tileable,
                  rng, progress, guide=None, desc="quilting", valid_pos=None, known=None, groups=None,
                  lattice=None, picked=None):
    """Cover a (Hc, Wc) canvas with blocks at origins ys x xs; returns (source, stats).

    ``guide(ex_pad, n_pos, win, mask, ov_err, energy) -> (err, energy)`` may
    replace the overlap error of every candidate (texture transfer); without it
    the error is the overlap SSD alone. ``energy`` scales the rounding margin.
    ``valid_pos`` (bool, one per block position) restricts the candidates
    (exemplar masks). ``known`` (bool (Hc, Wc)) is hole filling on ``ex`` itself:
    known pixels start filled with their own values and never change, blocks
    without a hole pixel are skipped, and the cuts keep off the known pixels
    (:mod:`synth.methods.quilting.masks`). ``groups``
    (:class:`synth.steps.placement.ExemplarGroups`): several exemplars in one
    atlas; each block is drawn from the exemplar whose share of the output lags
    most and searched within its box only. ``lattice``
    (:class:`synth.steps.period.Lattice`): a regular exemplar's period; every
    block after the first (a fill's: every block, the known pixels being the
    first copy) is drawn among the positions whose offset keeps the first
    copy's phase, where there is one, and not near the exemplar position of the blocks just above
    or left of it (``REPEAT_RADIUS``) where another is allowed.
    ``picked(sy, sx)`` is told each block's exemplar position once it is chosen (texture transfer's
    reuse penalty).
    """
    eh, ew, C = ex.shape
    if exemplar_tileable:
        ex_pad = np.pad(ex, ((0, block - 1), (0, block - 1), (0, 0)), mode="wrap")
        n_pos = (eh, ew)
    else:
        ex_pad = ex
        n_pos = (eh - block + 1, ew - block + 1)

    search = None  # the whole exemplar's, built when first needed (a few views' search may never)
    phase = PhaseTable.of(lattice)
    # The offset (source - position) every block keeps modulo the lattice: the
    # first block's, or a fill's known pixels' (themselves: 0).
    anchor = (0, 0) if phase is not None and known is not None else None
    coarse = min(n_pos) >= COARSE_SIDE and valid_pos is None and phase is None
    if known is not None and phase is None and valid_pos is not None:
        # A fill of a large image (as many allowed blocks as a COARSE_SIDE exemplar) searches
        # its coarse level first too: the exact search correlated every block with the whole
        # image (issue 24: a 2048 px fill 35 -> 12 s, its border step 1.61 -> 1.71).
        coarse = int(valid_pos.sum()) >= GROUP_COARSE_POSITIONS
    ex_sq = None if BLOCK_SEARCH == "dft" else np.ascontiguousarray((ex_pad * ex_pad).sum(axis=-1))
    out = np.zeros((Hc, Wc, C), np.float32)
    src = np.zeros((Hc, Wc, 2), np.int32)
    filled = np.zeros((Hc, Wc), bool)
    if known is not None:
        out, src, filled = hole_canvas(ex, known)
    ar = np.arange(block)
    n_y, n_x = len(ys), len(xs)
    group_ok, box_search = None, {}
    if groups is not None:
        # Exemplars that hold a whole valid block.
        group_ok = [b[2] - b[0] >= block and b[3] - b[1] >= block
                    and (valid_pos is None or bool(valid_pos[b[0]:b[2] - block + 1, b[1]:b[3] - block + 1].any()))
                    for b in groups.boxes]
    group_pos = None
    if groups is not None and GROUP_SEARCH in ("all", "few"):
        # The view whose box holds the whole block at each position (-1: none):
        # one search of the atlas per block, its candidates drawn by their views' deficits.
        group_pos = np.full(n_pos, -1, np.int32)
        for i, (y0g, x0g, y1g, x1g) in enumerate(groups.boxes):
            if group_ok[i]:
                group_pos[y0g:y1g - block + 1, x0g:x1g - block + 1] = i
        if valid_pos is not None:
            group_pos[~valid_pos] = -1
        valid_pos = group_pos >= 0
        coarse = int(valid_pos.sum()) >= GROUP_COARSE_POSITIONS
        group_flat = group_pos.ravel()
    few = group_pos is not None and GROUP_SEARCH == "few" and not coarse
    view_search = {}  # view -> (its box's search, its allowed blocks or None)
    total_cut = 0.0
    err_sum, err_px, n_cand, n_matched, exact = 0.0, 0, 0, 0, 0
    picks = np.full((n_y, n_x, 2), -1, np.int64)  # each block's exemplar position (-1: none yet)
    bar = progress_bar(n_y * n_x, desc, progress)
    for by, y0 in enumerate(ys):
        rows = (y0 + ar) % Hc
        for bx, x0 in enumerate(xs):
            cols = (x0 + ar) % Wc
            widths = dict(
                left=(xs[bx - 1] + block - x0) if bx > 0 else 0,
                top=(ys[by - 1] + block - y0) if by > 0 else 0,
                right=(x0 + block - Wc) if tileable and bx == n_x - 1 else 0,
                bottom=(y0 + block - Hc) if tileable and by == n_y - 1 else 0,
            )
            wrap_left = tileable and bx == 0 and by > 0
            if wrap_left:
                widths["left"] = _wrap_left_width(xs, block, Wc)
            if tileable:
                win = np.ix_(rows, cols)
            else:  # plain slices are views: no gather
                win = (slice(y0, y0 + block), slice(x0, x0 + block))
            free = None if known is None else ~known[win]
            if free is not None and not free.any():
                bar.update(1)
                continue
            cur = np.ascontiguousarray(out[win])
            mask = filled[win]
            # Several exemplars: every view searched, the candidates drawn by their
            # views' deficits (GROUP_SEARCH "all"); or the view drawn first
            # (ExemplarGroups.draw) and searched within its box only ("one").
            g, weights = None, None
            if group_pos is not None:
                deficit = groups.deficits(int((~mask).sum()), group_ok)
                weights = lambda cand, d=deficit: d[group_flat[cand]]  # noqa: E731
            elif groups is not None:
                g = groups.draw(int((~mask).sum()), rng, group_ok)
            wrap_block = tileable and (widths["right"] > 0 or widths["bottom"] > 0) and mask.any()
            use_few = few and mask.any() and guide is None and not wrap_block and BLOCK_SEARCH == "dft"
            if search is None and not use_few:
                search = BlockSearch(ex_pad, n_pos, block)
            src_pad, grid, at, vpos, srch = ex_pad, n_pos, (0, 0), valid_pos, search
            if anchor is not None:
                # Only the translations that keep the period (synth.steps.period), as
                # graph cut places; where none is allowed (masks), any as before.
                keep = phase.allows_grid(-y0 - anchor[0], -x0 - anchor[1], n_pos)
                if vpos is not None:
                    keep &= vpos
                if keep.any():
                    # Nor beside a copy of itself (REPEAT_RADIUS), where another is allowed.
                    away = keep & _away_from_neighbours(picks, by, bx, n_pos, block)
                    vpos = away if away.any() else keep
            if g is not None:
                y0g, x0g, y1g, x1g = groups.boxes[g]
                src_pad, at = ex_pad[y0g:y1g, x0g:x1g], (y0g, x0g)
                grid = (y1g - y0g - block + 1, x1g - x0g - block + 1)
                if valid_pos is not None:
                    vpos = valid_pos[y0g:y0g + grid[0], x0g:x0g + grid[1]]
                if g not in box_search:  # the box's spectra, once
                    box_search[g] = BlockSearch(np.ascontiguousarray(src_pad), grid, block)
                srch = box_search[g]
            if mask.any() and guide is None and not wrap_block and BLOCK_SEARCH == "dft":
                # The same rule as _pick, on exact errors, without a full error map.
                energy = 2.0 * float((cur * cur)[mask].sum())
                if use_few:
                    # A few views, each on its own box's spectra (a quarter of the atlas's
                    # transform for four views): those lagging most, and the overlap's own.
                    sel = _views_to_search(deficit, groups, src[win][mask], group_ok)
                    for v in sel:
                        if v not in view_search:
                            y0g, x0g, y1g, x1g = groups.boxes[v]
                            gv = (y1g - y0g - block + 1, x1g - x0g - block + 1)
                            ok_v = group_pos[y0g:y0g + gv[0], x0g:x0g + gv[1]] == v
                            view_search[v] = (BlockSearch(np.ascontiguousarray(ex_pad[y0g:y1g, x0g:x1g]), gv, block),
                                              None if ok_v.all() else ok_v)
                    s_i, i, best, k = pick_among(
                        [view_search[v] for v in sel], cur, mask, tolerance, _SSD_REL_EPS * energy, rng,
                        weights=np.asarray(deficit)[sel].__getitem__)
                    y0g, x0g = groups.boxes[sel[s_i]][:2]
                    gw = view_search[sel[s_i]][0].n_pos[1]
                    idx = (i // gw + y0g) * n_pos[1] + i % gw + x0g
                elif coarse and g is None:
                    idx, best, k = srch.pick_coarse(
                        cur, mask, tolerance, _SSD_REL_EPS * energy, rng, valid=vpos, weights=weights,
                        candidates=None if group_pos is None else GROUP_COARSE_CANDIDATES,
                        screen=None if group_pos is None else GROUP_COARSE_SCREEN)
                else:
                    idx, best, k = srch.pick(cur, mask, tolerance, _SSD_REL_EPS * energy, rng, vpos, weights)
            else:
                if mask.any() and BLOCK_SEARCH != "dft":
                    err = _overlap_ssd(np.ascontiguousarray(src_pad),
                                       np.ascontiguousarray(ex_sq[at[0]:at[0] + src_pad.shape[0],
                                                                  at[1]:at[1] + src_pad.shape[1]]),
                                       cur, mask.astype(np.float32), grid)
                    energy = 2.0 * float((cur * cur)[mask].sum())
                elif mask.any():
                    err = srch.ssd(cur, mask)
                    energy = 2.0 * float((cur * cur)[mask].sum())
                else:
                    err = np.zeros(grid, np.float32)
                    energy = 0.0
                if guide is not None:
                    err, energy = guide(ex_pad, n_pos, win, mask, err, energy)
                if vpos is not None:
                    err = np.where(vpos, err, np.inf)
                if wrap_block:
                    idx, best, k = _pick_wrap(err, src_pad, cur, widths, grid, block)
                else:
                    idx, best, k = _pick(err, tolerance, energy, rng, weights)
            idx = (idx // grid[1] + at[0]) * n_pos[1] + idx % grid[1] + at[1]
            sy, sx = divmod(idx, n_pos[1])
            picks[by, bx] = sy, sx
            if picked is not None:
                picked(sy, sx)
            if phase is not None and anchor is None:
                anchor = (sy - y0, sx - x0)
            if group_pos is not None and group_pos[sy, sx] >= 0:
                groups.draws[int(group_pos[sy, sx])] += 1
            patch = ex_pad[sy: sy + block, sx: sx + block]
            if mask.any():
                e = ((patch - cur) ** 2).sum(axis=-1)
                if wrap_left:
                    # Only the top rows of the wrap strip are filled yet: elsewhere the
                    # cut is free (those pixels are new whatever side they fall on).
                    e[~mask] = 0.0
                if free is None:
                    new, cut_cost = boundary_mask(e, **widths)
                else:
                    new, cut_cost = hole_cut(e, free, widths)
                new |= ~mask  # defensive: nothing unfilled may stay empty
                total_cut += cut_cost
                n_ov = int(mask.sum())
                err_sum += float(e[mask].sum())
                err_px += n_ov
                exact += best <= _SSD_REL_EPS * energy
                n_cand += k
                n_matched += 1
            else:
                new = np.ones((block, block), bool)
            if free is not None:
                new &= free
            ny, nx = np.nonzero(new)
            oy, ox = rows[ny], cols[nx]
            if groups is not None:
                was = filled[oy, ox]
                groups.count(src[oy[was], ox[was]], -1)
                groups.count(np.stack([(sy + ny) % eh, (sx + nx) % ew], -1))
            out[oy, ox] = patch[ny, nx]
            src[oy, ox, 0] = (sy + ny) % eh
            src[oy, ox, 1] = (sx + nx) % ew
            filled[win] = True
            bar.update(1)
    bar.close()

    stats = dict(
        blocks=n_y * n_x,
        grid=[n_y, n_x],
        mean_overlap_error=err_sum / err_px if err_px else 0.0,
        total_cut_cost=total_cut,
        mean_candidates=n_cand / n_matched if n_matched else 0.0,
        exact_matches=int(exact),
    )
    return src, stats


def quilt(
    exemplar,
    size,
    *,
    block: int | None = None,
    overlap: int | None = None,
    tolerance: float = 0.1,
    tileable: bool = False,
    exemplar_tileable: bool = False,
    blend: str = "auto",
    seed=0,
    mask=None,
    exemplar_mask=None,
    exemplar_groups=None,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
    period: bool = True,
) -> SynthesisResult:
    """Synthesize a texture by image quilting.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        The example texture (float in [0, 1], or integers scaled by their range).
    size : int or (int, int) or None
        Output (height, width); an int means square. Any size: the grid of blocks
        is synthesized larger and cropped. With ``mask``: None or the exemplar's
        own size.
    block : int, optional
        Block side, >= 2. Default ``min(32, h, w)``. A block larger than the
        exemplar is clamped to its smaller side with a
        :class:`~texcore.params.ClampWarning` (recorded in ``diagnostics["clamped"]``).
        With ``period`` on a small regular exemplar, the default is the largest
        smaller block whose positions keep the period everywhere
        (:func:`period_block`; a 48 px diamond plate of 24 px periods: 25).
    overlap : int, optional
        Overlap between neighbouring blocks, 1..block-1 (an overlap >= the block
        is an error). Default ``block // 6`` (at least 1), as in the paper.
    tolerance : float
        Candidates are the exemplar blocks whose overlap error is at most
        ``best * (1 + tolerance) + eps``; one is chosen uniformly. ``eps`` is
        64 float32 ulps of the overlap's energy (``2 * sum(overlap**2)``), above
        the rounding of the float32 expanded-form SSD, so that when the best match
        is exact (``best == 0``, e.g. the exemplar's own continuation) every exact
        match is kept rather than only those whose rounding happened to give 0.
        Default 0.1 (the paper's value); must be finite and >= 0.
    tileable : bool
        Make the output tile seamlessly: the last column (row) of blocks also
        overlaps the first one across the wrap-around and is cut against it. The
        block steps are then spread evenly over the output size (overlaps are at
        least ``overlap``); each side must be large enough that the wrap overlaps
        do not collide (about ``2 * block``). The first block of each row is also
        cut against the strip the row above laid across the wrap, and the blocks
        that close the torus (matched on three or four sides) take, of the
        ``WRAP_CANDIDATES`` lowest overlap errors, the one with the cheapest cuts
        rather than a random one within tolerance, so the wrap seams are no worse
        than the interior ones (``benchmarks/bench_tileable.py``).
    exemplar_tileable : bool
        The exemplar itself tiles: blocks may wrap around its border.
    blend : {"auto", "none", "poisson"}
        Gradient-domain blending of the seams (:mod:`synth.steps.blend`): ``"auto"`` a hole
        fill's, whose known pixels (kept bit-identical) cannot move to meet it, unless the
        image is of flat colours (:func:`texcore.colour.flat_colours`: a blend would smear its
        edges); ``"poisson"`` every output's; blended pixels get ``source = -1``.
    seed : int or numpy.random.Generator
        Randomness; same input, parameters and seed give the same bytes.
    channel_axis : int or None
        Axis of the channels (None: 2-D grayscale).
    progress : bool
        Show a progress bar on stderr (when it is a terminal).
    allow_large : bool
        Skip the memory guard.
    mask : array_like of bool, (h, w), optional
        Hole filling: True marks the pixels of ``exemplar`` to synthesize from the
        rest of it. Blocks are laid on a grid over the hole's bounding box (plus
        one overlap of context; the whole image, toroidally, with ``tileable``),
        blocks without hole pixels are skipped, each block is matched against the
        known and already filled pixels of its window, candidates are the blocks
        lying wholly in the known pixels, and the minimum-error cuts keep off the
        known pixels. Known pixels come out bit-identical with ``source`` pointing
        at themselves. The default block shrinks (by 3/4 steps, down to 4) until
        one fits the known pixels.
    exemplar_mask : array_like of bool, (h, w), optional
        Exemplar pixels never to copy (True = hidden, e.g. alpha 0): a block
        containing one is never a candidate. An error when it hides every pixel
        or leaves no whole block.
    exemplar_groups : ndarray of int, (h, w), optional
        Several exemplars packed into one atlas
        (:func:`synth.compose.exemplars.synthesize_exemplars` passes it): the
        exemplar each pixel belongs to, -1 for none (each one's pixels fill its
        bounding box). Each block comes from one exemplar, drawn in proportion
        to how far its share of the output lags its share of the atlas
        (:class:`synth.steps.placement.ExemplarGroups`): every exemplar is
        searched, and among the candidates within tolerance (blocks lying
        wholly in one exemplar) one is drawn with probability proportional to
        its exemplar's deficit.
    period : bool
        Keep a regular exemplar's period: when its autocorrelation has a
        lattice of peaks (:func:`synth.steps.period.find_lattice`: brick
        courses, tiles), every block after the first is drawn among the
        positions whose offset (exemplar position minus output position)
        differs from the first block's by a lattice vector, so mortar lines run
        on across every cut (the tolerance rule applies among those). An
        exemplar without a significant period (grass, gravel, bark, smoke) is
        quilted as with False, with the same bytes; so are several exemplars.
        A tileable output whose size holds no whole number of periods still jogs
        at the wrap: an ``InputWarning`` names the nearest size that does
        (``diagnostics["period_size"]``). ``diagnostics["lattice"]``: the lattice
        used (None: none).

    Returns
    -------
    SynthesisResult
        ``image == exemplar[source]`` exactly (no blending); ``seam_cost`` from
        :func:`synth.steps.seams.seam_costs_from_source`; diagnostics ``blocks``,
        ``grid``, ``mean_overlap_error`` (mean squared error per overlap pixel of
        the chosen blocks, summed over channels), ``total_cut_cost`` (sum of the
        squared-difference error along all cuts), ``mean_candidates`` (per block
        with an overlap), ``exact_matches`` (blocks whose best overlap error was 0,
        typically the exemplar's own continuation), ``seam_cost_total`` (sum of
        ``seam_cost``).

    Raises
    ------
    ValueError
        Bad image, size or parameters (block, overlap out of range, negative or
        non-finite tolerance, tileable output too small for the block), or too much
        memory needed.

    Notes
    -----
    The block search (:mod:`synth.methods.quilting.search`) correlates each
    block's overlap with the exemplar by DFT on its cached spectrum and applies
    the tolerance rule to exact errors. On exemplars with ``COARSE_SIDE`` (768)
    block positions or more along each axis (about 800 px) it ranks the blocks
    on a half-resolution level first and applies the rule to the exact errors
    of the best ranked ones and their neighbours, so a 1024 px exemplar costs
    about what a 512 px one does. With ``exemplar_groups`` every exemplar is
    searched for each block, and the candidate is drawn in proportion to its
    exemplar's deficit; an atlas with ``GROUP_COARSE_POSITIONS`` allowed
    blocks or more (as many as one ``COARSE_SIDE`` exemplar has; four 256 px
    views have a third of that) is ranked on its half-resolution level first,
    and the best ``GROUP_COARSE_CANDIDATES`` of its best
    ``GROUP_COARSE_SCREEN`` are refined as above.

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((48, 48, 3), dtype=np.float32)
    >>> res = quilt(ex, (64, 80), block=16, seed=1)
    >>> res.image.shape, bool((res.image == ex[res.source[..., 0], res.source[..., 1]]).all())
    ((64, 80, 3), True)
    """
    return run_method(
        QUILTING, _core, exemplar, size, seed=seed, tileable=tileable, channel_axis=channel_axis,
        progress=progress, allow_large=allow_large, mask=mask, exemplar_mask=exemplar_mask,
        params=QUILTING.arguments(locals()),
    )


def _core(job: Job) -> Output:
    p = job.params
    ex = job.exemplar
    block, overlap = block_sizes(job, p["block"], p["overlap"], 32)
    tolerance, exemplar_tileable, tileable = p["tolerance"], p["exemplar_tileable"], job.tileable
    H, W = job.size
    eh, ew, C = ex.shape
    valid_pos, known = None, None
    # A regular exemplar's period (synth.steps.period), as graph cut keeps it; an
    # atlas of several exemplars has no one period.
    lattice = None
    if p["period"] and p.get("exemplar_groups") is None:
        # A fill's period is its known pixels', whatever the hole holds (a seamless band's holds
        # the image's own wrap, read as given).
        fill = job.mask is not None and not tileable
        lattice = find_lattice(ex, known=~job.mask if fill else None)
    job.check_wrap(lattice)
    if job.mask is not None or (job.exemplar_mask is not None and job.exemplar_mask.any()):
        block, overlap, valid_pos = fit_block(job, block, overlap, p["block"] is None,
                                              p["overlap"] is None, exemplar_tileable)
    elif p["block"] is None and not exemplar_tileable:
        block, overlap = period_block(lattice, block, overlap, (eh, ew), p["overlap"] is None)
    step = block - overlap
    if job.mask is not None and not tileable:
        ys, xs = hole_positions(job.mask, block, step)
        Hc, Wc = H, W
    else:
        ys = _positions(H, block, step, tileable, "height")
        xs = _positions(W, block, step, tileable, "width")
        Hc = H if tileable else ys[-1] + block
        Wc = W if tileable else xs[-1] + block
    if job.mask is not None:
        known = ~job.mask
    groups = p.get("exemplar_groups")
    if groups is not None:
        if np.shape(groups) != (eh, ew):
            raise ParameterError("exemplar_groups", f"{{exemplar_groups}} must have the exemplar's shape "
                                 f"{(eh, ew)}, got {np.shape(groups)}")
        if job.mask is not None:
            raise ParameterError("exemplar_groups", "{exemplar_groups} does not combine with a {mask}")
        groups = ExemplarGroups(groups, None if job.exemplar_mask is None else ~job.exemplar_mask)
    check_memory(
        Hc * Wc * (24 * C + 64), what=f"a {W}x{H} quilted output", allow_large=job.allow_large
    )
    src, stats = _quilt_canvas(
        ex, ys, xs, Hc, Wc, block=block, tolerance=tolerance, tileable=tileable,
        exemplar_tileable=exemplar_tileable, rng=job.rng, progress=job.progress,
        valid_pos=valid_pos, known=known, groups=groups, lattice=lattice,
    )
    stats["lattice"] = lattice_record(lattice)
    src = np.ascontiguousarray(src[:H, :W])
    image = pixels_at(ex, src[..., 0], src[..., 1])  # exact provenance by construction
    seam = seam_costs_from_source(
        src, ex, tileable=tileable, exemplar_tileable=exemplar_tileable
    )
    return Output(
        image=image, source=src, seam_cost=seam, diagnostics=stats,
        params=dict(block=block, overlap=overlap, tolerance=tolerance,
                    exemplar_tileable=exemplar_tileable, exemplar_groups=groups is not None,
                    period=bool(p["period"])),
    )
