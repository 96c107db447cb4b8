"""Wang and corner tile sets: seamless adjacencies, provenance, layout, composition, the CLI."""
from __future__ import annotations

import json

import numpy as np
import pytest

import synth
from mapping import wang as mw
from mapping.tiling import Z_LIMIT
from synth.compose.wang import required_side, tile_codes
from texsynth.cli import main

T = 32
KINDS_METHODS = [(k, m) for k in ("edge", "corner") for m in ("graphcut", "quilting")]


def _grass(size=96):
    import skimage.data as skd

    return np.ascontiguousarray(skd.grass()[:size, :size].astype(np.float32) / 255.0)


@pytest.fixture(scope="module")
def exemplar():
    return _grass()


@pytest.fixture(scope="module")
def sets(exemplar):
    return {(k, m): synth.wang_tiles(exemplar, tile=T, kind=k, method=m, colors=2, seed=3) for k, m in KINDS_METHODS}


@pytest.mark.parametrize("kind,method", KINDS_METHODS)
def test_every_legal_adjacency_passes_the_tiling_rule(sets, kind, method):
    ts = sets[kind, method]
    res = mw.check_set(ts.images(), kind, 2)
    assert res["count"] == len(mw.legal_pairs(kind, 2)) == (256 if kind == "edge" else 128)
    assert res["all_ok"], [r for r in res["pairs"] if not r["ok"]][:3]
    assert res["worst_z"] <= Z_LIMIT or all(r["ok"] for r in res["pairs"])


@pytest.mark.parametrize("kind", ["edge", "corner"])
def test_illegal_adjacencies_are_caught(kind):
    # The control, so that the passing test above can fail: tiles put side by
    # side against their colours show a step the rule sees. A smooth exemplar
    # (periodic noise), where a step stands out of the interior's spread; on
    # grass at 32 px the interior's own cuts and noise hide most of them.
    from mapping.procedural import periodic_noise

    ex = periodic_noise((96, 96), period=(6, 6), seed=0, channels=3)
    ts = synth.wang_tiles(ex, tile=T, kind=kind, colors=2, seed=3)
    imgs, codes = ts.images(), ts.codes
    e, w = (1, 3) if kind == "edge" else (2, 3)  # edge: E against W; corner: SE against SW
    pairs = [(a, b) for a in range(16) for b in range(16) if codes[a, e] != codes[b, w]]
    fails = [_pair_reference(imgs[a], imgs[b])[-1]["z"] > Z_LIMIT for a, b in pairs]
    assert np.mean(fails) > 0.3
    assert mw.check_set(imgs, kind, 2)["all_ok"]


