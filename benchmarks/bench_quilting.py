"""Image quilting: time per output pixel and quality, 128x128 exemplars.

    python benchmarks/bench_quilting.py [--quick] [--seed N] [--sizes 256 512 1024]

Prints a table and writes benchmarks/results/quilting.json.

Speed: seconds per output pixel at each size and its ratio to the smallest size
(cost should be linear in the output area, so the ratios stay near 1).

Quality, on each exemplar's smallest output:
- patch coherence: mean (and 95th percentile) of the RMS difference (per value)
  between an output 7x7 patch and its nearest exemplar 7x7 patch, exact nearest
  neighbour by matrix products (over a random sample of output patches; the
  sample size is reported). ``synth.metrics.patch_coherence`` is used instead when
  it exists.
- seam visibility (also for an ablation with straight seams instead of the DP
  cut): mean seam cost per seam edge (``synth.steps.seams`` cost, over the
  edges where the copy changes) divided by the exemplar's mean neighbour
  difference (mean Euclidean norm of the difference of 4-neighbours), so 1 means
  a seam is as visible as an ordinary step between neighbouring pixels.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth import detect, metrics, quilt  # noqa: E402
from texsynth.io import read_rgb  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"
SAMPLES = ROOT / "samples"
EXEMPLARS = ["brick", "parque1", "burlap", "bluesquares", "leather"]  # structured + one stochastic


def load(name: str, side: int) -> np.ndarray:
    path = SHARED / f"{name}.png"
    if not path.exists():
        path = SAMPLES / "pebbles.png"
        name = "pebbles"
    img = read_rgb(path)
    if min(img.shape[:2]) < side:
        img = cv2.resize(img, (side, side), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(img[:side, :side]), name


def patch_coherence(output, exemplar, *, patch=7, seed=0) -> dict:
    """The team's patch coherence (synth.metrics), labelled for the table."""
    res = metrics.patch_coherence(output, exemplar, patch=patch, seed=seed)
    return {"mean": float(res["mean"]), "p95": float(res["p95"]), "source": "synth.metrics"}


def seam_visibility(result, exemplar, tileable=False) -> dict:
    return {**metrics.seam_visibility(result.source, exemplar, tileable=tileable), "source": "synth.metrics"}


def wrap_ratio(image) -> float:
    return float(metrics.wrap_seam_ratio(image)["ratio"])


def no_cut(ex, side, block, tileable, seed):
    import synth.methods.quilting.core as q  # the module that calls boundary_mask
    real = q.boundary_mask
    q.boundary_mask = lambda errors, **widths: (np.ones(errors.shape, bool), 0.0)
    try:
        return quilt(ex, side, block=block, tileable=tileable, seed=seed)
    finally:
        q.boundary_mask = real



