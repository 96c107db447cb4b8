"""The verdict set: outputs at production sizes (1024 and 2048, tileable and not) for calibrating the flags.

Each case is an exemplar (scikit-image photos, ``../shared`` textures and material
colour maps, soft and structured crops, generated ones), a method (graph cut,
quilting, pixel-fast, the Rust peer) or a procedural construction (straight
blocks pasted without any cut, an n x n repeat of the exemplar, a blurred or
foreign output), a side and tileability. The outputs are expensive (minutes
each on the shared machine), so they are made once and cached under
``--cache`` (default ``$TEXSYNTH_VERDICT_CACHE`` or ``benchmarks/results/verdicts``),
in the order of :func:`cases` (1024 first). ``benchmarks/bench_verdicts.py`` judges
them against the labels in ``benchmarks/verdict_labels.json``.

    python benchmarks/verdict_cases.py [--cache DIR] [--only ID,...] [--max-side 1024]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED = ROOT.parent / "shared"
CACHE = Path(os.environ.get("TEXSYNTH_VERDICT_CACHE", ROOT / "benchmarks" / "results" / "verdicts"))
PEER = "texture-synthesis"


def _read(path: Path):
    from texsynth.io import read_image

    return np.ascontiguousarray(read_image(path)[..., :3]) if path.is_file() else None


def smoke(n: int = 256, seed: int = 5) -> np.ndarray:
    """A soft, smoke-like exemplar: red masses from blurred noise at three scales on a dark ground."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    f = sum(gaussian_filter(rng.standard_normal((n, n)), s, mode="wrap") * s for s in (4, 10, 24))
    f = (f - f.mean()) / f.std()
    a = 1 / (1 + np.exp(-1.6 * f))
    return np.dstack([0.1 + 0.8 * a, 0.08 + 0.25 * a ** 2, 0.1 + 0.1 * a]).clip(0, 1).astype(np.float32)


def exemplars() -> dict[str, np.ndarray]:
    """Every exemplar of the set by name (those whose ../shared file is absent are left out)."""
    import skimage.data as d

    out = {n: getattr(d, n)().astype(np.float32) / 255 for n in ("brick", "grass", "gravel")}
    out["smoke"] = smoke()
    mats = {m: _read(SHARED / "materials" / m / "color.png") for m in
            ("brick_red", "stone_blocks", "bark", "concrete_stained", "flesh", "floor_holes", "stone_wall")}
    tex = {t: _read(SHARED / "textures" / f"{t}.png") for t in ("pink_marble", "stone33", "crinklepaper",
                                                              "parque1", "cracked", "ground1", "rock")}
    # Thin cracks on a flat ground (sparse: its coarse patch distances are heavy-tailed, like cracked's):
    # a crack-rich quarter of the concrete material's normal map.
    normal = _read(SHARED / "materials" / "concrete" / "normal.png")
    if normal is not None:
        out["concrete_cracks"] = np.ascontiguousarray(normal[256:512, 128:384])
    out.update({k: v for k, v in {**mats, **tex}.items() if v is not None})
    if "concrete_stained" in out:  # a soft crop
        out["concrete_soft"] = np.ascontiguousarray(out.pop("concrete_stained")[128:384, 128:384])
    if "stone_wall" in out:  # a structured crop
        out["stone_wall_crop"] = np.ascontiguousarray(out.pop("stone_wall")[:200, :200])
    return out


def _c(ex, method, side, tileable=False, **params):
    t = "t" if tileable else ""
    tag = "".join(f"-{k}{v}" for k, v in sorted(params.items()))
    return {"id": f"{ex}_{method}{tag}_{side}{t}", "exemplar": ex, "method": method, "side": side,
            "tileable": tileable, "params": params}


