"""Graph cut from 1024 px exemplars (issue 24): quality, exemplar coverage and CPU time per variant.

Variants of the whole-exemplar default, each run in a fresh subprocess:

* ``uncapped``: the margin and refinement caps raised to a 1024 px exemplar's
  own sizes (``WHOLE_MAX_MARGIN`` 170, ``REFINE_MAX_SIDE`` 681) and no spread:
  the fourth round's bytes;
* ``capped``: the caps (85 / 342), no spread: the fifth round's bytes;
* ``default``: this checkout's default (the caps, copies spread over the
  exemplar: ``synth.methods.graphcut.wholepatch.SPREAD_MIN_SIDE``, ``REUSE_SLACK``);
* ``slackX``: the default with ``REUSE_SLACK = X`` (``slack1.5``).

For every exemplar, output side (tileable) and seed it records the process CPU
seconds of the synthesis, the seam cost, the exemplar coverage of the
provenance (share of exemplar pixels copied at least once; share of its 64 px
cells never copied), and patch coherence and completeness
(:mod:`synth.metrics`, lower is better) at full resolution and at 1/4, as
``bench_production.py`` computes them (coherence at 8192 queries, as the fifth
round's three-seed table). Exemplars: the ../shared/materials colour maps
upscaled to 1024 px (``concrete1024u``: the 512 px map 2x, Lanczos; stone_wall
and bark are 256 px maps, 4x); rows whose map is absent are skipped.

Usage: ``python benchmarks/bench_graphcut_large.py [--cases concrete1024u] [--size 1024]
[--seeds 1,2,3] [--variants uncapped,capped,default] [--out NAME]``. Prints the table
(means over the seeds, with each variant's ratio to ``uncapped``) and writes
``benchmarks/results/graphcut_large.json``.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
OUT = ROOT / "benchmarks" / "results"
VARIANTS = ("uncapped", "capped", "default")
METRICS = ("coherence_full", "completeness_full", "coherence_quarter", "completeness_quarter")


def exemplar(name: str) -> np.ndarray:
    """``<material>1024u``: the material's colour map upscaled to 1024 px (Lanczos)."""
    import bench_production as bp

    if name.startswith("concrete"):
        return bp.exemplar(name)
    import cv2

    from texsynth.io import read_rgb

    img = read_rgb(bp.MATERIALS / name[:-5] / "color.png")
    return np.ascontiguousarray(np.clip(cv2.resize(img, (1024, 1024), interpolation=cv2.INTER_LANCZOS4), 0, 1))


def available(name: str) -> bool:
    import bench_production as bp

    return (bp.MATERIALS / name[:-5] / "color.png").is_file()


def worker(spec: dict) -> dict:
    import warnings

    warnings.simplefilter("ignore")
    import bench_production as bp
    import synth
    import synth.methods.graphcut.core as gc

    if spec["variant"] in ("uncapped", "capped"):
        gc.SPREAD_MIN_SIDE = 1 << 30
    if spec["variant"] == "uncapped":
        gc.WHOLE_MAX_MARGIN, gc.REFINE_MAX_SIDE = 170, 681
    if spec["variant"].startswith("slack"):  # slack1.5: the default with REUSE_SLACK = 1.5
        import synth.methods.graphcut.wholepatch as wp

        wp.REUSE_SLACK = float(spec["variant"][5:])
    bp.COHERENCE_QUERIES = 8192
    ex = exemplar(spec["exemplar"])
    t = time.process_time()
    r = synth.graphcut(ex, spec["size"], seed=spec["seed"], tileable=True)
    cpu = time.process_time() - t
    src = np.asarray(r.source).reshape(-1, 2)
    h, w = ex.shape[:2]
    keep = src[:, 0] >= 0
    used = np.bincount(src[keep, 0].astype(np.int64) * w + src[keep, 1], minlength=h * w).reshape(h, w)
    cells = used[:h // 64 * 64, :w // 64 * 64].reshape(h // 64, 64, w // 64, 64).sum((1, 3))
    img = np.asarray(r.image)
    import hashlib

    return {**spec, "cpu_s": cpu, "seam_cost": float(np.asarray(r.seam_cost).sum(dtype=np.float64)),
            "coverage": float((used > 0).mean()), "cells_unused": float((cells == 0).mean()),
            "fill_patches": r.diagnostics["fill_patches"], "refine_patches": r.diagnostics["refine_patches"],
            "hash": hashlib.sha1(img.tobytes() + np.asarray(r.source).tobytes()).hexdigest()[:16],
            "flags": sorted(k for k, v in r.flags.items() if v), **bp.quality(img, ex, True)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--cases", default="concrete1024u", help="comma-separated <material>1024u exemplars")
    ap.add_argument("--size", type=int, default=1024, help="output side (tileable)")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--variants", default=",".join(VARIANTS), help=f"of {', '.join(VARIANTS)}")
    ap.add_argument("--jobs", type=int, default=2, help="subprocesses at once")
    ap.add_argument("--out", default="graphcut_large.json", help="JSON name under benchmarks/results/")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(worker(json.loads(a.worker))))
        return
    specs = [{"exemplar": c, "size": a.size, "seed": int(s), "variant": v}
             for c in a.cases.split(",") if available(c)
             for s in a.seeds.split(",") for v in a.variants.split(",")]
    rows, running = [], []
    while specs or running:
        while specs and len(running) < a.jobs:
            spec = specs.pop(0)
            running.append(subprocess.Popen([sys.executable, __file__, "--worker", json.dumps(spec)],
                                            stdout=subprocess.PIPE, text=True))
        p = running.pop(0)
        out, _ = p.communicate()
        rows.append(json.loads(out.strip().splitlines()[-1]))
        print(json.dumps(rows[-1]), flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / a.out).write_text(json.dumps(rows, indent=1))
    cols = ("cpu_s", "seam_cost", "coverage", "cells_unused") + METRICS
    print(f"\n{'exemplar':14} {'variant':9} " + " ".join(f"{c:>20}" for c in cols))
    for c in a.cases.split(","):
        base = [r for r in rows if r["exemplar"] == c and r["variant"] == "uncapped"]
        for v in a.variants.split(","):
            sel = [r for r in rows if r["exemplar"] == c and r["variant"] == v]
            if not sel:
                continue
            cells = []
            for k in cols:
                m = float(np.mean([r[k] for r in sel]))
                b = float(np.mean([r[k] for r in base])) if base else None
                cells.append(f"{m:.5g}" + (f" ({m / b:.2f}x)" if b else ""))
            print(f"{c:14} {v:9} " + " ".join(f"{x:>20}" for x in cells))


if __name__ == "__main__":
    main()
