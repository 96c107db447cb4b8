"""Wang and corner tile sets against one repeated seamless tile: repeat visibility, seams, cost.

    python benchmarks/bench_wang.py [--quick] [--textures grass,gravel,mat:concrete,...] [--seed 0]
                                    [--tile PX] [--area PX] [--compose PX] [--colors N] [--figures] [--out PATH]

Prints a table and writes benchmarks/results/wang.json (``--quick``: wang_quick.json).

Per exemplar (skimage's grass and gravel, 512 px, and the colour maps of
../shared/materials, 512 px where present): a seamless tile (``synth.graphcut``
with ``tileable=True``) of ``tile`` px, an edge set and a corner set
(``synth.wang_tiles``, 2 colours, 16 tiles each, graph-cut seams) with tiles of
the same size. The same ``area`` x ``area`` surface is covered by the tile
repeated and by each set in the hashed layout of :mod:`mapping.wang`, and
scored by :func:`mapping.wang.repeat_score`: ``peak`` is the luminance
autocorrelation at the tile period (1 for an exact repeat), ``bg`` its
background (99th percentile of |r| off the lattice, between half and 1.5
periods). Seams: the worst z over the scales of every legal adjacency of a set
(:func:`mapping.wang.check_set`, the wrap-border rule of :mod:`mapping.tiling`,
limit 3) against the worst wrap z (u, v) of the seamless tile. Cost: time and
traced peak memory (tracemalloc) to build each set; time and bytes per pixel to
compose a ``compose`` x ``compose`` surface into 8-bit RGB (the
``texsynth wang --compose`` path), and to encode it as PNG.

Defaults: tile 256, area 4096, compose 8192. ``--quick``: grass only, tile 64,
area 1024, compose 2048. ``--figures`` writes docs/wang_<name>.png (the area
both ways, shrunk to 512 px each) and docs/wang_<name>_crop.png (a 512 px
corner at 1:1), 256-colour PNGs.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import synth  # noqa: E402
from mapping import wang as mw  # noqa: E402
from mapping.tiling import tiling_scores  # noqa: E402
from texcore.resample import area_resize  # noqa: E402

MATERIALS = ROOT.parent / "shared" / "materials"
DEFAULT_TEXTURES = ("grass", "gravel", "mat:concrete", "mat:brick_red", "mat:alien_flesh")


def load(name: str) -> np.ndarray | None:
    if name.startswith("mat:"):
        p = MATERIALS / name[4:] / "color.png"
        if not p.exists():
            return None
        from texsynth.io import read_rgb

        return read_rgb(p)
    import skimage.data as skd

    return np.ascontiguousarray(getattr(skd, name)().astype(np.float32) / 255.0)


def traced(fn):
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    dt = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return out, dt, peak


def compose_cost(ts, side: int) -> dict:
    import cv2

    q = np.stack([np.round(np.clip(t, 0, 1) * 255).astype(np.uint8) for t in ts.images()])
    if q.ndim == 3:
        q = q[..., None].repeat(3, axis=3)
    out, dt, peak = traced(lambda: mw.compose(q, ts.kind, ts.colors, (side, side), seed=1))
    t0 = time.perf_counter()
    ok, buf = cv2.imencode(".png", out)
    enc = time.perf_counter() - t0
    return {"side": side, "compose_s": dt, "compose_bytes_per_px": peak / side ** 2,
            "png_encode_s": enc, "png_bytes_per_px": len(buf) / side ** 2}


def figure(name, repeated, laid, tile, docs: Path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from figures import save_palette_png

    def rgb8(img):
        img = img if img.shape[2] == 3 else np.repeat(img[..., :1], 3, axis=2)
        return np.round(np.clip(img, 0, 1) * 255).astype(np.uint8)

    side = repeated.shape[0]
    repeated, laid = (a if a.ndim == 3 else a[..., None] for a in (repeated, laid))
    small = [area_resize(a, 512, 512) for a in (repeated, laid)]
    gap = np.full((512, 8, 3), 255, np.uint8)
    save_palette_png(docs / f"wang_{name}.png", np.hstack([rgb8(small[0]), gap, rgb8(small[1])]))
    crop = [a[:512, :512] for a in (repeated, laid)] if side >= 512 else [repeated, laid]
    gap = np.full((crop[0].shape[0], 8, 3), 255, np.uint8)
    save_palette_png(docs / f"wang_{name}_crop.png", np.hstack([rgb8(crop[0]), gap, rgb8(crop[1])]))


def run_one(name, ex, tile, area, seed, figures, docs, colors=2):
    row = {"texture": name, "exemplar": list(ex.shape[:2]), "tile": tile, "area": area, "colors": colors}
    res, dt, _ = traced(lambda: synth.graphcut(ex, (tile, tile), tileable=True, seed=seed))
    single = res.image
    s = tiling_scores(single)
    row["single"] = {"build_s": dt, "wrap_z": max(s["u"]["worst_z"], s["v"]["worst_z"])}
    reps = (area // tile, area // tile) + ((1,) if single.ndim == 3 else ())
    repeated = np.tile(single, reps)
    row["single"].update(mw.repeat_score(repeated, tile))
    laid_corner = None
    for kind in ("edge", "corner"):
        ts, dt, peak = traced(lambda: synth.wang_tiles(ex, tile=tile, kind=kind, colors=colors, seed=seed))
        chk = mw.check_set(ts.images(), kind, colors)
        laid = mw.compose(ts.images(), kind, colors, (area, area), seed=seed)
        z = [p["worst_z"] for p in chk["pairs"]]
        row[kind] = {"build_s": dt, "build_peak_mb": peak / 2 ** 20, "tiles": len(ts.tiles),
                     "pairs": chk["count"], "all_ok": chk["all_ok"], "seam_z_max": max(z),
                     "seam_z_median": float(np.median(z)), **mw.repeat_score(laid, tile)}
        if kind == "corner":
            laid_corner, corner_set = laid, ts
    if figures:
        figure(name, repeated, laid_corner, tile, docs)
    return row, corner_set


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="grass only, tile 64, area 1024, compose 2048")
    ap.add_argument("--textures", default=None, help="comma-separated: skimage names or mat:NAME")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tile", type=int, default=None)
    ap.add_argument("--area", type=int, default=None)
    ap.add_argument("--compose", type=int, default=None)
    ap.add_argument("--colors", type=int, default=2, help="colours per edge (corner) of both sets")
    ap.add_argument("--figures", action="store_true", help="write docs/wang_<name>.png and _crop.png")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    tile = args.tile or (64 if args.quick else 256)
    area = args.area or (1024 if args.quick else 4096)
    side = args.compose or (2048 if args.quick else 8192)
    names = args.textures.split(",") if args.textures else (["grass"] if args.quick else list(DEFAULT_TEXTURES))
    out = args.out or ROOT / "benchmarks" / "results" / ("wang_quick.json" if args.quick else "wang.json")
    rows, last = [], None
    for name in names:
        ex = load(name)
        if ex is None:
            print(f"skip {name}: not available", file=sys.stderr)
            continue
        row, last = run_one(name.replace("mat:", ""), ex, tile, area, args.seed, args.figures, ROOT / "docs",
                            colors=args.colors)
        rows.append(row)
        print(f"done {name}", file=sys.stderr, flush=True)
    cost = compose_cost(last, side) if last is not None else None

    hdr = (f"{'texture':<12} {'tile r(T)':>9} {'edge r(T)':>9} {'corner r(T)':>11} {'bg':>5} "
           f"{'tile wrap z':>11} {'edge seam z':>11} {'corner seam z':>13} {'edge build':>10} {'corner build':>12}")
    print(f"repeat at the tile period over {area}x{area}, tile {tile} px, {args.colors} colours "
          "(r = 1: exact repeat)")
    print(hdr)
    for r in rows:
        print(f"{r['texture']:<12} {r['single']['peak']:>9.3f} {r['edge']['peak']:>9.3f} {r['corner']['peak']:>11.3f} "
              f"{r['corner']['background']:>5.2f} {r['single']['wrap_z']:>11.2f} "
              f"{r['edge']['seam_z_max']:>11.2f} {r['corner']['seam_z_max']:>13.2f} "
              f"{r['edge']['build_s']:>9.1f}s {r['corner']['build_s']:>11.1f}s")
    if cost:
        print(f"compose {side}x{side} RGB 8-bit: {cost['compose_s']:.2f} s, {cost['compose_bytes_per_px']:.2f} B/px "
              f"traced; PNG encode {cost['png_encode_s']:.2f} s, {cost['png_bytes_per_px']:.2f} B/px file")
    out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"rows": rows, "compose": cost, "tile": tile, "area": area, "colors": args.colors, "seed": args.seed,
           "quick": args.quick,
           "python": platform.python_version(), "machine": platform.machine()}
    out.write_text(json.dumps(doc, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
