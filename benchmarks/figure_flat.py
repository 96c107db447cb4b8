"""Figure: a flat-colour picture's hole filled with the blend and without it (docs/flat_colours.png).

The exemplar is a 256 px picture of 40 flat-colour cells with dark outlines (made here, seed 0), a
50 px disc taken out of it. Top row: each method's fill with ``blend="poisson"``, what
``blend="auto"`` did before it left flat colours unblended; bottom row: ``blend="auto"`` now
(:func:`texcore.colour.flat_colours`). The 128 px around the hole at 2x, nearest neighbour. Prints
each fill's flags and how many of its colours the picture does not have.

Usage: ``python benchmarks/figure_flat.py [--out docs/flat_colours.png]``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

METHODS = ("graphcut", "quilting", "pixel-fast")


def cells(side: int = 256, count: int = 40, seed: int = 0) -> np.ndarray:
    """Flat-colour cells (a periodic Voronoi diagram in four colours) with 2 px dark outlines."""
    import cv2

    rng = np.random.default_rng(seed)
    pts = rng.random((count, 2)) * side
    yy, xx = np.mgrid[0:side, 0:side]
    best = np.full((side, side), np.inf)
    label = np.zeros((side, side), int)
    for i, (py, px) in enumerate(pts):
        for oy in (-side, 0, side):
            for ox in (-side, 0, side):
                d = (yy - py - oy) ** 2 + (xx - px - ox) ** 2
                label = np.where(d < best, i, label)
                best = np.minimum(best, d)
    colours = np.array([[0.78, 0.55, 0.24], [0.35, 0.71, 0.31], [0.24, 0.67, 0.78], [0.31, 0.31, 0.71]])
    img = colours[label % 4].astype(np.float32)
    edge = (label != np.roll(label, 1, 0)) | (label != np.roll(label, 1, 1))
    img[cv2.dilate(edge.astype(np.uint8), np.ones((2, 2), np.uint8)) > 0] = 0.08
    return img


def main(argv=None) -> int:
    import cv2

    import synth

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "flat_colours.png")
    args = ap.parse_args(argv)
    img = cells()
    hole = np.zeros(img.shape[:2], bool)
    cv2.circle(hole.view(np.uint8), (128, 128), 50, 1, -1)
    palette = {tuple(c) for c in img.reshape(-1, 3)}
    rows = []
    for blend in ("poisson", "auto"):
        row = []
        for method in METHODS:
            res = synth.synthesize(img, None, method=method, mask=hole, seed=0, blend=blend)
            new = sum(tuple(c) not in palette for c in res.image[hole])
            flags = [k for k, v in res.flags.items() if v]
            print(f"{method:10s} blend={blend:8s} flags {flags or '-'}; {new / hole.sum():.0%} of the fill's "
                  "pixels in colours the picture lacks")
            crop = np.clip(res.image[64:192, 64:192], 0, 1)
            row.append(cv2.resize((crop[..., ::-1] * 255).round().astype(np.uint8), None, fx=2, fy=2,
                                  interpolation=cv2.INTER_NEAREST))
        rows.append(np.hstack([np.pad(r, ((0, 4), (0, 4), (0, 0)), constant_values=255) for r in row]))
    cv2.imwrite(str(args.out), np.vstack(rows))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
