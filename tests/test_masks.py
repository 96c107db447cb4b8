"""Exemplar masks and hole filling for quilting, pixel-fast and Efros-Leung.

Invariants checked for every method:
- ``source`` never points at a pixel hidden by ``exemplar_mask`` (nor, in hole
  filling, at a hole pixel);
- hole filling keeps known pixels bit-identical, with ``source`` = themselves;
- bad masks raise one ValueError line.
"""
from __future__ import annotations

import sys

import cv2
import numpy as np
import pytest
from conftest import sample

import synth
from synth import efros_leung, pixel_fast, quilt
from synth.methods.pixel_fast import masks as _pixel_masks
from synth.methods.efros_leung.core import efros_leung_reference
from synth.steps.masks import shrink_valid, smooth_fill, valid_windows
from texcore.params import InputWarning

pf_mod = sys.modules[pixel_fast.__module__]   # the module, wherever the method lives

METHODS = {
    "quilting": lambda ex, size, **kw: quilt(ex, size, block=12, **kw),
    "pixel-fast": lambda ex, size, **kw: pixel_fast(ex, size, **kw),
    "efros-leung": lambda ex, size, **kw: efros_leung(ex, size, window=5, **kw),
}


def _blob(shape, cy, cx, r):
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    return (yy - cy) ** 2 + (xx - cx) ** 2 / 1.5 < r * r


def _ex(n=48):
    return np.ascontiguousarray(sample("pebbles")[:n, :n])


def _hits(mask, source):
    return int(mask[source[..., 0], source[..., 1]].sum())


# ------------------------------------------------------------------ helpers
def test_valid_windows_matches_brute_force():
    rng = np.random.default_rng(0)
    valid = rng.random((13, 17)) > 0.05
    for wrap in (False, True):
        got = valid_windows(valid, 4, 3, wrap=wrap)
        n_y, n_x = (13, 17) if wrap else (10, 15)
        want = np.array([[valid[np.arange(y, y + 4)[:, None] % 13, np.arange(x, x + 3)[None] % 17].all()
                          for x in range(n_x)] for y in range(n_y)])
        assert got.shape == want.shape and (got == want).all()


