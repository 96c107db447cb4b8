"""Where methods fail: the known failure modes reproduced, and whether the detectors see them.

Prints these tables and writes benchmarks/results/stability.json:

1. failure modes, in two sets of 20 cases: each (exemplar, method, setting) case with the
   failure that is visible in its output (``expected``: judged by eye from the montage this
   script saves, ``--montage``), the flags the detectors raised, and whether the visible
   failure was detected (and whether anything was raised that is not visible). Made with
   ``period=False`` (``FORMER_PERIOD``), the outputs the labels were judged on; then the
   default (``period=True``) on the ten cases whose exemplar has a lattice (``PERIOD_DEFAULT``,
   labelled by eye too: most of those failures are gone), and a confusion table of each;
2. stability over seeds: for each method and exemplar kind, the spread (mean and
   standard deviation) of each metric over several seeds and the rate of flagged runs;
3. with ``--photos``: the photo set, 1024x1024 outputs of four methods (the Rust peer
   included) from 256-512 px photographs, cached by ``benchmarks/photo_set.py`` and labelled
   by eye for broken structure (``PHOTO_LABELS``), with the ``structure`` verdict of each.

The "photo" exemplar is a crop of ``skimage.data.camera()`` (the cameraman): it
stands in for a non-stationary photograph (no lightning photo is available offline).

    python benchmarks/stability.py [--quick] [--seeds N] [--montage PATH] [--photos] [--no-spread]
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
import synth.detect  # noqa: E402
from synth import metrics  # noqa: E402
from texsynth.bundled import load_sample  # noqa: E402
from texsynth.io import read_image  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"
MATERIALS = ROOT.parent / "shared" / "materials"
FLAGS = synth.detect.FLAGS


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


def _case(cid, mode, ex, method, params, side, expected, note=""):
    """One case: its id, failure mode, exemplar, method and parameters, output side, and the
    flags a person expects from the picture."""
    return {"id": cid, "mode": mode, "exemplar": ex, "method": method, "params": params,
            "side": side, "expected": set(expected), "note": note}


def cases(quick: bool) -> list[dict]:
    """Each failure mode: the exemplar, method, setting, output side and the visible failure.

    ``expected`` is what is visible in the output (judged by eye from the
    ``--montage`` picture at the full sizes), not what the detectors are
    hoped to raise: a case whose failure is visible but not raised is a miss.
    """
    el = 48 if quick else 64
    el_big = 72 if quick else 96
    big = 128 if quick else 256

    c = _case

    return [
        c("el-garbage", "EL garbage: small window, structured", "brick", "efros-leung",
          {"window": 5}, el_big, {"structure", "verbatim"},
          "top: verbatim copy of the exemplar; bottom: shards of mortar (EL's garbage; every 7x7 patch "
          "exists, the structure does not)"),
        c("el-verbatim", "EL lock-in: window too large", "brick", "efros-leung",
          {"window": 23}, el, {"verbatim"}, "the whole reachable region copied as one piece"),
        c("el-good", "EL, stochastic texture (control)", "leather", "efros-leung",
          {"window": 7}, el, set()),
        c("quilt-seams", "quilting seams: block too small, structured", "brick", "quilting",
          {"block": 6}, big, {"structure"}, "bricks broken and misaligned along the block seams (a maze); "
          "the cut hides the per-pixel steps"),
        c("gc-seams", "graph-cut seams: patch too small, structured", "brick", "graphcut",
          {"patch": 6, "placement": "random"}, big, {"seams", "structure"},
          "a mosaic of unrelated 6x6 pieces"),
        c("gc-good", "graph cut, default patch (control)", "brick", "graphcut", {}, big, set(),
          "courses run on, a few notched stones (looked at again 2026-12-15 after the half-side patch "
          "default for small exemplars: the whole-exemplar patch had left truncated stones)"),
        c("gc-repetition", "repetition: output >> exemplar", "small brick", "graphcut",
          {}, big, {"repetition", "structure"},
          "the same small blotches repeated all over; the bricks dissolve into a maze of shadow stubs "
          "(relabelled 2026-12-15 after the whole-exemplar graph-cut default; so again with the half-side patch)"),
        c("quilt-repetition", "repetition: output >> exemplar", "small brick", "quilting",
          {}, big, {"repetition", "verbatim"}, "a near-regular tiling of the whole exemplar"),
        c("pf-small", "small exemplar: structure lost", "small brick", "pixel-fast",
          {}, big, {"structure"}, "one pyramid level under 32 px: brick structure dissolves into grain"),
        c("pf-brick", "pixel-fast, structured: structure lost", "brick", "pixel-fast", {}, big,
          {"structure"}, "bricks dissolve into shards and grain: the structure is lost"),
        c("quilt-gradient", "non-stationary: gradient", "gradient", "quilting", {}, big,
          {"seams", "repetition", "structure"}, "ramps restart at every block column"),
        c("pf-gradient", "non-stationary: gradient", "gradient", "pixel-fast", {}, big,
          {"seams", "structure"},
          "the ramp is lost: bright and dark blobs in wavy vertical bands, faint wavy seams (a non-stationary "
          "exemplar: its halves differ more than random patches of it)"),
        c("gc-photo", "non-stationary: photo (camera crop)", "camera", "graphcut", {}, big,
          {"seams", "repetition", "structure"},
          "the face repeated all over, cut through: heads truncated and joined to pieces of the camera "
          "(structure added 2026-12-15 on a second look at 2x: the cuts break the face, not only show seams)"),
        c("gc-stripes", "periodic: stripes", "stripes", "graphcut", {}, big, set(),
          "clean but for one short phase break (a few pixels) near the middle"),
        c("el-checker", "periodic: checkerboard, EL small window", "checkerboard", "efros-leung",
          {"window": 5}, el, {"garbage", "structure"},
          "window smaller than a square: squares merge into blobs"),
        c("quilt-checker", "periodic: checkerboard", "checkerboard", "quilting", {}, big, set()),
        c("pf-noise", "pure noise", "noise", "pixel-fast", {}, big, set()),
        c("gc-noise", "pure noise", "noise", "graphcut", {}, big, set()),
        c("quilt-const", "near-constant", "near-constant", "quilting", {}, big, set()),
        c("el-const", "near-constant", "near-constant", "efros-leung", {"window": 7}, el, set()),
    ]


def material_or_sample(name: str, fallback: str) -> tuple[str, np.ndarray]:
    path = MATERIALS / name / "color.png"
    if path.exists():
        return name, read_image(path)
    return fallback, load_sample(fallback)


def diamond_plate(n: int, cell: int = 12) -> np.ndarray:
    """A periodic tread plate: raised lozenges, alternately at +45 and -45 degrees, on grey steel.

    The pattern repeats every ``2 * cell`` pixels both ways; ``n`` should be a multiple of that.
    """
    yy, xx = np.mgrid[0:n, 0:n].astype(np.float32)
    u, v = (xx % cell) / cell - 0.5, (yy % cell) / cell - 0.5
    flip = ((xx // cell + yy // cell) % 2) * 2 - 1
    a, b = (u + flip * v) / np.sqrt(2), (u - flip * v) / np.sqrt(2)
    lozenge = np.abs(a) / 0.4 + np.abs(b) / 0.11
    ridge = np.clip((1.0 - lozenge) * 4, 0, 1)
    # Lit from the top left: the upper flank of each lozenge brighter.
    g = 0.42 + 0.28 * ridge - 0.12 * ridge * np.sign(b * flip + 1e-6) * (lozenge > 0.4)
    return np.dstack([g, g, 1.04 * g]).clip(0, 1).astype(np.float32)


def second_exemplars(quick: bool) -> dict[str, np.ndarray]:
    """Textures other than the suite's: Nexuiz materials, other GIMP patterns, scikit-image photos.

    Fallbacks (bundled samples) keep the script running without ../shared; the
    ``visible`` column was judged with ../shared present.
    """
    from skimage import data

    n = 48 if quick else 64
    _, grid = material_or_sample("floor_holes", "pebbles")
    _, blocks = material_or_sample("stone_blocks", "brick")
    _, stained = material_or_sample("concrete_stained", "gravel")
    _, squares = shared_or_sample("bluesquares", "pebbles")
    _, parquet = shared_or_sample("parque1", "brick")
    _, walnut = shared_or_sample("walnut", "pebbles")
    grass = data.grass()[::4, ::4][:n, :n].astype(np.float32) / 255
    cat = data.chelsea()[60:60 + 64:2, 180:180 + 64:2].astype(np.float32) / 255  # fur and an ear tip, 32 px
    rng = np.random.default_rng(7)
    return {
        "metal grid": crop(grid, n),
        "diamond plate": diamond_plate(48),
        "white noise": rng.random((n, n), dtype=np.float32),
        "stone blocks": np.ascontiguousarray(blocks[::2, ::2][:n, :n]),
        "stained concrete": np.ascontiguousarray(stained[::4, ::4][:n, :n]),
        "blue squares": crop(squares, n),
        "parquet": crop(parquet, n),
        "walnut": crop(walnut, n),
        "grass": np.ascontiguousarray(grass),
        "cat fur": np.ascontiguousarray(cat),
    }


def second_cases(quick: bool) -> list[dict]:
    """The second set: the same failure modes on other textures, judged by eye the same way."""
    el = 48 if quick else 64
    big = 128 if quick else 256

    c = _case

    return [
        c("grid-quilt6", "quilting block 6 on a metal grid", "metal grid", "quilting", {"block": 6}, big,
          {"structure"}, "block under one 8 px period: the grid breaks along the seams (looked at again "
          "2026-12-23: milder than in earlier rounds' outputs, holes widened across a few seams, plain at 4x)"),
        c("grid-pf", "pixel-fast on a metal grid", "metal grid", "pixel-fast", {}, big, {"structure"},
          "bars broken, holes merged in patches"),
        c("grid-gc", "graph cut on a metal grid (control)", "metal grid", "graphcut", {}, big, set()),
        c("grid-quilt", "quilting on a metal grid (control)", "metal grid", "quilting", {}, big, set()),
        c("diamond-gc", "periodic: small diamond plate", "diamond plate", "graphcut", {}, big, {"structure"},
          "lattice phase breaks (cut, crowded lozenges) along some seams; copies themselves invisible"),
        c("diamond-quilt", "periodic: small diamond plate", "diamond plate", "quilting", {}, big,
          {"structure"},
          "a column of cut lozenges; copies themselves invisible"),
        c("wnoise-gc", "white noise", "white noise", "graphcut", {}, big, set()),
        c("wnoise-quilt", "white noise", "white noise", "quilting", {}, big, set()),
        c("blocks-quilt6", "quilting block 6 on stone blocks", "stone blocks", "quilting", {"block": 6}, big,
          {"structure"}, "a maze of blocks"),
        c("blocks-gc", "graph cut on stone blocks", "stone blocks", "graphcut", {}, big, {"structure"},
          "courses offset by half a course along three diagonal cuts (relabelled 2026-12-15 on a second "
          "look: the same misaligned mortar as the brick photo's cuts)"),
        c("blocks-pf", "pixel-fast on stone blocks", "stone blocks", "pixel-fast", {}, big, {"structure"},
          "courses break, mortar stubs"),
        c("concrete-gc", "graph cut on stained concrete (control)", "stained concrete", "graphcut", {}, big,
          set(), "slab joints of varied length, as in the exemplar"),
        c("squares-pf", "pixel-fast on blue squares", "blue squares", "pixel-fast", {}, big,
          {"structure", "seams", "repetition"},
          "squares lose their straight edges and corners along wavy cut lines; the pair of black squares "
          "appears three times"),
        c("squares-gc", "graph cut on blue squares", "blue squares", "graphcut", {}, big, {"seams"},
          "squares cut in half at the cuts and smeared where the blend spread the mismatch (a haze over "
          "some squares at 1x); relabelled 2026-12-15 from clean on a second look"),
        c("parquet-quilt6", "quilting block 6 on parquet", "parquet", "quilting", {"block": 6}, big,
          {"structure"}, "slats broken into 6 px pieces of grain: the basket weave is gone"),
        c("parquet-gc", "graph cut on parquet (control)", "parquet", "graphcut", {}, big, set()),
        c("walnut-el23", "EL lock-in: window too large", "walnut", "efros-leung", {"window": 23}, el,
          {"verbatim"}),
        c("grass-quilt", "quilting on grass (control)", "grass", "quilting", {}, big, set()),
        c("cat-gc", "repetition: a 32 px photo crop", "cat fur", "graphcut", {}, big, {"repetition"}),
        c("cat-quilt", "repetition: a 32 px photo crop", "cat fur", "quilting", {}, big,
          {"repetition", "verbatim"}),
    ]


#: The photo set: 1024x1024 outputs of four methods (the peer included) from 256-512 px photographs
#: (benchmarks/photo_set.py makes and caches them). Labelled by eye for broken structure only
#: (looked at whole, at 1/2 and as 512 px full-resolution crops), with why; the other flags are
#: listed, not judged.
PHOTO_LABELS = [
    ("brick", "graphcut", True, "mortar lines end at cuts where copies of different perspective tilt meet; "
     "bricks truncated, columns lean in waves"),
    ("brick", "quilting", True, "bricks merged into long slabs (horizontal mortar missing), mortar kinks"),
    ("brick", "pixel-fast", True, "columns lean in waves, mortar lines end at cuts, bricks of uneven height "
     "(looked at again 2026-12-15 after pixel-fast's whole-exemplar coarse search)"),
    ("brick", "texture-synthesis", True, "bricks broken into jagged fragments, ragged mortar"),
    ("grass", "graphcut", False, "blades and leaves as in the photo (leaf clusters repeat: not structure)"),
    ("grass", "quilting", False, "blades and leaves as in the photo; faint horizontal streaks"),
    ("grass", "pixel-fast", False, "blades and leaves as in the photo"),
    ("grass", "texture-synthesis", False, "blades and leaves as in the photo (leaf clusters repeat)"),
    ("gravel", "graphcut", False, "whole stones everywhere (a faint darker lattice: repetition, not structure)"),
    ("gravel", "quilting", False, "whole stones everywhere"),
    ("gravel", "pixel-fast", False, "whole stones everywhere"),
    ("gravel", "texture-synthesis", False, "whole stones everywhere"),
    ("bark", "graphcut", False, "crevices run on, no cut lines"),
    ("bark", "quilting", False, "crevices run on, no cut lines"),
    ("bark", "pixel-fast", False, "crevices run on, no cut lines"),
    ("bark", "texture-synthesis", False, "short crevices in a regular diagonal pattern (repetition); no cut lines"),
    ("stone_wall", "graphcut", True, "joints stop mid-block, blocks of mixed sizes, mortar stubs"),
    ("stone_wall", "quilting", True, "courses kept but joints stubby, block lengths irregular"),
    ("stone_wall", "pixel-fast", True, "joints stop mid-block, T-shaped joint stubs, blocks of uneven length "
     "(looked at again 2026-12-15)"),
    ("stone_wall", "texture-synthesis", True, "blocks dissolved, joints in short fragments"),
]


def photo_table(make: bool) -> list[dict]:
    """The photo set's structure verdicts (cached outputs; ``make``: synthesize the missing ones)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import photo_set

    from synth.detect import detect_failures

    exs = photo_set.photo_exemplars()
    rows = []
    print("\nphoto set (1024x1024 from 256-512 px photos, seed 0; structure judged by eye, other flags listed)")
    print(f"{'photo':11s} {'method':18s} {'f':>2s} {'visible':8s} {'raised':8s} {'detected':11s} "
          f"{'strc':>5s} {'tail':>5s} {'ctr':>5s} {'cont':>5s} {'pcs':>6s} {'stair':>6s}  other flags")
    for photo, method, broken, why in PHOTO_LABELS:
        if photo not in exs:
            continue
        res = photo_set.load(photo, method)
        if res is None and make:
            photo_set.make(photo, exs[photo], method)
            res = photo_set.load(photo, method)
        if res is None:
            print(f"{photo:11s} {method:18s} (not cached: python benchmarks/photo_set.py)")
            continue
        flags = detect_failures(res, exs[photo])
        s = res.diagnostics["failure_scores"]
        expected = {"structure"} if broken else set()
        raised = {"structure"} if flags["structure"] else set()
        row = {"photo": photo, "method": method, "expected": sorted(expected), "raised": sorted(raised),
               "other_flags": sorted(k for k in FLAGS if flags[k] and k != "structure"),
               "detected": verdict(expected, raised), "note": why, "scores": s}
        rows.append(row)
        print(f"{photo:11s} {method:18s} {s.get('structure_factor', 1):2d} {'broken' if broken else '-':8s} "
              f"{'broken' if raised else '-':8s} {row['detected']:11s} {s['structure_ratio']:5.2f} "
              f"{s['structure_tail']:5.2f} {s['coarse_contrast']:5.2f} {s['structure_content']:5.2f} "
              f"{s.get('piece_ratio', -1):6.2f} {s.get('staircase_ratio', -1):6.2f}  "
              f"{','.join(row['other_flags']) or '-'}")
    for row in rows:
        print(f"  {row['photo'] + '/' + row['method']:30s} {row['note']}")
    return rows


