"""Helpers shared by the subcommands: argument parsing, input and output files."""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import sys
from pathlib import Path
from collections.abc import Iterator

import numpy as np

from .io import (
    ALPHA_EXTENSIONS,
    SIXTEEN_BIT_EXTENSIONS,
    WRITABLE_EXTENSIONS,
    ImageFileError,
    file_named_folder,
    read_image,
    write_image,
)

__all__ = [
    "UsageError",
    "add_common",
    "add_peer_options",
    "parse_wh",
    "read_image_arg",
    "check_output_arg",
    "write_image_arg",
    "output_folder",
    "print_json",
    "warn",
]


class UsageError(Exception):
    """Bad usage or bad input: the CLI prints one line and exits with status 2."""


def add_common(parser: argparse.ArgumentParser, *, output: bool = True, output_help: str | None = None,
               seed: bool = True) -> None:
    """Add the options every subcommand shares: --seed, --quiet and -o/--output.

    ``seed=False`` leaves --seed out, for a command that draws no random numbers
    (a --seed that changes nothing would mislead).
    """
    if seed:
        parser.add_argument(
            "--seed", type=int, default=0, metavar="N",
            help="random seed; the same command and seed give the same bytes (default: %(default)s)",
        )
    parser.add_argument(
        "-q", "--quiet", action="store_true",
        help="no progress bars or warnings on stderr (default: off; bars also hide when stderr is not a terminal)",
    )
    if output:
        parser.add_argument(
            "-o", "--output", required=True, metavar="PATH",
            help=output_help
            or "output file (.png, .jpg, .bmp, .tif); written atomically, never over an input (required)",
        )


def add_peer_options(parser: argparse.ArgumentParser) -> None:
    """--peer PATH / --no-peer: the Rust texture-synthesis command line as a peer."""
    g = parser.add_mutually_exclusive_group()
    g.add_argument("--peer", metavar="PATH", default=None,
                   help="the texture-synthesis binary (default: found on PATH or in ~/.cargo/bin)")
    g.add_argument("--no-peer", action="store_true", help="leave the Rust peer out (default: include it when found)")


_WH = re.compile(r"^\s*(-?\d+)\s*[xX×]\s*(-?\d+)\s*$")


def parse_wh(text: str, *, option: str = "--size") -> tuple[int, int]:
    """Parse ``WxH`` (or a single ``N`` for a square) into ``(height, width)``."""
    text = str(text)
    m = _WH.match(text)
    if m:
        w, h = int(m.group(1)), int(m.group(2))
    elif re.fullmatch(r"\s*-?\d+\s*", text):
        w = h = int(text)
    else:
        raise UsageError(f"{option} must look like WIDTHxHEIGHT, e.g. 256x256; got {text!r}")
    if w < 1 or h < 1:
        raise UsageError(f"{option} must be at least 1x1, got {text!r}")
    return h, w


def read_image_arg(path: str, what: str = "input") -> tuple[np.ndarray, int]:
    """Read an image given on the command line; errors become :class:`UsageError`."""
    try:
        return read_image(path, return_depth=True)
    except ImageFileError as exc:
        raise UsageError(f"{what} {exc}") from None


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_arg(path: str, *, inputs=(), extensions=WRITABLE_EXTENSIONS,
                     channels: int | None = None, bit_depth: int | None = None,
                     depth_source: str = "the input's 16 bits", what: str = "output") -> Path:
    """Validate an output path before any long work starts.

    Refuses a path equal to an input, an existing folder, a missing or read-only
    folder, an unsupported extension, and a format that cannot hold the image's
    alpha channel (``channels`` 2 or 4) or its 16 bits (``bit_depth`` 16; the
    message names ``depth_source``, e.g. "--bit-depth 16"), so a user never waits
    for a run that cannot be saved as asked. ``what`` names the option in the
    message (``"output"`` for ``-o``, ``"--diagnostics"``, ...).
    """
    out = Path(path)
    if out.is_dir():
        raise UsageError(f"{what} {out} is a folder; give a file name")
    if out.suffix.lower() not in extensions:
        raise UsageError(
            f"{what} {out}: unsupported format {out.suffix or '(none)'}; use one of {', '.join(extensions)}"
        )
    if channels in (2, 4) and out.suffix.lower() in WRITABLE_EXTENSIONS and out.suffix.lower() not in ALPHA_EXTENSIONS:
        raise UsageError(f"{what} {out}: {out.suffix} cannot store the alpha channel of the input; use .png")
    if (bit_depth == 16 and out.suffix.lower() in WRITABLE_EXTENSIONS
            and out.suffix.lower() not in SIXTEEN_BIT_EXTENSIONS):
        raise UsageError(f"{what} {out}: {out.suffix} holds only 8 bits per channel, so {depth_source} "
                         "would be lost; use .png or .tif")
    for src in inputs:
        if src is not None and (_same_file(out, Path(src)) or out.resolve() == Path(src).resolve()):
            raise UsageError(f"{what} {out} is the input file {src}; refusing to overwrite it")
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{what} folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise UsageError(f"{what} folder {folder} is not writable")
    if out.exists() and not os.access(out, os.W_OK):
        raise UsageError(f"{what} {out} is read-only")
    return out


