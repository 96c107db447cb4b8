"""Whole-cell synthesis of the cobbles material (synth.compose.cells)."""
import numpy as np
import pytest

from synth.compose.cells import _without_slivers, stone_cells, synthesize_cells
from synth.detect import detectors


@pytest.fixture(scope="module")
def cobbles():
    from texsynth.bundled import load_material

    return {n: img for n, (img, _) in load_material().items()}


def _run(maps, size=(96, 128), seed=1, **kw):
    with detectors(False):
        return synthesize_cells(maps, size, seed=seed, **kw)


def _output_stones(src, labels):
    """Every output stone: a torus component of pixels sourced from an exemplar stone."""
    lab = labels[src[..., 0], src[..., 1]]
    comp, sizes, _ = stone_cells((lab >= 0).astype(np.float32), exemplar_tileable=True)
    return lab, comp, sizes


def _continued(src, shape):
    """(H, W, 2): the right / lower neighbour continues the pixel's copy (on both tori)."""
    h, w = shape
    out = np.empty(src.shape[:2] + (2,), bool)
    for k, (dy, dx) in enumerate(((0, 1), (1, 0))):
        t = np.roll(src, (-dy, -dx), (0, 1))
        out[..., k] = ((t[..., 0] - src[..., 0]) % h == dy) & ((t[..., 1] - src[..., 1]) % w == dx)
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_every_stone_whole_and_apart(cobbles, seed):
    m = _run(cobbles, seed=seed)  # 96 x 128: not a multiple of the exemplar's 128 px
    src = m.result.source
    labels, areas, _ = stone_cells(cobbles["height"])
    lab, comp, sizes = _output_stones(src, labels)
    cont = _continued(src, labels.shape)
    assert sizes.size >= 20  # a 96x128 output of stones of ~450 px, a third mortar
    for k in range(sizes.size):
        sel = comp == k
        # One exemplar stone, all of it, each pixel once, one copy: a stone touching
        # another would join its component (no mortar between), a cut one would be short
        # of its area. Components are taken on the torus: across the wrap edges too.
        assert np.unique(lab[sel]).size == 1 and sizes[k] == areas[lab[sel][0]]
        assert np.unique(src[sel][:, 0] * labels.shape[1] + src[sel][:, 1]).size == sizes[k]
        inner = sel & np.roll(sel, -1, 1), sel & np.roll(sel, -1, 0)
        assert cont[..., 0][inner[0]].all() and cont[..., 1][inner[1]].all()
    # Slivers (under min_width, 10 px, across) are not used; the exemplar has seven.
    kept, kept_areas = _without_slivers(labels, areas, 10)
    sliver = (labels >= 0) & (kept < 0)
    assert kept_areas.size == areas.size - 7 and not sliver[src[..., 0], src[..., 1]].any()


def test_maps_exact_and_deterministic(cobbles):
    a, b = _run(cobbles, seed=3), _run(cobbles, seed=3)
    src = a.result.source
    assert src.shape == (96, 128, 2) and src.min() >= 0
    for n, ex in cobbles.items():
        assert a.maps[n].dtype == ex.dtype
        assert np.array_equal(a.maps[n], ex[src[..., 0], src[..., 1]])
        assert np.array_equal(a.maps[n], b.maps[n])
    assert not np.array_equal(src, _run(cobbles, seed=4).result.source)
    d = a.result.diagnostics
    assert d["stones"] > d["gap_stones"] >= 0 and 0 < d["mortar_share"] < 1


def test_copies_out_of_phase(cobbles):
    # Copies in phase would repeat the exemplar (a lattice of copies): every two lie apart.
    for sep, apart in ((16, True), (0, False)):
        offs = np.array(_run(cobbles, size=160, seed=5, separation=sep, candidates=8)
                        .result.diagnostics["copy_offsets"])
        d = np.abs(offs[:, None] - offs[None]) % 128
        d = np.minimum(d, 128 - d)
        dist = np.hypot(d[..., 0], d[..., 1])[np.triu_indices(len(offs), 1)]
        assert len(offs) == 9 and (dist.min() >= 16) == apart


def test_exemplar_not_tileable_drops_edge_stones(cobbles):
    labels, areas, _ = stone_cells(cobbles["height"], exemplar_tileable=False)
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    assert (edge == -1).all() and areas.size < stone_cells(cobbles["height"])[1].size
    m = _run(cobbles, size=64, exemplar_tileable=False)
    src = m.result.source
    assert (labels[src[..., 0], src[..., 1]] >= -1).all()
    used = np.unique(labels[src[..., 0], src[..., 1]])
    assert used.size > 1  # stones from the interior only (the border ones are -1 now)


def test_bad_input(cobbles):
    with pytest.raises(ValueError, match="no 'height' map"):
        synthesize_cells({"color": cobbles["color"]}, 64)
    with pytest.raises(ValueError, match="margin"):
        synthesize_cells(cobbles, 64, margin=0)
    with pytest.raises(ValueError, match="not the size"):
        synthesize_cells({"color": cobbles["color"][:64], "height": cobbles["height"]}, 64)
    with pytest.raises(ValueError, match="no stone"):
        synthesize_cells({"height": np.zeros((32, 32), np.float32)}, 64)
    with pytest.raises(ValueError, match="level"):
        stone_cells(cobbles["height"], level=1.5)
