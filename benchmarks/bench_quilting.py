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
  cut): mean seam cost per seam edge (``synth.seams`` cost, over the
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

from synth import quilt  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"
SAMPLES = ROOT / "samples"
EXEMPLARS = ["brick", "parque1", "burlap", "bluesquares", "leather"]  # structured + one stochastic


def load(name: str, side: int) -> np.ndarray:
    path = SHARED / f"{name}.png"
    if not path.exists():
        path = SAMPLES / "pebbles.png"
        name = "pebbles"
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    img = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0
    if min(img.shape[:2]) < side:
        img = cv2.resize(img, (side, side), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(img[:side, :side]), name


def _patches(img: np.ndarray, p: int) -> np.ndarray:
    img = img.reshape(*img.shape[:2], -1)
    win = np.lib.stride_tricks.sliding_window_view(img, (p, p), axis=(0, 1))
    return win.reshape(-1, img.shape[2] * p * p)


def patch_coherence(output, exemplar, *, patch=7, sample=6000, seed=0) -> dict:
    """Exact nearest-exemplar-patch RMS distance for sampled output patches."""
    try:
        from synth.metrics import patch_coherence as pc  # the team's metric
        res = pc(output, exemplar, patch=patch)
        return {"mean": float(res["mean"]), "p95": float(res["p95"]), "source": "synth.metrics"}
    except ImportError:
        pass
    out_p = _patches(output, patch).astype(np.float32)
    ex_p = _patches(exemplar, patch).astype(np.float32)
    rng = np.random.default_rng(seed)
    if len(out_p) > sample:
        out_p = out_p[rng.choice(len(out_p), sample, replace=False)]
    ex_sq = (ex_p.astype(np.float64) ** 2).sum(1)
    best = np.empty(len(out_p))
    for i in range(0, len(out_p), 1024):
        q = out_p[i: i + 1024]
        d = ex_sq[None, :] - 2.0 * (q @ ex_p.T) + (q.astype(np.float64) ** 2).sum(1)[:, None]
        best[i: i + 1024] = np.maximum(d.min(1), 0.0)
    rms = np.sqrt(best / out_p.shape[1])
    return {"mean": float(rms.mean()), "p95": float(np.percentile(rms, 95)),
            "source": f"local exact, {len(out_p)} sampled patches"}


def seam_visibility(result, exemplar, tileable=False) -> dict:
    try:
        from synth.metrics import seam_visibility as sv  # the team's metric
        return {**sv(result.source, exemplar, tileable=tileable), "source": "synth.metrics"}
    except ImportError:
        pass
    src = result.source.astype(np.int64)
    cost = result.seam_cost
    seam_h = np.any(src[:, 1:] - src[:, :-1] != np.array([0, 1]), axis=-1)
    seam_v = np.any(src[1:] - src[:-1] != np.array([1, 0]), axis=-1)
    n = int(seam_h.sum() + seam_v.sum())
    total = float(cost[:, :-1, 0][seam_h].sum() + cost[:-1, :, 1][seam_v].sum())
    ex = exemplar.reshape(*exemplar.shape[:2], -1).astype(np.float64)
    nd = np.concatenate([np.linalg.norm(ex[:, 1:] - ex[:, :-1], axis=-1).ravel(),
                         np.linalg.norm(ex[1:] - ex[:-1], axis=-1).ravel()]).mean()
    mean = total / n if n else 0.0
    return {"mean_seam_cost": mean, "exemplar_neighbour_diff": float(nd),
            "ratio": mean / nd if nd else 0.0, "seam_edges": n,
            "source": "local (baseline: mean neighbour difference)"}


def wrap_ratio(image) -> float:
    try:
        from synth.metrics import wrap_seam_ratio
        return float(wrap_seam_ratio(image)["ratio"])
    except ImportError:
        img = image.reshape(*image.shape[:2], -1).astype(np.float64)
        u = ((img[:, 0] - img[:, -1]) ** 2).sum(-1).mean() / (np.diff(img, axis=1) ** 2).sum(-1).mean()
        v = ((img[0] - img[-1]) ** 2).sum(-1).mean() / (np.diff(img, axis=0) ** 2).sum(-1).mean()
        return float(max(u, v))


def no_cut(ex, side, block, tileable, seed):
    import synth._quilting as q  # the module that calls boundary_mask
    real = q.boundary_mask
    q.boundary_mask = lambda errors, **widths: (np.ones(errors.shape, bool), 0.0)
    try:
        return quilt(ex, side, block=block, tileable=tileable, seed=seed)
    finally:
        q.boundary_mask = real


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
    try:
        import synth.detect as detect
        real_detect = detect.detect_failures
        detect.detect_failures = lambda result, exemplar: {}
    except ImportError:
        detect = real_detect = None

    rows = []
    t_all = time.perf_counter()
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
                if real_detect is not None and side == sizes[0] and not tileable:
                    t1 = time.perf_counter()
                    row["flags"] = real_detect(res, ex)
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
