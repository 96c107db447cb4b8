"""The failure detectors' share of a synthesis: they run on every result, so they must stay cheap.

For each method and output size, synthesizes from a 128 px exemplar and reports
the synthesis time without the detectors, the detectors' time
(``detect_seconds``, measured inside the run: what a user waits for after the synthesis) and
its share, and the seconds of their work on the exemplar alone done in a background thread
during the synthesis (``ahead s``, ``detect_reference_seconds``; none for an output under
``synth.detect.SPLIT_MIN_RATIO`` times the exemplar's pixels); the structure
score's own part is timed separately on the same result, and so is the piece score's
(:mod:`synth.detect.pieces`: the cut distance on the copy labels and the exemplar's
correlation width; the labels themselves are the copy scores'), and so is the appearance
score's (:mod:`synth.detect.appearance`, ``appear s``), and the staircase
score's (:mod:`synth.detect.staircases`) twice: against the pebbles exemplar, whose edges are not
straight, so only the exemplar is read (``stairs s``), and against a 128 px checkerboard, whose
edges are, so the output's windows are read too (``stairs full s``, its cost when it judges).
Each synthesis starts with the detectors' exemplar caches empty, as a ``texsynth synth`` run
does (``--warm`` keeps them from the warm-up run, as a sweep over one exemplar does). The
share is given twice: of wall time (``share``, what a user waits) and of CPU time
(``cpu share``: the process's CPU seconds, every thread; the detectors' own are measured
by judging the result once more, caches emptied again), which a loaded machine
disturbs less than the wall time.
Prints a table and writes benchmarks/results/bench_detect.json.

With ``--photo NAME`` the exemplar is a 512 px scikit-image photo (grass, gravel, brick), the
production case, where the structure scores judge the output downscaled 4x. ``--side N`` crops
the photo's centre to N px (``--photo gravel --side 256``: a 256 px exemplar, judged downscaled 2x),
or tiles the pebbles to N px without a photo.

A size with a ``t`` suffix (``2048t``) makes a tileable output.

    python benchmarks/bench_detect.py [--sizes 1024 2048t 4096] [--methods quilting graphcut pixel-fast]
                                      [--photo grass] [--side 256] [--warm]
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
from synth import detect, metrics  # noqa: E402
from synth.detect import appearance, pieces, staircases, structure  # noqa: E402
from texsynth.bundled import load_sample  # noqa: E402


def clear_caches() -> None:
    """Empty the detectors' caches of exemplar work (a new process starts with them empty)."""
    from synth.detect import _REFERENCE_CACHE
    from synth.metrics import provenance
    from synth.steps import period

    for cache in (_REFERENCE_CACHE, structure._CACHE, pieces._CACHE, staircases._CACHE, appearance._CACHE,
                  provenance._NEIGHBOUR_CACHE, period._CACHE):
        cache.clear()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", default=["1024", "2048"],
                    help="output sides, a t suffix for tileable (default: %(default)s)")
    ap.add_argument("--methods", nargs="+", default=["quilting", "graphcut", "pixel-fast"],
                    help="methods (default: %(default)s)")
    ap.add_argument("--photo", default=None, help="a 512 px scikit-image photo as the exemplar "
                    "(default: none, the 128 px pebbles)")
    ap.add_argument("--side", type=int, default=None, help="exemplar side: the photo's centre crop, or the "
                    "pebbles tiled (default: the whole 512 px photo, or 128 px pebbles)")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "bench_detect.json",
                    help="output JSON (default: %(default)s)")
    ap.add_argument("--warm", action="store_true", help="keep the detectors' exemplar caches between runs "
                    "(default: emptied before each synthesis, as in one texsynth synth run)")
    args = ap.parse_args(argv)
    if args.photo:
        import skimage.data

        g = getattr(skimage.data, args.photo)().astype(np.float32) / 255
        if args.side:
            y0, x0 = (g.shape[0] - args.side) // 2, (g.shape[1] - args.side) // 2
            g = g[max(0, y0):max(0, y0) + args.side, max(0, x0):max(0, x0) + args.side]
        ex = np.ascontiguousarray(np.repeat(g[..., None], 3, -1))
    else:
        side = args.side or 128
        pebbles = load_sample("pebbles")
        reps = -(-side // pebbles.shape[0])
        ex = np.ascontiguousarray(np.tile(pebbles, (reps, reps, 1))[:side, :side])
    n = ex.shape[0]
    yy, xx = np.mgrid[0:n, 0:n]
    checker = np.repeat((((yy // 8 + xx // 8) % 2) * 0.6 + 0.2)[..., None], ex.shape[2], -1).astype(np.float32)
    rows = []
    # One small run first, so that one-time imports (scikit-image's labelling, cv2) are not timed.
    synth.synthesize(ex, (160, 160), method="quilting", seed=0)
    print(f"{'method':11s} {'out':>5s} {'synthesis s':>11s} {'detect s':>9s} {'share':>6s} {'ahead s':>7s} "
          f"{'synth cpu s':>11s} {'detect cpu s':>12s} {'cpu share':>9s} "
          f"{'structure s':>11s} {'pieces s':>8s} {'stairs s':>8s} {'stairs full s':>13s} {'appear s':>8s}")
    for size in args.sizes:
        side, tileable = int(size.rstrip("t")), size.endswith("t")
        for method in args.methods:
            if not args.warm:
                clear_caches()
            cpu = time.process_time()
            res = synth.synthesize(ex, (side, side), method=method, seed=0, tileable=tileable)
            cpu = time.process_time() - cpu
            det = float(res.diagnostics["detect_seconds"])
            ahead = float(res.diagnostics.get("detect_reference_seconds", 0.0))
            syn = float(res.elapsed) - det
            if not args.warm:
                clear_caches()
            det_cpu = time.process_time()
            detect.failure_scores(res, ex)
            det_cpu = time.process_time() - det_cpu
            syn_cpu = cpu - det_cpu
            out = np.asarray(res.image, np.float32)
            t = time.perf_counter()
            structure.structure_scores(out, ex, source=res.source)  # as failure_scores calls it
            st = time.perf_counter() - t
            labels, _, _ = metrics.copy_components(res.source, ex.shape, offsets=False)
            pieces._CACHE.clear()  # the correlation width is cached by content: time it too
            t = time.perf_counter()
            pieces.piece_distance(labels)
            pieces.correlation_width(ex)
            pc = time.perf_counter() - t
            stairs = []
            for e in (ex, checker):
                staircases._CACHE.clear()  # the exemplar's edges are cached by content: time them too
                t = time.perf_counter()
                staircases.staircase_scores(out, e)
                stairs.append(time.perf_counter() - t)
            appearance._CACHE.clear()  # the exemplar's histograms are cached by content: time them too
            t = time.perf_counter()
            appearance.appearance_scores(out, ex)
            ap_s = time.perf_counter() - t
            rows.append({"method": method, "side": side, "tileable": tileable, "synthesis_s": syn, "detect_s": det,
                         "share": det / (syn + det), "ahead_s": ahead, "synthesis_cpu_s": syn_cpu, "detect_cpu_s": det_cpu,
                         "cpu_share": det_cpu / cpu, "structure_s": st, "pieces_s": pc,
                         "staircases_s": stairs[0], "staircases_full_s": stairs[1], "appearance_s": ap_s})
            print(f"{method:11s} {size:>5s} {syn:11.2f} {det:9.2f} {det / (syn + det):6.1%} {ahead:7.2f} "
                  f"{syn_cpu:11.2f} {det_cpu:12.2f} {det_cpu / cpu:9.1%} {st:11.2f} "
                  f"{pc:8.3f} {stairs[0]:8.3f} {stairs[1]:13.3f} {ap_s:8.3f}", flush=True)
    what = (f"{args.photo} {n}x{n} (scikit-image, grey as RGB{', centre crop' if args.side else ''})"
            if args.photo else f"{n}x{n} RGB (pebbles, tiled)")
    caches = "kept from the warm-up run" if args.warm else "emptied before each synthesis"
    print(f"share = detect / (synthesis + detect), of wall and of CPU time; exemplar {what}; one run each, "
          f"after a warm-up run; detector caches {caches}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"exemplar": what, "warm": args.warm, "rows": rows,
                                     "thresholds": detect.THRESHOLDS}, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
