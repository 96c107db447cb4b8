"""Texture filtering on a plane seen at grazing angles: accuracy against a supersampled
reference, and speed.

Setup. The plane z = 0 is viewed by a pinhole camera 4 units away whose optical
axis makes the angle theta (0, 45, 60, 75, 85 degrees; --quick: 60, 75, 85) with
the plane's normal, looking along the texture's v axis (so the footprint's
anisotropy is aligned with v: the case ripmaps are built for). The field of view
is narrow (6 degrees) so that each image shows one angle, not a range up to the
horizon. The texture repeats so that at the image centre one pixel spans
``--texels`` texels across (in u); along v it then spans ``--texels / cos theta``.

Textures (512 x 512; --quick: 128 x 128): the lecture's checkerboard (8 x 8 squares,
``mapping.procedural.checkerboard_image``) and a synthesized texture (image
quilting of the bundled pebbles sample, tileable; the bundled sample resized if
synthesis is not available).

For every pixel, (u, v) and du/dx, du/dy, dv/dx, dv/dy come from the analytic
ray differentials (render.intersect). Each filter (nearest, bilinear, mipmap,
ripmap) is compared against ``mapping.filtering.supersample_reference``, the box
filter of the bilinearly reconstructed texture over the pixel's footprint
(at least 8 x 8 and 2 samples per texel per side, up to 64 per side). The
reference's own error is estimated by running it again with twice the density,
and its footprint model (a parallelogram from first-order ray differentials) is
checked against a screen-space reference (``supersample_screen``: 32 x 32 rays
per pixel intersected exactly with the plane, on the central 48 x 48 pixels).
Times are CPU times (time.process_time; the lookups are single-threaded and the
machine is shared, where wall time is noise), the best of --repeat runs, with the
pyramids built beforehand (their build time is reported separately); speed-ups
are ratios measured in the same run. A second table repeats the comparison for
the frontal view at several (non-integer) minification factors.

    python benchmarks/bench_filtering.py [--quick] [--size N] [--texels T]

Writes benchmarks/results/filtering.json and docs/filtering.png (error vs angle per
filter; --quick writes its chart to benchmarks/results/filtering_quick.png), and
prints the tables.
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mapping import filtering  # noqa: E402
from mapping.procedural import checkerboard_image  # noqa: E402
from render.camera import Camera  # noqa: E402
from render.intersect import cast  # noqa: E402

FILTERS = ("nearest", "bilinear", "mipmap", "ripmap")
FOV = 6.0
DISTANCE = 4.0


def synthesized_texture(size: int) -> tuple[np.ndarray, str]:
    """A tileable synthesized texture (image quilting of the pebbles sample)."""
    import synth
    from texsynth.io import read_image

    ex = read_image(ROOT / "samples" / "pebbles.png")
    res = synth.quilt(ex, (size, size), tileable=True, seed=0)
    return np.ascontiguousarray(res.image, np.float32), f"synth.quilt(pebbles, tileable, seed=0), {size}x{size}"


def plane_view(theta_deg: float, size: int, texels: float, tex_side: int):
    """(u, v, derivatives) per pixel of the plane seen at ``theta_deg`` from its normal."""
    t = np.radians(theta_deg)
    # An off-grid centre, so that pixel edges do not line up with texel or square edges.
    c = np.array([0.1234567, 0.0765432, 0.0])
    eye = tuple(c + (0.0, -DISTANCE * np.sin(t), DISTANCE * np.cos(t)))
    up = (0.0, 0.0, 1.0) if theta_deg > 1e-9 else (0.0, 1.0, 0.0)
    cam = Camera(position=eye, look_at=tuple(c), up=up, fov=FOV, size=(size, size))
    hits = cast(cam, "plane")
    if not hits.mask.all():
        raise RuntimeError("the view reaches the horizon; use a narrower field of view")
    # Texture repeats so that one pixel spans `texels` texels across at the centre.
    across = DISTANCE * cam.pixel_pitch  # world units per pixel at the centre
    r = texels / (across * tex_side)
    # Texture coordinates scaled about the centre (so the offset stays off-grid).
    uv = dict(u=hits.u * r, v=hits.v * r, dudx=hits.dudx * r, dudy=hits.dudy * r,
              dvdx=hits.dvdx * r, dvdy=hits.dvdy * r)
    uv["camera"] = cam
    return uv, r


def screen_reference_gap(tex, uv, r, block: int, n: int) -> float:
    """RMSE between the footprint reference and a screen-space one (n x n rays per pixel,
    exact perspective, no linearised footprint) on the central block x block pixels."""
    cam = uv["camera"]
    h, w = cam.size
    y0, x0 = (h - block) // 2, (w - block) // 2
    eye = cam.origin

    def uv_fn(x, y):
        d = cam.directions(x + x0, y + y0)
        t = -eye[2] / d[..., 2]
        return r * (eye[0] + t * d[..., 0]), r * (eye[1] + t * d[..., 1])

    exact, _ = filtering.supersample_screen(tex, uv_fn, (block, block), n=n)
    sl = (slice(y0, y0 + block), slice(x0, x0 + block))
    d = {k: uv[k][sl] for k in ("dudx", "dvdx", "dudy", "dvdy")}
    foot = filtering.supersample_reference(tex, uv["u"][sl], uv["v"][sl], **d, n=8, density=2.0, max_n=64)
    return rmse(exact, foot)


def best_time(fn, repeat: int):
    """Best CPU time (process_time) of ``repeat`` runs: on a shared machine CPU time is
    far steadier than wall time, and every filter here runs on one thread."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - np.asarray(b, np.float64)) ** 2)))


