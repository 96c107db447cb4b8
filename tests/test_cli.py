"""The command line on good and bad input: exit codes, one-line errors, nothing lost."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from texsynth.cli import COMMANDS, build_parser
from texsynth.io import file_named_folder

from conftest import SAMPLE, assert_clean_error, texsynth

def _bad_file(tmp_path, kind):
    p = tmp_path / "bad.png"
    if kind == "missing":
        return tmp_path / "missing.png"
    if kind == "folder":
        return tmp_path
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "text":
        p.write_text("I am text, not a PNG\n")
    elif kind == "truncated":
        data = SAMPLE.read_bytes()
        p.write_bytes(data[: len(data) // 3])
    return p


@pytest.mark.parametrize("kind,needle", [
    ("missing", "no such file"), ("folder", "folder"), ("empty", "empty"),
    ("text", "decode"), ("truncated", "truncated"),
])
def test_bad_input_file(tmp_path, kind, needle):
    bad = _bad_file(tmp_path, kind)
    out = tmp_path / "out.png"
    proc = texsynth("synth", bad, "-o", out, "--size", "32x32")
    assert_clean_error(proc, needle)
    assert not out.exists()


@pytest.mark.parametrize("args,needle", [
    (["--size", "12"], None),  # a bare N means NxN: not an error (checked below)
    (["--size", "axb"], "--size"),
    (["--size", "0x10"], "at least"),
    (["--size", "10x"], "--size"),
    (["--seed", "x"], "--seed"),
    (["--method", "nope"], "--method"),
    (["--window", "5"], "does not apply"),
    (["--mask", "missing.png", "--method", "efros-leung"], "no such file"),
])
def test_malformed_options(tmp_path, exemplar, args, needle):
    out = tmp_path / "out.png"
    proc = texsynth("synth", exemplar, "-o", out, *args, "--method", "quilting") if "--method" not in args \
        else texsynth("synth", exemplar, "-o", out, *args)
    if needle is None:
        assert proc.returncode == 0, proc.stderr
        assert cv2.imread(str(out)).shape[:2] == (12, 12)
        return
    assert_clean_error(proc, needle)
    assert not out.exists()


def test_output_problems(tmp_path, exemplar):
    before = exemplar.read_bytes()
    assert_clean_error(texsynth("synth", exemplar, "-o", exemplar), "refusing to overwrite")
    assert exemplar.read_bytes() == before
    assert_clean_error(texsynth("synth", exemplar, "-o", tmp_path / "nodir" / "o.png"), "does not exist")
    assert_clean_error(texsynth("synth", exemplar, "-o", tmp_path / "o.xyz"), "unsupported format")
    # the same file through another name
    os.symlink(exemplar, tmp_path / "link.png")
    assert_clean_error(texsynth("synth", exemplar, "-o", tmp_path / "link.png"), "refusing to overwrite")
    assert exemplar.read_bytes() == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores file permissions")
def test_read_only_output_folder(tmp_path, exemplar):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert_clean_error(texsynth("synth", exemplar, "-o", ro / "o.png"), "not writable")
    finally:
        ro.chmod(0o700)


def test_mask_of_wrong_size(tmp_path, exemplar):
    mask = tmp_path / "mask.png"
    cv2.imwrite(str(mask), np.zeros((10, 10), np.uint8))
    proc = texsynth("synth", exemplar, "-o", tmp_path / "o.png", "--method", "efros-leung", "--mask", mask)
    assert_clean_error(proc, "mask", "must match")


def test_help_lists_every_command_and_defaults():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(COMMANDS)
    for name, p in sub.choices.items():
        for action in p._actions:
            if action.dest in ("help",) or action.option_strings == []:
                continue
            assert action.help, f"{name} {action.option_strings} has no help"
            assert "default" in action.help or "required" in action.help, \
                f"texsynth {name} {action.option_strings[0]}: help does not state its default"


def test_synth_is_deterministic(tmp_path, exemplar):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for out in (a, b):
        proc = texsynth("synth", exemplar, "-o", out, "--size", "64x48", "--method", "quilting", "--seed", "3")
        assert proc.returncode == 0, proc.stderr
    assert a.read_bytes() == b.read_bytes()
    assert cv2.imread(str(a)).shape == (48, 64, 3)


def test_sixteen_bit_in_sixteen_bit_out(tmp_path):
    x = (cv2.imread(str(SAMPLE)).astype(np.uint16) * 257)
    src = tmp_path / "x16.png"
    cv2.imwrite(str(src), x)
    out = tmp_path / "y16.png"
    proc = texsynth("synth", src, "-o", out, "--size", "40x40", "--method", "quilting")
    assert proc.returncode == 0, proc.stderr
    assert cv2.imread(str(out), cv2.IMREAD_UNCHANGED).dtype == np.uint16


def _default_sigint():
    """In the child: SIGINT as a terminal would deliver it. A shell's background job (and
    ``nohup``) starts with SIGINT ignored, which the child would inherit."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _wait_inside_command(proc, cpu_s=4.0, timeout=120.0):
    """Wait until the child has spent ``cpu_s`` seconds of CPU: past the interpreter's start-up
    and the imports (about 2 s of CPU), inside the synthesis, however loaded the machine is."""
    stat = Path(f"/proc/{proc.pid}/stat")
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # no /proc (not Linux): fall back to a fixed wait
            time.sleep(6.0)
            return
        if (int(fields[11]) + int(fields[12])) / tick >= cpu_s:  # utime + stime
            return
        time.sleep(0.1)


