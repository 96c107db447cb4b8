"""Benchmark of graph-cut textures against the Rust ``texture-synthesis`` CLI.

Measures, in one run (ratios, not absolute seconds, are the point):

1. Peer comparison: a 128x128 exemplar (``nops``) to 512x512 with entire-patch
   matching and refinement (our defaults) against ``texture-synthesis`` 0.8.3
   with default settings; the ratio is peer wall time / our median wall time.
2. Scaling: wall and CPU time per output pixel at 256, 512, 1024, 2048, each
   size in its own subprocess (best of 5, 3, 1, 1 runs), which also reports
   its peak resident memory
   (``ru_maxrss``, the whole process: interpreter, libraries and data); with
   ``--trace-memory`` the 2048 run is repeated under ``tracemalloc`` for the
   peak of traced (NumPy) allocations.
3. Quality on structured exemplars (brick, parque1, burlap, bluesquares, nops;
   exemplars with a side below 128 are upscaled bicubically so their short side
   is 128, as the table says): patch coherence (``synth.metrics``: mean RMS
   distance per pixel-channel from each output 7x7 patch to its nearest
   exemplar patch) for ours and the peer, and our seam visibility ratio
   (``synth.metrics.seam_visibility``: mean Kwatra seam cost M per seam edge
   divided by the same M for a one-pixel slip of the exemplar, i.e. about twice
   the exemplar's mean neighbour difference; 1 = a seam is as visible as an
   ordinary step inside the texture).
4. docs/graphcut_placements.png: the three placement strategies side by side.

5. ``--small`` (alone): the default patch on small exemplars, the bundled 96 px
   pebbles and ../shared/textures of 82-156 px, each to twice its side, seeds 0
   and 1: the whole exemplar (the size rule ``WHOLE_MIN_SIDE`` switched off)
   against a fixed patch of half the side (what the default picks under
   ``WHOLE_MIN_SIDE``), with ``blend="auto"``: the cut's seam ratio, the
   detectors' seam ratio (judged on the image along the cut), the repeated
   share, the blended share (``source = -1``), patch coherence and the flags.
   Writes ``benchmarks/results/graphcut_small.json``.

Usage: ``python benchmarks/bench_graphcut.py [--quick] [--peer PATH] [--small]``. Writes
``benchmarks/results/graphcut.json``.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED = ROOT.parent / "shared" / "textures"
STRUCTURED = ["brick", "parque1", "burlap", "bluesquares", "nops"]


from texsynth.io import read_rgb  # noqa: E402
from texsynth.io import write_image as write_rgb  # noqa: E402
from texsynth.peer import find_peer, run_peer  # noqa: E402


def load_exemplar(name: str, min_side: int = 128):
    """The named texture, upscaled (bicubic) so its short side is >= min_side."""
    img = read_rgb(SHARED / f"{name}.png")
    h, w = img.shape[:2]
    scale = 1.0
    if min(h, w) < min_side:
        scale = min_side / min(h, w)
        img = cv2.resize(img, (round(w * scale), round(h * scale)), interpolation=cv2.INTER_CUBIC)
        img = np.clip(img, 0, 1).astype(np.float32)
    return np.ascontiguousarray(img), (h, w), scale


def _children_cpu() -> float:
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def timed_peer(peer: str, ex: np.ndarray, size: int):
    """The peer (texsynth.peer) with default settings; (wall s, CPU s over all its threads, image)."""
    c0 = _children_cpu()
    res = run_peer(ex, (size, size), binary=peer)
    return res.elapsed, _children_cpu() - c0, res.image


def log(msg: str) -> None:
    print(f"[bench_graphcut {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


# --------------------------------------------------------------- subprocess
def worker(npy: str, size: int, trace: bool) -> None:
    import resource
    import tracemalloc

    from synth import graphcut

    ex = np.load(npy)
    graphcut(ex, 128, refine=1)  # warm-up: imports, cv2 DFT and maxflow initialisation
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if trace:
        tracemalloc.start()
    # Best of several runs for the small sizes: the machine is shared, and the
    # minimum is the least disturbed measurement.
    repeats = 1 if trace else max(1, min(5, round(3 * 512 * 512 / size ** 2)))
    walls, cpus = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        r = graphcut(ex, size)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    out = {
        "size": size,
        "wall_s": min(walls),
        "cpu_s": min(cpus),
        "runs": repeats,
        "patches": r.diagnostics["patches"],
        "refine_passes": r.diagnostics["refine_passes"],
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "baseline_rss_mb": base,
    }
    if trace:
        out["traced_peak_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    print(json.dumps(out))


def in_subprocess(npy: Path, size: int, trace: bool = False) -> dict:
    cmd = [sys.executable, __file__, "--worker", str(npy), str(size)] + (["--trace"] if trace else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------ sections
def peer_comparison(peer, ex, size, tmp, repeats):
    from synth import graphcut

    graphcut(ex, 128, refine=1)
    ours, ours_cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        res = graphcut(ex, size, placement="entire", refine=2)
        ours.append(time.perf_counter() - t)
        ours_cpu.append(time.process_time() - c)
    row = {
        "exemplar": "nops 128x128",
        "size": size,
        "ours_wall_s": ours,
        "ours_median_s": statistics.median(ours),
        "ours_cpu_s": ours_cpu,
        "ours_cpu_median_s": statistics.median(ours_cpu),
        "ours_refine_passes": res.diagnostics["refine_passes"],
    }
    if peer:
        dt, cpu, _ = timed_peer(peer, ex, size)
        row["peer_wall_s"] = dt
        row["peer_cpu_s"] = cpu
        row["speedup"] = dt / row["ours_median_s"]
        row["speedup_cpu"] = cpu / row["ours_cpu_median_s"]
    return row


def scaling(ex, sizes, tmp, trace_size):
    npy = tmp / "ex.npy"
    np.save(npy, ex)
    rows = []
    for s in sizes:
        log(f"scaling {s}x{s}")
        rows.append(in_subprocess(npy, s))
    for r in rows:
        r["wall_us_per_px"] = r["wall_s"] / r["size"] ** 2 * 1e6
        r["cpu_us_per_px"] = r["cpu_s"] / r["size"] ** 2 * 1e6
    out = {"rows": rows, "peak_rss_mb_largest": rows[-1]["maxrss_mb"]}
    for key in ("wall_us_per_px", "cpu_us_per_px"):
        v = [r[key] for r in rows]
        out[f"{key}_spread"] = max(v) / min(v)
    if trace_size:
        log(f"tracemalloc run {trace_size}x{trace_size}")
        out["traced"] = in_subprocess(npy, trace_size, trace=True)
    return out


def quality(peer, names, size, tmp):
    from synth import graphcut
    from synth.metrics import patch_coherence, seam_visibility

    rows = []
    for name in names:
        log(f"quality {name}")
        ex, orig, scale = load_exemplar(name)
        res = graphcut(ex, size)
        row = {
            "exemplar": name,
            "original_hw": list(orig),
            "used_hw": list(ex.shape[:2]),
            "upscaled": scale > 1,
            "ours_coherence": patch_coherence(res.image, ex)["mean"],
            "ours_seam_ratio": seam_visibility(res.source, ex)["ratio"],
            "ours_mean_seam_cost": seam_visibility(res.source, ex)["mean_seam_cost"],
            "ours_s": res.elapsed,
        }
        if peer:
            dt, _, img = timed_peer(peer, ex, size)
            row["peer_coherence"] = patch_coherence(img, ex)["mean"]
            row["peer_s"] = dt
        rows.append(row)
    return rows


SMALL = ["pebbles", "brick", "burlap", "bark", "ground1", "rain", "crinklepaper", "nops", "walnut",
         "cracked", "stone33"]


def small_exemplars(names=SMALL, seeds=(0, 1)):
    """Whole exemplar against a half-side patch on small exemplars (item 5)."""
    import synth.methods.graphcut.core as gc
    from synth.metrics import patch_coherence
    from texsynth.bundled import load_sample

    rows = []
    for name in names:
        if name == "pebbles":
            ex = load_sample("pebbles")
        elif (SHARED / f"{name}.png").is_file():
            ex = read_rgb(SHARED / f"{name}.png")
        else:
            continue
        h, w = ex.shape[:2]
        size = 2 * max(h, w)
        for variant in ("whole", "half"):
            for seed in seeds:
                saved = gc.WHOLE_MIN_SIDE
                gc.WHOLE_MIN_SIDE = 0 if variant == "whole" else 10**9
                try:
                    t0 = time.perf_counter()
                    r = gc.graphcut(ex, size, seed=seed)
                    el = time.perf_counter() - t0
                finally:
                    gc.WHOLE_MIN_SIDE = saved
                fs = r.diagnostics["failure_scores"]
                rows.append({
                    "exemplar": name, "hw": [h, w], "size": size, "variant": variant, "seed": seed,
                    "patch": r.params["patch"], "cut_seam_ratio": r.diagnostics.get("cut_seam_ratio"),
                    "seam_ratio": fs["seam_ratio"], "repeated_share": fs["repeated_share"],
                    "blended_share": float((r.source[..., 0] < 0).mean()),
                    "coherence": patch_coherence(r.image, ex)["mean"],
                    "flags": [k for k, v in r.flags.items() if v], "time_s": el,
                })
                q = rows[-1]
                cut = "-" if q["cut_seam_ratio"] is None else f"{q['cut_seam_ratio']:.2f}"
                log(f"{name:12s} {h:3d}x{w:<3d} -> {size} {variant:5s} s{seed} cut {cut} seam "
                    f"{q['seam_ratio']:.2f} rep {q['repeated_share']:.2f} blended {q['blended_share']:.2f} "
                    f"coh {q['coherence']:.4f} flags {','.join(q['flags']) or '-'}")
    return rows


def print_small(rows):
    print("\n5. Small exemplars to twice their side, seeds 0-1 (mean over seeds; flags: runs raising each)")
    print(f"   {'exemplar':<12} {'variant':<6} {'cut seam':>8} {'seam':>5} {'blended':>7} {'coherence':>9}  flags")
    for name in dict.fromkeys(r["exemplar"] for r in rows):
        for variant in ("whole", "half"):
            g = [r for r in rows if r["exemplar"] == name and r["variant"] == variant]
            cut = [r["cut_seam_ratio"] for r in g if r["cut_seam_ratio"] is not None]
            flags: dict = {}
            for r in g:
                for f in r["flags"]:
                    flags[f] = flags.get(f, 0) + 1
            print(f"   {name:<12} {variant:<6} {statistics.mean(cut) if cut else float('nan'):>8.2f} "
                  f"{statistics.mean(r['seam_ratio'] for r in g):>5.2f} "
                  f"{statistics.mean(r['blended_share'] for r in g):>7.2f} "
                  f"{statistics.mean(r['coherence'] for r in g):>9.4f}  "
                  + (", ".join(f"{k} {v}/{len(g)}" for k, v in flags.items()) or "-"))


def placements_figure(path: Path, size: int):
    from synth import graphcut

    ex, _, _ = load_exemplar("brick")
    panels, info = [], {}
    for pl in ("random", "entire", "subpatch"):
        r = graphcut(ex, size, placement=pl, seed=1)
        panels.append((pl, r.image))
        info[pl] = {"mean_seam_cost": r.diagnostics["mean_seam_cost"],
                    "patches": r.diagnostics["patches"]}
    pad = np.ones((size, size, 3), np.float32)
    sub = ex[:size, :size]
    pad[:sub.shape[0], :sub.shape[1]] = sub
    panels.insert(0, ("exemplar (brick, 96->128)", pad))
    gap = np.ones((size + 28, 8, 3), np.float32)
    cols = []
    for title, img in panels:
        head = np.ones((28, size, 3), np.float32)
        u8 = (head * 255).astype(np.uint8)
        cv2.putText(u8, title, (4, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        cols += [np.concatenate([u8.astype(np.float32) / 255, img], 0), gap]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_rgb(path, np.concatenate(cols[:-1], 1))
    return info


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes for a smoke run (default: %(default)s)")
    ap.add_argument("--peer", default=None, help="path of the texture-synthesis CLI (default: search PATH and ~/.cargo/bin)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "graphcut.json"),
                    help="JSON output (default: %(default)s)")
    ap.add_argument("--trace-memory", action="store_true",
                    help="repeat the largest size under tracemalloc (default: %(default)s)")
    ap.add_argument("--small", action="store_true",
                    help="only item 5, the default patch on small exemplars (default: %(default)s)")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--trace", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker[0], int(args.worker[1]), args.trace)
        return 0

    if args.small:
        t0 = time.perf_counter()
        rows = small_exemplars(SMALL[:2] if args.quick else SMALL, (0,) if args.quick else (0, 1))
        print_small(rows)
        out = ROOT / "benchmarks" / "results" / ("graphcut_small_quick.json" if args.quick else "graphcut_small.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"rows": rows, "cpu_count": os.cpu_count(),
                                   "total_s": time.perf_counter() - t0}, indent=2))
        print(f"wrote {out}")
        return 0
    peer = find_peer(args.peer)
    if args.quick:
        cmp_size, sizes, trace_size, names, qsize, fig, repeats = 128, [64, 128], None, ["brick", "nops"], 96, 96, 1
    else:
        cmp_size, sizes, trace_size, names, qsize, fig, repeats = 512, [256, 512, 1024, 2048], 2048, STRUCTURED, 256, 256, 3
        trace_size = trace_size if args.trace_memory else None
    t0 = time.perf_counter()
    ex, _, _ = load_exemplar("nops")
    ex = np.ascontiguousarray(ex[:128, :128])
    results = {"quick": args.quick, "peer": peer or "absent (peer columns skipped)",
               "cpu_count": os.cpu_count(), "loadavg_start": list(os.getloadavg())}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        log("peer comparison")
        results["peer_comparison"] = peer_comparison(peer, ex, cmp_size, tmp, repeats)
        results["scaling"] = scaling(ex, sizes, tmp, trace_size)
        results["quality"] = quality(peer, names, qsize, tmp)
    fig_path = (ROOT / "benchmarks" / "results" / "graphcut_placements_quick.png" if args.quick
                else ROOT / "docs" / "graphcut_placements.png")
    results["placements"] = placements_figure(fig_path, fig)
    results["placements_figure"] = str(fig_path.relative_to(ROOT))
    results["loadavg_end"] = list(os.getloadavg())
    results["total_s"] = time.perf_counter() - t0

    pc = results["peer_comparison"]
    print(f"\nGraph-cut benchmark ({'quick' if args.quick else 'full'}; peer: {results['peer']})")
    print(f"\n1. nops 128x128 -> {cmp_size}x{cmp_size}, entire-patch matching + refinement")
    print(f"   ours median {pc['ours_median_s']:.2f} s of {[round(x, 2) for x in pc['ours_wall_s']]}", end="")
    if "peer_wall_s" in pc:
        print(f"; peer {pc['peer_wall_s']:.2f} s; speed-up x{pc['speedup']:.1f} (wall)")
        print(f"   CPU time (all threads): ours {pc['ours_cpu_median_s']:.2f} s, peer {pc['peer_cpu_s']:.2f} s; "
              f"ratio x{pc['speedup_cpu']:.1f}")
    else:
        print("; peer absent: no ratio")
    sc = results["scaling"]
    print("\n2. Scaling (each size in its own process)")
    print(f"   {'size':>6} {'wall s':>8} {'cpu s':>8} {'wall us/px':>11} {'cpu us/px':>10} {'maxrss MB':>10} {'patches':>8}")
    for r in sc["rows"]:
        print(f"   {r['size']:>6} {r['wall_s']:>8.2f} {r['cpu_s']:>8.2f} {r['wall_us_per_px']:>11.2f} "
              f"{r['cpu_us_per_px']:>10.2f} {r['maxrss_mb']:>10.0f} {r['patches']:>8}")
    print(f"   spread (max/min per pixel): wall x{sc['wall_us_per_px_spread']:.2f}, cpu x{sc['cpu_us_per_px_spread']:.2f}")
    big = sc["rows"][-1]
    print(f"   peak memory at {big['size']}x{big['size']}: {big['maxrss_mb']:.0f} MB RSS "
          f"(process baseline {big['baseline_rss_mb']:.0f} MB; limit 2048 MB)")
    if "traced" in sc:
        t = sc["traced"]
        print(f"   {t['size']}x{t['size']}: peak RSS {t['maxrss_mb']:.0f} MB (process baseline "
              f"{t['baseline_rss_mb']:.0f} MB), tracemalloc peak {t['traced_peak_mb']:.0f} MB")
    print(f"\n3. Quality at {qsize}x{qsize} (patch coherence: mean RMS distance of output 7x7 patches "
          "to the nearest exemplar patch; seam ratio: mean seam M / exemplar one-pixel-slip M)")
    print(f"   {'exemplar':<12} {'used size':>10} {'ours coh':>9} {'peer coh':>9} {'seam ratio':>10}")
    for r in results["quality"]:
        size = "x".join(map(str, r["used_hw"])) + ("*" if r["upscaled"] else "")
        peer_c = f"{r['peer_coherence']:.4f}" if "peer_coherence" in r else "-"
        print(f"   {r['exemplar']:<12} {size:>10} {r['ours_coherence']:>9.4f} {peer_c:>9} {r['ours_seam_ratio']:>10.2f}")
    print("   * upscaled bicubically from the original (short side to 128)")
    print(f"\n4. Placements figure: {results['placements_figure']}  "
          + ", ".join(f"{k}: mean seam {v['mean_seam_cost']:.3f}" for k, v in results["placements"].items()))
    print(f"\nTotal {results['total_s']:.0f} s; load average {results['loadavg_start'][0]:.1f} -> {results['loadavg_end'][0]:.1f}")

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
