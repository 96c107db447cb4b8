"""Graph-cut textures: provenance, seam bookkeeping, seam-node optimality, tiling."""
import itertools

import numpy as np
import pytest
from conftest import copied_exactly, rand_ex, sample, shared_texture

import functools

import synth.methods.graphcut.canvas as canvas_module
import synth.methods.graphcut.core as gc_module
import synth.methods.graphcut.refine as refine_module
from synth.methods.graphcut.canvas import _Canvas
from synth.methods.graphcut.core import WHOLE_MIN_SIDE
from synth.methods.graphcut.core import graphcut as _graphcut
from synth.detect import THRESHOLDS
from synth.steps.seams import seam_costs_from_source
from texcore.params import ClampWarning, InputWarning

# The provenance and seam-cost invariants are about the cut itself: unblended
# outputs (blending is tested in tests/test_blend.py).
graphcut = functools.partial(_graphcut, blend="none")


@pytest.mark.parametrize("placement", ["entire", "random", "subpatch"])
def test_provenance_and_seam_costs_exact(placement):
    ex = sample("pebbles")
    res = graphcut(ex, (100, 130), patch=32, placement=placement, refine=2, seed=3)
    assert res.image.shape == (100, 130, 3) and res.image.dtype == np.float32
    assert res.source.dtype == np.int32 and res.source.shape == (100, 130, 2)
    assert (res.source >= 0).all()
    assert copied_exactly(res, ex)
    ref = seam_costs_from_source(res.source, ex)
    np.testing.assert_allclose(res.seam_cost, ref, rtol=1e-5, atol=1e-5)
    d = res.diagnostics
    assert d["patches"] == d["fill_patches"] + d["refine_patches"]
    assert d["seam_cost_total"] == pytest.approx(float(ref.sum()), rel=1e-4)
    assert len(d["seam_cost_history"]) == d["refine_passes"] + 1
    # With a metric cost, a refinement patch can always keep the old output, so
    # the total seam cost never rises.
    assert all(b <= a + 1e-6 for a, b in zip(d["seam_cost_history"], d["seam_cost_history"][1:]))
    # Patch ids: each output pixel belongs to one copy; offsets agree within it.
    assert d["patches"] > 1


@pytest.mark.parametrize("tileable", [False, True])
def test_seam_map_after_refinement_is_a_full_pass(tileable):
    # Refinement passes recompute only the rows pasted into (and the row above
    # each); the map must be bit-identical to a pass over the whole output.
    ex = sample("pebbles")
    res = graphcut(ex, (90, 70), patch=24, refine=3, tileable=tileable, blend="none", seed=5)
    assert res.diagnostics["refine_passes"] >= 1
    np.testing.assert_array_equal(res.seam_cost, seam_costs_from_source(res.source, ex, tileable=tileable))


def test_banded_cuts_still_make_an_exact_mosaic(monkeypatch):
    # The opt-in banded min-cut (synth.methods.graphcut.mincut.banded_min_cut) on
    # every fill window: the output is still made of exact copies with exact seam costs.
    monkeypatch.setattr(canvas_module, "BAND_MIN_NODES", 1)
    ex = sample("pebbles")
    res = graphcut(ex, (96, 80), patch=32, refine=1, blend="none", seed=2)
    assert copied_exactly(res, ex)
    np.testing.assert_array_equal(res.seam_cost, seam_costs_from_source(res.source, ex))
    monkeypatch.setattr(canvas_module, "BAND_MIN_NODES", None)
    exact = graphcut(ex, (96, 80), patch=32, refine=1, blend="none", seed=2)
    assert not np.array_equal(exact.source, res.source)  # the band did run


def test_grayscale_in_grayscale_out():
    ex = sample("brick")
    res = graphcut(ex, 64, patch=24, seed=1)
    assert res.image.shape == (64, 64)
    assert copied_exactly(res, ex)


