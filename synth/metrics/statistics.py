"""Texture statistics of images: colour histograms, local binary patterns, grey-level
co-occurrence, and the wrap-around jump of tileable images."""
from __future__ import annotations

import numpy as np

from texcore import as_image
from texcore.colour import luminance as _luminance

from ._checks import _pair, _pos_int

__all__ = ["wrap_seam_ratio", "luminance", "histogram_distance", "lbp_distance", "glcm_properties",
           "glcm_distance", "GLCM_PROPERTIES"]


_WRAP_EPS = 1e-10


def wrap_seam_ratio(image) -> dict:
    """How much larger the wrap-around jump is than the image's own neighbour jumps.

    ``u`` = mean over rows of ``||I[y, 0] - I[y, W-1]||^2`` divided by the mean
    of ``||I[y, x+1] - I[y, x]||^2`` over the interior (columns); ``v`` likewise
    for rows. A periodic texture continues across its border, so the wrap jump
    is an ordinary neighbour jump and the ratio is about 1; a photo crop has an
    unrelated pixel on the other side, which for neighbour correlation rho gives
    about 1 / (1 - rho) (10 or more for natural images). A single number meant
    for tables: mapping.tiling has the richer checks. "About 1" is a statement
    about averages: the border samples each phase of the pattern once per row,
    so a pattern that is periodic but constant along the border (vertical
    stripes) has its wrap jump equal to one phase's jump rather than the mean.

    Parameters
    ----------
    image : ndarray, (H, W) or (H, W, C), float in [0, 1]

    Returns
    -------
    dict
        ``u``, ``v`` and ``ratio`` = max(u, v) (the worse border decides). A
        tiny epsilon in numerator and denominator makes a constant image 1 and
        a side of one pixel (which wraps onto itself) 1.

    References
    ----------
    Kwatra, Schoedl, Essa, Turk, Bobick. Graphcut Textures: Image and Video
    Synthesis Using Graph Cuts. SIGGRAPH 2003 (tileable output, section 4).

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:32, 0:64]
    >>> stripes = (0.5 + 0.4 * np.sin(2 * np.pi * (xx + yy) / 16)).astype(np.float32)
    >>> round(wrap_seam_ratio(stripes)["ratio"], 3)
    1.0
    """
    img, _ = as_image(image, name="image")
    img = img.astype(np.float64)

    def one(axis):
        n = img.shape[axis]
        if n < 2:
            return 1.0
        interior = (np.diff(img, axis=axis) ** 2).sum(axis=-1).mean()
        first = np.take(img, 0, axis=axis)
        last = np.take(img, n - 1, axis=axis)
        border = ((first - last) ** 2).sum(axis=-1).mean()
        return float((border + _WRAP_EPS) / (interior + _WRAP_EPS))

    u, v = one(1), one(0)
    return {"u": u, "v": v, "ratio": max(u, v)}



def luminance(image) -> np.ndarray:
    """Luminance in [0, 1], (H, W): Rec. 709 weights of the first three channels.

    One channel is returned as is; two channels are read as grey + alpha and
    four or more as RGB + extra channels, whose extras are ignored.
    """
    img, _ = as_image(image, name="image")
    return _luminance(img)


def _chi_square(p: np.ndarray, q: np.ndarray) -> float:
    """Chi-square distance 0.5 * sum (p - q)^2 / (p + q) of two distributions, in [0, 1]."""
    s = p + q
    nz = s > 0
    return float(0.5 * (((p - q) ** 2)[nz] / s[nz]).sum())


def histogram_distance(a, b, *, bins: int = 32) -> float:
    """Chi-square distance of the per-channel colour histograms, averaged over channels.

    Each channel's values are binned into ``bins`` equal bins over [0, 1] and
    normalised to a distribution; the distance is ``0.5 * sum (p - q)^2 / (p + q)``,
    0 for equal histograms and 1 for disjoint ones.

    Parameters
    ----------
    a, b : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Same channel count; sizes may differ.
    bins : int
        Bins per channel (default 32).

    Returns
    -------
    float in [0, 1]

    References
    ----------
    Swain, Ballard. Color Indexing. IJCV 1991 (histogram comparison).
    Heeger, Bergen. Pyramid-Based Texture Analysis/Synthesis. SIGGRAPH 1995.

    Examples
    --------
    >>> import numpy as np
    >>> histogram_distance(np.zeros((8, 8)), np.ones((8, 8)))
    1.0
    """
    x, y = _pair(a, b)
    bins = _pos_int(bins, "bins")
    dists = []
    for c in range(x.shape[2]):
        p = np.histogram(x[..., c], bins=bins, range=(0.0, 1.0))[0].astype(np.float64)
        q = np.histogram(y[..., c], bins=bins, range=(0.0, 1.0))[0].astype(np.float64)
        dists.append(_chi_square(p / p.sum(), q / q.sum()))
    return float(np.mean(dists))


