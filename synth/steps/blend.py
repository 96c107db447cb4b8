"""Hiding the low-frequency step a cut leaves: gradient-domain blending along seams.

A seam between two copies A (left of the cut) and B (right of it) is invisible
when the step across it is the texture's own step. The cut makes the step
small where it can, but on soft content (sky, smoke, a blurred photo) any two
copies differ by a smooth offset, and the seam shows as a line where that
offset jumps. Kwatra et al. (2003, section 3.3) hide it by feathering or
multi-resolution splining (Burt and Adelson 1983); here the output is
corrected in the gradient domain (Perez, Gangnet and Blake 2003): across each
seam edge (s, t) the target step is the mean of what the two copies would
have there, ``((A(t) - A(s)) + (B(t) - B(s))) / 2``, elsewhere the output's
own step, and the correction ``D`` minimises

    sum_edges (D(t) - D(s) - r_e)^2 + lam * sum_p D(p)^2,

with ``r_e = (A(t) - B(t) + A(s) - B(s)) / 2`` on seam edges (the target step
minus the actual one) and 0 elsewhere. Only the seams' mismatch is spread, so
the copies' detail is untouched: the correction is a smooth field that decays
over ``scale`` pixels (``lam = 1 / scale^2``) from each seam. The screened
Poisson system ``(lam + L) D = div r`` is diagonal in the DCT basis (reflected
borders) or the DFT basis (tileable output, wrapping seams), so the solve costs
two transforms per channel, any channel count; with ``fixed`` pixels (the known
part of a hole-filling input, which must stay bit-identical) it is solved
with conjugate gradients on the free pixels only.

Pixels the blend changes by half an 8-bit level or more get ``source = -1``
(they are no longer copies). The failure detectors locate the seams from the
cut's provenance (:func:`synth._finish.finish`, ``judged_source``) and judge
the blended image along them: ``M_vis`` of :mod:`synth.steps.seams`, the distance of
the output's step across a seam edge from either copy's own step. The blend
makes that step the copies' mean where their mismatch is smooth; the detail
it leaves alone (``smooth``) keeps a seam between unrelated copies visible and
flagged.

Material maps go through unchanged code (any channel count). A tangent-space
normal map is no longer unit length after blending, as after any linear
filter: renormalise it afterwards (``n = 2 * rgb - 1; n /= |n|``), or pass
``channels`` to blend only some channels.
"""
from __future__ import annotations

import numpy as np

from texcore.blas import single_thread_blas

from .bands import row_bands, with_next_row
from .seams import _lookup

__all__ = ["BLENDS", "BLEND_SCALE", "FILL_SMOOTH", "SEAM_SMOOTH", "seam_residuals", "poisson_correction",
           "blend_seams"]

#: Blend modes (``blend=``). Graph cut's ``"auto"`` blends a cut whose seam ratio
#: exceeds the detectors' ``seams`` threshold (soft content); for every method
#: ``"auto"`` blends a hole fill, whose known pixels cannot move to meet it.
BLENDS = ("auto", "none", "poisson")

#: Pixels over which a seam's step is spread, by default.
BLEND_SCALE = 8.0
#: ``smooth`` of a blend of cuts between copies (see :func:`blend_seams`).
SEAM_SMOOTH = 2.0
#: ``smooth`` of a hole fill's blend. Measured on 18 % holes in three 400 px
#: photos (benchmarks/bench_holes.py): the jump across the hole's border over
#: the photo's own is 1.3-4.2 unblended, 0.9-2.2 with sigma 2 and 0.7-1.5
#: with sigma 1, while the fill's contrast 1-6 px inside the border loses
#: 3-15 % at sigma 1 (the peer's fills: border 1.3-1.6, contrast 0.69-0.90
#: of the photo's).
FILL_SMOOTH = 1.0

_LEVEL = 0.5 / 255.0  # a change below half an 8-bit level leaves a pixel a copy
_BLUR_BAND_PIXELS = 1 << 18  # rows blurred at a time (_normalised_blur): halos add 5-15 %


