"""Image files in and out: the one place where OpenCV's BGR order is converted.

Images in the library are float32 arrays in [0, 1], (H, W) for grayscale or
(H, W, C) with RGB(A) channel order. Files keep their bit depth: 8-bit in gives
8-bit out, 16-bit in gives 16-bit out.
"""
from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np

__all__ = ["ImageFileError", "read_image", "read_rgb", "write_image", "encode_png", "atomic_write_bytes",
           "atomic_write_text", "WRITABLE_EXTENSIONS", "ALPHA_EXTENSIONS", "SIXTEEN_BIT_EXTENSIONS",
           "file_named_folder"]

#: File extensions ``write_image`` can produce.
WRITABLE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
#: Extensions whose files can hold 16 bits per channel.
SIXTEEN_BIT_EXTENSIONS = (".png", ".tif", ".tiff")
#: Extensions whose files can hold an alpha channel.
ALPHA_EXTENSIONS = (".png", ".tif", ".tiff", ".bmp")
#: Suffixes of the files a command writes: a folder output given one of them was meant as a file.
FILE_EXTENSIONS = WRITABLE_EXTENSIONS + (".html", ".htm", ".json", ".csv", ".svg", ".txt")
#: Refuse to decode images larger than this many pixels (a decompression bomb guard).
MAX_PIXELS = 1 << 28


class ImageFileError(ValueError):
    """An image file that cannot be read or written; the message says why."""


def _check_readable(path: Path) -> bytes:
    if not path.exists():
        raise ImageFileError(f"{path}: no such file")
    if path.is_dir():
        raise ImageFileError(f"{path}: is a folder, not an image file")
    try:
        data = path.read_bytes()
    except PermissionError:
        raise ImageFileError(f"{path}: permission denied") from None
    except OSError as exc:
        raise ImageFileError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if not data:
        raise ImageFileError(f"{path}: empty file")
    return data


_DECODER_ERRORS = re.compile(r"corrupt|error|premature|invalid|bad ", re.IGNORECASE)


class _TooLarge(Exception):
    """The decoder refused the declared image size."""


def _decode_quietly(buf: np.ndarray):
    """``cv2.imdecode`` with the decoders' own stderr messages captured, not printed.

    libpng, libjpeg, libtiff and OpenCV's logger write to file descriptor 2; the
    CLI promises one error line, so they are collected and returned instead.
    """
    try:
        sys.stderr.flush()
    except (AttributeError, ValueError):
        pass
    saved = os.dup(2)
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 2)
        try:
            img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
        except cv2.error as exc:
            # OpenCV refuses, by assertion, a header that declares more pixels than
            # its decoders allow (CV_IO_MAX_IMAGE_PIXELS): bad input, not a bug.
            if "CV_IO_MAX_IMAGE_PIXELS" in str(exc) or "validateInputImageSize" in str(exc):
                raise _TooLarge() from None
            raise
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        sink.seek(0)
        messages = sink.read().decode("utf-8", "replace").strip()
    return img, messages


def _declared_size(data: bytes) -> str:
    """``"WxH"`` from a PNG header, else ``""`` (only said in a message)."""
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and len(data) >= 24:
        w, h = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        return f"{w}x{h}"
    return ""


def _png_complete(data: bytes) -> bool:
    # libpng decodes a truncated file into a partly black image without failing;
    # a complete PNG ends with its IEND chunk.
    return data.rstrip(b"\x00")[-8:-4] == b"IEND"


