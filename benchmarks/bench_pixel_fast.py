"""Fast pixel synthesizer (``synth.pixel_fast``) against the Rust peer and Efros-Leung.

    python benchmarks/bench_pixel_fast.py [--quick] [--peer PATH] [--shared DIR] [--json PATH]
                                          [--figures DIR] [--only NAME[,NAME...]] [--smoke-seeds N]

Everything is measured in one run, side by side, so the ratios are comparable on
a shared machine:

* main table: exemplars -> 512x512 (128 px ones; the small GIMP patterns at their
  own size), and two 1024x1024 rows (a 300 px crop of a concrete photo and a
  400 px smoke-like soft image with a rare strong colour, generated here, so no
  licence is involved). Per exemplar: time of ``pixel_fast`` (defaults; its
  time includes the failure detector it runs at the end) and of the Rust
  ``texture-synthesis`` CLI 0.8.3 (defaults, ``generate``, seed 0) on the same
  8-bit exemplar, their ratio, and patch coherence and completeness of both,
  plus those of the previous pixel-fast algorithm ("before": colour-only
  neighbourhoods, random-pixel coarsest level, no occurrence penalty), so the
  table is the before/after ablation too. ``ok`` marks an exemplar where ours is
  no worse than the peer on both metrics. Exemplars: crinklepaper (stochastic),
  walnut, nops, pebbles (bundled sample, upscaled), and the structured brick,
  parquet (parque1), bluesquares (crop 100) from ../shared/textures; a metal
  grid (floor_holes, crop 128), panels (stone_blocks crop 128; concrete_stained,
  brick_red downscaled to 128 with area averaging) from ../shared/materials;
* scaling of ``pixel_fast`` with output area (sides 256, 512, 1024), window
  size (5, 7, 9) and similarity-set size k (1, 4) on walnut;
* quality against the exact Efros-Leung method (``synth.efros_leung``, window
  11) on small cases (48x48 crops -> 64x64): the same coherence metric, ratio
  ours / Efros-Leung.

Patch coherence: mean over output 7x7 patches of the RMS difference (per
pixel-channel) to the nearest exemplar patch (``synth.metrics.patch_coherence``);
completeness: the same from exemplar patches to the nearest output patch
(``synth.metrics.patch_completeness``), both on their default seeded subsets;
content-matched: ``synth.metrics.class_matched_quality`` (k = 4 appearance classes of
the exemplar, each class at the exemplar's share, a missing share charged its
completeness), and whether each class's output share is within 1.5x of the
exemplar's wherever the peer's is (``shares``).

Prints tables and writes benchmarks/results/pixel_fast.json; ``--figures DIR``
also writes the before / after / peer picture strips of the structured cases
(docs/pixel_fast_structured.png, docs/pixel_fast_smoke.png in the README).
``--quick`` runs tiny sizes as a smoke test; ``--only smoke`` (comma-separated
names) runs just those rows of the main table and skips the other sections.
``--goal`` measures issue 23's class-matched goal on every exemplar of the main table (smoke
included, at their full sizes; with ``--quick``, the quick sizes): pixel-fast's class-matched
coherence against the peer's, and each class's share (output over exemplar) of both, with a
``goal`` column (matched coherence <= the peer's and ``shares`` ok); it skips the "before" runs
and the other sections, and ``--peer-cache DIR`` keeps the peer's outputs between runs (keyed by
the exemplar's bytes, the size and the seed).
``--smoke-seeds 4`` adds the smoke case at seeds 0-3, ours and the peer, with the
coherence split by content class (orange, grey, faint fringe, white) and the
content-matched coherence: the class errors weighted by the exemplar's class
shares, which an output cannot lower by placing less of the rare content.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from figures import save_palette_png  # noqa: E402
from synth import pixel_fast  # noqa: E402
from texsynth.io import read_rgb  # noqa: E402
from texsynth.peer import find_peer, run_peer  # noqa: E402

_PF = importlib.import_module(pixel_fast.__module__)  # the implementing module
SHARED = ROOT.parent / "shared" / "textures"
SHARED_NAMES = [("crinklepaper", "stochastic"), ("walnut", "semi-structured"),
                ("nops", "structured")]
#: (name, kind, file under ../shared, how it becomes the exemplar, output side).
MAIN_CASES = [
    ("crinklepaper", "stochastic", "textures/crinklepaper.png", "crop128", 512),
    ("walnut", "semi-structured", "textures/walnut.png", "crop128", 512),
    ("nops", "structured", "textures/nops.png", "crop128", 512),
    ("pebbles", "bundled sample", None, "pebbles", 512),
    ("brick", "bricks", "textures/brick.png", "native", 512),
    ("parque1", "parquet", "textures/parque1.png", "native", 512),
    ("bluesquares", "grid of squares", "textures/bluesquares.png", "crop100", 512),
    ("floor_holes", "metal grid", "materials/floor_holes/color.png", "crop128", 512),
    ("stone_blocks", "panels", "materials/stone_blocks/color.png", "crop128", 512),
    ("concrete_stained", "panels, grooves", "materials/concrete_stained/color.png", "down128", 512),
    ("brick_red", "bricks (photo)", "materials/brick_red/color.png", "down128", 512),
    ("concrete", "photo, 300 px", "materials/concrete/color.png", "crop300", 1024),
    ("smoke", "soft, rare colour", None, "smoke400", 1024),
]
#: Cases shown in the README's before/after figure.
FIGURE_CASES = ["brick", "parque1", "floor_holes", "stone_blocks", "concrete_stained"]


def coherence(out: np.ndarray, ex: np.ndarray, patch: int = 7) -> float:
    from synth.metrics import patch_coherence

    return float(patch_coherence(out, ex, patch=patch)["mean"])


def quantize(img: np.ndarray) -> np.ndarray:
    """The exemplar as the peer sees it (8-bit), so both methods get the same input."""
    return (np.round(np.clip(img, 0, 1) * 255) / 255).astype(np.float32)


def smoke_image(side: int = 400, seed: int = 0) -> np.ndarray:
    """A smoke-like soft image: grey wisps (smooth fractal noise) on a near-white
    background, with two or three rare strong orange puffs (about 4% of the
    area). Generated, so free of any licence; a 400 px one is what the issue
    asks pixel-fast to synthesize at 1024 without washing the orange out."""
    rng = np.random.default_rng(seed)

    def fractal(base, octaves, decay, blur):
        acc = np.zeros((side, side), np.float32)
        for o in range(octaves):
            n = rng.standard_normal((base * 2**o, base * 2**o)).astype(np.float32)
            n = cv2.resize(n, (side, side), interpolation=cv2.INTER_CUBIC)
            acc += (cv2.GaussianBlur(n, (0, 0), blur) if blur else n) * decay**o
        return (acc - acc.mean()) / acc.std()

    dens = np.clip((fractal(4, 6, 0.55, 2.0) - 0.3) / 2.0, 0, 1) ** 1.2
    rare = np.clip((fractal(3, 4, 0.5, 0) - 1.5) / 0.5, 0, 1)
    white, grey = np.array([0.96, 0.96, 0.95]), np.array([0.35, 0.37, 0.42])
    orange = np.array([0.90, 0.30, 0.05])
    img = white * (1 - dens[..., None]) + grey * dens[..., None]
    img = img * (1 - rare[..., None]) + orange * rare[..., None]
    return quantize(img.astype(np.float32))


def load_case(shared: Path, file: str | None, how: str) -> tuple[np.ndarray | None, str]:
    """An exemplar of MAIN_CASES (None when its ../shared file is absent)."""
    if how == "smoke400":
        return smoke_image(400), "generated smoke-like image, 400x400 (smoke_image)"
    if how == "pebbles":
        img = cv2.cvtColor(cv2.imread(str(ROOT / "samples" / "pebbles.png")),
                           cv2.COLOR_BGR2RGB).astype(np.float32) / 255
        return (quantize(np.clip(cv2.resize(img, (128, 128), interpolation=cv2.INTER_CUBIC), 0, 1)),
                "samples/pebbles.png 96x96 upscaled to 128x128 (bicubic)")
    path = shared / file
    if not path.exists():
        return None, f"../shared/{file} absent"
    img = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    img = img.astype(np.float32) / 255.0
    note = f"../shared/{file}"
    if how.startswith("crop"):
        side = int(how[4:])
        img, note = img[:side, :side], note + f" crop {side}x{side}"
    elif how.startswith("down"):
        side = int(how[4:])
        img = np.clip(cv2.resize(img, (side, side), interpolation=cv2.INTER_AREA), 0, 1)
        note += f" area-downscaled to {side}x{side}"
    return quantize(np.ascontiguousarray(img)), note


#: The module settings that reproduce pixel-fast before appearance space (the
#: step module that reads each, None for the core).
_BEFORE = ((("levels", "_APP_DIMS"), 0), ((None, "_OCCURRENCE"), 0.0), ((None, "_INIT_BLOCK"), 0.0),
           (("search", "_EXHAUSTIVE_PAIRS"), 0))


def _step(name):
    """The implementing module, or its step module ``name`` beside it."""
    return _PF if name is None else importlib.import_module(_PF.__name__.rsplit(".", 1)[0] + "." + name)


class previous_algorithm:
    """Context: pixel-fast as it was before appearance space (colour-only
    neighbourhoods, random-pixel coarsest level, no occurrence penalty)."""

    def __enter__(self):
        self.saved = {k: getattr(_step(k[0]), k[1]) for k, _ in _BEFORE}
        for k, v in _BEFORE:
            setattr(_step(k[0]), k[1], v)

    def __exit__(self, *exc):
        for k, v in self.saved.items():
            setattr(_step(k[0]), k[1], v)


def class_quality(out: np.ndarray, ex: np.ndarray) -> dict:
    """Content-matched coherence and completeness (synth.metrics.class_matched_quality, k = 4)."""
    from synth.metrics import class_matched_quality

    return class_matched_quality(out, ex, k=4)


def shares_ok(ours: dict, peer: dict, factor: float = 1.5) -> bool:
    """Each class's output share within ``factor`` of the exemplar's wherever the peer's is (issue 23)."""
    def within(r):
        return 1 / factor <= r <= factor

    return all(within(o) or not within(p) for o, p in zip(ours["share_ratio"], peer["share_ratio"]))


