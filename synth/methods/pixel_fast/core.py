"""Fast multiresolution pixel synthesis with (k-)coherence, parallel and vectorised.

The output is a map of exemplar coordinates (the provenance map) refined coarse to fine over a
Gaussian pyramid (Lefebvre & Hoppe 2005): block start at the coarsest level, coordinate
upsampling, jitter, then correction passes in 2x2 sub-passes whose candidates are the neighbours'
coherent sources (Ashikhmin), their similarity sets (k-coherence, Tong et al.) and, at the coarse
levels, a full search, compared on PCA-reduced appearance-space neighbourhoods (Lefebvre & Hoppe
2006) with an occurrence penalty (Kaspar et al. 2015). Every output pixel is a bit-exact copy:
``image == exemplar[source]``. How each step works, why, and how the defaults were chosen:
``docs/pixel_fast.md``.

The steps live beside this loop: ``levels`` (the pyramid and each level's tables),
``search`` (the best-match search), ``correct`` (the correction passes).
"""
from __future__ import annotations

import functools

import numpy as np

from texcore.arrays import pixels_at
from texcore.background import beside
from texcore.blas import single_thread_blas
from texcore.memory import check_memory, release_freed
from texcore.params import ParameterError, largest_odd
from texcore.progress import progress_bar

from ..._method import Job, Output, run_method
from .masks import PixelConstraints, hole_levels
from .codes import quantized, table_rows
from .levels import (_SEARCH_DIMS, _Level, _Views, _compared_len, _compact_tables, _level_features,
                     _pyramid)
from .search import _CHUNK, _ROWS, _full_search
from .correct import _correct, _match_error, _verbatim_fraction
from ...steps.masks import smooth_fill, valid_sources
from ...steps.period import PhaseTable, find_lattice, lattice_record, wrapping_lattice
from ...result import SynthesisResult
from ...steps.seams import seam_costs_from_source
from ...spec import PIXEL_FAST

__all__ = ["pixel_fast"]

#: The coarsest exemplar level keeps at least this many pixels per side, so the
#: random initialisation has enough distinct neighbourhoods to organise.
_MIN_COARSE_SIDE = 12
#: Weight of the occurrence penalty at the coarse levels (relative distance
#: increase per unit of over-use); see ``_occurrence_penalty``.
_OCCURRENCE = 0.3
#: Side of the coarsest level's initial verbatim blocks, as a fraction of the
#: coarsest exemplar side; see ``_initial_map``.
_INIT_BLOCK = 0.25


