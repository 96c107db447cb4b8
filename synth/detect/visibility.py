"""How recognisable copied content is: the visibility factor of the copy flags.

A verbatim copy or a repeated region is a failure only when a person can
recognise it as the same thing seen twice (or as the exemplar itself). That
depends on the content: a copy of white noise, or of one period of a
periodic pattern, cannot be told from new content, while a face, a ramp or
a particular cluster of bricks is recognised at once.

Recognisability
---------------
Recognition works on the large shapes of a region, so the exemplar is seen
at the coarsest structure scale (:mod:`synth.detect.structure`: box filter over
4 x 4 pixels, 5 x 5 samples 4 px apart, a 20 px window):

    recognisability = heldout_4 / random_pairs_1  x  content_4

``heldout_4 / random_pairs_1`` is how unlike each other the parts of the
exemplar are at that scale (the held-out distance from each half to the
other, the worse of the two splits), in units of the exemplar's full-
resolution contrast (the random-pair patch distance): 0 for a periodic
exemplar, whose halves contain each other. ``content_4`` is the share of
the contrast that survives the box filter: 1/4 for white noise, near 1 for
a photograph or a ramp. Their product is the contrast of *distinctive*
coarse content as a share of the exemplar's contrast. Measured values:
white noise and fine-grained leather about 0.05, a 64 px brick wall 0.26,
a 32 px brick corner 0.43, a 64 px photo crop 0.50, a ramp 0.94, stripes and
checkerboards under 0.01.

Verbatim copying is scaled by ``min(1, recognisability / SEEN)``; a
repeated copy counts as large once its area reaches the size at which it is
recognised, ``LARGE_COPY`` of the exemplar area at ``REPEAT_AT`` (about a brick wall's
recognisability: a quarter of a 64 px wall repeated is seen, a few bricks
repeated are not) and shrinking or growing as ``1 / recognisability**2``
(the detectability of a pattern grows with contrast x sqrt(area), so the area
needed grows as 1 / contrast^2), never
under ``SMALLEST_LARGE`` of the exemplar area, and never over ``LATTICE_SHARE`` for content
recognisable at ``LATTICE_SEEN`` or more: copies of half the exemplar or more, shown twice or
more, make a lattice a person sees at once in any content but grain and noise (a 4x4 tiling of
the 512 px brick photo, recognisability 0.14, whose area law alone asks for copies larger than
the exemplar itself).

References
----------
Watson, Barlow, Robson. What does the eye see best? Nature 1983 (detection
thresholds grow as contrast x sqrt(area), the ideal observer's law).
Efros, Freeman. Image Quilting for Texture Synthesis and Transfer.
SIGGRAPH 2001 (repetition as a failure mode of patch methods).
"""
from __future__ import annotations

from .structure import SCALES, exemplar_structure

__all__ = ["LATTICE_SEEN", "LATTICE_SHARE", "REPEAT_AT", "SEEN", "large_copy_share", "recognisability",
           "visibility_factor"]

#: Recognisability at which a copy is fully recognisable: between a brick wall (0.26),
#: whose verbatim copy is seen, and a regular wall of stone blocks (0.14) or fine grain
#: (0.05), whose verbatim copies are not.
SEEN = 0.2
#: Share of the exemplar area at which a copy of content recognisable at ``REPEAT_AT``
#: counts as a large, recognisable copy.
LARGE_COPY = 0.25
REPEAT_AT = 0.3
#: The smallest large copy, as a share of the exemplar area, however recognisable.
SMALLEST_LARGE = 1.0 / 16.0
#: The largest large copy, as a share of the exemplar area, for content recognisable at
#: ``LATTICE_SEEN`` or more (between white noise and fine leather, 0.05, and the brick photo, 0.14).
LATTICE_SHARE = 0.5
LATTICE_SEEN = 0.1


def recognisability(ex) -> float:
    """Contrast of distinctive coarse content over the exemplar's contrast (0 periodic or noise, ~1 a ramp).

    Parameters
    ----------
    ex : ndarray of float32, (h, w, C)

    Examples
    --------
    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:48, 0:48]
    >>> checker = (((yy // 6) + (xx // 6)) % 2).astype(np.float32)[..., None]
    >>> recognisability(checker) < 0.05
    True
    >>> ramp = np.repeat((xx / 47.0).astype(np.float32)[..., None], 3, axis=2)
    >>> recognisability(ramp) > 0.5
    True
    """
    info = exemplar_structure(ex, largest_only=True)
    scales = [s for s in SCALES if s in info]
    if not scales or info["random_pairs"] <= 0:
        # Too small for any coarse patch: every part of it is seen at once.
        return 1.0 if info["random_pairs"] > 0 else 0.0
    e = info[max(scales)]
    return float(e["heldout"] / info["random_pairs"] * e["content"])


def visibility_factor(r: float) -> float:
    """Weight of a verbatim copy of content with recognisability ``r`` (1 once ``r >= SEEN``)."""
    return float(min(1.0, max(0.0, r) / SEEN))


def large_copy_share(r: float) -> float:
    """Share of the exemplar area from which a copy of content with recognisability ``r`` is recognised."""
    # Capped so that the number stays JSON-safe; no copy is a million exemplars large.
    if r <= 0:
        return 1e6
    share = min(1e6, max(SMALLEST_LARGE, LARGE_COPY * (REPEAT_AT / r) ** 2))
    return float(min(share, LATTICE_SHARE) if r >= LATTICE_SEEN else share)
