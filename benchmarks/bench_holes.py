"""Hole filling and seamless tiles on photographs, against the Rust peer, in one run.

    python benchmarks/bench_holes.py [--quick | --seamless] [--side N] [--photos NAME...]
                                     [--efros-leung-on PHOTO...] [--seed N] [--band N] [--pictures DIR]

Prints two tables and writes benchmarks/results/holes.json (``holes_quick.json`` with ``--quick``,
``holes_seamless.json`` with ``--seamless``).

Photos: scikit-image's CC0 ``brick``, ``grass`` and ``gravel`` (512x512 grey),
the central 400x400 crop, and ``bark`` (``../shared/materials/bark/color.png``,
256 px RGB, resized to 400 px) when ../shared is present. Two holes, each about
18 % of the image: a three-lobed blob and a long, thin Z-shaped stroke.
``--side`` sets the images' side (smaller photos resized) and ``--photos`` picks
them, ../shared/materials colour maps too: ``--quick --side 1024 --photos bark
brick_red concrete`` are production-size fills (brick_red has a lattice, which
graph cut's placements keep).

``--quick`` runs the speed cases only (issue 24): the Z stroke and the blob on
bark (brick without ../shared), each method as it ships, and the peer; no
Efros-Leung, no cut-alone rows, no seamless tiles. Before timing, each method
fills a small image once, so that no row pays for Python's lazy imports
(about a second in a fresh process; the peer's process start is in its time).
``--seamless`` runs the seamless tiles only, each method as it ships, and the peer:
``--seamless --side 2048 --photos gravel`` is a production-size photo made to tile.

Hole filling (our quilting, pixel-fast and exact Efros-Leung, ``mask=``; the
peer's ``--inpaint`` with its defaults), per photo:
- ``seconds``: wall time (the peer's includes its process start and PNG I/O);
  ``x_peer`` = seconds / the peer's seconds on the same photo and hole in this
  run (below 1: faster than the peer);
- ``cpu``: CPU seconds, every thread (ours: the process's; the peer's: its
  child process's), and ``cpu_x_peer``: the same ratio on CPU time, which a
  loaded machine disturbs less than wall time;
- ``known_kept``: share of known pixels bit-identical to the input (8-bit for
  the peer, which reads and writes PNGs; ours compared as float32);
- ``src_ok``: every hole pixel's ``source`` is a known pixel (None for the peer);
- ``edge_ratio``: mean squared jump across the hole's border (known-hole
  4-neighbour pairs) over the mean squared jump between known neighbours: about
  1 when the fill joins its surroundings like the photo's own pixels do;
- ``contrast``: the fill's mean squared neighbour step 1-6 px inside the border
  over the known pixels' (a blend that smears detail lowers it; the photo's own
  hidden content scores 0.9-1.2);
- each of our methods twice: as it ships (``blend="auto"``: a hole fill is
  blended, :mod:`synth.steps.blend`) and its cut alone (``blend="none"``, "(cut)").

Seamless tiles (``synth.make_tileable`` with pixel-fast, quilting and graph cut; the peer's
recipe: ``--inpaint`` of the same border band with ``--tiling``), band 50 px:
- ``seconds``, ``x_peer`` as above;
- ``wrap_before`` / ``wrap_after``: :func:`synth.metrics.wrap_seam_ratio` of the
  photo and of the result (about 1 = the wrap border is an ordinary line);
- ``tiles``: the :func:`mapping.tiling.verdict` (``texsynth tiling`` exit 0);
- ``kept``: share of pixels outside the band that are unchanged;
- ``band_edge``, ``contrast``: ``edge_ratio`` and ``contrast`` above for the band's
  inner border; ours as shipped and as cut alone again.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import synth  # noqa: E402
from mapping.tiling import tiling_scores, verdict  # noqa: E402
from synth.metrics import wrap_seam_ratio  # noqa: E402
from synth.compose.seamless import seamless_band_mask  # noqa: E402
from texsynth.io import read_image, write_image  # noqa: E402
from texsynth.peer import find_peer, peer_version  # noqa: E402

PHOTOS = ["brick", "grass", "gravel"]
HOLES = ["blob", "z"]
MATERIALS = ROOT.parent / "shared" / "materials"
BARK = MATERIALS / "bark" / "color.png"


def photo(name: str, side: int = 400) -> np.ndarray:
    """A scikit-image photo's central crop (resized where it is smaller than ``side``), or a
    ``../shared/materials`` colour map (``bark``, ``brick_red``, ...) resized to ``side``."""
    import cv2

    if name in PHOTOS:
        import skimage.data

        img = getattr(skimage.data, name)().astype(np.float32) / 255.0
        if min(img.shape[:2]) >= side:
            o = (img.shape[0] - side) // 2
            return np.ascontiguousarray(img[o:o + side, o:o + side])
    else:
        img = read_image(MATERIALS / name / "color.png")[..., :3]
    return np.ascontiguousarray(np.clip(cv2.resize(img, (side, side), interpolation=cv2.INTER_CUBIC),
                                        0, 1).astype(np.float32))


def z_hole(shape, frac: float = 0.18) -> np.ndarray:
    """A Z-shaped stroke (two bars and a diagonal), as thick as covers about ``frac`` of the image."""
    import cv2

    H, W = shape
    pts = np.round(np.array([[0.15 * W, 0.2 * H], [0.85 * W, 0.2 * H], [0.15 * W, 0.8 * H],
                             [0.85 * W, 0.8 * H]])).astype(np.int32)

    def stroke(t):
        m = np.zeros((H, W), np.uint8)
        cv2.polylines(m, [pts], False, 1, thickness=int(t))
        return m.astype(bool)

    best = min(range(1, max(H, W) // 2), key=lambda t: abs(stroke(t).mean() - frac))
    return stroke(best)


def make_hole(kind: str, shape) -> np.ndarray:
    return z_hole(shape) if kind == "z" else blob_hole(shape)


def blob_hole(shape, frac: float = 0.18) -> np.ndarray:
    """A three-lobed blob, off centre, scaled to cover ``frac`` of the image."""
    H, W = shape
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    cy, cx = 0.5 * H, 0.47 * W
    ang = np.arctan2(yy - cy, xx - cx)
    rho = np.hypot(yy - cy, (xx - cx) / 1.25) / (1 + 0.2 * np.sin(3 * ang))
    return rho < np.quantile(rho, frac)


def edge_ratio(img: np.ndarray, hole: np.ndarray) -> float:
    """Mean squared jump over known-hole neighbour pairs / over known-known pairs."""
    img = img.astype(np.float64)
    jumps, kinds = [], []
    for axis in (0, 1):
        a = np.swapaxes(img, 0, axis)
        h = np.swapaxes(hole, 0, axis)
        d = (a[1:] - a[:-1]) ** 2
        jumps.append(d.reshape(d.shape[0], d.shape[1], -1).sum(-1).ravel())
        kinds.append((h[1:].astype(int) + h[:-1]).ravel())
    j, k = np.concatenate(jumps), np.concatenate(kinds)
    border, known = j[k == 1], j[k == 0]
    return float(border.mean() / max(known.mean(), 1e-12)) if len(border) else 1.0


def fill_contrast(img: np.ndarray, hole: np.ndarray, depth: int = 6) -> float:
    """Mean squared neighbour step 1-``depth`` px inside the hole over that of the known
    pixels: below 1 where the fill is flatter than the photo (a blend that smears)."""
    import cv2

    img = img.reshape(img.shape[0], img.shape[1], -1).astype(np.float64)
    d = cv2.distanceTransform(hole.astype(np.uint8), cv2.DIST_L2, 3)
    g = np.zeros(img.shape[:2])
    g[:-1] += ((img[1:] - img[:-1]) ** 2).sum(-1)
    g[:, :-1] += ((img[:, 1:] - img[:, :-1]) ** 2).sum(-1)
    known = ~cv2.dilate(hole.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    band = (d > 1) & (d <= depth)
    return float(g[band].mean() / max(g[known].mean(), 1e-12)) if band.any() else 1.0


def _children_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


#: CPU seconds of the last peer run (set by :func:`run_peer_inpaint`).
PEER_CPU = 0.0


def run_peer_inpaint(img, keep, *, seed, tiling=False, binary=None):
    """The peer's ``--inpaint``: black pixels of the map are resolved, white kept
    (:data:`PEER_CPU` is left holding its CPU seconds)."""
    global PEER_CPU
    PEER_CPU = _children_cpu()
    exe = find_peer(binary)
    if exe is None:
        return None, None
    h, w = img.shape[:2]
    with tempfile.TemporaryDirectory(prefix="texsynth-inpaint-") as tmp:
        src, msk, out = Path(tmp) / "in.png", Path(tmp) / "mask.png", Path(tmp) / "out.png"
        write_image(src, img)
        write_image(msk, keep.astype(np.float32))
        cmd = [exe, "--out-size", f"{w}x{h}", "--seed", str(seed), "--no-progress",
               "--inpaint", str(msk)] + (["--tiling"] if tiling else [])
        cmd += ["-o", str(out), "generate", str(src)]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        dt = time.perf_counter() - t0
        PEER_CPU = _children_cpu() - PEER_CPU
        if proc.returncode != 0:
            raise RuntimeError(f"peer failed: {proc.stderr.strip()[-200:]}")
        res = read_image(out)
    if res.ndim == 3:  # the PNG comes back RGB(A): as many channels as went in
        res = res[..., :3] if img.ndim == 3 else res[..., :3].mean(axis=-1)
    return np.ascontiguousarray(res, np.float32), dt


FIGURE_PHOTOS = ("brick", "gravel")
FIGURE_METHODS = ("quilting", "pixel-fast", "graphcut")


def write_figure(path: Path, figure: dict) -> None:
    """Rows of photos; columns: input, each method's cut and blended fill, the peer (1:1 crops)."""
    cols = ["input", "quilting (cut)", "quilting", "pixel-fast", "graphcut", "texture-synthesis"]
    rows = []
    for ims in figure.values():
        tiles = [np.asarray(ims[c]).reshape(ims["input"].shape[:2])[70:330, 40:330]
                 for c in cols if c in ims]
        gap = np.ones((tiles[0].shape[0], 6), np.float32)
        rows.append(np.concatenate([x for t in tiles for x in (t, gap)][:-1], axis=1))
    sep = np.ones((6, rows[0].shape[1]), np.float32)
    write_image(path, np.concatenate([x for r in rows for x in (r, sep)][:-1], axis=0).astype(np.float32))


