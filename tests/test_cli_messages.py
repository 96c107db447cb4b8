"""Command-line messages speak command-line terms, and the one rule for bad arguments
(issue 13, issue 14's rough edges): errors are one line, exit 2, nothing written;
clamps are one warning line."""
from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest
from texsynth.cli import main

from conftest import assert_clean_error
from conftest import texsynth as texsynth_process


class Run:
    """A CLI run in this process (fast): exit status and stderr."""

    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


@pytest.fixture
def texsynth(capsys):
    def run(*args):
        capsys.readouterr()
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:  # --help
            rc = exc.code
        out = capsys.readouterr()
        return Run(rc, out.out, out.err)

    return run




def _warnings(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if line.startswith("texsynth: warning: ")]


def _no_api_terms(line: str):
    for api in ("allow_large", "err_threshold", "exemplar_tileable", "=True", "Light("):
        assert api not in line, line


def test_graphcut_overlap_at_least_the_patch_is_an_error(tmp_path, exemplar, texsynth):
    # Issue 14 bug 2: it was clamped to patch - 1 (a 1-pixel step, 49 s).
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--patch", "48", "--overlap", "100", "--size", "64x64")
    assert_clean_error(proc, "--overlap 100", "--patch")
    _no_api_terms(proc.stderr)
    assert not out.exists()


def test_graphcut_whole_exemplar_margin_is_clamped_with_one_warning(tmp_path, exemplar, texsynth):
    # Default patches: --overlap is the margin around the claimed third of the whole
    # exemplar, or (under 160 px) the overlap of the default half-side patch; one larger
    # than that allows is clamped (the one rule, the user gave no --patch), never a 1-px step.
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--overlap", "100", "--size", "64x64")
    assert proc.returncode == 0, proc.stderr
    clamps = [w for w in _warnings(proc.stderr) if "is larger than" in w]
    assert len(clamps) == 1 and clamps[0].startswith("texsynth: warning: --overlap 100 is larger than"), clamps


def test_quilting_overlap_at_least_the_block_is_an_error(tmp_path, exemplar, texsynth):
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--method", "quilting", "--block", "16",
                    "--overlap", "16", "--size", "32x32")
    assert_clean_error(proc, "--overlap 16", "--block")
    assert not out.exists()


@pytest.mark.parametrize("args,needles", [
    (["--method", "efros-leung", "--err-threshold", "-1"], ["--err-threshold"]),
    (["--method", "pixel-fast", "--jitter", "2"], ["--jitter"]),
    (["--method", "efros-leung", "--window", "4"], ["--window", "odd"]),
    (["--method", "graphcut", "--k", "0"], ["--k"]),
])
def test_library_errors_name_the_flags(tmp_path, exemplar, args, needles, texsynth):
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--size", "16x16", *args)
    assert_clean_error(proc, *needles)
    _no_api_terms(proc.stderr)
    assert not out.exists()


def test_negative_size_is_refused_clearly(tmp_path, exemplar, texsynth):
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--size", "-5x10")
    assert_clean_error(proc, "--size", "at least 1x1", "-5x10")
    assert "expected one argument" not in proc.stderr
    assert not out.exists()


def test_help_documents_the_rule_square_sizes_and_every_default(texsynth):
    proc = texsynth("synth", "--help")
    assert proc.returncode == 0
    text = " ".join(proc.stdout.split())
    assert "a single N means NxN" in text
    assert "clamped with one warning line" in text and "inconsistent pair" in text
    for flag in ("--candidates", "--patch", "--window", "--err-threshold", "--kappa"):
        assert flag in text
    assert text.count("(default:") >= 25


@pytest.mark.parametrize("args,warning", [
    (["--patch", "500"], "texsynth: warning: --patch 500 is larger than the 96x96 exemplar; using 96"),
    (["--method", "pixel-fast", "--levels", "20"],
     "texsynth: warning: --levels 20 is larger than the 8 pyramid levels of the 96x96 exemplar; using 8"),
    (["--method", "quilting", "--block", "200"],
     "texsynth: warning: --block 200 is larger than the 96x96 exemplar; using 96"),
])
def test_clamps_give_one_warning_line_and_a_diagnostics_record(tmp_path, exemplar, args, warning, texsynth):
    import json

    out, diag = tmp_path / "o.png", tmp_path / "d.json"
    proc = texsynth("synth", exemplar, "-o", out, "--size", "48x48", "--diagnostics", diag, *args)
    assert proc.returncode == 0, proc.stderr
    clamps = [w for w in _warnings(proc.stderr) if "is larger than" in w]
    assert clamps == [warning]
    record = json.loads(diag.read_text())
    assert list(record["diagnostics"]["clamped"]) == [args[-2].lstrip("-")]


def test_efros_leung_window_larger_than_a_tiny_exemplar(tmp_path, texsynth):
    # "window must be an odd int <= 4" for a 4x4 exemplar: now clamped to the largest odd, 3.
    ex = tmp_path / "tiny.png"
    cv2.imwrite(str(ex), np.random.default_rng(0).integers(0, 256, (4, 4, 3), dtype=np.uint8))
    out = tmp_path / "o.png"
    proc = texsynth("synth", ex, "-o", out, "--method", "efros-leung", "--size", "6x6")
    assert proc.returncode == 0, proc.stderr
    (line,) = [w for w in _warnings(proc.stderr) if "--window" in w]
    assert "--window 11 is larger than the 4x4 exemplar" in line and line.endswith("using 3")
    assert "--exemplar-tileable" in line
    _no_api_terms(line)


