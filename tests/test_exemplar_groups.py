"""Several exemplars: every view contributes (synth.steps.placement.ExemplarGroups, issue 24)."""
import numpy as np
import pytest

import synth
from synth.detect import detectors
from synth.steps.placement import ExemplarGroups
from texcore.params import ParameterError


@pytest.fixture(scope="module")
def views():
    # Four distinct 160 px views of one material: the quadrants of a 512 px photo
    # (scikit-image's CC0 gravel). Before the balanced placement, graph cut left
    # one of them at 0 % and another at 2.9 % of a 256 px output (seeds 0, 1).
    import skimage.data

    g = skimage.data.gravel().astype(np.float32) / 255
    return [np.ascontiguousarray(g[y:y + 160, x:x + 160]) for y in (0, 352) for x in (0, 352)]


def _check_provenance(r, vs):
    k, sy, sx = r.source_exemplar, r.source[..., 0], r.source[..., 1]
    assert (k >= 0).all()  # graph cut's several-exemplar default does not blend
    rebuilt = np.choose(k, [v[np.clip(sy, 0, v.shape[0] - 1), np.clip(sx, 0, v.shape[1] - 1)] for v in vs])
    np.testing.assert_array_equal(rebuilt, r.image)
    assert r.diagnostics["padding_pixels"] == 0


@pytest.mark.parametrize("method", ["graphcut", "quilting"])
@pytest.mark.parametrize("seed", [0, 1])
def test_every_view_gets_a_tenth(views, method, seed):
    # Four equal views: each one's target is a quarter; 10 % is the floor.
    with detectors(False):
        r = synth.synthesize_exemplars(views, 256, method=method, seed=seed)
    shares = r.diagnostics["exemplar_shares"]
    assert len(shares) == 4 and min(shares) >= 0.10, shares
    assert sum(shares) == pytest.approx(1.0)
    assert r.params["exemplar_groups"] is True
    _check_provenance(r, views)


@pytest.mark.parametrize("method,params", [("graphcut", {"patch": 24}), ("graphcut", {"patch": 24, "placement": "random"}),
                                           ("quilting", {"block": 16})])
def test_fixed_patches_balanced_and_deterministic(views, method, params):
    vs = [v[:48, :48] for v in views]
    with detectors(False):
        a = synth.synthesize_exemplars(vs, 96, method=method, seed=3, **params)
        b = synth.synthesize_exemplars(vs, 96, method=method, seed=3, **params)
    assert a.image.tobytes() == b.image.tobytes()
    assert np.array_equal(a.source_exemplar, b.source_exemplar)
    assert min(a.diagnostics["exemplar_shares"]) >= 0.10, a.diagnostics["exemplar_shares"]
    _check_provenance(a, vs)


def test_deficit_draw_skips_a_group_that_is_ahead():
    g = np.repeat(np.arange(3), 5)[None].repeat(4, 0)  # three 4x5 exemplars
    eg = ExemplarGroups(g)
    assert eg.boxes == [(0, 0, 4, 5), (0, 5, 4, 10), (0, 10, 4, 15)]
    eg.usage[:] = [30, 0, 0]  # group 0 holds it all: its deficit (30 + 6) / 3 - 30 < 0
    rng = np.random.default_rng(0)
    drawn = {eg.draw(6, rng) for _ in range(50)}
    assert drawn == {1, 2}
    # A group that is not allowed (its box cannot hold the block) is never drawn.
    assert {eg.draw(6, rng, [True, False, True]) for _ in range(50)} == {2}
    assert eg.draw(6, rng, [False, False, False]) is None


def test_counts_follow_the_output():
    g = np.repeat(np.arange(2), 3)[None].repeat(3, 0)
    eg = ExemplarGroups(g)
    eg.count(np.array([[0, 0], [1, 4], [2, 5]]))
    eg.count(np.array([[0, 0]]), -1)
    assert eg.usage.tolist() == [0, 2]
    assert eg.shares().tolist() == [0.0, 1.0]


@pytest.mark.parametrize("method", ["graphcut", "quilting", "pixel-fast"])
def test_bad_groups_are_refused(method):
    ex = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    with pytest.raises(ParameterError, match="exemplar_groups"):
        synth.synthesize(ex, 48, method=method, exemplar_groups=np.zeros((8, 8), np.int32), seed=0)


