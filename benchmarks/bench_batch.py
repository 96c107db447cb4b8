"""texsynth batch: throughput of 1 and 2 Dask workers against a sequential loop, Dask's cost per job,
and each job's peak memory against the memory guard's estimate.

    python benchmarks/bench_batch.py [--quick] [--jobs 24] [--side 256] [--size 1024]

Prints a table and writes benchmarks/results/batch.json (batch_quick.json with --quick).

The jobs: the colour maps of ../shared/materials and scikit-image's CC0 photos (brick,
grass, gravel), each cut to ``--side`` px, synthesized to ``--size`` px, alternately with
graph cut and pixel-fast (different seeds). The same jobs run three ways, in this order:

* loop: :func:`texsynth.batch.run_batch` with ``workers=0``: one job after another in this
  process, no Dask (each job is what ``texsynth synth`` does, plus the tiling check and
  the thumbnail, exactly as on a worker);
* 1 worker and 2 workers: a :func:`texsynth.batch.local_cluster` (processes, one thread
  each), started and warmed up (imports) before the clock starts.

Dask's cost per job = (1-worker wall time - loop wall time) / jobs, as a share of the
loop's time per job. The scheduler's own latency is measured apart: a round trip of an
empty task, one at a time, and the rate of 400 empty tasks submitted at once.
Memory: each worker resets its peak RSS (Linux ``/proc/self/clear_refs``) before a job;
"job RSS" = peak during the job - RSS before it, against the largest estimate the
memory guard (:func:`texcore.check_memory`) was given during the job. Ratios only: the
machine is shared, so absolute seconds vary from run to run.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from texsynth import batch  # noqa: E402
from texsynth.io import write_image  # noqa: E402

MATERIALS = ROOT.parent / "shared" / "materials"


def exemplars(folder: Path, side: int) -> list[Path]:
    """Colour maps of ../shared/materials and the scikit-image photos, cut to ``side`` px, as PNG files."""
    import skimage.data

    from texsynth.io import read_image

    out = []
    for p in sorted(MATERIALS.glob("*/color.png")):
        img = read_image(p)
        out.append((p.parent.name, img))
    for name in ("brick", "grass", "gravel"):
        out.append((f"photo-{name}", getattr(skimage.data, name)().astype(np.float32) / 255.0))
    paths = []
    for name, img in out:
        h, w = img.shape[:2]
        if min(h, w) < side:
            img = cv2.resize(img, (side, side), interpolation=cv2.INTER_AREA)
        else:  # the middle, at the photo's own scale
            y, x = (h - side) // 2, (w - side) // 2
            img = np.ascontiguousarray(img[y:y + side, x:x + side])
        path = folder / f"{name}.png"
        write_image(path, img)
        paths.append(path)
    return paths


def make_jobs(paths: list[Path], n: int, size: int) -> list[batch.BatchJob]:
    methods = ("graphcut", "pixel-fast")
    rows = []
    for i in range(n):
        p = paths[i % len(paths)]
        rows.append(f'[[job]]\nname = "{p.stem}-{i}"\ninput = "{p}"\nmethod = "{methods[i % 2]}"\n'
                    f"seed = {i}\nsize = {size}\n")
    manifest = paths[0].parent / "jobs.toml"
    manifest.write_text("".join(rows))
    return batch.read_manifest(manifest)


_MEMORY_CHILD = """
import json, pickle, sys
from pathlib import Path
from texsynth import batch
from dataclasses import replace
job = pickle.loads(bytes.fromhex(sys.argv[1]))
blobs = [Path(f).read_bytes() for f in job.files]
batch.run_job(replace(job, size=(32, 32)), blobs)  # the imports a first job pays, outside the measure
rec = batch.run_job(job, blobs)
print(json.dumps({k: rec.get(k) for k in ("status", "error", "peak_rss", "rss_before", "memory_estimate")}))
"""


def memory_pass(jobs, n: int) -> list[dict]:
    """Each of ``n`` jobs (half graph cut, half pixel-fast) in a fresh process, after a 32 px
    warm-up job (the imports): its RSS before the job is the warmed-up process's, so peak - before
    is what the job needed (in a long-lived process, freed memory the allocator kept from earlier
    jobs hides part of it)."""
    import pickle
    import subprocess

    picked = []
    for method in ("graphcut", "pixel-fast"):
        picked += [j for j in jobs if j.method == method][: (n + 1) // 2]
    rows = []
    for job in picked[:n]:
        out = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, pickle.dumps(job).hex()], capture_output=True,
                             text=True, check=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
        r = json.loads(out.stdout.strip().splitlines()[-1])
        if r["status"] != "done":
            raise RuntimeError(f"{job.name}: {r['error']}")
        job_rss = r["peak_rss"] - r["rss_before"]
        rows.append({"name": job.name, "method": job.method, "estimate_mb": r["memory_estimate"] / 2**20,
                     "job_rss_mb": job_rss / 2**20, "peak_rss_mb": r["peak_rss"] / 2**20,
                     "ratio": job_rss / r["memory_estimate"]})
    return rows


def print_memory(mem: list[dict]) -> None:
    print(f"{'job':<24} {'method':<11} {'estimate MB':>12} {'job RSS MB':>11} {'peak RSS MB':>12} {'RSS/est':>8}")
    for m in mem:
        print(f"{m['name']:<24} {m['method']:<11} {m['estimate_mb']:12.1f} {m['job_rss_mb']:11.1f} "
              f"{m['peak_rss_mb']:12.1f} {m['ratio']:8.2f}")
    for method in sorted({m["method"] for m in mem}):
        rs = [m["ratio"] for m in mem if m["method"] == method]
        print(f"{method}: job RSS / estimate {min(rs):.2f} .. {max(rs):.2f} (median {np.median(rs):.2f})")


def _noop(i):
    return i


def scheduler_latency(client, n_seq: int = 50, n_burst: int = 400) -> dict:
    client.submit(_noop, -1, pure=False).result()
    t0 = time.perf_counter()
    for i in range(n_seq):
        client.submit(_noop, i, pure=False).result()
    seq = (time.perf_counter() - t0) / n_seq
    t0 = time.perf_counter()
    futs = client.map(_noop, range(n_burst), pure=False)
    client.gather(futs)
    burst = time.perf_counter() - t0
    return {"round_trip_s": seq, "burst_tasks": n_burst, "burst_s": burst, "tasks_per_s": n_burst / burst}


def _warm(client) -> None:
    def imports():
        import synth
        from texsynth import cli, report  # noqa: F401

        synth.graphcut, synth.pixel_fast  # noqa: B018 - the lazy method modules
        return True

    client.run(imports)


def outputs(out: Path, jobs) -> dict:
    return {j.name: (out / j.name / f"{j.name}.png").read_bytes() for j in jobs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="8 jobs, 96 -> 192 px (a smoke run)")
    ap.add_argument("--jobs", type=int, default=None, help="number of jobs (default: 24; 8 with --quick)")
    ap.add_argument("--side", type=int, default=None, help="exemplar side (default: 256; 96 with --quick)")
    ap.add_argument("--size", type=int, default=None, help="output side (default: 1024; 192 with --quick)")
    ap.add_argument("--memory", type=int, default=None,
                    help="jobs measured for memory, each in a fresh process (default: 6; 2 with --quick)")
    ap.add_argument("--memory-only", action="store_true", help="only the memory pass")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    n = args.jobs or (8 if args.quick else 24)
    side = args.side or (96 if args.quick else 256)
    size = args.size or (192 if args.quick else 1024)
    args.memory = args.memory if args.memory is not None else (2 if args.quick else 6)
    out_json = args.out or ROOT / "benchmarks" / "results" / ("batch_quick.json" if args.quick else "batch.json")
    from texcore.memory import available_memory

    work = Path(tempfile.mkdtemp(prefix="bench-batch-"))
    try:
        src = work / "in"
        src.mkdir()
        paths = exemplars(src, side)
        jobs = make_jobs(paths, n, size)
        runs, latency, same, failed, overhead, table = {}, {}, None, [], None, []
        if args.memory_only:
            mem = memory_pass(jobs, args.memory)
            print_memory(mem)
            doc = {"benchmark": "bench_batch", "memory_only": True, "side": side, "size": size, "memory": mem,
                   "machine": platform.node()}
            out_json = out_json.with_name(out_json.stem + "_memory.json")
            out_json.parent.mkdir(parents=True, exist_ok=True)
            out_json.write_text(json.dumps(doc, indent=1))
            print(f"wrote {out_json}")
            return 0
        # Warm this process up (imports, caches) on a job outside the timed set.
        batch.run_batch(jobs[:1], work / "warm", workers=0, summary=False)
        t0 = time.perf_counter()
        loop = batch.run_batch(jobs, work / "loop", workers=0, summary=False)
        runs["loop"] = {"wall_s": time.perf_counter() - t0, "records": loop}
        for workers in (1, 2):
            t_start = time.perf_counter()
            with batch.local_cluster(workers) as (client, cpu_sets):
                _warm(client)
                start_s = time.perf_counter() - t_start
                t0 = time.perf_counter()
                recs = batch.run_batch(jobs, work / f"w{workers}", client, summary=False)
                wall = time.perf_counter() - t0
                latency[workers] = scheduler_latency(client)
            runs[f"{workers} worker{'s' if workers > 1 else ''}"] = {"wall_s": wall, "records": recs,
                                                                       "cluster_start_s": start_s}
        same = outputs(work / "loop", jobs) == outputs(work / "w1", jobs) == outputs(work / "w2", jobs)
        failed = [r["name"] for run in runs.values() for r in run["records"] if r["status"] != "done"]
        loop_per_job = runs["loop"]["wall_s"] / n
        overhead = (runs["1 worker"]["wall_s"] - runs["loop"]["wall_s"]) / n
        print(f"\n{n} jobs ({', '.join(sorted({j.method for j in jobs}))}), {side} -> {size} px, "
              f"{len(paths)} exemplars; {platform.node()}, {len(os.sched_getaffinity(0))} cores")
        print(f"{'run':<10} {'wall s':>8} {'s/job':>7} {'jobs/min':>9} {'vs loop':>8} {'cluster start s':>16}")
        for name, run in runs.items():
            row = {"run": name, "wall_s": run["wall_s"], "s_per_job": run["wall_s"] / n,
                   "jobs_per_min": 60 * n / run["wall_s"], "speedup": runs["loop"]["wall_s"] / run["wall_s"],
                   "cluster_start_s": run.get("cluster_start_s")}
            table.append(row)
            cs = f"{row['cluster_start_s']:.1f}" if row["cluster_start_s"] is not None else "-"
            print(f"{name:<10} {row['wall_s']:8.1f} {row['s_per_job']:7.2f} {row['jobs_per_min']:9.1f} "
                  f"{row['speedup']:7.2f}x {cs:>16}")
        print(f"Dask cost per job (1 worker - loop) / jobs: {overhead * 1e3:.0f} ms "
              f"= {100 * overhead / loop_per_job:.1f} % of the loop's {loop_per_job:.2f} s per job")
        # Split it: time inside the jobs (synth itself, slower where the worker gets less CPU) and
        # time between them (shipping, scheduling, the client's writes).
        inside = {k: sum(r["time_s"] for r in run["records"]) for k, run in runs.items()}
        outside = {k: (run["wall_s"] - inside[k]) / n for k, run in runs.items()}
        split = {"inside_ratio_1w": inside["1 worker"] / inside["loop"],
                 "outside_per_job_s": {k: v for k, v in outside.items()},
                 "outside_extra_1w_s": outside["1 worker"] - outside["loop"]}
        print(f"  inside the jobs (synth): 1 worker {split['inside_ratio_1w']:.2f}x the loop's time; between "
              f"jobs: {outside['loop'] * 1e3:.0f} ms per job in the loop, {outside['1 worker'] * 1e3:.0f} ms with "
              f"1 worker (+{split['outside_extra_1w_s'] * 1e3:.0f} ms = "
              f"{100 * split['outside_extra_1w_s'] / loop_per_job:.1f} % of the loop's time per job)")
        for w, lat in latency.items():
            print(f"scheduler, {w} worker(s): empty-task round trip {lat['round_trip_s'] * 1e3:.1f} ms, "
                  f"{lat['tasks_per_s']:.0f} empty tasks/s in a burst of {lat['burst_tasks']}")
        print(f"same bytes from the loop, 1 and 2 workers: {'yes' if same else 'NO'}"
              + (f"; failed: {failed}" if failed else ""))
        mem = memory_pass(jobs, args.memory) if args.memory else []
        if mem:
            limit = runs["2 workers"]["records"][0].get("memory_limit") if runs else None
            print(f"\nmemory per job, each in a fresh process (a fresh worker); 2-worker limit "
                  f"{limit / 2**30 if limit else float('nan'):.1f} GiB of {available_memory() / 2**30:.1f} GiB free:")
            print_memory(mem)
        doc = {"benchmark": "bench_batch", "quick": args.quick, "jobs": n, "side": side, "size": size,
               "machine": platform.node(), "python": sys.version.split()[0], "table": table,
               "overhead_per_job_s": overhead, "overhead_share": overhead / loop_per_job, "split": split,
               "scheduler": latency, "same_bytes": same, "failed": failed, "memory": mem,
               "records": {k: [{f: r.get(f) for f in ("name", "method", "status", "time_s", "peak_rss",
                                                       "rss_before", "memory_estimate", "worker")}
                               for r in run["records"]] for k, run in runs.items()}}
        out_json.parent.mkdir(parents=True, exist_ok=True)
        out_json.write_text(json.dumps(doc, indent=1, default=str))
        print(f"wrote {out_json}")
        return 0 if same and not failed else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
