"""synth.steps.placement: block origins, masked matching costs against brute force, and sampling.

Costs are float32 correlations (cv2.matchTemplate) expanded as
``sum m E^2 - 2 sum m T E + sum m T^2``: each of the three sums adds N = |m| C products
of values in [0, 1], so each is at most N and float32 summation errs by at most
``N * N * eps32`` (a naive sum; pairwise or DFT sums do better). The tolerance is
three of those; a block one pixel off costs ~N / 6 (uniform values), far above it.

Sampling is checked by a chi-square goodness of fit over many draws with a fixed
seed, at the 1e-6 upper quantile of the chi-square distribution: a correct sampler
fails it with probability 1e-6 for a random seed, and the same statistic against a
nearby wrong distribution is shown to exceed the bound, so the check has power.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from conftest import rand_ex
from synth.steps.placement import (block_origins, choose_offset, masked_ssd, masked_ssd_sum,
                                   sample_log_weights, valid_block_costs)

EPS32 = float(np.finfo(np.float32).eps)


def cost_tolerance(mask, channels):
    n = float(np.count_nonzero(mask)) * channels
    return 3.0 * n * n * EPS32 + 1e-12


# ---------------------------------------------------------------- block_origins

@settings(max_examples=100, deadline=None)
@given(extent=st.integers(1, 400), block=st.integers(2, 64), data=st.data())
def test_block_origins_cover_with_overlap_at_least_block_minus_step(extent, block, data):
    step = data.draw(st.integers(1, block))
    o = block_origins(extent, block, step)
    assert o[0] == 0
    assert all(b - a == step for a, b in zip(o, o[1:]))  # overlap exactly block - step
    assert o[-1] + block >= extent                          # the last block reaches the end
    if len(o) > 1:
        assert o[-2] + block < extent                       # and none is superfluous
    else:
        assert extent <= block


@settings(max_examples=100, deadline=None)
@given(extent=st.integers(1, 400), block=st.integers(2, 64), data=st.data())
def test_block_origins_inside_lie_in_the_extent_evenly(extent, block, data):
    step = data.draw(st.integers(1, block))
    o = block_origins(extent, block, step, inside=True)
    if extent <= block:
        assert o == [0]
        return
    assert o[0] == 0 and o[-1] == extent - block             # every block inside, the ends reached
    gaps = np.diff(o)
    assert (gaps >= 1).all() and (gaps <= step).all()        # strictly increasing, overlap >= block - step
    assert len(o) == math.ceil((extent - block) / step) + 1  # as few as that allows
    assert gaps.max() - gaps.min() <= 1                      # spread evenly (rounded)


@settings(max_examples=100, deadline=None)
@given(extent=st.integers(2, 400), block=st.integers(2, 64), data=st.data())
def test_block_origins_tileable_keep_every_overlap_on_the_torus(extent, block, data):
    step = data.draw(st.integers(1, block))
    o = block_origins(extent, block, step, tileable=True)
    assert len(o) == max(2, math.ceil(extent / step))        # fewer could not keep every gap <= step
    assert o[0] == 0 and all(0 <= v < extent for v in o)
    gaps = np.diff(o + [o[0] + extent])                      # the wrap-around gap included
    assert gaps.sum() == extent and (gaps <= step).all()
    assert gaps.max() - gaps.min() <= 1


def test_block_origins_small_cases():
    assert block_origins(10, 16, 12) == [0] == block_origins(16, 16, 12, inside=True)
    assert block_origins(17, 16, 12) == [0, 12]
    assert block_origins(17, 16, 12, inside=True) == [0, 1]
    assert block_origins(10, 4, 10, tileable=True) == [0, 5]  # at least two, even on a torus one step round


# ---------------------------------------------------------------- masked SSD

def brute_ssd_sum(ex, window, mask):
    h, w = ex.shape[:2]
    ph, pw = mask.shape
    m = mask.astype(np.float64)[..., None]
    out = np.empty((h - ph + 1, w - pw + 1))
    for y in range(out.shape[0]):
        for x in range(out.shape[1]):
            d = ex[y:y + ph, x:x + pw].astype(np.float64) - window
            out[y, x] = (m * d * d).sum()
    return out


@pytest.mark.parametrize("ex_shape,win,channels,density,seed", [
    ((13, 11), (4, 5), 3, 0.6, 0),
    ((9, 14), (3, 3), 1, 0.4, 1),
    ((10, 10), (10, 10), 4, 0.7, 2),     # one position only
    ((40, 44), (17, 15), 3, 0.5, 3),     # a large template (cv2 may take the DFT path)
    ((12, 12), (5, 6), 2, 1.0, 4),       # a full mask
])
def test_masked_ssd_matches_brute_force(ex_shape, win, channels, density, seed):
    rng = np.random.default_rng(seed)
    ex = rand_ex((*ex_shape, channels), seed)
    window = rand_ex((*win, channels), seed + 100)
    mask = rng.random(win) < density
    mask[0, 0] = True
    # Pixels outside the mask may hold anything: they must not count.
    window_junk = np.where(mask[..., None], window, np.float32(1e3))
    ex_sq = (ex ** 2).sum(-1)
    want = brute_ssd_sum(ex, window, mask)
    tol = cost_tolerance(mask, channels)
    got = masked_ssd_sum(ex, ex_sq, window_junk, mask.astype(np.float32))
    assert got.dtype == np.float64 and got.shape == want.shape
    assert (got >= 0).all()
    np.testing.assert_allclose(got, want, rtol=0, atol=tol)
    mean = masked_ssd(ex, ex_sq, window_junk, mask)
    n = mask.sum() * channels
    np.testing.assert_allclose(mean, want / n, rtol=0, atol=tol / n)
    # The scale of a wrong answer, for the record: the tolerance is far below it.
    assert tol < 0.05 * np.median(want)


def test_masked_ssd_finds_a_copied_window_and_is_zero_for_an_empty_mask():
    ex = rand_ex((20, 23, 3), 5)
    y, x = 7, 11
    mask = np.random.default_rng(5).random((6, 5)) < 0.5
    cost = masked_ssd(ex, (ex ** 2).sum(-1), ex[y:y + 6, x:x + 5], mask)
    assert np.unravel_index(np.argmin(cost), cost.shape) == (y, x)
    assert cost[y, x] <= cost_tolerance(mask, 3)
    empty = masked_ssd(ex, (ex ** 2).sum(-1), ex[:6, :5], np.zeros((6, 5)))
    assert empty.shape == (15, 19) and not empty.any()


def test_masked_ssd_sum_is_clamped_at_zero_where_round_off_dips_below():
    # An exact copy on large values: the expanded form cancels to round-off of either sign.
    ex = 0.999 * np.ones((16, 16, 3), np.float32) + rand_ex((16, 16, 3), 6) * 1e-3
    win = ex[3:13, 2:12].copy()
    got = masked_ssd_sum(ex, (ex ** 2).sum(-1), win, np.ones((10, 10), np.float32))
    assert (got >= 0).all()
    assert got[3, 2] <= cost_tolerance(np.ones((10, 10)), 3)


# ---------------------------------------------------------------- valid_block_costs

def brute_valid_costs(ex, valid, window, mask, pad):
    top, bottom, left, right = pad
    h, w, C = ex.shape
    ph, pw = mask.shape
    exp = np.zeros((h + top + bottom, w + left + right, C))
    vp = np.zeros(exp.shape[:2])
    exp[top:top + h, left:left + w] = ex
    vp[top:top + h, left:left + w] = valid
    ny, nx = exp.shape[0] - ph + 1, exp.shape[1] - pw + 1
    cost, count = np.full((ny, nx), np.inf), np.zeros((ny, nx))
    for y in range(ny):
        for x in range(nx):
            wgt = mask * vp[y:y + ph, x:x + pw]
            count[y, x] = wgt.sum()
            if count[y, x] > 0:
                d = exp[y:y + ph, x:x + pw] - window
                cost[y, x] = (wgt[..., None] * d * d).sum() / (count[y, x] * C)
    return cost, count


@pytest.mark.parametrize("pad", [(0, 0, 0, 0), (2, 1, 0, 3), (3, 3, 4, 4)])
@pytest.mark.parametrize("seed", [0, 1])
def test_valid_block_costs_match_brute_force(pad, seed):
    rng = np.random.default_rng(seed)
    ex = rand_ex((12, 14, 3), seed)
    valid = rng.random((12, 14)) < 0.7
    ex_junk = np.where(valid[..., None], ex, np.float32(50.0))  # masked pixels must not count
    window = rand_ex((5, 6, 3), seed + 10)
    mask = rng.random((5, 6)) < 0.6
    mask[2, 3] = True
    v = valid.astype(np.float32)
    ev = ex_junk * v[..., None]
    esq = (ex_junk ** 2).sum(-1) * v
    cost, count = valid_block_costs(ev, esq, v, np.where(mask[..., None], window, 9.0), mask, pad)
    want_cost, want_count = brute_valid_costs(ex, valid, window, mask, pad)
    assert cost.shape == want_cost.shape == (12 + pad[0] + pad[1] - 4, 14 + pad[2] + pad[3] - 5)
    np.testing.assert_array_equal(count, want_count)  # integers (rounded off the DFT)
    assert np.array_equal(np.isinf(cost), want_count == 0)
    fin = want_count > 0
    # Mean over count C pixels of a sum whose error is bounded as for masked_ssd.
    tol = cost_tolerance(mask, 3) / (want_count[fin] * 3)
    assert (np.abs(cost[fin] - want_cost[fin]) <= tol).all()


def test_valid_block_costs_equal_masked_ssd_when_everything_is_valid():
    ex = rand_ex((15, 13, 3), 7)
    win = rand_ex((6, 4, 3), 8)
    mask = np.random.default_rng(7).random((6, 4)) < 0.5
    mask[0, 0] = True
    esq = (ex ** 2).sum(-1)
    cost, count = valid_block_costs(ex, esq, np.ones((15, 13), np.float32), win, mask)
    np.testing.assert_allclose(cost, masked_ssd(ex, esq, win, mask), rtol=0,
                               atol=2 * cost_tolerance(mask, 3) / (mask.sum() * 3))
    assert (count == mask.sum()).all()


def test_valid_block_costs_grey_exemplar():
    ex = rand_ex((10, 9), 9)
    win = rand_ex((4, 3, 1), 10)
    mask = np.ones((4, 3), bool)
    v = np.ones((10, 9), np.float32)
    cost, _ = valid_block_costs(ex, ex ** 2, v, win, mask)
    want, _ = brute_valid_costs(ex[..., None], v, win, mask, (0, 0, 0, 0))
    np.testing.assert_allclose(cost, want, rtol=0, atol=cost_tolerance(mask, 1) / 12)


# ---------------------------------------------------------------- sampling

CHI2_ALPHA = 1e-6


def chi2_statistic(draws, p):
    """Pearson's statistic of integer draws against probabilities p (all > 0)."""
    counts = np.bincount(draws, minlength=p.size)
    expected = len(draws) * p
    return float(((counts - expected) ** 2 / expected).sum())


