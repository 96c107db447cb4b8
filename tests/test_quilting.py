"""Image quilting: DP cuts against brute force, consistent L / loop cuts, exact
provenance, determinism, tileable wrap-around, parameter checking."""
from __future__ import annotations

import contextlib
import itertools
import warnings

import numpy as np
import pytest
from scipy import ndimage

import synth
from conftest import copied_exactly, sample, shared_texture
from synth import quilt
from synth.methods.quilting.boundary_cut import boundary_mask, min_error_cut
from synth.steps.seams import seam_costs_from_source
from texcore.params import ClampWarning, InputWarning

rng = np.random.default_rng(1234)


# The detectors are off in this module (tests/conftest.py); the tests of the flags turn them on.
pytestmark = pytest.mark.usefixtures("no_detector")


# ------------------------------------------------------------------ brute force
def monotone_paths(rows, width):
    """Every 8-connected path with one pixel per row through a rows x width strip."""
    for first in range(width):
        for moves in itertools.product((-1, 0, 1), repeat=rows - 1):
            path = [first]
            for m in moves:
                path.append(path[-1] + m)
            if all(0 <= c < width for c in path):
                yield path


def test_min_error_cut_rejects_bad_input():
    with pytest.raises(ValueError):
        min_error_cut(np.zeros((0, 3)))
    with pytest.raises(ValueError):
        min_error_cut(np.zeros(5))


def brute_cut(e):
    return min(sum(e[r, c] for r, c in enumerate(p)) for p in monotone_paths(*e.shape))


@pytest.mark.parametrize("rows,width", [(1, 3), (4, 1), (5, 2), (6, 3), (7, 4)])
def test_vertical_cut_matches_brute_force(rows, width):
    for _ in range(5):
        e = rng.random((rows, width))
        path, cost = min_error_cut(e)
        assert cost == pytest.approx(brute_cut(e), abs=1e-12)
        assert np.all(np.abs(np.diff(path)) <= 1) and path.min() >= 0 and path.max() < width
        assert cost == pytest.approx(e[np.arange(rows), path].sum(), abs=1e-12)


@pytest.mark.parametrize("rows,width", [(5, 2), (6, 3)])
def test_horizontal_cut_matches_brute_force(rows, width):
    # A horizontal cut of a top strip (width x rows) is the vertical cut of its transpose;
    # boundary_mask with only a top strip must reach the same optimum.
    for _ in range(5):
        strip = rng.random((width, rows))
        n = rows
        e = np.zeros((n, n))
        e[:width] = strip
        _, cost = boundary_mask(e, top=width)
        assert cost == pytest.approx(brute_cut(strip.T), abs=1e-12)
        _, cost_b = boundary_mask(e[::-1], bottom=width)
        assert cost_b == pytest.approx(cost, abs=1e-12)


def brute_l_cut(e, wl, wt):
    """Optimum of the L-cut rule: a vertical cut from the bottom row to a diagonal
    meeting pixel (d, d) with x <= y in the corner rows, plus a horizontal cut from
    the right column to (d, d) with y <= x in the corner columns."""
    n = e.shape[0]
    best = np.inf
    for d in range(min(wl, wt)):
        vbest = np.inf
        for p in monotone_paths(n - d, wl):  # p[k] = column at row d + k
            if p[0] != d:
                continue
            if any(c > d + k for k, c in enumerate(p) if d + k < wt):
                continue
            vbest = min(vbest, sum(e[d + k, c] for k, c in enumerate(p)))
        hbest = np.inf
        for p in monotone_paths(n - d, wt):  # p[k] = row at column d + k
            if p[0] != d:
                continue
            if any(r > d + k for k, r in enumerate(p) if d + k < wl):
                continue
            hbest = min(hbest, sum(e[r, d + k] for k, r in enumerate(p)))
        best = min(best, vbest + hbest - e[d, d])
    return best


@pytest.mark.parametrize("n,wl,wt", [(5, 2, 2), (6, 3, 3), (6, 2, 3), (7, 3, 2)])
def test_l_cut_matches_brute_force(n, wl, wt):
    for _ in range(4):
        e = rng.random((n, n))
        _, cost = boundary_mask(e, left=wl, top=wt)
        assert cost == pytest.approx(brute_l_cut(e, wl, wt), abs=1e-12)


