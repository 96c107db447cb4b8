"""Tileability checks: tileable textures pass, photo crops fail, on objects and in texture space."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import sample, shared_texture
import synth
from mapping import procedural as P
from mapping.tiling import POLE_LIMIT, Z_LIMIT, tiling_scores, verdict


def _photo_crop(y=40, x=200, size=128):
    import skimage.data as skd  # a declared dependency

    return np.ascontiguousarray(skd.brick()[y:y + size, x:x + size].astype(np.float32) / 255.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_periodic_procedural_noise_passes(seed):
    img = P.periodic_noise((96, 128), period=(5, 3), seed=seed, channels=3)
    ok, reasons = verdict(tiling_scores(img))
    assert ok, reasons
    assert len(reasons) == 6


def test_checkerboard_image_passes():
    for n in (4, 8):
        ok, reasons = verdict(tiling_scores(P.checkerboard_image(128, n)))
        assert ok, reasons


def test_photo_crop_fails():
    s = tiling_scores(_photo_crop())
    ok, reasons = verdict(s)
    assert not ok
    assert any(r.startswith("FAIL") for r in reasons)
    assert s["v"]["worst_z"] > 3 or s["u"]["worst_z"] > 3


@pytest.mark.parametrize("name", ["gravel", "grass"])
def test_bundled_photo_crops_fail(name):
    ok, reasons = verdict(tiling_scores(sample(name)))
    assert not ok, reasons


def test_shared_photo_crop_fails():
    img = shared_texture("crinklepaper", crop=96)
    ok, _ = verdict(tiling_scores(img))
    assert not ok


def test_object_scores_agree_with_texture_space_and_find_the_seam():
    img = _photo_crop()
    s = tiling_scores(img)
    # At scale 1 the cylinder rings sample texel centres: the same jumps as in texture space.
    assert s["cylinder_seam"]["ratio"] == pytest.approx(s["u"]["ratio"], rel=1e-3)
    # Rolling the image moves the seam into the interior: u = 0 becomes continuous.
    rolled = np.roll(np.concatenate([img, img[:, ::-1]], axis=1), 17, axis=1)
    r = tiling_scores(rolled)
    assert not r["cylinder_seam"]["exceeds_max"] or r["cylinder_seam"]["worst_z"] <= 3
    assert verdict(r)[0] is False  # the v border of the photo is still a seam


def test_pole_pinching():
    img = P.periodic_noise((64, 64), period=4, seed=3)
    s = tiling_scores(img)
    assert s["poles"]["north"] > POLE_LIMIT and s["poles"]["south"] > POLE_LIMIT
    assert verdict(s)[0] is True
    ok, reasons = verdict(s, strict_poles=True)
    assert not ok and any("pole" in r and r.startswith("FAIL") for r in reasons)
    # Constant first and last rows: nothing to pinch.
    flat = img.copy()
    flat[0] = 0.5
    flat[-1] = 0.25
    f = tiling_scores(flat)
    assert f["poles"]["north"] < 1e-12 and f["poles"]["south"] < 1e-12


def test_scores_json_and_validation():
    s = tiling_scores(P.periodic_noise(32, period=2))
    json.dumps(s, allow_nan=False)
    for key in ("u", "v", "cylinder_seam", "sphere_seam"):
        assert {"ratio", "z", "percentile", "exceeds_max", "scales", "worst_z"} <= set(s[key])
    assert s["shape"] == [32, 32]
    ok, _ = verdict(json.loads(json.dumps(s)))
    assert ok
    const = tiling_scores(np.full((20, 20), 0.5, np.float32))
    assert verdict(const)[0]
    json.dumps(const, allow_nan=False)
    with pytest.raises(ValueError, match="at least"):
        tiling_scores(np.zeros((8, 64), np.float32))
    with pytest.raises(ValueError):
        tiling_scores(np.full((32, 32), 2.0))


@pytest.mark.parametrize("exemplar", ["pebbles", "gravel"])
def test_tileable_quilting_output_passes(exemplar):
    res = synth.quilt(sample(exemplar), (96, 96), block=24, tileable=True, seed=0)
    ok, reasons = verdict(tiling_scores(res.image))
    assert ok, reasons


@pytest.mark.parametrize("exemplar", ["pebbles", "gravel"])
def test_tileable_graphcut_output_passes(exemplar):
    res = synth.graphcut(sample(exemplar), (96, 96), tileable=True, seed=0)
    ok, reasons = verdict(tiling_scores(res.image))
    assert ok, reasons


def test_tileable_efros_leung_output_passes():
    res = synth.efros_leung(sample("gravel")[:48, :48], (48, 48), window=9, tileable=True, seed=0)
    ok, reasons = verdict(tiling_scores(res.image))
    assert ok, reasons


def test_tileable_pixel_fast_output_passes():
    res = synth.pixel_fast(sample("gravel"), (64, 64), tileable=True, seed=0)
    ok, reasons = verdict(tiling_scores(res.image))
    assert ok, reasons


def test_tileable_pixel_fast_demo_job_passes():
    # The README's main job (texsynth demo): the bundled pebbles at twice its side, seed 0. Before
    # tileable pixel-fast moved its origin off the synthesis grid, its wrap fell on a cut through
    # pebbles and the sphere seam failed (z 3.7).
    res = synth.pixel_fast(sample("pebbles"), (192, 192), tileable=True, seed=0)
    ok, reasons = verdict(tiling_scores(res.image))
    assert ok, reasons


# ---------------------------------------------------------------- CLI

def _cli():
    from texsynth.cli import main
    from texsynth.io import write_image

    return main, write_image


def test_cli_exit_status_and_json(tmp_path, capsys):
    main, write_image = _cli()
    good = tmp_path / "noise.png"
    bad = tmp_path / "photo.png"
    write_image(good, P.periodic_noise((64, 80), period=(4, 3), channels=3))
    write_image(bad, _photo_crop())
    assert main(["tiling", str(good)]) == 0
    out = capsys.readouterr().out
    assert "verdict: tiles" in out
    assert main(["tiling", str(bad)]) == 1
    assert "does not tile" in capsys.readouterr().out
    assert main(["tiling", str(good), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["tiles"] is True and "u" in doc["scores"]
    assert main(["tiling", str(good), "--strict-poles"]) == 1
    capsys.readouterr()
    assert main(["tiling", str(tmp_path / "missing.png")]) == 2
    tiny = tmp_path / "tiny.png"
    write_image(tiny, np.zeros((8, 8), np.float32))
    assert main(["tiling", str(tiny)]) == 2
    assert main(["tiling", str(good), "--scales", "0"]) == 2


def test_random_phase_version_of_a_photo_passes():
    # Random-phase noise (Galerne et al. 2011) keeps the photo's spectrum and is
    # periodic by construction: a tileable texture with natural statistics.
    img = _photo_crop().astype(np.float64)
    rng = np.random.default_rng(0)
    phase = np.angle(np.fft.fft2(rng.random(img.shape)))
    f = np.fft.fft2(img - img.mean())
    rpn = np.real(np.fft.ifft2(np.abs(f) * np.exp(1j * (np.angle(f) + phase)))) + img.mean()
    ok, reasons = verdict(tiling_scores(np.clip(rpn, 0, 1).astype(np.float32)))
    assert ok, reasons


def test_cli_notes_jpeg_compression_when_a_jpeg_fails_narrowly(tmp_path, capsys, monkeypatch):
    import copy

    import mapping.tiling as T

    main, write_image = _cli()
    tex = P.periodic_noise((64, 64), period=4, channels=3)
    real = T.tiling_scores(tex)
    narrow = copy.deepcopy(real)  # the sphere seam just over the limit, as quilting --tileable as JPEG
    narrow["sphere_seam"]["scales"][0].update(z=3.8, ratio=2.0, exceeds_max=True)
    far = copy.deepcopy(real)
    far["u"]["scales"][0].update(z=9.0, ratio=6.0, exceeds_max=True)
    for ext in (".jpg", ".png"):
        write_image(tmp_path / f"t{ext}", tex)
    cases = [(".jpg", narrow, True), (".png", narrow, False), (".jpg", far, False), (".jpg", real, False)]
    for ext, scores, noted in cases:
        monkeypatch.setattr(T, "tiling_scores", lambda *a, s=scores, **k: s)
        status = main(["tiling", str(tmp_path / f"t{ext}")])
        out = capsys.readouterr().out
        assert status == (0 if scores is real else 1)
        assert ("8x8 blocks" in out and "PNG" in out) == noted, (ext, out)
    assert main(["tiling", str(tmp_path / "t.jpg"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["note"] is None


# ---------------------------------------------------------------- the peer's tiling mode

def test_peer_command_adds_tiling_only_when_asked():
    from texsynth.peer import peer_command

    plain = peer_command("ts", "in.png", "out.png", (48, 64), seed=2, threads=1)
    tiled = peer_command("ts", "in.png", "out.png", (48, 64), seed=2, threads=1, tiling=True)
    assert "--tiling" not in plain
    assert tiled.count("--tiling") == 1
    # Global flags go before the subcommand, which takes the exemplar last.
    assert tiled.index("--tiling") < tiled.index("generate") and tiled[-2:] == ["generate", "in.png"]
    assert [a for a in tiled if a != "--tiling"] == plain
    assert plain[plain.index("--out-size") + 1] == "64x48"


def test_tileable_report_runs_the_peer_with_tiling(monkeypatch, tmp_path):
    """run_peer_case(tileable=True) -> run_peer(tiling=True) -> --tiling on the command line
    (the subprocess is mocked: the peer need not be installed)."""
    import subprocess

    import texsynth.peer as peer
    from texsynth import sweep
    from texsynth.io import write_image

    seen = []

    def fake_run(cmd, **kwargs):
        seen.append(list(cmd))
        out = cmd[cmd.index("-o") + 1]
        w, h = (int(v) for v in cmd[cmd.index("--out-size") + 1].split("x"))
        write_image(out, np.full((h, w, 3), 0.5, np.float32))
        return subprocess.CompletedProcess(cmd, 0, "", "")

    fake_bin = tmp_path / "texture-synthesis"
    fake_bin.write_text("#!/bin/sh\n")
    fake_bin.chmod(0o755)
    monkeypatch.setattr(peer.subprocess, "run", fake_run)
    ex = sample("pebbles")[:32, :32]
    for tileable in (False, True):
        rec, res = sweep.run_peer_case("pebbles", ex, (24, 40), binary=str(fake_bin), tileable=tileable,
                                       full_metrics=False)
        assert rec["error"] is None, rec["error"]
        assert ("--tiling" in seen[-1]) is tileable
        assert res.params["tileable"] is tileable and res.image.shape == (24, 40, 3)
        assert ("--tiling" in res.diagnostics["command"]) is tileable


@pytest.mark.skipif(__import__("texsynth.peer", fromlist=["find_peer"]).find_peer() is None,
                    reason="texture-synthesis binary not installed")
def test_real_peer_accepts_tiling():
    from texsynth.peer import run_peer

    res = run_peer(sample("pebbles")[:48, :48], (48, 48), seed=0, threads=1, tiling=True)
    assert res.image.shape == (48, 48, 3) and res.params["tileable"] is True


def test_a_wrap_along_the_period_s_joints_is_matched_to_its_phase():
    # test_period's running bond tiles at 96 px, mortar rows and joints at its wrap: the wrap pair
    # matches its phase mates (the joints of its own period) as they match each other; with the
    # left 40 columns half a course down, the courses jog at the wrap and it matches none.
    from mapping.tiling import PHASE_MATCH
    from test_period import brick

    img = brick(96)
    assert tiling_scores(img)["u"]["phase_match"] <= 1.5
    jog = img.copy()
    jog[:, :40] = np.roll(jog[:, :40], 4, axis=0)
    assert tiling_scores(jog)["u"]["phase_match"] > PHASE_MATCH
    noise = np.random.default_rng(0).random((64, 64), dtype=np.float32)
    assert tiling_scores(noise)["u"]["phase_match"] == -1.0  # no period: the rule does not apply


def test_game_textures_whose_wrap_runs_along_a_mortar_line_tile():
    # stone_blocks' and stone_wall's colour maps tile (looked at across the wrap corner at 2x), but
    # their wrap joint is a little stronger than every interior one (z 5.6 and 16.4, above every
    # interior jump): it matches its phase of the period (1.7, 0.7), so they pass.
    from pathlib import Path

    from texsynth.io import read_image

    materials = Path(__file__).resolve().parents[1].parent / "shared" / "materials"
    if not materials.is_dir():
        pytest.skip(f"{materials} not available")
    for name in ("stone_blocks", "stone_wall"):
        s = tiling_scores(read_image(materials / name / "color.png"))
        assert s["u"]["z"] > Z_LIMIT and s["u"]["exceeds_max"]
        ok, reasons = verdict(s)
        assert ok, reasons
        assert any("along a joint of the texture's own period" in r for r in reasons)


def test_a_wrap_jump_barely_above_alike_interior_jumps_is_no_seam():
    # Where the interior jumps are all alike (a grid of holes averaged out at a coarse scale), a wrap
    # 1.1x their median is many spreads above it: no seam a person sees (floor_holes' height and
    # normal maps, which tile). The same wrap at twice the median still fails.
    from mapping.tiling import RATIO_LIMIT

    rng = np.random.default_rng(0)
    s = tiling_scores(rng.random((64, 64), dtype=np.float32))
    row = s["u"]["scales"][-1]
    row.update(ratio=1.1, z=4.0, exceeds_max=True, phase_match=-1.0)
    ok, reasons = verdict(s)
    assert ok and f"at most {RATIO_LIMIT:g}x" in reasons[0], reasons
    row.update(ratio=2.0)
    assert not verdict(s)[0]

    from pathlib import Path

    from texsynth.io import read_image

    materials = Path(__file__).resolve().parents[1].parent / "shared" / "materials"
    if not materials.is_dir():
        pytest.skip(f"{materials} not available")
    for name in ("height.png", "normal.png"):
        s = tiling_scores(read_image(materials / "floor_holes" / name))
        assert any(r["z"] > Z_LIMIT and r["exceeds_max"] for r in s["u"]["scales"])
        ok, reasons = verdict(s)
        assert ok, reasons