def run_case(tex, uv, repeat: int, ref_density: float):
    d = {k: uv[k] for k in ("dudx", "dvdx", "dudy", "dvdy")}
    t_ref, ref = best_time(lambda: filtering.supersample_reference(
        tex, uv["u"], uv["v"], **d, n=8, density=ref_density, max_n=64), 1)
    # The reference's own error: again at twice the density, on every 4th pixel (cost).
    sub = (slice(None, None, 4), slice(None, None, 4))
    ref2 = filtering.supersample_reference(tex, uv["u"][sub], uv["v"][sub], **{k: x[sub] for k, x in d.items()},
                                           n=16, density=2 * ref_density, max_n=128)
    out = {"reference": {"time_s": t_ref, "self_error_rmse": rmse(ref[sub], ref2)}}
    for f in FILTERS:
        t, img = best_time(lambda: filtering.sample(tex, uv["u"], uv["v"], filter=f, wrap="repeat", **d),
                           repeat)
        out[f] = {"rmse": rmse(img, ref), "time_s": t, "speedup_vs_reference": t_ref / t,
                  "mpix_per_s": uv["u"].size / t / 1e6}
    return out


def chart(results, angles, names, path: Path, minif, minifications):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(names) + 2, figsize=(4.8 * (len(names) + 2), 4.2))
    marks = {"nearest": "o", "bilinear": "s", "mipmap": "^", "ripmap": "D"}
    colours = {f: f"C{i}" for i, f in enumerate(FILTERS)}
    for ax, name in zip(axes, names):
        for f in FILTERS:
            ax.plot(angles, [results[name][str(a)][f]["rmse"] for a in angles], marker=marks[f],
                    color=colours[f], label=f)
        ax.plot(angles, [results[name][str(a)]["reference"]["self_error_rmse"] for a in angles],
                ls=":", color="gray", label="reference self-error")
        ax.set_yscale("log")
        ax.set_xlabel("view angle from the normal (degrees)")
        ax.set_ylabel("RMSE vs supersampled reference")
        ax.set_title(name)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax = axes[len(names)]
    styles = ["-", "--", "-.", ":"]
    for i, name in enumerate(names):
        for f in FILTERS:
            ax.plot(minifications, [minif[name][str(m)][f]["rmse"] for m in minifications],
                    marker=marks[f], color=colours[f], ls=styles[i % 4], label=f"{name} {f}")
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xlabel("texels per pixel (frontal view)")
    ax.set_ylabel("RMSE vs supersampled reference")
    ax.set_title("isotropic minification")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    ax = axes[-1]
    width = 0.8 / len(names)
    x = np.arange(len(FILTERS))
    for i, name in enumerate(names):
        sp = [np.median([results[name][str(a)][f]["speedup_vs_reference"] for a in angles]) for f in FILTERS]
        ax.bar(x + (i - (len(names) - 1) / 2) * width, sp, width, label=name)
    ax.set_xticks(x, FILTERS)
    ax.set_yscale("log")
    ax.set_ylabel("speed-up over the reference (median over angles)")
    ax.set_title("speed")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Texture filtering on a plane at grazing angles", fontsize=11)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="tiny sizes for a smoke run")
    ap.add_argument("--size", type=int, default=None, help="image side in pixels (default: 256; quick: 48)")
    ap.add_argument("--texture-size", type=int, default=None, help="texture side (default: 512; quick: 128)")
    ap.add_argument("--texels", type=float, default=1.5,
                    help="texels per pixel across (u) at the image centre (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=None, help="timing repeats (default: 3; quick: 1)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "results" / "filtering.json"))
    ap.add_argument("--chart", default=None,
                    help="chart PNG (default: docs/filtering.png; with --quick "
                         "benchmarks/results/filtering_quick.png, so a smoke run keeps the docs chart)")
    args = ap.parse_args(argv)
    if args.chart is None:
        args.chart = str(ROOT / "benchmarks" / "results" / "filtering_quick.png") if args.quick \
            else str(ROOT / "docs" / "filtering.png")
    size = args.size or (48 if args.quick else 256)
    tsize = args.texture_size or (128 if args.quick else 512)
    repeat = args.repeat or (1 if args.quick else 3)
    angles = [60, 75, 85] if args.quick else [0, 45, 60, 75, 85]
    # Not whole numbers: with a whole number of texels per pixel every pixel centre sits at
    # the same phase against the checkerboard's edges and the comparison degenerates.
    minifications = [1.4, 5.6] if args.quick else [0.7, 1.4, 2.8, 5.6, 11.2]

    textures = {"checkerboard": (checkerboard_image(tsize, n=8), f"mapping.procedural.checkerboard_image({tsize}, n=8)")}
    t0 = time.perf_counter()
    textures["synthesized"] = synthesized_texture(tsize)
    synth_time = time.perf_counter() - t0
    names = list(textures)

    build = {}
    for name, (tex, _) in textures.items():
        for kind in ("mipmap", "ripmap"):
            t1 = time.process_time()
            filtering.pyramid(tex, kind)
            build[f"{name}/{kind}"] = time.process_time() - t1

    results = {name: {} for name in names}
    for name, (tex, _) in textures.items():
        for a in angles:
            uv, r = plane_view(a, size, args.texels, tex.shape[1])
            res = run_case(tex, uv, repeat, 2.0)
            res["reference"]["screen_space_gap_rmse"] = screen_reference_gap(
                tex, uv, r, block=min(size, 16 if args.quick else 48), n=8 if args.quick else 32)
            res["texture_repeats_per_unit"] = r
            res["texels_along_v_at_centre"] = args.texels / np.cos(np.radians(a))
            results[name][str(a)] = res

    # Isotropic minification: the frontal view at several texels per pixel.
    minif = {name: {} for name in names}
    for name, (tex, _) in textures.items():
        for m in minifications:
            uv, r = plane_view(0.0, size, m, tex.shape[1])
            minif[name][str(m)] = run_case(tex, uv, repeat, 2.0)

    # Tables.
    for name in names:
        print(f"\n{name}  ({textures[name][1]})  {size}x{size} pixels, {args.texels} texels/pixel across")
        head = (f"{'angle':>5} | " + " | ".join(f"{f:>8} rmse" for f in FILTERS)
                + " | ref self-err | ref vs screen | ref time")
        print(head)
        print("-" * len(head))
        for a in angles:
            r = results[name][str(a)]
            print(f"{a:>5} | " + " | ".join(f"{r[f]['rmse']:13.5f}" for f in FILTERS)
                  + f" | {r['reference']['self_error_rmse']:12.5f} | {r['reference']['screen_space_gap_rmse']:13.5f}"
                  + f" | {r['reference']['time_s']:7.3f}s")
        print(f"{'':>5}   speed-up over the reference (x), and Mpixel/s of the lookup:")
        for a in angles:
            r = results[name][str(a)]
            print(f"{a:>5} | " + " | ".join(
                f"{r[f]['speedup_vs_reference']:6.0f}x {r[f]['mpix_per_s']:5.1f}" for f in FILTERS))

    for name in names:
        print(f"\n{name}: frontal view (0 degrees), isotropic minification, RMSE")
        print(f"{'texels/px':>9} | " + " | ".join(f"{f:>8}" for f in FILTERS))
        for m in minifications:
            r = minif[name][str(m)]
            print(f"{m:>9} | " + " | ".join(f"{r[f]['rmse']:8.2e}" for f in FILTERS))

    checks = {}
    for name in names:
        for a in angles:
            r = results[name][str(a)]
            if a >= 60:
                checks[f"{name}/{a}: ripmap < mipmap"] = r["ripmap"]["rmse"] < r["mipmap"]["rmse"]
            checks[f"{name}/{a}: mipmap < bilinear"] = r["mipmap"]["rmse"] < r["bilinear"]["rmse"]
        for m in minifications:
            if m > 1:
                r = minif[name][str(m)]
                checks[f"{name}/frontal x{m}: mipmap < bilinear"] = r["mipmap"]["rmse"] < r["bilinear"]["rmse"]
    print("\nExpectations from the issue (measured, not forced):")
    for k, v in checks.items():
        print(f"  {'yes' if v else 'NO '}  {k}")
    print("\npyramid build times: " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in build.items()))

    payload = {
        "config": {"image_size": size, "texture_size": tsize, "texels_per_pixel_across": args.texels,
                   "angles_deg": angles, "minifications": minifications, "fov_deg": FOV,
                   "timer": "time.process_time (CPU seconds), best of timing_repeats",
                   "distance": DISTANCE, "timing_repeats": repeat, "quick": args.quick,
                   "reference": "mapping.filtering.supersample_reference(n=8, density=2, max_n=64)",
                   "textures": {k: v[1] for k, v in textures.items()},
                   "synthesis_time_s": synth_time, "python": platform.python_version(),
                   "machine": platform.machine()},
        "results": results,
        "frontal_minification": minif,
        "pyramid_build_s": build,
        "expectations": checks,
    }
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(payload, indent=2))
    print(f"\nwrote {out}")
    chart(results, angles, names, Path(args.chart), minif, minifications)
    print(f"wrote {args.chart}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
