"""Photo-scale outputs for the detectors' third case set: 1024x1024 from 256-512 px photographs.

Each case is (photo, method): graph cut, quilting and pixel-fast with their
defaults but ``period=False`` (which changes only ``stone_wall``, the one photo with a
lattice), and the Rust peer (texture-synthesis 0.8.3, defaults), all at
1024x1024, seed 0. The outputs are expensive (the peer takes minutes per
photo on the shared machine), so they are made once and cached under
``benchmarks/results/photo_set/`` (git-ignored): the image, and for our
methods the provenance map and the parameters the detectors read.
``benchmarks/stability.py --photos`` judges them; this script only makes them.

    python benchmarks/photo_set.py [--only NAME,...] [--methods M,...] [--figure docs/structure_photos.png]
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
CACHE = ROOT / "benchmarks" / "results" / "photo_set"
MATERIALS = ROOT.parent / "shared" / "materials"
SIDE = 1024
METHODS = ("graphcut", "quilting", "pixel-fast", "texture-synthesis")


def photo_exemplars() -> dict[str, np.ndarray]:
    """scikit-image's brick, grass, gravel (512 px grey) and Nexuiz colour maps when ../shared is present."""
    import skimage.data as d

    out = {n: getattr(d, n)().astype(np.float32) / 255 for n in ("brick", "grass", "gravel")}
    for name in ("bark", "stone_wall"):
        p = MATERIALS / name / "color.png"
        if p.is_file():
            from texsynth.io import read_image

            out[name] = np.ascontiguousarray(read_image(p)[..., :3])
    return out


def cache_path(photo: str, method: str) -> Path:
    return CACHE / f"{photo}_{SIDE}_{method}.npz"


def make(photo: str, ex: np.ndarray, method: str) -> Path:
    """Synthesize one case and cache it (image, source or none, params JSON, seconds)."""
    import synth
    from texsynth.peer import run_peer

    t0 = time.perf_counter()
    if method == "texture-synthesis":
        r = run_peer(ex, (SIDE, SIDE), seed=0)
    else:
        # period=False: the labels judge outputs made before the methods kept a regular exemplar's
        # period (stone_wall has a lattice), as in stability.FORMER_PERIOD.
        r = synth.synthesize(ex, (SIDE, SIDE), method=method, seed=0, period=False)
    el = time.perf_counter() - t0
    CACHE.mkdir(parents=True, exist_ok=True)
    path = cache_path(photo, method)
    src = r.source if method != "texture-synthesis" and r.source is not None else np.zeros((0, 0, 2), np.int32)
    params = {k: v for k, v in (r.params or {}).items() if isinstance(v, (bool, int, float, str))}
    np.savez_compressed(path, image=np.asarray(r.image, np.float32), source=np.asarray(src, np.int32),
                        params=json.dumps(params), seconds=el)
    return path


def load(photo: str, method: str):
    """The cached case as a SynthesisResult (no flags: the caller runs the detectors), or None."""
    from synth.result import SynthesisResult

    path = cache_path(photo, method)
    if not path.is_file():
        return None
    z = np.load(path)
    src = z["source"]
    return SynthesisResult(image=z["image"], source=src if src.size else None, method=method,
                           params=json.loads(str(z["params"])), diagnostics={}, flags={},
                           elapsed=float(z["seconds"]))


#: The README figure: (photo, method, caption): each output at 1/4 (1024 -> 256) over a
#: full-resolution 256 px crop from its centre.
FIGURE = [("brick", "graphcut", "brick, graph cut: broken"), ("stone_wall", "quilting", "stone wall, quilting: broken"),
          ("grass", "quilting", "grass, quilting: fine"), ("gravel", "graphcut", "gravel, graph cut: fine")]


def figure(path, side: int = 256) -> Path:
    """Save the FIGURE panels (cached outputs) as one small grey PNG (structure needs no colour)."""
    import cv2

    cols = []
    for photo, method, caption in FIGURE:
        r = load(photo, method)
        if r is None:
            raise SystemExit(f"{photo}/{method} not cached: run python benchmarks/photo_set.py first")
        img = np.clip(r.image, 0, 1)
        img = np.repeat(img[..., None], 3, 2) if img.ndim == 2 else (np.repeat(img, 3, 2) if img.shape[2] == 1
                                                                    else img[..., :3])
        u8 = (img.mean(axis=2) * 255 + 0.5).astype(np.uint8)
        whole = cv2.resize(u8, (side, side), interpolation=cv2.INTER_AREA)
        c = (u8.shape[0] - side) // 2
        band = np.full((24, side), 255, np.uint8)
        cv2.putText(band, caption, (4, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.45, 0, 1, cv2.LINE_AA)
        cols.append(np.vstack([band, whole, np.full((6, side), 255, np.uint8), u8[c:c + side, c:c + side]]))
    gap = np.full((cols[0].shape[0], 8), 255, np.uint8)
    out = np.hstack([x for col in cols for x in (col, gap)][:-1])
    cv2.imwrite(str(path), out, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return Path(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="comma-separated photos (default: all)")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--force", action="store_true", help="remake cached cases")
    ap.add_argument("--figure", default=None, help="also write the README figure to this PNG (default: none)")
    args = ap.parse_args(argv)
    exs = photo_exemplars()
    names = args.only.split(",") if args.only else list(exs)
    for m in args.methods.split(","):
        for name in names:
            if cache_path(name, m).is_file() and not args.force:
                continue
            t0 = time.perf_counter()
            p = make(name, exs[name], m)
            print(f"{name:12s} {m:18s} {time.perf_counter() - t0:7.1f} s -> {p.name}", flush=True)
    if args.figure:
        print(f"figure: {figure(args.figure)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