def _lbp_hist(image, points: int, radius: float) -> np.ndarray:
    from skimage.feature import local_binary_pattern

    lum = np.round(luminance(image) * 255.0).astype(np.uint8)
    codes = local_binary_pattern(lum, points, radius, method="uniform")
    hist = np.bincount(codes.astype(np.int64).ravel(), minlength=points + 2).astype(np.float64)
    return hist / hist.sum()


def lbp_distance(a, b, *, points: int = 8, radius: float = 1.0) -> float:
    """Chi-square distance of uniform local-binary-pattern histograms of the luminance.

    Rotation-invariant uniform LBP codes (``points + 2`` of them) summarise the
    micro-structure (edges, corners, spots, flat areas) independently of
    contrast; the histograms are compared as in :func:`histogram_distance`.

    Parameters
    ----------
    a, b : ndarray, (H, W) or (H, W, C), float in [0, 1]
        Converted with :func:`luminance` and quantised to 8 bits.
    points, radius :
        LBP neighbours and radius (default 8, 1).

    Returns
    -------
    float in [0, 1]

    References
    ----------
    Ojala, Pietikainen, Maenpaa. Multiresolution Gray-Scale and Rotation
    Invariant Texture Classification with Local Binary Patterns. IEEE TPAMI
    24(7), 2002.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> lbp_distance(img, img)
    0.0
    """
    points = _pos_int(points, "points")
    return _chi_square(_lbp_hist(a, points, radius), _lbp_hist(b, points, radius))


GLCM_PROPERTIES = ("contrast", "homogeneity", "energy", "correlation")


def glcm_properties(image, *, levels: int = 32, distance: int = 1) -> dict:
    """Grey-level co-occurrence properties of the luminance, averaged over 4 directions.

    Parameters
    ----------
    image : ndarray, (H, W) or (H, W, C), float in [0, 1]
    levels : int
        Grey levels the luminance is quantised to (default 32).
    distance : int
        Pixel distance of the co-occurring pairs (default 1), at angles 0, 45,
        90 and 135 degrees, symmetric and normalised.

    Returns
    -------
    dict
        ``contrast`` (>= 0, in squared grey levels), ``homogeneity``, ``energy``
        (in [0, 1]) and ``correlation`` (in [-1, 1]; 1 for a constant image).

    References
    ----------
    Haralick, Shanmugam, Dinstein. Textural Features for Image Classification.
    IEEE Trans. SMC 3(6), 1973.

    Examples
    --------
    >>> import numpy as np
    >>> glcm_properties(np.full((8, 8), 0.5))["energy"]
    1.0
    """
    from skimage.feature import graycomatrix, graycoprops

    levels = _pos_int(levels, "levels")
    distance = _pos_int(distance, "distance")
    q = np.minimum((luminance(image) * levels).astype(np.int64), levels - 1).astype(np.uint8)
    glcm = graycomatrix(q, distances=[distance], angles=[0, np.pi / 4, np.pi / 2, 3 * np.pi / 4],
                        levels=levels, symmetric=True, normed=True)
    out = {}
    for name in GLCM_PROPERTIES:
        with np.errstate(invalid="ignore", divide="ignore"):
            vals = graycoprops(glcm, name)[0]
        # Directions with no pairs (an image thinner than the distance) give 0/0.
        if name == "correlation":
            vals = np.nan_to_num(vals, nan=1.0)
        vals = vals[np.isfinite(vals)]
        out[name] = float(vals.mean()) if vals.size else (1.0 if name == "correlation" else 0.0)
    return out


def glcm_distance(a, b, *, levels: int = 32) -> float:
    """Mean normalised difference of the four GLCM properties, in [0, 1].

    Contrast (unbounded) is compared relatively, ``|ca - cb| / (ca + cb)``;
    homogeneity and energy (in [0, 1]) by their absolute difference;
    correlation (in [-1, 1]) by half its absolute difference.

    Parameters
    ----------
    a, b : ndarray, (H, W) or (H, W, C), float in [0, 1]
    levels : int
        Grey levels (default 32).

    Returns
    -------
    float in [0, 1]

    References
    ----------
    Haralick, Shanmugam, Dinstein. Textural Features for Image Classification.
    IEEE Trans. SMC 3(6), 1973.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    >>> glcm_distance(img, img)
    0.0
    """
    pa, pb = glcm_properties(a, levels=levels), glcm_properties(b, levels=levels)
    c = pa["contrast"] + pb["contrast"]
    terms = [
        abs(pa["contrast"] - pb["contrast"]) / c if c > 0 else 0.0,
        abs(pa["homogeneity"] - pb["homogeneity"]),
        abs(pa["energy"] - pb["energy"]),
        abs(pa["correlation"] - pb["correlation"]) / 2.0,
    ]
    return float(np.mean(terms))