def photo_confusion(rows: list[dict]) -> dict:
    v = {k: sum(r["detected"] == k for r in rows) for k in ("yes", "NO", "FALSE ALARM")}
    return {"cases": len(rows), "verdicts": v,
            "broken": sum(bool(r["expected"]) for r in rows),
            "hit": sum(bool(r["expected"]) and bool(r["raised"]) for r in rows),
            "false_alarm": sum(not r["expected"] and bool(r["raised"]) for r in rows)}


#: The failure modes were judged by eye on outputs made before the methods kept a regular
#: exemplar's period (graph cut's placement since 2026-12-23 17:47, quilting and pixel-fast since
#: 18:52), so the suite makes its outputs with period=False: on the exemplars with a lattice
#: (checkerboard, metal grid, diamond plate, stone blocks) the default would no longer show the
#: failure the label names. Without a lattice period=False changes nothing. What the default does
#: on those cases is the third table (``PERIOD_DEFAULT``).
FORMER_PERIOD = {"graphcut": {"period": False}, "quilting": {"period": False}, "pixel-fast": {"period": False}}


def lattice_of(ex: np.ndarray):
    """The lattice the methods find in ``ex`` (None: none, and ``period`` changes nothing)."""
    from synth.steps.period import find_lattice

    return find_lattice(ex, channel_axis=-1 if ex.ndim == 3 else None)


