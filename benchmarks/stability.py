"""Where methods fail: the known failure modes reproduced, and whether the detectors see them.

Prints two tables and writes benchmarks/results/stability.json:

1. failure modes: each (exemplar, method, setting) case with the failure that is
   visible in its output (``expected``: judged by eye from the montage this script
   saves, ``--montage``), the flags the detectors raised, and whether the visible
   failure was detected (and whether anything was raised that is not visible);
2. stability over seeds: for each method and exemplar kind, the spread (mean and
   standard deviation) of each metric over several seeds and the rate of flagged runs.

The "photo" exemplar is a crop of ``skimage.data.camera()`` (the cameraman): it
stands in for a non-stationary photograph (no lightning photo is available offline).

    python benchmarks/stability.py [--quick] [--seeds N] [--montage PATH]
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
FLAGS = ("garbage", "seams", "verbatim", "repetition")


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

    # The cameraman at half resolution (a stand-in for a non-stationary photo).
    camera = data.camera()[100:100 + 2 * n:2, 200:200 + 2 * n:2].astype(np.float32) / 255
    return {
        "brick": crop(brick, n),
        "leather": crop(stoch, n),
        "gradient": np.dstack([xx / (n - 1)] * 3),
        "camera": np.ascontiguousarray(camera),
        "stripes": ((xx // 4) % 2).astype(np.float32),
        "checkerboard": (((xx // 6) + (yy // 6)) % 2).astype(np.float32),
        "noise": rng.random((n, n, 3), dtype=np.float32),
        "near-constant": (0.5 + 0.004 * rng.standard_normal((n, n))).clip(0, 1).astype(np.float32),
        # A 32x32 corner of the wall: one brick junction, to be repeated many times.
        "small brick": crop(brick, 32),
    }


def cases(quick: bool) -> list[dict]:
    """Each failure mode: the exemplar, method, setting, output side and the visible failure.

    ``expected`` is what is visible in the output (judged by eye from the
    ``--montage`` picture at the full sizes), not what the detectors are
    hoped to raise: a case whose failure is visible but not raised is a miss.
    """
    el = 48 if quick else 64
    el_big = 72 if quick else 96
    big = 128 if quick else 256

    def c(cid, mode, ex, method, params, side, expected, note=""):
        return {"id": cid, "mode": mode, "exemplar": ex, "method": method, "params": params,
                "side": side, "expected": set(expected), "note": note}

    return [
        c("el-garbage", "EL garbage: small window, structured", "brick", "efros-leung",
          {"window": 5}, el_big, {"garbage", "verbatim"},
          "top: verbatim copy of the exemplar; bottom: shards of mortar (garbage)"),
        c("el-verbatim", "EL lock-in: window too large", "brick", "efros-leung",
          {"window": 23}, el, {"verbatim"}, "the whole reachable region copied as one piece"),
        c("el-good", "EL, stochastic texture (control)", "leather", "efros-leung",
          {"window": 7}, el, set()),
        c("quilt-seams", "quilting seams: block too small, structured", "brick", "quilting",
          {"block": 6}, big, {"seams"}, "bricks broken and misaligned along the block seams"),
        c("gc-seams", "graph-cut seams: patch too small, structured", "brick", "graphcut",
          {"patch": 6, "placement": "random"}, big, {"seams"}, "a mosaic of unrelated 6x6 pieces"),
        c("gc-good", "graph cut, default patch (control)", "brick", "graphcut", {}, big, set()),
        c("gc-repetition", "repetition: output >> exemplar", "small brick", "graphcut",
          {}, big, {"repetition"}, "the same brick corner everywhere"),
        c("quilt-repetition", "repetition: output >> exemplar", "small brick", "quilting",
          {}, big, {"repetition", "verbatim"}, "a near-regular tiling of the whole exemplar"),
        c("pf-small", "small exemplar: structure lost", "small brick", "pixel-fast",
          {}, big, {"garbage"}, "one pyramid level under 32 px: brick structure dissolves into grain"),
        c("pf-brick", "pixel-fast, structured: structure lost", "brick", "pixel-fast", {}, big,
          {"garbage"}, "bricks dissolve into shards and grain: the structure is lost"),
        c("quilt-gradient", "non-stationary: gradient", "gradient", "quilting", {}, big,
          {"seams", "repetition"}, "ramps restart at every block column"),
        c("pf-gradient", "non-stationary: gradient", "gradient", "pixel-fast", {}, big, {"seams"},
          "the ramp is lost (grey field) with faint wavy seams"),
        c("gc-photo", "non-stationary: photo (camera crop)", "camera", "graphcut", {}, big,
          {"seams", "repetition"}, "the face repeated all over, cut through"),
        c("gc-stripes", "periodic: stripes", "stripes", "graphcut", {}, big, set(),
          "clean but for one short phase break (a few pixels) near the middle"),
        c("el-checker", "periodic: checkerboard, EL small window", "checkerboard", "efros-leung",
          {"window": 5}, el, {"garbage"}, "window smaller than a square: squares merge into blobs"),
        c("quilt-checker", "periodic: checkerboard", "checkerboard", "quilting", {}, big, set()),
        c("pf-noise", "pure noise", "noise", "pixel-fast", {}, big, set()),
        c("gc-noise", "pure noise", "noise", "graphcut", {}, big, set()),
        c("quilt-const", "near-constant", "near-constant", "quilting", {}, big, set()),
        c("el-const", "near-constant", "near-constant", "efros-leung", {"window": 7}, el, set()),
    ]


def run_case(ex, method, params, side, seed):
    t0 = time.perf_counter()
    res = synth.synthesize(ex, (side, side), method=method, seed=seed, **params)
    elapsed = time.perf_counter() - t0
    m = metrics.evaluate(res, ex, full=False)
    scores = (res.diagnostics or {}).get("failure_scores", {})
    m["coherence_mean"] = scores.get("coherence_sample")
    m["garbage_ratio"] = scores.get("garbage_ratio")
    m["verbatim_share"] = scores.get("verbatim_share")
    m["repeated_share"] = scores.get("repeated_share")
    return res, elapsed, m


def verdict(expected: set, raised: set) -> str:
    """yes / partial / NO for a visible failure; yes / FALSE ALARM for a clean control."""
    if not expected:
        return "yes" if not raised else "FALSE ALARM"
    hit = expected & raised
    return "yes" if hit == expected else ("partial" if hit else "NO")


def run_row(case: dict, exs: dict, seed: int = 0):
    ex = exs[case["exemplar"]]
    res, elapsed, m = run_case(ex, case["method"], case["params"], case["side"], seed)
    raised = {k for k in FLAGS if res.flags.get(k)}
    expected = case["expected"]
    row = {
        "id": case["id"], "mode": case["mode"], "exemplar": case["exemplar"],
        "exemplar_shape": list(ex.shape), "method": case["method"], "params": case["params"],
        "setting": ",".join(f"{k}={v}" for k, v in case["params"].items()) or "defaults",
        "side": case["side"], "expected": sorted(expected), "raised": sorted(raised),
        "missed": sorted(expected - raised), "false_alarms": sorted(raised - expected),
        "detected": verdict(expected, raised), "note": case.get("note", ""),
        "time_s": elapsed, "metrics": m,
        "scores": (res.diagnostics or {}).get("failure_scores", {}),
    }
    return row, res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller exemplars and outputs (default: off)")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per stability cell (default: 3 quick, 5 full)")
    ap.add_argument("--montage", default=None,
                    help="save exemplar|output of every failure-mode case to this PNG (default: %(default)s)")
    args = ap.parse_args(argv)
    seeds = args.seeds or (3 if args.quick else 5)
    exs = exemplars(args.quick)

    rows, shots = [], []
    hdr = (f"{'failure mode':46s} {'method':11s} {'setting':24s} {'out':>4s} {'visible':16s} "
           f"{'raised':22s} {'detected':11s} {'garb':>5s} {'seam':>5s} {'verb':>5s} {'rep':>5s} {'s':>5s}")
    print(hdr)
    for case in cases(args.quick):
        row, res = run_row(case, exs)
        rows.append(row)
        s = row["scores"]
        print(f"{row['mode']:46s} {row['method']:11s} {row['setting']:24s} {row['side']:4d} "
              f"{','.join(row['expected']) or '(clean)':16s} {','.join(row['raised']) or '(none)':22s} "
              f"{row['detected']:11s} {s.get('garbage_ratio', 0):5.2f} {s.get('seam_ratio', 0):5.2f} "
              f"{s.get('verbatim_share', 0):5.2f} {s.get('repeated_share', 0):5.2f} {row['time_s']:5.1f}")
        if args.montage:
            shots.append({"exemplar": exs[case["exemplar"]], "output": res.image,
                          "title": f"{case['id']}: {row['method']} {row['setting']}\n"
                                   f"visible: {','.join(row['expected']) or 'clean'}; "
                                   f"raised: {','.join(row['raised']) or 'none'}"})
    if args.quick:
        print("NOTE --quick: the 'visible' column was judged by eye at the full sizes; at these "
              "smaller sizes some outputs differ (a smoke run, not the measurement)")
    print("visible = the failure seen in the output (by eye, from the --montage picture); "
          "detected: yes = all of it raised (control: nothing raised), partial = some, NO = none")
    print("scores: garb = garbage_ratio (flag > 2), seam = seam_ratio (> 1.5), "
          "verb = verbatim_share (> 0.5), rep = repeated_share (> 0.5); s = seconds")
    print("photo = skimage.data.camera() crop, standing in for a non-stationary photo "
          "(no lightning photo offline)")
    for row in rows:
        if row["note"]:
            print(f"  {row['id']:16s} {row['note']}")
    if args.montage:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from failure_gallery import montage
        print(f"montage: {montage(shots, args.montage, ncols=4)}")

    kinds = ["brick", "leather", "noise"]
    n_ex = exs["brick"].shape[0]
    sizes = {"efros-leung": 40 if args.quick else 56}
    spread = []
    names = ("coherence_mean", "garbage_ratio", "seam_ratio", "verbatim_share", "repeated_share")
    print(f"\nstability over {seeds} seeds, exemplars {n_ex}x{n_ex} (mean ± std; "
          "flagged = share of runs with any flag; which flags in brackets)")
    print(f"{'exemplar':10s} {'method':11s} {'out':>4s} " + " ".join(f"{n:>17s}" for n in
          ("coherence", "garbage ratio", "seam ratio", "verbatim share", "repeated share")) + f" {'flagged':>8s}")
    for key in kinds:
        for method in synth.METHODS:
            side = sizes.get(method, 96 if args.quick else 128)
            vals, flagged, which = [], 0, {}
            for seed in range(seeds):
                res, _, m = run_case(exs[key], method, {}, side, seed)
                vals.append(m)
                flagged += any(res.flags.values())
                for k, v in res.flags.items():
                    which[k] = which.get(k, 0) + bool(v)
            cell = {"exemplar": key, "method": method, "size": side, "seeds": seeds,
                    "flagged_rate": flagged / seeds,
                    "flag_rates": {k: v / seeds for k, v in which.items()}}
            line = f"{key:10s} {method:11s} {side:4d}"
            for name in names:
                xs = np.array([np.nan if v.get(name) is None else v[name] for v in vals], float)
                ok = np.isfinite(xs).any()
                cell[name] = {"mean": float(np.nanmean(xs)) if ok else None,
                              "std": float(np.nanstd(xs)) if ok else None}
                line += f" {np.nanmean(xs):9.4f}±{np.nanstd(xs):7.4f}" if ok else f" {'n/a':>17s}"
            spread.append(cell)
            tags = ",".join(k for k, v in which.items() if v)
            print(line + f" {flagged / seeds:8.0%}" + (f" [{tags}]" if tags else ""))

    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "stability.json").write_text(json.dumps({"quick": args.quick, "failure_modes": rows,
                                                    "seed_spread": spread}, indent=2, default=float))
    n_ok = sum(r["detected"] == "yes" for r in rows)
    print(f"\n{n_ok}/{len(rows)} failure-mode cases detected as expected "
          f"(visible failure flagged, or clean control not flagged); wrote {out / 'stability.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
