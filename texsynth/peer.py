"""The Rust ``texture-synthesis`` command line as a peer for benchmarks and reports.

Embark Studios' ``texture-synthesis`` (crates.io ``texture-synthesis-cli`` 0.8.3)
is what many users would otherwise pick, so the bench and the report run it next
to our methods, with its default settings, on the same exemplar, output size and
seed. It does not expose a provenance map, so every metric that needs one is
``None`` for it.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from texcore import as_image, parse_size, restore_layout
from synth.result import SynthesisResult

__all__ = ["PEER_METHOD", "PeerError", "find_peer", "peer_command", "peer_version", "run_peer"]

#: The ``method`` name peer results and records carry.
PEER_METHOD = "texture-synthesis"
_BINARY = "texture-synthesis"


class PeerError(RuntimeError):
    """The peer binary is missing, failed, or wrote no usable image."""


def find_peer(path: str | os.PathLike | None = None) -> str | None:
    """Locate the ``texture-synthesis`` binary.

    Parameters
    ----------
    path : str or PathLike, optional
        An explicit binary (or a folder holding it). When given, it must exist and
        be executable; otherwise ``None`` is returned.

    Returns
    -------
    str or None
        The binary's path: ``path``, else the one on ``PATH``, else
        ``~/.cargo/bin/texture-synthesis``; ``None`` when none is found.

    References
    ----------
    Embark Studios, texture-synthesis 0.8 (multiresolution pixel synthesis after
    Opara & Stachowiak, "More Like This, Please! Texture Synthesis and Remixing
    from a Single Example", 2019).

    Examples
    --------
    >>> find_peer("/nonexistent/texture-synthesis") is None
    True
    """
    if path is not None:
        p = Path(path).expanduser()
        if p.is_dir():
            p = p / _BINARY
        return str(p) if p.is_file() and os.access(p, os.X_OK) else None
    found = shutil.which(_BINARY)
    if found:
        return found
    cargo = Path(os.path.expanduser(f"~/.cargo/bin/{_BINARY}"))
    return str(cargo) if cargo.is_file() and os.access(cargo, os.X_OK) else None


def peer_version(binary: str) -> str:
    """The peer's ``--version`` line, e.g. ``"texture-synthesis 0.8.3"`` (``"unknown"`` on failure)."""
    try:
        out = subprocess.run([binary, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _to_exemplar_layout(img: np.ndarray, channels: int) -> np.ndarray:
    # The peer always writes RGBA; grey input comes back with R = G = B.
    if img.ndim == 2:
        img = img[..., None]
    if channels == 1:
        return img[..., :1] if img.shape[2] < 3 else img[..., :3].mean(axis=2, keepdims=True)
    if channels == 3:
        return img[..., :3] if img.shape[2] >= 3 else np.repeat(img[..., :1], 3, axis=2)
    if img.shape[2] == 4:
        return img
    rgb = img[..., :3] if img.shape[2] >= 3 else np.repeat(img[..., :1], 3, axis=2)
    return np.dstack([rgb, np.ones(rgb.shape[:2], np.float32)])


def peer_command(binary: str, exemplar_png, out_png, size, *, seed: int = 0,
                 threads: int | None = None, tiling: bool = False) -> list[str]:
    """The ``texture-synthesis generate`` command line :func:`run_peer` runs.

    ``tiling=True`` adds the peer's ``--tiling`` flag (0.8.3: "Enables tiling of
    the output image"), so that a comparison of tileable outputs gives the peer
    its own tiling mode rather than judging its plain output's wrap seams.

    Examples
    --------
    >>> " ".join(peer_command("ts", "in.png", "out.png", (48, 64), seed=3, tiling=True))
    'ts --out-size 64x48 --seed 3 --no-progress --tiling -o out.png generate in.png'
    """
    h, w = parse_size(size)
    cmd = [str(binary), "--out-size", f"{w}x{h}", "--seed", str(int(seed)), "--no-progress"]
    if threads is not None:
        cmd += ["--threads", str(int(threads))]
    if tiling:
        cmd.append("--tiling")
    return cmd + ["-o", str(out_png), "generate", str(exemplar_png)]


def _failure_line(text: str) -> str:
    """The line of the peer's output that says why it failed: a Rust panic's message (the line after
    ``panicked at``: its last lines are the backtrace's note), else the last line.

    >>> _failure_line("thread 'main' panicked at src/x.rs:1:2:\\nindex out of bounds\\nnote: run with RUST_BACKTRACE")
    'panicked: index out of bounds'
    """
    lines = [ln.strip() for ln in text.strip().splitlines() if ln.strip()]
    for i, ln in enumerate(lines[:-1]):
        if "panicked at" in ln:
            return f"panicked: {lines[i + 1]}"
    return lines[-1] if lines else "no output"


def run_peer(
    exemplar: np.ndarray,
    size,
    *,
    seed: int = 0,
    binary: str | os.PathLike | None = None,
    threads: int | None = None,
    timeout: float = 600.0,
    tiling: bool = False,
) -> SynthesisResult:
    """Run ``texture-synthesis generate`` with its default settings.

    The exemplar is written as an 8-bit PNG into a temporary folder, the peer
    synthesizes ``size`` from it with ``--seed seed``, and the result is loaded
    back in the exemplar's layout (grey stays grey, RGB stays RGB).

    Parameters
    ----------
    exemplar : ndarray, (H, W) or (H, W, C) with C in 1, 3, 4
        Float in [0, 1].
    size : int or (height, width)
        Output size.
    seed : int
        The peer's ``--seed``. With more than one thread its output still varies
        slightly from run to run (the peer's own documentation says so).
    binary : str or PathLike, optional
        The binary; found with :func:`find_peer` when omitted.
    threads : int, optional
        ``--threads``; the peer's default (all logical cores) when ``None``.
        ``threads=1`` makes the output fully deterministic.
    timeout : float
        Seconds before the run is abandoned.
    tiling : bool
        Run the peer in its tiling mode (``--tiling``): the output wraps around,
        as our methods' ``tileable=True`` outputs do.

    Returns
    -------
    SynthesisResult
        ``method="texture-synthesis"``, ``source=None`` (provenance unknown),
        ``elapsed`` the wall time of the peer process (start-up and PNG I/O
        included, a few milliseconds).

    Raises
    ------
    PeerError
        No binary, a failed or timed-out run, or no output image.
    ValueError
        Bad exemplar, size or seed.

    References
    ----------
    Opara & Stachowiak, "More Like This, Please! Texture Synthesis and Remixing
    from a Single Example", arXiv:1905.00011, 2019 (the algorithm the peer implements).

    Examples
    --------
    >>> import numpy as np
    >>> ex = np.random.default_rng(0).random((32, 32, 3), dtype=np.float32)
    >>> run_peer(ex, (48, 64)).image.shape        # doctest: +SKIP
    (48, 64, 3)
    """
    from texsynth.io import read_image, write_image

    img, was_2d = as_image(exemplar)
    channels = img.shape[2]
    if channels not in (1, 3, 4):
        raise ValueError(f"the peer takes 1, 3 or 4 channels, got {channels}")
    h, w = parse_size(size)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    exe = find_peer(binary)
    if exe is None:
        raise PeerError(
            f"texture-synthesis binary not found ({binary or 'PATH and ~/.cargo/bin'}); "
            "install it with `cargo install texture-synthesis-cli`"
        )
    with tempfile.TemporaryDirectory(prefix="texsynth-peer-") as tmp:
        src, out = Path(tmp) / "exemplar.png", Path(tmp) / "out.png"
        write_image(src, img[..., 0] if channels == 1 else img)
        cmd = peer_command(exe, src, out, (h, w), seed=seed, threads=threads, tiling=tiling)
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise PeerError(f"texture-synthesis took more than {timeout:g} s") from None
        except OSError as exc:
            raise PeerError(f"cannot run {exe}: {exc}") from None
        elapsed = time.perf_counter() - t0
        if proc.returncode != 0 or not out.is_file():
            raise PeerError(f"texture-synthesis failed (exit {proc.returncode}): "
                            f"{_failure_line(proc.stderr or proc.stdout)}")
        result = read_image(out)
    if result.shape[:2] != (h, w):
        raise PeerError(f"texture-synthesis wrote {result.shape[1]}x{result.shape[0]}, asked for {w}x{h}")
    image = np.ascontiguousarray(_to_exemplar_layout(result, channels), dtype=np.float32)
    params = {"seed": int(seed), "threads": threads, "settings": "defaults", "tileable": bool(tiling)}
    return SynthesisResult(
        image=restore_layout(image, was_2d),
        source=None,
        method=PEER_METHOD,
        params=params,
        diagnostics={"command": " ".join(["texture-synthesis", *cmd[1:-4], "generate"])},
        seam_cost=None,
        flags={},
        elapsed=float(elapsed),
    )
