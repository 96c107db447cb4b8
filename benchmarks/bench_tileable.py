"""Tileable output: how well the wrap-around seams hide, as PNG and as JPEG (quality 95).

    python benchmarks/bench_tileable.py [--methods quilting,graphcut,pixel-fast] [--seeds 0 1]
                                        [--textures pebbles,brick,...] [--tree DIR]

Prints a table and writes benchmarks/results/tileable.json.

For each exemplar (the bundled samples and a few ../shared/textures, structured ones
included) every method synthesizes a tileable output of twice the exemplar's size (the
CLI's default size), which is then stored as PNG (lossless) and as JPEG (quality 95,
OpenCV's default) and read back. :func:`mapping.tiling.tiling_scores` scores each:
the z of the u and v wrap borders and of the cylinder and sphere seams at u = 0
(worst over the 3 scales), and :func:`mapping.tiling.verdict` (fails when z > 3 and
the jump exceeds every interior jump). ``max z`` is the largest of the four: the
margin left to the limit is 3 - max z. ``--tree`` measures another checkout (e.g. a
copy of main before a change) with this same script.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "textures"
CHECKS = ("u", "v", "cylinder_seam", "sphere_seam")
#: Bundled samples, then shared textures: stochastic (bark, rock) and structured
#: (bluesquares, brick, cracked, walnut) ones.
DEFAULT_TEXTURES = ("pebbles", "brick", "grass", "gravel",
                    "shared:bluesquares", "shared:brick", "shared:cracked", "shared:rock",
                    "shared:bark", "shared:walnut")


def _read_rgb(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise FileNotFoundError(path)
    return np.ascontiguousarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0)


def load_texture(name: str) -> np.ndarray | None:
    if name.startswith("shared:"):
        p = SHARED / f"{name[7:]}.png"
        return _read_rgb(p) if p.exists() else None
    return _read_rgb(ROOT / "samples" / f"{name}.png")


def round_trip(img: np.ndarray, fmt: str) -> np.ndarray:
    """The image as a reader of the stored 8-bit file sees it."""
    u8 = cv2.cvtColor(np.clip(np.rint(img * 255.0), 0, 255).astype(np.uint8), cv2.COLOR_RGB2BGR)
    params = [cv2.IMWRITE_JPEG_QUALITY, 95] if fmt == "jpeg" else []
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else ".png", u8, params)
    assert ok
    back = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return cv2.cvtColor(back, cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0


def score(img: np.ndarray) -> dict:
    from mapping.tiling import tiling_scores, verdict

    s = tiling_scores(img)
    z = {k: float(s[k]["worst_z"]) for k in CHECKS}
    return {**z, "max_z": max(z.values()), "tiles": bool(verdict(s)[0])}


def synthesize(method: str, ex: np.ndarray, size, seed: int):
    import synth

    if method == "quilting":
        return synth.quilt(ex, size, tileable=True, seed=seed)
    if method == "graphcut":
        return synth.graphcut(ex, size, tileable=True, seed=seed)
    if method == "pixel-fast":
        return synth.pixel_fast(ex, size, tileable=True, seed=seed)
    raise ValueError(f"unknown method {method!r}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default="quilting,graphcut,pixel-fast")
    ap.add_argument("--textures", default=",".join(DEFAULT_TEXTURES))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--tree", type=Path, default=ROOT, help="checkout whose synth/ and mapping/ are measured")
    ap.add_argument("--label", default=None, help="name of this run in the JSON (default: the tree's name)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "tileable.json")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(args.tree.resolve()))

    rows = []
    for name in args.textures.split(","):
        ex = load_texture(name)
        if ex is None:
            print(f"# {name}: not available, skipped")
            continue
        size = (2 * ex.shape[0], 2 * ex.shape[1])
        for method in args.methods.split(","):
            for seed in args.seeds:
                t0 = time.perf_counter()
                res = synthesize(method, ex, size, seed)
                dt = time.perf_counter() - t0
                row = {"texture": name, "method": method, "seed": seed, "size": list(size),
                       "seconds": dt, "flags": {k: bool(v) for k, v in res.flags.items()}}
                for fmt in ("png", "jpeg"):
                    row[fmt] = score(round_trip(res.image, fmt))
                rows.append(row)

    head = (f"{'texture':20s} {'method':10s} {'seed':>4s} | " + " ".join(f"{c[:4]:>5s}" for c in CHECKS)
            + "  max tiles | JPEG:" + " ".join(f"{c[:4]:>5s}" for c in CHECKS) + "  max tiles | flags")
    print(head)
    print("-" * len(head))
    for r in rows:
        cells = []
        for fmt in ("png", "jpeg"):
            s = r[fmt]
            verdict = "yes" if s["tiles"] else "NO"
            cells.append(" ".join(f"{s[c]:5.2f}" for c in CHECKS) + f" {s['max_z']:5.2f} {verdict:>5s}")
        flags = ",".join(k for k, v in r["flags"].items() if v) or "-"
        print(f"{r['texture']:20s} {r['method']:10s} {r['seed']:4d} | {cells[0]} |      {cells[1]} | {flags}")
    print()
    print(f"{'method':10s} {'fmt':5s} {'mean max z':>10s} {'worst max z':>11s} {'pass':>6s}")
    summary = {}
    for method in args.methods.split(","):
        for fmt in ("png", "jpeg"):
            mz = [r[fmt]["max_z"] for r in rows if r["method"] == method]
            if not mz:
                continue
            ok = sum(r[fmt]["tiles"] for r in rows if r["method"] == method)
            summary[f"{method}/{fmt}"] = {"mean_max_z": float(np.mean(mz)), "worst_max_z": float(max(mz)),
                                          "passed": ok, "runs": len(mz)}
            print(f"{method:10s} {fmt:5s} {np.mean(mz):10.2f} {max(mz):11.2f} {ok:3d}/{len(mz)}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"label": args.label or args.tree.resolve().name, "tree": str(args.tree.resolve()),
           "python": platform.python_version(), "z_limit": 3.0, "rows": rows, "summary": summary}
    args.out.write_text(json.dumps(doc, indent=1))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
