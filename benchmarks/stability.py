"""Where methods fail: the known failure modes reproduced, and whether the detectors see them.

Prints two tables and writes benchmarks/results/stability.json:

1. failure modes: each (exemplar, method, setting) case with the flag it is expected
   to raise, the flags raised, and whether the failure was detected;
2. stability over seeds: for each method and exemplar kind, the spread (mean and
   standard deviation) of each metric over several seeds and the rate of flagged runs.

    python benchmarks/stability.py [--quick] [--seeds N]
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

import synth  # noqa: E402
from synth import metrics  # noqa: E402
from texsynth.bundled import load_sample  # noqa: E402
from texsynth.io import read_image  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"


def shared_or_sample(name: str, fallback: str) -> tuple[str, np.ndarray]:
    path = SHARED / f"{name}.png"
    if path.exists():
        return name, read_image(path)
    return fallback, load_sample(fallback)


def crop(img, n):
    return np.ascontiguousarray(img[:n, :n])


def exemplars(quick: bool) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    n = 48 if quick else 64
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    _, brick = shared_or_sample("brick", "brick")
    _, stoch = shared_or_sample("leather", "gravel")
    from skimage import data

    camera = data.camera()[100:100 + 2 * n:2, 200:200 + 2 * n:2].astype(np.float32) / 255
    return {
        "structured (brick)": crop(brick, n),
        "stochastic (leather)": crop(stoch, n),
        "gradient (non-stationary)": np.dstack([xx / (n - 1)] * 3),
        "photo (camera, non-stationary)": camera,
        "stripes (periodic)": ((xx // 4) % 2).astype(np.float32),
        "checkerboard (periodic)": (((xx // 6) + (yy // 6)) % 2).astype(np.float32),
        "white noise": rng.random((n, n, 3), dtype=np.float32),
        "near-constant": (0.5 + 0.004 * rng.standard_normal((n, n))).clip(0, 1).astype(np.float32),
        "small (repetition)": crop(stoch, 24),
    }


def cases(quick: bool):
    """(exemplar key, method, params, output side, expected flags) of each failure mode."""
    el = 48 if quick else 64
    big = 128 if quick else 256
    return [
        ("structured (brick)", "efros-leung", {"window": 3}, el, {"garbage"}),
        ("structured (brick)", "efros-leung", {"window": 23}, el, {"verbatim"}),
        ("stochastic (leather)", "efros-leung", {"window": 11}, el, set()),
        ("structured (brick)", "quilting", {"block": 6}, big, {"seams"}),
        ("structured (brick)", "graphcut", {"patch": 6, "placement": "random"}, big, {"seams"}),
        ("structured (brick)", "graphcut", {}, big, set()),
        ("small (repetition)", "graphcut", {}, big, {"repetition"}),
        ("small (repetition)", "quilting", {}, big, {"repetition"}),
        ("small (repetition)", "pixel-fast", {}, big, {"repetition"}),
        ("gradient (non-stationary)", "quilting", {}, big, {"seams"}),
        ("gradient (non-stationary)", "pixel-fast", {}, big, {"garbage", "seams"}),
        ("photo (camera, non-stationary)", "graphcut", {}, big, {"seams", "garbage"}),
        ("stripes (periodic)", "graphcut", {}, big, set()),
        ("checkerboard (periodic)", "efros-leung", {"window": 5}, el, {"garbage"}),
        ("checkerboard (periodic)", "quilting", {}, big, set()),
        ("white noise", "pixel-fast", {}, big, set()),
        ("white noise", "graphcut", {}, big, set()),
        ("near-constant", "quilting", {}, big, set()),
        ("near-constant", "efros-leung", {"window": 7}, el, set()),
    ]


def run_case(ex, method, params, side, seed):
    t0 = time.perf_counter()
    res = synth.synthesize(ex, (side, side), method=method, seed=seed, **params)
    elapsed = time.perf_counter() - t0
    m = metrics.evaluate(res, ex, full=False)
    return res, elapsed, m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller exemplars and outputs (default: off)")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per stability cell (default: 3 quick, 5 full)")
    args = ap.parse_args(argv)
    seeds = args.seeds or (3 if args.quick else 5)
    exs = exemplars(args.quick)

    rows = []
    print(f"{'failure mode / exemplar':32s} {'method':12s} {'setting':26s} {'expected':18s} {'raised':24s} {'detected':8s} {'time s':>7s}")
    for key, method, params, side, expected in cases(args.quick):
        res, elapsed, m = run_case(exs[key], method, params, side, seed=0)
        raised = {k for k, v in res.flags.items() if v}
        detected = expected <= raised if expected else not raised
        setting = ",".join(f"{k}={v}" for k, v in params.items()) or "defaults"
        rows.append({"exemplar": key, "method": method, "params": params, "size": side,
                     "expected": sorted(expected), "raised": sorted(raised),
                     "detected": bool(detected), "time_s": elapsed, "metrics": m})
        exp = ",".join(sorted(expected)) or "(none)"
        print(f"{key:32s} {method:12s} {setting:26s} {exp:18s} {','.join(sorted(raised)) or '(none)':24s} "
              f"{'yes' if detected else 'NO':8s} {elapsed:7.2f}")

    kinds = ["structured (brick)", "stochastic (leather)", "white noise"]
    sizes = {"efros-leung": 40 if args.quick else 56}
    spread = []
    print(f"\nstability over {seeds} seeds (mean ± std; flagged = share of runs with any flag)")
    print(f"{'exemplar':24s} {'method':12s} {'coherence':>16s} {'largest copy':>16s} {'seam ratio':>16s} {'flagged':>8s}")
    for key in kinds:
        for method in synth.METHODS:
            side = sizes.get(method, 96 if args.quick else 160)
            vals, flagged = [], 0
            for seed in range(seeds):
                res, _, m = run_case(exs[key], method, {}, side, seed)
                vals.append(m)
                flagged += any(res.flags.values())
            cell = {"exemplar": key, "method": method, "size": side, "seeds": seeds,
                    "flagged_rate": flagged / seeds}
            line = f"{key:24s} {method:12s}"
            for name in ("coherence_mean", "largest_copy_share", "seam_ratio"):
                xs = np.array([v.get(name, np.nan) for v in vals], float)
                cell[name] = {"mean": float(np.nanmean(xs)) if np.isfinite(xs).any() else None,
                              "std": float(np.nanstd(xs)) if np.isfinite(xs).any() else None}
                line += f" {np.nanmean(xs):9.4f}±{np.nanstd(xs):6.4f}" if np.isfinite(xs).any() else f" {'n/a':>16s}"
            spread.append(cell)
            print(line + f" {flagged / seeds:8.0%}")

    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "stability.json").write_text(json.dumps({"failure_modes": rows, "seed_spread": spread},
                                                   indent=2, default=float))
    n_ok = sum(r["detected"] for r in rows)
    print(f"\n{n_ok}/{len(rows)} failure-mode cases behaved as expected; wrote {out / 'stability.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
