"""The sample exemplars that ship with the package (the root ``samples/`` folder)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

__all__ = ["DEFAULT_SAMPLE", "load_material", "load_sample", "sample_dir", "sample_paths"]

#: The sample ``texsynth demo`` uses by default (colour, so RGB order shows).
DEFAULT_SAMPLE = "pebbles"


def sample_dir() -> Path:
    """Folder holding the bundled samples (installed package data, or the source tree)."""
    # texsynth.samples is a data-only (namespace) package: find its folder from its spec.
    spec = importlib.util.find_spec("texsynth.samples")
    for location in (spec.submodule_search_locations or []) if spec else []:
        if any(Path(location).glob("*.png")):
            return Path(location)
    # An editable install maps only the texsynth folder; the samples sit beside it.
    return Path(__file__).resolve().parents[1] / "samples"


def sample_paths() -> dict[str, Path]:
    """``{name: path}`` of every bundled sample, sorted by name."""
    return {p.stem: p for p in sorted(sample_dir().glob("*.png"))}


def load_sample(name: str = DEFAULT_SAMPLE) -> np.ndarray:
    """A bundled sample as a float32 array (grey (H, W) or RGB (H, W, 3))."""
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
