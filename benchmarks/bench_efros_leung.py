"""Exact Efros-Leung synthesis: time against the arithmetic floor and the reference.

    python benchmarks/bench_efros_leung.py [--quick] [--texture NAME] [--json PATH]

Measured in one run, so the ratios are comparable even on a shared machine:

* main case (issue 3): 64x64 RGB exemplar -> 128x128, window 11. Time of
  ``synth.efros_leung`` (synthesis only; the failure detector's time is listed
  apart), and the *arithmetic floor* of exhaustive masked search: one float32
  (N x 2D) @ (2D x M) product, N = pixels synthesized, M = candidate windows,
  D = window^2 x channels, timed right after (best of 3, NumPy's default BLAS
  threads, and also on one thread). Synthesis and floor alternate (3 rounds for
  the main case) and the best of each is kept: on a shared machine the minimum
  is the least disturbed figure;
* speed-up over ``efros_leung_reference``: the reference is timed on a smaller
  output of the same exemplar (its cost per pixel is constant: every pixel scans
  all M windows) and extrapolated per pixel to the main case; the fast path's
  bytes on that smaller output are checked to equal the reference's;
* scaling with output area (sides 64, 128, 256) and window size (5, 7, 11, 15),
  each with its own floor.

Prints a table and writes benchmarks/results/efros_leung.json.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from texcore.blas import single_thread_blas  # noqa: E402
from synth.methods.efros_leung.core import efros_leung, efros_leung_reference  # noqa: E402
from texsynth.io import read_rgb  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"


def load_exemplar(name: str, side: int) -> tuple[np.ndarray, str]:
    path = SHARED / f"{name}.png"
    if not path.exists():
        path = ROOT / "samples" / "pebbles.png"
    img = read_rgb(path)
    return np.ascontiguousarray(img[:side, :side]), str(path.relative_to(ROOT.parent))


def floor_time(n: int, d2: int, m: int, reps: int = 3) -> tuple[float, float]:
    """Best-of-``reps`` time of one float32 (n x d2) @ (d2 x m): default threads, one thread."""
    rng = np.random.default_rng(0)
    a = rng.random((n, d2), dtype=np.float32)
    b = rng.random((d2, m), dtype=np.float32)

    def best():
        ts = []
        for _ in range(reps):
            t = time.perf_counter()
            a @ b
            ts.append(time.perf_counter() - t)
        return min(ts)

    multi = best()
    with single_thread_blas():
        single = best()
    return multi, single


def run_case(ex, side, window, reps=1, seed=0):
    """Synthesis and floor timed alternately ``reps`` times; the best of each is kept
    (on a shared machine the minimum is the least disturbed measurement)."""
    D = window * window * ex.shape[2]
    times, floors, floors1 = [], [], []
    for _ in range(reps):
        res = efros_leung(ex, side, window=window, seed=seed)
        d = res.diagnostics
        times.append(res.elapsed - d.get("detect_seconds", 0.0))
        n, m = d["pixels_synthesized"], d["candidate_windows"]
        fm, fs = floor_time(n, 2 * D, m)
        floors.append(fm)
        floors1.append(fs)
    synth_s, fm, fs = min(times), min(floors), min(floors1)
    return {
        "output": side, "window": window, "N": n, "M": m, "D": D, "reps": reps,
        "seconds": synth_s, "seconds_all": times, "detect_seconds": d.get("detect_seconds", 0.0),
        "floor_seconds": fm, "floor_seconds_1thread": fs, "floor_all": floors,
        "ratio_to_floor": synth_s / fm, "ratio_to_floor_1thread": synth_s / fs,
        "ratio_per_round": [t / f for t, f in zip(times, floors)],
        "gemm_seconds": d["gemm_seconds"], "threaded_batches": d["threaded_batches"],
        "batches": d["batches"], "mean_batch": d["mean_batch"],
        "mean_shortlist": d["mean_shortlist"], "passes": d["passes"],
        "relaxations": d["relaxations"], "mean_error": d["mean_error"],
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes for a smoke run (default: %(default)s)")
    ap.add_argument("--texture", default="rock",
                    help="../shared texture to crop (default: %(default)s; samples/pebbles if absent)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results" / "efros_leung.json"),
                    help="output JSON (default: %(default)s)")
    args = ap.parse_args(argv)

    if args.quick:
        ex_side, main_side, main_window, ref_side = 24, 32, 7, 10
        sides, windows, scale_window, window_side = [16, 32], [5, 7], 7, 24
    else:
        ex_side, main_side, main_window, ref_side = 64, 128, 11, 16
        sides, windows, scale_window, window_side = [64, 128, 256], [5, 7, 11, 15], 11, 128
    ex, ex_path = load_exemplar(args.texture, ex_side)
    t_start = time.perf_counter()

    # Warm-up (imports, BLAS start-up) outside the timings.
    efros_leung(ex, 12, window=5)

    main_case = run_case(ex, main_side, main_window, reps=3)

    # Reference: smaller output, extrapolated per pixel; equality checked there.
    t = time.perf_counter()
    ref = efros_leung_reference(ex, ref_side, window=main_window, seed=0)
    ref_s = time.perf_counter() - t - ref.diagnostics.get("detect_seconds", 0.0)
    fast_small = efros_leung(ex, ref_side, window=main_window, seed=0)
    identical = (fast_small.image.tobytes() == ref.image.tobytes()
                 and np.array_equal(fast_small.source, ref.source))
    ref_per_px = ref_s / ref.diagnostics["pixels_synthesized"]
    ref_extrap = ref_per_px * main_case["N"]
    reference = {
        "output": ref_side, "seconds": ref_s, "seconds_per_pixel": ref_per_px,
        "extrapolated_seconds_main_case": ref_extrap,
        "speedup": ref_extrap / main_case["seconds"], "identical_to_fast": bool(identical),
    }

    area = [main_case if s == main_side else run_case(ex, s, scale_window, reps=1 if s > 200 else 2)
            for s in sides]
    wins = [main_case if w == main_window and window_side == main_side
            else run_case(ex, window_side, w) for w in windows]

    try:
        load = os.getloadavg()
    except OSError:  # pragma: no cover
        load = None
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    out = {
        "machine": {
            "platform": platform.platform(), "processor": cpu,
            "cpu_count": os.cpu_count(), "load_average": load,
            "python": platform.python_version(), "numpy": np.__version__,
        },
        "exemplar": ex_path, "exemplar_side": ex_side, "quick": args.quick,
        "main": main_case, "reference": reference,
        "scaling_area": area, "scaling_window": wins,
        "total_seconds": time.perf_counter() - t_start,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2))

    print(f"Efros-Leung exact, exemplar {ex_path} cropped {ex_side}x{ex_side} RGB; "
          f"{cpu}, {os.cpu_count()} CPUs" + (f", load {load[0]:.1f}" if load else ""))
    hdr = (f"{'case':>22} {'N':>7} {'M':>6} {'D':>5} {'time s':>8} {'floor s':>8} "
           f"{'ratio':>6} {'floor1 s':>9} {'ratio1':>6} {'batch':>6} {'short':>6}")
    print(hdr)
    print("-" * len(hdr))

    def row(label, c):
        print(f"{label:>22} {c['N']:>7} {c['M']:>6} {c['D']:>5} {c['seconds']:>8.3f} "
              f"{c['floor_seconds']:>8.3f} {c['ratio_to_floor']:>6.2f} "
              f"{c['floor_seconds_1thread']:>9.3f} {c['ratio_to_floor_1thread']:>6.2f} "
              f"{c['mean_batch']:>6.1f} {c['mean_shortlist']:>6.2f}")

    row(f"main {main_side}^2 w{main_window}", main_case)
    for c in area:
        row(f"area {c['output']}^2 w{c['window']}", c)
    for c in wins:
        row(f"window {c['window']} {c['output']}^2", c)
    print(f"\nratio = fast time / floor (one float32 (N x 2D)(2D x M) product, default BLAS "
          f"threads); ratio1 = same floor on one thread; batch = mean pixels per matrix "
          f"product; short = mean windows per pixel given exact distances. Main case: "
          f"{main_case['gemm_seconds']:.2f} s in the products; detector (not included) "
          f"{main_case['detect_seconds']:.3f} s.")
    rounds = ", ".join(f"{r:.2f}" for r in main_case["ratio_per_round"])
    print(f"main case, ratio of each round (synthesis / floor timed right after it): {rounds}; "
          f"the table keeps the best synthesis over the best floor.")
    print(f"reference: {ref_s:.2f} s for {ref_side}x{ref_side} "
          f"({ref_per_px * 1e3:.2f} ms/pixel) -> extrapolated {ref_extrap:.1f} s for the main "
          f"case; speed-up {reference['speedup']:.1f}x; fast == reference bytes: {identical}")
    print(f"total {out['total_seconds']:.1f} s; JSON: {args.json}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
