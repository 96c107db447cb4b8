"""README figures as 256-colour PNGs: about a third of the bytes of full colour,
so the README loads fast (Pillow comes with matplotlib; without it, full colour)."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np


def save_palette_png(path: Path, rgb: np.ndarray) -> None:
    """Write an 8-bit RGB image as a 256-colour PNG."""
    try:
        from PIL import Image
    except ImportError:
        cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_PNG_COMPRESSION, 9])
        return
    Image.fromarray(np.ascontiguousarray(rgb)).quantize(256).save(str(path), optimize=True)