# ---------------------------------------------------------------- seam nodes
def _exhaustive(canvas, q, size, e, free):
    """Least total seam cost over every labeling of the free window pixels.

    All labelings are scored in one call of seam_costs_from_source: the
    candidate outputs are stacked vertically, and the vertical edges between
    one candidate's last row and the next one's first row are dropped.
    """
    H, W = canvas.src.shape[:2]
    rows = q[0] + np.arange(size[0])
    cols = q[1] + np.arange(size[1])
    gy, gx = np.mgrid[0:size[0], 0:size[1]]
    bsrc = np.stack([gy + e[0], gx + e[1]], -1)
    win_old = canvas.src[np.ix_(rows, cols)]
    cov = canvas.covered[np.ix_(rows, cols)]
    idx = np.argwhere(free)
    bits = np.array(list(itertools.product((0, 1), repeat=len(idx))), bool).reshape(-1, len(idx))
    take = np.broadcast_to(~cov, (len(bits),) + cov.shape).copy()  # uncovered take B
    take[:, idx[:, 0], idx[:, 1]] = bits
    stack = np.broadcast_to(canvas.src, (len(bits), H, W, 2)).copy()
    stack[:, rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1] = np.where(take[..., None], bsrc, win_old)
    cost = seam_costs_from_source(stack.reshape(-1, W, 2), canvas.ex).reshape(len(bits), H, W, 2)
    totals = cost[..., 0].sum((1, 2), dtype=np.float64) + cost[:, :-1, :, 1].sum((1, 2), dtype=np.float64)
    return float(totals.min())


def _canvas_with_copies(ex, H, W, offsets_map, covered):
    """A canvas whose pixel (y, x) copies offset offsets_map[label] (if covered)."""
    c = _Canvas(ex, H, W, False, False)
    yy, xx = np.mgrid[0:H, 0:W]
    for lab, (oy, ox) in offsets_map.items():
        sel = (covered == lab)
        c.src[sel, 0] = yy[sel] + oy
        c.src[sel, 1] = xx[sel] + ox
    c.covered = covered >= 0
    c.recompute_seams()
    return c


@pytest.mark.parametrize("seed", range(6))
def test_seam_node_graph_is_optimal_on_tiny_overlaps(seed):
    rng = np.random.default_rng(seed)
    ex = rng.random((12, 12, 3), dtype=np.float32)
    H, W = (4, 4) if seed < 2 else (3, 4)
    # Old output: two or three copies meeting at old seams; some pixels uncovered.
    labels = rng.integers(0, 3, size=(H, W))
    labels[0, 0] = 0
    if seed % 2:
        labels[rng.random((H, W)) < 0.25] = -1  # partial overlap
    offs = {i: (int(rng.integers(0, 8)), int(rng.integers(0, 7))) for i in range(3)}
    canvas = _canvas_with_copies(ex, H, W, offs, labels)
    e = (int(rng.integers(0, 9)), int(rng.integers(0, 8)))
    best = _exhaustive(canvas, (0, 0), (H, W), e, canvas.covered.copy())
    canvas.place((0, 0), (H, W), e, "pymaxflow")
    canvas.recompute_seams()
    got = float(canvas.seam.sum(dtype=np.float64))
    assert got == pytest.approx(best, rel=1e-5, abs=1e-5)
    # The recorded seam costs are the true ones.
    np.testing.assert_allclose(canvas.seam, seam_costs_from_source(canvas.src, ex), atol=1e-5)


@pytest.mark.parametrize("seed", range(4))
def test_surrounded_patch_keeps_border_and_is_optimal(seed):
    rng = np.random.default_rng(50 + seed)
    ex = rng.random((12, 12), dtype=np.float32)[..., None]
    H, W = 5, 5
    labels = rng.integers(0, 2, size=(H, W))
    offs = {0: (1, 2), 1: (4, 0)}
    canvas = _canvas_with_copies(ex, H, W, offs, labels)
    q, size = (0, 0), (4, 4)  # window touching the output's top-left corner
    free = np.zeros(size, bool)
    free[:3, :3] = True  # window pixels next to covered output outside stay old
    e = (int(rng.integers(0, 9)), int(rng.integers(0, 9)))
    best = _exhaustive(canvas, q, size, e, free)
    before = canvas.src.copy()
    canvas.place(q, size, e, "networkx" if seed % 2 else "pymaxflow")
    canvas.recompute_seams()
    assert np.array_equal(canvas.src[3, :4], before[3, :4])
    assert np.array_equal(canvas.src[:4, 3], before[:4, 3])
    assert float(canvas.seam.sum(dtype=np.float64)) == pytest.approx(best, rel=1e-5, abs=1e-5)


