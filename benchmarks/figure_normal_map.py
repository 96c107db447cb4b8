"""The README's normal-map figure: a Nexuiz material on a sphere and a cylinder, without and with its normal map.

Columns: colour only; colour + normal map read as OpenGL (+Y up, the map's own
convention, checked against its height map by ``render.normal_map.green_convention``);
the same map read as DirectX (green flipped: bumps become dents along v).
The material comes from ../shared/materials (Nexuiz, GPL-2.0-or-later), so the
figure goes to docs/ only, never to samples/.

    python benchmarks/figure_normal_map.py [--material brick_red] [--size 224]

Writes docs/normal_map_sphere.png and docs/normal_map_cylinder.png (palette PNGs, < 300 KB).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from render.normal_map import green_convention  # noqa: E402
from render.scene import View, render  # noqa: E402
from texsynth.io import read_image  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--material", default="brick_red")
    ap.add_argument("--materials", default=str(ROOT.parent / "shared" / "materials"))
    ap.add_argument("--size", type=int, default=224, help="side of each panel in pixels (default: 224)")
    ap.add_argument("--out", default=str(ROOT / "docs"))
    args = ap.parse_args(argv)
    folder = Path(args.materials) / args.material
    if not (folder / "normal.png").exists():
        print(f"{folder}: no material there (../shared is needed for this figure)", file=sys.stderr)
        return 2
    colour = read_image(folder / "color.png")[..., :3]
    normal = read_image(folder / "normal.png")
    if (folder / "height.png").exists():
        conv, corr = green_convention(normal, read_image(folder / "height.png"))
        print(f"{args.material}: green convention {conv} (correlation with -dh/dv {corr:+.2f})")
    from PIL import Image

    # Light from the upper left, brighter than the default because these materials are dark;
    # the shapes' default repeats (square texels), slightly closer views than the defaults.
    common = dict(size=args.size, light=(-1.0, 0.7, 0.8), light_intensity=1.5, ambient=0.25, ks=0.2,
                  supersample=2)
    views = {"sphere": View(azimuth=-60.0, elevation=20.0, distance=3.4, fov=38.0),
             "cylinder": View(azimuth=-60.0, elevation=15.0, distance=3.6, fov=38.0)}
    for shape, view in views.items():
        kw = dict(common, view=view)
        panels = [render(colour, shape, **kw),
                  render(colour, shape, normal_map=normal, **kw),
                  render(colour, shape, normal_map=normal, normal_convention="directx", **kw)]
        gap = np.ones((args.size, 4, 3), np.float32)
        row = np.concatenate([panels[0], gap, panels[1], gap, panels[2]], axis=1)
        img = Image.fromarray(np.round(row * 255).astype(np.uint8), "RGB")
        # A 256-colour palette keeps the file small; the renders have few distinct hues.
        img = img.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.FLOYDSTEINBERG)
        out = Path(args.out) / f"normal_map_{shape}.png"
        img.save(out, optimize=True)
        print(f"wrote {out} ({out.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
