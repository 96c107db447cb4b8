"""Gradient-domain seam blending (synth.blend) and its use in graph cut."""
import numpy as np
import pytest
from conftest import sample

from synth.blend import blend_seams, poisson_correction, seam_residuals
from synth import graphcut


def two_copies(ex, H, W, shift, col):
    """Provenance with one vertical seam at ``col``: left copy at 0, right copy shifted."""
    yy, xx = np.mgrid[0:H, 0:W]
    src = np.stack([yy, xx], -1).astype(np.int32)
    src[:, col:, 0] = (yy[:, col:] + shift) % ex.shape[0]
    return src


def test_residuals_vanish_off_seams_and_match_the_copies_on_them():
    ex = np.random.default_rng(0).random((20, 20, 2), dtype=np.float32)
    src = two_copies(ex, 12, 12, 5, 6)
    rx, ry = seam_residuals(src, ex)
    assert not np.any(ry) and not np.any(np.delete(rx, 5, axis=1))
    y = 3
    a_s, b_t = ex[y, 5], ex[y + 5, 6]
    a_t, b_s = ex[y, 6], ex[y + 5, 5]
    np.testing.assert_allclose(rx[y, 5], 0.5 * ((a_t - b_t) + (a_s - b_s)), rtol=1e-6)


@pytest.mark.parametrize("tileable", [False, True])
def test_correction_solves_the_screened_poisson_system(tileable):
    rng = np.random.default_rng(1)
    rx, ry = rng.normal(size=(2, 9, 11, 3)).astype(np.float32)
    if not tileable:
        rx[:, -1] = 0
        ry[-1, :] = 0
    lam = 1 / 4.0 ** 2
    d = poisson_correction(rx, ry, scale=4.0, tileable=tileable).astype(np.float64)
    # (lam + L) D = div r, with L the (wrapping or reflecting) grid Laplacian.
    if tileable:
        lap = 4 * d - sum(np.roll(d, s, a) for s in (1, -1) for a in (0, 1))
    else:
        p = np.pad(d, ((1, 1), (1, 1), (0, 0)), mode="edge")
        lap = 4 * d - p[:-2, 1:-1] - p[2:, 1:-1] - p[1:-1, :-2] - p[1:-1, 2:]
    div = (np.roll(rx, 1, 1) - rx) + (np.roll(ry, 1, 0) - ry)
    np.testing.assert_allclose(lam * d + lap, div, atol=1e-4)


def test_fixed_pixels_stay_and_sources_mark_changes():
    ex = np.linspace(0, 1, 24 * 24 * 5, dtype=np.float32).reshape(24, 24, 5)  # 5 channels
    src = two_copies(ex, 24, 24, 7, 12)
    img = ex[src[..., 0], src[..., 1]]
    fixed = np.zeros((24, 24), bool)
    fixed[:, :4] = True
    out, s2, n = blend_seams(img, src, ex, scale=6, fixed=fixed, smooth=0)
    assert np.array_equal(out[fixed], img[fixed])
    changed = np.any(np.abs(out - img) >= 0.5 / 255, -1)
    assert n == changed.sum() > 0
    assert np.array_equal(s2[..., 0] == -1, changed)
    assert np.array_equal(s2[~changed], src[~changed])
    # The step across the seam nearly vanishes (screening keeps a few percent).
    before = np.abs(img[:, 12] - img[:, 11]).mean()
    after = np.abs(out[:, 12] - out[:, 11]).mean()
    assert after < 0.1 * before


def test_graphcut_blend_keeps_the_cut_for_the_detectors():
    ex = sample("pebbles")
    cut = graphcut(ex, 120, blend="none", seed=5)
    blended = graphcut(ex, 120, blend="poisson", seed=5)
    assert blended.params["blend"] == "poisson"
    assert np.array_equal(blended.seam_cost, cut.seam_cost)
    # The detectors locate the seams from the cut and judge the blended image along them.
    fs_cut, fs_blend = (r.diagnostics["failure_scores"] for r in (cut, blended))
    assert fs_blend["seam_edges"] == fs_cut["seam_edges"]
    assert fs_blend["seam_ratio"] < fs_cut["seam_ratio"]
    keep = blended.source[..., 0] >= 0
    assert np.array_equal(blended.source[keep], cut.source[keep])
    assert np.array_equal(blended.image[keep], cut.image[keep])
    assert blended.diagnostics["blended_pixels"] == int((~keep).sum())
    assert np.array_equal(graphcut(ex, 120, blend="poisson", seed=5).image, blended.image)  # deterministic


def test_auto_blends_only_visible_cuts():
    noise = np.random.default_rng(0).random((48, 48), dtype=np.float32)
    r = graphcut(noise, 96, seed=1)  # uncorrelated: every seam is as faint as a pixel step
    assert r.diagnostics["cut_seam_ratio"] <= 1.5 and r.diagnostics["blended_pixels"] == 0
    assert (r.source >= 0).all()
    sharp = sample("pebbles")
    soft = np.repeat(np.repeat(sharp[::8, ::8], 8, axis=0), 8, axis=1)  # blocky-smooth upscale
    import cv2

    soft = cv2.GaussianBlur(soft, (0, 0), 4)
    r = graphcut(soft, 150, seed=1)
    assert r.diagnostics["cut_seam_ratio"] > 1.5 and r.diagnostics["blended_pixels"] > 0


def test_auto_leaves_a_mosaic_finer_than_the_blend_unblended():
    # Copies narrower than twice blend_scale would be changed throughout (washed
    # out, still blocky): "auto" keeps the cut, and the detector sees its seams.
    ex = np.ascontiguousarray(sample("pebbles")[:48, :48])
    r = graphcut(ex, 112, patch=6, placement="random", seed=0)
    assert r.diagnostics["copy_side"] < 2 * r.params["blend_scale"]
    assert r.diagnostics["cut_seam_ratio"] > 1.5
    assert r.diagnostics["blended_pixels"] == 0 and (r.source >= 0).all()
    assert r.flags["seams"]
    forced = graphcut(ex, 112, patch=6, placement="random", seed=0, blend="poisson")
    assert forced.diagnostics["blended_pixels"] > 0.9 * 112 * 112