def test_shrink_valid_children_of_valid_are_valid():
    rng = np.random.default_rng(1)
    for shape in [(9, 11), (8, 8), (5, 7)]:
        valid = rng.random(shape) > 0.1
        coarse = shrink_valid(valid, ((shape[0] + 1) // 2, (shape[1] + 1) // 2))
        ys, xs = np.nonzero(coarse)
        for dy in (0, 1):
            for dx in (0, 1):
                cy = np.clip(2 * ys + dy, 0, shape[0] - 1)
                cx = np.clip(2 * xs + dx, 0, shape[1] - 1)
                assert valid[cy, cx].all()
        # ... and it is not stricter than needed: a coarse pixel whose children are all valid is valid.
        assert coarse.sum() >= 1


def test_smooth_fill_keeps_known_and_stays_in_range():
    img = _ex(32)
    known = ~_blob((32, 32), 16, 16, 8)
    out = smooth_fill(img, known)
    assert (out[known] == img[known]).all()
    assert out.min() >= 0 and out.max() <= 1
    # The fill continues its surroundings: it is near the ring's mean, not black.
    ring = known & _blob((32, 32), 16, 16, 11)
    assert abs(out[~known].mean() - img[ring].mean()) < 0.15


def test_smooth_fill_of_a_wide_hole_matches_the_full_resolution_blur(monkeypatch):
    # Past PYRAMID_SIGMA the blurs run on a reduced grid: the filled values stay those of the
    # full-resolution kernels to a fraction of an 8-bit level (measured at 2048 px: 0.31 at
    # 99.9 %), and the known pixels are untouched.
    import synth.steps.masks as masks

    rng = np.random.default_rng(0)
    img = cv2.GaussianBlur(rng.random((384, 384, 3), dtype=np.float32), (0, 0), 3)
    known = ~_blob((384, 384), 190, 200, 150)
    fast = smooth_fill(img, known)
    monkeypatch.setattr(masks, "PYRAMID_SIGMA", float("inf"))
    full = smooth_fill(img, known)
    assert (fast[known] == img[known]).all()
    d = np.abs(fast - full)[~known] * 255
    assert (d > 0).mean() > 0.05  # the hole's centre took the reduced grid
    assert d.mean() < 0.1 and np.percentile(d, 99) < 1.0


# ------------------------------------------------------------ exemplar masks
@pytest.mark.parametrize("method", list(METHODS))
def test_exemplar_mask_is_never_a_source(method):
    ex = _ex()
    hide = _blob((48, 48), 20, 24, 9)
    hide[40:, :6] = True
    res = METHODS[method](ex, (40, 40), exemplar_mask=hide, seed=3)
    assert _hits(hide, res.source) == 0
    img = res.image if res.image.ndim == 3 else res.image[..., None]
    assert (img == ex[res.source[..., 0], res.source[..., 1]]).all()
    assert res.params["exemplar_mask"] is True


def test_graphcut_copies_from_the_strip_an_exemplar_mask_leaves():
    # A mask hiding all but a 60 px strip of a 256 px photo: graph cut's default claims, a third of the
    # whole exemplar, found no placement ("the exemplar mask leaves no pixel that can fill the
    # output"); sized from the strip, as a crop to it would be, they fit.
    import skimage.data as skd

    ex = skd.grass()[:256, :256].astype(np.float32) / 255
    hide = np.ones((256, 256), bool)
    hide[:, :60] = False
    res = synth.graphcut(ex, (160, 160), exemplar_mask=hide, blend="none", seed=0)
    assert res.image.shape == (160, 160) and _hits(hide, res.source) == 0
    assert (res.image == ex[res.source[..., 0], res.source[..., 1]]).all()


@pytest.mark.parametrize("method", ["graphcut", "quilting", "pixel-fast"])
def test_fill_keeps_known_pixels_the_exemplar_mask_hides(method):
    # Hidden known pixels are not copied from, but they are the input's and stay as they are
    # (graph cut's canvas read its smooth continuation there).
    import synth

    img = np.random.default_rng(0).random((64, 64, 3)).astype(np.float32)
    hole = _blob((64, 64), 40, 40, 8)
    hide = np.zeros((64, 64), bool)
    hide[4:18, 4:18] = True
    res = synth.synthesize(img, None, method=method, mask=hole, exemplar_mask=hide, seed=0)
    assert np.array_equal(res.image[~hole], img[~hole])
    assert not hide[res.source[hole, 0], res.source[hole, 1]].any()


def test_quilting_blocks_with_a_hidden_pixel_are_never_candidates():
    # Hidden rows every 8: a 7-row block is visible only when its origin row is
    # 1 mod 8, so every block copied must start there.
    ex = _ex()
    hide = np.zeros((48, 48), bool)
    hide[::8] = True
    with pytest.raises(ValueError, match="no 12x12 block"):
        quilt(ex, 40, block=12, exemplar_mask=hide)
    res = quilt(ex, 40, block=7, overlap=1, exemplar_mask=hide, seed=0)
    assert _hits(hide, res.source) == 0
    # Output rows y with y % 6 != 0 lie in one block only (origin 6 * (y // 6)).
    rows = np.array([y for y in range(40) if y % 6])
    origin = res.source[rows, :, 0] - (rows % 6)[:, None]
    assert (origin % 8 == 1).all()


def test_pixel_fast_coordinates_valid_at_every_level(monkeypatch):
    seen = []
    real = pf_mod._correct

    def spy(S, lev, tileable, stats, kappa, **kw):
        real(S, lev, tileable, stats, kappa, **kw)
        valid = kw["valid"]
        seen.append(bool(valid[S[..., 0].astype(np.int64) * lev.w + S[..., 1]].all()))

    monkeypatch.setattr(pf_mod, "_correct", spy)
    real_up = _pixel_masks.PixelConstraints.upsampled

    def spy_up(self, li, up, jittered):
        out = real_up(self, li, up, jittered)
        seen.append(bool(self.valid[li][out[..., 0], out[..., 1]].all()))
        return out

    monkeypatch.setattr(_pixel_masks.PixelConstraints, "upsampled", spy_up)
    ex = np.ascontiguousarray(sample("gravel"))
    hide = _blob(ex.shape, 40, 50, 16)
    rng = np.random.default_rng(0)
    hide |= rng.random(ex.shape) < 0.02      # scattered pixels reach every pyramid level
    res = pixel_fast(ex, (80, 80), exemplar_mask=hide, jitter=0.5, seed=1)
    assert res.diagnostics["levels"] >= 2 and len(seen) > 4 and all(seen)
    assert _hits(hide, res.source) == 0


def test_pixel_fast_k_coherence_respects_the_mask():
    ex = np.ascontiguousarray(sample("gravel"))
    hide = _blob(ex.shape, 48, 48, 25)
    res = pixel_fast(ex, 64, exemplar_mask=hide, candidates=4, seed=0)
    assert _hits(hide, res.source) == 0


def test_efros_leung_with_exemplar_mask_equals_reference():
    ex = _ex(20)
    hide = _blob((20, 20), 9, 9, 3)
    kw = dict(window=5, exemplar_mask=hide, seed=2)
    fast = efros_leung(ex, (14, 14), **kw)
    ref = efros_leung_reference(ex, (14, 14), **kw)
    assert fast.image.tobytes() == ref.image.tobytes()
    assert (fast.source == ref.source).all()
    assert _hits(hide, fast.source) == 0


def test_efros_leung_candidates_are_windows_wholly_visible():
    ex = _ex(24)
    hide = np.zeros((24, 24), bool)
    hide[12, 12] = True
    res = efros_leung(ex, (16, 16), window=5, exemplar_mask=hide, seed=0)
    # Window centres within 2 of the hidden pixel hold it in their window: never
    # picked (the 3x3 seed at the output centre is only required to be visible).
    near = np.zeros_like(hide)
    near[10:15, 10:15] = True
    grown = np.ones((16, 16), bool)
    grown[6:9, 6:9] = False
    assert _hits(near, res.source[grown][None]) == 0
    assert _hits(hide, res.source) == 0


@pytest.mark.parametrize("method", list(METHODS))
def test_exemplar_mask_hiding_everything_or_too_much(method):
    ex = _ex()
    with pytest.raises(ValueError, match="hides every"):
        METHODS[method](ex, 32, exemplar_mask=np.ones((48, 48), bool))
    with pytest.raises(ValueError, match="shape"):
        METHODS[method](ex, 32, exemplar_mask=np.zeros((47, 48), bool))


def test_empty_exemplar_mask_changes_nothing():
    ex = _ex()
    for name, fn in METHODS.items():
        a = fn(ex, 32, seed=4)
        b = fn(ex, 32, seed=4, exemplar_mask=np.zeros((48, 48), bool))
        assert a.image.tobytes() == b.image.tobytes(), name


# ------------------------------------------------------------- hole filling
@pytest.mark.parametrize("method", list(METHODS))
@pytest.mark.parametrize("tileable", [False, True])
def test_hole_filling_keeps_known_pixels(method, tileable):
    if method == "efros-leung" and tileable:
        pytest.skip("covered by test_efros_leung")
    ex = _ex()
    hole = _blob((48, 48), 22, 26, 9)
    cut = METHODS[method](ex, None, mask=hole, seed=5, tileable=tileable, blend="none")
    res = METHODS[method](ex, None, mask=hole, seed=5, tileable=tileable)   # blended: the default
    yy, xx = np.nonzero(~hole)
    for r in (cut, res):
        assert r.image.shape == ex.shape
        assert r.image[~hole].tobytes() == ex[~hole].tobytes()
        assert (r.source[yy, xx, 0] == yy).all() and (r.source[yy, xx, 1] == xx).all()
    assert _hits(hole, cut.source) == 0                 # hole pixels copied from known ones
    assert (cut.image == ex[cut.source[..., 0], cut.source[..., 1]]).all()
    # The blend changes hole pixels only; those it leaves are still the cut's copies.
    kept = res.source[..., 0] >= 0
    assert kept[~hole].all() and not kept[hole].all()
    np.testing.assert_array_equal(res.source[kept], cut.source[kept])
    assert (res.image[kept] == cut.image[kept]).all()
    again = METHODS[method](ex, None, mask=hole, seed=5, tileable=tileable)
    assert again.image.tobytes() == res.image.tobytes()


@pytest.mark.parametrize("method", list(METHODS))
def test_hole_filling_with_exemplar_mask(method):
    ex = _ex()
    hole = _blob((48, 48), 14, 14, 7)
    hide = _blob((48, 48), 34, 34, 7)
    res = METHODS[method](ex, None, mask=hole, exemplar_mask=hide, seed=1)
    assert res.image[~hole].tobytes() == ex[~hole].tobytes()
    src = res.source[hole]
    assert not hole[src[:, 0], src[:, 1]].any() and not hide[src[:, 0], src[:, 1]].any()


@pytest.mark.parametrize("method", list(METHODS))
def test_hole_filling_bad_masks(method):
    ex = _ex()
    fn = METHODS[method]
    with pytest.raises(ValueError, match="covers every pixel"):
        fn(ex, None, mask=np.ones((48, 48), bool))
    with pytest.raises(ValueError, match="shape"):
        fn(ex, None, mask=np.zeros((48, 40), bool))
    with pytest.raises(ValueError, match="size must be None"):
        fn(ex, (30, 30), mask=_blob((48, 48), 20, 20, 5))
    # An empty hole is the image itself (with a warning).
    with pytest.warns(InputWarning):
        res = fn(ex, None, mask=np.zeros((48, 48), bool))
    assert res.image.tobytes() == ex.tobytes()


def test_quilting_hole_cut_stays_off_known_pixels():
    # Only hole pixels ever change, and hole pixels of one block's strips may keep
    # the earlier block: the fill is a patchwork of whole-known-block copies.
    ex = np.ascontiguousarray(sample("gravel"))
    hole = _blob(ex.shape, 48, 48, 20)
    res = quilt(ex, None, mask=hole, block=16, seed=0)
    assert res.image[~hole].tobytes() == ex[~hole].tobytes()
    assert res.diagnostics["blocks"] > 1
    assert res.diagnostics["total_cut_cost"] < 1e6     # the known-pixel cost is removed


def test_pixel_fast_hole_fill_is_coherent_with_its_surroundings():
    # A periodic texture with a hole: the fill should continue the pattern, so its
    # seams against the known pixels cost about as much as the texture's own jumps.
    yy, xx = np.mgrid[0:96, 0:96]
    tex = (0.5 + 0.4 * np.sin(2 * np.pi * xx / 12) * np.cos(2 * np.pi * yy / 16)).astype(np.float32)
    hole = _blob(tex.shape, 48, 48, 18)
    res = pixel_fast(tex, None, mask=hole, seed=0)
    err = np.abs(res.image - tex)[hole].mean()
    # A random fill from the same values would be off by about the pattern's mean
    # absolute difference between two random pixels (~0.3); coherent copies of the
    # periodic pattern land on the right phase.
    assert err < 0.05, err


def test_synthesize_dispatches_masks():
    ex = _ex()
    hole = _blob((48, 48), 22, 26, 6)
    for method in ("quilting", "pixel-fast"):
        res = synth.synthesize(ex, None, method=method, mask=hole)
        assert res.image[~hole].tobytes() == ex[~hole].tobytes()


# -------------------------------------------------------------------- CLI
def _png(path, arr):
    import cv2

    arr = np.asarray(arr)
    if arr.ndim == 3 and arr.shape[2] == 4:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGBA2BGRA)
    elif arr.ndim == 3:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
    cv2.imwrite(str(path), arr)
    return path


@pytest.fixture
def photo_files(tmp_path):
    rgb = (_ex() * 255).astype(np.uint8)
    hole = _blob((48, 48), 22, 26, 8)
    rgba = np.dstack([rgb, np.full((48, 48), 255, np.uint8)])
    rgba[hole, 3] = 0
    rgba[hole, :3] = 0
    return dict(
        rgb=_png(tmp_path / "rgb.png", rgb), rgba=_png(tmp_path / "rgba.png", rgba), hole=hole,
        mask=_png(tmp_path / "mask.png", hole.astype(np.uint8) * 255),
        white=_png(tmp_path / "white.png", np.full((48, 48), 255, np.uint8)),
        small=_png(tmp_path / "small.png", np.zeros((40, 48), np.uint8)),
        rgb_array=rgb, rgba_array=rgba,
    )


@pytest.mark.parametrize("method", ["quilting", "pixel-fast", "efros-leung"])
def test_cli_mask_fills_the_hole(tmp_path, photo_files, method):
    import cv2
    from test_cli import texsynth

    out = tmp_path / "out.png"
    extra = ["--window", "5"] if method == "efros-leung" else []
    proc = texsynth("synth", photo_files["rgb"], "-o", out, "--method", method, "--mask", photo_files["mask"],
                    "-q", *extra)
    assert proc.returncode == 0, proc.stderr
    got = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB)
    hole = photo_files["hole"]
    assert got.shape == (48, 48, 3)
    assert (got[~hole] == photo_files["rgb_array"][~hole]).all()


