"""Render throughput (megapixels per second) of ``render.scene.render`` for each texture filter.

Scenes (1024 x 1024 output; --quick: 128 x 128), one ray per pixel, no supersampling:

* ``plane75``: the plane seen 75 degrees from its normal (grazing, strongly minified
  towards the horizon), a 512 x 512 synthesized texture repeated 8 x 8;
* ``sphere``: the default sphere view (38 degree field of view, about half of
  the pixels hit), the same texture;
* ``sphere+bump``: the same with Blinn bump mapping from the texture's luminance;
* ``sphere+normal``: the same relief as a tangent-space normal map baked from that
  luminance (``render.normal_map.from_height``), read with the scene's filter.

Mpixel/s counts output pixels (hit or not) per second of the whole render call
(ray generation, intersection with ray differentials, texture filtering, bump
mapping, shading); "hit Mpx/s" counts only pixels that hit the object. Times are
CPU times (time.process_time: steadier than wall time on a shared machine; the
wall time is recorded too), the best of --repeat runs in one process, after one
warm-up call that builds and caches the texture's mipmap / ripmap; compare
ratios, not absolute seconds.

    python benchmarks/bench_render.py [--quick] [--size N]

Writes benchmarks/results/render.json and prints a table.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_filtering import synthesized_texture  # noqa: E402
from render.intersect import cast  # noqa: E402
from render.normal_map import from_height  # noqa: E402
from render.scene import View, default_view, render  # noqa: E402

FILTERS = ("nearest", "bilinear", "mipmap", "ripmap")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes for a smoke run")
    ap.add_argument("--size", type=int, default=None, help="output side in pixels (default: 1024; quick: 128)")
    ap.add_argument("--repeat", type=int, default=None, help="timing repeats (default: 2; quick: 1)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results" / "render.json"))
    args = ap.parse_args(argv)
    size = args.size or (128 if args.quick else 1024)
    repeat = args.repeat or (1 if args.quick else 2)
    tex, tex_desc = synthesized_texture(128 if args.quick else 512)

    scenes = {
        "plane75": dict(shape="plane", view=View(azimuth=-90.0, elevation=15.0, distance=2.0, fov=40.0),
                        repeat=(8, 8)),
        "sphere": dict(shape="sphere", view=default_view("sphere")),
        "sphere+bump": dict(shape="sphere", view=default_view("sphere"), bump=tex, bump_scale=0.02),
        # extent (pi, pi): |P_u|, |P_v| per repeat of the sphere's default 2 x 1 repeats, at the equator.
        "sphere+normal": dict(shape="sphere", view=default_view("sphere"),
                              normal_map=from_height(tex, scale=0.02, extent=(np.pi, np.pi))),
    }
    results = {}
    for name, kw in scenes.items():
        cam = kw["view"].camera(kw["shape"], (size, size))
        hit_fraction = float(cast(cam, kw["shape"]).mask.mean())
        results[name] = {"hit_fraction": hit_fraction}
        for f in FILTERS:
            render(tex, size=(16, 16), filter=f, **kw)  # warm-up: builds and caches the pyramid
            best = wall = np.inf
            for _ in range(repeat):
                t0, w0 = time.process_time(), time.perf_counter()
                render(tex, size=(size, size), filter=f, **kw)
                best = min(best, time.process_time() - t0)
                wall = min(wall, time.perf_counter() - w0)
            mpix = size * size / 1e6
            results[name][f] = {"time_s": best, "wall_s": wall, "mpix_per_s": mpix / best,
                                "hit_mpix_per_s": mpix * hit_fraction / best}

    print(f"render throughput, {size}x{size}, texture {tex_desc}")
    head = f"{'scene':>13} {'hit %':>6} | " + " | ".join(f"{f:>17}" for f in FILTERS)
    print(head)
    print(f"{'':>13} {'':>6} | " + " | ".join(f"{'Mpx/s (hit Mpx/s)':>17}" for _ in FILTERS))
    print("-" * len(head))
    for name, r in results.items():
        print(f"{name:>13} {100 * r['hit_fraction']:6.1f} | " + " | ".join(
            f"{r[f]['mpix_per_s']:8.2f} ({r[f]['hit_mpix_per_s']:6.2f})" for f in FILTERS))
    for name, r in results.items():
        base = r["bilinear"]["time_s"]
        print(f"{name:>13} time relative to bilinear: " + ", ".join(
            f"{f} {r[f]['time_s'] / base:.2f}" for f in FILTERS))

    b, n = results["sphere+bump"], results["sphere+normal"]
    print(f"{'':>13} normal map / bump time: " + ", ".join(
        f"{f} {n[f]['time_s'] / b[f]['time_s']:.2f}" for f in FILTERS))

    payload = {"config": {"size": size, "timing_repeats": repeat, "quick": args.quick, "texture": tex_desc,
                          "supersample": 1, "timer": "time.process_time (CPU s), best of timing_repeats; wall_s too",
                          "python": platform.python_version(), "machine": platform.machine()},
               "results": results}
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(payload, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