def seam_residuals(source, exemplar, *, tileable=False, valid=None):
    """Target-minus-actual step on every seam edge, per channel.

    Parameters
    ----------
    source : ndarray of int, (H, W, 2)
        Provenance of the cut output (no ``-1``).
    exemplar : ndarray of float32, (h, w, C)
    tileable : bool
        Score the wrap-around edges too.
    valid : ndarray of bool, (h, w), optional
        Exemplar pixels that may be read (an exemplar mask's complement, the
        known part of a hole-filling input). Hidden content is never read: an
        edge where only one copy's continuation is readable gets that copy's
        mismatch alone, one where neither is gets no residual.

    Returns
    -------
    rx, ry : ndarray of float32, (H, W, C)
        ``rx[y, x]``: edge from (y, x) to its right neighbour, ``ry[y, x]``: to
        its lower neighbour (wrapping when tileable, else the last column / row
        is 0). Zero where both pixels continue the same copy.
    """
    src = np.asarray(source).astype(np.int64)
    out = []
    for dy, dx in ((0, 1), (1, 0)):
        t = np.roll(src, shift=(-dy, -dx), axis=(0, 1))
        same = (t[..., 0] - src[..., 0] == dy) & (t[..., 1] - src[..., 1] == dx)
        a_s = _lookup(exemplar, src[..., 0], src[..., 1], False)
        a_t = _lookup(exemplar, src[..., 0] + dy, src[..., 1] + dx, False)
        b_s = _lookup(exemplar, t[..., 0] - dy, t[..., 1] - dx, False)
        b_t = _lookup(exemplar, t[..., 0], t[..., 1], False)
        if valid is None:
            r = 0.5 * ((a_t - b_t) + (a_s - b_s))
        else:
            # Where only one copy continues across the edge onto readable pixels
            # (a known pixel next to a hole: its continuation is the hole), the
            # target step is that copy's own, and r is its mismatch alone.
            h, w = valid.shape
            ok_a = valid[np.clip(src[..., 0] + dy, 0, h - 1), np.clip(src[..., 1] + dx, 0, w - 1)]
            ok_b = valid[np.clip(t[..., 0] - dy, 0, h - 1), np.clip(t[..., 1] - dx, 0, w - 1)]
            wa, wb = ok_a.astype(np.float32)[..., None], ok_b.astype(np.float32)[..., None]
            both = np.maximum(wa + wb, 1.0)
            r = (wa * (a_t - b_t) + wb * (a_s - b_s)) / both
        r[same] = 0.0
        if not tileable:
            if dx:
                r[:, -1] = 0.0
            else:
                r[-1, :] = 0.0
        out.append(r.astype(np.float32))
    return out[0], out[1]


def _divergence(rx, ry):
    """(div r)(p) = sum of r over edges ending at p minus edges starting at p."""
    return (np.roll(rx, 1, axis=1) - rx) + (np.roll(ry, 1, axis=0) - ry)


def _seam_divergence(source, exemplar, *, tileable, valid, channels):
    """``_divergence(*seam_residuals(...))[..., channels]``, a band of rows at a time.

    The full-size residuals and their int64 lookups would be the peak memory
    of a graph-cut synthesis (~150 B per output pixel in colour); per band the
    same element-wise operations give the same values (synth.steps.bands). The
    divergence at row y reads ``ry`` of row y - 1: the previous band's last
    row, and for the first band the last row of the output (its residual is
    0 unless the output wraps).
    """
    H, W = source.shape[:2]

    def residuals(y0, y1):
        band = with_next_row(source, y0, y1, tileable)
        rx, ry = seam_residuals(band, exemplar, tileable=tileable, valid=valid)
        return rx[:y1 - y0][..., channels], ry[:y1 - y0][..., channels]

    div = np.empty((H, W, len(channels)), np.float32)
    above = residuals(H - 1, H)[1][-1:]
    for y0, y1 in row_bands(H, W):
        rx, ry = residuals(y0, y1)
        ry_up = np.concatenate([above, ry[:-1]])
        div[y0:y1] = (np.roll(rx, 1, axis=1) - rx) + (ry_up - ry)
        above = ry[-1:]
    return div