def cases() -> list[dict]:
    """All cases in the order they are made: cheap procedural ones, then 1024, then 2048."""
    c = _c
    proc = [
        c("smoke", "blocks", 1024, block=96), c("concrete_soft", "blocks", 1024, block=128),
        c("pink_marble", "blocks", 1024, block=64), c("grass", "blocks", 1024, block=128),
        c("brick_red", "blocks", 1024, block=160), c("gravel", "blocks", 1024, block=64),
        c("grass", "repeat", 2048), c("brick", "repeat", 2048), c("flesh", "repeat", 2048),
        c("gravel", "repeat", 1024), c("stone33", "repeat", 1024),
        c("smoke", "blocks", 2048, block=192),
        # Repeats of calibration exemplars recognisable under SEEN (0.2): the whole-copy rule of verbatim.
        c("concrete_soft", "repeat", 1024), c("stone_blocks", "repeat", 2048),
    ]
    # Made from the graph-cut outputs above (cached), so after them.
    derived = [c("smoke", "blur", 1024), c("gravel", "blur", 1024), c("bark", "blur", 1024),
               c("grass", "foreign", 1024), c("brick_red", "foreign", 1024)]
    # Foreign content in the exemplar's colours (gravel's graph cut histogram-matched to it, per channel):
    # the calibration half's examples of garbage that only the appearance distance sees.
    derived += [c(ex, "foreign", 1024, matched=1) for ex in ("bark", "concrete_soft", "smoke", "flesh")]
    synth, peer = [], []
    order = ("grass", "smoke", "brick_red", "gravel", "stone_blocks", "brick", "bark", "concrete_soft",
             "flesh", "floor_holes", "stone_wall_crop", "pink_marble", "stone33", "parque1", "cracked",
             "crinklepaper")
    for i, ex in enumerate(order):
        t = i % 3 == 2  # every third exemplar tileable
        for m in ("graphcut", "quilting", "pixel-fast"):
            synth.append(c(ex, m, 1024, t))
        if i < 6:  # the peer takes minutes per output on the shared machine: after ours
            peer.append(c(ex, PEER, 1024, t))
    big = [c("brick_red", "graphcut", 2048, True), c("brick_red", "pixel-fast", 2048, True),
           c("grass", "quilting", 2048, True), c("smoke", "quilting", 2048), c("gravel", "graphcut", 2048),
           c("grass", PEER, 2048, True)]
    # The third round: calibration examples of what its half lacked (issue 23's held-out misses): clean
    # outputs of a sparse crack exemplar, and small exemplars quilted at 1024 (motifs reused many times).
    third = [c("concrete_cracks", m, 1024, True) for m in ("graphcut", "quilting", "pixel-fast")]
    third += [c("ground1", "quilting", 1024), c("ground1", "pixel-fast", 1024), c("rock", "quilting", 1024)]
    third += [c("ground1", "graphcut", 1024)] + [c("ground1", m, 1024, True) for m in ("graphcut", "pixel-fast")]
    # The fourth round: a regular material with today's defaults (the period kept: clean courses), which
    # the cached stone_blocks outputs (made before quilting and pixel-fast kept it) do not show.
    fourth = [c("stone_blocks", m, 1024, True) for m in ("graphcut", "quilting", "pixel-fast")]
    return proc + synth + derived + peer + big + third + fourth


def _blocks(ex, side, block, rng):
    """Random exemplar blocks laid side by side with no overlap and no cut: straight block edges."""
    h, w = ex.shape[:2]
    img = np.zeros((side, side, ex.shape[2]), np.float32)
    src = np.zeros((side, side, 2), np.int32)
    for y in range(0, side, block):
        for x in range(0, side, block):
            bh, bw = min(block, side - y), min(block, side - x)
            sy, sx = int(rng.integers(0, h - bh + 1)), int(rng.integers(0, w - bw + 1))
            img[y:y + bh, x:x + bw] = ex[sy:sy + bh, sx:sx + bw]
            yy, xx = np.mgrid[sy:sy + bh, sx:sx + bw]
            src[y:y + bh, x:x + bw] = np.stack([yy, xx], -1)
    return img, src


