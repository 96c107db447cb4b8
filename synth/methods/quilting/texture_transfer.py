"""Texture transfer by image quilting (Efros & Freeman 2001, section 3)."""
from __future__ import annotations

import cv2
import numpy as np

from texcore.arrays import as_image, pixels_at
from texcore.colour import luminance
from texcore.memory import check_memory

from ..._method import Job, Output, run_method
from .core import _overlap_ssd, _positions, _quilt_canvas, block_sizes
from ...result import SynthesisResult
from ...steps.seams import seam_costs_from_source
from ...spec import TRANSFER

__all__ = ["transfer"]
def transfer(
    exemplar,
    target,
    *,
    block: int | None = None,
    overlap: int | None = None,
    alpha: float | None = None,
    iterations: int = 1,
    tolerance: float = 0.1,
    reuse: float = 0.01,
    exemplar_tileable: bool = False,
    match_luminance: bool = True,
    seed=0,
    channel_axis: int | None = -1,
    progress: bool = False,
    allow_large: bool = False,
) -> SynthesisResult:
    """Texture transfer: render ``target`` in the texture of ``exemplar``.

    Quilting where each block's error is
    ``alpha * overlap_error + (1 - alpha) * correspondence_error``: the overlap
    error is the mean squared difference with the blocks already placed (and, from
    the second iteration on, with the previous iteration's result over the whole
    block); the correspondence error is the mean squared difference between the
    block's luminance and the target's luminance there. Each iteration redoes the
    whole image with blocks a third smaller.

    Parameters
    ----------
    exemplar : array_like, (h, w) or (h, w, C)
        Source texture.
    target : array_like, (H, W) or (H, W, C')
        Image to reproduce; only its luminance is used. The output has its size.
    block : int, optional
        Block side of the first iteration, 2..min(h, w). Default ``min(16, h, w)``.
    overlap : int, optional
        Overlap; default ``block // 6`` (at least 1) at every iteration.
    alpha : float in [0, 1], optional
        Weight of the overlap error. Default: the paper's schedule
        ``alpha_i = 0.8 i / (N - 1) + 0.1`` for iterations ``i = 0..N-1``
        (0.1 for a single iteration).
    iterations : int
        Number of passes, >= 1 (the paper used 3 to 5).
    tolerance : float
        Candidate tolerance, as in :func:`quilt`.
    reuse : float
        Cost of each earlier use of a block's content in the pass, in units of the exemplar's
        luminance variance, added to every candidate's error. Where the target is flat one block
        matches best everywhere, and without it (0, the paper's rule) that block repeats on the
        block grid, a visible lattice (grass onto the camera-man's sky: 8 % of the style used, 47 %
        of the output from blocks used ten times as often as the average). At 0.01 the
        same transfer uses 18 % (2 % of the output from such blocks), for a 5 % lower correlation
        with the guide.
    exemplar_tileable : bool
        Blocks may wrap around the exemplar.
    match_luminance : bool
        Remap the target's luminance to the exemplar's mean and standard deviation
        first, so the correspondence term compares like with like.
    seed, channel_axis, progress, allow_large
        As in :func:`quilt` (``channel_axis`` applies to both images).

    Returns
    -------
    SynthesisResult
        ``method="quilting-transfer"``; exact provenance and seam costs as in
        :func:`quilt`; diagnostics per iteration (``blocks``, ``block``,
        ``alpha``) and ``correspondence_error`` (mean squared luminance
        difference between the result and the (remapped) target).

    References
    ----------
    Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
    SIGGRAPH 2001, section 3.
    Kaspar, Neubert, Lischinski, Pauly, Kopf. Self Tuning Texture Optimization. Eurographics 2015
    (a uniform use of the exemplar's content against repeated patches).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((48, 48, 3), dtype=np.float32)
    >>> target = np.tile(np.linspace(0, 1, 40, dtype=np.float32), (30, 1))
    >>> transfer(ex, target, block=8).image.shape
    (30, 40, 3)
    """
    tgt, _ = as_image(target, name="target", channel_axis=channel_axis)

    def core(job: Job) -> Output:
        return _core(job, tgt)

    return run_method(
        TRANSFER, core, exemplar, tgt.shape[:2], seed=seed, tileable=False,
        channel_axis=channel_axis, progress=progress, allow_large=allow_large,
        params=TRANSFER.arguments(locals()),
    )


