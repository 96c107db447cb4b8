"""Refinement and finishing of a graph-cut output: the cells of highest seam cost
to re-patch (Kwatra et al. 2003, section 3.2) and the feather across seams.
"""
from __future__ import annotations

import math

import numpy as np

from .canvas import _Canvas


def _pixel_error(seam: np.ndarray) -> np.ndarray:
    """Seam cost of each pixel: the sum over its four incident edges."""
    right, down = seam[..., 0], seam[..., 1]
    return right + down + np.roll(right, 1, axis=1) + np.roll(down, 1, axis=0)


def _refine_targets(seam, cell, share, stale, by_area=False):
    """Worst patch-sized cells, worst first: (cell, error, centre) triples.

    The centre is the cell's seam-cost centroid. Cells in ``stale`` (cell ->
    error when a refinement patch there changed nothing) are skipped while
    their error is unchanged, so passes move on instead of retrying them.
    ``share`` of the cells, or with ``by_area`` as many cells as cover that share
    of the output's area.
    """
    H, W = seam.shape[:2]
    ch, cw = cell
    ny, nx = math.ceil(H / ch), math.ceil(W / cw)
    err = _pixel_error(seam)
    _, xx = np.ogrid[0:ch, 0:nx * cw]
    blocks = lambda a: a.reshape(-1, ch, nx, cw).sum(axis=(1, 3))[0]  # noqa: E731
    # A row of cells at a time, zero-padded to whole cells and in float64: the
    # same sums per cell as over the padded output at once, without three
    # output-sized float64 arrays (the peak memory of a 1024 output).
    tot, sy, sx = (np.empty((ny, nx)) for _ in range(3))
    band = np.zeros((ch, nx * cw))
    for i in range(ny):
        rows = err[i * ch:(i + 1) * ch]
        band[:len(rows), :W] = rows
        band[len(rows):] = 0
        tot[i] = blocks(band)
        sy[i] = blocks(band * np.arange(i * ch, (i + 1) * ch, dtype=np.float64)[:, None])
        sx[i] = blocks(band * xx)
    order = np.argsort(-tot, axis=None, kind="stable")
    # ``by_area``: the share of the output's area, not of the cells (an output a pixel
    # wider than three cells has a fourth column of one-pixel cells, which doubled the count).
    count = max(1, int(round(share * (H * W / (ch * cw) if by_area else ny * nx))))
    out = []
    for idx in order:
        if len(out) == count:
            break
        i, j = divmod(int(idx), nx)
        e = float(tot[i, j])
        if e <= 0:
            break
        if stale.get((i, j)) == e:
            continue
        out.append(((i, j), e, (int(round(sy[i, j] / e)), int(round(sx[i, j] / e)))))
    return out


def _feather(canvas: _Canvas, radius: int):
    """Average, near seams, the values every nearby copy would put at a pixel."""
    H, W = canvas.H, canvas.W
    src = canvas.src.astype(np.int64)
    acc = np.zeros((H, W, canvas.c), np.float64)
    wsum = np.zeros((H, W))
    mixed = np.zeros((H, W), bool)
    off = src - np.stack(np.mgrid[0:H, 0:W], axis=-1)
    sigma = max(radius / 2.0, 0.5)
    for dy in range(-radius, radius + 1):
        for dx in range(-radius, radius + 1):
            if dy * dy + dx * dx > radius * radius:
                continue
            # Neighbour q = p + (dy, dx) and the value its copy puts at p.
            src_q = np.roll(src, (-dy, -dx), axis=(0, 1))
            off_q = np.roll(off, (-dy, -dx), axis=(0, 1))
            valid = np.ones((H, W), bool)
            if not canvas.tileable:
                if dy > 0:
                    valid[H - dy:, :] = False
                elif dy < 0:
                    valid[:-dy, :] = False
                if dx > 0:
                    valid[:, W - dx:] = False
                elif dx < 0:
                    valid[:, :-dx] = False
            wgt = math.exp(-(dy * dy + dx * dx) / (2 * sigma * sigma)) * valid
            # Clamped like synth.steps.seams (ex_at only reaches one step off the exemplar).
            r = np.clip(src_q[..., 0] - dy, 0, canvas.h - 1)
            c = np.clip(src_q[..., 1] - dx, 0, canvas.w - 1)
            val = canvas.ex[r, c]
            acc += wgt[..., None] * val
            wsum += wgt
            mixed |= valid & np.any(off_q != off, axis=-1)
    blended = (acc / wsum[..., None]).astype(np.float32)
    img = np.where(mixed[..., None], blended, canvas.img)
    src_out = canvas.src.copy()
    src_out[mixed] = -1
    return img, src_out, int(mixed.sum())