def test_searching_every_view_matches_better_than_one_view(views, monkeypatch):
    """Quilting searches every view for each block and draws among the candidates
    by their views' deficits: its overlaps match better than when the view is drawn
    first and searched alone (measured 23-35 % lower error on seeds 0-2), and every
    view still gets a tenth."""
    import synth.methods.quilting.core as core

    err = {}
    for mode in ("one", "all"):
        monkeypatch.setattr(core, "GROUP_SEARCH", mode)
        with detectors(False):
            r = synth.synthesize_exemplars(views, 256, method="quilting", seed=0)
        err[mode] = r.diagnostics["mean_overlap_error"]
        assert min(r.diagnostics["exemplar_shares"]) >= 0.10, r.diagnostics["exemplar_shares"]
        _check_provenance(r, views)
    assert err["all"] < 0.9 * err["one"], err


def test_coarse_level_on_a_large_atlas(views, monkeypatch):
    """An atlas of GROUP_COARSE_POSITIONS allowed blocks or more (four 256 px views)
    searches a coarse level first (issue 24: quilting as fast as graph cut there);
    here the threshold is lowered so that four 160 px views take that path. Every
    view keeps a tenth, the provenance stays exact, the bytes deterministic, and the
    overlaps match within a few per cent of the exact rule (measured 1-6 % worse on
    seeds 0-2)."""
    import synth.methods.quilting.core as core
    from synth.methods.quilting.search import BlockSearch

    coarse_picks = []
    pick_coarse = BlockSearch.pick_coarse
    monkeypatch.setattr(BlockSearch, "pick_coarse",
                        lambda self, *a, **k: coarse_picks.append(1) or pick_coarse(self, *a, **k))
    err, out, picks = {}, {}, {}
    for positions in (1 << 30, 1, 1):
        monkeypatch.setattr(core, "GROUP_COARSE_POSITIONS", positions)
        coarse_picks.clear()
        with detectors(False):
            r = synth.synthesize_exemplars(views, 256, method="quilting", seed=1)
        key = "exact" if positions > 1 else "coarse"
        assert out.setdefault(key, r.image.tobytes()) == r.image.tobytes()
        picks[key] = len(coarse_picks)
        err[key] = r.diagnostics["mean_overlap_error"]
        assert min(r.diagnostics["exemplar_shares"]) >= 0.10, r.diagnostics["exemplar_shares"]
        _check_provenance(r, views)
    # Every block but the first (nothing to match) searched the coarse level on the lowered
    # threshold, none on the default one.
    assert picks["exact"] == 0 and picks["coarse"] >= r.diagnostics["blocks"] - 1, picks
    assert err["coarse"] <= 1.25 * err["exact"], err


def test_pixel_fast_favours_the_lagging_views(views, monkeypatch):
    """Pixel-fast scales a lagging view's candidate distances by its share ratio at
    the coarse levels (issue 24): on seed 3 one of the four gravel views took 0 %
    without it (``_VIEW_FLOOR = 1`` turns it off: the former bytes), 20-30 % each
    with it (seeds 0-3 measured 20-30 %)."""
    import synth.methods.pixel_fast.levels as levels

    with detectors(False):
        r = synth.synthesize_exemplars(views, 256, method="pixel-fast", seed=3)
        monkeypatch.setattr(levels, "_VIEW_FLOOR", 1.0)
        off = synth.synthesize_exemplars(views, 256, method="pixel-fast", seed=3)
    assert min(r.diagnostics["exemplar_shares"]) >= 0.10, r.diagnostics["exemplar_shares"]
    assert min(off.diagnostics["exemplar_shares"]) < 0.10, off.diagnostics["exemplar_shares"]
    assert r.params["exemplar_groups"] is True
    _check_provenance(r, views)


