"""Efros-Leung pixel synthesis: the batched fast path against the one-pixel-at-a-time
reference (bit for bit), provenance, determinism, hole filling, tileable wrap-around,
degenerate input and parameter checking."""
from __future__ import annotations

import importlib
import json

import numpy as np
import pytest

import synth
from conftest import sample, shared_texture
from synth.methods.efros_leung.core import efros_leung, efros_leung_reference
from texcore import blas
from texcore.params import ClampWarning, InputWarning

# The implementation module, reached by its own name.
el_mod = importlib.import_module("synth.methods.efros_leung.core")


# The detectors are off in this module (tests/conftest.py); the tests of the flags turn them on.
pytestmark = pytest.mark.usefixtures("no_detector")


def crop(img, n):
    return np.ascontiguousarray(img[:n, :n])


GRAY = crop(sample("gravel"), 20)
RGB = crop(sample("pebbles"), 20)
_rng = np.random.default_rng(7)
RGBA = np.concatenate([RGB, _rng.random((20, 20, 1), dtype=np.float32)], axis=2)


def same(a, b):
    assert a.image.dtype == b.image.dtype and a.image.shape == b.image.shape
    assert a.image.tobytes() == b.image.tobytes()
    np.testing.assert_array_equal(a.source, b.source)
    common = ("relaxations", "max_err_threshold", "mean_error", "passes", "pixels_synthesized")
    assert {k: a.diagnostics[k] for k in common} == {k: b.diagnostics[k] for k in common}


def provenance_holds(res, ex):
    img = res.image.reshape(*res.image.shape[:2], -1)
    ex = ex.reshape(*ex.shape[:2], -1)
    src = res.source
    assert src.dtype == np.int32 and (src >= 0).all()
    assert img.tobytes() == np.ascontiguousarray(ex[src[..., 0], src[..., 1]]).tobytes()


