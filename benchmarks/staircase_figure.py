"""The README's staircase picture: blue squares by pixel-fast and by graph cut, staircase edges in red.

Pixel-fast (``squares-pf`` of ``benchmarks/stability.py``, seed 0) rebuilds the squares'
straight edges as staircases along its cut lines; graph cut (``squares-gc``) keeps them
straight. Each 128 px crop of the 256 px output is shown at 3x, left as made, right with the
edge elements :mod:`synth.detect.staircases` counts as staircases marked red.

    python benchmarks/staircase_figure.py [--out docs/staircases.png]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import synth  # noqa: E402
from synth.detect import staircases  # noqa: E402


def staircase_mask(img: np.ndarray, threshold: float) -> np.ndarray:
    """Pixels holding an edge element of a staircase (the left/top pixel of each element)."""
    from scipy import ndimage

    sx, sy = staircases._steps(img)
    sub_x, sub_y = staircases._stubs(sx > threshold), staircases._stubs((sy > threshold).T).T
    count = np.zeros(img.shape[:2], np.int32)
    count[:, :-1] += sub_x
    count[:-1, :] += sub_y
    lab, _ = ndimage.label(count > 0, structure=np.ones((3, 3), bool))
    size = np.bincount(lab.ravel(), weights=count.ravel())
    size[0] = 0
    return size[lab] >= staircases.STAIRCASE


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(ROOT / "docs" / "staircases.png"), help="PNG (default: %(default)s)")
    args = ap.parse_args(argv)
    import stability
    from PIL import Image

    ex = stability.second_exemplars(False)["blue squares"]
    t = staircases.exemplar_edges(ex)["threshold"]
    tiles = []
    for method in ("pixel-fast", "graphcut"):
        out = synth.synthesize(ex, (256, 256), method=method, seed=0).image[:128, :128]
        marked = out.copy()
        marked[staircase_mask(out, t)] = (1.0, 0.0, 0.0)
        tiles += [out, np.ones((128, 4, 3), np.float32), marked, np.ones((128, 12, 3), np.float32)]
    img = (np.clip(np.concatenate(tiles[:-1], 1), 0, 1) * 255).astype(np.uint8)
    Image.fromarray(img).resize((img.shape[1] * 3, img.shape[0] * 3), Image.NEAREST).save(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
