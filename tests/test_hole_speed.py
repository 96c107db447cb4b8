"""Hole fills at speed (issue 24): the fixed-image DFTs, the coarse-to-fine fill search,
the staged border aliases, and what a fill may touch.

The speed itself is measured by ``benchmarks/bench_holes.py --quick`` (ratios
against the peer in one run); here, that the faster paths compute what the
slower ones did, and that a fill stays local, keeps its known pixels and is
deterministic.
"""
from __future__ import annotations

import sys
import threading

import cv2
import numpy as np
import pytest
from conftest import sample

import synth
from synth.compose.seamless import seamless_band_mask
from synth.methods.graphcut import wholepatch
from synth.methods.pixel_fast import masks as pixel_masks
from synth.methods.quilting import core as quilting_core
from synth.steps.placement import FixedSpectra, valid_block_costs

pf_mod = sys.modules[synth.pixel_fast.__module__]


def _blob(shape, cy, cx, r):
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    return (yy - cy) ** 2 + (xx - cx) ** 2 / 1.5 < r * r


def _counted(monkeypatch, owner, name) -> list:
    """``owner.name`` wrapped to record what each call returns (the list returned)."""
    calls = []
    real = getattr(owner, name)

    def spy(*a, **k):
        calls.append(real(*a, **k))
        return calls[-1]

    monkeypatch.setattr(owner, name, spy)
    return calls