def _initial_map(oh: int, ow: int, lh: int, lw: int, rng, phase: PhaseTable | None = None) -> np.ndarray:
    """Coarsest-level coordinate map.

    ``_INIT_BLOCK == 0``: every pixel a uniformly random exemplar location.
    Otherwise the output is tiled by square blocks of side ``_INIT_BLOCK``
    times the exemplar side, each a verbatim copy from a random offset: the
    output then starts with the exemplar's own histogram and structure, where
    independent random pixels are pulled by the correction towards the
    texture's dominant mode (a rare colour washes out). With a ``phase`` (the
    exemplar's period at this level, :class:`synth.steps.period.PhaseTable`)
    each block's offset is moved to the nearest one in the first block's
    phase, so the blocks start with aligned courses.
    """
    if _INIT_BLOCK <= 0:
        return np.stack(
            [rng.integers(0, lh, size=(oh, ow)), rng.integers(0, lw, size=(oh, ow))], axis=-1,
        ).astype(np.int32)
    b = max(1, min(lh, lw, round(_INIT_BLOCK * min(lh, lw))))
    ny, nx = -(-oh // b), -(-ow // b)
    oy = rng.integers(0, lh - b + 1, size=(ny, nx))
    ox = rng.integers(0, lw - b + 1, size=(ny, nx))
    if phase is not None:
        py, px = np.mgrid[0:lh - b + 1, 0:lw - b + 1]
        for i in range(ny):
            for j in range(nx):
                ok = phase.allows(py - i * b - int(oy[0, 0]), px - j * b - int(ox[0, 0]))
                if ok.any():
                    d = np.maximum(np.abs(py - oy[i, j]), np.abs(px - ox[i, j]))
                    f = int(np.argmin(np.where(ok, d, d.max() + 1)))
                    oy[i, j], ox[i, j] = py.flat[f], px.flat[f]
    yy, xx = np.arange(oh), np.arange(ow)
    S = np.empty((oh, ow, 2), np.int32)
    S[..., 0] = oy[yy // b][:, xx // b] + (yy % b)[:, None]
    S[..., 1] = ox[yy // b][:, xx // b] + (xx % b)[None, :]
    return S


def _upsampled(S, oh, ow, lh, lw, jitter, rng, cons=None) -> np.ndarray:
    """The next finer level's coordinate map: child (2y + dy, 2x + dx) continues its
    parent's copy at 2 S + (dy, dx), a ``jitter`` share of the pixels moved by up
    to one pixel. ``cons``: (:class:`synth.methods.pixel_fast.masks.PixelConstraints`,
    level index)."""
    up = np.repeat(np.repeat(S, 2, axis=0), 2, axis=1)[:oh, :ow]
    up *= 2
    up[..., 0] += (np.arange(oh) % 2)[:, None].astype(np.int32)
    up[..., 1] += (np.arange(ow) % 2)[None, :].astype(np.int32)
    base = None if cons is None else np.stack(
        [np.clip(up[..., 0], 0, lh - 1), np.clip(up[..., 1], 0, lw - 1)], axis=-1)
    if jitter > 0:
        # The same draws as rng.random((oh, ow)) in one call (doubles come one
        # after another from the stream), without its float64 plane.
        moved = np.empty((oh, ow), bool)
        rows = max(1, (1 << 16) // max(ow, 1))
        for y0 in range(0, oh, rows):
            moved[y0:y0 + rows] = rng.random((min(rows, oh - y0), ow)) < jitter
        # The moves in bands of rows too: the same draws as one int64 call of
        # (oh, ow, 2) (the 32-bit draws' leftover half is the generator's state),
        # without its 16 MB at 1024 x 1024, the peak of the finest level's start.
        for y0 in range(0, oh, rows):
            step = rng.integers(-1, 2, size=(min(rows, oh - y0), ow, 2))
            step *= moved[y0:y0 + rows, :, None]
            np.add(up[y0:y0 + rows], step, out=up[y0:y0 + rows], casting="unsafe")  # -1..1: exact
        del moved, step
    up[..., 0] = np.clip(up[..., 0], 0, lh - 1)
    up[..., 1] = np.clip(up[..., 1], 0, lw - 1)
    if cons is not None:
        up = cons[0].upsampled(cons[1], base, up)
    return np.ascontiguousarray(up)


def _build_level(li, *, pyr, feats, window, k, pca_dims, cons):
    """Level ``li``'s tables (:class:`_Level`) and a fill's stand-ins for its hole
    border (:meth:`PixelConstraints.alias`): work on the exemplar alone."""
    exl, app = pyr[li], feats[li]
    lh, lw = exl.shape[:2]
    lev = _Level(exl, largest_odd(min(window, lh, lw)), min(k, lh * lw), pca_dims, app)
    alias = None if cons is None else cons.alias(
        li, functools.partial(table_rows, lev.feat, dims=_SEARCH_DIMS), lev.window)
    return lev, alias


def _finest_ahead(build, levels: int, fill: bool):
    """For a hole fill, the finest level's tables built on a second thread (one BLAS
    thread, as the method's own products) while the coarse levels are filled: a
    :class:`texcore.background.Beside`, or None (built in line).

    Not for syntheses: their correction already runs on two threads, and the tables
    built early sit under the upsampling's output-sized temporaries (512 -> 1024:
    137 -> 143 B/px, 4 % faster)."""
    if levels < 2 or not fill:
        return None
    return beside(build, levels - 1, one_blas_thread=True, name="texsynth-pixel-fast-tables")


def _synthesize(pyr, shapes, window, k, passes, jitter, kappa, pca_dims, tileable, rng, bar,
                windows, level_passes, stats, cons=None, lattice=None, views=None):
    """The coarse-to-fine loop; returns the final coordinate map and finest level
    (its search tables dropped, :meth:`_Level.drop_tables`).

    ``cons`` (:class:`synth.methods.pixel_fast.masks.PixelConstraints`) carries exemplar
    masks and hole filling. ``lattice`` (:class:`synth.steps.period.Lattice`, of
    the finest level) keeps the exemplar's period at every level where it is
    whole pixels (the lattice divided by the level's scale is integral and not
    trivial): the coarsest level's blocks start in one phase, and each level's
    candidates keep the phase most of its pixels have (upsampling doubles an
    offset, so a phase kept at one level is kept at the next). ``views``
    (:class:`_Views`): several exemplars in one atlas, the lagging ones favoured
    at the coarse levels."""
    S = None
    lev = None
    # Int8 tables where they would be large (``_compact_tables``), hole fills included;
    # not with exemplar masks or k > 1, which keep their own tables.
    feats = _level_features(pyr)
    if k == 1 and (cons is None or cons.known is not None):
        for li, (exl, (oh, ow)) in enumerate(zip(pyr, shapes)):
            if _compact_tables(*exl.shape[:2], oh, ow):
                # As codes at once (_Level): the float32 vectors (a 1024 px
                # exemplar's are 32 MB) are not held through the coarse levels.
                feats[li] = quantized(feats[li])
                release_freed()
    build = functools.partial(_build_level, pyr=pyr, feats=feats, window=window, k=k,
                              pca_dims=pca_dims, cons=cons)
    ahead = _finest_ahead(build, len(pyr), cons is not None and cons.known is not None)
    for li in range(len(pyr)):
        # Indexed, not zipped: zip's reused result tuple would hold this level's
        # vectors after the level drops them.
        exl, (oh, ow) = pyr[li], shapes[li]
        lh, lw = exl.shape[:2]
        last = li == len(pyr) - 1
        # The coarser level's tables go before this level's are built: S carries
        # all it passes on, and its projection chunks would stack on them.
        lev = None
        fresh = S is None
        if not fresh:
            # Before this level's tables too: the upsampling's output-sized
            # temporaries were the peak of a 512 -> 1024 run on top of them.
            S = _upsampled(S, oh, ow, lh, lw, jitter, rng, None if cons is None else (cons, li))
            npass = passes
            release_freed()
        lev, alias = ahead.result() if last and ahead is not None else build(li)
        windows.append(lev.window)
        table = PhaseTable.of(lattice, 1 << (len(pyr) - 1 - li))
        if fresh and cons is not None:
            # Masks and holes start from their own valid coordinates (a hole's in the known
            # pixels' phase, where the period is kept).
            S = cons.init(li, exl, oh, ow, lev.window, tileable, rng)
            if table is not None:
                cons.in_phase(li, S, table.lattice, tileable)
            npass = passes + 2
        elif fresh:
            S = _initial_map(oh, ow, lh, lw, rng, table)
            npass = passes + 2
        level_passes.append(npass)
        valid = None if cons is None else cons.valid_flat(li)
        free = None if cons is None else cons.free(li)
        # The finest level only repairs seams between copies already placed;
        # balancing there cost coherence on the benchmark for no completeness.
        occ = 0.0 if last else _OCCURRENCE
        # Coarse levels also search the whole exemplar, where that is cheap
        # (masks keep their own candidate rules, synth.methods.pixel_fast.masks).
        full = cons is None and _full_search(lh, lw, oh, ow)
        phase = None
        if table is not None:
            yy, xx = np.ogrid[0:oh, 0:ow]
            phase = (table, table.anchor(S[..., 0] - yy, S[..., 1] - xx))
        # Several exemplars: the lagging views favoured where the occurrence
        # penalty applies (their shares are settled by the finest level).
        view_occ = None if views is None or last else functools.partial(views.penalty, li=li)
        for p in range(npass):
            _correct(S, lev, tileable, stats if (last and p == npass - 1) else None, kappa,
                     occurrence=occ, valid=valid, free=free, alias=alias, exhaustive=full, phase=phase,
                     bar=bar, view_occ=view_occ)
            release_freed()  # the pass's freed temporaries, before the next pass's
        feats[li] = None  # this level's vectors
        if not last:
            pyr[li] = None  # and its exemplar (the caller's list: it reads none after)
    # The finest level's tables are the largest arrays of the run (a 1024 px
    # exemplar: 144 MB); the match error and the detectors that follow do not
    # read them.
    del feats, alias, valid
    lev.drop_tables()
    release_freed()
    return S, lev


def pixel_fast(
    exemplar,
    size,
    *,
    window: int = 7,
    candidates: int = 1,
    levels: int | None = None,
    passes: int = 2,
    jitter: float = 0.1,
    kappa: float = 1.0,
    pca_dims: int = 24,
    blend: str = "auto",
    tileable: bool = False,
    seed=0,
    mask=None,
    exemplar_mask=None,
    exemplar_groups=None,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
    period: bool = True,
) -> SynthesisResult:
    """Synthesize a texture quickly with parallel multiresolution (k-)coherence.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        Example texture, float in [0, 1] (or integer, scaled by its dtype), any
        channel count 1..16 (alpha is synthesized like colour).
    size : int or (int, int)
        Output ``(height, width)``; an int means square.
    window : int
        Odd side of the neighbourhood compared at every level (default 7). A
        window larger than the exemplar is clamped to the largest odd side that
        fits, with a :class:`~texcore.params.ClampWarning`; per level it is
        further clamped to the level (so a 1x1 or 2xN exemplar runs with
        ``window=1``, which is plain random sampling of pixels); the values used
        are in ``diagnostics["windows"]``.
    candidates : int
        ``k`` of k-coherence (renamed from ``k``, which graph cut uses for its
        temperature): the size of each exemplar location's similarity set,
        counting the location itself (Lefebvre & Hoppe's convention). ``1`` (default) is pure
        coherence (Ashikhmin): 9 candidates per pixel, the shifted sources of
        its 3x3 neighbours. ``k > 1`` adds each one's ``k - 1`` most similar
        exemplar locations (k-coherence, 9k candidates). On the benchmark
        textures ``k > 1`` cost 1.5-2.5x the time without lowering patch
        coherence error, hence the default. Clamped to the exemplar's pixel count.
    levels : int or None
        Pyramid levels. ``None`` picks the most levels whose coarsest exemplar
        keeps both sides >= 12 pixels (so 4 for 128x128, 3 for 48x48 and 64x64,
        1 for exemplars under 24 pixels a side; for hole filling >= 48 pixels and
        the hole at least 6 pixels deep there, or 3 where a long, thin hole would make the
        exact fill of that level large, :func:`synth.methods.pixel_fast.masks.hole_levels`;
        with masks, lowered until the coarsest level keeps pixels that may be
        copied); an explicit value is clamped so
        no level is below 1x1, with a :class:`~texcore.params.ClampWarning`.
        More levels give larger verbatim copies (lower patch coherence error but
        flagged as verbatim copying by :mod:`synth.detect`); fewer, smaller
        structures.
    passes : int
        Correction passes per level (default 2). The coarsest level, which
        starts from random coordinates, gets ``passes + 2``.
    jitter : float
        Fraction in [0, 1] of coordinates displaced by one exemplar pixel (in a
        random direction) after each upsampling, before the correction
        (default 0.1). It shortens verbatim copies and lets the correction move
        seams to where the copies agree (on the benchmark textures it lowered
        the seam visibility ratio from 1.3-2.5 to 1.1-1.3), at some cost
        in patch coherence.
    kappa : float
        Coherence bias for ``k > 1`` (Hertzmann et al.'s kappa): the distance of
        a similarity-set alternative is multiplied by ``1 + kappa``, so it wins
        only when clearly better than continuing a neighbour's copy. Default 1.
        No effect when ``k == 1``.
    pca_dims : int
        Dimensions of the PCA space in which neighbourhoods are compared
        (default 24; capped at ``window**2 * C``). The share of neighbourhood
        variance kept is ``diagnostics["pca_variance"]``.
    blend : {"auto", "none", "poisson"}
        Gradient-domain blending of the seams (:mod:`synth.steps.blend`): ``"auto"`` a hole
        fill's, whose known pixels (kept bit-identical) cannot move to meet it, unless the
        image is of flat colours (:func:`texcore.colour.flat_colours`: a blend would smear its
        edges); ``"poisson"`` every output's; blended pixels get ``source = -1``.
    tileable : bool
        Toroidal output neighbourhoods, so the result wraps seamlessly
        (horizontally and vertically). The origin of the torus is then a
        random pixel, so the wrap is not a line of the synthesis grid, where
        seams gather.
    seed : int or numpy.random.Generator
        Randomness; same input, parameters and seed give the same bytes.
    channel_axis : int or None
        Channel axis of a 3-D exemplar; ``None`` for 2-D grayscale.
    progress : bool
        Show a progress bar (over the correction passes of every level, in pixels) on stderr when it is a
        terminal.
    allow_large : bool
        Skip the memory check.
    mask : array_like of bool, (h, w), optional
        Hole filling: True marks the pixels of ``exemplar`` to synthesize from its
        other pixels; ``size`` must be None or (h, w). Known pixels are fixed at
        every level as their own coordinates; the hole is filled at the coarsest
        level by exact Efros-Leung and refined with coherence at every finer
        level, where the known pixels touching the hole offer the coordinate of
        their best match elsewhere as candidate. Known pixels come out
        bit-identical, ``source`` pointing at themselves.
    exemplar_mask : array_like of bool, (h, w), optional
        Exemplar pixels never to copy (True = hidden, e.g. alpha 0): no
        coordinate points at one, at any level (a coarse pixel is a source only
        when all its children may be; jitter onto one is undone). An error when
        it hides every pixel.
    period : bool
        Keep a regular exemplar's period: when its autocorrelation has a
        lattice of peaks (:func:`synth.steps.period.find_lattice`: brick
        courses, tiles), the coarsest level's blocks start at offsets
        (exemplar position minus output position) that differ by lattice
        vectors, and at every level where the lattice is whole pixels the
        candidates (coherent and full-search) are limited to offsets in the
        phase most pixels have; a pixel with no such candidate chooses as
        without. So mortar lines run on where copies meet. A hole fill keeps
        the phase of the known pixels (the lattice read from them alone); a
        tileable fill (a seamless band) only
        where the image holds a whole number of periods (read from the image as
        given). A tileable output whose size holds none jogs at the wrap: an
        ``InputWarning`` names the nearest size that does
        (``diagnostics["period_size"]``). An exemplar without a significant
        period (grass, gravel, smoke) and an exemplar mask are synthesized as
        with False, with the same bytes.
        ``diagnostics["lattice"]``: the lattice used (None: none).
    exemplar_groups : ndarray of int, (h, w), optional
        Several exemplars packed into one atlas
        (:func:`synth.compose.exemplars.synthesize_exemplars` passes it): the
        exemplar each pixel belongs to, -1 for none. At the coarse levels a
        view holding less than its share of the atlas's copyable area has its
        candidates' distances scaled by how far it lags (``_Views.penalty``),
        so every view contributes, as graph cut's and quilting's placements
        are drawn by their views' deficits. Not with ``mask``; the period is
        not kept (an atlas has no one period).

    Returns
    -------
    SynthesisResult
        ``method="pixel-fast"``; ``source`` is the final coordinate map and
        ``image == exemplar[source]`` exactly. Diagnostics:

        - ``levels``, ``passes`` (per level, coarse to fine), ``windows`` (per
          level), ``candidates`` (effective);
        - ``match_error``: mean squared colour difference per window pixel and
          channel between each output neighbourhood and its source's exemplar
          neighbourhood, at the finest level (0 for a verbatim copy);
        - ``coherent_fraction``: share of pixels whose choice in the last pass
          was a coherent candidate ``S[p + d] - d`` (1 when ``k == 1``);
        - ``verbatim_fraction``: share of pixels whose whole window is one
          verbatim copy of the exemplar;
        - ``pca_variance``: share of neighbourhood variance (of the
          appearance-space vectors) kept by the PCA space at the finest level;
        - ``origin``: ``[dy, dx]``, where the synthesis grid's origin lies in a
          tileable output (``[0, 0]`` otherwise); ``np.roll(image, (-dy, -dx),
          axis=(0, 1))`` is the output as synthesized.

        ``seam_cost`` holds the Kwatra seam costs implied by the provenance.

    Raises
    ------
    ValueError
        Bad exemplar (empty, NaN, out of range), size < 1, even or non-int
        window, ``candidates < 1``, ``levels < 1``, ``passes < 0``, ``jitter`` outside
        [0, 1], ``kappa < 0``, ``pca_dims < 1``, or too little memory.

    Notes
    -----
    Time is linear in the output area (the skipped verbatim interiors make it
    sub-linear in practice). Exemplar preprocessing (PCA per level; for
    ``k > 1`` the k-d tree search) is linear-ish in the exemplar area. A
    level whose search tables would be large beside the output (a 400 px or
    larger exemplar at up to 2.5x its side; ``k == 1``, no masks) keeps its
    compared vectors and projected features as int8 codes with a scale per
    column (128 -> 32 bytes per exemplar pixel); its distances see their values
    rounded to those codes.

    References
    ----------
    Lefebvre, Hoppe. Parallel Controllable Texture Synthesis. SIGGRAPH 2005.
    Lefebvre, Hoppe. Appearance-Space Texture Synthesis. SIGGRAPH 2006.
    Kaspar, Neubert, Lischinski, Pauly, Kopf. Self Tuning Texture Optimization.
    Eurographics 2015 (occurrence penalty).
    Tong, Zhang, Liu, Wang, Guo, Shum. Synthesis of Bidirectional Texture
    Functions on Arbitrary Surfaces. SIGGRAPH 2002 (k-coherence search).
    Ashikhmin. Synthesizing Natural Textures. I3D 2001.
    Hertzmann, Jacobs, Oliver, Curless, Salesin. Image Analogies. SIGGRAPH 2001.

    Examples
    --------
    >>> import numpy as np
    >>> from synth import pixel_fast
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> res = pixel_fast(ex, (64, 48), seed=1)
    >>> res.image.shape, bool((res.image == ex[res.source[..., 0], res.source[..., 1]]).all())
    ((64, 48, 3), True)
    """
    return run_method(
        PIXEL_FAST, _core, exemplar, size, seed=seed, tileable=tileable,
        channel_axis=channel_axis, progress=progress, allow_large=allow_large,
        mask=mask, exemplar_mask=exemplar_mask,
        params=PIXEL_FAST.arguments(locals()),
    )


def _memory(H, W, C, h, w, window, k, pca_dims) -> int:
    """Peak bytes above the bare process: coordinate maps and their padded and
    integral copies, the result (image, seam costs and their temporaries), per
    thread one chunk of neighbourhoods being projected (float32, and its int32
    positions) and one block of candidates being scored, the finest exemplar
    level's tables and one chunk of its neighbourhoods being projected (or
    its PCA's sample). ``D`` is the length of a compared neighbourhood: window**2
    appearance-space vectors. Compared with the peak RSS above the bare process
    that ``benchmarks/bench_memory.py`` measures (512 -> 1024 grey: 1.2x)."""
    D = _compared_len(window, C)
    d = min(pca_dims, D)
    chunk = min(_CHUNK, max(1, H * W // 8))  # a sub-pass is a quarter of the pixels, over two threads
    return (
        H * W * (80 + 24 * C)
        + 2 * chunk * (D * 4 + window * window * 8)
        + 2 * min(_ROWS, chunk) * 9 * k * (d * 4 + 24)
        + h * w * ((k + 1) * (d * 4 + 8) + 64)
        # A chunk of the level's neighbourhoods being projected, or the PCA's
        # sample of them (two copies and the centred one), whichever is larger.
        + max(min(h * w, max(w, 1 << 14)) * D * 4, min(h * w, 8192) * D * 12)
    )


def _random_origin(S: np.ndarray, rng) -> tuple[np.ndarray, tuple[int, int]]:
    """A toroidal coordinate map rolled so that its origin is a uniformly random pixel,
    and the roll ``(dy, dx)``: where the synthesis grid's origin lies in the output.

    The synthesis grid is anchored at the output's origin: the coarsest level's
    blocks start there and every level's pixel pairs that straddle two parents
    (and so two copies) lie on its lines, where the seams that survive to the
    finest level gather. Unrolled, the wrap is always such a line (on the 96 px
    pebbles -> 192 its jump ranked at percentile 54-65 among the interior jumps,
    per axis and scale, over 40 seeds, instead of 50, and the worst seeds failed
    :mod:`mapping.tiling`). On a torus every pixel is as good an origin as any
    other; a random one makes the wrap a random line of the texture,
    exchangeable with the interior ones, which is what a tileable output means.
    """
    dy, dx = (int(rng.integers(n)) for n in S.shape[:2])
    return np.roll(S, (dy, dx), axis=(0, 1)), (dy, dx)


def _core(job: Job) -> Output:
    p = job.params
    window, k, levels, passes = p["window"], p["candidates"], p["levels"], p["passes"]
    jitter, kappa, pca_dims, tileable = p["jitter"], p["kappa"], p["pca_dims"], job.tileable
    ex, rng = job.exemplar, job.rng
    H, W = job.size
    h, w, C = ex.shape
    # A window larger than the exemplar is clamped (and, per level, to each
    # smaller pyramid level: that is by design and not warned about).
    window = job.clamp("window", window, largest_odd(min(h, w)),
                       f"the {job.shape_text} exemplar")
    # Each pyrDown halves a side, rounding up: the most levels before 1x1.
    max_levels = 1 + int(np.ceil(np.log2(max(h, w)))) if max(h, w) > 1 else 1
    hole, hide = job.mask, job.exemplar_mask
    hide = hide if hide is not None and hide.any() else None   # hiding nothing: as without
    if levels is None:
        # Hole filling starts at a finer level: the known pixels carry the
        # structure and the coarsest level is filled exactly (synth.methods.pixel_fast.masks);
        # a 48 px level gave visibly better-aligned fills than 12 px on photos.
        coarse = _MIN_COARSE_SIDE * (4 if hole is not None else 1)
        levels = 1
        while min(h, w) >> levels >= coarse:
            levels += 1
        if hole is not None:
            # ... and where the hole is still a few pixels deep (a thin band is
            # filled better from a finer start: measured on seamless bands).
            levels = min(levels, hole_levels(hole))
    else:
        levels = job.clamp("levels", levels, max_levels,
                           f"the {max_levels} pyramid levels of the {job.shape_text} exemplar")
    k_eff = min(k, h * w)
    nbytes = _memory(H, W, C, h, w, window, k_eff, pca_dims)
    # Name the cause: the window (its exemplar tables) or the output size.
    small = _memory(H, W, C, h, w, min(window, 7), k_eff, pca_dims)
    if window > 7 and small * 2 < nbytes and not job.allow_large:
        check_memory(nbytes, what=f"pixel-fast with {{window=}} (a {window}x{window} "
                     f"neighbourhood of {_compared_len(window, C)} values per exemplar pixel)",
                     allow_large=job.allow_large, cause="window", values={"window": window})
    check_memory(nbytes, what=f"a {W}x{H} pixel-fast output", allow_large=job.allow_large)

    cons = None
    if hole is not None or hide is not None:
        valid = valid_sources((h, w), hole, hide)
        if not valid.any():
            raise ParameterError("exemplar_mask", "every known pixel is hidden by the "
                                 "{exemplar_mask}: nothing is left to copy")
        levels = PixelConstraints.usable_levels(valid, levels)
        filled = smooth_fill(ex, valid)
        pyr = _pyramid(filled, levels)[::-1]  # coarse to fine
        cons = PixelConstraints(valid, [q.shape[:2] for q in pyr],
                                None if hole is None else ~hole)
    else:
        filled = None
        pyr = _pyramid(ex, levels)[::-1]  # coarse to fine
    views = None
    groups = p.get("exemplar_groups")
    if groups is not None:
        if np.shape(groups) != (h, w):
            raise ParameterError("exemplar_groups", f"{{exemplar_groups}} must have the exemplar's shape "
                                 f"{(h, w)}, got {np.shape(groups)}")
        if hole is not None:
            raise ParameterError("exemplar_groups", "{exemplar_groups} does not combine with a {mask}")
        views = _Views(groups, [q.shape[:2] for q in pyr], None if cons is None else cons.valid)
    # A regular exemplar's period (synth.steps.period), as graph cut and quilting
    # keep it; in a fill, the known pixels' own phase (their offset is 0), read from the
    # known pixels alone (synth.steps.period.find_lattice's known). A tileable fill (a
    # seamless band, whose hole holds the image's own wrap) reads it from the image as
    # given, and keeps it only where the image is a whole number of periods: elsewhere its
    # wrap cannot be in phase. Exemplar masks keep their own candidate rules.
    lattice = None
    if p["period"] and views is None and hide is None:
        if cons is None:
            lattice = find_lattice(ex)
            job.check_wrap(lattice)
        elif not tileable:
            lattice = find_lattice(ex, known=~hole)
        else:
            lattice = wrapping_lattice(ex, (H, W))
    del filled
    shapes = [(H, W)]
    for _ in range(levels - 1):
        ph, pw = shapes[-1]
        shapes.append(((ph + 1) // 2, (pw + 1) // 2))
    shapes = shapes[::-1]

    windows, level_passes = [], []
    stats: dict = {}
    # The bar counts pixel passes, so it moves within a level: the finest level
    # is three quarters of the work. The match error of the diagnostics is one
    # more finest-level step (at 4096 it took a tenth of the run with no update).
    work = sum(h * w * (passes + 2 if i == 0 else passes) for i, (h, w) in enumerate(shapes))
    bar = progress_bar(work + H * W, "pixel-fast", job.progress)
    try:
        with single_thread_blas():
            S, lev = _synthesize(pyr, shapes, window, k, passes, jitter, kappa, pca_dims,
                                 tileable, rng, bar, windows, level_passes, stats, cons, lattice, views)

        origin = (0, 0)
        if tileable and hole is None:
            S, origin = _random_origin(S, rng)
        source = np.ascontiguousarray(S, dtype=np.int32)
        image = pixels_at(ex, source[..., 0], source[..., 1])
        diagnostics = {
            "levels": int(levels),
            "passes": [int(x) for x in level_passes],
            "windows": [int(x) for x in windows],
            "candidates": lev.k,
            "match_error": float(_match_error(S, lev, tileable, bar)),
            "coherent_fraction": float(stats.get("coherent_fraction", 1.0)),
            "verbatim_fraction": _verbatim_fraction(S, lev, tileable),
            "pca_variance": lev.kept,
            "origin": [int(o) for o in origin],
            "lattice": lattice_record(lattice),
        }
    finally:
        bar.close()
    params = {
        "window": int(window),
        "candidates": int(k),
        "levels": int(levels),
        "passes": int(passes),
        "jitter": float(jitter),
        "kappa": float(kappa),
        "pca_dims": int(pca_dims),
        "period": bool(p["period"]),
        "exemplar_groups": views is not None,
    }
    return Output(image=image, source=source, params=params, diagnostics=diagnostics,
                  seam_cost=seam_costs_from_source(source, ex, tileable=tileable))