def test_pixel_fast_huge_window_names_the_window(tmp_path, exemplar, monkeypatch, capsys):
    import texcore.memory

    monkeypatch.setattr(texcore.memory, "available_memory", lambda: 8 << 30)
    out = tmp_path / "o.png"
    rc = main(["synth", str(exemplar), "-o", str(out), "--method", "pixel-fast", "--window", "95",
               "--size", "32x32", "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert err[0].startswith("texsynth: error: pixel-fast with --window 95")
    assert "use a smaller --window or --allow-large" in err[0]
    assert not out.exists()


def test_memory_message_names_the_flags(tmp_path, exemplar, monkeypatch, capsys):
    import texcore.memory

    monkeypatch.setattr(texcore.memory, "available_memory", lambda: 1 << 30)
    out = tmp_path / "o.png"
    rc = main(["synth", str(exemplar), "-o", str(out), "--size", "30000x30000", "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1, err
    assert "use a smaller --size or --allow-large" in err[0]
    _no_api_terms(err[0])
    assert not out.exists()


def test_output_naming_an_existing_folder(tmp_path, exemplar, texsynth):
    folder = tmp_path / "folder"
    folder.mkdir()
    assert_clean_error(texsynth("synth", exemplar, "-o", folder), "is a folder")


def test_diagnostics_messages_name_the_flag(tmp_path, exemplar, texsynth):
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--diagnostics", tmp_path / "in.png")
    assert_clean_error(proc, "--diagnostics", "unsupported format .png")
    proc = texsynth("synth", exemplar, "-o", out, "--diagnostics", tmp_path / "nodir" / "d.json")
    assert_clean_error(proc, "--diagnostics folder", "does not exist")
    assert not out.exists()


def test_one_pixel_exemplar_warns(tmp_path, texsynth):
    ex = tmp_path / "one.png"
    cv2.imwrite(str(ex), np.full((1, 1, 3), 77, np.uint8))
    out = tmp_path / "o.png"
    proc = texsynth("synth", ex, "-o", out, "--size", "2x2")
    assert proc.returncode == 0, proc.stderr
    assert any("1x1" in w for w in _warnings(proc.stderr)), proc.stderr
    assert (cv2.imread(str(out)) == 77).all()


def test_all_black_mask_warns_and_returns_the_input(tmp_path, exemplar, texsynth):
    mask = tmp_path / "mask.png"
    cv2.imwrite(str(mask), np.zeros((96, 96), np.uint8))
    out = tmp_path / "o.png"
    proc = texsynth("synth", exemplar, "-o", out, "--method", "efros-leung", "--mask", mask)
    assert proc.returncode == 0, proc.stderr
    assert "texsynth: warning: the --mask selects no pixel to fill; the output is the input unchanged" \
        in _warnings(proc.stderr)
    assert (cv2.imread(str(out)) == cv2.imread(str(exemplar))).all()


def _png_with_header(width: int, height: int) -> bytes:
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 101))
            + chunk(b"IEND", b""))


def test_header_larger_than_the_decoder_allows(tmp_path, texsynth):
    # A tiny file whose header declares 100000x100000 pixels: cv2 refuses it by assertion.
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(_png_with_header(100000, 100000))
    out = tmp_path / "o.png"
    proc = texsynth_process("synth", bomb, "-o", out)  # the whole process: nothing else on stderr
    assert_clean_error(proc, "100000x100000", "more pixels than the image decoder allows")
    assert "internal error" not in proc.stderr
    assert not out.exists()
    proc = texsynth("tiling", bomb)
    assert_clean_error(proc, "more pixels than the image decoder allows")


def test_render_light_message_names_the_flag(tmp_path, exemplar, texsynth):
    out = tmp_path / "r.png"
    proc = texsynth("render", exemplar, "-o", out, "--light", "0,0,0", "--size", "16x16")
    assert_clean_error(proc, "--light")
    _no_api_terms(proc.stderr)
    assert not out.exists()


def test_a_subcommand_that_fails_to_import_is_not_hidden(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "texsynth.commands.tiling", None)  # import fails
    assert main(["synth", "--help"]) == 1
    err = capsys.readouterr().err
    assert "internal error" in err and "tiling" in err


def test_flag_warnings_are_short_and_the_measurements_go_to_verbose_and_diagnostics(tmp_path, texsynth):
    # Issue 23: one short line per flag; -v adds the measurements; --quiet prints nothing.
    import json

    yy, xx = np.mgrid[0:64, 0:64]
    ramp = tmp_path / "ramp.png"
    cv2.imwrite(str(ramp), (np.dstack([yy * 4, xx * 4, (yy + xx) * 2]) % 256).astype(np.uint8))
    out, diag = tmp_path / "o.png", tmp_path / "d.json"
    args = ("synth", ramp, "-o", out, "--size", "128x128", "--method", "quilting")
    plain = texsynth(*args, "--diagnostics", diag)
    assert plain.returncode == 0, plain.stderr
    flagged = [w for w in _warnings(plain.stderr) if "): " in w]
    assert flagged and all(len(w) < 160 for w in flagged), flagged
    assert not any(ch.isdigit() for w in flagged for ch in w)
    assert "measured:" not in plain.stderr
    record = json.loads(diag.read_text())
    assert record["warnings"] == [w.removeprefix("texsynth: warning: ") for w in flagged]
    assert len(record["measurements"]) == len(flagged)
    verbose = texsynth(*args, "-v")
    assert [w for w in _warnings(verbose.stderr) if "): " in w] == flagged
    assert verbose.stderr.count("texsynth: measured: ") == len(flagged)
    assert texsynth(*args, "--quiet").stderr == ""
