"""Shared fixtures: real exemplars from ../shared/textures and the bundled samples."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "textures"
SAMPLES = ROOT / "samples"

STOCHASTIC = ["leather", "crinklepaper", "sky", "rain", "pool", "3dgreen"]
SEMI_STRUCTURED = ["java", "ground1", "cracked", "rock", "stone33", "leaves",
                   "bark", "pink_marble", "walnut", "wood4"]
STRUCTURED = ["brick", "burlap", "parque1", "nops", "bluesquares"]


def _read_rgb(path: Path) -> np.ndarray:
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert bgr is not None, path
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0


def shared_texture(name: str, crop: int | None = None) -> np.ndarray:
    """A ../shared texture as float32 RGB; skips the test when ../shared is absent."""
    path = SHARED / f"{name}.png"
    if not path.exists():
        pytest.skip(f"{path} not available")
    img = _read_rgb(path)
    if crop is not None:
        img = np.ascontiguousarray(img[:crop, :crop])
    return img


def sample(name: str) -> np.ndarray:
    """A bundled sample (always present) as float32, RGB or grayscale (H, W)."""
    img = cv2.imread(str(SAMPLES / f"{name}.png"), cv2.IMREAD_UNCHANGED)
    img = img.astype(np.float32) / 255.0
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img)


@pytest.fixture
def shared():
    return shared_texture


@pytest.fixture
def samples():
    return sample