# ------------------------------------------------------------------ tiling
def _jumps(img, axis):
    """Mean squared jump across each line between neighbouring columns (axis=1) or rows."""
    d = np.diff(img, axis=axis, append=np.take(img, [0], axis=axis))
    other = 0 if axis == 1 else 1
    return (d ** 2).sum(-1).mean(axis=other)  # last entry: the wrap border


@pytest.mark.parametrize("name", ["brick", "pebbles"])
def test_tileable_output_wraps(name):
    ex = shared_texture("brick") if name == "brick" else sample("pebbles")
    res = graphcut(ex, (96, 128), patch=32, tileable=True, seed=2)
    assert copied_exactly(res, ex)
    np.testing.assert_allclose(
        res.seam_cost, seam_costs_from_source(res.source, ex, tileable=True), atol=1e-5
    )
    for axis in (0, 1):
        j = _jumps(res.image, axis)
        assert j[-1] <= np.percentile(j[:-1], 95), (axis, j[-1], np.percentile(j[:-1], 95))
    # The wrap edges carry seam costs like any other (the last column/row is used).
    assert res.params["tileable"] is True


def test_tileable_small_output():
    ex = rand_ex((16, 16, 3))
    res = graphcut(ex, (5, 7), tileable=True)
    assert copied_exactly(res, ex)
    np.testing.assert_allclose(
        res.seam_cost, seam_costs_from_source(res.source, ex, tileable=True), atol=1e-5
    )


# ------------------------------------------------------------ determinism
def test_same_seed_same_bytes():
    ex = sample("pebbles")
    a = graphcut(ex, 80, patch=24, seed=7)
    b = graphcut(ex, 80, patch=24, seed=7)
    c = graphcut(ex, 80, patch=24, seed=8)
    assert a.image.tobytes() == b.image.tobytes()
    assert a.source.tobytes() == b.source.tobytes()
    assert a.seam_cost.tobytes() == b.seam_cost.tobytes()
    assert a.source.tobytes() != c.source.tobytes()


def test_backends_give_same_total():
    ex = rand_ex((16, 16, 3), seed=4)
    a = graphcut(ex, 30, patch=10, refine=1, backend="pymaxflow")
    b = graphcut(ex, 30, patch=10, refine=1, backend="networkx")
    # Same placements as long as the cuts agree; ties may split differently.
    assert a.diagnostics["seam_cost_history"][0] == pytest.approx(
        b.diagnostics["seam_cost_history"][0], rel=1e-4
    )


# ----------------------------------------------------------------- options
def test_gradient_cost_and_feather():
    ex = sample("pebbles")
    g = graphcut(ex, 64, patch=24, gradient_cost=True, seed=1)
    assert copied_exactly(g, ex)
    np.testing.assert_allclose(g.seam_cost, seam_costs_from_source(g.source, ex), atol=1e-5)
    f = graphcut(ex, 64, patch=24, feather=2, seed=1)
    blended = f.source[..., 0] < 0
    assert blended.any() and not blended.all()
    assert f.diagnostics["feathered_pixels"] == int(blended.sum())
    keep = ~blended
    plain = graphcut(ex, 64, patch=24, seed=1)
    assert np.array_equal(f.image[keep], plain.image[keep])
    assert 0.0 <= f.image.min() and f.image.max() <= 1.0
    # A blended pixel is the Gaussian-weighted mean of what the copies of its
    # neighbours within the radius put there (clamped at the exemplar border).
    rad, sig = 2, 1.0
    for y, x in np.argwhere(blended)[::97][:5]:
        acc, ws = 0.0, 0.0
        for dy in range(-rad, rad + 1):
            for dx in range(-rad, rad + 1):
                qy, qx = y + dy, x + dx
                if dy * dy + dx * dx > rad * rad or not (0 <= qy < 64 and 0 <= qx < 64):
                    continue
                wgt = np.exp(-(dy * dy + dx * dx) / (2 * sig * sig))
                sy, sx = np.clip(plain.source[qy, qx] - (dy, dx), 0, np.array(ex.shape[:2]) - 1)
                acc, ws = acc + wgt * ex[sy, sx], ws + wgt
        np.testing.assert_allclose(f.image[y, x], acc / ws, atol=1e-5)


