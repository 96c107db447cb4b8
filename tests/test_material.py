"""Material sets, apply_provenance and several exemplars: exact provenance for every map."""
from __future__ import annotations

import json
import os

import cv2
import numpy as np
import pytest
from conftest import assert_clean_error, sample, texsynth

import synth
from synth.compose.exemplars import map_to_exemplars, pack_atlas
from synth.compose.material import renormalize_normals
from synth.compose.provenance import sourced_coordinates
from texsynth.clitools import UsageError
from texsynth.material_set import write_image_set

FAST = {
    "graphcut": {"patch": 16, "refine": 1},
    "quilting": {"block": 16},
    "pixel-fast": {},
    "efros-leung": {"window": 7},
}


def coord_map(h, w):
    """uint16 (h, w, 3): each pixel's own (row, col, 0)."""
    yy, xx = np.mgrid[0:h, 0:w]
    return np.stack([yy, xx, np.zeros_like(yy)], axis=-1).astype(np.uint16)


def unit_normals(h, w, seed=0):
    """A smooth random float normal map, RGB = (n + 1) / 2, |n| = 1."""
    rng = np.random.default_rng(seed)
    g = cv2.GaussianBlur(rng.normal(size=(h, w, 2)).astype(np.float32), (0, 0), 2.0)
    n = np.dstack([g, np.ones((h, w), np.float32)])
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return ((n + 1) / 2).astype(np.float32)


@pytest.fixture
def colour():
    return sample("pebbles")[:48, :48]


# ------------------------------------------------------------------ provenance
@pytest.mark.parametrize("method", list(FAST))
def test_coordinate_map_comes_out_as_the_provenance(method, colour):
    h, w = colour.shape[:2]
    size = (24, 24) if method == "efros-leung" else (64, 72)
    m = synth.synthesize_material({"color": colour, "coords": coord_map(h, w)}, size, method=method,
                                  seed=3, **FAST[method])
    src = m.result.source
    assert m.maps["coords"].dtype == np.uint16
    np.testing.assert_array_equal(m.maps["coords"][..., :2].astype(np.int32), src)
    # Colour alone by default: the set's colour is the plain run's colour.
    plain = synth.synthesize(colour, size, method=method, seed=3, **FAST[method])
    np.testing.assert_array_equal(plain.source, src)
    np.testing.assert_array_equal(m.maps["color"], plain.image)


def test_every_map_bit_exact_in_its_dtype(colour):
    h, w = colour.shape[:2]
    rng = np.random.default_rng(1)
    maps = {
        "color": (colour * 255).round().astype(np.uint8),
        "height": rng.integers(0, 65536, (h, w), dtype=np.uint16),
        "normal": unit_normals(h, w),
        "labels": rng.integers(0, 7, (h, w, 5)).astype(np.float32) / 7,
    }
    m = synth.synthesize_material(maps, (80, 64), weights={"color": 1, "height": 0.3}, patch=16, seed=2)
    sy, sx = m.result.source[..., 0], m.result.source[..., 1]
    for name, ref in maps.items():
        out = m.maps[name]
        assert out.dtype == ref.dtype and out.shape[2:] == ref.shape[2:], name
        np.testing.assert_array_equal(out, ref[sy, sx], err_msg=name)


def test_weights_enter_the_matching_and_only_their_ratio_counts(colour):
    h, w = colour.shape[:2]
    height = np.ascontiguousarray(np.random.default_rng(5).random((h, w), dtype=np.float32))
    maps = {"color": colour, "height": height}
    a = synth.synthesize_material(maps, (64, 64), weights={"color": 1, "height": 1}, patch=16, seed=0)
    b = synth.synthesize_material(maps, (64, 64), weights={"color": 3, "height": 3}, patch=16, seed=0)
    c = synth.synthesize_material(maps, (64, 64), patch=16, seed=0)
    np.testing.assert_array_equal(a.result.source, b.result.source)
    assert a.result.image.shape[2] == 4 and c.result.image.shape[2] == 3
    # Noise as a second matching term changes which blocks are chosen.
    assert not np.array_equal(a.result.source, c.result.source)