def _pair_reference(left, right, scales=3):
    """The wrap rule on the two tiles side by side, as written out: column jumps of the pair, the
    one between the tiles against the rest, then the pair box-halved along the columns."""
    from mapping.tiling import MIN_PAIRS, _pair_stats
    from texcore.resample import area_resize

    cur = np.concatenate([left, right], axis=1).astype(np.float64)
    cur = cur[..., None] if cur.ndim == 2 else cur
    seam, rows = left.shape[1], []
    for _ in range(scales):
        d = cur[:, 1:] - cur[:, :-1]
        jumps = (d * d).mean(axis=(0, 2))
        rows.append(_pair_stats(np.delete(jumps, seam - 1), float(jumps[seam - 1])))
        if seam % 2 or seam - 1 < MIN_PAIRS:
            break
        cur = area_resize(cur, cur.shape[0], cur.shape[1] // 2)
        seam //= 2
    return rows


@pytest.mark.parametrize("kind", ["edge", "corner"])
def test_check_set_scores_each_join_as_the_pair_side_by_side(sets, kind):
    # check_set reads each tile's column jumps once for all its joins: the same scores, every join
    # and scale, as the rule applied to the two tiles concatenated.
    imgs = sets[kind, "graphcut"].images()
    res = mw.check_set(imgs, kind, 2)
    for r in res["pairs"]:
        a, b = imgs[r["a"]], imgs[r["b"]]
        if r["direction"] == "v":
            a, b = a.T, b.T
        ref = _pair_reference(a, b)
        assert r["z"] == pytest.approx(ref[0]["z"], rel=1e-5, abs=1e-6)
        assert r["worst_z"] == pytest.approx(max(x["z"] for x in ref), rel=1e-5, abs=1e-6)
        assert r["ratio"] == pytest.approx(ref[0]["ratio"], rel=1e-5)


@pytest.mark.parametrize("kind,method", KINDS_METHODS)
def test_shared_edges_are_the_same_pixels_in_every_tile(sets, kind, method):
    ts = sets[kind, method]
    imgs, src = ts.images(), ts.sources()
    # Tiles with the same colour(s) on a side have identical pixels along it:
    # edge tiles on the side's row but its two corner pixels, corner tiles on
    # the whole side (corners included).
    sides = {"n": (0, np.s_[0, :]), "e": (1, np.s_[:, -1]), "s": (2, np.s_[-1, :]), "w": (3, np.s_[:, 0])}
    for name, (slot, line) in sides.items():
        if kind == "edge":
            key = ts.codes[:, slot]
            inner = np.s_[1:-1]
        else:
            pair = {"n": (0, 1), "e": (1, 2), "s": (3, 2), "w": (0, 3)}[name]
            key = ts.codes[:, pair[0]] * 2 + ts.codes[:, pair[1]]
            inner = np.s_[:]
        for value in np.unique(key):
            lines = np.stack([imgs[k][line][inner] for k in np.nonzero(key == value)[0]])
            assert (lines == lines[0]).all(), (name, value)
    # Across every legal adjacency the pixels are exemplar neighbours, except
    # where sources meet: edge tiles at the two corner pixels, corner tiles
    # where the edge's shared cut crosses it (in the edge's middle half).
    for direction, a, b in mw.legal_pairs(kind, 2):
        if direction == "h":
            off = src[b][:, 0] - src[a][:, -1] - [0, 1]
        else:
            off = src[b][0, :] - src[a][-1, :] - [1, 0]
        broken = np.nonzero(off.any(axis=-1))[0]
        if kind == "edge":
            assert set(broken) <= {0, T - 1}, (direction, a, b, broken)
        else:
            assert len(broken) <= 3 and all(T // 4 <= i < 3 * T // 4 for i in broken), (direction, a, b, broken)


@pytest.mark.parametrize("kind,method", KINDS_METHODS)
def test_provenance_per_tile(sets, exemplar, kind, method):
    ts = sets[kind, method]
    assert len(ts.tiles) == 16 and np.array_equal(ts.codes, mw.tile_codes(2))
    labels = np.arange(exemplar.size, dtype=np.int32).reshape(exemplar.shape)
    cut = ts.apply(labels)
    for k, t in enumerate(ts.tiles):
        r, c = t.source[..., 0], t.source[..., 1]
        assert (t.source >= 0).all() and t.diagnostics["blended"] == 0
        assert np.array_equal(t.image, exemplar[r, c])      # every pixel an exemplar pixel
        assert np.array_equal(cut[k], labels[r, c])          # a material map follows it
        assert t.diagnostics["colors"] == dict(zip(("n", "e", "s", "w") if kind == "edge"
                                                   else ("nw", "ne", "se", "sw"), ts.codes[k].tolist()))
        assert t.seam_cost.shape == (T, T, 2) and t.diagnostics["seam_cost"] == pytest.approx(
            float(t.seam_cost.sum()), rel=1e-4)
    # Each tile has its own interior: no two tiles are the same image.
    flat = ts.images().reshape(16, -1)
    assert len({row.tobytes() for row in flat}) == 16


def test_same_seed_same_set(exemplar, sets):
    again = synth.wang_tiles(exemplar, tile=T, kind="corner", colors=2, seed=3)
    assert np.array_equal(again.images(), sets["corner", "graphcut"].images())


@pytest.mark.parametrize("kind", ["edge", "corner"])
@pytest.mark.parametrize("seed", [0, 1, 7, 12345])
def test_layout_never_places_mismatched_colours(kind, seed):
    ids = mw.layout(kind, 2, (100, 100), origin=(-37, 11), seed=seed)
    c = mw.tile_codes(2)[ids]
    if kind == "edge":
        assert (c[:, :-1, 1] == c[:, 1:, 3]).all() and (c[:-1, :, 2] == c[1:, :, 0]).all()
    else:
        assert (c[:, :-1, 1] == c[:, 1:, 0]).all() and (c[:, :-1, 2] == c[:, 1:, 3]).all()
        assert (c[:-1, :, 3] == c[1:, :, 0]).all() and (c[:-1, :, 2] == c[1:, :, 1]).all()
    # Every tile is used, about equally (a hash, not a fixed pattern): 10 000 draws of 16.
    counts = np.bincount(ids.ravel(), minlength=16)
    assert counts.min() > 0.7 * 625 and counts.max() < 1.3 * 625
    assert not np.array_equal(ids, mw.layout(kind, 2, (100, 100), origin=(-37, 11), seed=seed + 1))


def test_synth_and_mapping_number_tiles_alike():
    for c in (2, 3):
        assert np.array_equal(tile_codes(c), mw.tile_codes(c))
        assert np.array_equal(mw.tile_index(mw.tile_codes(c), c), np.arange(c ** 4))


@pytest.mark.parametrize("kind", ["edge", "corner"])
def test_hash_layout_gives_a_coordinate_the_same_tile_whatever_the_region(sets, kind):
    tiles = sets[kind, "quilting"].images()
    big = mw.compose(tiles, kind, 2, (7 * T, 9 * T), origin=(-3 * T, -2 * T), seed=5)
    for (y, x), (h, w) in [((5, 7), (40, 70)), ((-3 * T, -2 * T), (T, T)), ((2 * T + 3, 5 * T - 1), (17, 3))]:
        part = mw.compose(tiles, kind, 2, (h, w), origin=(y, x), seed=5)
        oy, ox = y + 3 * T, x + 2 * T
        assert np.array_equal(part, big[oy:oy + h, ox:ox + w])
    bands = np.concatenate([b for _, b in mw.compose_bands(tiles, kind, 2, (100, 50), origin=(9, -4), seed=5,
                                                           band=13)])
    assert np.array_equal(bands, mw.compose(tiles, kind, 2, (100, 50), origin=(9, -4), seed=5))


def test_periodic_layout_wraps():
    ids = mw.layout("edge", 3, (12, 8), seed=2, period=(4, 4))
    assert np.array_equal(ids[:4], ids[8:12]) and np.array_equal(ids[:, :4], ids[:, 4:8])
    c = mw.tile_codes(3)[ids[:4, :4]]
    # The block's east side matches its west side, its south side its north side.
    assert (c[:, -1, 1] == c[:, 0, 3]).all() and (c[-1, :, 2] == c[0, :, 0]).all()


def test_repeat_score_sees_the_lattice(sets):
    ts = sets["corner", "graphcut"]
    tile = ts.tiles[0].image
    repeated = mw.repeat_score(np.tile(tile, (8, 8)), T)
    laid = mw.repeat_score(mw.compose(ts.images(), "corner", 2, (8 * T, 8 * T), seed=0), T)
    assert repeated["peak"] == pytest.approx(1.0, abs=1e-6)
    assert laid["peak"] < 0.5


# -- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs,word", [({"colors": 1}, "colors"), ({"tile": 64}, "larger than"),
                                         ({"tile": 30}, "multiple of 4"), ({"kind": "hex"}, "kind")])
