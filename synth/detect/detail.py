"""Two scores of broken structure that the coarse scores cannot see: lost fine detail and out-of-phase cuts.

``fine_contrast``: the output's fine detail (what a 1 px Gaussian blur removes,
its standard deviation) over the exemplar's. A washed-out output (blurred,
averaged) keeps its large shapes, which the coarse contrast of
:mod:`synth.detect.structure` measures, and loses the grain, which only this
scale shows. A synthesis made of the exemplar's own pixels keeps it near 1.

``phase_jog_share``: for a periodic exemplar with a lattice
(:func:`synth.steps.period.find_lattice`), the share of the output's cut edges
whose two copies are out of the exemplar's period
(:func:`synth.steps.period.phase_jogs`): rows or cells of the pattern jog
there. It reads the provenance, so it needs no visible coarse content (an 8 px
diamond plate has little at the coarse scales).
"""
from __future__ import annotations

import cv2
import numpy as np
from texcore import make_rng

from ..steps.period import find_lattice, phase_jogs
from .structure import WINDOW, WINDOWS, sample_windows

__all__ = ["fine_contrast", "has_stripes", "phase_scores"]

#: Gaussian sigma (px) of the fine-detail score: the finest scale a display shows.
FINE_SIGMA = 1.0
#: Side (px) of the sample windows fine detail is read from, in output and exemplar alike: the
#: statistic is local, and four such windows hold 147 kpx, so the cost is fixed (0.03 CPU s).
FINE_WINDOW = 192
#: An exemplar whose fine detail is under this (std, in [0, 1] units: a quarter of an 8-bit level)
#: has none to lose: its ratio is not judged (-1).
FINE_FLOOR = 0.25 / 255.0


def _fine_std(img: np.ndarray) -> float:
    img = np.ascontiguousarray(img, np.float32)
    blur = cv2.GaussianBlur(img, (0, 0), FINE_SIGMA, borderType=cv2.BORDER_REFLECT).reshape(img.shape)
    return float((img - blur).std(axis=(0, 1), dtype=np.float64).mean())


def _windows_fine_std(img: np.ndarray) -> float:
    H, W = img.shape[:2]
    return float(np.mean([_fine_std(img[y:y + h, x:x + w])
                          for y, x, h, w in sample_windows((H, W), FINE_WINDOW, WINDOWS, make_rng(3))]))


def fine_contrast(out: np.ndarray, ex: np.ndarray) -> float:
    """The output's fine detail over the exemplar's (-1 when the exemplar has none).

    Read from ``WINDOWS`` sample windows of ``FINE_WINDOW`` px of each (their
    mean), so the cost grows with neither.

    Parameters
    ----------
    out, ex : ndarray, (H, W, C) and (h, w, C)
        Output and exemplar, float in [0, 1].

    Returns
    -------
    float
        1 for an output with the exemplar's grain; a blur of sigma 6 px leaves 0.01-0.2.

    Examples
    --------
    >>> import cv2
    >>> ex = np.random.default_rng(0).random((64, 64, 1), dtype=np.float32)
    >>> round(fine_contrast(ex, ex), 3)
    1.0
    >>> blurred = cv2.GaussianBlur(ex, (0, 0), 3)[..., None]
    >>> fine_contrast(blurred, ex) < 0.2
    True
    """
    ref = _windows_fine_std(ex)
    if ref < FINE_FLOOR:
        return -1.0
    return _windows_fine_std(out) / ref


def has_stripes(ex: np.ndarray) -> bool:
    """Whether the exemplar's period is stripes straight across (:attr:`Lattice.stripes`, cached)."""
    lat = find_lattice(ex)  # cached by content: the method's own, mostly
    return lat is not None and lat.stripes


def phase_scores(src: np.ndarray, ex: np.ndarray, *, tileable: bool) -> dict:
    """``phase_jog_share`` of an output's cuts against the exemplar's lattice (-1: no lattice).

    The whole provenance map when it fits in the seam score's windows, else
    those windows (a mean over cut edges, estimated without bias by them).
    Call it for a periodic exemplar only: a near-regular photo (a brick wall)
    has a lattice too, but its clean outputs cut out of phase along mortar
    lines, where nobody sees it. Stripes straight across (:func:`has_stripes`)
    are judged too: their joints run the whole width, so a cut out of their
    phase starts or ends one, in plain view. A hole fill is judged whatever its
    image: its known pixels fix the phase (``synth.detect``).

    Examples
    --------
    >>> yy, xx = np.mgrid[0:64, 0:64]
    >>> ex = ((yy % 16 < 8) ^ (xx % 16 < 8)).astype(np.float32)[..., None]   # a checkerboard
    >>> src = np.stack([yy, xx % 32], -1)             # two copies two periods apart: in phase
    >>> phase_scores(src, ex, tileable=False)["phase_jog_share"]
    0.0
    >>> src[:, 32:, 1] += 8                           # half a period sideways: the cut jogs
    >>> phase_scores(src, ex, tileable=False)["phase_jog_share"]
    1.0
    """
    lat = find_lattice(ex)  # cached by content: the method's own, mostly
    if lat is None:
        return {"phase_jog_share": -1.0, "phase_cut_edges": 0}
    H, W = src.shape[:2]
    if H * W <= WINDOWS * WINDOW * WINDOW:
        j = phase_jogs(src, lat, tileable=tileable, area=False)
        cut, jog = j["cut_edges"], j["jog_edges"]
    else:
        cut = jog = 0
        for y, x, h, w in sample_windows((H, W), WINDOW, WINDOWS, make_rng(3)):
            j = phase_jogs(src[y:y + h, x:x + w], lat, area=False)
            cut, jog = cut + j["cut_edges"], jog + j["jog_edges"]
    return {"phase_jog_share": jog / cut if cut else 0.0, "phase_cut_edges": int(cut)}