def has_lattice(ex: np.ndarray) -> bool:
    return lattice_of(ex) is not None


#: The cases the period changes (a method of ``FORMER_PERIOD`` on an exemplar with a lattice), made
#: with the default (period=True), and what is visible in those outputs: judged by eye at 2x (the
#: metal grid also as 4x crops; 2026-12-23, the ``--montage`` NAME-period.png picture), with the
#: share of cut edges out of phase (``jog``, :func:`synth.steps.period.phase_jogs`) beside
#: period=False's.
PERIOD_DEFAULT = {
    "quilt-checker": (set(), "clean, as with period=False (jog 0.22 without the period, 0 with it: "
                             "the checkerboard's breaks are not visible either way)"),
    "grid-quilt6": (set(), "every hole and bar in phase (period=False: jog 0.11, holes widened "
                           "across a few seams, plain at 4x)"),
    "grid-pf": (set(), "bars whole, holes in phase (period=False: jog 0.19, bars broken in patches)"),
    "grid-gc": (set(), "clean, as with period=False (jog 0 either way)"),
    "grid-quilt": (set(), "the same bytes as period=False (clean)"),
    "diamond-gc": (set(), "every lozenge in phase (period=False: jog 0.42, crowded and cut lozenges "
                          "along the seams)"),
    "diamond-quilt": (set(), "every lozenge in phase at 2x with the default block (25 px since it keeps "
                             "the period: jog 0; the 32 px block: a patch of missing and crowded lozenges "
                             "below the centre, a line of cut lozenges at the top right, jog 0.22, "
                             "not raised, tail 1.21)"),
    "blocks-quilt6": (set(), "courses and joints aligned, even with block 6 (period=False: a maze of "
                             "blocks)"),
    "blocks-gc": (set(), "every course aligned (period=False: courses offset by half a course along "
                         "the cuts)"),
    "blocks-pf": (set(), "every course aligned (period=False: courses break, mortar stubs)"),
}