def _run(args, names, ex_side, sizes, block):
    rows = []
    quilt(load(names[0], ex_side)[0], 2 * block, block=block)  # warm-up (imports, cv2 init)
    for name in names:
        ex, name = load(name, ex_side)
        base = None
        for side in sizes:
            # Tileable output only at the smallest size: same cost per block.
            for tileable in (False, True) if side == sizes[0] else (False,):
                t0 = time.perf_counter()
                res = quilt(ex, side, block=block, tileable=tileable, seed=args.seed)
                dt = time.perf_counter() - t0
                per_px = dt / (side * side)
                if not tileable and base is None:
                    base = per_px
                row = {"exemplar": name, "size": side, "tileable": tileable, "block": block,
                       "seconds": dt, "us_per_pixel": per_px * 1e6,
                       "per_pixel_ratio": per_px / base if base else 1.0,
                       "blocks": res.diagnostics["blocks"],
                       "mean_overlap_error": res.diagnostics["mean_overlap_error"],
                       "mean_candidates": res.diagnostics["mean_candidates"]}
                assert np.array_equal(res.image, ex[res.source[..., 0], res.source[..., 1]])
                if side == sizes[0] and not tileable:
                    t1 = time.perf_counter()
                    row["flags"] = detect.detect_failures(res, ex)
                    row["detect_seconds"] = time.perf_counter() - t1
                if side == sizes[0]:
                    row["coherence"] = patch_coherence(res.image, ex, seed=args.seed)
                    row["seams"] = seam_visibility(res, ex, tileable)
                    row["wrap_ratio"] = wrap_ratio(res.image)
                    # Ablation: the same quilting with straight seams (each new block
                    # simply overwrites its overlap), to show what the DP cut buys.
                    row["seams_no_cut"] = seam_visibility(
                        no_cut(ex, side, block, tileable, args.seed), ex, tileable)
                rows.append(row)
    return rows

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes for a smoke run (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="random seed (default: %(default)s)")
    ap.add_argument("--sizes", type=int, nargs="+", default=None,
                    help="output sides (default: 256 512 1024; --quick: 64 128)")
    ap.add_argument("--exemplar-side", type=int, default=None,
                    help="exemplar crop side (default: 128; --quick: 64)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "quilting.json"),
                    help="JSON output path (default: %(default)s)")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([64, 128] if args.quick else [256, 512, 1024])
    ex_side = args.exemplar_side or (64 if args.quick else 128)
    names = EXEMPLARS[:2] if args.quick else EXEMPLARS
    block = min(32, ex_side // 2)

    # Time the synthesis itself: the failure detector (called at the end of every
    # method) is timed separately, since its cost does not scale with the area.
    t_all = time.perf_counter()
    with detect.detectors(False):
        rows = _run(args, names, ex_side, sizes, block)

    total = time.perf_counter() - t_all

    print(f"image quilting, {ex_side}x{ex_side} exemplars, block {block}, overlap {max(1, block // 6)}, "
          f"seed {args.seed}")
    print(f"{'exemplar':12s} {'size':>5s} {'tile':>4s} {'blocks':>6s} {'sec':>7s} {'us/px':>7s} "
          f"{'ratio':>6s} {'coh.mean':>8s} {'coh.p95':>8s} {'seam/nbr':>8s} {'no cut':>6s} {'wrap':>6s}")
    for r in rows:
        coh = r.get("coherence")
        sv = r.get("seams")
        print(f"{r['exemplar']:12s} {r['size']:5d} {'yes' if r['tileable'] else 'no':>4s} {r['blocks']:6d} "
              f"{r['seconds']:7.2f} {r['us_per_pixel']:7.2f} {r['per_pixel_ratio']:6.2f} "
              + (f"{coh['mean']:8.4f} {coh['p95']:8.4f} {sv['ratio']:8.3f} "
                 f"{r['seams_no_cut']['ratio']:6.3f} {r['wrap_ratio']:6.2f}"
                 if coh else ""))
    src = next((r["coherence"]["source"] for r in rows if "coherence" in r), "")
    ssrc = next((r["seams"]["source"] for r in rows if "seams" in r), "")
    print(f"coherence: RMS per value to the nearest exemplar 7x7 patch ({src}); "
          f"seam/nbr: mean seam cost per seam edge / exemplar neighbour baseline ({ssrc}); "
          "no cut: the same with straight seams (blocks overwrite their overlap); "
          "wrap: wrap-around jump / interior jump (about 1 when it tiles)")
    print(f"ratio: time per pixel relative to the {sizes[0]} output (no tileable) of the same exemplar; "
          f"total {total:.1f} s (timings are noisy on a shared machine)")
    det = [r["detect_seconds"] for r in rows if "detect_seconds" in r]
    if det:
        print(f"failure detector (not in the times above): {np.mean(det):.2f} s per call at "
              f"{sizes[0]}x{sizes[0]}; flags: "
              + ", ".join(f"{r['exemplar']}={[k for k, v in r['flags'].items() if v]}"
                          for r in rows if "flags" in r))

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "quilting", "quick": args.quick, "seed": args.seed,
        "exemplar_side": ex_side, "block": block, "sizes": sizes,
        "machine": platform.platform(), "python": platform.python_version(),
        "total_seconds": total, "rows": rows,
    }, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
