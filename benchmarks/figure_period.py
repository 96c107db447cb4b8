"""The docs' period figure: a regular wall by each method, with and without keeping its period.

Rows: graph cut, quilting, pixel-fast; columns: ``period=True`` (the default) and
``period=False``; each cell a 1:1 crop across the wrap corner of a tileable
output, where a jog in the courses shows first. The exemplar is a colour map of
../shared/materials (Nexuiz, GPL-2.0-or-later), so the figure goes to docs/ only.

    python benchmarks/figure_period.py [--exemplar stone_wall256c] [--size 1024] [--crop 320]
    python benchmarks/figure_period.py --fill

Writes docs/period.jpg (JPEG: a photo-like figure); skips (exit 0) without ../shared.
``--fill``: pixel-fast's hole fills of 1024 px brick and stone colour maps (``bench_holes.py``'s
images and holes) with and without the period, 1:1 crops across the hole, to docs/period_fill.jpg.
``--stripes``: concrete_stained's colour map (formwork joints straight across, every 128 rows) to
1024 by each method with and without its period, shrunk to 384 px, to docs/period_stripes.jpg.
``--ladder``: quilting from a 256 px crop of scikit-image's brick wall (vertical mortar lines every
36 px, a stripes lattice) to 1024, seeds 1 and 2, with the rule that keeps a block from beside a
copy of itself (``REPEAT_RADIUS``) and without it (the former draws), 1:1 crops, to
docs/quilting_ladder.jpg (works without ../shared).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_production import available, exemplar  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--exemplar", default="stone_wall256c")
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--crop", type=int, default=320)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--fill", action="store_true", help="the fills' figure instead")
    ap.add_argument("--stripes", action="store_true", help="the stripes' figure instead")
    ap.add_argument("--ladder", action="store_true", help="quilting's ladder figure instead")
    args = ap.parse_args(argv)
    if args.ladder:
        return ladder_figure()
    if args.fill:
        return fill_figure(args.seed)
    if args.stripes:
        return stripes_figure(args.seed)
    if not available(args.exemplar):
        print(f"figure_period: {args.exemplar} needs ../shared/materials; skipped")
        return 0
    c = args.crop
    # 1:1 crops across the wrap corner of tileable outputs, where a jog in the courses shows first.
    return _methods_figure(exemplar(args.exemplar), args.size, lambda im: np.roll(im, (c // 2, c // 2), (0, 1))[:c, :c],
                           "period.jpg", args.seed, tileable=True)


def _labelled(image, label):
    import cv2

    cell = np.ascontiguousarray((np.clip(image, 0, 1) * 255).round().astype(np.uint8))
    cell[:26] //= 3  # a dark band under the label
    cv2.putText(cell, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return cell


def _write_grid(rows: list, name: str) -> int:
    """Rows of (period on, period off) cells, 8 px apart, to docs/NAME."""
    from texsynth.io import write_image

    gap = 8
    rows = [np.hstack([a, np.full((a.shape[0], gap, 3), 255, np.uint8), b]) for a, b in rows]
    sep = np.full((gap, rows[0].shape[1], 3), 255, np.uint8)
    fig = np.vstack([x for r in rows for x in (r, sep)][:-1])
    write_image(ROOT / "docs" / name, fig.astype(np.float32) / 255)
    print(f"wrote docs/{name}")
    return 0


def _methods_figure(ex, size: int, view, name: str, seed: int, tileable: bool = False) -> int:
    """One row per method, its output with and without the period, each cell ``view(image)``."""
    import synth

    rows = []
    for method in ("graphcut", "quilting", "pixel-fast"):
        cells = []
        for period in (True, False):
            res = synth.synthesize(ex, size, method=method, tileable=tileable, seed=seed, period=period)
            flags = [k for k, v in res.flags.items() if v]
            label = f"{method}, period {'on' if period else 'off'}: {', '.join(flags) or 'no flag'}"
            cells.append(_labelled(view(res.image), label))
            print(label)
        rows.append(cells)
    return _write_grid(rows, name)


def stripes_figure(seed: int, side: int = 384) -> int:
    """Each method on concrete_stained, with and without the period, shrunk."""
    if not available("concrete_stained512c"):
        print("figure_period --stripes: needs ../shared/materials; skipped")
        return 0
    from texcore.resample import area_resize

    return _methods_figure(exemplar("concrete_stained512c"), 1024, lambda im: area_resize(im, side, side),
                           "period_stripes.jpg", seed)


def fill_figure(seed: int) -> int:
    """Pixel-fast fills with and without the period: each row one image and hole, 1:1 crops."""
    from bench_holes import MATERIALS, make_hole, photo

    if not MATERIALS.is_dir():
        print("figure_period --fill: needs ../shared/materials; skipped")
        return 0
    import synth

    rows = []
    for name, kind, (y0, x0) in (("brick_dark", "blob", (230, 170)), ("stone_blocks", "z", (300, 300))):
        img = photo(name, 1024)
        hole = make_hole(kind, img.shape[:2])
        cells = []
        for period in (True, False):
            res = synth.pixel_fast(img, None, mask=hole, seed=seed, period=period)
            label = f"{name}, {kind} hole, period {'on' if period else 'off'}"
            cells.append(_labelled(res.image[y0:y0 + 400, x0:x0 + 460], label))
            print(f"{label}: flags {[k for k, v in res.flags.items() if v] or '-'}")
        rows.append(cells)
    return _write_grid(rows, "period_fill.jpg")


def ladder_figure(crop: int = 400) -> int:
    """Quilting on a stripes lattice, with and without the rule against a block beside itself."""
    import skimage.data

    import synth
    import synth.methods.quilting.core as core

    ex = skimage.data.brick()[128:384, 128:384].astype(np.float32) / 255
    rows, rule = [], core.REPEAT_BACK
    try:
        for seed in (1, 2):
            cells = []
            for back in (rule, 0):
                core.REPEAT_BACK = back
                res = synth.quilt(ex, 1024, seed=seed, channel_axis=None)
                flags = [k for k, v in res.flags.items() if v]
                label = f"seed {seed}, {'no block beside itself' if back else 'former draws'}: {', '.join(flags) or 'no flag'}"
                cells.append(_labelled(np.repeat(res.image[:crop, :crop, None], 3, -1), label))
                print(label)
            rows.append(cells)
    finally:
        core.REPEAT_BACK = rule
    return _write_grid(rows, "quilting_ladder.jpg")


if __name__ == "__main__":
    raise SystemExit(main())