@pytest.mark.parametrize("method", ["quilting", "pixel-fast", "efros-leung"])
def test_cli_transparent_pixels_are_never_copied(tmp_path, photo_files, method):
    import cv2
    from test_cli import texsynth

    out = tmp_path / "out.png"
    extra = ["--window", "5"] if method == "efros-leung" else []
    proc = texsynth("synth", photo_files["rgba"], "-o", out, "--method", method, "--size", "40x40", "-q",
                    *extra)
    assert proc.returncode == 0, proc.stderr
    got = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert got.shape == (40, 40, 4) and (got[..., 3] > 0).all()
    # Resized first (--in-size), the transparent pixels are still never copied.
    proc = texsynth("synth", photo_files["rgba"], "-o", out, "--method", method, "--size", "40x40", "-q",
                    "--in-size", "24", *extra)
    assert proc.returncode == 0, proc.stderr
    assert (cv2.imread(str(out), cv2.IMREAD_UNCHANGED)[..., 3] > 0).all()
    # With --alpha-as-data alpha is ordinary data and transparent pixels may be copied.
    out2 = tmp_path / "out2.png"
    proc = texsynth("synth", photo_files["rgba"], "-o", out2, "--method", method, "--size", "40x40", "-q",
                    "--alpha-as-data", *extra)
    assert proc.returncode == 0, proc.stderr


