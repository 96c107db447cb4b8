"""Wang and corner sets of regular materials with and without the exemplar's period kept.

    python benchmarks/bench_wang_period.py [--materials brick_red,stone_wall,...] [--kind corner]
                                           [--colors 2] [--tile 128] [--side 1024] [--seed 0]
                                           [--figure] [--out PATH]

For each colour map of ../shared/materials with a lattice (:func:`synth.steps.period.find_lattice`:
brick and stone walls, a floor of holes), a set is built with ``period=False`` (the sources
anywhere, as before 2026-12-25) and with ``period=True`` (every source at a lattice translation of
the first), and a ``side`` x ``side`` surface of each is composed in the hashed layout
(:func:`mapping.wang.compose`, layout seed 1). ``jog share`` is the share of the surface's cut edges
(pairs of neighbouring pixels from different copies) whose two copies are out of phase, the
mortar lines jogging there (:func:`synth.steps.period.phase_jogs`; exact, the materials' periods
being exact); ``build s`` the set's build time; ``flags`` what the failure detectors raise on the
surface judged as a synthesis from the exemplar. ``--figure`` writes docs/wang_period.jpg: two
materials' surfaces, off and on, shrunk to 512 px each. Prints a table and writes
benchmarks/results/wang_period.json. Skipped (exit 0, a note) when ../shared is absent.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import synth  # noqa: E402
from mapping import wang as mw  # noqa: E402
from synth import detect  # noqa: E402
from synth.result import SynthesisResult  # noqa: E402
from synth.steps.period import find_lattice, phase_jogs  # noqa: E402

MATERIALS = ROOT.parent / "shared" / "materials"
DEFAULT = ("brick_red", "brick_dark", "brick_green", "stone_blocks", "stone_wall", "floor_holes")
FIGURE = ("stone_wall", "brick_green")


def surface(ts, side: int) -> tuple[np.ndarray, np.ndarray]:
    image = mw.compose(ts.images(), ts.kind, ts.colors, (side, side), seed=1)
    source = mw.compose(ts.sources(), ts.kind, ts.colors, (side, side), seed=1)
    return image, source


def run_one(name, ex, args) -> tuple[list[dict], dict]:
    lattice = find_lattice(ex)
    rows, images = [], {}
    for period in (False, True):
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ts = synth.wang_tiles(ex, tile=args.tile, colors=args.colors, kind=args.kind, period=period,
                                  seed=args.seed)
        built = time.perf_counter() - t
        image, source = surface(ts, args.side)
        images[period] = image
        jogs = phase_jogs(source, lattice, area=False) if lattice is not None else {"jog_share": -1.0}
        result = SynthesisResult(image=image, source=source, method="wang", params={}, diagnostics={})
        flags = [k for k, v in detect.detect_failures(result, ex).items() if v]
        rows.append({"material": name, "period": period, "lattice": ts.diagnostics["lattice"],
                     "jog_share": round(float(jogs["jog_share"]), 4), "build_s": round(built, 2),
                     "flags": flags})
    return rows, images


def figure(images: dict, path: Path) -> None:
    import cv2

    from texcore.resample import area_resize

    def rgb8(img):
        small = area_resize(np.clip(img, 0, 1), 512, 512)
        return (np.clip(small, 0, 1) * 255 + 0.5).astype(np.uint8)

    gap = np.full((512, 8, 3), 255, np.uint8)
    rows = [np.concatenate([rgb8(images[n][False]), gap, rgb8(images[n][True])], 1) for n in images]
    sheet = np.concatenate(sum(([r, np.full((8, r.shape[1], 3), 255, np.uint8)] for r in rows), [])[:-1], 0)
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 88])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--materials", default=",".join(DEFAULT), help="comma-separated ../shared/materials names")
    ap.add_argument("--kind", default="corner", choices=("corner", "edge"))
    ap.add_argument("--colors", type=int, default=2)
    ap.add_argument("--tile", type=int, default=128)
    ap.add_argument("--side", type=int, default=1024, help="side of the composed surface (px)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figure", action="store_true", help=f"write docs/wang_period.jpg ({', '.join(FIGURE)})")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "wang_period.json")
    args = ap.parse_args(argv)
    if not MATERIALS.is_dir():
        print(f"skipped: {MATERIALS} is absent")
        return 0
    from texsynth.io import read_rgb

    rows, shown = [], {}
    print(f"{'material':14s} {'period':7s} {'jog share':>9s} {'build s':>8s}  flags")
    for name in args.materials.split(","):
        path = MATERIALS / name / "color.png"
        if not path.exists():
            print(f"{name}: no colour map, skipped")
            continue
        got, images = run_one(name, read_rgb(path), args)
        for r in got:
            print(f"{name:14s} {'on' if r['period'] else 'off':7s} {r['jog_share']:9.3f} {r['build_s']:8.1f}  "
                  f"{','.join(r['flags']) or '-'}")
        rows += got
        if name in FIGURE:
            shown[name] = images
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"kind": args.kind, "colors": args.colors, "tile": args.tile,
                                    "side": args.side, "seed": args.seed, "rows": rows}, indent=1) + "\n")
    print(f"wrote {args.out}")
    if args.figure and shown:
        figure(shown, ROOT / "docs" / "wang_period.jpg")
        print("wrote docs/wang_period.jpg")
    return 0


if __name__ == "__main__":
    sys.exit(main())
