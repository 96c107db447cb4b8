"""synth.make_tileable / texsynth seamless: the photo kept, a band rebuilt so that it tiles."""
from __future__ import annotations

import numpy as np
import pytest

from texcore.params import ClampWarning
from conftest import assert_clean_error, sample, skimage_photo, texsynth

import synth
from mapping.tiling import tiling_scores, verdict
from synth.compose.seamless import check_band, make_tileable, seamless_band_mask


def _line_jumps(img, axis):
    """Mean squared jump across every line between neighbouring rows (axis 0) or
    columns (axis 1), the wrap line (last -> first) last."""
    nxt = np.roll(img, -1, axis=axis)
    d = (img - nxt) ** 2
    return d.mean(axis=1 - axis)


def test_band_mask():
    m = seamless_band_mask((10, 12), 3)
    assert m[:1].all() and m[-2:].all() and not m[1:-2, 1:-2].any()
    assert m[:, :1].all() and m[:, -2:].all()
    assert check_band(None, (400, 400)) == 50
    for bad, msg in [(0, "at least 1"), (-3, "at least 1"), (2.5, "an int")]:
        with pytest.raises(ValueError, match=msg):
            check_band(bad, (128, 130))
    # The one rule: valid but wider than half the image allows -> clamped with a warning.
    with pytest.warns(ClampWarning, match="band=65 is larger than half the 130x128 image; using 64"):
        assert check_band(65, (128, 130)) == 64


@pytest.mark.parametrize("method", ["pixel-fast", "quilting", "graphcut"])
@pytest.mark.parametrize("name", ["gravel", "brick"])
def test_output_tiles_and_is_unchanged_outside_the_band(method, name):
    photo = skimage_photo(name)
    assert not verdict(tiling_scores(photo))[0]          # the photo itself does not tile
    res = make_tileable(photo, 24, method=method, seed=0, **({"block": 20} if method == "quilting" else {}))
    out = res.image
    keep = ~seamless_band_mask(photo.shape, 24)
    assert out.shape == photo.shape
    assert out[keep].tobytes() == photo[keep].tobytes()
    ok, reasons = verdict(tiling_scores(out))
    assert ok, reasons
    # The wrap line looks like any interior line: its jump is no larger than the
    # largest interior line jump (the photo's wrap line is many times larger).
    for axis in (0, 1):
        jumps = _line_jumps(out, axis)
        assert jumps[-1] <= jumps[:-1].max(), (axis, jumps[-1], jumps[:-1].max())
    assert res.diagnostics["wrap_seam_after"] < res.diagnostics["wrap_seam_before"] / 2
    # Provenance: every pixel the blend left is a copy of the photo, the band's from
    # outside it; the blend changed band pixels only.
    src = res.source
    copied = src[..., 0] >= 0
    assert copied[keep].all() and copied.mean() > 0.5
    assert (out[copied] == photo[src[copied][:, 0], src[copied][:, 1]]).all()
    band = ~keep & copied
    assert keep[src[band][:, 0], src[band][:, 1]].all()
    if name == "gravel":
        # A stochastic photo's band is rebuilt cleanly: no structure flag (the fill is
        # judged against the photo outside the band). The 128 px brick crop has too
        # few bricks to rebuild a band from; its broken mortar lines are flagged.
        assert not res.flags["structure"], res.diagnostics["fill"]["failure_scores"]


def test_rgb_deterministic_and_exemplar_mask():
    photo = np.ascontiguousarray(sample("pebbles"))
    hide = np.zeros(photo.shape[:2], bool)
    hide[40:60, 40:60] = True
    a = make_tileable(photo, 16, seed=3, exemplar_mask=hide)
    b = make_tileable(photo, 16, seed=3, exemplar_mask=hide)
    assert a.image.tobytes() == b.image.tobytes()
    assert not hide[a.source[..., 0], a.source[..., 1]][seamless_band_mask(photo.shape, 16)].any()
    with pytest.raises(ValueError, match="unknown method"):
        make_tileable(photo, 16, method="nope")
    assert synth.make_tileable is make_tileable