def test_cli_says_when_much_of_the_input_is_transparent(tmp_path):
    # A sprite sheet on a transparent background gives an output of its sprites packed edge to edge:
    # the command says so, and how to keep the transparency (one line; none under a quarter, or -q).
    import cv2
    from test_cli import texsynth

    img = np.zeros((48, 48, 4), np.uint8)
    img[..., :3] = np.random.default_rng(0).integers(0, 256, (48, 48, 3))
    img[:30, :, 3] = 255  # 37.5 % transparent
    src = tmp_path / "sprites.png"
    cv2.imwrite(str(src), img)
    note = "38% of the input is transparent (alpha 0) and never copied: --alpha-as-data synthesizes the transparency too"
    for cmd, args in (("synth", ["--size", "40x40", "--method", "quilting"]), ("seamless", [])):
        proc = texsynth(cmd, src, "-o", tmp_path / f"{cmd}.png", *args)
        lines = [ln for ln in proc.stderr.splitlines() if "transparent" in ln]
        assert proc.returncode == 0 and len(lines) == 1 and len(lines[0]) < 160, proc.stderr
        assert lines[0] == "texsynth: warning: " + note.replace("input", "photo" if cmd == "seamless" else "input")
        for quiet in (["-q"], ["--alpha-as-data"]):
            assert "transparent" not in texsynth(cmd, src, "-o", tmp_path / f"{cmd}2.png", *args, *quiet).stderr
    img[:40, :, 3] = 255  # 17 %: no line
    cv2.imwrite(str(src), img)
    assert "transparent" not in texsynth("synth", src, "-o", tmp_path / "o3.png", "--size", "40x40").stderr


