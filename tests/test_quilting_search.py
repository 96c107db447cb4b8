"""Quilting's block search (synth.methods.quilting.search): the DFT errors against
the direct sums, the exact tolerance rule against brute force, the coarse level,
and the same bytes as the former matchTemplate search."""
from __future__ import annotations

import hashlib

import numpy as np
import pytest

import synth.methods.quilting.core as core
from synth import quilt
from synth.methods.quilting.search import BlockSearch
from synth.steps.placement import masked_ssd_sum

pytestmark = pytest.mark.usefixtures("no_detector")


def brute_ssd(ex, window, mask, n_pos):
    """The masked SSD of every block position, directly in float64."""
    b = mask.shape[0]
    e = ex.astype(np.float64)
    out = np.empty(n_pos)
    my, mx = np.nonzero(mask)
    ref = window[my, mx].astype(np.float64)
    for y in range(n_pos[0]):
        for x in range(n_pos[1]):
            out[y, x] = ((e[y:y + b, x:x + b][my, mx] - ref) ** 2).sum()
    return out


def l_mask(b, ov):
    m = np.zeros((b, b), bool)
    m[:ov] = True
    m[:, :ov] = True
    return m


def correlated_colour(shape, seed):
    """Colours that spread mostly along one axis (so the colour bound keeps one channel)."""
    rng = np.random.default_rng(seed)
    lum = rng.random(shape[:2], dtype=np.float32)
    tint = 0.05 * rng.random(shape[:2] + (3,), dtype=np.float32)
    return np.clip(lum[..., None] * np.array([0.9, 0.7, 0.5], np.float32) + tint, 0, 1).astype(np.float32)


@pytest.mark.parametrize("channels", [1, 3])
def test_dft_errors_match_direct_sums(channels):
    rng = np.random.default_rng(0)
    ex = rng.random((45, 38, channels), dtype=np.float32)  # sizes the DFT pads
    b = 9
    s = BlockSearch(ex, (45 - b + 1, 38 - b + 1), b)
    for mask in (l_mask(b, 2), rng.random((b, b)) < 0.5):
        win = rng.random((b, b, channels), dtype=np.float32)
        got = s.ssd(win, mask)
        want = brute_ssd(ex, win, mask, s.n_pos)
        # float32 DFT of sums of about 2 * |mask| * C terms of size <= 1
        assert np.abs(got - want).max() <= 1e-5 * 2 * mask.sum() * channels
        np.testing.assert_allclose(got, masked_ssd_sum(ex, (ex ** 2).sum(-1), win, mask.astype(np.float32))
                                   [: s.n_pos[0], : s.n_pos[1]], atol=1e-5 * 2 * mask.sum() * channels)


@pytest.mark.parametrize("channels,seed", [(1, 1), (3, 2), (3, 3)])
def test_pick_draws_among_exactly_the_papers_candidates(channels, seed):
    """The candidates within (1 + tolerance) of the best, by brute force, are the set
    pick draws from: over many draws it returns each of them and nothing else."""
    ex = correlated_colour((40, 40), seed) if channels == 3 else \
        np.random.default_rng(seed).random((40, 40, 1), dtype=np.float32)
    b, ov, tol = 8, 2, 0.2
    s = BlockSearch(ex, (33, 33), b)
    if channels == 3:
        assert s.axes is not None and s.axes.shape[1] < 3  # the bound is on fewer channels
    mask = l_mask(b, ov)
    rng = np.random.default_rng(seed)
    # A template from elsewhere: several blocks come within tolerance of the best.
    win = correlated_colour((b, b), seed + 10) if channels == 3 else rng.random((b, b, 1), dtype=np.float32)
    valid = rng.random(s.n_pos) < 0.8
    brute = brute_ssd(ex, win, mask, s.n_pos)
    brute[~valid] = np.inf
    best = brute.min()
    margin = 1e-9
    want = set(np.flatnonzero(brute.ravel() <= best * (1 + tol) + margin).tolist())
    assert 1 < len(want) < brute.size // 4
    got, bests = set(), set()
    draws = np.random.default_rng(0)
    for _ in range(30 * len(want)):  # misses one of n with probability < n exp(-30)
        idx, b_, k = s.pick(win, mask, tol, margin, draws, valid)
        got.add(idx)
        bests.add(round(b_, 9))
        assert k == len(want)
    assert got == want
    assert bests == {round(best, 9)}


