"""Benchmark: texture transfer, following the guide against looking like the style.

For two guides (``skimage.data.camera()``, CC0, resized to 160x160, and a
drawn disc-and-bar image, 128x160) and the bundled ``gravel`` style (96x96,
CC0; a grey photograph with a continuous range of tones, which transfer needs:
the two-tone ``pebbles`` drawing reproduced only light and dark regions),
runs Efros-Freeman transfer (``synth.transfer``, one iteration, block 12) and
graph-cut transfer (``synth.methods.graphcut.guidance.graphcut_transfer``, patch 12) for
alpha = 0.1, 0.3, 0.5, 0.7, 0.9, 1.0 (1.0: the guide term is off, plain
synthesis; the control). Measures, each case once, seed 0:

* ``corr``: Pearson correlation between the output's luminance and the guide's;
* ``coherence``: ``synth.metrics.patch_coherence`` of the output against the
  style (mean RMS distance from each 7x7 output patch to its nearest style
  patch; lower = more like the style);
* CPU seconds.

Prints a table, writes ``benchmarks/results/transfer.json`` and the README
figure ``docs/transfer.png`` (camera guide; rows quilting, graph cut; columns
guide, alpha 0.1, 0.5, 0.9).

Usage: ``python benchmarks/bench_transfer.py [--no-figure]``.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
ALPHAS = (0.1, 0.3, 0.5, 0.7, 0.9, 1.0)
BLOCK = 12


def guides() -> dict:
    import skimage.data

    cam = cv2.resize(skimage.data.camera(), (160, 160), interpolation=cv2.INTER_AREA).astype(np.float32) / 255
    g = np.zeros((128, 160), np.uint8)
    cv2.circle(g, (53, 64), 42, 255, -1)
    cv2.rectangle(g, (106, 21), (126, 106), 160, -1)
    shapes = cv2.GaussianBlur(g, (0, 0), 1.5).astype(np.float32) / 255
    return {"camera": cam, "shapes": shapes}


def main(argv=None) -> int:
    import synth
    from synth.methods.graphcut.guidance import graphcut_transfer
    from synth.metrics import luminance, patch_coherence
    from texsynth.bundled import load_sample

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "transfer.json")
    args = ap.parse_args(argv)
    style = load_sample("gravel")
    methods = {
        "quilting": lambda g, a: synth.transfer(style, g, alpha=a, block=BLOCK, seed=0),
        "graphcut": lambda g, a: graphcut_transfer(style, g, alpha=a, patch=BLOCK, seed=0),
    }
    rows, images = [], {}
    for gname, g in guides().items():
        for method, run in methods.items():
            for a in ALPHAS:
                c0 = time.process_time()
                res = run(g, a)
                cpu = time.process_time() - c0
                r = float(np.corrcoef(luminance(res.image).ravel(), g.ravel())[0, 1])
                coh = float(patch_coherence(res.image, style)["mean"])
                rows.append({"guide": gname, "method": method, "alpha": a, "corr": r, "coherence": coh,
                             "cpu_s": cpu, "size": list(g.shape)})
                images[(gname, method, a)] = res.image
    print(f"texture transfer: gravel style, block/patch {BLOCK}, one run each (alpha 1.0 = guide off)")
    print(f"{'guide':<8} {'method':<9} {'alpha':>5} {'corr':>6} {'coherence':>9} {'cpu s':>6}")
    for r in rows:
        print(f"{r['guide']:<8} {r['method']:<9} {r['alpha']:5.1f} {r['corr']:6.3f} {r['coherence']:9.4f} "
              f"{r['cpu_s']:6.2f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"benchmark": "transfer", "block": BLOCK, "rows": rows}, indent=2))
    print(f"wrote {args.out}")
    if not args.no_figure:
        # One grey channel: the style and the guide are grey, and it keeps the PNG small.
        g = guides()["camera"]
        pad = np.ones((g.shape[0], 4), np.float32)
        strips = []
        for method in methods:
            cells = [g] + [images[("camera", method, a)] for a in (0.1, 0.5, 0.9)]
            strips.append(np.hstack([x for c in cells for x in (c, pad)][:-1]))
        fig = np.vstack([strips[0], np.ones((4, strips[0].shape[1]), np.float32), strips[1]])
        from texsynth.io import write_image

        path = write_image(ROOT / "docs" / "transfer.png", fig)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