def test_apply_provenance_any_dtype_and_channels(colour):
    res = synth.graphcut(colour, (40, 56), patch=16, refine=0, blend="none", seed=1)  # exact copies
    h, w = colour.shape[:2]
    for other in (np.arange(h * w, dtype=np.uint32).reshape(h, w),
                  np.random.default_rng(0).random((h, w, 7)).astype(np.float64),
                  np.random.default_rng(0).random((h, w)) > 0.5):
        out = synth.apply_provenance(res, other)
        assert out.dtype == other.dtype and out.shape == (40, 56) + other.shape[2:]
        np.testing.assert_array_equal(out, other[res.source[..., 0], res.source[..., 1]])
    with pytest.raises(ValueError, match="outside"):
        synth.apply_provenance(res, np.zeros((h // 2, w // 2)))
    with pytest.raises(ValueError, match="unsourced"):
        synth.apply_provenance(res, colour, unsourced="zero")


def test_unsourced_pixels_take_the_copy_from_the_cut(colour):
    res = synth.graphcut(colour, (64, 64), patch=16, refine=0, feather=3, seed=4)
    blended = np.any(res.source < 0, axis=-1)
    assert blended.any()
    with pytest.raises(ValueError, match="blended"):
        synth.apply_provenance(res, colour, unsourced="error")
    coords, _ = sourced_coordinates(res.source)
    # Every filled pixel continues the copy of its nearest sourced pixel.
    from scipy import ndimage

    _, (iy, ix) = ndimage.distance_transform_edt(blended, return_indices=True)
    yy, xx = np.nonzero(blended)
    q = res.source[iy[yy, xx], ix[yy, xx]]
    np.testing.assert_array_equal(coords[yy, xx], q + np.stack([yy - iy[yy, xx], xx - ix[yy, xx]], -1))
    out = synth.apply_provenance(res, coord_map(*colour.shape[:2]))
    assert (out[~blended][:, :2] == res.source[~blended]).all()


# ------------------------------------------------------------------ blending
def test_blended_normals_stay_unit_length(colour):
    h, w = colour.shape[:2]
    normal = unit_normals(h, w, seed=2)
    normal8 = (normal * 255).round().astype(np.uint8)
    height = np.ascontiguousarray(colour.mean(axis=-1))
    maps = {"color": colour, "normal": normal, "normal8": normal8, "height": height}
    m = synth.synthesize_material(maps, (96, 96), weights={"color": 1, "normal": 1, "normal8": 1},
                                  patch=24, refine=0, feather=3, seed=1)
    src = m.result.source
    blended = np.any(src < 0, axis=-1)
    assert blended.sum() > 100
    # Float maps: unit length to float32 rounding.
    n = 2.0 * m.maps["normal"].astype(np.float64) - 1.0
    assert np.abs(np.linalg.norm(n, axis=-1) - 1).max() < 1e-6
    # 8 bit: each component is rounded by at most 1/2 of 1/255 of (n+1)/2, i.e. 1/255 of n,
    # so | |n| - 1 | <= sqrt(3) / 255 (plus the input's own rounding).
    n8 = 2.0 * m.maps["normal8"].astype(np.float64) / 255 - 1.0
    n8_in = 2.0 * normal8.astype(np.float64) / 255 - 1.0
    bound = np.sqrt(3) / 255 + np.abs(np.linalg.norm(n8_in, axis=-1) - 1).max()
    assert np.abs(np.linalg.norm(n8, axis=-1) - 1).max() <= bound + 1e-9
    # The test can fail: the plain blend of the stack is shorter than unit length.
    stack_n = 2.0 * m.result.image[..., 3:6][blended].astype(np.float64) / 1.0 - 1.0
    assert (1 - np.linalg.norm(stack_n, axis=-1)).max() > 10 * 1e-6
    # Copied pixels are copies; blended weighted maps are the un-weighted stack blend.
    ok = ~blended
    np.testing.assert_array_equal(m.maps["normal"][ok], normal[src[ok][:, 0], src[ok][:, 1]])
    np.testing.assert_allclose(m.maps["color"][blended], m.result.image[..., :3][blended], atol=1e-6)
    # A zero-weight map is not blended: copied from the cut.
    coords, _ = sourced_coordinates(src)
    c = np.clip(coords, 0, h - 1)
    np.testing.assert_array_equal(m.maps["height"], height[c[..., 0], c[..., 1]])


def test_renormalize_zero_vector_points_up():
    v = renormalize_normals(np.array([[0.5, 0.5, 0.5, 0.25]], np.float32))
    np.testing.assert_allclose(v, [[0.5, 0.5, 1.0, 0.25]])


def test_library_bad_sets(colour):
    h, w = colour.shape[:2]
    with pytest.raises(ValueError, match="size"):
        synth.synthesize_material({"color": colour, "height": np.zeros((h, w + 1))}, 32)
    with pytest.raises(ValueError, match=">= 0"):
        synth.synthesize_material({"color": colour, "height": np.zeros((h, w))}, 32, weights={"height": -1})
    with pytest.raises(ValueError, match="all weights are zero"):
        synth.synthesize_material({"color": colour}, 32, weights={"color": 0})
    with pytest.raises(ValueError, match="3 channels"):
        synth.synthesize_material({"color": colour, "normal": np.zeros((h, w))}, 32)
    with pytest.raises(ValueError, match="16"):
        synth.synthesize_material({"color": colour, "x": np.zeros((h, w, 14))}, 32,
                                  weights={"color": 1, "x": 1})


# ------------------------------------------------------------------ several exemplars
def test_atlas_is_owned_and_exact():
    rng = np.random.default_rng(0)
    exs = [rng.random((h, w, 2), dtype=np.float32) for h, w in ((10, 14), (7, 9), (12, 5))]
    at = pack_atlas(exs, pad=3)
    for i, e in enumerate(exs):
        sel = at.owner == i
        np.testing.assert_array_equal(at.image[sel], e[at.coords[sel][:, 0], at.coords[sel][:, 1]])
        oy, ox = at.offsets[i]
        h, w = e.shape[:2]
        inner = np.zeros_like(sel)
        inner[oy:oy + h, ox:ox + w] = True
        np.testing.assert_array_equal(~at.mask & sel, inner)
        np.testing.assert_array_equal(at.image[oy:oy + h, ox:ox + w], e)
    assert (at.owner >= 0).all()
    ex_idx, local = map_to_exemplars(np.array([[[-1, -1], [0, 0]]]), at)
    assert ex_idx[0, 0] == -1 and (local[0, 0] == -1).all() and ex_idx[0, 1] == at.owner[0, 0]


@pytest.mark.parametrize("method,params", [("graphcut", {"patch": 16}), ("pixel-fast", {"levels": 2})])
def test_several_exemplars_cover_every_exemplar(method, params):
    # Balanced: three equal crops of one stochastic texture. Each exemplar offers a
    # third of the candidate positions; a share below 5% would mean it is ignored.
    g = sample("gravel")
    exs = [g[:48, :48], g[48:, :48], g[:48, 48:]]
    r = synth.synthesize(None, (128, 128), exemplars=exs, method=method, seed=0, **params)
    shares = r.diagnostics["exemplar_shares"]
    assert len(shares) == 3 and min(shares) > 0.05, shares
    assert r.source_exemplar.shape == (128, 128) and r.image.ndim == 2
    k, sy, sx = r.source_exemplar, r.source[..., 0], r.source[..., 1]
    rebuilt = np.choose(k, [e[np.clip(sy, 0, 47), np.clip(sx, 0, 47)] for e in exs])
    np.testing.assert_array_equal(rebuilt, r.image)
    # Maps of several exemplars follow the same provenance.
    labels = [np.full((48, 48), i, np.uint8) for i in range(3)]
    np.testing.assert_array_equal(synth.apply_provenance(r, labels), k)
    if r.diagnostics["exemplar_masked"]:
        assert r.diagnostics["padding_pixels"] == 0


def test_exemplar_mask_keeps_copies_off_the_padding():
    # efros-leung takes exemplar_mask (synth.spec): nothing is copied from the mirror padding.
    g = sample("gravel")
    exs = [g[:32, :32], g[48:80, :32], g[:32, 48:80]]
    r = synth.synthesize(None, (40, 40), exemplars=exs, method="efros-leung", window=7, seed=0)
    assert r.diagnostics["exemplar_masked"] and r.diagnostics["padding_pixels"] == 0
    assert min(r.diagnostics["exemplar_shares"]) > 0.05
    k, sy, sx = r.source_exemplar, r.source[..., 0], r.source[..., 1]
    np.testing.assert_array_equal(np.choose(k, [e[sy, sx] for e in exs]), r.image)


def test_material_of_several_exemplars(colour):
    a, b = colour, np.ascontiguousarray(colour[::-1])
    ca, cb = coord_map(48, 48), coord_map(48, 48) + np.array([0, 0, 1], np.uint16)
    m = synth.synthesize_material({"color": [a, b], "coords": [ca, cb]}, (64, 64), patch=16, seed=0)
    res = m.result
    np.testing.assert_array_equal(m.maps["coords"][..., :2].astype(np.int32), res.source)
    np.testing.assert_array_equal(m.maps["coords"][..., 2].astype(np.int32), res.source_exemplar)


def test_several_exemplars_need_equal_channels():
    with pytest.raises(ValueError, match="same number of channels"):
        synth.synthesize(None, 32, exemplars=[np.zeros((16, 16)), np.zeros((16, 16, 3))])


# ------------------------------------------------------------------ command line
@pytest.fixture
def material_files(tmp_path):
    """colour (8 bit RGB), height (16 bit grey), normal (8 bit RGB), coords (16 bit RGB)."""
    col = (sample("pebbles")[:40, :40] * 255).round().astype(np.uint8)
    rng = np.random.default_rng(0)
    height = cv2.GaussianBlur(rng.random((40, 40)).astype(np.float32), (0, 0), 2)
    height = (height / height.max() * 65535).astype(np.uint16)
    normal = (unit_normals(40, 40) * 255).round().astype(np.uint8)
    files = {"color": col, "height": height, "normal": normal, "coords": coord_map(40, 40)}
    for name, img in files.items():
        cv2.imwrite(str(tmp_path / f"{name}.png"), img[..., ::-1] if img.ndim == 3 else img)
    return tmp_path, files


def test_cli_material_set_bit_exact(material_files):
    d, files = material_files
    p = texsynth("synth", "color.png", "--with", "height=height.png", "--with", "normal=normal.png",
                 "--with", "coords=coords.png", "--weight", "height=0.5", "--size", "56x48", "-q",
                 "-o", "out.png", "--diagnostics", "out.json", cwd=d)
    assert p.returncode == 0, p.stderr
    read = {n: cv2.imread(str(d / (f"out-{n}.png" if n != "color" else "out.png")), cv2.IMREAD_UNCHANGED)
            for n in files}
    src = read["coords"][..., ::-1][..., :2].astype(np.int64)  # BGR on disk
    assert src.shape == (48, 56, 2)
    for name, ref in files.items():
        out = read[name]
        out = out[..., ::-1] if out.ndim == 3 else out
        assert out.dtype == ref.dtype, name
        np.testing.assert_array_equal(out, ref[src[..., 0], src[..., 1]], err_msg=name)
    rec = json.loads((d / "out.json").read_text())
    assert rec["material"]["weights"] == {"color": 1.0, "height": 0.5, "normal": 0.0, "coords": 0.0}


def test_cli_in_size_resizes_the_exemplar_and_its_maps_alike(material_files):
    # The peer's --in-size: INPUT and every map aligned with it are resized first (area-averaged where
    # they shrink, normals renormalised); a single N is the longer side, the aspect kept, and the output
    # is twice the resized exemplar by default. The coords map, resized like the others, still points
    # into the resized exemplar: the maps stay aligned.
    d, files = material_files
    cv2.imwrite(str(d / "wide.png"), np.zeros((30, 60, 3), np.uint8))
    p = texsynth("synth", "wide.png", "--in-size", "20", "-q", "-o", "w.png", cwd=d)
    assert p.returncode == 0, p.stderr
    assert cv2.imread(str(d / "w.png")).shape == (20, 40, 3)  # 10x20 resized, doubled
    p = texsynth("synth", "color.png", "--with", "normal=normal.png", "--with", "height=height.png",
                 "--in-size", "20x20", "--size", "32x32", "-q", "-o", "out.png", "--diagnostics", "d.json", cwd=d)
    assert p.returncode == 0, p.stderr
    normal = cv2.imread(str(d / "out-normal.png"), cv2.IMREAD_UNCHANGED)[..., ::-1] / 255.0
    assert normal.shape == (32, 32, 3)
    assert np.abs(np.linalg.norm(2 * normal - 1, axis=-1) - 1).max() < 0.02  # unit vectors, 8-bit rounding
    height = cv2.imread(str(d / "out-height.png"), cv2.IMREAD_UNCHANGED)
    assert height.dtype == np.uint16 and height.shape == (32, 32)
    # Every output colour is a pixel of the exemplar resized, 2x2 means of the 40 px one.
    small = files["color"].astype(np.float64).reshape(20, 2, 20, 2, 3).mean(axis=(1, 3))
    out = cv2.imread(str(d / "out.png"))[..., ::-1].astype(np.float64)
    palette = np.round(small).reshape(-1, 3)
    assert all(np.abs(palette - c).max(axis=1).min() <= 1 for c in out.reshape(-1, 3)[::37])
    for args, needle in ((["--in-size", "0"], "at least 1"), (["--in-size", "big"], "WIDTHxHEIGHT"),
                         (["--in-size", "20", "--mask", "height.png"], "cannot be combined with --mask")):
        assert_clean_error(texsynth("synth", "color.png", *args, "-o", "bad.png", cwd=d), needle)
        assert not (d / "bad.png").exists()


def test_cli_names_in_size_for_an_exemplar_of_a_phone_photo_s_size(tmp_path):
    # Past 2048 px every method is slow (a 4000x3000 photo to 2048: graph cut 105 s, 12 s from 1024 px).
    cv2.imwrite(str(tmp_path / "long.png"), np.random.default_rng(0).integers(0, 256, (8, 2049, 3), np.uint8))
    p = texsynth("synth", "long.png", "--size", "16x16", "--method", "quilting", "-o", "a.png", cwd=tmp_path)
    lines = [ln for ln in p.stderr.splitlines() if "makes every method slow" in ln]
    assert p.returncode == 0 and len(lines) == 1 and len(lines[0]) < 160, p.stderr
    assert "a 2049x8 exemplar" in lines[0] and "--in-size 1024" in lines[0]
    p = texsynth("synth", "long.png", "--size", "16x16", "--method", "quilting", "-o", "b.png", "--in-size",
                 "512", cwd=tmp_path)
    assert p.returncode == 0 and "makes every method slow" not in p.stderr, p.stderr


def test_cli_several_exemplars(material_files):
    d, _ = material_files
    p = texsynth("synth", "color.png", "color.png", "--size", "64x64", "-q", "-o", "multi.png",
                 "--diagnostics", "m.json", cwd=d)
    assert p.returncode == 0, p.stderr
    assert cv2.imread(str(d / "multi.png")).shape == (64, 64, 3)
    assert len(json.loads((d / "m.json").read_text())["diagnostics"]["exemplar_shares"]) == 2


@pytest.mark.parametrize("args,needle", [
    (["--with", "big=big.png"], "must have its size"),
    (["--with", "height"], "NAME=VALUE"),
    (["--with", "height=height.png", "--with", "height=normal.png"], "given twice"),
    (["--with", "color=height.png"], "exemplar's own name"),
    (["--with", "a/b=height.png"], "letters"),
    (["--with", "normal=out-normal.png"], "input file"),
    (["--with", "height=height.png", "--weight", "height=-2"], ">= 0"),
    (["--with", "height=height.png", "--weight", "height=0", "--weight", "color=0"], "all weights are zero"),
    (["--with", "height=height.png", "--weight", "rough=1"], "not a map"),
    (["--with", "height=height.png", "--weight", "height=x"], "must be a number"),
    (["--weight", "color=1"], "need the maps"),
    (["--with", "normal=height.png"], "must be RGB"),
    (["color.png", "--with", "height=height.png"], "one exemplar"),
    (["--with", "height=height.png", "--with", "dir=height.png"], "is a folder"),
])
def test_cli_bad_material_input(material_files, args, needle):
    d, _ = material_files
    cv2.imwrite(str(d / "big.png"), np.zeros((41, 40), np.uint8))
    cv2.imwrite(str(d / "out-normal.png"), np.zeros((40, 40, 3), np.uint8))
    (d / "out-dir.png").mkdir()
    before = sorted(os.listdir(d))
    p = texsynth("synth", "color.png", *args, "--size", "48x48", "-o", "out.png", cwd=d)
    assert_clean_error(p, needle)
    assert sorted(os.listdir(d)) == before



def test_cli_16_bit_map_into_jpeg_is_refused_before_work(material_files):
    d, _ = material_files
    before = sorted(os.listdir(d))
    p = texsynth("synth", "color.png", "--with", "height=height.png", "--size", "48x48", "-o", "out.jpg", cwd=d)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "16 bits of the height map" in lines[0], p.stderr
    assert sorted(os.listdir(d)) == before

def test_write_image_set_is_all_or_nothing(tmp_path):
    good = np.zeros((8, 8, 3), np.float32)
    bad = np.zeros((8, 8, 5), np.float32)  # no file format holds 5 channels
    with pytest.raises(UsageError):
        write_image_set([(tmp_path / "a.png", good, 8), (tmp_path / "a-x.png", bad, 8)])
    assert os.listdir(tmp_path) == []
    written = write_image_set([(tmp_path / "a.png", good, 8), (tmp_path / "a-x.png", good, 16)])
    assert written == [tmp_path / "a.png", tmp_path / "a-x.png"]
    assert sorted(os.listdir(tmp_path)) == ["a-x.png", "a.png"]
    assert cv2.imread(str(tmp_path / "a-x.png"), cv2.IMREAD_UNCHANGED).dtype == np.uint16


# ------------------------------------------------------------------ demo material
@pytest.mark.parametrize("method", ["graphcut", "cells"])  # the section's default, the demo's
def test_bundled_material_section(tmp_path, method):
    from texsynth.bundled import load_material
    from texsynth.report.material import material_section

    mat = load_material()
    assert list(mat) == ["color", "normal", "height"] and mat["height"][1] == 16
    assert mat["color"][0].shape[:2] == mat["height"][0].shape[:2]
    html = material_section(tmp_path, size=(48, 64), seed=0, render_size=32, method=method)
    assert ("The stones are placed whole" in html) == (method == "cells")
    assert "every map is bit-exact at the recorded source" in html and "MISMATCH" not in html
    assert html.count("data:image/png;base64,") == 8  # 6 maps, sphere, cylinder
    height = cv2.imread(str(tmp_path / "material-height.png"), cv2.IMREAD_UNCHANGED)
    assert height.dtype == np.uint16 and height.shape == (48, 64)
    # The synthesized stones of the two maps coincide: where the colour shows mortar
    # (dark) the height is low, as in the exemplar.
    colour = cv2.imread(str(tmp_path / "material-color.png"))[..., ::-1].astype(np.float32) / 255
    ex_c, ex_h = mat["color"][0], mat["height"][0]
    r_ex = np.corrcoef(ex_c.mean(-1).ravel(), ex_h.ravel())[0, 1]
    r_out = np.corrcoef(colour.mean(-1).ravel(), height.ravel().astype(np.float64))[0, 1]
    assert r_out > 0.8 * r_ex > 0
    # The normal map: unit length (within 8-bit rounding, sqrt(3)/255 plus the file's own) and aligned.
    normal = cv2.imread(str(tmp_path / "material-normal.png"))[..., ::-1].astype(np.float64) / 255
    ex_n = mat["normal"][0].astype(np.float64)
    slack = np.abs(np.linalg.norm(2 * ex_n - 1, axis=-1) - 1).max()
    assert np.abs(np.linalg.norm(2 * normal - 1, axis=-1) - 1).max() <= slack + 1e-9