def _denominator(lam, ey, ex):
    """``(lam + ey[:, None] + ex[None, :])`` in float32, without the float64 full-size temporary."""
    den = np.empty((ey.size, ex.size), np.float32)
    for y0, y1 in row_bands(ey.size, ex.size):
        den[y0:y1] = lam + ey[y0:y1, None] + ex[None, :]
    return den


def poisson_correction(rx, ry, *, scale=32.0, tileable=False, fixed=None):
    """Solve ``(1/scale^2 + L) D = div r`` for the correction field ``D`` (H, W, C).

    ``L`` is the graph Laplacian of the 4-neighbour grid (wrapping when
    ``tileable``); pixels with ``fixed`` True keep ``D = 0`` (Dirichlet).
    """
    return _solve(_divergence(rx, ry), 1.0 / float(scale) ** 2, tileable=tileable, fixed=fixed)


def _solve(div, lam, *, tileable, fixed):
    """The screened Poisson solve of :func:`poisson_correction` for a given divergence
    (overwritten by the solution when pixels are ``fixed``: both callers own it)."""
    H, W, C = div.shape
    if fixed is not None and fixed.any():
        return _solve_fixed(div, lam, fixed, tileable)
    import scipy.fft as sfft  # here: a fill's solve needs none (its import is a second)

    if tileable:
        ey = 2.0 - 2.0 * np.cos(2.0 * np.pi * np.arange(H) / H)
        ex = 2.0 - 2.0 * np.cos(2.0 * np.pi * np.arange(W) / W)
        den = _denominator(lam, ey, ex)
        out = np.empty_like(div)
        for c in range(C):
            out[..., c] = np.real(sfft.ifft2(sfft.fft2(div[..., c]) / den)).astype(np.float32)
        return out
    ey = 2.0 - 2.0 * np.cos(np.pi * np.arange(H) / H)
    ex = 2.0 - 2.0 * np.cos(np.pi * np.arange(W) / W)
    den = _denominator(lam, ey, ex)
    out = np.empty_like(div)
    for c in range(C):
        out[..., c] = sfft.idctn(sfft.dctn(div[..., c], type=2, norm="ortho") / den,
                                 type=2, norm="ortho")
    return out


def _laplacian(free, lam, tileable):
    """``(data, indices, indptr)`` of the screened Laplacian on the ``free`` pixels in raster order:
    ``lam + deg`` on the diagonal (``deg`` counts every grid neighbour, fixed ones too), -1 per
    free neighbour (summed where one pixel is a neighbour twice: wrapping images 1-2 px wide);
    the canonical CSR (sorted indices) that SciPy makes from the entries, written a band of rows at
    a time: the entries' coordinate lists and SciPy's converted copy were 108 MB at once for a
    2048 px fill, the peak of its run."""
    H, W = free.shape
    n = int(free.sum())
    idx = np.full((H, W), -1, np.int32)
    idx[free] = np.arange(n, dtype=np.int32)
    absent = np.iinfo(np.int32).max  # sorts after every column
    # At most 5 entries a row; the unused tail of the buffers is never read.
    indices = np.empty(5 * n, np.int32)
    data = np.empty(5 * n)
    indptr = np.zeros(n + 1, np.int64 if 5 * n >= 2**31 else np.int32)
    at = row = 0
    for y0, y1 in row_bands(H, W):
        yy, xx = np.nonzero(free[y0:y1])
        if not yy.size:
            continue
        yy += y0
        me = idx[yy, xx]
        # The five-point stencil: up, left, the pixel, right, down.
        cols = np.full((yy.size, 5), absent, np.int32)
        cols[:, 2] = me
        deg = np.zeros(yy.size, np.uint8)
        for k, (dy, dx) in zip((0, 1, 3, 4), ((-1, 0), (0, -1), (0, 1), (1, 0))):
            ny, nx = yy + dy, xx + dx
            if tileable:
                ny %= H
                nx %= W
                on = np.ones(yy.size, bool)
            else:
                on = (ny >= 0) & (ny < H) & (nx >= 0) & (nx < W)
                ny, nx = ny.clip(0, H - 1), nx.clip(0, W - 1)
            deg += on
            nb = idx[ny, nx]
            cols[:, k] = np.where(on & (nb >= 0), nb, absent)
        cols.sort(axis=1)
        times = (cols[:, :, None] == cols[:, None, :]).sum(2)  # each column's entries in its row
        keep = cols != absent
        keep[:, 1:] &= cols[:, 1:] != cols[:, :-1]
        vals = np.where(cols == me[:, None], deg[:, None] + lam - (times - 1), -times.astype(np.float64))
        counts = keep.sum(1)
        k = int(counts.sum())
        indices[at:at + k] = cols[keep]
        data[at:at + k] = vals[keep]
        indptr[row + 1:row + 1 + yy.size] = at + np.cumsum(counts)
        at += k
        row += yy.size
    return data[:at], indices[:at], indptr