def _l_template(ex, b, y, x):
    """A search of ``ex``'s b-pixel blocks, the block at (y, x) as the template with an
    L-shaped overlap of 3, and the quilting margin for its energy."""
    s = BlockSearch(ex, (ex.shape[0] - b + 1, ex.shape[1] - b + 1), b)
    mask = l_mask(b, 3)
    win = ex[y:y + b, x:x + b].copy()
    return s, win, mask, core._SSD_REL_EPS * 2.0 * float((win[mask] ** 2).sum())


def test_pick_keeps_every_exact_match():
    """A template cut from a periodic exemplar matches every period exactly: all of them
    are candidates (the margin rule), whatever the DFT's rounding."""
    rng = np.random.default_rng(5)
    tile = rng.random((6, 6, 3), dtype=np.float32)
    ex = np.tile(tile, (7, 7, 1))  # 42 x 42, period 6
    s, win, mask, margin = _l_template(ex, 10, 4, 7)
    _, best, k = s.pick(win, mask, 0.0, margin, rng)
    assert best == 0.0
    ys, xs = np.arange(4 % 6, 33, 6), np.arange(7 % 6, 33, 6)
    assert k == len(ys) * len(xs)


def test_coarse_pick_finds_an_exact_continuation():
    """On a smooth exemplar the coarse level ranks the template's own source first."""
    rng = np.random.default_rng(6)
    ex = np.clip(np.cumsum(np.cumsum(rng.standard_normal((96, 96, 3)), 0), 1) / 60 + 0.5, 0, 1)
    ex = np.ascontiguousarray(ex, np.float32)
    s, win, mask, margin = _l_template(ex, 16, 37, 22)
    idx, best, k = s.pick_coarse(win, mask, 0.0, margin, rng)
    assert best == 0.0 and divmod(idx, 81) == (37, 22)


@pytest.mark.parametrize("kw", [dict(size=90), dict(size=96, tileable=True),
                                dict(size=80, exemplar_tileable=True, block=12, overlap=4)])
def test_same_bytes_as_the_former_search(kw, monkeypatch):
    ex = correlated_colour((48, 48), 7)
    out = {}
    for mode in ("dft", "matchtemplate"):
        monkeypatch.setattr(core, "BLOCK_SEARCH", mode)
        r = quilt(ex, kw["size"], seed=3, **{k: v for k, v in kw.items() if k != "size"})
        out[mode] = hashlib.sha1(np.asarray(r.image).tobytes() + np.asarray(r.source).tobytes()).hexdigest()
    assert out["dft"] == out["matchtemplate"]


@pytest.mark.parametrize("shape", [(300, 200), (64, 64)])
def test_smallest_is_the_k_smallest(shape):
    from synth.methods.quilting.search import _smallest

    rng = np.random.default_rng(1)
    a = rng.random(shape, dtype=np.float32)
    for k in (1, 7, 128, a.size - 1, a.size):
        got = np.sort(_smallest(a, k))
        assert np.array_equal(got, np.sort(np.argsort(a, axis=None, kind="stable")[:k]))
    ties = np.zeros(shape, np.float32)  # every value equal: the sample's threshold keeps them all
    assert len(np.unique(_smallest(ties, 50))) == 50


def test_coarse_level_on_large_exemplars_stays_close_to_the_exact_rule(monkeypatch):
    """Exemplars with COARSE_SIDE block positions or more search the coarse level
    first (issue 24: 1024 px exemplars); the provenance stays exact, the bytes
    deterministic, and the overlaps match within a few per cent of the exact rule
    (here the threshold is lowered so that a small exemplar takes that path)."""
    ex = correlated_colour((96, 96), 5)
    out, err = {}, {}
    for side in (1 << 30, 32, 32):
        monkeypatch.setattr(core, "COARSE_SIDE", side)
        r = quilt(ex, 128, block=16, seed=2)
        assert np.array_equal(r.image, ex[r.source[..., 0], r.source[..., 1]])
        key = "exact" if side > 1000 else "coarse"
        h = hashlib.sha1(np.asarray(r.source).tobytes()).hexdigest()
        assert out.setdefault(key, h) == h
        err[key] = r.diagnostics["mean_overlap_error"]
    assert out["coarse"] != out["exact"]
    assert err["coarse"] <= 1.25 * err["exact"], err