def write_image_arg(path: str, image: np.ndarray, *, bit_depth: int = 8, inputs=()) -> Path:
    """Write an output image atomically, refusing to overwrite any input."""
    out = check_output_arg(path, inputs=inputs)
    try:
        return write_image(out, image, bit_depth=bit_depth)
    except ImageFileError as exc:
        raise UsageError(str(exc)) from None


def _check_output_folder(out: Path, inputs, writes) -> None:
    for src in inputs:
        for name in writes:
            if Path(src).resolve() == (out / name).resolve():
                raise UsageError(f"input {src} would be overwritten by the output {out / name}; "
                                 "choose another output folder")
    if out.exists() and not out.is_dir():
        raise UsageError(f"output {out} exists and is not a folder")
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise UsageError(f"output folder {out} is not writable")
    if (why := file_named_folder(out)) is not None:
        raise UsageError(f"-o {why}")


@contextlib.contextmanager
def output_folder(path: str, *, inputs=(), writes=()) -> Iterator[Path]:
    """The output folder of a command that writes several files, created if missing.

    ``writes`` are the file names the command writes there; an input that is
    one of them is refused, so no run overwrites its own exemplar. When the
    body fails or is interrupted (Ctrl-C), everything this run created is
    removed again: those of ``writes`` that did not exist before, then the
    folders it made (when empty), so an interrupted run leaves nothing behind,
    as a single-file command leaves no partial file. Files that were there
    before are kept (each was replaced atomically, or not at all).
    """
    out = Path(path)
    _check_output_folder(out, inputs, writes)
    made = []  # folders this run creates, outermost first
    for folder in reversed([out, *out.parents]):
        if not folder.exists():
            made.append(folder)
    existed = {name for name in writes if (out / name).exists()}
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot create output folder {out}: {exc.strerror or exc}") from None
    try:
        yield out
    except BaseException:
        for name in writes:
            if name not in existed:
                with contextlib.suppress(FileNotFoundError, IsADirectoryError, PermissionError):
                    (out / name).unlink()
        for folder in reversed(made):
            with contextlib.suppress(OSError):  # not empty: someone else's files, keep them
                folder.rmdir()
        raise


def print_json(obj) -> None:
    """Print ``obj`` as indented JSON on stdout (NumPy scalars converted)."""

    def default(o):
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON serialisable: {type(o).__name__}")

    print(json.dumps(obj, indent=2, default=default, sort_keys=True))


#: Share of an input's pixels transparent (alpha 0) from which the command says they are not copied.
TRANSPARENT_NOTE = 0.25


def transparent_pixels(image: np.ndarray, args, what: str = "input") -> np.ndarray | None:
    """The pixels of an input with alpha that are never copied (alpha 0; None without any, or with
    ``--alpha-as-data``), with a warning when they are much of it: the output is then made of the
    rest only (a sprite sheet's leaves packed edge to edge), which a user may not expect."""
    if args.alpha_as_data or image.ndim != 3 or image.shape[2] not in (2, 4):
        return None
    hidden = image[..., -1] == 0
    if not hidden.any():
        return None
    if hidden.mean() >= TRANSPARENT_NOTE:
        warn(f"{hidden.mean():.0%} of the {what} is transparent (alpha 0) and never copied: "
             "--alpha-as-data synthesizes the transparency too", quiet=args.quiet)
    return hidden


def warn_flags(result, *, quiet: bool = False, verbose: bool = False) -> None:
    """The failure flags of a result: one short warning line each; with ``verbose`` the measurements too."""
    from synth.detect import explain_flags, result_warnings

    diagnostics = result.diagnostics or {}
    for line in result_warnings(result):
        warn(line, quiet=quiet)
    if verbose and not quiet:
        for line in explain_flags(result.flags or {}, diagnostics.get("failure_scores")).splitlines():
            print(f"texsynth: measured: {line}", file=sys.stderr)


def warn(message: str, *, quiet: bool = False) -> None:
    """One warning line on stderr, unless quiet."""
    if message and not quiet:
        print(f"texsynth: warning: {message}", file=sys.stderr)