def _solve_fixed(div, lam, fixed, tileable):
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    free = ~fixed
    n = int(free.sum())
    A = sp.csr_matrix(_laplacian(free, lam, tileable), shape=(n, n))
    # The solution takes the divergence's place, a channel once its right-hand side is read
    # (an image-sized array fewer at the blend's peak: 48 MB at 2048).
    out = div
    # CG's vector products are thin: on several BLAS threads waking them costs
    # more than the work (a 400 px hole: 1.3 s against 0.04 s on one, loaded).
    with single_thread_blas():
        for ch in range(div.shape[2]):
            plane = out[..., ch]
            rhs = plane[free].astype(np.float64)
            plane[fixed] = 0.0
            sol, _ = spla.cg(A, rhs, rtol=1e-6, maxiter=2000)
            del rhs
            plane[free] = sol
    return out


def _blurred(a, sigma):
    import cv2

    return cv2.GaussianBlur(a, (0, 0), sigma, borderType=cv2.BORDER_REFLECT).reshape(a.shape)


def _normalised_blur(ex, valid, sigma):
    """``ex`` blurred by normalised convolution where ``valid`` (hidden pixels keep their
    values and do not bleed into the blur), in bands of rows: a fill's exemplar is its image, and the
    full-size weights, products and quotients were 112 MB at 2048 px (the blend's peak then).
    Each band is blurred with a halo past the kernel's reach, so the values are the
    full-size blur's (the same width: OpenCV's vector code runs the same way on every row)."""
    H = ex.shape[0]
    halo = int(4 * sigma) + 2  # OpenCV's float32 kernel reaches 4 sigma
    out = np.empty_like(ex)
    for y0, y1 in row_bands(H, ex.shape[1], _BLUR_BAND_PIXELS):
        a, z = max(0, y0 - halo), min(H, y1 + halo)
        v = valid[a:z].astype(np.float32)
        norm = np.maximum(_blurred(v, sigma), 1e-6)[y0 - a:y1 - a, :, None]
        band = _blurred(ex[a:z] * v[..., None], sigma)[y0 - a:y1 - a]
        band /= norm
        out[y0:y1] = np.where(valid[y0:y1, :, None], band, ex[y0:y1])
    return out


def _free_box(fixed: np.ndarray):
    """Slices of the box around the pixels not ``fixed`` grown by one pixel (their neighbours),
    or None when that is the whole image or no pixel is free."""
    rows, cols = np.flatnonzero(~fixed.all(axis=1)), np.flatnonzero(~fixed.all(axis=0))
    if not rows.size:
        return None
    H, W = fixed.shape
    y0, y1 = max(int(rows[0]) - 1, 0), min(int(rows[-1]) + 2, H)
    x0, x1 = max(int(cols[0]) - 1, 0), min(int(cols[-1]) + 2, W)
    if (y0, y1, x0, x1) == (0, H, 0, W):
        return None
    return slice(y0, y1), slice(x0, x1)


