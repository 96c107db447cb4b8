"""The sample exemplars that ship with the package (the root ``samples/`` folder)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["DEFAULT_SAMPLE", "load_material", "load_sample", "sample_dir", "sample_paths"]

#: The sample ``texsynth demo`` uses by default (colour, so RGB order shows).
DEFAULT_SAMPLE = "pebbles"


def sample_dir() -> Path:
    """Folder holding the bundled samples (the installed ``texsynth.samples``, or the clone's ``samples/``).

    Examples
    --------
    >>> sorted(p.name for p in sample_dir().glob("*.png"))[:2]
    ['brick.png', 'grass.png']
    """
    try:
        from . import samples  # installed: samples/ is the package texsynth.samples
    except ImportError:
        samples = None
    if samples is not None and getattr(samples, "__file__", None):
        folder = Path(samples.__file__).resolve().parent
        if any(folder.glob("*.png")):
            return folder
    # In a clone (or an editable install that maps only texsynth/) the samples sit beside the package.
    return Path(__file__).resolve().parents[1] / "samples"


def sample_paths() -> dict[str, Path]:
    """``{name: path}`` of every bundled sample, sorted by name."""
    return {p.stem: p for p in sorted(sample_dir().glob("*.png"))}


def load_sample(name: str = DEFAULT_SAMPLE) -> np.ndarray:
    """A bundled sample as a float32 array (grey (H, W) or RGB (H, W, 3)).

    The way to reach the samples from an installed package (``samples/pebbles.png``
    exists only in a clone).

    Examples
    --------
    >>> load_sample("pebbles").shape
    (96, 96, 3)
    """
    from .io import read_image

    paths = sample_paths()
    if name not in paths:
        raise ValueError(f"no bundled sample {name!r}; choose one of {', '.join(paths)}")
    return read_image(paths[name])


def load_material() -> dict[str, tuple[np.ndarray, int]]:
    """The bundled material set (``samples/material``): ``{name: (image, bit depth)}``, colour first.

    Colour (8-bit RGB), tangent-space normal map (8-bit RGB, OpenGL green) and height (16 bit),
    aligned pixel for pixel; drawn by ``samples/make_samples.py`` (CC0).
    """
    from .io import read_image

    folder = sample_dir() / "material"
    return {name: read_image(folder / f"{name}.png", return_depth=True)
            for name in ("color", "normal", "height")}