def assert_consistent(new, widths):
    n = new.shape[0]
    four = ndimage.generate_binary_structure(2, 1)
    lab, k = ndimage.label(new, four)
    assert k == 1, "the new region must be one 4-connected piece"
    # Pixels outside every strip are new.
    inner = np.ones_like(new)
    inner[:, : widths.get("left", 0)] = False
    inner[: widths.get("top", 0), :] = False
    if widths.get("right", 0):
        inner[:, n - widths["right"]:] = False
    if widths.get("bottom", 0):
        inner[n - widths["bottom"]:, :] = False
    assert new[inner].all()
    # Every old piece reaches an outer edge that has a strip.
    edge = np.zeros_like(new)
    if widths.get("left", 0):
        edge[:, 0] = True
    if widths.get("top", 0):
        edge[0, :] = True
    if widths.get("right", 0):
        edge[:, -1] = True
    if widths.get("bottom", 0):
        edge[-1, :] = True
    lab, k = ndimage.label(~new, four)
    for i in range(1, k + 1):
        assert (edge & (lab == i)).any(), "an old island inside the new block"
    # Old pixels only inside strips.
    assert not (~new & inner).any()


@pytest.mark.parametrize("widths", [
    dict(left=3, top=3), dict(left=2, top=4), dict(left=5, top=5),
    dict(left=3, top=3, right=3), dict(top=2, left=3, bottom=3),
    dict(left=3, right=2), dict(left=3, top=3, right=3, bottom=3),
    dict(left=2, top=3, right=4, bottom=2),
])
def test_multi_side_cuts_are_consistent(widths):
    n = 12
    for trial in range(30):
        e = rng.random((n, n)) ** 3
        if trial % 3 == 0:
            e[rng.random((n, n)) < 0.5] = 0.0  # ties
        new, cost = boundary_mask(e, **widths)
        assert_consistent(new, widths)
        assert cost >= 0
        assert new[n // 2, n // 2]


def test_random_side_combinations_are_consistent():
    n = 10
    local = np.random.default_rng(7)
    for trial in range(600):
        e = local.random((n, n)) ** 3
        if trial % 4 == 0:
            e[local.random((n, n)) < 0.5] = 0.0
        elif trial % 4 == 1:
            e[:] = 0.0
        w = local.integers(0, 5, 4) * (local.random(4) < 0.7)
        if w[0] + w[2] > n - 1 or w[1] + w[3] > n - 1:
            continue
        widths = {s: int(v) for s, v in zip(("left", "top", "right", "bottom"), w) if v}
        new, _ = boundary_mask(e, **widths)
        if widths:
            assert_consistent(new, widths)
        else:
            assert new.all()


def test_l_cut_old_region_hugs_corner():
    # Zero-cost channels along column 1 and row 1: both cuts follow them and meet
    # on the corner diagonal at (1, 1); the corner's outer pixels stay old.
    n, w = 10, 3
    e = np.ones((n, n))
    e[:, 1] = 0
    e[1, :] = 0
    new, cost = boundary_mask(e, left=w, top=w)
    assert cost == 0
    assert not new[0, 0] and not new[0, 5] and not new[5, 0] and new[1, 1] and new[5, 5]


# -------------------------------------------------------------------- synthesis
@pytest.mark.parametrize("tileable", [False, True])
def test_image_is_exemplar_at_source_and_seams_match(tileable):
    ex = sample("pebbles")
    res = quilt(ex, (70, 83), block=20, tileable=tileable, seed=3)
    assert res.image.shape == (70, 83, 3) and res.image.dtype == np.float32
    assert res.source.dtype == np.int32 and res.source.shape == (70, 83, 2)
    assert copied_exactly(res, ex)
    np.testing.assert_array_equal(
        res.seam_cost, seam_costs_from_source(res.source, ex, tileable=tileable))
    d = res.diagnostics
    assert d["blocks"] == d["grid"][0] * d["grid"][1]
    assert d["total_cut_cost"] >= 0 and d["mean_overlap_error"] >= 0
    assert res.method == "quilting"
    import json
    json.dumps(res.params), json.dumps(res.diagnostics)


def test_failure_flags_are_filled():
    with synth.detect.detectors(True):
        res = quilt(sample("pebbles"), 48, block=16)
    assert set(res.flags) >= {"garbage", "seams", "verbatim", "repetition"}


def test_grayscale_and_exemplar_tileable_and_dispatch():
    ex = sample("brick")
    assert ex.ndim == 2
    res = synth.synthesize(ex, 50, method="quilting", block=16, exemplar_tileable=True, seed=1)
    assert res.image.shape == (50, 50)
    assert copied_exactly(res, ex)
    np.testing.assert_array_equal(
        res.seam_cost, seam_costs_from_source(res.source, ex, exemplar_tileable=True))


def test_same_seed_same_bytes_other_seed_differs():
    ex = sample("pebbles")
    a = quilt(ex, 64, block=16, seed=7)
    b = quilt(ex, 64, block=16, seed=7)
    c = quilt(ex, 64, block=16, seed=8)
    assert a.image.tobytes() == b.image.tobytes()
    assert a.source.tobytes() == b.source.tobytes()
    assert a.image.tobytes() != c.image.tobytes()


def wrap_jumps(img):
    img = img.reshape(*img.shape[:2], -1).astype(np.float64)
    cols = ((img[:, 1:] - img[:, :-1]) ** 2).mean(axis=(0, 2))
    rows = ((img[1:] - img[:-1]) ** 2).mean(axis=(1, 2))
    wc = ((img[:, 0] - img[:, -1]) ** 2).mean()
    wr = ((img[0] - img[-1]) ** 2).mean()
    return wc, np.percentile(cols, 95), wr, np.percentile(rows, 95)


def wrap_ranks(img):
    """Fraction of interior columns (rows) whose jump is below the wrap-around one."""
    img = img.reshape(*img.shape[:2], -1).astype(np.float64)
    cols = ((img[:, 1:] - img[:, :-1]) ** 2).mean(axis=(0, 2))
    rows = ((img[1:] - img[:-1]) ** 2).mean(axis=(1, 2))
    wc = ((img[:, 0] - img[:, -1]) ** 2).mean()
    wr = ((img[0] - img[-1]) ** 2).mean()
    return (cols < wc).mean(), (rows < wr).mean()


@pytest.mark.parametrize("name", ["brick", "pink_marble", "rock"])
def test_tileable_wraps_like_an_interior_line(name):
    # The wrap-around border must look like any interior line: its mean squared
    # jump no larger than the 95th percentile of the interior ones. A truly
    # interior-like line exceeds that percentile 5% of the time by chance, so over
    # six seeds at most one may, and the wrap's rank must not be skewed high.
    ex = shared_texture(name, crop=96)
    ranks = []
    for seed in range(6):
        res = quilt(ex, (96, 112), block=24, tileable=True, seed=seed)
        assert copied_exactly(res, ex)
        ranks.append(wrap_ranks(res.image))
    ranks = np.array(ranks)
    assert (ranks > 0.95).sum(axis=0).max() <= 1, ranks
    assert np.median(ranks) < 0.8, ranks
    # Control: without tileable=True the wrap column is a visible seam.
    plain = np.array([wrap_ranks(quilt(ex, (96, 112), block=24, seed=s).image) for s in range(3)])
    assert plain[:, 0].mean() > 0.9


def test_tileable_wraps_on_bundled_sample():
    ex = sample("pebbles")
    res = quilt(ex, 90, block=18, tileable=True, seed=0)
    wc, pc, wr, pr = wrap_jumps(res.image)
    assert wc <= pc and wr <= pr
    # the wrap-around edges are scored like any other seam
    np.testing.assert_array_equal(
        res.seam_cost, seam_costs_from_source(res.source, ex, tileable=True))


def test_constant_exemplar():
    ex = np.full((16, 16, 3), 0.25, np.float32)
    res = quilt(ex, 40, block=8)
    assert np.all(res.image == np.float32(0.25))


# ------------------------------------------------------------------- degenerate
@pytest.mark.parametrize("shape", [(2, 2), (2, 2, 3), (3, 3), (2, 9)])
def test_tiny_exemplars(shape):
    ex = rng.random(shape).astype(np.float32)
    res = quilt(ex, (9, 7))
    assert res.image.shape[:2] == (9, 7)
    assert copied_exactly(res, ex)


def test_one_pixel_exemplar_is_a_clear_error():
    with pytest.raises(ValueError, match="at least 2x2"):
        quilt(np.zeros((1, 1), np.float32), 8)
    with pytest.raises(ValueError, match="at least 2x2"):
        quilt(np.zeros((1, 16, 3), np.float32), 8)


@pytest.mark.parametrize("size", [(1, 1), (3, 5), (20, 1)])
def test_output_smaller_than_a_block(size):
    ex = sample("pebbles")
    res = quilt(ex, size, block=32)
    assert res.image.shape[:2] == size
    assert copied_exactly(res, ex)


@pytest.mark.parametrize("kwargs,match", [
    (dict(block=1), "block"),
    (dict(block=0), "block"),
    (dict(block=8.0), "block"),
    (dict(block=True), "block"),
    (dict(block=8, overlap=8), "overlap"),
    (dict(block=8, overlap=0), "overlap"),
    (dict(block=8, overlap=-1), "overlap"),
    (dict(tolerance=float("nan")), "tolerance"),
    (dict(tolerance=-0.1), "tolerance"),
    (dict(tolerance=float("inf")), "tolerance"),
    (dict(seed=-1), "seed"),
])
def test_bad_parameters(kwargs, match):
    ex = sample("pebbles")
    with pytest.raises(ValueError, match=match):
        quilt(ex, 40, **kwargs)


def test_block_larger_than_the_exemplar_is_clamped_with_one_warning():
    from texcore.params import ClampWarning

    ex = sample("pebbles")
    with pytest.warns(ClampWarning, match=r"block=97 is larger than the 96x96 exemplar; using 96") as rec:
        res = quilt(ex, 40, block=97)
    assert len(rec) == 1
    assert res.params["block"] == 96
    assert res.diagnostics["clamped"] == {"block": {"requested": 97, "used": 96}}


@pytest.mark.parametrize("size", [0, (0, 4), (4, -1), (2.5, 3), "8x8"])
def test_bad_sizes(size):
    with pytest.raises(ValueError):
        quilt(sample("pebbles"), size)


def test_bad_images():
    ex = sample("pebbles").copy()
    ex[1, 1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        quilt(ex, 8)


def test_tileable_too_small_is_a_clear_error():
    with pytest.raises(ValueError, match="tileable"):
        quilt(sample("pebbles"), 12, block=16, tileable=True)
    with pytest.raises(ValueError, match="overlap"):
        quilt(sample("pebbles"), 40, block=16, overlap=10, tileable=True)


def test_memory_guard():
    with pytest.raises(ValueError, match="GiB"):
        quilt(sample("pebbles"), 30000)


@pytest.mark.parametrize("shape", [(1, 16), (16, 1), (3, 3, 3), (6, 6, 3)])
def test_degenerate_shapes_valid_or_clear_error(shape):
    ex = rng.random(shape).astype(np.float32)
    for kwargs in ({}, {"block": 6}, {"block": 19}, {"tileable": True}):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", ClampWarning)  # blocks larger than the exemplar
                res = quilt(ex, (12, 12), **kwargs)
        except ValueError as exc:
            assert str(exc)
            continue
        assert res.image.shape[:2] == (12, 12)
        assert copied_exactly(res, ex)


def test_layouts_and_dtypes():
    rgba = rng.random((16, 16, 4)).astype(np.float32)
    rgba[:8, :, 3] = 0.0
    res = quilt(rgba, 20, block=8)
    assert res.image.shape == (20, 20, 4)
    assert copied_exactly(res, rgba)
    many = rng.random((16, 16, 16)).astype(np.float32)
    assert copied_exactly(quilt(many, 20, block=8), many)
    chw = np.moveaxis(rgba, -1, 0)
    res2 = quilt(chw, 20, block=8, channel_axis=0)
    assert res2.image.shape == (4, 20, 20)  # the caller's channel axis comes back
    np.testing.assert_array_equal(np.moveaxis(res2.image, 0, -1), res.image)
    u16 = rng.integers(0, 65536, (16, 16, 3), dtype=np.uint16)
    assert copied_exactly(quilt(u16, 12, block=8), u16.astype(np.float32) / 65535)
    view = rng.integers(0, 256, (32, 32, 3), dtype=np.uint8)[::2, ::-2]
    assert copied_exactly(quilt(view, 12, block=8), view.astype(np.float32) / 255)


def test_random_parameters_never_crash():
    ex = rng.random((12, 12, 3)).astype(np.float32)
    local = np.random.default_rng(3)
    for _ in range(40):
        h, w = (int(v) for v in local.integers(1, 30, 2))
        kwargs = dict(block=int(local.integers(2, 13)), tolerance=float(local.random()),
                      tileable=bool(local.random() < 0.5),
                      exemplar_tileable=bool(local.random() < 0.3), seed=int(local.integers(1 << 30)))
        try:
            res = quilt(ex, (h, w), **kwargs)
        except ValueError as exc:
            assert "tileable" in str(exc)
            continue
        assert res.image.shape == (h, w, 3)
        assert copied_exactly(res, ex)


# --------------------------------------------------------------------- transfer
def _target(h=60, w=80):
    yy, xx = np.mgrid[0:h, 0:w]
    return ((np.hypot(yy - h / 2, xx - w / 2) < h / 3) * 0.8 + 0.1).astype(np.float32)


def test_transfer_follows_target_and_keeps_provenance():
    from synth import transfer
    from texcore.colour import luminance as _luminance
    ex = sample("pebbles")
    target = _target()
    res = transfer(ex, target, block=12, iterations=2, seed=1)
    assert res.image.shape == (60, 80, 3) and res.method == "quilting-transfer"
    assert copied_exactly(res, ex)
    np.testing.assert_array_equal(res.seam_cost, seam_costs_from_source(res.source, ex))
    lum = _luminance(res.image)
    plain = _luminance(quilt(ex, (60, 80), block=12, seed=1).image)
    r_t = np.corrcoef(lum.ravel(), target.ravel())[0, 1]
    r_p = np.corrcoef(plain.ravel(), target.ravel())[0, 1]
    assert r_t > 0.6 and r_t > r_p + 0.4, (r_t, r_p)
    assert [d["alpha"] for d in res.diagnostics["iterations"]] == pytest.approx([0.1, 0.9])
    again = transfer(ex, target, block=12, iterations=2, seed=1)
    assert again.image.tobytes() == res.image.tobytes()
    import json
    json.dumps(res.params), json.dumps(res.diagnostics)


def test_transfer_alpha_one_ignores_target_and_bad_params():
    from synth import transfer
    ex = sample("brick")
    res = transfer(ex, _target(30, 30), block=10, alpha=1.0)
    assert res.image.shape == (30, 30)
    assert copied_exactly(res, ex)
    rgb_target = np.repeat(_target(20, 24)[..., None], 3, axis=-1)
    assert transfer(ex, rgb_target, block=8).image.shape == (20, 24)
    for kwargs, match in [(dict(alpha=1.5), "alpha"), (dict(alpha=float("nan")), "alpha"),
                          (dict(iterations=0), "iterations"), (dict(block=1), "block")]:
        with pytest.raises(ValueError, match=match):
            transfer(ex, _target(20, 20), **kwargs)
    bad = _target(20, 20)
    bad[0, 0] = np.nan
    with pytest.raises(ValueError, match="target"):
        transfer(ex, bad)


# ---------------------------------------------------------------- tileable: the wrap seams

def _wrap_first_block_keeps_the_row_above(res, block, overlap):
    """Rows shared by two block rows: how many keep, at column 0, the copy that runs across
    the wrap from column W - 1 (the last block of the row above), per row overlap."""
    src = res.source
    H, W = src.shape[:2]
    step = block - overlap
    n = max(2, -(-H // step))
    ys = [(i * H) // n for i in range(n)]
    kept = []
    for by in range(1, n):
        rows = np.arange(ys[by], ys[by - 1] + block)
        same = (src[rows, 0, 0] == src[rows, W - 1, 0]) & (src[rows, 0, 1] == src[rows, W - 1, 1] + 1)
        kept.append(int(same.sum()))
    return kept


def test_tileable_first_block_of_a_row_is_cut_against_the_wrap():
    # The last block of a row reaches across the wrap into columns 0.. of the rows the
    # next block row shares with it; the next row's first block is cut against that
    # strip rather than overwriting it up to a straight edge, so in those rows column 0
    # often keeps the copy that continues column W - 1 (seamless across the wrap).
    ex = sample("gravel")
    res = quilt(ex, (96, 96), block=24, tileable=True, seed=0)
    assert copied_exactly(res, ex)
    kept = _wrap_first_block_keeps_the_row_above(res, 24, res.params["overlap"])
    assert sum(kept) > 0, kept
    # The wrap strip of the first block is as wide as the last block's wrap overlap.
    from synth.methods.quilting.core import _positions, _wrap_left_width
    xs = _positions(96, 24, 24 - res.params["overlap"], True, "width")
    assert _wrap_left_width(xs, 24, 96) == xs[-1] + 24 - 96 >= res.params["overlap"]


def test_wrap_blocks_take_the_cheapest_boundary_cut():
    from synth.methods.quilting.core import WRAP_CANDIDATES, _pick_wrap

    rng = np.random.default_rng(0)
    ex = rng.random((40, 40, 3)).astype(np.float32)
    block = 12
    cur = rng.random((block, block, 3)).astype(np.float32)
    widths = dict(left=3, top=3, right=3, bottom=0)
    n_pos = (40 - block + 1, 40 - block + 1)
    err = rng.random(n_pos).astype(np.float32)
    idx, best, k = _pick_wrap(err, ex, cur, widths, n_pos, block)
    assert best == float(err.min()) and k == WRAP_CANDIDATES
    cand = np.argsort(err.ravel(), kind="stable")[:WRAP_CANDIDATES]

    def strip_costs(i):  # each present strip cut on its own, by the reference DP
        sy, sx = divmod(int(i), n_pos[1])
        e = ((ex[sy:sy + block, sx:sx + block] - cur) ** 2).sum(-1).astype(np.float64)
        return (min_error_cut(e[:, :3])[1] + min_error_cut(e[:3, :].T)[1]
                + min_error_cut(e[:, -3:])[1])

    assert idx in cand
    assert strip_costs(idx) == pytest.approx(min(strip_costs(i) for i in cand))
    # The ranking is no stand-in for the block's overlap error: it picks another block here.
    assert idx != cand[0]


def test_batched_strip_cut_costs_match_the_reference_cut():
    from synth.methods.quilting.boundary_cut import min_cut_costs, strip_cut_costs

    rng = np.random.default_rng(1)
    e = rng.random((5, 10, 10))
    np.testing.assert_allclose(min_cut_costs(e[:, :, :4]), [min_error_cut(s[:, :4])[1] for s in e])
    want = [min_error_cut(s[:, :2])[1] + min_error_cut(s[-3:, :].T)[1] for s in e]
    np.testing.assert_allclose(strip_cut_costs(e, left=2, bottom=3), want)
    with pytest.raises(ValueError):
        min_cut_costs(np.zeros((0, 3, 3)))


def _worst_tiling_z(img):
    from mapping.tiling import tiling_scores, verdict

    s = tiling_scores(img)
    return max(s[k]["worst_z"] for k in ("u", "v", "cylinder_seam", "sphere_seam")), verdict(s)


@pytest.mark.parametrize("name,seed", [("pebbles", 0), ("pebbles", 2), ("brick", 2), ("walnut", 2)])
def test_tileable_wrap_seam_is_no_worse_than_the_interior(name, seed):
    # The rule of mapping.tiling (tests/test_tiling.py): a wrap seam fails when its jump
    # is above every interior jump and z > 3 interior spreads. Here the wrap must stay
    # within 2 spreads at every scale, for u, v, cylinder and sphere seams: the range
    # of textures that tile by construction (calibration: largest z 1.9). Before the
    # wrap fixes these outputs reached z 2.0-2.5 (pebbles 2.35 on the sphere).
    ex = shared_texture(name) if name == "walnut" else sample(name)
    # The brick photo's lattice does not divide 192 px: told so, and its wrap still passes the rule.
    with (pytest.warns(InputWarning, match="no whole number of the exemplar's periods") if name == "brick"
          else contextlib.nullcontext()):
        res = quilt(ex, (2 * ex.shape[0], 2 * ex.shape[1]), tileable=True, seed=seed)
    img = np.round(res.image * 255) / 255  # as stored in an 8-bit PNG
    worst, (ok, reasons) = _worst_tiling_z(img)
    assert ok, reasons
    assert worst <= 2.0, (worst, reasons)


def test_overlap_sized_for_a_clamped_block_is_clamped_to_half_of_it():
    """Issue 24: a block clamped to the exemplar must not leave a one-pixel step."""
    ex = sample("pebbles")[:40, :40]
    with pytest.warns(ClampWarning) as rec:
        res = quilt(ex, 64, block=64, overlap=39, seed=2)
    assert sorted(w.message.name for w in rec) == ["block", "overlap"]
    assert res.params["block"] == 40 and res.params["overlap"] == 20
    assert res.diagnostics["clamped"]["overlap"] == {"requested": 39, "used": 20}
    # Steps of 20 over 64 - 40 pixels: 3 blocks a side, not 25.
    assert res.diagnostics["grid"] == [3, 3]
    assert np.array_equal(res.image, ex[res.source[..., 0], res.source[..., 1]])
    # The default block cut down by the exemplar halves a wide overlap too.
    with pytest.warns(ClampWarning, match="overlap=23 is larger than half the 24-pixel block"):
        res = quilt(ex[:24, :24], 48, overlap=23)
    assert res.params["overlap"] == 12
    # Within the user's own block nothing is clamped.
    with warnings.catch_warnings():
        warnings.simplefilter("error", ClampWarning)
        assert quilt(ex, 48, block=16, overlap=12).params["overlap"] == 12


def test_an_exemplar_a_few_pixels_thin_is_warned_of():
    # A strip (a greyscale image read through [..., :3], say) holds only tiny blocks: quilting
    # then places about as many blocks as pixels, slowly; the user hears why and what to use.
    from synth._method import make_job
    from synth.methods.quilting.core import block_sizes
    from synth.spec import QUILTING

    strip = np.random.default_rng(0).random((512, 3, 3), dtype=np.float32)
    with pytest.warns(InputWarning, match=r"3x512 exemplar holds 3-pixel blocks only.*method='graphcut'"):
        assert block_sizes(make_job(QUILTING, strip, 512), None, None, 32) == (3, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        block_sizes(make_job(QUILTING, strip, 64), None, None, 32)  # 1024 blocks: quick
        block_sizes(make_job(QUILTING, strip[:, :2].repeat(4, 1), 512), None, None, 32)  # 8 px blocks


# ------------------------------------------------------------------ no block beside itself
def _block_positions(res):
    """Each block's exemplar position (its centre's source less its offset in the block)."""
    b, o = res.params["block"], res.params["overlap"]
    H, W = res.image.shape[:2]
    step = b - o
    out = {}
    for by in range((H - o - 1) // step + 1):
        for bx in range((W - o - 1) // step + 1):
            cy, cx = min(by * step + b // 2, H - 1), min(bx * step + b // 2, W - 1)
            out[by, bx] = res.source[cy, cx] - (cy - by * step, cx - bx * step)
    return out


def _beside_itself(res) -> float:
    """The share of blocks within a quarter block of the exemplar position of the block above or left."""
    pos = _block_positions(res)
    r = res.params["block"] // 4
    return np.mean([any(q is not None and np.abs(v - q).max() <= r
                        for q in (pos.get((by - 1, bx)), pos.get((by, bx - 1)))) for (by, bx), v in pos.items()])


def test_no_block_beside_a_copy_of_itself(monkeypatch):
    """A 256 px crop of scikit-image's brick wall has a stripes lattice (vertical mortar lines every
    36 px): the period left a few columns of candidates, and the blocks copying down the exemplar
    stuck at its bottom edge, copying the same bottom blocks again and again (ladders of mortar
    rungs). With a period a block is not drawn within half a block of the exemplar position of the
    blocks above or left of it (REPEAT_RADIUS) where another is allowed."""
    import skimage.data

    import synth.methods.quilting.core as core

    ex = skimage.data.brick()[128:384, 128:384].astype(np.float32) / 255
    res = quilt(ex, (256, 512), seed=1, channel_axis=None)
    assert res.diagnostics["lattice"] == [[1, 0], [0, 36]]
    assert _beside_itself(res) == 0
    monkeypatch.setattr(core, "REPEAT_BACK", 0)  # the former draws: the ladders
    assert _beside_itself(quilt(ex, (256, 512), seed=1, channel_axis=None)) > 0.15  # 0.18


def test_no_repeat_rule_without_a_period(monkeypatch):
    """Without a period the rule is off (there it spread growing garbage: flesh's cream label): the
    bytes are those without it."""
    import skimage.data

    import synth.methods.quilting.core as core

    gravel = skimage.data.gravel().astype(np.float32) / 255
    res = quilt(gravel, 192, seed=1, channel_axis=None)
    assert res.diagnostics["lattice"] is None
    monkeypatch.setattr(core, "REPEAT_BACK", 0)
    assert quilt(gravel, 192, seed=1, channel_axis=None).image.tobytes() == res.image.tobytes()
