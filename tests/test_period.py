"""synth.steps.period and graph cut's period-keeping placement (issue 24: brick courses kept).

A procedural running-bond brick (courses of 8 px, bricks of 16, a random tone
per brick and per-pixel noise, so the matching cost barely sees the 2 px
mortar) has the lattice (8, 8), (8, -8). Graph cut without the period places
copies at any offset and about half of its cut edges jog the courses; with it
every copy's offset differs from the first's by a lattice vector, so no cut
edge jogs (``phase_jogs`` counts exactly, the exemplar's period being exact).
"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import rand_ex, skimage_photo
from synth import graphcut, pixel_fast, quilt
from synth.steps.period import Lattice, PhaseTable, find_lattice, phase_jogs


def brick(side, course=8, length=16, seed=0):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:side, 0:side]
    row = yy // course
    shift = (xx + (length // 2) * (row % 2))
    tone = rng.random((row.max() + 2, shift.max() // length + 2))
    img = 0.35 + 0.4 * tone[row, shift // length] + 0.15 * rng.random((side, side))
    img[(yy % course < 2) | (shift % length < 2)] = 0.2
    return np.repeat(img[..., None], 3, -1).astype(np.float32)


def same_lattice(lat, vectors):
    """Whether ``lat`` generates the lattice of ``vectors`` (each basis in the other's lattice)."""
    other = Lattice(vectors[0], vectors[1], 1.0, 0)
    return (all(other.allows(*v) for v in (lat.b1, lat.b2))
            and all(lat.allows(*v) for v in vectors))


def test_lattice_of_running_bond():
    lat = find_lattice(brick(64))
    assert lat is not None and lat.b2 is not None
    assert same_lattice(lat, ((8, 8), (0, 16)))
    assert lat.tol == 0  # an exact period
    # Half a brick sideways or half a course down is off the lattice.
    assert not lat.allows(0, 8) and not lat.allows(4, 0) and lat.allows(8, -8)


def test_lattice_of_a_grid_and_of_stripes():
    yy, xx = np.mgrid[0:96, 0:96]
    grid = (((yy % 12) < 3) | ((xx % 20) < 3)).astype(np.float32)
    assert same_lattice(find_lattice(grid, channel_axis=None), ((12, 0), (0, 20)))
    stripes = ((xx % 10) < 3).astype(np.float32) + 0.1 * np.random.default_rng(0).random((96, 96))
    # Periodic along x only: multiples of the period across the stripes, any shift along them.
    lat = find_lattice(stripes, channel_axis=None)
    assert same_lattice(lat, ((0, 10), (1, 0)))
    assert bool(lat.allows(37, 20)) and not bool(lat.allows(0, 5))
    assert find_lattice(stripes.T.copy(), channel_axis=None).b2 == (10, 0)
    # At a coarser pyramid level the stripes' unit vector stays (a 2-D lattice's would not be whole).
    table = PhaseTable.of(Lattice((1, 0), (0, 10), 1.0, 0), scale=2)
    assert table.table.shape == (1, 5) and bool(table.allows(3, 5)) and not bool(table.allows(0, 2))


def test_stripes_out_of_phase_are_flagged_and_in_phase_are_not():
    # The phase rule of the detectors judges stripes too (synth.detect.detail.has_stripes):
    # pixel-fast without the period jogs about half of its cut edges here (0.46).
    ex = boards(96, 24)
    kept = pixel_fast(ex, 192, seed=1)
    free = pixel_fast(ex, 192, seed=1, period=False)
    sk, sf = kept.diagnostics["failure_scores"], free.diagnostics["failure_scores"]
    assert sk["phase_jog_share"] <= 0.01 and not kept.flags["structure"], sk["phase_jog_share"]
    assert sf["phase_jog_share"] > 0.25 and free.flags["structure"], sf["phase_jog_share"]


def boards(side, period=16, seed=0):
    """Formwork boards: a dark 2 px joint every ``period`` rows, straight across, on a smooth
    irregular ground (the rows between joints are no repeat of each other)."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    img = 0.5 + 0.6 * gaussian_filter(rng.standard_normal((side, side)), 3, mode="wrap")
    img += 0.05 * rng.random((side, side))
    img[np.arange(side) % period < 2] = 0.1
    return np.repeat(np.clip(img, 0, 1)[..., None], 3, -1).astype(np.float32)


@pytest.mark.parametrize("method,kw", [(graphcut, {}), (quilt, {"block": 16}), (pixel_fast, {})])
def test_every_method_keeps_the_joints_of_boards(method, kw):
    # Stripes (concrete_stained's formwork lines): with the period every cut keeps the joints
    # straight and whole; without it a sixth or more of the cut edges jog them (0.16-0.19
    # for graph cut and quilting: the matching cost alone keeps most joints on this ground).
    ex = boards(64)
    lat = find_lattice(ex)
    assert same_lattice(lat, ((16, 0), (0, 1)))
    kept, j = _jogs(method, ex, lat, **kw)
    assert kept.diagnostics["lattice"] is not None
    assert j[True]["cut_edges"] > 0 and j[True]["jog_share"] <= 0.01, j[True]
    assert j[False]["jog_share"] > 0.1, j[False]


@pytest.mark.parametrize("photo", ["grass", "gravel"])
def test_no_lattice_in_irregular_textures(photo):
    assert find_lattice(skimage_photo(photo, 160), channel_axis=None) is None
    assert find_lattice(rand_ex((96, 96, 3))) is None


def test_phase_jogs_counts_out_of_phase_cuts():
    lat = Lattice((8, 8), (8, -8), 1.0, 0)
    yy, xx = np.mgrid[0:32, 0:32]
    src = np.stack([yy, xx], -1)
    src[16:] += (8, 8)  # a lattice vector: in phase, no jog
    assert phase_jogs(src, lat)["jog_share"] == 0.0
    src[16:, :, 1] += 8  # now (8, 16): half a brick off
    j = phase_jogs(src, lat)
    assert j["cut_edges"] == 32 and j["jog_edges"] == 32 and j["in_phase_area"] == 0.5


@pytest.mark.parametrize("side,out", [(64, 128), (160, 192)])
def test_graphcut_keeps_courses(side, out):
    """Fixed patches (64 px exemplar) and the whole-exemplar placement (160 px)."""
    ex = brick(side)
    lat = find_lattice(ex)
    kept = graphcut(ex, out, tileable=True, seed=1)
    free = graphcut(ex, out, tileable=True, seed=1, period=False)
    assert kept.diagnostics["lattice"] is not None
    jk = phase_jogs(kept.source, lat, tileable=True)
    jf = phase_jogs(free.source, lat, tileable=True)
    assert jk["cut_edges"] > 0 and jk["jog_share"] == 0.0 and jk["in_phase_area"] == 1.0
    assert jf["jog_share"] > 0.2  # measured 0.45-0.58: the test shows the change has an effect


def test_irregular_exemplar_same_bytes():
    ex = skimage_photo("gravel", 64)
    a = graphcut(ex, 96, seed=3)
    b = graphcut(ex, 96, seed=3, period=False)
    assert a.diagnostics["lattice"] is None
    assert np.array_equal(a.image, b.image) and np.array_equal(a.source, b.source)


@pytest.mark.parametrize("shape", [(12, 12), (13, 9), (8, 17)])
def test_autocorrelation_is_the_overlap_normalised_sum(shape):
    """Against its definition, lag by lag: the sum over the overlap of the
    centred image and its shift, over the overlap's area, over lag 0's value
    (float64 throughout, so only round-off of the transforms separates them)."""
    from synth.steps.period import autocorrelation

    g = np.random.default_rng(3).random(shape)
    a = autocorrelation(g)
    h, w = shape
    c = g - g.mean()
    want = np.empty((h, w))
    for i, dy in enumerate(range(-(h // 2), h - h // 2)):
        for j, dx in enumerate(range(-(w // 2), w - w // 2)):
            p = c[max(0, -dy):h - max(0, dy), max(0, -dx):w - max(0, dx)]
            q = c[max(0, dy):h - max(0, -dy), max(0, dx):w - max(0, -dx)]
            want[i, j] = (p * q).sum() / p.size
    want /= want[h // 2, w // 2]
    assert a.shape == (h, w)
    np.testing.assert_allclose(a, want, atol=1e-12)


@pytest.mark.parametrize("b1,b2,tol", [((8, 8), (8, -8), 0), ((12, 5), (3, -17), 1), ((0, 20), (12, 0), 2)])
def test_phase_table_is_the_lattice(b1, b2, tol):
    lat = Lattice(b1, b2, 1.0, tol)
    table = PhaseTable.of(lat)
    dy, dx = np.mgrid[-90:90, -90:90]
    assert np.array_equal(table.allows(dy, dx), lat.allows(dy, dx))
    # A pyramid level's: the lattice halved where it stays integral, none where not.
    assert (PhaseTable.of(lat, 2) is None) == bool(np.any(np.array([b1, b2]) % 2))


@pytest.mark.parametrize("b1,b2,tol", [((8, 8), (8, -8), 0), ((12, 5), (3, -17), 1), ((0, 20), (12, 0), 2),
                                       ((0, 128), (256, 0), 2), ((0, 9), None, 1), ((1, 0), (0, 1), 0)])
@pytest.mark.parametrize("exact", [False, True])
def test_allows_grid_is_allows_on_the_grid(b1, b2, tol, exact):
    # Tabled lattices, one-axis and trivial ones (no table: the residual), grids smaller and
    # larger than a period, offsets of either sign.
    lat = Lattice(b1, b2, 1.0, tol)
    for (y0, x0), shape in [((0, 0), (1, 1)), ((-37, 5), (40, 300)), ((301, -999), (300, 7)),
                            ((-5, -260), (520, 260))]:
        iy, ix = np.ogrid[0:shape[0], 0:shape[1]]
        want = lat.residual(iy + y0, ix + x0) < 0.5 if exact else lat.allows(iy + y0, ix + x0)
        got = lat.allows_grid(y0, x0, shape, exact=exact)
        assert got.shape == shape and np.array_equal(got, want)


def test_phase_table_anchor_is_the_majority_phase():
    table = PhaseTable.of(Lattice((8, 8), (8, -8), 1.0, 0))
    rng = np.random.default_rng(0)
    i, j = rng.integers(-5, 5, (2, 700))
    oy = np.r_[3 + 8 * i + 8 * j, rng.integers(0, 64, 300)]
    ox = np.r_[5 + 8 * i - 8 * j, rng.integers(0, 64, 300)]
    a = table.anchor(oy, ox)
    assert table.allows(a[0] - 3, a[1] - 5)  # the 70 % phase, whatever representative


def _jogs(method, ex, lat, **kw):
    res = {m: method(ex, 128, tileable=True, seed=1, period=m, **kw) for m in (True, False)}
    return res[True], {m: phase_jogs(r.source, lat, tileable=True) for m, r in res.items()}


def test_quilting_keeps_courses():
    ex = brick(64)
    lat = find_lattice(ex)
    kept, j = _jogs(quilt, ex, lat, block=16)
    assert kept.diagnostics["lattice"] is not None
    assert j[True]["cut_edges"] > 0 and j[True]["jog_share"] == 0.0 and j[True]["in_phase_area"] == 1.0
    assert j[False]["jog_share"] > 0.2  # the change has an effect


def test_pixel_fast_keeps_courses():
    ex = brick(64)
    lat = find_lattice(ex)
    kept, j = _jogs(pixel_fast, ex, lat)
    assert kept.diagnostics["lattice"] is not None
    assert j[True]["cut_edges"] > 0 and j[True]["jog_share"] <= 0.02
    assert j[False]["jog_share"] > 0.2


@pytest.mark.parametrize("method", [quilt, pixel_fast])
def test_irregular_exemplar_same_bytes_quilting_pixel_fast(method):
    ex = skimage_photo("gravel", 64)
    a = method(ex, 96, seed=3)
    b = method(ex, 96, seed=3, period=False)
    assert a.diagnostics["lattice"] is None
    assert np.array_equal(a.image, b.image) and np.array_equal(a.source, b.source)


@pytest.mark.parametrize("b1,b2,tol", [((12, 12), (12, -12), 0), ((8, 0), (0, 6), 0), ((5, 2), (-1, 4), 1)])
def test_phase_table_covers_is_every_box(b1, b2, tol):
    table = PhaseTable.of(Lattice(b1, b2, 1.0, tol))
    ny, nx = table.table.shape
    big = np.tile(table.table, (2, 2))
    for hy in range(1, ny + 2):
        for hx in range(1, nx + 2):
            boxes = np.lib.stride_tricks.sliding_window_view(big, (min(hy, ny), min(hx, nx)))[:ny, :nx]
            every = bool(boxes.any(axis=(2, 3)).all())
            assert table.covers(hy, hx) == every, (hy, hx)


@pytest.mark.parametrize("tileable", [False, True])
def test_quilting_default_block_keeps_a_small_exemplars_period(tileable):
    # 32 px of 16 px periods: the 32 px default block has one position, out of phase
    # with the first block almost everywhere; the default shrinks to a block whose
    # positions hold an in-phase one for every block.
    ex = brick(32)
    lat = find_lattice(ex)
    assert lat is not None
    kept = quilt(ex, 96, seed=1, tileable=tileable)
    old = quilt(ex, 96, seed=1, tileable=tileable, block=32)  # a block given is kept
    assert kept.params["block"] < 32 == old.params["block"]
    j_kept, j_old = (phase_jogs(r.source, lat, tileable=tileable) for r in (kept, old))
    assert j_kept["cut_edges"] > 0 and j_kept["jog_share"] == 0.0
    assert j_old["jog_share"] > 0.5


def test_pixel_fast_fill_of_a_periodic_image_keeps_courses():
    """A 256 px running bond of 16 px courses with a hole: the fill keeps the known pixels'
    phase (their offset is 0), so no cut jogs the courses; without the lattice most do, and
    ``structure`` says so."""
    img = brick(256, course=16, length=32)
    yy, xx = np.mgrid[0:256, 0:256]
    hole = ((yy - 120) / 60.0) ** 2 + ((xx - 130) / 70.0) ** 2 < 1
    kept = pixel_fast(img, None, mask=hole, seed=1, blend="none")
    free = pixel_fast(img, None, mask=hole, seed=1, blend="none", period=False)
    assert kept.diagnostics["lattice"] is not None and free.diagnostics["lattice"] is None
    lat = find_lattice(img)
    j_kept, j_free = (phase_jogs(r.source, lat) for r in (kept, free))
    assert j_kept["cut_edges"] > 0 and j_kept["jog_share"] == 0.0
    assert j_free["jog_share"] > 0.3  # the change has an effect
    for r in (kept, free):
        assert np.array_equal(r.image[~hole], img[~hole])
    # A fill made without the image's period is judged by the phase of its cuts: broken.
    assert kept.diagnostics["failure_scores"]["phase_jog_share"] == -1.0 and not kept.flags["structure"]
    assert free.diagnostics["failure_scores"]["phase_jog_share"] > 0.25 and free.flags["structure"]


def test_graphcut_fill_of_a_periodic_image_keeps_courses(monkeypatch):
    """A 256 px brick wall with a hole: the covering pass and the refinement (its in-phase
    candidates, ``WholePatchFill.lattice_draw``) place every copy in phase, and the known
    pixels stay."""
    from synth.methods.graphcut import wholepatch

    img = brick(256)
    yy, xx = np.mgrid[0:256, 0:256]
    hole = ((yy - 120) / 60.0) ** 2 + ((xx - 130) / 70.0) ** 2 < 1
    drawn = []
    orig = wholepatch.WholePatchFill.lattice_draw

    def spy(self, *a, **k):
        drawn.append(orig(self, *a, **k))
        return drawn[-1]

    monkeypatch.setattr(wholepatch.WholePatchFill, "lattice_draw", spy)
    r = graphcut(img, None, mask=hole, seed=1)
    assert r.diagnostics["lattice"] is not None and r.diagnostics["refine_patches"] > 0
    assert any(d is not None for d in drawn)  # the refinement drew among in-phase candidates
    assert np.array_equal(r.image[~hole], img[~hole])
    # The cut's provenance (before the blend), judged by the lattice the fill kept.
    cut = graphcut(img, None, mask=hole, seed=1, blend="none").source
    b1, b2 = r.diagnostics["lattice"]
    j = phase_jogs(cut, Lattice(tuple(b1), tuple(b2), 1.0, 0))
    assert j["cut_edges"] > 0 and j["jog_share"] == 0.0


@pytest.mark.parametrize("method", [graphcut, quilt, pixel_fast])
def test_a_tileable_size_off_the_period_warns_and_names_one_on_it(method):
    # The running bond's lattice (8, 8), (0, 16) holds (h, 0) and (0, w) for multiples of 16 only:
    # a 100 px tileable output jogs its courses at the wrap, whatever the method; 96 px does not.
    from synth.detect import result_warnings
    from texcore.params import InputWarning

    ex = brick(64)
    with pytest.warns(InputWarning, match=r"a tileable 100x100 output holds no whole number of the exemplar's periods.*"
                                          r"a size of 96x96 keeps them"):
        res = method(ex, 100, tileable=True, seed=1)
    assert res.diagnostics["period_size"] == [96, 96]
    if res.flags["structure"]:
        assert any("--size of 96x96" in line for line in result_warnings(res))
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", InputWarning)
        assert "period_size" not in method(ex, 96, tileable=True, seed=1).diagnostics
        assert "period_size" not in method(ex, 100, seed=1).diagnostics  # not tileable: no wrap


def test_cli_says_which_tileable_size_keeps_the_period(tmp_path, capsys):
    from texsynth.cli import main
    from texsynth.io import write_image

    ex = str(write_image(tmp_path / "brick.png", brick(64)))
    assert main(["synth", ex, "-o", str(tmp_path / "out.png"), "--size", "100", "--tileable", "--seed", "1"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert any("a tileable 100x100 output" in line and "a --size of 96x96 keeps them" in line for line in err), err
    assert all(len(line) < 160 for line in err)


@pytest.mark.parametrize("hole_kind", ["blob", "stroke"])
@pytest.mark.parametrize("method", [graphcut, pixel_fast])
def test_a_fill_reads_the_period_of_its_known_pixels_whatever_the_hole_holds(hole_kind, method):
    # The running bond with an 18-25 % hole painted white: the known pixels' lattice is the
    # image's (the same offsets in phase), and the fill keeps it (no cut jogs a course; pixel-fast's
    # exact Efros-Leung start is moved into the known pixels' phase).
    img = brick(128)
    yy, xx = np.mgrid[0:128, 0:128]
    hole = (np.hypot(yy - 64, xx - 64) < 30) if hole_kind == "blob" else (np.abs(yy - xx) < 14)
    painted = img.copy()
    painted[hole] = 1.0
    truth = find_lattice(img)
    lat = find_lattice(painted, known=~hole)
    dy, dx = np.mgrid[-40:41, -40:41]
    assert lat is not None and np.array_equal(lat.allows(dy, dx), truth.allows(dy, dx))
    res = method(painted, None, mask=hole, seed=1, blend="none")
    assert phase_jogs(res.source, truth)["jog_share"] == 0.0


def test_a_pixel_fast_fill_of_large_blocks_starts_in_the_known_pixels_phase():
    # stone_wall's 256 px map (lattice (64, -64), (64, 64)) with a painted blob: pixel-fast's exact
    # Efros-Leung start knew no period and its correction found no in-phase candidate inside the
    # hole (0.96 of the cut edges out of phase with the smoothly continued image's lattice, 0.26
    # with the known pixels'); started in phase, no cut jogs. Its seamless band the same (0.97).
    from pathlib import Path

    from synth.compose.seamless import make_tileable
    from texsynth.io import read_rgb

    path = Path(__file__).resolve().parents[1].parent / "shared" / "materials" / "stone_wall" / "color.png"
    if not path.exists():
        pytest.skip(f"{path} not available")
    img = read_rgb(path)
    truth = find_lattice(img)
    yy, xx = np.mgrid[0:256, 0:256]
    hole = np.hypot(yy - 128, xx - 128) < 43
    painted = img.copy()
    painted[hole] = 1.0
    res = pixel_fast(painted, None, mask=hole, seed=0, blend="none")
    assert phase_jogs(res.source, truth)["jog_share"] == 0.0
    band = make_tileable(img, method="pixel-fast", seed=0)
    assert phase_jogs(band.source, truth, tileable=True)["jog_share"] == 0.0
