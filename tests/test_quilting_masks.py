"""synth.methods.quilting.masks: hole block positions, the hole canvas, the hole cut, fitting the block.

Cut costs are integers here, so every sum (and the 2**24 known-pixel surcharge and
its removal) is exact in float64 and results are compared for equality.
"""
from __future__ import annotations

import types

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synth.methods.quilting.boundary_cut import boundary_mask, min_error_cut
from synth.methods.quilting.masks import fit_block, hole_canvas, hole_cut, hole_positions
from texcore.params import ClampWarning, ParameterError, clamp_to_data


# ---------------------------------------------------------------- hole_positions

@st.composite
def holes(draw):
    H, W = draw(st.integers(6, 90)), draw(st.integers(6, 90))
    block = draw(st.integers(2, min(H, W)))
    step = draw(st.integers(1, block))
    seed = draw(st.integers(0, 2**31))
    rng = np.random.default_rng(seed)
    hole = np.zeros((H, W), bool)
    y0, x0 = rng.integers(0, H), rng.integers(0, W)
    hole[y0:y0 + rng.integers(1, H + 1), x0:x0 + rng.integers(1, W + 1)] = True
    hole &= rng.random((H, W)) < draw(st.sampled_from([0.05, 0.5, 1.0]))
    hole[y0, x0] = True
    return hole, block, step


@settings(max_examples=150, deadline=None)
@given(holes())
def test_hole_positions_cover_every_hole_pixel_with_context(case):
    hole, block, step = case
    H, W = hole.shape
    rows, cols = hole_positions(hole, block, step)
    ys, xs = np.nonzero(hole)
    for origins, extent, lo, hi, px in ((rows, H, ys.min(), ys.max() + 1, ys),
                                        (cols, W, xs.min(), xs.max() + 1, xs)):
        o = np.asarray(origins)
        assert (np.diff(o) > 0).all() and (np.diff(o) <= step).all()  # overlap at least block - step
        assert o[0] >= 0 and o[-1] + block <= extent                     # clipped to the image
        covered = np.zeros(extent, bool)
        for v in o:
            covered[v:v + block] = True
        assert covered[px].all()                                         # every hole pixel
        ctx = block - step                                               # and one overlap of context
        assert covered[max(0, lo - ctx):min(extent, hi + ctx)].all()
        # Nothing far outside: the first block starts within the context before the hole.
        assert o[0] >= max(0, lo - ctx) - block


def test_hole_positions_of_an_empty_hole_and_a_pixel():
    assert hole_positions(np.zeros((20, 30), bool), 8, 6) == ([0], [0])
    hole = np.zeros((40, 40), bool)
    hole[20, 21] = True
    rows, cols = hole_positions(hole, 8, 6)  # context 2: rows [18, 23) fit one block at 18
    assert rows == [18] and cols == [19]
    hole = np.zeros((40, 40), bool)
    hole[39, 0] = True  # at the corner: clipped to the image
    assert hole_positions(hole, 8, 6) == ([32], [0])


# ---------------------------------------------------------------- hole_canvas

def test_hole_canvas_known_pixels_are_themselves():
    rng = np.random.default_rng(0)
    ex = rng.random((9, 11, 3), dtype=np.float32)
    known = rng.random((9, 11)) < 0.6
    out, src, filled = hole_canvas(ex, known)
    assert out.dtype == np.float32 and out.shape == ex.shape
    np.testing.assert_array_equal(out[known], ex[known])
    assert not out[~known].any()
    yy, xx = np.mgrid[0:9, 0:11]
    assert src.dtype == np.int32
    np.testing.assert_array_equal(src, np.stack([yy, xx], -1))
    np.testing.assert_array_equal(filled, known)
    filled[:] = False  # the caller fills it in place: a copy, not the caller's mask
    assert known.any()


# ---------------------------------------------------------------- hole_cut

def int_errors(n, seed, hi=10):
    return np.random.default_rng(seed).integers(0, hi, (n, n)).astype(np.float64)