def _q8(a):
    return np.round(np.clip(a, 0, 1) * 255).astype(np.uint8)


def fill_rows(name, img, kind, hole, args, methods, blends, pics, figure):
    """Rows of one photo and hole: the peer, then each method with each blend."""
    peer_img, peer_s = run_peer_inpaint(img, ~hole, seed=args.seed)
    peer_cpu = PEER_CPU
    rows = []
    if peer_img is not None:
        rows.append(dict(photo=name, hole=kind, method="texture-synthesis", seconds=peer_s, cpu=peer_cpu,
                         known_kept=float((_q8(peer_img)[~hole] == _q8(img)[~hole]).mean()),
                         src_ok=None, edge_ratio=edge_ratio(peer_img, hole),
                         contrast=fill_contrast(peer_img, hole)))
        if pics:
            write_image(pics / f"hole_{name}_{kind}_peer.png", peer_img)
    # Each method as it ships (blend="auto": a hole fill is blended) and its cut alone.
    for m, blend in [(m, b) for m in methods for b in blends]:
        t0, c0 = time.perf_counter(), time.process_time()
        res = synth.synthesize(img, None, method=m, mask=hole, seed=args.seed, blend=blend)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        s = res.source[hole]
        s = s[s[:, 0] >= 0]  # blended pixels are no copies
        label = m if blend == "auto" else f"{m} (cut)"
        rows.append(dict(photo=name, hole=kind, method=label, seconds=dt, cpu=cpu,
                         detect_seconds=res.diagnostics.get("detect_seconds"),
                         known_kept=float((res.image[~hole] == img[~hole]).mean()),
                         src_ok=bool((~hole[s[:, 0], s[:, 1]]).all()),
                         edge_ratio=edge_ratio(res.image, hole),
                         contrast=fill_contrast(res.image, hole), flags=res.flags))
        if pics and blend == "auto":
            write_image(pics / f"hole_{name}_{kind}_{m}.png", res.image)
        if kind == "blob" and m in FIGURE_METHODS and name in FIGURE_PHOTOS:
            figure.setdefault(name, {"input": np.where(hole, 0.0, img)})[label] = res.image
    if peer_img is not None and kind == "blob" and name in FIGURE_PHOTOS:
        figure[name]["texture-synthesis"] = peer_img
    if pics:
        shown = np.where(hole[..., None] if img.ndim == 3 else hole, 0.0, img)
        write_image(pics / f"hole_{name}_{kind}_input.png", shown.astype(np.float32))
    for r in rows:
        r["hole_fraction"] = float(hole.mean())
        r["x_peer"] = r["seconds"] / peer_s if peer_s else None
        r["cpu_x_peer"] = r["cpu"] / peer_cpu if peer_s and peer_cpu > 0 else None
    return rows