def test_coarse_pick_keeps_to_the_allowed_blocks():
    """With ``valid`` the coarse search refines allowed blocks only (several exemplars:
    blocks lying wholly in one view), and still finds an allowed exact continuation."""
    rng = np.random.default_rng(6)
    ex = np.clip(np.cumsum(np.cumsum(rng.standard_normal((96, 96, 3)), 0), 1) / 60 + 0.5, 0, 1)
    ex = np.ascontiguousarray(ex, np.float32)
    s, win, mask, margin = _l_template(ex, 16, 37, 22)
    valid = np.zeros(s.n_pos, bool)
    valid[:, 40:] = True  # the template's own source (37, 22) is not allowed
    draws = np.random.default_rng(0)
    for _ in range(20):
        idx, best, k = s.pick_coarse(win, mask, 0.1, margin, draws, valid=valid)
        assert valid.ravel()[idx] and best > 0.0 and k >= 1
    valid = valid.copy()  # a new object: the search caches its masks per ``valid`` array
    valid[:, 15:30] = True
    idx, best, k = s.pick_coarse(win, mask, 0.0, margin, draws, valid=valid, candidates=8)
    assert best == 0.0 and divmod(idx, 81) == (37, 22)


def test_pick_among_one_search_is_pick():
    # Over one search, pick_among applies pick's rule: the same candidates and draw.
    from synth.methods.quilting.search import pick_among

    rng0 = np.random.default_rng(5)
    ex = rng0.random((48, 48, 3), dtype=np.float32)
    s = BlockSearch(ex, (41, 41), 8)
    m = np.zeros((8, 8), bool)
    m[:2] = True
    m[:, :2] = True
    for k in range(6):
        win = ex[k:k + 8, 3 * k:3 * k + 8] + 0.05 * rng0.random((8, 8, 3), dtype=np.float32)
        a = s.pick(win, m, 0.3, 1e-6, np.random.default_rng(k))
        b = pick_among([(s, None)], win, m, 0.3, 1e-6, np.random.default_rng(k))
        assert b[0] == 0 and b[1:] == a


def test_pick_among_keeps_every_candidate_of_several_searches():
    # Two halves of one exemplar searched together: the candidates are those of the
    # brute-force rule over both halves' blocks, and a half's weight 0 draws from the other.
    from synth.methods.quilting.search import pick_among

    rng = np.random.default_rng(1)
    ex = rng.random((30, 40, 3), dtype=np.float32)
    halves = [np.ascontiguousarray(ex[:, :20]), np.ascontiguousarray(ex[:, 20:])]
    searches = [(BlockSearch(h, (23, 13), 8), None) for h in halves]
    m = np.zeros((8, 8), bool)
    m[:3] = True
    win = ex[4:12, 24:32] + 0.1 * rng.random((8, 8, 3), dtype=np.float32)
    errs = [brute_ssd(h, win, m, (23, 13)).ravel() for h in halves]
    best = min(e.min() for e in errs)
    want = {(i, j) for i, e in enumerate(errs) for j in np.flatnonzero(e <= best * 1.5 + 1e-6)}
    got = {pick_among(searches, win, m, 0.5, 1e-6, np.random.default_rng(s))[:2] for s in range(200)}
    assert got <= want and len(got) >= min(len(want), 3)
    assert pick_among(searches, win, m, 0.5, 1e-6, rng, weights=lambda w: w == 0)[3] == len(want)
    only = {pick_among(searches, win, m, 0.5, 1e-6, np.random.default_rng(s),
                       weights=lambda w: (w == 0).astype(float))[0] for s in range(50)}
    assert only == ({0} if any(i == 0 for i, _ in want) else {1})


