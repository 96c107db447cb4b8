"""Real photographs at production sizes: graph cut, the other methods and the peer side by side.

For each photo (scikit-image's CC0 ``brick``, ``grass``, ``gravel`` at their
full 512x512, grey; a soft photo made by upscaling a 128 px gravel crop 4x;
../shared/materials colour maps when present) and each method

* ``graphcut``      the default: the whole exemplar as the patch, Poisson blend;
* ``graphcut-old``  the former default (patch min(64, half side), no blend);
* ``quilting``, ``pixel-fast`` with their defaults;
* ``texture-synthesis`` the Rust peer 0.8.3 with its defaults (``--tiling`` when tileable),

at 1024x1024 and at 2048x2048 tileable, it records: wall time, peak traced
memory (tracemalloc, bytes per output pixel; the peer: max RSS of its
process), patch coherence (mean RMS distance per pixel-channel from the
output's 7x7 patches to their nearest exemplar patch) and completeness (the
other direction) at full resolution and at 1/4 (both images downscaled by
area averaging: block artefacts and low-frequency steps show there), the
seam ratio of the detectors and their flags (for a blended output: Kwatra's M
generalised to the final image along the cut, ``M_vis`` of :mod:`synth.steps.seams`),
and the image-domain seam step (mean step across the cut edges of the *final*
image over the exemplar's mean neighbour step, at full resolution and after a
2 px Gaussian blur), which shows what blending does.

A hole-filling row compares graph cut with ``mask=`` against the peer's
``--inpaint`` on a 400x400 crop with an 18 % hole.

Usage: ``python benchmarks/bench_photos.py [--quick] [--no-peer] [--docs]``.
``--quick``: brick and the soft photo only, 256 px crops, outputs 512 and 768
tileable. Prints a table, writes ``benchmarks/results/photos.json`` (quick:
``photos_quick.json``) and the outputs as PNG under
``benchmarks/results/photos/``; ``--docs`` also writes the README figure
(a 2048 tileable graph cut next to the peer's, downscaled, and a full-resolution crop
across the wrap corner: ``docs/photo_2048_vs_peer.png``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
MATERIALS = ROOT.parent / "shared" / "materials"
OUT = ROOT / "benchmarks" / "results"

import synth  # noqa: E402
from synth.metrics import patch_coherence, patch_completeness  # noqa: E402
from texsynth.peer import find_peer  # noqa: E402


def photos(quick: bool) -> dict:
    import skimage.data as d

    grey = {n: getattr(d, n)().astype(np.float32) / 255 for n in ("brick", "grass", "gravel")}
    soft = np.clip(cv2.resize(grey["gravel"][:128, :128], (512, 512), interpolation=cv2.INTER_CUBIC), 0, 1)
    out = {"brick": grey["brick"], "grass": grey["grass"], "gravel": grey["gravel"], "gravel-soft4x": soft}
    for name in ("concrete", "bark"):
        p = MATERIALS / name / "color.png"
        if p.is_file():
            out[f"{name}-color"] = cv2.cvtColor(cv2.imread(str(p)), cv2.COLOR_BGR2RGB).astype(np.float32) / 255
    if quick:
        out = {k: out[k][:256, :256] for k in ("brick", "gravel-soft4x")}
    return out


def to_u8(img):
    u8 = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    return cv2.cvtColor(u8, cv2.COLOR_RGB2BGR) if u8.ndim == 3 and u8.shape[2] == 3 else u8


def read_png(path):
    im = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    im = im.astype(np.float32) / 255
    if im.ndim == 3:
        im = cv2.cvtColor(im[..., :3], cv2.COLOR_BGR2RGB)
    return im


def quarter(a):
    return cv2.resize(a, (max(8, a.shape[1] // 4), max(8, a.shape[0] // 4)), interpolation=cv2.INTER_AREA)


def seam_edges(src):
    """(lower, right) edge masks where the two pixels come from different copies."""
    return [np.any(np.roll(src, -1, axis=ax) - src != np.array(d), -1) for ax, d in ((0, (1, 0)), (1, (0, 1)))]


def seam_step(img, edges, ex, blur):
    """Mean step across cut edges of ``img`` over the exemplar's mean neighbour step."""
    b = (lambda a: cv2.GaussianBlur(a, (0, 0), blur)) if blur else (lambda a: a)
    o, e = b(img), b(ex)
    o = o if o.ndim == 3 else o[..., None]
    e = e if e.ndim == 3 else e[..., None]
    num, den = [], []
    for ax, seam in ((0, edges[0]), (1, edges[1])):
        sl = (slice(0, -1),) if ax == 0 else (slice(None), slice(0, -1))
        num.append(np.linalg.norm(np.roll(o, -1, axis=ax) - o, axis=-1)[sl][seam[sl]])
        den.append(np.linalg.norm(np.diff(e, axis=ax), axis=-1).ravel())
    n = np.concatenate(num)
    return float(n.mean() / np.concatenate(den).mean()) if n.size else 0.0


