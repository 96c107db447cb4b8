"""Quality metrics against answers known from their definitions."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import crop_source, sample, shared_texture, shuffle_source, tile_source
from synth import metrics as M
from synth.result import SynthesisResult


def _grid(h, w):
    return np.mgrid[0:h, 0:w]


def take(ex, src):
    return np.ascontiguousarray(ex[src[..., 0], src[..., 1]])


def brute_force_rms(query, db, p):
    """Reference nearest-patch RMS distances, float64, no tricks."""
    q = np.lib.stride_tricks.sliding_window_view(query.astype(np.float64), (p, p), axis=(0, 1))
    d = np.lib.stride_tricks.sliding_window_view(db.astype(np.float64), (p, p), axis=(0, 1))
    q = q.reshape(-1, q.shape[2] * p * p)
    d = d.reshape(-1, d.shape[2] * p * p)
    ssd = ((q[:, None, :] - d[None, :, :]) ** 2).sum(-1).min(1)
    return np.sqrt(ssd / q.shape[1])


# --------------------------------------------------------------------------- #
# Coherence and completeness
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("dtype_quantised", [False, True])
def test_verbatim_crop_has_zero_coherence(dtype_quantised):
    rng = np.random.default_rng(3)
    ex = rng.random((40, 44, 3), dtype=np.float32)
    if dtype_quantised:
        ex = (np.round(ex * 255) / 255).astype(np.float32)
    crop = ex[5:33, 7:40]
    for patch in (3, 7, 11):
        c = M.patch_coherence(crop, ex, patch=patch, max_queries=None)
        assert c["mean"] <= 1e-6 and c["p95"] <= 1e-6


def test_verbatim_crop_has_poor_completeness():
    ex = sample("pebbles")
    crop = ex[:48, :48]
    com = M.patch_completeness(crop, ex, max_queries=None)
    coh = M.patch_coherence(crop, ex, max_queries=None)
    # Three quarters of the exemplar's patches lie outside the crop and have to be
    # matched by unrelated pebbles: the RMS distance of unrelated content, not 0.
    assert coh["mean"] == 0.0
    assert com["mean"] > 0.02
    assert com["p95"] > com["mean"]
    # The whole exemplar tiled contains every exemplar patch: complete.
    tiled = np.tile(ex, (2, 2, 1))
    assert M.patch_completeness(tiled, ex)["mean"] == 0.0


def test_white_noise_has_high_coherence_error():
    ex = sample("pebbles")
    noise = np.random.default_rng(0).random((96, 96, 3), dtype=np.float32)
    c = M.patch_coherence(noise, ex)
    # Uniform noise has variance 1/12 per channel, so its RMS distance to any
    # fixed patch is at least sqrt(1/12) = 0.289, less the little a nearest
    # neighbour search in 147 dimensions can gain.
    assert c["mean"] > 0.2
    good = take(ex, shuffle_source(ex.shape, (96, 96), 24))
    assert c["mean"] > 3 * M.patch_coherence(good, ex)["mean"]


def test_nearest_patch_search_is_exact():
    rng = np.random.default_rng(1)
    ex = rng.random((18, 17, 2), dtype=np.float32)
    out = rng.random((21, 23, 2), dtype=np.float32)
    out[3:12, 4:15] = ex[5:14, 2:13]  # part of it an exact copy
    want = brute_force_rms(out, ex, 5)
    got = M.patches._nearest_rms(out, ex, 5)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    c = M.patch_coherence(out, ex, patch=5, max_queries=None)
    assert c["mean"] == pytest.approx(want.mean(), abs=1e-6)
    assert c["p95"] == pytest.approx(np.percentile(want, 95), abs=1e-6)
    want_c = brute_force_rms(ex, out, 5)
    com = M.patch_completeness(out, ex, patch=5, max_queries=None)
    assert com["mean"] == pytest.approx(want_c.mean(), abs=1e-6)


def test_search_across_many_blocks_is_exact(monkeypatch):
    # Small blocks force several query and database blocks and the database cache.
    import synth._nearest as engine

    monkeypatch.setattr(engine, "_QBLOCK", 7)  # the search engine reads its own constants
    monkeypatch.setattr(engine, "_DBLOCK", 13)
    monkeypatch.setattr(engine, "_QSUPER", 50)
    rng = np.random.default_rng(2)
    ex = rng.random((14, 15), dtype=np.float32)
    out = rng.random((16, 16), dtype=np.float32)
    out[2:12, 1:12] = ex[1:11, 3:14]
    np.testing.assert_allclose(M.patches._nearest_rms(out[..., None], ex[..., None], 3),
                               brute_force_rms(out[..., None], ex[..., None], 3), atol=1e-6)


def test_subsampled_queries_are_seeded_and_bounded():
    ex = sample("gravel")
    out = take(ex, shuffle_source(ex.shape, (128, 128), 16))
    a = M.patch_coherence(out, ex, max_queries=500, seed=1)
    b = M.patch_coherence(out, ex, max_queries=500, seed=1)
    full = M.patch_coherence(out, ex, max_queries=None)
    assert a == b
    # 500 of ~15000 patches: the mean is estimated to a few percent of the spread.
    assert a["mean"] == pytest.approx(full["mean"], abs=0.2 * full["p95"])
    strided = M.patch_coherence(out, ex, stride=4, max_queries=None)
    assert strided["mean"] == pytest.approx(full["mean"], abs=0.2 * full["p95"])


def test_tileable_patches_wrap():
    ex = sample("pebbles")  # drawn on a torus: it tiles
    shifted = np.roll(ex, (30, 41), axis=(0, 1))
    # Every wrapped patch of the shifted copy is a wrapped patch of the exemplar.
    c = M.patch_coherence(shifted, ex, tileable=True, exemplar_tileable=True, max_queries=2000)
    assert c["mean"] == 0.0
    com = M.patch_completeness(shifted, ex, tileable=True, exemplar_tileable=True)
    assert com["mean"] == 0.0


def test_patch_larger_than_images_is_clamped():
    ex = np.random.default_rng(0).random((5, 9), dtype=np.float32)
    assert M.patch_coherence(ex[1:4, 2:6], ex, patch=31)["mean"] == 0.0
    one = np.full((1, 1), 0.25, np.float32)
    assert M.patch_coherence(one, one)["mean"] == 0.0
    assert M.patch_completeness(np.full((3, 3), 0.75, np.float32), one)["mean"] == pytest.approx(0.5)


def test_bad_arguments_raise_value_error():
    a = np.zeros((8, 8, 3), np.float32)
    with pytest.raises(ValueError, match="channels"):
        M.patch_coherence(a, np.zeros((8, 8), np.float32))
    with pytest.raises(ValueError, match="patch"):
        M.patch_coherence(a, a, patch=0)
    with pytest.raises(ValueError, match="max_queries"):
        M.patch_coherence(a, a, max_queries=0)
    with pytest.raises(ValueError, match="NaN"):
        M.patch_coherence(np.full((8, 8), np.nan), np.zeros((8, 8)))
    with pytest.raises(ValueError, match="source"):
        M.copy_statistics(np.zeros((4, 4), np.int32), (4, 4))


# --------------------------------------------------------------------------- #
# Copy statistics
# --------------------------------------------------------------------------- #
def test_tiled_copy_has_largest_share_a_quarter():
    h, w = 32, 40
    src = tile_source((h, w), 2, 2)
    s = M.copy_statistics(src, (h, w, 3))
    assert s["largest_copy_share"] == 0.25
    assert s["coverage"] == 1.0
    H, W = 2 * h, 2 * w
    # Only the pairs straddling the tile borders (one column, one row) break the copy.
    pairs = H * (W - 1) + (H - 1) * W
    assert s["continuation"] == pytest.approx(1 - (H + W) / pairs)


def test_crop_and_pixel_shuffle_copy_statistics():
    crop = M.copy_statistics(crop_source(20, 30, 4, 5), (40, 40))
    assert crop["largest_copy_share"] == 1.0 and crop["continuation"] == 1.0
    assert crop["coverage"] == pytest.approx(600 / 1600)
    rng = np.random.default_rng(0)
    rand = np.stack([rng.integers(0, 40, (64, 64)), rng.integers(0, 40, (64, 64))], -1)
    s = M.copy_statistics(rand, (40, 40))
    # A neighbour continues the copy with probability 1/1600.
    assert s["continuation"] < 0.01 and s["largest_copy_share"] < 0.01


def test_copy_statistics_ignores_invalid_pixels_and_wraps():
    src = crop_source(10, 10, 0, 0)
    src[:, 5:] = -1
    s = M.copy_statistics(src, (10, 10))
    assert s["largest_copy_share"] == 0.5 and s["coverage"] == 0.5
    # A copy running off the right edge of a tileable exemplar stays one copy.
    yy, xx = _grid(8, 16)
    src = np.stack([yy, (xx + 5) % 12], -1)
    assert M.copy_statistics(src, (8, 12))["largest_copy_share"] < 1.0
    assert M.copy_statistics(src, (8, 12), exemplar_tileable=True)["largest_copy_share"] == 1.0


# --------------------------------------------------------------------------- #
# Seams
# --------------------------------------------------------------------------- #
def test_seam_visibility_of_crop_has_no_seam_edges():
    ex = sample("pebbles")
    v = M.seam_visibility(crop_source(40, 50, 10, 20), ex)
    assert v["seam_edges"] == 0 and v["ratio"] == 0.0 and v["mean_seam_cost"] == 0.0
    assert v["exemplar_neighbour_diff"] > 0


def test_seam_visibility_of_block_shuffle_is_high():
    ex = shared_texture("brick")
    src = shuffle_source(ex.shape, (192, 192), 16)
    v = M.seam_visibility(src, ex)
    H = W = 192
    assert v["seam_edges"] == (W // 16 - 1) * H + (H // 16 - 1) * W  # every block border
    # Unmatched seams through a correlated texture: well above its own steps.
    assert v["ratio"] > 1.5


def test_seam_visibility_of_white_noise_permutation_is_one():
    # For independent pixels an arbitrary seam pairs pixels exactly as unrelated
    # as neighbours are: the ratio is 1 up to sampling noise.
    rng = np.random.default_rng(5)
    ex = rng.random((64, 64, 3), dtype=np.float32)
    src = np.stack([rng.integers(0, 64, (128, 128)), rng.integers(0, 64, (128, 128))], -1)
    v = M.seam_visibility(src, ex)
    assert v["ratio"] == pytest.approx(1.0, abs=0.05)


def test_seam_visibility_skips_invalid_and_counts_wrap():
    ex = sample("gravel")
    src = tile_source(ex.shape, 2, 1)
    n = M.seam_visibility(src, ex)["seam_edges"]
    assert n == ex.shape[1]  # one row of edges across the tile border
    # Wrapping adds the bottom-to-top row and the right-to-left column (gravel
    # does not tile, so both change copy).
    wrapped = M.seam_visibility(src, ex, tileable=True)["seam_edges"]
    assert wrapped == 2 * ex.shape[1] + 2 * ex.shape[0]
    src[:, :10] = -1
    assert M.seam_visibility(src, ex)["seam_edges"] == ex.shape[1] - 10
    const = np.full((16, 16), 0.5, np.float32)
    v = M.seam_visibility(shuffle_source((16, 16), (32, 32), 8), const)
    assert v["ratio"] == 0.0 and v["seam_edges"] > 0  # no difference to see


# --------------------------------------------------------------------------- #
# Tiling
# --------------------------------------------------------------------------- #
def test_wrap_ratio_of_periodic_texture_is_one():
    # Diagonal stripes whose period divides both sides: the border rows and
    # columns sample every phase of the stripes as often as the interior does,
    # so the mean wrap jump equals the mean interior jump exactly.
    yy, xx = np.mgrid[0:48, 0:96]
    stripes = (0.5 + 0.4 * np.sin(2 * np.pi * (xx + yy) / 12)).astype(np.float32)
    r = M.wrap_seam_ratio(stripes)
    assert r["u"] == pytest.approx(1.0, abs=1e-5)
    assert r["v"] == pytest.approx(1.0, abs=1e-5)
    # Vertical stripes: the wrap jump is one particular phase's jump, not the mean.
    x = np.arange(96)
    vertical = np.tile(0.5 + 0.4 * np.sin(2 * np.pi * x / 12), (40, 1)).astype(np.float32)
    assert M.wrap_seam_ratio(vertical)["v"] == 1.0  # constant along columns
    # Band-limited periodic noise (FFT filtered): border jumps are ordinary jumps.
    rng = np.random.default_rng(0)
    f = np.fft.fft2(rng.standard_normal((128, 128)))
    fy, fx = np.meshgrid(np.fft.fftfreq(128), np.fft.fftfreq(128), indexing="ij")
    img = np.real(np.fft.ifft2(f * np.exp(-(fy**2 + fx**2) / (2 * 0.05**2))))
    img = ((img - img.min()) / np.ptp(img)).astype(np.float32)
    # 128 border samples: relative sampling error about sqrt(2 / 128) = 0.125.
    assert M.wrap_seam_ratio(img)["ratio"] == pytest.approx(1.0, abs=0.5)
    # The pebbles sample is drawn on a torus. A single border row is one sample of
    # a row statistic that varies threefold from row to row here (a disc edge or
    # not), so look at the border at many places: roll the texture (which keeps
    # it periodic) and take the median.
    peb = sample("pebbles")
    rng = np.random.default_rng(1)
    rolls = [M.wrap_seam_ratio(np.roll(peb, tuple(rng.integers(0, 96, 2)), axis=(0, 1)))
             for _ in range(21)]
    assert np.median([r["u"] for r in rolls]) == pytest.approx(1.0, abs=0.25)
    assert np.median([r["v"] for r in rolls]) == pytest.approx(1.0, abs=0.25)


def test_wrap_ratio_of_photo_crop_is_large():
    # Unrelated pixels across the border: 1 / (1 - rho) for neighbour correlation rho.
    r = M.wrap_seam_ratio(sample("brick"))
    assert r["ratio"] > 3
    assert M.wrap_seam_ratio(np.full((4, 4), 0.3, np.float32))["ratio"] == 1.0
    assert M.wrap_seam_ratio(np.zeros((1, 7), np.float32))["v"] == 1.0


# --------------------------------------------------------------------------- #
# Statistics
# --------------------------------------------------------------------------- #
def test_histogram_lbp_glcm_distances():
    a = sample("gravel")
    b = sample("grass")
    assert M.histogram_distance(a, a) == 0.0
    assert M.histogram_distance(np.zeros((4, 4)), np.ones((4, 4))) == 1.0
    assert 0 < M.histogram_distance(a, b) <= 1
    assert M.lbp_distance(a, a) == 0.0
    noise = np.random.default_rng(0).random((96, 96), dtype=np.float32)
    smooth = np.tile(np.linspace(0, 1, 96, dtype=np.float32), (96, 1))
    assert M.lbp_distance(noise, smooth) > 0.3
    assert M.glcm_distance(a, a) == 0.0
    assert 0 < M.glcm_distance(noise, a) <= 1
    p = M.glcm_properties(np.full((8, 8), 0.5, np.float32))
    assert p == {"contrast": 0.0, "homogeneity": 1.0, "energy": 1.0, "correlation": 1.0}
    q = M.glcm_properties(noise)
    assert q["contrast"] > 50 and abs(q["correlation"]) < 0.1
    rgb = sample("pebbles")
    assert M.luminance(rgb).shape == (96, 96)
    M.glcm_properties(np.zeros((1, 5), np.float32))  # no pairs in some directions


# --------------------------------------------------------------------------- #
# evaluate
# --------------------------------------------------------------------------- #
def test_evaluate_result_is_flat_json():
    ex = sample("pebbles")
    src = shuffle_source(ex.shape, (80, 80), 20)
    res = SynthesisResult(take(ex, src), src, "shuffle", params={"tileable": False})
    m = M.evaluate(res, ex)
    json.dumps(m)
    for key in ("coherence_mean", "coherence_p95", "completeness_mean", "completeness_p95",
                "coverage", "largest_copy_share", "continuation", "seam_ratio", "seam_edges",
                "wrap_ratio", "histogram_distance", "lbp_distance", "glcm_distance",
                "glcm_contrast"):
        assert key in m, key
    assert all(isinstance(v, (int, float)) for v in m.values())
    assert m["largest_copy_share"] == pytest.approx(400 / 6400)
    cheap = M.evaluate(res, ex, full=False)
    assert "coherence_mean" not in cheap and "seam_ratio" in cheap
    plain = M.evaluate(res.image, ex, full=False)
    assert "seam_ratio" not in plain and "histogram_distance" in plain
    gray = M.evaluate(sample("gravel")[10:60, 5:70], sample("gravel"), source=crop_source(50, 65, 10, 5))
    assert gray["coherence_mean"] == 0.0 and gray["seam_edges"] == 0


def test_exact_copy_among_near_duplicates_scores_zero():
    # Dozens of database patches within float32 rounding of the query compete
    # with its exact copy in the GEMM ranking; the answer must still be exactly 0.
    rng = np.random.default_rng(7)
    base = rng.random((3, 3, 1), dtype=np.float32) * 0.5 + 0.25
    tiles = [base + np.float32(k * 1e-7) * rng.standard_normal((3, 3, 1)).astype(np.float32)
             for k in range(1, 60)]
    tiles.insert(31, base.copy())
    ex = np.concatenate(tiles, axis=1)  # 3 x 180, patches aligned every 3 columns
    d = M.patches._nearest_rms(base, ex, 3)
    assert d[0] == 0.0


def test_patch_coherence_per_patch_gives_the_distances_behind_the_mean():
    rng = np.random.default_rng(4)
    ex = rng.random((20, 20, 3), dtype=np.float32)
    out = ex[2:18, 1:19].copy()
    out[5:8, 5:8] = 1.0 - out[5:8, 5:8]          # a damaged spot
    res = M.patch_coherence(out, ex, patch=5, per_patch=True, max_queries=50, seed=1)
    ys, xs = res["corners"]
    assert len(res["distances"]) == len(ys) == len(xs) == 50
    assert res["mean"] == pytest.approx(float(res["distances"].mean()))
    # Exactly the patches that overlap the damaged spot are off the exemplar.
    touches = (ys <= 7) & (ys + 5 > 5) & (xs <= 7) & (xs + 5 > 5)
    assert touches.any() and (~touches).any()
    assert (res["distances"][touches] > 0).all() and (res["distances"][~touches] == 0).all()
    assert M.patch_coherence(out, ex, patch=5, max_queries=50, seed=1)["mean"] == res["mean"]
