"""Provenance scores tried for the verdict misses (issue 23, fifth round): a table per case; none adopted.

Two scores read the source map (exemplar coordinates per output pixel) of the
verdict set's cached cases (``benchmarks/verdict_cases.py``), for the two
classes ``synth.detect`` misses:

``region_lattice``
    a motif lattice is the same exemplar region placed many times at
    near-regular output offsets. For exemplar pixels on a grid (every 6 px),
    the output positions that copy them; of their pairwise displacements
    (16 px or longer), the share that falls in the most common 12 px bin,
    per use; the median over the pixels used 8 times or more. A region placed
    on a lattice has a partner at one displacement for every use (about 1).
``cut_line_ends``
    broken thin elements: the exemplar's thin lines (top-hat and black-hat
    response 3 standard deviations over its mean, in elongated components);
    at each provenance seam edge (neighbours whose sources do not continue),
    a line that the copy on one side continues in the exemplar and that has
    no line within 2 px on the other side ends there. Those ends per output
    area over the exemplar's own line ends (skeleton end points) per area.

Both are measured on the calibration half's classes first (``docs/verdicts.md``, the fifth
round, says what they gave); the Rust peer's outputs have no provenance and are not scored.

    python benchmarks/verdict_provenance.py [--cache DIR] [--only ID,...]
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
sys.path.insert(0, str(ROOT / "benchmarks"))

import bench_verdicts as bv  # noqa: E402
import verdict_cases as vc  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "verdict_provenance.json"


def region_lattice(src, ex_shape, tileable: bool, *, stride: int = 6, tol: int = 6, min_uses: int = 8,
                   seed: int = 0) -> float:
    """Median over exemplar pixels of the share of their uses with a partner at their most common displacement."""
    H, W = src.shape[:2]
    h, w = ex_shape[:2]
    e = ((src[..., 0] % h) * w + (src[..., 1] % w)).ravel()
    order = np.argsort(e, kind="stable")
    es = e[order]
    cy, cx = np.mgrid[stride // 2:h:stride, stride // 2:w:stride]
    cent = (cy * w + cx).ravel()
    lo, hi = np.searchsorted(es, cent), np.searchsorted(es, cent, "right")
    rng = np.random.default_rng(seed)
    shares = []
    for a, b in zip(lo, hi):
        if b - a < min_uses:
            continue
        idx = order[a:b]
        if idx.size > 200:
            idx = rng.choice(idx, 200, replace=False)
        py, px = idx // W, idx % W
        dy, dx = py[None] - py[:, None], px[None] - px[:, None]
        if tileable:
            dy, dx = (dy + H // 2) % H - H // 2, (dx + W // 2) % W - W // 2
        far = np.maximum(abs(dy), abs(dx)) >= 16
        if not far.any():
            continue
        key = ((np.round(dy[far] / (2 * tol)).astype(np.int64) + 1000) * 4000
               + np.round(dx[far] / (2 * tol)).astype(np.int64) + 2000)
        shares.append(np.unique(key, return_counts=True)[1].max() / idx.size)
    return float(np.median(shares)) if shares else -1.0


def _lines(ex, k: int = 7, z: float = 3.0):
    import cv2

    ex = ex if ex.ndim == 3 else ex[..., None]
    ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    r = np.zeros(ex.shape[:2], np.float32)
    for c in range(ex.shape[2]):
        g = np.ascontiguousarray(ex[..., c], np.float32)
        r = np.maximum(r, np.maximum(cv2.morphologyEx(g, cv2.MORPH_TOPHAT, ker),
                                     cv2.morphologyEx(g, cv2.MORPH_BLACKHAT, ker)))
    m = r > max(float(r.mean() + z * r.std()), 8 / 255)
    n, lab, st, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
    keep = np.zeros(n, bool)
    keep[1:] = (np.maximum(st[1:, 2], st[1:, 3]) >= 3 * k) & (st[1:, 4] >= 2 * k)  # elongated, not specks
    return keep[lab]


def cut_line_ends(src, ex, tileable: bool) -> float:
    """Line ends made by the provenance seams per output area, over the exemplar's own line ends per area."""
    import cv2
    from skimage.morphology import skeletonize

    h, w = ex.shape[:2]
    line = _lines(ex)
    if line.mean() < 1e-3:
        return -1.0
    sk = skeletonize(line)
    nb = cv2.filter2D(sk.astype(np.uint8), -1, np.ones((3, 3), np.float32), borderType=cv2.BORDER_CONSTANT)
    ex_ends = int(((nb == 2) & sk).sum())
    width = line.sum() / max(int(sk.sum()), 1)
    near = cv2.dilate(line.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    sy, sx = src[..., 0].astype(np.int64), src[..., 1].astype(np.int64)
    broken = 0
    for axis in (0, 1):
        for sgn in (1, -1):
            qy, qx = np.roll(sy, -sgn, axis), np.roll(sx, -sgn, axis)
            ey, exx = sy + (sgn if axis == 0 else 0), sx + (sgn if axis == 1 else 0)
            sl = [slice(None)] * 2
            if not tileable:
                sl[axis] = slice(0, -1) if sgn == 1 else slice(1, None)
            sl = tuple(sl)
            ey, exx, qy, qx = ey[sl], exx[sl], qy[sl], qx[sl]
            m = ((ey != qy) | (exx != qx)) & (ey >= 0) & (ey < h) & (exx >= 0) & (exx < w)
            broken += int((line[ey[m], exx[m]] & ~near[qy[m] % h, qx[m] % w]).sum())
    H, W = src.shape[:2]
    return (broken / width / (H * W)) / max(ex_ends / (h * w), 1e-9)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", type=Path, default=vc.CACHE, help="the cases' cache (default: %(default)s)")
    ap.add_argument("--only", default=None, help="comma-separated case ids (default: every labelled case)")
    ap.add_argument("--json", type=Path, default=RESULTS, help="results JSON (default: %(default)s)")
    args = ap.parse_args(argv)
    labels, exs = bv.load_labels(), vc.exemplars()
    only = set(args.only.split(",")) if args.only else None
    rows = []
    print(f"{'case':42s} {'half':11s} {'label':20s} {'lattice':>7s} {'ms':>5s} {'line ends':>9s} {'ms':>5s}")
    for case in vc.cases():
        cid = case["id"]
        if cid not in labels or (only and cid not in only) or case["exemplar"] not in exs:
            continue
        r = vc.load(args.cache, case)
        if r is None or r.source is None:
            continue
        src, ex = np.asarray(r.source), exs[case["exemplar"]]
        t = time.perf_counter()
        lat = region_lattice(src, ex.shape, case["tileable"])
        t_lat = time.perf_counter() - t
        t = time.perf_counter()
        ends = cut_line_ends(src, ex, case["tileable"])
        t_ends = time.perf_counter() - t
        row = {"id": cid, "half": bv.half_of(case["exemplar"]), "label": labels[cid]["label"],
               "region_lattice": lat, "cut_line_ends": ends, "lattice_seconds": t_lat, "ends_seconds": t_ends}
        rows.append(row)
        print(f"{cid:42s} {row['half']:11s} {','.join(row['label']) or 'clean':20s} {lat:7.3f} "
              f"{1000 * t_lat:5.0f} {ends:9.2f} {1000 * t_ends:5.0f}", flush=True)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps({"rows": rows}, indent=2))
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