def test_sigint_leaves_no_partial_output(tmp_path, exemplar):
    out = tmp_path / "o.png"
    proc = subprocess.Popen(
        [sys.executable, "-m", "texsynth.cli", "synth", str(exemplar), "-o", str(out),
         "--method", "efros-leung", "--size", "400x400"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint,
    )
    _wait_inside_command(proc)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == [exemplar]


def _corrupt(tmp_path, kind):
    img = (np.random.default_rng(0).random((64, 64, 3)) * 255).astype(np.uint8)
    ext = {"png": ".png", "jpeg": ".jpg"}[kind]
    good = tmp_path / f"good{ext}"
    cv2.imwrite(str(good), img)
    data = bytearray(good.read_bytes())
    n = len(data) // 2
    if kind == "png":
        data[200:260] = b"\0" * 60  # IDAT CRC no longer matches
    else:
        data[n:n + 40] = b"\xff\x00" * 20  # libjpeg decodes this with only a warning
    bad = tmp_path / f"bad{ext}"
    bad.write_bytes(bytes(data))
    return bad


@pytest.mark.parametrize("kind", ["png", "jpeg"])
def test_corrupt_data_is_one_clean_line(tmp_path, kind):
    bad = _corrupt(tmp_path, kind)
    out = tmp_path / "o.png"
    assert_clean_error(texsynth("synth", bad, "-o", out, "--size", "16x16", "--method", "quilting"), str(bad))
    assert not out.exists()


def test_diagnostics_path_is_checked_first(tmp_path, exemplar):
    before = exemplar.read_bytes()
    out = tmp_path / "o.png"
    for diag, needle in [(exemplar, "unsupported format"), (tmp_path / "no" / "d.json", "does not exist"),
                         (out.with_suffix(".json").with_name("o.png.json"), None)]:
        proc = texsynth("synth", exemplar, "-o", out, "--size", "16x16", "--method", "quilting",
                        "--diagnostics", diag)
        if needle is None:
            assert proc.returncode == 0, proc.stderr
            assert '"method": "quilting"' in Path(diag).read_text()
        else:
            assert_clean_error(proc, needle)
            assert not out.exists()
    assert exemplar.read_bytes() == before


def test_alpha_to_jpeg_refused_before_work(tmp_path):
    rgba = tmp_path / "rgba.png"
    cv2.imwrite(str(rgba), np.full((16, 16, 4), 128, np.uint8))
    proc = texsynth("synth", rgba, "-o", tmp_path / "o.jpg", "--size", "16x16")
    assert_clean_error(proc, "alpha")
    assert "wrote" not in proc.stderr


def test_report_refuses_to_overwrite_its_exemplar(tmp_path, exemplar):
    folder = tmp_path / "rep"
    folder.mkdir()
    victim = folder / "speed_accuracy.png"
    victim.write_bytes(exemplar.read_bytes())
    proc = texsynth("report", victim, "-o", folder, "--size", "16x16", "--methods", "quilting", "--no-peer")
    assert_clean_error(proc, "overwritten")
    assert victim.read_bytes() == exemplar.read_bytes()


def test_no_command_is_a_one_line_error():
    assert_clean_error(texsynth(), "no command")


@pytest.mark.parametrize("command, name", [("report", "page.html"), ("bench", "bench.json"), ("batch", "out.csv")])
def test_folder_output_named_like_a_file_is_refused(tmp_path, exemplar, command, name):
    # `-o page.html` once made a folder called page.html; now it says -o is a folder, and makes nothing.
    first = exemplar.parent if command == "batch" else exemplar
    proc = texsynth(command, first, "-o", tmp_path / name)
    assert_clean_error(proc, name, "folder")
    assert not (tmp_path / name).exists()
    (tmp_path / "v1.json").mkdir()  # an existing folder of that name is the user's choice
    assert file_named_folder(tmp_path / "v1.json") is None
