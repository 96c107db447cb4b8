"""Several exemplars (issue 24): four views of one material, every method and the peer in one run.

For each case (four views of one material, an output side) and each method of
:func:`synth.compose.exemplars.synthesize_exemplars` (graph cut, quilting,
pixel-fast, defaults, ``seed=1``) and the Rust peer ``texture-synthesis``
(defaults, all four views passed to ``generate``), it records the wall time,
its ratio to the peer's, the CPU time (the process's, all threads; less
sensitive than the wall time to other work on a shared machine), each
exemplar's share of the output (the provenance's; the peer has none), the
failure flags, and patch coherence (mean RMS per
pixel-channel, lower is better, :func:`synth.metrics.patch_coherence`): for
8192 seeded output patches, the distance to the nearest patch of any view.

Cases (tests and benchmarks only; none is bundled):

* ``concrete``: the four 256 px quadrants of ../shared/materials/concrete's
  512 px colour map -> 512 (skipped when ../shared is absent);
* ``gravel``: the four 256 px quadrants of scikit-image's CC0 ``gravel`` photo
  (grey) -> 512;
* ``stone_wall``: quadrants of ../shared/materials/stone_wall's colour map;
* ``walnut``: the four quadrants of ../shared/textures/walnut.png (a small
  photo, 2x2 views) -> 4x its side;
* ``concrete2``, ``concrete3``: the first two or three of ``concrete``'s views -> 512;
* ``concrete_sizes``: views of different sizes from concrete's colour map (256, 192
  and 128 px squares from three corners) -> 512.

Methods ``quilting-few``, ``quilting-coarse``, ``quilting-oneview``: quilting with
``GROUP_SEARCH = "few"`` (each block searches the most lagging view and its
overlap's own), the atlas's coarse level whatever its size, or ``"one"``.

Usage: ``python benchmarks/bench_exemplars.py [--quick] [--no-peer] [--methods a,b] [--cases a,b]
[--seed N] [--out NAME]``.
``--quick``: the ``concrete`` (or, without ../shared, ``gravel``) and ``walnut``
cases only. Prints the table and writes ``benchmarks/results/exemplars.json``
(``exemplars_quick.json``) and the outputs under
``benchmarks/results/exemplars/`` to look at.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SHARED = ROOT.parent / "shared"
OUT = ROOT / "benchmarks" / "results"
METHODS = ("graphcut", "quilting", "quilting-few", "quilting-coarse", "quilting-oneview", "pixel-fast",
           "texture-synthesis")
#: Every case; ``--quick`` runs two of them.
CASES = ("concrete", "gravel", "stone_wall", "walnut", "concrete2", "concrete3", "concrete_sizes")


def _quadrants(img: np.ndarray, side: int | None = None) -> list[np.ndarray]:
    h, w = img.shape[:2]
    s = side or min(h, w) // 2
    return [np.ascontiguousarray(img[y:y + s, x:x + s]) for y in (0, h - s) for x in (0, w - s)]


def views(name: str) -> list[np.ndarray] | None:
    """The four views of a case, or None when its source is absent."""
    from texsynth.io import read_rgb

    if name == "gravel":
        import skimage.data as d

        return _quadrants(d.gravel().astype(np.float32) / 255, 256)
    if name in ("concrete2", "concrete3"):
        vs = views("concrete")
        return None if vs is None else vs[:int(name[-1])]
    if name == "concrete_sizes":
        path = SHARED / "materials" / "concrete" / "color.png"
        if not path.is_file():
            return None
        img = read_rgb(path)
        h, w = img.shape[:2]
        return [np.ascontiguousarray(img[:256, :256]), np.ascontiguousarray(img[h - 192:, :192]),
                np.ascontiguousarray(img[:128, w - 128:])]
    path = {"concrete": SHARED / "materials" / "concrete" / "color.png",
            "stone_wall": SHARED / "materials" / "stone_wall" / "color.png",
            "walnut": SHARED / "textures" / "walnut.png"}[name]
    if not path.is_file():
        return None
    img = read_rgb(path)
    return _quadrants(img, 256 if min(img.shape[:2]) >= 512 else None)


def run_peer_views(vs: list[np.ndarray], size: int, seed: int) -> tuple[np.ndarray, float]:
    """The peer on all views (``generate a.png b.png ...``): its image and wall time."""
    from texsynth.io import read_rgb, write_image
    from texsynth.peer import find_peer, peer_command

    exe = find_peer()
    if exe is None:
        raise RuntimeError("texture-synthesis not found")
    with tempfile.TemporaryDirectory(prefix="bench-exemplars-") as tmp:
        paths = []
        for i, v in enumerate(vs):
            p = Path(tmp) / f"view{i}.png"
            write_image(p, v)
            paths.append(str(p))
        out = Path(tmp) / "out.png"
        cmd = peer_command(exe, paths[0], out, (size, size), seed=seed) + paths[1:]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, timeout=1200)
        dt = time.perf_counter() - t0
        return read_rgb(out), dt


def coherence(img: np.ndarray, vs: list[np.ndarray]) -> float:
    """Patch coherence (mean RMS) of each output patch against its best-matching view
    (the same seeded patches for every view), averaged."""
    from synth.metrics import patch_coherence

    img3 = img if img.ndim == 3 else img[..., None]
    best = None
    for v in vs:
        v3 = v if v.ndim == 3 else v[..., None]
        if v3.shape[2] != img3.shape[2]:  # the peer returns RGB for grey views
            v3 = np.repeat(v3[..., :1], img3.shape[2], axis=2)
        d = np.asarray(patch_coherence(img3, v3, max_queries=8192, per_patch=True)["distances"], np.float64)
        best = d if best is None else np.minimum(best, d)
    return float(best.mean())


def _quilting_defaults() -> tuple[str, int]:
    import synth.methods.quilting.core as quilting

    return quilting.GROUP_SEARCH, quilting.GROUP_COARSE_POSITIONS


_QUILTING = _quilting_defaults()


def run_case(name: str, vs: list[np.ndarray], size: int, methods, seed: int) -> list[dict]:
    import synth
    import synth.detect as detect
    import synth.methods.quilting.core as quilting
    from texsynth.io import write_image

    rows = []
    d = OUT / "exemplars"
    d.mkdir(parents=True, exist_ok=True)
    for method in methods:
        if method == "texture-synthesis":
            img, dt = run_peer_views(vs, size, seed)
            cpu = None
            if vs[0].ndim == 2:
                img = img[..., 0]
            shares, flags = None, []
        else:
            import synth.methods.quilting.core as quilting

            # quilting-oneview: the former rule (the view drawn first, then searched alone);
            # quilting-coarse: the atlas ranked on its half-resolution level first whatever
            # its size (the default does so from GROUP_COARSE_POSITIONS only).
            # From the module's own defaults each time: a variant's setting must not carry over to
            # the next case's plain quilting (it did, and its rows were the variant's).
            quilting.GROUP_SEARCH = {"quilting-oneview": "one", "quilting-few": "few"}.get(method, _QUILTING[0])
            quilting.GROUP_COARSE_POSITIONS = 1 if method == "quilting-coarse" else _QUILTING[1]
            run = "quilting" if method.startswith("quilting") else method
            synth.synthesize_exemplars([v[:64, :64] for v in vs], 64, method=run, seed=0)  # warm-up
            # The failure detectors cache their reference per exemplar (the atlas): without
            # this the case's first method paid it for the others. Each pays it, as one run does.
            detect._REFERENCE_CACHE.clear()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0, c0 = time.perf_counter(), time.process_time()
                r = synth.synthesize_exemplars(vs, size, method=run, seed=seed)
                dt, cpu = time.perf_counter() - t0, time.process_time() - c0
            img = r.image
            shares = [round(float(s), 4) for s in r.diagnostics["exemplar_shares"]]
            flags = sorted(f for f, v in r.flags.items() if v)
        tag = "" if seed == 1 else f"_s{seed}"
        write_image(d / f"{name}_{method}{tag}.png", np.clip(img, 0, 1).astype(np.float32))
        rows.append(dict(case=name, views=len(vs), view_side=int(vs[0].shape[0]),
                         view_sides=[int(v.shape[0]) for v in vs], size=size,
                         method=method, seconds=dt, cpu_s=cpu, shares=shares, flags=[str(f) for f in flags],
                         seed=seed, coherence=coherence(np.clip(img, 0, 1).astype(np.float32), vs)))
    peer = next((r["seconds"] for r in rows if r["method"] == "texture-synthesis"), None)
    for r in rows:
        r["ratio_to_peer"] = peer / r["seconds"] if peer else None
    return rows


def print_table(rows: list[dict]) -> None:
    print(f"{'case':<14} {'seed':>4} {'method':<18} {'time s':>7} {'CPU s':>6} {'x peer':>7} {'coher':>7}  shares (%)        flags")
    for r in rows:
        sh = "-" if r["shares"] is None else " ".join(f"{100 * s:4.1f}" for s in r["shares"])
        ratio = "-" if r["ratio_to_peer"] is None else f"{r['ratio_to_peer']:.2f}"
        cpu = "-" if r.get("cpu_s") is None else f"{r['cpu_s']:.2f}"
        print(f"{r['case']:<14} {r.get('seed', '-'):>4} {r['method']:<18} {r['seconds']:7.2f} {cpu:>6} {ratio:>7} {r['coherence']:7.5f}  "
              f"{sh:<17} {','.join(r['flags']) or '-'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="two small cases")
    ap.add_argument("--no-peer", action="store_true", help="skip the Rust peer")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma-separated methods")
    ap.add_argument("--cases", default=None, help=f"comma-separated cases of {', '.join(CASES)} (default: "
                    "the first four)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seeds", default=None, help="comma-separated seeds, each case run with each (default: --seed)")
    ap.add_argument("--out", default=None, help="JSON name under benchmarks/results/ (default: exemplars.json, "
                    "exemplars_quick.json with --quick)")
    a = ap.parse_args(argv)
    methods = [m for m in a.methods.split(",") if m and not (a.no_peer and m == "texture-synthesis")]
    cases = list(CASES[:4]) if a.cases is None else [c for c in a.cases.split(",") if c]
    if a.quick:
        cases = ["concrete" if views("concrete") is not None else "gravel", "walnut"]
    rows = []
    for name in cases:
        vs = views(name)
        if vs is None:
            print(f"{name}: skipped (../shared absent)")
            continue
        size = 512 if vs[0].shape[0] >= 256 else 4 * vs[0].shape[0]
        for seed in ([int(x) for x in a.seeds.split(",")] if a.seeds else [a.seed]):
            rows += run_case(name, vs, size, methods, seed)
    print_table(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / (a.out or ("exemplars_quick.json" if a.quick else "exemplars.json"))
    path.write_text(json.dumps(rows, indent=1))
    print(f"wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