@pytest.mark.parametrize("widths", [dict(left=3), dict(top=2), dict(left=3, top=4),
                                    dict(left=2, top=2, right=3, bottom=2)])
def test_hole_cut_with_every_pixel_free_is_the_boundary_cut(widths):
    e = np.random.default_rng(1).random((12, 12))
    new, cost = hole_cut(e, np.ones((12, 12), bool), widths)
    want_new, want_cost = boundary_mask(e, **widths)
    np.testing.assert_array_equal(new, want_new)
    assert cost == want_cost


@pytest.mark.parametrize("side", ["left", "top"])
def test_hole_cut_through_known_pixels_only_leaves_the_surcharge_out(side):
    # Every cut through a one-sided strip has one pixel per row (column): the surcharge is
    # the same for all, so the cut and its cost are those of the plain minimum-error cut.
    e = int_errors(10, 2)
    free = np.ones((10, 10), bool)
    if side == "left":
        free[:, :3] = False
        want_cost = min_error_cut(e[:, :3])[1]
    else:
        free[:3] = False
        want_cost = min_error_cut(e[:3].T)[1]
    new, cost = hole_cut(e, free, {side: 3})
    want_new, plain = boundary_mask(e, **{side: 3})
    assert cost == want_cost == plain
    np.testing.assert_array_equal(new, want_new)


def test_hole_cut_takes_the_only_free_path_however_costly():
    n = 10
    e = int_errors(n, 3)
    e[:, 1] = 50  # the free column is the most expensive one
    free = np.ones((n, n), bool)
    free[:, :3] = False
    free[:, 1] = True
    new, cost = hole_cut(e, free, {"left": 3})
    assert cost == 50 * n
    want = np.zeros((n, n), bool)
    want[:, 1:] = True  # the cut pixels and the block's side of them
    np.testing.assert_array_equal(new, want)
    assert boundary_mask(e, left=3)[1] < cost  # the plain cut goes elsewhere


def test_hole_cut_joins_the_corner_along_the_free_pixels():
    n = 10
    e = int_errors(n, 4)
    e[:, 1] = 40
    e[1, :] = 40
    free = np.ones((n, n), bool)
    free[:, :3] = False
    free[:3, :] = False
    free[1:, 1] = True
    free[1, 1:] = True
    new, cost = hole_cut(e, free, {"left": 3, "top": 3})
    # Down column 1 from the meeting pixel (1, 1), along row 1 from it: 2 (n - 1) - 1 pixels.
    assert cost == e[1:, 1].sum() + e[1, 2:].sum() == 40 * (2 * n - 3)
    want = np.zeros((n, n), bool)
    want[1:, 1:] = True
    np.testing.assert_array_equal(new, want)


# ---------------------------------------------------------------- fit_block

def job(valid_shape=(40, 40), hole=None, exemplar_mask=None, seed=0):
    ex = np.random.default_rng(seed).random((*valid_shape, 3), dtype=np.float32)
    clamped: dict = {}
    return types.SimpleNamespace(exemplar=ex, mask=hole, exemplar_mask=exemplar_mask, clamped=clamped,
                                 clamp=lambda name, value, limit, why, values=None: clamp_to_data(
                                     name, value, limit, why, clamped, values=values))


def brute_windows(valid, b, wrap):
    h, w = valid.shape
    if wrap:
        v = np.pad(valid, ((0, b - 1), (0, b - 1)), mode="wrap")
        return np.array([[v[y:y + b, x:x + b].all() for x in range(w)] for y in range(h)])
    return np.array([[valid[y:y + b, x:x + b].all() for x in range(w - b + 1)] for y in range(h - b + 1)])


@pytest.mark.parametrize("wrap", [False, True])
def test_fit_block_positions_are_the_blocks_wholly_in_the_copyable_pixels(wrap):
    rng = np.random.default_rng(5)
    hidden = rng.random((30, 33)) < 0.01
    hole = np.zeros((30, 33), bool)
    hole[10:16, 20:27] = True
    j = job((30, 33), hole=hole, exemplar_mask=hidden)
    block, overlap, pos = fit_block(j, 6, 2, False, False, wrap)
    assert (block, overlap) == (6, 2)
    np.testing.assert_array_equal(pos, brute_windows(~hole & ~hidden, 6, wrap))
    assert pos.any() and not pos.all()