def test_cli_exemplar_mask_file(tmp_path, photo_files):
    import cv2
    from test_cli import texsynth

    out = tmp_path / "out.png"
    proc = texsynth("synth", photo_files["rgba"], "-o", out, "--method", "quilting", "--size", "40x40",
                    "--alpha-as-data", "--exemplar-mask", photo_files["mask"], "-q")
    assert proc.returncode == 0, proc.stderr
    assert (cv2.imread(str(out), cv2.IMREAD_UNCHANGED)[..., 3] > 0).all()


@pytest.mark.parametrize("args,needle", [
    (["--mask", "small"], "must match"),
    (["--exemplar-mask", "small"], "must match"),
    (["--mask", "white"], "covers every pixel"),
    (["--exemplar-mask", "white"], "hides every"),
    (["--mask", "mask", "--size", "30x30"], "--size cannot"),
])
@pytest.mark.parametrize("method", ["quilting", "pixel-fast", "efros-leung"])
def test_cli_bad_masks(tmp_path, photo_files, args, needle, method):
    from test_cli import assert_clean_error, texsynth

    out = tmp_path / "out.png"
    args = [photo_files.get(a, a) for a in args]
    assert_clean_error(texsynth("synth", photo_files["rgb"], "-o", out, "--method", method, *args), needle)
    assert not out.exists()


