"""The docs' period figure: a regular wall by each method, with and without keeping its period.

Rows: graph cut, quilting, pixel-fast; columns: ``period=True`` (the default) and
``period=False``; each cell a 1:1 crop across the wrap corner of a tileable
output, where a jog in the courses shows first. The exemplar is a colour map of
../shared/materials (Nexuiz, GPL-2.0-or-later), so the figure goes to docs/ only.

    python benchmarks/figure_period.py [--exemplar stone_wall256c] [--size 1024] [--crop 320]

Writes docs/period.jpg (JPEG: a photo-like figure); skips (exit 0) without ../shared.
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
    args = ap.parse_args(argv)
    if not available(args.exemplar):
        print(f"figure_period: {args.exemplar} needs ../shared/materials; skipped")
        return 0
    import cv2

    import synth
    from texsynth.io import write_image

    ex = exemplar(args.exemplar)
    c, gap = args.crop, 8
    rows = []
    for method in ("graphcut", "quilting", "pixel-fast"):
        cells = []
        for period in (True, False):
            res = synth.synthesize(ex, args.size, method=method, tileable=True, seed=args.seed, period=period)
            corner = np.roll(res.image, (c // 2, c // 2), axis=(0, 1))[:c, :c]
            label = f"{method}, period {'on' if period else 'off'}"
            cell = np.ascontiguousarray((corner * 255).round().astype(np.uint8))
            cell[:26] //= 3  # a dark band under the label
            cv2.putText(cell, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
            cells.append(cell)
            print(f"{label}: flags {[k for k, v in res.flags.items() if v] or '-'}")
        rows.append(np.hstack([cells[0], np.full((c, gap, 3), 255, np.uint8), cells[1]]))
    sep = np.full((gap, rows[0].shape[1], 3), 255, np.uint8)
    fig = np.vstack([x for r in rows for x in (r, sep)][:-1])
    write_image(ROOT / "docs" / "period.jpg", fig.astype(np.float32) / 255)
    print("wrote docs/period.jpg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