def warm_up(methods, channels: int) -> None:
    """One small fill per method: Python's lazy imports are paid before the timed rows."""
    rng = np.random.default_rng(0)
    img = rng.random((96, 96, channels) if channels > 1 else (96, 96), dtype=np.float32)
    with synth.detect.detectors(True):
        for m in methods:
            synth.synthesize(img, None, method=m, mask=blob_hole((96, 96)), seed=0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="the speed cases only: Z stroke and blob on bark (brick without ../shared), "
                         "methods as they ship, the peer")
    ap.add_argument("--efros-leung-on", nargs="*", default=["brick"], metavar="PHOTO",
                    help="photos to run exact Efros-Leung on (slow: minutes each; default: brick; "
                         "none with --quick)")
    ap.add_argument("--side", type=int, default=400,
                    help="image side in pixels (default: %(default)s; photos smaller than it are resized)")
    ap.add_argument("--photos", nargs="*", default=None, metavar="NAME",
                    help="scikit-image photos or ../shared/materials colour maps (brick_red: a periodic "
                         "one) to fill instead (default: " + ", ".join(PHOTOS) + " and bark; bark with --quick)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--seamless", action="store_true",
                    help="the seamless tiles only: methods as they ship, the peer")
    ap.add_argument("--band", type=int, default=None,
                    help="seamless band in pixels (default: an eighth of --side, 50 at 400)")
    ap.add_argument("--pictures", default=None, help="write the filled pictures (PNG) to this folder")
    ap.add_argument("--figure", default=None,
                    help="write a PNG montage of the brick and gravel fills around the hole (docs/holes.png)")
    ap.add_argument("--out", default=None,
                    help="JSON path (default benchmarks/results/holes.json, holes_quick.json with --quick, "
                         "holes_seamless.json with --seamless)")
    args = ap.parse_args(argv)
    if args.out is None:
        name = "holes_quick" if args.quick else "holes_seamless" if args.seamless else "holes"
        args.out = str(ROOT / "benchmarks" / "results" / f"{name}.json")
    if args.quick and args.seamless:
        ap.error("--quick and --seamless are exclusive")
    if args.band is None:
        args.band = max(2, args.side // 8)
    has_bark = BARK.is_file()
    if args.photos:
        photos = args.photos
    elif args.quick:
        photos = ["bark" if has_bark else "brick"]
    else:
        photos = PHOTOS + (["bark"] if has_bark else [])
    pics = Path(args.pictures) if args.pictures else None
    if pics:
        pics.mkdir(parents=True, exist_ok=True)
    warm_up(["quilting", "pixel-fast", "graphcut"], 1 if set(photos) <= set(PHOTOS) else 3)

    holes, tiles, figure = [], [], {}
    for name in photos:
        img = photo(name, args.side)
        for kind in () if args.seamless else HOLES:
            el = [] if args.quick or kind != "blob" or name not in args.efros_leung_on else ["efros-leung"]
            holes += fill_rows(name, img, kind, make_hole(kind, img.shape[:2]), args,
                               ["quilting", "pixel-fast", "graphcut"] + el,
                               ("auto",) if args.quick else ("auto", "none"), pics, figure)
        if args.quick:
            continue

        band = seamless_band_mask(img.shape, args.band)
        inner = np.roll(band, (img.shape[0] // 2, img.shape[1] // 2), axis=(0, 1))
        trows = []
        before = wrap_seam_ratio(img)["ratio"]
        p_img, p_s = run_peer_inpaint(img, ~band, seed=args.seed, tiling=True)
        results = []
        if p_img is not None:
            results.append(("texture-synthesis", p_img, p_s,
                            float((_q8(p_img)[~band] == _q8(img)[~band]).mean())))
        blends = ("auto",) if args.seamless else ("auto", "none")
        for m, blend in [(m, b) for m in ("pixel-fast", "quilting", "graphcut") for b in blends]:
            t0 = time.perf_counter()
            res = synth.make_tileable(img, args.band, method=m, seed=args.seed, blend=blend)
            dt = time.perf_counter() - t0
            results.append((m if blend == "auto" else f"{m} (cut)", res.image, dt,
                            float((res.image[~band] == img[~band]).mean())))
        for m, out, dt, kept in results:
            ok, _ = verdict(tiling_scores(out))
            rolled = np.roll(out, (img.shape[0] // 2, img.shape[1] // 2), axis=(0, 1))
            trows.append(dict(photo=name, method=m, seconds=dt, x_peer=dt / p_s if p_s else None,
                              wrap_before=before, wrap_after=wrap_seam_ratio(out)["ratio"], tiles=bool(ok),
                              kept=kept, band_edge=edge_ratio(rolled, inner),
                              band_contrast=fill_contrast(rolled, inner)))
            if pics and not m.endswith("(cut)"):
                write_image(pics / f"seamless_{name}_{m}.png", out)
        tiles += trows

    if holes:
        print(f"hole filling, {args.side}x{args.side} photos; holes: blob %.0f %%, Z stroke %.0f %%" % tuple(
            100 * next((r["hole_fraction"] for r in holes if r["hole"] == k), 0.0) for k in HOLES))
        print(f"{'photo':8s} {'hole':4s} {'method':18s} {'seconds':>8s} {'x_peer':>7s} {'cpu':>7s} {'cpu_x':>6s} "
              f"{'known_kept':>10s} {'src_ok':>6s} {'edge_ratio':>10s} {'contrast':>8s} flags")
        for r in holes:
            xp = f"{r['x_peer']:.2f}" if r["x_peer"] is not None else "-"
            cx = f"{r['cpu_x_peer']:.2f}" if r["cpu_x_peer"] is not None else "-"
            flags = ",".join(k for k, v in r.get("flags", {}).items() if v) or "-"
            print(f"{r['photo']:8s} {r['hole']:4s} {r['method']:18s} {r['seconds']:8.2f} {xp:>7s} {r['cpu']:7.2f} "
                  f"{cx:>6s} {r['known_kept']:10.4f} {str(r['src_ok']):>6s} {r['edge_ratio']:10.2f} "
                  f"{r['contrast']:8.2f} {flags}")
    if not tiles:
        print("\n(--quick: no seamless tiles)")
    else:
        print(f"\nseamless tiles, band {args.band} px")
        print(f"{'photo':8s} {'method':18s} {'seconds':>8s} {'x_peer':>7s} {'wrap_before':>11s} "
              f"{'wrap_after':>10s} "
              f"{'tiles':>5s} {'kept':>6s} {'band_edge':>9s} {'contrast':>8s}")
    for r in tiles:
        xp = f"{r['x_peer']:.2f}" if r["x_peer"] is not None else "-"
        print(f"{r['photo']:8s} {r['method']:18s} {r['seconds']:8.2f} {xp:>7s} {r['wrap_before']:11.2f} "
              f"{r['wrap_after']:10.2f} {str(r['tiles']):>5s} {r['kept']:6.3f} {r['band_edge']:9.2f} "
              f"{r['band_contrast']:8.2f}")
    if args.figure and figure:
        write_figure(Path(args.figure), figure)
        print(f"wrote {args.figure}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    peer = find_peer()
    out.write_text(json.dumps({
        "benchmark": "holes", "seed": args.seed, "band": args.band, "machine": platform.machine(),
        "quick": bool(args.quick), "cores": os.cpu_count(), "load_average": os.getloadavg(),
        "peer": peer_version(peer) if peer else None, "holes": holes, "seamless": tiles,
    }, indent=2, default=lambda o: o.item() if isinstance(o, np.generic) else str(o)))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
