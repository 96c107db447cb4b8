"""Issue 24's regular structure: brick courses kept by quilting and pixel-fast, before and after, in one run.

For each regular exemplar (one with a lattice, :func:`synth.steps.period.find_lattice`:
../shared/materials ``brick_red``, ``brick_dark``, ``brick_green`` (512 px) and
``stone_blocks``, ``stone_wall`` (256 px) colour maps, and ``concrete_stained``'s stripes (512 px))
to 2048 tileable, each method
with ``period=True`` (the default) and ``period=False`` (``-noperiod``: blocks or
candidates at any offset, the former bytes):

* the share of cut edges whose two copies are out of the exemplar's phase
  (:func:`synth.steps.period.phase_jogs`; 0: every course aligned) and the
  share of the area in the most common copy's phase;
* the staircase ratio (:mod:`synth.detect.staircases`) and the structure
  ratio (:mod:`synth.detect.structure`, from the run's own failure scores);
* patch coherence and completeness (:mod:`synth.metrics`) at full resolution,
  on the ``--crop`` px crop across the wrap corner (1024 as in
  ``benchmarks/bench_production.py``; 512 is 4x cheaper), and at 1/4 (the whole
  output and the exemplar area-downscaled);
* wall and CPU time (ratios within this run only: the machine is shared).

Irregular exemplars (scikit-image's gravel and grass photos, bench_pixel_fast's
smoke image; 256 px to 512) check that ``period`` changes nothing there: the
``same bytes`` column compares the image and provenance hashes of the two runs.

The small diamond plates (``SMALL``) show the block size against the period.

Usage: ``python benchmarks/bench_period.py [--quick] [--methods quilting,pixel-fast,graphcut]
[--cases brick_red512c,...] [--size N] [--crop N] [--out NAME]``. ``--quick``: brick_red's 256 px crop to 768 tileable.
Prints the table and writes ``benchmarks/results/period.json`` (``period_quick.json``);
1:1 crops across the wrap corner land in ``benchmarks/results/period/`` to look at.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_production import alignment, available, exemplar, quarter  # noqa: E402

OUT = ROOT / "benchmarks" / "results"
REGULAR = [("brick_red512c", 2048), ("stone_blocks256c", 2048), ("brick_dark512c", 2048),
           ("stone_wall256c", 2048), ("brick_green512c", 2048), ("concrete_stained512c", 2048)]
IRREGULAR = [("gravel256", 512), ("grass256", 512), ("smoke256", 512)]
QUICK = [("brick_red256c", 768), ("gravel256", 512)]
#: Small regular exemplars (benchmarks/stability.py's diamond plate: 12 px cells, and 8 px cells at 32 px),
#: to 240 tileable (a multiple of both periods: no jog at the wrap); quilting also with its former default
#: block 32 (``quilting-b32``), whose positions cannot keep the diamond lattice everywhere.
SMALL = [("diamond48", 240), ("plate32", 240)]


def load(name: str) -> np.ndarray:
    if name.startswith(("diamond", "plate")):
        from stability import diamond_plate

        return diamond_plate(int(name.removeprefix("diamond").removeprefix("plate")), 12 if name.startswith("diamond") else 8)
    if name.startswith("smoke"):
        from bench_pixel_fast import smoke_image

        return np.ascontiguousarray(smoke_image(int(name[5:])))
    return exemplar(name)


def quality(img, ex, crop: int) -> dict:
    """Patch coherence and completeness of a tileable output: full resolution on the
    ``crop`` px crop across its wrap corner, and the whole at 1/4."""
    from synth.metrics import patch_coherence, patch_completeness

    full = np.roll(img, (crop // 2, crop // 2), axis=(0, 1))[:crop, :crop]  # the wrap corner at its centre
    q = {}
    for tag, (a, b, t) in (("full", (full, ex, False)), ("quarter", (quarter(img), quarter(ex), True))):
        q[f"coherence_{tag}"] = float(patch_coherence(a, b, tileable=t)["mean"])
        q[f"completeness_{tag}"] = float(patch_completeness(a, b, tileable=t)["mean"])
    return q


def run(method: str, name: str, size: int, period: bool, views: bool, crop: int = 1024,
        block: int | None = None) -> dict:
    import synth

    fn = {"graphcut": synth.graphcut, "quilting": synth.quilt, "pixel-fast": synth.pixel_fast}[method]
    ex = load(name)
    t, c = time.perf_counter(), time.process_time()
    r = fn(ex, size, seed=1, tileable=True, period=period, **({} if block is None else {"block": block}))
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    img = np.asarray(r.image)
    tag = f"{method}{'' if block is None else f'-b{block}'}{'' if period else '-noperiod'}"
    row = {"exemplar": name, "size": size, "method": tag, "wall_s": wall, "cpu_s": cpu,
           "lattice": r.diagnostics.get("lattice"),
           "hash": hashlib.sha1(img.tobytes() + np.asarray(r.source).tobytes()).hexdigest()[:16],
           "flags": sorted(k for k, v in r.flags.items() if v),
           "structure_ratio": float(r.diagnostics.get("failure_scores", {}).get("structure_ratio", float("nan")))}
    if views:
        from texsynth.io import write_image

        d = OUT / "period"
        d.mkdir(parents=True, exist_ok=True)
        img3 = img if img.ndim == 3 else img[..., None]
        write_image(d / f"{tag}_{name}_{size}t_crop.png",
                    np.clip(np.roll(img3, (256, 256), axis=(0, 1))[:512, :512], 0, 1).astype(np.float32))
        row.update(quality(img, ex, min(crop, size)), **alignment(img, ex, True, r.source))
    return row


def table(rows: list[dict]) -> str:
    lines = ["| case | method | out of phase | area in phase | staircase | structure | coherence full | "
             "completeness full | coherence 1/4 | completeness 1/4 | wall s | CPU s | flags |",
             "|---" * 13 + "|"]
    for r in rows:
        if "coherence_full" not in r:
            continue
        f = (lambda k, p=3: f"{r[k]:.{p}f}" if k in r else "-")  # noqa: E731
        lines.append(f"| {r['exemplar']} -> {r['size']}t | {r['method']} | {f('jog_share')} | "
                     f"{f('in_phase_area')} | {f('staircase_ratio', 2)} | {f('structure_ratio', 2)} | "
                     f"{f('coherence_full', 4)} | {f('completeness_full', 4)} | {f('coherence_quarter', 4)} | "
                     f"{f('completeness_quarter', 4)} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
                     f"{', '.join(r['flags']) or '-'} |")
    same = [r for r in rows if "coherence_full" not in r]
    if same:
        lines += ["", "| irregular exemplar | method | lattice | same bytes with period=False | wall s on / off |",
                  "|---|---|---|---|---|"]
        for r in same:
            if r["method"].endswith("-noperiod"):
                continue
            off = next(o for o in rows if o["exemplar"] == r["exemplar"] and o["method"] == r["method"] + "-noperiod")
            lines.append(f"| {r['exemplar']} -> {r['size']}t | {r['method']} | {r['lattice']} | "
                         f"{'yes' if r['hash'] == off['hash'] else 'NO'} | {r['wall_s']:.1f} / {off['wall_s']:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="brick_red 256 -> 768 tileable and gravel 256 -> 512")
    ap.add_argument("--methods", default="quilting,pixel-fast", help="of quilting, pixel-fast, graphcut")
    ap.add_argument("--cases", default=None, help="comma-separated exemplar names to keep")
    ap.add_argument("--size", type=int, default=None, help="output side of the regular cases (default 2048)")
    ap.add_argument("--crop", type=int, default=1024, help="side of the full-resolution metrics' crop")
    ap.add_argument("--out", default=None, help="JSON name under benchmarks/results/ (default period[_quick].json)")
    a = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    import synth

    synth.pixel_fast(load("gravel256")[:64, :64], 96, seed=0)  # warm-up: imports, thread pool
    synth.quilt(load("gravel256")[:64, :64], 96, seed=0)
    cases = [(c, a.size or s, True) for c, s in (QUICK[:1] if a.quick else REGULAR)]
    cases += [] if a.quick else [(c, s, True) for c, s in SMALL]
    cases += [(c, s, False) for c, s in (QUICK[1:] if a.quick else IRREGULAR)]
    cases = [c for c in cases if available(c[0]) and (a.cases is None or c[0] in a.cases.split(","))]
    rows = []
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / (a.out or ("period_quick.json" if a.quick else "period.json"))
    for name, size, regular in cases:
        for method in a.methods.split(","):
            for period in (True, False):
                if method == "graphcut" and not period and regular:
                    continue  # graph cut's before/after is bench_production's
                rows.append(run(method, name, size, period, views=regular, crop=a.crop))
                if method == "quilting" and period and name in dict(SMALL):
                    rows.append(run(method, name, size, period, views=regular, crop=a.crop, block=32))
                r = rows[-1]
                print(f"{name} {r['method']}: {r['wall_s']:.1f} s, out of phase "
                      f"{r.get('jog_share', float('nan')):.3f}", file=sys.stderr, flush=True)
                path.write_text(json.dumps(rows, indent=1))  # after each run: a long run keeps its rows
    print(table(rows))
    print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
