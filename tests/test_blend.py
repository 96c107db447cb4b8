"""Gradient-domain seam blending (synth.steps.blend) and its use in graph cut."""
import numpy as np
import pytest
from conftest import sample

from synth.steps.blend import blend_seams, poisson_correction, seam_residuals
from synth import graphcut
from synth.detect import THRESHOLDS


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


@pytest.mark.parametrize("tileable", [False, True])
def test_fixed_solve_is_the_screened_system_with_dirichlet_pixels(tileable):
    # The sparse solve of fills (fixed pixels D = 0): on every free pixel
    # (lam + deg) D - sum of free neighbours' D = div, deg counting every grid neighbour.
    from synth.steps.blend import _solve

    rng = np.random.default_rng(2)
    div = rng.normal(size=(9, 11, 2)).astype(np.float32)
    fixed = rng.random((9, 11)) < 0.4
    lam = 1 / 4.0 ** 2
    d = _solve(div.copy(), lam, tileable=tileable, fixed=fixed).astype(np.float64)  # it takes div's place
    assert np.all(d[fixed] == 0)
    H, W = fixed.shape
    res = np.zeros_like(d)
    for y in range(H):
        for x in range(W):
            if fixed[y, x]:
                continue
            nbs = [(y + dy, x + dx) for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1))]
            nbs = [(a % H, b % W) for a, b in nbs] if tileable else [(a, b) for a, b in nbs if 0 <= a < H and 0 <= b < W]
            res[y, x] = (lam + len(nbs)) * d[y, x] - sum(d[a, b] for a, b in nbs) - div[y, x]
    np.testing.assert_allclose(res, 0, atol=1e-4)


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


@pytest.mark.parametrize("hole", ["inside", "on_borders", "two_holes"])
def test_fill_blend_from_the_holes_box_is_the_whole_images(monkeypatch, hole):
    # A fill's correction is solved on the box around its free pixels; the same system,
    # so the same bytes as solving on the whole image (valid sources, any channel count).
    import synth.steps.blend as blend

    rng = np.random.default_rng(3)
    ex = rng.random((40, 36, 4), dtype=np.float32)
    src = np.stack(np.mgrid[0:40, 0:36], -1).astype(np.int32)
    free = np.zeros((40, 36), bool)
    if hole == "inside":
        free[12:25, 9:30] = True
    elif hole == "on_borders":
        free[:9, :13] = True  # the top and left borders
        free[20:30, :5] = True
    else:
        free[5:9, 4:8] = True
        free[27:31, 25:31] = True
    src[free] = rng.integers(0, [40, 36], size=(int(free.sum()), 2))
    img = ex[src[..., 0], src[..., 1]]
    valid = ~free
    box = blend._free_box(~free)
    assert box is not None and box[0].stop - box[0].start < 40
    got = blend_seams(img, src, ex, scale=6, fixed=~free, valid=valid, smooth=1.0)
    monkeypatch.setattr(blend, "_free_box", lambda fixed: None)
    want = blend_seams(img, src, ex, scale=6, fixed=~free, valid=valid, smooth=1.0)
    assert got[2] == want[2] > 0
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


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


