"""Fast pixel synthesizer (``synth.pixel_fast``) against the Rust peer and Efros-Leung.

    python benchmarks/bench_pixel_fast.py [--quick] [--peer PATH] [--json PATH]

Everything is measured in one run, side by side, so the ratios are comparable on
a shared machine:

* main table: 128x128 exemplars -> 512x512, time and patch coherence error of
  ``pixel_fast`` (default settings; its time includes the failure detector it
  runs at the end) and of the Rust ``texture-synthesis`` CLI 0.8.3 (default
  settings, ``generate``), run right after on the same 8-bit exemplar; the
  speed ratio peer / ours. Exemplars: crinklepaper (stochastic), walnut
  (semi-structured), nops (structured), all 128x128 natively in
  ../shared/textures, plus the bundled sample pebbles (96x96, upscaled to
  128x128 with bicubic interpolation);
* scaling of ``pixel_fast`` with output area (sides 256, 512, 1024), window
  size (5, 7, 9) and similarity-set size k (1, 4) on walnut;
* quality against the exact Efros-Leung method (``synth.efros_leung``, window
  11) on small cases (48x48 crops -> 64x64): the same coherence metric, ratio
  ours / Efros-Leung.

Patch coherence error: mean over output 7x7 patches of the RMS difference (per
pixel-channel) to the nearest exemplar 7x7 patch (``synth.metrics.
patch_coherence``, exhaustive over the exemplar, on its default seeded subset of
32768 query patches; a local exact fallback when the metrics module is absent).

Prints tables and writes benchmarks/results/pixel_fast.json. ``--quick`` runs tiny
sizes as a smoke test.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from synth import pixel_fast  # noqa: E402

SHARED = ROOT.parent / "shared" / "textures"
SHARED_NAMES = [("crinklepaper", "stochastic"), ("walnut", "semi-structured"),
                ("nops", "structured")]


def coherence(out: np.ndarray, ex: np.ndarray, patch: int = 7) -> float:
    try:
        from synth.metrics import patch_coherence
    except ImportError:
        return _coherence_local(out, ex, patch)
    return float(patch_coherence(out, ex, patch=patch)["mean"])


def _coherence_local(out, ex, patch, queries=32768, seed=0):
    """Exact nearest-patch RMS by blocked matrix products, on a seeded query subset."""
    from numpy.lib.stride_tricks import sliding_window_view as swv
    out = out if out.ndim == 3 else out[..., None]
    ex = ex if ex.ndim == 3 else ex[..., None]
    d = patch * patch * ex.shape[2]
    E = swv(ex, (patch, patch), axis=(0, 1)).reshape(-1, d).astype(np.float32)
    O = swv(out, (patch, patch), axis=(0, 1)).reshape(-1, d).astype(np.float32)
    if len(O) > queries:
        O = O[np.sort(np.random.default_rng(seed).choice(len(O), queries, replace=False))]
    e2 = (E.astype(np.float64) ** 2).sum(1)
    best = np.empty(len(O))
    for s in range(0, len(O), 2048):
        o = O[s:s + 2048]
        dist = (o.astype(np.float64) ** 2).sum(1)[:, None] + e2[None] - 2 * (o @ E.T)
        best[s:s + 2048] = dist.min(1)
    return float(np.sqrt(np.maximum(best, 0) / d).mean())


def quantize(img: np.ndarray) -> np.ndarray:
    """The exemplar as the peer sees it (8-bit), so both methods get the same input."""
    return (np.round(np.clip(img, 0, 1) * 255) / 255).astype(np.float32)


def load(name: str, side: int) -> tuple[np.ndarray, str]:
    path = SHARED / f"{name}.png"
    note = f"../shared/textures/{name}.png"
    if not path.exists():
        path = ROOT / "samples" / "pebbles.png"
        note = f"samples/pebbles.png (stand-in: {name} absent)"
    img = cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    img = img.astype(np.float32) / 255.0
    h, w = img.shape[:2]
    if min(h, w) >= side:
        img = img[:side, :side]
        note += f" crop {side}x{side}" if (h, w) != (side, side) else ""
    else:
        crop = img[: min(h, w), : min(h, w)]
        img = np.clip(cv2.resize(crop, (side, side), interpolation=cv2.INTER_CUBIC), 0, 1)
        note += f" {min(h, w)}x{min(h, w)} upscaled to {side}x{side} (bicubic)"
    return quantize(img), note


def find_peer(arg: str | None) -> str | None:
    for cand in (arg, shutil.which("texture-synthesis"),
                 os.path.expanduser("~/.cargo/bin/texture-synthesis")):
        if cand and os.path.isfile(cand) and os.access(cand, os.X_OK):
            return cand
    return None


def run_peer(peer: str, ex: np.ndarray, side: int, tmp: Path) -> tuple[float, np.ndarray]:
    src, dst = tmp / "ex.png", tmp / "out.png"
    cv2.imwrite(str(src), cv2.cvtColor((ex * 255).round().astype(np.uint8), cv2.COLOR_RGB2BGR))
    if dst.exists():
        dst.unlink()
    t0 = time.perf_counter()
    subprocess.run([peer, "--out-size", f"{side}x{side}", "--no-progress", "-o", str(dst),
                    "generate", str(src)], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    elapsed = time.perf_counter() - t0
    out = cv2.cvtColor(cv2.imread(str(dst), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    return elapsed, out.astype(np.float32) / 255.0


def timed(ex, side, **kw):
    t0 = time.perf_counter()
    res = pixel_fast(ex, side, **kw)
    return time.perf_counter() - t0, res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes (smoke run)")
    ap.add_argument("--peer", default=None, help="path of the texture-synthesis binary "
                    "(default: found on PATH or in ~/.cargo/bin)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results" / "pixel_fast.json"),
                    help="output JSON (default: %(default)s)")
    args = ap.parse_args(argv)

    ex_side, out_side = (48, 96) if args.quick else (128, 512)
    scale_sides = (64, 128, 192) if args.quick else (256, 512, 1024)
    windows = (5, 7) if args.quick else (5, 7, 9)
    el_ex, el_out = (24, 32) if args.quick else (48, 64)
    names = SHARED_NAMES[:2] if args.quick else SHARED_NAMES + [("pebbles", "bundled sample")]

    peer = find_peer(args.peer)
    report = {
        "machine": f"{platform.node()} {platform.machine()}, {os.cpu_count()} CPUs, "
                   f"Python {platform.python_version()}, NumPy {np.__version__}",
        "quick": args.quick, "exemplar_side": ex_side, "output_side": out_side,
        "peer": peer or None,
        "peer_settings": "texture-synthesis 0.8.3 defaults: generate --out-size WxH",
        "metric": "patch coherence error, 7x7, mean RMS per pixel-channel",
        "main": [], "scaling_area": [], "scaling_window": [], "scaling_k": [],
        "vs_efros_leung": [],
    }
    if peer is None:
        print("texture-synthesis not found (pass --peer PATH): peer columns skipped")

    print(f"\n== {ex_side}x{ex_side} -> {out_side}x{out_side} ==")
    print(f"{'exemplar':14s} {'kind':16s} {'ours s':>7s} {'ours coh':>9s} "
          f"{'peer s':>7s} {'peer coh':>9s} {'speed x':>8s} {'coh ratio':>9s}  flags")
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for name, kind in names:
            if name == "pebbles":
                img = cv2.cvtColor(cv2.imread(str(ROOT / "samples" / "pebbles.png")),
                                   cv2.COLOR_BGR2RGB).astype(np.float32) / 255
                ex = quantize(np.clip(cv2.resize(img, (ex_side, ex_side),
                                                 interpolation=cv2.INTER_CUBIC), 0, 1))
                note = f"samples/pebbles.png 96x96 upscaled to {ex_side}x{ex_side} (bicubic)"
            else:
                ex, note = load(name, ex_side)
            t_ours, res = timed(ex, out_side, seed=0)
            row = {"exemplar": name, "kind": kind, "source": note, "ours_s": t_ours,
                   "ours_coherence": coherence(res.image, ex),
                   "ours_flags": res.flags, "ours_diagnostics": {
                       k: v for k, v in res.diagnostics.items() if k != "failure_scores"}}
            if peer:
                t_peer, out = run_peer(peer, ex, out_side, tmp)
                row.update(peer_s=t_peer, peer_coherence=coherence(out, ex),
                           speed_ratio=t_peer / t_ours)
                row["coherence_ratio"] = row["ours_coherence"] / row["peer_coherence"]
            report["main"].append(row)
            flags = ",".join(k for k, v in res.flags.items() if v) or "-"
            peer_cols = (f"{row['peer_s']:7.2f} {row['peer_coherence']:9.4f} "
                         f"{row['speed_ratio']:8.1f} {row['coherence_ratio']:9.2f}"
                         if peer else f"{'-':>7s} {'-':>9s} {'-':>8s} {'-':>9s}")
            print(f"{name:14s} {kind:16s} {t_ours:7.2f} {row['ours_coherence']:9.4f} "
                  f"{peer_cols}  {flags}", flush=True)

    ex, _ = load("walnut", ex_side)
    print(f"\n== scaling with output area (walnut {ex_side}x{ex_side}, window 7) ==")
    base = None
    for side in scale_sides:
        t, res = timed(ex, side, seed=0)
        base = base or t / side**2
        rel = t / side**2 / base
        report["scaling_area"].append({"side": side, "seconds": t, "per_pixel_vs_first": rel})
        print(f"{side:5d}x{side:<5d} {t:7.2f} s   time per pixel x{rel:.2f} of the smallest")

    print(f"\n== scaling with window size (walnut, {out_side}x{out_side}) ==")
    for win in windows:
        t, res = timed(ex, out_side, window=win, seed=0)
        c = coherence(res.image, ex)
        report["scaling_window"].append({"window": win, "seconds": t, "coherence": c})
        print(f"window {win:2d}: {t:7.2f} s  coherence {c:.4f}")

    print(f"\n== similarity-set size k (walnut, {out_side}x{out_side}) ==")
    for kk in (1, 4):
        t, res = timed(ex, out_side, k=kk, seed=0)
        c = coherence(res.image, ex)
        report["scaling_k"].append({"k": kk, "seconds": t, "coherence": c,
                                    "coherent_fraction": res.diagnostics["coherent_fraction"]})
        print(f"k {kk}: {t:7.2f} s  coherence {c:.4f}  coherent choices "
              f"{res.diagnostics['coherent_fraction']:.3f}")

    try:
        from synth import efros_leung
    except ImportError:
        efros_leung = None
        print("\nsynth.efros_leung absent: quality comparison skipped")
    if efros_leung is not None:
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

    if report["main"] and peer:
        sp = [r["speed_ratio"] for r in report["main"]]
        cr = [r["coherence_ratio"] for r in report["main"]]
        report["summary"] = {"min_speed_ratio": min(sp), "max_coherence_ratio": max(cr)}
        print(f"\nspeed ratio peer/ours: min {min(sp):.1f}x; "
              f"coherence ours/peer: max {max(cr):.2f}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
