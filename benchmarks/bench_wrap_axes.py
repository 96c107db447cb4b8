"""Tileable pixel-fast: the left/right against the top/bottom wrap, and the wrap against the interior.

    python benchmarks/bench_wrap_axes.py [--seeds 40] [--sample pebbles] [--tree DIR] [--out PATH]

Prints a table and writes benchmarks/results/wrap_axes.json.

The README's main job (``texsynth demo``) makes the bundled sample tileable at twice its side.
For each seed, ``synth.pixel_fast(..., tileable=True)`` runs on the exemplar and on its
transpose (the output transposed back), and :func:`mapping.tiling.tiling_scores` scores the
left/right (u) and top/bottom (v) wrap: the worst z over its 3 scales, the verdict (all four
checks: u, v, cylinder and sphere seams) and the wrap's percentile among the interior jumps
per scale. Columns are in the *algorithm's* axes (x: along a row of the synthesis, so for the
transposed exemplar the output's v wrap), so an asymmetry that follows the algorithm shows in
both halves alike and one that follows the picture swaps. A wrap that looks like any interior
line has a uniform percentile (mean 50) and the z of a random interior pair. ``--tree``
measures another checkout (e.g. an export of the code before a change) with this same script.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _axis(scores: dict, key: str) -> dict:
    s = scores[key]
    return {"worst_z": float(s["worst_z"]), "percentile": [float(r["percentile"]) for r in s["scales"]]}


def measure(ex: np.ndarray, seed: int, transposed: bool) -> dict:
    import synth
    from mapping.tiling import tiling_scores, verdict

    src = np.ascontiguousarray(ex.transpose(1, 0, 2)) if transposed else ex
    img = synth.pixel_fast(src, (2 * src.shape[0], 2 * src.shape[1]), tileable=True, seed=seed).image
    out = np.ascontiguousarray(img.transpose(1, 0, 2)) if transposed else img
    scores = tiling_scores(out)
    # The algorithm's x wrap is the output's u wrap, or its v wrap when the exemplar was transposed.
    x, y = ("v", "u") if transposed else ("u", "v")
    return {"seed": seed, "transposed": transposed, "tiles": bool(verdict(scores)[0]),
            "x": _axis(scores, x), "y": _axis(scores, y)}


def _mean_se(v) -> tuple[float, float]:
    v = np.asarray(v, float)
    return float(v.mean()), float(v.std() / np.sqrt(len(v)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=40, help="seeds 0 .. N-1 (default %(default)s)")
    ap.add_argument("--sample", default="pebbles")
    ap.add_argument("--tree", type=Path, default=ROOT, help="checkout whose synth/ and mapping/ are measured")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "wrap_axes.json")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(args.tree.resolve()))
    from texsynth.bundled import load_sample

    ex = load_sample(args.sample)
    rows = [measure(ex, s, t) for t in (False, True) for s in range(args.seeds)]
    print(f"{'exemplar':10s} {'seed':>4s} | {'x z':>6s} {'y z':>6s} | tiles")
    for r in rows:
        name = "transposed" if r["transposed"] else "as is"
        print(f"{name:10s} {r['seed']:4d} | {r['x']['worst_z']:6.2f} {r['y']['worst_z']:6.2f} | "
              f"{'yes' if r['tiles'] else 'NO'}")
    print()
    print(f"{'exemplar':10s} {'axis':4s} {'worst z (mean ± se)':>20s} {'max':>5s} "
          f"{'percentile at scales 1, 2, 4 (uniform: 50)':>44s} | failed (any check)")
    summary = {}
    for t in (False, True):
        part = [r for r in rows if r["transposed"] == t]
        name = "transposed" if t else "as is"
        for ax in ("x", "y"):
            z = [r[ax]["worst_z"] for r in part]
            pct = np.array([r[ax]["percentile"] for r in part]).mean(axis=0)
            m, se = _mean_se(z)
            fails = sum(not r["tiles"] for r in part)
            summary[f"{name}/{ax}"] = {"mean_worst_z": m, "se": se, "max_worst_z": float(max(z)),
                                       "mean_percentile": [float(p) for p in pct], "failed": fails,
                                       "runs": len(part)}
            print(f"{name:10s} {ax:4s} {m:13.2f} ± {se:4.2f} {max(z):5.2f} "
                  f"{' '.join(f'{p:5.1f}' for p in pct):>44s} | {fails}/{len(part)}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"tree": str(args.tree.resolve()), "sample": args.sample,
                                    "rows": rows, "summary": summary}, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