def _cells(side=96, seed=0, cells=14):
    """Flat-colour cells with dark outlines (cartoon or flat-shaded art), float32 RGB."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:side, 0:side]
    pts = rng.random((cells, 2)) * side
    lab = np.argmin([(yy - py) ** 2 + (xx - px) ** 2 for py, px in pts], axis=0)
    img = np.array([[0.2, 0.5, 0.8], [0.3, 0.7, 0.35], [0.8, 0.65, 0.25], [0.7, 0.3, 0.3]], np.float32)[lab % 4]
    img[(lab != np.roll(lab, 1, 0)) | (lab != np.roll(lab, 1, 1))] = 0.08
    return img


def test_flat_colours_are_flat_and_photos_gradients_and_jpegs_are_not():
    import cv2
    from conftest import skimage_photo

    from texcore.colour import flat_colours

    cells = _cells()
    assert flat_colours(cells)
    assert flat_colours(np.kron(np.random.default_rng(1).integers(0, 5, (12, 12)) / 4.0, np.ones((8, 8))))  # pixel art
    for name in ("gravel", "grass", "brick"):
        assert not flat_colours(skimage_photo(name))
    ramp = np.round(np.tile(np.linspace(0.3, 0.6, 256), (64, 1)) * 255) / 255  # 8-bit: equal runs, 1-level steps
    assert not flat_colours(ramp) and not flat_colours(ramp.T)
    stripes = np.round((np.sin(np.arange(128) / 3.0) * 0.5 + 0.5) * 255)[None].repeat(64, 0) / 255
    assert not flat_colours(stripes)  # equal along the stripes only
    _, jpg = cv2.imencode(".jpg", np.round(cells * 255).astype(np.uint8), [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert not flat_colours(cv2.imdecode(jpg, cv2.IMREAD_COLOR) / 255.0)  # ringing is soft
    # What a fill's hole holds is not counted: flat cells with a smooth smudge in the hole.
    smudged = cells.copy()
    hole = np.zeros(cells.shape[:2], bool)
    hole[16:80, 16:80] = True
    smudged[16:80, 16:80] = np.linspace(0.2, 0.4, 64 * 64 * 3, dtype=np.float32).reshape(64, 64, 3)
    assert not flat_colours(smudged) and flat_colours(smudged, ignore=hole)


@pytest.mark.parametrize("method", ["quilting", "pixel-fast", "graphcut", "efros-leung"])
def test_a_flat_colour_image_is_never_blended_by_auto(method):
    # A blend smears flat colours into ones the image lacks: "auto" leaves the cut (the same bytes
    # as "none"), so every colour of a fill is one of the image's.
    import synth

    fn = {"quilting": lambda *a, **k: synth.quilt(*a, block=16, **k), "pixel-fast": synth.pixel_fast,
          "graphcut": synth.graphcut, "efros-leung": lambda *a, **k: synth.efros_leung(*a, window=7, **k)}[method]
    img = _cells()
    hole = np.zeros(img.shape[:2], bool)
    hole[30:62, 28:70] = True
    res = fn(img, None, mask=hole, seed=0)
    assert res.diagnostics["flat_colours"] and res.diagnostics.get("blended_pixels", 0) == 0
    assert res.image.tobytes() == fn(img, None, mask=hole, seed=0, blend="none").image.tobytes()
    palette = {tuple(c) for c in img.reshape(-1, 3)}
    assert {tuple(c) for c in res.image[hole]} <= palette
    if method == "graphcut":  # graph cut's own soft-content rule, on a plain output
        plain = synth.graphcut(img, 160, seed=0)
        assert plain.diagnostics["flat_colours"] and plain.diagnostics["blended_pixels"] == 0
        assert (plain.source >= 0).all()
    # Its blend is still there when asked for.
    assert fn(img, None, mask=hole, seed=0, blend="poisson").diagnostics["blended_pixels"] > 0


def test_one_sided_residual_where_the_other_continuation_is_hidden():
    ex = np.random.default_rng(2).random((20, 20, 1), dtype=np.float32)
    src = two_copies(ex, 12, 12, 5, 6)
    valid = np.ones((20, 20), bool)
    y = 3
    valid[y, 6] = False                   # copy A's continuation across the seam is hidden
    rx, _ = seam_residuals(src, ex, valid=valid)
    # Only B continues onto readable pixels: target step B(t) - B(s), so r = A(s) - B(s).
    np.testing.assert_allclose(rx[y, 5], ex[y, 5] - ex[y + 5, 5], rtol=1e-6)
    valid[y + 5, 5] = False               # neither continues: no residual
    rx, _ = seam_residuals(src, ex, valid=valid)
    assert not np.any(rx[y, 5])


def _lit_texture(n=64):
    """Pebbles under a smooth light change: copies from elsewhere differ by an offset."""
    tex = np.tile(np.ascontiguousarray(sample("pebbles")[:32, :32]), (n // 32, n // 32, 1))
    yy, xx = np.mgrid[0:n, 0:n] / n
    return np.clip(0.7 * tex + 0.3 * (0.5 + 0.5 * np.sin(2 * np.pi * (xx + 0.5 * yy)))[..., None],
                   0, 1).astype(np.float32)


def _border_jump(img, hole):
    """Mean squared jump over hole-border neighbour pairs / over known-known pairs."""
    out = []
    for axis in (0, 1):
        d = (np.diff(img, axis=axis) ** 2).sum(-1)
        k = np.diff(hole.astype(int), axis=axis) != 0
        both = ~(np.delete(hole, 0, axis) | np.delete(hole, -1, axis))
        out.append((d[k], d[both]))
    return np.concatenate([a for a, _ in out]).mean() / np.concatenate([b for _, b in out]).mean()


@pytest.mark.parametrize("method", ["quilting", "pixel-fast", "graphcut", "efros-leung"])
def test_hole_fill_blend_hides_the_border_and_never_reads_the_hole(method):
    import synth

    fn = {"quilting": lambda *a, **k: synth.quilt(*a, block=12, **k),
          "pixel-fast": synth.pixel_fast, "graphcut": synth.graphcut,
          "efros-leung": lambda *a, **k: synth.efros_leung(*a, window=7, **k)}[method]
    img = _lit_texture()
    hole = np.zeros(img.shape[:2], bool)
    hole[20:44, 18:46] = True
    cut = fn(img, None, mask=hole, seed=0, blend="none")
    res = fn(img, None, mask=hole, seed=0)            # "auto" blends a hole fill
    assert res.params["blend"] == "auto" and res.diagnostics["blended_pixels"] > 0
    assert res.image[~hole].tobytes() == img[~hole].tobytes()
    # The fill's light level is its copies' own; the blend spreads the step at the
    # border into the hole, so the border jumps less than the cut's, and no more than
    # a seam the detectors let pass (1.5x the texture's own steps; the cuts of the
    # patch methods: 5-7x).
    blended, unblended = _border_jump(res.image, hole), _border_jump(cut.image, hole)
    assert blended < min(unblended, THRESHOLDS["seams"]), (blended, unblended)
    # What the hole held is never read (residuals and blur use known pixels only).
    other = img.copy()
    other[hole] = 1.0
    assert fn(other, None, mask=hole, seed=0).image.tobytes() == res.image.tobytes()


def test_graphcut_hole_fill_matches_patches_local_to_the_hole():
    import skimage.data

    img = np.ascontiguousarray(skimage.data.brick()[156:356, 156:356].astype(np.float32) / 255)
    yy, xx = np.mgrid[0:200, 0:200]
    hole = (yy - 100) ** 2 + (xx - 95) ** 2 < 45 ** 2
    local = graphcut(img, None, mask=hole, seed=0, blend="none")
    assert local.params["patch"] == [64, 64]            # min(64, half the side), not the whole image
    # A window of the whole image is matched over all of it, not at the hole's border,
    # and the cut there is forced along the border: its step is twice the local patch's.
    wide = graphcut(img, None, mask=hole, seed=0, blend="none", patch=200)
    assert _border_jump(local.image[..., None], hole) < 0.5 * _border_jump(wide.image[..., None], hole)


@pytest.mark.parametrize("shape,sigma", [((37, 53, 3), 1.0), ((61, 47, 1), 2.0), ((40, 211, 4), 1.0)])
def test_normalised_blur_in_bands_is_the_full_size_one(monkeypatch, shape, sigma):
    # A fill's exemplar is its whole image: blurred in bands with a halo past the kernel's
    # reach, the values of the full-size normalised convolution, bit for bit.
    import cv2

    from synth.steps import blend

    rng = np.random.default_rng(9)
    ex = rng.random(shape, dtype=np.float32)
    valid = rng.random(shape[:2]) > 0.25
    valid[shape[0] // 3:, : shape[1] // 2] = False

    def blur(a):
        return cv2.GaussianBlur(a, (0, 0), sigma, borderType=cv2.BORDER_REFLECT).reshape(a.shape)

    v = valid.astype(np.float32)
    want = np.where(valid[..., None], blur(ex * v[..., None]) / np.maximum(blur(v), 1e-6)[..., None], ex)
    monkeypatch.setattr(blend, "_BLUR_BAND_PIXELS", 7 * shape[1])  # bands of 7 rows
    assert blend._normalised_blur(ex, valid, sigma).tobytes() == want.tobytes()


@pytest.mark.parametrize("shape", [(9, 11), (1, 5), (2, 7), (6, 2), (1, 1)])
@pytest.mark.parametrize("tileable", [False, True])
def test_fill_laplacian_is_the_canonical_csr_of_its_definition(monkeypatch, shape, tileable):
    # Written a band of rows at a time: lam + deg on the diagonal (every grid neighbour, a
    # wrapping 1-2 px image's twice), -1 per free neighbour occurrence, sorted indices.
    import scipy.sparse as sp

    from synth.steps import bands, blend

    monkeypatch.setattr(bands, "BAND_PIXELS", 5)
    rng = np.random.default_rng(10)
    free = rng.random(shape) < 0.7
    free.flat[0] = True
    lam = 1 / 7.0 ** 2
    H, W = shape
    ids = -np.ones(shape, int)
    ids[free] = np.arange(free.sum())
    want = np.zeros((free.sum(),) * 2)
    for y, x in zip(*np.nonzero(free)):
        for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = y + dy, x + dx
            if tileable:
                a, b = a % H, b % W
            elif not (0 <= a < H and 0 <= b < W):
                continue
            want[ids[y, x], ids[y, x]] += 1
            if free[a, b]:
                want[ids[y, x], ids[a, b]] -= 1
    want[np.diag_indices_from(want)] += lam
    A = sp.csr_matrix(blend._laplacian(free, lam, tileable), shape=want.shape)
    assert A.has_sorted_indices and np.all(np.diff(A.indptr) >= 1)
    np.testing.assert_allclose(A.toarray(), want, rtol=0, atol=1e-12)