def quality(img, ex, tileable):
    q = {}
    for tag, (a, b) in (("full", (img, ex)), ("quarter", (quarter(img), quarter(ex)))):
        q[f"coherence_{tag}"] = patch_coherence(a, b, tileable=tileable)["mean"]
        q[f"completeness_{tag}"] = patch_completeness(a, b, tileable=tileable)["mean"]
    return q


METHODS = {
    "graphcut": ("graphcut", {}),
    "graphcut-old": ("graphcut", {"patch": -1, "blend": "none"}),  # -1: min(64, half side)
    "quilting": ("quilting", {}),
    "pixel-fast": ("pixel-fast", {}),
}


def run_ours(method, ex, size, tileable):
    name, kw = METHODS[method]
    kw = dict(kw)
    if kw.get("patch") == -1:
        kw["patch"] = min(64, max(1, min(ex.shape[:2]) // 2))
    tracemalloc.start()
    t0 = time.perf_counter()
    r = synth.synthesize(ex, size, method=name, tileable=tileable, seed=0, **kw)
    el = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    scores = r.diagnostics.get("failure_scores") or {}
    if not scores:
        from synth.detect import failure_scores

        scores = failure_scores(r, ex)
    row = {
        "time_s": el,
        "peak_bytes_per_px": peak / (size * size),
        "seam_ratio": scores.get("seam_ratio"),
        "cut_seam_ratio": r.diagnostics.get("cut_seam_ratio"),  # graph cut's, before any blend
        "blended_share": float((r.source[..., 0] < 0).mean()) if r.source is not None else None,
        "flags": [k for k, v in r.flags.items() if v],
    }
    edges = None
    if r.seam_cost is not None:  # the cut's seams, before any blending
        edges = [r.seam_cost[..., 1] > 0, r.seam_cost[..., 0] > 0]
    elif r.source is not None and (r.source >= 0).all():
        edges = seam_edges(r.source)
    if edges is not None:
        row["step_full"] = seam_step(r.image, edges, ex, 0)
        row["step_blur2"] = seam_step(r.image, edges, ex, 2)
    return r.image, row


def run_peer(peer, ex, size, tileable, tmp, inpaint=None):
    src = Path(tmp) / "ex.png"
    out = Path(tmp) / "peer.png"
    cv2.imwrite(str(src), to_u8(ex))
    cmd = ["/usr/bin/time", "-f", "%M", peer, "--out-size", f"{size}x{size}", "--seed", "0", "--no-progress"]
    if tileable:
        cmd.append("--tiling")
    if inpaint is not None:
        mp = Path(tmp) / "inpaint.png"
        cv2.imwrite(str(mp), np.where(inpaint, 0, 255).astype(np.uint8))  # peer: black = resolve
        cmd += ["--inpaint", str(mp)]
    cmd += ["-o", str(out), "generate", str(src)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    el = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr[-300:])
    rss_kb = int(p.stderr.strip().splitlines()[-1])
    img = read_png(out)
    if ex.ndim == 2 and img.ndim == 3:
        img = img.mean(-1)
    return img, {
        "time_s": el,
        "peak_bytes_per_px": rss_kb * 1024 / (size * size),
        "seam_ratio": None,
        "flags": peer_flags(img, ex, tileable),
    }


def peer_flags(img, ex, tileable):
    """The flags of the detectors that read the image alone (garbage, structure); the others need
    provenance, which the peer does not give."""
    from synth.detect import detect_failures
    from synth.result import SynthesisResult

    r = SynthesisResult(
        image=img.astype(np.float32),
        source=None,
        method="texture-synthesis",
        params={"tileable": tileable},
        diagnostics={},
        seam_cost=None,
        flags={},
        elapsed=0.0,
    )
    found = detect_failures(r, ex)
    return [k for k in ("garbage", "structure") if found.get(k)]


def hole_case(peer, tmp):
    import skimage.data as d

    img = d.gravel().astype(np.float32)[:400, :400] / 255
    hole = np.zeros((400, 400), bool)
    yy, xx = np.mgrid[0:400, 0:400]
    hole[((yy - 200) / 95.0) ** 2 + ((xx - 190) / 97.0) ** 2 < 1] = True  # 18 % of the area
    row = {"hole_share": float(hole.mean())}
    t0 = time.perf_counter()
    r = synth.graphcut(img, None, mask=hole, seed=0)
    row["graphcut_s"] = time.perf_counter() - t0
    row["known_identical"] = bool(np.array_equal(r.image[~hole], img[~hole]))
    cv2.imwrite(str(OUT / "photos" / "hole_graphcut.png"), to_u8(r.image))
    if peer:
        pimg, prow = run_peer(peer, img, 400, False, tmp, inpaint=hole)
        row["peer_s"] = prow["time_s"]
        row["ratio_ours_over_peer"] = row["graphcut_s"] / prow["time_s"]
        cv2.imwrite(str(OUT / "photos" / "hole_peer.png"), to_u8(pimg))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--docs", action="store_true", help="write docs/photo_2048_vs_peer.png")
    ap.add_argument("--methods", default=",".join(list(METHODS) + ["texture-synthesis"]))
    ap.add_argument("--photos", default=None, help="comma-separated subset of the photos")
    ap.add_argument("--sizes", default=None, help="comma-separated output sides; a trailing t = tileable")
    ap.add_argument("--no-hole", action="store_true", help="skip the hole-filling row")
    args = ap.parse_args(argv)
    peer = None if args.no_peer else find_peer()
    sizes = [(512, False), (768, True)] if args.quick else [(1024, False), (2048, True)]
    if args.sizes:
        sizes = [(int(t.rstrip("t")), t.endswith("t")) for t in args.sizes.split(",")]
    methods = args.methods.split(",")
    (OUT / "photos").mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        chosen = photos(args.quick)
        if args.photos:
            chosen = {k: v for k, v in chosen.items() if k in args.photos.split(",")}
        for pname, ex in chosen.items():
            for size, tileable in sizes:
                for m in methods:
                    if m == "texture-synthesis":
                        if not peer:
                            continue
                        img, row = run_peer(peer, ex, size, tileable, tmp)
                    else:
                        img, row = run_ours(m, ex, size, tileable)
                    row.update(quality(img, ex, tileable))
                    row.update(photo=pname, exemplar=list(ex.shape[:2]), size=size, tileable=tileable, method=m)
                    rows.append(row)
                    tag = f"{pname}_{size}{'t' if tileable else ''}_{m}"
                    cv2.imwrite(str(OUT / "photos" / f"{tag}.png"), to_u8(img))
                    print(
                        f"{pname:14s} {size:5d}{'t' if tileable else ' '} {m:18s} {row['time_s']:7.1f}s "
                        f"{row['peak_bytes_per_px']:6.0f} B/px coh {row['coherence_full']:.4f} "
                        f"/4 {row['coherence_quarter']:.4f} compl {row['completeness_full']:.4f} "
                        f"/4 {row['completeness_quarter']:.4f} seam "
                        f"{'-' if row['seam_ratio'] is None else format(row['seam_ratio'], '.2f')} "
                        f"step {row.get('step_full', float('nan')):.2f}/"
                        f"{row.get('step_blur2', float('nan')):.2f} "
                        f"blended {'-' if row.get('blended_share') is None else format(row['blended_share'], '.2f')} "
                        f"flags {','.join(row['flags']) or '-'}",
                        flush=True,
                    )
        hole = None if args.no_hole else hole_case(peer, tmp)
        if hole:
            print("hole filling 400x400:", json.dumps(hole))
    # Speed ratios within this run: peer time / ours.
    ratios = {}
    for r in rows:
        if r["method"] == "graphcut" and peer:
            p = [
                q
                for q in rows
                if q["method"] == "texture-synthesis" and q["photo"] == r["photo"] and q["size"] == r["size"]
            ]
            if p:
                ratios[f"{r['photo']}_{r['size']}{'t' if r['tileable'] else ''}"] = p[0]["time_s"] / r["time_s"]
    if ratios:
        print("peer time / graphcut time:", {k: round(v, 2) for k, v in ratios.items()})
    name = "photos_quick.json" if args.quick else "photos.json"
    custom_methods = methods != ap.get_default("methods").split(",")
    if args.photos or args.sizes or custom_methods:
        # Subset runs must not overwrite each other's JSON.
        parts = [(args.photos or "").replace(",", "-"), (args.sizes or "").replace(",", "-")]
        parts.append("-".join(methods) if custom_methods else "")
        tag = "_".join(p for p in parts if p)
        name = name.replace(".json", f"_{tag}.json")
    (OUT / name).write_text(
        json.dumps({"rows": rows, "hole": hole, "peer_over_graphcut": ratios, "cpu_count": os.cpu_count()}, indent=2)
    )
    if args.docs:
        docs_figure(rows)
    return 0


def docs_figure(rows, side=352):
    """Graph cut (left) and the peer (right): the whole output downscaled (top) and a full-resolution
    crop across the wrap corner of the output tiled 2x2 (bottom), where a tiling seam would show."""
    size = max(r["size"] for r in rows)
    photo = next(r["photo"] for r in rows if r["size"] == size)
    tag = f"{photo}_{size}t"
    ims = [
        cv2.imread(str(OUT / "photos" / f"{tag}_{m}.png"), cv2.IMREAD_GRAYSCALE)
        for m in ("graphcut", "texture-synthesis")
    ]
    if any(x is None for x in ims):
        return
    top = [cv2.resize(x, (side, side), interpolation=cv2.INTER_AREA) for x in ims]
    bottom = [np.roll(x, (side // 2, side // 2), axis=(0, 1))[:side, :side] for x in ims]
    gap = np.full((side, 8), 255, np.uint8)
    rows_ = [np.hstack([a, gap, b]) for a, b in (top, bottom)]
    fig = np.vstack([rows_[0], np.full((8, rows_[0].shape[1]), 255, np.uint8), rows_[1]])
    cv2.imwrite(str(ROOT / "docs" / "photo_2048_vs_peer.png"), fig, [cv2.IMWRITE_PNG_COMPRESSION, 9])


if __name__ == "__main__":
    raise SystemExit(main())
