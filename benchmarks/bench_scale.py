"""Production sizes: exemplars up to 1024 px, outputs up to 4096x4096, tileable or not.

Issue 10 item 7 asks for time linear in output area, peak memory at most 150
bytes per output pixel, and at least 4x the speed of the Rust peer
(texture-synthesis 0.8.3, texsynth/peer.py) at 400 -> 1024 and 400 -> 2048
tileable. For each case this records

* wall and CPU time (the machine is shared: CPU time is the steadier number),
  and CPU seconds per output megapixel; the *linearity* of a method is its
  CPU time per pixel at 4096 (or the largest size run) over that at 1024,
  for the same exemplar (1.0: linear);
* peak traced memory (tracemalloc: every NumPy and Python allocation, not
  the C++ heaps of OpenCV and PyMaxflow) in bytes per output pixel;
* peak RSS growth (``ru_maxrss`` after the run minus the RSS before it, the
  whole process: libraries' own heaps included) in bytes per output pixel;
* the failure flags and a hash of the output (image and provenance), so a
  change that should keep the outputs can be checked against an earlier run.

Every case runs in a fresh subprocess (after a small warm-up synthesis), so
the RSS numbers do not inherit another case's heap. The timed run is also
the traced one (tracemalloc costs a few percent here); the peer rows run our
graph cut once more untraced, next to the peer, for the speed ratio.

Exemplars: a 400x400 crop of scikit-image's ``brick`` and the 512x512
``grass`` (CC0 photographs, grey), ``gravel`` upscaled 2x to 1024 (grey), a
128 px ``gravel`` crop upscaled 4x to 512 (soft: the one where graph cut's
Poisson blend runs), and ../shared/materials ``concrete`` colour map upscaled
2x to 1024 (colour; skipped when ../shared is absent; tests and benchmarks only).

Usage: ``python benchmarks/bench_scale.py [--quick] [--all] [--no-peer]``.
The default run (about 20-25 minutes on the project's shared 2-core machine)
covers every output size, tileable and not, from the 400 and 512 px
exemplars, the 1024 px exemplars at 1024 and 2048, the soft one (blended) at
2048 tileable, quilting and pixel-fast at
1024 and 4096 (pixel-fast also from the 1024 px gravel), and the peer at 400 -> 1024 and 400 -> 2048 tileable.
``--all``: every exemplar at every size, tileable and not (hours).
``--quick``: small sizes only (a minute or two). Prints a table and writes
``benchmarks/results/scale.json`` (``scale_quick.json``).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
MATERIALS = ROOT.parent / "shared" / "materials"
OUT = ROOT / "benchmarks" / "results"


def exemplar(name: str) -> np.ndarray:
    import cv2
    import skimage.data as d

    def up2(img):
        h, w = img.shape[:2]
        return np.clip(cv2.resize(img, (2 * w, 2 * h), interpolation=cv2.INTER_CUBIC), 0, 1)

    if name == "brick400":
        return np.ascontiguousarray(d.brick()[:400, :400].astype(np.float32) / 255)
    if name == "grass512":
        return d.grass().astype(np.float32) / 255
    if name == "soft512":  # soft content, where the cut leaves steps and the Poisson blend runs
        img = d.gravel()[:128, :128].astype(np.float32) / 255
        return np.clip(cv2.resize(img, (512, 512), interpolation=cv2.INTER_CUBIC), 0, 1)
    if name == "gravel1024":
        return up2(d.gravel().astype(np.float32) / 255)
    if name in MATERIAL_EXEMPLARS:
        img = cv2.imread(str(MATERIALS / MATERIAL_EXEMPLARS[name] / "color.png"))
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB).astype(np.float32) / 255
        return np.ascontiguousarray(up2(img) if name == "concrete1024c" else img)
    raise ValueError(name)


#: Exemplars read from ``../shared/materials`` (the set's colour map): the concrete upscaled to
#: 1024 px, the second bark set as it is (256 px).
MATERIAL_EXEMPLARS = {"concrete1024c": "concrete", "bark256c": "bark2"}


def available(name: str) -> bool:
    return name not in MATERIAL_EXEMPLARS or (MATERIALS / MATERIAL_EXEMPLARS[name] / "color.png").is_file()


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


# --------------------------------------------------------------- subprocess
def worker(spec: dict) -> None:
    import resource
    import tracemalloc

    import synth

    ex = exemplar(spec["exemplar"])
    fn = {"graphcut": synth.graphcut, "quilting": synth.quilt, "pixel-fast": synth.pixel_fast}[spec["method"]]
    fn(ex[:96, :96], 128, seed=0)  # warm-up: imports, cv2 DFT and maxflow initialisation
    rss0 = _rss_mb()
    trace = spec.get("trace", True)
    if trace:
        tracemalloc.start()
    t, c = time.perf_counter(), time.process_time()
    r = fn(ex, spec["size"], seed=spec.get("seed", 0), tileable=spec["tileable"])
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    peak = tracemalloc.get_traced_memory()[1] if trace else None
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    px = spec["size"] ** 2
    _save_views(spec, r.image)
    digest = hashlib.sha1(np.ascontiguousarray(r.image).tobytes() + np.asarray(r.source).tobytes()).hexdigest()
    print(json.dumps({
        **spec,
        "wall_s": wall,
        "cpu_s": cpu,
        "cpu_s_per_mpx": cpu / (px / 1e6),
        "traced_bytes_per_px": peak / px if peak is not None else None,
        "rss_growth_bytes_per_px": max(0.0, rss - rss0) * 2**20 / px,
        "detect_s": r.diagnostics.get("detect_seconds"),
        "flags": sorted(k for k, v in r.flags.items() if v),
        "blended_pixels": r.diagnostics.get("blended_pixels"),
        "hash": digest[:16],
    }))


def _save_views(spec: dict, img: np.ndarray) -> None:
    """The output at 1/4 and a 512 px full-resolution crop across the wrap corner, to look at."""
    import cv2

    d = OUT / "scale"
    d.mkdir(parents=True, exist_ok=True)
    name = f"{spec['method']}_{spec['exemplar']}_{spec['size']}{'t' if spec['tileable'] else ''}"
    u8 = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    if u8.ndim == 3 and u8.shape[2] == 3:
        u8 = cv2.cvtColor(u8, cv2.COLOR_RGB2BGR)
    n = u8.shape[0]
    cv2.imwrite(str(d / f"{name}_quarter.png"), cv2.resize(u8, (n // 4, n // 4), interpolation=cv2.INTER_AREA))
    cv2.imwrite(str(d / f"{name}_crop.png"), np.roll(u8, (256, 256), axis=(0, 1))[:512, :512])


def run_case(spec: dict, timeout: float = 1800) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(spec)]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["?"])[-1]
        return {**spec, "error": tail}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_peer_case(name: str, size: int) -> dict:
    import resource

    from texsynth.peer import PeerError, find_peer, run_peer

    if find_peer() is None:
        return {"exemplar": name, "size": size, "error": "peer not installed"}
    ex = exemplar(name)
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    try:
        # The peer at 2048 takes 10+ minutes on a loaded shared machine.
        res = run_peer(ex, (size, size), tiling=True, timeout=3600)
    except PeerError as exc:
        return {"exemplar": name, "size": size, "error": str(exc)}
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime + ru1.ru_stime) - (ru0.ru_utime + ru0.ru_stime)
    return {"exemplar": name, "size": size, "tileable": True, "wall_s": res.elapsed, "cpu_s": cpu}


# ----------------------------------------------------------------- plan
def plan(quick: bool, full: bool) -> tuple[list[dict], list[tuple[str, int]]]:
    cases: list[dict] = []

    def add(ex, method, size, tileable):
        if available(ex):
            cases.append({"exemplar": ex, "method": method, "size": size, "tileable": tileable})

    if quick:
        for size, t in ((512, True), (1024, False)):
            add("brick400", "graphcut", size, t)
        add("grass512", "graphcut", 1024, True)
        add("grass512", "quilting", 1024, False)
        add("grass512", "pixel-fast", 1024, False)
        return cases, [("brick400", 512)]
    if full:
        for ex in ("brick400", "grass512", "gravel1024", "concrete1024c"):
            for size in (1024, 2048, 4096):
                for t in (False, True):
                    add(ex, "graphcut", size, t)
        for method in ("quilting", "pixel-fast"):
            for size in (1024, 4096):
                add("grass512", method, size, False)
        return cases, [("brick400", 1024), ("brick400", 2048)]
    # The most telling cases first: a run cut short still has them.
    for ex, size, t in (("grass512", 1024, False), ("brick400", 1024, True), ("brick400", 2048, True),
                        ("concrete1024c", 1024, True), ("gravel1024", 1024, False), ("brick400", 4096, True),
                        ("grass512", 4096, False), ("gravel1024", 2048, True), ("concrete1024c", 2048, False),
                        ("soft512", 2048, True)):
        add(ex, "graphcut", size, t)
    for method in ("quilting", "pixel-fast"):
        for size in (1024, 4096):
            add("grass512", method, size, False)
    add("gravel1024", "pixel-fast", 1024, False)  # memory from a photo-sized exemplar
    return cases, [("brick400", 1024), ("brick400", 2048)]


def linearity(rows: list[dict]) -> list[dict]:
    """CPU time per pixel at the largest size over that at 1024, per method and exemplar."""
    out = []
    groups: dict = {}
    for r in rows:
        if "error" not in r:
            groups.setdefault((r["method"], r["exemplar"]), []).append(r)
    for (method, ex), rs in groups.items():
        small = [r for r in rs if r["size"] == 1024]
        big = max(rs, key=lambda r: r["size"])
        if not small or big["size"] == 1024:
            continue
        base = min(r["cpu_s_per_mpx"] for r in small)
        out.append({"method": method, "exemplar": ex, "size": big["size"], "tileable": big["tileable"],
                    "ratio": big["cpu_s_per_mpx"] / base})
    return out


HEADER = (f"{'method':11s} {'exemplar':14s} {'output':>8s} {'wall s':>7s} {'cpu s':>7s} {'s/Mpx':>6s} "
          f"{'B/px':>6s} {'RSS B/px':>8s}  flags")


def print_row(r: dict) -> None:
    out = f"{r['method']:11s} {r['exemplar']:14s} {r['size']:>6d}{' t' if r['tileable'] else '  '}"
    if "error" in r:
        print(f"{out}    error: {r['error']}", flush=True)
        return
    print(f"{out} {r['wall_s']:7.1f} {r['cpu_s']:7.1f} {r['cpu_s_per_mpx']:6.1f} {r['traced_bytes_per_px']:6.1f} "
          f"{r['rss_growth_bytes_per_px']:8.1f}  {','.join(r['flags']) or '-'}", flush=True)


def print_peer(p: dict) -> None:
    if "speedup_wall" not in p:
        print(f"  peer {p['exemplar']} -> {p['size']}: {p.get('error', 'graph cut failed')}", flush=True)
        return
    print(f"  peer {p['exemplar']} -> {p['size']} tileable: peer {p['wall_s']:.1f} s wall "
          f"({p['cpu_s']:.1f} s CPU), graph cut {p['graphcut_wall_s']:.1f} s "
          f"({p['graphcut_cpu_s']:.1f} s CPU): {p['speedup_wall']:.1f}x wall, "
          f"{p['speedup_cpu']:.1f}x CPU", flush=True)


def log(msg: str) -> None:
    print(f"[bench_scale {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--all", action="store_true", help="every exemplar at every size (hours)")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(json.loads(args.worker))
        return
    cases, peer_cases = plan(args.quick, args.all)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / ("scale_quick.json" if args.quick else "scale_all.json" if args.all else "scale.json")
    rows, peer_rows = [], []

    def save():
        path.write_text(json.dumps({"rows": rows, "linearity": linearity(rows), "peer": peer_rows,
                                    "cpu_count": os.cpu_count(), "load_avg": os.getloadavg()}, indent=1))

    def peer_case(name, size):
        log(f"peer and untraced graph cut: {name} -> {size} tileable")
        p = run_peer_case(name, size)
        ours = run_case({"exemplar": name, "method": "graphcut", "size": size, "tileable": True, "trace": False})
        if "error" not in p and "error" not in ours:
            p.update(graphcut_wall_s=ours["wall_s"], graphcut_cpu_s=ours["cpu_s"],
                     speedup_wall=p["wall_s"] / ours["wall_s"], speedup_cpu=p["cpu_s"] / ours["cpu_s"])
        peer_rows.append(p)
        print_peer(p)
        save()

    print(HEADER, flush=True)
    for i, spec in enumerate(cases):
        log(f"{spec['method']} {spec['exemplar']} -> {spec['size']}{' tileable' if spec['tileable'] else ''}")
        rows.append(run_case(spec))
        print_row(rows[-1])
        save()
        # The peer next to graph cut early (its 2048 run takes several minutes).
        if not args.no_peer and i in (1 if args.quick else 3, 7) and peer_cases:
            peer_case(*peer_cases.pop(0))
    while not args.no_peer and peer_cases:
        peer_case(*peer_cases.pop(0))

    print("\n" + HEADER)
    for r in rows:
        print_row(r)
    lin = linearity(rows)
    if lin:
        print("\nlinearity (CPU time per pixel at the largest size / at 1024):")
        for x in lin:
            print(f"  {x['method']:11s} {x['exemplar']:14s} {x['size']}{' t' if x['tileable'] else ''}: "
                  f"{x['ratio']:.2f}")
    if peer_rows:
        print("\npeer (texture-synthesis 0.8.3 --tiling, default threads) vs graph cut untraced:")
        for p in peer_rows:
            print_peer(p)
    worst = max((r["traced_bytes_per_px"] for r in rows if r.get("method") == "graphcut" and "error" not in r),
                default=None)
    if worst is not None:
        print(f"\ngraph cut: largest peak traced memory {worst:.1f} B per output pixel (goal <= 150)")
    save()
    print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")


if __name__ == "__main__":
    main()