def test_cli_seamless(tmp_path):
    import cv2

    photo = (skimage_photo("gravel") * 255).astype(np.uint8)
    src = tmp_path / "photo.png"
    cv2.imwrite(str(src), photo)
    out = tmp_path / "out.png"
    proc = texsynth("seamless", src, "-o", out, "--band", 20, "-q")
    assert proc.returncode == 0, proc.stderr
    got = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    keep = ~seamless_band_mask(photo.shape, 20)
    assert (got[keep] == photo[keep]).all()
    assert texsynth("tiling", out).returncode == 0
    assert texsynth("tiling", src).returncode == 1
    # --blend none: the band is exact copies of the photo (the library's blend="none").
    exact = tmp_path / "exact.png"
    assert texsynth("seamless", src, "-o", exact, "--band", 20, "-q", "--blend", "none").returncode == 0
    want = make_tileable(skimage_photo("gravel"), 20, seed=0, blend="none").image
    np.testing.assert_array_equal(cv2.imread(str(exact), cv2.IMREAD_UNCHANGED),
                                  np.round(np.clip(want, 0, 1) * 255).astype(np.uint8))
    assert not (cv2.imread(str(exact), cv2.IMREAD_UNCHANGED) == got).all()
    bad = tmp_path / "bad0.png"
    assert_clean_error(texsynth("seamless", src, "-o", bad, "--band", 0), "at least 1")
    assert not bad.exists()


def test_cli_seamless_warns_of_its_flags(tmp_path):
    # Stripes whose period does not divide the image cannot tile without breaking at the wrap:
    # the band's fill raises structure, and the command says so in its own options (issue 23).
    import cv2

    stripes = (np.sin(np.arange(128) / 3.0)[None, :] * 0.5 + 0.5).repeat(128, 0)
    src = tmp_path / "stripes.png"
    cv2.imwrite(str(src), np.round(stripes * 255).astype(np.uint8))
    proc = texsynth("seamless", src, "-o", tmp_path / "out.png", "--method", "quilting")
    assert proc.returncode == 0, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("texsynth: warning:")]
    # The stripes' period (19 px, synth.steps.period's stripes) is known, so the command names
    # the crop that holds a whole number of them, before the band's flag.
    assert len(lines) == 2 and all(len(ln) < 160 for ln in lines), proc.stderr
    assert "holds no whole number of its periods" in lines[0] and "a crop to 114x128" in lines[0]
    assert lines[1] == ("texsynth: warning: texture elements broken (cut off or misaligned) (structure): "
                        "try another --method or --band"), proc.stderr
    quiet = texsynth("seamless", src, "-o", tmp_path / "q.png", "--method", "quilting", "-q")
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_cli_seamless_says_when_the_photo_tiles_already(tmp_path):
    """Most game material maps tile already: rebuilding their band can only blur or break it (a
    mortar joint smudged on a stone wall), so the command says so; a photo that does not tile,
    and --quiet, get no such line."""
    import cv2

    from mapping.procedural import periodic_noise

    tile = tmp_path / "tile.png"
    cv2.imwrite(str(tile), np.round(periodic_noise(64, period=4) * 255).astype(np.uint8))
    assert texsynth("tiling", tile).returncode == 0
    proc = texsynth("seamless", tile, "-o", tmp_path / "out.png")
    assert proc.returncode == 0, proc.stderr
    line, = [ln for ln in proc.stderr.splitlines() if "already tiles" in ln]
    assert line.startswith("texsynth: warning: ") and len(line) < 160 + len(str(tile)), line
    assert (tmp_path / "out.png").exists()
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), (skimage_photo("gravel")[:128, :128] * 255).astype(np.uint8))
    assert "already tiles" not in texsynth("seamless", photo, "-o", tmp_path / "p.png").stderr
    assert texsynth("seamless", tile, "-o", tmp_path / "q.png", "-q").stderr == ""


@pytest.mark.parametrize("method,side,band", [("pixel-fast", 128, 32), ("graphcut", 96, 12)])
def test_a_band_keeps_the_period_of_an_image_a_whole_number_of_periods(method, side, band):
    # test_period's running bond (lattice (8, 8), (0, 16)): at 96 and 128 px the image holds a whole
    # number of courses and bricks, so the band can meet both sides of the wrap in phase; with the
    # period no cut jogs a course (phase_jogs counts exactly: the period is exact), without it some
    # do. At 100 px the wrap cannot be in phase: no lattice is kept (the band as before).
    from synth.steps.period import find_lattice, phase_jogs
    from test_period import brick

    img = brick(side)
    lat = find_lattice(img)
    share = {p: phase_jogs(make_tileable(img, band, method=method, seed=1, period=p).source, lat,
                           tileable=True)["jog_share"] for p in (True, False)}
    assert share[True] == 0.0
    assert share[False] > 0.15
    from texcore.params import InputWarning

    with pytest.warns(InputWarning, match="the 100x100 photo holds no whole number of its periods.*"
                                          "a crop to 96x96 can"):
        odd = make_tileable(brick(100), band, method=method, seed=1)
    assert odd.diagnostics["fill"]["lattice"] is None