# ------------------------------------------------------------ fast == reference
CASES = {
    "gray": (GRAY, (14, 17), dict(window=5)),
    "rgb": (RGB, (15, 13), dict(window=5, seed=3)),
    "rgb-window7-sigma": (RGB, (12, 12), dict(window=7, sigma=2.5, err_threshold=0.3)),
    "rgba": (RGBA, (12, 14), dict(window=5, seed=1)),
    "tileable": (RGB, (13, 16), dict(window=5, tileable=True, seed=2)),
    "tileable-smaller-than-window": (GRAY, (4, 6), dict(window=7, tileable=True)),
    "exemplar-tileable": (GRAY, (14, 14), dict(window=5, exemplar_tileable=True, seed=4)),
    "window-as-large-as-exemplar": (crop(RGB, 7), (9, 9), dict(window=7)),
    "window-1": (GRAY, (6, 7), dict(window=1)),
    "default-window": (crop(sample("pebbles"), 24), (12, 12), dict(seed=5)),
    "relaxations": (_rng.random((12, 12), dtype=np.float32), (10, 10),
                    dict(window=3, max_err_threshold=1e-3, seed=6)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_fast_path_matches_reference_bit_for_bit(case):
    ex, size, kw = CASES[case]
    fast = efros_leung(ex, size, **kw)
    ref = efros_leung_reference(ex, size, **kw)
    same(fast, ref)
    provenance_holds(fast, ex)
    if case == "relaxations":
        assert fast.diagnostics["relaxations"] > 0
        assert fast.diagnostics["max_err_threshold"] > 1e-3


@pytest.mark.parametrize("kw", [dict(), dict(tileable=True), dict(exemplar_tileable=True)])
def test_hole_filling_matches_reference(kw):
    img = crop(sample("pebbles"), 24)
    mask = np.zeros((24, 24), bool)
    mask[7:15, 9:18] = True
    mask[19:23, 2:5] = True
    fast = efros_leung(img, None, window=5, mask=mask, seed=1, **kw)
    ref = efros_leung_reference(img, None, window=5, mask=mask, seed=1, **kw)
    same(fast, ref)


def test_batches_really_hold_many_pixels():
    # The equality tests only mean something if the fast path batches.
    res = efros_leung(RGB, (20, 20), window=5)
    assert res.diagnostics["mean_batch"] > 2
    assert res.diagnostics["batches"] < res.diagnostics["pixels_synthesized"]


def test_exact_distances_do_not_depend_on_the_other_rows():
    rng = np.random.default_rng(0)
    L, C, K = 49, 3, 300
    tmpl = rng.random((K, L, C), dtype=np.float32)
    weight = rng.random((K, L)) * (rng.random((K, L)) < 0.6)
    wc = np.cumsum(weight, axis=1)[:, -1] * C
    patches = rng.random((K, L, C), dtype=np.float32)
    full = el_mod._exact_distances(tmpl, weight, wc, patches)
    for rows in (np.arange(1), np.arange(0, K, 7), rng.permutation(K)[:31]):
        part = el_mod._exact_distances(tmpl[rows], weight[rows], wc[rows], patches[rows])
        assert part.tobytes() == full[rows].tobytes()
    # The reference's broadcast form (one template against many windows).
    one = el_mod._exact_distances(tmpl[:1], weight[:1], wc[:1], patches)
    pairs = el_mod._exact_distances(np.repeat(tmpl[:1], K, 0), np.repeat(weight[:1], K, 0),
                                    np.repeat(wc[:1], K, 0), patches)
    assert one.tobytes() == pairs.tobytes()


def test_equal_windows_are_measured_once_with_the_same_bytes():
    # A flat region ties every window: its equal windows are measured once per pixel (the
    # shortlist is then the exemplar); the choice among them is the reference's, bit for bit.
    ex = RGB.copy()
    ex[:, : ex.shape[1] // 2 + 3] = 0.5
    ids = el_mod._equal_windows(np.ascontiguousarray(
        np.lib.stride_tricks.sliding_window_view(ex, (5, 5), axis=(0, 1)).transpose(0, 1, 3, 4, 2)
        .reshape(-1, 25, 3)))
    assert (ids < np.arange(ids.size)).sum() > ids.size // 4  # many windows equal an earlier one
    for kw in (dict(window=5, seed=1), dict(window=5, seed=2, tileable=True)):
        fast = efros_leung(ex, (14, 15), **kw)
        same(fast, efros_leung_reference(ex, (14, 15), **kw))
        assert fast.diagnostics["mean_shortlist"] > el_mod._DEDUPE
    mask = np.zeros(ex.shape[:2], bool)
    mask[5:12, 3:14] = True
    same(efros_leung(ex, None, window=5, mask=mask, seed=3), efros_leung_reference(ex, None, window=5, mask=mask, seed=3))


def test_equal_windows_survive_a_hash_collision(monkeypatch):
    rng = np.random.default_rng(0)
    patches = rng.random((6, 4, 1), dtype=np.float32)
    patches[3] = patches[1]
    assert el_mod._equal_windows(patches).tolist() == [0, 1, 2, 1, 4, 5]
    # Every hash equal: no window is taken for another it differs from (each keeps its own).
    monkeypatch.setattr(el_mod, "row_hash", lambda rows: np.zeros(len(rows), np.uint64))
    assert el_mod._equal_windows(patches).tolist() == [0, 1, 2, 3, 4, 5]


def test_screening_bound_keeps_every_candidate():
    # A periodic exemplar plus noise far below float32's resolution of the
    # expanded SSD: many windows tie within the matrix product's rounding error.
    # (With the error bound set to 0 this case gives a different result.)
    rng = np.random.default_rng(3)
    base = np.tile(rng.random((4, 4, 3)), (5, 5, 1))[:18, :18]
    ex = np.clip(base + 3e-5 * rng.standard_normal(base.shape), 0, 1).astype(np.float32)
    kw = dict(window=5, err_threshold=0.05, seed=2)
    fast = efros_leung(ex, (14, 14), **kw)
    same(fast, efros_leung_reference(ex, (14, 14), **kw))
    assert fast.diagnostics["mean_shortlist"] > 2


# -------------------------------------------------------------- basic properties
def test_constant_exemplar_gives_constant_output():
    ex = np.full((10, 10, 3), 0.3, np.float32)
    res = efros_leung(ex, (16, 12), window=5)
    assert (res.image == np.float32(0.3)).all()
    provenance_holds(res, ex)
    assert res.diagnostics["mean_error"] == 0.0


@pytest.mark.parametrize("kw", [dict(), dict(tileable=True), dict(exemplar_tileable=True)])
def test_every_pixel_comes_from_its_source(kw):
    res = efros_leung(RGBA, (18, 15), window=5, **kw)
    assert res.image.shape == (18, 15, 4)
    provenance_holds(res, RGBA)


def test_grayscale_in_grayscale_out_and_channel_axis():
    res = efros_leung(GRAY, 10, window=5)
    assert res.image.shape == (10, 10) and res.image.dtype == np.float32
    provenance_holds(res, GRAY)
    chw = np.moveaxis(RGB, -1, 0)
    a = efros_leung(chw, 10, window=5, channel_axis=0)
    b = efros_leung(RGB, 10, window=5)
    assert a.image.shape == (3, 10, 10)  # the caller's channel axis comes back
    assert np.moveaxis(a.image, 0, -1).tobytes() == b.image.tobytes()


def test_same_seed_same_bytes_different_seed_differs():
    a = efros_leung(RGB, 16, window=5, seed=11)
    b = efros_leung(RGB, 16, window=5, seed=11)
    c = efros_leung(RGB, 16, window=5, seed=12)
    assert a.image.tobytes() == b.image.tobytes()
    assert a.image.tobytes() != c.image.tobytes()
    g1 = efros_leung(RGB, 16, window=5, seed=np.random.default_rng(11))
    g2 = efros_leung_reference(RGB, 16, window=5, seed=np.random.default_rng(11))
    assert g1.image.tobytes() == g2.image.tobytes()


def test_result_fields_and_json():
    res = efros_leung(RGB, (12, 16), window=5, seed=2)
    assert res.method == "efros-leung"
    d = res.diagnostics
    for key in ("relaxations", "max_err_threshold", "mean_error", "passes",
                "pixels_synthesized", "batches"):
        assert key in d
    assert d["pixels_synthesized"] == 12 * 16 - 9
    assert d["max_err_threshold"] == pytest.approx(0.3)
    assert res.params["window"] == 5 and res.params["sigma"] == pytest.approx(5 / 6.4)
    json.dumps(res.params)
    json.dumps(res.diagnostics)
    assert res.seam_cost.shape == (12, 16, 2)
    assert res.flags == {} and res.diagnostics["detect_seconds"] == 0.0  # detectors off here


def test_detector_flags_are_set():
    with synth.detect.detectors(True):
        res = efros_leung(RGB, 12, window=5)
    assert set(res.flags) >= {"garbage", "seams", "verbatim", "repetition"}


def test_dispatcher_and_progress():
    res = synth.synthesize(RGB, 10, method="efros-leung", window=5, progress=True)
    assert res.method == "efros-leung"
    ref = efros_leung_reference(RGB, 10, window=5, progress=True)
    assert res.image.tobytes() == ref.image.tobytes()


# ------------------------------------------------------------------ hole filling
def test_hole_filling_keeps_known_pixels():
    img = crop(sample("pebbles"), 32)
    mask = np.zeros((32, 32), bool)
    mask[10:20, 12:25] = True
    res = efros_leung(img, (32, 32), window=7, mask=mask, seed=3, blend="none")
    known = ~mask
    assert res.image[known].tobytes() == img[known].tobytes()
    yy, xx = np.nonzero(known)
    np.testing.assert_array_equal(res.source[yy, xx], np.stack([yy, xx], 1))
    # every filled pixel comes from a known pixel
    src = res.source[mask]
    assert known[src[:, 0], src[:, 1]].all()
    provenance_holds(res, img)
    assert res.diagnostics["pixels_synthesized"] == mask.sum()


def test_hole_filling_edge_cases():
    img = crop(sample("pebbles"), 16)
    with pytest.warns(InputWarning, match="mask selects no pixel"):
        none = efros_leung(img, None, window=5, mask=np.zeros((16, 16), bool))
    assert none.image.tobytes() == img.tobytes()
    with pytest.raises(ValueError, match="covers every pixel"):
        efros_leung(img, None, window=5, mask=np.ones((16, 16), bool))
    holes = np.zeros((16, 16), bool)
    holes[::4, ::4] = True      # no 9x9 window avoids every hole
    with pytest.raises(ValueError, match="no candidate window"):
        efros_leung(img, None, window=9, mask=holes)
    with pytest.raises(ValueError, match="mask must have"):
        efros_leung(img, None, window=5, mask=np.zeros((15, 16), bool))
    with pytest.raises(ValueError, match="size must be None"):
        efros_leung(img, (20, 20), window=5, mask=holes)


# -------------------------------------------------------------------- tileable
def _line_jumps(img, axis):
    d = np.diff(img, axis=axis) ** 2
    other = tuple(i for i in range(img.ndim) if i != axis)
    interior = d.mean(axis=other)
    wrap = ((np.take(img, 0, axis=axis) - np.take(img, -1, axis=axis)) ** 2).mean()
    return wrap, np.percentile(interior, 95)


@pytest.mark.parametrize("name", ["sky", "pool"])
def test_tileable_wrap_seam_looks_like_an_interior_line(name):
    ex = shared_texture(name, crop=32)
    res = efros_leung(ex, 32, window=7, tileable=True, seed=0)
    for axis in (0, 1):
        wrap, p95 = _line_jumps(res.image, axis)
        assert wrap <= p95, (axis, wrap, p95)


# ------------------------------------------------------------- degenerate input
def test_a_run_of_minutes_says_so_before_it_starts(monkeypatch):
    # Every pixel meets every window: 512 px to 1024 is some 20 minutes, which a user should hear
    # of first (pytest makes the warning an error: the small run below raises none).
    h, w = RGB.shape[:2]
    efros_leung(RGB, 16, window=5)
    monkeypatch.setattr(el_mod, "_LONG_RUN", 0.0)
    # The pixels to fill are all but the 3x3 seed; the windows all 5x5 ones inside the exemplar.
    with pytest.warns(InputWarning, match=f"compares {16 * 16 - 9} pixels with {(h - 4) * (w - 4)} windows each "
                      r"\(about 0 min on 2 cores\): try method='pixel-fast'"):
        efros_leung(RGB, 16, window=5)


def test_one_pixel_exemplar():
    ex = np.full((1, 1, 3), 0.7, np.float32)
    with pytest.warns(InputWarning, match="1x1"):
        res = efros_leung(ex, (5, 4), window=1)
    assert (res.image == np.float32(0.7)).all() and (res.source == 0).all()
    with pytest.warns(InputWarning, match="1x1"):
        res = efros_leung(ex, (5, 4), window=3, exemplar_tileable=True)
    assert (res.image == np.float32(0.7)).all()
    with pytest.warns(ClampWarning, match="window=11 is larger than the 1x1 exemplar"), \
            pytest.warns(InputWarning):
        res = efros_leung(ex, 4)
    assert res.params["window"] == 1 and (res.image == np.float32(0.7)).all()


def test_tiny_outputs():
    assert efros_leung(RGB, 1, window=5).image.shape == (1, 1, 3)
    res = efros_leung(RGB, (2, 7), window=5)
    provenance_holds(res, RGB)


def test_window_as_large_as_exemplar_has_one_candidate():
    ex = crop(RGB, 7)
    res = efros_leung(ex, (8, 8), window=7)
    assert res.diagnostics["candidate_windows"] == 1
    grown = np.ones((8, 8), bool)
    grown[2:5, 2:5] = False   # the seed
    assert (res.source[grown] == 3).all()


# ------------------------------------------------------------------ bad params
@pytest.mark.parametrize("kw, match", [
    (dict(window=4), "odd"),
    (dict(window=0), "odd"),
    (dict(window=5.0), "odd int"),
    (dict(err_threshold=-0.1), "err_threshold"),
    (dict(err_threshold=float("nan")), "err_threshold"),
    (dict(max_err_threshold=0.0), "max_err_threshold"),
    (dict(max_err_threshold=float("inf")), "max_err_threshold"),
    (dict(sigma=0.0), "sigma"),
    (dict(sigma=-1.0), "sigma"),
    (dict(seed=-1), "seed"),
])
def test_invalid_parameters(kw, match):
    with pytest.raises(ValueError, match=match):
        efros_leung(RGB, 8, **{"window": 5, **kw})
    with pytest.raises(ValueError, match=match):
        efros_leung_reference(RGB, 8, **{"window": 5, **kw})


@pytest.mark.parametrize("size", [0, (0, 5), (5, -1), -3, (2, 2, 2), 2.5, "8x8"])
def test_invalid_sizes(size):
    with pytest.raises(ValueError, match="size"):
        efros_leung(RGB, size, window=5)


def test_non_finite_input():
    bad = RGB.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        efros_leung(bad, 8, window=5)
    bad[3, 4, 1] = np.inf
    with pytest.raises(ValueError, match="NaN or infinity"):
        efros_leung(bad, 8, window=5)
    mask = np.zeros((20, 20))
    mask[2, 2] = np.nan
    with pytest.raises(ValueError, match="mask"):
        efros_leung(RGB, None, window=5, mask=mask)


@pytest.mark.parametrize("case", ["rgb", "tileable", "relaxations"])
def test_fast_path_split_over_threads_matches_reference(case, monkeypatch):
    # Small cases stay on one thread; force the split of the windows into
    # column blocks (three, unevenly sized) that large exemplars get.
    monkeypatch.setattr(el_mod, "_SPLIT_MIN", 0)
    monkeypatch.setattr(blas, "_THREADS", None)  # restored after the test
    blas.set_threads(3)
    ex, size, kw = CASES[case]
    same(efros_leung(ex, size, **kw), efros_leung_reference(ex, size, **kw))


@pytest.mark.parametrize("tileable", [False, True])
def test_templates_match_a_naive_gather(tileable):
    # _templates is shared by both implementations, so check it on its own.
    from synth._method import make_job
    from synth.spec import EFROS_LEUNG

    st = el_mod._prepare(make_job(EFROS_LEUNG, RGB, (9, 11), tileable=tileable, params=dict(window=5)))
    rng = np.random.default_rng(0)
    st.canvas[st.inner] = rng.random((9, 11, 3), dtype=np.float32)
    st.filled[st.inner] = rng.random((9, 11)) < 0.5
    ys, xs = np.array([0, 4, 8, 2]), np.array([0, 5, 10, 9])
    tmpl, weight, wc = el_mod._templates(st, ys, xs)
    canvas, filled = st.canvas[st.inner], st.filled[st.inner]
    for i, (y, x) in enumerate(zip(ys, xs)):
        for k, (dy, dx) in enumerate(np.ndindex(5, 5)):
            yy, xx = y + dy - 2, x + dx - 2
            if tileable:
                yy, xx = yy % 9, xx % 11
            inside = 0 <= yy < 9 and 0 <= xx < 11
            known = inside and filled[yy, xx]
            assert weight[i, k] == (st.g[k] if known else 0.0)
            if known:
                assert (tmpl[i, k] == canvas[yy, xx]).all()
    assert np.allclose(wc, weight.sum(axis=1) * 3)


# ------------------------------------------------- two-stage screening (window >= 9)
TWO_STAGE_CASES = {
    "rgb-w9": (crop(sample("pebbles"), 24), (14, 13), dict(window=9, seed=1)),
    "gray-w11": (crop(sample("gravel"), 26), (13, 12), dict(window=11, seed=2)),
    "rgba-w9-loose": (np.concatenate([crop(sample("pebbles"), 22), _rng.random(
        (22, 22, 1), dtype=np.float32)], axis=2), (12, 12),
        dict(window=9, err_threshold=0.5, seed=3)),
    "tileable-w9": (crop(sample("pebbles"), 20), (12, 14), dict(window=9, tileable=True)),
    "exemplar-tileable-w11": (crop(sample("grass"), 14), (12, 12),
                              dict(window=11, exemplar_tileable=True, seed=4)),
    "noise-w9": (_rng.random((20, 20, 3), dtype=np.float32), (11, 11), dict(window=9)),
    "relaxations-w9": (_rng.random((18, 18), dtype=np.float32), (10, 10),
                       dict(window=9, max_err_threshold=1e-3, seed=6)),
}


@pytest.mark.parametrize("case", list(TWO_STAGE_CASES))
def test_two_stage_screening_matches_reference(case):
    # Windows >= _CORE_MIN are screened by a lower bound over the central
    # (window - 4)^2 positions, then a full product on the survivors only.
    ex, size, kw = TWO_STAGE_CASES[case]
    assert kw["window"] >= el_mod._CORE_MIN
    fast = efros_leung(ex, size, **kw)
    ref = efros_leung_reference(ex, size, **kw)
    same(fast, ref)
    provenance_holds(fast, ex)
    if case.startswith("relaxations"):
        assert fast.diagnostics["relaxations"] > 0


@pytest.mark.parametrize("case", ["rgb", "rgba", "tileable", "exemplar-tileable",
                                  "window-1", "relaxations", "rgb-window7-sigma"])
def test_two_stage_screening_forced_on_small_windows(case, monkeypatch):
    # With a tiny core (even none: window <= 3) the lower bound is weak or 0 and
    # many or all windows survive; the result must not change.
    monkeypatch.setattr(el_mod, "_CORE_MIN", 1)
    ex, size, kw = CASES[case]
    same(efros_leung(ex, size, **kw), efros_leung_reference(ex, size, **kw))


def test_two_stage_screening_on_near_ties_and_holes(monkeypatch):
    # Near-ties below float32's resolution (as in the one-stage bound test) and
    # hole filling, with the two stages forced.
    monkeypatch.setattr(el_mod, "_CORE_MIN", 1)
    rng = np.random.default_rng(3)
    base = np.tile(rng.random((4, 4, 3)), (5, 5, 1))[:18, :18]
    ex = np.clip(base + 3e-5 * rng.standard_normal(base.shape), 0, 1).astype(np.float32)
    kw = dict(window=7, err_threshold=0.05, seed=2)
    same(efros_leung(ex, (14, 14), **kw), efros_leung_reference(ex, (14, 14), **kw))
    img = crop(sample("pebbles"), 24)
    mask = np.zeros((24, 24), bool)
    mask[8:15, 9:17] = True
    kw = dict(window=9, mask=mask, seed=1)
    same(efros_leung(img, None, **kw), efros_leung_reference(img, None, **kw))


def test_one_stage_screening_still_matches_reference(monkeypatch):
    monkeypatch.setattr(el_mod, "_CORE_MIN", 10 ** 6)
    ex, size, kw = TWO_STAGE_CASES["rgb-w9"]
    same(efros_leung(ex, size, **kw), efros_leung_reference(ex, size, **kw))


@pytest.mark.parametrize("case", ["rgb-w9", "tileable-w9"])
def test_two_stage_screening_split_over_threads(case, monkeypatch):
    monkeypatch.setattr(el_mod, "_SPLIT_MIN", 0)
    monkeypatch.setattr(blas, "_THREADS", None)  # restored after the test
    blas.set_threads(3)
    ex, size, kw = TWO_STAGE_CASES[case]
    same(efros_leung(ex, size, **kw), efros_leung_reference(ex, size, **kw))