def test_bad_parameters_raise(exemplar, kwargs, word):
    with pytest.raises(ValueError, match=word):
        synth.wang_tiles(exemplar, **{"tile": T, **kwargs})


def test_exemplar_too_small_for_the_set():
    ex = _grass(required_side(T))  # one window fits: not 2 distinct sources per colour
    with pytest.raises(ValueError, match="too small for a corner set"):
        synth.wang_tiles(ex, tile=T, kind="corner")


def _write(tmp_path, name, img):
    from texsynth.io import write_image

    return str(write_image(tmp_path / name, img))


@pytest.mark.parametrize("args,word", [
    (["--colors", "1"], "--colors must be at least 2"),
    (["--tile", "64"], "--tile 64 is larger than"),
    (["--tile", "18"], "multiple of 4"),
    (["--compose", "0x5"], "--compose must be at least 1x1"),
])
def test_cli_bad_input_is_one_line_exit_2_nothing_written(tmp_path, capsys, exemplar, args, word):
    ex = _write(tmp_path, "ex.png", exemplar)
    out = tmp_path / "set"
    assert main(["wang", ex, "-o", str(out), "-q", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("texsynth: error:") and word in err[0], err
    assert not out.exists()


def test_cli_set_output_must_be_a_folder(tmp_path, capsys, exemplar):
    ex = _write(tmp_path, "ex.png", exemplar)
    assert main(["wang", ex, "-o", str(tmp_path / "floor.png"), "-q"]) == 2
    assert "add --compose" in capsys.readouterr().err
    assert not (tmp_path / "floor.png").exists()


def test_cli_exemplar_too_small(tmp_path, capsys):
    ex = _write(tmp_path, "small.png", _grass(24))
    assert main(["wang", ex, "-o", str(tmp_path / "set"), "-q", "--tile", "16"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "too small for a tile set" in err[0]
    assert not (tmp_path / "set").exists()


def test_cli_set_check_compose_render(tmp_path, capsys, exemplar):
    from texsynth.io import read_image

    ex = _write(tmp_path, "ex.png", exemplar)
    height = _write(tmp_path, "height.png", exemplar[::-1].copy())
    out = tmp_path / "set"
    assert main(["wang", ex, "-o", str(out), "-q", "--tile", str(T), "--with", f"height={height}"]) == 0
    meta = json.loads((out / "wang.json").read_text())
    # The defaults: a corner set of three colours (at two the tile grid shows on most exemplars).
    assert meta["kind"] == "corner" and meta["colors"] == 3 and len(meta["tiles"]) == 81
    assert meta["tiles"][7]["colors"] == {"nw": 0, "ne": 0, "se": 2, "sw": 1}  # 7 = 0021 in base 3
    assert read_image(out / "atlas.png").shape[:2] == (9 * T, 9 * T)
    prov = np.load(out / "provenance.npz")["source"]
    h = read_image(out / "tile_06-height.png")
    assert np.array_equal(h, exemplar[::-1][prov[6][..., 0], prov[6][..., 1]])  # the map follows the colour
    first = (out / "tile_03.png").read_bytes()
    assert main(["wang", ex, "-o", str(tmp_path / "again"), "-q", "--tile", str(T)]) == 0
    assert (tmp_path / "again" / "tile_03.png").read_bytes() == first  # same seed, same bytes

    capsys.readouterr()
    assert main(["tiling", "--wang", str(out)]) == 0
    text = capsys.readouterr().out
    assert "1458 legal adjacencies" in text and "every adjacency is seamless" in text

    floor = tmp_path / "floor.png"
    assert main(["wang", str(out), "--compose", "200x120", "--origin", "-5,7", "-o", str(floor), "-q"]) == 0
    img = read_image(floor)
    tiles = np.stack([read_image(out / f"tile_{k:02d}.png") for k in range(81)])
    assert np.array_equal(img, mw.compose(tiles, "corner", 3, (120, 200), origin=(7, -5), seed=0))
    assert read_image(tmp_path / "floor-height.png").shape[:2] == (120, 200)

    plane = tmp_path / "plane.png"
    assert main(["render", "--shape", "plane", "--wang", str(out), "--wang-tiles", "4", "--size", "64x48",
                 "-o", str(plane), "-q"]) == 0
    assert read_image(plane).shape[:2] == (48, 64)
    assert main(["render", "--wang", str(out), str(floor), "-o", str(plane), "-q"]) == 2


def test_cli_tiling_wang_fails_on_a_broken_set(tmp_path, capsys, exemplar):
    from texsynth.io import write_image

    ex = _write(tmp_path, "ex.png", exemplar)
    out = tmp_path / "set"
    assert main(["wang", ex, "-o", str(out), "-q", "--tile", str(T), "--kind", "edge"]) == 0
    # Swap two tiles' pixels: their colours no longer describe their edges.
    t5 = (out / "tile_05.png").read_bytes()
    (out / "tile_05.png").write_bytes((out / "tile_10.png").read_bytes())
    (out / "tile_10.png").write_bytes(t5)
    write_image(out / "tile_00.png", np.tile(np.linspace(0, 1, T, dtype=np.float32), (T, 1)))
    capsys.readouterr()
    assert main(["tiling", "--wang", str(out)]) == 1
    assert "FAIL" in capsys.readouterr().out
    assert main(["tiling", "--wang", str(tmp_path / "nope")]) == 2


def test_cli_wang_says_when_joins_of_its_set_show_a_seam(tmp_path, capsys, monkeypatch, exemplar):
    real = synth.wang_tiles

    def broken(*args, **kwargs):  # a set whose tile 0 is a ramp: a step at each of its joins
        ts = real(*args, **kwargs)
        ts.tiles[0].image = np.tile(np.linspace(0, 1, T, dtype=np.float32), (T, 1))
        return ts

    ex = _write(tmp_path, "ex.png", exemplar)
    out = tmp_path / "set"
    assert main(["wang", ex, "-o", str(out), "--tile", str(T), "--colors", "2"]) == 0
    assert "warning" not in capsys.readouterr().err
    assert json.loads((out / "wang.json").read_text())["joins"]["with_seam"] == 0
    monkeypatch.setattr(synth, "wang_tiles", broken)
    assert main(["wang", ex, "-o", str(tmp_path / "bad"), "--tile", str(T), "--colors", "2"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    joins = json.loads((tmp_path / "bad" / "wang.json").read_text())["joins"]
    assert joins["count"] == 128 and joins["with_seam"] >= 1 and joins["worst"][0]["worst_z"] > Z_LIMIT
    assert err == [f"texsynth: warning: {joins['with_seam']} of 128 tile joins show a seam (seams): "
                   "try a smaller --tile"]
    # Composing from the saved set says so again; -q says nothing.
    assert main(["wang", str(tmp_path / "bad"), "--compose", "40x40", "-o", str(tmp_path / "f.png")]) == 0
    assert "tile joins show a seam" in capsys.readouterr().err
    assert main(["wang", ex, "--compose", "40x40", "-o", str(tmp_path / "g.png"), "-q", "--tile", str(T)]) == 0
    assert capsys.readouterr().err == ""


def test_wang_says_when_the_cuts_inside_its_tiles_show(tmp_path, capsys, exemplar):
    # Every join of a set may match while the cuts inside its tiles show (a soft material's copies
    # meeting in steps, flat cells cut straight along the forced bands): a sample of the tiled plane
    # is scored. Grass's set is clean; the same set with each tile's copies shuffled in 8 px blocks
    # is not.
    import copy

    from texsynth.commands.wang import judge_surface

    grass = synth.wang_tiles(exemplar, tile=T, colors=2, seed=3)
    clean = judge_surface(grass, exemplar)
    assert clean["side"] == 8 * T and not clean["with_seams"] and clean["seam_ratio"] < clean["threshold"]
    rng = np.random.default_rng(0)
    shuffled = copy.deepcopy(grass)
    for t in shuffled.tiles:
        for y in range(0, T, 8):
            for x in range(0, T, 8):
                oy, ox = rng.integers(0, exemplar.shape[0] - 8, 2)
                t.source[y:y + 8, x:x + 8] = np.stack(np.mgrid[oy:oy + 8, ox:ox + 8], -1)
    cut = judge_surface(shuffled, exemplar)
    assert cut["with_seams"] and cut["seam_ratio"] > 1.2 * cut["threshold"]
    # From the command line: brick courses jogging at a tile off the period (see below); composing from
    # the saved set says so again, -q says nothing.
    from test_period import brick

    ex = _write(tmp_path, "brick.png", brick(96))
    line = "texsynth: warning: cuts inside the tiles show (seams): try another --method or --tile"
    assert main(["wang", ex, "-o", str(tmp_path / "off"), "--tile", "36"]) == 0
    assert line in capsys.readouterr().err.splitlines()
    assert json.loads((tmp_path / "off" / "wang.json").read_text())["surface"]["with_seams"]
    assert main(["wang", str(tmp_path / "off"), "--compose", "40x40", "-o", str(tmp_path / "f.png")]) == 0
    assert line in capsys.readouterr().err.splitlines()
    assert main(["wang", str(tmp_path / "off"), "--compose", "40x40", "-o", str(tmp_path / "g.png"), "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_cli_wang_in_size_resizes_the_exemplar_and_its_maps(tmp_path, capsys, exemplar):
    # As texsynth synth --in-size: the set is cut from the exemplar resized first, its maps with it; a
    # saved set is composed at its own size.
    ex = _write(tmp_path, "ex.png", exemplar)  # 96 px
    height = _write(tmp_path, "h.png", exemplar[..., None].repeat(3, -1) if exemplar.ndim == 2 else exemplar)
    out = tmp_path / "set"
    assert main(["wang", ex, "-o", str(out), "--tile", str(T), "--colors", "2", "--in-size", "64",
                 "--with", f"height={height}", "-q"]) == 0
    meta = json.loads((out / "wang.json").read_text())
    src = np.load(out / "provenance.npz")["source"]
    assert meta["tile"] == T and src.max() < 64  # every source in the 64 px exemplar
    assert main(["wang", str(out), "--compose", "40x40", "-o", str(tmp_path / "f.png"), "--in-size", "32"]) == 2
    assert "saved set" in capsys.readouterr().err


def test_report_large_surface_section(exemplar):
    from texsynth.report import large_surface_section

    html = large_surface_section("grass", exemplar, seed=0, tile=32, tiles_across=4)
    assert html.count("<img") == 2 and "repeat score 1.00" in html
    assert "81 corner tiles (3 colours)" in html  # the default set, as texsynth wang builds it
    assert "every legal adjacency passes" in html
    assert "too small" in large_surface_section("tiny", exemplar[:40, :40])


@pytest.mark.parametrize("kind", ["edge", "corner"])
def test_a_regular_exemplar_keeps_its_period_across_every_cut(kind):
    # test_period's running bond (lattice (8, 8), (0, 16)), whose period a 32 px tile holds: without
    # the period the cuts of a composed surface jog its courses, with it no cut does, inside a tile
    # or between tiles (phase_jogs counts exactly: the period is exact).
    from synth.steps.period import find_lattice, phase_jogs
    from test_period import brick

    ex = brick(96)
    lat = find_lattice(ex)
    share = {}
    for period in (True, False):
        ts = synth.wang_tiles(ex, tile=T, kind=kind, period=period, colors=2, seed=3)
        src = mw.compose(ts.sources(), kind, 2, (8 * T, 8 * T), seed=1)
        share[period] = phase_jogs(src, lat)["jog_share"]
        assert (ts.diagnostics["lattice"] is not None) == period
    assert share[True] == 0.0
    assert share[False] > 0.2


def test_a_tile_off_the_period_warns_and_names_one_on_it():
    from synth.steps.period import find_lattice
    from test_period import brick
    from texcore.params import InputWarning

    ex = brick(96)
    with pytest.warns(InputWarning, match=r"tile=36 holds no whole number of the exemplar's periods.*"
                                          r"a tile of \d+ keeps them") as rec:
        ts = synth.wang_tiles(ex, tile=36, colors=2, seed=3)
    assert ts.diagnostics["lattice"] is None
    hint = int(str(rec[0].message).rsplit("a tile of ", 1)[1].split()[0])
    lat = find_lattice(ex)
    assert lat.allows(hint, 0) and lat.allows(0, hint) and hint % 4 == 0


def test_an_exemplar_without_a_period_gives_the_same_set_either_way(exemplar, sets):
    off = synth.wang_tiles(exemplar, tile=T, kind="corner", period=False, colors=2, seed=3)
    assert np.array_equal(off.images(), sets["corner", "graphcut"].images())
    assert sets["corner", "graphcut"].diagnostics["lattice"] is None


def test_cli_keeps_the_period_and_says_when_the_tile_cannot(tmp_path, capsys):
    from test_period import brick

    ex = _write(tmp_path, "brick.png", brick(96))
    for flag, kept in (([], True), (["--no-period"], False)):
        out = tmp_path / f"set{len(flag)}"
        assert main(["wang", ex, "-o", str(out), "-q", "--tile", str(T), *flag]) == 0
        meta = json.loads((out / "wang.json").read_text())
        assert meta["period"] is kept and (meta["diagnostics"]["lattice"] is not None) == kept
    capsys.readouterr()
    assert main(["wang", ex, "-o", str(tmp_path / "off"), "--tile", "36"]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert "--tile 36 holds no" in err[0] and "a --tile of 32 keeps them" in err[0], err
    # The courses that jog at the tile edges are joins with a seam, and cuts that show inside the
    # tiles: the set's checks say so.
    assert len(err) == 3 and "tile joins show a seam" in err[1] and "cuts inside the tiles show" in err[2], err
    assert all(len(line) < 160 for line in err)


def test_a_quilted_corner_set_whose_forced_pixels_leave_no_cut_still_builds():
    # From a 160 px grass crop (and every 512 px photo) a corner set cut by quilting has tiles whose
    # forced corner pixels leave the boundary cut no path: with them at an infinite cost its
    # backtrack ran off the band (IndexError). The cut crosses the fewest of them, they win, and the
    # set tiles.
    ex = np.ascontiguousarray(_grass(160))
    ts = synth.wang_tiles(ex, tile=T, kind="corner", method="quilting", colors=2, seed=3)
    assert mw.check_set(ts.images(), "corner", 2)["all_ok"]
    with pytest.raises(ValueError, match="finite"):
        synth.boundary_cut.min_error_cut(np.array([[1.0, np.inf], [np.inf, np.inf]]))


def test_the_default_colours_are_three_where_the_exemplar_holds_their_windows():
    from texcore.params import ParameterError

    # A 64 px exemplar holds four distinct 50 px source windows for 32 px tiles: a corner set of three
    # colours needs three, an edge set six, so the edge set falls back to two; asked for, three
    # is refused with the remedy.
    ex = _grass(64)
    assert synth.wang_tiles(ex, tile=T, kind="corner", seed=3).colors == 3
    assert synth.wang_tiles(ex, tile=T, kind="edge", seed=3).colors == 2
    with pytest.raises(ParameterError, match="an edge set of 3 colours.*fewer colours"):
        synth.wang_tiles(ex, tile=T, kind="edge", colors=3, seed=3)
