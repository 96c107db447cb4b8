"""Shared fixtures: real exemplars from ../shared/textures and the bundled samples."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from texsynth.io import read_image, read_rgb

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "textures"
SAMPLES = ROOT / "samples"

STOCHASTIC = ["leather", "crinklepaper", "sky", "rain", "pool", "3dgreen"]
SEMI_STRUCTURED = ["java", "ground1", "cracked", "rock", "stone33", "leaves",
                   "bark", "pink_marble", "walnut", "wood4"]
STRUCTURED = ["brick", "burlap", "parque1", "nops", "bluesquares"]


def shared_texture(name: str, crop: int | None = None) -> np.ndarray:
    """A ../shared texture as float32 RGB; skips the test when ../shared is absent."""
    path = SHARED / f"{name}.png"
    if not path.exists():
        pytest.skip(f"{path} not available")
    img = read_rgb(path)
    if crop is not None:
        img = np.ascontiguousarray(img[:crop, :crop])
    return img


def sample(name: str) -> np.ndarray:
    """A bundled sample (always present) as float32, RGB or grayscale (H, W)."""
    return read_image(SAMPLES / f"{name}.png")


@pytest.fixture
def no_detector():
    """The failure detectors off (they cost more than the tiny syntheses of most tests); a test
    that needs them turns them on with ``synth.detect.detectors(True)``."""
    from synth.detect import detectors

    with detectors(False):
        yield


@pytest.fixture
def shared():
    return shared_texture


@pytest.fixture
def samples():
    return sample