def test_banded_search_matches_the_whole_one(monkeypatch):
    """Two bands of rows on two threads (BandedSpectra) give the whole transform's errors to
    DFT rounding, the same bytes on one thread as on two, and the same candidates."""
    from texcore.blas import set_threads

    from synth.steps import placement
    from synth.steps.placement import BandedSpectra

    ex = correlated_colour((57, 50), 8)
    b = 9
    n_pos = (57 - b + 1, 50 - b + 1)
    whole = BlockSearch(ex, n_pos, b)
    assert not isinstance(whole.fs, BandedSpectra)  # made now: too small for bands
    monkeypatch.setattr(placement, "BAND_MIN_PIXELS", 0)
    banded = BlockSearch(ex, n_pos, b)
    assert isinstance(banded.fs, BandedSpectra)
    rng = np.random.default_rng(9)
    mask = l_mask(b, 3)
    win = correlated_colour((b, b), 11)
    want = brute_ssd(ex, win, mask, n_pos)
    got = banded.ssd(win, mask)
    assert got.shape == want.shape
    assert np.abs(got - want).max() <= 1e-5 * 2 * mask.sum() * 3
    lb, _ = banded.lower_bound(win, mask)
    assert (lb <= want + 1e-9).all()
    try:
        set_threads(1)
        one = banded.ssd(win, mask)
    finally:
        set_threads(None)
    assert one.tobytes() == got.tobytes()
    valid = rng.random(n_pos) < 0.7
    for s in (whole, banded):
        draws = np.random.default_rng(1)
        s.result = [s.pick(win, mask, 0.3, 1e-9, draws, valid) for _ in range(20)]
    assert whole.result == banded.result


def test_coarse_search_builds_no_full_resolution_spectra():
    """A large exemplar's coarse search reads the exemplar directly: the full-resolution
    spectra (seven or more exemplar-sized arrays) are never made."""
    rng = np.random.default_rng(6)
    ex = np.ascontiguousarray(np.clip(np.cumsum(np.cumsum(rng.standard_normal((96, 96, 3)), 0), 1) / 60 + 0.5,
                                      0, 1), np.float32)
    s, win, mask, margin = _l_template(ex, 16, 37, 22)
    s.pick_coarse(win, mask, 0.0, margin, rng)
    assert s._fs is None
    s.ssd(win, mask)
    assert s._fs is not None


def test_banded_quilting_makes_the_same_bytes_on_any_thread_count(monkeypatch):
    """A whole synthesis with the banded search: the bytes of the whole-transform search, on one
    thread as on two (the candidates are decided by exact errors)."""
    from texcore.blas import set_threads

    from synth.steps import placement
    from synth.steps.placement import BandedSpectra

    calls = []
    real = BandedSpectra.correlate
    monkeypatch.setattr(BandedSpectra, "correlate", lambda self, *a, **k: calls.append(1) or real(self, *a, **k))
    ex = correlated_colour((72, 72), 12)
    out = {}
    for name, band, threads in (("whole", 10**9, None), ("bands", 0, None), ("bands1", 0, 1)):
        monkeypatch.setattr(placement, "BAND_MIN_PIXELS", band)
        set_threads(threads)
        try:
            r = quilt(ex, 150, block=16, seed=4)
        finally:
            set_threads(None)
        out[name] = hashlib.sha1(np.asarray(r.image).tobytes() + np.asarray(r.source).tobytes()).hexdigest()
    assert calls  # the banded runs used the bands
    assert out["whole"] == out["bands"] == out["bands1"]


def test_colour_scatter_in_bands_is_the_direct_one():
    # The bound's colour basis from the exemplar's scatter matrix, summed a band of rows at a
    # time (no float64 copies of a large exemplar): the same matrix to rounding, the same axes.
    from synth.methods.quilting.search import _scatter

    x = np.random.default_rng(4).random((3 * (1 << 16) + 123, 3), dtype=np.float32)
    x[:, 1] = 0.7 * x[:, 0] + 0.1 * x[:, 1]
    d = x.astype(np.float64) - x.astype(np.float64).mean(axis=0)
    np.testing.assert_allclose(_scatter(x), d.T @ d, rtol=1e-12)
