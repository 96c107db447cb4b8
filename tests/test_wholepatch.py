"""synth.methods.graphcut.wholepatch: scanline order, covering the canvas, the masks, matching.

WholePatchFill works on graph cut's canvas (the output being built with its
provenance ``src`` and coverage); the tests build one directly and check what the
fill promises: every output pixel covered by a verbatim copy of an exemplar pixel
that may be copied, known pixels untouched, the same seed the same output, at
least one placement per claim's worth of uncovered pixels, uniform translations
without matching, and entire-patch matching that finds an exact match of the
covered output.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from synth.methods.graphcut.wholepatch import WholePatchFill, first_uncovered

from conftest import rand_ex

BACKEND = "pymaxflow"


def make_canvas(ex, H, W, *, tileable=False, valid=None):
    from synth.methods.graphcut.canvas import _Canvas  # graph cut's canvas: the fill's one client

    return _Canvas(ex, H, W, tileable, False, valid=valid)


def fill(ex, H, W, *, claim=(6, 6), margin=(3, 3), k=0.1, match=True, seed=0, tileable=False,
         valid=None, hole=None, bar=None):
    cv = make_canvas(ex, H, W, tileable=tileable, valid=valid)
    if hole is not None:  # hole filling, as graph cut sets it up: known pixels are themselves, locked
        known = ~hole
        yy, xx = np.mgrid[0:H, 0:W].astype(np.int32)
        cv.src[known] = np.stack([yy, xx], -1)[known]
        cv.covered[:] = known
        cv.locked = known
    sigma2 = float(ex.var())
    placed = WholePatchFill(cv, claim, margin, k=k, sigma2=sigma2, match=match,
                            rng=np.random.default_rng(seed)).run(BACKEND, bar)
    return cv, placed


def assert_verbatim_copies(cv, ex, valid=None):
    assert cv.covered.all()
    sy, sx = cv.src[..., 0], cv.src[..., 1]
    assert (sy >= 0).all() and (sy < ex.shape[0]).all() and (sx >= 0).all() and (sx < ex.shape[1]).all()
    np.testing.assert_array_equal(cv.img, ex[sy, sx])
    if valid is not None:
        assert valid[sy, sx].all()


# ---------------------------------------------------------------- first_uncovered

@pytest.mark.parametrize("seed", range(6))
def test_first_uncovered_is_the_first_false_at_or_after_start(seed):
    rng = np.random.default_rng(seed)
    covered = rng.random((rng.integers(1, 40), rng.integers(1, 40))) < rng.uniform(0.5, 1.0)
    flat = covered.ravel()
    for start in range(0, flat.size + 2, max(1, flat.size // 17)):
        want = next((i for i in range(start, flat.size) if not flat[i]), None)
        assert first_uncovered(covered, start) == want


def test_first_uncovered_across_large_outputs():
    covered = np.ones((300, 310), bool)  # more pixels than one scan chunk
    assert first_uncovered(covered) is None
    for idx in (0, 65535, 65536, 65537, 70001, covered.size - 1):
        c = covered.copy()
        c.ravel()[idx] = False
        assert first_uncovered(c) == idx
        assert first_uncovered(c, idx) == idx
        assert first_uncovered(c, idx + 1) is None


# ---------------------------------------------------------------- covering the canvas

@pytest.mark.parametrize("match", [True, False])
@pytest.mark.parametrize("tileable", [False, True])
def test_fill_covers_the_canvas_with_verbatim_copies(match, tileable):
    ex = rand_ex((20, 18, 3), 1)
    claim = (6, 5)
    updates = []

    class Bar:
        def update(self, n):
            updates.append(n)

    cv, placed = fill(ex, 30, 27, claim=claim, match=match, tileable=tileable, bar=Bar())
    assert_verbatim_copies(cv, ex)
    # A placement takes at most its claim of uncovered pixels.
    assert placed >= -(-30 * 27 // (claim[0] * claim[1]))
    assert len(updates) == placed and sum(updates) == 30 * 27 and min(updates) > 0


def test_fill_is_deterministic_for_a_seed():
    ex = rand_ex((16, 16, 3), 2)
    a, na = fill(ex, 24, 24, seed=5)
    b, nb = fill(ex, 24, 24, seed=5)
    c, _ = fill(ex, 24, 24, seed=6)
    assert na == nb
    assert a.src.tobytes() == b.src.tobytes() and a.img.tobytes() == b.img.tobytes()
    assert a.src.tobytes() != c.src.tobytes()


def test_masked_exemplar_pixels_are_never_copied():
    ex = rand_ex((20, 20, 3), 3)
    valid = np.ones((20, 20), bool)
    valid[5:12, 4:15] = False
    valid[:, 18:] = False
    for match in (True, False):
        cv, _ = fill(ex, 26, 26, valid=valid, match=match)
        assert_verbatim_copies(cv, ex, valid)


def test_hole_filling_keeps_known_pixels_and_copies_from_them_only():
    ex = rand_ex((28, 28, 3), 4)
    hole = np.zeros((28, 28), bool)
    hole[9:19, 6:17] = True
    cv, _ = fill(ex, 28, 28, valid=~hole, hole=hole)
    assert_verbatim_copies(cv, ex, ~hole)
    yy, xx = np.mgrid[0:28, 0:28]
    known = ~hole
    assert (cv.src[known, 0] == yy[known]).all() and (cv.src[known, 1] == xx[known]).all()
    np.testing.assert_array_equal(cv.img[known], ex[known])


def test_no_copyable_pixel_is_a_value_error():
    ex = rand_ex((10, 10, 3), 5)
    with pytest.raises(ValueError, match="no pixel"):
        fill(ex, 12, 12, valid=np.zeros((10, 10), bool))


# ---------------------------------------------------------------- choosing the translation

@pytest.mark.parametrize("match", [False, True])
def test_first_translation_is_uniform_over_those_keeping_the_claim_on_the_exemplar(match):
    # On an empty canvas there is nothing to match: the claim at (0, 0) is copied from
    # any translation that keeps it on the exemplar, (h - c + 1) x (w - c + 1) of them.
    ex = rand_ex((6, 7, 3), 6)
    c, n = 4, 600  # 12 translations, 50 draws expected of each
    ny, nx = 6 - c + 1, 7 - c + 1
    counts = np.zeros(ny * nx)
    rng = np.random.default_rng(7)
    for _ in range(n):
        cv = make_canvas(ex, 12, 12)
        f = WholePatchFill(cv, (c, c), (2, 2), k=0.1, sigma2=float(ex.var()), match=match, rng=rng)
        assert f.place_next((0, 0), BACKEND) == c * c
        assert cv.covered[:c, :c].all() and cv.covered.sum() == c * c
        ey, ex_ = cv.src[0, 0]
        np.testing.assert_array_equal(cv.src[:c, :c] - cv.src[0, 0], np.stack(np.mgrid[0:c, 0:c], -1))
        assert 0 <= ey < ny and 0 <= ex_ < nx
        counts[ey * nx + ex_] += 1
    expected = n / counts.size
    stat = ((counts - expected) ** 2 / expected).sum()
    assert stat < chi2.isf(1e-6, counts.size - 1)


def duplicated_exemplar(seed):
    """A random exemplar whose rows 1..6, columns 1..16 appear again at rows 19..24, columns 13..28."""
    ex = rand_ex((32, 32, 3), seed)
    ex[19:25, 13:29] = ex[1:7, 1:17]
    return ex


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matching_finds_an_exact_match_that_is_not_a_continuation(seed):
    """The covered strip (rows 0..5) is a truthful copy of the exemplar from (1, 1); the same
    pixels also stand at (19, 13). Continuing the copy already there is excluded (it would
    grow one verbatim copy), so at a low temperature matching takes the other exact match:
    every pixel the placement takes comes from translation (19, 13)."""
    ex = duplicated_exemplar(seed)
    H = W = 16
    cv = make_canvas(ex, H, W)
    yy, xx = np.mgrid[0:6, 0:W]
    cv.src[:6] = np.stack([yy + 1, xx + 1], -1)
    cv.covered[:6] = True
    f = WholePatchFill(cv, (6, 6), (3, 3), k=1e-3, sigma2=float(ex.var()), match=True,
                       rng=np.random.default_rng(seed))
    u = divmod(first_uncovered(cv.covered), W)
    assert u == (6, 0)
    taken = f.place_next(u, BACKEND)
    new = cv.covered.copy()
    new[:6] = False
    assert new.sum() == 36 and new[6:12, :6].all()  # the claim, no more
    assert taken >= 36  # the claim, and any covered pixels the cut gave to the new copy
    gy, gx = np.nonzero(new)
    np.testing.assert_array_equal(cv.src[gy, gx], np.stack([gy + 19, gx + 13], -1))
    np.testing.assert_array_equal(cv.img[gy, gx], ex[gy + 19, gx + 13])
    # The covered strip agrees with both copies: whichever the cut kept, the pixels are the same.
    old = np.stack([yy + 1, xx + 1], -1)
    other = np.stack([yy + 19, xx + 13], -1)
    assert ((cv.src[:6] == old).all(-1) | (cv.src[:6] == other).all(-1)).all()
    np.testing.assert_array_equal(cv.img[:6], ex[yy + 1, xx + 1])


def test_without_matching_the_exact_match_is_just_one_of_many():
    # The same canvas without matching: the translation is drawn uniformly, so over a few
    # seeds it is not always the exact match (the test above is about matching).
    ex = duplicated_exemplar(0)
    hits = 0
    for seed in range(8):
        cv = make_canvas(ex, 16, 16)
        yy, xx = np.mgrid[0:6, 0:16]
        cv.src[:6] = np.stack([yy + 1, xx + 1], -1)
        cv.covered[:6] = True
        WholePatchFill(cv, (6, 6), (3, 3), k=1e-3, sigma2=float(ex.var()), match=False,
                       rng=np.random.default_rng(seed)).place_next((6, 0), BACKEND)
        hits += tuple(cv.src[8, 2]) == (27, 15)
    assert hits < 8
