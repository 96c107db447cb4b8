"""Issue 24's table: photos and materials at production sizes, every method and the peer in one run.

For each case (an exemplar, an output side, tileable or not) and each method,
in a fresh subprocess per run (so peak RSS is the run's own):

* ``graphcut``: the default, with the coarse-to-fine placement search
  (:class:`synth.steps.placement.CoarseToFine`);
* ``graphcut-base``: the default graph cut of the checkout given by ``--base``
  (the code before a change, in the same run); ``pixel-fast-base`` and
  ``quilting-base`` likewise;
* ``graphcut-band``: the default with the banded min-cut of the fill's windows
  (:func:`synth.methods.graphcut.mincut.banded_min_cut`; off by default);
* ``graphcut-bandrefine``: the default with the banded min-cut of the
  refinement's (fully covered) windows only (``BAND_FILL = False``; off by default);
* ``graphcut-exhaustive``: the same with the former exhaustive search (every
  translation correlated at full resolution; its bytes are the former default's);
* ``quilting``: the default block search (a DFT on the exemplar's cached
  spectrum, the tolerance rule applied exactly behind a colour lower bound,
  :mod:`synth.methods.quilting.search`); ``quilting-exhaustive``: the former
  search (``cv2.matchTemplate`` of the whole template per block; the former bytes);
  ``quilting-exact``: the exact tolerance rule on every exemplar (the coarse
  level for exemplars of 768+ block positions, ``COARSE_SIDE``, off: the
  former default's bytes, the 1024 px exemplar's "before");
* ``graphcut-noperiod``: the default with ``period=False`` (placements at any
  translation, as before the period was kept; the same bytes on exemplars
  without a lattice);
* ``pixel-fast`` with its defaults;
* ``texture-synthesis``: the Rust peer 0.8.3, defaults (``--tiling`` when tileable).

It records wall time and its ratio to the peer's, peak RSS per output pixel
(the process's ``ru_maxrss``, interpreter and libraries included, as the issue
measures it; for ours also the growth over the RSS before the run, the part
that scales with the output, ``rss_growth_bytes_per_px``), patch coherence and completeness (:mod:`synth.metrics`, mean
RMS per pixel-channel; lower is better) at full resolution (of a 2048 tileable
output: the 1024 px crop centred on its wrap corner, where its seams live, as
``bench_period.py`` judges it; and, as ``*_full_centre``, the central 1024 px crop
that the tables of rounds 1-3 reported as "full") and at 1/4 (both images
area-downscaled), and the failure flags. On a regular exemplar (one with a
lattice, :func:`synth.steps.period.find_lattice`: the brick and stone
materials) also the course alignment: the share of cut edges whose two copies
are out of phase (:func:`synth.steps.period.phase_jogs`, 0 = every course
aligned) and the staircase ratio (:mod:`synth.detect.staircases`). The outputs are written under
``benchmarks/results/production/`` (1/4 views and 512 px crops across the
wrap corner) to look at.

Exemplars (tests and benchmarks only; none is bundled): 400 px crops of
scikit-image's CC0 ``gravel``, ``grass`` and ``brick`` photos (grey), and
../shared/materials ``concrete`` and ``brick_red`` colour maps (512 px; those
rows are skipped when ../shared is absent), and ``concrete1024u``, the concrete
map upscaled 2x (Lanczos) as a 1024 px exemplar (no 1024 px map is shared),
to 2048 and to 1024 tileable (the latter: the peer's run in minutes on a
loaded machine).

Usage: ``python benchmarks/bench_production.py [--quick] [--no-peer] [--methods a,b] [--base DIR] [--figure]
[--cases a,b] [--size N] [--no-quality] [--score [--coherence-queries N]]``.
``--no-quality`` records time and memory only and keeps the outputs; ``--score``
then fills in the quality columns from them (a 1024 px exemplar's metrics at
the default 32768 coherence queries took longer than its synthesis).
``--quick``: 256 px crops to 512 and 768 tileable (a few minutes with the
peer). ``--large``: ``concrete1024u`` -> 2048 tileable only
(``production_large.json``; the peer takes several minutes). The full run takes about half an hour on the shared 2-core machine (the
peer's 2048 tileable runs take minutes each). Prints the table and writes
``benchmarks/results/production.json`` (``production_quick.json``); ``--figure``
writes docs/speed.png from a full run's outputs (brick 400 -> 2048 tileable:
before, after, the peer).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
from bench_scale import _rss_mb  # noqa: E402 (one RSS reader for the fresh-process benchmarks)
MATERIALS = ROOT.parent / "shared" / "materials"
OUT = ROOT / "benchmarks" / "results"
METHODS = ("graphcut-base", "graphcut", "graphcut-noperiod", "graphcut-band", "graphcut-bandrefine",
           "graphcut-exhaustive", "quilting", "quilting-exact", "quilting-exhaustive", "pixel-fast",
           "texture-synthesis", "pixel-fast-base", "quilting-base")
#: Methods run by default (``graphcut-base`` needs ``--base``; ``graphcut-band``, ``graphcut-bandrefine`` and
#: ``quilting-exact`` are opt-in).
DEFAULT_METHODS = ("graphcut", "graphcut-noperiod", "graphcut-exhaustive", "quilting", "quilting-exhaustive",
                   "pixel-fast", "texture-synthesis")

FULL = [("gravel400", 1024, False), ("grass400", 1024, False), ("brick400", 2048, True),
        ("concrete512c", 1024, False), ("brick_red512c", 2048, True), ("stone_blocks256c", 1024, True),
        ("concrete1024u", 2048, True), ("concrete1024u", 1024, True)]
QUICK = [("gravel256", 512, False), ("brick256", 768, True), ("brick_red256c", 768, True)]
#: ``--large``: the 1024 px exemplar to 2048 tileable alone (the peer takes minutes on it).
LARGE = [("concrete1024u", 2048, True)]


def exemplar(name: str) -> np.ndarray:
    import skimage.data as d

    from texsynth.io import read_rgb

    side = int("".join(ch for ch in name if ch.isdigit()))
    base = name.rstrip("cu").rstrip("0123456789")
    if name.endswith("u"):
        # A 1024 px exemplar: the 512 px colour map upscaled 2x (Lanczos), the
        # same material at twice the texel density (no 1024 px map is shared).
        import cv2

        img = read_rgb(MATERIALS / base / "color.png")[:side // 2, :side // 2]
        return np.ascontiguousarray(np.clip(cv2.resize(img, (side, side), interpolation=cv2.INTER_LANCZOS4), 0, 1))
    if name.endswith("c"):
        img = read_rgb(MATERIALS / base / "color.png")
    else:
        img = getattr(d, base)().astype(np.float32) / 255
    return np.ascontiguousarray(img[:side, :side])


def available(name: str) -> bool:
    return not name.endswith(("c", "u")) or (MATERIALS / name.rstrip("cu").rstrip("0123456789") / "color.png").is_file()


def quarter(a):
    from texcore.resample import area_resize

    a3 = a if a.ndim == 3 else a[..., None]
    small = area_resize(a3, max(8, a.shape[0] // 4), max(8, a.shape[1] // 4))
    return small if a.ndim == 3 else small[..., 0]


#: Coherence query patches (None: the metric's default, 32768); ``--score``'s
#: ``--coherence-queries`` lowers it where the default takes longer than the run.
COHERENCE_QUERIES = None


def full_views(img: np.ndarray, tileable: bool) -> dict:
    """The full-resolution views the patch metrics judge, by tag: the whole output up to 1024 px;
    of a larger one a 1024 px crop: for a tileable output the crop centred on its wrap corner
    (``full``: the output rolled by half its size, where a tileable output's seams live, as
    ``bench_period.py`` judges it) and its central crop (``full_centre``, what the tables of
    rounds 1-3 called "full"); for any other its top-left corner."""
    n = img.shape[0]
    if n <= 1024:
        return {"full": img}
    if not tileable:
        return {"full": img[:1024, :1024]}
    c = n // 2
    return {"full": np.roll(img, (c, c), axis=(0, 1))[c - 512:c + 512, c - 512:c + 512],
            "full_centre": img[c - 512:c + 512, c - 512:c + 512]}


def quality(img, ex, tileable) -> dict:
    from synth.metrics import patch_coherence, patch_completeness

    q = {}
    views = full_views(img, tileable)
    if img.shape[0] > 1024:
        # A crop has no wrap; nor, as in every round's tables, has the 1/4 view of a 2048 output.
        tileable = False
    kw = {} if COHERENCE_QUERIES is None else {"max_queries": COHERENCE_QUERIES}
    for tag, (a, b) in (*((t, (v, ex)) for t, v in views.items()), ("quarter", (quarter(img), quarter(ex)))):
        q[f"coherence_{tag}"] = float(patch_coherence(a, b, tileable=tileable, **kw)["mean"])
        q[f"completeness_{tag}"] = float(patch_completeness(a, b, tileable=tileable)["mean"])
    return q


def alignment(img, ex, tileable, source=None) -> dict:
    """Course alignment on a regular exemplar: {} when it has no lattice."""
    from synth.detect.staircases import staircase_scores
    from synth.steps.period import find_lattice, phase_jogs

    lat = find_lattice(ex, channel_axis=-1 if ex.ndim == 3 else None)
    if lat is None:
        return {}
    out = {"staircase_ratio": float(staircase_scores(img, ex)["staircase_ratio"])}
    if source is not None:
        j = phase_jogs(np.asarray(source), lat, tileable=tileable)
        out.update(jog_share=j["jog_share"], in_phase_area=j["in_phase_area"])
    return out


def save_views(name: str, img: np.ndarray, tileable: bool = False) -> None:
    from texcore.resample import area_resize
    from texsynth.io import write_image

    d = OUT / "production"
    d.mkdir(parents=True, exist_ok=True)
    img = np.clip(img if img.ndim == 3 else img[..., None], 0, 1).astype(np.float32)
    n = img.shape[0]
    write_image(d / f"{name}_quarter.png", area_resize(img, n // 4, n // 4))
    # A tileable output's crop straddles its wrap corner (where a bad wrap shows); any other's is
    # its centre (rolling it would put the image's own borders in the crop as a cross).
    shift = (256, 256) if tileable else (256 - n // 2, 256 - img.shape[1] // 2)
    write_image(d / f"{name}_crop.png", np.roll(img, shift, axis=(0, 1))[:512, :512])
    write_image(d / f"{name}.png", img)


def worker(spec: dict) -> None:
    import resource
    import warnings

    warnings.simplefilter("ignore")
    import synth
    import synth.methods.graphcut.wholepatch as wholepatch
    import synth.methods.quilting.core as quilting

    method = spec["method"]
    if method == "texture-synthesis":
        print(json.dumps(peer_case(spec)))
        return
    kw = {}
    if method == "graphcut-noperiod":
        kw, method = {"period": False}, "graphcut"
    elif method == "graphcut-band":  # the banded cut of the fill's windows (off by default)
        import synth.methods.graphcut.canvas as gc_canvas

        gc_canvas.BAND_MIN_NODES, gc_canvas.BAND_COVERED = 16384, False
        method = "graphcut"
    elif method == "graphcut-bandrefine":  # the banded cut of the refinement's windows only (off)
        import synth.methods.graphcut.canvas as gc_canvas

        gc_canvas.BAND_MIN_NODES, gc_canvas.BAND_COVERED, gc_canvas.BAND_FILL = 16384, True, False
        method = "graphcut"
    elif method == "quilting-exact":  # no coarse level for any exemplar (the former default)
        quilting.COARSE_SIDE = 1 << 30
        method = "quilting"
    if method.endswith("-exhaustive"):  # the former search: no coarse level for any exemplar
        wholepatch.COARSE_SIDE = 1 << 30
        quilting.BLOCK_SEARCH = "matchtemplate"
        method = method[:-len("-exhaustive")]
    fn = {"graphcut": synth.graphcut, "quilting": synth.quilt, "pixel-fast": synth.pixel_fast}[method]
    ex = exemplar(spec["exemplar"])
    fn(ex[:96, :96], 128, seed=0)  # warm-up: imports, cv2 DFT and maxflow initialisation
    rss0 = _rss_mb()
    t, c = time.perf_counter(), time.process_time()
    r = fn(ex, spec["size"], seed=1, tileable=spec["tileable"], **kw)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    px = spec["size"] ** 2
    img = np.asarray(r.image)
    save_views(f"{spec['method']}_{spec['exemplar']}_{spec['size']}{'t' if spec['tileable'] else ''}", img,
               spec["tileable"])
    import hashlib

    print(json.dumps({
        # CPU seconds of the process (all its threads): less sensitive than the wall
        # time to other work on a shared machine.
        **spec, "wall_s": wall, "cpu_s": cpu, "rss_bytes_per_px": rss * 2**20 / px,
        "rss_growth_bytes_per_px": max(0.0, rss - rss0) * 2**20 / px,
        "flags": sorted(k for k, v in r.flags.items() if v),
        "hash": hashlib.sha1(img.tobytes() + np.asarray(r.source).tobytes()).hexdigest()[:16],
        **{k: r.diagnostics[k] for k in ("mean_overlap_error", "total_cut_cost") if k in r.diagnostics},
        **({} if spec.get("no_quality") else
           {**quality(img, ex, spec["tileable"]), **alignment(img, ex, spec["tileable"], r.source)}),
    }))


def peer_case(spec: dict) -> dict:
    import resource

    from texsynth.peer import PeerError, find_peer, run_peer

    if find_peer() is None:
        return {**spec, "error": "peer not installed"}
    ex = exemplar(spec["exemplar"])
    try:
        res = run_peer(ex, (spec["size"], spec["size"]), tiling=spec["tileable"], seed=1, timeout=3600)
    except PeerError as exc:
        return {**spec, "error": str(exc)}
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    rss = ru.ru_maxrss  # KiB, the largest child so far
    img = np.asarray(res.image, np.float32)
    save_views(f"peer_{spec['exemplar']}_{spec['size']}{'t' if spec['tileable'] else ''}", img, spec["tileable"])
    return {**spec, "wall_s": res.elapsed, "cpu_s": ru.ru_utime + ru.ru_stime,
            "rss_bytes_per_px": rss * 1024 / spec["size"] ** 2, "flags": [],
            **({} if spec.get("no_quality") else
               {**quality(img, ex, spec["tileable"]), **alignment(img, ex, spec["tileable"])})}


def score(row: dict) -> dict:
    """The quality columns of a ``--no-quality`` row, from its saved output image."""
    from texsynth.io import read_rgb

    tag = "peer" if row["method"] == "texture-synthesis" else row["method"]
    path = OUT / "production" / f"{tag}_{row['exemplar']}_{row['size']}{'t' if row['tileable'] else ''}.png"
    ex = exemplar(row["exemplar"])
    img = read_rgb(path)
    img = img if ex.ndim == 3 else img[..., 0]
    return {**row, **quality(img, ex, row["tileable"]), **alignment(img, ex, row["tileable"])}


def run_case(spec: dict, base: Path | None = None) -> dict:
    # The peer too runs from a fresh process: RUSAGE_CHILDREN's max RSS is then its own.
    root, run = ROOT, spec
    if spec["method"].endswith("-base"):
        # The default graph cut of another checkout (the code before a change), by its
        # own copy of this script; its views land under that checkout's results.
        if base is None:
            return {**spec, "error": f"{spec['method']} needs --base"}
        root, run = base, {**spec, "method": spec["method"][:-len("-base")]}
    cmd = [sys.executable, str(root / "benchmarks" / "bench_production.py"), "--worker", json.dumps(run)]
    env = dict(os.environ, PYTHONPATH=str(root))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600, env=env)
    if proc.returncode != 0:
        return {**spec, "error": (proc.stderr.strip().splitlines() or ["?"])[-1]}
    return {**json.loads(proc.stdout.strip().splitlines()[-1]), "method": spec["method"]}


def table(rows: list[dict]) -> str:
    """The issue's table: one line per case, one cell per method (time, x peer, B/px)."""
    cases = list(dict.fromkeys((r["exemplar"], r["size"], r["tileable"]) for r in rows))
    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    lines = ["| case | " + " | ".join(methods) + " |", "|---" * (len(methods) + 1) + "|"]
    for case in cases:
        by = {r["method"]: r for r in rows if (r["exemplar"], r["size"], r["tileable"]) == case}
        peer = by.get("texture-synthesis", {}).get("wall_s")
        cells = []
        for m in methods:
            r = by.get(m)
            if r is None or "error" in r:
                cells.append("-" if r is None else "error")
                continue
            x = f" ({peer / r['wall_s']:.1f}x)" if peer and m != "texture-synthesis" else ""
            cpu = f", CPU {r['cpu_s']:.1f} s" if "cpu_s" in r else ""
            cells.append(f"{r['wall_s']:.1f} s{x}{cpu}, {r['rss_bytes_per_px']:.0f} B/px")
        ex, size, tile = case
        lines.append(f"| {ex} -> {size}{' tileable' if tile else ''} | " + " | ".join(cells) + " |")
    lines += ["", "full: the whole output; of a 2048 tileable one the 1024 px crop centred on its wrap corner "
              "(centre: its central 1024 px crop, the \"full\" of rounds 1-3)", "",
              "| case | method | coherence full | completeness full | coherence / completeness full, centre | "
              "coherence 1/4 | completeness 1/4 | RSS growth B/px | flags |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r or "coherence_full" not in r:
            continue
        centre = (f"{r['coherence_full_centre']:.4f} / {r['completeness_full_centre']:.4f}"
                  if "coherence_full_centre" in r else "-")
        lines.append(f"| {r['exemplar']} -> {r['size']}{'t' if r['tileable'] else ''} | {r['method']} | "
                     f"{r['coherence_full']:.4f} | {r['completeness_full']:.4f} | {centre} | "
                     f"{r['coherence_quarter']:.4f} | "
                     f"{r['completeness_quarter']:.4f} | {r.get('rss_growth_bytes_per_px', float('nan')):.0f} | "
                     f"{', '.join(r['flags']) or '-'} |")
    aligned = [r for r in rows if "error" not in r and "staircase_ratio" in r]
    if aligned:
        lines += ["", "| case | method | cut edges out of phase | area in phase | staircase ratio |",
                  "|---|---|---|---|---|"]
        for r in aligned:
            jog = f"{r['jog_share']:.3f}" if "jog_share" in r else "-"
            area = f"{r['in_phase_area']:.3f}" if "in_phase_area" in r else "-"
            lines.append(f"| {r['exemplar']} -> {r['size']}{'t' if r['tileable'] else ''} | {r['method']} | "
                         f"{jog} | {area} | {r['staircase_ratio']:.2f} |")
    return "\n".join(lines)


def figure(case: str = "brick400_2048t", side: int = 384) -> Path:
    """docs/speed.png: before (exhaustive search) | after (coarse-to-fine) | the peer, for one
    case of a run: the whole output shrunk (top) and a 1:1 crop across the wrap corner (bottom)."""
    from figures import save_palette_png

    from texcore.resample import area_resize
    from texsynth.io import read_rgb

    d = OUT / "production"
    cols = []
    for tag in ("graphcut-exhaustive", "graphcut", "peer"):
        paths = [d / f"{tag}_{case}_{view}.png" for view in ("quarter", "crop")]
        if not all(p.is_file() for p in paths):
            raise FileNotFoundError(f"{tag}_{case}: run the benchmark first")
        q, c = ((read_rgb(p) * 255 + 0.5).astype(np.uint8) for p in paths)
        q = (area_resize(q.astype(np.float32) / 255, side, side) * 255 + 0.5).astype(np.uint8)
        c = c[(c.shape[0] - side) // 2:(c.shape[0] + side) // 2, (c.shape[1] - side) // 2:(c.shape[1] + side) // 2]
        cols.append(np.vstack([q, np.full((6, side, 3), 255, np.uint8), c]))
    gap = np.full((cols[0].shape[0], 6, 3), 255, np.uint8)
    img = np.hstack([cols[0], gap, cols[1], gap, cols[2]])
    path = ROOT / "docs" / "speed.png"
    save_palette_png(path, img)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="256 px crops to 512 and 768 tileable")
    ap.add_argument("--large", action="store_true",
                    help="the 1024 px exemplar to 2048 tileable only (production_large.json)")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--methods", default=",".join(DEFAULT_METHODS), help=f"of {', '.join(METHODS)}")
    ap.add_argument("--base", type=Path, default=None,
                    help="a checkout whose default graph cut runs as graphcut-base (e.g. `git archive main`)")
    ap.add_argument("--out", default=None, help="JSON name under benchmarks/results/ (default production[_quick].json)")
    ap.add_argument("--cases", default=None, help="comma-separated exemplar names to keep")
    ap.add_argument("--size", type=int, default=None, help="keep the cases with this output side only")
    ap.add_argument("--resume", action="store_true", help="keep the rows of an earlier run's JSON")
    ap.add_argument("--figure", action="store_true", help="only write docs/speed.png from a full run's outputs")
    ap.add_argument("--no-quality", action="store_true",
                    help="time only (the quality metrics of a 1024 px exemplar take longer than the run); "
                    "the outputs are saved for --score")
    ap.add_argument("--score", action="store_true",
                    help="fill in the quality of the JSON's rows that lack it, from their saved outputs")
    ap.add_argument("--coherence-queries", type=int, default=None,
                    help="with --score: coherence query patches (default the metric's 32768)")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.worker:
        worker(json.loads(a.worker))
        return 0
    if a.figure:
        print(f"wrote {figure().relative_to(ROOT)}")
        return 0
    if a.score:
        global COHERENCE_QUERIES
        COHERENCE_QUERIES = a.coherence_queries
        path = OUT / (a.out or ("production_quick.json" if a.quick else "production_large.json" if a.large
                                else "production.json"))
        data = json.loads(path.read_text())
        for i, r in enumerate(data["rows"]):
            if "error" not in r and "coherence_full" not in r and (a.cases is None or r["exemplar"] in a.cases):
                data["rows"][i] = {**score(r), "coherence_queries": a.coherence_queries}
                path.write_text(json.dumps(data, indent=1))
        print(table(data["rows"]))
        return 0
    methods = [m for m in a.methods.split(",") if not (a.no_peer and m == "texture-synthesis")]
    cases = [c for c in (QUICK if a.quick else LARGE if a.large else FULL) if available(c[0])
             and (a.cases is None or c[0] in a.cases.split(",")) and (a.size is None or c[1] == a.size)]
    rows = []
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / (a.out or ("production_quick.json" if a.quick else "production_large.json" if a.large
                            else "production.json"))
    if a.resume and path.is_file():
        rows = [r for r in json.loads(path.read_text())["rows"] if "error" not in r]
    done = {(r["exemplar"], r["size"], r["tileable"], r["method"]) for r in rows}
    for ex, size, tile in cases:
        for m in methods:
            if (ex, size, tile, m) in done:
                continue
            t = time.perf_counter()
            spec = {"exemplar": ex, "size": size, "tileable": tile, "method": m}
            rows.append(run_case({**spec, "no_quality": True} if a.no_quality else spec, a.base))
            print(f"  {ex} -> {size}{'t' if tile else ''} {m}: {time.perf_counter() - t:.0f} s",
                  file=sys.stderr, flush=True)
            path.write_text(json.dumps({"quick": a.quick, "rows": rows}, indent=1))
    print(table(rows))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