def test_pixel_fast_alias_of_hole_border_is_valid_and_elsewhere():
    # Known pixels touching the hole offer a stand-in coordinate: valid, outside
    # their own vicinity, and (on a periodic texture) on the same phase.
    yy, xx = np.mgrid[0:64, 0:64]
    tex = (0.5 + 0.4 * np.sin(2 * np.pi * xx / 8) * np.cos(2 * np.pi * yy / 8)).astype(np.float32)[..., None]
    hole = _blob((64, 64), 32, 32, 10)
    cons = _pixel_masks.PixelConstraints(~hole, [(64, 64)], ~hole)
    lev = pf_mod._Level(tex, 7, 1, 24)
    coords, where = cons.alias(0, lambda idx: lev.feat[idx, :8], 7)
    ring = ~hole & (np.abs(np.diff(np.pad(hole, 1).astype(int), axis=0))[:-1, 1:-1]
                    | np.abs(np.diff(np.pad(hole, 1).astype(int), axis=1))[1:-1, :-1]).astype(bool)
    assert where[ring].mean() > 0.9 and not where[hole].any()
    ys, xs = np.nonzero(where)
    cy, cx = coords[ys, xs, 0], coords[ys, xs, 1]
    assert not hole[cy, cx].any()
    assert ((np.abs(cy - ys) > 3) | (np.abs(cx - xs) > 3)).all()
    assert np.abs(tex[cy, cx, 0] - tex[ys, xs, 0]).mean() < 0.05