def read_image(path, *, return_depth: bool = False):
    """Read an image file into a float32 array in [0, 1].

    Parameters
    ----------
    path : str or Path
        A PNG, JPEG, BMP or TIFF file.
    return_depth : bool
        Also return the file's bit depth per channel (8 or 16).

    Returns
    -------
    image : ndarray of float32
        (H, W) for grayscale, (H, W, 3) RGB, (H, W, 4) RGBA (alpha kept).
    depth : int
        Only with ``return_depth``.

    Raises
    ------
    ImageFileError
        Missing, unreadable, empty, truncated, corrupt or zero-pixel files.

    Examples
    --------
    >>> img = read_image("samples/pebbles.png")   # doctest: +SKIP
    >>> img.shape, img.dtype                       # doctest: +SKIP
    ((96, 96, 3), dtype('float32'))
    """
    path = Path(path)
    data = _check_readable(path)
    if data[:8] == b"\x89PNG\r\n\x1a\n" and not _png_complete(data):
        raise ImageFileError(f"{path}: truncated PNG file")
    try:
        img, messages = _decode_quietly(np.frombuffer(data, np.uint8))
    except _TooLarge:
        size = _declared_size(data)
        what = f"a {size} image" if size else "an image"
        raise ImageFileError(f"{path}: the header declares {what}, more pixels than the image decoder "
                             "allows; refusing to load it") from None
    if img is None:
        detail = f" ({messages.splitlines()[0]})" if messages else ""
        raise ImageFileError(f"{path}: not an image file OpenCV can decode (corrupt or unsupported){detail}")
    if _DECODER_ERRORS.search(messages):
        # libjpeg and libtiff decode damaged data into a wrong image and only
        # say so on stderr.
        raise ImageFileError(f"{path}: corrupt image data ({messages.splitlines()[0]})")
    if img.size == 0:
        raise ImageFileError(f"{path}: image has 0 pixels")
    if img.shape[0] * img.shape[1] > MAX_PIXELS:
        raise ImageFileError(f"{path}: {img.shape[1]}x{img.shape[0]} is too large to load")
    if img.dtype == np.uint8:
        depth, scale = 8, 255.0
    elif img.dtype == np.uint16:
        depth, scale = 16, 65535.0
    elif img.dtype in (np.float32, np.float64):
        depth, scale = 16, 1.0  # float TIFF: keep precision on the way out
    else:
        raise ImageFileError(f"{path}: unsupported pixel type {img.dtype}")
    out = img.astype(np.float32) / np.float32(scale)
    if not np.isfinite(out).all():
        raise ImageFileError(f"{path}: image contains NaN or infinity")
    out = np.clip(out, 0.0, 1.0)
    if out.ndim == 3:
        if out.shape[2] == 1:
            out = out[..., 0]
        elif out.shape[2] == 3:
            out = cv2.cvtColor(out, cv2.COLOR_BGR2RGB)
        elif out.shape[2] == 4:
            out = cv2.cvtColor(out, cv2.COLOR_BGRA2RGBA)
    out = np.ascontiguousarray(out)
    return (out, depth) if return_depth else out


#: Pixels quantized at once when an image is written.
_QUANTIZE_PIXELS = 1 << 18