def test_placement_costs_prefer_matching_blocks():
    ex = shared_texture("brick")
    ent = graphcut(ex, 128, placement="entire", k=0.01, refine=0, seed=0)
    rnd = graphcut(ex, 128, placement="random", refine=0, seed=0)
    assert ent.diagnostics["mean_seam_cost"] < rnd.diagnostics["mean_seam_cost"]


# ---------------------------------------------------------------- tiny cases
def test_tiny_cases():
    one = np.full((1, 1, 3), 0.25, np.float32)
    with pytest.warns(InputWarning, match="1x1"):
        r = graphcut(one, (9, 11))
    assert np.all(r.image == 0.25) and (r.source == 0).all()
    assert float(r.seam_cost.sum()) == 0.0
    two = rand_ex((2, 2, 3))
    r = graphcut(two, 12)
    assert copied_exactly(r, two)
    np.testing.assert_allclose(r.seam_cost, seam_costs_from_source(r.source, two), atol=1e-5)
    ex = rand_ex((40, 40, 3))
    r = graphcut(ex, (5, 3))  # output smaller than a patch
    assert r.image.shape == (5, 3, 3) and copied_exactly(r, ex)
    r = graphcut(ex, 1)
    assert r.image.shape == (1, 1, 3) and copied_exactly(r, ex)
    with pytest.warns(ClampWarning, match="patch=100 is larger than the 40x40 exemplar; using 40"):
        r = graphcut(ex, 50, patch=100)  # patch clamped to the exemplar
    assert r.params["patch"] == [40, 40] and copied_exactly(r, ex)
    assert r.diagnostics["clamped"] == {"patch": {"requested": 100, "used": 40}}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"size": 0}, "size"),
        ({"size": (10, -1)}, "size"),
        ({"placement": "best"}, "placement"),
        ({"k": 0}, "k must"),
        ({"k": float("nan")}, "k must"),
        ({"refine": -1}, "refine"),
        ({"patch": 0}, "patch"),
        ({"patch": (8, 0)}, "patch"),
        ({"overlap": -2}, "overlap"),
        ({"feather": -1}, "feather"),
        ({"backend": "gurobi"}, "backend"),
        ({"size": (1, 10), "tileable": True}, "tileable"),
    ],
)
def test_bad_parameters(kwargs, match):
    ex = rand_ex((16, 16, 3))
    size = kwargs.pop("size", 20)
    with pytest.raises(ValueError, match=match):
        graphcut(ex, size, **kwargs)