def blend_seams(image, source, exemplar, *, scale=BLEND_SCALE, tileable=False, fixed=None, channels=None,
                smooth=SEAM_SMOOTH, valid=None):
    """Gradient-domain blend of a cut output along its seams.

    Parameters
    ----------
    image : ndarray of float32, (H, W, C)
        The cut output (each pixel the exemplar at ``source``).
    source : ndarray of int, (H, W, 2)
    exemplar : ndarray of float32, (h, w, C)
    scale : float
        Pixels over which a seam's step is spread (``lam = 1 / scale^2``).
    tileable : bool
        The output wraps (seams across the wrap borders are blended too).
    fixed : ndarray of bool, (H, W), optional
        Pixels that must not change (hole filling: the known pixels).
    channels : sequence of int, optional
        Channels to blend (default all); the others stay copies.
    valid : ndarray of bool, (h, w), optional
        Exemplar pixels the residuals may read (see :func:`seam_residuals`).
    smooth : float
        The residuals are taken from the exemplar blurred by a Gaussian of
        this sigma (pixels; 0: none): only the low-frequency part of the step
        between two copies shows as a line, their fine detail differs
        everywhere anyway, and correcting it would smear it over ``scale``.

    Returns
    -------
    image : ndarray of float32, (H, W, C)
        Blended, clipped to [0, 1].
    source : ndarray of int32, (H, W, 2)
        ``-1`` where a pixel changed by half an 8-bit level or more.
    changed : int
        Number of such pixels.

    References
    ----------
    Perez, Gangnet, Blake. Poisson Image Editing. SIGGRAPH 2003.
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures. SIGGRAPH 2003, section 3.3.

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8, 1)
    >>> src = np.stack(np.mgrid[0:8, 0:8], -1).astype(np.int32)
    >>> src[:, 4:, 0] = np.clip(src[:, 4:, 0] - 3, 0, 7)     # a seam at column 4
    >>> img = ex[src[..., 0], src[..., 1]]
    >>> out, s, n = blend_seams(img, src, ex, scale=8, smooth=0)
    >>> bool(abs(out[:, 4] - out[:, 3]).mean() < abs(img[:, 4] - img[:, 3]).mean())
    True
    """
    img = np.asarray(image, np.float32)
    ex = np.asarray(exemplar, np.float32)
    if ex.ndim == 2:
        ex = ex[..., None]
    if smooth > 0:
        ex = _blurred(ex, float(smooth)) if valid is None else _normalised_blur(ex, valid, float(smooth))
    sel = list(range(img.shape[2])) if channels is None else [int(c) for c in channels]
    src = np.array(source, np.int32, copy=True)
    box = None if fixed is None or tileable else _free_box(fixed)
    if box is None:
        result = out = np.empty_like(img)
        src_box = src
    else:
        # Only the free pixels move, and their equations read their own edges: the
        # same system and the same correction from the box around them alone.
        result = img.copy()
        img, out, src_box, fixed = img[box], result[box], src[box], fixed[box]
    div = _seam_divergence(src_box, ex, tileable=tileable, valid=valid, channels=sel)
    corr = _solve(div, 1.0 / float(scale) ** 2, tileable=tileable, fixed=fixed)
    del div
    changed_total = 0
    # Element-wise, so a band of rows at a time (synth.steps.bands): no full-size temporaries.
    for y0, y1 in row_bands(*img.shape[:2]):
        im = img[y0:y1]
        o = im.copy()
        o[..., sel] = np.clip(im[..., sel] + corr[y0:y1], 0.0, 1.0)
        if fixed is not None:
            o[fixed[y0:y1]] = im[fixed[y0:y1]]
        changed = np.any(np.abs(o - im) >= _LEVEL, axis=-1)
        # Below half an 8-bit level the change cannot be seen: such pixels stay
        # exact copies, so ``source`` stays exact wherever it is not -1.
        o[~changed] = im[~changed]
        out[y0:y1] = o
        src_box[y0:y1][changed] = -1
        changed_total += int(changed.sum())
    return result, src, changed_total
