"""Texture lookup: orientation, nearest/bilinear exactness, wrap modes, pyramids, accuracy ordering."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import sample
from mapping import filtering as F
from mapping.procedural import checkerboard

# 3 rows x 4 columns, all values distinct; row 0 is the top of the image.
TEX = np.arange(12, dtype=np.float32).reshape(3, 4)


def centre(i, j, shape=TEX.shape):
    h, w = shape[:2]
    return (j + 0.5) / w, (h - i - 0.5) / h


def test_orientation_v_zero_is_bottom_row():
    assert float(F.sample(TEX, 0.01, 0.01, filter="nearest")) == TEX[-1, 0]
    assert float(F.sample(TEX, 0.01, 0.99, filter="nearest")) == TEX[0, 0]
    assert float(F.sample(TEX, 0.99, 0.99, filter="nearest")) == TEX[0, -1]


@pytest.mark.parametrize("filt", ["nearest", "bilinear"])
def test_exact_at_texel_centres(filt):
    i, j = np.mgrid[0:3, 0:4]
    u, v = centre(i, j)
    out = F.sample(TEX, u, v, filter=filt)
    assert out.shape == (3, 4)
    assert np.array_equal(out, TEX)


def test_nearest_picks_containing_texel():
    # Anywhere inside texel (1, 2) returns it.
    u = np.array([2.0, 2.01, 2.99]) / 4
    v = (3 - 1 - np.array([0.01, 0.5, 0.99])) / 3
    assert np.all(F.sample(TEX, u, v, filter="nearest") == TEX[1, 2])


def test_bilinear_known_values():
    # Midway between four texel centres: their mean.
    u, v = 2.0 / 4, 2.0 / 3  # between cols 1, 2 and rows 0, 1
    assert F.sample(TEX, u, v) == pytest.approx(np.mean(TEX[0:2, 1:3]), abs=1e-6)
    # A linear ramp is reproduced exactly between centres.
    ramp = np.tile(np.arange(8, dtype=np.float32), (5, 1))
    uu = np.linspace(0.5, 7.5, 29) / 8
    out = F.sample(ramp, uu, 0.5, wrap="clamp")
    assert np.allclose(out, uu * 8 - 0.5, atol=1e-5)
    # A quarter of the way from col 0 to col 1 on the top row.
    a = F.sample(TEX, (0.5 + 0.25) / 4, 2.5 / 3)
    assert float(a) == pytest.approx(0.75 * TEX[0, 0] + 0.25 * TEX[0, 1], abs=1e-6)


def test_wrap_index_modes():
    i = np.arange(-9, 10)
    assert np.array_equal(F.wrap_index(i, 4, "repeat"), i % 4)
    assert np.array_equal(F.wrap_index(i, 4, "clamp"), np.clip(i, 0, 3))
    m = F.wrap_index(i, 4, "mirror")
    expect = [0, 1, 2, 3, 3, 2, 1, 0]  # period 8: 0 1 2 3 3 2 1 0
    assert np.array_equal(m, [expect[k % 8] for k in i])


@pytest.mark.parametrize("filt", ["nearest", "bilinear"])
def test_wrap_modes_outside_unit_square(filt):
    rng = np.random.default_rng(0)
    tex = rng.random((6, 5, 3)).astype(np.float32)
    u = rng.uniform(0.02, 0.98, 50)
    v = rng.uniform(0.02, 0.98, 50)
    base = F.sample(tex, u, v, filter=filt, wrap="repeat")
    assert np.allclose(F.sample(tex, u + 3, v - 2, filter=filt, wrap="repeat"), base, atol=1e-5)
    # mirror: [1, 2] shows the texture flipped
    assert np.allclose(F.sample(tex, 2 - u, v, filter=filt, wrap="mirror"),
                       F.sample(tex, u, v, filter=filt, wrap="mirror"), atol=1e-5)
    assert np.allclose(F.sample(tex, u, -v, filter=filt, wrap="mirror"),
                       F.sample(tex, u, v, filter=filt, wrap="mirror"), atol=1e-5)
    # clamp: beyond the edge is the edge texel
    far = F.sample(tex, np.full(5, 7.0), np.linspace(0.05, 0.95, 5), filter="nearest", wrap="clamp")
    rows = [5 - int(np.floor(y * 6)) for y in np.linspace(0.05, 0.95, 5)]
    assert np.array_equal(far, tex[rows, -1])


def test_repeat_bilinear_blends_across_the_border():
    tex = np.array([[0.0, 1.0]], np.float32)
    # u = 0 is halfway between the last texel (wrapped) and the first.
    assert float(F.sample(tex, 0.0, 0.5, wrap="repeat")) == pytest.approx(0.5)
    assert float(F.sample(tex, 0.0, 0.5, wrap="clamp")) == pytest.approx(0.0)


def test_shapes_and_dtypes():
    rgb = np.random.default_rng(1).random((8, 8, 3)).astype(np.float32)
    out = F.sample(rgb, np.zeros((2, 5)), np.zeros((2, 5)))
    assert out.shape == (2, 5, 3) and out.dtype == np.float32
    assert F.sample(rgb, 0.5, 0.5).shape == (3,)
    assert F.sample(rgb[..., 0], np.zeros(4), 0.5).shape == (4,)
    d = dict(dudx=0.1, dvdx=0.0, dudy=0.0, dvdy=0.1)
    for f in ("mipmap", "ripmap"):
        assert F.sample(rgb, np.zeros((2, 5)), 0.3, filter=f, **d).shape == (2, 5, 3)


def test_bad_parameters():
    with pytest.raises(ValueError, match="filter"):
        F.sample(TEX, 0, 0, filter="cubic")
    with pytest.raises(ValueError, match="wrap"):
        F.sample(TEX, 0, 0, wrap="border")
    with pytest.raises(ValueError, match="derivatives"):
        F.sample(TEX, 0, 0, filter="mipmap")
    with pytest.raises(ValueError):
        F.sample(np.zeros((0, 3)), 0, 0)
    with pytest.raises(ValueError):
        F.MipMap(np.full((4, 4), np.nan))


def test_mipmap_levels_and_lod():
    m = F.MipMap(np.random.default_rng(2).random((16, 8)).astype(np.float32))
    assert [lv.shape[:2] for lv in m.levels] == [(16, 8), (8, 4), (4, 2), (2, 1), (1, 1)]
    assert np.allclose(m.levels[1][0, 0, 0], m.levels[0][0:2, 0:2, 0].mean(), atol=1e-6)
    assert np.allclose(m.levels[-1], m.levels[0].mean(), atol=1e-6)
    lam = m.lod(np.array([1 / 8, 4 / 8, 0.0]), 0.0, 0.0, np.array([1 / 16, 1 / 16, 1e-9]))
    assert np.allclose(lam, [0.0, 2.0, 0.0])
    r = F.RipMap(np.zeros((16, 8), np.float32))
    assert r.n_levels == (4, 5)
    assert r.levels[2][3].shape[:2] == (2, 2)
    lu, lv = r.lod(4 / 8, 0.0, 0.0, 1 / 16)
    assert float(lu) == 2.0 and float(lv) == 0.0


def test_mipmap_magnification_equals_bilinear_and_extremes():
    tex = np.random.default_rng(3).random((16, 16, 3)).astype(np.float32)
    u = np.random.default_rng(4).random(100)
    v = np.random.default_rng(5).random(100)
    small = dict(dudx=1e-3, dvdx=0.0, dudy=0.0, dvdy=1e-3)
    for f in ("mipmap", "ripmap"):
        assert np.allclose(F.sample(tex, u, v, filter=f, **small), F.sample(tex, u, v), atol=1e-6)
        huge = F.sample(tex, u, v, filter=f, dudx=10.0, dvdx=0.0, dudy=0.0, dvdy=10.0)
        assert np.allclose(huge, tex.reshape(-1, 3).mean(0), atol=1e-5)
    # A constant texture stays constant through every filter and level.
    c = np.full((10, 6), 0.3, np.float32)
    for f in F.FILTERS:
        out = F.sample(c, u * 3 - 1, v, filter=f, wrap="mirror", dudx=0.37, dvdx=0.1, dudy=0.0, dvdy=0.2)
        assert np.allclose(out, 0.3, atol=1e-6)


def test_prebuilt_pyramid_and_cache():
    tex = np.random.default_rng(6).random((32, 32)).astype(np.float32)
    d = dict(dudx=0.05, dvdx=0.01, dudy=-0.01, dvdy=0.08)
    u = np.linspace(0, 1, 17)
    a = F.sample(tex, u, 0.4, filter="mipmap", **d)
    b = F.sample(F.MipMap(tex), u, 0.4, filter="mipmap", **d)
    c = F.MipMap(tex).sample(u, 0.4, **d)
    assert np.array_equal(a, b) and np.array_equal(a, c)
    assert F.pyramid(tex) is F.pyramid(tex.copy())
    t2 = tex.copy()
    t2[0, 0] += 0.5
    assert F.pyramid(t2) is not F.pyramid(tex)
    r = F.RipMap(tex)
    assert np.array_equal(F.sample(r, u, 0.4, filter="ripmap", **d), r.sample(u, 0.4, **d))
    assert np.array_equal(F.sample(r, u, 0.4, filter="bilinear"), F.sample(tex, u, 0.4))


def test_pyramids_hold_one_copy_and_the_cache_a_bounded_size(monkeypatch):
    """A pyramid's levels are views of its packed array (one copy, not two), and the cache keeps
    at most _CACHE_BYTES of them besides the newest: a batch's tiling checks of new 1024 px
    outputs kept four pyramids, 130 MiB a worker never read again. The tiling check builds its
    own pyramid and leaves the cache as it was."""
    from mapping.tiling import tiling_scores

    rng = np.random.default_rng(8)
    tex = rng.random((64, 48, 3)).astype(np.float32)
    for pyr in (F.MipMap(tex), F.RipMap(tex)):
        flat = pyr._packed[0]
        levels = pyr.levels if pyr.kind == "mipmap" else [lv for col in pyr.levels for lv in col]
        assert all(np.shares_memory(lv, flat) for lv in levels)
        assert flat.nbytes == sum(lv.nbytes for lv in levels)
    np.testing.assert_array_equal(F.MipMap(tex).levels[0], tex)
    monkeypatch.setattr(F, "_CACHE", type(F._CACHE)())
    monkeypatch.setattr(F, "_CACHE_BYTES", int(1.5 * F.MipMap(tex)._packed[0].nbytes))
    first, second = F.pyramid(tex), F.pyramid(tex + 0.1)
    assert list(F._CACHE.values()) == [second] and F.pyramid(tex + 0.1) is second
    assert F.pyramid(tex) is not first  # evicted: built again
    before = list(F._CACHE)
    tiling_scores(rng.random((64, 64)).astype(np.float32))
    assert list(F._CACHE) == before


def test_supersample_reference_known_values():
    tex = np.array([[0.0, 1.0], [1.0, 0.0]], np.float32)
    # A footprint covering the whole (repeating) texture averages it.
    out = F.supersample_reference(tex, np.array([0.3, 0.7]), 0.2, dudx=1.0, dvdx=0.0, dudy=0.0, dvdy=1.0)
    assert np.allclose(out, 0.5, atol=1e-6)
    # A callable is evaluated exactly: a footprint of 2 x 2 checker squares averages to 1/2.
    out = F.supersample_reference(lambda a, b: checkerboard(a, b), 0.25, 0.25,
                                  dudx=0.25, dvdx=0.0, dudy=0.0, dvdy=0.25, n=16)
    assert float(out) == pytest.approx(0.5, abs=1e-9)
    # A tiny footprint reduces to bilinear.
    t = np.random.default_rng(7).random((8, 8, 2)).astype(np.float32)
    u = np.linspace(0.1, 0.9, 7)
    assert np.allclose(F.supersample_reference(t, u, 0.5, dudx=1e-6, dvdx=0, dudy=0, dvdy=1e-6),
                       F.sample(t, u, 0.5), atol=1e-5)


def test_supersample_screen_matches_reference_for_affine_view():
    tex = sample("pebbles")
    h, w = tex.shape[:2]
    a, b = 3.0 / w, 2.0 / h

    def uv(x, y):
        uu = 0.1 + a * x
        return np.where(x < 15, uu, np.nan), 0.2 + b * y

    img, cov = F.supersample_screen(tex, uv, (12, 20), n=8)
    assert img.shape == (12, 20, 3)
    assert np.all(cov[:, :15] == 1) and np.all(np.isnan(img[:, 16:]))
    y, x = np.mgrid[0:12, 0:15] + 0.5
    ref = F.supersample_reference(tex, 0.1 + a * x, 0.2 + b * y, dudx=a, dvdx=0.0, dudy=0.0, dvdy=b, n=8)
    assert np.max(np.abs(img[:, :15] - ref)) < 1e-5


def _affine_field(n, su, sv, shape, rot=0.0):
    """A screen-space grid seen through an affine uv map: su, sv texels per pixel."""
    h, w = shape
    y, x = np.mgrid[0:n, 0:n] + 0.5
    c, s = np.cos(rot), np.sin(rot)
    dudx, dudy = c * su / w, -s * sv / w
    dvdx, dvdy = s * su / h, c * sv / h
    u = 0.123 + dudx * x + dudy * y
    v = 0.456 + dvdx * x + dvdy * y
    full = lambda t: np.full_like(u, t)  # noqa: E731
    return u, v, dict(dudx=full(dudx), dvdx=full(dvdx), dudy=full(dudy), dvdy=full(dvdy))


def _rmse(tex, u, v, d):
    ref = F.supersample_reference(tex, u, v, **d)
    return {f: float(np.sqrt(np.mean((F.sample(tex, u, v, filter=f, **d) - ref) ** 2))) for f in F.FILTERS}


def test_mipmap_beats_bilinear_under_minification():
    tex = sample("pebbles")
    for su, rot in ((4.0, 0.13), (8.0, 0.3)):
        err = _rmse(tex, *_affine_field(40, su, su, tex.shape[:2], rot))
        assert err["mipmap"] < 0.8 * err["bilinear"], err
        assert err["bilinear"] < err["nearest"], err


def test_ripmap_beats_mipmap_for_anisotropic_footprints():
    tex = sample("pebbles")
    for su, sv in ((1.0, 8.0), (8.0, 1.0), (2.0, 12.0)):
        err = _rmse(tex, *_affine_field(40, su, sv, tex.shape[:2], 0.0))
        assert err["ripmap"] < 0.8 * err["mipmap"], (su, sv, err)


def test_non_finite_coordinates_give_nan_without_warnings():
    import warnings
    tex = np.random.default_rng(8).random((8, 8, 3)).astype(np.float32)
    u = np.array([0.2, np.nan, np.inf, 0.7])
    v = np.array([0.3, 0.5, 0.5, np.nan])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for f in F.FILTERS:
            out = F.sample(tex, u, v, filter=f, dudx=np.array([0.1, 0.1, np.nan, np.inf]),
                           dvdx=0.0, dudy=0.0, dvdy=0.1)
            assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1:])), f


def test_area_resize_keeps_every_channel_and_the_mean():
    """texcore's one downscaler: whole factors are exact block means; other sizes
    weigh partly covered pixels by area, so the image mean is kept (up to float
    rounding), and stacks wider than OpenCV's 4 channels resize channel by channel."""
    from texcore.resample import area_resize

    rng = np.random.default_rng(0)
    img = rng.random((9, 14, 6)).astype(np.float32)
    odd = area_resize(img, 4, 5)
    assert odd.shape == (4, 5, 6) and odd.dtype == np.float32
    for c in range(6):
        assert np.array_equal(odd[..., c], area_resize(img[..., c:c + 1], 4, 5)[..., 0])
    assert np.allclose(odd.mean(axis=(0, 1)), img.mean(axis=(0, 1)), atol=1e-5)
    whole = area_resize(img[:8, :14], 4, 7)
    assert np.allclose(whole[1, 2], img[2:4, 4:6].mean(axis=(0, 1)), atol=1e-7)
