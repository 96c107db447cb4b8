"""Pixel-fast's correction passes over a coordinate map (2x2 interleaved sub-passes)
and the measures of the result (match error, verbatim fraction)."""
from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

from .appearance import window_view
from .search import _CHUNK, _chunk_best, _gather_nb, _map_chunks, _occurrence_penalty

if TYPE_CHECKING:
    from .levels import _Level

#: Interleaving of the parallel subpasses (2x2 subsets).
_SUB = 2


def _linear_sources(pad: np.ndarray, lev: _Level) -> np.ndarray:
    """The padded map's sources as flat exemplar indices, raveled: int32 where they
    fit (the same values at half the size of int64)."""
    lin = pad[..., 0].astype(np.int32 if lev.h * lev.w < 2**31 else np.int64)
    lin *= lev.w
    lin += pad[..., 1]
    return lin.ravel()


def _padded_coords(S: np.ndarray, R: int, shape, tileable: bool) -> np.ndarray:
    """Coordinate map padded by ``R`` pixels on each side.

    Toroidal output wraps. Otherwise the padding continues each border pixel's
    copy (its coordinate plus the offset past the edge, clamped to the
    exemplar), so border pixels are judged on a plausible, not an arbitrary,
    neighbourhood.
    """
    if tileable:
        return np.pad(S, ((R, R), (R, R), (0, 0)), mode="wrap")
    oh, ow = S.shape[:2]
    pad = np.pad(S, ((R, R), (R, R), (0, 0)), mode="edge")
    yy = np.arange(-R, oh + R)
    xx = np.arange(-R, ow + R)
    pad[..., 0] += (yy - np.clip(yy, 0, oh - 1))[:, None].astype(np.int32)
    pad[..., 1] += (xx - np.clip(xx, 0, ow - 1))[None, :].astype(np.int32)
    pad[..., 0] = np.clip(pad[..., 0], 0, shape[0] - 1)
    pad[..., 1] = np.clip(pad[..., 1], 0, shape[1] - 1)
    return pad


def _broken_map(pad: np.ndarray, R: int, window: int, sy: int = 0, sx: int = 0,
                step: int = 1) -> np.ndarray:
    """Bool map of the pixels ``(sy + step*i, sx + step*j)``: True where the
    pixel's window is not one verbatim copy.

    A window is one copy (S[p + d] == S[p] + d for every d in it) exactly when
    every horizontally and vertically adjacent pair inside it continues the copy,
    so counting broken pairs with box sums over the padded map decides it for all
    pixels at once. Unbroken pixels are fixed points of a correction pass (their
    source matches their neighbourhood exactly, at distance 0) and are skipped.
    """
    r = window // 2
    ph, pw = pad.shape[:2]

    def integral(horizontal):
        # bh[y+1, x+1]: pair (y, x)-(y, x+1) broken; bv[y+1, x+1]: pair (y, x)-(y+1, x).
        # Integral images in place, in int32: a sum past 2**31 (outputs over ~32k px a
        # side) wraps, but every box sum below is a small count and comes out exact
        # in the same modular arithmetic. One at a time: each is output-sized.
        ii = np.zeros((ph + 1, pw + 1), np.int32)
        if horizontal:
            ii[1:, 1:-1] = (pad[:, 1:, 0] != pad[:, :-1, 0]) | (pad[:, 1:, 1] != pad[:, :-1, 1] + 1)
        else:
            ii[1:-1, 1:] = (pad[1:, :, 0] != pad[:-1, :, 0] + 1) | (pad[1:, :, 1] != pad[:-1, :, 1])
        np.cumsum(ii, axis=0, out=ii)
        np.cumsum(ii, axis=1, out=ii)
        return ii

    oh, ow = ph - 2 * R, pw - 2 * R
    ny, nx = len(range(sy, oh, step)), len(range(sx, ow, step))

    def box(ii, y0, y1, x0, x1):  # pair-map sum over rows [y+y0, y+y1), cols [x+x0, x+x1)
        rows = lambda o: slice(R + sy + o, R + sy + o + step * ny, step)  # noqa: E731
        cols = lambda o: slice(R + sx + o, R + sx + o + step * nx, step)  # noqa: E731
        return (ii[rows(y1), cols(x1)] - ii[rows(y0), cols(x1)]
                - ii[rows(y1), cols(x0)] + ii[rows(y0), cols(x0)])

    # Horizontal pairs with left pixel at rows y-r..y+r, cols x-r..x+r-1.
    n = box(integral(True), -r, r + 1, -r, r)
    # Vertical pairs with top pixel at rows y-r..y+r-1, cols x-r..x+r.
    n += box(integral(False), -r, r, -r, r + 1)
    return n > 0


def _tick(bar, shown, done: int, n: int) -> None:
    """Advance ``bar`` to ``done / n`` of the current subset's units (``shown``, see :func:`_correct`)."""
    target = shown[0] + (shown[1] - shown[0]) * done // n
    if bar is not None and target > shown[2]:
        bar.update(target - shown[2])
        shown[2] = target


def _tick_chunk(bar, shown, n: int, sl: slice) -> None:
    _tick(bar, shown, sl.stop, n)