def test_fit_block_shrinks_by_three_quarters_to_the_first_block_that_fits():
    hidden = np.ones((40, 40), bool)
    hidden[5:14, 20:29] = False  # a 9 x 9 copyable square
    j = job(exemplar_mask=hidden)
    seq, b = [], 32
    while b > 4:
        seq.append(b)
        b = max(4, b * 3 // 4)
    seq.append(4)
    assert seq == [32, 24, 18, 13, 9, 6, 4]
    block, overlap, pos = fit_block(j, 32, 5, True, True, False)
    assert block == 9 and overlap == max(1, 9 // 6)
    assert pos.sum() == 1 and pos[5, 20]
    # A fixed overlap sized for the block asked for is clamped to half the block that fits, with one
    # warning (block - 1 would step one pixel per block); one that fits that half is kept.
    for asked in (5, 12):
        with pytest.warns(ClampWarning, match="half the 9-pixel block"):
            assert fit_block(job(exemplar_mask=hidden), 32, asked, True, False, False)[:2] == (9, 4)
    assert fit_block(j, 32, 3, True, False, False)[:2] == (9, 3)
    # A block that fits is never shrunk.
    assert fit_block(j, 8, 3, True, True, False)[:2] == (8, 3)


def test_fit_block_clamps_at_four_then_refuses():
    hidden = np.ones((20, 20), bool)
    hidden[2:6, 3:7] = False  # 4 x 4: the smallest block fits
    block, _, pos = fit_block(job((20, 20), exemplar_mask=hidden), 16, 2, True, True, False)
    assert block == 4 and pos.sum() == 1
    hidden[2:6, 3] = True  # 4 x 3: nothing does
    with pytest.raises(ParameterError) as err:
        fit_block(job((20, 20), exemplar_mask=hidden), 16, 2, True, True, False)
    assert err.value.name == "block" and "4x4" in str(err.value)


@pytest.mark.parametrize("which,words", [("hole", "the known pixels"),
                                         ("exemplar_mask", "the pixels the exemplar_mask leaves"),
                                         ("both", "the known pixels outside the exemplar_mask")])
def test_fit_block_without_auto_block_refuses_a_block_that_does_not_fit(which, words):
    m = np.zeros((20, 20), bool)
    m[:, ::5] = True  # no 5 x 5 block lies clear of these columns
    hole = m if which in ("hole", "both") else None
    hidden = m if which in ("exemplar_mask", "both") else None
    with pytest.raises(ParameterError) as err:
        fit_block(job((20, 20), hole=hole, exemplar_mask=hidden), 5, 1, False, True, False)
    assert err.value.name == "block"
    assert words in str(err.value) and "5x5" in str(err.value)
    assert fit_block(job((20, 20), hole=hole, exemplar_mask=hidden), 4, 1, False, True, False)[0] == 4


@pytest.mark.parametrize("ties", [False, True])
def test_narrow_strips_cut_as_the_vectorised_programme(ties, monkeypatch):
    # Strips up to _NARROW wide run the programme's rows on Python floats: the same
    # cuts and costs, bit for bit, as the numpy rows (ties included).
    import synth.methods.quilting.boundary_cut as bc

    rng = np.random.default_rng(7)
    cases = []
    for _ in range(60):
        n = int(rng.integers(4, 24))
        e = rng.integers(0, 3, (n, n)).astype(float) if ties else rng.random((n, n)) ** 3
        kw = {s: int(rng.integers(0, n // 3 + 1)) for s in ("left", "top", "right", "bottom")}
        cases.append((e, kw))
    fast = [boundary_mask(e, **kw) for e, kw in cases]
    monkeypatch.setattr(bc, "_NARROW", 0)
    for (e, kw), (new, cost) in zip(cases, fast):
        ref_new, ref_cost = boundary_mask(e, **kw)
        assert np.array_equal(new, ref_new) and cost == ref_cost