def completeness(out: np.ndarray, ex: np.ndarray, patch: int = 7) -> float:
    from synth.metrics import patch_completeness
    return float(patch_completeness(out, ex, patch=patch)["mean"])


def to_u8(img: np.ndarray) -> np.ndarray:
    return cv2.cvtColor((np.clip(img, 0, 1) * 255).round().astype(np.uint8), cv2.COLOR_RGB2BGR)


def figure_strip(ex, panels, crop: int) -> np.ndarray:
    """Exemplar (at its own scale, padded) then each output's top-left crop (no
    larger than the smallest output, as in a ``--quick`` run)."""
    crop = min([crop] + [min(p.shape[:2]) for p in panels])
    gap = np.full((crop, 4, 3), 255, np.uint8)
    e = to_u8(ex[:crop, :crop])
    e = np.pad(e, ((0, crop - e.shape[0]), (0, crop - e.shape[1]), (0, 0)), constant_values=255)
    row = [e]
    for img in panels:
        row += [gap, to_u8(img[:crop, :crop])]
    return np.hstack(row)


def load(name: str, side: int) -> tuple[np.ndarray, str]:
    path = SHARED / f"{name}.png"
    note = f"../shared/textures/{name}.png"
    if not path.exists():
        path = ROOT / "samples" / "pebbles.png"
        note = f"samples/pebbles.png (stand-in: {name} absent)"
    img = read_rgb(path)
    h, w = img.shape[:2]
    if min(h, w) >= side:
        img = img[:side, :side]
        note += f" crop {side}x{side}" if (h, w) != (side, side) else ""
    else:
        crop = img[: min(h, w), : min(h, w)]
        img = np.clip(cv2.resize(crop, (side, side), interpolation=cv2.INTER_CUBIC), 0, 1)
        note += f" {min(h, w)}x{min(h, w)} upscaled to {side}x{side} (bicubic)"
    return quantize(img), note