def run_case(ex, method, params, side, seed):
    params = {**FORMER_PERIOD.get(method, {}), **params}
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
    # Name the pinned period=False where it changes the output (an exemplar with a lattice).
    params = dict(case["params"])
    if "period" not in params and case["method"] in FORMER_PERIOD and has_lattice(ex):
        params.update(FORMER_PERIOD[case["method"]])
    row = {
        "id": case["id"], "mode": case["mode"], "exemplar": case["exemplar"],
        "exemplar_shape": list(ex.shape), "method": case["method"], "params": params,
        "setting": ",".join(f"{k}={v}" for k, v in params.items()) or "defaults",
        "side": case["side"], "expected": sorted(expected), "raised": sorted(raised),
        "missed": sorted(expected - raised), "false_alarms": sorted(raised - expected),
        "detected": verdict(expected, raised), "note": case.get("note", ""),
        "time_s": elapsed, "metrics": m,
        "scores": (res.diagnostics or {}).get("failure_scores", {}),
    }
    lat = lattice_of(ex)
    if lat is not None and res.source is not None:
        from synth.steps.period import phase_jogs

        row["jog_share"] = float(phase_jogs(np.asarray(res.source), lat)["jog_share"])
    return row, res


def confusion(rows: list[dict]) -> dict:
    """Case verdicts and, per flag, hits / misses / false alarms (raised on a clean control)."""
    verdicts = {v: sum(r["detected"] == v for r in rows) for v in ("yes", "partial", "NO", "FALSE ALARM")}
    per_flag = {}
    for f in FLAGS:
        per_flag[f] = {
            "visible": sum(f in r["expected"] for r in rows),
            "hit": sum(f in r["expected"] and f in r["raised"] for r in rows),
            "missed": sum(f in r["expected"] and f not in r["raised"] for r in rows),
            "false_alarm": sum(not r["expected"] and f in r["raised"] for r in rows),
        }
    return {"cases": len(rows), "verdicts": verdicts, "flags": per_flag}


