"""Benchmark: the cost of synthesizing a whole material set over colour alone.

For each 256x256 material of ``../shared/materials`` with colour, normal and
height (Nexuiz sets, GPL: benchmark use only), synthesizes 256 -> 1024x1024
with graph cut (defaults, seed 0), in one process, each case once (the machine
is shared; ratios measured in the same run are the point, not seconds):

* ``colour``: ``synth.graphcut`` on the colour map alone (the baseline);
* ``set``: ``synth.synthesize_material`` with the three maps, colour weight
  only (the default): the same cut, plus reading the two other maps through
  the provenance;
* ``set-weighted``: the three maps weighted 1 : 0.5 : 0.5 (a 7-channel stack),
  so normals and height enter matching and cuts.

Printed: CPU seconds of the process (wall seconds are in the JSON; on a
machine shared by several users they are mostly waiting), the ratio to
``colour``, the CPU time of the step a set adds when the cut is shared
(``apply_provenance`` of normal and height), and a check that ``set``'s colour
map is byte-identical to ``colour`` (same cut). JSON:
``benchmarks/results/material.json``.

Usage: ``python benchmarks/bench_material.py [--materials DIR] [--size N] [--sets a,b]``.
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
DEFAULT_MATERIALS = ROOT.parent / "shared" / "materials"


def timed(fn):
    """(result, wall seconds, CPU seconds of this process)."""
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t, time.process_time() - c


def main(argv=None) -> int:
    import synth
    from texsynth.io import read_image

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--materials", type=Path, default=DEFAULT_MATERIALS)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--sets", default="stone_wall,bark")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "material.json")
    args = ap.parse_args(argv)
    if not args.materials.is_dir():
        print(f"skipped: {args.materials} not found (pass --materials DIR)")
        return 0
    size = (args.size, args.size)
    weights = {"color": 1, "normal": 0.5, "height": 0.5}
    rows = []
    for name in args.sets.split(","):
        d = args.materials / name
        maps = {m: read_image(d / f"{m}.png") for m in ("color", "normal", "height")}
        base, w_col, c_col = timed(lambda m=maps: synth.graphcut(m["color"], size, seed=0))
        mset, w_set, c_set = timed(lambda m=maps: synth.synthesize_material(m, size, seed=0))
        _, w_w, c_w = timed(lambda m=maps: synth.synthesize_material(m, size, seed=0, weights=weights))
        # The part a set adds when the cut is shared: reading the other maps
        # through the provenance.
        _, _, c_ap = timed(lambda m=maps, r=base: [synth.apply_provenance(r, m[k])
                                                    for k in ("normal", "height")])
        same = bool(np.array_equal(mset.maps["color"], base.image))
        rows.append({"material": name, "exemplar": list(maps["color"].shape[:2]), "size": list(size),
                     "colour_wall_s": w_col, "set_wall_s": w_set, "set_weighted_wall_s": w_w,
                     "colour_cpu_s": c_col, "set_cpu_s": c_set, "set_weighted_cpu_s": c_w,
                     "set_cpu_ratio": c_set / c_col, "set_weighted_cpu_ratio": c_w / c_col,
                     "apply_provenance_cpu_s": c_ap, "apply_provenance_share": c_ap / c_col,
                     "set_colour_identical": same})
    print(f"material-set synthesis, graph cut, 256 -> {args.size}x{args.size}, one run each, CPU seconds "
          "(wall time on this shared machine is noise)")
    print(f"{'material':<12} {'colour':>7} {'set':>7} {'ratio':>6} {'weighted':>9} {'ratio':>6} "
          f"{'provenance':>11} {'share':>6} {'same cut':>9}")
    for r in rows:
        print(f"{r['material']:<12} {r['colour_cpu_s']:7.2f} {r['set_cpu_s']:7.2f} {r['set_cpu_ratio']:6.2f} "
              f"{r['set_weighted_cpu_s']:9.2f} {r['set_weighted_cpu_ratio']:6.2f} "
              f"{r['apply_provenance_cpu_s']:11.3f} {r['apply_provenance_share']:6.3f} "
              f"{r['set_colour_identical']!s:>9}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"benchmark": "material", "rows": rows}, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