def peer_run(peer: str, ex: np.ndarray, side: int, cache: str | None = None) -> tuple[float, np.ndarray]:
    """The peer (texsynth.peer) with default settings: wall time and image.

    With ``cache`` (a folder) the image and time are kept there under a hash of the
    exemplar's bytes and the size, and read back on the next run: the peer is the
    slowest part of a run, and its output does not depend on our code.
    """
    path = None
    if cache:
        import hashlib

        key = hashlib.sha1(ex.tobytes() + repr((ex.shape, side, 0)).encode()).hexdigest()[:16]
        path = Path(cache) / f"peer_{key}.npz"
        if path.is_file():
            z = np.load(path)
            return float(z["elapsed"]), z["image"]
    res = run_peer(ex, (side, side), binary=peer, timeout=PEER_TIMEOUT)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, image=res.image, elapsed=res.elapsed)
    return res.elapsed, res.image


#: Seconds the peer may take for one output (its 1024 px rows take minutes on a loaded machine).
PEER_TIMEOUT = 3600.0


def class_goal_table(rows: list[dict]) -> None:
    """Issue 23's class-matched goal per exemplar: ours against the peer, and each class's share ratio."""
    print("\n== class-matched goal (synth.metrics.class_matched_quality, k = 4): pixel-fast vs the peer ==")
    print("share ratio = class's output share / exemplar share, ours | peer; '*' marks a class outside "
          "1/1.5-1.5x while the peer's is within (a fail)")
    print(f"{'exemplar':17s} {'size':>9s} {'matched':>8s} {'peer':>8s} {'ratio':>6s} | "
          f"{'exemplar shares':27s} | {'share ratios ours | peer':49s} | goal")
    for r in rows:
        o, p = r["ours_classes"], r["peer_classes"]

        def within(v):
            return 1 / 1.5 <= v <= 1.5

        ratios = "  ".join(f"{a:4.2f}|{b:4.2f}{'*' if within(b) and not within(a) else ' '}"
                          for a, b in zip(o["share_ratio"], p["share_ratio"]))
        shares = " ".join(f"{e:.3f}" for e in o["exemplar_shares"])
        size = f"{r['exemplar_shape'][0]}->{r['output_side']}"
        print(f"{r['exemplar']:17s} {size:>9s} {o['coherence_matched']:8.5f} {p['coherence_matched']:8.5f} "
              f"{r['class_coherence_ratio']:6.2f} | {shares:27s} | {ratios:49s} | "
              f"{'met' if r['class_goal'] else 'FAIL'}")
    met = sum(r["class_goal"] for r in rows)
    print(f"class-matched goal met on {met} of {len(rows)} exemplars")


