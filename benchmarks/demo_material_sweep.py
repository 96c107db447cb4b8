"""Sweep: which method and parameters make the demo's cobbles material look right (issue 24).

Synthesizes the bundled cobbles set (``samples/material``, 128 px, tileable
Voronoi stones with dark mortar) to 256x256 tileable as one set, as
``texsynth demo``'s material section does, with each setting of ``CONFIGS``
and seeds 0-2; writes the colour and height maps side by side at 2x
(nearest neighbour) into ``--out`` (``NAME-sSEED.png``), to judge by eye:
stones whole, mortar continuous, no straight cuts. Prints a table of each
setting's wall seconds (one run, a shared machine: compare within the run)
and the flags its result raises; JSON: ``benchmarks/results/demo_material_sweep.json``.

A setting is the method, its parameters and the set's weights (``_w``; the
demo's are colour 1, height 0.5); ``cells`` is
:func:`synth.compose.cells.synthesize_cells` (whole stones), the demo's. ``_pad`` wraps the exemplar by N px on
each side (the set tiles), a trial of toroidal neighbourhoods.

Usage: ``python benchmarks/demo_material_sweep.py [--out DIR] [--seeds 0,1,2] [NAME ...]``.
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

DEMO_W = {"color": 1, "height": 0.5}
H2 = {"color": 0.5, "height": 1}
CONFIGS = {
    "pf-default": ("pixel-fast", {}),
    "pf-p4": ("pixel-fast", {"passes": 4}),
    "pf-k4": ("pixel-fast", {"candidates": 4}),
    "pf-k4p3": ("pixel-fast", {"candidates": 4, "passes": 3}),
    "pf-kap4": ("pixel-fast", {"kappa": 4.0}),
    "pf-w5": ("pixel-fast", {"window": 5}),
    "pf-w9": ("pixel-fast", {"window": 9}),
    "pf-w9k4": ("pixel-fast", {"window": 9, "candidates": 4}),
    "pf-L3": ("pixel-fast", {"levels": 3}),
    "pf-L2": ("pixel-fast", {"levels": 2}),
    "pf-h2": ("pixel-fast", {"_w": H2}),
    "pf-h2p4": ("pixel-fast", {"_w": H2, "passes": 4}),
    "pf-h2p6": ("pixel-fast", {"_w": H2, "passes": 6}),
    "pf-h2p8": ("pixel-fast", {"_w": H2, "passes": 8}),
    "pf-h0p6": ("pixel-fast", {"_w": {"color": 0, "height": 1}, "passes": 6}),
    "pf-noper": ("pixel-fast", {"period": False}),
    "pf-h2p6-noper": ("pixel-fast", {"_w": H2, "passes": 6, "period": False}),
    "pf-h4p4": ("pixel-fast", {"_w": {"color": 0.25, "height": 1}, "passes": 4}),
    "pf-h2k4p4": ("pixel-fast", {"_w": H2, "passes": 4, "candidates": 4}),
    "pf-h2p4L3": ("pixel-fast", {"_w": H2, "passes": 4, "levels": 3}),
    "pf-h2p4L3j0": ("pixel-fast", {"_w": H2, "passes": 4, "levels": 3, "jitter": 0.0}),
    "pf-h2p4L2": ("pixel-fast", {"_w": H2, "passes": 4, "levels": 2}),
    "pf-pad32": ("pixel-fast", {"_pad": 32}),
    "pf-tile2": ("pixel-fast", {"_pad": 64}),
    "gc-default": ("graphcut", {}),
    "gc-grad": ("graphcut", {"gradient_cost": True}),
    "gc-h2": ("graphcut", {"_w": H2}),
    "gc-p48sub": ("graphcut", {"patch": 48, "placement": "subpatch"}),
    "gc-p64-ov32": ("graphcut", {"patch": 64, "overlap": 32}),
    "gc-p64sub-r4": ("graphcut", {"patch": 64, "placement": "subpatch", "refine": 4}),
    "gc-p96-ov48": ("graphcut", {"patch": 96, "overlap": 48, "gradient_cost": True}),
    "gc-p128": ("graphcut", {"patch": 128}),
    "gc-p128-ov64": ("graphcut", {"patch": 128, "overlap": 64}),
    "gc-pad32": ("graphcut", {"_pad": 32}),
    "gc-pad64-p64o32": ("graphcut", {"_pad": 64, "patch": 64, "overlap": 32}),
    "q-default": ("quilting", {}),
    "q-b32o10": ("quilting", {"block": 32, "overlap": 10}),
    "q-b48o12": ("quilting", {"block": 48, "overlap": 12}),
    "q-b64o16": ("quilting", {"block": 64, "overlap": 16}),
    "q-b64o24": ("quilting", {"block": 64, "overlap": 24}),
    "q-t": ("quilting", {"exemplar_tileable": True}),
    "q-t-b48o16": ("quilting", {"exemplar_tileable": True, "block": 48, "overlap": 16}),
    "q-t-b64o24": ("quilting", {"exemplar_tileable": True, "block": 64, "overlap": 24}),
    "q-t-b64o32": ("quilting", {"exemplar_tileable": True, "block": 64, "overlap": 32}),
    "q-t-tol1": ("quilting", {"exemplar_tileable": True, "tolerance": 1.0}),
    "q-t-tol3": ("quilting", {"exemplar_tileable": True, "tolerance": 3.0}),
    "q-t-b48o16-tol1": ("quilting", {"exemplar_tileable": True, "tolerance": 1.0, "block": 48, "overlap": 16}),
    "el-w11": ("efros-leung", {"window": 11}),
    # Whole stones (synth.compose.cells): the demo's since the sixth round.
    "cells": ("cells", {}),
    "cells-c64": ("cells", {"candidates": 64}),
    "cells-m2": ("cells", {"margin": 2}),
}


def _rgb8(a) -> np.ndarray:
    a = np.asarray(a)
    a = a.astype(np.float32) / (65535 if a.dtype == np.uint16 else 255 if a.dtype == np.uint8 else 1)
    if a.ndim == 2:
        a = a[..., None]
    if a.shape[2] == 1:
        a = np.repeat(a, 3, 2)
    return (np.clip(a[..., :3], 0, 1) * 255 + 0.5).astype(np.uint8)


def run(name: str, seed: int, maps: dict, out: Path) -> dict:
    """Synthesize one setting at one seed; write its picture; return its row."""
    import synth
    from texsynth.io import write_image

    method, params = CONFIGS[name]
    params = dict(params)
    weights = params.pop("_w", DEMO_W)
    pad = params.pop("_pad", 0)
    ex = {n: np.pad(a, [(pad, pad), (pad, pad)] + [(0, 0)] * (a.ndim - 2), mode="wrap") for n, a in maps.items()}
    t = time.perf_counter()
    if method == "cells":
        from synth.compose.cells import synthesize_cells

        m = synthesize_cells(ex, (256, 256), seed=seed, weights=weights, **params)
    else:
        m = synth.synthesize_material(ex, (256, 256), method=method, seed=seed, weights=weights, tileable=True,
                                      progress=False, **params)
    wall = time.perf_counter() - t
    pic = np.concatenate([_rgb8(m.maps["color"]), np.full((256, 4, 3), 255, np.uint8), _rgb8(m.maps["height"])], 1)
    write_image(out / f"{name}-s{seed}.png", pic.repeat(2, 0).repeat(2, 1).astype(np.float32) / 255)
    return {"setting": name, "method": method, "params": CONFIGS[name][1], "seed": seed,
            "wall_s": round(wall, 2), "flags": sorted(k for k, v in m.result.flags.items() if v)}


def main(argv=None) -> int:
    from texsynth.bundled import load_material

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"settings (default all): {', '.join(CONFIGS)}")
    ap.add_argument("--out", type=Path, default=Path("/tmp/demo_material_sweep"))
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "demo_material_sweep.json")
    args = ap.parse_args(argv)
    unknown = [n for n in args.names if n not in CONFIGS]
    if unknown:
        ap.error(f"unknown settings: {', '.join(unknown)}")
    args.out.mkdir(parents=True, exist_ok=True)
    maps = {n: img for n, (img, _) in load_material().items()}
    rows = []
    print(f"{'setting':18s} {'seed':>4s} {'wall s':>7s}  flags")
    for name in args.names or list(CONFIGS):
        for seed in (int(s) for s in args.seeds.split(",")):
            r = run(name, seed, maps, args.out)
            rows.append(r)
            print(f"{name:18s} {seed:4d} {r['wall_s']:7.2f}  {','.join(r['flags']) or '-'}", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"size": 256, "tileable": True, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
