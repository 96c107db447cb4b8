"""Figure: the demo's cobbles by graph cut, pixel-fast and whole-stone placement (docs/materials_cells.jpg).

Each method synthesizes the bundled cobbles set (128 px) to 256x256 tileable,
as ``texsynth demo`` does (colour 1, height 0.5). Columns: graph cut seed 1,
pixel-fast seed 1, :func:`synth.compose.cells.synthesize_cells` seeds 1, 2, 3.
Rows: colour and height, the centre 128 px of the output rolled by half its
side (so the wrap edges cross the middle of the crop) at 2x, nearest
neighbour; then the whole output on a sphere, shaded with its normal map.
Prints each panel's flags.

Usage: ``python benchmarks/figure_cells.py [--out docs/materials_cells.jpg]``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

PANELS = (("graphcut", 1), ("pixel-fast", 1), ("cells", 1), ("cells", 2), ("cells", 3))


def main(argv=None) -> int:
    import cv2

    import synth
    from render.scene import render
    from synth.compose.cells import synthesize_cells
    from texsynth.bundled import load_material

    from demo_material_sweep import _rgb8

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "materials_cells.jpg")
    args = ap.parse_args(argv)
    maps = {n: img for n, (img, _) in load_material().items()}
    w = {"color": 1, "height": 0.5}
    cols = []
    for method, seed in PANELS:
        if method == "cells":
            m = synthesize_cells(maps, 256, seed=seed, weights=w)
        else:
            m = synth.synthesize_material(maps, 256, method=method, seed=seed, weights=w, tileable=True)
        print(f"{method:10s} seed {seed}: flags {','.join(k for k, v in m.result.flags.items() if v) or '-'}")
        crops = [np.roll(_rgb8(m.maps[n]), (128, 128), (0, 1))[64:192, 64:192].repeat(2, 0).repeat(2, 1)
                 for n in ("color", "height")]
        view = render(m.maps["color"], "sphere", size=256, normal_map=m.maps["normal"], supersample=2)
        crops.append((np.clip(np.asarray(view)[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8))
        cols.append(np.concatenate([np.pad(c, ((2, 2), (2, 2), (0, 0)), constant_values=255) for c in crops], 0))
    pic = np.concatenate(cols, 1)
    cv2.imwrite(str(args.out), cv2.cvtColor(pic, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 88])
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    raise SystemExit(main())