def _correct(S, lev: _Level, tileable: bool, stats: dict | None, kappa: float,
             occurrence: float = 0.0, valid=None, free=None, alias=None,
             exhaustive: bool = False, phase=None, bar=None, view_occ=None):
    """One correction pass over all pixels, in 2x2 interleaved subsets (in place).

    ``occurrence`` weighs the occurrence penalty (:func:`_occurrence_penalty`).
    ``valid`` (bool per exemplar pixel, flat) drops candidates that point at
    pixels never to copy; ``free`` (bool output map) limits the pass to those
    pixels (hole filling); ``alias`` (a (coordinates, where) pair) replaces
    the coordinates that coherent candidates start from there. See
    :mod:`synth.methods.pixel_fast.masks`. ``exhaustive`` adds every exemplar location to
    the candidates (:func:`_exhaustive_best`). ``phase`` (a
    :class:`synth.steps.period.PhaseTable` and the anchor offset) keeps the
    candidates to the offsets in the anchor's phase. ``bar``: advanced by ``oh * ow``
    in all, as the subsets' chunks finish (a pass at 4096 takes many seconds).
    ``view_occ(S)``: a term added to the occurrence penalty, recomputed per subset
    (several exemplars, :meth:`_Views.penalty`).
    """
    oh, ow = S.shape[:2]
    R = max(lev.window // 2, 1)
    k = lev.k
    dirs = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)]
    coherent_hits = 0.0
    shown = [0, 0, 0]  # the bar: this subset's first and end unit, units reported so far
    pw = ow + 2 * R
    shifts = (np.array([dy * pw + dx for dy, dx in dirs], np.int64),
              np.array([dy for dy, _ in dirs], np.int32), np.array([dx for _, dx in dirs], np.int32))
    for sy in range(_SUB):
        for sx in range(_SUB):
            pad = _padded_coords(S, R, (lev.h, lev.w), tileable)
            broken = _broken_map(pad, R, lev.window, sy, sx, _SUB)
            if free is not None:
                broken &= free[sy::_SUB, sx::_SUB]
            # Output pixels of this subset that need work, as (y, x).
            yy, xx = np.nonzero(broken)
            yy, xx = yy * _SUB + sy, xx * _SUB + sx
            coherent_hits += broken.size - len(yy)
            # The subset's share of the bar (the four subsets partition the
            # output), spread over the chunks that do its work.
            shown[0] = shown[1]
            shown[1] += broken.size
            if len(yy) == 0:
                _tick(bar, shown, 1, 1)
                del pad, broken
                continue
            occ = _occurrence_penalty(S, lev, occurrence)
            if view_occ is not None:
                t = view_occ(S)
                occ = t if occ is None else occ + t
            base = (yy + R).astype(np.int64) * pw + (xx + R)
            # The coherent candidates decode rows and columns from it (two
            # output-sized planes fewer).
            lin_flat = _linear_sources(pad, lev)
            del pad, broken
            alias_pad = None
            if alias is not None:
                apad = _padded_coords(np.where(alias[1][..., None], alias[0], S), R,
                                      (lev.h, lev.w), tileable)
                alias_pad = (apad[..., 0].ravel(), apad[..., 1].ravel())
            best = np.empty(len(yy), np.int64)
            hits = None if stats is None else np.empty(len(yy), bool)
            _map_chunks(functools.partial(
                _chunk_best, alias_pad=alias_pad, shifts=shifts,
                lin_flat=lin_flat, base=base, lev=lev, pw=pw, k=k, occ=occ, valid=valid, best=best,
                hits=hits, S=S, yy=yy, xx=xx, kappa=kappa, exhaustive=exhaustive, phase=phase), len(yy),
                done=None if bar is None else functools.partial(_tick_chunk, bar, shown, len(yy)))
            if hits is not None:
                coherent_hits += float(hits.sum())
            S[yy, xx, 0] = best // lev.w
            S[yy, xx, 1] = best % lev.w
            # Dropped before the next subset builds its own (output-sized, about
            # 20 MB at 1024: held across it, they stacked on its padded map).
            del lin_flat, alias_pad, base, best, hits, yy, xx, occ
    if stats is not None:
        stats["coherent_fraction"] = coherent_hits / (oh * ow)


def _match_error(S, lev: _Level, tileable: bool, bar=None) -> float:
    """Mean squared colour difference (per window pixel and channel) between each
    output neighbourhood and the exemplar neighbourhood of its source; pixels
    inside a verbatim copy contribute exactly 0 and are skipped. ``bar``:
    advanced by ``oh * ow`` in all, chunk by chunk."""
    R = max(lev.window // 2, 1)
    oh, ow = S.shape[:2]
    shown = [0, oh * ow, 0]
    pw = ow + 2 * R
    pad = _padded_coords(S, R, (lev.h, lev.w), tileable)
    yy, xx = np.nonzero(_broken_map(pad, R, lev.window))
    if len(yy) == 0:
        _tick(bar, shown, 1, 1)
        return 0.0
    lin_flat = _linear_sources(pad, lev)
    base = (yy + R).astype(np.int64) * pw + (xx + R)
    sy, sx = S[yy, xx, 0], S[yy, xx, 1]
    exemplar_nb = window_view(lev.ex, lev.window)  # padded once, gathered per chunk
    total = 0.0
    for c0 in range(0, len(base), _CHUNK):
        sl = slice(c0, c0 + _CHUNK)
        out = _gather_nb(lin_flat, base[sl], lev, pw, lev.ex.reshape(-1, lev.c))
        ref = exemplar_nb[sy[sl], sx[sl]].reshape(len(out), -1)
        total += float(np.square(out - ref, dtype=np.float64).sum())
        _tick(bar, shown, min(c0 + _CHUNK, len(base)), len(base))
    return total / (oh * ow * len(lev.offsets) * lev.c)


def _verbatim_fraction(S, lev: _Level, tileable: bool) -> float:
    """Share of output pixels whose whole window is one verbatim copy."""
    R = max(lev.window // 2, 1)
    pad = _padded_coords(S, R, (lev.h, lev.w), tileable)
    return float(1.0 - _broken_map(pad, R, lev.window).mean())