def timed(ex, side, **kw):
    t0 = time.perf_counter()
    res = pixel_fast(ex, side, **kw)
    return time.perf_counter() - t0, res


def write_figures(folder: Path, figures: dict) -> None:
    """The README's pictures: per structured case a strip exemplar | before |
    ours | peer (160 px crops at 1:1), and the smoke case (256 px crops)."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in FIGURE_CASES:
        if name in figures:
            ex, before, ours, out = figures[name]
            rows.append(figure_strip(ex, [p for p in (before, ours, out) if p is not None], 160))
            rows.append(np.full((4, rows[-1].shape[1], 3), 255, np.uint8))
    if rows:
        save_palette_png(folder / "pixel_fast_structured.png", np.vstack(rows[:-1])[..., ::-1])
    if "smoke" in figures:
        ex, before, ours, out = figures["smoke"]
        panels = [cv2.resize(p, (256, 256), interpolation=cv2.INTER_AREA)
                  for p in (before, ours, out) if p is not None]
        strip = figure_strip(cv2.resize(ex, (256, 256), interpolation=cv2.INTER_AREA), panels, 256)
        save_palette_png(folder / "pixel_fast_smoke.png", strip[..., ::-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke run)")
    ap.add_argument("--peer", default=None, help="path of the texture-synthesis binary "
                    "(default: found on PATH or in ~/.cargo/bin)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results" / "pixel_fast.json"),
                    help="output JSON (default: %(default)s)")
    ap.add_argument("--shared", default=str(ROOT.parent / "shared"),
                    help="the shared textures/materials folder (default: %(default)s)")
    ap.add_argument("--figures", default=None,
                    help="folder for the README's before/after/peer figures (default: none)")
    ap.add_argument("--smoke-seeds", type=int, default=0, metavar="N",
                    help="also run the smoke case at seeds 0..N-1, ours and the peer, with coherence "
                         "per content class (default: 0, off)")
    ap.add_argument("--only", default=None,
                    help="comma-separated exemplar names: just those main-table rows (default: all)")
    ap.add_argument("--goal", action="store_true",
                    help="issue 23's class-matched goal on every main-table exemplar (or --only's): "
                         "no 'before' runs, no other sections (default: off)")
    ap.add_argument("--peer-cache", default=None, metavar="DIR",
                    help="keep the peer's outputs here and reuse them (default: none, always run)")
    args = ap.parse_args(argv)
    global SHARED
    shared = Path(args.shared)
    SHARED = shared / "textures"

    ex_side, out_side = (48, 96) if args.quick else (128, 512)
    scale_sides = (64, 128, 192) if args.quick else (256, 512, 1024)
    windows = (5, 7) if args.quick else (5, 7, 9)
    el_ex, el_out = (24, 32) if args.quick else (48, 64)
    cases = MAIN_CASES[:2] + MAIN_CASES[6:7] if args.quick and not args.goal else MAIN_CASES
    if args.only:
        names = args.only.split(",")
        unknown = sorted(set(names) - {c[0] for c in MAIN_CASES})
        if unknown:
            ap.error(f"--only: unknown exemplar {', '.join(unknown)}")
        cases = [c for c in MAIN_CASES if c[0] in names]

    peer = find_peer(args.peer)
    report = {
        "machine": f"{platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, "
                   f"Python {platform.python_version()}, NumPy {np.__version__}",
        "quick": args.quick, "exemplar_side": ex_side, "output_side": out_side,
        "peer": peer or None,
        "peer_settings": "texture-synthesis 0.8.3 defaults: generate --out-size WxH --seed 0",
        "metric": "patch coherence and completeness, 7x7, mean RMS per pixel-channel",
        "main": [], "scaling_area": [], "threads": [], "scaling_window": [], "scaling_k": [],
        "vs_efros_leung": [], "smoke_seeds": [],
    }
    if peer is None:
        print("texture-synthesis not found (pass --peer PATH): peer columns skipped")

    print("\n== pixel-fast (before -> ours) vs the peer; coherence / completeness, lower is better ==")
    print(f"{'exemplar':17s} {'kind':18s} {'size':>12s} {'ours s':>6s} {'peer s':>6s} "
          f"{'speed':>6s} | {'coh bef':>7s} {'ours':>7s} {'peer':>7s} | {'comp bef':>8s} "
          f"{'ours':>7s} {'peer':>7s} | {'matched':>7s} {'peer':>7s} shares | ok  flags")
    figures: dict[str, tuple] = {}
    for name, kind, file, how, side in cases:
        ex, note = load_case(shared, file, how)
        if ex is None:
            print(f"{name:17s} skipped: {note}")
            continue
        if args.quick:
            ex, side = ex[:48, :48], 96
        if args.goal:
            t_before, before = float("nan"), None
        else:
            with previous_algorithm():
                t_before, before = timed(ex, side, seed=0)
        t_ours, res = timed(ex, side, seed=0)
        size = f"{ex.shape[0]}->{side}"
        row = {"exemplar": name, "kind": kind, "source": note, "exemplar_shape": list(ex.shape),
               "output_side": side, "ours_s": t_ours, "before_s": t_before,
               "ours_coherence": coherence(res.image, ex),
               "ours_completeness": completeness(res.image, ex),
               "before_coherence": float("nan") if before is None else coherence(before.image, ex),
               "before_completeness": float("nan") if before is None else completeness(before.image, ex),
               "ours_classes": class_quality(res.image, ex),
               "ours_flags": res.flags, "ours_diagnostics": {
                   k: v for k, v in res.diagnostics.items() if k != "failure_scores"}}
        out = None
        if peer:
            t_peer, out = peer_run(peer, ex, side, args.peer_cache)
            row.update(peer_s=t_peer, peer_coherence=coherence(out, ex),
                       peer_completeness=completeness(out, ex), speed_ratio=t_peer / t_ours,
                       peer_classes=class_quality(out, ex))
            row["class_coherence_ratio"] = (row["ours_classes"]["coherence_matched"]
                                            / row["peer_classes"]["coherence_matched"])
            row["shares_ok"] = shares_ok(row["ours_classes"], row["peer_classes"])
            row["class_goal"] = bool(row["class_coherence_ratio"] <= 1.0 and row["shares_ok"])
            row["coherence_ratio"] = row["ours_coherence"] / row["peer_coherence"]
            row["completeness_ratio"] = row["ours_completeness"] / row["peer_completeness"]
            row["no_worse_than_peer"] = bool(row["coherence_ratio"] <= 1.0
                                             and row["completeness_ratio"] <= 1.0)
        report["main"].append(row)
        if (name in FIGURE_CASES or name == "smoke") and before is not None:
            figures[name] = (ex, before.image, res.image, out)
        flags = ",".join(k for k, v in res.flags.items() if v) or "-"
        if peer:
            pc = (f"{row['peer_s']:6.1f} {row['speed_ratio']:5.1f}x | "
                  f"{row['before_coherence']:7.4f} {row['ours_coherence']:7.4f} "
                  f"{row['peer_coherence']:7.4f} | {row['before_completeness']:8.4f} "
                  f"{row['ours_completeness']:7.4f} {row['peer_completeness']:7.4f} | "
                  f"{row['ours_classes']['coherence_matched']:7.4f} "
                  f"{row['peer_classes']['coherence_matched']:7.4f} {'ok' if row['shares_ok'] else 'NO':>6s} | "
                  f"{'yes' if row['no_worse_than_peer'] else 'NO ':3s}")
        else:
            pc = (f"{'-':>6s} {'-':>6s} | {row['before_coherence']:7.4f} "
                  f"{row['ours_coherence']:7.4f} {'-':>7s} | {row['before_completeness']:8.4f} "
                  f"{row['ours_completeness']:7.4f} {'-':>7s} | "
                  f"{row['ours_classes']['coherence_matched']:7.4f} {'-':>7s} {'-':>6s} | -  ")
        print(f"{name:17s} {kind:18s} {size:>12s} {t_ours:6.2f} {pc}  {flags}", flush=True)

    if args.figures and figures:
        write_figures(Path(args.figures), figures)

    if args.smoke_seeds > 0:
        smoke_by_seed(report, peer, args.smoke_seeds, 256 if args.quick else 1024)
    if args.goal and peer:
        class_goal_table(report["main"])
    if args.only or args.goal:
        return _finish(report, args, peer)
    ex, _ = load("walnut", ex_side)
    print(f"\n== scaling with output area (walnut {ex_side}x{ex_side}, window 7) ==")
    base = None
    for side in scale_sides:
        t, res = timed(ex, side, seed=0)
        base = base or t / side**2
        rel = t / side**2 / base
        report["scaling_area"].append({"side": side, "seconds": t, "per_pixel_vs_first": rel})
        print(f"{side:5d}x{side:<5d} {t:7.2f} s   time per pixel x{rel:.2f} of the smallest")

    from texcore.blas import set_threads

    big = scale_sides[-1]
    print(f"\n== correction threads (walnut {ex_side} -> {big}, best of 2; the same bytes) ==")
    first = None
    for threads in (1, 2):
        set_threads(threads)
        t, res = min((timed(ex, big, seed=0) for _ in range(2)), key=lambda tr: tr[0])
        digest = res.image.tobytes()
        first = first or (t, digest)
        report["threads"].append({"threads": threads, "seconds": t, "speedup": first[0] / t,
                                  "same_bytes": digest == first[1]})
        print(f"threads {threads}: {t:7.2f} s  x{first[0] / t:.2f}  same bytes {digest == first[1]}")
    set_threads(None)

    print(f"\n== scaling with window size (walnut, {out_side}x{out_side}) ==")
    for win in windows:
        t, res = timed(ex, out_side, window=win, seed=0)
        c = coherence(res.image, ex)
        report["scaling_window"].append({"window": win, "seconds": t, "coherence": c})
        print(f"window {win:2d}: {t:7.2f} s  coherence {c:.4f}")

    print(f"\n== similarity-set size k (walnut, {out_side}x{out_side}) ==")
    for kk in (1, 4):
        t, res = timed(ex, out_side, candidates=kk, seed=0)
        c = coherence(res.image, ex)
        report["scaling_k"].append({"k": kk, "seconds": t, "coherence": c,
                                    "coherent_fraction": res.diagnostics["coherent_fraction"]})
        print(f"k {kk}: {t:7.2f} s  coherence {c:.4f}  coherent choices "
              f"{res.diagnostics['coherent_fraction']:.3f}")

    from synth import efros_leung

    print(f"\n== quality vs exact Efros-Leung (window 11), "
          f"{el_ex}x{el_ex} -> {el_out}x{el_out} ==")
    for name, _ in SHARED_NAMES:
        exs, _ = load(name, el_ex)
        t0 = time.perf_counter()
        ref = efros_leung(exs, el_out, seed=0)
        t_el = time.perf_counter() - t0
        t_o, ours = timed(exs, el_out, seed=0)
        c_el, c_o = coherence(ref.image, exs), coherence(ours.image, exs)
        report["vs_efros_leung"].append({"exemplar": name, "efros_leung_s": t_el,
                                         "ours_s": t_o, "efros_leung_coherence": c_el,
                                         "ours_coherence": c_o, "ratio": c_o / c_el})
        print(f"{name:14s} EL {t_el:6.2f} s coh {c_el:.4f} | ours {t_o:5.2f} s coh {c_o:.4f}"
              f" | ratio {c_o / c_el:.2f}", flush=True)
    return _finish(report, args, peer)


#: Content classes of a 7x7 patch of the smoke image: it holds an orange pixel (R - B > 0.4), else a
#: grey one (mean below 0.8), else a faint one (a channel more than 0.03 off the background's white),
#: else it is white background.
SMOKE_CLASSES = ("orange", "grey", "faint", "white")
_SMOKE_WHITE = np.array([0.96, 0.96, 0.95], np.float32)


def smoke_classes(img: np.ndarray, ys: np.ndarray, xs: np.ndarray, patch: int = 7) -> np.ndarray:
    """Class index (SMOKE_CLASSES) of the patches at top-left corners ``(ys, xs)``."""
    from numpy.lib.stride_tricks import sliding_window_view

    def touches(mask):
        return sliding_window_view(mask, (patch, patch)).any(axis=(-1, -2))[ys, xs]

    orange = (img[..., 0] - img[..., 2]) > 0.4
    grey = img.mean(axis=-1) < 0.8
    faint = np.abs(img - _SMOKE_WHITE).max(axis=-1) > 0.03
    return np.where(touches(orange), 0, np.where(touches(grey), 1, np.where(touches(faint), 2, 3)))


def class_coherence(out: np.ndarray, ex: np.ndarray, ex_share: np.ndarray, patch: int = 7) -> dict:
    """Patch coherence (the same sampled patches as ``coherence``) split by content class: each
    class's share of the output's patches and its mean error, and the *content-matched* coherence
    (the class errors weighted by the exemplar's class shares): what the output's seams would cost
    with the exemplar's mix of content, so an output that places less of the rare content does not
    score better for that alone. None when a class holds under 0.1 % of the output's patches (its
    error is then unknown, not 0)."""
    from synth.metrics import patch_coherence

    res = patch_coherence(out, ex, patch=patch, per_patch=True)
    dist = res["distances"]
    cls = smoke_classes(out, *res["corners"], patch)
    n = len(SMOKE_CLASSES)
    share = np.bincount(cls, minlength=n) / len(cls)
    err = np.array([dist[cls == k].mean() if (cls == k).any() else np.nan for k in range(n)])
    matched = float((ex_share * err).sum()) if (share >= 1e-3).all() else None
    return {"coherence": float(dist.mean()), "shares": dict(zip(SMOKE_CLASSES, share.tolist())),
            "errors": {c: None if np.isnan(e) else float(e) for c, e in zip(SMOKE_CLASSES, err)},
            "content_matched": matched}


def smoke_by_seed(report: dict, peer, seeds: int, side: int) -> None:
    """The smoke case at seeds 0..seeds-1, ours and the peer (same seed): coherence and completeness,
    and coherence per content class (``class_coherence``)."""
    ex = smoke_image(400)
    h, w = ex.shape[0] - 7 + 1, ex.shape[1] - 7 + 1  # every 7x7 patch
    ys, xs = np.divmod(np.arange(h * w), w)
    ex_share = np.bincount(smoke_classes(ex, ys, xs), minlength=len(SMOKE_CLASSES)) / (h * w)
    shares = ", ".join(f"{c} {v:.3f}" for c, v in zip(SMOKE_CLASSES, ex_share))
    print(f"\n== smoke 400 -> {side} over seeds 0-{seeds - 1}: coherence by content class "
          f"(share of patches / mean error x 1e-4; the exemplar's shares: {shares}) ==")
    print(f"{'method':6s} {'seed':>4s} | {'coh':>7s} {'comp':>7s} | "
          + " ".join(f"{c:>13s}" for c in SMOKE_CLASSES) + " | matched")
    for seed in range(seeds):
        runs = [("ours", pixel_fast(ex, side, seed=seed).image)]
        if peer:
            runs.append(("peer", run_peer(ex, (side, side), binary=peer, seed=seed).image))
        for who, img in runs:
            row = dict(class_coherence(img, ex, ex_share), method=who, seed=seed,
                       completeness=completeness(img, ex))
            report["smoke_seeds"].append(row)
            cells = " ".join(f"{row['shares'][c]:5.3f} /" + ("     -" if row["errors"][c] is None
                                                              else f"{row['errors'][c] * 1e4:6.1f}")
                             for c in SMOKE_CLASSES)
            matched = row["content_matched"]
            print(f"{who:6s} {seed:4d} | {row['coherence']:7.5f} {row['completeness']:7.5f} | {cells} | "
                  + ("-" if matched is None else f"{matched:.5f}"), flush=True)


def _finish(report: dict, args, peer) -> int:
    """Summary line and JSON."""
    if report["main"] and peer:
        main_rows = report["main"]
        sp = {r["exemplar"]: r["speed_ratio"] for r in main_rows}
        worse = [r["exemplar"] for r in main_rows if not r["no_worse_than_peer"]]
        report["summary"] = {
            "min_speed_ratio_512": min((v for r in main_rows if r["output_side"] == 512
                                        for v in [sp[r["exemplar"]]]), default=None),
            "min_speed_ratio_1024": min((v for r in main_rows if r["output_side"] == 1024
                                         for v in [sp[r["exemplar"]]]), default=None),
            "max_coherence_ratio": max(r["coherence_ratio"] for r in main_rows),
            "max_completeness_ratio": max(r["completeness_ratio"] for r in main_rows),
            "max_class_coherence_ratio": max(r["class_coherence_ratio"] for r in main_rows),
            "shares_not_ok": [r["exemplar"] for r in main_rows if not r["shares_ok"]],
            "class_goal_not_met": [r["exemplar"] for r in main_rows if not r["class_goal"]],
            "worse_than_peer": worse,
        }
        sm = report["summary"]
        print(f"\nspeed ratio peer/ours: min {sm['min_speed_ratio_512'] or float('nan'):.1f}x at 512, "
              f"{sm['min_speed_ratio_1024'] or float('nan'):.1f}x at 1024; ours/peer: coherence max "
              f"{sm['max_coherence_ratio']:.2f}, completeness max {sm['max_completeness_ratio']:.2f}, "
              f"class-matched coherence max {sm['max_class_coherence_ratio']:.2f}; worse than the peer on: "
              f"{', '.join(worse) or 'none'}; class shares off (> 1.5x where the peer's are not) on: "
              f"{', '.join(sm['shares_not_ok']) or 'none'}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