def print_confusion(name: str, conf: dict) -> None:
    v = conf["verdicts"]
    print(f"{name}: {v['yes']}/{conf['cases']} fully right (partial {v['partial']}, missed {v['NO']}, "
          f"false alarm {v['FALSE ALARM']})")
    print(f"  {'flag':11s} {'visible':>7s} {'hit':>4s} {'missed':>6s} {'false alarm (clean)':>19s}")
    for f, c in conf["flags"].items():
        print(f"  {f:11s} {c['visible']:7d} {c['hit']:4d} {c['missed']:6d} {c['false_alarm']:19d}")


def failure_table(title: str, case_list: list[dict], exs: dict, montage_path=None) -> list[dict]:
    rows, shots = [], []
    print(f"\n{title}")
    hdr = (f"{'case':16s} {'method':11s} {'setting':24s} {'out':>4s} {'visible':24s} "
           f"{'raised':30s} {'detected':11s} {'garb':>5s} {'seam':>5s} {'strc':>5s} {'tail':>5s} "
           f"{'ctr':>5s} {'ns':>5s} {'pcs':>5s} {'stair':>5s} {'verb':>5s} {'rep':>5s} {'recog':>5s} {'s':>5s}")
    print(hdr)
    for case in case_list:
        row, res = run_row(case, exs)
        rows.append(row)
        s = row["scores"]
        print(f"{row['id']:16s} {row['method']:11s} {row['setting']:24s} {row['side']:4d} "
              f"{','.join(row['expected']) or '(clean)':24s} {','.join(row['raised']) or '(none)':30s} "
              f"{row['detected']:11s} {s.get('garbage_ratio', 0):5.2f} {s.get('seam_ratio', 0):5.2f} "
              f"{s.get('structure_ratio', 0):5.2f} {s.get('structure_tail', 0):5.2f} "
              f"{s.get('coarse_contrast', 1):5.2f} {s.get('exemplar_nonstationarity', 0):5.2f} "
              f"{s.get('piece_ratio', -1):5.2f} {s.get('staircase_ratio', -1):5.2f} "
              f"{s.get('verbatim_visible', 0):5.2f} "
              f"{s.get('repeated_share', 0):5.2f} {s.get('recognisability', 0):5.2f} {row['time_s']:5.1f}")
        if montage_path:
            shots.append({"exemplar": exs[case["exemplar"]], "output": res.image,
                          "title": f"{case['id']}: {row['method']} {row['setting']}\n"
                                   f"visible: {','.join(row['expected']) or 'clean'}; "
                                   f"raised: {','.join(row['raised']) or 'none'}"})
    for row in rows:
        if row["note"]:
            print(f"  {row['id']:16s} {row['note']}")
    if montage_path:
        sys.path.insert(0, str(ROOT / "benchmarks"))
        from failure_gallery import montage
        print(f"montage: {montage(shots, montage_path, ncols=4)}")
    return rows