def make_case(case: dict, exs: dict, cache: Path | None = None):
    """Synthesize or construct one case: (image, source or None, params, seconds)."""
    import synth
    from texsynth.peer import run_peer

    ex = exs[case["exemplar"]]
    if ex.ndim == 2:
        ex = ex[..., None]
    side, m, t = case["side"], case["method"], case["tileable"]
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    params = {"tileable": t}
    if m == "blocks":
        img, src = _blocks(ex, side, case["params"]["block"], rng)
    elif m == "repeat":
        h, w = ex.shape[:2]
        ny, nx = -(-side // h), -(-side // w)
        img = np.tile(ex, (ny, nx, 1))[:side, :side]
        yy, xx = np.mgrid[0:side, 0:side]
        src = np.stack([yy % h, xx % w], -1).astype(np.int32)
    elif m in ("blur", "foreign"):
        from scipy.ndimage import gaussian_filter

        base = exs["gravel" if case["exemplar"] != "gravel" else "grass"] if m == "foreign" else ex
        if base.ndim == 2:
            base = base[..., None]
        if base.shape[2] != ex.shape[2]:
            base = np.repeat(base.mean(-1, keepdims=True), ex.shape[2], -1)
        name = case["exemplar"] if m == "blur" else ("gravel" if case["exemplar"] != "gravel" else "grass")
        done = sorted(cache.glob(f"{name}_graphcut_{side}*.npz")) if cache is not None else []
        if done:
            z = np.load(done[0])
            img, src = z["image"], z["source"]
        else:
            r = synth.synthesize(base[..., 0] if base.shape[2] == 1 else base, (side, side),
                                 method="graphcut", seed=1, progress=False)
            img, src = np.asarray(r.image, np.float32), np.asarray(r.source, np.int32)
        img = img.reshape(side, side, -1)
        if img.shape[2] != ex.shape[2]:
            img = np.repeat(img.mean(-1, keepdims=True), ex.shape[2], -1)
        if m == "blur":
            img = gaussian_filter(img, (6, 6, 0)).astype(np.float32)
        else:  # another texture's output judged against this exemplar: content it does not have
            src = None
            if case["params"].get("matched"):
                from skimage.exposure import match_histograms

                img = match_histograms(img, ex, channel_axis=-1).astype(np.float32)
    elif m == PEER:
        r = run_peer(ex[..., 0] if ex.shape[2] == 1 else ex, (side, side), seed=1, tiling=t)
        img, src = np.asarray(r.image, np.float32), None
    else:
        import synth.detect as detect

        seen = {}
        real = detect.detect_failures

        def spy(result, exemplar, *, blended=False, progress=None):
            # The detectors judge graph cut's Poisson-blended output along its cut: keep that provenance.
            seen.update(source=result.source, blended=blended)
            return real(result, exemplar, blended=blended, progress=progress)

        detect.detect_failures = spy
        try:
            r = synth.synthesize(ex[..., 0] if ex.shape[2] == 1 else ex, (side, side), method=m, seed=1,
                                 tileable=t, progress=False)
        finally:
            detect.detect_failures = real
        img, src = np.asarray(r.image, np.float32), seen.get("source", r.source)
        params = {k: v for k, v in (r.params or {}).items() if isinstance(v, (bool, int, float, str))}
        params.update(blended=bool(seen.get("blended", False)),
                      detect_seconds=float(r.diagnostics.get("detect_seconds", 0.0)))
    el = time.perf_counter() - t0
    return img.reshape(side, side, -1), src, params, el


def cache_path(cache: Path, cid: str) -> Path:
    return cache / f"{cid}.npz"


def load(cache: Path, case: dict):
    """The cached case as a SynthesisResult (no flags), or None."""
    from synth.result import SynthesisResult

    p = cache_path(cache, case["id"])
    if not p.is_file():
        return None
    z = np.load(p)
    src = z["source"]
    img = z["image"]
    return SynthesisResult(image=img[..., 0] if img.shape[2] == 1 else img,
                           source=src if src.size and src.min() >= 0 else None,
                           method=case["method"], params=json.loads(str(z["params"])), diagnostics={},
                           flags={}, elapsed=float(z["seconds"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", type=Path, default=CACHE, help="cache folder (default: %(default)s)")
    ap.add_argument("--only", default=None, help="comma-separated case ids (default: all)")
    ap.add_argument("--max-side", type=int, default=4096, help="skip larger cases (default: %(default)s)")
    args = ap.parse_args(argv)
    exs = exemplars()
    args.cache.mkdir(parents=True, exist_ok=True)
    only = set(args.only.split(",")) if args.only else None
    for case in cases():
        if case["exemplar"] not in exs or case["side"] > args.max_side or (only and case["id"] not in only):
            continue
        path = cache_path(args.cache, case["id"])
        if path.is_file() and (case["method"] != "graphcut" or "blended" in str(np.load(path)["params"])):
            continue
        try:
            img, src, params, el = make_case(case, exs, args.cache)
        except Exception as exc:  # one failed case must not stop the batch
            print(f"{case['id']}: failed: {exc}", flush=True)
            continue
        tmp = path.with_suffix(".tmp.npz")
        np.savez_compressed(tmp, image=img, source=np.zeros((0, 0, 2), np.int32) if src is None else src,
                            params=json.dumps(params), seconds=el)
        os.replace(tmp, path)
        print(f"{case['id']}: {el:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