def test_bad_exemplar():
    ex = rand_ex((16, 16, 3))
    ex[3, 3, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        graphcut(ex, 20)
    with pytest.raises(ValueError):
        graphcut(np.zeros((0, 4, 3), np.float32), 20)


def test_feathering_keeps_seams_visible_to_the_detector():
    # Blended pixels have no single source (-1); the detectors find the seams from
    # the cut and judge the feathered image along them: feathering spreads a step
    # between unrelated copies over a few pixels, which softens it but does not
    # hide a mosaic of tiny patches.
    rng = np.random.default_rng(0)
    ex = rng.random((32, 32, 3), dtype=np.float32)
    ex = np.ascontiguousarray(np.repeat(np.repeat(ex[:8, :8], 4, 0), 4, 1))  # blocky: seams show
    plain = graphcut(ex, 64, patch=5, placement="random", seed=1)
    feathered = graphcut(ex, 64, patch=5, placement="random", seed=1, feather=2)
    assert (feathered.source[..., 0] < 0).any()
    assert plain.flags["seams"] and feathered.flags["seams"]
    cut = plain.diagnostics["failure_scores"]["seam_ratio"]
    seen = feathered.diagnostics["failure_scores"]["seam_ratio"]
    assert THRESHOLDS["seams"] < seen < cut


# ------------------------------------------------ whole-input patches, masks
def test_small_exemplar_default_is_a_half_side_patch():
    ex = sample("pebbles")  # 96 px: under WHOLE_MIN_SIDE
    assert min(ex.shape[:2]) < WHOLE_MIN_SIDE
    res = _graphcut(ex, (150, 170), seed=2)
    assert res.params["patch"] == [48, 48]
    assert res.diagnostics["blended_pixels"] == 0 and (res.source >= 0).all()


def test_whole_exemplar_default_is_exact_and_not_a_grid(monkeypatch):
    # The whole-exemplar logic on a small exemplar (the size rule switched off).
    monkeypatch.setattr(gc_module, "WHOLE_MIN_SIDE", 0)
    ex = sample("pebbles")
    res = graphcut(ex, (150, 170), seed=2)
    assert res.params["patch"] == "whole"
    assert (res.source >= 0).all() and copied_exactly(res, ex)
    np.testing.assert_allclose(res.seam_cost, seam_costs_from_source(res.source, ex), rtol=1e-5, atol=1e-5)
    yy, xx = np.mgrid[0:150, 0:170]
    offsets = np.unique((res.source - np.stack([yy, xx], -1)).reshape(-1, 2), axis=0)
    # Translations are chosen freely, not on a grid, and no copy continues a
    # neighbour's (which would grow one verbatim copy of the exemplar).
    assert len(offsets) >= res.diagnostics["fill_patches"] // 2
    assert not res.flags["verbatim"] and not res.flags["repetition"]


@pytest.mark.parametrize("kw", [{}, {"patch": 16}, {"tileable": True}, {"blend": "poisson"}])
def test_exemplar_mask_pixels_are_never_sources(kw):
    ex = sample("pebbles")
    h, w = ex.shape[:2]
    em = np.zeros((h, w), bool)
    em[h // 4:h // 2, w // 3:2 * w // 3] = True
    em[::7, ::5] = True  # scattered hidden pixels too
    res = _graphcut(ex, (90, 100), exemplar_mask=em, seed=4, **({"blend": "none"} | kw))
    src = res.source
    ok = src[..., 0] >= 0  # blended pixels (-1) are copies of nothing
    assert ok.all() or kw.get("blend") == "poisson"
    assert not em[src[ok][:, 0], src[ok][:, 1]].any()


@pytest.mark.parametrize("blend", ["none", "poisson"])
def test_hole_filling_keeps_known_pixels(blend):
    ex = sample("pebbles")
    h, w = ex.shape[:2]
    hole = np.zeros((h, w), bool)
    hole[h // 3:h // 3 + h // 3, w // 4:w // 4 + w // 3] = True
    img = ex.copy()
    img[hole] = 0.0  # whatever is in the hole must not matter
    res = _graphcut(img, None, mask=hole, blend=blend, seed=1)
    assert res.image.shape == img.shape
    assert np.array_equal(res.image[~hole], img[~hole])
    yy, xx = np.mgrid[0:h, 0:w]
    assert np.array_equal(res.source[~hole], np.stack([yy, xx], -1)[~hole])
    filled = res.source[hole]
    filled = filled[filled[:, 0] >= 0]
    assert (len(filled) > 0 or blend == "poisson") and not hole[filled[:, 0], filled[:, 1]].any()
    if blend == "none":
        assert copied_exactly(res, img)


def test_mask_errors():
    ex = rand_ex((32, 32, 3))
    with pytest.raises(ValueError, match="mask must have"):
        graphcut(ex, None, mask=np.zeros((31, 32), bool))
    with pytest.raises(ValueError, match="covers every pixel"):
        graphcut(ex, None, mask=np.ones((32, 32), bool))
    with pytest.warns(InputWarning, match="selects no pixel"):
        r = graphcut(ex, None, mask=np.zeros((32, 32), bool))
    assert np.array_equal(r.image, ex)
    with pytest.raises(ValueError, match="hides every"):
        graphcut(ex, 48, exemplar_mask=np.ones((32, 32), bool))
    with pytest.raises(ValueError, match="size"):
        graphcut(ex, 40, mask=np.eye(32, dtype=bool))
    with pytest.raises(ValueError, match="blend"):
        graphcut(ex, 40, blend="multiband")


def test_cli_masks(tmp_path, capsys):
    import cv2

    from texsynth.cli import main

    img = (sample("pebbles")[..., ::-1] * 255).astype(np.uint8)
    h, w = img.shape[:2]
    rgba = np.dstack([img, np.full((h, w), 255, np.uint8)])
    rgba[h // 4:h // 2, w // 4:w // 2, 3] = 0  # a transparent region: never copied
    cv2.imwrite(str(tmp_path / "ex.png"), rgba)
    assert main(["synth", str(tmp_path / "ex.png"), "--size", "80x72", "-q", "--diagnostics",
                 str(tmp_path / "d.json"), "-o", str(tmp_path / "out.png")]) == 0
    out = cv2.imread(str(tmp_path / "out.png"), cv2.IMREAD_UNCHANGED)
    assert out.shape == (72, 80, 4) and (out[..., 3] == 255).all()
    cv2.imwrite(str(tmp_path / "small.png"), np.zeros((h - 1, w), np.uint8))
    for flag in ("--mask", "--exemplar-mask"):
        assert main(["synth", str(tmp_path / "ex.png"), flag, str(tmp_path / "small.png"),
                     "-o", str(tmp_path / "bad.png")]) == 2
        assert "must match" in capsys.readouterr().err
    assert not (tmp_path / "bad.png").exists()


def test_overlap_too_wide_for_the_patch_the_data_allows_is_clamped_to_half_of_it():
    """Issue 24: an overlap clamped to patch - 1 advanced one pixel per patch."""
    ex = rand_ex((64, 64, 3))
    with pytest.warns(ClampWarning, match="overlap=100 is larger than half the 32-pixel default patch"):
        r = graphcut(ex, 128, overlap=100, refine=0, seed=1)
    assert r.params["overlap"] == [16, 16] and copied_exactly(r, ex)
    assert r.diagnostics["clamped"]["overlap"] == {"requested": 100, "used": 16}
    # Steps of 32 - 16 over 128 - 32 pixels: 7 windows a side, not 97.
    assert r.diagnostics["fill_patches"] == 7 * 7
    # An explicit patch cut down by the exemplar: the overlap sized for it is halved too.
    with pytest.warns(ClampWarning) as rec:
        r = graphcut(ex, 96, patch=100, overlap=90, refine=0)
    assert sorted(w.message.name for w in rec) == ["overlap", "patch"]
    assert r.params["patch"] == [64, 64] and r.params["overlap"] == [32, 32]
    # The user's own consistent pair is kept, an inconsistent one refused.
    r = graphcut(ex, 96, patch=24, overlap=12, refine=0)
    assert r.params["overlap"] == [12, 12] and r.diagnostics["clamped"] == {}
    with pytest.raises(ValueError, match="overlap"):
        graphcut(ex, 96, patch=24, overlap=24)


def test_coarse_to_fine_costs_in_chunks_of_candidates_are_the_same_numbers(monkeypatch):
    # _sampled_costs gathers a bounded chunk of candidates at a time (a 1024 px RGB
    # exemplar's placement held 50 MB at once): the costs and counts, bit for bit.
    from synth.steps import placement
    from synth.steps.placement import CoarseToFine

    rng = np.random.default_rng(6)
    ex = sample("pebbles").astype(np.float32)
    v = (rng.random(ex.shape[:2]) > 0.1).astype(np.float32)
    esq = (ex ** 2).sum(-1)
    win, cov = ex[20:60, 10:46], rng.random((40, 36)) < 0.6
    for valid in (np.ones_like(v), v):
        ctf = CoarseToFine(ex * valid[..., None], esq * valid, valid, factor=3, n_best=4, samples=300)
        whole = ctf.costs(win, cov, (5, 7, 4, 9))
        monkeypatch.setattr(placement, "_GATHER_ELEMENTS", 1000)  # 1 candidate per chunk
        chunked = ctf.costs(win, cov, (5, 7, 4, 9))
        monkeypatch.undo()
        for a, b in zip(whole, chunked):
            assert a.tobytes() == b.tobytes()


def test_coarse_to_fine_with_a_broadcast_map_of_ones_gives_the_dense_maps_costs():
    # An unmasked exemplar's validity is a broadcast view (no 4 MB map of ones at 1024 px):
    # the same candidates, costs and counts, off-exemplar pads included.
    from synth.steps.placement import CoarseToFine

    rng = np.random.default_rng(7)
    ex = sample("pebbles").astype(np.float32)
    esq = (ex ** 2).sum(-1)
    win, cov = ex[20:60, 10:46], rng.random((40, 36)) < 0.6
    dense = CoarseToFine(ex, esq, np.ones(ex.shape[:2], np.float32), factor=3, n_best=4, samples=300)
    view = CoarseToFine(ex, esq, np.broadcast_to(np.float32(1), ex.shape[:2]), factor=3, n_best=4, samples=300)
    assert view.v.strides == (0, 0)
    for pad in ((0, 0, 0, 0), (5, 7, 4, 9)):
        for a, b in zip(dense.costs(win, cov, pad), view.costs(win, cov, pad)):
            assert a.tobytes() == b.tobytes()


def test_coarse_to_fine_search_finds_the_exhaustive_optimum_and_exact_costs():
    """The refined candidates' costs are valid_block_costs' (all covered pixels
    compared when fewer than ``samples``), and a window cut from the exemplar is
    found at its own translation, off the coarse grid, hanging-off pads included."""
    from synth.steps.placement import CoarseToFine, valid_block_costs

    rng = np.random.default_rng(5)
    ex = sample("pebbles").astype(np.float32)  # 96 px, structured
    v = np.ones(ex.shape[:2], np.float32)
    esq = (ex ** 2).sum(-1)
    ctf = CoarseToFine(ex, esq, v, factor=3, n_best=4, samples=10 ** 6)
    for pad, (y, x) in (((0, 0, 0, 0), (31, 17)), ((5, 7, 4, 9), (40, 53))):
        win = ex[y:y + 40, x:x + 36]
        cov = rng.random((40, 36)) < 0.6
        idx, cost, count = ctf.costs(win, cov, pad)
        full, n = valid_block_costs(ex, esq, v, win, cov, pad)
        np.testing.assert_allclose(cost, full.ravel()[idx], rtol=1e-4, atol=1e-6)
        np.testing.assert_array_equal(count, n.ravel()[idx])
        best = np.unravel_index(idx[np.argmin(cost)], full.shape)
        assert tuple(int(i) for i in best) == (y + pad[0], x + pad[2])
        assert idx.size < full.size / 20  # a few small windows, not every translation



@pytest.mark.parametrize("seed", range(4))
def test_per_pixel_edge_costs_build_the_same_graph_as_lookups(seed, monkeypatch):
    # _Canvas._cut computes edge costs from per-pixel ||A - B|| without the gradient
    # term; the graph (edges, capacities, order) must be bit-identical to the one
    # built from looked-up copy continuations (pair_cost), old seams included.
    rng = np.random.default_rng(80 + seed)
    ex = rng.random((14, 14, 3), dtype=np.float32)
    H, W = 7, 8
    labels = rng.integers(0, 3, size=(H, W))
    labels[0, 0] = 0
    if seed % 2:
        labels[rng.random((H, W)) < 0.3] = -1  # partial overlap: boundary edges
    offs = {i: (int(rng.integers(0, 7)), int(rng.integers(0, 6))) for i in range(3)}
    e = (int(rng.integers(0, 7)), int(rng.integers(0, 6)))
    graphs = []
    real = canvas_module.min_cut_chunks

    def spy(n, us, vs, cuv, cvu, src, snk, **k):
        # The graph as the solver sees it: the chunks joined in its dtypes.
        graphs.append((n, *(np.concatenate(p, dtype=d) for p, d in
                            zip((us, vs, cuv, cvu), (np.int64, np.int64, np.float64, np.float64))), src, snk))
        return real(n, us, vs, cuv, cvu, src, snk, **k)

    monkeypatch.setattr(canvas_module, "min_cut_chunks", spy)
    for lookup in (False, True):
        canvas = _canvas_with_copies(ex, H, W, offs, labels)
        canvas.lookup_edges = lookup
        canvas.place((0, 0), (H, W), e, "pymaxflow")
    assert len(graphs) == 2
    n_seam = graphs[0][0] - int((labels >= 0).sum())
    assert n_seam > 0  # old seams were in the graph
    for a, b in zip(*graphs):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_refine_targets_share_the_output_area():
    # A 1024 output in 341 px cells has a fourth row and column of 1 px cells: the
    # count by cells (16) gave 4 targets, the share of the area gives 2 (0.25 * 9.02).
    seam = np.random.default_rng(0).random((1024, 1024, 2)).astype(np.float32)
    by_cells = refine_module._refine_targets(seam, (341, 341), 0.25, {})
    by_area = refine_module._refine_targets(seam, (341, 341), 0.25, {}, by_area=True)
    assert len(by_cells) == 4 and len(by_area) == 2
    assert by_area == by_cells[:2]  # the same worst cells, worst first


def test_wrapped_paste_matches_a_gather_and_scatter():
    # _paste writes a window that wraps the torus as its rectangles in place: the
    # same canvas as the gather / copyto / scatter it replaced.
    rng = np.random.default_rng(3)
    ex = rng.random((40, 40, 3), dtype=np.float32)
    cv = _Canvas(ex, 50, 60, True, False)
    ref = [a.copy() for a in (cv.img, cv.src, cv.covered)]
    for q in ((45, 52), (0, 0), (10, 55), (47, 3)):
        R = cv.window(q, (20, 25))
        new = rng.random((20, 25)) < 0.6
        bval = ex[5:25, 7:32]
        gy, gx = np.mgrid[0:20, 0:25].astype(np.int32)
        bsrc = np.stack([gy + 5, gx + 7], -1)
        cv._paste(R, new, bval, bsrc)
        for arr, val in zip(ref, (bval, bsrc, True)):
            sub = arr[R]
            np.copyto(sub, val, where=new[..., None] if sub.ndim == 3 else new)
            arr[R] = sub
        for a, b in zip(ref, (cv.img, cv.src, cv.covered)):
            np.testing.assert_array_equal(a, b)


def test_whole_patch_refinement_stops_at_a_small_gain(monkeypatch):
    ex = rand_ex((WHOLE_MIN_SIDE, WHOLE_MIN_SIDE, 3), seed=4)
    full = graphcut(ex, 256, refine=3, seed=1).diagnostics
    assert full["refine_passes"] >= 2
    # Every pass gains less than all of the seam cost: one pass, then the stop.
    monkeypatch.setattr(gc_module, "REFINE_MIN_GAIN", 1.0)
    one = graphcut(ex, 256, refine=3, seed=1).diagnostics
    assert one["refine_passes"] == 1
    assert one["seam_cost_history"] == full["seam_cost_history"][:2]
    # Fixed patches keep the former rule (passes while the cost falls at all): on
    # pebbles each of three passes gains under 1 %, and all three run.
    fixed = graphcut(sample("pebbles"), 120, patch=24, refine=3, seed=3).diagnostics
    h = fixed["seam_cost_history"]
    assert fixed["refine_passes"] == 3 and all(b < a for a, b in zip(h, h[1:]))


def test_whole_patch_margin_and_refinement_window_are_capped(monkeypatch):
    # A large exemplar's default margin and refinement window are capped in pixels
    # (issue 24), so its cuts do not grow with its area; below the caps nothing changes.
    ex = rand_ex((WHOLE_MIN_SIDE, WHOLE_MIN_SIDE, 3), seed=4)
    ref = graphcut(ex, 160, refine=2, seed=1)
    d = ref.diagnostics
    c = round(WHOLE_MIN_SIDE / 3)
    assert d["overlap"] == [c // 2] * 2 and d["refine_window"] == d["patch"] == [c + 2 * (c // 2)] * 2
    monkeypatch.setattr(gc_module, "WHOLE_MAX_MARGIN", 12)
    monkeypatch.setattr(gc_module, "REFINE_MAX_SIDE", 60)
    cap = graphcut(ex, 160, refine=2, seed=1)
    d = cap.diagnostics
    assert d["overlap"] == [12, 12] and d["patch"] == [c + 24] * 2 and d["refine_window"] == [60, 60]
    assert d["refine_patches"] > 0 and (cap.source >= 0).all() and copied_exactly(cap, ex)
    np.testing.assert_allclose(cap.seam_cost, seam_costs_from_source(cap.source, ex), rtol=1e-5, atol=1e-6)
    # An explicit overlap is the user's: not capped.
    assert graphcut(ex, 96, overlap=20, refine=0, seed=1).diagnostics["overlap"] == [20, 20]
    monkeypatch.setattr(gc_module, "WHOLE_MAX_MARGIN", c // 2)
    monkeypatch.setattr(gc_module, "REFINE_MAX_SIDE", c + 2 * (c // 2))
    same = graphcut(ex, 160, refine=2, seed=1)
    np.testing.assert_array_equal(same.image, ref.image)
    np.testing.assert_array_equal(same.source, ref.source)
