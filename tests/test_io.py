"""Image I/O: formats, bit depth, channel order, atomic writes, corrupt files."""
from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest

from texsynth.io import ImageFileError, read_image, write_image


def test_rgb_order_is_converted_once(tmp_path):
    rgb = np.zeros((4, 5, 3), np.uint8)
    rgb[..., 0] = 255  # pure red
    cv2.imwrite(str(tmp_path / "red.png"), rgb[..., ::-1])  # OpenCV writes BGR
    img = read_image(tmp_path / "red.png")
    assert img.dtype == np.float32 and img.shape == (4, 5, 3)
    assert np.all(img[..., 0] == 1) and np.all(img[..., 1:] == 0)
    write_image(tmp_path / "back.png", img)
    assert np.array_equal(cv2.imread(str(tmp_path / "back.png")), rgb[..., ::-1])


@pytest.mark.parametrize("bit_depth", [8, 16])
def test_quantized_in_bands_as_at_once(tmp_path, monkeypatch, bit_depth):
    """Writing quantizes a band of rows at a time: the file holds round(clip(x) * scale),
    the values of one pass over the whole image, out-of-range values clipped."""
    import texsynth.io as io

    monkeypatch.setattr(io, "_QUANTIZE_PIXELS", 100)  # bands of a few rows, one short
    img = (np.random.default_rng(3).random((37, 29, 3), dtype=np.float32) * 1.2 - 0.1).astype(np.float32)
    write_image(tmp_path / "q.png", img, bit_depth=bit_depth)
    scale, dtype = (65535.0, np.uint16) if bit_depth == 16 else (255.0, np.uint8)
    want = np.round(np.clip(img, 0.0, 1.0) * scale).astype(dtype)[..., ::-1]
    assert np.array_equal(cv2.imread(str(tmp_path / "q.png"), cv2.IMREAD_UNCHANGED), want)


def test_gray_stays_one_channel(tmp_path):
    g = (np.arange(20, dtype=np.uint8) * 12).reshape(4, 5)
    cv2.imwrite(str(tmp_path / "g.png"), g)
    img = read_image(tmp_path / "g.png")
    assert img.shape == (4, 5)
    np.testing.assert_array_equal(np.round(img * 255).astype(np.uint8), g)


@pytest.mark.parametrize("ext", [".png", ".tif"])
def test_sixteen_bit_alpha_round_trip(tmp_path, ext):
    x = np.random.default_rng(0).integers(0, 65536, (6, 7, 4), dtype=np.uint16)
    cv2.imwrite(str(tmp_path / f"x{ext}"), x)
    img, depth = read_image(tmp_path / f"x{ext}", return_depth=True)
    assert depth == 16 and img.shape == (6, 7, 4)
    write_image(tmp_path / f"y{ext}", img, bit_depth=16)
    assert np.array_equal(cv2.imread(str(tmp_path / f"y{ext}"), cv2.IMREAD_UNCHANGED), x)


def test_jpeg_and_bmp(tmp_path):
    img = np.random.default_rng(1).random((8, 8, 3)).astype(np.float32)
    for ext in (".jpg", ".bmp"):
        write_image(tmp_path / f"a{ext}", img)
        back = read_image(tmp_path / f"a{ext}")
        assert back.shape == img.shape
    assert np.abs(read_image(tmp_path / "a.bmp") - img).max() <= 0.5 / 255 + 1e-6


def _png_zero_width() -> bytes:
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", 0, 4, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")


@pytest.mark.parametrize("content,needle", [
    (b"", "empty"),
    (b"this is not an image", "decode"),
    (None, "truncated"),
    (_png_zero_width(), "decode"),
])
def test_bad_files_raise_clear_errors(tmp_path, content, needle):
    p = tmp_path / "bad.png"
    if content is None:
        ok = cv2.imwrite(str(tmp_path / "good.png"), np.full((64, 64, 3), 77, np.uint8))
        assert ok
        data = (tmp_path / "good.png").read_bytes()
        content = data[: len(data) // 2]
    p.write_bytes(content)
    with pytest.raises(ImageFileError, match=needle):
        read_image(p)


def test_missing_and_folder(tmp_path):
    with pytest.raises(ImageFileError, match="no such file"):
        read_image(tmp_path / "nope.png")
    with pytest.raises(ImageFileError, match="folder"):
        read_image(tmp_path)


def test_write_is_atomic_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "out.png"
    target.write_bytes(b"old content")

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr("os.replace", boom)
    with pytest.raises(KeyboardInterrupt):
        write_image(target, np.zeros((4, 4), np.float32))
    assert target.read_bytes() == b"old content"
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]  # no temporary left


def test_write_refuses_bad_targets(tmp_path):
    img = np.zeros((4, 4, 4), np.float32)
    with pytest.raises(ImageFileError, match="does not exist"):
        write_image(tmp_path / "no" / "x.png", img)
    with pytest.raises(ImageFileError, match="alpha"):
        write_image(tmp_path / "x.jpg", img)
    with pytest.raises(ImageFileError, match="format"):
        write_image(tmp_path / "x.gif", img)
    with pytest.raises(ImageFileError, match="NaN"):
        write_image(tmp_path / "x.png", np.full((2, 2), np.nan, np.float32))


@pytest.mark.parametrize("ext", [".jpg", ".bmp"])
def test_sixteen_bits_into_an_eight_bit_format_is_refused(tmp_path, ext):
    # JPEG and BMP hold 8 bits: writing 16 would silently drop half of them.
    with pytest.raises(ImageFileError, match="8 bits"):
        write_image(tmp_path / f"x{ext}", np.zeros((4, 4, 3), np.float32), bit_depth=16)
    assert list(tmp_path.iterdir()) == []
    write_image(tmp_path / f"x{ext}", np.zeros((4, 4, 3), np.float32), bit_depth=8)


def _run_cli(argv):
    from texsynth.cli import main

    return main(argv)


@pytest.mark.parametrize("ext", [".jpg", ".jpeg", ".bmp"])
def test_cli_synth_refuses_16_bit_input_into_an_8_bit_format(tmp_path, ext, capsys, monkeypatch):
    import synth

    src = tmp_path / "in16.png"
    cv2.imwrite(str(src), np.random.default_rng(0).integers(0, 65536, (24, 24, 3), dtype=np.uint16))
    calls = []
    monkeypatch.setattr(synth, "synthesize", lambda *a, **k: calls.append(1))  # must not be reached
    out = tmp_path / f"out{ext}"
    assert _run_cli(["synth", str(src), "-o", str(out), "--size", "32x32"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("texsynth: error:") and "16" in err and ".png" in err
    assert not out.exists() and not calls and sorted(p.name for p in tmp_path.iterdir()) == ["in16.png"]


def test_cli_render_refuses_bit_depth_16_into_jpeg(tmp_path, capsys, monkeypatch):
    import render.scene

    src = tmp_path / "tex.png"
    cv2.imwrite(str(src), np.full((16, 16, 3), 128, np.uint8))
    monkeypatch.setattr(render.scene, "render", lambda *a, **k: pytest.fail("rendered before refusing"))
    for ext in (".jpg", ".bmp"):
        out = tmp_path / f"r{ext}"
        assert _run_cli(["render", str(src), "-o", str(out), "--bit-depth", "16", "--size", "16x16"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "--bit-depth 16" in err and not out.exists()