def period_cases(quick: bool) -> tuple[list[dict], dict]:
    """The cases of both sets that the period changes, made with the default (``period=True``)
    and labelled from ``PERIOD_DEFAULT``; and the exemplars of both sets."""
    exs = {**exemplars(quick), **second_exemplars(quick)}
    out = []
    for case in cases(quick) + second_cases(quick):
        if case["id"] not in PERIOD_DEFAULT:
            continue
        expected, note = PERIOD_DEFAULT[case["id"]]
        out.append({**case, "params": {**case["params"], "period": True}, "expected": set(expected),
                    "note": note})
    return out, exs


def period_table(quick: bool, former: list[dict], montage_path=None) -> list[dict]:
    """Third table: the default's outputs on the cases the period changes, with each case's share
    of cut edges out of phase, period=False (the rows in ``former``) / the default."""
    case_list, exs = period_cases(quick)
    rows = failure_table("default period (period=True) on the cases it changes (the two sets above "
                         "use period=False)", case_list, exs, montage_path)
    before = {r["id"]: r for r in former}
    print(f"  {'case':16s} {'jog period=False':>16s} {'jog default':>11s}  raised period=False -> default")
    for r in rows:
        b = before.get(r["id"], {})
        jb, ja = b.get("jog_share"), r.get("jog_share")
        print(f"  {r['id']:16s} {'-' if jb is None else f'{jb:.3f}':>16s} {'-' if ja is None else f'{ja:.3f}':>11s}  "
              f"{','.join(b.get('raised', [])) or '(none)'} -> {','.join(r['raised']) or '(none)'}")
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smaller exemplars and outputs (default: off)")
    ap.add_argument("--seeds", type=int, default=None,
                    help="seeds per stability cell (default: 3 quick, 5 full)")
    ap.add_argument("--no-spread", action="store_true",
                    help="skip the stability-over-seeds table (default: off)")
    ap.add_argument("--photos", action="store_true",
                    help="also judge the photo set (1024 outputs cached by benchmarks/photo_set.py; "
                         "missing ones are made, minutes each for the peer) (default: off)")
    ap.add_argument("--montage", default=None,
                    help="save exemplar|output of every failure-mode case to this PNG; the second set "
                         "goes to NAME-second.png, the default-period cases to NAME-period.png "
                         "(default: %(default)s)")
    args = ap.parse_args(argv)
    seeds = args.seeds or (3 if args.quick else 5)
    exs = exemplars(args.quick)

    second_path = None
    if args.montage:
        m = Path(args.montage)
        second_path = m.with_name(m.stem + "-second" + m.suffix)
    rows = failure_table("failure-mode suite", cases(args.quick), exs, args.montage)
    rows2 = failure_table("second set (other textures: Nexuiz materials, other GIMP patterns, scikit-image "
                          "photos, a synthetic diamond plate)", second_cases(args.quick),
                          second_exemplars(args.quick), second_path)
    period_path = None if not args.montage else Path(args.montage).with_name(
        Path(args.montage).stem + "-period" + Path(args.montage).suffix)
    rows3 = period_table(args.quick, rows + rows2, period_path)
    if args.quick:
        print("NOTE --quick: the 'visible' column was judged by eye at the full sizes; at these "
              "smaller sizes some outputs differ (a smoke run, not the measurement)")
    print("visible = the failure seen in the output (by eye, from the --montage pictures); "
          "detected: yes = all of it raised (control: nothing raised), partial = some, NO = none")
    d, t = synth.detect, synth.detect.THRESHOLDS
    print(f"scores (the thresholds of synth.detect): garb = garbage_ratio (flag > {t['garbage']:g}), "
          f"seam = seam_ratio (> {t['seams']:g}), strc = structure_ratio (> {t['structure']:g}), "
          f"tail = structure_tail (97th percentile, > {d.STRUCTURE_TAIL:g}), ctr = coarse_contrast "
          f"(< {d.COARSE_CONTRAST:g}; structure flags need structure_content >= {d.STRUCTURE_CONTENT:g}), "
          f"ns = exemplar_nonstationarity (> {d.NONSTATIONARY:g}: the exemplar's halves differ more than random "
          "patches of it, structure flagged unless the output is a crop), pcs = piece_ratio (copy piece side over "
          f"the exemplar's correlation width; < {d.PIECES:g} raises structure when recog >= {d.PIECES_SEEN:g}; "
          "-1 not measured), stair = staircase_ratio (output edge length in staircases over the exemplar's short "
          f"steps; > {d.STAIRCASES:g} raises structure; -1: the exemplar's edges are not straight, not judged), "
          f"verb = verbatim_visible (> {t['verbatim']:g}), rep = repeated_share of recognisable "
          f"copies (> {t['repetition']:g}), recog = recognisability; s = seconds")
    print("photo = skimage.data.camera() crop, standing in for a non-stationary photo "
          "(no lightning photo offline)")
    photo_rows = photo_table(make=True) if args.photos else []
    conf, conf2, conf_p = confusion(rows), confusion(rows2), confusion(rows3)
    print()
    print_confusion("failure-mode suite", conf)
    print_confusion("second set", conf2)
    print_confusion("default period (cases the period changes)", conf_p)
    conf3 = photo_confusion(photo_rows) if photo_rows else None
    if conf3:
        v = conf3["verdicts"]
        print(f"photo set (structure only): {v['yes']}/{conf3['cases']} right (broken {conf3['broken']}: "
              f"hit {conf3['hit']}, missed {v['NO']}; false alarm on a clean output {conf3['false_alarm']})")
    spread = []
    extra = {"photo_set": photo_rows, "photo_confusion": conf3, "period_default": rows3,
             "period_confusion": conf_p}
    if args.no_spread:
        _write(args, rows, rows2, conf, conf2, spread, extra)
        return 0

    kinds = ["brick", "leather", "noise"]
    n_ex = exs["brick"].shape[0]
    sizes = {"efros-leung": 40 if args.quick else 56}
    spread = []
    names = ("coherence_mean", "garbage_ratio", "seam_ratio", "verbatim_share", "repeated_share")
    print(f"\nstability over {seeds} seeds, exemplars {n_ex}x{n_ex} (mean ± std; "
          "flagged = share of runs with any flag; which flags in brackets)")
    print(f"{'exemplar':10s} {'method':11s} {'out':>4s} " + " ".join(f"{n:>17s}" for n in
          ("coherence", "garbage ratio", "seam ratio", "verbatim share", "repeated share"))
          + f" {'flagged':>8s}")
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

    _write(args, rows, rows2, conf, conf2, spread, extra)
    return 0


def _write(args, rows, rows2, conf, conf2, spread, extra):
    out = ROOT / "benchmarks" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "stability.json").write_text(json.dumps(
        {"quick": args.quick, "failure_modes": rows, "second_set": rows2,
         "confusion": {"suite": conf, "second": conf2}, "seed_spread": spread, **extra},
        indent=2, default=float))
    print(f"wrote {out / 'stability.json'}")


if __name__ == "__main__":
    sys.exit(main())
