"""The README's picture of real results: each bundled sample (and a few ../shared
exemplars) synthesized by every method at the same size and seed, side by side.

    python benchmarks/gallery.py [--size 192] [--out docs/methods.png]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import synth  # noqa: E402
from texsynth.bundled import load_sample  # noqa: E402
from texsynth.io import read_image, write_image  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"
# Efros-Leung is exact and slow: it gets a smaller output, shown enlarged (labelled 2x).
# Exemplars are shown at true pixel scale, like the patch methods' outputs.
EL_SIDE = 96


def rgb(img):
    return np.dstack([img] * 3) if img.ndim == 2 else img[..., :3]


def label(tile, text):
    bar = np.full((18, tile.shape[1], 3), 255, np.uint8)  # putText draws on 8-bit images only
    cv2.putText(bar, text, (3, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([bar.astype(np.float32) / 255, tile])


def fit(img, side, *, enlarge=True):
    img = rgb(img)
    scale = side / max(img.shape[:2])
    if not enlarge:
        scale = min(scale, 1.0)
    interp = cv2.INTER_NEAREST if scale >= 1 else cv2.INTER_AREA
    out = cv2.resize(img, (round(img.shape[1] * scale), round(img.shape[0] * scale)), interpolation=interp)
    canvas = np.ones((side, side, 3), np.float32)
    canvas[: out.shape[0], : out.shape[1]] = out
    return canvas


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=192, help="output side of the patch methods (default: %(default)s)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "methods.png"), help="image to write (default: docs/methods.png)")
    args = ap.parse_args(argv)
    exemplars = {"pebbles (bundled)": load_sample("pebbles"), "brick (bundled)": load_sample("brick")}
    for name in ("bluesquares", "java"):
        if (SHARED / f"{name}.png").exists():
            exemplars[f"{name} (GIMP)"] = read_image(SHARED / f"{name}.png")
    side = args.size
    rows = []
    for name, ex in exemplars.items():
        tiles = [label(fit(ex, side, enlarge=False), f"exemplar: {name}")]
        for method in ("graphcut", "quilting", "pixel-fast", "efros-leung"):
            n = EL_SIDE if method == "efros-leung" else side
            res = synth.synthesize(ex, (n, n), method=method, seed=0)
            flags = ",".join(k for k, v in res.flags.items() if v)
            text = f"{method} {res.elapsed:.1f}s" + (" (2x)" if n < side else "") + (f" [{flags}]" if flags else "")
            tiles.append(label(fit(res.image, side), text))
            print(f"{name:22s} {method:12s} {res.elapsed:6.2f} s  flags: {flags or '-'}")
        rows.append(np.hstack([np.pad(t, ((2, 2), (2, 2), (0, 0)), constant_values=1) for t in tiles]))
    write_image(args.out, np.vstack(rows))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