def test_pixel_fast_view_penalty_follows_the_shares():
    from synth.methods.pixel_fast.levels import _VIEW_FLOOR, _Views

    g = np.repeat(np.arange(2), 4)[None].repeat(4, 0)  # two 4x4 views side by side
    g[:, 3] = -1  # a hidden column in view 0: its target is 12 of 28 pixels
    v = _Views(g, [(2, 4), (4, 8)])
    assert v.target.tolist() == pytest.approx([12 / 28, 16 / 28])
    # A coarse location takes its top-left pixel's view (no validity maps given here).
    assert v.levels[0].tolist() == [[0, 0, 1, 1], [0, 0, 1, 1]]
    S = np.zeros((2, 3, 2), np.int32)  # six output pixels, all from view 0 at level 1
    t = v.penalty(S, 1).reshape(4, 8)
    assert (t[:, :3] == 0).all() and (t[:, 3] == 0).all()  # view 0 is ahead; hidden: none
    assert np.allclose(t[:, 4:], _VIEW_FLOOR - 1.0)  # view 1 holds nothing: the floor
    S[0, :, 1] = 5  # half of them from view 1: ratio (1/2) / (16/28) = 7/8
    assert np.allclose(v.penalty(S, 1).reshape(4, 8)[:, 4:], 7 / 8 - 1.0)
    assert (v.penalty(S, 1).reshape(4, 8)[:, :3] == 0).all()  # view 0 at 7/6 of its share


def test_pixel_fast_groups_refuse_a_hole():
    ex = np.random.default_rng(0).random((32, 32), dtype=np.float32)
    hole = np.zeros((32, 32), bool)
    hole[10:20, 10:20] = True
    with pytest.raises(ParameterError, match="exemplar_groups"):
        synth.synthesize(ex, None, method="pixel-fast", mask=hole,
                         exemplar_groups=np.zeros((32, 32), np.int32), seed=0)


def test_searching_a_few_views(views, monkeypatch):
    """GROUP_SEARCH "few": each block searches the most lagging view and the view its
    overlap came from, each on its own spectra. Its overlaps match between those of
    "one" and "all" (measured on seeds 0-2: 0.73-0.84x "one"'s error, 1.06-1.12x
    "all"'s), every view keeps a tenth, the provenance stays exact, the bytes
    deterministic."""
    import synth.methods.quilting.core as core

    err, out = {}, {}
    for mode in ("one", "few", "all", "few"):
        monkeypatch.setattr(core, "GROUP_SEARCH", mode)
        with detectors(False):
            r = synth.synthesize_exemplars(views, 256, method="quilting", seed=0)
        assert out.setdefault(mode, r.image.tobytes() + r.source.tobytes()) == r.image.tobytes() + r.source.tobytes()
        err[mode] = r.diagnostics["mean_overlap_error"]
        assert min(r.diagnostics["exemplar_shares"]) >= 0.10, r.diagnostics["exemplar_shares"]
        _check_provenance(r, views)
    assert err["few"] < 0.9 * err["one"] and err["few"] <= 1.25 * err["all"], err


def test_several_exemplars_are_judged_side_by_side_not_as_the_atlas():
    # The detectors see the views laid side by side (pack_atlas(pad=0)) and the provenance in
    # that layout: the atlas's mirror padding is content of its own, against which four 128 px
    # views of a stone wall, synthesized with broken courses, read as "garbage" for every method.
    from pathlib import Path

    from synth.compose.exemplars import pack_atlas
    from texsynth.io import read_rgb

    path = Path(__file__).resolve().parents[1].parent / "shared" / "materials" / "stone_wall" / "color.png"
    if not path.is_file():
        pytest.skip(f"{path} not available")
    wall = read_rgb(path)
    vs = [np.ascontiguousarray(wall[y:y + 128, x:x + 128]) for y in (0, 128) for x in (0, 128)]
    side = pack_atlas(vs, pad=0)
    np.testing.assert_array_equal(side.image, wall[:256, :256])
    r = synth.synthesize(None, 384, exemplars=vs, method="graphcut", seed=1)
    assert r.flags["structure"] and not r.flags["garbage"], r.flags
    at = np.asarray(side.offsets)[r.source_exemplar]
    judged = synth.result.SynthesisResult(r.image, (r.source + at).astype(np.int32), "graphcut",
                                          params=r.params)
    assert synth.detect.failure_scores(judged, side.image) == pytest.approx(r.diagnostics["failure_scores"])