def chi2_bound(k):
    return float(chi2.isf(CHI2_ALPHA, k - 1))


def softmax(logw):
    e = np.exp(logw - logw.max())
    return e / e.sum()


def test_sample_log_weights_follows_exp_of_the_weights():
    rng = np.random.default_rng(0)
    logw = np.log(rng.uniform(0.2, 1.0, (3, 4)))  # every cell expects > 300 of 6000 draws
    p = softmax(logw.ravel())
    draws = np.array([sample_log_weights(logw, rng) for _ in range(6000)])
    assert draws.min() >= 0 and draws.max() < 12
    assert chi2_statistic(draws, p) < chi2_bound(12)
    # Power: the same draws against weights tempered by 2 are rejected.
    assert chi2_statistic(draws, softmax(logw.ravel() / 2)) > chi2_bound(12)


def test_sample_log_weights_does_not_underflow_far_below_zero():
    rng = np.random.default_rng(1)
    base = np.log(np.array([0.1, 0.2, 0.3, 0.4]))
    draws = np.array([sample_log_weights(base - 5000.0, rng) for _ in range(6000)])
    assert chi2_statistic(draws, softmax(base)) < chi2_bound(4)


def test_sample_log_weights_never_draws_minus_inf_and_is_uniform_when_all_are():
    rng = np.random.default_rng(2)
    logw = np.array([-np.inf, 0.0, -np.inf, np.log(3.0), -np.inf])
    draws = np.array([sample_log_weights(logw, rng) for _ in range(4000)])
    assert set(np.unique(draws)) == {1, 3}
    assert chi2_statistic(draws[draws > 0] // 2, np.array([0.25, 0.75])) < chi2_bound(2)
    only_last = np.full(7, -np.inf)
    only_last[-1] = 0.0
    only_first = np.full(7, -np.inf)
    only_first[0] = 0.0
    assert {sample_log_weights(only_last, rng) for _ in range(200)} == {6}
    assert {sample_log_weights(only_first, rng) for _ in range(200)} == {0}
    none = np.full(6, -np.inf)
    draws = np.array([sample_log_weights(none, rng) for _ in range(6000)])
    assert chi2_statistic(draws, np.full(6, 1 / 6)) < chi2_bound(6)


def test_sample_log_weights_is_deterministic_for_a_seed():
    logw = np.log(np.random.default_rng(3).uniform(0.1, 1.0, 50))
    a = [sample_log_weights(logw, np.random.default_rng(42)) for _ in range(3)]
    r1, r2 = np.random.default_rng(42), np.random.default_rng(42)
    s1 = [sample_log_weights(logw, r1) for _ in range(200)]
    s2 = [sample_log_weights(logw, r2) for _ in range(200)]
    assert a[0] == a[1] == a[2] and s1 == s2
    r3 = np.random.default_rng(43)
    assert s1 != [sample_log_weights(logw, r3) for _ in range(200)]


def _offsets(n, **kw):
    rng = np.random.default_rng(kw.pop("seed", 0))
    shape = kw.pop("shape")
    draws = [choose_offset(shape=shape, rng=rng, **kw) for _ in range(n)]
    for y, x in draws:
        assert 0 <= y < shape[0] and 0 <= x < shape[1]
    return np.array([y * shape[1] + x for y, x in draws])


def test_choose_offset_follows_kwatra_weights():
    cost = np.random.default_rng(4).uniform(0.0, 0.05, (3, 5))
    k, sigma2 = 0.5, 0.04
    p = softmax(-cost.ravel() / (k * sigma2))
    draws = _offsets(6000, cost=cost, shape=cost.shape, strategy="entire", k=k, sigma2=sigma2)
    assert chi2_statistic(draws, p) < chi2_bound(15)
    assert chi2_statistic(draws, np.full(15, 1 / 15)) > chi2_bound(15)  # not uniform: power


def test_choose_offset_random_strategy_and_constant_exemplar_are_uniform():
    cost = np.random.default_rng(5).uniform(0.0, 1.0, (2, 4))
    uni = np.full(8, 1 / 8)
    for kw in (dict(strategy="random", cost=cost, sigma2=0.04),
               dict(strategy="entire", cost=None, sigma2=0.04),
               dict(strategy="entire", cost=cost, sigma2=0.0)):
        draws = _offsets(4000, shape=(2, 4), k=0.01, **kw)
        assert chi2_statistic(draws, uni) < chi2_bound(8), kw


def test_choose_offset_exclude_is_never_drawn_and_the_rest_keep_their_ratios():
    cost = np.random.default_rng(6).uniform(0.0, 0.05, (3, 3))
    k, sigma2 = 1.0, 0.02
    draws = _offsets(6000, cost=cost, shape=(3, 3), strategy="entire", k=k, sigma2=sigma2, exclude=(1, 2))
    assert 5 not in draws
    p = softmax(-cost.ravel() / (k * sigma2))
    p[5] = 0
    p /= p.sum()
    keep = np.arange(9) != 5
    remap = np.cumsum(keep) - 1
    assert chi2_statistic(remap[draws], p[keep]) < chi2_bound(8)
    # Excluding the only position, or one outside the grid, changes nothing.
    assert choose_offset(np.zeros((1, 1)), (1, 1), strategy="entire", k=1.0, sigma2=1.0,
                         rng=np.random.default_rng(0), exclude=(0, 0)) == (0, 0)
    a = _offsets(300, cost=cost, shape=(3, 3), strategy="entire", k=k, sigma2=sigma2, exclude=(7, 7), seed=9)
    b = _offsets(300, cost=cost, shape=(3, 3), strategy="entire", k=k, sigma2=sigma2, seed=9)
    np.testing.assert_array_equal(a, b)


def test_choose_offset_low_temperature_takes_the_cheapest_block():
    cost = np.random.default_rng(7).uniform(0.1, 1.0, (4, 6))
    cost[2, 5] = 0.0
    # exp(-0.1 / (k sigma2)) = exp(-1e3): the others are never drawn in 500 tries.
    draws = _offsets(500, cost=cost, shape=cost.shape, strategy="entire", k=1e-4, sigma2=1.0)
    assert set(draws.tolist()) == {2 * 6 + 5}


def test_choose_offset_is_deterministic_for_a_seed():
    cost = np.random.default_rng(8).uniform(0.0, 0.05, (6, 7))
    kw = dict(cost=cost, shape=cost.shape, strategy="entire", k=1.0, sigma2=0.01)
    np.testing.assert_array_equal(_offsets(100, seed=3, **kw), _offsets(100, seed=3, **kw))
    assert not np.array_equal(_offsets(100, seed=3, **kw), _offsets(100, seed=4, **kw))