def _to_file_layout(image: np.ndarray, bit_depth: int) -> np.ndarray:
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[..., 0]
    if img.ndim == 3 and img.shape[2] == 2:  # grey + alpha: files store it as RGBA
        img = np.dstack([img[..., 0]] * 3 + [img[..., 1]])
    if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (3, 4)):
        raise ImageFileError(f"cannot store an image of shape {img.shape} in a file")
    if not np.isfinite(img).all():
        raise ImageFileError("image contains NaN or infinity")
    scale = 65535.0 if bit_depth == 16 else 255.0
    dtype = np.uint16 if bit_depth == 16 else np.uint8
    # round(clip(img) * scale), a band of rows at a time: the float temporaries are one
    # band's, not two or three copies of the image (24 MiB of a 1024 px colour output).
    q = np.empty(img.shape, dtype)
    rows = max(1, _QUANTIZE_PIXELS // max(1, img.shape[1]))
    for y0 in range(0, img.shape[0], rows):
        band = np.clip(img[y0:y0 + rows], 0.0, 1.0)
        band *= np.float32(scale)
        q[y0:y0 + rows] = np.round(band, out=band)
    if q.ndim == 3:
        q = cv2.cvtColor(q, cv2.COLOR_RGB2BGR if q.shape[2] == 3 else cv2.COLOR_RGBA2BGRA)
    return q


def encode_png(image: np.ndarray, *, bit_depth: int = 8) -> bytes:
    """PNG bytes of a float image (for reports that embed images)."""
    ok, buf = cv2.imencode(".png", _to_file_layout(image, bit_depth))
    if not ok:  # pragma: no cover - OpenCV failure
        raise ImageFileError("PNG encoding failed")
    return buf.tobytes()


def read_rgb(path) -> np.ndarray:
    """Read an image file as float32 RGB (H, W, 3): grey is repeated, alpha dropped.

    For benchmarks and tests that compare colour textures.
    """
    img = read_image(path)
    if img.ndim == 2:
        img = img[..., None]
    if img.shape[2] in (1, 2):
        img = np.repeat(img[..., :1], 3, axis=2)
    return np.ascontiguousarray(img[..., :3])


def write_image(path, image: np.ndarray, *, bit_depth: int = 8) -> Path:
    """Write a float image atomically: a temporary file in the target folder, then a rename.

    An interrupted or failed write never leaves a half-written file at ``path``.

    Parameters
    ----------
    path : str or Path
        Target file; the extension picks the format (PNG, JPEG, BMP, TIFF).
    image : ndarray
        Float in [0, 1], (H, W), (H, W, 3) RGB or (H, W, 4) RGBA.
    bit_depth : {8, 16}
        16 needs PNG or TIFF; JPEG and BMP hold 8 bits only, so 16 into them is
        refused rather than silently quantized.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ImageFileError
        Unsupported extension, missing folder, alpha or 16 bits into a format
        that cannot hold them, or a failed write.
    """
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in WRITABLE_EXTENSIONS:
        raise ImageFileError(
            f"{path}: unsupported output format {ext or '(none)'}; use one of {', '.join(WRITABLE_EXTENSIONS)}"
        )
    if bit_depth not in (8, 16):
        raise ImageFileError(f"bit_depth must be 8 or 16, got {bit_depth}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ImageFileError(f"{path}: output folder {folder} does not exist")
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] in (2, 4) and ext not in ALPHA_EXTENSIONS:
        raise ImageFileError(f"{path}: {ext} cannot store an alpha channel; use .png")
    if bit_depth == 16 and ext not in SIXTEEN_BIT_EXTENSIONS:
        raise ImageFileError(f"{path}: {ext} stores 8 bits per channel, not 16; use .png or .tif")
    ok, buf = cv2.imencode(ext, _to_file_layout(img, bit_depth))
    if not ok:
        raise ImageFileError(f"{path}: OpenCV could not encode the image as {ext}")
    try:
        return atomic_write_bytes(path, buf.tobytes())
    except PermissionError:
        raise ImageFileError(f"{path}: permission denied (cannot write in {folder})") from None
    except OSError as exc:
        raise ImageFileError(f"{path}: cannot write ({exc.strerror or exc})") from None


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write a file atomically: a temporary file in the target folder, then a rename.

    An interrupted or failed write (KeyboardInterrupt included) never leaves a
    half-written file at ``path`` nor the temporary file.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    """Write a UTF-8 text file atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def file_named_folder(path) -> str | None:
    """Why an output folder that does not exist yet is named like a file (``-o report.html``), or None.

    Commands that write several files take a folder; creating ``report.html/``
    or ``bench.json/`` instead of the file the user named surprises everyone.

    Examples
    --------
    >>> file_named_folder("out/report.html")
    'out/report.html names a file (.html), but this command writes a folder of files: give a folder name'
    >>> file_named_folder("out/v1.2") is None
    True
    """
    p = Path(path)
    if p.is_dir() or p.suffix.lower() not in FILE_EXTENSIONS:
        return None
    return f"{path} names a file ({p.suffix}), but this command writes a folder of files: give a folder name"