def _photo(n):
    """A textured grey image of side n (the bundled pebbles, tiled by reflection)."""
    ex = sample("pebbles")
    ex = ex if ex.ndim == 2 else ex.mean(-1)
    reps = -(-n // min(ex.shape[:2])) + 1
    big = np.block([[ex, ex[:, ::-1]], [ex[::-1], ex[::-1, ::-1]]])
    big = np.tile(big, (reps, reps))
    return np.ascontiguousarray(big[:n, :n], np.float32)


# ------------------------------------------------------------ FixedSpectra
@pytest.mark.parametrize("pad", [(0, 0, 0, 0), (5, 9, 3, 12), (12, 0, 12, 1)])
def test_fixed_spectra_equal_match_template(pad):
    rng = np.random.default_rng(1)
    a = rng.random((70, 53), dtype=np.float32)
    b = rng.random((70, 53), dtype=np.float32)
    t = rng.random((17, 11), dtype=np.float32)
    fs = FixedSpectra([a, b], (17, 11), max_pad=12)
    ap = cv2.copyMakeBorder(a, *pad, cv2.BORDER_CONSTANT, value=0)
    bp = cv2.copyMakeBorder(b, *pad, cv2.BORDER_CONSTANT, value=0)
    want = cv2.matchTemplate(ap, t, cv2.TM_CCORR) - 2.0 * cv2.matchTemplate(bp, t, cv2.TM_CCORR)
    got = fs.correlate([(0, t), (1, t, -2.0)], pad)
    assert got.shape == want.shape
    # float32 DFTs: round-off of a few units in the last place of sums of ~100 products
    np.testing.assert_allclose(got, want, atol=1e-4 * float(np.abs(want).max()))
    assert not fs.fits((13, 0, 0, 0))
    with pytest.raises(ValueError):
        fs.correlate([(0, t)], (13, 0, 0, 0))


def test_valid_block_costs_from_spectra_equal_direct():
    rng = np.random.default_rng(2)
    ex = rng.random((60, 50, 3), dtype=np.float32)
    v = (rng.random((60, 50)) > 0.2).astype(np.float32)
    ev, esq = ex * v[..., None], (ex ** 2).sum(-1) * v
    win = rng.random((16, 13, 3), dtype=np.float32)
    m = rng.random((16, 13)) > 0.4
    fs = FixedSpectra.of_valid(ev, esq, v, (16, 13), 8)
    for pad in [(0, 0, 0, 0), (4, 8, 2, 7)]:
        c0, n0 = valid_block_costs(ev, esq, v, win, m, pad)
        c1, n1 = valid_block_costs(ev, esq, v, win, m, pad, spectra=fs)
        np.testing.assert_array_equal(n0, n1)        # counts are rounded integers
        fin = np.isfinite(c0)
        np.testing.assert_array_equal(fin, np.isfinite(c1))
        np.testing.assert_allclose(c1[fin], c0[fin], atol=1e-5)
    # a pad beyond max_pad falls back to the direct correlations
    c2, _ = valid_block_costs(ev, esq, v, win, m, (9, 0, 0, 0), spectra=fs)
    c3, _ = valid_block_costs(ev, esq, v, win, m, (9, 0, 0, 0))
    np.testing.assert_array_equal(c2, c3)


def _claim_reference(invalid, claim, pad):
    """The claim test by definition: the claim over the image padded with invalid pixels."""
    ap = cv2.copyMakeBorder(invalid, *pad, cv2.BORDER_CONSTANT, value=1.0)
    return cv2.matchTemplate(ap, claim.astype(np.float32), cv2.TM_CCORR) < 0.5


@pytest.mark.parametrize("banded", [False, True])
def test_claim_test_of_the_invalid_box_is_the_padded_correlation(banded, monkeypatch):
    """The claim test correlates the box of the invalid pixels only (translations missing it
    keep the claim clear when they keep it on the exemplar): the same translations as the
    whole image padded with invalid pixels, with the box's DFTs (in one or two bands of rows)
    or without, for holes anywhere, none, or the whole image."""
    from synth.steps import placement

    monkeypatch.setattr(placement, "BAND_MIN_PIXELS", 0 if banded else 10**12)
    rng = np.random.default_rng(3)
    holes = np.zeros((90, 80), np.float32)
    holes[30:61, 12:47] = rng.random((31, 35)) > 0.6
    edge = np.zeros((90, 80), np.float32)
    edge[:, 70:] = 1.0
    for invalid in (holes, edge, np.zeros((90, 80), np.float32), (rng.random((90, 80)) > 0.9).astype(np.float32)):
        spectra = wholepatch.InvalidBox(invalid, max_claim=(24, 24))
        plain = wholepatch.InvalidBox(invalid)
        if banded and invalid.any():
            assert isinstance(spectra.spectra, placement.BandedSpectra) == (spectra.box.shape[0] >= 48)
        for window, (y0, y1, x0, x1) in [((24, 24), (0, 24, 0, 24)), ((40, 36), (8, 30, 5, 21)),
                                         ((30, 30), (29, 30, 0, 30))]:
            claim = np.zeros(window, bool)
            claim[y0:y1, x0:x1] = rng.random((y1 - y0, x1 - x0)) > 0.3
            for pad in [(0, 0, 0, 0), (10, 3, 0, 10), (2, 10, 7, 1)]:
                want = _claim_reference(invalid, claim, pad)
                for test in (spectra, plain):
                    got = test.allowed(claim, pad, invalid.shape)
                    np.testing.assert_array_equal(got, want)


# ------------------------------------------------------------ the methods' fills
def test_quilting_fill_from_spectra_makes_the_same_bytes(no_detector, monkeypatch):
    # The cached-spectrum search (quilting.search) against the former per-block matchTemplate.
    img = _photo(96)
    hole = _blob((96, 96), 50, 44, 14)
    fast = synth.quilt(img, None, mask=hole, seed=3, block=16, blend="none")
    monkeypatch.setattr(quilting_core, "BLOCK_SEARCH", "matchtemplate")
    slow = synth.quilt(img, None, mask=hole, seed=3, block=16, blend="none")
    assert fast.image.tobytes() == slow.image.tobytes()
    np.testing.assert_array_equal(fast.source, slow.source)


@pytest.mark.parametrize("block", [1 << 18, 300])
def test_staged_alias_query_equals_the_full_query(block, monkeypatch):
    # The first neighbour outside a border pixel's vicinity, found with growing k,
    # is the one the full k = (2r + 1)^2 + 1 query finds, with one tree or one per
    # block of valid pixels (the nearest of the blocks' own).
    monkeypatch.setattr(pixel_masks, "_ALIAS_BLOCK", block)
    rng = np.random.default_rng(4)
    tex = rng.random((48, 48, 1), dtype=np.float32)
    tex = cv2.GaussianBlur(tex, (0, 0), 1.5)[..., None]   # near neighbours alike
    hole = _blob((48, 48), 24, 24, 8)
    cons = pixel_masks.PixelConstraints(~hole, [(48, 48)], ~hole)
    lev = pf_mod._Level(tex, 7, 1, 24)
    feat = lev.feat[:, :8]
    coords, where = cons.alias(0, lambda idx: feat[idx], 7)

    from scipy.spatial import cKDTree

    ring = ~hole & (cv2.dilate(hole.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    ys, xs = np.nonzero(ring)
    vidx = np.flatnonzero(~hole)
    r, w = 3, 48
    kq = (2 * r + 1) ** 2 + 1
    f = feat.astype(np.float64)
    _, nn = cKDTree(f[vidx]).query(f[ys * w + xs], k=kq)
    cand = vidx[nn]
    far = (np.abs(cand // w - ys[:, None]) > r) | (np.abs(cand % w - xs[:, None]) > r)
    first = np.argmax(far, axis=1)
    ok = far[np.arange(len(ys)), first]
    pick = cand[np.arange(len(ys)), first]
    np.testing.assert_array_equal(where[ys, xs], ok)
    np.testing.assert_array_equal(coords[ys[ok], xs[ok], 0], pick[ok] // w)
    np.testing.assert_array_equal(coords[ys[ok], xs[ok], 1], pick[ok] % w)


def test_pixel_fast_fill_runs_the_detectors_once(monkeypatch):
    # The exact fill of the coarsest level is a means, not a result: only the
    # finished fill is judged.
    import synth._finish as fin

    calls = []
    real = fin.detect.detect_failures

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(fin.detect, "detect_failures", counting)
    img = _photo(64)
    hole = _blob((64, 64), 32, 32, 10)
    res = synth.pixel_fast(img, None, mask=hole, seed=2)
    assert len(calls) == 1 and set(res.flags) >= {"garbage", "seams"}


@pytest.mark.parametrize("method", ["graphcut", "quilting", "pixel-fast"])
def test_small_hole_on_a_large_image_stays_local(no_detector, method):
    n = 128 if method == "pixel-fast" else 192   # pixel-fast's pyramid spans the image
    img = _photo(n)
    hole = _blob((n, n), n // 2 + 20, n // 2 - 30, 7)
    res = synth.synthesize(img, None, method=method, mask=hole, seed=7)
    # Only hole pixels change; known pixels are bit-identical and their own source.
    changed = (res.image != img)
    assert not changed[~hole].any()
    yy, xx = np.nonzero(~hole)
    assert (res.source[yy, xx, 0] == yy).all() and (res.source[yy, xx, 1] == xx).all()
    s = res.source[hole]
    s = s[s[:, 0] >= 0]
    assert not hole[s[:, 0], s[:, 1]].any()
    if method == "graphcut":
        # a few placements around the hole, not a cover of the image
        assert res.diagnostics["fill_patches"] <= 4
    if method == "quilting":
        # blocks on a grid over the hole's neighbourhood only
        assert res.diagnostics["blocks"] <= 9
    again = synth.synthesize(img, None, method=method, mask=hole, seed=7)
    assert again.image.tobytes() == res.image.tobytes()
    other = synth.synthesize(img, None, method=method, mask=hole, seed=8)
    assert other.image.tobytes() != res.image.tobytes()


def test_graphcut_fill_searches_coarse_to_fine_on_large_images(no_detector, monkeypatch):
    # A fill of a 256 px image is searched on a 2x coarser level; each placement
    # still claims only hole pixels and copies known ones.
    seen = []
    real = wholepatch.WholePatchFill.__init__

    def spy(self, *a, **k):
        real(self, *a, **k)
        seen.append(self.coarse)

    monkeypatch.setattr(wholepatch.WholePatchFill, "__init__", spy)
    img = _photo(256)
    hole = _blob((256, 256), 128, 128, 30)
    res = synth.graphcut(img, None, mask=hole, seed=1, blend="none")
    assert seen and seen[0] is not None and seen[0].f == 2
    assert res.image[~hole].tobytes() == img[~hole].tobytes()
    s = res.source[hole]
    assert not hole[s[:, 0], s[:, 1]].any()
    small = _photo(128)
    seen.clear()
    synth.graphcut(small, None, mask=_blob((128, 128), 64, 64, 12), seed=1, blend="none")
    assert seen[0] is None        # below 2 COARSE_SIDE: the exhaustive search
    seen.clear()
    tile = synth.graphcut(img, None, mask=hole, seed=1, blend="none", tileable=True)
    assert seen[0] is None        # seamless bands of small images: exhaustive too
    assert tile.image[~hole].tobytes() == img[~hole].tobytes()


def test_graphcut_band_of_a_large_image_searches_coarse_to_fine(no_detector, monkeypatch):
    # A seamless band of an image over BAND_EXHAUSTIVE_PIXELS is searched coarse to fine among
    # BAND_CANDIDATES picks (here the bound is lowered so that a 256 px image is large); the
    # band is rebuilt from known pixels only, the rest of the image kept, the same bytes twice.
    seen = _counted(monkeypatch, wholepatch, "CoarseToFine")
    monkeypatch.setattr(wholepatch, "BAND_EXHAUSTIVE_PIXELS", 200 * 200)
    img = _photo(256)
    runs = [synth.make_tileable(img, 32, method="graphcut", seed=3, blend="none") for _ in range(2)]
    assert seen and seen[0].n_best == wholepatch.BAND_CANDIDATES
    band = seamless_band_mask(img.shape, 32)
    out, src = runs[0].image, runs[0].source
    assert out[~band].tobytes() == img[~band].tobytes()
    s = src[band]
    assert (s >= 0).all() and not band[s[:, 0], s[:, 1]].any()
    assert runs[1].image.tobytes() == out.tobytes()


def test_coarse_to_fine_window_costs_equal_sampled_costs():
    # The fill's refinement (one product per coarse pick) and the synthesis's
    # sampled gather compute the same costs of the same translations.
    from synth.steps.placement import CoarseToFine

    rng = np.random.default_rng(5)
    ex = rng.random((64, 64, 3), dtype=np.float32)
    v = (rng.random((64, 64)) > 0.15).astype(np.float32)
    ev, esq = ex * v[..., None], (ex ** 2).sum(-1) * v
    fast = CoarseToFine(ev, esq, v, factor=2, n_best=4, max_window=24, max_pad=6)
    slow = CoarseToFine(ev, esq, v, factor=2, n_best=4)
    win = ex[20:44, 9:33] + np.float32(0.01) * rng.standard_normal((24, 24, 3), dtype=np.float32)
    mask = np.ones((24, 24), bool)
    mask[8:16, 8:16] = False
    pad = (3, 6, 0, 5)
    i1, c1, n1 = fast.costs(win, mask, pad)
    i0, c0, n0 = slow.costs(win, mask, pad)
    np.testing.assert_array_equal(np.sort(i1), np.sort(i0))
    o1, o0 = np.argsort(i1), np.argsort(i0)
    np.testing.assert_array_equal(n1[o1], n0[o0])
    fin = np.isfinite(c0[o0])
    np.testing.assert_allclose(c1[o1][fin], c0[o0][fin], rtol=1e-4, atol=1e-6)


# ------------------------------------------------------------ pixel-fast's levels
def _stroke(shape, thickness):
    m = np.zeros(shape, np.uint8)
    h, w = shape
    pts = np.array([[w // 8, h // 5], [7 * w // 8, h // 5], [w // 8, 4 * h // 5], [7 * w // 8, 4 * h // 5]],
                   np.int32)
    cv2.polylines(m, [pts], False, 1, thickness=thickness)
    return m.astype(bool)


def _depth_levels(hole):
    """The levels of the depth rule alone (the hole ``_HOLE_DEPTH`` px deep)."""
    depth = float(cv2.distanceTransform(hole.astype(np.uint8), cv2.DIST_L2, 5).max())
    levels = 1
    while depth / 2 ** levels >= pixel_masks._HOLE_DEPTH:
        levels += 1
    return levels


def test_coarse_to_fine_draw_takes_the_match_and_never_the_excluded_block():
    # A fill's refinement draws among the refined candidates by Kwatra's rule: a near-zero
    # temperature takes the exact match; excluded, the match is never drawn.
    from synth.steps.placement import CoarseToFine

    rng = np.random.default_rng(8)
    ex = rng.random((64, 64, 3), dtype=np.float32)
    v = np.ones((64, 64), np.float32)
    ctf = CoarseToFine(ex, (ex ** 2).sum(-1), v, factor=2, n_best=4, max_window=24, max_pad=6)
    win, mask = ex[20:44, 10:34], np.ones((24, 24), bool)
    draw = np.random.default_rng(0)
    assert ctf.draw(win, mask, k=1e-6, sigma2=1.0, rng=draw) == (20, 10)
    picks = {ctf.draw(win, mask, k=1.0, sigma2=1.0, rng=draw, exclude=(20, 10)) for _ in range(50)}
    assert (20, 10) not in picks and all(p is not None for p in picks)


def test_graphcut_fill_refinement_draws_coarse_to_fine(no_detector, monkeypatch):
    # The fill's refinement passes search as its placements do; the fill still copies known
    # pixels only and is the same for the same seed.
    from synth.steps.placement import CoarseToFine

    calls = _counted(monkeypatch, CoarseToFine, "draw")
    img = _photo(256)
    hole = _blob((256, 256), 128, 128, 30)
    res = synth.graphcut(img, None, mask=hole, seed=1, blend="none")
    assert calls
    s = res.source[hole]
    assert not hole[s[:, 0], s[:, 1]].any()
    again = synth.graphcut(img, None, mask=hole, seed=1, blend="none")
    assert res.image.tobytes() == again.image.tobytes()


def test_hole_levels_start_a_long_thin_hole_coarser():
    # A Z-shaped stroke 25 px thick on 400 px (16 %, like issue 24's): the depth
    # rule alone starts at 200 px, where the exact fill compares ~6600 hole pixels
    # with ~33,000 known; one level more keeps half the depth rule's depth.
    z = _stroke((400, 400), 25)
    assert _depth_levels(z) == 2 and pixel_masks.hole_levels(z) == 3
    n = float(z.sum())
    assert n * (z.size - n) / 16 > pixel_masks._EXACT_WORK >= n * (z.size - n) / 16 ** 2
    # A blob and the default seamless band (an eighth of the side) keep theirs.
    from synth.compose.seamless import seamless_band_mask

    for hole in (_blob((400, 400), 200, 190, 80), seamless_band_mask((400, 400), 50),
                 seamless_band_mask((1024, 1024), 128)):
        assert pixel_masks.hole_levels(hole) == _depth_levels(hole)
    # Never shallower than half the depth rule's depth: a 3 px line stays at 1 level.
    assert pixel_masks.hole_levels(_stroke((400, 400), 3)) == 1


# ------------------------------------------------------------ graph cut's claim maps
def test_graphcut_fill_reuses_claim_maps_with_the_same_bytes(no_detector, monkeypatch):
    # A thin stroke: successive placements claim the same shape, and the map of
    # translations that keep the claim on known pixels is reused; the fill is
    # the one a fresh correlation per placement makes.
    img = _photo(128)
    hole = _stroke((128, 128), 9)
    calls = _counted(monkeypatch, wholepatch.InvalidBox, "allowed")
    cached = synth.graphcut(img, None, mask=hole, seed=2, blend="none")
    n_cached = len(calls)
    assert 0 < n_cached < cached.diagnostics["fill_patches"]

    def fresh(self, claim, pad):
        return self.invalid.allowed(claim, pad, self.shape)

    monkeypatch.setattr(wholepatch.WholePatchFill, "_claim_ok", fresh)
    plain = synth.graphcut(img, None, mask=hole, seed=2, blend="none")
    assert cached.image.tobytes() == plain.image.tobytes()
    np.testing.assert_array_equal(cached.source, plain.source)
    # The kept maps stay within their budget (at least one).
    seen = []
    real_init = wholepatch.WholePatchFill.__init__

    def spy(self, *a, **k):
        real_init(self, *a, **k)
        seen.append(self)

    monkeypatch.undo()
    monkeypatch.setattr(wholepatch.WholePatchFill, "__init__", spy)
    synth.graphcut(img, None, mask=hole, seed=2, blend="none")
    fill = seen[0]
    budget = wholepatch.CLAIM_CACHE_BYTES_PER_PIXEL * 128 * 128
    assert fill._ok_bytes == sum(bits.nbytes for bits, _ in fill._ok_cache.values())
    assert len(fill._ok_cache) >= 1 and (fill._ok_bytes <= budget or len(fill._ok_cache) == 1)


def test_graphcut_fill_with_banded_claims_makes_the_same_bytes(no_detector, monkeypatch):
    from synth.steps import placement
    from synth.steps.placement import BandedSpectra

    img = _photo(256)
    hole = _stroke((256, 256), 15)
    monkeypatch.setattr(placement, "BAND_MIN_PIXELS", 10**12)
    whole = synth.graphcut(img, None, mask=hole, seed=2, blend="none")
    monkeypatch.setattr(placement, "BAND_MIN_PIXELS", 0)
    calls = _counted(monkeypatch, BandedSpectra, "correlate")
    banded = synth.graphcut(img, None, mask=hole, seed=2, blend="none")
    assert calls
    assert whole.image.tobytes() == banded.image.tobytes()
    np.testing.assert_array_equal(whole.source, banded.source)


def test_pixel_fast_fill_tables_built_ahead_make_the_same_bytes(no_detector, monkeypatch):
    # The finest level's tables built on a second thread while the coarse levels fill
    # are the tables built in line: the same fill, byte for byte.
    img = _photo(192)
    hole = _stroke((192, 192), 12)
    built = _counted(monkeypatch, pf_mod, "_finest_ahead")
    ahead = synth.pixel_fast(img, None, mask=hole, seed=2, blend="none")
    assert built and built[0] is not None
    monkeypatch.setattr(pf_mod, "_finest_ahead", lambda *a, **k: None)
    inline = synth.pixel_fast(img, None, mask=hole, seed=2, blend="none")
    assert ahead.image.tobytes() == inline.image.tobytes()
    np.testing.assert_array_equal(ahead.source, inline.source)


def test_pixel_fast_fill_tables_ahead_raise_in_the_method(no_detector, monkeypatch):
    # A failure of the tables' thread is the method's own error, not a silent fallback.
    real = pf_mod._Level.__init__
    threads = []

    def broken(self, ex, *a, **k):
        if ex.shape[0] == 192:  # the finest level only: the one built ahead
            threads.append(threading.current_thread() is not threading.main_thread())
            raise RuntimeError("tables")
        real(self, ex, *a, **k)

    monkeypatch.setattr(pf_mod._Level, "__init__", broken)
    with pytest.raises(RuntimeError, match="tables"):
        synth.pixel_fast(_photo(192), None, mask=_stroke((192, 192), 12), seed=0)
    assert threads == [True]


def test_graphcut_fill_patch_grows_with_the_image_but_not_for_seamless_bands(no_detector):
    # A quarter of the short side within FILL_PATCH; seamless tiles' bands keep 64.
    from synth.methods.graphcut.core import FILL_PATCH

    img = _photo(400)
    hole = _blob((400, 400), 200, 190, 12)
    assert synth.graphcut(img, None, mask=hole, seed=0).params["patch"] == [FILL_PATCH[1]] * 2
    small = _photo(200)
    assert synth.graphcut(small, None, mask=_blob((200, 200), 100, 95, 12),
                          seed=0).params["patch"] == [64, 64]
    # make_tileable's fill: the band along the wrap borders, filled tileable.
    from synth.compose.seamless import seamless_band_mask

    band = seamless_band_mask((300, 300), 12)
    tile = synth.graphcut(_photo(300), None, mask=band, tileable=True, seed=0)
    assert tile.params["patch"] == [64, 64]


def test_quilting_fill_of_a_large_image_searches_coarse_to_fine(no_detector, monkeypatch):
    # As many allowed blocks as a COARSE_SIDE exemplar has (here lowered to fit a small image):
    # the fill's blocks are searched on the coarse level first; it copies known pixels only.
    from synth.methods.quilting.search import BlockSearch

    calls = _counted(monkeypatch, BlockSearch, "pick_coarse")
    img = _photo(160)
    hole = _blob((160, 160), 80, 76, 20)
    synth.quilt(img, None, mask=hole, seed=1, block=16)
    assert not calls                      # 160 px: exact
    monkeypatch.setattr(quilting_core, "GROUP_COARSE_POSITIONS", 64 * 64)
    res = synth.quilt(img, None, mask=hole, seed=1, block=16)
    assert calls
    assert res.image[~hole].tobytes() == img[~hole].tobytes()
    s = res.source[hole]
    assert not hole[s[:, 0], s[:, 1]].any()