def _core(job: Job, tgt: np.ndarray) -> Output:
    p = job.params
    ex = job.exemplar
    overlap, alpha, iterations = p["overlap"], p["alpha"], p["iterations"]
    tolerance, exemplar_tileable = p["tolerance"], p["exemplar_tileable"]
    block, overlap0 = block_sizes(job, p["block"], overlap, 16)
    rng, progress = job.rng, job.progress
    H, W = tgt.shape[:2]
    eh, ew, C = ex.shape
    check_memory(
        (H + block) * (W + block) * (28 * C + 72), what=f"a {W}x{H} texture transfer",
        allow_large=job.allow_large,
    )
    ex_lum = luminance(ex)
    t_lum = luminance(tgt)
    reuse = float(p["reuse"])
    lum_var = float(ex_lum.var())
    if p["match_luminance"]:
        t_std = float(t_lum.std())
        scale = float(ex_lum.std()) / t_std if t_std > 1e-6 else 0.0
        t_lum = ((t_lum - float(t_lum.mean())) * scale + float(ex_lum.mean())).astype(np.float32)

    prev = None
    src = None
    per_iter = []
    for it in range(iterations):
        b = max(2, int(round(block * (2.0 / 3.0) ** it)))
        ov = overlap0 if overlap is None and it == 0 else (
            max(1, b // 6) if overlap is None else min(int(overlap), b - 1))
        a = alpha if alpha is not None else (
            0.8 * it / (iterations - 1) + 0.1 if iterations > 1 else 0.1)
        step = b - ov
        ys = _positions(H, b, step, False, "height")
        xs = _positions(W, b, step, False, "width")
        Hc, Wc = ys[-1] + b, xs[-1] + b
        pad = ((0, Hc - H), (0, Wc - W))
        lum_c = np.pad(t_lum, pad, mode="edge")
        prev_c = None if prev is None else np.pad(prev, (*pad, (0, 0)), mode="edge")
        ex_lum_pad = (np.pad(ex_lum, ((0, b - 1), (0, b - 1)), mode="wrap")
                      if exemplar_tileable else ex_lum)

        # How often each block position's content was used in this pass (a box of half a block
        # around each pick: its neighbours share most of its pixels).
        uses = np.zeros((ex_lum_pad.shape[0] - b + 1, ex_lum_pad.shape[1] - b + 1), np.float32)

        def picked(sy, sx, _u=uses, _r=b // 2):
            _u[max(0, sy - _r):sy + _r + 1, max(0, sx - _r):sx + _r + 1] += 1.0

        def guide(ex_pad, n_pos, win, mask, ov_err, energy, *, _a=a, _b=b, _lum=lum_c,
                  _prev=prev_c, _exl=ex_lum_pad, _u=uses):
            tl = np.ascontiguousarray(_lum[win])
            corr = cv2.matchTemplate(_exl, tl, cv2.TM_SQDIFF)[: n_pos[0], : n_pos[1]]
            corr = np.maximum(corr, 0.0) / (_b * _b)
            n_alpha = int(mask.sum()) * C
            ov = ov_err
            e_ov = energy
            if _prev is not None:
                pb = np.ascontiguousarray(_prev[win])
                # The expanded form: cv2's TM_SQDIFF takes at most 4 channels.
                ex_sq = np.ascontiguousarray((ex_pad * ex_pad).sum(axis=-1))
                ov = ov + _overlap_ssd(ex_pad, ex_sq, pb, np.ones(pb.shape[:2], np.float32), n_pos)
                n_alpha += _b * _b * C
                e_ov += 2.0 * float((pb * pb).sum())
            err = (1.0 - _a) * corr
            e_tot = (1.0 - _a) * 2.0 * float((tl * tl).sum()) / (_b * _b)
            if n_alpha:
                err = err + (_a / n_alpha) * ov
                e_tot += _a * e_ov / n_alpha
            if reuse > 0:
                # A flat stretch of the target matches one block best everywhere: each use of a
                # block's content costs ``reuse`` times the luminance variance, so others take turns.
                err = err + (reuse * lum_var) * _u[: n_pos[0], : n_pos[1]]
            return err, e_tot

        src, stats = _quilt_canvas(
            ex, ys, xs, Hc, Wc, block=b, tolerance=tolerance, tileable=False,
            exemplar_tileable=exemplar_tileable, rng=rng, progress=progress, guide=guide,
            desc=f"transfer {it + 1}/{iterations}", picked=picked if reuse > 0 else None,
        )
        src = np.ascontiguousarray(src[:H, :W])
        prev = pixels_at(ex, src[..., 0], src[..., 1])
        per_iter.append(dict(block=b, overlap=ov, alpha=a, blocks=stats["blocks"],
                             total_cut_cost=stats["total_cut_cost"]))

    image = prev
    seam = seam_costs_from_source(src, ex, exemplar_tileable=exemplar_tileable)
    corr_err = float(((luminance(image) - t_lum) ** 2).mean())
    return Output(
        image=image, source=src, seam_cost=seam, method="quilting-transfer",
        params=dict(block=block, overlap=overlap, alpha=alpha, iterations=iterations,
                    tolerance=tolerance, exemplar_tileable=bool(exemplar_tileable),
                    match_luminance=bool(p["match_luminance"])),
        diagnostics=dict(
            iterations=per_iter,
            blocks=sum(d["blocks"] for d in per_iter),
            correspondence_error=corr_err,
        ),
    )
