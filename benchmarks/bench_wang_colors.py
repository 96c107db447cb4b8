"""Corner sets of two colours against three (the default): the tile grid's visibility and the build cost.

    python benchmarks/bench_wang_colors.py [--textures grass,gravel,mat:concrete,...] [--tile 128]
                                           [--area 1024] [--seed 0] [--figure] [--out PATH]

Per exemplar (skimage's grass and gravel, 512 px, and the colour maps of ../shared/materials where
present), a corner set (``synth.wang_tiles``, graph-cut seams, the period kept) of two colours
(16 tiles) and of three (81 tiles), both with ``tile`` px tiles; each lays out the same
``area`` x ``area`` surface (:func:`mapping.wang.compose`, the same layout seed), scored by
:func:`mapping.wang.repeat_score` at the tile period (``peak``: 1 for an exact repeat; ``bg``: its
background off the lattice), and each set's joins by :func:`mapping.wang.check_set` (how many show a
seam; ``texsynth wang`` warns when any does) and its time. Prints a table of peak, background, build
time and joins per colour count and
writes benchmarks/results/wang_colors.json; ``--figure`` writes docs/wang_colors.jpg (per exemplar,
the surface at two colours and at three shrunk to 384 px, then a 256 px corner of each at 1:1).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import synth  # noqa: E402
from bench_wang import load  # noqa: E402
from mapping import wang as mw  # noqa: E402
from texcore.resample import area_resize  # noqa: E402

TEXTURES = ("grass", "gravel", "mat:concrete", "mat:flesh", "mat:brick_red")
COLORS = (2, 3)


def run_one(ex: np.ndarray, tile: int, area: int, seed: int) -> tuple[dict, dict]:
    rows, surfaces = {}, {}
    for colors in COLORS:
        t0 = time.perf_counter()
        ts = synth.wang_tiles(ex, tile=tile, colors=colors, kind="corner", seed=seed)
        build = time.perf_counter() - t0
        surface = mw.compose(ts.images(), ts.kind, colors, (area, area), seed=seed)
        rep = mw.repeat_score(surface, tile)
        t0 = time.perf_counter()
        chk = mw.check_set(ts.images(), ts.kind, colors)
        check = time.perf_counter() - t0
        rows[colors] = {"tiles": colors ** 4, "build_s": build, "peak": rep["peak"], "background": rep["background"],
                        "all_ok": bool(chk["all_ok"]), "joins": chk["count"],
                        "joins_with_seam": sum(not p["ok"] for p in chk["pairs"]), "check_s": check}
        surfaces[colors] = surface
    return rows, surfaces


def _rgb8(a: np.ndarray) -> np.ndarray:
    a = np.clip(a, 0, 1)
    if a.ndim == 2 or a.shape[2] == 1:
        a = np.repeat(a.reshape(a.shape[0], a.shape[1], 1), 3, axis=2)
    return (a[..., :3] * 255 + 0.5).astype(np.uint8)


def figure(panels: list[dict[int, np.ndarray]], path: Path) -> None:
    import cv2

    rows = []
    for s in panels:
        shrunk = [_rgb8(area_resize(s[c].reshape(*s[c].shape[:2], -1), 384, 384)) for c in COLORS]
        crops = [_rgb8(s[c][:256, :256]) for c in COLORS]
        gap = np.full((384, 8, 3), 255, np.uint8)
        crop_col = np.vstack([np.hstack([crops[0], np.full((256, 8, 3), 255, np.uint8), crops[1]]),
                              np.full((128, 520, 3), 255, np.uint8)])
        rows.append(np.hstack([shrunk[0], gap, shrunk[1], gap, gap, crop_col]))
        rows.append(np.full((8, rows[-1].shape[1], 3), 255, np.uint8))
    img = np.vstack(rows[:-1])
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 88])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--textures", default=",".join(TEXTURES), help="comma-separated: skimage names or mat:NAME "
                    "(default: %(default)s)")
    ap.add_argument("--tile", type=int, default=128, help="tile side (default: %(default)s)")
    ap.add_argument("--area", type=int, default=1024, help="side of the surface laid out (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="set and layout seed (default: %(default)s)")
    ap.add_argument("--figure", action="store_true", help="write docs/wang_colors.jpg (default: off)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "wang_colors.json",
                    help="JSON output (default: %(default)s)")
    args = ap.parse_args(argv)
    results, panels = [], []
    for name in args.textures.split(","):
        ex = load(name)
        if ex is None:
            print(f"skip {name}: not available", file=sys.stderr)
            continue
        rows, surfaces = run_one(ex, args.tile, args.area, args.seed)
        results.append({"texture": name.replace("mat:", ""), **{f"colors{c}": r for c, r in rows.items()}})
        panels.append(surfaces)
        print(f"done {name}", file=sys.stderr, flush=True)
    print(f"corner sets, {args.tile} px tiles, {args.area}x{args.area} surface; r(T): the luminance "
          "autocorrelation at the tile period (1 = exact repeat), bg its background")
    print(f"{'texture':<12} {'r(T) 2':>7} {'r(T) 3':>7} {'bg 2':>5} {'bg 3':>5} {'build 2':>8} {'build 3':>8} "
          f"{'ratio':>6} {'seams 2':>8} {'seams 3':>9} {'check 3':>8}")
    for r in results:
        a, b = r["colors2"], r["colors3"]
        print(f"{r['texture']:<12} {a['peak']:7.3f} {b['peak']:7.3f} {a['background']:5.2f} {b['background']:5.2f} "
              f"{a['build_s']:7.1f}s {b['build_s']:7.1f}s {b['build_s'] / a['build_s']:6.1f} "
              f"{a['joins_with_seam']:>4}/{a['joins']:<3} {b['joins_with_seam']:>4}/{b['joins']:<4} "
              f"{100 * b['check_s'] / b['build_s']:7.0f}%")
    print("seams N: joins with a seam (mapping.wang.check_set, as texsynth wang warns) of the legal joins; "
          "check 3: its time over the 3-colour build's")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"tile": args.tile, "area": args.area, "seed": args.seed, "rows": results},
                                   indent=1))
    print(f"wrote {args.out}")
    if args.figure and panels:
        figure(panels, ROOT / "docs" / "wang_colors.jpg")
        print(f"wrote {ROOT / 'docs' / 'wang_colors.jpg'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
